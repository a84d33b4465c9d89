"""``pkm-dyn sweep``: a study file in, a results table and two figures out.

:func:`run_study` reads and checks the study (:mod:`.study`), expands its cases, runs them on
Dask (:mod:`.runner`), adds each case's parameter values and start point to its row, and writes
``sweep.csv`` (``sweep.parquet`` with pyarrow), ``workspace_map.png`` and, when parameters vary,
``sensitivity.png`` into the output folder, with ``run.json`` (the tool, its version, the date,
the study, the wall time). The folder is published as a validation report is
(:func:`pkm_dyn.harness.report.publish_report`): written whole beside ``--out`` and renamed into
place, an earlier sweep's folder replaced whole (no stale ``sensitivity.png``), a folder of other
files refused before any case runs.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from pkm_dyn.errors import PkmDynError

from .case import BASE_COLUMNS, force_columns
from .edit import read_value
from .runner import SweepRun, run_local
from .study import Case, Study, load_study, study_cases

#: where shipped studies live (validation/studies/ of the repository)
STUDIES_PACKAGE = "pkm_dyn.validation_suite.studies"


@dataclass(frozen=True)
class SweepResult:
    """A finished sweep: the study, its cases, their rows (case order), the table's columns,
    the files written, and the run (wall time, workers)."""

    study: Study
    cases: tuple[Case, ...]
    rows: tuple[dict[str, Any], ...]
    columns: tuple[str, ...]
    files: tuple[Path, ...]
    run: SweepRun

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] != "ok"]

    @property
    def cross_check_failed(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["status"] == "ok" and not r["passed"]]


def shipped_studies() -> dict[str, Path]:
    """Name -> path of every study shipped with pkm-dyn."""
    try:
        folder = resources.files(STUDIES_PACKAGE)
    except ModuleNotFoundError:
        return {}
    return {Path(str(p)).stem: Path(str(p)) for p in folder.iterdir() if str(p).endswith(".yaml")}


def find_study(spec: str | Path) -> Path:
    """A study file path, or the name of a shipped study (an existing path wins)."""
    path = Path(spec)
    if path.exists():
        return path
    shipped = shipped_studies()
    if str(spec) in shipped:
        return shipped[str(spec)]
    names = ", ".join(sorted(shipped)) or "none"
    raise PkmDynError(f"{spec}: no such study file, nor a shipped study (shipped: {names})")


def table_columns(study: Study, description: Any) -> tuple[str, ...]:
    """The table's columns for ``study`` on ``description`` (see :mod:`.table`)."""
    params = []
    for p in study.parameters:
        params += [p.name, f"{p.name} (set)"] if p.relative else [p.name]
    starts = [f"start {t.name} [m]" for t in description.task_coordinates]
    actuators = list(zip(description.actuated_joints, description.actuator_units))
    constraints = [(vj.name, unit) for (_, vj), unit in zip(description.virtual_joints, description.constraint_units)]
    head = [c for c in BASE_COLUMNS if c not in ("error", "case wall time [s]")]
    return tuple(head[:1] + params + starts + head[1:] + force_columns(actuators, constraints)
                 + ["error", "case wall time [s]"])


def case_identity(study: Study, case: Case, description: Any, own_values: dict[str, float]) -> dict[str, Any]:
    """The parameter values and start point of ``case`` as table cells."""
    row: dict[str, Any] = {}
    for (name, _, _, value, relative) in case.changes:
        row[name] = value
        if relative:
            row[f"{name} (set)"] = value * own_values[name]
    for t, x in zip(description.task_coordinates, case.start):
        row[f"start {t.name} [m]"] = x
    return row


def run_study(spec: str | Path, out: str | Path, *, workers: int = 2, scheduler: str | None = None,
              show_progress: bool = True) -> SweepResult:
    """Run the study ``spec`` (a path or a shipped study's name) and publish its table and
    figures as the folder ``out`` (module docstring)."""
    from pkm_dyn.description import load_description
    from pkm_dyn.harness.report import MARKER, check_out_folder, publish_report, strict_json

    from .plots import plot_sensitivity, plot_workspace_map
    from .table import write_table

    study = load_study(find_study(spec))
    cases = study_cases(study)
    folder = Path(out)
    check_out_folder(folder)  # a bad --out fails before the cases run, and nothing is created
    description = load_description(cases[0].description)
    own = {p.name: read_value(cases[0].description, p.kind, p.path) for p in study.parameters}
    run = run_local(cases, workers=workers, scheduler=scheduler, show_progress=show_progress)
    rows = tuple({**case_identity(study, case, description, own), **row} for case, row in zip(cases, run.rows))
    columns = table_columns(study, description)
    names = [t.name for t in description.task_coordinates]
    marker = strict_json(_sweep_record(study, spec, run), folder / MARKER)

    def write(staging: Path) -> dict[str, Path]:
        written = write_table(rows, columns, staging)
        written.append(plot_workspace_map(study, rows, columns, names, staging / "workspace_map.png"))
        sensitivity = plot_sensitivity(study, rows, columns, staging / "sensitivity.png")
        if sensitivity is not None:
            written.append(sensitivity)
        (staging / MARKER).write_text(marker)
        return {path.name: path for path in written}

    files = tuple(publish_report(folder, write).values())  # the table and the figures (run.json is their marker)
    return SweepResult(study=study, cases=tuple(cases), rows=rows, columns=columns, files=files, run=run)


def _sweep_record(study: Study, spec: str | Path, run: SweepRun) -> dict[str, Any]:
    """The sweep folder's ``run.json``: what marks it as a pkm-dyn report, and what varies from
    run to run (the date, the wall time [s], the workers)."""
    import datetime

    from pkm_dyn import __version__

    return {"tool": "pkm-dyn", "report_format": 1, "kind": "sweep", "version": __version__,
            "date_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "study": study.name, "study_file": str(spec), "cases": len(run.rows), "workers": run.workers,
            "wall_s": float(run.wall_s)}
