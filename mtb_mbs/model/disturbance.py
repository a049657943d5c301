"""A small external disturbance of the frame for time simulations (scenario table ``[excitation]``).

In the field, vibrations "start to grow from available disturbances present during the whole
velocity range" (thesis §3.1): rail-head irregularities, welds and the bogie's own motion. Their
path into the frame is not modelled; they are lumped into one yaw moment per corner magnet,

    M_k(t) = a Σ_i sin(2π f_i t + φ_ki),   a = M_rms √(2/n),   i = 1..n,

a multisine with n lines f_i spread over the band [f_lo, f_hi] (one line in each of n equal
bins, at a seeded random position in its bin) and independent seeded random phases φ_ki per
corner, so that each corner's moment has the RMS M_rms and a flat spectrum over the band. It is
smooth (the adaptive integrators need no break points), reproducible from its seed, and zero-mean:
it does not move the quasi-steady state the linearization is taken at.

A disturbance keeps the stable frame vibrating at a small forced level instead of letting an
initial perturbation decay below any measurable amplitude before the brake reaches the velocities
where it is unstable (at 1 % damping the 28 Hz mode loses e^(−ζωt) ≈ e^(−1.8 t)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from electromagnetics._jit import njit


@njit
def multisine(t, w, phase, a, out, derivative):
    """The one implementation of the law (module docstring): out[k] = a Σ_i sin(w_i t + φ_ki), or with
    ``derivative`` its time derivative a Σ_i w_i cos(w_i t + φ_ki), k = 0..3, into the (4,) array out
    (compiled: called from the Exudyn user force, the compiled RHS and the Jacobian of RODAS4 at every
    stage)."""
    for k in range(4):
        s = 0.0
        for i in range(w.size):
            if derivative:
                s += w[i] * math.cos(w[i] * t + phase[k, i])
            else:
                s += math.sin(w[i] * t + phase[k, i])
        out[k] = a * s


@njit
def _multisine_times(ts, w, phase, a, out):
    for j in range(ts.size):
        multisine(ts[j], w, phase, a, out[j], False)


class DisturbanceError(ValueError):
    """A disturbance parameter out of its allowed range."""


@dataclass(frozen=True)
class Disturbance:
    """Multisine yaw moment on each corner (module docstring); SI units."""

    yaw_moment_rms_Nm: float = 0.0
    band_low_hz: float = 5.0
    band_high_hz: float = 60.0
    n_lines: int = 64
    seed: int = 0
    freq_hz: np.ndarray = field(init=False, repr=False, compare=False)
    phase_rad: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        r = self.yaw_moment_rms_Nm
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not (0.0 <= r < 1e5) or not math.isfinite(r):
            raise DisturbanceError(f"excitation.yaw_moment_rms_Nm = {r!r}: must be in [0, 1e5) N m")
        lo, hi = self.band_low_hz, self.band_high_hz
        if not (0.0 < lo < hi <= 1e4):
            raise DisturbanceError(f"excitation.band_low_hz = {lo!r}, band_high_hz = {hi!r}: need "
                                   "0 < band_low_hz < band_high_hz <= 1e4 Hz")
        if isinstance(self.n_lines, bool) or not isinstance(self.n_lines, int) or not (1 <= self.n_lines <= 4096):
            raise DisturbanceError(f"excitation.n_lines = {self.n_lines!r}: must be an integer in [1, 4096]")
        rng = np.random.default_rng(int(self.seed))
        n = self.n_lines
        edges = np.linspace(lo, hi, n + 1)
        f = edges[:-1] + rng.random(n) * np.diff(edges)
        object.__setattr__(self, "freq_hz", f)
        object.__setattr__(self, "phase_rad", 2 * np.pi * rng.random((4, n)))
        object.__setattr__(self, "_w", 2 * np.pi * f)
        object.__setattr__(self, "_a", float(r) * math.sqrt(2.0 / n))

    @property
    def active(self) -> bool:
        return self.yaw_moment_rms_Nm > 0.0

    @property
    def kernel_args(self) -> tuple:
        """(w (n,), φ (4, n), a) for :func:`multisine`; no lines when inactive."""
        if not self.active:
            return np.zeros(0), np.zeros((4, 0)), 0.0
        return (np.ascontiguousarray(self._w, dtype=float), np.ascontiguousarray(self.phase_rad, dtype=float),
                float(self._a))

    def moments(self, t) -> np.ndarray:
        """M_k(t) (4,) at a scalar t, or (len(t), 4) for an array of times (:func:`multisine`)."""
        w, ph, a = self.kernel_args
        ts = np.ascontiguousarray(np.atleast_1d(np.asarray(t, dtype=float)).ravel())
        out = np.empty((ts.size, 4))
        _multisine_times(ts, w, ph, a, out)
        return out[0] if np.ndim(t) == 0 else out.reshape(np.shape(t) + (4,))
