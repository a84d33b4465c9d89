"""Human-readable summary of a description (``pkm-dyn describe``) and its Grübler-Kutzbach count."""
from __future__ import annotations

from .model import Description


def grubler_kutzbach_mobility(description: Description) -> int:
    """Spatial Grübler-Kutzbach count M = 6 (n - 1 - g) + sum(f_j).

    Bodies n: the base plus one per moving tree joint (fixed joints merge links). Joints g: the
    moving tree joints (1 DOF each) plus one per closure: a point closure is a spherical joint
    (3 DOF), a weld a rigid connection (0 DOF). The count is blind to special geometry: an
    overconstrained mechanism (the shared-frame TriMule) gets a value below its true mobility.
    """
    n_tree = len(description.joint_order)
    n_closure = len(description.closures)
    closure_dof = sum(3 if c.type == "point" else 0 for c in description.closures.values())
    bodies = 1 + n_tree
    joints = n_tree + n_closure
    return 6 * (bodies - 1 - joints) + n_tree + closure_dof


def describe_text(description: Description, rank_mobility: tuple[int, int, int] | None = None) -> str:
    """The text ``pkm-dyn describe`` prints. ``rank_mobility`` is (rank, rows, nv) of the closure
    Jacobian at home, when available."""
    d = description
    lines = [f"mechanism: {d.name}", f"  URDF:    {d.urdf_path}", f"  sidecar: {d.sidecar_path}",
             f"  base link: {d.base_link}; platform link: {d.platform_link}; reference point A: origin of {d.reference_frame!r}",
             f"  gravity [m/s^2]: {tuple(float(g) for g in d.gravity_m_s2)}", ""]
    lines.append(f"joints ({len(d.joint_order)} moving, depth-first from the base):")
    for name in d.joint_order:
        j = d.joints[name]
        tag = " [actuated]" if name in d.actuated_joints else ""
        lines.append(f"  {name:<18} {j.type:<10} {j.parent} -> {j.child}{tag}  home = {d.home[name]:.6g}")
    lines.append("")
    lines.append(f"actuated joints (f = {d.dof}):")
    for name, unit in zip(d.actuated_joints, d.actuator_units):
        arm = d.armature.get(name)
        extra = f", armature {arm:.6g} {'kg' if unit == 'N' else 'kg m^2'}" if arm else ""
        lines.append(f"  {name} (force in {unit}{extra})")
    lines.append("")
    lines.append(f"closures ({len(d.closures)}):")
    for c in d.closures.values():
        kind = "3D point (cut S joint)" if c.type == "point" else "6D weld"
        lines.append(f"  {c.name}: {kind}, {c.frame1} (limb) == {c.frame2} (platform)")
    lines.append("")
    lines.append(f"limbs ({len(d.limbs)}):")
    for limb in d.limbs:
        closure = f"closed by {limb.closure}" if limb.closure else "reaches the platform through the tree"
        lines.append(f"  {limb.name}: {len(limb.tree_joints)} tree + {limb.cut_joint_count} cut + "
                     f"{len(limb.virtual_joints)} virtual joints; {closure}")
        lines.append(f"    chain: {' -> '.join(limb.tree_joints) or '(none)'}"
                     + (f" -> S({limb.closure})" if limb.cut_joint_count else ""))
        lines.append(f"    bodies: {', '.join(limb.bodies) or '(none)'}")
    lines.append("")
    lines.append(f"virtual joints ({len(d.virtual_joints)} = 6 - f):")
    for k, (limb_name, vj) in enumerate(d.virtual_joints):
        where = f" through {tuple(float(p) for p in vj.point_m)}" if vj.type == "revolute" else ""
        lines.append(f"  F_c{k + 1} {vj.name} [{vj.unit}]: {vj.type} on {limb_name}, axis {tuple(float(a) for a in vj.axis)}"
                     f"{where} in {vj.link!r}")
    lines.append("")
    lines.append("bodies:")
    massless = []
    for name, link in d.links.items():
        if link.inertial is None or link.inertial.is_massless:
            massless.append(name)
            continue
        owner = next((limb.name for limb in d.limbs if name in limb.bodies), None)
        where = "platform" if d.body_of(name) == d.body_of(d.platform_link) else (owner or "base")
        lines.append(f"  {name:<18} {link.inertial.mass_kg:10.3f} kg  ({where})")
    lines.append(f"  total moving mass: {d.total_moving_mass_kg():.3f} kg")
    lines.append(f"  massless links (frames): {', '.join(massless)}")
    lines.append("")
    gk = grubler_kutzbach_mobility(d)
    lines.append("mobility:")
    lines.append(f"  Gruebler-Kutzbach count: {gk}")
    if rank_mobility is not None:
        rank, rows, nv = rank_mobility
        lines.append(f"  closure Jacobian at home: rank {rank} of {rows} rows, {nv} tree velocities -> mobility {nv - rank}")
        if nv - rank != gk:
            lines.append(f"  (the counts differ: {rows - rank} closure row(s) are redundant, the mechanism is overconstrained)")
    lines.append(f"  actuated joints: {d.dof}")
    loads = d.loads
    if not loads.is_empty or d.transmission:
        lines.append("")
        lines.append("external loads and transmissions (docs/joint_reactions.md):")
        if loads.payload is not None:
            p = loads.payload
            lines.append(f"  payload: {p.mass_kg:g} kg on {p.frame!r}, centre of mass {tuple(float(c) for c in p.com_m)} m")
        if loads.process_wrench is not None:
            w = loads.process_wrench
            value = (f"force {tuple(float(v) for v in w.wrench[:3])} N, moment {tuple(float(v) for v in w.wrench[3:])} N m"
                     if w.time_s is None else f"a time series of {len(w.time_s)} rows from {w.source}")
            lines.append(f"  process wrench on the platform at {w.frame!r} ({w.expressed_in} axes): {value}")
        for name, t in d.transmission.items():
            what = f"lead screw {t.lead_m_per_rev:g} m/rev" if t.kind == "screw" else f"gear ratio {t.gear_ratio:g}"
            lines.append(f"  transmission {name}: {what}, rotor {t.rotor_inertia_kg_m2:g} kg m^2")
    if d.notes:
        lines.append("")
        lines.append("assumptions:")
        lines.extend(f"  - {n}" for n in d.notes)
    return "\n".join(lines)
