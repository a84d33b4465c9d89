"""``pkm-dyn init ROBOT.urdf``: a commented sidecar skeleton for a URDF, and the outline of a
URDF's tree that it (and the loader's "no sidecar" message) describes.

The skeleton is valid YAML with a real value wherever the URDF decides it (``urdf``,
``base_link``, ``home`` with every moving joint at mid-limit or 0, unit axes) and a placeholder
string ``<FILL ...>`` wherever a person must choose (the platform, the actuated joints, the
closure frames, virtual joints). The loader refuses a sidecar that still holds a placeholder with
one line naming its key path (:func:`find_placeholder`), before any other check.
"""
from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import DescriptionError
from .model import Joint, Link

#: Every placeholder of a skeleton starts with this.
PLACEHOLDER_PREFIX = "<FILL"
#: The sidecar JSON Schema shipped with the package (editors read it through the header line).
SCHEMA_PATH = Path(__file__).with_name("sidecar.schema.json")
#: Widest limit range whose middle is used as a home position [m or rad]; wider (e.g. the 1e16
#: "unlimited" of sdformat exporters) means no real range, and the home position is 0.
_MID_LIMIT_SPAN = 1e3


@dataclass(frozen=True)
class Branch:
    """A chain of moving joints from the base to a leaf body (one candidate limb)."""

    joints: tuple[str, ...]
    leaf: str
    frames: tuple[str, ...]


@dataclass(frozen=True)
class TreeOutline:
    """What a URDF's tree holds, for people: its moving joints, branches and frames.

    Attributes:
        robot: the ``<robot name>``.
        base: the root link (the ground, frame K).
        link_count, joint_count: all links and joints.
        moving: moving joints depth-first from the base, ``(name, type, parent, child, lower, upper)``.
        branches: one per leaf body (a moving body with no moving joint below it).
    """

    robot: str
    base: str
    link_count: int
    joint_count: int
    moving: tuple[tuple[str, str, str, str, float | None, float | None], ...]
    branches: tuple[Branch, ...]

    def what_it_is(self) -> str:
        """One phrase: 'a serial arm with 6 moving joints', 'a tree with ...'."""
        n = len(self.moving)
        if n == 0:
            return "a rigid assembly with no moving joint"
        if len(self.branches) == 1:
            return f"a serial arm with {n} moving joint{'s' if n > 1 else ''}"
        return f"a tree with {n} moving joints in {len(self.branches)} branches"


def outline(robot: str, links: Mapping[str, Link], joints: Mapping[str, Joint]) -> TreeOutline:
    """The outline of a tree the URDF reader accepted (iterative; no recursion on the tree)."""
    from .tree import depth_first_joints

    children = {j.child for j in joints.values()}
    base = next(name for name in links if name not in children)
    by_child = {j.child: j for j in joints.values()}
    order = depth_first_joints(base, joints)
    body: dict[str, str] = {base: base}
    for joint in order:  # parents come before children depth-first
        body[joint.child] = joint.child if joint.is_moving else body[joint.parent]
    moving = [j for j in order if j.is_moving]
    parents_of_moving = {body[j.parent] for j in moving}
    frames: dict[str, list[str]] = {}
    for link in links:
        if link in body and body[link] != link:
            frames.setdefault(body[link], []).append(link)
    branches = []
    for joint in moving:
        leaf = joint.child
        if leaf in parents_of_moving:
            continue
        path = []
        current = leaf
        while current != base:
            step = by_child[current]
            if step.is_moving:
                path.append(step.name)
            current = step.parent
        branches.append(Branch(joints=tuple(reversed(path)), leaf=leaf, frames=tuple(frames.get(leaf, ()))))
    return TreeOutline(
        robot=robot, base=base, link_count=len(links), joint_count=len(joints),
        moving=tuple((j.name, j.type, j.parent, j.child, j.lower, j.upper) for j in moving),
        branches=tuple(branches),
    )


def find_placeholder(data: Any) -> tuple[str, str] | None:
    """The first ``<FILL ...>`` string in a loaded sidecar, as (key path, value), in file order."""
    stack: list[tuple[str, Any]] = [("", data)]
    seen: set[int] = set()
    while stack:
        path, value = stack.pop()
        if isinstance(value, str):
            if value.lstrip().startswith(PLACEHOLDER_PREFIX):
                return path or "(top level)", value
            continue
        if isinstance(value, (Mapping, list)):
            if id(value) in seen:  # a YAML alias can make a structure refer to itself
                continue
            seen.add(id(value))
        if isinstance(value, Mapping):
            items = [(f"{path}.{key}" if path else str(key), item) for key, item in value.items()]
        elif isinstance(value, list):
            items = [(f"{path}[{index}]", item) for index, item in enumerate(value)]
        else:
            continue
        stack.extend(reversed(items))
    return None


def check_no_placeholder(source: str, data: Any) -> None:
    """Raise a one-line :class:`DescriptionError` if a skeleton placeholder is left in ``data``."""
    found = find_placeholder(data)
    if found is not None:
        path, value = found
        raise DescriptionError(
            source, f"{path}: placeholder {value!r} from `pkm-dyn init` is still there; replace it (the comments above it say with what)")


_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*")
_YAML_WORDS = {"y", "n", "yes", "no", "on", "off", "true", "false", "null", "none"}


def _scalar(name: str) -> str:
    """A name as a YAML scalar: plain when that reads back as the same string, else quoted."""
    if _PLAIN.fullmatch(name) and name.lower() not in _YAML_WORDS:
        return name
    return json.dumps(name)


def _fill(what: str) -> str:
    return json.dumps(f"{PLACEHOLDER_PREFIX}: {what}>")


def _home_value(jtype: str, lower: float | None, upper: float | None) -> float:
    if jtype in ("revolute", "prismatic") and lower is not None and upper is not None and upper - lower <= _MID_LIMIT_SPAN:
        return float(f"{0.5 * (lower + upper):.12g}")  # printed as typed, not 0.9500000000000001
    return 0.0


def _limits_text(jtype: str, lower: float | None, upper: float | None) -> str:
    unit = "m" if jtype == "prismatic" else "rad"
    if lower is None or upper is None:
        return "no limits"
    return f"[{lower:g}, {upper:g}] {unit}"


def _wrap(names: list[str], indent: str, width: int = 96) -> list[str]:
    lines, line = [], indent
    for index, name in enumerate(names):
        piece = name + (", " if index < len(names) - 1 else "")
        if len(line) + len(piece) > width and line.strip():
            lines.append(line.rstrip())
            line = indent
        line += piece
    if line.strip():
        lines.append(line.rstrip())
    return lines


def skeleton_text(urdf_path: Path, sidecar_path: Path, tree: TreeOutline) -> str:
    """The commented sidecar skeleton for ``urdf_path``, to be written at ``sidecar_path``."""
    urdf_ref = Path(os.path.relpath(urdf_path.resolve(), sidecar_path.resolve().parent)).as_posix()
    out: list[str] = [
        f"# yaml-language-server: $schema={SCHEMA_PATH.resolve().as_uri()}",
        f"# Sidecar skeleton for {urdf_path.name}, written by `pkm-dyn init`. Replace every \"<FILL ...>\"",
        "# placeholder (the loader refuses the file while one is left), then run, in this order:",
        f"#   pkm-dyn assemble {sidecar_path.name} --write   # closes the loops from the home below",
        f"#   pkm-dyn describe {sidecar_path.name}           # limbs, bodies, mobility",
        f"#   pkm-dyn validate {sidecar_path.name}           # both solvers (needs a trajectory: block)",
        "# The README's walk-through (\"Describing a new mechanism\") explains each key and choice.",
        "#",
        f"# What {urdf_path.name} holds (robot {tree.robot!r}): {tree.link_count} links, {tree.joint_count} joints,",
        f"# {len(tree.moving)} of them moving; it is {tree.what_it_is()}.",
        f"# Moving joints, depth-first from the base {tree.base!r} (type, parent -> child, limits):",
    ]
    width = max((len(m[0]) for m in tree.moving), default=0)
    for name, jtype, parent, child, lower, upper in tree.moving:
        out.append(f"#   {name:<{width}}  {jtype:<10} {parent} -> {child}, {_limits_text(jtype, lower, upper)}")
    out += [
        "# Branches: chains of moving joints from the base to a leaf body. In a parallel mechanism cut",
        "# open into a tree, one branch carries the platform (its limb needs no closure) and each other",
        "# branch ends at a cut, where a closure joins a frame on its leaf body to a frame on the platform:",
    ]
    for index, branch in enumerate(tree.branches, start=1):
        n = len(branch.joints)
        out.append(f"#   branch {index} ({n} moving joint{'s' if n != 1 else ''}: {', '.join(branch.joints)}) -> body {branch.leaf!r}")
        out += _wrap(list(branch.frames), "#       frames on it: ") if branch.frames else ["#       no frames on it (a closure frame may be the body itself)"]
    ranked = sorted(tree.branches, key=lambda b: -len(b.frames))
    out += ["# Candidate platform links (leaf bodies, most frames first; the platform carries the closures'"]
    out += _wrap([b.leaf for b in ranked], "# frame2 and the reference point A): ")
    cut_frames = [frame for b in tree.branches for frame in (b.frames or (b.leaf,))]
    out += ["# Candidate cut frames (frame1 on a limb's leaf body, frame2 on the platform):"]
    out += _wrap(cut_frames, "#   ")
    out += [
        "",
        f"name: {_scalar(tree.robot)}",
        f"urdf: {_scalar(urdf_ref)}",
        f"base_link: {_scalar(tree.base)}  # the ground, frame K (the URDF root)",
        "platform:",
        f"  link: {_fill('the platform link, one of the candidates above')}",
        f"  reference_frame: {_fill('a frame on the platform whose origin is the point A')}",
        "gravity_m_s2: [0.0, 0.0, -9.81]  # in K [m/s^2]",
        "# The f actuated joints (2 <= f <= 6), in the order of F_a: moving joints listed above.",
        f"actuated_joints: [{_fill('actuated joints')}]",
    ]
    closures = max(len(tree.branches) - 1, 1)
    out += [
        "# One closure per branch that does not carry the platform: type point (a spherical joint cut",
        "# open: the two frame origins coincide) or weld (the two frames coincide).",
        "closures:",
    ]
    for index in range(1, closures + 1):
        out.append(f"  - {{name: S{index}, type: point, frame1: {_fill('frame on the limb')}, "
                   f"frame2: {_fill('frame on the platform')}}}")
    out += [
        "# One limb per branch: each closed limb names its closure; exactly one limb, the branch that",
        "# carries the platform, has none. Virtual joints complete each limb to six joints: a branch of",
        "# n moving joints needs 6 - n - 3 of them with a point closure, 6 - n with a weld or as the",
        "# platform's limb (actuated + virtual joints number six in all). Entries as in the last limb.",
        "limbs:",
    ]
    for index in range(1, closures + 1):
        out += [f"  - name: limb{index}", f"    closure: S{index}", "    virtual_joints: []"]
    out += [
        f"  - name: limb{closures + 1}  # the limb whose tree path reaches the platform: no closure",
        "    virtual_joints:  # axis and point_m [m] in the link's frame; the motions the limb forbids",
        f"      - {{name: {_fill('virtual joint name')}, type: revolute, link: {_fill('a link of this limb')}, "
        "axis: [1.0, 0.0, 0.0], point_m: [0.0, 0.0, 0.0]}",
        "# f task coordinates (one per actuated joint; keep f entries): coordinate = axis . (origin of",
        "# frame in K) [m]; e.g. the position of A. Angles [rad] of the frame: type: rotation with an",
        "# axis, or type: euler with sequence: ZYX and index: 0, 1 or 2 (README, Task coordinates).",
        "task_coordinates:",
    ]
    for name, axis in (("x_A", "[1.0, 0.0, 0.0]"), ("y_A", "[0.0, 1.0, 0.0]"), ("z_A", "[0.0, 0.0, 1.0]")):
        out.append(f"  - {{name: {name}, frame: {_fill('a frame on the platform')}, axis: {axis}}}")
    out += [
        "# Every moving joint at mid-limit (0 without a finite range) [m or rad]: not yet assembled;",
        "# move them near an assembled pose, then `pkm-dyn assemble` closes the loops from here.",
        "home:",
    ]
    for name, jtype, _parent, _child, lower, upper in tree.moving:
        out.append(f"  {_scalar(name)}: {_home_value(jtype, lower, upper)!r}")
    if not tree.moving:
        out[-1] = "home: {}"
    out += ["notes:", "  - \"written by pkm-dyn init; state your modelling assumptions here\"", ""]
    # a name holding a line break (&#10; in XML) must not end a comment line: escape it
    return "\n".join(line.replace("\r", "\\r").replace("\n", "\\n") for line in out)


def write_skeleton(urdf: str | Path, out: str | Path | None = None) -> Path:
    """Read ``urdf`` (a URDF or xacro file) and write its sidecar skeleton at ``out`` (default:
    ``ROBOT.yaml`` beside it, the sidecar the loader finds). Refuses to overwrite a file."""
    from .urdf_reader import read_urdf
    from .xacro import robot_stem, urdf_text

    urdf_path = Path(urdf)
    robot, links, joints = read_urdf(urdf_path, urdf_text(urdf_path))
    target = Path(out) if out is not None else urdf_path.with_name(robot_stem(urdf_path) + ".yaml")
    if target.exists() or target.is_symlink():
        raise DescriptionError(str(target), "already exists; pkm-dyn init never overwrites a file (give --out)")
    if not target.parent.is_dir():
        raise DescriptionError(str(target), f"--out: folder {str(target.parent)!r} does not exist")
    text = skeleton_text(urdf_path, target, outline(robot, links, joints))
    try:
        with open(target, "x", encoding="utf-8") as handle:  # "x": never overwrite, even in a race
            handle.write(text)
    except OSError as err:
        raise DescriptionError(str(target), f"--out: cannot write the skeleton: {err.strerror}") from err
    return target
