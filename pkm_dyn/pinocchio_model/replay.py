r"""Forward replay on the Pinocchio model: integrate the closed-loop forward dynamics under given
actuator forces and record where the mechanism goes.

Dynamics: ``pin.constraintDynamics`` (the legacy ``RigidConstraintModel`` closures it accepts:
``CONTACT_3D`` for a point closure, ``CONTACT_6D`` for a weld, at the same frames as the
inverse model) gives ``a(q, v, tau)`` with ``tau = S F_a(t)``, the closure forces solved from
``J a + gamma = -Kd J v - Kp c`` (Baumgarte stabilisation, :data:`BAUMGARTE_OMEGA`: without it
the closures drift away quadratically from integration round-off, with it the closure error
obeys ``c'' + 2 w c' + w^2 c = 0`` and stays at the integration error's size). Proximal
settings :data:`PROXIMAL_ACCURACY`, :data:`PROXIMAL_MU` (a regularisation that redundant closures
need; the proximal iterations remove its bias to the accuracy), :data:`PROXIMAL_ITERATIONS`.

``constraintDynamics`` factors the joint-space inertia M, which must then be positive definite:
a joint that moves no mass (the Exechon's L1_R and L2_R turn massless links whose motion only the
closures fix) leaves M singular and the solve returns NaN. Such joints (``M_ii`` below
:data:`ARMATURE_FLOOR` at the start) get that armature for the replay only: 1e-9 kg m^2 against
link inertias of 1e-3 to 10 kg m^2, on motions the closures prescribe, changes the forces the
motion needs by ~1e-9 x the joint acceleration, far below the drift the replay measures.

Integrator: classical fourth-order Runge-Kutta with a fixed step h (order 4: global error
``O(h^4)``), on (q, v) with ``pin.integrate`` for the position updates. Its stages need F_a at
t, t + h/2 and t + h, so the forces are given at a spacing of h/2 (no interpolation error).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import PkmDynError
from ..results import Progress
from .model import ClosedLoopModel, closure_errors, extracted

#: Baumgarte natural frequency w [rad/s]: Kp = w^2, Kd = 2 w (critically damped). 20 rad/s
#: settles a closure error in ~0.25 s, ten times faster than the 2 s trajectories, and keeps
#: w h = 0.04 at h = 2 ms, deep inside RK4's stability region (|w h| < 2.8).
BAUMGARTE_OMEGA = 20.0
#: Proximal solver settings of constraintDynamics: accuracy [-], mu [-], iterations.
PROXIMAL_ACCURACY = 1e-13
PROXIMAL_MU = 1e-8
PROXIMAL_ITERATIONS = 50
#: The integrator's order (RK4).
ORDER = 4
#: Armature [kg m^2 or kg] given, for the replay only, to joints that move no mass (see above).
ARMATURE_FLOOR = 1e-9


@dataclass(frozen=True)
class Trajectory:
    """A replayed motion at the step times.

    Attributes:
        time_s: (n,) [s]; q: (n, nq); v: (n, nv); task_m: task coordinates (n, f) [m];
        closure_error: max |closure row| per step (n,) [m, rad].
    """

    time_s: np.ndarray
    q: np.ndarray
    v: np.ndarray
    task_m: np.ndarray
    closure_error: np.ndarray


def rigid_constraints(clm: ClosedLoopModel) -> list:
    """The closures as legacy ``RigidConstraintModel`` (what constraintDynamics accepts), with
    the Baumgarte gains set."""
    model = clm.model
    out = []
    for closure in clm.description.closures.values():
        f1 = model.frames[model.getFrameId(closure.frame1, pin.FrameType.BODY)]
        f2 = model.frames[model.getFrameId(closure.frame2, pin.FrameType.BODY)]
        kind = pin.ContactType.CONTACT_3D if closure.type == "point" else pin.ContactType.CONTACT_6D
        cm = pin.RigidConstraintModel(kind, model, int(f1.parentJoint), f1.placement, int(f2.parentJoint), f2.placement,
                                      pin.ReferenceFrame.LOCAL)
        gains = cm.m_baumgarte_parameters
        gains.Kp = BAUMGARTE_OMEGA**2
        gains.Kd = 2.0 * BAUMGARTE_OMEGA
        cm.setBaumgarteCorrectorParameters(gains)
        out.append(cm)
    return out


def _process_tau(model: pin.Model, data: pin.Data, q: np.ndarray, frame_id: int, tool_axes: bool,
                 wrench: np.ndarray) -> np.ndarray:
    """Generalized force [N, N m] of the process wrench (f; m) the environment applies on the
    platform at the tool frame's origin (components in K, or in the tool axes)."""
    J = pin.computeFrameJacobian(model, data, q, frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    force, moment = wrench[:3], wrench[3:]
    if tool_axes:
        R = data.oMf[frame_id].rotation
        force, moment = R @ force, R @ moment
    return J.T @ np.concatenate([force, moment])


def replay(clm: ClosedLoopModel, q0: np.ndarray, v0: np.ndarray, time_s: np.ndarray, F_a: np.ndarray,
           progress: Progress | None = None) -> Trajectory:
    """Integrate from (q0, v0) at ``time_s[0]`` with RK4, step ``h = 2 (time_s[1] - time_s[0])``,
    under ``F_a`` [N, N m] given at ``time_s`` (uniform, spacing h/2, an odd count);
    ``progress(done, total)`` is called about a hundred times. The description's payload is in
    the model's inertia; its process wrench, sampled at ``time_s``, is applied at every stage.

    Raises :class:`~pkm_dyn.errors.PkmDynError` when the forces are not on such a grid, or when
    the integration blows up (a non-finite acceleration, naming the time).
    """
    time_s = np.asarray(time_s, dtype=float)
    n = time_s.shape[0]
    if n < 3 or n % 2 == 0 or not np.allclose(np.diff(time_s), time_s[1] - time_s[0], rtol=1e-9, atol=1e-12):
        raise PkmDynError("replay: the actuator forces must be given on a uniform grid of spacing h/2 with an odd count")
    half = float(time_s[1] - time_s[0])
    h = 2.0 * half
    model = pin.Model(clm.model)  # a copy: the armature floor below is the replay's alone
    M = pin.crba(model, model.createData(), np.asarray(q0, dtype=float))
    floored = np.diag(M) < ARMATURE_FLOOR
    armature = np.array(model.armature, dtype=float)
    armature[floored] = np.maximum(armature[floored], ARMATURE_FLOOR)
    model.armature = armature
    data = model.createData()
    cms = pin.StdVec_RigidConstraintModel()
    for cm in rigid_constraints(clm):
        cms.append(cm)
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    pin.initConstraintDynamics(model, data, cms, cds)
    settings = pin.ProximalSettings(PROXIMAL_ACCURACY, PROXIMAL_MU, PROXIMAL_ITERATIONS)
    tau = F_a @ clm.selection.T  # (n, nv)
    process = clm.description.loads.process_wrench
    wrenches = process.sample(time_s) if process is not None else None
    tool = int(model.getFrameId(process.frame, pin.FrameType.BODY)) if process is not None else -1
    tool_data = model.createData()

    def acc(q: np.ndarray, v: np.ndarray, k: int) -> np.ndarray:
        total = tau[k]
        if wrenches is not None:
            total = total + _process_tau(model, tool_data, q, tool, process.expressed_in == "tool", wrenches[k])
        a = pin.constraintDynamics(model, data, q, v, total, cms, cds, settings)
        if not np.all(np.isfinite(a)):
            raise PkmDynError(f"replay: non-finite acceleration at t = {time_s[k]:.6g} s (the integration blew up)")
        return np.array(a)

    steps = (n - 1) // 2
    Q, V = np.empty((steps + 1, model.nq)), np.empty((steps + 1, model.nv))
    Q[0], V[0] = q0, v0
    q, v = np.array(q0, dtype=float), np.array(v0, dtype=float)
    every = max(1, steps // 100)
    for s in range(steps):
        k = 2 * s
        a1 = acc(q, v, k)
        q2, v2 = pin.integrate(model, q, 0.5 * h * v), v + 0.5 * h * a1
        a2 = acc(q2, v2, k + 1)
        q3, v3 = pin.integrate(model, q, 0.5 * h * v2), v + 0.5 * h * a2
        a3 = acc(q3, v3, k + 1)
        q4, v4 = pin.integrate(model, q, h * v3), v + h * a3
        a4 = acc(q4, v4, k + 2)
        q = pin.integrate(model, q, h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4))
        v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        Q[s + 1], V[s + 1] = q, v
        if progress is not None and ((s + 1) % every == 0 or s + 1 == steps):
            progress(s + 1, steps)
    return measure(clm, time_s[::2], Q, V)


def measure(clm: ClosedLoopModel, time_s: np.ndarray, Q: np.ndarray, V: np.ndarray) -> Trajectory:
    """Task coordinates [m] and closure errors [m, rad] of configurations ``Q``."""
    model = clm.model
    data, cdatas = clm.create_data()
    cms, cds = extracted(clm.constraint_models), extracted(cdatas)
    task = np.empty((Q.shape[0], clm.dof))
    gaps = np.empty(Q.shape[0])
    for k, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        errors = closure_errors(model, data, cms, cds)
        gaps[k] = float(np.max(np.abs(errors))) if errors.size else 0.0
        points = np.array([pin.updateFramePlacement(model, data, fid).translation for fid in clm.task_frame_ids])
        task[k] = np.einsum("ij,ij->i", clm.task_axes_K, points)
    return Trajectory(time_s=np.array(time_s), q=Q, v=V, task_m=task, closure_error=gaps)


__all__ = ["BAUMGARTE_OMEGA", "PROXIMAL_ACCURACY", "PROXIMAL_MU", "PROXIMAL_ITERATIONS", "ORDER", "Trajectory",
           "rigid_constraints", "replay", "measure"]
