"""Arguments for the numba kernels in one layout, so each kernel compiles one
specialisation: numba types a read-only array (a ``np.broadcast_to`` view, which
``np.ascontiguousarray`` hands back as is when it is already contiguous) apart
from a writable one, and a kernel called with both compiles twice on a first
run (about a second of CPU each for the field kernels)."""
from __future__ import annotations

import numpy as np

__all__ = ["broadcast_array"]


def broadcast_array(value, shape) -> np.ndarray:
    """``value`` broadcast to ``shape`` as a new writable C-contiguous float64
    array (the same numbers as ``np.broadcast_to``; never a read-only view)."""
    out = np.empty(shape)
    out[...] = np.asarray(value, float)
    return out
