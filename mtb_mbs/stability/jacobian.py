"""Jacobians of the toolkit's systems: J = ∂f/∂x by central differences
(error O(h²)), or the system's own analytic Jacobian when it offers one.

Shared by the steady-state Newton iteration (:mod:`mtb_mbs.stability.steady`)
and the eigen analysis (:mod:`mtb_mbs.stability.eigen`).
"""
from __future__ import annotations

import numpy as np


def jacobian_fd(f, x0, *args, t: float = 0.0, scale=None, rel_step: float = 1e-6,
                vectorized: bool = False) -> np.ndarray:
    """Central-difference Jacobian ∂f/∂x of ``f(t, x, *args)`` at ``x0``.

    Step h_j = rel_step · max(|x0_j|, scale_j).  With ``vectorized=True`` the
    callable must accept x of shape (n, m) (one state per column) and the 2n
    perturbed states are evaluated in one call.
    """
    x0 = np.asarray(x0, dtype=float)
    n = x0.size
    s = np.ones(n) if scale is None else np.asarray(scale, dtype=float)
    h = rel_step * np.maximum(np.abs(x0), s)
    if vectorized:
        X = np.repeat(x0[:, None], 2 * n, axis=1)
        idx = np.arange(n)
        X[idx, idx] += h
        X[idx, n + idx] -= h
        F = np.asarray(f(t, X, *args), dtype=float)
        return (F[:, :n] - F[:, n:]) / (2.0 * h)[None, :]
    J = np.empty((n, n))
    for j in range(n):
        xp = x0.copy(); xp[j] += h[j]
        xm = x0.copy(); xm[j] -= h[j]
        J[:, j] = (np.asarray(f(t, xp, *args)) - np.asarray(f(t, xm, *args))) / (2 * h[j])
    return J


def system_jacobian(system, x0, v_v, u_B=None) -> np.ndarray:
    """The system's analytic Jacobian if it offers one, else central
    differences of its rhs."""
    own = getattr(system, "jacobian", None)
    if own is not None:
        return np.asarray(own(x0, v_v))
    scale = getattr(system, "x_scale", None)
    vec = bool(getattr(system, "vectorized", False))
    return jacobian_fd(system.rhs, x0, v_v, scale=scale, vectorized=vec)
