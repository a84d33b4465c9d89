"""Figures of a validation run: the paper's Fig. 3 layout and the residuals.

Built on ``matplotlib.figure.Figure`` (no pyplot state, no backend switch), so they work headless
and inside notebooks alike."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .compare import channel_labels, stacked

LETTERS = "abcdefghijkl"


def _grid(count: int) -> tuple[int, int]:
    cols = 3 if count > 2 else count
    return int(np.ceil(count / cols)), cols


def _quantity(channel: str, unit: str) -> str:
    if channel.startswith("F_a"):
        return "actuation force" if unit == "N" else "actuation torque"
    return "constraint moment" if unit == "N m" else "constraint force"


def plot_fig3(run) -> Figure:
    """Fig. 3 of the paper: (a-c) actuated forces of both models versus time, (d-f) the
    constraint moment and forces; generally the f actuator channels then the 6 - f constraint
    channels, six panels in all."""
    ref, cand = run.reference.forces, run.candidate.forces
    labels = channel_labels(ref)
    R, C = stacked(ref), stacked(cand)
    third = stacked(run.mujoco.result.forces) if getattr(run, "mujoco", None) is not None else None
    rows, cols = _grid(len(labels))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows))
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    t = ref.time_s
    cand_label = "screw theory (paper's assumptions)" if run.level == "paper" else "screw theory (Eqs. 9-10)"
    for k, (channel, name, unit) in enumerate(labels):
        ax = axes.flat[k]
        ax.plot(t, R[:, k], color="0.2", lw=2.2, label="Pinocchio closed-loop model")
        ax.plot(t, C[:, k], color="tab:red", lw=1.2, ls="--", label=cand_label)
        if third is not None:
            ax.plot(t, third[:, k], color="tab:green", lw=1.0, ls=":", label="MuJoCo (own URDF parser and dynamics)")
        ax.set_title(f"({LETTERS[k]}) {channel} {name}", fontsize=10)
        ax.set_ylabel(f"{_quantity(channel, unit)} [{unit}]")
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(labels):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    axes.flat[0].legend(fontsize=8, loc="best")
    fig.suptitle(f"{run.description.name}: actuation and constraint forces ({run.level} level)", fontsize=11)
    fig.tight_layout()
    return fig


def plot_residuals(run) -> Figure:
    """|residual| (screw - Pinocchio) of every channel versus time, log scale, with the pass
    threshold drawn at threshold_rel x the channel's scale."""
    labels = channel_labels(run.reference.forces)
    residual = run.comparison.residual
    rows, cols = _grid(len(labels))
    fig = Figure(figsize=(4.2 * cols, 3.0 * rows))
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    t = run.reference.forces.time_s
    for k, ((channel, name, unit), stats) in enumerate(zip(labels, run.comparison.channels)):
        ax = axes.flat[k]
        magnitude = np.abs(residual[:, k])
        # samples where both solvers agree to the last bit have no logarithm: leave gaps there
        ax.semilogy(t, np.where(magnitude > 0.0, magnitude, np.nan), color="tab:blue", lw=1.0)
        positive = magnitude[magnitude > 0.0]
        floor = 1e-17 * stats.scale  # below double-precision resolution of the channel
        top = max(3.0 * run.comparison.threshold_rel * stats.scale, 3.0 * positive.max() if positive.size else 0.0)
        ax.set_ylim(bottom=max(floor, 0.3 * positive.min()) if positive.size else floor, top=top)  # threshold in view
        ax.axhline(run.comparison.threshold_rel * stats.scale, color="tab:red", ls=":", lw=1.0,
                   label=f"threshold {run.comparison.threshold_rel:g} x peak")
        note = "" if stats.compared else " (indeterminate, not compared)"
        ax.set_title(f"({LETTERS[k]}) {channel} {name}: max {stats.max_rel:.1e} of peak{note}", fontsize=9)
        ax.set_ylabel(f"|residual| [{unit}]")
        ax.grid(alpha=0.3, which="both")
    for ax in axes.flat[len(labels):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    axes.flat[0].legend(fontsize=8, loc="best")
    fig.suptitle(f"{run.description.name}: |screw - Pinocchio| ({run.level} level)", fontsize=11)
    fig.tight_layout()
    return fig


def plot_ablation(run) -> Figure:
    """Bar chart: worst max |residual| / peak per channel for each simplification alone."""
    channels = [c.channel for c in run.comparison.channels]
    fig = Figure(figsize=(9.5, 4.6))
    ax = fig.subplots()
    width = 0.8 / max(len(run.ablation), 1)
    x = np.arange(len(channels))
    for i, row in enumerate(run.ablation):
        values = [max(c.max_rel, 1e-17) for c in row.comparison.channels]
        ax.bar(x + i * width, values, width, label=row.label)
    ax.set_yscale("log")
    ax.set_ylim(bottom=1e-16)
    ax.set_xticks(x + 0.4 - width / 2, channels)
    ax.set_ylabel("max |residual| / peak [-]")
    ax.axhline(run.comparison.threshold_rel, color="tab:red", ls=":", lw=1.0)
    ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.12))
    ax.set_title(f"{run.description.name}: share of each simplification (threshold dotted)", fontsize=10)
    fig.tight_layout()
    return fig


def plot_reaction_residuals(run) -> Figure:
    """Per joint: the reaction residual over peak, force and moment parts (six components in K),
    log scale, with the pass threshold; indeterminate joints hatched (not compared)."""
    stats = run.reactions.joints
    fig = Figure(figsize=(max(7.0, 0.45 * len(stats) + 2.0), 4.4))
    ax = fig.subplots()
    x = np.arange(len(stats))
    floor = 1e-17
    for offset, attr, label, color in ((-0.2, "force_rel", "force: max |df| / peak |f|", "tab:blue"),
                                       (0.2, "moment_rel", "moment: max |dm| / peak |m|", "tab:orange")):
        values = [max(getattr(s, attr), floor) for s in stats]
        bars = ax.bar(x + offset, values, 0.4, label=label, color=color)
        for bar, s in zip(bars, stats):
            if not s.compared:
                bar.set_hatch("//")
                bar.set_alpha(0.4)
    ax.set_yscale("log")
    top = max([3.0 * run.reactions.threshold_rel] + [3.0 * s.max_rel for s in stats if np.isfinite(s.max_rel)])
    ax.set_ylim(bottom=1e-17, top=top)  # the threshold always in view
    ax.axhline(run.reactions.threshold_rel, color="tab:red", ls=":", lw=1.0,
               label=f"threshold {run.reactions.threshold_rel:g}")
    ax.set_xticks(x, [s.joint for s in stats], rotation=60, ha="right", fontsize=8)
    ax.set_ylabel("max |residual| / peak [-]")
    ax.grid(alpha=0.3, axis="y", which="both")
    ax.legend(fontsize=8, loc="upper left")
    note = " (hatched: indeterminate, not compared)" if any(not s.compared for s in stats) else ""
    ax.set_title(f"{run.description.name}: joint reactions, screw - Pinocchio ({run.level} level){note}", fontsize=10)
    fig.tight_layout()
    return fig
