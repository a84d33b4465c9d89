r"""Solve a description along a task trajectory with the Pinocchio closed-loop model.

The samples are solved in passes; each pass does only Pinocchio calls per sample, storing their
outputs, and the linear algebra of all samples is then done at once in numpy:

1. positions (:meth:`.kinematics.KinematicsWorkspace.path`), in time order: Newton on the
   closures and task coordinates, warm-started from an Adams-Bashforth prediction off the
   previous samples' positions and velocities, and each sample's velocity ``v = K^+ (0; xdot)``
   from K at its solution (and the joint placements of its ``computeJointJacobians``); then the joint limits and the poses of the angle coordinates;
2. kinematics: the condition numbers of K; ``forwardKinematics(q, v, 0)`` per sample (the
   closure drifts gamma, ``J v`` and the task frames' motion); the accelerations
   ``K a = (-gamma; xddot - drift_t)``; the residual floors;
3. dynamics: ``rnea`` per sample, the joint wrenches kept with the placements the position
   analysis recorded (:mod:`.joint_loads`); then ``[S J^T] [F_a; lambda] = tau``, F_c, the residuals and the
   indeterminacy analysis (:mod:`.dynamics`) and the joint reactions (:mod:`.reactions`).

Every check of a sample (Newton, limits, poses, condition numbers, residual floors, finite
values) is made on every sample, and the error raised is the one the first failing sample meets
first, in the order above: the same error a sample-by-sample solve would raise. Shares no
kinematics or dynamics code with the screw-theory solver.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping

import numpy as np

from ..description import Description
from ..errors import NonFiniteError, SampleError
from ..finite import first_non_finite, require_finite
from ..joint_reactions import JointReactions
from ..results import ForceSeries, Progress
from ..trajectory import TaskSamples
from .dynamics import Dynamics
from .kinematics import (
    CONDITION_NUMBER_BOUND, KinematicsWorkspace, factor, first_floor_failure, first_limit_violation, first_singular_K,
    solve_stack,
)
from .joint_loads import tree_loads
from .model import ClosedLoopModel, build_closed_loop_model
from .reactions import INDETERMINATE_TOL as REACTION_INDETERMINATE_TOL, Reactions
from .result import PinocchioResult, Residuals

#: A null-space basis entry (orthonormal basis, entries O(1) where it acts, ~1e-15 of round-off
#: elsewhere) or an F_c sensitivity (N or N m per N: lever arms of order 1 m) above this marks an
#: indeterminate closure row / F_c component [-].
INDETERMINATE_TOL = 1e-6

#: Stage keys of ``stage_seconds``: the position analysis; velocities and accelerations; the
#: inverse dynamics with reactions, indeterminacy and checks.
STAGES = ("positions", "kinematics", "dynamics")
#: Share of the progress bar each pass over the samples fills (the rest: the batched stages).
PROGRESS_SHARES = {"positions": (0.0, 0.55), "kinematics": (0.55, 0.75), "dynamics": (0.75, 0.98)}


def _indeterminacy_note(rows: tuple[str, ...], constraints: tuple[str, ...], null_dim: int) -> str:
    if not rows:
        return "determinate: [S J^T] has full column rank, lambda and F_c are unique"
    return (
        f"statically indeterminate: the closures are redundant ({null_dim} self-equilibrated closure-force "
        f"direction(s)); closure rows {', '.join(rows)} are indeterminate and lambda is the minimum-norm "
        f"solution; F_c component(s) {', '.join(constraints) or 'none'} depend on that choice; F_a is determinate"
    )


class _FirstFailure:
    """The earliest failing sample met so far and its error. Checks are offered in the order a
    sample-by-sample solve makes them, so at equal samples the first offered wins."""

    def __init__(self, count: int, error: SampleError | None) -> None:
        self.count = count  # samples before the first failure (all of them when none)
        self.error = error

    def offer(self, error: SampleError | None) -> None:
        """``error``: a check's error at its first failing sample, or None."""
        if error is not None and error.sample < self.count:
            self.count, self.error = error.sample, error

    def raise_if_none_left(self) -> None:
        """Raise the error when it is at sample 0 (no sample is left to check before it)."""
        if self.error is not None and self.count == 0:
            raise self.error


def _progress(progress: Progress | None, n: int) -> Callable[[str], Callable[[float], None]]:
    """``stage(name)(fraction)`` reports (done, n) within the stage's share of the bar."""
    last = [0]

    def stage(name: str) -> Callable[[float], None]:
        low, high = PROGRESS_SHARES[name]

        def report(fraction: float) -> None:
            done = min(n - 1, int(n * (low + (high - low) * fraction)))
            if progress is not None and done > last[0]:
                last[0] = done
                progress(done, n)
        return report
    return stage


def solve_model(
    clm: ClosedLoopModel,
    samples: TaskSamples,
    *,
    progress: Progress | None = None,
    initial_positions: Mapping[str, float] | None = None,
    check_joint_limits: bool = True,
    condition_number_bound: float = CONDITION_NUMBER_BOUND,
    stage_seconds: dict[str, float] | None = None,
) -> PinocchioResult:
    """Solve ``samples`` on an already built closed-loop model (see :func:`solve`)."""
    seconds: dict[str, float] = {}
    try:
        return _solve_model(clm, samples, progress=progress, initial_positions=initial_positions,
                            check_joint_limits=check_joint_limits, condition_number_bound=condition_number_bound,
                            seconds=seconds)
    except SampleError as error:
        raise error.located(clm.description.sidecar_path) from None
    finally:
        if stage_seconds is not None:
            for key in STAGES:
                stage_seconds[key] = stage_seconds.get(key, 0.0) + seconds.get(key, 0.0)


def _row_max_abs(values: np.ndarray) -> np.ndarray:
    flat = np.abs(values.reshape(values.shape[0], int(np.prod(values.shape[1:]))))
    return flat.max(axis=1) if flat.shape[1] else np.zeros(values.shape[0])


def _first_non_finite_forces(clm: ClosedLoopModel, forces, time_s: np.ndarray) -> NonFiniteError | None:
    """The error of the first sample whose F_a, F_c, lambda or tree-limb wrench is not finite,
    naming the tree joints whose rnea(q, v, a) overflowed (the bodies they carry)."""
    stacked = np.concatenate([forces.F_a, forces.F_c, forces.lambda_, forces.wrench_tree_A_K], axis=1)
    k = first_non_finite(stacked)
    if k is None:
        return None
    bad = [clm.v_names[i] for i in np.flatnonzero(~np.isfinite(forces.tau[k]))]
    where = f"the inverse dynamics rnea(q, v, a) at joint(s) {bad[:3]} (the bodies they carry)" if bad else \
        "the closure forces and F_a, F_c"
    return NonFiniteError(k, float(time_s[k]), f"{where} are not finite (overflow or NaN): the masses, inertias, gravity "
                                               "or motion are too large for double precision")


def _finite_error(values: np.ndarray, time_s: np.ndarray, what: str) -> NonFiniteError | None:
    if values.shape[0] == 0:
        return None
    try:
        require_finite(values, time_s, what)
    except NonFiniteError as error:
        return error
    return None


def _solve_model(
    clm: ClosedLoopModel,
    samples: TaskSamples,
    *,
    progress: Progress | None,
    initial_positions: Mapping[str, float] | None,
    check_joint_limits: bool,
    condition_number_bound: float,
    seconds: dict[str, float],
) -> PinocchioResult:
    description = clm.description
    n, f, m = samples.count, clm.dof, clm.closure_rows
    if samples.position.shape[1] != f:
        raise ValueError(f"the samples have {samples.position.shape[1]} task coordinates, the mechanism {f}")
    clock = time.perf_counter
    stage = _progress(progress, n)
    t, x, xd, xdd = samples.time_s, samples.position, samples.velocity, samples.acceleration
    for name, values in (("position", x), ("velocity", xd), ("acceleration", xdd)):
        require_finite(values, t, f"the task {name}")
    bound = float(condition_number_bound)

    # 1. positions (and velocities, which the Newton predictor of the next sample uses)
    start = clock()
    kin = KinematicsWorkspace(clm, condition_number_bound=bound, check_joint_limits=check_joint_limits)
    q_from = clm.configuration(dict(initial_positions)) if initial_positions is not None else clm.q_home
    x_from = kin.task_values(q_from, near=x[0]) if n else kin.task_values(q_from)
    seconds["positions"] = clock() - start
    path = kin.path(samples, q_from, x_from, report=stage("positions"), seconds=seconds)
    start = clock()
    first = _FirstFailure(path.count, path.error)
    if check_joint_limits:
        first.offer(first_limit_violation(clm, path.q[:first.count], t))
    if path.task_rotation is not None:
        first.offer(kin.task_functions.first_singular_pose(path.task_rotation[:first.count], t))
    seconds["positions"] += clock() - start
    first.raise_if_none_left()

    # 2. accelerations and the kinematic residuals
    start = clock()
    count = first.count
    K = path.K[:count]
    factored = factor(K)
    cond_K = factored.condition
    first.offer(first_singular_K(cond_K, bound, t))
    first.raise_if_none_left()
    count = first.count
    K, factored, cond_K = K[:count], factored.head(count), cond_K[:count]
    Q, V = path.q[:count], path.v[:count]
    Jv, gamma, frame_v, frame_a = kin.drifts(Q, V, report=stage("kinematics"))
    slot = kin.task_frame_slot
    rotation = None if path.task_rotation is None else path.task_rotation[:count]
    rates, drift_t = kin.task_functions.rates_and_drifts(rotation, frame_v[:, slot], frame_a[:, slot])
    Acc = solve_stack(K, factored, np.concatenate([-gamma, xdd[:count] - drift_t], axis=1))
    J, J_t = K[:, :m], K[:, m:]
    res = {
        "closure_position": _row_max_abs(path.phi[:count, :m]), "task_position": _row_max_abs(path.phi[:count, m:]),
        "closure_velocity": _row_max_abs(Jv), "task_velocity": _row_max_abs(rates - xd[:count]),
        # J a + gamma = Pinocchio's constraint_acceleration_error at (q, v, a): the same sum
        "closure_acceleration": _row_max_abs(np.einsum("nij,nj->ni", J, Acc) + gamma),
        "task_acceleration": _row_max_abs(np.einsum("nij,nj->ni", J_t, Acc) + drift_t - xdd[:count]),
    }
    first.offer(first_floor_failure(v=V, a=Acc, residuals=res, cond=cond_K, bound=bound, time_s=t))
    count = first.count
    seconds["kinematics"] += clock() - start
    first.raise_if_none_left()

    # 3. inverse dynamics and joint reactions
    start = clock()
    loads = tree_loads(clm, Q[:count], V[:count], Acc[:count], path.joints, report=stage("dynamics"))
    process = description.loads.process_wrench
    process_samples = process.sample(t[:count]) if process is not None else None
    dynamics = Dynamics(clm, condition_number_bound=bound)
    forces, error = dynamics.solve(loads, J[:count], t, process_samples)
    first.offer(error)
    first.raise_if_none_left()
    first.offer(_finite_error(V[:count], t, "the tree velocity v"))
    first.offer(_finite_error(Acc[:count], t, "the tree acceleration a"))
    first.offer(_first_non_finite_forces(clm, forces, t))
    reactions = Reactions(clm)
    R_K, R_child, R_origin, R_rot, R_sensitivity = reactions.solve(loads, forces)
    first.offer(_finite_error(R_K[:first.count], t, "the joint reactions"))
    if first.error is not None:
        seconds["dynamics"] = clock() - start
        raise first.error

    labels = clm.lambda_labels
    null = forces.nullspace_lambda
    null_dim = null.shape[2] if null.size else 0
    row_weight = np.linalg.norm(null, axis=2).max(axis=0) if null.size else np.zeros(m)
    sensitivity = np.linalg.norm(forces.F_c_sensitivity, axis=2).max(axis=0) if null.size else \
        np.zeros(len(clm.virtual_joints))
    rows = tuple(label for label, w in zip(labels, row_weight) if w > INDETERMINATE_TOL)
    names = tuple(spec.name for spec in clm.virtual_joints)
    constraints = tuple(name for name, s in zip(names, sensitivity) if s > INDETERMINATE_TOL)
    result_forces = ForceSeries(
        solver="pinocchio", mechanism=description.name, time_s=np.array(t, dtype=float), F_a=forces.F_a, F_c=forces.F_c,
        actuator_names=tuple(description.actuated_joints), actuator_units=description.actuator_units,
        constraint_names=names, constraint_units=description.constraint_units,
    )
    residuals = Residuals(newton_iterations=path.iterations, kkt=forces.kkt_residual, fext=forces.fext_residual,
                          condition_kinematics=cond_K, condition_dynamics=forces.condition_number, **res)
    joint_reactions = JointReactions(
        solver="pinocchio", time_s=np.array(t, dtype=float), joints=reactions.joints, wrench_K=R_K, wrench_child=R_child,
        origin_K=R_origin, R_K_child=R_rot,
        indeterminate=tuple(rj.name for rj, value in zip(reactions.joints, R_sensitivity) if value > REACTION_INDETERMINATE_TOL),
        indeterminate_constraints=constraints)
    result = PinocchioResult(
        forces=result_forces, joint_names=clm.joint_names, q_names=clm.q_names, q=Q, v_names=clm.v_names,
        v_units=clm.v_units, v=V, a=Acc, lambda_labels=labels, lambda_units=clm.lambda_units, lambda_=forces.lambda_,
        wrench_tree_A_K=forces.wrench_tree_A_K, residuals=residuals, indeterminate=rows,
        indeterminate_constraints=constraints, F_c_sensitivity=sensitivity,
        indeterminacy_note=_indeterminacy_note(rows, constraints, null_dim),
        max_condition_number=float(max(np.max(cond_K), np.max(forces.condition_number))) if n else 0.0,
        condition_number_bound=bound, use_armature=clm.use_armature, reactions=joint_reactions,
    )
    seconds["dynamics"] = clock() - start
    if progress is not None:
        progress(n, n)
    return result


def solve(
    mechanism: Description | ClosedLoopModel,
    samples: TaskSamples,
    *,
    progress: Progress | None = None,
    use_armature: bool | None = None,
    initial_positions: Mapping[str, float] | None = None,
    check_joint_limits: bool = True,
    condition_number_bound: float = CONDITION_NUMBER_BOUND,
    stage_seconds: dict[str, float] | None = None,
) -> PinocchioResult:
    r"""Actuator forces F_a and constraint intensities F_c of a mechanism along ``samples``.

    Args:
        mechanism: the mechanism, as a description (URDF + sidecar; the model is built here) or
            as a model already built by :func:`~pkm_dyn.pinocchio_model.build_closed_loop_model`
            (its home closure, rank and mobility were checked then and are not checked again;
            ``clm.rank``, ``clm.rows``, ``clm.nv``, ``clm.mobility`` hold them).
        samples: task coordinates, their rates and accelerations per sample [m, m/s, m/s^2].
        progress: called as ``progress(done, total)`` (total: the number of samples) about a
            hundred times, over the passes of the solve; ``(total, total)`` once, at the end.
        use_armature: apply the description's reflected rotor / lead-screw inertia. Default
            (None): yes for a description, as built for a model; a model built the other way
            raises ``ValueError`` (rebuild it instead).
        initial_positions: joint name -> position [rad, m] to start Newton from at the first
            sample (default: the description's home, closures refined).
        check_joint_limits: reject samples whose solution leaves a URDF position limit.
        condition_number_bound: condition number of K or [S J^T] past which a pose is singular
            (default :data:`~pkm_dyn.pinocchio_model.kinematics.CONDITION_NUMBER_BOUND`).
        stage_seconds: when given, the wall time [s] (``time.perf_counter``) of each stage is
            added to it, ``stage_seconds[key] = stage_seconds.get(key, 0.0) + seconds``, under
            the keys ``"positions"`` (closed-loop position analysis), ``"kinematics"``
            (velocities, accelerations) and ``"dynamics"`` (rnea, the KKT solve, F_c, reactions,
            indeterminacy, checks); building the model from a description is in none of them.

    Raises:
        DescriptionError: (description only) the home cannot be closed, or the mobility differs
            from the number of actuators.
        WorkspaceError: Newton does not converge, or a joint limit is left (sample, time, residual).
        SingularityError: K or [S J^T] has a condition number over ``condition_number_bound``.
        KinematicsError: a residual floor failed at a well-conditioned pose (sample, time,
            residual, floor; see :func:`~pkm_dyn.pinocchio_model.kinematics.rate_floors`).
        NonFiniteError: the motion or the forces of a sample overflowed (sample, time, joint).
            Every sample error names the description's sidecar file; it is the error of the
            first failing sample.
    """
    if isinstance(mechanism, ClosedLoopModel):
        if use_armature is not None and use_armature != mechanism.use_armature:
            raise ValueError(f"use_armature={use_armature} but the model was built with use_armature="
                             f"{mechanism.use_armature}; build it again with build_closed_loop_model")
        clm = mechanism
    else:
        clm = build_closed_loop_model(mechanism, use_armature=True if use_armature is None else use_armature)
    return solve_model(clm, samples, progress=progress, initial_positions=initial_positions,
                       check_joint_limits=check_joint_limits, condition_number_bound=condition_number_bound,
                       stage_seconds=stage_seconds)

__all__ = ["INDETERMINATE_TOL", "STAGES", "solve", "solve_model"]
