r"""Closed-loop kinematics along a trajectory on the Pinocchio model.

Unknowns: the tree configuration q (velocity v, acceleration a). Equations, stacked as the
kinematic matrix ``K = [J; J_t]`` ((m + f) x nv):

* positions: the closure errors ``c(q) = 0`` (m rows) and the task residuals
  ``value(q) - x = 0`` (f rows; a position ``axis_K . p_frame`` [m] or an angle of the frame
  [rad], :mod:`.task`), solved by Newton with least-squares steps
  ``dq = -K^+ (c; t - x)``, ``q <- integrate(q, dq)``, warm-started from an Adams-Bashforth
  prediction off the previous samples (:func:`predictor_weights`);
* velocities: ``J v = 0`` and ``J_t v = xdot``, per sample with K at its solution (the
  velocities feed the next sample's prediction);
* accelerations: ``J a + gamma = 0`` and ``J_t a + drift_t = xddot``, with ``gamma`` and the task
  drift (the task accelerations at ``a = 0``, from the frames' classical accelerations) from
  ``forwardKinematics(q, v, 0)`` per sample (:meth:`KinematicsWorkspace.drifts`), then solved
  for all samples at once (:func:`solve_stack`).

The passes over the samples make only Pinocchio calls and small LAPACK solves; the checks run
on all samples at once afterwards (:func:`first_limit_violation`, :func:`first_singular_K`,
:func:`first_floor_failure`), each returning the error of the first sample that fails it.

With redundant closure rows (the shared-frame TriMule) K has more rows than columns but full
column rank; the systems are consistent and the least-squares solution is exact. K losing
column rank is a singular pose: the task coordinates no longer fix the mechanism.

Units: q and v per joint type [rad, m], [rad/s, m/s]; residuals in the units of their rows
(closure rows [m] for points, [m, rad] for welds; task rows [m] or [rad]).

Every sample's residuals are checked against floors (:data:`POSITION_FLOOR`,
:data:`VELOCITY_FLOOR`, :data:`ACCELERATION_FLOOR`); the rate floors scale with the motion (see
:func:`rate_floors`). A failed floor at a pose that passed the conditioning check raises
:class:`~pkm_dyn.errors.KinematicsError` ("residual floor failed"), not a singularity. The
closure acceleration residual is ``J a + gamma`` from the stored J and gamma: the sum that
Pinocchio's ``constraint_acceleration_error`` forms at ``forwardKinematics(q, v, a)``.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from math import sqrt

import numpy as np
import pinocchio as pin
from scipy.linalg.blas import ddot
from scipy.linalg.lapack import dgecon, dgesv, dgetrf, dgetrs, dlange

from ..errors import KinematicsError, SingularityError, WorkspaceError
from ..trajectory import TaskSamples
from .joint_loads import JointPlacements, data_views
from .model import ClosedLoopModel, extracted
from .task import TaskFunctions

#: Bound on the condition number of K and of the force matrix [S J^T] [-]. A solve with
#: condition number kappa keeps about 16 - log10(kappa) significant digits of the double
#: precision inputs (worst-case relative error ~ kappa * 2.2e-16): at the bound about 8 remain,
#: enough for the 1e-6-relative physics checks of the tests and the paper level (5e-2), but only
#: level with the exact-level cross-check (validation: max|res|/peak < 1e-8), which near the
#: bound could fail on round-off alone. Measured along the shipped descriptions' own
#: trajectories (the seven under urdf/, 1001 samples each): K stays within 4.9-31 (Stewart the
#: largest) and [S J^T] within 9-25 (the TriMule paper model: K 5.6-6.2, [S J^T] 14.7-17.4),
#: i.e. worst-case errors under 7e-15, six to seven decades inside the bound, which thus trips
#: only near a genuine singular pose, where the condition number grows without bound. Poses past
#: it are treated as singular: their rates and forces would be dominated by round-off.
CONDITION_NUMBER_BOUND = 1e8

#: Newton stopping tolerance on max |closure and task residual| [m, rad]: ten times below the
#: closure position floor and well above the round-off of coordinates of order 1 m (~1e-16).
NEWTON_TOLERANCE = 1e-13
#: Newton iterations before giving up. Warm-started by the Adams-Bashforth prediction from the
#: previous samples, Newton converges quadratically in 0-3 iterations inside the workspace.
NEWTON_MAX_ITERATIONS = 30
#: Largest Newton step on any coordinate [rad, m]: a trust region that keeps Newton on the
#: assembly branch it starts on (a full step from a poor guess can land on another branch, or
#: on the same pose shifted by 2 pi).
NEWTON_MAX_STEP = 0.2
#: Newton iterations within which a solve counts as converged on the tracked branch: from a
#: guess inside the basin of quadratic convergence, 1e-2 -> 1e-13 takes about four.
QUICK_ITERATIONS = 6
#: Continuation depth: a failed sample is retried by marching from the previous solution in up
#: to 2**MAX_BISECTIONS equal task steps before it is reported as outside the workspace.
MAX_BISECTIONS = 6
#: A Newton residual this large [m, rad] means the iteration has left the mechanism's
#: neighbourhood (diverged): stop and report instead of iterating on.
NEWTON_DIVERGENCE = 1e3

#: Residual floors every sample must meet (checked, not assumed), for unit-scale
#: motion: closure and task position [m, rad], ``|J v|`` [m/s, rad/s], ``|J a + gamma|``
#: [m/s^2, rad/s^2]. The position floor is absolute (the geometry, of order 1 m, does not change
#: with the speed of the motion); the rate floors are multiplied by the scale of the motion,
#: see :func:`rate_floors`.
POSITION_FLOOR = 1e-12
VELOCITY_FLOOR = 1e-10
ACCELERATION_FLOOR = 1e-8

#: Slack on joint position limits [m, rad]: the Newton tolerance scale, so that a trajectory
#: that touches a limit exactly is not rejected for round-off.
JOINT_LIMIT_TOLERANCE = 1e-9


#: Adams-Bashforth order of the Newton predictor: the guess at sample k integrates the
#: polynomial through the velocities of the last ORDER samples from t_{k-1} to t_k (exact
#: velocities from the previous solutions), an error of O(dt^(ORDER+1)): along the TriMule's 2 s
#: circle in 10,000 samples it is inside the Newton tolerance at 99 % of the samples, which then
#: need no Newton step at all (in 1,000 samples, one step each, as a second-order guess needed).
PREDICTOR_ORDER = 4
#: Sum of |weights| / dt above which the predictor drops to a lower order at that sample
#: (uniform steps give 6.7 at order 4, a step 1.6 times the previous ones about 12; very uneven
#: steps would extrapolate wildly: Newton, or its continuation, then does the work) [-].
PREDICTOR_WEIGHT_LIMIT = 20.0
#: A least-squares Newton step comes from an LU factorization of a square K when LAPACK's
#: estimate of its 1-norm condition number times this factor stays below the condition bound:
#: the 2-norm condition number is at most nv times the 1-norm one (<= 21 here), and the estimate
#: is a lower bound rarely a factor 3 off, so all of K's singular values are then above
#: ``s_max / bound`` and the step equals the truncated-SVD step, at a tenth of the cost [-].
LU_GUARD = 1e3
#: Condition number up to which :func:`singular_values` takes a square matrix's singular values
#: from its Gram matrix (above it, from its SVD) [-]: 100, three times the largest met along the
#: shipped trajectories (31), where the Gram's round-off on the condition number is 1.3e-11.
GRAM_CONDITION_LIMIT = 100.0


def _max_abs(values: np.ndarray) -> float:
    return float(np.max(np.abs(values))) if values.size else 0.0


def _row_max_abs(values: np.ndarray) -> np.ndarray:
    """max |row| per sample of (N, ...) values (0 for empty rows)."""
    flat = np.abs(values.reshape(values.shape[0], int(np.prod(values.shape[1:]))))
    return flat.max(axis=1) if flat.shape[1] else np.zeros(values.shape[0])


def rate_floors(v: np.ndarray, a: np.ndarray) -> tuple[float, float]:
    r"""Floors on the velocity and acceleration residuals of a sample with tree velocity ``v``
    [rad/s, m/s] and acceleration ``a`` [rad/s^2, m/s^2]: (floor_v [m/s, rad/s], floor_a
    [m/s^2, rad/s^2]).

    ``floor_v = VELOCITY_FLOOR * max(1, |v|)``, ``floor_a = ACCELERATION_FLOOR * max(1, |a|,
    |v|^2)`` (max norms). Why relative: the residuals ``J v`` and ``J a + gamma`` are sums of
    terms of size ``|J| |v|`` and ``|J| |a| + |gamma|`` (``gamma`` is quadratic in v), so their
    round-off is about ``eps * kappa(K)`` times those, with ``|J|`` of order 1 (lever arms of order
    1 m). Running the same path 1000 times faster multiplies v by 1e3 and a by 1e6 and so the
    round-off: absolute floors then fail on round-off alone at a well-conditioned pose (the
    TriMule circle in 1 ms gives ``|J a + gamma|`` = 1.2e-8 at ``|a|`` = 2.5e7, i.e. 5e-16 of its
    scale). The ``max(1, ...)`` keeps the absolute floors for motion up to unit scale,
    where they are met with five decades or more to spare; above it the floors stay five to six
    decades above the round-off of ``eps * kappa ~ 1e-15`` relative.
    """
    v_scale = _max_abs(v)
    return (VELOCITY_FLOOR * max(1.0, v_scale),
            ACCELERATION_FLOOR * max(1.0, _max_abs(a), v_scale * v_scale))


def rate_floors_batch(v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`rate_floors` of N samples at once: v, a (N, nv) -> floor_v, floor_a (N,)."""
    v_scale = _row_max_abs(v)
    return (VELOCITY_FLOOR * np.maximum(1.0, v_scale),
            ACCELERATION_FLOOR * np.maximum(np.maximum(1.0, _row_max_abs(a)), v_scale * v_scale))


def predictor_weights(time_s: np.ndarray, order: int = PREDICTOR_ORDER) -> np.ndarray:
    r"""Weights W (N, order) of the Adams-Bashforth predictor: the guess at sample k >= 1 is
    ``integrate(q_{k-1}, sum_j W[k, j] v_{k-order+j})`` (entries for samples before 0 are zero).

    At order h: ``w = dt_k * w~`` with ``sum_j w~_j s_j^p = 1 / (p + 1)`` (p = 0 .. h - 1),
    ``s_j = (t_{k-j} - t_{k-1}) / dt_k``, ``dt_k = t_k - t_{k-1}``: the integral from t_{k-1} to t_k
    of the polynomial through the last h velocities. Each sample takes the highest order up to
    ``min(k, order)`` whose weights stay tame (``sum |w~| <= PREDICTOR_WEIGHT_LIMIT``: very uneven
    steps make high orders extrapolate wildly). Uniform steps give the classical coefficients
    (order 4: 55, -59, 37, -9 over 24).
    """
    t = np.asarray(time_s, dtype=float)
    n = t.shape[0]
    W = np.zeros((n, order))
    steps = np.diff(t)
    uniform = n > 1 and bool(np.all(np.abs(steps - steps[0]) <= 1e-12 * steps[0]))
    for h in range(1, order + 1):
        ks = np.arange(h, n)
        if ks.size == 0:
            break
        dt = t[ks] - t[ks - 1]
        if uniform:  # the same nodes at every sample: s_j = 1 - j
            s = np.broadcast_to(1.0 - np.arange(1, h + 1, dtype=float), (1, h))
        else:
            s = (t[ks[:, None] - np.arange(1, h + 1)[None, :]] - t[ks - 1][:, None]) / dt[:, None]  # (len, h)
        vander = s[:, None, :] ** np.arange(h)[None, :, None]  # [p, j] = s_j^p
        moments = 1.0 / np.arange(1, h + 1)
        w = np.linalg.solve(vander, np.broadcast_to(moments, (s.shape[0], h))[..., None])[..., 0]
        tame = np.broadcast_to(np.abs(w).sum(axis=1) <= PREDICTOR_WEIGHT_LIMIT, ks.shape)
        rows = ks[tame]
        W[rows] = 0.0
        W[rows[:, None], order - np.arange(1, h + 1)[None, :]] = dt[tame][:, None] * np.broadcast_to(w, (ks.size, h))[tame]
    return W


class KinematicsWorkspace:
    """Mutable Pinocchio data for the closed-loop kinematics of one model (one per solve)."""

    def __init__(self, clm: ClosedLoopModel, *, condition_number_bound: float = CONDITION_NUMBER_BOUND,
                 check_joint_limits: bool = True) -> None:
        self.clm = clm
        self.bound = float(condition_number_bound)
        self.check_joint_limits = check_joint_limits
        self.model = clm.model
        self.data, self.cdatas = clm.create_data()
        # aliases into the StdVecs (kept alive by self); never append to them afterwards
        self.cms = extracted(clm.constraint_models)
        self.cds = extracted(self.cdatas)
        self.closure_slots = [(cm, cd, spec.rows) for cm, cd, spec in zip(self.cms, self.cds, clm.closures)]
        starts = [spec.rows.start for spec in clm.closures]
        # the closures' rows lie back to back in their order: one read fills phi[:m]
        assert starts == sorted(starts) and all(a.rows.stop == b.rows.start for a, b in zip(clm.closures, clm.closures[1:]))
        self.closure_errors = data_views(self.cds, 0, "closure positions")
        self.m = clm.closure_rows
        self.nv = clm.nv
        self.f = clm.dof
        self.frames = tuple(dict.fromkeys(clm.task_frame_ids))
        self.task_frame_slot = np.array([self.frames.index(fid) for fid in clm.task_frame_ids], dtype=int)
        self.axes = clm.task_axes_K
        self.task_functions = TaskFunctions(clm.description.task_coordinates)
        self.angles = any(t.kind != "position" for t in clm.description.task_coordinates)
        # position coordinates grouped by frame: (frame id, task rows of K, axes (r, 3))
        self.position_frames = []
        for slot, fid in enumerate(self.frames):
            rows = np.flatnonzero(self.task_frame_slot == slot)
            index: slice | np.ndarray = slice(int(rows[0]), int(rows[-1]) + 1) if np.all(np.diff(rows) == 1) else rows
            self.position_frames.append((fid, index, self.axes[rows]))
        self.K = np.zeros((self.m + self.f, self.nv))
        self.phi = np.zeros(self.m + self.f)
        self.rhs = np.zeros(self.m + self.f)
        self.square = self.m + self.f == self.nv
        self.LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._evaluate = self._evaluator()

    # ---- positions -------------------------------------------------------------------------
    def _task_placements(self) -> list[pin.SE3]:
        """Each task coordinate's frame placement at the current ``data.oMi``."""
        placements = [pin.updateFramePlacement(self.model, self.data, fid) for fid in self.frames]
        return [placements[slot] for slot in self.task_frame_slot]

    def _task_positions(self) -> np.ndarray:
        """Task coordinates [m, rad] at the current ``data.oMi``."""
        return self.task_functions.values(self._task_placements())

    def _task_residuals(self, x: np.ndarray) -> np.ndarray:
        """Task coordinates minus ``x`` [m, rad] (periodic angles wrapped) at ``data.oMi``."""
        return self.task_functions.residuals(self._task_placements(), x)

    def task_rotations(self) -> np.ndarray:
        """Each task coordinate's frame rotation (f, 3, 3) in K at the current ``data.oMf``
        (as :meth:`evaluate` left it)."""
        return np.array([self.data.oMf[self.frames[slot]].rotation for slot in self.task_frame_slot])

    def evaluate(self, q: np.ndarray, x: np.ndarray) -> float:
        """At ``q``: the closure and task residuals ``phi = (c(q); value(q) - x)`` [m, rad] and
        ``K = [J; J_t]`` (``computeJointJacobians``, the closures' ``calc``,
        ``getConstraintsJacobian``, the task frames' ``LOCAL_WORLD_ALIGNED`` Jacobians), kept in
        :attr:`phi` and :attr:`K`. Returns max |phi|; below the Newton tolerance possibly
        |phi|_2 instead (also below it: all a caller compares it with)."""
        return self._evaluate(q, x)

    def _evaluator(self) -> Callable[[np.ndarray, np.ndarray], float]:
        """:meth:`evaluate` with everything it reads bound once (it runs once or twice a sample)."""
        model, data, m, phi, K = self.model, self.data, self.m, self.phi, self.K
        cmodels, cdatas, slots, LWA = self.clm.constraint_models, self.cdatas, tuple(self.closure_slots), self.LWA
        joint_jacobians, constraints_jacobian = pin.computeJointJacobians, pin.getConstraintsJacobian
        placement, frame_jacobian = pin.updateFramePlacement, pin.getFrameJacobian
        J, task_phi, task_K, magnitude = K[:m], phi[m:], K[m:], np.empty_like(phi)
        # Cartesian coordinates (axes e_x, e_y, e_z in order, as rows of K): no product with the axes
        frames = tuple((fid, rows, None if axes.shape == (3, 3) and np.array_equal(axes, np.eye(3)) else axes)
                       for fid, rows, axes in self.position_frames)
        functions, task_placements, slot = self.task_functions, self._task_placements, self.task_frame_slot
        frame_ids = self.frames
        closure_phi, errors, calls = phi[:m], self.closure_errors, [0]
        tolerance_squared = NEWTON_TOLERANCE * NEWTON_TOLERANCE

        def closures(q: np.ndarray) -> None:  # the joint Jacobians at q, the closure errors and their Jacobian
            joint_jacobians(model, data, q)
            for cm, cd, _ in slots:
                cm.calc(model, data, cd)
            if m:
                if calls[0] < 2:  # the views checked at the first two calls (and at the end of a path)
                    calls[0] += 1
                    errors.check()
                errors.into(closure_phi)  # the closures' rows lie back to back, in their order
                J[:] = constraints_jacobian(model, data, cmodels, cdatas)

        def largest(values: np.ndarray) -> float:
            """max |phi|, or, when |phi|_2 is below the Newton tolerance, |phi|_2 (from max |phi|
            to sqrt(m + f) times it): either way below the tolerance exactly when max |phi| is
            (NaN stays NaN; BLAS's sum of squares costs a tenth of numpy's max |.| on a few numbers)."""
            squares = ddot(values, values)
            if squares < tolerance_squared:
                return sqrt(squares)
            return float(np.abs(values, out=magnitude).max())

        def positions(q: np.ndarray, x: np.ndarray) -> float:
            closures(q)
            for fid, rows, axes in frames:  # positions axis_K . p_frame: one placement and Jacobian per frame
                if axes is None:
                    task_phi[rows] = placement(model, data, fid).translation - x[rows]
                    task_K[rows] = frame_jacobian(model, data, fid, LWA)[:3]
                else:
                    task_phi[rows] = axes @ placement(model, data, fid).translation - x[rows]
                    task_K[rows] = axes @ frame_jacobian(model, data, fid, LWA)[:3]
            return largest(phi)

        def angles(q: np.ndarray, x: np.ndarray) -> float:
            closures(q)
            placements = task_placements()
            task_phi[:] = functions.residuals(placements, x)
            jacobians = [frame_jacobian(model, data, fid, LWA) for fid in frame_ids]
            task_K[:] = functions.jacobian_rows(placements, [jacobians[s] for s in slot])
            return largest(phi)

        return angles if self.angles else positions

    def _step(self) -> np.ndarray:
        """The least-squares Newton step ``K^+ phi`` at the last :meth:`evaluate`, singular
        values below ``s_max / bound`` dropped: by LU when K is square and clearly within the
        bound (:data:`LU_GUARD`: then no singular value is dropped and the two agree), else by SVD."""
        K, phi = self.K, self.phi
        if self.square:
            lu, piv, info = dgetrf(K)
            if info == 0:
                rcond, info = dgecon(lu, dlange("1", K), norm="1")
                if info == 0 and rcond * self.bound > LU_GUARD:
                    step, info = dgetrs(lu, piv, phi)
                    if info == 0:
                        return step
        U, s, Vt = np.linalg.svd(K, full_matrices=False)
        keep = s > s[0] / self.bound
        return Vt[keep].T @ ((U[:, keep].T @ phi) / s[keep])

    def task_values(self, q: np.ndarray, near: np.ndarray | None = None) -> np.ndarray:
        """Task coordinates at ``q`` [m, rad]; with ``near``, periodic angles are taken within pi
        of ``near``'s (the value a continuation toward ``near`` starts from)."""
        pin.forwardKinematics(self.model, self.data, q)
        if near is None:
            return self._task_positions()
        return near + self._task_residuals(near)

    def _newton(self, q: np.ndarray, x: np.ndarray, evaluated: float | None = None) -> tuple[np.ndarray, int, float]:
        """Damped Newton on closure and task residuals from ``q``. Returns (q, iterations,
        residual); converged when residual < NEWTON_TOLERANCE, which leaves ``data`` at the
        solution (``computeJointJacobians`` + ``calc`` done, :attr:`phi` and :attr:`K` filled).
        ``evaluated``: the residual when :meth:`evaluate` was just called at ``q`` with ``x``."""
        residual = np.inf
        for iteration in range(NEWTON_MAX_ITERATIONS + 1):
            residual = self._evaluate(q, x) if evaluated is None or iteration else evaluated
            if residual < NEWTON_TOLERANCE or not residual < NEWTON_DIVERGENCE or iteration == NEWTON_MAX_ITERATIONS:
                return q, iteration, residual
            step = self._step()
            largest = float(np.max(np.abs(step)))
            if largest > NEWTON_MAX_STEP:  # trust region: stay on the branch being tracked
                step *= NEWTON_MAX_STEP / largest
            q = pin.integrate(self.model, q, -step)
        return q, NEWTON_MAX_ITERATIONS, residual

    def _tangent_guess(self, q: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """First-order prediction ``q + K^+ (0; dx)`` with K at q (as the last Newton left it)."""
        U, s, Vt = np.linalg.svd(self.K, full_matrices=False)
        keep = s > s[0] / self.bound
        rhs = np.concatenate([np.zeros(self.m), dx])
        return pin.integrate(self.model, q, Vt[keep].T @ ((U[:, keep].T @ rhs) / s[keep]))

    def solve_positions(self, q_guess: np.ndarray, x: np.ndarray, sample: int, time_s: float, *,
                        q_from: np.ndarray, x_from: np.ndarray, evaluated: float | None = None) -> tuple[np.ndarray, int]:
        """Closed-loop configuration at task coordinates ``x`` [m], on the branch of ``q_from``.

        Newton starts at ``q_guess`` and is accepted when it converges within QUICK_ITERATIONS
        (the guess was in the basin of quadratic convergence of the tracked solution). Otherwise
        the task path from the previous solution (``q_from`` at ``x_from``) is marched in 2, 4,
        ... 2**MAX_BISECTIONS equal steps with tangent predictions (continuation), so that a
        coarse sampling neither fails nor jumps to another assembly branch. Leaves ``data`` at
        the solution (``computeJointJacobians`` + ``calc`` done, :attr:`phi` and :attr:`K` filled).
        ``evaluated``: the residual when :meth:`evaluate` was just called at ``q_guess`` with ``x``.
        """
        q, iterations, residual = self._newton(q_guess, x, evaluated)
        if residual < NEWTON_TOLERANCE and iterations <= QUICK_ITERATIONS:
            return q, iterations
        total = iterations
        for level in range(1, MAX_BISECTIONS + 1):
            q_k, _, residual = self._newton(q_from, x_from)  # fills K at q_from
            ok = residual < NEWTON_TOLERANCE
            steps = 2**level
            for j in range(1, steps + 1):
                if not ok:
                    break
                guess = self._tangent_guess(q_k, (x - x_from) / steps)
                q_k, iterations, residual = self._newton(guess, x_from + (x - x_from) * (j / steps))
                total += iterations
                ok = residual < NEWTON_TOLERANCE and iterations <= QUICK_ITERATIONS
            if ok:
                return q_k, total
        raise WorkspaceError(
            sample, time_s,
            f"closed-loop position Newton did not converge: residual {residual:.3e} (m, rad) for task coordinates "
            f"{np.array2string(x, precision=6, max_line_width=10**6)}, even with the step from the previous sample split in "
            f"{2**MAX_BISECTIONS}; the trajectory leaves the workspace",
        )

    # ---- velocities --------------------------------------------------------------------------
    def velocity(self, xd: np.ndarray) -> np.ndarray:
        """``v`` with ``J v = 0``, ``J_t v = xd`` [rad/s, m/s] (least squares, exact: the system is
        consistent) with K at the last :meth:`evaluate`. Whether K is well conditioned there is
        checked afterwards (:func:`condition_numbers`); an exactly singular K gives NaN."""
        rhs = self.rhs
        rhs[self.m:] = xd
        if self.square:
            _, _, v, info = dgesv(self.K, rhs)
            return v if info == 0 else np.full(self.nv, np.nan)
        U, s, Vt = np.linalg.svd(self.K, full_matrices=False)
        return Vt.T @ ((U.T @ rhs) / s)

    # ---- passes over the samples -------------------------------------------------------------
    def path(self, samples: TaskSamples, q_start: np.ndarray, x_start: np.ndarray, *,
             report: Callable[[float], None], seconds: dict[str, float]) -> PathKinematics:
        """Positions and velocities of every sample, in time order (the position analysis).

        Sample 0 starts Newton at ``q_start`` (task coordinates ``x_start``); sample k at the
        Adams-Bashforth prediction from the previous samples (:func:`predictor_weights`), with
        the previous solution as the continuation's start (:meth:`solve_positions`). The
        velocity of each sample, ``v = K^+ (0; xdot)`` with K at its solution, feeds the next
        prediction. Stops at the first sample Newton cannot solve (``PathKinematics.error``).
        ``report(fraction)`` is called along the way; ``seconds`` gets ``"positions"`` and
        ``"kinematics"`` (the velocity solves) wall seconds added.
        """
        clock = time.perf_counter
        begin = clock()
        n, nv, order = samples.count, self.nv, PREDICTOR_ORDER
        t, x, xd = samples.time_s, samples.position, samples.velocity
        Q, K, phi = np.empty((n, self.clm.nq)), np.empty((n,) + self.K.shape), np.empty((n, self.m + self.f))
        V_padded = np.zeros((n + order, nv))  # V_padded[order + k] = v_k; zeros before sample 0
        V = V_padded[order:]
        rotation = np.empty((n, self.f, 3, 3)) if self.angles else None
        joints = JointPlacements(self.data, self.model.njoints, n, nv)
        iterations = np.zeros(n, dtype=int)
        W = predictor_weights(t, order)
        step = max(1, n // 50)
        model, evaluate, velocity, integrate = self.model, self._evaluate, self.velocity, pin.integrate
        q_from, x_from, guess = q_start, x_start, q_start
        error: WorkspaceError | None = None
        count = n
        t_velocities = 0.0
        for k in range(n):
            x_k = x[k]
            if k:
                q_from, x_from = Q[k - 1], x[k - 1]
                guess = integrate(model, q_from, W[k] @ V_padded[k:k + order])
            residual = evaluate(guess, x_k)
            if residual < NEWTON_TOLERANCE:  # the prediction is the solution (the usual case at fine sampling)
                Q[k] = guess
            else:
                try:
                    Q[k], iterations[k] = self.solve_positions(guess, x_k, k, float(t[k]), q_from=q_from, x_from=x_from,
                                                               evaluated=residual)
                except WorkspaceError as err:
                    error, count = err, k
                    break
            K[k], phi[k] = self.K, self.phi
            joints.record(k)  # data is at q_k's computeJointJacobians
            if rotation is not None:
                rotation[k] = self.task_rotations()
            middle = clock()
            V[k] = velocity(xd[k])
            t_velocities += clock() - middle
            if (k + 1) % step == 0:
                report((k + 1) / n)
        joints.finish(count)
        if count > 1 and self.m:
            self.closure_errors.check()
        seconds["positions"] = seconds.get("positions", 0.0) + (clock() - begin - t_velocities)
        seconds["kinematics"] = seconds.get("kinematics", 0.0) + t_velocities
        return PathKinematics(count=count, error=error, q=Q, v=V, K=K, phi=phi, iterations=iterations,
                              task_rotation=rotation, joints=joints)

    def drifts(self, q: np.ndarray, v: np.ndarray, *, report: Callable[[float], None]) -> tuple[np.ndarray, ...]:
        """At each sample's (q, v) (N rows): ``forwardKinematics(q, v, 0)`` and the closures'
        ``calc``. Returns (J v (N, m), gamma (N, m), frame velocity (N, frames, 6), frame classical
        acceleration at a = 0 (N, frames, 6)): the closures' velocity errors [m/s, rad/s] and
        drifts [m/s^2, rad/s^2], and each task frame's ``LOCAL_WORLD_ALIGNED`` velocity and
        classical acceleration (linear; angular)."""
        model, data, LWA = self.model, self.data, self.LWA
        n = q.shape[0]
        both = np.empty((n, 2 * self.m))  # per sample: J v, then gamma
        frame_v, frame_a = np.empty((n, len(self.frames), 6)), np.empty((n, len(self.frames), 6))
        zero = np.zeros(self.nv)
        slots, frames = tuple(self.closure_slots), tuple(enumerate(self.frames))
        kinematics, velocity, classical = pin.forwardKinematics, pin.getFrameVelocity, pin.getFrameClassicalAcceleration
        m = self.m
        rates = data_views(self.cds, 0, "closure rates") if m else None
        step = max(1, n // 25)
        for k in range(n):
            kinematics(model, data, q[k], v[k], zero)
            for cm, cd, _ in slots:
                cm.calc(model, data, cd)
            if rates is not None:
                if k < 2:
                    rates.check()
                rates.into(both[k])
            frame_v_k, frame_a_k = frame_v[k], frame_a[k]
            for slot, fid in frames:
                frame_v_k[slot] = velocity(model, data, fid, LWA).vector
                frame_a_k[slot] = classical(model, data, fid, LWA).vector
            if (k + 1) % step == 0:
                report((k + 1) / n)
        if rates is not None and n > 1:
            rates.check()
        return both[:, :m], both[:, m:], frame_v, frame_a


@dataclass(frozen=True, eq=False)
class PathKinematics:
    """Positions and velocities along a trajectory (:meth:`KinematicsWorkspace.path`).

    Attributes:
        count: samples solved (N unless ``error``); the arrays have N rows, valid up to ``count``.
        error: the Newton failure at sample ``count``, or None.
        q, v: configuration and velocity (N, nq), (N, nv) [rad, m; rad/s, m/s].
        K: ``[J; J_t]`` at each solution (N, m + f, nv).
        phi: closure and task residuals at each solution (N, m + f) [m, rad].
        iterations: Newton iterations of each sample (N,).
        task_rotation: each task's frame rotation in K (N, f, 3, 3), when a task coordinate is an
            angle (None otherwise).
        joints: each joint's placement and the world Jacobian at each solution.
    """

    count: int
    error: WorkspaceError | None
    q: np.ndarray
    v: np.ndarray
    K: np.ndarray
    phi: np.ndarray
    iterations: np.ndarray
    task_rotation: np.ndarray | None
    joints: JointPlacements


# ---- batched stages over the samples (numpy) --------------------------------------------------
def first_limit_violation(clm: ClosedLoopModel, q: np.ndarray, time_s: np.ndarray) -> WorkspaceError | None:
    """The :class:`WorkspaceError` of the first sample (rows of ``q``) with a joint beyond a URDF
    position limit (its first such joint), or None."""
    if clm.limit_q_indices.size == 0 or q.shape[0] == 0:
        return None
    values = q[:, clm.limit_q_indices]
    low = values < clm.limit_lower - JOINT_LIMIT_TOLERANCE
    high = values > clm.limit_upper + JOINT_LIMIT_TOLERANCE
    bad = np.flatnonzero((low | high).any(axis=1))
    if bad.size == 0:
        return None
    sample = int(bad[0])
    k = int(np.flatnonzero(low[sample] | high[sample])[0])
    bound = clm.limit_lower[k] if low[sample, k] else clm.limit_upper[k]
    return WorkspaceError(
        sample, float(time_s[sample]),
        f"joint {clm.limit_names[k]!r} at {values[sample, k]:.6g} is beyond its limit {bound:.6g} "
        f"({'lower' if low[sample, k] else 'upper'}); the trajectory leaves the workspace",
    )


@dataclass(frozen=True, eq=False)
class Factored:
    """Singular values of N matrices (N, r) (descending) and, when they are not square, their
    thin SVD factors U (N, rows, r), Vt (N, r, cols) for least-squares solves."""

    s: np.ndarray
    U: np.ndarray | None = None
    Vt: np.ndarray | None = None

    def head(self, count: int) -> Factored:
        """The first ``count`` matrices' factors."""
        return Factored(s=self.s[:count], U=None if self.U is None else self.U[:count],
                        Vt=None if self.Vt is None else self.Vt[:count])

    @property
    def condition(self) -> np.ndarray:
        """``s_max / s_min`` per matrix (inf for a singular one)."""
        smallest = self.s[:, -1]
        with np.errstate(divide="ignore"):
            return np.where(smallest > 0.0, self.s[:, 0] / np.where(smallest > 0.0, smallest, 1.0), np.inf)


def singular_values(matrices: np.ndarray) -> np.ndarray:
    """Singular values (N, n), descending, of N square (n, n) matrices.

    From the eigenvalues of the Gram matrices ``M^T M`` (a third cheaper than an SVD for these
    sizes): their absolute error ~ n eps s_max^2 makes the condition number's relative error
    ~ n eps kappa^2 / 2, under 1.3e-11 for kappa <= GRAM_CONDITION_LIMIT; matrices past that
    (or with a non-positive Gram eigenvalue) get the SVD's values, exact to round-off.
    """
    if matrices.shape[0] == 0:
        return np.zeros(matrices.shape[:2])
    eig = np.linalg.eigvalsh(np.swapaxes(matrices, -1, -2) @ matrices)[:, ::-1]
    exact = ~(eig[:, -1] > 0.0)
    exact[~exact] = ~(eig[~exact, 0] <= GRAM_CONDITION_LIMIT**2 * eig[~exact, -1])
    s = np.sqrt(np.maximum(eig, 0.0))
    if exact.any():
        s[exact] = np.linalg.svd(matrices[exact], compute_uv=False)
    return s


def factor(matrices: np.ndarray) -> Factored:
    """Singular values of each (rows, cols) matrix, and the thin SVD of non-square ones."""
    if matrices.shape[0] == 0:
        return Factored(s=np.zeros((0, min(matrices.shape[1:]))))
    if matrices.shape[1] == matrices.shape[2]:
        return Factored(s=singular_values(matrices))
    U, s, Vt = np.linalg.svd(matrices, full_matrices=False)
    return Factored(s=s, U=U, Vt=Vt)


def first_singular_K(cond: np.ndarray, bound: float, time_s: np.ndarray) -> SingularityError | None:
    """The :class:`SingularityError` of the first sample whose K has a condition number over
    ``bound`` (per-sample ``cond``), or None."""
    bad = np.flatnonzero(~(cond <= bound))
    if bad.size == 0:
        return None
    k = int(bad[0])
    return SingularityError(
        k, float(time_s[k]),
        f"singular pose (at the solution): the closure + task Jacobian K has condition number {cond[k]:.3e} "
        f"> {bound:.0e}; the task coordinates do not determine the mechanism here",
    )


def solve_stack(matrices: np.ndarray, factored: Factored, rhs: np.ndarray) -> np.ndarray:
    """Least-squares solutions (exact for consistent systems) of ``matrices[k] x = rhs[k]``: LU
    for square full-rank matrices, the thin SVD otherwise (every matrix is well conditioned:
    checked before)."""
    if factored.U is None:
        return np.linalg.solve(matrices, rhs[..., None])[..., 0]
    assert factored.Vt is not None
    return np.einsum("nji,nj->ni", factored.Vt, np.einsum("nji,nj->ni", factored.U, rhs) / factored.s)


def first_floor_failure(*, v: np.ndarray, a: np.ndarray, residuals: dict[str, np.ndarray], cond: np.ndarray,
                        bound: float, time_s: np.ndarray) -> KinematicsError | None:
    """The :class:`KinematicsError` of the first sample whose residual (``residuals``: the
    Residuals fields ``closure_position`` ... ``task_acceleration``, (N,) each) is not below its
    floor (:data:`POSITION_FLOOR`, :func:`rate_floors`), the first failing residual of that
    sample in the order position, velocity, acceleration; or None. The pose is well conditioned
    there (``cond`` within ``bound``): a failed floor is lost accuracy, not a singularity."""
    floor_v, floor_a = rate_floors_batch(v, a)
    n = v.shape[0]
    checks = (
        ("closure position", residuals["closure_position"], np.full(n, POSITION_FLOOR), "m, rad"),
        ("task position", residuals["task_position"], np.full(n, POSITION_FLOOR), "m, rad"),
        ("closure velocity |J v|", residuals["closure_velocity"], floor_v, "m/s, rad/s"),
        ("task velocity", residuals["task_velocity"], floor_v, "m/s, rad/s"),
        ("closure acceleration |J a + gamma|", residuals["closure_acceleration"], floor_a, "m/s^2, rad/s^2"),
        ("task acceleration", residuals["task_acceleration"], floor_a, "m/s^2, rad/s^2"),
    )
    failing = np.array([~(value < floor) for _, value, floor, _ in checks]).reshape(len(checks), n)
    bad = np.flatnonzero(failing.any(axis=0))
    if bad.size == 0:
        return None
    k = int(bad[0])
    what, value, floor, unit = checks[int(np.flatnonzero(failing[:, k])[0])]
    return KinematicsError(
        k, float(time_s[k]),
        f"residual floor failed: {what} residual {value[k]:.3e} ({unit}) is not below its floor {floor[k]:.3e} "
        f"(max |v| {_max_abs(v[k]):.3e}, max |a| {_max_abs(a[k]):.3e}), at a well-conditioned pose "
        f"(condition number of K {cond[k]:.3e} <= {bound:.0e})",
    )


__all__ = [
    "CONDITION_NUMBER_BOUND", "NEWTON_TOLERANCE", "NEWTON_MAX_ITERATIONS", "NEWTON_MAX_STEP", "MAX_BISECTIONS", "POSITION_FLOOR", "VELOCITY_FLOOR",
    "ACCELERATION_FLOOR", "JOINT_LIMIT_TOLERANCE", "PREDICTOR_ORDER", "KinematicsWorkspace", "PathKinematics", "Factored",
    "rate_floors", "rate_floors_batch", "predictor_weights", "factor", "solve_stack", "first_limit_violation",
    "first_singular_K", "first_floor_failure", "singular_values",
]
