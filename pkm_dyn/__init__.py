"""pkm-dyn: dynamics of lower-mobility parallel manipulators by screw theory and virtual work
(*Dynamic Modelling of Lower Mobility Parallel Manipulators*, see ``docs/method.md``),
cross-checked against a Pinocchio closed-loop model.

The public API (the README's "Python API" section shows each in use):

- descriptions: :func:`load_description` (a sidecar or URDF path, or a shipped name such as
  ``"trimule"``), :func:`shipped_descriptions`, :func:`copy_description`, :class:`Description`;
- trajectories: :class:`TaskSamples` (any motion, from your own arrays), :func:`description_samples`
  (the sidecar's), :func:`circle`, :class:`CycloidalLissajous`, :func:`sample_trajectory`;
  from data: :func:`read_trajectory` (a CSV, NPZ or YAML file), :func:`samples_from_arrays`
  (positions, derivatives from a spline), :func:`waypoint_samples` (moves between task-space
  points under a motion law), :class:`MotionLaw` (README, "Trajectories");
- the two solvers: :mod:`pkm_dyn.screw` (``screw.solve``, pure numpy) and
  :mod:`pkm_dyn.pinocchio_model` (``pinocchio_model.solve``), each returning a result whose
  ``.forces`` is a :class:`ForceSeries` (F_a, F_c);
- the cross-check: :func:`validate` (both solvers on any TaskSamples, compared channel by channel)
  returning a :class:`ValidationRun`, and :func:`write_report`;
- errors: :class:`PkmDynError` and its subclasses.

Importing ``pkm_dyn`` imports neither pinocchio nor matplotlib: they load on first use of
``pinocchio_model``, :func:`validate` or :func:`write_report`.
"""
from __future__ import annotations

import importlib
from importlib import metadata
from typing import Any

from .description import Description, load_description
from .description.catalog import copy_description, shipped_descriptions
from .errors import DescriptionError, KinematicsError, PkmDynError, SingularityError, TrajectoryError, WorkspaceError
from .results import ForceSeries
from .trajectory import (CycloidalLissajous, MotionLaw, TaskSamples, circle, description_samples, read_trajectory,
                         sample_trajectory, samples_from_arrays, waypoint_samples)

try:
    __version__ = metadata.version("pkm-dyn")
except metadata.PackageNotFoundError:  # a checkout on sys.path, not installed
    __version__ = "0+unknown"

#: name -> (module, attribute or None for the module itself), imported on first access
_LAZY = {
    "screw": ("pkm_dyn.screw", None),
    "pinocchio_model": ("pkm_dyn.pinocchio_model", None),
    "validate": ("pkm_dyn.harness.harness", "validate"),
    "ValidationRun": ("pkm_dyn.harness.harness", "ValidationRun"),
    "EXACT_THRESHOLD_REL": ("pkm_dyn.harness.harness", "EXACT_THRESHOLD_REL"),
    "PAPER_THRESHOLD_REL": ("pkm_dyn.harness.harness", "PAPER_THRESHOLD_REL"),
    "write_report": ("pkm_dyn.harness.report", "write_report"),
}

__all__ = [
    "Description", "load_description", "shipped_descriptions", "copy_description",
    "TaskSamples", "description_samples", "circle", "CycloidalLissajous", "sample_trajectory",
    "read_trajectory", "samples_from_arrays", "waypoint_samples", "MotionLaw",
    "screw", "pinocchio_model", "ForceSeries",
    "validate", "ValidationRun", "write_report", "EXACT_THRESHOLD_REL", "PAPER_THRESHOLD_REL",
    "PkmDynError", "DescriptionError", "TrajectoryError", "KinematicsError", "WorkspaceError", "SingularityError",
    "__version__",
]


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module 'pkm_dyn' has no attribute {name!r}")
    module_name, attribute = _LAZY[name]
    module = importlib.import_module(module_name)
    value = module if attribute is None else getattr(module, attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
