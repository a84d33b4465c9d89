"""One case of a study: write its description, run both solvers, reduce the run to one table row.

:func:`run_case` is what a Dask worker executes; it needs only the pickled :class:`Case` and
never raises for a case that cannot run (an unreachable start point, a singular pose, a pivot
moved out of assembly): that case's row has ``status`` ``failed`` and the error's one line.

Forces are the screw-theory solver's (the product under test); the worst cross-check residual
says how far the Pinocchio model is from them (``max |screw - Pinocchio| / peak`` over every
compared channel, joint reactions included).
"""
from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from pkm_dyn.errors import PkmDynError

from .edit import Change, write_case_description
from .families import duration_s, family_samples
from .study import Case

#: Row keys that every row has, whatever the description.
BASE_COLUMNS = ("case", "status", "passed", "error", "grid_i", "grid_j", "duration [s]", "case wall time [s]")


def case_changes(case: Case) -> list[Change]:
    return [Change(kind, path, value, relative) for _, kind, path, value, relative in case.changes]


def force_columns(actuators: list[tuple[str, str]], constraints: list[tuple[str, str]]) -> list[str]:
    """The metric columns for a description with these (name, unit) actuators and constraints."""
    cols = []
    for k, (name, unit) in enumerate(actuators):
        cols += [f"peak |F_a{k + 1}| {name} [{unit}]", f"rms F_a{k + 1} {name} [{unit}]"]
    for k, (name, unit) in enumerate(constraints):
        cols.append(f"peak |F_c{k + 1}| {name} [{unit}]")
    return cols + ["peak reaction force [N]", "peak reaction force joint", "peak reaction moment [N m]",
                   "peak reaction moment joint", "worst residual [-]", "worst residual channel"]


def run_metrics(run: Any) -> dict[str, Any]:
    """Peaks and RMS of a :class:`~pkm_dyn.harness.harness.ValidationRun` (screw solver's forces)."""
    forces = run.candidate.forces
    row: dict[str, Any] = {}
    for k, (name, unit) in enumerate(zip(forces.actuator_names, forces.actuator_units)):
        column = forces.F_a[:, k]
        row[f"peak |F_a{k + 1}| {name} [{unit}]"] = float(np.max(np.abs(column)))
        row[f"rms F_a{k + 1} {name} [{unit}]"] = float(np.sqrt(np.mean(column**2)))
    for k, (name, unit) in enumerate(zip(forces.constraint_names, forces.constraint_units)):
        row[f"peak |F_c{k + 1}| {name} [{unit}]"] = float(np.max(np.abs(forces.F_c[:, k])))
    reactions = run.candidate.reactions
    row.update({"peak reaction force [N]": math.nan, "peak reaction force joint": "",
                "peak reaction moment [N m]": math.nan, "peak reaction moment joint": ""})
    if reactions is not None:
        # joints whose reaction hangs on the modelling choice of a redundant closure have no
        # unique value (docs/joint_reactions.md): left out of the peaks
        keep = [j for j, name in enumerate(reactions.names) if name not in reactions.indeterminate]
        if keep:
            wrench = reactions.wrench_K[:, keep, :]
            force = np.max(np.linalg.norm(wrench[:, :, :3], axis=2), axis=0)
            moment = np.max(np.linalg.norm(wrench[:, :, 3:], axis=2), axis=0)
            row["peak reaction force [N]"] = float(force.max())
            row["peak reaction force joint"] = reactions.names[keep[int(force.argmax())]]
            row["peak reaction moment [N m]"] = float(moment.max())
            row["peak reaction moment joint"] = reactions.names[keep[int(moment.argmax())]]
    worst = run.comparison.worst
    label, value = f"{worst.channel} {worst.name}", worst.max_rel
    if run.reactions is not None and run.reactions.worst is not None and run.reactions.worst.max_rel > value:
        label, value = f"reaction {run.reactions.worst.joint}", run.reactions.worst.max_rel
    row["worst residual [-]"] = float(value)
    row["worst residual channel"] = label
    return row


def run_case(case: Case) -> dict[str, Any]:
    """Run one case and return its row (never raises for a case that cannot run; see the module)."""
    from pkm_dyn.harness.harness import run_validation

    start = time.perf_counter()
    row: dict[str, Any] = {"case": case.index, "status": "ok", "passed": "", "error": "",
                           "grid_i": case.grid_index[0], "grid_j": case.grid_index[1],
                           "duration [s]": duration_s(case.motion)}
    with tempfile.TemporaryDirectory(prefix="pkm-dyn-sweep-") as folder:
        try:
            sidecar = write_case_description(case.description, case_changes(case), folder)
            task = family_samples(case.motion, case.start, case.axes, case.samples)
            run = run_validation(sidecar, task, level=case.level, threshold_rel=case.threshold, show_progress=False)
            row.update(run_metrics(run))
            row["passed"] = bool(run.passed)
        except (PkmDynError, np.linalg.LinAlgError) as err:
            row["status"] = "failed"
            # the case's copy is gone once the row is returned: name the user's file instead
            source = Path(case.description)
            copy = Path(folder) / source.parent.name
            text = (f"{type(err).__name__}: {err}".replace(str(copy / source.name), f"{source} (case copy)")
                    .replace(str(copy), f"{source.parent} (case copy)"))
            row["error"] = " ".join(text.split())
    row["case wall time [s]"] = time.perf_counter() - start
    return row

