"""Study files: what a design sweep varies, read and checked in one place.

A study (YAML) names a description and varies two things; every combination is one *case*:

- ``parameters`` (optional): a list of values put into the description by a path, each
  ``{name, urdf: PATH | sidecar: PATH, values: [...] | scale: [...]}``. ``values`` are set as
  given (SI units of the field), ``scale`` multiplies the description's own value. A URDF path
  is dotted elements with optional ``[attribute=value]`` selectors, ending in an attribute or
  an element whose ``value`` attribute is meant, with ``[i]`` picking one entry of a vector
  attribute: ``link[name=platform].inertial.mass``, ``link[name=platform].inertial.inertia.izz``,
  ``joint[name=L1_U1].origin.xyz[0]`` (a pivot: the joint's origin in its parent link [m]). A
  sidecar path is dotted keys with ``[i]`` list indices: ``gravity_m_s2[2]``,
  ``payload.mass_kg``. Changing a joint origin changes the geometry: the case's home is then
  re-assembled (:func:`pkm_dyn.pinocchio_model.assemble.assemble_home`).
- ``trajectories``: a family of motions, one from each point of a grid of start points:
  ``grid: {center: [f task coordinates], axes: [a, b], ranges: [{start, stop, count}, {...}]}``
  (the two task coordinates ``a`` and ``b`` step over the ranges, the others stay at
  ``center``), and ``motion: {type: circle | move, law: cycloidal | quintic, speed_m_s,
  acceleration_m_s2, radius_m (circle) | displacement_m (move, f values)}`` (law also
  ``trapezoidal`` or ``s_curve``, the latter with ``jerk_m_s3``; see
  :mod:`pkm_dyn.sweep.families`).

Optional ``name``, ``level`` (``exact`` default, or ``paper``), ``samples`` per case (default
101) and ``threshold`` (the cross-check's pass bound, default the level's). Relative description
paths are taken from the study file's folder; a shipped description's name works too.

Validation: the schema ``study.schema.json`` (shipped beside this module) and then the checks a
schema cannot make (a path that does not resolve in the description, a grid of the wrong size);
every fault is one line naming the file and the key path.
"""
from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np

from pkm_dyn.description.safe_yaml import read_yaml
from pkm_dyn.errors import DescriptionError, PkmDynError

#: Samples per case when the study does not say.
DEFAULT_SAMPLES = 101


class StudyError(DescriptionError):
    """A study file is malformed; the message names the file and the key path."""


@dataclass(frozen=True)
class Parameter:
    """One varied value: ``kind`` ``urdf`` or ``sidecar``, its ``path``, and either absolute
    ``values`` or ``scale`` factors of the description's own value (``relative`` True)."""

    name: str
    kind: str
    path: str
    values: tuple[float, ...]
    relative: bool


@dataclass(frozen=True)
class Motion:
    """The motion run from each start point (:mod:`pkm_dyn.sweep.families`)."""

    type: str
    law: str
    speed_m_s: float
    acceleration_m_s2: float
    radius_m: float | None = None
    displacement_m: tuple[float, ...] | None = None
    jerk_m_s3: float | None = None


@dataclass(frozen=True)
class Grid:
    """Start points: ``center`` (f task coordinates) with ``axes`` (two indices) stepped over
    ``ticks`` (the two axes' coordinate values)."""

    center: tuple[float, ...]
    axes: tuple[int, int]
    ticks: tuple[tuple[float, ...], tuple[float, ...]]

    def points(self) -> list[tuple[tuple[int, int], tuple[float, ...]]]:
        """((i, j), start point) for every grid point, row-major over (axis a, axis b)."""
        out = []
        for (i, u), (j, v) in itertools.product(enumerate(self.ticks[0]), enumerate(self.ticks[1])):
            point = list(self.center)
            point[self.axes[0]], point[self.axes[1]] = u, v
            out.append(((i, j), tuple(point)))
        return out


@dataclass(frozen=True)
class Study:
    """A checked study file."""

    source: str
    name: str
    description: str
    level: str
    samples: int
    threshold: float | None
    parameters: tuple[Parameter, ...]
    grid: Grid
    motion: Motion


@dataclass(frozen=True)
class Case:
    """One case of a study: a parameter combination and a start point (all plain data, so a
    Dask worker receives it by pickling)."""

    index: int
    description: str
    changes: tuple[tuple[str, str, str, float, bool], ...]  # (name, kind, path, value, relative)
    grid_index: tuple[int, int]
    start: tuple[float, ...]
    axes: tuple[int, int]
    motion: Motion
    samples: int
    level: str
    threshold: float | None


def _schema() -> dict:
    return json.loads((resources.files("pkm_dyn.sweep") / "study.schema.json").read_text())


def key_path(parts: Any) -> str:
    """``parameters[0].values`` from jsonschema's path deque."""
    text = ""
    for part in parts:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else str(part))
    return text or "(top level)"


def _schema_message(error: jsonschema.ValidationError) -> str:
    where = key_path(error.absolute_path)
    if error.validator == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed))
        prefix = f"{where}." if error.absolute_path else ""
        return f"{prefix}{extra[0]}: unknown key (allowed here: {', '.join(allowed)})"
    if error.validator == "required":
        return f"{where}: {error.message}"
    if error.validator == "not":
        if isinstance(error.instance, dict) and error.instance.get("law") == "trapezoidal":
            return f"{where}.jerk_m_s3: a trapezoidal law has no jerk limit (its jerk is impulsive); use s_curve"
        return f"{where}: give radius_m for a circle and displacement_m for a move, not both"
    return f"{where}: {error.message}"


def load_study(path: str | Path) -> Study:
    """Read and check a study file; every fault is one :class:`StudyError` naming the key path."""
    path = Path(path)
    source = str(path)
    try:  # bounded, plain data, duplicate keys refused, one line with the position (as for sidecars)
        document = read_yaml(path, source, what="study file")
    except DescriptionError as err:
        raise StudyError(source, err.detail) from err
    data = document.data
    validator = jsonschema.Draft202012Validator(_schema())
    errors = sorted(validator.iter_errors(data), key=lambda e: (list(map(str, e.absolute_path)), e.validator))
    if errors:
        best = jsonschema.exceptions.best_match(errors)
        line = document.line_of(tuple(best.absolute_path))
        raise StudyError(source, _schema_message(best) + (f" (line {line})" if line is not None else ""))
    parameters = []
    names = set()
    for k, p in enumerate(data.get("parameters", [])):
        where = f"parameters[{k}]"
        kinds = [key for key in ("urdf", "sidecar") if key in p]
        if len(kinds) != 1:
            raise StudyError(source, f"{where}: give exactly one of 'urdf' (a URDF path) or 'sidecar' (a sidecar path)")
        given = [key for key in ("values", "scale") if key in p]
        if len(given) != 1:
            raise StudyError(source, f"{where}: give exactly one of 'values' (absolute) or 'scale' (factors of the description's value)")
        if p["name"] in names:
            raise StudyError(source, f"{where}.name: {p['name']!r} is used twice")
        names.add(p["name"])
        parameters.append(Parameter(p["name"], kinds[0], p[kinds[0]], tuple(float(v) for v in p[given[0]]), given[0] == "scale"))
    grid_data = data["trajectories"]["grid"]
    axes = tuple(int(a) for a in grid_data["axes"])
    center = tuple(float(c) for c in grid_data["center"])
    if axes[0] == axes[1]:
        raise StudyError(source, f"trajectories.grid.axes: {list(axes)} names the same task coordinate twice")
    for k, a in enumerate(axes):
        if a >= len(center):
            raise StudyError(source, f"trajectories.grid.axes[{k}]: {a} is not a task coordinate index of the "
                                     f"{len(center)}-value center")
    ticks = []
    for k, r in enumerate(grid_data["ranges"]):
        if r["count"] == 1 and r["start"] != r["stop"]:
            raise StudyError(source, f"trajectories.grid.ranges[{k}]: count 1 needs start == stop")
        ticks.append(tuple(float(v) for v in np.linspace(r["start"], r["stop"], r["count"])))
    m = data["trajectories"]["motion"]
    if "displacement_m" in m and len(m["displacement_m"]) != len(center):
        raise StudyError(source, f"trajectories.motion.displacement_m: {len(m['displacement_m'])} values for the "
                                 f"{len(center)} task coordinates of the grid's center")
    if "displacement_m" in m and not any(m["displacement_m"]):
        raise StudyError(source, "trajectories.motion.displacement_m: a move needs a non-zero displacement")
    motion = Motion(type=m["type"], law=m["law"], speed_m_s=float(m["speed_m_s"]),
                    acceleration_m_s2=float(m["acceleration_m_s2"]),
                    radius_m=float(m["radius_m"]) if "radius_m" in m else None,
                    displacement_m=tuple(float(v) for v in m["displacement_m"]) if "displacement_m" in m else None,
                    jerk_m_s3=float(m["jerk_m_s3"]) if "jerk_m_s3" in m else None)
    description = str(data["description"])
    candidate = path.parent / description
    if candidate.exists():
        description = str(candidate.resolve())
    return Study(source=source, name=str(data.get("name", path.stem)), description=description,
                 level=data.get("level", "exact"), samples=int(data.get("samples", DEFAULT_SAMPLES)),
                 threshold=float(data["threshold"]) if "threshold" in data else None,
                 parameters=tuple(parameters), grid=Grid(center, axes, (ticks[0], ticks[1])), motion=motion)


def study_cases(study: Study) -> list[Case]:
    """Every case: the product of all parameters' values (first parameter slowest) and the grid."""
    from pkm_dyn.description.loader import resolve_spec

    from pkm_dyn.description import load_description

    from .edit import read_value

    try:
        sidecar, _ = resolve_spec(study.description)
        description = load_description(sidecar)
    except PkmDynError as err:
        raise StudyError(study.source, f"description: {err}") from err
    if len(study.grid.center) != description.dof:
        raise StudyError(study.source, f"trajectories.grid.center: {len(study.grid.center)} values for the "
                                       f"{description.dof} task coordinates of {description.name}")
    for k, p in enumerate(study.parameters):
        try:
            read_value(sidecar, p.kind, p.path)
        except PkmDynError as err:
            raise StudyError(study.source, f"parameters[{k}].{p.kind}: {getattr(err, 'detail', err)}") from err
    value_lists = [p.values for p in study.parameters]
    cases = []
    for combination in itertools.product(*value_lists):
        changes = tuple((p.name, p.kind, p.path, v, p.relative) for p, v in zip(study.parameters, combination))
        for grid_index, start in study.grid.points():
            cases.append(Case(index=len(cases), description=str(sidecar.resolve()), changes=changes, grid_index=grid_index,
                              start=start, axes=study.grid.axes, motion=study.motion, samples=study.samples, level=study.level,
                              threshold=study.threshold))
    return cases
