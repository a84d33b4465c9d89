"""The 3D skeleton view and ``pkm-dyn describe --plot``: the file is written, closed loops are
drawn closed, and an open loop is drawn with its gap (the gap of a hand-made opening)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from pkm_dyn.cli import main
from pkm_dyn.description import load_description
from pkm_dyn.harness.skeleton_plot import GAP_SHOWN_M, closure_gaps_m, joint_positions, plot_skeleton

TRIMULE_DIR = Path(__file__).resolve().parents[1] / "urdf" / "trimule"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _texts(fig) -> list[str]:
    return [t.get_text() for ax in fig.axes for t in ax.texts]


def _opened_copy(tmp_path: Path, stretch_m: float) -> Path:
    """The TriMule with limb 1's actuator ``stretch_m`` longer at home than the loop allows."""
    data = yaml.safe_load((TRIMULE_DIR / "trimule.yaml").read_text())
    data["home"]["L1_P"] += stretch_m
    (tmp_path / "trimule.urdf").write_text((TRIMULE_DIR / "trimule.urdf").read_text())
    (tmp_path / "trimule.yaml").write_text(yaml.safe_dump(data))
    return tmp_path / "trimule.yaml"


def test_shipped_descriptions_are_drawn_closed() -> None:
    d = load_description("trimule")
    gaps = closure_gaps_m(d)
    assert set(gaps) == {"S1", "S2", "S3"} and max(gaps.values()) < GAP_SHOWN_M
    fig = plot_skeleton(d)
    assert "every loop closed" in fig.get_suptitle() and not _texts(fig)
    # one polyline per limb, from the base through each tree joint (and the closure frame)
    ax = fig.axes[0]
    lines = {line.get_label(): line for line in ax.get_lines()}
    for limb in d.limbs:
        xs, _, _ = lines[limb.name].get_data_3d()
        assert len(xs) == 1 + len(limb.tree_joints) + (limb.closure is not None)


def test_an_open_loop_is_drawn_with_its_gap(tmp_path: Path) -> None:
    # the rod slides along its own axis, so the S1 centre moves exactly the stretch away from the
    # platform's S1 point: the gap is 50 mm to round-off
    d = load_description(_opened_copy(tmp_path, 0.05), check_home=False)
    gaps = closure_gaps_m(d)
    assert gaps["S1"] == pytest.approx(0.05, abs=1e-12) and gaps["S2"] < GAP_SHOWN_M
    fig = plot_skeleton(d)
    assert _texts(fig) == ["S1 open: gap 50 mm"]
    assert "OPEN loops: largest gap 50 mm" in fig.get_suptitle()
    dashed = [line for line in fig.axes[0].get_lines() if line.get_linestyle() == "--"]
    assert len(dashed) == 1
    xs, ys, zs = dashed[0].get_data_3d()
    assert np.hypot(np.hypot(xs[1] - xs[0], ys[1] - ys[0]), zs[1] - zs[0]) == pytest.approx(0.05, abs=1e-12)


def test_describe_plot_writes_the_file(tmp_path: Path, capsys) -> None:
    target = tmp_path / "skeleton.png"
    assert main(["describe", "trimule", "--plot", str(target)]) == 0
    assert target.read_bytes().startswith(PNG_MAGIC)
    assert f"wrote the skeleton at home to {target}" in capsys.readouterr().out


def test_describe_plot_draws_an_open_loop_then_reports_it(tmp_path: Path, capsys) -> None:
    target = tmp_path / "open.svg"
    assert main(["describe", str(_opened_copy(tmp_path, 0.05)), "--plot", str(target)]) == 2
    assert "S1 open: gap 50 mm" in target.read_text()  # the figure shows what the error says
    err = capsys.readouterr().err
    assert err.startswith("pkm-dyn: error:") and err.count("\n") == 1


@pytest.mark.parametrize("target, fragment", [("skeleton.bmp", "must end in"), ("missing/skeleton.png", "does not exist")])
def test_describe_plot_refuses_a_bad_file_in_one_line(tmp_path: Path, capsys, target: str, fragment: str) -> None:
    assert main(["describe", "trimule", "--plot", str(tmp_path / target)]) == 2
    err = capsys.readouterr().err
    assert "--plot" in err and fragment in err and err.count("\n") == 1


def test_joint_positions_of_a_result_draw_that_pose() -> None:
    from pkm_dyn import pinocchio_model
    from pkm_dyn.trajectory import description_samples

    d = load_description("trimule")
    result = pinocchio_model.solve(pinocchio_model.build_closed_loop_model(d), description_samples(d, samples=5))
    q = joint_positions(result, 2)
    assert set(d.home) <= set(q)
    assert max(closure_gaps_m(d, q).values()) < 1e-9  # the solver's poses close every loop
    assert any(abs(q[k] - d.home[k]) > 1e-3 for k in d.home)  # sample 2 is not the home pose
    with pytest.raises(IndexError):
        joint_positions(result, 5)
