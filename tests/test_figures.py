"""Report figures: sidecar labels on the panels, the sign convention in the caption, "Fig. 3"
only for the TriMule, round-off drawn as round-off, titles that never overlap."""
from __future__ import annotations

import itertools
from pathlib import Path

import pytest
import yaml

from pkm_dyn.cli import main
from pkm_dyn.description import load_description
from pkm_dyn.errors import DescriptionError
from pkm_dyn.harness.harness import run_validation
from pkm_dyn.harness.plots import ROUND_OFF_REL, SIGN_CAPTION, plot_fig3, plot_residuals

TRIMULE_DIR = Path(__file__).resolve().parents[1] / "urdf" / "trimule"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def shared_frame_run():
    # exact level: round-off on four channels, two statically indeterminate ones
    return run_validation("trimule_shared_frame", samples=21, show_progress=False)


@pytest.fixture(scope="module")
def paper_run():
    return run_validation("trimule_full", level="paper", samples=21, show_progress=False)


def test_the_trimule_sidecars_label_their_channels() -> None:
    d = load_description("trimule")
    assert d.label("L1_P") == "limb 1 actuator" and d.label("Mc") == "constraint couple about c"
    assert d.label("R1") == "R1"  # a joint without a label keeps its name


def _edited_copy(tmp_path: Path, edit) -> Path:
    data = yaml.safe_load((TRIMULE_DIR / "trimule.yaml").read_text())
    edit(data)
    (tmp_path / "trimule.urdf").write_text((TRIMULE_DIR / "trimule.urdf").read_text())
    (tmp_path / "trimule.yaml").write_text(yaml.safe_dump(data))
    return tmp_path / "trimule.yaml"


@pytest.mark.parametrize("edit, fragment", [
    (lambda d: d["actuated_joints"].__setitem__(0, {"joint": "L1_P", "label": ""}), "actuated_joints[0].label (line 3)"),
    (lambda d: d["actuated_joints"].__setitem__(1, {"joint": "L2_P", "name": "x"}), "actuated_joints[1] (line 5): unknown key 'name'"),
    (lambda d: d["limbs"][3]["virtual_joints"][0].__setitem__("label", "two\nlines"), "limbs[3].virtual_joints[0].label (line 52)"),
])
def test_a_bad_label_is_one_line_naming_it(tmp_path: Path, edit, fragment: str) -> None:
    with pytest.raises(DescriptionError) as err:
        load_description(_edited_copy(tmp_path, edit))
    assert fragment in str(err.value) and "\n" not in str(err.value)


def _titles(fig) -> list[str]:
    return [ax.get_title() for ax in fig.axes if ax.get_visible()]


def test_panels_carry_the_labels_and_the_caption(shared_frame_run) -> None:
    fig = plot_fig3(shared_frame_run)
    titles = _titles(fig)
    assert titles[0] == "(a) F_a1 limb 1 actuator (L1_P)" and titles[3] == "(d) F_c1 constraint couple about c (Mc)"
    assert " ".join(fig.get_supxlabel().split()) == SIGN_CAPTION and "positive" in SIGN_CAPTION  # wrapped to the width
    assert "Fig. 3" in fig.get_suptitle()


def test_fig_3_is_the_trimule_s_only() -> None:
    run = run_validation("tricept", samples=11, show_progress=False)
    assert "Fig. 3" not in plot_fig3(run).get_suptitle()
    assert all("Fig. 3" not in t for t in _titles(plot_fig3(run)))


def test_round_off_panels_say_so_on_a_fixed_scale(shared_frame_run, paper_run) -> None:
    fig = plot_residuals(shared_frame_run)
    channels = shared_frame_run.comparison.channels
    for ax, stats in zip(fig.axes, channels):
        notes = [t.get_text() for t in ax.texts]
        if stats.compared and stats.max_rel < ROUND_OFF_REL:
            assert "round-off only" in ax.get_title()
            assert notes == [f"round-off: max |res|/peak = {stats.max_rel:.0e}"]
            # fixed: from the double-precision floor to above the threshold, whatever the noise
            assert ax.get_ylim()[0] == pytest.approx(1e-17 * stats.scale)
            assert ax.get_ylim()[1] >= 3 * shared_frame_run.comparison.threshold_rel * stats.scale
        else:
            assert notes == [] and "round-off" not in ax.get_title()
    assert sum("round-off only" in t for t in _titles(fig)) == 4  # F_a1-3 and Fn; Mc, Fs2 indeterminate
    # a real residual (the paper level) is scaled to itself, with no round-off note
    for ax in plot_residuals(paper_run).axes:
        assert not ax.texts and "max " in ax.get_title()


@pytest.mark.parametrize("plot", [plot_fig3, plot_residuals])
def test_titles_never_overlap(shared_frame_run, plot) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = plot(shared_frame_run)
    canvas = FigureCanvasAgg(fig)  # as savefig renders a PNG
    canvas.draw()  # lays the figure out
    renderer = canvas.get_renderer()
    axes = [ax for ax in fig.axes if ax.get_visible()]
    figure_texts = [fig._suptitle.get_window_extent(renderer), fig._supxlabel.get_window_extent(renderer)]
    boxes = [ax.title.get_window_extent(renderer) for ax in axes] + figure_texts
    for a, b in itertools.combinations(boxes, 2):
        assert not a.overlaps(b)
    # no title runs into another panel (its plotting area, tick labels, axis labels), and the
    # suptitle and the caption run into none
    for i, title in enumerate(boxes):
        for j, ax in enumerate(axes):
            if i != j:
                assert not title.overlaps(ax.get_tightbbox(renderer, bbox_extra_artists=[])), (i, j)
    # and every title stays inside the figure
    width, height = canvas.get_width_height()
    assert all(0 <= b.x0 and b.x1 <= width and 0 <= b.y0 and b.y1 <= height for b in boxes)


def test_cli_formats_and_dpi(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["validate", "--samples", "21", "--format", "svg,pdf", "--dpi", "50", "--out", str(out), "--quiet"]) == 0
    for stem in ("forces", "residuals"):
        assert (out / f"{stem}.png").read_bytes().startswith(PNG_MAGIC)  # report.md links it
        assert (out / f"{stem}.svg").read_text().lstrip().startswith("<?xml")
        assert (out / f"{stem}.pdf").read_bytes().startswith(b"%PDF")
    import matplotlib.image

    # 50 dpi: the forces figure (12.6 x 6.4 in) is about 630 pixels wide (tight layout, no cropping)
    width = matplotlib.image.imread(out / "forces.png").shape[1]
    assert abs(width - 50 * 4.2 * 3) <= 2


def test_loads_formats_and_dpi(tmp_path: Path, capsys) -> None:
    out = tmp_path / "loads"
    assert main(["loads", "trimule_loaded", "--samples", "21", "--format", "pdf", "--dpi", "40", "--out", str(out), "--quiet"]) == 0
    for stem in ("actuators", "force_speed", "bearings"):
        assert (out / f"{stem}.png").read_bytes().startswith(PNG_MAGIC) and (out / f"{stem}.pdf").read_bytes().startswith(b"%PDF")
    assert main(["loads", "trimule_loaded", "--format", "gif", "--out", str(tmp_path / "x"), "--quiet"]) == 2
    assert "--format: unknown format 'gif'" in capsys.readouterr().err


def test_envelope_keeps_every_bin_s_extremes_and_gaps() -> None:
    import numpy as np

    from pkm_dyn.harness.plots import envelope

    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 2.0, 10_001)
    y = np.sin(3.0 * t) + 1e-3 * rng.standard_normal(t.size)
    y[4000:4100] = np.nan  # a gap (log plot of an exact zero)
    y[777] = 5.0  # a one-sample spike must survive
    x_env, y_env = envelope(t, y, bins=500)
    assert y_env.size <= 2 * 500 + 2 and np.all(np.diff(x_env) >= 0.0)  # in time order
    assert np.nanmax(y_env) == 5.0 and np.nanmin(y_env) == np.nanmin(y)
    # every drawn point is a real sample
    index = np.searchsorted(t, x_env)
    assert np.array_equal(t[index], x_env)
    assert np.array_equal(np.isnan(y[index]) | np.isnan(y_env), np.isnan(y_env))
    assert np.array_equal(y[index][~np.isnan(y_env)], y_env[~np.isnan(y_env)])
    # each bin's extremes are drawn: the envelope's max and min over every bin's span match the data's
    width = -(-t.size // 500)
    for start in range(0, t.size, width):
        chunk = y[start:start + width]
        inside = (x_env >= t[start]) & (x_env <= t[min(start + width, t.size) - 1])
        if np.isnan(chunk).all():
            assert np.isnan(y_env[inside]).all()
        else:
            assert np.nanmax(y_env[inside]) == np.nanmax(chunk) and np.nanmin(y_env[inside]) == np.nanmin(chunk)
    assert np.isnan(y_env).any()  # the gap stays a gap
    short_x, short_y = envelope(t[:900], y[:900], bins=500)  # few samples: drawn as they are
    assert short_x is t[:900].base or np.array_equal(short_x, t[:900])
    assert np.array_equal(short_y, y[:900])


def test_report_pngs_are_enveloped_vector_figures_are_not(shared_frame_run, tmp_path: Path, monkeypatch) -> None:
    from pkm_dyn.harness import report
    from pkm_dyn.harness.plots import ENVELOPE_BINS

    asked: list = []
    for name in ("plot_fig3", "plot_residuals"):
        original = getattr(report, name)
        monkeypatch.setattr(report, name, lambda run, bins, _f=original: asked.append(bins) or _f(run, bins))
    report.write_report(shared_frame_run, tmp_path / "png")
    assert asked == [ENVELOPE_BINS, ENVELOPE_BINS]
    asked.clear()
    report.write_report(shared_frame_run, tmp_path / "svg", formats="png,svg")  # zoomable: every sample
    assert asked == [None, None]


def test_log_tick_labels_are_plain_text_powers_of_ten(shared_frame_run) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from pkm_dyn.harness.plots import decade_label

    assert [decade_label(v) for v in (1e-12, 1e3, 1.0, 3e-5)] == ["10⁻¹²", "10³", "10⁰", "3e-05"]
    assert decade_label(0.0) == decade_label(float("nan")) == ""  # no label where a log axis has no value
    fig = plot_residuals(shared_frame_run)
    FigureCanvasAgg(fig).draw()
    labels = [t.get_text() for ax in fig.axes if ax.get_visible() for t in ax.get_yticklabels() if t.get_text()]
    assert labels and all("$" not in t and t.startswith("10") for t in labels)  # no mathtext to parse
