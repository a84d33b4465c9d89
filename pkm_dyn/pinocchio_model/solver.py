r"""Solve a description along a task trajectory with the Pinocchio closed-loop model.

For each sample, in time order: closed-loop kinematics (:mod:`.kinematics`; Newton warm-started
from a second-order prediction off the previous sample), then inverse dynamics
(:mod:`.dynamics`). Shares no kinematics or dynamics code with the screw-theory solver.
"""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from ..description import Description
from ..errors import NonFiniteError, SampleError
from ..finite import first_non_finite, require_finite
from ..joint_reactions import JointReactions
from ..results import ForceSeries, Progress
from ..trajectory import TaskSamples
from .dynamics import DynamicsWorkspace
from .kinematics import CONDITION_NUMBER_BOUND, KinematicsWorkspace
from .model import ClosedLoopModel, build_closed_loop_model
from .reactions import INDETERMINATE_TOL as REACTION_INDETERMINATE_TOL, ReactionWorkspace
from .result import PinocchioResult, Residuals

#: A null-space basis entry (orthonormal basis, entries O(1) where it acts, ~1e-15 of round-off
#: elsewhere) or an F_c sensitivity (N or N m per N: lever arms of order 1 m) above this marks an
#: indeterminate closure row / F_c component [-].
INDETERMINATE_TOL = 1e-6

#: progress reports per solve (the callback runs every len/PROGRESS_STEPS samples and at the end)
PROGRESS_STEPS = 100


def _indeterminacy_note(rows: tuple[str, ...], constraints: tuple[str, ...], null_dim: int) -> str:
    if not rows:
        return "determinate: [S J^T] has full column rank, lambda and F_c are unique"
    return (
        f"statically indeterminate: the closures are redundant ({null_dim} self-equilibrated closure-force "
        f"direction(s)); closure rows {', '.join(rows)} are indeterminate and lambda is the minimum-norm "
        f"solution; F_c component(s) {', '.join(constraints) or 'none'} depend on that choice; F_a is determinate"
    )


def solve_model(
    clm: ClosedLoopModel,
    samples: TaskSamples,
    *,
    progress: Progress | None = None,
    initial_positions: Mapping[str, float] | None = None,
    check_joint_limits: bool = True,
    condition_number_bound: float = CONDITION_NUMBER_BOUND,
) -> PinocchioResult:
    """Solve ``samples`` on an already built closed-loop model (see :func:`solve`)."""
    try:
        return _solve_model(clm, samples, progress=progress, initial_positions=initial_positions,
                            check_joint_limits=check_joint_limits, condition_number_bound=condition_number_bound)
    except SampleError as error:
        raise error.located(clm.description.sidecar_path) from None


def _check_sample_finite(clm: ClosedLoopModel, ks, fs, sample: int, time_s: float) -> None:
    """Raise :class:`NonFiniteError` when a sample's motion or forces hold an inf or NaN; names
    the first tree joint whose generalized force overflowed (its body or one it carries)."""
    for what, values in (("the tree velocity v", ks.v), ("the tree acceleration a", ks.a)):
        require_finite(values[None, :], np.array([time_s]), what, first_sample=sample)
    stacked = np.concatenate([fs.F_a, fs.F_c, fs.lambda_, fs.wrench_tree_A_K])
    if first_non_finite(stacked[None, :]) is None:
        return
    tau = pin.rnea(clm.model, clm.model.createData(), ks.q, ks.v, ks.a)
    bad = [clm.v_names[i] for i in np.flatnonzero(~np.isfinite(tau))]
    where = f"the inverse dynamics rnea(q, v, a) at joint(s) {bad[:3]} (the bodies they carry)" if bad else \
        "the closure forces and F_a, F_c"
    raise NonFiniteError(sample, time_s, f"{where} are not finite (overflow or NaN): the masses, inertias, gravity or "
                                         "motion are too large for double precision")


def _solve_model(
    clm: ClosedLoopModel,
    samples: TaskSamples,
    *,
    progress: Progress | None,
    initial_positions: Mapping[str, float] | None,
    check_joint_limits: bool,
    condition_number_bound: float,
) -> PinocchioResult:
    description = clm.description
    n, f = samples.count, clm.dof
    if samples.position.shape[1] != f:
        raise ValueError(f"the samples have {samples.position.shape[1]} task coordinates, the mechanism {f}")
    kin = KinematicsWorkspace(clm, condition_number_bound=condition_number_bound, check_joint_limits=check_joint_limits)
    dyn = DynamicsWorkspace(clm, kin.data, kin.cds, condition_number_bound=condition_number_bound)
    model = clm.model
    nq, nv, m, nvj = clm.nq, clm.nv, clm.closure_rows, len(clm.virtual_joints)
    Q, V, Acc = np.empty((n, nq)), np.empty((n, nv)), np.empty((n, nv))
    F_a, F_c, lam, wrench = np.empty((n, f)), np.empty((n, nvj)), np.empty((n, m)), np.empty((n, 6))
    res = {name: np.empty(n) for name in ("closure_position", "closure_velocity", "closure_acceleration",
                                          "task_position", "task_velocity", "task_acceleration", "kkt", "fext",
                                          "condition_kinematics", "condition_dynamics")}
    iterations = np.empty(n, dtype=int)
    row_weight = np.zeros(m)
    sensitivity = np.zeros(nvj)
    null_dim = 0
    step = max(1, n // PROGRESS_STEPS)
    reactions = ReactionWorkspace(clm)
    nj = len(reactions.joints)
    R_K, R_child, R_origin, R_rot = np.empty((n, nj, 6)), np.empty((n, nj, 6)), np.empty((n, nj, 3)), np.empty((n, nj, 3, 3))
    R_sensitivity = np.zeros(nj)
    process = description.loads.process_wrench
    process_samples = process.sample(samples.time_s) if process is not None else None

    q_from = clm.configuration(dict(initial_positions)) if initial_positions is not None else clm.q_home
    t, x, xd, xdd = samples.time_s, samples.position, samples.velocity, samples.acceleration
    for name, values in (("position", x), ("velocity", xd), ("acceleration", xdd)):
        require_finite(values, t, f"the task {name}")
    x_from = kin.task_values(q_from, near=x[0]) if n else kin.task_values(q_from)
    q_guess = q_from
    for k in range(n):
        time_k = float(t[k])
        if k > 0:
            # second-order prediction from the previous sample: exact to O(dt^3)
            dt = time_k - float(t[k - 1])
            q_from, x_from = Q[k - 1], x[k - 1]
            q_guess = pin.integrate(model, q_from, V[k - 1] * dt + 0.5 * Acc[k - 1] * dt * dt)
        ks = kin.solve(q_guess, x[k], xd[k], xdd[k], k, time_k, q_from=q_from, x_from=x_from)
        fs = dyn.solve(ks.q, ks.v, ks.a, ks.J, k, time_k,
                       process_wrench=None if process_samples is None else process_samples[k])
        _check_sample_finite(clm, ks, fs, k, time_k)
        R_K[k], R_child[k], R_origin[k], R_rot[k], sensitivity_k = reactions.sample(kin.data, fs.lambda_, fs.nullspace_lambda)
        R_sensitivity = np.maximum(R_sensitivity, sensitivity_k)
        require_finite(R_K[k][None], np.array([time_k]), "the joint reactions", first_sample=k)
        Q[k], V[k], Acc[k] = ks.q, ks.v, ks.a
        F_a[k], F_c[k], lam[k], wrench[k] = fs.F_a, fs.F_c, fs.lambda_, fs.wrench_tree_A_K
        res["closure_position"][k] = ks.position_residual
        res["closure_velocity"][k] = ks.velocity_residual
        res["closure_acceleration"][k] = ks.acceleration_residual
        res["task_position"][k] = ks.task_position_residual
        res["task_velocity"][k] = ks.task_velocity_residual
        res["task_acceleration"][k] = ks.task_acceleration_residual
        res["kkt"][k] = fs.kkt_residual
        res["fext"][k] = fs.fext_residual
        res["condition_kinematics"][k] = ks.condition_number
        res["condition_dynamics"][k] = fs.condition_number
        iterations[k] = ks.iterations
        if fs.nullspace_lambda.size:
            null_dim = max(null_dim, fs.nullspace_lambda.shape[1])
            row_weight = np.maximum(row_weight, np.linalg.norm(fs.nullspace_lambda, axis=1))
            sensitivity = np.maximum(sensitivity, np.linalg.norm(fs.F_c_sensitivity, axis=1))
        if progress is not None and ((k + 1) % step == 0 or k + 1 == n):
            progress(k + 1, n)

    labels = clm.lambda_labels
    rows = tuple(label for label, w in zip(labels, row_weight) if w > INDETERMINATE_TOL)
    names = tuple(spec.name for spec in clm.virtual_joints)
    constraints = tuple(name for name, s in zip(names, sensitivity) if s > INDETERMINATE_TOL)
    forces = ForceSeries(
        solver="pinocchio", mechanism=description.name, time_s=np.array(t, dtype=float), F_a=F_a, F_c=F_c,
        actuator_names=tuple(description.actuated_joints), actuator_units=description.actuator_units,
        constraint_names=names, constraint_units=description.constraint_units,
    )
    residuals = Residuals(newton_iterations=iterations, **res)
    joint_reactions = JointReactions(
        solver="pinocchio", time_s=np.array(t, dtype=float), joints=reactions.joints, wrench_K=R_K, wrench_child=R_child,
        origin_K=R_origin, R_K_child=R_rot,
        indeterminate=tuple(rj.name for rj, value in zip(reactions.joints, R_sensitivity) if value > REACTION_INDETERMINATE_TOL),
        indeterminate_constraints=constraints)
    return PinocchioResult(
        forces=forces, joint_names=clm.joint_names, q_names=clm.q_names, q=Q, v_names=clm.v_names,
        v_units=clm.v_units, v=V, a=Acc, lambda_labels=labels, lambda_units=clm.lambda_units, lambda_=lam,
        wrench_tree_A_K=wrench, residuals=residuals, indeterminate=rows, indeterminate_constraints=constraints,
        F_c_sensitivity=sensitivity, indeterminacy_note=_indeterminacy_note(rows, constraints, null_dim),
        max_condition_number=float(max(np.max(res["condition_kinematics"]), np.max(res["condition_dynamics"]))) if n else 0.0,
        condition_number_bound=condition_number_bound, use_armature=clm.use_armature, reactions=joint_reactions,
    )


def solve(
    mechanism: Description | ClosedLoopModel,
    samples: TaskSamples,
    *,
    progress: Progress | None = None,
    use_armature: bool | None = None,
    initial_positions: Mapping[str, float] | None = None,
    check_joint_limits: bool = True,
    condition_number_bound: float = CONDITION_NUMBER_BOUND,
) -> PinocchioResult:
    r"""Actuator forces F_a and constraint intensities F_c of a mechanism along ``samples``.

    Args:
        mechanism: the mechanism, as a description (URDF + sidecar; the model is built here) or
            as a model already built by :func:`~pkm_dyn.pinocchio_model.build_closed_loop_model`
            (its home closure, rank and mobility were checked then and are not checked again;
            ``clm.rank``, ``clm.rows``, ``clm.nv``, ``clm.mobility`` hold them).
        samples: task coordinates, their rates and accelerations per sample [m, m/s, m/s^2].
        progress: called as ``progress(done, total)`` about a hundred times.
        use_armature: apply the description's reflected rotor / lead-screw inertia. Default
            (None): yes for a description, as built for a model; a model built the other way
            raises ``ValueError`` (rebuild it instead).
        initial_positions: joint name -> position [rad, m] to start Newton from at the first
            sample (default: the description's home, closures refined).
        check_joint_limits: reject samples whose solution leaves a URDF position limit.
        condition_number_bound: condition number of K or [S J^T] past which a pose is singular
            (default :data:`~pkm_dyn.pinocchio_model.kinematics.CONDITION_NUMBER_BOUND`).

    Raises:
        DescriptionError: (description only) the home cannot be closed, or the mobility differs
            from the number of actuators.
        WorkspaceError: Newton does not converge, or a joint limit is left (sample, time, residual).
        SingularityError: K or [S J^T] has a condition number over ``condition_number_bound``.
        KinematicsError: a residual floor failed at a well-conditioned pose (sample, time,
            residual, floor; see :func:`~pkm_dyn.pinocchio_model.kinematics.rate_floors`).
        NonFiniteError: the motion or the forces of a sample overflowed (sample, time, joint).
            Every sample error names the description's sidecar file.
    """
    if isinstance(mechanism, ClosedLoopModel):
        if use_armature is not None and use_armature != mechanism.use_armature:
            raise ValueError(f"use_armature={use_armature} but the model was built with use_armature="
                             f"{mechanism.use_armature}; build it again with build_closed_loop_model")
        clm = mechanism
    else:
        clm = build_closed_loop_model(mechanism, use_armature=True if use_armature is None else use_armature)
    return solve_model(clm, samples, progress=progress, initial_positions=initial_positions,
                       check_joint_limits=check_joint_limits, condition_number_bound=condition_number_bound)

__all__ = ["INDETERMINATE_TOL", "solve", "solve_model"]
