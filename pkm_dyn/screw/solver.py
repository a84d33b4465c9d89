r"""The screw-theory solver: the paper's Eqs. (1)-(10) along a task trajectory.

``solve`` runs the whole method: position analysis (:mod:`.position`), the limb kinematics
``J_i, W, A, P_i`` and the platform twist and accelerator (:mod:`.kinematics`, Eq. 1), body
twists and accelerators with the partial screws (Eqs. 2-5), and the virtual-work balance
(:mod:`.dynamics`, Eqs. 6-10). ``solve_joint_state`` starts from given tree joint positions,
rates and accelerations instead (for a serial robot, a one-limb mechanism, it is inverse
dynamics). Every step is batched over the samples. No module here imports pinocchio.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ..description import Description
from ..errors import SampleError
from ..finite import require_finite
from ..joint_reactions import JointReactions
from ..results import ForceSeries, Progress
from ..trajectory import TaskSamples
from .chains import PLATFORM, Body, ScrewModel, compile_description
from .dynamics import PaperAssumptions, dynamic_bodies, gravity_wrenches, inertial_wrench
from .indeterminacy import CHECK_SAMPLES, Indeterminacy, owner_indeterminacy, sample_configuration
from .kinematics import MAX_CONDITION_NUMBER, Configuration, Motion, adjoint_transpose_apply, body_motions, \
    check_home, configuration, motion_from_joints, motion_from_task
from .loads import external_wrench_A_K
from .reactions import BodyLoad, body_joint_loads, joint_reactions, limb_wrenches, platform_residual
from .position import PositionSolution, position_analysis, residual_maxima, velocity_residuals


@dataclass(frozen=True)
class ScrewResult:
    """What the screw solver computed along a trajectory (N samples).

    Attributes:
        forces: F_a and F_c (solver ``"screw"``).
        assumptions: the simplifications the forces were computed under.
        joint_names: the tree joints, ``Description.joint_order``.
        joint_positions, joint_velocities, joint_accelerations: (N, n) [rad, m, /s, /s^2]; rates
            and accelerations from the first limb chain that holds each joint (0 for a joint on
            no limb's chain).
        qdot, qddot: ``(qdot_a; qdot_c)`` and ``(qddot_a; qddot_c)`` (N, 6) (Eq. 1).
        platform_twist_K, platform_accelerator_K: ``$t`` and ``Acc`` at A in K axes (N, 6).
        limb_names: limb order of ``condition_J``.
        condition_W (N,), condition_J (N, limbs), condition_task (N,): 2-norm condition numbers
            (``condition_task`` NaN from :func:`solve_joint_state`, which does not use it).
        body_names: the bodies of the dynamics (massive links kept under ``assumptions``).
        body_twists_L: each body's twist in its link frame (N, B, 6) [m/s, rad/s].
        body_accelerators_L: each body's accelerator in its link frame (N, B, 6)
            [m/s^2, rad/s^2] (the time derivative of ``body_twists_L``).
        body_R_K, body_p_K: each body's link rotation (N, B, 3, 3) and origin (N, B, 3) in K [m].
        closure_residual: largest |closure residual| per sample (N,) [m; rad for weld rotation
            rows] at the solved positions (<= ``position.RESIDUAL_TOL`` from :func:`solve`).
        task_residual_m: largest |task coordinate - target| per sample (N,) [m] (NaN from
            :func:`solve_joint_state`, which has no target).
        closure_velocity_residual: largest |d(closure)/dq qdot| per sample (N,) [m/s, rad/s]
            with the tree joint rates ``joint_velocities``: the limbs' rates close every loop.
        task_velocity_residual: largest |d(task)/dq qdot - xdot| per sample (N,) [m/s] (NaN
            from :func:`solve_joint_state`).
        constraint_twist_residual: largest |w_c . $t| over the constraint wrenches per sample
            (N,) [m/s, rad/s]: ``W_c^T $t = A_c qdot_c = 0`` in real motion (Eq. 1).
        reactions: every real joint's reaction (:mod:`.reactions`, docs/joint_reactions.md).
        external_wrench_A_K: the process wrench on the platform about A in K' (N, 6) [N, N m]
            (zeros without one).
        limb_wrenches_A_K: each limb's wrench on the platform about A in K' (N, limbs, 6).
        platform_balance_residual: max |sum of the limbs' wrenches + platform bodies' wrenches +
            process wrench| per sample (N,) [N, N m] (zero up to round-off: a check).
        indeterminate_constraints: the F_c channels (virtual joint names) whose values depend on
            the choice of ``body_owners`` (statically indeterminate), from the screw method's
            own analysis (:mod:`.indeterminacy`); ``indeterminacy_note`` says so in a sentence.
    """

    forces: ForceSeries
    assumptions: PaperAssumptions
    joint_names: tuple[str, ...]
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    joint_accelerations: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    platform_twist_K: np.ndarray
    platform_accelerator_K: np.ndarray
    limb_names: tuple[str, ...]
    condition_W: np.ndarray
    condition_J: np.ndarray
    condition_task: np.ndarray
    body_names: tuple[str, ...]
    body_twists_L: np.ndarray
    body_accelerators_L: np.ndarray
    body_R_K: np.ndarray
    body_p_K: np.ndarray
    closure_residual: np.ndarray
    task_residual_m: np.ndarray
    closure_velocity_residual: np.ndarray
    task_velocity_residual: np.ndarray
    constraint_twist_residual: np.ndarray
    reactions: JointReactions | None = None
    external_wrench_A_K: np.ndarray | None = None
    limb_wrenches_A_K: np.ndarray | None = None
    platform_balance_residual: np.ndarray | None = None
    indeterminate_constraints: tuple[str, ...] = ()
    indeterminacy_note: str = ""

    @property
    def max_condition_number(self) -> float:
        """Largest condition number of ``W``, any ``J_i`` or the task matrix (where used) over
        the samples."""
        task = self.condition_task[~np.isnan(self.condition_task)]
        values = [self.condition_W.max(initial=0.0), self.condition_J.max(initial=0.0), task.max(initial=0.0)]
        return float(max(values))


class _Stages:
    """Wall seconds per stage (``time.perf_counter``) added into a caller's dict, or nothing."""

    def __init__(self, seconds: dict[str, float] | None) -> None:
        self.seconds = seconds
        self.name = ""
        self.start = 0.0

    def __call__(self, name: str) -> "_Stages":
        self.name = name
        return self

    def __enter__(self) -> "_Stages":
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.seconds is not None:
            self.seconds[self.name] = self.seconds.get(self.name, 0.0) + (time.perf_counter() - self.start)


@dataclass(frozen=True)
class _BodyKinematics:
    """Every kept body's motion, stacked over the bodies (B) in the order of ``bodies``: the
    adjoint K' -> K^L as the link rotations ``R_KL`` (N, B, 3, 3) and offsets ``r`` (N, B, 3)
    (:func:`.kinematics.body_motions`)
    and the twist and accelerator in K^L (N, B, 6) (Eqs. 2-4)."""

    bodies: tuple[Body, ...]
    inertias: np.ndarray
    R_KL: np.ndarray
    offset_L: np.ndarray
    twist_L: np.ndarray
    accelerator_L: np.ndarray


def _body_kinematics(model: ScrewModel, config: Configuration, motion: Motion,
                     assumptions: PaperAssumptions) -> _BodyKinematics:
    """Eqs. (2)-(4) for every kept body at once (:func:`.kinematics.body_motions`)."""
    bodies, inertias = dynamic_bodies(model, assumptions)
    return _BodyKinematics(bodies, inertias, *body_motions(model, config, motion, bodies))


def _kinematic_checks(model: ScrewModel, config: Configuration, motion: Motion, task: TaskSamples | None
                      ) -> dict[str, np.ndarray]:
    """Tree joint rates and accelerations and the position / velocity residual checks of
    :class:`ScrewResult`."""
    count = config.W.shape[0]
    f = model.dof
    n = len(model.joint_names)
    rates, accelerations = np.zeros((count, n)), np.zeros((count, n))
    filled = np.zeros(n, dtype=bool)
    for li, limb in enumerate(model.limbs):
        for ci, cj in enumerate(limb.joints):
            if cj.kind == "tree" and not filled[cj.tree_index]:
                rates[:, cj.tree_index] = motion.limb_rates[li][:, ci]
                accelerations[:, cj.tree_index] = motion.limb_accelerations[li][:, ci]
                filled[cj.tree_index] = True
    placements = (config.link_R, config.link_p)
    if task is None:
        closure_residual, _ = residual_maxima(model, *placements, np.zeros((count, f)))
        task_residual = np.full(count, np.nan)
    else:
        closure_residual, task_residual = residual_maxima(model, *placements, task.position)
    closure_velocity, task_velocity = velocity_residuals(model, config.joint_positions, rates,
                                                         None if task is None else task.velocity, placements)
    constraint_twist = np.abs((np.swapaxes(config.W[:, :, f:], -1, -2) @ motion.platform_twist_K[..., None])[..., 0]
                              ).max(axis=1, initial=0.0)
    return dict(joint_velocities=rates, joint_accelerations=accelerations, closure_residual=closure_residual,
                task_residual_m=task_residual, closure_velocity_residual=closure_velocity,
                task_velocity_residual=task_velocity, constraint_twist_residual=constraint_twist)


def _dynamics(model: ScrewModel, config: Configuration, motion: Motion, kin: _BodyKinematics,
              checks: dict[str, np.ndarray], assumptions: PaperAssumptions, time_s: np.ndarray,
              description: Description, indeterminacy: bool = True) -> ScrewResult:
    # an overflow (a mass of 1e300 under a gravity of 1e308) is not left to a RuntimeWarning:
    # each body's results are checked right below and an inf or NaN is a NonFiniteError that
    # names the body, the sample and its time
    with np.errstate(over="ignore", invalid="ignore"):
        return _dynamics_checked(model, config, motion, kin, checks, assumptions, time_s, description, indeterminacy)


def _require_finite_bodies(kin: _BodyKinematics, wrench_L: np.ndarray, time_s: np.ndarray) -> None:
    """The per-body finiteness checks, body by body as they are named (only when one fails)."""
    if np.isfinite(kin.twist_L).all() and np.isfinite(kin.accelerator_L).all() and np.isfinite(wrench_L).all():
        return
    for b, body in enumerate(kin.bodies):
        require_finite(kin.twist_L[:, b], time_s, f"body {body.link!r}: its twist")
        require_finite(kin.accelerator_L[:, b], time_s, f"body {body.link!r}: its accelerator")
        require_finite(wrench_L[:, b], time_s, f"body {body.link!r} (mass {body.mass_kg:.6g} kg): its inertial + "
                                               "gravity wrench (Eqs. 6-7)")


def _dynamics_checked(model: ScrewModel, config: Configuration, motion: Motion, kin: _BodyKinematics,
                      checks: dict[str, np.ndarray], assumptions: PaperAssumptions, time_s: np.ndarray,
                      description: Description, indeterminacy: bool = True) -> ScrewResult:
    count = time_s.shape[0]
    bodies = kin.bodies
    link_indices = [b.link_index for b in bodies]
    masses = np.array([b.mass_kg for b in bodies], dtype=float)
    coms = np.array([b.com_m for b in bodies], dtype=float).reshape(-1, 3)
    # Eqs. (6)-(7), every body at once: (N, B, 6) in each body's frame K^L
    wrench_L = inertial_wrench(kin.inertias, kin.twist_L, kin.accelerator_L) + gravity_wrenches(
        masses, coms, config.link_R[:, link_indices], description.gravity_m_s2)
    _require_finite_bodies(kin, wrench_L, time_s)
    wrench_A = adjoint_transpose_apply(kin.R_KL, kin.offset_L, wrench_L)  # about A in K'
    loads = [BodyLoad(body, wrench_A[:, b], wrench_L[:, b]) for b, body in enumerate(bodies)]
    # Eqs. (9)-(10) without forming the partial screws: T_b^T wrench_L = P_i^T (J_i[:, :j_a]^T
    # Ad_b^T wrench_L) for a limb body, (W^-T A)^T Ad_b^T wrench_L for a platform body; summed
    # per limb first (the limbs' joint loads, also step 1 of the reactions)
    body_loads = body_joint_loads(model, config, loads)
    platform = [b for b, body in enumerate(bodies) if body.owner == PLATFORM]
    # Eq. (8) with the process wrench's virtual work: T_p = W^-T A in K'
    external = external_wrench_A_K(model, config, time_s)
    on_platform = wrench_A[:, platform].sum(axis=1) + external
    F = -(body_loads[:, :, None, :] @ config.P_all)[:, :, 0].sum(axis=1)
    F -= (np.swapaxes(config.W_invT_A, -1, -2) @ on_platform[..., None])[..., 0]
    require_finite(F, time_s, "the generalized forces F = (F_a; F_c) (Eq. 10)")
    joint_forces = F.copy()  # what the joints transmit: F_a less the armature term
    limb_w = limb_wrenches(model, config, joint_forces, loads, body_loads)
    reactions = joint_reactions(model, config, joint_forces, loads, time_s, limb_w)
    balance = np.abs(platform_residual(model, limb_w, loads, external)).max(axis=1)
    require_finite(reactions.wrench_K, time_s, "the joint reactions")
    f = model.dof
    if not assumptions.neglect_armature:
        F[:, :f] += model.armature * motion.qddot[:, :f]
    require_finite(F, time_s, "the generalized forces F = (F_a; F_c) with the armature (Eq. 10)")

    owners = owner_indeterminacy(model, sample_configuration(config)) if indeterminacy else None
    forces = ForceSeries(
        solver="screw", mechanism=description.name, time_s=np.asarray(time_s, dtype=float), F_a=F[:, :f],
        F_c=F[:, f:], actuator_names=tuple(description.actuated_joints),
        actuator_units=description.actuator_units, constraint_names=tuple(vj.name for _, vj in description.virtual_joints),
        constraint_units=description.constraint_units,
    )
    return ScrewResult(
        forces=forces, assumptions=assumptions, joint_names=model.joint_names, joint_positions=config.joint_positions,
        qdot=motion.qdot, qddot=motion.qddot,
        platform_twist_K=motion.platform_twist_K, platform_accelerator_K=motion.platform_accelerator_K,
        limb_names=tuple(limb.name for limb in model.limbs), condition_W=config.condition_W,
        condition_J=config.condition_J, condition_task=config.condition_task,
        body_names=tuple(b.link for b in bodies),
        body_twists_L=kin.twist_L, body_accelerators_L=kin.accelerator_L,
        body_R_K=config.link_R[:, link_indices], body_p_K=config.link_p[:, link_indices],
        reactions=reactions, external_wrench_A_K=external, limb_wrenches_A_K=np.stack(limb_w, axis=1),
        platform_balance_residual=balance,
        indeterminate_constraints=owners.constraints if owners else (),
        indeterminacy_note=owners.note if owners else "", **checks,
    )


#: Samples per block of the kinematics and dynamics after the position analysis. Each sample's
#: results are independent of the others', and blocks of about a thousand keep the batched
#: temporaries small enough to be reused from the heap and held in cache, instead of fresh
#: pages of memory for every (N, ...) array. A block that meets a sample error (a singular pose,
#: an overflow) makes the whole trajectory run again as one block, which raises the error its
#: checks find first, in their order (every sample's J_i, then W, then the task matrix, ...),
#: naming that sample and its time, exactly as without blocks.
BLOCK_SAMPLES = 1024


def _after_positions(model: ScrewModel, solution: PositionSolution, samples: TaskSamples,
                     assumptions: PaperAssumptions, description: Description, max_condition_number: float,
                     stage: _Stages, block: int) -> ScrewResult:
    """Eqs. (1)-(10) after the position analysis, in blocks of ``block`` samples, merged."""
    count = samples.count
    parts = []
    for start in range(0, count, block):
        part = slice(start, min(count, start + block))
        sub = samples if block >= count else TaskSamples(
            time_s=samples.time_s[part], position=samples.position[part], velocity=samples.velocity[part],
            acceleration=samples.acceleration[part])
        with stage("kinematics"):
            config = configuration(model, solution.q[part], sub.time_s, max_condition_number,
                                   placements=(solution.link_R[part], solution.link_p[part]))
            motion = motion_from_task(model, config, sub.velocity, sub.acceleration)
            require_finite(motion.platform_twist_K, sub.time_s, "the platform twist $t (Eq. 1)")
            require_finite(motion.platform_accelerator_K, sub.time_s, "the platform accelerator Acc (Eq. 1)")
            kin = _body_kinematics(model, config, motion, assumptions)
            checks = _kinematic_checks(model, config, motion, sub)
        with stage("dynamics"):
            parts.append(_dynamics(model, config, motion, kin, checks, assumptions, sub.time_s, description,
                                   indeterminacy=block >= count))
    if len(parts) == 1:
        return parts[0]
    with stage("dynamics"):
        # the indeterminacy criterion at its evenly spaced samples of the whole trajectory
        index = np.unique(np.linspace(0, count - 1, min(count, CHECK_SAMPLES)).round().astype(int))
        config = configuration(model, solution.q[index], samples.time_s[index], max_condition_number,
                               placements=(solution.link_R[index], solution.link_p[index]))
        return _concatenate(parts, owner_indeterminacy(model, sample_configuration(config)))


def _concatenate(parts: list[ScrewResult], owners: Indeterminacy) -> ScrewResult:
    """One :class:`ScrewResult` from the results of consecutive blocks of samples."""
    first = parts[0]

    def cat(values: list) -> object:
        return np.concatenate(values) if isinstance(values[0], np.ndarray) else values[0]

    fields = {name: cat([getattr(part, name) for part in parts]) for name in first.__dataclass_fields__
              if name not in ("forces", "reactions")}
    forces = replace(first.forces, **{name: np.concatenate([getattr(part.forces, name) for part in parts])
                                      for name in ("time_s", "F_a", "F_c")})
    reactions = None
    if first.reactions is not None:
        flagged = {name for part in parts for name in part.reactions.indeterminate}
        constrained = {name for part in parts for name in part.reactions.indeterminate_constraints}
        reactions = replace(
            first.reactions,
            **{name: np.concatenate([getattr(part.reactions, name) for part in parts])
               for name in ("time_s", "wrench_K", "wrench_child", "origin_K", "R_K_child")},
            indeterminate=tuple(name for name in first.reactions.names if name in flagged),
            indeterminate_constraints=tuple(name for name in first.forces.constraint_names if name in constrained))
    fields.update(forces=forces, reactions=reactions, indeterminate_constraints=owners.constraints,
                  indeterminacy_note=owners.note)
    return ScrewResult(**fields)


def solve(description: Description, samples: TaskSamples, *, assumptions: PaperAssumptions = PaperAssumptions.none(),
          progress: Progress | None = None, max_condition_number: float = MAX_CONDITION_NUMBER,
          model: ScrewModel | None = None, stage_seconds: dict[str, float] | None = None) -> ScrewResult:
    r"""Actuation forces F_a and constraint intensities F_c along ``samples`` (Eqs. 1-10).

    Args:
        description: the mechanism (URDF + sidecar, through the loader).
        samples: task positions, velocities and accelerations (N, f) [m, m/s, m/s^2].
        assumptions: the paper's simplifications to apply (default: none).
        progress: called as ``progress(done, total)`` while the samples are solved.
        max_condition_number: bound on the condition numbers of ``J_i``, ``W`` and the task matrix.
        model: a precompiled ``compile_description(description)`` to reuse.
        stage_seconds: when given, the wall seconds (``time.perf_counter``) spent in each stage
            are added to its keys (``dict[key] = dict.get(key, 0.0) + seconds``): ``"positions"``
            (the position analysis), ``"kinematics"`` (the home check, ``J_i``, ``W``, ``A``,
            ``P_i``, twists, accelerators and partial screws, Eqs. 1-5, and the residual checks),
            ``"dynamics"`` (Eqs. 6-10, F_c, the joint reactions, the balance check, the
            indeterminacy analysis). The results do not depend on it.

    Raises:
        DescriptionError: ``J_i``, ``W`` or the task matrix is singular already at the
            description's home configuration (dependent joints or task coordinates).
        WorkspaceError: a sample's pose is unreachable, its loops do not close to
            ``position.RESIDUAL_TOL``, or a joint leaves its URDF limits (names the sample and time).
        SingularityError: a singular ``W``, ``J_i`` or task matrix (sample, time, condition).
        NonFiniteError: an intermediate result (a body's wrench, F) overflowed (sample, time,
            body). Every sample error names the description's sidecar file.
    """
    stage = _Stages(stage_seconds)
    model = model if model is not None else compile_description(description)
    with stage("kinematics"):
        check_home(model, max_condition_number)
    try:
        for name in ("position", "velocity", "acceleration"):
            require_finite(getattr(samples, name), samples.time_s, f"the task {name}")
        with stage("positions"):
            solution = position_analysis(model, samples, progress=progress)
        try:  # in blocks of samples (faster); a sample error: again as one block, for the error
            result = _after_positions(model, solution, samples, assumptions, description, max_condition_number,
                                      stage, BLOCK_SAMPLES)
        except SampleError:
            if samples.count <= BLOCK_SAMPLES:
                raise
            result = _after_positions(model, solution, samples, assumptions, description, max_condition_number,
                                      stage, samples.count)
    except SampleError as error:
        raise error.located(description.sidecar_path) from None
    if progress is not None:
        progress(samples.count, samples.count)
    return result


def solve_joint_state(description: Description, positions: np.ndarray, velocities: np.ndarray,
                      accelerations: np.ndarray, *, assumptions: PaperAssumptions = PaperAssumptions.none(),
                      time_s: np.ndarray | None = None, max_condition_number: float = MAX_CONDITION_NUMBER,
                      model: ScrewModel | None = None) -> ScrewResult:
    r"""F from tree joint positions, rates and accelerations (N, n) in ``Description.joint_order``
    [rad, m, /s, /s^2] instead of a task trajectory: the platform twist and accelerator come from
    the limb that reaches the platform through the tree, then Eqs. (1)-(10) as in :func:`solve`.
    The state must respect the closures. For a serial robot (one limb, six actuated joints, no
    closure) F_a is its inverse dynamics ``tau = M(q) qddot + C(q, qdot) qdot + g(q)``.

    Raises:
        DescriptionError: a singular ``J_i`` or ``W`` that is singular by construction (also at
            the description's home and around it: dependent joints).
        SingularityError: as in :func:`solve`.
    """
    model = model if model is not None else compile_description(description)
    q = np.atleast_2d(np.asarray(positions, dtype=float))
    times = np.zeros(q.shape[0]) if time_s is None else np.asarray(time_s, dtype=float)
    try:
        config = configuration(model, q, times, max_condition_number, use_task=False)
        motion = motion_from_joints(model, config, np.atleast_2d(velocities), np.atleast_2d(accelerations))
        kin = _body_kinematics(model, config, motion, assumptions)
        checks = _kinematic_checks(model, config, motion, None)
        return _dynamics(model, config, motion, kin, checks, assumptions, times, description)
    except SampleError as error:
        raise error.located(description.sidecar_path) from None


__all__ = ["ScrewResult", "solve", "solve_joint_state"]
