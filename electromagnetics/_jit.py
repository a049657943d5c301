"""Optional numba JIT for the building-block kernels.

``njit`` is ``numba.njit(cache=True, fastmath=False)`` when numba imports, else
an identity decorator: the kernels then run as plain (slow) Python with
identical results. The on-disk cache is keyed on all kernel sources
(:func:`source_stamp`). ``flat`` broadcasts array arguments to one shape and returns
them as contiguous float64 1-D arrays (the form every elementwise kernel takes).
"""
from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path

import numpy as np

# The packages of this distribution whose modules define kernels with ``njit``.
KERNEL_PACKAGES = ("geometry", "electromagnetics", "mtb_mbs")


def source_stamp() -> str:
    """Stamp of every kernel source file (path, size, mtime) of the distribution.

    numba's on-disk cache checks only the file of the cached function itself, not the
    files of the kernels it calls (a kernel composed of kernels in other modules would
    keep stale machine code after those changed). The cache therefore lives in a
    directory named by this stamp: any change of any kernel file starts a fresh cache.
    """
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha1()
    for pkg in KERNEL_PACKAGES:
        for f in sorted((root / pkg).rglob("*.py")):
            try:
                text = f.read_bytes()
            except OSError:
                continue
            if b"njit" in text:
                h.update(f"{f.relative_to(root)}:{len(text)}:{hashlib.sha1(text).hexdigest()}".encode())
    return h.hexdigest()[:16]


def _cache_dir(base: str | None) -> str:
    """<base or the source tree's .numba_cache>/<stamp>; older stamps are removed (keep 4)."""
    root = Path(base) if base else Path(__file__).resolve().parent.parent / ".numba_cache"
    if not base and not os.access(root.parent, os.W_OK):
        root = Path.home() / ".cache" / "mtb-mbs" / "numba"
    d = root / f"mtb-mbs-{source_stamp()}"
    try:
        d.mkdir(parents=True, exist_ok=True)
        old = sorted((p for p in root.glob("mtb-mbs-*") if p != d), key=lambda p: p.stat().st_mtime)
        for p in old[:-3]:
            shutil.rmtree(p, ignore_errors=True)
    except OSError:
        pass
    return str(d)


try:  # pragma: no cover - depends on the environment
    import numba as _numba

    HAVE_NUMBA = True
    _numba.config.CACHE_DIR = _cache_dir(os.environ.get("NUMBA_CACHE_DIR") or None)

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
