"""The report figures' own layout (plots._arrange_panels, plots._arrange_bars): on every kind of
figure a run can give (shipped descriptions with 3 and 6 actuators, angle task coordinates,
round-off and indeterminate panels, the paper level's real residuals, MuJoCo's third line, the
longest labels a sidecar allows, long joint names, a tick offset text, grids of 1 to 6 panels),
drawn at the report's resolution, every text lies inside the figure, and no two texts, nor a
text and a panel, overlap; and the check itself catches a layout that leaves too little room."""
from __future__ import annotations

import dataclasses
import itertools
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from matplotlib.backends.backend_agg import FigureCanvasAgg

from pkm_dyn.harness import plots
from pkm_dyn.harness.figures import DEFAULT_DPI
from pkm_dyn.harness.harness import prepare_validation, solve_validation

from .conftest import TRIMULE_DIR

#: at most 60 characters (the loader's limit): one with spaces, one a single word wider than a panel
LONG_LABEL = "a deliberately long sidecar label, sixty characters at most!"
LONG_WORD = "Constraint-force-along-the-second-axis-of-the-rotary-frame-1"
#: the mechanism's name has no limit: the suptitle and the reactions title wrap
LONG_NAME = "TriMule R(2RPS-RP)-UPS with a much longer name than any shipped description has, " * 2
SAMPLES = 21
#: drawn text may poke out of its computed room by hinting and rounding: half a pixel
SLACK_PX = 0.5


def _run(description, level: str = "exact", **options):
    return solve_validation(prepare_validation(description, level=level, samples=SAMPLES, **options), show_progress=False)


def _long_labels(tmp_path: Path) -> Path:
    """The TriMule with the longest labels and a long name."""
    folder = tmp_path / "trimule"
    shutil.copytree(TRIMULE_DIR, folder)
    sidecar = folder / "trimule.yaml"
    data = yaml.safe_load(sidecar.read_text())
    assert len(LONG_LABEL) == len(LONG_WORD) == 60
    data["name"] = LONG_NAME.strip()
    data["actuated_joints"][0] = {"joint": "L1_P", "label": LONG_LABEL}
    data["limbs"][3]["virtual_joints"][1]["label"] = LONG_WORD
    sidecar.write_text(yaml.safe_dump(data))
    return sidecar


def _first_channels(run, actuators: int, constraints: int):
    """``run`` cut to its first actuator and constraint channels: the grids of 1 to 5 panels
    (1 x 1, 1 x 2, 1 x 3, 2 x 3 with empty slots) that no shipped description gives."""
    def cut(forces):
        return dataclasses.replace(
            forces, F_a=forces.F_a[:, :actuators], F_c=forces.F_c[:, :constraints],
            actuator_names=forces.actuator_names[:actuators], actuator_units=forces.actuator_units[:actuators],
            constraint_names=forces.constraint_names[:constraints], constraint_units=forces.constraint_units[:constraints])

    f = len(run.reference.forces.actuator_names)
    keep = list(range(actuators)) + [f + k for k in range(constraints)]
    comparison = dataclasses.replace(run.comparison, residual=run.comparison.residual[:, keep],
                                     channels=tuple(run.comparison.channels[k] for k in keep))
    return dataclasses.replace(run, reference=dataclasses.replace(run.reference, forces=cut(run.reference.forces)),
                               candidate=dataclasses.replace(run.candidate, forces=cut(run.candidate.forces)),
                               comparison=comparison, mujoco=None)


def _shown(axis, labels) -> list:
    """The tick labels of ``axis`` a draw showed: visible, not empty, at a tick inside the view."""
    low, high = sorted(axis.get_view_interval())
    tolerance = 1e-9 * (high - low)
    shown = []
    for label in labels:
        position = label.get_position()[0 if axis.axis_name == "x" else 1]
        if label.get_visible() and label.get_text() and low - tolerance <= position <= high + tolerance:
            shown.append(label)
    return shown


def layout_problems(fig, dpi: float = DEFAULT_DPI) -> list[str]:
    """Draw ``fig`` as a PNG of ``dpi`` is drawn and list what is wrong: a text (title,
    suptitle, caption, axis label, offset text, tick label) outside the figure or overlapping
    another text or any panel; rotated tick labels closer than their height; a note or legend
    outside its own panel; a panel outside the figure."""
    fig.set_dpi(dpi)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    width, height = canvas.get_width_height()
    panels = [ax for ax in fig.axes if ax.get_visible()]
    texts = []  # (what, bbox, rotated tick label?)
    for name, text in (("suptitle", fig._suptitle), ("caption", fig._supxlabel)):
        if text is not None and text.get_visible() and text.get_text():
            texts.append((name, text.get_window_extent(renderer), False))
    for i, ax in enumerate(panels):
        items = [("title", ax.title), ("x label", ax.xaxis.label), ("y label", ax.yaxis.label),
                 ("y offset", ax.yaxis.offsetText), ("x offset", ax.xaxis.offsetText)]
        items += [(f"x tick {t.get_text()!r}", t) for t in _shown(ax.xaxis, ax.get_xticklabels())]
        items += [(f"y tick {t.get_text()!r}", t) for t in _shown(ax.yaxis, ax.get_yticklabels())]
        for what, text in items:
            if text.get_visible() and text.get_text():
                rotated = what.startswith("x tick") and text.get_rotation() != 0
                texts.append((f"panel {i} {what}", text.get_window_extent(renderer), rotated))
    problems = []
    boxes = [ax.get_window_extent(renderer) for ax in panels]
    for i, box in enumerate(boxes):
        if box.x0 < 0 or box.y0 < 0 or box.x1 > width or box.y1 > height or box.width <= 0 or box.height <= 0:
            problems.append(f"panel {i} not inside the figure: {box}")
    for what, box, _ in texts:
        if box.x0 < -SLACK_PX or box.y0 < -SLACK_PX or box.x1 > width + SLACK_PX or box.y1 > height + SLACK_PX:
            problems.append(f"{what} leaves the figure: {box.bounds}")
        for j, panel in enumerate(boxes):
            if _overlap(box, panel):
                problems.append(f"{what} overlaps panel {j}")
    for (a, box_a, rotated_a), (b, box_b, rotated_b) in itertools.combinations(texts, 2):
        # rotated neighbours' upright boxes always intersect; their text runs side by side
        if not (rotated_a and rotated_b) and _overlap(box_a, box_b):
            problems.append(f"{a} overlaps {b}")
    for i, ax in enumerate(panels):
        rotated = [t for t in _shown(ax.xaxis, ax.get_xticklabels()) if t.get_rotation() != 0]
        if len(rotated) > 1:  # side by side, their runs apart by the ticks' spacing across the text
            spacing = np.diff(sorted(ax.transData.transform([(t.get_position()[0], 0) for t in rotated])[:, 0]))
            across = spacing.min() * np.sin(np.radians(rotated[0].get_rotation()))
            if across <= rotated[0].get_fontsize() * dpi / 72.0:
                problems.append(f"panel {i}: rotated tick labels {across:.1f} px apart")
        inner = [(f"panel {i} note", t) for t in ax.texts]
        inner += [(f"panel {i} legend", ax.get_legend())] if ax.get_legend() else []
        for what, artist in inner:
            box = artist.get_window_extent(renderer)
            if not (box.x0 >= boxes[i].x0 and box.x1 <= boxes[i].x1 and box.y0 >= boxes[i].y0 and box.y1 <= boxes[i].y1):
                problems.append(f"{what} leaves its panel")
    return problems


def _overlap(a, b) -> bool:
    """Boxes sharing an area of more than half a pixel each way (touching is not overlapping)."""
    return min(a.x1, b.x1) - max(a.x0, b.x0) > SLACK_PX and min(a.y1, b.y1) - max(a.y0, b.y0) > SLACK_PX


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict:
    made = {name: _run(name) for name in ("trimule", "stewart", "spherical_3rrr", "trimule_shared_frame")}
    made["trimule_full paper"] = _run("trimule_full", level="paper")
    made["long labels"] = _run(_long_labels(tmp_path_factory.mktemp("long")))
    return made


PLOTS = [plots.plot_fig3, plots.plot_residuals, plots.plot_reaction_residuals]


@pytest.mark.parametrize("name", ["trimule", "stewart", "spherical_3rrr", "trimule_shared_frame",
                                  "trimule_full paper", "long labels"])
@pytest.mark.parametrize("plot", PLOTS, ids=lambda p: p.__name__)
def test_nothing_overlaps_or_is_cut_off(runs, name: str, plot) -> None:
    assert layout_problems(plot(runs[name])) == []


@pytest.mark.parametrize("dpi", [72, 200])
@pytest.mark.parametrize("plot", PLOTS, ids=lambda p: p.__name__)
def test_other_resolutions(runs, plot, dpi: float) -> None:
    """Hinting makes drawn text a few per cent wider or narrower at each resolution
    (plots.HINTING_SLACK): the layout, in points, holds from screen to print."""
    assert layout_problems(plot(runs["long labels"]), dpi) == []


def test_long_labels_wrap_inside_their_panel(runs) -> None:
    fig = plots.plot_fig3(runs["long labels"])
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert " ".join(titles[0].split()) == f"(a) F_a1 {LONG_LABEL} (L1_P)" and "\n" in titles[0]
    assert "".join(titles[4].split()).startswith(f"(e)F_c2{LONG_WORD}")  # a word wider than the panel, broken
    assert all(line.endswith("-") for line in titles[4].split("\n")[1:-1])  # after a hyphen
    assert "\n" in fig.get_suptitle()


@pytest.mark.parametrize("actuators, constraints", [(1, 0), (2, 0), (2, 1), (2, 2), (3, 2)])
@pytest.mark.parametrize("plot", PLOTS[:2], ids=lambda p: p.__name__)
def test_every_grid_is_laid_out(runs, plot, actuators: int, constraints: int) -> None:
    run = _first_channels(runs["long labels"], actuators, constraints)
    fig = plot(run)
    count = actuators + constraints
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == count and len(fig.axes) == np.prod(plots._grid(count))
    assert layout_problems(fig) == []
    # no panel squeezed below the least height by the wrapped texts (the figure grows instead)
    assert min(ax.get_position().height * fig.get_figheight() for ax in panels) >= plots.MIN_PANEL_IN - 1e-9
    # every panel's time axis is labelled, the one above an empty slot included
    rows, cols = plots._grid(count)
    for k, ax in enumerate(panels):
        if k + cols >= count:
            assert ax.get_xlabel() and _shown(ax.xaxis, ax.get_xticklabels())


def test_long_joint_names_under_the_bars(runs) -> None:
    """URDF joint names have no length limit: the rotated names of the first bars reach left of
    the y axis' room, and the figure's left margin grows for them."""
    run = runs["trimule"]
    joints = list(run.reactions.joints)
    for k in range(3):
        joints[k] = dataclasses.replace(joints[k], joint=f"limb_{k + 1}_universal_joint_first_axis_{'x' * 10 * (2 - k)}")
    renamed = dataclasses.replace(run, reactions=dataclasses.replace(run.reactions, joints=tuple(joints)))
    fig = plots.plot_reaction_residuals(renamed)
    assert layout_problems(fig) == []
    assert fig.axes[0].get_position().x0 > plots.plot_reaction_residuals(run).axes[0].get_position().x0


def test_three_engines_figure_is_laid_out() -> None:
    pytest.importorskip("mujoco")
    run = _run("trimule", engines=("screw", "pinocchio", "mujoco"))
    fig = plots.plot_fig3(run)
    assert len(fig.axes[0].get_legend().get_texts()) == 3
    assert layout_problems(fig) == []


def test_an_offset_text_gets_its_room(runs) -> None:
    """A channel that varies little about a large value is labelled by matplotlib as ``+1e4``
    offsets; the panel's title rises above that offset text."""
    run = runs["trimule"]

    def shifted(result):
        return dataclasses.replace(result, forces=dataclasses.replace(result.forces, F_a=result.forces.F_a * 1e-4 + 12345.0))

    fig = plots.plot_fig3(dataclasses.replace(run, reference=shifted(run.reference), candidate=shifted(run.candidate)))
    assert layout_problems(fig) == []
    assert fig.axes[0].yaxis.offsetText.get_text()  # (a 1e4 offset: this test tests what it says)


@pytest.mark.parametrize("constant, factor", [("LINE_EM", 0.5), ("GAP_PT", -2.0), ("EDGE_PT", -1.0)])
def test_the_check_catches_a_cramped_layout(runs, monkeypatch, constant: str, factor: float) -> None:
    """Too little room for the text lines, negative clearance between panels and at the edge:
    each is found (so the tests above would fail on such a layout)."""
    monkeypatch.setattr(plots, constant, factor * getattr(plots, constant))
    assert any(layout_problems(plot(runs["long labels"])) for plot in PLOTS)
