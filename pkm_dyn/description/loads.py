r"""External loads and actuator transmissions of a description (sidecar keys ``payload``,
``process_wrench`` and ``transmission``; see ``urdf/README.md`` and ``docs/joint_reactions.md``).

Records and their parsing only: no kinematics (each solver places the loads with its own).

* A **payload** is a rigid body fixed to a named platform frame: mass [kg], centre of mass in
  that frame [m], inertia about the centre of mass in that frame's axes [kg m^2]. It adds its
  inertial and gravity wrench to the platform's (Eqs. 6-7).
* A **process wrench** is the wrench the environment applies ON the platform at the origin of a
  named tool frame (e.g. the workpiece pushing back on a drill): force [N] and moment [N m] about
  the tool frame's origin, with components in K (``expressed_in: K``) or in the tool frame's
  axes (``expressed_in: tool``). Constant, or a time series read from a CSV file (columns
  ``time_s, fx_N, fy_N, fz_N, mx_N_m, my_N_m, mz_N_m``) and interpolated linearly on the
  trajectory's sample times, which the file's times must cover. Eq. (8) gains its virtual work.
* A **transmission** of an actuated joint: a lead screw (``lead_m_per_rev``, prismatic joints)
  or a gear (``gear_ratio`` = motor speed / joint speed), plus the rotor inertia [kg m^2]; it
  turns F_a into motor torque and the joint rate into motor speed in the loads report.
"""
from __future__ import annotations

import csv
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..errors import DescriptionError
from .arrays import frozen_array

ExpressedIn = Literal["K", "tool"]

PAYLOAD_KEYS = {"frame", "mass_kg", "com_m", "inertia_kg_m2"}
PROCESS_KEYS = {"frame", "expressed_in", "force_N", "moment_N_m", "csv"}
TRANSMISSION_KEYS = {"lead_m_per_rev", "gear_ratio", "rotor_inertia_kg_m2"}
INERTIA_KEYS = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
CSV_COLUMNS = ("time_s", "fx_N", "fy_N", "fz_N", "mx_N_m", "my_N_m", "mz_N_m")
#: Slack on the CSV's time range [s]: a file written with printed times (e.g. 2.0000000001) still
#: covers a trajectory ending at 2 s; anything further out is a file for another trajectory.
CSV_TIME_SLACK_S = 1e-9
#: Relative slack of the inertia checks (positive semi-definite, triangle inequality): round-off
#: of printed values, far below any physically wrong tensor.
INERTIA_RTOL = 1e-9


@dataclass(frozen=True)
class Payload:
    """A rigid payload fixed to platform frame ``frame``: ``mass_kg`` [kg], ``com_m`` (3,) [m] in
    that frame, ``inertia_com_kg_m2`` (3, 3) about the centre of mass in that frame's axes."""

    frame: str
    mass_kg: float
    com_m: np.ndarray
    inertia_com_kg_m2: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "com_m", frozen_array(self.com_m, (3,)))
        object.__setattr__(self, "inertia_com_kg_m2", frozen_array(self.inertia_com_kg_m2, (3, 3)))


@dataclass(frozen=True)
class ProcessWrench:
    """The wrench the environment applies on the platform at tool frame ``frame``'s origin.

    Attributes:
        frame: the tool frame (a link rigidly on the platform).
        expressed_in: ``K`` (components in the base frame) or ``tool`` (in the tool frame's axes).
        time_s: the CSV's times (M,) [s], or None for a constant wrench.
        wrench: (f; m) [N, N m], shape (6,) constant or (M, 6) per CSV time.
        source: ``constant`` or the CSV file's path.
    """

    frame: str
    expressed_in: ExpressedIn
    time_s: np.ndarray | None
    wrench: np.ndarray
    source: str

    def sample(self, time_s: np.ndarray) -> np.ndarray:
        """(f; m) at ``time_s`` (N,) [s]: shape (N, 6) [N, N m], components as ``expressed_in``.

        Raises:
            DescriptionError: a CSV series whose times do not cover ``time_s``.
        """
        t = np.asarray(time_s, dtype=float).reshape(-1)
        if self.time_s is None:
            return np.broadcast_to(self.wrench, (t.shape[0], 6)).copy()
        lo, hi = float(self.time_s[0]), float(self.time_s[-1])
        if t.size and (t.min() < lo - CSV_TIME_SLACK_S or t.max() > hi + CSV_TIME_SLACK_S):
            raise DescriptionError(self.source, f"process wrench times {lo:g}..{hi:g} s do not cover the trajectory's "
                                                f"{t.min():g}..{t.max():g} s")
        return np.stack([np.interp(t, self.time_s, self.wrench[:, k]) for k in range(6)], axis=-1)


@dataclass(frozen=True)
class Transmission:
    """Motor-side data of one actuated joint.

    Attributes:
        joint: the actuated joint.
        kind: ``screw`` (lead screw on a prismatic joint) or ``gear``.
        lead_m_per_rev: screw lead [m/rev] (``screw``), else None.
        gear_ratio: motor speed / joint speed [-] (``gear``), else None.
        rotor_inertia_kg_m2: the motor rotor's inertia about its axis [kg m^2].
    """

    joint: str
    kind: Literal["screw", "gear"]
    lead_m_per_rev: float | None
    gear_ratio: float | None
    rotor_inertia_kg_m2: float

    @property
    def joint_per_motor_rad(self) -> float:
        """Joint displacement per motor radian: ``lead / (2 pi)`` [m/rad] or ``1 / gear_ratio``
        [rad/rad]; motor speed = joint rate / this, motor torque = joint force x this."""
        if self.kind == "screw":
            assert self.lead_m_per_rev is not None
            return self.lead_m_per_rev / (2.0 * np.pi)
        assert self.gear_ratio is not None
        return 1.0 / self.gear_ratio


@dataclass(frozen=True)
class ExternalLoads:
    """The description's external loads: a payload and a process wrench, each optional."""

    payload: Payload | None = None
    process_wrench: ProcessWrench | None = None

    @property
    def is_empty(self) -> bool:
        return self.payload is None and self.process_wrench is None


NO_LOADS = ExternalLoads()


def _number(source: str, value: Any, what: str) -> float:
    if isinstance(value, bool):
        raise DescriptionError(source, f"{what}: {value!r} is not a number")
    try:
        number = float(value)
    except (TypeError, ValueError) as err:
        raise DescriptionError(source, f"{what}: {value!r} is not a number") from err
    if not np.isfinite(number):
        raise DescriptionError(source, f"{what}: {value!r} is not a finite number")
    return number


def _vector3(source: str, value: Any, what: str) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise DescriptionError(source, f"{what}: {value!r} is not a list of 3 numbers")
    return np.array([_number(source, v, what) for v in value])


def _mapping(source: str, value: Any, what: str) -> dict:
    if not isinstance(value, Mapping):
        raise DescriptionError(source, f"{what}: expected a mapping, got {type(value).__name__}")
    return dict(value)


def _unknown(source: str, item: dict, known: set[str], what: str) -> None:
    unknown = sorted(set(item) - known)
    if unknown:
        raise DescriptionError(source, f"{what}: unknown key(s) {unknown}; known keys: {sorted(known)}")


def parse_payload(source: str, value: Any, check_frame: Callable[[str, str], None]) -> Payload:
    """The sidecar's ``payload`` mapping; ``check_frame(name, what)`` raises unless ``name`` is a
    frame rigidly on the platform."""
    item = _mapping(source, value, "payload")
    _unknown(source, item, PAYLOAD_KEYS, "payload")
    frame = item.get("frame")
    check_frame(frame, "payload.frame")
    if "mass_kg" not in item:
        raise DescriptionError(source, "payload: missing mass_kg")
    mass = _number(source, item["mass_kg"], "payload.mass_kg")
    if mass <= 0.0:
        raise DescriptionError(source, f"payload.mass_kg: {mass} must be positive [kg]")
    com = _vector3(source, item.get("com_m", [0.0, 0.0, 0.0]), "payload.com_m")
    inertia_item = _mapping(source, item.get("inertia_kg_m2", {}), "payload.inertia_kg_m2")
    _unknown(source, inertia_item, set(INERTIA_KEYS), "payload.inertia_kg_m2")
    ixx, iyy, izz, ixy, ixz, iyz = (_number(source, inertia_item.get(k, 0.0), f"payload.inertia_kg_m2.{k}")
                                    for k in INERTIA_KEYS)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    principal = np.linalg.eigvalsh(inertia)
    scale = max(float(np.abs(principal).max()), 1e-300)
    if principal[0] < -INERTIA_RTOL * scale or 2.0 * principal.max() > principal.sum() + INERTIA_RTOL * scale:
        raise DescriptionError(source, f"payload.inertia_kg_m2: principal moments {principal.tolist()} are not "
                                       "those of a rigid body (non-negative, each at most the sum of the other two)")
    return Payload(frame=str(frame), mass_kg=mass, com_m=com, inertia_com_kg_m2=inertia)


def _read_csv(source: str, path: Path) -> tuple[np.ndarray, np.ndarray]:
    where = str(path)
    try:
        with path.open(newline="") as handle:
            rows = list(csv.reader(handle))
    except OSError as err:
        raise DescriptionError(source, f"process_wrench.csv: cannot read {where}: {err.strerror}") from err
    if not rows or tuple(h.strip() for h in rows[0]) != CSV_COLUMNS:
        raise DescriptionError(where, f"process wrench CSV: the header must be {','.join(CSV_COLUMNS)}")
    values = []
    for line, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != len(CSV_COLUMNS):
            raise DescriptionError(where, f"line {line}: {len(row)} values, expected {len(CSV_COLUMNS)}")
        try:
            numbers = [float(v) for v in row]
        except ValueError as err:
            raise DescriptionError(where, f"line {line}: {err}") from err
        if not np.all(np.isfinite(numbers)):
            raise DescriptionError(where, f"line {line}: a value is not finite")
        values.append(numbers)
    if len(values) < 2:
        raise DescriptionError(where, "process wrench CSV: at least two rows of values are needed")
    data = np.array(values)
    if np.any(np.diff(data[:, 0]) <= 0.0):
        line = int(np.flatnonzero(np.diff(data[:, 0]) <= 0.0)[0]) + 3
        raise DescriptionError(where, f"line {line}: time_s must increase strictly")
    return data[:, 0], data[:, 1:]


def parse_process_wrench(source: str, value: Any, folder: Path, check_frame: Callable[[str, str], None]) -> ProcessWrench:
    """The sidecar's ``process_wrench`` mapping; a ``csv`` path is relative to ``folder``."""
    item = _mapping(source, value, "process_wrench")
    _unknown(source, item, PROCESS_KEYS, "process_wrench")
    frame = item.get("frame")
    check_frame(frame, "process_wrench.frame")
    expressed = item.get("expressed_in", "K")
    if expressed not in ("K", "tool"):
        raise DescriptionError(source, f"process_wrench.expressed_in: {expressed!r} is not 'K' or 'tool'")
    if "csv" in item:
        if "force_N" in item or "moment_N_m" in item:
            raise DescriptionError(source, "process_wrench: give either csv or force_N/moment_N_m, not both")
        path = (folder / str(item["csv"])).resolve()
        times, wrench = _read_csv(source, path)
        return ProcessWrench(frame=str(frame), expressed_in=expressed, time_s=times, wrench=wrench, source=str(path))
    if "force_N" not in item and "moment_N_m" not in item:
        raise DescriptionError(source, "process_wrench: give force_N and/or moment_N_m, or a csv file")
    force = _vector3(source, item.get("force_N", [0.0, 0.0, 0.0]), "process_wrench.force_N")
    moment = _vector3(source, item.get("moment_N_m", [0.0, 0.0, 0.0]), "process_wrench.moment_N_m")
    wrench = np.concatenate([force, moment])
    wrench.setflags(write=False)
    return ProcessWrench(frame=str(frame), expressed_in=expressed, time_s=None, wrench=wrench, source="constant")


def parse_transmissions(source: str, value: Any, actuated: tuple[str, ...], joint_types: Mapping[str, str]) -> dict[str, Transmission]:
    """The sidecar's ``transmission`` mapping: actuated joint -> its lead screw or gear."""
    out: dict[str, Transmission] = {}
    for name, raw in _mapping(source, value, "transmission").items():
        what = f"transmission.{name}"
        if name not in actuated:
            raise DescriptionError(source, f"{what}: joint {name!r} is not an actuated joint")
        item = _mapping(source, raw, what)
        _unknown(source, item, TRANSMISSION_KEYS, what)
        if ("lead_m_per_rev" in item) == ("gear_ratio" in item):
            raise DescriptionError(source, f"{what}: give exactly one of lead_m_per_rev or gear_ratio")
        rotor = _number(source, item.get("rotor_inertia_kg_m2", 0.0), f"{what}.rotor_inertia_kg_m2")
        if rotor < 0.0:
            raise DescriptionError(source, f"{what}.rotor_inertia_kg_m2: {rotor} must be non-negative [kg m^2]")
        if "lead_m_per_rev" in item:
            if joint_types[name] != "prismatic":
                raise DescriptionError(source, f"{what}: a lead screw drives a prismatic joint; {name!r} is {joint_types[name]}")
            lead = _number(source, item["lead_m_per_rev"], f"{what}.lead_m_per_rev")
            if lead <= 0.0:
                raise DescriptionError(source, f"{what}.lead_m_per_rev: {lead} must be positive [m/rev]")
            out[name] = Transmission(name, "screw", lead, None, rotor)
        else:
            ratio = _number(source, item["gear_ratio"], f"{what}.gear_ratio")
            if ratio == 0.0:
                raise DescriptionError(source, f"{what}.gear_ratio: must not be zero")
            out[name] = Transmission(name, "gear", None, ratio, rotor)
    return out


__all__ = [
    "Payload", "ProcessWrench", "Transmission", "ExternalLoads", "NO_LOADS", "parse_payload", "parse_process_wrench",
    "parse_transmissions", "CSV_COLUMNS",
]
