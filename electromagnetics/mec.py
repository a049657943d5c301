"""Magnetic equivalent circuit of one corner magnet (MODEL §3).

Element branches in parallel under the coil MMF N·i; the eddy MMFs act with the
total flux φ = Σ_e φ_e:
    N i − G φ̇ − w_e R_v(v) φ = R_e φ_e          (per branch e)
so with P = Σ 1/R_e and S_w = Σ w_e/R_e:
    N i − G φ̇ = R_eff φ,   R_eff = (1 + R_v S_w)/P,
    φ_e = φ (R_eff − w_e R_v)/R_e.
All functions broadcast over leading axes; the element axis is last.
"""
from __future__ import annotations

import numpy as np

from .params import MU0, MagnetCircuit


def iron_reluctances(area_m2, magnet: MagnetCircuit):
    """Iron reluctance of each element branch, R_fe,e = R_fe,tot·ΣA/A_e.

    Distributed ∝ 1/A_e so that the parallel combination equals the magnet's
    iron reluctance R_fe,tot.
    """
    area = np.asarray(area_m2, dtype=float)
    return magnet.iron_reluctance_per_H * area.sum() / area


def element_reluctances(s_m, area_m2, R_fe_per_H):
    """Branch reluctance R_e = R_fe,e + s_e/(μ0 A_e) (MODEL §3)."""
    return R_fe_per_H + np.asarray(s_m) / (MU0 * np.asarray(area_m2))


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


def motional_reluctance(v_m_s, magnet: MagnetCircuit):
    """R_v(v) = R_v∞·v/(v + v_e) for forward speed v ≥ 0 (MODEL §3 [choice])."""
    v = np.abs(np.asarray(v_m_s, dtype=float))
    return magnet.Rv_inf_per_H * v / (v + magnet.v_e_m_per_s)


def effective_reluctance(R, w, Rv):
    """R_eff = (1 + R_v Σ w_e/R_e)/Σ 1/R_e, so that N i − G φ̇ = R_eff φ."""
    R = np.asarray(R)
    P = np.sum(1.0 / R, axis=-1)
    Sw = np.sum(np.asarray(w) / R, axis=-1)
    return (1.0 + np.asarray(Rv) * Sw) / P


def element_fluxes(phi, R, w, Rv, R_eff=None):
    """Branch fluxes φ_e = φ (R_eff − w_e R_v)/R_e."""
    R = np.asarray(R)
    if R_eff is None:
        R_eff = effective_reluctance(R, w, Rv)
    phi = np.asarray(phi)[..., None]
    return phi * (np.asarray(R_eff)[..., None] - np.asarray(w) * np.asarray(Rv)[..., None]) / R
