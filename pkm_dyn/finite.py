"""Checks that intermediate results stay finite: an overflow (a mass of 1e300 under a gravity
of 1e308) or a NaN is a :class:`~pkm_dyn.errors.NonFiniteError` naming the first sample at
fault, never a force in a report.

A utility on plain arrays shared by both solvers and the harness (no kinematics or dynamics)."""
from __future__ import annotations

import numpy as np

from .errors import NonFiniteError


def first_non_finite(values: np.ndarray) -> int | None:
    """Index along axis 0 of the first entry holding an inf or NaN, or None."""
    array = np.asarray(values, dtype=float)
    if array.ndim == 0:
        return None if np.isfinite(array) else 0
    bad = ~np.isfinite(array.reshape(array.shape[0], -1)).all(axis=1)
    return int(np.flatnonzero(bad)[0]) if bad.any() else None


def require_finite(values: np.ndarray, time_s: np.ndarray, what: str, *, first_sample: int = 0) -> None:
    """Raise :class:`NonFiniteError` when ``values`` (samples along axis 0, at ``time_s`` [s])
    holds an inf or NaN; ``what`` says which quantity (and body) it is. ``first_sample`` is the
    index of ``values[0]`` in the whole trajectory."""
    k = first_non_finite(values)
    if k is not None:
        raise NonFiniteError(first_sample + k, float(np.asarray(time_s, dtype=float).reshape(-1)[k]),
                             f"{what} is not finite (overflow or NaN): the masses, inertias, gravity or motion "
                             "are too large for double precision")


__all__ = ["first_non_finite", "require_finite"]
