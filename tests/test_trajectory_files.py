"""Trajectories from CSV / NPZ files and arrays: the TriMule circle written to a file and read back
against the analytic circle, the column rules, smoothing, the coarse-sampling warning, and one
clear line for every bad file."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from pkm_dyn.description import load_description
from pkm_dyn.errors import DescriptionError, TrajectoryError
from pkm_dyn.trajectory import (TaskSamples, description_samples, description_trajectory, read_trajectory, sample,
                                samples_from_arrays)
from pkm_dyn.trajectory.from_file import COARSE_ACCELERATION_REL

from .conftest import TRIMULE_SPEC, edit

NAMES = ("x_A", "y_A", "z_A")


@pytest.fixture(scope="module")
def trimule():
    return load_description(TRIMULE_SPEC)


def write_csv(path: Path, samples: TaskSamples, header: str = "time [s],x_A [m],y_A [m],z_A [m]", derivatives: bool = False) -> Path:
    rows = [header]
    for k in range(samples.count):
        values = [samples.time_s[k], *samples.position[k]]
        if derivatives:
            values += [*samples.velocity[k], *samples.acceleration[k]]
        rows.append(",".join(repr(float(v)) for v in values))
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def test_circle_round_trip(trimule, tmp_path: Path) -> None:
    circle = description_trajectory(trimule)
    errors = {}
    for rows in (201, 401):
        analytic = sample(circle, rows)
        back = read_trajectory(write_csv(tmp_path / f"circle{rows}.csv", analytic), trimule)
        estimate = np.array([float(part.split(" /s and ")[1].split(" /s^2")[0])
                             for part in back.description.split("upper estimate): ")[1].split(", ")])
        # positions: the interpolating spline returns its data (round-off of the B-spline sums)
        np.testing.assert_allclose(back.position, analytic.position, rtol=0, atol=1e-14)
        np.testing.assert_array_equal(back.time_s, analytic.time_s)
        acc_error = np.abs(back.acceleration - analytic.acceleration).max(0)
        vel_error = np.abs(back.velocity - analytic.velocity).max(0)
        peak = np.abs(analytic.acceleration).max()
        # the bound is the reader's own error estimate (printed with 2 digits: 5 % slack), and it
        # must be small: a quintic spline's acceleration error is O(h^4), measured 2.1e-5 m/s^2 at
        # 201 rows (h = 0.01 s) on a 17.8 m/s^2 peak, and the estimate is ~30x that: 1e-4 of the peak
        assert np.all(acc_error <= estimate * 1.05 + 1e-12), (acc_error, estimate)
        assert np.all(estimate <= 1e-4 * peak)
        np.testing.assert_allclose(back.velocity, analytic.velocity, atol=1e-6)  # 4e-8 m/s measured at 201 rows
        assert back.warnings == ()
        assert "quintic spline" in back.description and f"circle{rows}.csv" in back.description
        errors[rows] = acc_error[:2].max(), vel_error[:2].max()
    # the spline's order shows: halving h divides the acceleration error by ~2^4, velocity by ~2^5
    assert 8 < errors[201][0] / errors[401][0] < 32
    assert 16 < errors[201][1] / errors[401][1] < 64


def test_resampling_follows_the_spline(trimule, tmp_path: Path) -> None:
    circle = description_trajectory(trimule)
    path = write_csv(tmp_path / "c.csv", sample(circle, 201))
    dense = read_trajectory(path, trimule, samples=1001)
    analytic = sample(circle, 1001)
    assert dense.count == 1001 and "resampled" in dense.description
    # between the rows too the quintic spline stays within its O(h^4) error (2.1e-5 m/s^2 at the rows)
    np.testing.assert_allclose(dense.acceleration, analytic.acceleration, atol=1e-4)
    np.testing.assert_allclose(dense.position, analytic.position, atol=1e-8)


def test_given_derivatives_used_as_they_are(trimule, tmp_path: Path) -> None:
    analytic = sample(description_trajectory(trimule), 101)
    header = "t,x_A,y_A,z_A,x_A_dot,y_A_dot,z_A_dot,x_A_ddot,y_A_ddot,z_A_ddot"
    back = read_trajectory(write_csv(tmp_path / "d.csv", analytic, header, derivatives=True), trimule)
    np.testing.assert_array_equal(back.velocity, analytic.velocity)  # repr() round-trips exactly
    np.testing.assert_array_equal(back.acceleration, analytic.acceleration)
    assert "from the data" in back.description and "error estimate" not in back.description
    assert back.description.startswith(f"file {tmp_path / 'd.csv'} (101 rows over 0 to 2 s)")
    # without a description the columns name themselves: 'x_dot' is the velocity of 'x'
    alone = read_trajectory(tmp_path / "d.csv")
    np.testing.assert_array_equal(alone.acceleration, analytic.acceleration)
    # resampled by the quintic Hermite interpolant of position, velocity and acceleration:
    # error O(h^6 x^(6)) ~ (0.02 s)^6 x 2e4 m/s^6 ~ 1e-6 m/s^2 at most between rows
    dense = read_trajectory(tmp_path / "d.csv", trimule, samples=1001)
    np.testing.assert_allclose(dense.acceleration, sample(description_trajectory(trimule), 1001).acceleration, atol=1e-3)


def test_columns_by_name_in_any_order_or_by_position(trimule, tmp_path: Path) -> None:
    analytic = sample(description_trajectory(trimule), 41)
    reference = read_trajectory(write_csv(tmp_path / "a.csv", analytic), trimule)
    shuffled = tmp_path / "b.csv"
    lines = ["# a comment line, then a blank one", "", "z_A [m], time, x_A,y_A"]
    lines += [",".join(repr(float(v)) for v in (x[2], t, x[0], x[1])) for t, x in zip(analytic.time_s, analytic.position)]
    shuffled.write_text("\n".join(lines) + "\n")
    positional = write_csv(tmp_path / "c.csv", analytic, header="Time[s],first,second,third")
    for path in (shuffled, positional):
        other = read_trajectory(path, trimule)
        np.testing.assert_array_equal(other.position, reference.position)
        np.testing.assert_array_equal(other.acceleration, reference.acceleration)


def test_npz_round_trip(trimule, tmp_path: Path) -> None:
    analytic = sample(description_trajectory(trimule), 201)
    np.savez(tmp_path / "p.npz", time_s=analytic.time_s, position=analytic.position)
    from_npz = read_trajectory(tmp_path / "p.npz", trimule)
    from_csv = read_trajectory(write_csv(tmp_path / "p.csv", analytic), trimule)
    np.testing.assert_array_equal(from_npz.acceleration, from_csv.acceleration)  # the same spline on the same data
    np.savez(tmp_path / "all.npz", time_s=analytic.time_s, position=analytic.position, velocity=analytic.velocity,
             acceleration=analytic.acceleration)
    full = read_trajectory(tmp_path / "all.npz", trimule)
    np.testing.assert_array_equal(full.acceleration, analytic.acceleration)


def test_arrays_api_and_noise_smoothing(trimule) -> None:
    circle = description_trajectory(trimule)
    analytic = sample(circle, 1001)
    rng = np.random.default_rng(7)
    sigma = 1e-6  # a measured position, 1 um noise
    noisy = analytic.position + rng.normal(0.0, sigma, analytic.position.shape)
    raw = samples_from_arrays(analytic.time_s, noisy, names=NAMES)
    smooth = samples_from_arrays(analytic.time_s, noisy, names=NAMES, position_noise=sigma)
    raw_error = np.abs(raw.acceleration - analytic.acceleration).max()
    smooth_error = np.abs(smooth.acceleration - analytic.acceleration).max()
    # interpolating noise at h = 2 ms amplifies it by ~100/h^2: ~25 m/s^2; the smoothing spline
    # (sum of squared residuals <= N sigma^2) keeps the error near 1e-2 m/s^2 (measured 7e-3)
    assert raw_error > 1.0 and smooth_error < 3e-2
    assert raw.warnings and "give position_noise" in raw.warnings[0]  # the noise shows as a warning
    # smoothed, x_A and y_A are fine; z_A is constant, so its "peak acceleration" is smoothed noise
    # (~1e-5 m/s^2) and the estimate is of its size: warned about, with both absolute numbers
    assert [w.split(" of ")[1].split(":")[0] for w in smooth.warnings] == ["z_A"]


def test_coarse_sampling_warns(trimule, tmp_path: Path) -> None:
    coarse = read_trajectory(write_csv(tmp_path / "coarse.csv", sample(description_trajectory(trimule), 21)), trimule)
    # 21 rows on the circle: the acceleration estimate is several % of the peak
    named = [w for w in coarse.warnings if "sampling too coarse for the accelerations of" in w]
    assert {w.split(" of ")[1].split(":")[0] for w in named} == {"x_A", "y_A"}  # z_A is constant: no warning
    assert all(str(tmp_path / "coarse.csv") in w and f"bound {COARSE_ACCELERATION_REL:.0%}" in w for w in named)


CSV_HEADER = "t,x_A,y_A,z_A\n"
GOOD_ROWS = "".join(f"{0.01 * i!r},0.0,{0.305 - 1e-4 * i!r},0.75\n" for i in range(20))


@pytest.mark.parametrize("content, fragment", [
    (b"t,x_A,y_A,z_A\n0,0,0.305,0.75\n0.01,\xff,0.3,0.75\n", "line 3 is not UTF-8 text (byte 0xff)"),
    ("x_A,y_A,z_A\n0,0.305,0.75\n", "line 1 (header): no time column"),
    (CSV_HEADER + "0,0,0.305,0.75\n0.01,0,0.305\n", "line 3 has 3 values, the header (line 1) has 4 columns"),
    (CSV_HEADER + "0,0,0.305,0.75\n0.01,0,nan,0.75\n", "line 3, column 'y_A': 'nan' is not a finite number"),
    (CSV_HEADER + "0,0,0.305,0.75\n0.01,abc,0.3,0.75\n", "line 3, column 'x_A': 'abc' is not a number"),
    (CSV_HEADER + GOOD_ROWS.replace("0.03,", "0.005,", 1), "line 5: time 0.005 s is not after the previous row's 0.02 s"),
    (CSV_HEADER + "".join(GOOD_ROWS.splitlines(keepends=True)[:5]), "5 rows of positions only; a quintic spline and its error estimate need at least 12"),
    ("t,x_A,y_A,w_A\n" + GOOD_ROWS, "column 'w_A' is neither a task coordinate"),
    ("t,x_A,y_A,z_A,x_A_dot\n" + GOOD_ROWS.replace("\n", ",0\n"), "velocity columns for some task coordinates only (missing ['y_A_dot', 'z_A_dot'])"),
    ("t,a,b\n" + "0,1,2\n", "2 columns besides the time for 3 task coordinates"),
    ("t,a,b,c,d,e,f\n" + "0,1,2,3,4,5,6\n", "6 columns besides the time for 3 task coordinates"),
    ("", "empty CSV file"),
])
def test_bad_csv_is_one_line_naming_file_and_place(content: str | bytes, fragment: str, trimule, tmp_path: Path) -> None:
    path = tmp_path / "bad.csv"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(TrajectoryError, match=re.escape(fragment)) as caught:
        read_trajectory(path, trimule)
    message = str(caught.value)
    assert message.startswith(str(path)) and "\n" not in message


@pytest.mark.parametrize("arrays, fragment", [
    ({"position": np.zeros((20, 3))}, "no array 'time_s'"),
    ({"time_s": np.arange(20.0), "position": np.zeros((20, 3)), "extra": np.zeros(3)}, r"unknown array\(s\) \['extra'\]"),
    ({"time_s": np.arange(20.0), "position": np.zeros((19, 3))}, "'position' has shape \\(19, 3\\), expected \\(20, f\\)"),
    ({"time_s": np.arange(20.0), "position": np.where(np.arange(60).reshape(20, 3) == 31, np.nan, 0.0)},
     "array 'position' row 10, column 1 is nan, not a finite number"),
    ({"time_s": np.r_[0.0, 2.0, 1.0, np.arange(3.0, 20.0)], "position": np.zeros((20, 3))}, r"time_s\[2\] = 1.0 s is not after time_s\[1\] = 2.0 s"),
    ({"time_s": np.arange(20.0), "position": np.zeros((20, 3)), "velocity": np.zeros((20, 3))}, "'velocity' given without 'acceleration'"),
    ({"time_s": np.arange(20.0), "position": np.zeros((20, 2))}, "2 task coordinates in the data, 3 in the description"),
])
def test_bad_npz_is_one_line(arrays: dict, fragment: str, trimule, tmp_path: Path) -> None:
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(TrajectoryError, match=fragment) as caught:
        read_trajectory(path, trimule)
    assert str(caught.value).startswith(str(path)) and "\n" not in str(caught.value)


def test_other_bad_files(trimule, tmp_path: Path) -> None:
    (tmp_path / "x.txt").write_text("t\n")
    with pytest.raises(TrajectoryError, match=r"x.txt: unknown trajectory file type '.txt' \(use .csv or .npz\)"):
        read_trajectory(tmp_path / "x.txt", trimule)
    (tmp_path / "fake.npz").write_text("not a zip")
    with pytest.raises(TrajectoryError, match="fake.npz: not an NPZ archive"):
        read_trajectory(tmp_path / "fake.npz", trimule)
    with pytest.raises(TrajectoryError, match="missing.csv: trajectory file not found"):
        read_trajectory(tmp_path / "missing.csv", trimule)


def test_sidecar_file_trajectory_relative_to_the_sidecar(trimule_copy: Path, trimule) -> None:
    analytic = sample(description_trajectory(trimule), 101)
    (trimule_copy / "data").mkdir()
    write_csv(trimule_copy / "data" / "moves.csv", analytic)
    sidecar = trimule_copy / "trimule.yaml"
    edit(sidecar, "  type: circle\n", "  type: file\n  path: data/moves.csv\n")
    for key in ("center: [0.0, -0.145, 0.75]", "radius_m: 0.45", "duration_s: 2.0", "samples: 1001"):
        edit(sidecar, f"  {key}\n", "")
    samples = description_samples(load_description(sidecar))
    np.testing.assert_array_equal(samples.time_s, analytic.time_s)  # the file's rows are the samples
    assert "data/moves.csv" in samples.description
    resampled = description_samples(load_description(sidecar), samples=51)
    assert resampled.count == 51
    with pytest.raises(TrajectoryError, match="--duration / duration_s cannot change a file trajectory"):
        description_samples(load_description(sidecar), duration_s=3.0)
    # a bad file fails at load, naming the sidecar and the file's line
    (trimule_copy / "data" / "moves.csv").write_text(CSV_HEADER + "0,0,0.305,0.75\n0.01,0,nan,0.75\n")
    with pytest.raises(DescriptionError, match=r"trimule.yaml: trajectory: .*moves.csv: line 3, column 'y_A'"):
        load_description(sidecar)
    edit(sidecar, "  path: data/moves.csv\n", "  path: data/moves.csv\n  duration_s: 2.0\n")
    with pytest.raises(DescriptionError, match=r"trajectory \(line \d+\): unknown key 'duration_s' for type 'file'; valid keys: type, path"):
        load_description(sidecar)
