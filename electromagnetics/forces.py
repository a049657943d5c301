"""Magnetic forces by virtual work at constant flux (MODEL §3).

W = ½ Σ_e R_e φ_e²; Q_q = −∂W/∂q|_φ = −½ Σ_e φ_e² ∂R_e/∂q. With
R_e = R_fe,e + s_e/(μ0 A_e):
    vertical attraction   F_z,e = φ_e²/(2 μ0 A_e)   (onto the rail)
    lateral self-centring F_y,e = −F_z,e ∂s_e/∂Δy.
The scalar kernels ``*_k`` are the single implementation (numba-jitted when
available); the public functions broadcast numpy arrays over them.
"""
from __future__ import annotations

import numpy as np

from ._jit import flat, njit, unflat
from .airgap import air_gap_dy_k, air_gap_dyy_k
from .params import MU0, AirGap


@njit
def attraction_k(phi_e, area):
    """Scalar kernel of :func:`attraction`."""
    return phi_e * phi_e / (2.0 * MU0 * area)


@njit
def lateral_force_k(F_z, dy, s_h, y_h):
    """Scalar kernel of :func:`lateral_force`."""
    return -F_z * air_gap_dy_k(dy, s_h, y_h)


@njit
def attraction_d_k(phi_e, area):
    """∂F_z,e/∂φ_e = φ_e/(μ0 A_e) of :func:`attraction_k`."""
    return phi_e / (MU0 * area)


@njit
def lateral_force_d_k(F_z, dy, s_h, y_h):
    """Partial derivatives of F_y,e = −F_z,e ∂s/∂Δy (:func:`lateral_force_k`):
    returns (∂F_y/∂F_z, ∂F_y/∂Δy) = (−∂s/∂Δy, −F_z ∂²s/∂Δy²)."""
    return -air_gap_dy_k(dy, s_h, y_h), -F_z * air_gap_dyy_k(dy, s_h, y_h)


@njit
def _attraction_arr(phi_e, area):
    out = np.empty(phi_e.size)
    for i in range(phi_e.size):
        out[i] = attraction_k(phi_e[i], area[i])
    return out


@njit
def _lateral_force_arr(F_z, dy, s_h, y_h):
    out = np.empty(F_z.size)
    for i in range(F_z.size):
        out[i] = lateral_force_k(F_z[i], dy[i], s_h, y_h)
    return out


def attraction(phi_e, area_m2):
    """Vertical attraction F_z,e = φ_e²/(2 μ0 A_e) in N."""
    shape, (p, a) = flat(phi_e, area_m2)
    return unflat(_attraction_arr(p, a), shape)


def lateral_force(F_z, dy, gap: AirGap):
    """Lateral self-centring force F_y,e = −F_z,e ∂s/∂Δy in N (toward the centre line)."""
    shape, (f, d) = flat(F_z, dy)
    return unflat(_lateral_force_arr(f, d, float(gap.s_h_m), float(gap.y_h_m)), shape)


def magnetic_energy(R, phi_e):
    """Magnetic energy W = ½ Σ_e R_e φ_e² (J) over the last axis."""
    phi_e = np.asarray(phi_e)
    return 0.5 * np.sum(np.asarray(R) * phi_e * phi_e, axis=-1)
