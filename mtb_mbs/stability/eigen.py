"""Linearization and eigenvalues of the quasi-steady state (MODEL §7).

J = ∂f/∂x at x0(v_v) by central differences (error O(h²)), eigenvalues
λ = σ ± iω; the state is asymptotically stable iff max Re λ < 0 (thesis
§3.5.1).  The *critical pair* is the complex pair with the largest real part;
a Hopf point is where it crosses the imaginary axis.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: imaginary parts below this (rad/s) count as real eigenvalues
OSC_TOL_RAD_S = 1e-6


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


def critical_pair(eigvals) -> int | None:
    """Index of the oscillatory eigenvalue (Im > 0) with the largest real
    part, or None if all eigenvalues are real."""
    ev = np.asarray(eigvals)
    osc = np.flatnonzero(ev.imag > OSC_TOL_RAD_S)
    if osc.size == 0:
        return None
    return int(osc[np.argmax(ev.real[osc])])


@dataclass
class EigenResult:
    """Linearization at one velocity."""
    v_v: float                 # m/s
    x0: np.ndarray             # quasi-steady state
    J: np.ndarray              # Jacobian (n, n)
    eigvals: np.ndarray        # (n,) complex, sorted by descending real part
    eigvecs: np.ndarray        # (n, n) columns
    max_real: float            # max Re λ over all eigenvalues [1/s]
    freq_hz: float             # |Im λ|/2π of that eigenvalue
    crit: int | None           # index of the critical complex pair (Im > 0)

    @property
    def crit_real(self) -> float:
        """Re λ of the critical complex pair (nan if none)."""
        return float(self.eigvals[self.crit].real) if self.crit is not None else np.nan

    @property
    def crit_freq_hz(self) -> float:
        return float(self.eigvals[self.crit].imag / (2 * np.pi)) if self.crit is not None else np.nan

    @property
    def damping_ratio(self) -> float:
        """ζ = −σ/|λ| of the critical pair."""
        if self.crit is None:
            return np.nan
        lam = self.eigvals[self.crit]
        return float(-lam.real / abs(lam))


def eigen_of_jacobian(J, v_v=np.nan, x0=None) -> EigenResult:
    w, V = np.linalg.eig(J)
    order = np.lexsort((-w.imag, -w.real))
    w, V = w[order], V[:, order]
    i_max = int(np.argmax(w.real))
    return EigenResult(v_v=float(v_v), x0=None if x0 is None else np.asarray(x0),
                       J=J, eigvals=w, eigvecs=V, max_real=float(w.real[i_max]),
                       freq_hz=float(abs(w.imag[i_max]) / (2 * np.pi)),
                       crit=critical_pair(w))


def system_jacobian(system, x0, v_v, u_B=None) -> np.ndarray:
    """The system's analytic Jacobian if it offers one, else central
    differences of its rhs."""
    own = getattr(system, "jacobian", None)
    if own is not None:
        return np.asarray(own(x0, v_v))
    scale = getattr(system, "x_scale", None)
    vec = bool(getattr(system, "vectorized", False))
    return jacobian_fd(system.rhs, x0, v_v, scale=scale, vectorized=vec)


def eigen_analysis(system, v_v: float, x0=None, x_guess=None) -> EigenResult:
    """Quasi-steady state (unless ``x0`` given), Jacobian and eigenvalues."""
    from mtb_mbs.stability.steady import steady_state
    if x0 is None:
        x0 = steady_state(system, v_v, x_guess)
    J = system_jacobian(system, x0, v_v)
    return eigen_of_jacobian(J, v_v, x0)
