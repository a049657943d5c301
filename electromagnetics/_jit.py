"""Optional numba JIT for the building-block kernels.

``njit`` is ``numba.njit(cache=True, fastmath=False)`` when numba imports, else
an identity decorator: the kernels then run as plain (slow) Python with
identical results. ``flat`` broadcasts array arguments to one shape and returns
them as contiguous float64 1-D arrays (the form every elementwise kernel takes).
"""
from __future__ import annotations

import numpy as np

try:  # pragma: no cover - depends on the environment
    import numba as _numba

    HAVE_NUMBA = True

    def njit(fn):
        return _numba.njit(cache=True, fastmath=False)(fn)
except ImportError:  # pragma: no cover
    HAVE_NUMBA = False

    def njit(fn):
        return fn


def flat(*arrays):
    """(shape, [1-D contiguous float64 arrays]) of the broadcast arguments."""
    arrs = [np.asarray(a, dtype=float) for a in arrays]
    shape = np.broadcast_shapes(*(a.shape for a in arrs))
    out = []
    for a in arrs:
        if a.shape != shape:
            a = np.broadcast_to(a, shape)
        out.append(np.ascontiguousarray(a).reshape(-1))
    return shape, out


def rows(a, n: int | None = None):
    """a as a contiguous float64 (rows, n) array (n: last axis length)."""
    a = np.ascontiguousarray(a, dtype=float)
    if n is None:
        n = a.shape[-1] if a.ndim else 1
    return a.reshape(-1, n)


def unflat(out, shape):
    """Kernel output reshaped to shape; 0-d results as numpy scalars."""
    return out.reshape(shape)[()]
