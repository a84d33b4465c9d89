"""Write a validation run's report folder.

Files: ``residuals.json`` (per-channel statistics, verdict, assumptions), ``timeseries.csv``
(time and both solvers' F_a and F_c, units in the headers), ``fig3_forces.png``,
``residuals.png``, ``reaction_residuals.png`` (the joint reactions' residuals) and
``joint_reactions.csv`` (both solvers' reactions, in K and in each child frame), ``report.md`` (the tables and the assumptions), ``pinocchio_model.npz`` /
``.csv`` (the reference model's joint motion, closure forces and residuals), and for the paper
level ``ablation.png``.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from pkm_dyn.errors import PkmDynError
from pkm_dyn.results import write_csv

from .compare import channel_labels, format_table, stacked
from .compare_reactions import format_reaction_table
from .harness import ValidationRun, format_ablation
from .plots import plot_ablation, plot_fig3, plot_reaction_residuals, plot_residuals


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
        "timings_s": run.timings_s,
    }
    doc["max_condition_number"] = {"pinocchio": float(run.reference.max_condition_number),
                                   "screw": float(run.candidate.max_condition_number)}
    doc["indeterminate_closure_rows"] = [str(r) for r in run.reference.indeterminate]
    doc["indeterminate_constraints"] = [str(r) for r in run.reference.indeterminate_constraints]
    if run.reactions is not None:
        doc["reactions"] = run.reactions.as_json()
    if run.ablation:
        doc["ablation"] = [
            {"label": row.label, "assumptions": row.assumptions, "passed": row.comparison.passed,
             "max_rel": {s.channel: s.max_rel for s in row.comparison.channels}}
            for row in run.ablation
        ]
    return doc


def timeseries_columns(run: ValidationRun) -> dict[str, np.ndarray]:
    labels = channel_labels(run.reference.forces)
    columns = {"time [s]": run.reference.forces.time_s}
    for solver, forces in (("screw", run.candidate.forces), ("pinocchio", run.reference.forces)):
        values = stacked(forces)
        for k, (channel, name, unit) in enumerate(labels):
            columns[f"{solver} {channel} {name} [{unit}]"] = values[:, k]
    return columns


def report_markdown(run: ValidationRun) -> str:
    doc = residuals_json(run)
    lines = [f"# Validation: {run.description.name}", "",
             f"Level **{run.level}**, {doc['samples']} samples over {doc['duration_s']:.3g} s; "
             f"pass when max |residual| / peak < {doc['threshold_rel']:g} on every channel: "
             f"**{'PASS' if doc['passed'] else 'FAIL'}**.", "", "```", format_table(run.comparison), "```", ""]
    if run.reactions is not None:
        lines += ["## Joint reactions (docs/joint_reactions.md)", "",
                  "Parent side on child side, at the joint origin; the residual is the largest difference of the six "
                  "components in K over the joint's peak force (or moment); the magnitudes are for reading.", "",
                  "```", format_reaction_table(run.reactions), "```", "", "![reaction residuals](reaction_residuals.png)", ""]
    if run.ablation:
        lines += ["## Ablation: each simplification alone (max |residual| / peak)", "", "```", format_ablation(run), "```", ""]
    lines += ["## Assumptions", ""] + [f"- {a}" for a in doc["assumptions"]] + [""]
    if doc.get("indeterminate_closure_rows"):
        lines += ["## Statically indeterminate closure rows (minimum-norm forces reported)", "",
                  ", ".join(doc["indeterminate_closure_rows"]), ""]
    lines += ["![Fig. 3](fig3_forces.png)", "", "![residuals](residuals.png)", ""]
    if run.ablation:
        lines += ["![ablation](ablation.png)", ""]
    return "\n".join(lines)


def ensure_folder(out_dir: Path) -> Path:
    """Create the report folder, or raise a :class:`PkmDynError` naming it."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise PkmDynError(f"cannot create the report folder {out_dir}: {err.strerror or err}") from err
    return out_dir


def write_report(run: ValidationRun, out_dir: Path) -> dict[str, Path]:
    """Write every report file into ``out_dir`` (created); return them by name."""
    out_dir = ensure_folder(out_dir)
    paths = {"residuals.json": out_dir / "residuals.json"}
    paths["residuals.json"].write_text(json.dumps(residuals_json(run), indent=2) + "\n")
    paths["timeseries.csv"] = write_csv(out_dir / "timeseries.csv", timeseries_columns(run))
    paths["fig3_forces.png"] = out_dir / "fig3_forces.png"
    plot_fig3(run).savefig(paths["fig3_forces.png"], dpi=110)
    paths["residuals.png"] = out_dir / "residuals.png"
    plot_residuals(run).savefig(paths["residuals.png"], dpi=110)
    if run.reactions is not None:
        columns = {"time [s]": run.reference.forces.time_s}
        columns.update(run.candidate.reactions.columns())
        columns.update(run.reference.reactions.columns())
        paths["joint_reactions.csv"] = write_csv(out_dir / "joint_reactions.csv", columns)
        paths["reaction_residuals.png"] = out_dir / "reaction_residuals.png"
        plot_reaction_residuals(run).savefig(paths["reaction_residuals.png"], dpi=110)
    if run.ablation:
        paths["ablation.png"] = out_dir / "ablation.png"
        plot_ablation(run).savefig(paths["ablation.png"], dpi=110)
    # the reference model's full record: q, v, a of every tree joint, closure forces, residuals
    paths["pinocchio_model.npz"] = out_dir / "pinocchio_model.npz"
    run.reference.save_npz(paths["pinocchio_model.npz"])
    paths["pinocchio_model.csv"] = out_dir / "pinocchio_model.csv"
    run.reference.save_csv(paths["pinocchio_model.csv"])
    paths["report.md"] = out_dir / "report.md"
    paths["report.md"].write_text(report_markdown(run))
    return paths
