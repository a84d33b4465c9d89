"""The Pinocchio solver's result along a trajectory, and its NPZ / CSV files.

A container with no kinematics or dynamics. Every array has one row per sample; column labels
carry their units in the CSV (``q L1_P [m]``, ``lambda S2.fx [N]``, ...).
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ..joint_reactions import JointReactions
from ..results import ForceSeries, write_csv

#: units of the residual columns (weld closures mix translation and rotation rows)
RESIDUAL_UNITS = {
    "closure_position": "m, rad", "closure_velocity": "m/s, rad/s", "closure_acceleration": "m/s^2, rad/s^2",
    "task_position": "m, rad", "task_velocity": "m/s, rad/s", "task_acceleration": "m/s^2, rad/s^2", "kkt": "N, N m",
    "fext": "N, N m", "newton_iterations": "-", "condition_kinematics": "-", "condition_dynamics": "-",
}
_RATE_SUFFIX = {"rad": ("rad", "rad/s", "rad/s^2"), "m": ("m", "m/s", "m/s^2")}


@dataclass(frozen=True)
class Residuals:
    """Per-sample residuals of the closed-loop solve, shape (N,) each.

    Attributes:
        closure_position: max |closure error| after Newton [m; rad for weld rotations].
        closure_velocity: max |J v| [m/s; rad/s].
        closure_acceleration: max |J a + gamma| [m/s^2; rad/s^2].
        task_position, task_velocity, task_acceleration: max |task row error| [m or rad, /s, /s^2].
        kkt: max |[S J^T][F_a; lambda] - rnea(q, v, a)| [N, N m].
        fext: max |rnea(q, v, a, fext(lambda)) - S F_a| [N, N m].
        newton_iterations: Newton iterations of each sample.
        condition_kinematics: condition number of K = [J; J_t].
        condition_dynamics: condition number of [S J^T].
    """

    closure_position: np.ndarray
    closure_velocity: np.ndarray
    closure_acceleration: np.ndarray
    task_position: np.ndarray
    task_velocity: np.ndarray
    task_acceleration: np.ndarray
    kkt: np.ndarray
    fext: np.ndarray
    newton_iterations: np.ndarray
    condition_kinematics: np.ndarray
    condition_dynamics: np.ndarray

    def columns(self) -> dict[str, np.ndarray]:
        return {f"residual {f.name} [{RESIDUAL_UNITS[f.name]}]": getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class PinocchioResult:
    """Forces and closed-loop motion along a trajectory, from the Pinocchio model.

    Attributes:
        forces: F_a and F_c (``solver="pinocchio"``) with names and units.
        joint_names: the moving tree joints (Pinocchio order).
        q_names, q: configuration coordinates, shape (N, nq) [rad or m].
        v_names, v_units, v, a: velocity coordinates, shape (N, nv) [rad/s or m/s, /s^2];
            ``v_units`` is the unit of each coordinate's position (``rad`` or ``m``).
        lambda_labels, lambda_units, lambda_: closure forces, shape (N, m) [N, N m]: the force
            (weld: and moment) the limb side applies on the platform side, in frame1 axes, at
            frame2's origin; minimum-norm where indeterminate.
        wrench_tree_A_K: wrench the tree limb applies on the platform, (f; m) about A in K,
            shape (N, 6) [N, N m].
        residuals: per-sample residuals and condition numbers.
        indeterminate: labels of the lambda rows that are statically indeterminate (the null
            space of [S J^T] reaches them); empty when the closures are not redundant.
        indeterminate_constraints: names of the F_c components that depend on the indeterminate
            closure forces (they hold the minimum-norm choice's value).
        F_c_sensitivity: max over samples of |dF_c / d(unit null-space closure force)|, shape
            (6 - f,) [N or N m per N].
        indeterminacy_note: plain-text statement of the above.
        max_condition_number: largest condition number met (K or [S J^T]).
        condition_number_bound: the bound past which a pose is reported singular.
        use_armature: whether the description's armature was applied.
        reactions: every real joint's reaction (:mod:`.reactions`, docs/joint_reactions.md).
    """

    forces: ForceSeries
    joint_names: tuple[str, ...]
    q_names: tuple[str, ...]
    q: np.ndarray
    v_names: tuple[str, ...]
    v_units: tuple[str, ...]
    v: np.ndarray
    a: np.ndarray
    lambda_labels: tuple[str, ...]
    lambda_units: tuple[str, ...]
    lambda_: np.ndarray
    wrench_tree_A_K: np.ndarray
    residuals: Residuals
    indeterminate: tuple[str, ...]
    indeterminate_constraints: tuple[str, ...]
    F_c_sensitivity: np.ndarray
    indeterminacy_note: str
    max_condition_number: float
    condition_number_bound: float
    use_armature: bool
    reactions: JointReactions | None = None

    def __post_init__(self) -> None:
        n = self.forces.time_s.shape[0]
        for name, width in (("q", len(self.q_names)), ("v", len(self.v_names)), ("a", len(self.v_names)),
                            ("lambda_", len(self.lambda_labels)), ("wrench_tree_A_K", 6)):
            value = getattr(self, name)
            if value.shape != (n, width):
                raise ValueError(f"PinocchioResult.{name} has shape {value.shape}, expected ({n}, {width})")

    @property
    def time_s(self) -> np.ndarray:
        return self.forces.time_s

    @property
    def F_a(self) -> np.ndarray:
        return self.forces.F_a

    @property
    def F_c(self) -> np.ndarray:
        return self.forces.F_c

    @property
    def is_determinate(self) -> bool:
        return not self.indeterminate

    def joint(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, acceleration) of a 1-DOF joint by name, shape (N,) each."""
        if name not in self.v_names:
            raise KeyError(f"no joint {name!r}; joints: {list(self.v_names)}")
        iv = self.v_names.index(name)
        if name in self.q_names:
            position = self.q[:, self.q_names.index(name)]
        else:  # continuous joint: (cos, sin)
            ic = self.q_names.index(f"{name}.cos")
            position = np.arctan2(self.q[:, ic + 1], self.q[:, ic])
        return position, self.v[:, iv], self.a[:, iv]

    def columns(self) -> dict[str, np.ndarray]:
        """Every series as CSV columns, names with units: time, F_a, F_c, q, v, a, lambda,
        residuals."""
        cols = self.forces.columns()
        units = dict(zip(self.v_names, self.v_units))
        for k, name in enumerate(self.q_names):
            cols[f"q {name} [{units.get(name, '-')}]"] = self.q[:, k]  # '-': cos/sin of a continuous joint
        for k, name in enumerate(self.v_names):
            cols[f"v {name} [{_RATE_SUFFIX[self.v_units[k]][1]}]"] = self.v[:, k]
        for k, name in enumerate(self.v_names):
            cols[f"a {name} [{_RATE_SUFFIX[self.v_units[k]][2]}]"] = self.a[:, k]
        for k, (label, unit) in enumerate(zip(self.lambda_labels, self.lambda_units)):
            cols[f"lambda {label} [{unit}]"] = self.lambda_[:, k]
        for k, label in enumerate(("fx", "fy", "fz", "mx", "my", "mz")):
            cols[f"tree limb wrench at A {label} [{'N' if k < 3 else 'N m'}]"] = self.wrench_tree_A_K[:, k]
        cols.update(self.residuals.columns())
        return cols

    def save_csv(self, path: str | Path) -> Path:
        """Write :meth:`columns` as CSV (one row per sample)."""
        return write_csv(path, self.columns())

    def save_npz(self, path: str | Path) -> Path:
        """Write every array and label to an NPZ (``np.load`` reads it back), uncompressed: a
        trajectory's doubles shrink by ~20 % compressed, at 30x the time (0.2 s for 10,000 samples)."""
        path = Path(path)
        f = self.forces
        arrays = {
            "time_s": f.time_s, "F_a": f.F_a, "F_c": f.F_c, "q": self.q, "v": self.v, "a": self.a,
            "lambda": self.lambda_, "wrench_tree_A_K": self.wrench_tree_A_K,
            "F_c_sensitivity": self.F_c_sensitivity,
            "solver": np.array(f.solver), "mechanism": np.array(f.mechanism),
            "actuator_names": np.array(f.actuator_names), "actuator_units": np.array(f.actuator_units),
            "constraint_names": np.array(f.constraint_names), "constraint_units": np.array(f.constraint_units),
            "joint_names": np.array(self.joint_names), "q_names": np.array(self.q_names),
            "v_names": np.array(self.v_names), "v_units": np.array(self.v_units),
            "lambda_labels": np.array(self.lambda_labels), "lambda_units": np.array(self.lambda_units),
            "indeterminate": np.array(self.indeterminate, dtype=str),
            "indeterminate_constraints": np.array(self.indeterminate_constraints, dtype=str),
            "indeterminacy_note": np.array(self.indeterminacy_note),
            "max_condition_number": np.array(self.max_condition_number),
            "condition_number_bound": np.array(self.condition_number_bound),
            "use_armature": np.array(self.use_armature),
        }
        for field in fields(self.residuals):
            arrays[f"residual_{field.name}"] = getattr(self.residuals, field.name)
        with path.open("wb") as handle:
            np.savez(handle, **arrays)
        return path


__all__ = ["Residuals", "PinocchioResult"]
