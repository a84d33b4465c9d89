r"""Waypoint trajectories: straight rest-to-rest moves between task-space points, with dwells.

Between waypoints p_i and p_{i+1} (f-vectors of task coordinates, [m] or [rad] each) the task
coordinates follow ``x(t) = p_i + (p_{i+1} - p_i) s((t - t_i) / T_i)`` with s a motion law of
:mod:`.laws`; the mechanism stops at every waypoint (velocity and acceleration of cycloidal,
quintic and s_curve moves are zero there; trapezoidal moves stop with a jump of acceleration).

Each move has a duration T_i (cycloidal, quintic) or takes the shortest one within per-coordinate
limits |x_k'| <= v_k, |x_k''| <= a_k, |x_k'''| <= j_k (always for trapezoidal and s_curve). A
straight move scales the progress by the displacement, so the progress limits are
``min_k v_k / |Delta_k|`` (and likewise for a, j) over the coordinates that move: the coordinate
that binds reaches its limit, the others stay below theirs.

Dwell: the mechanism rests at waypoint i for ``dwell_s[i]`` before the move that leaves it (the
last entry: at the end). A single number is the dwell at every interior waypoint.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import TrajectoryError
from .laws import LAW_NAMES, LIMIT_LAWS, MotionLaw
from .samples import TaskSamples

LIMIT_KEYS = ("velocity", "acceleration", "jerk")


@dataclass(frozen=True)
class Waypoints:
    """Rest-to-rest moves through ``points`` (n, f), move i with ``laws[i]``, dwells ``dwell_s`` (n,) [s]."""

    points: np.ndarray
    laws: tuple[MotionLaw, ...]
    dwell_s: np.ndarray

    def __post_init__(self) -> None:
        points = np.array(self.points, dtype=float)
        if points.ndim != 2 or points.shape[0] < 2 or not np.all(np.isfinite(points)):
            raise TrajectoryError(f"waypoints: points must be at least two lists of f finite numbers, got shape {points.shape}")
        dwell = np.array(self.dwell_s, dtype=float)
        if dwell.shape != (points.shape[0],) or not np.all(np.isfinite(dwell)) or np.any(dwell < 0.0):
            raise TrajectoryError(f"waypoints: dwell_s must be {points.shape[0]} non-negative numbers, got {self.dwell_s!r}")
        if len(self.laws) != points.shape[0] - 1:
            raise TrajectoryError(f"waypoints: {len(self.laws)} motion laws for {points.shape[0] - 1} moves")
        for value in (points, dwell):
            value.setflags(write=False)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "dwell_s", dwell)
        object.__setattr__(self, "laws", tuple(self.laws))

    @property
    def dimension(self) -> int:
        return int(self.points.shape[1])

    @property
    def move_starts_s(self) -> np.ndarray:
        """Start time of each move [s]: every earlier dwell and move, plus this waypoint's dwell."""
        durations = np.array([law.duration_s for law in self.laws])
        return np.cumsum(self.dwell_s[:-1]) + np.concatenate([[0.0], np.cumsum(durations[:-1])])

    @property
    def duration_s(self) -> float:
        return float(self.dwell_s.sum() + sum(law.duration_s for law in self.laws))

    def describe(self) -> str:
        moves = "; ".join(law.describe() for law in self.laws)
        return (f"waypoints: {self.points.shape[0]} points, {len(self.laws)} rest-to-rest moves ({moves}), "
                f"dwell {[float(f'{d:.6g}') for d in self.dwell_s]} s, {self.duration_s:.6g} s in all")

    def evaluate(self, time_s: np.ndarray) -> TaskSamples:
        t = np.atleast_1d(np.asarray(time_s, dtype=float))
        T = self.duration_s
        if np.any(t < -1e-12 * T) or np.any(t > T * (1.0 + 1e-12)):
            raise TrajectoryError(f"times must lie in [0, {T:.6g}] s")
        starts = self.move_starts_s
        move = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.laws) - 1)
        n, f = t.shape[0], self.dimension
        position, velocity, acceleration = np.empty((n, f)), np.zeros((n, f)), np.zeros((n, f))
        for i, law in enumerate(self.laws):
            here = move == i
            if not np.any(here):
                continue
            local = t[here] - starts[i]
            p = law.progress(local)
            moving = ((local >= 0.0) & (local <= law.duration_s))[:, None]  # in a dwell: at rest
            delta = self.points[i + 1] - self.points[i]
            position[here] = self.points[i] + np.outer(p.position, delta)
            velocity[here] = np.where(moving, np.outer(p.velocity, delta), 0.0)
            acceleration[here] = np.where(moving, np.outer(p.acceleration, delta), 0.0)
        return TaskSamples(time_s=t, position=position, velocity=velocity, acceleration=acceleration,
                           description=self.describe())


def _per_coordinate(value: Any, f: int, key: str) -> np.ndarray:
    array = np.array(value, dtype=float) if not isinstance(value, (bool, str)) else np.array(np.nan)
    if array.ndim == 0:
        array = np.full(f, float(array))
    if array.shape != (f,) or not np.all(np.isfinite(array)) or np.any(array <= 0.0):
        raise TrajectoryError(f"'{key}' must be a positive number or {f} positive numbers (one per task coordinate), got {value!r}")
    return array


def _per_move(value: Any, moves: int, key: str) -> list:
    if isinstance(value, (list, tuple)):
        if len(value) != moves:
            raise TrajectoryError(f"'{key}' has {len(value)} entries for {moves} moves")
        return list(value)
    return [value] * moves


def waypoints(points: Sequence[Sequence[float]] | np.ndarray, law: str | Sequence[str] = "quintic",
              segment_duration_s: float | Sequence[float | None] | None = None,
              limits: Mapping[str, Any] | None = None, dwell_s: float | Sequence[float] = 0.0) -> Waypoints:
    """Build a :class:`Waypoints` trajectory.

    Args:
        points: n >= 2 waypoints, each f task coordinates [m or rad].
        law: one motion law for every move, or one per move (``cycloidal``, ``quintic``,
            ``trapezoidal``, ``s_curve``).
        segment_duration_s: each move's duration [s] (one number for all, or one per move; ``None``
            entries take the shortest duration within ``limits``). Not for trapezoidal or s_curve.
        limits: ``{velocity, acceleration, jerk}``, each one number or f numbers (per task
            coordinate, [unit/s], [unit/s^2], [unit/s^3]); trapezoidal needs velocity and
            acceleration, s_curve all three.
        dwell_s: rest at each waypoint [s]: n numbers (first and last included), or one number
            for every interior waypoint.
    """
    try:
        array = np.array(points, dtype=float)
    except (TypeError, ValueError) as err:
        raise TrajectoryError("'points' must be a list of waypoints, each a list of numbers") from err
    if array.ndim != 2 or array.shape[0] < 2:
        raise TrajectoryError(f"'points' must hold at least two waypoints of equal length, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        row = int(np.argwhere(~np.isfinite(array))[0, 0])
        raise TrajectoryError(f"'points[{row}]' holds a value that is not finite")
    n, f = array.shape
    moves = n - 1
    names = _per_move(law, moves, "law")
    durations = _per_move(segment_duration_s, moves, "segment_duration_s")
    limit_vectors: dict[str, np.ndarray] = {}
    if limits is not None:
        if not isinstance(limits, Mapping):
            raise TrajectoryError(f"'limits' must be a mapping with keys {list(LIMIT_KEYS)}, got {limits!r}")
        unknown = sorted(set(limits) - set(LIMIT_KEYS))
        if unknown:
            raise TrajectoryError(f"unknown key(s) {unknown} in 'limits' (use {list(LIMIT_KEYS)})")
        limit_vectors = {k: _per_coordinate(v, f, f"limits.{k}") for k, v in limits.items() if v is not None}
    laws = []
    for i, (name, duration) in enumerate(zip(names, durations)):
        where = f"move {i} (points[{i}] to points[{i + 1}])"
        if name not in LAW_NAMES:
            raise TrajectoryError(f"{where}: unknown motion law {name!r} (use one of {list(LAW_NAMES)})")
        if duration is not None:
            if name in LIMIT_LAWS:
                raise TrajectoryError(f"{where}: a {name} move takes its duration from 'limits'; give it no segment_duration_s")
            if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not duration > 0.0 or not np.isfinite(duration):
                raise TrajectoryError(f"{where}: segment_duration_s must be a positive number, got {duration!r}")
            laws.append(MotionLaw.with_duration(name, float(duration)))
            continue
        if not limit_vectors:
            raise TrajectoryError(f"{where}: give segment_duration_s or limits")
        delta = np.abs(array[i + 1] - array[i])
        moving = delta > 0.0
        if not np.any(moving):
            raise TrajectoryError(f"{where}: the two waypoints coincide, so limits give no duration (use dwell_s to rest)")
        progress = {k: float(np.min(v[moving] / delta[moving])) for k, v in limit_vectors.items()}
        try:
            laws.append(MotionLaw.within_limits(name, **progress))
        except TrajectoryError as err:
            raise TrajectoryError(f"{where}: {err}") from err
    if isinstance(dwell_s, (list, tuple, np.ndarray)):
        dwell = np.array(dwell_s, dtype=float)
        if dwell.shape != (n,):
            raise TrajectoryError(f"'dwell_s' has {dwell.size} values for {n} waypoints (or give one number for the interior ones)")
    elif isinstance(dwell_s, (int, float)) and not isinstance(dwell_s, bool):
        if not (np.isfinite(dwell_s) and dwell_s >= 0.0):
            raise TrajectoryError(f"'dwell_s' must be non-negative, got {dwell_s!r}")
        dwell = np.zeros(n)
        dwell[1:-1] = float(dwell_s)
    else:
        raise TrajectoryError(f"'dwell_s' must be a number or {n} numbers, got {dwell_s!r}")
    if not np.all(np.isfinite(dwell)) or np.any(dwell < 0.0):
        raise TrajectoryError(f"'dwell_s' must be non-negative, got {dwell_s!r}")
    return Waypoints(points=array, laws=tuple(laws), dwell_s=dwell)


WAYPOINT_KEYS = {"type", "points", "law", "segment_duration_s", "limits", "dwell_s", "samples"}


def waypoints_from_spec(spec: Mapping[str, Any], dimension: int) -> Waypoints:
    """A sidecar ``trajectory: {type: waypoints, ...}`` mapping (keys as :func:`waypoints`)."""
    if "points" not in spec:
        raise TrajectoryError("a waypoints trajectory needs 'points'")
    raw = spec["points"]
    if not isinstance(raw, (list, tuple)) or not all(isinstance(p, (list, tuple)) for p in raw):
        raise TrajectoryError("'points' must be a list of waypoints, each a list of numbers")
    for i, point in enumerate(raw):
        if len(point) != dimension:
            raise TrajectoryError(f"'points[{i}]' has {len(point)} values for {dimension} task coordinates")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in point):
            raise TrajectoryError(f"'points[{i}]' must be numbers, got {point!r}")
    return waypoints(raw, law=spec.get("law", "quintic"), segment_duration_s=spec.get("segment_duration_s"),
                     limits=spec.get("limits"), dwell_s=spec.get("dwell_s", 0.0))
