"""Write a validation run's report folder, atomically.

Files: ``residuals.json`` (per-channel statistics, verdict, assumptions, indeterminacy; a pure
function of the inputs, byte-identical across identical runs), ``run.json`` (what varies from
run to run: the tool version, the date, the command line, timings; it also marks the folder as
a pkm-dyn report), ``timeseries.csv`` (time and both solvers' F_a and F_c, units in the
headers), the figures ``forces``, ``residuals``, ``reaction_residuals`` (the joint reactions'
residuals), each as ``.png`` or the formats asked for (``--format png,svg,pdf``),
``report.md`` (the tables and the assumptions), and the full records as NPZ:
``pinocchio_model.npz`` (the reference model's joint motion, closure forces and residuals) and
``joint_reactions.npz`` (both solvers' reactions, in K and in each child frame); with
``--tables npz,csv`` also as ``pinocchio_model.csv`` and ``joint_reactions.csv``. For the paper
level ``ablation``, and with a sensitivity study (``--study``) ``sensitivity_duration`` and
``sensitivity_mass_ratio``. With ``--engines ...,mujoco`` also ``mujoco_model.npz`` (and
``.csv`` with ``--tables``: MuJoCo's joint motion, closure forces, residuals and soft answer)
and the figure ``mujoco_soft``; the third engine's pairs are in ``residuals.json``
(:mod:`.engines`).

A report cannot lie: every file is written into a temporary folder beside ``--out`` and the
folder is renamed into place only when complete (an existing report is first renamed aside whole,
then removed), so a reader sees the old report, the new one, or (for an instant) none, never a
mix: not after Ctrl-C, not when two runs write the same ``--out``, and no stale file of an
earlier run (an ``ablation.png``) survives. ``--out`` is checked before anything is solved: it
must be creatable, and an existing one must be empty or hold a pkm-dyn report.
"""
from __future__ import annotations

import datetime
import errno
import json
import os
import platform
import shutil
import tempfile
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from pkm_dyn.errors import OptionError, PkmDynError
from pkm_dyn.results import write_csv

from .compare import channel_labels, format_table, stacked
from .compare_reactions import format_reaction_table
from .engines import format_pairs, plot_soft_constraints
from .engines import json_section as engines_json
from .harness import ASSUMPTION_FLAGS, ValidationRun, format_ablation, verdict_line
from .figure_workers import FigureJob, FigureWorkers
from .figures import DEFAULT_DPI, parse_formats
from .plots import ENVELOPE_BINS, plot_ablation, plot_fig3, plot_reaction_residuals, plot_residuals

#: The formats of the full records (``pinocchio_model``, ``joint_reactions``, ``mujoco_model``):
#: NPZ, exact and fast, is always written; CSV (a spreadsheet's view of the same numbers, exact
#: too) on request, ``--tables npz,csv``: it costs about 0.5 us a value, a few seconds for the
#: joint reactions of a 10,000-sample run, which the NPZ writes in a few hundredths.
TABLE_FORMATS = ("npz", "csv")
#: The file that marks a folder as a pkm-dyn report (with ``"tool": "pkm-dyn"`` inside).
MARKER = "run.json"
#: Times a publication retries when concurrent runs keep replacing ``--out`` under it.
PUBLISH_ATTEMPTS = 50

def residuals_json(run: ValidationRun) -> dict:
    """The ``residuals.json`` document."""
    c = run.comparison
    doc = {
        "mechanism": run.description.name,
        "level": run.level,
        "samples": int(run.samples.count),
        "duration_s": float(run.samples.time_s[-1] - run.samples.time_s[0]),
        "threshold_rel": float(c.threshold_rel),
        "passed": bool(run.passed),
        "channels": {s.channel: s.as_json() for s in c.channels},
        "forces_passed": bool(c.passed),
        "reference": "pinocchio",
        "candidate": "screw",
        "residual": "screw - pinocchio",
        "description": run.description.sidecar_path,
        "screw_description": run.screw_description.sidecar_path,
        "assumptions": run.assumptions(),
        "screw_assumptions": {f: bool(getattr(run.candidate.assumptions, f)) for f in ASSUMPTION_FLAGS},
    }
    doc["max_condition_number"] = {"pinocchio": float(run.reference.max_condition_number),
                                   "screw": float(run.candidate.max_condition_number)}
    doc["indeterminate_closure_rows"] = [str(r) for r in run.reference.indeterminate]
    doc["indeterminate_constraints"] = [str(r) for r in run.reference.indeterminate_constraints]
    if run.reactions is not None:
        doc["reactions"] = run.reactions.as_json()
    doc["indeterminacy"] = {
        "pinocchio": {"constraints": [str(r) for r in run.reference.indeterminate_constraints],
                      "note": run.reference.indeterminacy_note},
        "screw": {"constraints": [str(r) for r in run.candidate.indeterminate_constraints],
                  "note": run.candidate.indeterminacy_note},
        "agree": c.indeterminacy_disagreement is None,
        "disagreement": c.indeterminacy_disagreement,
    }
    for name, stats in doc["channels"].items():
        if not stats["compared"]:
            stats["indeterminate"] = ("statically indeterminate: the value depends on a modelling choice "
                                      "(screw: body_owners; Pinocchio: the minimum-norm closure forces); not compared")
    doc.update(engines_json(run))
    if run.ablation:
        doc["ablation"] = [
            {"label": row.label, "assumptions": row.assumptions, "passed": row.comparison.passed,
             "max_rel": {s.channel: s.max_rel for s in row.comparison.channels}}
            for row in run.ablation
        ]
    if run.study is not None:
        doc["study"] = run.study.as_json()
    return doc


def timeseries_columns(run: ValidationRun) -> dict[str, np.ndarray]:
    labels = channel_labels(run.reference.forces)
    columns = {"time [s]": run.reference.forces.time_s}
    engines = [("screw", run.candidate.forces), ("pinocchio", run.reference.forces)]
    if run.mujoco is not None:
        engines.append(("mujoco", run.mujoco.result.forces))
    for solver, forces in engines:
        values = stacked(forces)
        for k, (channel, name, unit) in enumerate(labels):
            columns[f"{solver} {channel} {name} [{unit}]"] = values[:, k]
    return columns


def report_markdown(run: ValidationRun) -> str:
    doc = residuals_json(run)
    lines = [f"# Validation: {run.description.name}", "",
             f"Level **{run.level}**, {doc['samples']} samples over {doc['duration_s']:.3g} s; "
             f"pass when max |residual| / peak < {doc['threshold_rel']:g} on every channel: "
             f"**{verdict_line(run)}**.", "", "```", format_table(run.comparison), "```", ""]
    if run.reactions is not None:
        lines += ["## Joint reactions (docs/joint_reactions.md)", "",
                  "Parent side on child side, at the joint origin; the residual is the largest difference of the six "
                  "components in K over the joint's peak force (or moment); the magnitudes are for reading.", "",
                  "```", format_reaction_table(run.reactions), "```", "", "![reaction residuals](reaction_residuals.png)", ""]
    if run.mujoco is not None:
        lines += ["## The third engine: MuJoCo", "", "```", format_pairs(run).strip(), "```", "",
                  "![MuJoCo soft constraints](mujoco_soft.png)", ""]
    if run.ablation:
        lines += ["## Ablation: each simplification alone (max |residual| / peak)", "", "```", format_ablation(run), "```", ""]
    if run.study is not None:
        from .study import format_study

        lines += ["## Sensitivity study: the share of each simplification", "",
                  f"Each row is a paper-level run of a generated TriMule full variant ({run.study.samples} samples); a share is "
                  "the worst max |residual| / peak over the F_a (F_c) channels with that simplification alone. The duration "
                  f"sweep keeps the parameters; the mass sweep (S-joint bodies / platform mass) keeps T = "
                  f"{run.study.base_duration_s:g} s and the socket share.", "",
                  "```", format_study(run.study), "```", "",
                  "![share against the duration](sensitivity_duration.png)", "",
                  "![share against the S-joint mass ratio](sensitivity_mass_ratio.png)", ""]
    lines += ["## Assumptions", ""] + [f"- {a}" for a in doc["assumptions"]] + [""]
    if doc.get("indeterminate_closure_rows") or run.candidate.indeterminate_constraints:
        lines += ["## Static indeterminacy", "",
                  f"- screw solver (its own analysis of body_owners): {run.candidate.indeterminacy_note}",
                  f"- Pinocchio model (rank of [S J^T]): {run.reference.indeterminacy_note}",
                  f"- closure rows with minimum-norm forces: {', '.join(doc['indeterminate_closure_rows']) or 'none'}",
                  f"- {'the two agree' if doc['indeterminacy']['agree'] else 'FAIL: ' + doc['indeterminacy']['disagreement']}",
                  ""]
    lines += ["![forces](forces.png)", "", "![residuals](residuals.png)", ""]
    if run.ablation:
        lines += ["![ablation](ablation.png)", ""]
    return "\n".join(lines)


def ensure_folder(out_dir: Path) -> Path:
    """Create a folder, or raise a :class:`PkmDynError` naming it (the folders of ``pkm-dyn
    suite --out`` and ``pkm-dyn sweep --out``, which hold reports and tables; a report folder
    itself is published atomically by :func:`publish_report`)."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise PkmDynError(f"cannot create the report folder {out_dir}: {err.strerror or err}") from err
    return out_dir


def strict_json(document: dict, path: Path) -> str:
    """``document`` as strict JSON (no NaN or inf: ``allow_nan=False``), keys in a fixed order.
    A non-finite value would be a solver bug past its own checks: it is an error naming the file,
    never a report."""
    try:
        return json.dumps(document, indent=2, allow_nan=False) + "\n"
    except ValueError as err:
        raise PkmDynError(f"{path}: the report holds a value that is not finite ({err}); no report written") from None


def run_record(run: ValidationRun, argv: list[str] | None = None) -> dict:
    """The ``run.json`` document: what differs between identical runs (and the report marker)."""
    def version(package: str) -> str | None:
        try:
            return metadata.version(package)
        except metadata.PackageNotFoundError:
            return None

    from pkm_dyn import __version__

    return {
        "tool": "pkm-dyn",
        "report_format": 1,
        "version": __version__,
        "date_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": ["pkm-dyn", *argv] if argv is not None else None,
        "timings_s": {k: float(v) for k, v in run.timings_s.items()},
        "python": platform.python_version(),
        "numpy": np.__version__,
        "pinocchio": version("pin"),
        "platform": platform.platform(),
    }


def is_report_folder(path: Path) -> bool:
    """``path`` holds a pkm-dyn report: its ``run.json`` says ``"tool": "pkm-dyn"`` (or, from
    before ``run.json`` existed, its ``residuals.json`` names both solvers)."""
    try:
        marker = json.loads((path / MARKER).read_text())
        return isinstance(marker, dict) and marker.get("tool") == "pkm-dyn"
    except (OSError, ValueError, UnicodeDecodeError):
        pass
    try:
        legacy = json.loads((path / "residuals.json").read_text())
        return isinstance(legacy, dict) and legacy.get("reference") == "pinocchio" and legacy.get("candidate") == "screw"
    except (OSError, ValueError, UnicodeDecodeError):
        return False


def _refusal(out: Path) -> OptionError:
    return OptionError("--out", f"{out} holds files that are not a pkm-dyn report (no {MARKER} of pkm-dyn); "
                                "refusing to replace it: choose another folder or empty it")


def check_out_folder(out: Path) -> None:
    """Raise :class:`~pkm_dyn.errors.OptionError` (``--out``) unless a report can be published
    at ``out``: it is absent, an empty folder or a pkm-dyn report, and the nearest existing folder
    above it accepts new entries (probed with a temporary folder, removed at once: nothing is
    left behind)."""
    out = Path(out)
    target = os.path.abspath(out)
    try:
        here = os.getcwd()
    except OSError:
        here = None
    if here is not None and (here == target or here.startswith(target.rstrip(os.sep) + os.sep)):
        raise OptionError("--out", f"{out} is the current folder or holds it; a report replaces its folder whole: "
                                   "choose a subfolder")
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise OptionError("--out", f"{out} exists and is not a folder")
        try:
            empty = not any(out.iterdir())
        except OSError as err:
            raise OptionError("--out", f"{out}: cannot read it ({err.strerror or err})") from None
        if not empty and not is_report_folder(out):
            raise _refusal(out)
    parent = Path(os.path.abspath(out)).parent  # "." and ".." resolved: renames need a real name
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OptionError("--out", f"{out}: {parent} is not a folder")
    try:
        probe = tempfile.mkdtemp(prefix=".pkm-dyn-probe-", dir=parent)
        os.rmdir(probe)
    except OSError as err:
        raise OptionError("--out", f"{out}: cannot create a report there ({parent}: {err.strerror or err})") from None


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _publish(staging: Path, out: Path) -> None:
    """Rename the complete folder ``staging`` to ``out``; an existing report at ``out`` (an
    earlier or a concurrent run's) is renamed aside whole first, then removed."""
    for _ in range(PUBLISH_ATTEMPTS):
        try:
            os.rename(staging, out)  # replaces an empty folder in one step
            return
        except OSError as err:
            if err.errno not in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR, errno.EISDIR):
                raise
        try:
            inode = os.stat(out).st_ino
        except FileNotFoundError:
            continue  # a concurrent run moved it away meanwhile
        if not out.is_dir() or not is_report_folder(out):
            try:
                replaced = os.stat(out).st_ino != inode
            except FileNotFoundError:
                replaced = True
            if not replaced:  # the same folder, and not a report: refuse it
                raise _refusal(out)
            continue  # a concurrent run swapped it while it was read: look again
        aside = Path(tempfile.mkdtemp(prefix=f".{out.name}.pkm-dyn-old-", dir=out.parent))
        old = aside / "report"
        try:
            try:
                os.rename(out, old)
            except FileNotFoundError:
                continue  # a concurrent run moved it first: try again
            try:
                os.rename(staging, out)
                return
            except OSError as err:
                if err.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                    raise
                # a concurrent run published between the two renames: its report is newer, retry
            except BaseException:
                # interrupted between the renames: put the old report back rather than leave none
                if not out.exists() and old.exists():
                    os.rename(old, out)
                raise
        finally:
            shutil.rmtree(aside, ignore_errors=True)
    raise PkmDynError(f"{out}: could not publish the report after {PUBLISH_ATTEMPTS} attempts (other runs keep "
                      "replacing it)")


def parse_tables(value: str | tuple[str, ...] | list[str] | None) -> tuple[str, ...]:
    """``"npz,csv"`` (or a sequence) as a tuple of record formats, ``npz`` first and always
    there. Raises :class:`~pkm_dyn.errors.OptionError` (``--tables``) for an unknown or empty one."""
    if value is None:
        return ("npz",)
    parts = [p.strip().lower() for p in (value.split(",") if isinstance(value, str) else value)]
    if not parts or any(not p for p in parts):
        raise OptionError("--tables", f"expects a comma-separated list of {', '.join(TABLE_FORMATS)}, got {value!r}")
    unknown = [p for p in parts if p not in TABLE_FORMATS]
    if unknown:
        raise OptionError("--tables", f"unknown table format {unknown[0]!r} (use {', '.join(TABLE_FORMATS)})")
    return ("npz",) + tuple(dict.fromkeys(p for p in parts if p != "npz"))


def _save_npz(path: Path, arrays: dict[str, np.ndarray]) -> Path:
    """An uncompressed NPZ (``np.load`` reads it back): a trajectory's doubles shrink by ~20 %
    compressed, at ~30x the time, so the few megabytes are not worth it."""
    with path.open("wb") as handle:
        np.savez(handle, **arrays)
    return path


def _reactions_arrays(run: ValidationRun) -> dict[str, np.ndarray]:
    """``joint_reactions.npz``: time and both solvers' reaction records
    (:meth:`~pkm_dyn.joint_reactions.JointReactions.npz_arrays`, prefixed ``screw_`` and
    ``pinocchio_``)."""
    arrays = {"time_s": run.reference.forces.time_s}
    arrays.update(run.candidate.reactions.npz_arrays())
    arrays.update(run.reference.reactions.npz_arrays())
    return arrays


def _columns_arrays(columns: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """A CSV-style table as NPZ arrays: ``columns`` (the names with units, in order) and
    ``values`` (N, columns)."""
    names = list(columns)
    return {"columns": np.array(names, dtype=str),
            "values": np.column_stack([np.asarray(columns[n], dtype=float) for n in names])}


def _study_duration(run) -> Figure:
    from .study_plots import plot_study_duration

    return plot_study_duration(run.study, run.description.name)


def _study_mass_ratio(run) -> Figure:
    from .study_plots import plot_study_mass_ratio

    return plot_study_mass_ratio(run.study, run.description.name)


def figure_jobs(run: ValidationRun, formats: tuple[str, ...]) -> list[FigureJob]:
    """The report's figures, in the order the report lists them, each with its rough cost."""
    # PNG lines go through their pixel envelope (plots.envelope: the same picture, a fraction of
    # the points); vector formats, which a reader zooms into, get every sample
    bins = ENVELOPE_BINS if set(formats) == {"png"} else None
    # weights: panels, a log-scale panel (more tick labels) counting a little more
    jobs = [FigureJob("forces", plot_fig3, {"bins": bins}, 6.0),
            FigureJob("residuals", plot_residuals, {"bins": bins}, 7.0)]
    if run.reactions is not None:
        jobs.append(FigureJob("reaction_residuals", plot_reaction_residuals, {}, 2.5))
    if run.ablation:
        jobs.append(FigureJob("ablation", plot_ablation, {}, 2.0))
    if run.mujoco is not None and run.mujoco.result.soft is not None:
        jobs.append(FigureJob("mujoco_soft", plot_soft_constraints, {}, float(run.mujoco.result.F_a.shape[1] + 1)))
    if run.study is not None:
        jobs += [FigureJob("sensitivity_duration", _study_duration, {}, 2.0),
                 FigureJob("sensitivity_mass_ratio", _study_mass_ratio, {}, 2.0)]
    return jobs


def _write_files(run: ValidationRun, folder: Path, residuals: str, marker: str, formats: tuple[str, ...],
                 dpi: float, tables: tuple[str, ...] = ("npz",),
                 stage_seconds: dict[str, float] | None = None,
                 workers: FigureWorkers | None = None) -> dict[str, Path]:
    """Every report file into ``folder`` (the staging folder); returns them by name. The figures
    are drawn by ``workers`` where ready (:mod:`.figure_workers`), else here. With
    ``stage_seconds``, adds the wall time of the figures to ``"report_figures"`` [s]."""
    paths = {"residuals.json": folder / "residuals.json"}
    files_seconds = [0.0]

    def tables_and_records() -> None:
        start = time.perf_counter()
        paths["residuals.json"].write_text(residuals)
        paths["timeseries.csv"] = write_csv(folder / "timeseries.csv", timeseries_columns(run))
        if run.reactions is not None:
            paths["joint_reactions.npz"] = _save_npz(folder / "joint_reactions.npz", _reactions_arrays(run))
            if "csv" in tables:
                columns = {"time [s]": run.reference.forces.time_s}
                columns.update(run.candidate.reactions.columns())
                columns.update(run.reference.reactions.columns())
                paths["joint_reactions.csv"] = write_csv(folder / "joint_reactions.csv", columns)
        # the third engine's record: joint motion, closure forces, residuals
        if run.mujoco is not None:
            columns = run.mujoco.result.columns()
            paths["mujoco_model.npz"] = _save_npz(folder / "mujoco_model.npz", _columns_arrays(columns))
            if "csv" in tables:
                paths["mujoco_model.csv"] = write_csv(folder / "mujoco_model.csv", columns)
        # the reference model's full record: q, v, a of every tree joint, closure forces, residuals
        paths["pinocchio_model.npz"] = folder / "pinocchio_model.npz"
        run.reference.save_npz(paths["pinocchio_model.npz"])
        if "csv" in tables:
            paths["pinocchio_model.csv"] = folder / "pinocchio_model.csv"
            run.reference.save_csv(paths["pinocchio_model.csv"])
        paths["report.md"] = folder / "report.md"
        paths["report.md"].write_text(report_markdown(run))
        files_seconds[0] = time.perf_counter() - start

    # report.md links the PNGs: they are always written, the other formats beside them
    formats = ("png",) + tuple(f for f in formats if f != "png")
    jobs = figure_jobs(run, formats)
    start = time.perf_counter()
    workers = workers if workers is not None else FigureWorkers(1)
    figures = workers.render_all(jobs, run, folder, formats, dpi, local_first=tables_and_records)
    if stage_seconds is not None:
        seconds = time.perf_counter() - start - files_seconds[0]
        stage_seconds["report_figures"] = stage_seconds.get("report_figures", 0.0) + seconds
    paths.update(figures)
    paths[MARKER] = folder / MARKER
    paths[MARKER].write_text(marker)
    return paths


def write_report(run: ValidationRun, out_dir: Path, record: dict | None = None, *,
                 formats: str | tuple[str, ...] = ("png",), dpi: float = DEFAULT_DPI,
                 tables: str | tuple[str, ...] = ("npz",),
                 stage_seconds: dict[str, float] | None = None,
                 workers: FigureWorkers | None = None) -> dict[str, Path]:
    """Write every report file into a temporary folder beside ``out_dir`` and rename it to
    ``out_dir`` when complete (module docstring); return the files by name, under ``out_dir``.

    ``record``: the ``run.json`` document (default :func:`run_record` without a command line).
    ``formats``: the figures' formats (``"png,svg,pdf"`` or a tuple; PNG is always written, the
    report links it); ``dpi``: their resolution [dots per inch]; ``tables``: the full records'
    formats (``"npz,csv"`` or a tuple; NPZ is always written, :data:`TABLE_FORMATS`).
    ``stage_seconds``: where to add the wall time [s] of the figures (``"report_figures"``) and of
    everything else, tables, JSON and the publication (``"report_files"``), as the benchmark
    (validation/benchmark.py) reads them. ``workers``: worker processes that draw the costliest
    figures meanwhile (:class:`~.figure_workers.FigureWorkers`, best started before solving;
    default none: everything is drawn here).
    Raises :class:`~pkm_dyn.errors.OptionError` for an ``out_dir`` that is not empty and not a
    report, :class:`~pkm_dyn.errors.PkmDynError` naming the path for any other failure to write.
    """
    start = time.perf_counter()
    figure_seconds: dict[str, float] = {}
    out = Path(out_dir)
    check_out_folder(out)  # before the JSON checks: a bad --out is named first
    formats = parse_formats(formats)
    tables = parse_tables(tables)
    record = run_record(run) if record is None else record
    # both JSON documents are checked strict before anything is created
    residuals = strict_json(residuals_json(run), out / "residuals.json")
    marker = strict_json(record, out / MARKER)
    paths = publish_report(out, lambda folder: _write_files(run, folder, residuals, marker, formats, float(dpi), tables,
                                                            figure_seconds, workers))
    if stage_seconds is not None:
        figures = figure_seconds.get("report_figures", 0.0)
        stage_seconds["report_figures"] = stage_seconds.get("report_figures", 0.0) + figures
        stage_seconds["report_files"] = stage_seconds.get("report_files", 0.0) + time.perf_counter() - start - figures
    return paths


def publish_report(out_dir: Path, write: Callable[[Path], dict[str, Path]]) -> dict[str, Path]:
    """A report folder published atomically (module docstring): ``write(folder)`` writes every
    file, the marker :data:`MARKER` (:func:`run_record`) among them, into a new temporary folder
    beside ``out_dir`` and returns them by name; the folder is then renamed to ``out_dir`` (an
    earlier report there replaced whole). Returns the files by name, under ``out_dir``. On any
    failure or interrupt the temporary folder is removed and ``out_dir`` is unchanged.

    Raises :class:`~pkm_dyn.errors.OptionError` for an ``out_dir`` that is not empty and not a
    report (:func:`check_out_folder`), :class:`~pkm_dyn.errors.PkmDynError` naming the path for
    any other failure to write."""
    out = Path(out_dir)
    target = Path(os.path.abspath(out))  # "." and ".." resolved: renames need a real name
    check_out_folder(out)
    staging: Path | None = None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.pkm-dyn-tmp-", dir=target.parent))
        staging.chmod(0o777 & ~_umask())  # mkdtemp's 0700 would hide the published report from others
        paths = write(staging)
        if not (staging / MARKER).is_file():  # a writer's bug: without it the folder would not be a report
            raise PkmDynError(f"{out}: the report's writer left out {MARKER}; {out} is unchanged")
        _publish(staging, target)
        staging = None
    except OSError as err:
        where = err.filename or (staging if staging is not None else out)
        raise PkmDynError(f"{where}: cannot write the report ({err.strerror or err}); {out} is unchanged") from None
    finally:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
    return {name: out / path.name for name, path in paths.items()}
