r"""Motion laws: the normalised progress s(tau) of a rest-to-rest move, 0 <= tau <= 1.

A move of duration T from x0 to x1 is ``x(t) = x0 + (x1 - x0) s(t / T)``. Every law here has
s(0) = 0, s(1) = 1 and ds/dtau = 0 at both ends (rest to rest), with analytic derivatives:

- ``cycloidal``: s = tau - sin(2 pi tau) / (2 pi) (the motion rule of docs/method.md; acceleration
  zero at both ends, jerk finite).
- ``quintic``: the 3-4-5 polynomial s = 10 tau^3 - 15 tau^4 + 6 tau^5 (velocity and acceleration
  zero at both ends, jerk finite).
- ``trapezoidal``: constant acceleration for a fraction r of the move, constant velocity, constant
  deceleration for r (r = 1/2: the triangular profile). Jerk is a Dirac impulse at the switches,
  so none is returned.
- ``s_curve``: the jerk-limited double-S (seven phases: jerk +J, 0, -J, cruise, -J, 0, +J), with
  accel fraction ``fa = T_a / T`` (jerk phases included) and jerk fraction ``fj = T_j / T``.

:class:`MotionLaw` is a law with its duration: given directly (cycloidal, quintic), or the
shortest one respecting limits on the progress rate (trapezoidal and s_curve always; cycloidal and
quintic optionally). The limits on the progress are those on the task coordinates divided by the
move's displacement (:mod:`.waypoints`), so a law never sees a unit.

Units: tau and s are dimensionless; time [s]; derivatives with respect to tau are dimensionless,
those with respect to time are per s, s^2, s^3.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import TrajectoryError

#: The law names a sidecar or the API may use.
LAW_NAMES = ("cycloidal", "quintic", "trapezoidal", "s_curve")
#: Laws whose duration is given (or follows from optional limits through their peak values).
DURATION_LAWS = ("cycloidal", "quintic")
#: Laws whose duration always follows from limits.
LIMIT_LAWS = ("trapezoidal", "s_curve")


@dataclass(frozen=True)
class Progress:
    """s and its first three derivatives, each an array like the times given.

    ``jerk`` is None where the law has no finite jerk (trapezoidal).
    """

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray | None


def _tau(tau: np.ndarray) -> np.ndarray:
    return np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)


def cycloidal(tau: np.ndarray) -> Progress:
    """s = tau - sin(2 pi tau)/(2 pi) and its tau-derivatives (ends: s' = s'' = 0, s''' = 4 pi^2)."""
    u = _tau(tau)
    w = 2.0 * np.pi
    return Progress(u - np.sin(w * u) / w, 1.0 - np.cos(w * u), w * np.sin(w * u), w**2 * np.cos(w * u))


def quintic(tau: np.ndarray) -> Progress:
    """The 3-4-5 polynomial s = 10 tau^3 - 15 tau^4 + 6 tau^5 and its tau-derivatives."""
    u = _tau(tau)
    return Progress(u**3 * (10.0 - 15.0 * u + 6.0 * u**2), 30.0 * u**2 * (1.0 - u) ** 2,
                    60.0 * u * (1.0 - u) * (1.0 - 2.0 * u), 60.0 - 360.0 * u + 360.0 * u**2)


def trapezoidal(tau: np.ndarray, accel_fraction: float) -> Progress:
    """Trapezoidal velocity: s'' = A on [0, r), 0 on [r, 1 - r], -A on (1 - r, 1], with
    r = ``accel_fraction`` in (0, 1/2], peak s' = V = 1/(1 - r) and A = V / r. No jerk (impulses)."""
    r = float(accel_fraction)
    if not 0.0 < r <= 0.5:
        raise TrajectoryError(f"trapezoidal accel_fraction must lie in (0, 0.5], got {accel_fraction!r}")
    u = _tau(tau)
    V = 1.0 / (1.0 - r)
    A = V / r
    rise, fall = u < r, u > 1.0 - r
    d = 1.0 - u
    s = np.where(rise, 0.5 * A * u**2, np.where(fall, 1.0 - 0.5 * A * d**2, 0.5 * A * r**2 + V * (u - r)))
    v = np.where(rise, A * u, np.where(fall, A * d, V))
    a = np.where(rise, A, np.where(fall, -A, 0.0))
    return Progress(s, v, a, None)


def s_curve_phases(accel_fraction: float, jerk_fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """The double-S in tau: seven phase durations (summing to 1) and their constant jerks.

    Peak s' V = 1/(1 - fa), peak s'' A = V/(fa - fj), jerk J = A/fj (dimensionless in tau).
    """
    fa, fj = float(accel_fraction), float(jerk_fraction)
    if not (0.0 < fj and 2.0 * fj <= fa * (1.0 + 1e-12) and fa <= 0.5 * (1.0 + 1e-12)):
        raise TrajectoryError(f"s_curve fractions need 0 < 2 jerk_fraction <= accel_fraction <= 0.5, got {fj!r}, {fa!r}")
    V = 1.0 / (1.0 - fa)
    A = V / (fa - fj)
    J = A / fj
    hold, cruise = max(fa - 2.0 * fj, 0.0), max(1.0 - 2.0 * fa, 0.0)
    durations = np.array([fj, hold, fj, cruise, fj, hold, fj])
    jerks = np.array([J, 0.0, -J, 0.0, -J, 0.0, J])
    return durations, jerks


def s_curve(tau: np.ndarray, accel_fraction: float, jerk_fraction: float) -> Progress:
    """The jerk-limited double-S (:func:`s_curve_phases`), integrated exactly phase by phase."""
    durations, jerks = s_curve_phases(accel_fraction, jerk_fraction)
    starts = np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    # state (s, s', s'') at each phase start: exact cubic integration of constant jerk
    state = np.zeros((7, 3))
    for k in range(6):
        s0, v0, a0 = state[k]
        d, j = durations[k], jerks[k]
        state[k + 1] = (s0 + v0 * d + a0 * d**2 / 2.0 + j * d**3 / 6.0, v0 + a0 * d + j * d**2 / 2.0, a0 + j * d)
    u = _tau(tau)
    # the double-S is point-symmetric about (1/2, 1/2): evaluate the second half as the mirrored
    # first, so that s(1) = 1 and s'(1) = 0 hold exactly
    late = u > 0.5
    w = np.where(late, 1.0 - u, u)
    k = np.clip(np.searchsorted(starts, w, side="right") - 1, 0, 6)
    d = w - starts[k]
    s0, v0, a0, j = state[k, 0], state[k, 1], state[k, 2], jerks[k]
    s = s0 + v0 * d + a0 * d**2 / 2.0 + j * d**3 / 6.0
    v = v0 + a0 * d + j * d**2 / 2.0
    a = a0 + j * d
    jerk = j + 0.0 * d
    return Progress(np.where(late, 1.0 - s, s), v, np.where(late, -a, a), jerk)


#: Peak |s'|, |s''|, |s'''| in tau of the laws without a shape parameter.
PEAKS = {
    "cycloidal": (2.0, 2.0 * math.pi, 4.0 * math.pi**2),
    "quintic": (15.0 / 8.0, 10.0 / math.sqrt(3.0), 60.0),
}


def trapezoidal_timing(velocity: float, acceleration: float) -> tuple[float, float]:
    """Shortest unit move under |s'| <= v [1/s], |s''| <= a [1/s^2]: (duration [s], accel fraction).

    Triangular when v^2 / a >= 1 (the cruise velocity is never reached)."""
    v, a = float(velocity), float(acceleration)
    if v * v >= a:
        ta = math.sqrt(1.0 / a)
        return 2.0 * ta, 0.5
    ta = v / a
    T = 1.0 / v + ta
    return T, ta / T


def s_curve_timing(velocity: float, acceleration: float, jerk: float) -> tuple[float, float, float]:
    """Shortest unit rest-to-rest double-S under |s'| <= v, |s''| <= a, |s'''| <= j (per s, s^2, s^3):
    (duration [s], accel fraction T_a / T, jerk fraction T_j / T).

    The standard construction for zero boundary velocity and acceleration: first with the cruise
    velocity reached, then, if the cruise phase came out negative, without it (a reached or not).
    """
    v, a, j = float(velocity), float(acceleration), float(jerk)
    if v * j >= a * a:
        tj, ta = a / j, a / j + v / a
    else:
        tj = math.sqrt(v / j)
        ta = 2.0 * tj
    tv = 1.0 / v - ta
    if tv < 0.0:
        tv = 0.0
        if 1.0 >= 2.0 * a**3 / j**2:
            tj = a / j
            ta = tj / 2.0 + math.sqrt((tj / 2.0) ** 2 + 1.0 / a)
        else:
            tj = (1.0 / (2.0 * j)) ** (1.0 / 3.0)
            ta = 2.0 * tj
    T = 2.0 * ta + tv
    return T, ta / T, tj / T


@dataclass(frozen=True)
class MotionLaw:
    """A motion law with its duration (and shape, for trapezoidal and s_curve).

    Build with :meth:`with_duration` or :meth:`within_limits`.
    """

    name: str
    duration_s: float
    accel_fraction: float | None = None
    jerk_fraction: float | None = None

    def __post_init__(self) -> None:
        if self.name not in LAW_NAMES:
            raise TrajectoryError(f"unknown motion law {self.name!r} (use one of {list(LAW_NAMES)})")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise TrajectoryError(f"a {self.name} move needs a positive duration, got {self.duration_s!r} s")

    @classmethod
    def with_duration(cls, name: str, duration_s: float) -> "MotionLaw":
        """A cycloidal or quintic move of the given duration [s]."""
        if name in LIMIT_LAWS:
            raise TrajectoryError(f"a {name} move takes its duration from velocity/acceleration limits, not a duration")
        return cls(name, float(duration_s))

    @classmethod
    def within_limits(cls, name: str, velocity: float | None = None, acceleration: float | None = None,
                      jerk: float | None = None) -> "MotionLaw":
        """The shortest unit move of law ``name`` within limits on the progress rate s' [1/s],
        s'' [1/s^2], s''' [1/s^3]. Trapezoidal needs velocity and acceleration, s_curve all three;
        cycloidal and quintic take any non-empty subset (duration: the largest of peak_k / limit_k
        raised to 1/k)."""
        limits = {"velocity": velocity, "acceleration": acceleration, "jerk": jerk}
        for key, value in limits.items():
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise TrajectoryError(f"the {key} limit must be positive, got {value!r}")
        needed = {"trapezoidal": ("velocity", "acceleration"), "s_curve": ("velocity", "acceleration", "jerk")}.get(name, ())
        missing = [k for k in needed if limits[k] is None]
        if missing:
            raise TrajectoryError(f"a {name} move needs {' and '.join(needed)} limits (missing: {', '.join(missing)})")
        if name == "trapezoidal":
            T, r = trapezoidal_timing(velocity, acceleration)
            return cls(name, T, accel_fraction=r)
        if name == "s_curve":
            T, fa, fj = s_curve_timing(velocity, acceleration, jerk)
            return cls(name, T, accel_fraction=fa, jerk_fraction=fj)
        if name not in PEAKS:
            raise TrajectoryError(f"unknown motion law {name!r} (use one of {list(LAW_NAMES)})")
        given = [(PEAKS[name][k] / lim) ** (1.0 / (k + 1)) for k, lim in enumerate((velocity, acceleration, jerk)) if lim is not None]
        if not given:
            raise TrajectoryError(f"a {name} move needs a duration or at least one limit")
        return cls(name, max(given))

    def progress_tau(self, tau: np.ndarray) -> Progress:
        """s(tau) and its derivatives with respect to tau (dimensionless)."""
        if self.name == "cycloidal":
            return cycloidal(tau)
        if self.name == "quintic":
            return quintic(tau)
        if self.name == "trapezoidal":
            return trapezoidal(tau, self.accel_fraction)
        return s_curve(tau, self.accel_fraction, self.jerk_fraction)

    def progress(self, time_s: np.ndarray) -> Progress:
        """s(t) and its time derivatives [1, 1/s, 1/s^2, 1/s^3] for 0 <= t <= T (clipped outside)."""
        T = self.duration_s
        p = self.progress_tau(np.asarray(time_s, dtype=float) / T)
        return Progress(p.position, p.velocity / T, p.acceleration / T**2, None if p.jerk is None else p.jerk / T**3)

    def describe(self) -> str:
        if self.name == "trapezoidal":
            return f"trapezoidal (accelerating {self.accel_fraction:.3g} of {self.duration_s:.6g} s)"
        if self.name == "s_curve":
            return f"s_curve (accel {self.accel_fraction:.3g}, jerk {self.jerk_fraction:.3g} of {self.duration_s:.6g} s)"
        return f"{self.name} over {self.duration_s:.6g} s"
