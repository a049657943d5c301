"""Magnetic forces by virtual work at constant flux (MODEL §3).

W = ½ Σ_e R_e φ_e²; Q_q = −∂W/∂q|_φ = −½ Σ_e φ_e² ∂R_e/∂q. With
R_e = R_fe,e + s_e/(μ0 A_e):
    vertical attraction   F_z,e = φ_e²/(2 μ0 A_e)   (onto the rail)
    lateral self-centring F_y,e = −F_z,e ∂s_e/∂Δy.
"""
from __future__ import annotations

import numpy as np

from .airgap import air_gap_dy
from .params import MU0, AirGap


def attraction(phi_e, area_m2):
    """Vertical attraction F_z,e = φ_e²/(2 μ0 A_e) in N."""
    phi_e = np.asarray(phi_e)
    return phi_e * phi_e / (2.0 * MU0 * np.asarray(area_m2))


def lateral_force(F_z, dy, gap: AirGap):
    """Lateral self-centring force F_y,e = −F_z,e ∂s/∂Δy in N (toward the centre line)."""
    return -np.asarray(F_z) * air_gap_dy(dy, gap)


def magnetic_energy(R, phi_e):
    """Magnetic energy W = ½ Σ_e R_e φ_e² (J) over the last axis."""
    phi_e = np.asarray(phi_e)
    return 0.5 * np.sum(np.asarray(R) * phi_e * phi_e, axis=-1)
