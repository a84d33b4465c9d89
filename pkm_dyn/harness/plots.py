"""Figures of a validation run: the forces (the paper's Fig. 3 layout) and the residuals.

Built on ``matplotlib.figure.Figure`` (no pyplot state, no backend switch), so they work headless
and inside notebooks alike. Panels are named by the sidecar's ``label`` of each actuated and
virtual joint (:meth:`pkm_dyn.description.Description.label`); the layout is matplotlib's
constrained layout, so two-line titles, the caption and the suptitle never overlap."""
from __future__ import annotations

import textwrap

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullLocator

from .compare import channel_labels, stacked

LETTERS = "abcdefghijkl"
#: A channel whose max |residual| / peak is below this is round-off, drawn as such (a fixed
#: y-range and a note) rather than auto-scaled into what looks like a signal. Round-off measured
#: on the shipped descriptions at the exact level stays below 3e-13 of peak (condition numbers
#: 5-31); 1e-11 leaves a margin of 30 for worse-conditioned mechanisms, while the smallest
#: modelling difference the exact level must catch (0.1 % of a mass) is ~1e-4.
ROUND_OFF_REL = 1e-11
#: The sign convention, in every forces and residuals figure (docs/method.md, "Conventions").
SIGN_CAPTION = ("F_a: generalised force of each actuated joint, positive when it pushes along the joint's positive "
                "direction; F_c: the force (couple) each locked virtual joint carries along (about) its axis, positive "
                "along the axis; residual = screw theory - Pinocchio")


#: Bins of :func:`envelope` across a panel's time axis: two points a bin, so a 4.2-inch panel is
#: drawn exactly (every pixel column shows its samples' extremes) up to 2 * 2000 / 4.2 = 950 dpi
#: of samples, twice the 470 dpi a bin per pixel needs. The default 110 dpi is 460 pixels.
ENVELOPE_BINS = 2000
#: Average width of a caption character in em (DejaVu Sans, the default font, averages ~0.55):
#: the sign caption is wrapped to the figure width with this, as matplotlib's own ``wrap=True``
#: would, but without its per-word measuring at every draw (0.1 s a figure).
CAPTION_EM = 0.6


def envelope(x: np.ndarray, y: np.ndarray, bins: int = ENVELOPE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """The samples a line plot of ``(x, y)`` can show on ``bins`` pixel columns: in each of
    ``bins`` runs of consecutive samples, its smallest and its largest ``y``, in time order (a
    subset of the samples, so every drawn point is a real one; NaN gaps stay gaps). With at
    most ``2 * bins`` samples, ``(x, y)`` unchanged."""
    x, y = np.asarray(x), np.asarray(y, dtype=float)
    n = y.shape[0]
    if n <= 2 * bins:
        return x, y
    width = -(-n // bins)  # samples a bin (the last one shorter)
    count = -(-n // width)
    padded = np.full(count * width, np.nan)
    padded[:n] = y
    rows = padded.reshape(count, width)
    empty = np.isnan(rows).all(axis=1)
    low = np.where(np.isnan(rows), np.inf, rows).argmin(axis=1)
    high = np.where(np.isnan(rows), -np.inf, rows).argmax(axis=1)
    first, second = np.minimum(low, high), np.maximum(low, high)
    start = np.arange(count) * width
    index = np.column_stack([start + first, start + second]).ravel()
    index = np.minimum(index, n - 1)  # the padding is never the extreme of a non-empty bin
    out_y = y[index]
    out_y[np.repeat(empty, 2)] = np.nan  # an all-NaN bin: a gap
    return x[index], out_y


def _caption(fig: Figure, text: str, fontsize: float) -> None:
    """``text`` as the figure's bottom caption, wrapped to the figure's width."""
    width_pt = fig.get_figwidth() * 72.0
    fig.supxlabel(textwrap.fill(text, width=max(20, int(0.95 * width_pt / (CAPTION_EM * fontsize)))), fontsize=fontsize)


_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def decade_label(value: float, _position: object = None) -> str:
    """A log axis' tick label: ``10⁻¹²`` in Unicode superscripts for a power of ten (no
    mathtext, whose parser costs a tenth of a second to build in every new process), ``3e-05``
    otherwise."""
    if not (np.isfinite(value) and value > 0.0):
        return ""
    exponent = int(np.round(np.log10(value)))
    if abs(value / 10.0**exponent - 1.0) < 1e-9:
        return "10" + str(exponent).translate(_SUPERSCRIPT)
    return f"{value:.0e}"


def _few_ticks(ax, log: bool = False) -> None:
    """At most ~5 labelled ticks an axis, no minor ticks: a six-panel figure's ticks are most of
    its drawing time (every tick is five artists), and more labels do not read better."""
    ax.xaxis.set_major_locator(MaxNLocator(5, steps=[1, 2, 2.5, 5, 10]))
    if log:  # a decade range of 1e-17 to 1e-6 of peak: a label every few decades
        ax.yaxis.set_major_locator(LogLocator(numticks=6))
        ax.yaxis.set_minor_locator(NullLocator())
        ax.yaxis.set_major_formatter(FuncFormatter(decade_label))
    else:
        ax.yaxis.set_major_locator(MaxNLocator(5, steps=[1, 2, 2.5, 5, 10]))


def _grid(count: int) -> tuple[int, int]:
    cols = 3 if count > 2 else count
    return int(np.ceil(count / cols)), cols


def _panel_name(run, channel: str, joint: str) -> str:
    """``F_a1 limb 1 actuator (L1_P)`` with a sidecar label, ``F_a1 L1_P`` without."""
    label = run.description.label(joint)
    return f"{channel} {label} ({joint})" if label != joint else f"{channel} {joint}"


def _figure_title(run, what: str) -> str:
    """The suptitle; "Fig. 3" only for the TriMule, whose figure it reproduces."""
    name = run.description.name
    paper = " (the paper's Fig. 3)" if name.startswith("TriMule") and what.startswith("actuation") else ""
    return f"{name}: {what}{paper}, {run.level} level"


def _quantity(channel: str, unit: str) -> str:
    if channel.startswith("F_a"):
        return "actuation force" if unit == "N" else "actuation torque"
    return "constraint moment" if unit == "N m" else "constraint force"


def _line(t: np.ndarray, y: np.ndarray, bins: int | None) -> tuple[np.ndarray, np.ndarray]:
    return (t, y) if bins is None else envelope(t, y, bins)


def plot_fig3(run, bins: int | None = ENVELOPE_BINS) -> Figure:
    """Fig. 3 of the paper: (a-c) actuated forces of both models versus time, (d-f) the
    constraint moment and forces; generally the f actuator channels then the 6 - f constraint
    channels, six panels in all. ``bins``: each line drawn through its :func:`envelope` on that
    many columns (None: every sample, for vector formats that can be zoomed into)."""
    ref, cand = run.reference.forces, run.candidate.forces
    labels = channel_labels(ref)
    R, C = stacked(ref), stacked(cand)
    third = stacked(run.mujoco.result.forces) if getattr(run, "mujoco", None) is not None else None
    rows, cols = _grid(len(labels))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows + 0.5), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    t = ref.time_s
    cand_label = "screw theory (paper's assumptions)" if run.level == "paper" else "screw theory (Eqs. 9-10)"
    for k, (channel, name, unit) in enumerate(labels):
        ax = axes.flat[k]
        ax.plot(*_line(t, R[:, k], bins), color="0.2", lw=2.2, label="Pinocchio closed-loop model")
        ax.plot(*_line(t, C[:, k], bins), color="tab:red", lw=1.2, ls="--", label=cand_label)
        if third is not None:
            ax.plot(*_line(t, third[:, k], bins), color="tab:green", lw=1.0, ls=":",
                    label="MuJoCo (own URDF parser and dynamics)")
        ax.set_title(f"({LETTERS[k]}) {_panel_name(run, channel, name)}", fontsize=9)
        ax.set_ylabel(f"{_quantity(channel, unit)} [{unit}]")
        _few_ticks(ax)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(labels):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    axes.flat[0].legend(fontsize=8, loc="best")
    fig.suptitle(_figure_title(run, "actuation and constraint forces"), fontsize=11)
    _caption(fig, SIGN_CAPTION, 7)
    return fig


def plot_residuals(run, bins: int | None = ENVELOPE_BINS) -> Figure:
    """|residual| (screw - Pinocchio) of every channel versus time, log scale, with the pass
    threshold drawn at threshold_rel x the channel's scale (``bins`` as in :func:`plot_fig3`)."""
    labels = channel_labels(run.reference.forces)
    residual = run.comparison.residual
    rows, cols = _grid(len(labels))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows + 0.5), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    t = run.reference.forces.time_s
    threshold = run.comparison.threshold_rel
    for k, ((channel, name, unit), stats) in enumerate(zip(labels, run.comparison.channels)):
        ax = axes.flat[k]
        magnitude = np.abs(residual[:, k])
        # samples where both solvers agree to the last bit have no logarithm: leave gaps there
        ax.semilogy(*_line(t, np.where(magnitude > 0.0, magnitude, np.nan), bins), color="tab:blue", lw=1.0)
        positive = magnitude[magnitude > 0.0]
        floor = 1e-17 * stats.scale  # below double-precision resolution of the channel
        ax.axhline(threshold * stats.scale, color="tab:red", ls=":", lw=1.0, label=f"threshold {threshold:g} x peak")
        round_off = stats.max_rel < ROUND_OFF_REL
        if round_off:
            # a fixed range from the double-precision floor to above the threshold: the noise stays
            # at the bottom, flat, and the note says what it is
            ax.set_ylim(bottom=floor, top=max(3.0 * threshold, 1e-6) * stats.scale)
            ax.text(0.5, 0.5, f"round-off: max |res|/peak = {stats.max_rel:.0e}", transform=ax.transAxes,
                    ha="center", va="center", fontsize=8, bbox=dict(boxstyle="round", fc="white", ec="0.7"))
        else:
            top = max(3.0 * threshold * stats.scale, 3.0 * positive.max() if positive.size else 0.0)
            ax.set_ylim(bottom=max(floor, 0.3 * positive.min()) if positive.size else floor, top=top)  # threshold in view
        if not stats.compared:
            summary = "indeterminate: not compared"
        elif round_off:
            summary = "round-off only"
        else:
            summary = f"max {stats.max_rel:.1e} of peak"
        ax.set_title(f"({LETTERS[k]}) {_panel_name(run, channel, name)}\n{summary}", fontsize=9)
        ax.set_ylabel(f"|residual| [{unit}]")
        _few_ticks(ax, log=True)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(labels):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    axes.flat[0].legend(fontsize=8, loc="upper right")
    fig.suptitle(_figure_title(run, "|screw theory - Pinocchio|"), fontsize=11)
    _caption(fig, SIGN_CAPTION, 7)
    return fig


def plot_ablation(run) -> Figure:
    """Bar chart: worst max |residual| / peak per channel for each simplification alone."""
    channels = [c.channel for c in run.comparison.channels]
    fig = Figure(figsize=(9.5, 4.6), layout="constrained")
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
