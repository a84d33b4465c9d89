"""The "Python floor" of a Pinocchio solve: what N calls of ``pin.rnea`` from a Python loop cost.

A timing reference for ``validation/benchmark.py`` only: a Python user of Pinocchio who calls
``rnea(model, data, q_k, v_k, a_k)`` once per sample cannot go below this wall time, whatever the
rest of the solve costs. No result of it is used anywhere.
"""
from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

from ..description import Description
from .model import ClosedLoopModel, build_closed_loop_model


def rnea_loop_seconds(mechanism: ClosedLoopModel | Description, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> float:
    """Wall time [s] (``time.perf_counter``) of one Python loop of ``pin.rnea(model, data, q_k,
    v_k, a_k)`` over the N rows of ``q`` (N, nq), ``v`` and ``a`` (N, nv) [rad, m; /s; /s^2], on
    the tree model of ``mechanism`` (a built closed-loop model, or a description: built here,
    outside the timed loop). The loop does nothing else; its generalized forces are discarded."""
    clm = mechanism if isinstance(mechanism, ClosedLoopModel) else build_closed_loop_model(mechanism)
    model = clm.model
    q, v, a = (np.ascontiguousarray(values, dtype=float) for values in (q, v, a))
    if q.ndim != 2 or q.shape[1] != model.nq or v.shape != (q.shape[0], model.nv) or a.shape != v.shape:
        raise ValueError(f"rnea_loop_seconds: q, v, a must be (N, {model.nq}), (N, {model.nv}), (N, {model.nv}); "
                         f"got {q.shape}, {v.shape}, {a.shape}")
    data = model.createData()
    rnea = pin.rnea
    start = time.perf_counter()
    for q_k, v_k, a_k in zip(q, v, a):
        rnea(model, data, q_k, v_k, a_k)
    return time.perf_counter() - start


__all__ = ["rnea_loop_seconds"]
