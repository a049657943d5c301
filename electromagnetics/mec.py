"""Magnetic equivalent circuit of one corner magnet (MODEL §3).

Element branches in parallel under the coil MMF N·i; the eddy MMFs act with the
total flux φ = Σ_e φ_e:
    N i − G φ̇ − w_e R_v(v) φ = R_e φ_e          (per branch e)
so with P = Σ 1/R_e and S_w = Σ w_e/R_e:
    N i − G φ̇ = R_eff φ,   R_eff = (1 + R_v S_w)/P,
    φ_e = φ (R_eff − w_e R_v)/R_e.
All functions broadcast over leading axes; the element axis is last. The
kernels ``*_k`` are the single implementation (numba-jitted when available).
"""
from __future__ import annotations

import numpy as np

from ._jit import flat, njit, unflat
from .params import MU0, MagnetCircuit


def iron_reluctances(area_m2, magnet: MagnetCircuit):
    """Iron reluctance of each element branch, R_fe,e = R_fe,tot·ΣA/A_e.

    Distributed ∝ 1/A_e so that the parallel combination equals the magnet's
    iron reluctance R_fe,tot.
    """
    area = np.asarray(area_m2, dtype=float)
    return magnet.iron_reluctance_per_H * area.sum() / area


@njit
def element_reluctance_k(s, area, R_fe):
    """Scalar kernel of :func:`element_reluctances`."""
    return R_fe + s / (MU0 * area)


@njit
def _element_reluctances_arr(s, area, R_fe):
    out = np.empty(s.size)
    for i in range(s.size):
        out[i] = element_reluctance_k(s[i], area[i], R_fe[i])
    return out


def element_reluctances(s_m, area_m2, R_fe_per_H):
    """Branch reluctance R_e = R_fe,e + s_e/(μ0 A_e) (MODEL §3)."""
    shape, (s, a, r) = flat(s_m, area_m2, R_fe_per_H)
    return unflat(_element_reluctances_arr(s, a, r), shape)


@njit
def element_reluctance_ds_k(area):
    """∂R_e/∂s_e = 1/(μ0 A_e) of :func:`element_reluctance_k`."""
    return 1.0 / (MU0 * area)


def reluctance_ds(area_m2):
    """∂R_e/∂s_e = 1/(μ0 A_e)."""
    return 1.0 / (MU0 * np.asarray(area_m2))


def motional_weights(n_e: int, lead_decay: float):
    """Weights w_e ≥ 0 of the motional eddy MMF, mean 1, front (leading) first.

    w_e ∝ exp(−lead_decay·e/(n_e − 1)), e = 0 the leading endpiece [choice,
    qualitative from thesis Fig. 4b].
    """
    if n_e < 1:
        raise ValueError(f"n_e = {n_e}: must be >= 1")
    if n_e == 1:
        return np.ones(1)
    e = np.arange(n_e)
    w = np.exp(-lead_decay * e / (n_e - 1))
    return w / w.mean()


@njit
def motional_reluctance_k(v, Rv_inf, v_e):
    """Scalar kernel of :func:`motional_reluctance` (v taken as |v|)."""
    v = abs(v)
    return Rv_inf * v / (v + v_e)


@njit
def motional_reluctance_dv_k(v, Rv_inf, v_e):
    """dR_v/dv of :func:`motional_reluctance_k`: R_v∞ v_e/(|v| + v_e)² sign(v)
    (the right-hand derivative at v = 0)."""
    a = abs(v)
    d = Rv_inf * v_e / ((a + v_e) * (a + v_e))
    return -d if v < 0.0 else d


@njit
def _motional_reluctance_arr(v, Rv_inf, v_e):
    out = np.empty(v.size)
    for i in range(v.size):
        out[i] = motional_reluctance_k(v[i], Rv_inf, v_e)
    return out


def motional_reluctance(v_m_s, magnet: MagnetCircuit):
    """R_v(v) = R_v∞·v/(v + v_e) for forward speed v ≥ 0 (MODEL §3 [choice])."""
    shape, (v,) = flat(v_m_s)
    return unflat(_motional_reluctance_arr(v, float(magnet.Rv_inf_per_H), float(magnet.v_e_m_per_s)), shape)


@njit
def effective_reluctance_k(R, w, Rv):
    """Row kernel of :func:`effective_reluctance`: R, w (n,), Rv scalar."""
    P = 0.0
    Sw = 0.0
    for e in range(R.size):
        P += 1.0 / R[e]
        Sw += w[e] / R[e]
    return (1.0 + Rv * Sw) / P


@njit
def element_flux_k(phi, R_e, w_e, Rv, R_eff):
    """Scalar kernel of :func:`element_fluxes`: φ_e = φ (R_eff − w_e R_v)/R_e."""
    return phi * (R_eff - w_e * Rv) / R_e


@njit
def effective_reluctance_d_k(R, wR, R_eff, dR, dwR):
    """Partial derivatives of R_eff = (1 + Σ w_e R_v/R_e)/Σ 1/R_e (:func:`effective_reluctance_k`)
    in the branch reluctances and the branch products wR_e = w_e R_v: writes
    dR[e] = ∂R_eff/∂R_e = (R_eff − wR_e)/(P R_e²) and dwR[e] = ∂R_eff/∂wR_e = 1/(P R_e),
    P = Σ 1/R_e (so that ∂R_eff/∂R_v = Σ_e w_e dwR[e])."""
    P = 0.0
    for e in range(R.size):
        P += 1.0 / R[e]
    for e in range(R.size):
        dwR[e] = 1.0 / (P * R[e])
        dR[e] = (R_eff - wR[e]) * dwR[e] / R[e]


@njit
def element_flux_d_k(phi, R_e, wR_e, R_eff):
    """Partial derivatives of φ_e = φ (R_eff − wR_e)/R_e (:func:`element_flux_k`, wR_e = w_e R_v):
    returns (∂φ_e/∂φ, ∂φ_e/∂R_eff, ∂φ_e/∂wR_e, ∂φ_e/∂R_e)."""
    a = (R_eff - wR_e) / R_e
    return a, phi / R_e, -phi / R_e, -phi * a / R_e


@njit
def _effective_reluctance_rows(R, w, Rv):
    out = np.empty(R.shape[0])
    for j in range(R.shape[0]):
        out[j] = effective_reluctance_k(R[j], w[j], Rv[j])
    return out


@njit
def _element_fluxes_rows(phi, R, w, Rv, R_eff):
    out = np.empty(R.shape)
    for j in range(R.shape[0]):
        for e in range(R.shape[1]):
            out[j, e] = element_flux_k(phi[j], R[j, e], w[j, e], Rv[j], R_eff[j])
    return out


def _row_args(R, w, *per_row):
    """Broadcast R, w to (..., n) and the per-row arguments to (...); as 2-D/1-D rows."""
    R = np.asarray(R, dtype=float)
    w = np.asarray(w, dtype=float)
    per_row = [np.asarray(a, dtype=float) for a in per_row]
    lead = np.broadcast_shapes(R.shape[:-1], w.shape[:-1], *(a.shape for a in per_row))
    n = np.broadcast_shapes(R.shape[-1:], w.shape[-1:])
    full = lead + n
    R2 = np.ascontiguousarray(np.broadcast_to(R, full)).reshape(-1, n[0] if n else 1)
    w2 = np.ascontiguousarray(np.broadcast_to(w, full)).reshape(R2.shape)
    rows = [np.ascontiguousarray(np.broadcast_to(a, lead)).reshape(-1) for a in per_row]
    return lead, R2, w2, rows


def effective_reluctance(R, w, Rv):
    """R_eff = (1 + R_v Σ w_e/R_e)/Σ 1/R_e, so that N i − G φ̇ = R_eff φ."""
    lead, R2, w2, (Rv1,) = _row_args(R, w, Rv)
    return unflat(_effective_reluctance_rows(R2, w2, Rv1), lead)


def element_fluxes(phi, R, w, Rv, R_eff=None):
    """Branch fluxes φ_e = φ (R_eff − w_e R_v)/R_e."""
    if R_eff is None:
        R_eff = effective_reluctance(R, w, Rv)
    lead, R2, w2, (phi1, Rv1, Re1) = _row_args(R, w, phi, Rv, R_eff)
    return _element_fluxes_rows(phi1, R2, w2, Rv1, Re1).reshape(lead + R2.shape[-1:])
