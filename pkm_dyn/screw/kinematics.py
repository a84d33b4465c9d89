r"""Limb kinematics of the screw method (paper Eqs. 1-5, made precise in docs/method.md).

All screws are expressed in K' (axes of the base frame K, reference point A = origin of
``Description.reference_frame``): twists ``(v; w)`` [m/s, rad/s] per unit joint rate, wrenches
``(f; m)`` [N, N m]. Every array carries the sample axis first, so one call serves a whole
trajectory: ``(N, 6, 6)`` for ``J_i``, ``W``, ``P_i``, ``T``.

* ``J_i = [$1 ... $6]``: unit twists of limb i's chain (real joints, then virtual ones).
* Row k of ``J_i^-1`` is reciprocal to every joint of limb i but k: for an actuated joint the
  wrench of actuation, for a virtual joint the wrench of constraint. Normalised to unit, they are
  the columns of ``W`` (actuated joints in the order of F_a, then virtual joints in the order of
  F_c), and ``A = diag(w_k . $k)`` (NOT the accelerator), so ``W^T $t = A qdot``, ``qdot_c = 0``.
* ``P_i = J_i^-1 W^-T A``; ``thetadot_i = J_i^-1 $t = P_i qdot`` (Eq. 1).
* Hessian ``H_i[:, k, l] = ad($k) $l`` for k < l (zero otherwise); the accelerator of the
  platform at A, ``Acc = (a_A - w x v_A; wdot) = J_i thetaddot_i + thetadot_i^T H_i thetadot_i``.
* Partial screws ``T_{j,i} = Ad_{g_{j,i}} J_{a,j,i} G_{j,i} W^-T A`` (``G`` the first ``j_a`` rows
  of ``J_i^-1``) and ``T_p = Ad_{g_p} W^-T A`` (Eqs. 3-5), in the body frame ``K^L``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DescriptionError, SingularityError
from .algebra import adjoint, cross, lie_bracket, normalize_wrench, rows_times, unit_force
from .chains import PLATFORM, Body, ScrewModel
from .position import link_placements
from .task import angular_drift, task_rate_rows

#: Largest condition number (2-norm, SI units) accepted for ``J_i``, ``W`` and the task
#: matrix. Double precision carries ~16 digits and a solve loses about log10(cond) of them:
#: 1e8 still leaves ~8 significant digits in F, enough for the round-off-level cross-validation
#: (1e-6 relative is the loosest comparison it makes); past it the results are dominated by the
#: nearness of a singularity, and the solver stops rather than report them.
MAX_CONDITION_NUMBER = 1e8


@dataclass(frozen=True)
class Configuration:
    """Everything that depends on the joint positions only (Eqs. 1, 5), for N samples.

    Attributes:
        joint_positions: tree joint positions (N, n) in ``joint_order`` [rad, m].
        link_R, link_p: rotation K <- link (N, L, 3, 3) and origin in K (N, L, 3) [m].
        reference_K: the reference point A in K (N, 3) [m].
        jacobians: ``J_i`` per limb, (N, 6, 6), columns the unit twists in K'.
        jacobian_inverses: ``J_i^-1`` per limb.
        W: unit wrenches of actuation then constraint as columns, (N, 6, 6), in K'.
        A_diag: the diagonal of ``A``, ``w_k . $k`` (N, 6).
        W_invT_A: ``W^-T A`` (N, 6, 6) (= ``T_p`` in K').
        P: ``P_i = J_i^-1 W^-T A`` per limb (N, 6, 6).
        task_matrix: rows = the task coordinates' rate rows as wrenches (a position: the unit
            force through the task frame's origin along its axis; an angle ``xdot = ang .
            omega``: the couple ``(0; ang)``, :mod:`.task`) then the constraint wrenches
            (N, 6, 6): ``task_matrix $t = (xdot; 0)``.
        condition_W, condition_J (N, limbs), condition_task: 2-norm condition numbers (the
            last NaN when the task matrix is not used).
    """

    joint_positions: np.ndarray
    link_R: np.ndarray
    link_p: np.ndarray
    reference_K: np.ndarray
    jacobians: tuple[np.ndarray, ...]
    jacobian_inverses: tuple[np.ndarray, ...]
    W: np.ndarray
    A_diag: np.ndarray
    W_invT_A: np.ndarray
    P: tuple[np.ndarray, ...]
    task_matrix: np.ndarray
    condition_W: np.ndarray
    condition_J: np.ndarray
    condition_task: np.ndarray
    #: ``jacobians``, ``jacobian_inverses`` and ``P`` stacked over the limbs (N, limbs, 6, 6)
    J_all: np.ndarray | None = None
    J_inv_all: np.ndarray | None = None
    P_all: np.ndarray | None = None


@dataclass(frozen=True)
class Motion:
    """Velocity and acceleration analysis (Eq. 1) for N samples, in K' unless stated.

    Attributes:
        platform_twist_K: ``$t = (v_A; w)`` (N, 6) [m/s, rad/s].
        platform_accelerator_K: ``Acc = (a_A - w x v_A; wdot)`` (N, 6) [m/s^2, rad/s^2].
        limb_rates: ``thetadot_i`` per limb (N, 6) [rad/s, m/s].
        limb_accelerations: ``thetaddot_i`` per limb (N, 6) [rad/s^2, m/s^2].
        hessian_terms: per limb (N, 7, 6): entry ``j`` is ``thetadot^T H thetadot`` over the
            first ``j`` joints only (the velocity-product part of a body's accelerator, Eq. 2).
        qdot, qddot: ``(qdot_a; qdot_c)`` and ``(qddot_a; qddot_c)`` (N, 6) from
            ``W^T $t = A qdot`` and ``W^T Acc = A qddot + b``.
    """

    platform_twist_K: np.ndarray
    platform_accelerator_K: np.ndarray
    limb_rates: tuple[np.ndarray, ...]
    limb_accelerations: tuple[np.ndarray, ...]
    hessian_terms: tuple[np.ndarray, ...]
    qdot: np.ndarray
    qddot: np.ndarray
    #: ``limb_rates``, ``limb_accelerations`` (N, limbs, 6) and ``hessian_terms`` (N, limbs, 7, 6) stacked
    rates_all: np.ndarray | None = None
    accelerations_all: np.ndarray | None = None
    terms_all: np.ndarray | None = None


def _mv(matrix: np.ndarray, vector: np.ndarray) -> np.ndarray:
    return (matrix @ vector[..., None])[..., 0]


def _rotate(R: np.ndarray, vectors: np.ndarray) -> list[np.ndarray]:
    """Components ``[(R v)_0, (R v)_1, (R v)_2]`` (each (N, M)) of constant vectors ``vectors``
    (M, 3) rotated by component-major rotations ``R`` (3, 3, N, M), skipping zero columns."""
    out = []
    for i in range(3):
        total = None
        for j in range(3):
            if vectors[:, j].any():
                term = R[i, j] * vectors[:, j]
                total = term if total is None else total + term
        out.append(np.zeros(R.shape[2:]) if total is None else total)
    return out


def chain_twists_stacked(model: ScrewModel, link_R: np.ndarray, link_p: np.ndarray,
                         reference_K: np.ndarray) -> np.ndarray:
    """``J_i`` of every limb stacked (N, limbs, 6, 6): unit twists in K' of each chain's joints
    as columns (Eq. 1): ``((r - A) x s; s)`` for a revolute joint with axis s through r,
    ``(s; 0)`` for a prismatic one; all joints of all limbs in one batched evaluation."""
    joints = [cj for limb in model.limbs for cj in limb.joints]
    links = np.array([cj.link for cj in joints], dtype=int)
    axis_local = np.array([cj.axis_local for cj in joints], dtype=float).reshape(-1, 3)
    point_local = np.array([cj.point_local for cj in joints], dtype=float).reshape(-1, 3)
    in_base = np.array([cj.axis_in_base for cj in joints], dtype=bool)
    prismatic = np.array([cj.type == "prismatic" for cj in joints], dtype=bool)
    n = link_R.shape[0]
    R = np.ascontiguousarray(np.moveaxis(np.take(link_R, links, axis=1), (2, 3), (0, 1)))  # (3, 3, N, M)
    axis = _rotate(R, np.where(in_base[:, None], 0.0, axis_local))
    for c in range(3):
        if in_base.any():
            axis[c] = np.where(in_base, axis_local[:, c], axis[c])
    origin = np.ascontiguousarray(np.moveaxis(np.take(link_p, links, axis=1) - reference_K[:, None, :], -1, 0))
    lever = [origin[c] + offset for c, offset in enumerate(_rotate(R, point_local))]
    twists = np.empty((n, len(model.limbs), 6, 6))  # (N, limbs, component, joint)
    view = twists.reshape(n, -1, 6, 6)
    moment = [lever[1] * axis[2] - lever[2] * axis[1], lever[2] * axis[0] - lever[0] * axis[2],
              lever[0] * axis[1] - lever[1] * axis[0]]
    for c in range(3):
        linear = np.where(prismatic, axis[c], moment[c]) if prismatic.any() else moment[c]
        angular = np.where(prismatic, 0.0, axis[c]) if prismatic.any() else axis[c]
        view[:, :, c, :] = linear.reshape(n, -1, 6)
        view[:, :, 3 + c, :] = angular.reshape(n, -1, 6)
    return twists


def chain_twists(model: ScrewModel, link_R: np.ndarray, link_p: np.ndarray, reference_K: np.ndarray) -> tuple[np.ndarray, ...]:
    """``J_i`` (N, 6, 6) of every limb: unit twists in K' of its chain joints (Eq. 1)."""
    stacked = chain_twists_stacked(model, link_R, link_p, reference_K)
    return tuple(stacked[:, li] for li in range(stacked.shape[1]))


#: Condition numbers up to this come from the eigenvalues of the Gram matrix ``M^T M``
#: (``sqrt(lambda_max / lambda_min)``), whose relative error ~ eps cond^2 / 2 is < 1e-10 here;
#: larger ones (and non-finite matrices) from the singular values of ``M`` itself, exact to
#: round-off up to ``MAX_CONDITION_NUMBER`` and beyond.
GRAM_CONDITION_LIMIT = 1e3


def condition_numbers(matrices: np.ndarray) -> np.ndarray:
    """2-norm condition numbers ``sigma_max / sigma_min`` (...) of square matrices (..., m, m),
    as ``np.linalg.cond`` (inf for a singular matrix), at the cost of a symmetric eigenvalue
    problem for the well-conditioned ones (:data:`GRAM_CONDITION_LIMIT`)."""
    M = np.asarray(matrices, dtype=float)
    shape = M.shape[:-2]
    M = M.reshape((-1,) + M.shape[-2:])
    out = np.full(M.shape[0], np.inf)
    finite = np.isfinite(M).all(axis=(-1, -2))
    if finite.any():
        Mf = M[finite] if not finite.all() else M
        eigen = np.linalg.eigvalsh(np.swapaxes(Mf, -1, -2) @ Mf)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[finite] = np.sqrt(eigen[:, -1] / eigen[:, 0])
    exact = ~(out <= GRAM_CONDITION_LIMIT)
    if exact.any():
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            out[exact] = np.linalg.cond(M[exact])
    return out.reshape(shape)


def hessian(jacobian: np.ndarray) -> np.ndarray:
    """``H_i`` (N, 6, n, n): ``H[:, :, k, l] = ad($k) $l`` for k < l, zero otherwise (docs/method.md)."""
    twists = np.swapaxes(jacobian, -1, -2)  # (N, n, 6)
    n = twists.shape[-2]
    brackets = lie_bracket(twists[..., :, None, :], twists[..., None, :, :])  # (N, k, l, 6)
    upper = np.triu(np.ones((n, n), dtype=bool), k=1)
    return np.moveaxis(brackets * upper[..., None], -1, -3)


def hessian_terms(jacobian: np.ndarray, rates: np.ndarray) -> np.ndarray:
    r"""``sum_{k<l<j} thetadot_k thetadot_l ad($k) $l`` for j = 0..6: (N, 7, 6) [m/s^2, rad/s^2].

    Entry 6 is the full ``thetadot^T H thetadot`` of Eq. (1); entry ``j_a`` is the
    ``thetadot_a^T H_a thetadot_a`` of a body moved by the first ``j_a`` joints (Eq. 2).
    """
    # joint- and component-major copies, contiguous over the samples: J[k, c] (...)
    J = np.ascontiguousarray(np.moveaxis(np.asarray(jacobian, dtype=float), (-1, -2), (0, 1)))
    r = np.ascontiguousarray(np.moveaxis(np.asarray(rates, dtype=float), -1, 0))
    n = J.shape[0]
    out = np.zeros((n + 1, 6) + J.shape[2:])
    before = np.zeros((6,) + J.shape[2:])  # twist of the body carrying joint k's axis
    for k in range(1, n):
        before += J[k - 1] * r[k - 1]
        v0, v1, v2, w0, w1, w2 = J[k]
        b0, b1, b2, c0, c1, c2 = before  # (b; c) = (v; w) of ``before``
        # rate * [before, $k] = rate * (c x v + b x w; c x w)
        term = out[k + 1]
        term[0] = c1 * v2 - c2 * v1 + b1 * w2 - b2 * w1
        term[1] = c2 * v0 - c0 * v2 + b2 * w0 - b0 * w2
        term[2] = c0 * v1 - c1 * v0 + b0 * w1 - b1 * w0
        term[3] = c1 * w2 - c2 * w1
        term[4] = c2 * w0 - c0 * w2
        term[5] = c0 * w1 - c1 * w0
        term *= r[k]
        term += out[k]
    return np.moveaxis(out, (0, 1), (-2, -1))


class MatrixSingularityError(SingularityError):
    """A :class:`~pkm_dyn.errors.SingularityError` that says which matrix is singular:
    ``matrix`` is ``"J:<limb index>"``, ``"W"`` or ``"task"``; ``condition`` its number."""

    def __init__(self, sample: int, time_s: float, message: str, matrix: str, condition: float) -> None:
        super().__init__(sample, time_s, message)
        self.matrix = matrix
        self.condition = float(condition)


#: Size of the seeded random joint offsets [rad, m] of the configurations near home at which a
#: matrix singular at home is tested again: a singular *pose* is isolated in joint space, so 0.1
#: leaves it far behind (conditions fall by orders of magnitude), yet stays in the mechanism's
#: neighbourhood. Singular there too = singular by construction (dependent joints).
NEARBY_OFFSET = 0.1


def _matrix_label(model: ScrewModel, matrix: str) -> str:
    if matrix.startswith("J:"):
        return f"J of limb {model.limbs[int(matrix[2:])].name!r}"
    if matrix == "W":
        return "W (the unit wrenches of actuation and constraint)"
    return "the task matrix (task coordinates + constraint wrenches)"


def _check(model: ScrewModel, values: np.ndarray, matrix: str, time_s: np.ndarray, bound: float, *,
           use_task: bool, diagnose: bool) -> None:
    bad = np.flatnonzero(~(values <= bound))
    if bad.size:
        k = int(bad[0])
        if diagnose:
            _raise_if_by_construction(model, matrix, bound, use_task)
        raise MatrixSingularityError(
            k, float(time_s[k]),
            f"{_matrix_label(model, matrix)} is singular or ill-conditioned: condition number {values[k]:.3e} > "
            f"{bound:.1e} (a singular configuration of the mechanism)", matrix, values[k],
        )


def _singular_at(model: ScrewModel, q: np.ndarray, bound: float, use_task: bool) -> MatrixSingularityError | None:
    """The first singular matrix at tree joint positions ``q`` (n,), or None."""
    try:
        configuration(model, q[None, :], np.zeros(1), bound, use_task=use_task, diagnose=False)
    except MatrixSingularityError as error:
        return error
    return None


def description_error(model: ScrewModel, matrix: str, condition: float, *, nearby: bool) -> DescriptionError:
    """The :class:`~pkm_dyn.errors.DescriptionError` for ``matrix`` (as in
    :class:`MatrixSingularityError`) singular at the description's home configuration (and,
    when ``nearby``, at the seeded configurations around it: singular by construction)."""
    desc = model.description
    where = ("at the description's home configuration and at configurations around it" if nearby
             else "already at the description's home configuration")
    if matrix.startswith("J:"):
        limb = model.limbs[int(matrix[2:])]
        real = [cj.name for cj in limb.joints if cj.kind != "virtual"]
        virtual = [cj.name for cj in limb.joints if cj.kind == "virtual"]
        cause = (f"the description's joints of limb {limb.name!r} are dependent (real joints {real}, virtual joints "
                 f"{virtual}): a virtual joint repeats a motion the limb's other joints allow (e.g. parallel to a "
                 "prismatic joint, or a revolute on another revolute's axis); choose virtual joints that complete "
                 "the limb to six independent joints")
    elif matrix == "W":
        actuated = list(desc.actuated_joints)
        virtual = [vj.name for _, vj in desc.virtual_joints]
        cause = (f"the description's joints are dependent: the wrenches of actuation (actuated joints {actuated}) "
                 f"and of constraint (virtual joints {virtual}) do not span the platform's wrenches")
    else:
        names = [t.name for t in desc.task_coordinates]
        cause = (f"the description's task coordinates {names} are dependent (or measure a constrained motion): "
                 "with the constraint wrenches they do not determine the platform's twist")
    if not nearby:
        cause += "; if they are independent elsewhere, the home is a singular pose: choose another home"
    return DescriptionError(
        desc.sidecar_path,
        f"{_matrix_label(model, matrix)} is singular {where} (condition number {condition:.3e}): {cause}",
    )


def _raise_if_by_construction(model: ScrewModel, matrix: str, bound: float, use_task: bool) -> None:
    """Raise :func:`description_error` when ``matrix`` is singular at home and at each of two
    seeded configurations ``NEARBY_OFFSET`` around it (dependent joints of the description, not
    a singular pose that a trajectory reaches); return otherwise."""
    home = model.description.home_vector()
    at_home = _singular_at(model, home, bound, use_task)
    if at_home is None or at_home.matrix != matrix:
        return
    rng = np.random.default_rng(0)
    for _ in range(2):
        nearby = _singular_at(model, home + NEARBY_OFFSET * rng.uniform(-1.0, 1.0, home.shape), bound, use_task)
        if nearby is None or nearby.matrix != matrix:
            return
    raise description_error(model, matrix, at_home.condition, nearby=True)


def check_home(model: ScrewModel, max_condition_number: float = MAX_CONDITION_NUMBER) -> None:
    """Raise :class:`~pkm_dyn.errors.DescriptionError` when ``J_i``, ``W`` or the task matrix is
    singular at the description's home configuration, where every tracked trajectory starts
    (a trajectory that *later* reaches a singular pose gets a ``SingularityError`` instead)."""
    error = _singular_at(model, model.description.home_vector(), max_condition_number, True)
    if error is not None:
        _raise_if_by_construction(model, error.matrix, max_condition_number, True)
        raise description_error(model, error.matrix, error.condition, nearby=False)


def configuration(model: ScrewModel, joint_positions: np.ndarray, time_s: np.ndarray,
                  max_condition_number: float = MAX_CONDITION_NUMBER, *, use_task: bool = True,
                  diagnose: bool = True, placements: tuple[np.ndarray, np.ndarray] | None = None) -> Configuration:
    """``J_i``, ``W``, ``A``, ``P_i`` and the task matrix at tree joint positions (N, n).

    ``use_task=False`` (motion given by joint rates, not task rates) skips the task matrix's
    check and reports its condition number as NaN. ``placements``: the link placements
    ``(R, p)`` at ``joint_positions`` when known (:func:`.position.link_placements`).

    Raises:
        DescriptionError: (``diagnose``) the singular matrix is singular by construction: also at
            the description's home and at configurations around it (dependent joints).
        SingularityError: ``J_i``, ``W`` or the task matrix has a condition number above
            ``max_condition_number`` (a :class:`MatrixSingularityError` naming the first such
            sample, its time and the number).
    """
    q = np.atleast_2d(np.asarray(joint_positions, dtype=float))
    R, p = link_placements(model, q) if placements is None else placements
    A_point_K = p[:, model.reference_link]
    J_all = chain_twists_stacked(model, R, p, A_point_K)
    condition_J = condition_numbers(J_all)
    for li in range(len(model.limbs)):
        _check(model, condition_J[:, li], f"J:{li}", time_s, max_condition_number, use_task=use_task,
               diagnose=diagnose)
    J_inv_all = np.linalg.inv(J_all)
    order = model.actuated + model.virtual
    limb_of = np.array([li for li, _ in order], dtype=int)
    chain_of = np.array([ci for _, ci in order], dtype=int)
    rows = J_inv_all[:, limb_of, chain_of, :]  # (N, 6, 6): row k of J_i^-1 per wrench
    W = np.ascontiguousarray(np.swapaxes(normalize_wrench(rows), -1, -2))
    columns = np.swapaxes(J_all[:, limb_of, :, chain_of], 0, 1)  # (N, 6 wrenches, 6 components)
    A_diag = (W * np.swapaxes(columns, -1, -2)).sum(axis=1)
    f = model.dof
    lin, ang = task_rate_rows(model.tasks, R)
    task_rows = unit_force(lin, p[:, model.task_links], A_point_K[:, None, :])
    task_rows[..., 3:] += ang
    task_matrix = np.concatenate([task_rows, np.swapaxes(W[:, :, f:], -1, -2)], axis=1)
    if use_task:
        both = condition_numbers(np.stack([W, task_matrix], axis=1))
        condition_W, condition_task = both[:, 0], both[:, 1]
    else:
        condition_W = condition_numbers(W)
        condition_task = np.full(q.shape[0], np.nan)
    _check(model, condition_W, "W", time_s, max_condition_number, use_task=use_task, diagnose=diagnose)
    W_invT_A = np.linalg.inv(np.swapaxes(W, -1, -2)) * A_diag[:, None, :]
    P_all = J_inv_all @ W_invT_A[:, None]
    if use_task:
        _check(model, condition_task, "task", time_s, max_condition_number, use_task=use_task, diagnose=diagnose)
    limbs = range(len(model.limbs))
    return Configuration(
        joint_positions=q, link_R=R, link_p=p, reference_K=A_point_K, jacobians=tuple(J_all[:, li] for li in limbs),
        jacobian_inverses=tuple(J_inv_all[:, li] for li in limbs), W=W, A_diag=A_diag, W_invT_A=W_invT_A,
        P=tuple(P_all[:, li] for li in limbs), task_matrix=task_matrix, condition_W=condition_W,
        condition_J=condition_J, condition_task=condition_task, J_all=J_all, J_inv_all=J_inv_all, P_all=P_all,
    )


def _finish(model: ScrewModel, config: Configuration, twist: np.ndarray, accelerator: np.ndarray,
            rates: np.ndarray, terms: np.ndarray) -> Motion:
    """Every limb's joint accelerations and ``qdot``, ``qddot`` from the platform twist and
    accelerator (N, 6), the limbs' rates (N, limbs, 6) and Hessian terms (N, limbs, 7, 6)."""
    accelerations = (config.J_inv_all @ (accelerator[:, None, :] - terms[:, :, 6])[..., None])[..., 0]
    order = model.actuated + model.virtual
    limb_of = np.array([li for li, _ in order], dtype=int)
    b = (config.W * np.swapaxes(terms[:, limb_of, 6], -1, -2)).sum(axis=1)  # w_k . (thetadot^T H thetadot)
    W_T = np.swapaxes(config.W, -1, -2)
    limbs = range(rates.shape[1])
    return Motion(
        platform_twist_K=twist, platform_accelerator_K=accelerator, limb_rates=tuple(rates[:, li] for li in limbs),
        limb_accelerations=tuple(accelerations[:, li] for li in limbs),
        hessian_terms=tuple(terms[:, li] for li in limbs),
        qdot=_mv(W_T, twist) / config.A_diag, qddot=(_mv(W_T, accelerator) - b) / config.A_diag,
        rates_all=rates, accelerations_all=accelerations, terms_all=terms,
    )


def motion_from_task(model: ScrewModel, config: Configuration, task_velocity: np.ndarray,
                     task_acceleration: np.ndarray) -> Motion:
    r"""Platform twist and accelerator from the task velocity (N, f) [m/s, rad/s] and
    acceleration (N, f) [m/s^2, rad/s^2], then every limb's joint rates and accelerations (Eq. 1).

    Twist: task rows ``axis . (v_A + w x (p_k - A)) = xdot_k`` (positions), ``ang_k . w =
    xdot_k`` (angles, :mod:`.task`) and constraint rows ``w_c . $t = 0``. Accelerator: task rows
    from the classical acceleration of each task point, ``axis . (Acc_v + wdot x r_k) = xddot_k -
    axis . (w x v_A + w x (w x r_k))``, or of each angle, ``ang_k . wdot = xddot_k - drift_k(w)``
    (:func:`.task.angular_drift`), and constraint
    rows ``w_c . Acc = b_c = w_c . (thetadot^T H thetadot)`` of the constraint's limb.
    """
    f = model.dof
    n = task_velocity.shape[0]
    rhs = np.zeros((n, 6))
    rhs[:, :f] = task_velocity
    twist = np.linalg.solve(config.task_matrix, rhs[..., None])[..., 0]
    rates = (config.J_inv_all @ twist[:, None, :, None])[..., 0]  # (N, limbs, 6)
    terms = hessian_terms(config.J_all, rates)  # (N, limbs, 7, 6)
    v, w = twist[:, :3], twist[:, 3:]
    lever = config.link_p[:, model.task_links] - config.reference_K[:, None, :]  # (N, f, 3)
    w_b = w[:, None, :]
    classical = cross(w, v)[:, None, :] + cross(w_b, cross(w_b, lever))
    rhs = np.zeros((n, 6))
    lin, _ = task_rate_rows(model.tasks, config.link_R)
    rhs[:, :f] = (task_acceleration - (lin * classical).sum(axis=-1)
                  - angular_drift(model.tasks, config.link_R, w))
    for row, (li, _) in enumerate(model.virtual):
        rhs[:, f + row] = (config.W[:, :, f + row] * terms[:, li, 6]).sum(axis=-1)
    accelerator = np.linalg.solve(config.task_matrix, rhs[..., None])[..., 0]
    return _finish(model, config, twist, accelerator, rates, terms)


def motion_from_joints(model: ScrewModel, config: Configuration, joint_velocities: np.ndarray,
                       joint_accelerations: np.ndarray) -> Motion:
    """Motion from tree joint rates and accelerations (N, n) in ``joint_order``: the platform
    twist and accelerator come from the limb that reaches the platform through the tree (its
    virtual joints at rest), every limb's joint rates from ``J_i^-1`` (Eq. 1). The inputs must
    respect the closures (for a serial robot they always do)."""
    li = next(k for k, limb in enumerate(model.limbs) if limb.reaches_platform)
    limb = model.limbs[li]
    n = joint_velocities.shape[0]
    rate, acc = np.zeros((n, 6)), np.zeros((n, 6))
    for ci, cj in enumerate(limb.joints):
        if cj.kind == "tree":
            rate[:, ci] = joint_velocities[:, cj.tree_index]
            acc[:, ci] = joint_accelerations[:, cj.tree_index]
    J = config.jacobians[li]
    twist = _mv(J, rate)
    accelerator = _mv(J, acc) + hessian_terms(J, rate)[:, 6]
    rates = (config.J_inv_all @ twist[:, None, :, None])[..., 0]
    terms = hessian_terms(config.J_all, rates)
    return _finish(model, config, twist, accelerator, rates, terms)


def body_adjoint(model: ScrewModel, config: Configuration, body: Body) -> np.ndarray:
    """``Ad_g`` (N, 6, 6) taking screws from K' to the body frame ``K^L`` (the link frame):
    rotation ``R_{L K} = R_K_L^T`` and offset ``R_K_L^T (A - p_L)`` (Eq. 3)."""
    R_KL = config.link_R[:, body.link_index]
    R_LK = np.swapaxes(R_KL, -1, -2)
    return adjoint(R_LK, _mv(R_LK, config.reference_K - config.link_p[:, body.link_index]))


def partial_screws(model: ScrewModel, config: Configuration, body: Body) -> np.ndarray:
    """``T_{j,i} = Ad J_{a,j,i} G_{j,i} W^-T A`` or, for a platform body, ``T_p = Ad W^-T A``
    (N, 6, 6), in the body frame (Eq. 5); columns = partial screws of F_a then F_c."""
    Ad = body_adjoint(model, config, body)
    if body.owner == PLATFORM:
        return Ad @ config.W_invT_A
    ja = body.joint_count
    J = config.jacobians[body.owner]
    return Ad @ J[:, :, :ja] @ config.P[body.owner][:, :ja, :]


def body_motion(model: ScrewModel, config: Configuration, motion: Motion, body: Body) -> tuple[np.ndarray, np.ndarray]:
    """Twist and accelerator of ``body`` in its frame ``K^L`` (N, 6) each (Eqs. 2-4): from the
    first ``j_a`` joints of its owner's chain, or the platform's for a platform body."""
    Ad = body_adjoint(model, config, body)
    if body.owner == PLATFORM:
        return _mv(Ad, motion.platform_twist_K), _mv(Ad, motion.platform_accelerator_K)
    ja = body.joint_count
    J = config.jacobians[body.owner][:, :, :ja]
    twist = _mv(J, motion.limb_rates[body.owner][:, :ja])
    accelerator = _mv(J, motion.limb_accelerations[body.owner][:, :ja]) + motion.hessian_terms[body.owner][:, ja]
    return _mv(Ad, twist), _mv(Ad, accelerator)


def body_motions(model: ScrewModel, config: Configuration, motion: Motion, bodies: tuple[Body, ...]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`body_adjoint` and :func:`body_motion` of ``bodies`` (B) at once: the adjoint
    ``Ad = [[R_LK, [r x] R_LK], [0, R_LK]]`` as the link rotations ``R_KL`` (N, B, 3, 3) and
    ``r = R_LK (A - p_L)`` (N, B, 3) [m], and each body's twist and accelerator in ``K^L``
    (N, B, 6) (Eqs. 2-4): the twist ``J_i[:, :j_a] thetadot_i[:j_a]`` of its owner's first
    ``j_a`` joints (``$t`` for a platform body), the accelerator ``J_i[:, :j_a]
    thetaddot_i[:j_a] + thetadot_a^T H_a thetadot_a`` (``Acc``), mapped by ``Ad`` without
    forming it."""
    n = config.W.shape[0]
    links = np.array([b.link_index for b in bodies], dtype=int)
    twist_K = np.empty((n, len(bodies), 6))
    accelerator_K = np.empty((n, len(bodies), 6))
    platform = [k for k, b in enumerate(bodies) if b.owner == PLATFORM]
    twist_K[:, platform] = motion.platform_twist_K[:, None, :]
    accelerator_K[:, platform] = motion.platform_accelerator_K[:, None, :]
    for li in range(len(model.limbs)):
        owned = [k for k, b in enumerate(bodies) if b.owner == li]
        if not owned:
            continue
        ja = np.array([bodies[k].joint_count for k in owned], dtype=int)
        mask = (np.arange(6)[:, None] < ja[None, :]).astype(float)  # (6 joints, b): the first j_a joints
        J = config.J_all[:, li]
        twist_K[:, owned] = np.swapaxes(J @ (motion.rates_all[:, li, :, None] * mask), -1, -2)
        accelerator_K[:, owned] = (np.swapaxes(J @ (motion.accelerations_all[:, li, :, None] * mask), -1, -2)
                                   + motion.terms_all[:, li].take(ja, axis=1))
    R_KL = config.link_R.take(links, axis=1)
    # r = R_LK (A - p_L), as a row: (A - p_L)^T R_KL
    r = rows_times((config.reference_K[:, None, :] - config.link_p.take(links, axis=1))[..., None, :], R_KL)[..., 0, :]
    return R_KL, r, adjoint_apply(R_KL, r, twist_K), adjoint_apply(R_KL, r, accelerator_K)


def adjoint_apply(R_KL: np.ndarray, r: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """``Ad $`` (..., 6) without forming ``Ad`` (rotation ``R_LK = R_KL^T``, offset r):
    ``(R_LK v + r x (R_LK w); R_LK w)``, the rotations as row products ``(v^T; w^T) R_KL``."""
    both = rows_times(twist.reshape(twist.shape[:-1] + (2, 3)), R_KL).reshape(twist.shape)
    both[..., :3] += cross(r, both[..., 3:])
    return both


def adjoint_transpose_apply(R_KL: np.ndarray, r: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """``Ad^T h`` (..., 6) without forming ``Ad`` (rotation ``R_LK = R_KL^T``, offset r):
    ``(R_KL f; R_KL (m - r x f))`` for ``h = (f; m)`` (a wrench in the body frame to K' about A)."""
    both = np.array(wrench, dtype=float)
    both[..., 3:] -= cross(r, both[..., :3])
    return rows_times(both.reshape(both.shape[:-1] + (2, 3)), np.swapaxes(R_KL, -1, -2)).reshape(both.shape)


__all__ = [
    "body_motions", "adjoint_apply", "adjoint_transpose_apply", "chain_twists_stacked", "condition_numbers",
    "GRAM_CONDITION_LIMIT",
    "MAX_CONDITION_NUMBER", "NEARBY_OFFSET", "MatrixSingularityError", "check_home", "description_error",
    "Configuration", "Motion", "chain_twists", "hessian", "hessian_terms", "configuration",
    "motion_from_task", "motion_from_joints", "body_adjoint", "partial_screws", "body_motion",
]
