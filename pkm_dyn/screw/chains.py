r"""A :class:`~pkm_dyn.description.Description` compiled into the arrays the screw solver needs.

What is compiled (docs/method.md, "Kinematics"):

* the URDF spanning tree as index arrays for batched forward kinematics (:mod:`.position`);
* each limb's chain of six joints, base first: its ``tree_joints`` (the moving URDF joints on its
  tree path), then for a ``point`` closure the cut S joint as three revolutes through the closure
  point with the base axes x, y, z of K (concurrent and independent), then the sidecar's virtual
  joints (axes fixed in their link, evaluated at the current configuration);
* every massive link as a *body* of the dynamics (Eqs. 6-10): owned by one limb and moved by the
  first ``j_a`` joints of that limb's chain, where ``j_a`` counts the chain joints between the
  base and the link's moving body (links fixed to a moving link share its motion), or owned by
  the platform (``Description.platform_link`` and links fixed to it), moved by ``T_p``.

Nothing here is specific to a mechanism: the TriMule is data.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..description import Description, depth_first_joints
from .algebra import skew
from .task import POSITION, TaskRows, compile_tasks

ChainKind = Literal["tree", "cut", "virtual"]

#: Owner index of the platform's bodies (moved by ``T_p``, Eq. 5).
PLATFORM = -1


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class ChainJoint:
    """One of a limb's six joints (docs/method.md: ``J_i = [$1 ... $6]``).

    Attributes:
        name: URDF joint name (tree), ``<closure>_S<x|y|z>`` (cut), or the virtual joint's name.
        kind: ``tree``, ``cut`` or ``virtual``.
        type: ``revolute`` or ``prismatic`` (``continuous`` counts as revolute).
        link: index of the link whose placement carries the axis and point.
        axis_local: unit axis in that link's frame, or in K when ``axis_in_base`` (cut joints).
        point_local: a point of the axis in that link's frame [m].
        axis_in_base: the axis is fixed in K's axes (the cut S joint's x, y, z).
        tree_index: index in ``Description.joint_order`` of a tree joint, else -1.
    """

    name: str
    kind: ChainKind
    type: Literal["revolute", "prismatic"]
    link: int
    axis_local: np.ndarray
    point_local: np.ndarray
    axis_in_base: bool
    tree_index: int


@dataclass(frozen=True)
class LimbChain:
    """A limb's chain of six joints and the facts the solver needs about it."""

    name: str
    joints: tuple[ChainJoint, ...]
    #: number of real joints (tree + cut): they are ``joints[:real_count]``, the virtual joints
    #: ``joints[real_count:]``
    real_count: int
    #: does the chain hold an actuated joint (docs/method.md: an *active* limb)
    active: bool
    #: does the limb reach the platform through the tree (no closure)
    reaches_platform: bool


@dataclass(frozen=True)
class Body:
    """A massive link in the dynamics (Eqs. 6-7).

    Attributes:
        link: link name; ``link_index`` its index in :attr:`ScrewModel.link_names`.
        owner: index of the owning limb, or :data:`PLATFORM`.
        joint_count: ``j_a``, the number of its owner's chain joints that move it (6 for the
            platform).
        mass_kg, com_m, inertia_com_kg_m2: the link's :class:`~pkm_dyn.description.Inertial`
            (centre of mass in the link frame [m], inertia about it in link axes [kg m^2]).
        s_joint_body: the description lists it among ``s_joint_bodies``.
        active_limb: its owner is an active limb.
    """

    link: str
    link_index: int
    owner: int
    joint_count: int
    mass_kg: float
    com_m: np.ndarray
    inertia_com_kg_m2: np.ndarray
    s_joint_body: bool
    active_limb: bool


@dataclass(frozen=True)
class TreeLevel:
    """The links at one depth of the spanning tree, for batched forward kinematics
    (:func:`.position.link_placements`): all of them are placed by one batched product from
    their parents' placements.

    Attributes:
        links, parents: link indices at this depth and of their parents.
        revolute, prismatic: positions within ``links`` of the children of revolute
            (continuous) and prismatic joints; ``revolute_joints`` / ``prismatic_joints`` their
            joint indices in ``joint_order``.
        origin_R (k, 3, 3), origin_p (k, 3): the parent joints' URDF origins.
        axis_cross, axis_cross2 (r, 3, 3): ``R_origin [s x]`` and ``R_origin [s x]^2`` of the
            revolute links (Rodrigues); prismatic_axis (s, 3): the prismatic axes in the child frame.
        rotated, plain: positions within ``links`` of the other (fixed or prismatic) links whose
            origin rotation is not / is exactly the identity (``R = R_parent`` for the latter).
    """

    links: np.ndarray
    parents: np.ndarray
    revolute: np.ndarray
    revolute_joints: np.ndarray
    prismatic: np.ndarray
    prismatic_joints: np.ndarray
    origin_R: np.ndarray
    origin_p: np.ndarray
    axis_cross: np.ndarray
    axis_cross2: np.ndarray
    prismatic_axis: np.ndarray
    rotated: np.ndarray
    plain: np.ndarray
    #: the components (0, 1, 2) in which some origin offset of this level is non-zero
    offset_components: tuple[int, ...] = ()
    #: this level's revolute links in the model-wide revolute stack (:class:`RevoluteStack`)
    revolute_slice: slice = field(default_factory=lambda: slice(0, 0))


@dataclass(frozen=True)
class RevoluteStack:
    """Every revolute link of the tree, level by level (``TreeLevel.revolute_slice``): joint
    indices (r,) and ``R_origin``, ``R_origin [s x]``, ``R_origin [s x]^2`` (r, 3, 3), so that
    all local rotations ``R_origin R_axis(q)`` (Rodrigues) come from one batched expression."""

    joints: np.ndarray
    origin_R: np.ndarray
    axis_cross: np.ndarray
    axis_cross2: np.ndarray


def tree_levels(link_parent: np.ndarray, link_joint: np.ndarray, joint_is_prismatic: np.ndarray,
                origin_R: np.ndarray, origin_p: np.ndarray, axis_local: np.ndarray, axis_cross: np.ndarray,
                axis_cross2: np.ndarray) -> tuple[TreeLevel, ...]:
    """The tree's links grouped by depth (base excluded), parents before children."""
    depth = np.zeros(len(link_parent), dtype=int)
    for k in range(1, len(link_parent)):
        depth[k] = depth[link_parent[k]] + 1
    levels = []
    for d in range(1, int(depth.max(initial=0)) + 1):
        links = np.flatnonzero(depth == d)
        joints = link_joint[links]
        moving = joints >= 0
        revolute = np.flatnonzero(moving & ~joint_is_prismatic[np.maximum(joints, 0)])
        prismatic = np.flatnonzero(moving & joint_is_prismatic[np.maximum(joints, 0)])
        other = np.setdiff1d(np.arange(len(links)), revolute)
        identity = np.array([np.array_equal(origin_R[links[k]], np.eye(3)) for k in other], dtype=bool)
        start = sum(len(level.revolute) for level in levels)
        levels.append(TreeLevel(
            links=_frozen(links), parents=_frozen(link_parent[links]), revolute=_frozen(revolute),
            revolute_joints=_frozen(joints[revolute]), prismatic=_frozen(prismatic),
            prismatic_joints=_frozen(joints[prismatic]), origin_R=_frozen(origin_R[links]),
            origin_p=_frozen(origin_p[links]), axis_cross=_frozen(axis_cross[links[revolute]]),
            axis_cross2=_frozen(axis_cross2[links[revolute]]), prismatic_axis=_frozen(axis_local[links[prismatic]]),
            rotated=_frozen(other[~identity]), plain=_frozen(other[identity]),
            offset_components=tuple(c for c in range(3) if origin_p[links, c].any()),
            revolute_slice=slice(start, start + len(revolute)),
        ))
    return tuple(levels)


#: One link of :func:`link_steps`: (link, parent, origin offset (3,), kind, joint, origin rotation
#: (9,), ``R_origin [s x]`` (9,), ``R_origin [s x]^2`` (9,), prismatic joint or -1, prismatic axis
#: (3,), zeros without one), every entry a Python int, float or tuple of floats (row-major 3x3 matrices).
LinkStep = tuple[int, int, tuple[float, ...], int, int, tuple[float, ...], tuple[float, ...], tuple[float, ...], int,
                 tuple[float, ...]]
#: ``LinkStep`` kinds: the link's rotation is its parent's (identity origin rotation, no revolute
#: joint), its parent's times the origin rotation, or that times the revolute joint's rotation.
STEP_PLAIN, STEP_ROTATED, STEP_REVOLUTE = 0, 1, 2


def link_steps(levels: tuple[TreeLevel, ...], revolutes: RevoluteStack) -> tuple[LinkStep, ...]:
    """The tree's links as Python scalars, level by level (parents first), for the one-sample
    forward kinematics of the sequential pass (:func:`.position.link_placements_one`): the same
    terms :func:`.position.link_placements` takes from the levels' arrays."""
    steps = []
    for level in levels:
        revolute = {int(k): level.revolute_slice.start + r for r, k in enumerate(level.revolute)}
        prismatic = {int(k): r for r, k in enumerate(level.prismatic)}
        rotated = {int(k) for k in level.rotated}
        for k, link in enumerate(level.links):
            origin, joint, ax, ax2 = (), -1, (), ()
            if k in revolute:
                r = revolute[k]
                kind, joint = STEP_REVOLUTE, int(revolutes.joints[r])
                origin = tuple(revolutes.origin_R[r].ravel().tolist())
                ax, ax2 = tuple(revolutes.axis_cross[r].ravel().tolist()), tuple(revolutes.axis_cross2[r].ravel().tolist())
            elif k in rotated:
                kind, origin = STEP_ROTATED, tuple(level.origin_R[k].ravel().tolist())
            else:
                kind = STEP_PLAIN
            slide, axis = -1, (0.0, 0.0, 0.0)
            if k in prismatic:
                slide = int(level.prismatic_joints[prismatic[k]])
                axis = tuple(level.prismatic_axis[prismatic[k]].tolist())
            offset = tuple(float(level.origin_p[k, c]) if c in level.offset_components else 0.0 for c in range(3))
            steps.append((int(link), int(level.parents[k]), offset, kind, joint, origin, ax, ax2, slide, axis))
    return tuple(steps)


def revolute_stack(levels: tuple[TreeLevel, ...]) -> RevoluteStack:
    """The levels' revolute links stacked in level order (:class:`RevoluteStack`)."""
    def cat(name: str, shape: tuple[int, ...]) -> np.ndarray:
        parts = [getattr(level, name) for level in levels]
        return _frozen(np.concatenate(parts) if parts else np.zeros(shape))

    return RevoluteStack(
        joints=_frozen(np.concatenate([level.revolute_joints for level in levels]).astype(int) if levels
                       else np.zeros(0, dtype=int)),
        origin_R=_frozen(np.concatenate([level.origin_R[level.revolute] for level in levels]) if levels
                         else np.zeros((0, 3, 3))),
        axis_cross=cat("axis_cross", (0, 3, 3)), axis_cross2=cat("axis_cross2", (0, 3, 3)),
    )


@dataclass(frozen=True)
class ResidualRows:
    """Where the position analysis's residual rows come from (:func:`.position.residuals`,
    :func:`.position.residual_jacobian`): per closure its point rows (and a weld's rotation rows),
    then the task rows.

    Attributes:
        row_links: the links whose placement enters a row (closure frames, task frames), unique.
        closure_a, closure_b (c,): positions in ``row_links`` of each closure's frame1 / frame2.
        point_rows (c, 3): row indices of each closure's point residual [m].
        weld (w,): indices of the weld closures; weld_rows (w, 3) their rotation rows [rad].
        task_row_links (f,): positions in ``row_links`` of each task coordinate's frame.
        count: number of rows (closure rows, then the f task rows).
        revolute_mask, prismatic_mask (u, n): 1.0 where a revolute / prismatic joint moves the
            row link, else 0.0.
        joint_child (n,): the child link of each moving joint; joint_axis (n, 3) its axis there.
        pair_link, pair_joint (E,): the (row link position, joint) pairs where the joint moves
            the row link, the only non-zero Jacobian blocks; pair_prismatic (E,) the joint's type.
        closure_cells_a, closure_cells_b (c, n): the pair of (frame1 / frame2 of closure c,
            joint j), or E (a zero block) where the joint does not move the frame; weld_cells_a,
            weld_cells_b (w, n) the same for the weld closures; task_cells (f, n) for the task frames.
        linear_rows (3E, m n): the closure point rows and position task rows of the Jacobian
            (flattened row-major) as a linear map of the pairs' linear blocks (flattened (E, 3)):
            +1 / -1 for a closure's frames, the axis for a position task; zero for the rest.
    """

    row_links: np.ndarray
    closure_a: np.ndarray
    closure_b: np.ndarray
    point_rows: np.ndarray
    weld: np.ndarray
    weld_rows: np.ndarray
    task_row_links: np.ndarray
    count: int
    revolute_mask: np.ndarray
    prismatic_mask: np.ndarray
    joint_child: np.ndarray
    joint_axis: np.ndarray
    pair_link: np.ndarray
    pair_joint: np.ndarray
    pair_prismatic: np.ndarray
    closure_cells_a: np.ndarray
    closure_cells_b: np.ndarray
    weld_cells_a: np.ndarray
    weld_cells_b: np.ndarray
    task_cells: np.ndarray
    linear_rows: np.ndarray
    #: ``row_links[pair_link]``: the link of each pair
    pair_row_link: np.ndarray
    #: any pair's joint prismatic; any task coordinate an angle
    any_prismatic: bool
    angular_tasks: bool


def residual_rows(closures: tuple[tuple[str, int, int, str], ...], task_links: np.ndarray, moved_by: np.ndarray,
                  joint_is_prismatic: np.ndarray, link_joint: np.ndarray, axis_local: np.ndarray,
                  task_kinds: np.ndarray, task_axes: np.ndarray) -> ResidualRows:
    """Compile :class:`ResidualRows` from the tree and the closures and task frames."""
    row_links = sorted({i for _, a, b, _ in closures for i in (a, b)} | {int(k) for k in task_links})
    where = {link: u for u, link in enumerate(row_links)}
    point_rows, weld, weld_rows, row = [], [], [], 0
    for c, (ctype, _, _, _) in enumerate(closures):
        point_rows.append([row, row + 1, row + 2])
        row += 3
        if ctype == "weld":
            weld.append(c)
            weld_rows.append([row, row + 1, row + 2])
            row += 3
    links = np.array(row_links, dtype=int)
    moved = moved_by[links] if links.size else np.zeros((0, moved_by.shape[1]), dtype=bool)
    n = len(joint_is_prismatic)
    joint_child = np.zeros(n, dtype=int)
    for k, j in enumerate(link_joint):
        if j >= 0:
            joint_child[j] = k
    pair_link, pair_joint = np.nonzero(moved)
    E = len(pair_link)
    pair_of = np.full((len(row_links), n), E, dtype=int)
    pair_of[pair_link, pair_joint] = np.arange(E)
    closure_a = [where[a] for _, a, _, _ in closures]
    closure_b = [where[b] for _, _, b, _ in closures]
    task_u = [where[int(k)] for k in task_links]
    m = row + len(task_links)
    linear_rows = np.zeros((E, 3, m, n))
    for c in range(len(closures)):
        for j in range(n):
            for sign, pair in ((1.0, pair_of[closure_a[c], j]), (-1.0, pair_of[closure_b[c], j])):
                if pair < E:
                    for comp in range(3):
                        linear_rows[pair, comp, point_rows[c][comp], j] += sign
    for k, u in enumerate(task_u):
        if task_kinds[k] == POSITION:
            for j in range(n):
                if pair_of[u, j] < E:
                    linear_rows[pair_of[u, j], :, row + k, j] = task_axes[k]
    return ResidualRows(
        row_links=_frozen(links), closure_a=_frozen(np.array([where[a] for _, a, _, _ in closures], dtype=int)),
        closure_b=_frozen(np.array([where[b] for _, _, b, _ in closures], dtype=int)),
        point_rows=_frozen(np.array(point_rows, dtype=int).reshape(-1, 3)), weld=_frozen(np.array(weld, dtype=int)),
        weld_rows=_frozen(np.array(weld_rows, dtype=int).reshape(-1, 3)),
        task_row_links=_frozen(np.array([where[int(k)] for k in task_links], dtype=int)),
        count=row + len(task_links), revolute_mask=_frozen((moved & ~joint_is_prismatic[None, :]).astype(float)),
        prismatic_mask=_frozen((moved & joint_is_prismatic[None, :]).astype(float)),
        joint_child=_frozen(joint_child), joint_axis=_frozen(axis_local[joint_child]),
        pair_link=_frozen(pair_link), pair_joint=_frozen(pair_joint),
        pair_prismatic=_frozen(joint_is_prismatic[pair_joint]),
        closure_cells_a=_frozen(pair_of[closure_a].reshape(-1, n)),
        closure_cells_b=_frozen(pair_of[closure_b].reshape(-1, n)),
        weld_cells_a=_frozen(pair_of[[closure_a[c] for c in weld]].reshape(-1, n)),
        weld_cells_b=_frozen(pair_of[[closure_b[c] for c in weld]].reshape(-1, n)),
        task_cells=_frozen(pair_of[task_u].reshape(-1, n)),
        linear_rows=_frozen(linear_rows.reshape(3 * E, m * n)),
        pair_row_link=_frozen(links[pair_link]), any_prismatic=bool(joint_is_prismatic[pair_joint].any()),
        angular_tasks=bool(np.any(task_kinds != POSITION)),
    )


@dataclass(frozen=True)
class ScrewModel:
    """The description, compiled. Link placements come from :func:`.position.link_placements`.

    Tree arrays (one entry per link, in depth-first order; entry 0 is the base link):
        link_names, link_parent (index, -1 for the base), link_joint (index in ``joint_order``
        of the moving joint whose child the link is, -1 for a fixed joint or the base),
        joint_is_prismatic (per moving joint), origin_R / origin_p (URDF origin of the link's
        parent joint), axis_local (moving joint axis in its child frame), axis_cross /
        axis_cross2 (``R_origin [s x]`` and ``R_origin [s x]^2`` for Rodrigues),
        moved_by[link, joint] (joint is an ancestor of the link).
    """

    description: Description
    joint_names: tuple[str, ...]
    link_names: tuple[str, ...]
    link_parent: np.ndarray
    link_joint: np.ndarray
    joint_is_prismatic: np.ndarray
    origin_R: np.ndarray
    origin_p: np.ndarray
    axis_local: np.ndarray
    axis_cross: np.ndarray
    axis_cross2: np.ndarray
    moved_by: np.ndarray
    reference_link: int
    platform_body_link: int
    #: (type, link index of frame1, link index of frame2, name) for every closure
    closures: tuple[tuple[str, int, int, str], ...]
    #: link index and axis in K of each task coordinate (the axis is zero for an Euler angle)
    task_links: np.ndarray
    task_axes_K: np.ndarray
    #: the task coordinates, compiled (kinds, Euler sequences; :mod:`.task`)
    tasks: TaskRows
    limbs: tuple[LimbChain, ...]
    bodies: tuple[Body, ...]
    #: (limb index, chain index) of each actuated joint, in the order of F_a
    actuated: tuple[tuple[int, int], ...]
    #: (limb index, chain index) of each virtual joint, in the order of F_c
    virtual: tuple[tuple[int, int], ...]
    #: armature per actuated joint, in the order of F_a [kg or kg m^2]
    armature: np.ndarray
    #: the tree by depth, for batched forward kinematics (:func:`tree_levels`)
    levels: tuple[TreeLevel, ...] = ()
    #: the residual rows of the position analysis (:func:`residual_rows`)
    rows: ResidualRows | None = None
    #: every revolute link's Rodrigues terms, stacked (:func:`revolute_stack`)
    revolutes: RevoluteStack | None = None
    #: the links as Python scalars for the one-sample forward kinematics (:func:`link_steps`)
    steps: tuple[LinkStep, ...] = ()

    def link_index(self, name: str) -> int:
        return self.link_names.index(name)

    @property
    def dof(self) -> int:
        return len(self.actuated)


def compile_description(description: Description) -> ScrewModel:
    """Compile ``description`` for the screw solver (see the module docstring)."""
    desc = description
    joint_names = tuple(desc.joint_order)
    joint_pos = {name: k for k, name in enumerate(joint_names)}
    order = depth_first_joints(desc.base_link, desc.joints)
    link_names = [desc.base_link] + [j.child for j in order]
    index = {name: k for k, name in enumerate(link_names)}
    n_links, n_joints = len(link_names), len(joint_names)
    link_parent = np.full(n_links, -1, dtype=int)
    link_joint = np.full(n_links, -1, dtype=int)
    origin_R = np.tile(np.eye(3), (n_links, 1, 1))
    origin_p = np.zeros((n_links, 3))
    axis_local = np.zeros((n_links, 3))
    axis_cross = np.zeros((n_links, 3, 3))
    axis_cross2 = np.zeros((n_links, 3, 3))
    joint_is_prismatic = np.zeros(n_joints, dtype=bool)
    moved_by = np.zeros((n_links, n_joints), dtype=bool)
    for joint in order:
        k = index[joint.child]
        parent = index[joint.parent]
        link_parent[k] = parent
        origin_R[k] = joint.origin[:3, :3]
        origin_p[k] = joint.origin[:3, 3]
        moved_by[k] = moved_by[parent]
        if joint.is_moving:
            j = joint_pos[joint.name]
            link_joint[k] = j
            moved_by[k, j] = True
            joint_is_prismatic[j] = joint.type == "prismatic"
            axis_local[k] = joint.axis
            K = skew(joint.axis)
            axis_cross[k] = origin_R[k] @ K
            axis_cross2[k] = origin_R[k] @ K @ K
    platform_body = desc.body_of(desc.platform_link)

    closures = tuple(
        (c.type, index[c.frame1], index[c.frame2], c.name) for c in desc.closures.values()
    )
    task_links = np.array([index[t.frame] for t in desc.task_coordinates], dtype=int)
    task_axes = np.array([t.axis_K for t in desc.task_coordinates], dtype=float).reshape(-1, 3)
    tasks = compile_tasks(desc, index)

    limbs: list[LimbChain] = []
    actuated_at: dict[str, tuple[int, int]] = {}
    virtual_at: dict[str, tuple[int, int]] = {}
    for li, limb in enumerate(desc.limbs):
        chain: list[ChainJoint] = []
        for name in limb.tree_joints:
            joint = desc.joints[name]
            chain.append(ChainJoint(
                name=name, kind="tree", type="prismatic" if joint.type == "prismatic" else "revolute",
                link=index[joint.child], axis_local=_frozen(joint.axis), point_local=_frozen(np.zeros(3)),
                axis_in_base=False, tree_index=joint_pos[name],
            ))
        if limb.cut_joint_count:
            assert limb.closure is not None
            closure = desc.closures[limb.closure]
            for axis_name, axis in zip("xyz", np.eye(3)):
                chain.append(ChainJoint(
                    name=f"{closure.name}_S{axis_name}", kind="cut", type="revolute", link=index[closure.frame1],
                    axis_local=_frozen(axis), point_local=_frozen(np.zeros(3)), axis_in_base=True, tree_index=-1,
                ))
        real_count = len(chain)
        for vj in limb.virtual_joints:
            chain.append(ChainJoint(
                name=vj.name, kind="virtual", type=vj.type, link=index[vj.link], axis_local=_frozen(vj.axis),
                point_local=_frozen(vj.point_m), axis_in_base=False, tree_index=-1,
            ))
        if len(chain) != 6:
            raise ValueError(f"limb {limb.name!r} has {len(chain)} chain joints, not 6")
        for ci, cj in enumerate(chain):
            if cj.kind == "tree" and cj.name in desc.actuated_joints:
                actuated_at[cj.name] = (li, ci)
            if cj.kind == "virtual":
                virtual_at[cj.name] = (li, ci)
        limbs.append(LimbChain(
            name=limb.name, joints=tuple(chain), real_count=real_count,
            active=any(j in desc.actuated_joints for j in limb.tree_joints), reaches_platform=limb.closure is None,
        ))

    s_bodies = set(desc.s_joint_bodies)
    bodies: list[Body] = []
    for li, limb in enumerate(desc.limbs):
        for link in limb.bodies:
            moving = desc.body_of(link)
            parent_joint = desc.parent_joint_of(moving)
            assert parent_joint is not None
            bodies.append(_body(desc, link, index[link], li, limb.tree_joints.index(parent_joint.name) + 1,
                                link in s_bodies, limbs[li].active))
    for link in desc.massive_links():
        if desc.body_of(link) == platform_body:
            bodies.append(_body(desc, link, index[link], PLATFORM, 6, link in s_bodies, False))
    payload = desc.loads.payload
    if payload is not None:  # one more platform body, placed by its frame (pkm_dyn.description.loads)
        bodies.append(Body(link=f"payload@{payload.frame}", link_index=index[payload.frame], owner=PLATFORM,
                           joint_count=6, mass_kg=float(payload.mass_kg), com_m=payload.com_m,
                           inertia_com_kg_m2=payload.inertia_com_kg_m2, s_joint_body=False, active_limb=False))

    levels = tree_levels(link_parent, link_joint, joint_is_prismatic, origin_R, origin_p, axis_local, axis_cross,
                         axis_cross2)
    revolutes = revolute_stack(levels)
    return ScrewModel(
        description=desc,
        joint_names=joint_names,
        link_names=tuple(link_names),
        link_parent=_frozen(link_parent),
        link_joint=_frozen(link_joint),
        joint_is_prismatic=_frozen(joint_is_prismatic),
        origin_R=_frozen(origin_R),
        origin_p=_frozen(origin_p),
        axis_local=_frozen(axis_local),
        axis_cross=_frozen(axis_cross),
        axis_cross2=_frozen(axis_cross2),
        moved_by=_frozen(moved_by),
        reference_link=index[desc.reference_frame],
        platform_body_link=index[platform_body],
        closures=closures,
        task_links=_frozen(task_links),
        task_axes_K=_frozen(task_axes),
        tasks=tasks,
        limbs=tuple(limbs),
        bodies=tuple(bodies),
        actuated=tuple(actuated_at[name] for name in desc.actuated_joints),
        virtual=tuple(virtual_at[vj.name] for _, vj in desc.virtual_joints),
        armature=_frozen(np.array([desc.armature.get(name, 0.0) for name in desc.actuated_joints], dtype=float)),
        levels=levels, revolutes=revolutes, steps=link_steps(levels, revolutes),
        rows=residual_rows(closures, task_links, moved_by, joint_is_prismatic, link_joint, axis_local, tasks.kinds,
                           tasks.axes),
    )


def _body(desc: Description, link: str, link_index: int, owner: int, joint_count: int, s_joint: bool,
          active: bool) -> Body:
    inertial = desc.links[link].inertial
    assert inertial is not None
    return Body(
        link=link, link_index=link_index, owner=owner, joint_count=joint_count, mass_kg=float(inertial.mass_kg),
        com_m=inertial.com_m, inertia_com_kg_m2=inertial.inertia_com_kg_m2, s_joint_body=s_joint, active_limb=active,
    )

