r"""Joint reactions of the screw method, from its own kinematics only (``docs/joint_reactions.md``).

1. Each limb's wrench on the platform from the limb's joint-space balance (virtual power of the
   limb alone, an open chain from the base, for virtual rates ``dtheta`` of its six joints):
   ``tau_i . dtheta + sum_b wrench_b . (B_b dtheta) - w_i . (J_i dtheta) = 0``, so

       w_i = J_i^-T (tau_i + sum_b B_b^T wrench_b),   B_b = Ad_b J_i[:, :j_a] (Eq. 5 without G W^-T A),

   with ``tau_i`` the known generalised forces of the limb's joints (F_a of an actuated joint
   less its armature term, F_c of a virtual joint, zero for passive and cut joints) and
   ``wrench_b`` each owned body's inertial plus gravity wrench (Eqs. 6-7) in its frame ``K^L``.
   ``w_i`` is about A in K' [N, N m].
2. Body by body down the limb: the reaction of chain joint k (parent on child) balances every
   body distal to it and the platform's push back ``-w_i``:
   ``R_k = w_i - sum_{b owned, j_a > k} Ad_b^T wrench_b``. A tree joint on several limbs'
   chains (a shared body, ``body_owners``) carries the sum of their chains' reactions. The last
   real joint of a limb (its S joint, weld or the platform's parent joint) carries ``w_i``: the
   virtual joints between it and the platform are massless.
3. Moved to the joint's origin ``o``: ``m_o = m_A + (A - o) x f``, components in K and in the
   child link's frame.

Redundant closures (statically indeterminate loads): where a tree joint is shared by several
limbs' chains, the method's choice is that each limb's share of that joint's generalised force
is its own (zero for a passive joint); only their sum is physical. The self-equilibrated
alternatives are the null space of ``sum_i J_i^-T dtau_i`` over the free shares and the
constraint intensities; a reaction or F_c component that moves along it depends on the
modelling choice and is flagged.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..description.reaction_joints import reaction_joints
from ..joint_reactions import JointReactions
from .algebra import cross, rows_times, skew
from .chains import PLATFORM, Body, ScrewModel
from .kinematics import Configuration

#: A unit self-equilibrated load (null-space vector of unit 2-norm, N and N m entries alike)
#: that changes a reaction or an F_c component by more than this [N, N m per unit] marks it
#: indeterminate. Genuine dependences are lever arms of order 0.1-1 m times unit loads; round-off
#: of the 6x6 solves gives ~1e-15.
INDETERMINATE_TOL = 1e-6


@dataclass(frozen=True)
class BodyLoad:
    """A kept body of the dynamics with its inertial plus gravity wrench in ``K^L`` (N, 6) and
    the same wrench about A in K', ``Ad_b^T wrench_L`` (N, 6) [N, N m]."""

    body: Body
    wrench_A: np.ndarray
    wrench_L: np.ndarray


def _mv(matrix: np.ndarray, vector: np.ndarray) -> np.ndarray:
    return (matrix @ vector[..., None])[..., 0]


def _to_A(load: BodyLoad) -> np.ndarray:
    """The body's wrench about A in K': ``Ad^T wrench_L`` (N, 6)."""
    return load.wrench_A


def body_joint_loads(model: ScrewModel, config: Configuration, loads: list[BodyLoad]) -> np.ndarray:
    """``sum_b B_b^T wrench_b`` per limb (N, limbs, 6): the owned bodies' wrenches on the limb's
    joints, ``B_b^T wrench_L = J_i[:, :j_a]^T (Ad_b^T wrench_L)`` (step 1)."""
    n = config.W.shape[0]
    out = np.zeros((n, len(model.limbs), 6))
    for li, _ in enumerate(model.limbs):
        owned = [load for load in loads if load.body.owner == li]
        if not owned:
            continue
        wrenches = np.stack([load.wrench_A for load in owned], axis=1)  # (N, b, 6)
        mask = (np.arange(6)[None, :] < np.array([load.body.joint_count for load in owned])[:, None])
        out[:, li] = ((wrenches @ config.J_all[:, li]) * mask).sum(axis=1)
    return out


def limb_wrenches(model: ScrewModel, config: Configuration, joint_forces: np.ndarray,
                  loads: list[BodyLoad], body_loads: np.ndarray | None = None) -> list[np.ndarray]:
    """``w_i`` (N, 6) per limb: the wrench limb i applies on the platform, about A in K' [N, N m],
    from ``joint_forces`` (N, 6) = (F_a less armature; F_c) (step 1 of the module docstring);
    ``body_loads``: :func:`body_joint_loads` when already computed."""
    tau = np.array(body_joint_loads(model, config, loads) if body_loads is None else body_loads)
    for k, (limb_index, chain_index) in enumerate(model.actuated + model.virtual):
        tau[:, limb_index, chain_index] += joint_forces[:, k]
    w = (np.swapaxes(config.J_inv_all, -1, -2) @ tau[..., None])[..., 0]  # J_i^-T tau_i
    return [w[:, li] for li in range(len(model.limbs))]


def _self_stress(model: ScrewModel, config: Configuration) -> tuple[list[np.ndarray], np.ndarray] | None:
    """Null space of the platform balance over the free shares of shared joints and F: per limb
    the change of ``w_i`` (N, k, 6) along each unit null vector, and the change of F (N, k, 6);
    None when no tree joint is shared."""
    shared: dict[int, list[tuple[int, int]]] = {}
    for li, limb in enumerate(model.limbs):
        for ci, cj in enumerate(limb.joints):
            if cj.kind == "tree":
                shared.setdefault(cj.tree_index, []).append((li, ci))
    shares = [where for where in shared.values() if len(where) > 1]
    if not shares:
        return None
    n = config.W.shape[0]
    JinvT = [np.swapaxes(Ji_inv, -1, -2) for Ji_inv in config.jacobian_inverses]
    columns: list[list[tuple[int, int, float]]] = [[(li, ci, 1.0)] for li, ci in model.actuated + model.virtual]
    for where in shares:
        last = where[-1]
        columns += [[(li, ci, 1.0), (last[0], last[1], -1.0)] for li, ci in where[:-1]]
    E = np.zeros((n, 6, len(columns)))
    for c, entries in enumerate(columns):
        for li, ci, sign in entries:
            E[:, :, c] += sign * JinvT[li][:, :, ci]
    _, s, Vt = np.linalg.svd(E)
    null = np.swapaxes(Vt[:, 6:, :], -1, -2)  # (N, columns, k): E has rank 6 (W is invertible)
    k = null.shape[-1]
    d_limb = []
    for li, _ in enumerate(model.limbs):
        d_tau = np.zeros((n, 6, k))
        for c, entries in enumerate(columns):
            for limb_index, ci, sign in entries:
                if limb_index == li:
                    d_tau[:, ci, :] += sign * null[:, c, :]
        d_limb.append(np.swapaxes(JinvT[li] @ d_tau, -1, -2))
    return d_limb, np.swapaxes(null[:, :6, :], -1, -2)


def joint_reactions(model: ScrewModel, config: Configuration, joint_forces: np.ndarray, loads: list[BodyLoad],
                    time_s: np.ndarray, limb_w: list[np.ndarray] | None = None) -> JointReactions:
    """Every real joint's reaction (steps 1-3 of the module docstring) along the samples;
    ``limb_w``: :func:`limb_wrenches` of the same arguments when already computed."""
    desc = model.description
    if limb_w is None:
        limb_w = limb_wrenches(model, config, joint_forces, loads)
    n = joint_forces.shape[0]
    # every limb's chain reactions stacked (N, sum of real counts, 6) about A in K', then the limbs'
    # wrenches w_i (the closures' reactions)
    stacked, start = [], {}
    for li, limb in enumerate(model.limbs):
        start[li] = sum(part.shape[1] for part in stacked)
        owned = [load for load in loads if load.body.owner == li]
        R = np.broadcast_to(limb_w[li][:, None, :], (n, limb.real_count, 6))
        if owned:  # R_k = w_i - sum of the owned bodies' wrenches distal to joint k (j_a > k)
            distal = (np.arange(limb.real_count)[:, None] < np.array([ld.body.joint_count for ld in owned])[None, :])
            wrenches = np.stack([_to_A(load) for load in owned])  # (b, N, 6)
            # sum over the distal bodies as one (real, b) x (b, N 6) product, not N tiny ones
            R = R - np.swapaxes((distal.astype(float) @ wrenches.reshape(len(owned), -1)).reshape(-1, n, 6), 0, 1)
        stacked.append(R)
    chain_count = sum(part.shape[1] for part in stacked)
    stacked = np.concatenate(stacked + [np.stack(limb_w, axis=1)], axis=1)
    stress = _self_stress(model, config)
    chain_of = {name: [] for name in desc.joints}
    for li, limb in enumerate(model.limbs):
        for ci, cj in enumerate(limb.joints):
            if cj.kind == "tree":
                chain_of[cj.name].append((li, ci))
    closure_frames = {name: frame2 for _, _, frame2, name in model.closures}
    limb_index = {limb.name: li for li, limb in enumerate(model.limbs)}
    joints = reaction_joints(desc)
    A = config.reference_K
    links = np.array([closure_frames[rj.name] if rj.is_closure else model.link_index(rj.child_link)
                      for rj in joints], dtype=int)
    origin = np.take(config.link_p, links, axis=1)
    R_child = np.take(config.link_R, links, axis=1)
    # a tree joint on several limbs' chains carries the sum of their chains' reactions
    sources = [[chain_count + limb_index[rj.limbs[0]]] if rj.is_closure
               else [start[li] + ci for li, ci in chain_of[rj.name]] for rj in joints]
    wrench_A = stacked.take([where[0] for where in sources], axis=1)
    for j, where in enumerate(sources):
        for extra in where[1:]:
            wrench_A[:, j] += stacked[:, extra]
    flagged = []
    for j, rj in enumerate(joints):
        if stress is None:
            break
        contributors = ([limb_index[rj.limbs[0]]] if rj.is_closure else [li for li, _ in chain_of[rj.name]])
        change = sum(stress[0][li] for li in contributors)  # (N, k, 6) about A
        lever = skew(A - origin[:, j])[:, None]  # moment about the joint origin
        change_o = np.concatenate([change[..., :3], change[..., 3:] + _mv(lever, change[..., :3])], axis=-1)
        if np.abs(change_o).max(initial=0.0) > INDETERMINATE_TOL:
            flagged.append(rj.name)
    f = wrench_A[..., :3]
    wrench_K = np.concatenate([f, wrench_A[..., 3:] + cross(A[:, None, :] - origin, f)], axis=-1)
    # components in the child frame, R^T (f; m), as rows: (f^T R; m^T R)
    wrench_child = rows_times(wrench_K.reshape(n, -1, 2, 3), R_child).reshape(n, -1, 6)
    constraints = ()
    if stress is not None:
        dF = np.abs(stress[1]).max(axis=(0, 1))
        names = [vj.name for _, vj in desc.virtual_joints]
        constraints = tuple(name for name, value in zip(names, dF[model.dof:]) if value > INDETERMINATE_TOL)
    return JointReactions(solver="screw", time_s=np.asarray(time_s, dtype=float), joints=joints, wrench_K=wrench_K,
                          wrench_child=wrench_child, origin_K=origin, R_K_child=R_child,
                          indeterminate=tuple(flagged), indeterminate_constraints=constraints)


def platform_residual(model: ScrewModel, limb_w: list[np.ndarray], loads: list[BodyLoad],
                      external_A_K: np.ndarray) -> np.ndarray:
    """``sum_i w_i + sum_platform Ad^T wrench + w_ext`` (N, 6) about A in K' [N, N m]: zero when
    the limbs' wrenches balance the platform (a check; the method makes it hold through ``W``)."""
    total = sum(limb_w) + external_A_K
    for load in loads:
        if load.body.owner == PLATFORM:
            total = total + _to_A(load)
    return total


__all__ = ["INDETERMINATE_TOL", "BodyLoad", "body_joint_loads", "limb_wrenches", "joint_reactions",
           "platform_residual"]
