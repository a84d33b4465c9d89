"""A 3D skeleton of a mechanism: its limbs, closures and platform drawn from the link
placements of the description loader (:func:`pkm_dyn.description.link_placements`), at home or
at any joint positions (a result's, :func:`joint_positions`), so that a swapped-in URDF can be
seen assembled.

Drawn in K [m]: each limb as a polyline through the origins of its tree joints' child frames,
from the base; the platform as the polygon of its closure points, A as a star; each closure's two
frames, joined by a red dashed line labelled with the gap [mm] when they do not coincide (an
open loop). Uses ``matplotlib.figure.Figure`` only (no pyplot state), like :mod:`.plots`.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from pkm_dyn.description import Description, link_placements

#: A closure whose frame origins are farther apart than this is drawn as open [m]; the
#: assembly's Newton tolerance is 1e-12 m, a visible gap is millimetres.
GAP_SHOWN_M = 1e-6
LIMB_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")


def joint_positions(result, index: int) -> dict[str, float]:
    """Joint positions [rad or m] by joint name at sample ``index`` of a result with ``q_names``
    and ``q`` (the Pinocchio model's result: one coordinate per 1-DOF joint)."""
    q = np.asarray(result.q)
    if not -q.shape[0] <= index < q.shape[0]:
        raise IndexError(f"sample {index} is outside the result's {q.shape[0]} samples")
    return {name: float(value) for name, value in zip(result.q_names, q[index])}


def closure_gaps_m(description: Description, q: Mapping[str, float] | None = None) -> dict[str, float]:
    """Distance between each closure's two frame origins [m] at ``q`` (default home)."""
    placements = link_placements(description.base_link, description.joints, description.home if q is None else q)
    return {name: float(np.linalg.norm(placements[c.frame1][:3, 3] - placements[c.frame2][:3, 3]))
            for name, c in description.closures.items()}


def draw_skeleton(ax, description: Description, q: Mapping[str, float] | None = None, *, legend: bool = True) -> dict[str, float]:
    """Draw the skeleton on a 3D axes ``ax`` at joint positions ``q`` (default home); returns the
    closure gaps [m] by closure name."""
    q = description.home if q is None else q
    placements = link_placements(description.base_link, description.joints, q)
    origin = {link: T[:3, 3] for link, T in placements.items()}
    ax.scatter(*origin[description.base_link], color="k", marker="s", s=30, label="base (origin of K)")
    for k, limb in enumerate(description.limbs):
        points = [origin[description.base_link]] + [origin[description.joints[j].child] for j in limb.tree_joints]
        if limb.closure is not None:
            points.append(origin[description.closures[limb.closure].frame1])
        xyz = np.array(points)
        color = LIMB_COLORS[k % len(LIMB_COLORS)]
        ax.plot(xyz[:, 0], xyz[:, 1], xyz[:, 2], color=color, lw=2.0, marker="o", ms=3, label=limb.name)
    # the platform: its closure points (platform side) and A, as one closed polygon
    corners = [origin[c.frame2] for c in description.closures.values()]
    if len(corners) < 2:
        corners.append(origin[description.reference_frame])
    polygon = np.array(corners + corners[:1])
    ax.plot(polygon[:, 0], polygon[:, 1], polygon[:, 2], color="0.3", lw=1.2)
    ax.scatter(*origin[description.reference_frame], color="tab:red", marker="*", s=60, label="A (reference point)")
    gaps = {}
    for name, closure in description.closures.items():
        a, b = origin[closure.frame1], origin[closure.frame2]
        gap = float(np.linalg.norm(a - b))
        gaps[name] = gap
        if gap > GAP_SHOWN_M:
            ax.plot(*np.array([a, b]).T, color="red", ls="--", lw=1.5)
            mid = 0.5 * (a + b)
            ax.text(*mid, f"{name} open: gap {1e3 * gap:.3g} mm", color="red", fontsize=8)
        else:
            ax.scatter(*b, color="0.3", marker="o", s=18)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    everything = np.array(list(origin.values()))
    centre = 0.5 * (everything.max(axis=0) + everything.min(axis=0))
    half = 0.55 * float(np.max(everything.max(axis=0) - everything.min(axis=0))) or 0.5
    ax.set_xlim(centre[0] - half, centre[0] + half)  # equal scales: lengths look like lengths
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    if description.gravity_m_s2[2] > 0.0:
        ax.invert_zaxis()  # gravity along +z (a robot hanging from its base): drawn downward
    if legend:
        ax.legend(fontsize=7, loc="upper left")
    return gaps


def plot_skeleton(description: Description, configurations: Mapping[str, Mapping[str, float]] | None = None) -> Figure:
    """One 3D panel per configuration (title -> joint positions; default ``{"home": home}``).
    The suptitle says whether every loop is closed."""
    configurations = {"home": description.home} if configurations is None else dict(configurations)
    count = len(configurations)
    fig = Figure(figsize=(6.0 * count, 6.0), layout="constrained")
    worst = 0.0
    for k, (title, q) in enumerate(configurations.items()):
        ax = fig.add_subplot(1, count, k + 1, projection="3d")
        gaps = draw_skeleton(ax, description, q, legend=k == 0)
        worst = max([worst, *gaps.values()])
        ax.set_title(title, fontsize=9)
        ax.set_box_aspect(None, zoom=0.85)  # room for the z label
    state = "every loop closed" if worst <= GAP_SHOWN_M else f"OPEN loops: largest gap {1e3 * worst:.3g} mm"
    fig.suptitle(f"{description.name}\nskeleton in K [m]: {state}", fontsize=11)
    return fig
