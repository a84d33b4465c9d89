"""Load a mechanism description: a URDF spanning tree plus a YAML sidecar beside it.

The sidecar holds what a URDF cannot (every key is in the published schema
``pkm_dyn/description/sidecar.schema.json``, checked first; the README's sidecar table): closures, actuated
joints, platform and reference point A, task coordinates, virtual joints, gravity, an assembled
home configuration, and the task trajectory. Every name is checked against the URDF and every
inconsistency raises :class:`~pkm_dyn.errors.DescriptionError` naming the file and element.
"""
from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import DescriptionError, PkmDynError
from .catalog import find_description, looks_like_name
from .loads import ExternalLoads, parse_payload, parse_process_wrench, parse_transmissions
from .model import Closure, Description, Joint, Limb, Link, TaskCoordinate, VirtualJoint
from .safe_yaml import read_yaml
from .schema import check_sidecar
from .transforms import rotation_log
from .tree import depth_first_joints, link_placements, path_joints
from .skeleton import check_no_placeholder
from .urdf_reader import read_urdf
from .xacro import is_xacro, robot_stem, urdf_text

#: Home closure tolerance of the loader's check [m, rad]. Loose on purpose: it catches a home
#: configuration that is wrong, not one rounded to printed digits; the solvers refine it.
HOME_CLOSURE_TOL = 1e-6


def resolve_spec(spec: str | Path) -> tuple[Path, Path]:
    """Return (sidecar, urdf) for a sidecar path, a URDF or xacro path with a same-stem sidecar
    beside it (``robot.yaml`` for ``robot.urdf``, ``robot.xacro``, ``robot.urdf.xacro``), or the
    name of a shipped description (``trimule``; ``pkm-dyn list`` shows them). A path that exists
    wins over a name."""
    path = Path(spec)
    if not path.exists() and looks_like_name(spec):
        return find_description(str(spec)).sidecar, Path()
    if path.suffix.lower() == ".urdf" or is_xacro(path):
        stem = robot_stem(path)
        for suffix in (".yaml", ".yml"):
            sidecar = path.with_name(stem + suffix)
            if sidecar.exists():
                return sidecar, path
        raise DescriptionError(str(path), _no_sidecar(path, stem + ".yaml"))
    if not path.exists():
        raise DescriptionError(str(path), "description file not found")
    return path, Path()


def _no_sidecar(urdf: Path, sidecar_name: str) -> str:
    """Why a URDF alone is not a description, saying what the URDF is (it is read first: a
    broken URDF gets its own error)."""
    from .skeleton import outline

    robot, links, joints = read_urdf(urdf, urdf_text(urdf))
    what = outline(robot, links, joints).what_it_is()
    return (f"no sidecar {sidecar_name} beside this URDF, which is {what}; pkm-dyn describes parallel "
            f"mechanisms, whose closures, actuators and task coordinates a sidecar states "
            f"(`pkm-dyn init {urdf}` writes a skeleton to fill in)")


def _vector(source: str, value: Any, size: int, what: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise DescriptionError(source, f"{what}: {value!r} is not a list of {size} numbers") from err
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise DescriptionError(source, f"{what}: {value!r} is not a list of {size} finite numbers")
    return array


def _unit(source: str, value: Any, what: str) -> np.ndarray:
    axis = _vector(source, value, 3, what)
    norm = float(np.linalg.norm(axis))
    if norm < 1e-12:
        raise DescriptionError(source, f"{what}: axis has zero length")
    return axis / norm


def _mapping(source: str, value: Any, what: str) -> dict:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise DescriptionError(source, f"{what}: expected a mapping, got {type(value).__name__}")
    return dict(value)


def _list(source: str, value: Any, what: str) -> list:
    if value is None:
        return []
    if not isinstance(value, list):
        raise DescriptionError(source, f"{what}: expected a list, got {type(value).__name__}")
    return value


def _did_you_mean(name: Any, names: Iterable[str]) -> str:
    """`` (did you mean 'platform'?)`` for the URDF name nearest a misspelt one, else ``''``."""
    close = difflib.get_close_matches(name, list(names), n=1, cutoff=0.6) if isinstance(name, str) else []
    return f" (did you mean {close[0]!r}?)" if close else ""


def _label(source: str, value: Any, what: str) -> str:
    """A readable label: a non-empty single-line string of at most 60 characters."""
    if not isinstance(value, str) or not value.strip() or "\n" in value or len(value) > 60:
        raise DescriptionError(source, f"{what}: must be a non-empty one-line text of at most 60 characters, got {value!r}")
    return value.strip()


def _read_sidecar(path: Path) -> dict:
    """The sidecar's data, read safely (:mod:`.safe_yaml`), free of `pkm-dyn init` placeholders,
    and checked against the published schema (:mod:`.schema`): every key known, of the right
    type, shape and range."""
    document = read_yaml(path)
    check_no_placeholder(str(path), document.data)  # a `pkm-dyn init` skeleton not filled in: say so first
    check_sidecar(document.data, str(path), document.positions)
    return dict(document.data)


def _task_coordinate(source: str, item: dict, name: str, frame: str) -> TaskCoordinate:
    """One ``task_coordinates`` entry (README, "Task coordinates"), its keys, type, sequence and
    index already checked by the schema and its ``frame`` to be on the platform."""
    kind = item.get("type", "position")
    if kind != "euler":
        axis = _unit(source, item.get("axis"), f"task coordinate {name!r} axis")
        return TaskCoordinate(name=name, frame=frame, axis_K=axis, kind=kind)
    return TaskCoordinate(name=name, frame=frame, axis_K=np.zeros(3), kind="euler", sequence=str(item["sequence"]),
                          index=int(item["index"]))


def load_description(spec: str | Path, *, check_home: bool = True) -> Description:
    """Load and check a description. ``spec`` is the sidecar (.yaml) or a URDF with a sidecar of
    the same stem beside it. ``check_home=False`` skips only the check that ``home`` closes every
    closure (for ``pkm-dyn assemble``, which repairs it)."""
    sidecar_path, urdf_path = resolve_spec(spec)
    data = _read_sidecar(sidecar_path)
    sc = str(sidecar_path)
    if "urdf" in data:
        urdf_path = (sidecar_path.parent / str(data["urdf"])).resolve()
    elif urdf_path == Path():
        urdf_path = sidecar_path.with_suffix(".urdf")
    text = urdf_text(urdf_path)  # a xacro file compiled: both solvers read this text
    robot_name, links, joints = read_urdf(urdf_path, text)
    uf = str(urdf_path)

    root = next(n for n in links if n not in {j.child for j in joints.values()})
    base = str(data.get("base_link") or root)
    if base not in links:
        raise DescriptionError(sc, f"base_link {base!r} is not a link of {urdf_path.name}")
    if base != root:
        raise DescriptionError(sc, f"base_link {base!r} is not the root of {urdf_path.name}'s tree ({root!r}); the ground must be the root")

    def need_link(name: Any, what: str) -> str:
        if not isinstance(name, str) or name not in links:
            raise DescriptionError(sc, f"{what}: link/frame {name!r} is not in {urdf_path.name}{_did_you_mean(name, links)}")
        return name

    def need_joint(name: Any, what: str) -> Joint:
        if not isinstance(name, str) or name not in joints:
            raise DescriptionError(sc, f"{what}: joint {name!r} is not in {urdf_path.name}{_did_you_mean(name, joints)}")
        return joints[name]

    by_child = {j.child: j for j in joints.values()}

    def body_of(link: str) -> str:
        current = link
        while current != base:
            joint = by_child[current]
            if joint.is_moving:
                return current
            current = joint.parent
        return base

    # --- platform -------------------------------------------------------------------------
    platform = _mapping(sc, data["platform"], "platform")
    platform_link = need_link(platform.get("link"), "platform.link")
    reference_frame = need_link(platform.get("reference_frame", platform_link), "platform.reference_frame")
    platform_body = body_of(platform_link)
    if platform_body == base:
        raise DescriptionError(sc, f"platform.link {platform_link!r} is fixed to the base")
    if body_of(reference_frame) != platform_body:
        raise DescriptionError(sc, f"platform.reference_frame {reference_frame!r} is not rigidly attached to the platform")

    # --- actuation --------------------------------------------------------------------------
    actuated = []
    labels: dict[str, str] = {}
    for index, item in enumerate(_list(sc, data["actuated_joints"], "actuated_joints")):
        name = item
        if isinstance(item, dict):  # {joint: NAME, label: "limb 1 actuator"}
            unknown = sorted(set(item) - {"joint", "label"})
            if unknown or "joint" not in item:
                raise DescriptionError(sc, f"actuated_joints[{index}]: a mapping needs 'joint' and may have 'label'; "
                                           f"got keys {sorted(item)}")
            name = item["joint"]
            if "label" in item:
                labels[str(name)] = _label(sc, item["label"], f"actuated_joints[{index}].label")
        joint = need_joint(name, "actuated_joints")
        if not joint.is_moving:
            raise DescriptionError(sc, f"actuated_joints: joint {name!r} is fixed in {urdf_path.name}; an actuated joint must move")
        if name in actuated:
            raise DescriptionError(sc, f"actuated_joints: joint {name!r} is listed twice")
        actuated.append(name)
    f = len(actuated)
    if not 2 <= f <= 6:
        raise DescriptionError(sc, f"actuated_joints: {f} actuated joints; lower-mobility PKMs here have 2 <= f <= 6")
    armature = {}
    for name, value in _mapping(sc, data.get("armature"), "armature").items():
        if name not in actuated:
            raise DescriptionError(sc, f"armature: joint {name!r} is not an actuated joint")
        value = float(_vector(sc, [value], 1, f"armature: joint {name!r}")[0])
        if value < 0.0:
            raise DescriptionError(sc, f"armature: joint {name!r}: {value} must be a non-negative number [kg or kg m^2]")
        armature[name] = value

    # --- closures ---------------------------------------------------------------------------
    closures: dict[str, Closure] = {}
    for index, item in enumerate(_list(sc, data["closures"], "closures")):
        item = _mapping(sc, item, f"closures[{index}]")
        name = str(item.get("name", f"closure{index}"))
        if name in closures:
            raise DescriptionError(sc, f"closure {name!r} is defined twice")
        ctype = item["type"]  # 'point' or 'weld' (the schema)
        frame1 = need_link(item.get("frame1"), f"closure {name!r} frame1")
        frame2 = need_link(item.get("frame2"), f"closure {name!r} frame2")
        if body_of(frame2) != platform_body:
            raise DescriptionError(sc, f"closure {name!r}: frame2 {frame2!r} must be on the platform {platform_link!r}")
        if body_of(frame1) == platform_body:
            raise DescriptionError(sc, f"closure {name!r}: frame1 {frame1!r} is on the platform; it must be on the limb")
        closures[name] = Closure(name=name, type=ctype, frame1=frame1, frame2=frame2)

    # --- limbs ------------------------------------------------------------------------------
    raw_limbs = _list(sc, data["limbs"], "limbs")
    if not raw_limbs:
        raise DescriptionError(sc, "limbs: at least one limb is needed")
    limb_specs = []
    used_closures: set[str] = set()
    for index, item in enumerate(raw_limbs):
        item = _mapping(sc, item, f"limbs[{index}]")
        name = str(item.get("name", f"limb{index + 1}"))
        closure_name = item.get("closure")
        if closure_name is not None:
            if closure_name not in closures:
                raise DescriptionError(sc, f"limb {name!r}: closure {closure_name!r} is not defined under closures")
            if closure_name in used_closures:
                raise DescriptionError(sc, f"limb {name!r}: closure {closure_name!r} already closes another limb")
            used_closures.add(closure_name)
            tip = closures[closure_name].frame1
        else:
            tip = platform_link
        virtual = []
        for vindex, vitem in enumerate(_list(sc, item.get("virtual_joints"), f"limb {name!r} virtual_joints")):
            vitem = _mapping(sc, vitem, f"limb {name!r} virtual_joints[{vindex}]")
            vname = str(vitem.get("name", f"{name}_virtual{vindex + 1}"))
            vtype = vitem["type"]  # 'revolute' or 'prismatic' (the schema)
            vlink = need_link(vitem.get("link"), f"limb {name!r} virtual joint {vname!r} link")
            axis = _unit(sc, vitem.get("axis"), f"limb {name!r} virtual joint {vname!r} axis")
            point = _vector(sc, vitem.get("point_m", [0.0, 0.0, 0.0]), 3, f"limb {name!r} virtual joint {vname!r} point_m")
            if "label" in vitem:
                labels[vname] = _label(sc, vitem["label"], f"limb {name!r} virtual joint {vname!r} label")
            virtual.append(VirtualJoint(name=vname, type=vtype, link=vlink, axis=axis, point_m=point))
        tree = tuple(j.name for j in path_joints(base, tip, joints) if j.is_moving)
        chain_bodies = {base} | {joints[j].child for j in tree}
        for vj in virtual:
            if body_of(vj.link) not in chain_bodies:
                raise DescriptionError(
                    sc, f"limb {name!r} virtual joint {vj.name!r}: link {vj.link!r} is not on this limb's chain; "
                    "its axis must move with a body of the limb it completes")
        cut = 3 if closure_name is not None and closures[closure_name].type == "point" else 0
        limb_specs.append((name, tree, tip, closure_name, cut, tuple(virtual)))
    unused = sorted(set(closures) - used_closures)
    if unused:
        raise DescriptionError(sc, f"closure(s) {unused} close no limb; name each under a limb's 'closure'")
    names = [spec[0] for spec in limb_specs]
    if len(set(names)) != len(names):
        raise DescriptionError(sc, f"limbs: duplicate limb names in {names}")
    tree_limbs = [spec[0] for spec in limb_specs if spec[3] is None]
    if len(tree_limbs) != 1:
        raise DescriptionError(
            sc, f"exactly one limb must reach the platform through the tree (no 'closure'); found {tree_limbs or 'none'}"
        )
    vnames = [vj.name for spec in limb_specs for vj in spec[5]]
    if len(set(vnames)) != len(vnames):
        raise DescriptionError(sc, f"virtual joint names must be unique, got {vnames}")
    for name, tree, tip, closure_name, cut, virtual in limb_specs:
        count = len(tree) + cut + len(virtual)
        if count != 6:
            raise DescriptionError(
                sc,
                f"limb {name!r} has {len(tree)} tree joints + {cut} cut-joint axes + {len(virtual)} virtual joints "
                f"= {count}; the virtual joints must complete each limb to six joints",
            )
    n_virtual = len(vnames)
    if f + n_virtual != 6:
        raise DescriptionError(
            sc, f"{f} actuated joints + {n_virtual} virtual joints = {f + n_virtual}; they must number six (f + (6 - f))"
        )
    for name in actuated:
        owners = [spec[0] for spec in limb_specs if name in spec[1]]
        if len(owners) != 1:
            raise DescriptionError(sc, f"actuated joint {name!r} lies on {len(owners)} limbs' chains {owners}; it must lie on exactly one")

    # --- bodies and their owning limb -------------------------------------------------------
    owners_given = {str(k): str(v) for k, v in _mapping(sc, data.get("body_owners"), "body_owners").items()}
    for link_name, limb_name in owners_given.items():
        need_link(link_name, "body_owners")
        if limb_name not in names:
            raise DescriptionError(sc, f"body_owners: {link_name!r} -> {limb_name!r} is not a limb")
    limb_bodies: dict[str, list[str]] = {name: [] for name in names}
    path_bodies = {spec[0]: {joints[j].child for j in spec[1]} for spec in limb_specs}
    for link_name, link in links.items():
        if link.inertial is None or link.inertial.is_massless:
            continue
        body = body_of(link_name)
        if body == base or body == platform_body:
            continue
        carriers = [n for n in names if body in path_bodies[n]]
        if not carriers:
            raise DescriptionError(
                sc, f"massive link {link_name!r} lies on no limb's chain from the base to the platform (a link hanging from the platform or a dead end)"
            )
        if len(carriers) > 1:
            owner = owners_given.get(link_name) or owners_given.get(body)
            if owner is None:
                raise DescriptionError(
                    sc, f"massive link {link_name!r} lies on limbs {carriers}; name its owner under body_owners (docs/method.md: each body belongs to one limb)"
                )
            if owner not in carriers:
                raise DescriptionError(sc, f"body_owners: {link_name!r} is not on limb {owner!r}'s chain (it is on {carriers})")
        else:
            owner = carriers[0]
        limb_bodies[owner].append(link_name)
    limbs = tuple(
        Limb(name=name, tree_joints=tree, tip_link=tip, closure=closure_name, cut_joint_count=cut,
             virtual_joints=virtual, bodies=tuple(limb_bodies[name]))
        for name, tree, tip, closure_name, cut, virtual in limb_specs
    )

    # --- task coordinates -------------------------------------------------------------------
    tasks = []
    for index, item in enumerate(_list(sc, data["task_coordinates"], "task_coordinates")):
        item = _mapping(sc, item, f"task_coordinates[{index}]")
        tname = str(item.get("name", f"x{index + 1}"))
        frame = need_link(item.get("frame", reference_frame), f"task coordinate {tname!r} frame")
        if body_of(frame) != platform_body:
            raise DescriptionError(sc, f"task coordinate {tname!r}: frame {frame!r} is not on the platform")
        tasks.append(_task_coordinate(sc, item, tname, frame))
    if len(tasks) != f:
        raise DescriptionError(sc, f"{len(tasks)} task coordinates for {f} actuated joints; they must be equal in number")

    gravity = _vector(sc, data.get("gravity_m_s2", [0.0, 0.0, -9.81]), 3, "gravity_m_s2")
    s_joint_bodies = tuple(need_link(n, "s_joint_bodies") for n in _list(sc, data.get("s_joint_bodies"), "s_joint_bodies"))

    # --- home configuration -----------------------------------------------------------------
    order = tuple(j.name for j in depth_first_joints(base, joints) if j.is_moving)
    home_raw = _mapping(sc, data["home"], "home")
    for name in home_raw:
        joint = need_joint(name, "home")
        if not joint.is_moving:
            raise DescriptionError(sc, f"home: joint {name!r} is fixed")
    missing = [name for name in order if name not in home_raw]
    if missing:
        raise DescriptionError(sc, f"home: no position for moving joint(s) {missing}")
    home = {name: float(_vector(sc, [home_raw[name]], 1, f"home.{name}")[0]) for name in order}
    placements = link_placements(base, joints, home)
    for closure in closures.values():
        T1, T2 = placements[closure.frame1], placements[closure.frame2]
        gap = float(np.linalg.norm(T1[:3, 3] - T2[:3, 3]))
        angle = float(np.linalg.norm(rotation_log(T1[:3, :3].T @ T2[:3, :3]))) if closure.type == "weld" else 0.0
        if check_home and (gap > HOME_CLOSURE_TOL or angle > HOME_CLOSURE_TOL):
            raise DescriptionError(
                sc,
                f"home configuration does not close closure {closure.name!r}: frames {closure.frame1!r} and "
                f"{closure.frame2!r} are {gap:.3e} m apart" + (f" and {angle:.3e} rad apart" if closure.type == "weld" else "")
                + " (after editing the geometry, `pkm-dyn assemble SPEC --write` re-assembles it)",
            )

    trajectory = _mapping(sc, data.get("trajectory"), "trajectory")
    if trajectory:
        from ..trajectory import trajectory_from_spec

        try:
            # a file trajectory is read (and its derivatives fitted) here, so a bad file fails at load
            trajectory_from_spec(trajectory, f, base_dir=sidecar_path.parent, names=[t.name for t in tasks])
        except PkmDynError as err:
            raise DescriptionError(sc, f"trajectory: {err}") from err
        count = trajectory.get("samples", 2)
        if isinstance(count, bool) or not isinstance(count, int) or count < 2:
            raise DescriptionError(sc, f"trajectory: samples {count!r} must be a whole number >= 2")
    notes_raw = _list(sc, data.get("notes"), "notes")
    for index, note in enumerate(notes_raw):
        if not isinstance(note, str):
            raise DescriptionError(sc, f"notes[{index}] is a {type(note).__name__}, not text (quote a note that contains ': ')")
    notes = tuple(notes_raw)

    # --- external loads and transmissions (pkm_dyn.description.loads) ----------------------
    def on_platform(name: Any, what: str) -> None:
        need_link(name, what)
        if body_of(name) != platform_body:
            raise DescriptionError(sc, f"{what}: frame {name!r} is not rigidly attached to the platform {platform_link!r}")

    loads = ExternalLoads(
        payload=parse_payload(sc, data["payload"], on_platform) if data.get("payload") is not None else None,
        process_wrench=(parse_process_wrench(sc, data["process_wrench"], sidecar_path.parent, on_platform)
                        if data.get("process_wrench") is not None else None),
    )
    transmission = parse_transmissions(sc, data.get("transmission") or {}, tuple(actuated),
                                       {name: joints[name].type for name in actuated})
    return Description(
        name=str(data.get("name") or robot_name or sidecar_path.stem),
        urdf_path=uf,
        sidecar_path=sc,
        base_link=base,
        links=dict(links),
        joints=dict(joints),
        joint_order=order,
        platform_link=platform_link,
        reference_frame=reference_frame,
        actuated_joints=tuple(actuated),
        labels=labels,
        armature=armature,
        closures=closures,
        limbs=limbs,
        task_coordinates=tuple(tasks),
        gravity_m_s2=gravity,
        home=home,
        s_joint_bodies=s_joint_bodies,
        trajectory=trajectory,
        notes=notes,
        loads=loads,
        transmission=transmission,
        urdf_text=text,
    )


__all__ = ["load_description", "resolve_spec", "HOME_CLOSURE_TOL", "Link"]
