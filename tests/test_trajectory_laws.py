"""Motion laws: analytic derivatives against central differences, rest-to-rest ends, limits kept
and reached, hand-derived durations; the cycloidal circle unchanged by the law option."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pkm_dyn.errors import TrajectoryError
from pkm_dyn.trajectory import CycloidalLissajous, MotionLaw, circle, cycloidal_phase, trajectory_from_spec
from pkm_dyn.trajectory.laws import PEAKS, cycloidal, quintic, s_curve, s_curve_phases, trapezoidal

LAWS = {
    "cycloidal": cycloidal,
    "quintic": quintic,
    "trapezoidal": lambda u: trapezoidal(u, 0.3),
    "triangular": lambda u: trapezoidal(u, 0.5),
    "s_curve": lambda u: s_curve(u, 0.35, 0.1),
    "s_curve_no_hold": lambda u: s_curve(u, 0.3, 0.15),
    "s_curve_no_cruise": lambda u: s_curve(u, 0.5, 0.1),
}
SWITCHES = {
    "trapezoidal": [0.3, 0.7], "triangular": [0.5],
    "s_curve": np.cumsum(s_curve_phases(0.35, 0.1)[0])[:-1],
    "s_curve_no_hold": np.cumsum(s_curve_phases(0.3, 0.15)[0])[:-1],
    "s_curve_no_cruise": np.cumsum(s_curve_phases(0.5, 0.1)[0])[:-1],
}
H = 1e-5


def _away_from_switches(name: str) -> np.ndarray:
    u = np.linspace(2 * H, 1 - 2 * H, 401)
    for switch in SWITCHES.get(name, []):
        u = u[np.abs(u - switch) > 2 * H]
    return u


@pytest.mark.parametrize("name", LAWS)
def test_tau_derivatives_equal_central_differences(name: str) -> None:
    law = LAWS[name]
    u = _away_from_switches(name)
    mid, plus, minus = law(u), law(u + H), law(u - H)
    # central differences err by h^2/6 max|next derivative| (cycloidal, the roughest smooth law:
    # 4 pi^2, 8 pi^3, 16 pi^4 -> 7e-10, 4e-9, 3e-8; the piecewise laws are exact polynomials
    # of degree <= 3 between switches, error round-off only) plus round-off eps |f| / h ~ 2e-11 |f|
    np.testing.assert_allclose((plus.position - minus.position) / (2 * H), mid.velocity, atol=1e-8)
    np.testing.assert_allclose((plus.velocity - minus.velocity) / (2 * H), mid.acceleration, atol=1e-7 * max(1, np.abs(mid.acceleration).max()))
    if mid.jerk is not None:
        np.testing.assert_allclose((plus.acceleration - minus.acceleration) / (2 * H), mid.jerk,
                                   atol=1e-6 * max(1, np.abs(mid.jerk).max()))


@pytest.mark.parametrize("name", LAWS)
def test_rest_to_rest_and_monotone(name: str) -> None:
    p = LAWS[name](np.array([0.0, 1.0]))
    np.testing.assert_allclose(p.position, [0.0, 1.0], atol=1e-15)  # exact ends
    np.testing.assert_allclose(p.velocity, 0.0, atol=1e-12)
    if not name.startswith(("trapezoidal", "triangular")):
        np.testing.assert_allclose(p.acceleration, 0.0, atol=1e-9)  # smooth start and stop
    u = np.linspace(0, 1, 2001)
    q = LAWS[name](u)
    assert np.all(q.velocity >= -1e-12) and np.all(np.diff(q.position) >= -1e-15)  # never backwards
    # the progress is continuous (no jump between the pieces): steps bounded by max s' du; 1e-6:
    # the grid's max misses the true peak by ~(du)^2 relative = 2.5e-7
    assert np.max(np.abs(np.diff(q.position))) <= np.abs(q.velocity).max() * (u[1] - u[0]) * (1 + 1e-6)
    assert np.max(np.abs(np.diff(q.velocity))) <= np.abs(q.acceleration).max() * (u[1] - u[0]) * (1 + 1e-6)


def test_peak_values_used_for_limits() -> None:
    u = np.linspace(0, 1, 200001)
    for name, law in (("cycloidal", cycloidal), ("quintic", quintic)):
        p = law(u)
        # a 2e5-point grid finds a smooth maximum to (du)^2 relative ~ 1e-10
        np.testing.assert_allclose([np.abs(p.velocity).max(), np.abs(p.acceleration).max(), np.abs(p.jerk).max()],
                                   PEAKS[name], rtol=1e-9)


LIMIT_CASES = [  # (velocity, acceleration, jerk) on the unit progress [1/s, 1/s^2, 1/s^3]
    (1.0, 2.0, 10.0),   # all reached
    (0.5, 2.0, 100.0),  # v reached, a reached
    (5.0, 2.0, 3.0),    # jerk binds: neither v nor a reached
    (5.0, 50.0, 10.0),  # short move, a not reached
    (0.1, 100.0, 100.0),
    (2.0, 1.0, 1.0),    # v j = 2 >= a^2 = 1 but no cruise
    (5.0, 2.0, 100.0),  # no cruise, a reached
]


@pytest.mark.parametrize("limits", LIMIT_CASES)
def test_s_curve_within_limits_and_time_optimal(limits: tuple[float, float, float]) -> None:
    law = MotionLaw.within_limits("s_curve", *limits)
    t = np.linspace(0, law.duration_s, 40001)
    p = law.progress(t)
    peaks = np.array([np.abs(p.velocity).max(), np.abs(p.acceleration).max(), np.abs(p.jerk).max()])
    assert np.all(peaks <= np.array(limits) * (1 + 1e-9)), (peaks, limits)  # 1e-9: round-off of the phase integration
    # shortest: the double-S construction makes a limit bind in each phase type it has; jerk always
    # binds (every double-S has jerk phases), and velocity or acceleration is reached or the other
    # phase vanished
    assert peaks[2] == pytest.approx(limits[2], rel=1e-9)
    assert p.position[-1] == pytest.approx(1.0, abs=1e-15)


def test_s_curve_hand_derived_duration() -> None:
    # v = 1, a = 2, j = 10: T_j = a/j = 0.2 s, T_a = T_j + v/a = 0.7 s, T_v = 1/v - T_a = 0.3 s,
    # T = 2 T_a + T_v = 1.7 s
    law = MotionLaw.within_limits("s_curve", 1.0, 2.0, 10.0)
    assert law.duration_s == pytest.approx(1.7, rel=1e-14)
    assert law.accel_fraction == pytest.approx(0.7 / 1.7) and law.jerk_fraction == pytest.approx(0.2 / 1.7)
    # v = 5, a = 2, j = 100: no cruise; a reached: v_lim = a (T_a - T_j) and 1 = v_lim T_a give
    # T_a^2 - T_j T_a - 1/a = 0, T_j = a/j = 0.02 s, T = 2 T_a
    law = MotionLaw.within_limits("s_curve", 5.0, 2.0, 100.0)
    ta = 0.01 + math.sqrt(0.01**2 + 0.5)
    assert law.duration_s == pytest.approx(2 * ta, rel=1e-14) and law.jerk_fraction == pytest.approx(0.02 / (2 * ta))
    # v = 5, a = 50, j = 10: neither v nor a reached: 1 = 2 j T_j^3, T = 4 T_j
    law = MotionLaw.within_limits("s_curve", 5.0, 50.0, 10.0)
    assert law.duration_s == pytest.approx(4 * (1 / 20) ** (1 / 3), rel=1e-14)


@pytest.mark.parametrize("v, a, T", [(1.0, 2.0, 1.5), (5.0, 2.0, 2.0 / math.sqrt(2.0))])
def test_trapezoidal_hand_derived_and_limits(v: float, a: float, T: float) -> None:
    # v = 1, a = 2: 0.5 s accelerating over 0.25, 0.5 s cruising over 0.5, 0.5 s braking: T = 1.5 s;
    # v = 5, a = 2: never cruises (v^2/a > 1): triangular, T = 2 sqrt(1/a)
    law = MotionLaw.within_limits("trapezoidal", v, a)
    assert law.duration_s == pytest.approx(T, rel=1e-14)
    p = law.progress(np.linspace(0, law.duration_s, 20001))
    assert np.abs(p.acceleration).max() == pytest.approx(a, rel=1e-12)
    assert np.abs(p.velocity).max() <= v * (1 + 1e-12)
    assert p.jerk is None


@pytest.mark.parametrize("name", ["cycloidal", "quintic"])
def test_duration_laws_within_limits(name: str) -> None:
    law = MotionLaw.within_limits(name, velocity=2.0, acceleration=3.0)
    p = law.progress(np.linspace(0, law.duration_s, 20001))
    vmax, amax = np.abs(p.velocity).max(), np.abs(p.acceleration).max()
    assert vmax <= 2.0 * (1 + 1e-9) and amax <= 3.0 * (1 + 1e-9)
    assert max(vmax / 2.0, amax / 3.0) == pytest.approx(1.0, rel=1e-6)  # the binding limit is reached


def test_time_derivatives_scale_with_duration() -> None:
    law = MotionLaw.with_duration("quintic", 0.8)
    t = np.linspace(0.01, 0.79, 50)
    h = 1e-6
    mid, plus, minus = law.progress(t), law.progress(t + h), law.progress(t - h)
    # quintic in time: s''' <= 60/T^3 ~ 117 /s^3, s'''' <= 360/T^4 ~ 880: h^2/6 x 880 ~ 1.5e-10
    np.testing.assert_allclose((plus.position - minus.position) / (2 * h), mid.velocity, atol=1e-8)
    np.testing.assert_allclose((plus.velocity - minus.velocity) / (2 * h), mid.acceleration, atol=1e-7)
    np.testing.assert_allclose((plus.acceleration - minus.acceleration) / (2 * h), mid.jerk, atol=1e-5)


def test_cycloidal_law_is_the_cycloidal_phase() -> None:
    t = np.linspace(0, 2.0, 101)
    psi, dpsi, ddpsi = cycloidal_phase(t, 2.0)
    p = MotionLaw.with_duration("cycloidal", 2.0).progress(t)
    # the same formula written as 2 pi s(t/T): equal to a few ulps of 2 pi
    np.testing.assert_allclose(2 * np.pi * p.position, psi, atol=1e-14)
    np.testing.assert_allclose(2 * np.pi * p.velocity, dpsi, atol=1e-14)
    np.testing.assert_allclose(2 * np.pi * p.acceleration, ddpsi, atol=1e-13)


def test_default_circle_numbers_unchanged() -> None:
    # the circle's formula before motion laws existed, written out: the default must equal it bit for bit
    t = np.linspace(0, 2.0, 1001)
    w = 2 * np.pi / 2.0
    psi, dpsi, ddpsi = w * t - np.sin(w * t), w * (1 - np.cos(w * t)), w**2 * np.sin(w * t)
    r, c = 0.45, np.array([0.0, -0.145, 0.75])
    spec = {"type": "circle", "center": c.tolist(), "radius_m": r, "duration_s": 2.0}
    for trajectory in (trajectory_from_spec(spec, 3), trajectory_from_spec({**spec, "law": "cycloidal"}, 3)):
        s = trajectory.evaluate(t)
        angle_x, angle_y = psi + np.pi, psi + np.pi / 2
        np.testing.assert_array_equal(s.position[:, 0], c[0] + r * np.sin(angle_x))
        np.testing.assert_array_equal(s.position[:, 1], c[1] + r * np.sin(angle_y))
        np.testing.assert_array_equal(s.velocity[:, 0], r * np.cos(angle_x) * dpsi)
        np.testing.assert_array_equal(s.acceleration[:, 1], r * (np.cos(angle_y) * ddpsi - np.sin(angle_y) * dpsi**2))


def test_quintic_circle() -> None:
    traj = circle([0.0, -0.145, 0.75], 0.45, 2.0, law="quintic")
    h = 1e-5
    t = np.linspace(h, 2.0 - h, 97)
    mid, plus, minus = traj.evaluate(t), traj.evaluate(t + h), traj.evaluate(t - h)
    # as for the cycloidal circle: O(h^2 x''') ~ 1e-10 and round-off eps/h ~ 1e-11
    np.testing.assert_allclose((plus.position - minus.position) / (2 * h), mid.velocity, atol=1e-7)
    np.testing.assert_allclose((plus.velocity - minus.velocity) / (2 * h), mid.acceleration, atol=1e-6)
    ends = traj.evaluate(np.array([0.0, 1.0, 2.0]))
    np.testing.assert_allclose(ends.position[2], ends.position[0], atol=1e-12)  # a full turn
    np.testing.assert_allclose(ends.velocity[[0, 2]], 0.0, atol=1e-15)  # at rest
    np.testing.assert_allclose(ends.position[1], [0.0, -0.145 - 0.45, 0.75], atol=1e-12)  # half way at half time
    assert "(quintic rest-to-rest psi(t))" in ends.description


def test_law_errors_are_clear() -> None:
    with pytest.raises(TrajectoryError, match="a circle trajectory takes law cycloidal or quintic, got 'trapezoidal'"):
        trajectory_from_spec({"type": "circle", "center": [0, 0, 0], "radius_m": 0.1, "law": "trapezoidal"}, 3)
    with pytest.raises(TrajectoryError, match="a lissajous trajectory takes law"):
        CycloidalLissajous([0], [1], [1], [0], 1.0, law="jerky")
    with pytest.raises(TrajectoryError, match="a s_curve move needs velocity and acceleration and jerk limits .missing: jerk"):
        MotionLaw.within_limits("s_curve", 1.0, 1.0)
    with pytest.raises(TrajectoryError, match="takes its duration from velocity/acceleration limits"):
        MotionLaw.with_duration("trapezoidal", 1.0)
    with pytest.raises(TrajectoryError, match="the acceleration limit must be positive"):
        MotionLaw.within_limits("quintic", 1.0, -2.0)
