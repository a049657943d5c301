"""Linearization and eigenvalues of the quasi-steady state (MODEL §7).

J = ∂f/∂x at x0(v_v) by central differences (error O(h²)), eigenvalues
λ = σ ± iω; the state is asymptotically stable iff max Re λ < 0 (thesis
§3.5.1).  The *critical pair* is the complex pair with the largest real part;
a Hopf point is where it crosses the imaginary axis.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtb_mbs.stability.jacobian import system_jacobian
from mtb_mbs.stability.steady import steady_state

#: imaginary parts below this (rad/s) count as real eigenvalues
OSC_TOL_RAD_S = 1e-6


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


def eigen_analysis(system, v_v: float, x0=None, x_guess=None) -> EigenResult:
    """Quasi-steady state (unless ``x0`` given), Jacobian and eigenvalues."""
    if x0 is None:
        x0 = steady_state(system, v_v, x_guess)
    J = system_jacobian(system, x0, v_v)
    return eigen_of_jacobian(J, v_v, x0)
