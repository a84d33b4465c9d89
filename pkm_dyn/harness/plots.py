"""Figures of a validation run: the forces (the paper's Fig. 3 layout) and the residuals.

Built on ``matplotlib.figure.Figure`` (no pyplot state, no backend switch), so they work headless
and inside notebooks alike. Panels are named by the sidecar's ``label`` of each actuated and
virtual joint (:meth:`pkm_dyn.description.Description.label`).

The panel grids (forces, residuals) and the reaction bar chart are laid out here, not by
matplotlib's constrained or tight layout: those measure every drawn text in an extra draw of the
whole figure (a third of the forces figure's time, measured), while everything that takes room
is known when the figure is built. :func:`_arrange_panels` and :func:`_arrange_bars` place the axes from the
texts' sizes: titles and captions wrapped to the width they get, the y labels, and the tick
labels the axes' own locators and formatters will draw, each measured with the font's advance
widths (:func:`text_width`), so that nothing overlaps or leaves the figure whatever the labels,
the grid or the tick values (tests/test_figure_layout.py draws them and checks). The paper
level's ablation chart keeps constrained layout."""
from __future__ import annotations

from functools import lru_cache

import matplotlib as mpl
import numpy as np
from matplotlib.font_manager import FontProperties, findfont, get_font
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, Locator, LogLocator, MaxNLocator, NullLocator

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
#: Height of a line of text in em: matplotlib's line spacing (1.2). A drawn line is 1.0-1.13 em
#: high (ascent and descent of DejaVu Sans, measured), and a two-line 9 pt title with its pad
#: of 6 pt ends 25.3 pt above its axes (6 + 2 x 1.2 x 9 = 27.6), so n lines fit in 1.2 n em.
LINE_EM = 1.2
#: Clearance between neighbouring texts, and between a text and another panel [pt]: about what
#: constrained layout leaves (its pads are 3 pt a side).
GAP_PT = 5.0
#: Clearance between the outermost texts and the figure's edge [pt] (constrained layout's 3 pt,
#: and one more).
EDGE_PT = 4.0
#: Drawn text over the sum of its advance widths (:func:`text_width`): hinting snaps every glyph
#: to the pixel grid, so at 72-200 dpi a string drawn at 7-11 pt measured 0.93-1.08 times that
#: sum, rotated joint names 1.04 at 110 dpi; 1.1 makes the estimate an upper bound (at 40-50 dpi,
#: where a letter is a few pixels, it is off by up to 1.19, and small overlaps can occur).
HINTING_SLACK = 1.1
#: Rotation [degrees] of the joint names under the reaction bars, as the chart always had them:
#: steep enough that names 0.45 in apart (the figure's width a joint) never meet, and readable
#: without turning the head.
BAR_LABEL_ROTATION = 60
#: A panel's least height [in]; below it the figure grows taller instead. The shipped figures'
#: panels are 2.2-3.5 in; only many lines of wrapped title and caption on a one-row figure, or
#: very long joint names under the bars, come near it. A third of the usual height still shows
#: a curve's shape and its tick labels (3-6 of them at 10 pt take under an inch).
MIN_PANEL_IN = 1.5
#: Part of the figure's width the caption may take: two even lines of ~110 characters on the
#: three-column figures read better than one of 220 from edge to edge.
CAPTION_FILL = 0.9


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


@lru_cache(maxsize=None)
def _advance_em(char: str, font_path: str) -> float:
    """The advance width of ``char`` in ``font_path``'s font, in em (unhinted, no kerning; a
    character the font lacks: its missing-glyph box, about as wide as a letter)."""
    from matplotlib.ft2font import LoadFlags

    font = get_font(font_path)
    font.set_size(100.0, 72.0)  # 100 pt at 72 dpi: advances in 1/64 pt, 0.01 % resolution
    return font.load_char(ord(char), flags=LoadFlags.NO_HINTING).linearHoriAdvance / 65536.0 / 100.0


def text_width(text: str, fontsize: float) -> float:
    """Width [pt] of ``text`` (its widest line) drawn in matplotlib's default font at
    ``fontsize``, at most: the sum of its characters' advance widths times ``HINTING_SLACK``,
    about 30 µs a new character and nothing after (measuring a string the way a draw does
    costs ~0.6 ms; a layout needs dozens)."""
    path = findfont(FontProperties())
    return HINTING_SLACK * fontsize * max(sum(_advance_em(c, path) for c in line) for line in text.split("\n"))


def wrap(text: str, width_pt: float, fontsize: float, balanced: bool = False) -> str:
    """``text`` with its lines broken at spaces (inside a word only where the word alone is
    wider) so that no line is wider than ``width_pt`` at ``fontsize``. ``balanced``: in as
    many lines, but as even as they go (no last line of one word)."""
    lines = _wrap_lines(text, width_pt, fontsize)
    if balanced and len(lines) > 1:
        # the narrowest width that keeps the line count, in steps of 2 % of the full width
        narrowest = text_width(text.replace("\n", " "), fontsize) / len(lines)
        for trial in np.arange(narrowest, width_pt, 0.02 * width_pt):
            shorter = _wrap_lines(text, trial, fontsize)
            if len(shorter) <= len(lines):
                return "\n".join(shorter)
    return "\n".join(lines)


def _wrap_lines(text: str, width_pt: float, fontsize: float) -> list[str]:
    space = text_width(" ", fontsize)
    out: list[str] = []
    for paragraph in text.split("\n"):
        line, used = "", 0.0
        for word in paragraph.split(" "):
            size = text_width(word, fontsize)
            if line and used + space + size <= width_pt:
                line, used = f"{line} {word}", used + space + size
                continue
            if line:
                out.append(line)
            line, used = word, size
            while len(line) > 1 and used > width_pt:  # a word wider than a line: broken where it must,
                cut = 1                                    # after a hyphen or an underscore if one fits
                while cut < len(line) and text_width(line[:cut + 1], fontsize) <= width_pt:
                    cut += 1
                hyphen = max(line.rfind("-", 0, cut), line.rfind("_", 0, cut))
                cut = hyphen + 1 if hyphen > 0 else cut
                out.append(line[:cut])
                line = line[cut:]
                used = text_width(line, fontsize)
        out.append(line)
    return out


def _lines(text: str) -> int:
    return text.count("\n") + 1 if text else 0


def _points(size) -> float:
    """A font size (a number or a name such as ``"medium"``) in points."""
    return FontProperties(size=size).get_size_in_points()


def _in_view(axis, locs: np.ndarray) -> np.ndarray:
    """Which of ``locs`` an axis draws: those inside its view limits, as ``Axis._update_ticks``
    decides (in scaled coordinates, a limit itself included)."""
    transform = axis.get_transform()
    low, high = sorted(transform.transform(np.asarray(axis.get_view_interval(), dtype=float)))
    with np.errstate(all="ignore"):
        at = transform.transform(np.asarray(locs, dtype=float))
    tolerance = 1e-10 * (high - low)
    return (at >= low - tolerance) & (at <= high + tolerance)


def _tick_labels(axis) -> tuple[list[str], str]:
    """The tick labels ``axis`` will draw on its current view limits, and its offset text (as a
    draw computes them: every located tick formatted, those in view kept)."""
    locs = np.asarray(axis.get_major_locator()(), dtype=float)
    formatter = axis.get_major_formatter()
    labels = formatter.format_ticks(locs)
    return [label for label, shown in zip(labels, _in_view(axis, locs)) if shown], formatter.get_offset()


def _tick_room(which: str) -> float:
    """Distance [pt] from an axes' edge to its tick labels (``which``: "xtick" or "ytick"): the
    pad plus the part of the tick mark outside the axes, as ``Tick._apply_tickdir`` has it."""
    rc = mpl.rcParams
    outside = {"out": 1.0, "inout": 0.5, "in": 0.0}[rc[f"{which}.direction"]]
    return outside * rc[f"{which}.major.size"] + rc[f"{which}.major.pad"]


def _shortest_panel(axes, label_size: float) -> float:
    """The least height [pt] a panel may have: ``MIN_PANEL_IN``, or its y label's length (the
    label is centred on the panel, and would otherwise reach into the texts above and below)."""
    return max([72.0 * MIN_PANEL_IN] + [text_width(ax.get_ylabel(), label_size) for ax in axes])


def _arrange_panels(fig: Figure, axes: np.ndarray, count: int, titles: list[str], title_size: float,
                    suptitle: tuple[str, float], caption: tuple[str, float]) -> None:
    """Place the ``count`` visible panels of the (rows, cols) grid ``axes`` (sharing x, limits
    and tick locators set) and set their ``titles`` (wrapped to the panel's width), the
    figure's ``suptitle`` and bottom ``caption`` (text, font size; wrapped to the figure's
    width), from the room each text takes:

    - top: the suptitle's lines, then each row's band of its most wrapped title (plus a y offset
      text such as ``1e-13`` where an axis has one: it sits above the axes' top-left);
    - left of each column: its widest y tick label, its y label and the tick marks;
    - right of each panel: half the widest x tick label (the last one may be centred there);
    - bottom: x tick labels, x label, the caption's lines; a panel above an empty slot of the
      last row shows its own time axis, so its row has that room below it too.

    Panels are all the same size (the same time axis reads the same everywhere); each column's
    left gutter is its own (a column of ``0`` ... ``300`` does not take the room of ``-2000``).
    Titles and axis labels are put where matplotlib would put them, but fixed, so a draw does
    not measure every tick label again to find them (7 % of a residuals figure's time, measured)."""
    rc = mpl.rcParams
    rows, cols = axes.shape
    width, height = fig.get_figwidth() * 72.0, fig.get_figheight() * 72.0
    tick_size, xtick_size = _points(rc["ytick.labelsize"]), _points(rc["xtick.labelsize"])
    label_size, label_pad, title_pad = _points(rc["axes.labelsize"]), rc["axes.labelpad"], rc["axes.titlepad"]
    visible = list(axes.flat[:count])
    for ax in axes.flat[count:]:
        ax.set_visible(False)
    # a panel whose slot below is empty shows the time axis itself (sharex hid it)
    above_gap = [k for k in range(count) if k + cols >= count and k // cols < rows - 1]
    for k in above_gap:
        visible[k].xaxis.set_tick_params(labelbottom=True)
        visible[k].set_xlabel(visible[-1].get_xlabel())
    # left: y label, label pad, widest tick label, tick mark and pad; per column the widest
    tick_width, offset_pad = [], []
    for ax in visible:
        labels, offset = _tick_labels(ax.yaxis)
        tick_width.append(max([text_width(t, tick_size) for t in labels] + [0.0]) + _tick_room("ytick"))
        offset_pad.append(3.0 + LINE_EM * tick_size if offset else 0.0)  # Axis.OFFSETTEXTPAD = 3 pt, then the text
    gutters = [0.0] * cols
    for k, ax in enumerate(visible):
        label = LINE_EM * label_size + label_pad if ax.get_ylabel() else 0.0
        gutters[k % cols] = max(gutters[k % cols], tick_width[k] + label)
    xlabels, _ = _tick_labels(visible[-1].xaxis)
    overhang = 0.5 * max([text_width(t, xtick_size) for t in xlabels] + [0.0])
    panel_w = (width - 2.0 * EDGE_PT - sum(gutters) - cols * overhang - (cols - 1) * GAP_PT) / cols
    # top: the suptitle, then a title band a row; bottom: the time axis and the caption
    sup_text = wrap(suptitle[0], width - 2.0 * EDGE_PT, suptitle[1])
    cap_text = wrap(caption[0], CAPTION_FILL * width, caption[1], balanced=True)
    wrapped = [wrap(t, panel_w, title_size) for t in titles]
    bands = []
    for r in range(rows):
        in_row = range(r * cols, min(count, (r + 1) * cols))
        bands.append(max([title_pad + offset_pad[k] + LINE_EM * title_size * _lines(wrapped[k]) for k in in_row] + [0.0]))
    tick_height = _tick_room("xtick") + LINE_EM * xtick_size
    time_axis = tick_height + label_pad + LINE_EM * label_size
    below = [time_axis if any(k // cols == r for k in above_gap) else 0.0 for r in range(rows)]
    top = EDGE_PT + (LINE_EM * suptitle[1] * _lines(sup_text) + GAP_PT if sup_text else 0.0)
    bottom = EDGE_PT + (LINE_EM * caption[1] * _lines(cap_text) + GAP_PT if cap_text else 0.0) + time_axis
    panel_h = (height - top - bottom - sum(bands) - sum(below) - (rows - 1) * GAP_PT) / rows
    shortest = _shortest_panel(visible, label_size)
    if panel_h < shortest:  # the texts leave too little of the figure: it grows
        height += rows * (shortest - panel_h)
        fig.set_figheight(height / 72.0)
        panel_h = shortest
    y = height - top
    for r in range(rows):
        y -= bands[r] + panel_h
        x = EDGE_PT
        for c in range(cols):
            x += gutters[c]
            axes[r, c].set_position([x / width, y / height, panel_w / width, panel_h / height])
            x += panel_w + overhang + GAP_PT
        y -= below[r] + GAP_PT
    for k, ax in enumerate(visible):
        # y=1.0 given: a fixed title, raised above an offset text where there is one
        ax.set_title(wrapped[k], fontsize=title_size, y=1.0, pad=title_pad + offset_pad[k])
        ax.yaxis.set_label_coords(-(tick_width[k] + label_pad) / panel_w, 0.5)  # as YAxis places it
        ax.xaxis.set_label_coords(0.5, -(tick_height + label_pad) / panel_h)
    fig.suptitle(sup_text, fontsize=suptitle[1], y=1.0 - EDGE_PT / height, va="top")
    fig.supxlabel(cap_text, fontsize=caption[1], y=EDGE_PT / height, va="bottom")


def _arrange_bars(fig: Figure, ax, title: str, title_size: float) -> None:
    """Place the one axes of a bar chart whose x tick labels are rotated by
    ``BAR_LABEL_ROTATION`` (right-aligned at their ticks) and set its ``title`` (wrapped to the
    axes' width): on the left its y label and widest y tick label, or more where the first
    rotated labels reach further left than that; below, the tallest rotated label; above, the
    title's lines."""
    rc = mpl.rcParams
    width, height = fig.get_figwidth() * 72.0, fig.get_figheight() * 72.0
    tick_size, label_size = _points(rc["ytick.labelsize"]), _points(rc["axes.labelsize"])
    label_pad, title_pad = rc["axes.labelpad"], rc["axes.titlepad"]
    ylabels, offset = _tick_labels(ax.yaxis)
    tick_width = max([text_width(t, tick_size) for t in ylabels] + [0.0]) + _tick_room("ytick")
    left = EDGE_PT + tick_width + (LINE_EM * label_size + label_pad if ax.get_ylabel() else 0.0)
    # the rotated labels' boxes: w cos + h sin wide (reaching left of their tick), w sin + h cos high
    angle = np.radians(BAR_LABEL_ROTATION)
    sizes = [(text_width(t.get_text(), t.get_fontsize()), LINE_EM * t.get_fontsize()) for t in ax.get_xticklabels()]
    reach = [w * np.cos(angle) + h * np.sin(angle) for w, h in sizes]
    drop = max([w * np.sin(angle) + h * np.cos(angle) for w, h in sizes] + [0.0])
    right = EDGE_PT + GAP_PT
    ticks = np.asarray(ax.get_xticks(), dtype=float)
    low, high = ax.get_xlim()
    for _ in range(3):  # where the first ticks sit depends on the axes' width: a fixed point, reached in two
        inside = (ticks - low) / (high - low) * (width - left - right)
        left = max([left] + [EDGE_PT + r - d for r, d in zip(reach, inside)])
    axes_w = width - left - right
    text = wrap(title, axes_w, title_size)
    top = EDGE_PT + title_pad + (3.0 + LINE_EM * tick_size if offset else 0.0) + LINE_EM * title_size * _lines(text)
    bottom = EDGE_PT + _tick_room("xtick") + drop
    axes_h = height - top - bottom
    if axes_h < _shortest_panel([ax], label_size):  # long joint names: the figure grows
        height += _shortest_panel([ax], label_size) - axes_h
        fig.set_figheight(height / 72.0)
        axes_h = height - top - bottom
    ax.set_position([left / width, bottom / height, axes_w / width, axes_h / height])
    ax.set_title(text, fontsize=title_size, y=1.0, pad=title_pad + (3.0 + LINE_EM * tick_size if offset else 0.0))
    ax.yaxis.set_label_coords(-(tick_width + label_pad) / axes_w, 0.5)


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


class InView(Locator):
    """The ticks of ``base`` inside the view limits only. Locators add one beyond each limit
    (for panning), and an axis makes a tick (five artists) for every located one, drawn or not:
    two of the five to eight of each axis here, 12 ms of a six-panel figure's 230 ms draw
    (measured). Still a locator: a zoomed axis ticks itself again."""

    def __init__(self, base: Locator) -> None:
        self.base = base

    def set_axis(self, axis) -> None:
        super().set_axis(axis)
        self.base.set_axis(axis)

    def __call__(self):
        locs = np.asarray(self.base(), dtype=float)
        return locs[_in_view(self.axis, locs)]

    def tick_values(self, vmin, vmax):
        return self.base.tick_values(vmin, vmax)

    def view_limits(self, vmin, vmax):
        return self.base.view_limits(vmin, vmax)  # autoscaling as the base locator's


def _few_ticks(ax, log: bool = False) -> None:
    """At most ~5 labelled ticks an axis, none outside the view, no minor ticks: a six-panel
    figure's ticks are most of its drawing time (every tick is five artists), and more labels
    do not read better."""
    ax.xaxis.set_major_locator(InView(MaxNLocator(5, steps=[1, 2, 2.5, 5, 10])))
    if log:  # a decade range of 1e-17 to 1e-6 of peak: a label every few decades
        ax.yaxis.set_major_locator(InView(LogLocator(numticks=6)))
        ax.yaxis.set_minor_locator(NullLocator())
        ax.yaxis.set_major_formatter(FuncFormatter(decade_label))
    else:
        ax.yaxis.set_major_locator(InView(MaxNLocator(5, steps=[1, 2, 2.5, 5, 10])))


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
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows + 0.5))
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    t = ref.time_s
    titles = []
    cand_label = "screw theory (paper's assumptions)" if run.level == "paper" else "screw theory (Eqs. 9-10)"
    for k, (channel, name, unit) in enumerate(labels):
        ax = axes.flat[k]
        ax.plot(*_line(t, R[:, k], bins), color="0.2", lw=2.2, label="Pinocchio closed-loop model")
        ax.plot(*_line(t, C[:, k], bins), color="tab:red", lw=1.2, ls="--", label=cand_label)
        if third is not None:
            ax.plot(*_line(t, third[:, k], bins), color="tab:green", lw=1.0, ls=":",
                    label="MuJoCo (own URDF parser and dynamics)")
        titles.append(f"({LETTERS[k]}) {_panel_name(run, channel, name)}")
        ax.set_ylabel(f"{_quantity(channel, unit)} [{unit}]")
        _few_ticks(ax)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    axes.flat[0].legend(fontsize=8, loc="best")
    _arrange_panels(fig, axes, len(labels), titles, 9, (_figure_title(run, "actuation and constraint forces"), 11),
                    (SIGN_CAPTION, 7))
    return fig


def plot_residuals(run, bins: int | None = ENVELOPE_BINS) -> Figure:
    """|residual| (screw - Pinocchio) of every channel versus time, log scale, with the pass
    threshold drawn at threshold_rel x the channel's scale (``bins`` as in :func:`plot_fig3`)."""
    labels = channel_labels(run.reference.forces)
    residual = run.comparison.residual
    rows, cols = _grid(len(labels))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows + 0.5))
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    t = run.reference.forces.time_s
    titles = []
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
        titles.append(f"({LETTERS[k]}) {_panel_name(run, channel, name)}\n{summary}")
        ax.set_ylabel(f"|residual| [{unit}]")
        _few_ticks(ax, log=True)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    axes.flat[0].legend(fontsize=8, loc="upper right")
    _arrange_panels(fig, axes, len(labels), titles, 9, (_figure_title(run, "|screw theory - Pinocchio|"), 11),
                    (SIGN_CAPTION, 7))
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
    ax.set_xticks(x, [s.joint for s in stats], rotation=BAR_LABEL_ROTATION, ha="right", fontsize=8)
    # plain-text decades as on the residuals figure (the default labels are mathtext, parsed at
    # every draw); at most 9: every second decade over the 9.5-17.5 this axis spans, as the
    # automatic choice gave at this height
    ax.yaxis.set_major_locator(InView(LogLocator(numticks=9)))
    ax.yaxis.set_minor_locator(NullLocator())
    ax.yaxis.set_major_formatter(FuncFormatter(decade_label))
    ax.set_ylabel("max |residual| / peak [-]")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8, loc="upper left")
    note = " (hatched: indeterminate, not compared)" if any(not s.compared for s in stats) else ""
    _arrange_bars(fig, ax, f"{run.description.name}: joint reactions, screw - Pinocchio ({run.level} level){note}", 10)
    return fig
