r"""Solve a description along a task trajectory with MuJoCo: the exact answer (the KKT system of
:mod:`.dynamics`) and, beside it, MuJoCo's native soft-constraint answer.

The soft answer is what a MuJoCo user would get from ``mj_inverse``: with the same q, v and a,
MuJoCo's constraint solver computes the equality-constraint forces from its soft model (solref,
solimp of :mod:`.model`), ``efc_force = -D (J a - a_ref)`` with the reference acceleration
``a_ref = -Jdot v - b J v - k r``, not from the requirement ``M a + c = S F_a + J^T lambda``;
``qfrc_inverse`` then holds the generalized force the joints would need. On an exactly closed,
consistent motion (``r = 0``, ``J v = 0``, ``J a = -Jdot v``) the deviation ``J a - a_ref``
vanishes, so the closures carry no force whatever solref and solimp are, and ``qfrc_inverse``
is the tree's ``M a + c``. Its actuated entries are MuJoCo's F_a; its unactuated entries, which
must be zero for the actuators alone to produce the motion, carry the loads the closures should
have. Neither is compared at the exact level: they are reported (``max_constraint_force`` shows
the closures' share).
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..description import Description
from ..results import ForceSeries, Progress
from ..trajectory import TaskSamples
from .dynamics import MujocoDynamicsWorkspace
from .kinematics import MujocoKinematicsWorkspace
from .model import SOLIMP, SOLREF, MujocoModel, build_mujoco_model

PROGRESS_STEPS = 100


@dataclass(frozen=True)
class SoftAnswer:
    """MuJoCo's native (soft-constraint) inverse dynamics along the trajectory.

    Attributes:
        F_a: ``qfrc_inverse`` at the actuated dofs, (N, f) [N or N m].
        unactuated_residual: max |qfrc_inverse| over the unactuated dofs per sample, (N,)
            [N, N m] (zero for a consistent answer).
        solref, solimp: the equality constraints' soft parameters.
        max_rel: max |F_a soft - F_a exact| / peak |F_a exact| per actuator, (f,) [-].
        max_constraint_force: max |efc_force| of the equality rows over the samples [N, N m or
            MuJoCo's weld-moment units], against ``max_exact_lambda``, max |lambda| of the exact
            solve [N, N m].
    """

    F_a: np.ndarray
    unactuated_residual: np.ndarray
    solref: tuple[float, ...]
    solimp: tuple[float, ...]
    max_rel: np.ndarray
    max_constraint_force: float
    max_exact_lambda: float

    def as_json(self) -> dict:
        return {"solref": list(self.solref), "solimp": list(self.solimp),
                "max_constraint_force": self.max_constraint_force, "max_exact_lambda": self.max_exact_lambda,
                "F_a_max_rel_to_exact": [float(v) for v in self.max_rel],
                "max_unactuated_qfrc_inverse": float(np.max(self.unactuated_residual)) if self.unactuated_residual.size else 0.0}


@dataclass(frozen=True)
class MujocoResult:
    """MuJoCo's answer along a trajectory.

    Attributes:
        forces: the exact F_a, F_c (solver "mujoco").
        qpos, qvel, qacc: (N, nv) in MuJoCo's dof order (``joint_names``); ``joint_units``
            the position unit (``m`` or ``rad``) of the joints ``joint_units_names``.
        lambda_labels, lambda_units: one per closure row (``S1.fx`` ...: K axes).
        lambda_: closure forces (N, m) [N, N m], K axes.
        residuals: name -> (N,) per-sample residuals (closure_position, closure_velocity,
            closure_acceleration, kkt, fext, site_acceleration, condition_kinematics,
            condition_dynamics).
        soft: MuJoCo's native soft-constraint answer (None when not computed).
        mass_floor_kg, floored_bodies: the mass floor and the links it was applied to.
    """

    forces: ForceSeries
    joint_names: tuple[str, ...]
    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    lambda_: np.ndarray
    residuals: dict[str, np.ndarray]
    soft: SoftAnswer | None
    mass_floor_kg: float
    floored_bodies: tuple[str, ...]
    joint_units_names: tuple[str, ...] = ()
    joint_units: tuple[str, ...] = ()
    lambda_labels: tuple[str, ...] = ()
    lambda_units: tuple[str, ...] = ()

    @property
    def F_a(self) -> np.ndarray:
        return self.forces.F_a

    @property
    def F_c(self) -> np.ndarray:
        return self.forces.F_c

    def columns(self) -> dict[str, np.ndarray]:
        """Every series as CSV columns, names with units: time, exact F_a and F_c, qpos, qvel,
        qacc per joint, lambda (K axes), residuals, and the soft answer's F_a."""
        cols = self.forces.columns()
        units = dict(zip(self.joint_units_names, self.joint_units))
        rate = {"m": ("m/s", "m/s^2"), "rad": ("rad/s", "rad/s^2")}
        for k, name in enumerate(self.joint_names):
            unit = units[name]
            cols[f"qpos {name} [{unit}]"] = self.qpos[:, k]
            cols[f"qvel {name} [{rate[unit][0]}]"] = self.qvel[:, k]
            cols[f"qacc {name} [{rate[unit][1]}]"] = self.qacc[:, k]
        for k, (label, unit) in enumerate(zip(self.lambda_labels, self.lambda_units)):
            cols[f"lambda {label} [{unit}]"] = self.lambda_[:, k]
        for name, values in self.residuals.items():
            cols[f"residual {name}"] = values
        if self.soft is not None:
            for k, (name, unit) in enumerate(zip(self.forces.actuator_names, self.forces.actuator_units)):
                cols[f"soft F_a{k + 1} {name} [{unit}]"] = self.soft.F_a[:, k]
            cols["soft max |qfrc_inverse| unactuated [N or N m]"] = self.soft.unactuated_residual
        return cols

    @property
    def max_condition_number(self) -> float:
        r = self.residuals
        return float(max(np.max(r["condition_kinematics"]), np.max(r["condition_dynamics"])))


def home_qpos(mm: MujocoModel, kin: MujocoKinematicsWorkspace) -> np.ndarray:
    """The description's home with the closures refined by Newton on MuJoCo's side."""
    q, _, _ = kin.newton(mm.qpos_from_positions(mm.description.home), None)
    return q


def solve_model(mm: MujocoModel, samples: TaskSamples, *, progress: Progress | None = None,
                soft: bool = True) -> MujocoResult:
    """Solve ``samples`` on a built MuJoCo model (see :func:`solve`)."""
    description = mm.description
    n, f, nv, m = samples.count, mm.dof, mm.nv, mm.closure_rows
    kin = MujocoKinematicsWorkspace(mm)
    dyn = MujocoDynamicsWorkspace(mm)
    soft_data = mujoco.MjData(mm.model) if soft else None
    Q, V, Acc = np.empty((n, nv)), np.empty((n, nv)), np.empty((n, nv))
    F_a, F_c, lam = np.empty((n, f)), np.empty((n, len(mm.virtual_joints))), np.empty((n, m))
    soft_F_a, soft_res = np.empty((n, f)), np.empty(n)
    soft_efc = 0.0
    unactuated = np.setdiff1d(np.arange(nv), mm.actuated_dof)
    res = {k: np.empty(n) for k in ("closure_position", "closure_velocity", "closure_acceleration", "kkt", "fext",
                                    "site_acceleration", "condition_kinematics", "condition_dynamics")}
    process = description.loads.process_wrench
    process_samples = process.sample(samples.time_s) if process is not None else None
    q_from = home_qpos(mm, kin)
    kin.set_state(q_from)
    x_from = kin.task_values()
    q_guess = q_from
    step = max(1, n // PROGRESS_STEPS)
    t, x, xd, xdd = samples.time_s, samples.position, samples.velocity, samples.acceleration
    for k in range(n):
        time_k = float(t[k])
        if k > 0:
            dt = time_k - float(t[k - 1])
            q_from, x_from = Q[k - 1], x[k - 1]
            q_guess = Q[k - 1] + V[k - 1] * dt + 0.5 * Acc[k - 1] * dt * dt
        ks = kin.solve(q_guess, x[k], xd[k], xdd[k], k, time_k, q_from=q_from, x_from=x_from)
        process_k = None if process_samples is None else process_samples[k]
        fs = dyn.solve(ks.qpos, ks.qvel, ks.qacc, ks.J, k, time_k, process_wrench=process_k)
        Q[k], V[k], Acc[k] = ks.qpos, ks.qvel, ks.qacc
        F_a[k], F_c[k], lam[k] = fs.F_a, fs.F_c, fs.lambda_
        res["closure_position"][k] = ks.position_residual
        res["closure_velocity"][k] = ks.velocity_residual
        res["closure_acceleration"][k] = ks.acceleration_residual
        res["kkt"][k], res["fext"][k] = fs.kkt_residual, fs.fext_residual
        res["site_acceleration"][k] = fs.closure_acceleration_residual
        res["condition_kinematics"][k], res["condition_dynamics"][k] = ks.condition_number, fs.condition_number
        if soft_data is not None:
            soft_data.qpos[:], soft_data.qvel[:], soft_data.qacc[:] = ks.qpos, ks.qvel, ks.qacc
            mujoco.mj_inverse(mm.model, soft_data)
            # qfrc_inverse is the net external generalized force; the process wrench's share
            # (at the same state, dyn's data) is not the actuators'
            needed = soft_data.qfrc_inverse - dyn.process_qfrc(dyn.process_wrench_K(process_k))
            soft_F_a[k] = needed[mm.actuated_dof]
            if soft_data.nefc:
                soft_efc = max(soft_efc, float(np.max(np.abs(soft_data.efc_force[: soft_data.nefc]))))
            soft_res[k] = float(np.max(np.abs(needed[unactuated]))) if unactuated.size else 0.0
        if progress is not None and ((k + 1) % step == 0 or k + 1 == n):
            progress(k + 1, n)
    forces = ForceSeries(
        solver="mujoco", mechanism=description.name, time_s=np.array(t, dtype=float), F_a=F_a, F_c=F_c,
        actuator_names=tuple(description.actuated_joints), actuator_units=description.actuator_units,
        constraint_names=tuple(vj.name for vj in mm.virtual_joints), constraint_units=description.constraint_units,
    )
    soft_answer = None
    if soft_data is not None:
        peak = np.maximum(np.max(np.abs(F_a), axis=0), np.finfo(float).tiny) if n else np.ones(f)
        soft_answer = SoftAnswer(F_a=soft_F_a, unactuated_residual=soft_res, solref=tuple(float(v) for v in (mm.model.eq_solref[0] if mm.model.neq else SOLREF)),
                                 solimp=tuple(float(v) for v in (mm.model.eq_solimp[0] if mm.model.neq else SOLIMP)),
                                 max_rel=np.max(np.abs(soft_F_a - F_a), axis=0) / peak if n else np.zeros(f),
                                 max_constraint_force=soft_efc,
                                 max_exact_lambda=float(np.max(np.abs(lam))) if lam.size else 0.0)
    names = tuple(description.joint_order)
    order = sorted(names, key=lambda j: mm.joint_dof[j])
    labels, units = [], []
    for c in mm.closures:
        comps = ("fx", "fy", "fz") if c.type == "point" else ("fx", "fy", "fz", "mx", "my", "mz")
        labels += [f"{c.name}.{comp}" for comp in comps]
        units += ["N" if comp.startswith("f") else "N m" for comp in comps]
    return MujocoResult(forces=forces, joint_names=tuple(order), qpos=Q, qvel=V, qacc=Acc, lambda_=lam, residuals=res,
                        soft=soft_answer, mass_floor_kg=mm.mass_floor_kg, floored_bodies=mm.floored_bodies,
                        joint_units_names=tuple(order),
                        joint_units=tuple("m" if description.joints[j].type == "prismatic" else "rad" for j in order),
                        lambda_labels=tuple(labels), lambda_units=tuple(units))


def solve(mechanism: Description | MujocoModel, samples: TaskSamples, *, progress: Progress | None = None,
          soft: bool = True, use_armature: bool = True) -> MujocoResult:
    """F_a and F_c of a mechanism along ``samples`` by MuJoCo (exact KKT solve), and MuJoCo's
    soft-constraint answer beside it (``soft=False`` skips it).

    Raises :class:`~pkm_dyn.errors.DescriptionError` (MuJoCo cannot read the description),
    :class:`~pkm_dyn.errors.WorkspaceError` or :class:`~pkm_dyn.errors.SingularityError`
    naming the sample and time.
    """
    mm = mechanism if isinstance(mechanism, MujocoModel) else build_mujoco_model(mechanism, use_armature=use_armature)
    return solve_model(mm, samples, progress=progress, soft=soft)


__all__ = ["MujocoResult", "SoftAnswer", "solve", "solve_model", "home_qpos"]
