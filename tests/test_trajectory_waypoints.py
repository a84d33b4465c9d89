"""Waypoint trajectories: continuity through the waypoints, rest and dwell there, per-coordinate
limits, derivatives against central differences, sidecar errors."""
from __future__ import annotations

import re

import numpy as np
import pytest

from pkm_dyn.errors import TrajectoryError
from pkm_dyn.trajectory import sample, trajectory_from_spec, waypoint_samples, waypoints

POINTS = [[0.0, 0.305, 0.75], [0.25, 0.0, 0.85], [-0.25, -0.3, 0.70], [0.0, 0.305, 0.75]]
LIMITS = {"velocity": [0.5, 0.4, 0.3], "acceleration": 2.0, "jerk": [20.0, 30.0, 10.0]}


def _mixed():
    return waypoints(POINTS, law=["quintic", "s_curve", "trapezoidal"], segment_duration_s=[0.8, None, None],
                     limits=LIMITS, dwell_s=[0.1, 0.2, 0.3, 0.15])


def test_passes_through_and_rests_at_every_waypoint() -> None:
    w = _mixed()
    starts = w.move_starts_s
    ends = starts + np.array([law.duration_s for law in w.laws])
    # arrival at waypoint i + 1 at ends[i], departure at starts[i + 1] = ends[i] + dwell[i + 1]
    np.testing.assert_allclose(starts[1:], ends[:-1] + w.dwell_s[1:-1], rtol=1e-15)
    assert w.duration_s == pytest.approx(ends[-1] + w.dwell_s[-1], rel=1e-15)
    for i in range(len(POINTS)):
        before = starts[i] if i < len(w.laws) else w.duration_s
        after = ends[i - 1] if i > 0 else 0.0
        dwell = w.evaluate(np.linspace(after, before, 7))  # the whole dwell at waypoint i
        np.testing.assert_allclose(dwell.position, np.tile(POINTS[i], (7, 1)), atol=1e-15)
        np.testing.assert_array_equal(dwell.velocity, 0.0)
        # at rest strictly inside the dwell, also after a trapezoidal move's braking (at the ends of
        # the dwell a trapezoidal move's acceleration jumps: either one-sided value is right there)
        np.testing.assert_array_equal(dwell.acceleration[1:-1], 0.0)
    for i, law in enumerate(w.laws):
        inside = w.evaluate(np.linspace(starts[i], ends[i], 201)[1:-1])
        # strictly between the waypoints: on the straight segment, moving, never past its ends
        delta = np.array(POINTS[i + 1]) - np.array(POINTS[i])
        progress = (inside.position - POINTS[i]) @ delta / (delta @ delta)
        np.testing.assert_allclose(inside.position, POINTS[i] + np.outer(progress, delta), atol=1e-15)
        assert np.all((progress > 0) & (progress < 1)) and np.all(np.diff(progress) > 0)


def test_velocity_and_position_continuous() -> None:
    w = _mixed()
    t = np.linspace(0, w.duration_s, 20001)
    s = w.evaluate(t)
    dt = t[1] - t[0]
    vmax, amax = np.abs(s.velocity).max(0), np.abs(s.acceleration).max(0)
    # no jumps anywhere (dwell to move, move to dwell): steps bounded by the peak derivative x dt
    # (1 + 1e-6: the grid misses a peak by ~(dt/T)^2)
    assert np.all(np.abs(np.diff(s.position, axis=0)) <= vmax * dt * (1 + 1e-6))
    assert np.all(np.abs(np.diff(s.velocity, axis=0)) <= amax * dt * (1 + 1e-6))


@pytest.mark.parametrize("law", ["s_curve", "trapezoidal", "quintic"])
def test_limits_respected_and_binding(law: str) -> None:
    limits = LIMITS if law != "trapezoidal" else {k: v for k, v in LIMITS.items() if k != "jerk"}
    w = waypoints(POINTS, law=law, limits=limits, dwell_s=0.2)
    t = np.linspace(0, w.duration_s, 40001)
    s = w.evaluate(t)
    starts = w.move_starts_s
    for i, move in enumerate(w.laws):
        inside = (t >= starts[i]) & (t <= starts[i] + move.duration_s)
        v, a = np.abs(s.velocity[inside]).max(0), np.abs(s.acceleration[inside]).max(0)
        assert np.all(v <= np.array(LIMITS["velocity"]) * (1 + 1e-9))  # 1e-9: round-off of the phases
        assert np.all(a <= LIMITS["acceleration"] * (1 + 1e-9))
        ratios = [v / np.array(LIMITS["velocity"]), a / LIMITS["acceleration"]]
        if law != "trapezoidal":
            # the jerk from differences of a on the grid: 1e-3 relative (the quintic's jerk is
            # largest at the move's ends, where the one-sided grid difference sees it)
            jerk = np.abs(np.diff(s.acceleration[inside], axis=0)).max(0) / (t[1] - t[0])
            assert np.all(jerk <= np.array(LIMITS["jerk"]) * (1 + 1e-3))
            ratios.append(jerk / np.array(LIMITS["jerk"]))
        # some limit binds for some coordinate: the move is the shortest within the limits, not
        # merely inside them (a grid of 4e4 points finds a smooth peak to ~1e-3)
        assert max(r.max() for r in ratios) == pytest.approx(1.0, rel=2e-3)


def test_derivatives_equal_central_differences() -> None:
    w = waypoints(POINTS, law=["quintic", "cycloidal", "s_curve"], segment_duration_s=[0.8, 1.0, None],
                  limits=LIMITS, dwell_s=0.2)
    h = 1e-6
    t = np.linspace(h, w.duration_s - h, 997)
    switches = np.concatenate([w.move_starts_s, w.move_starts_s + [law.duration_s for law in w.laws]])
    from pkm_dyn.trajectory.laws import s_curve_phases

    law = w.laws[2]
    switches = np.concatenate([switches, w.move_starts_s[2] + law.duration_s * np.cumsum(
        s_curve_phases(law.accel_fraction, law.jerk_fraction)[0])])
    t = t[np.min(np.abs(t[:, None] - switches[None, :]), axis=1) > 2 * h]
    mid, plus, minus = w.evaluate(t), w.evaluate(t + h), w.evaluate(t - h)
    # h^2/6 x max|x'''| (~1e3 m/s^4 for the cycloidal 1 s move's jerk rate x 0.6 m) ~ 2e-10, round-off eps/h ~ 2e-10
    np.testing.assert_allclose((plus.position - minus.position) / (2 * h), mid.velocity, atol=1e-8)
    np.testing.assert_allclose((plus.velocity - minus.velocity) / (2 * h), mid.acceleration, atol=1e-6)


def test_dwell_rules() -> None:
    interior = waypoints(POINTS, segment_duration_s=1.0, dwell_s=0.5)
    np.testing.assert_array_equal(interior.dwell_s, [0.0, 0.5, 0.5, 0.0])
    assert interior.duration_s == pytest.approx(4.0)
    s = interior.evaluate(np.array([1.0, 1.25, 1.5]))  # arrived at 1 s, leaves at 1.5 s
    np.testing.assert_allclose(s.position, np.tile(POINTS[1], (3, 1)), atol=1e-15)
    moving = interior.evaluate(np.array([1.6]))
    assert np.linalg.norm(moving.velocity) > 0.0


def test_spec_and_api_agree() -> None:
    spec = {"type": "waypoints", "points": POINTS, "law": ["quintic", "s_curve", "trapezoidal"],
            "segment_duration_s": [0.8, None, None], "limits": LIMITS, "dwell_s": [0.1, 0.2, 0.3, 0.15], "samples": 301}
    from_spec = sample(trajectory_from_spec(spec, 3), 301)
    from_api = waypoint_samples(POINTS, law=spec["law"], segment_duration_s=spec["segment_duration_s"], limits=LIMITS,
                                dwell_s=spec["dwell_s"], samples=301)
    direct = sample(_mixed(), 301)
    for s in (from_spec, from_api):
        np.testing.assert_array_equal(s.position, direct.position)
        np.testing.assert_array_equal(s.acceleration, direct.acceleration)
    assert from_spec.description.startswith("waypoints: 4 points, 3 rest-to-rest moves (quintic over 0.8 s; s_curve")


@pytest.mark.parametrize("spec, fragment", [
    ({"points": [[0, 0, 0]]}, "at least two waypoints"),
    ({"points": [[0, 0, 0], [1, 0]]}, r"'points\[1\]' has 2 values for 3 task coordinates"),
    ({"points": [[0, 0, 0], [1, 0, 0]]}, r"move 0 \(points\[0\] to points\[1\]\): give segment_duration_s or limits"),
    ({"points": [[0, 0, 0], [1, 0, 0]], "law": "trapezoidal", "segment_duration_s": 1.0}, "takes its duration from 'limits'"),
    ({"points": [[0, 0, 0], [1, 0, 0]], "law": "s_curve", "limits": {"velocity": 1, "acceleration": 1}}, "missing: jerk"),
    ({"points": [[0, 0, 0], [0, 0, 0]], "law": "quintic", "limits": {"velocity": 1}}, "the two waypoints coincide"),
    ({"points": [[0, 0, 0], [1, 0, 0]], "limits": {"speed": 1}}, r"unknown key\(s\) \['speed'\] in 'limits'"),
    ({"points": [[0, 0, 0], [1, 0, 0]], "limits": {"velocity": [1, 2]}}, "'limits.velocity' must be a positive number or 3"),
    ({"points": [[0, 0, 0], [1, 0, 0]], "segment_duration_s": [1, 2]}, "'segment_duration_s' has 2 entries for 1 moves"),
    ({"points": [[0, 0, 0], [1, 0, 0]], "segment_duration_s": 1, "dwell_s": [1]}, "'dwell_s' has 1 values for 2 waypoints"),
    ({"points": [[0, 0, 0], [1, 0, 0]], "segment_duration_s": 1, "dwell_s": -1}, "'dwell_s' must be non-negative, got -1"),
    ({"points": [[0, 0, 0], [1, 0, 0]], "law": "linear", "segment_duration_s": 1}, "unknown motion law 'linear'"),
    ({"points": [[0, 0, 0], [1, 0, 0]], "segment_duration_s": 1, "duration_s": 3}, r"unknown key\(s\) \['duration_s'\]"),
])
def test_spec_errors_name_the_key(spec: dict, fragment: str) -> None:
    with pytest.raises(TrajectoryError, match=fragment):
        trajectory_from_spec({"type": "waypoints", **spec}, 3)


def test_duration_override_refused() -> None:
    spec = {"type": "waypoints", "points": POINTS, "segment_duration_s": 1.0}
    with pytest.raises(TrajectoryError, match="--duration / duration_s cannot change a waypoints trajectory"):
        trajectory_from_spec(spec, 3, duration_s=2.0)


def test_the_sidecar_schema_takes_waypoints_and_names_the_bad_key() -> None:
    # the strict schema check runs before the loader reads the trajectory: a valid waypoints
    # mapping must pass it, and a mistake in it must come out with its key path
    from pkm_dyn.description.safe_yaml import read_yaml
    from pkm_dyn.description.schema import check_sidecar
    from pkm_dyn.errors import DescriptionError

    from .conftest import TRIMULE_SPEC

    data = read_yaml(TRIMULE_SPEC).data
    good = {"type": "waypoints", "points": POINTS, "law": ["quintic", "s_curve", "trapezoidal"],
            "segment_duration_s": [0.8, None, None], "limits": LIMITS, "dwell_s": [0.1, 0.2, 0.3, 0.15], "samples": 301}
    check_sidecar({**data, "trajectory": good}, "my.yaml")
    for bad, message in (({"limits": {"speed": 1.0}}, "trajectory.limits: unknown key 'speed'"),
                         ({"law": ["quintic", "linear", "quintic"]}, "trajectory.law[1]: 'linear' is not one of"),
                         ({"segment_duration_s": [0.8, -1.0, None]}, "trajectory.segment_duration_s[1]: -1.0 is outside")):
        with pytest.raises(DescriptionError, match=re.escape("my.yaml: " + message)):
            check_sidecar({**data, "trajectory": {**good, **bad}}, "my.yaml")
