"""Effective energy input per oscillation period ΔE_P (thesis Eq. 4, 5).

ΔE_P = ∫_0^T P_P dt with the mechanical power P_P of all non-conservative
forces on the oscillating structure (contact friction, magnetic attraction /
self-centring, structural damping; thesis Eq. 4).  ΔE_P > 0: energy is fed
into the oscillation (amplitudes grow), ΔE_P < 0: it is dissipated.

The system provides the split of P_P into mechanisms (thesis Eq. 5) through
``power_terms(X (N, k), v_v) -> {name: (N,)}``; this module only integrates.

* :func:`energy_linear_mode` – the critical eigenmode of the linearization
  made harmonic (Eq. 5 assumes x = x0 + Re(x̂ e^{iωt})): positions from the
  eigenvector, mechanical velocities = iω · positions (so conservative forces
  do no net work), the flux with the eigenvector's amplitude ratio and phase.
  Evaluated on the nonlinear power at a small amplitude ε and scaled by
  (amplitude/ε)², i.e. the quadratic (linear-mode) energy.  At a Hopf point
  σ = 0 this is the exact energy balance of the neutral mode, so the sign
  change of ΔE_P coincides with the Hopf point (thesis §3.5.1).
* :func:`energy_per_cycle` – the same integral over the periods of a
  simulated trajectory (periods cut at upward crossings of a coordinate).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtb_mbs.stability.eigen import EigenResult, eigen_analysis


@dataclass
class EnergySplit:
    v_v: float                    # m/s
    period_s: float
    terms: dict                   # mechanism -> ΔE [J] over one period

    @property
    def total(self) -> float:
        return float(sum(self.terms.values()))

    def as_dict(self) -> dict:
        d = {k: float(v) for k, v in self.terms.items()}
        d["total"] = self.total
        return d


def harmonic_mode(system, eig: EigenResult, amplitude: float, coord: int = 0):
    """Complex amplitude x̂ of the critical mode, scaled so that the
    mechanical coordinate ``coord`` has real amplitude ``amplitude``, with
    the mechanical velocities replaced by iω·positions."""
    if eig.crit is None:
        raise ValueError("no oscillatory eigenvalue: ΔE_P undefined")
    lam = eig.eigvals[eig.crit]
    w = float(lam.imag)
    v = eig.eigvecs[:, eig.crit].astype(complex)
    n_mech = int(getattr(system, "n_mech"))
    if abs(v[coord]) == 0:
        raise ValueError(f"critical mode has no component in coordinate {coord}")
    v = v / v[coord] * amplitude
    v[n_mech:2 * n_mech] = 1j * w * v[:n_mech]
    return v, w


def energy_linear_mode(system, v_v: float, eig: EigenResult | None = None, *,
                       amplitude: float = 1e-3, coord: int = 0,
                       n_samples: int = 64, eps_rel: float = 1e-3) -> EnergySplit:
    """ΔE_P of the harmonic critical mode with amplitude ``amplitude`` of
    mechanical coordinate ``coord`` (e.g. α̂ = 1 mrad), split by mechanism."""
    if eig is None:
        eig = eigen_analysis(system, v_v)
    xh, w = harmonic_mode(system, eig, amplitude, coord)
    eps = eps_rel
    theta = 2 * np.pi * np.arange(n_samples) / n_samples
    X = eig.x0[None, :] + eps * np.real(xh[None, :] * np.exp(1j * theta)[:, None])
    P = system.power_terms(X, v_v)
    T = 2 * np.pi / w
    terms = {k: float(T * np.mean(p) / eps ** 2) for k, p in P.items()}
    return EnergySplit(v_v=float(v_v), period_s=T, terms=terms)


def energy_sweep(system, sweep, *, amplitude: float = 1e-3, coord: int = 0) -> dict:
    """ΔE_P split over a :class:`~mtb_mbs.stability.hopf.SweepResult`:
    {mechanism: (n,) J} plus "total" (NaN where no oscillatory mode exists,
    e.g. overdamped by lateral friction at very low velocity)."""
    from mtb_mbs.stability.eigen import eigen_of_jacobian
    from mtb_mbs.stability.jacobian import system_jacobian
    rows = []
    for v, x0 in zip(sweep.v_v, sweep.x0):
        e = eigen_of_jacobian(system_jacobian(system, x0, v), v, x0)
        rows.append(None if e.crit is None else
                    energy_linear_mode(system, v, e, amplitude=amplitude, coord=coord))
    ok = [r for r in rows if r is not None]
    if not ok:
        raise ValueError("no oscillatory mode anywhere in the sweep: ΔE_P undefined")
    keys = list(ok[0].terms)
    nan = float("nan")
    out = {k: np.array([nan if r is None else r.terms[k] for r in rows]) for k in keys}
    out["total"] = np.array([nan if r is None else r.total for r in rows])
    return out


def cycle_boundaries(t, y, level=None):
    """Times of upward crossings of y through ``level`` (default: mean of y),
    linearly interpolated."""
    t = np.asarray(t); y = np.asarray(y)
    if level is None:
        level = 0.5 * (y.max() + y.min())
    s = y - level
    idx = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    return t[idx] - s[idx] * (t[idx + 1] - t[idx]) / (s[idx + 1] - s[idx])


def energy_per_cycle(system, t, X, v_v: float, *, coord: int = 0,
                     n_per_cycle: int = 400) -> list[EnergySplit]:
    """ΔE_P split for each full period of a simulated trajectory.

    ``t`` (nt,), ``X`` (nt, k) from a dense time simulation; the periods are
    cut at upward crossings of coordinate ``coord``; inside each period the
    state is interpolated on ``n_per_cycle`` points and the power integrated
    with the trapezoidal rule.
    """
    t = np.asarray(t, float); X = np.asarray(X, float)
    tb = cycle_boundaries(t, X[:, coord])
    out = []
    for a, b in zip(tb[:-1], tb[1:]):
        tt = np.linspace(a, b, n_per_cycle)
        Xi = np.column_stack([np.interp(tt, t, X[:, j]) for j in range(X.shape[1])])
        P = system.power_terms(Xi, v_v)
        terms = {k: float(np.trapezoid(p, tt)) for k, p in P.items()}
        out.append(EnergySplit(v_v=float(v_v), period_s=float(b - a), terms=terms))
    return out
