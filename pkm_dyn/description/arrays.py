"""Read-only numpy arrays for the frozen description records (no other dependency, so that both
``model`` and ``loads`` can use it)."""
from __future__ import annotations

import numpy as np


def frozen_array(value: object, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float array of exactly ``shape``, made read-only; ``ValueError`` otherwise."""
    array = np.array(value, dtype=float)
    if array.shape != shape:
        raise ValueError(f"expected shape {shape}, got {array.shape}")
    array.setflags(write=False)
    return array
