"""Steady states of the coupled circuits at frozen geometry (φ̇ = 0, MODEL §3)."""
from __future__ import annotations

import numpy as np

from .circuit import BRANCH_OF_MAGNET, quarter_equivalent, steady_conductances, topology
from .params import MagnetCircuit, SupplyCircuit


def steady_state_full(R_eff, u_B, magnet: MagnetCircuit, supply: SupplyCircuit):
    """Steady fluxes (4,) and branch currents (n_b,): Ohm's law for the resistive network,
    reference wiring u_B − R_w (i_14 + i_23) = R_b i_b (other wirings: circuit.steady_conductances),
    then φ_k = N i_b(k)/R_eff,k. The same with current regulation (its reference is this current)."""
    R_eff = np.asarray(R_eff, dtype=float)
    if supply.wiring == "series_branches":
        R14, R23 = supply.branch_resistances
        Rw = supply.R_w_ohm
        # R_14 i14 = R_23 i23 = u − R_w (i14 + i23)
        i14 = u_B / (R14 + Rw * (1.0 + R14 / R23))
        i = np.array([i14, i14 * R14 / R23])
        bom = BRANCH_OF_MAGNET
    else:
        ib, _ = steady_conductances(supply)
        i = u_B * ib
        bom = topology(supply)[0]
    phi = magnet.turns * i[bom] / R_eff
    return phi, i


def steady_state_quarter(R_eff, u_B, magnet: MagnetCircuit, supply: SupplyCircuit):
    """Steady flux and current of the quarter circuit: i = u_q/R_el, φ = N i/R_eff."""
    frac, R_el = quarter_equivalent(supply)
    i = frac * u_B / R_el
    return magnet.turns * i / np.asarray(R_eff), i
