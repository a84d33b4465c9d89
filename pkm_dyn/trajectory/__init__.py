"""Task trajectories: task coordinates x(t) [m or rad] with velocity and acceleration.

- :mod:`.samples`: :class:`TaskSamples` (what both solvers take) and the :class:`TaskTrajectory`
  protocol (a ``duration_s`` and an ``evaluate(time_s)`` method; implement it to supply your own);
- :mod:`.laws`: rest-to-rest motion laws (cycloidal, quintic, trapezoidal, s_curve);
- :mod:`.lissajous`: the paper's Eq. (11) circle and the Lissajous path;
- :mod:`.waypoints`: straight moves between task-space points with dwells;
- :mod:`.from_file`: CSV / NPZ data, derivatives from a quintic spline where only positions are given;
- :mod:`.spec`: the sidecar ``trajectory:`` mapping, and functions returning samples from a
  path, arrays or a waypoint spec.
"""
from .from_file import FileTrajectory, read_csv, read_npz, read_trajectory_file, trajectory_from_arrays
from .laws import LAW_NAMES, MotionLaw, Progress, cycloidal, quintic, s_curve, trapezoidal
from .lissajous import CycloidalLissajous, circle, cycloidal_phase
from .samples import DEFAULT_SAMPLES, TaskSamples, TaskTrajectory, sample_times, sample_trajectory
from .spec import (TRAJECTORY_KEYS, description_samples, description_trajectory, read_trajectory, sample,
                   samples_from_arrays, samples_from_spec, trajectory_from_spec, waypoint_samples)
from .waypoints import Waypoints, waypoints

__all__ = [
    "TaskSamples", "TaskTrajectory", "DEFAULT_SAMPLES", "sample_times", "sample_trajectory", "sample",
    "MotionLaw", "Progress", "LAW_NAMES", "cycloidal", "quintic", "trapezoidal", "s_curve",
    "CycloidalLissajous", "circle", "cycloidal_phase",
    "Waypoints", "waypoints", "waypoint_samples",
    "FileTrajectory", "read_csv", "read_npz", "read_trajectory_file", "trajectory_from_arrays",
    "TRAJECTORY_KEYS", "trajectory_from_spec", "samples_from_spec", "samples_from_arrays", "read_trajectory",
    "description_trajectory", "description_samples",
]
