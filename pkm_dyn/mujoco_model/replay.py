r"""Forward replay on the MuJoCo model: ``mj_step`` under given actuator forces.

Integrator: MuJoCo's fixed-step ``RK4`` (``mjINT_RK4``) with step h. MuJoCo holds ``ctrl``
constant over a step; it is set to F_a at the step's midpoint (the forces are given at a
spacing of h/2), so the force hold costs O(h^2) rather than O(h). The closures are MuJoCo's
soft equality constraints (solref, solimp of :mod:`.model`, or ``solref`` given here): a
constraint force arises from a small violation of the closure, so MuJoCo's replay drifts by
that violation whatever the step, and its drift is not expected to shrink with the integrator's
order. That is reported, not hidden: it is what a MuJoCo simulation of the computed F_a does.

Known failure: the Exechon's welds close at links that carry only the mass floor. MuJoCo scales
each constraint row's softness with the inverse inertia at ``qpos0`` of the bodies it acts on
(``body_invweight0``, ~3e11 for such a link): the welds' moment rows then carry almost nothing
and the replay falls apart (closures open by metres within the 2 s). Giving those bodies their
parent's ``body_invweight0`` makes the rows carry moment but does not make the replay hold;
not resolved here (the Pinocchio replay, exact constraints, is unaffected).
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..errors import PkmDynError
from ..trajectory import TaskSamples
from .kinematics import MujocoKinematicsWorkspace
from .model import build_mujoco_model
from .solver import solve_model

#: MuJoCo's integrator here and its nominal order with a midpoint control hold.
INTEGRATOR = "RK4"
ORDER = 2


@dataclass(frozen=True)
class MujocoReplay:
    """time_s (n,) [s]; task_m (n, f) [m]; closure_error (n,) [m, rad]; solref used."""

    time_s: np.ndarray
    task_m: np.ndarray
    closure_error: np.ndarray
    solref: tuple[float, float]


def replay(description, first: TaskSamples, time_s: np.ndarray, F_a: np.ndarray,
           solref: tuple[float, float] | None = None) -> MujocoReplay:
    """Integrate from the trajectory's state at ``first`` (one sample, solved on MuJoCo's side)
    under ``F_a`` given at ``time_s`` (uniform spacing h/2, odd count), step h.

    ``solref``: the closures' (timeconst [s], dampratio [-]); default MuJoCo's (0.02, 1).
    """
    time_s = np.asarray(time_s, dtype=float)
    n = time_s.shape[0]
    if n < 3 or n % 2 == 0:
        raise PkmDynError("replay: the actuator forces must be given on a uniform grid of spacing h/2 with an odd count")
    h = 2.0 * float(time_s[1] - time_s[0])
    kwargs = {} if solref is None else {"solref": tuple(solref)}
    mm = build_mujoco_model(description, **kwargs)
    start = solve_model(mm, first, soft=False)
    model = mm.model
    model.opt.timestep = h
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = start.qpos[0], start.qvel[0]
    kin = MujocoKinematicsWorkspace(mm)
    steps = (n - 1) // 2
    task = np.empty((steps + 1, mm.dof))
    gaps = np.empty(steps + 1)

    def record(k: int) -> None:
        kin.set_state(np.array(data.qpos))
        task[k] = kin.task_values()
        residual = kin.closure_residual()
        gaps[k] = float(np.max(np.abs(residual))) if residual.size else 0.0

    process = description.loads.process_wrench
    wrenches = process.sample(time_s) if process is not None else None
    record(0)
    for s in range(steps):
        data.ctrl[:] = F_a[2 * s + 1]
        if wrenches is not None:
            # the process wrench at the step midpoint, held over the step: xfrc_applied acts at the
            # body's centre of mass (force; torque), K axes
            site = mm.process_site
            body = int(model.site_bodyid[site])
            mujoco.mj_kinematics(model, data)
            force, moment = wrenches[2 * s + 1][:3].copy(), wrenches[2 * s + 1][3:].copy()
            if process.expressed_in == "tool":
                R = data.site_xmat[site].reshape(3, 3)
                force, moment = R @ force, R @ moment
            lever = data.site_xpos[site] - data.xipos[body]
            data.xfrc_applied[:] = 0.0
            data.xfrc_applied[body, :3] = force
            data.xfrc_applied[body, 3:] = moment + np.cross(lever, force)
        mujoco.mj_step(model, data)
        if not np.all(np.isfinite(data.qacc)):
            raise PkmDynError(f"replay (MuJoCo): non-finite acceleration at t = {time_s[2 * s]:.6g} s")
        record(s + 1)
    used = tuple(float(v) for v in model.eq_solref[0]) if model.neq else (0.0, 0.0)
    return MujocoReplay(time_s=time_s[::2], task_m=task, closure_error=gaps, solref=used)


__all__ = ["INTEGRATOR", "ORDER", "MujocoReplay", "replay"]
