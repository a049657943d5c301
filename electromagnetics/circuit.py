"""Electric supply circuits coupled to the magnet fluxes (MODEL §3).

Per magnet k:  N i_b(k) = G φ̇_k + R_eff,k φ_k   (from electromagnetics.mec)
Full frame, branch b = {k1, k2} ∈ {14, 23}:
    u_B − R_w (i_14 + i_23) = R_b i_b + N (φ̇_k1 + φ̇_k2).
The six unknowns (φ̇_1..4, i_14, i_23) form a linear system; eliminating
φ̇_k = (N i_b − R_eff,k φ_k)/G leaves a 2×2 system for the currents, solved
exactly (same result as the 6×6 solve, see tests).
Quarter model: u − R_el i = N φ̇ (MODEL §3), with the per-magnet equivalent
u_q = u_B/2, R_el = R_b/2 + R_w of the full circuit.
The kernels ``*_k`` are the single implementation (numba-jitted when available).
"""
from __future__ import annotations

import numpy as np

from ._jit import flat, njit, unflat
from .params import MagnetCircuit, SupplyCircuit

BRANCH_OF_MAGNET = np.array([0, 1, 1, 0])  # magnets 1,2,3,4 -> branch 14 (0) / 23 (1)


@njit
def full_circuit_row_k(phi, R_eff, u, N, G, R14, R23, Rw, phidot, i):
    """Kernel of :func:`full_circuit_rates` for one frame: phi, R_eff (4,), u scalar;
    writes φ̇ into phidot (4,) and (i_14, i_23) into i (2,)."""
    a14 = R14 + Rw + 2.0 * N * N / G
    a23 = R23 + Rw + 2.0 * N * N / G
    r14 = u + N / G * (R_eff[0] * phi[0] + R_eff[3] * phi[3])
    r23 = u + N / G * (R_eff[1] * phi[1] + R_eff[2] * phi[2])
    det = a14 * a23 - Rw * Rw
    i[0] = (a23 * r14 - Rw * r23) / det
    i[1] = (a14 * r23 - Rw * r14) / det
    for k in range(4):
        phidot[k] = (N * i[BRANCH_OF_MAGNET[k]] - R_eff[k] * phi[k]) / G


@njit
def full_circuit_jac_k(N, G, R14, R23, Rw, Jz, Ju):
    """Derivatives of :func:`full_circuit_row_k`, which is linear in z_k = R_eff,k φ_k and u:
    writes Jz[k, l] = ∂φ̇_k/∂z_l (4, 4) and Ju[k] = ∂φ̇_k/∂u (4,)."""
    a14 = R14 + Rw + 2.0 * N * N / G
    a23 = R23 + Rw + 2.0 * N * N / G
    det = a14 * a23 - Rw * Rw
    # ∂i_b/∂r_c of the 2×2 solve, r_14 = u + (N/G)(z_1 + z_4), r_23 = u + (N/G)(z_2 + z_3)
    di = ((a23 / det, -Rw / det), (-Rw / det, a14 / det))
    for k in range(4):
        b = BRANCH_OF_MAGNET[k]
        Ju[k] = N * (di[b][0] + di[b][1]) / G
        for l in range(4):
            c = BRANCH_OF_MAGNET[l]
            Jz[k, l] = N * di[b][c] * (N / G) / G - (1.0 / G if k == l else 0.0)


@njit
def _full_circuit_rows(phi, R_eff, u, N, G, R14, R23, Rw):
    phidot = np.empty(phi.shape)
    i = np.empty((phi.shape[0], 2))
    for r in range(phi.shape[0]):
        full_circuit_row_k(phi[r], R_eff[r], u[r], N, G, R14, R23, Rw, phidot[r], i[r])
    return phidot, i


def full_circuit_rates(phi, R_eff, u_B, magnet: MagnetCircuit, supply: SupplyCircuit):
    """Flux rates φ̇ (…,4) and branch currents (i_14, i_23) (…,2) of the full frame."""
    phi = np.asarray(phi, dtype=float)
    R_eff = np.asarray(R_eff, dtype=float)
    u = np.asarray(u_B, dtype=float)
    lead = np.broadcast_shapes(phi.shape[:-1], R_eff.shape[:-1], u.shape)
    p2 = np.ascontiguousarray(np.broadcast_to(phi, lead + (4,))).reshape(-1, 4)
    r2 = np.ascontiguousarray(np.broadcast_to(R_eff, lead + (4,))).reshape(-1, 4)
    u1 = np.ascontiguousarray(np.broadcast_to(u, lead)).reshape(-1)
    R14, R23 = supply.branch_resistances
    phidot, i = _full_circuit_rows(p2, r2, u1, float(magnet.turns), float(magnet.G_S), R14, R23,
                                   float(supply.R_w_ohm))
    return phidot.reshape(lead + (4,)), i.reshape(lead + (2,))


def full_circuit_matrix(R_eff, magnet: MagnetCircuit, supply: SupplyCircuit):
    """The 6×6 matrix A and the flux-dependent right-hand side map of the full
    circuit, A·(φ̇_1..4, i_14, i_23) = b; used by tests and the linearization."""
    N, G = magnet.turns, magnet.G_S
    Rb = supply.branch_resistances
    Rw = supply.R_w_ohm
    A = np.zeros((6, 6))
    for k in range(4):
        A[k, k] = G
        A[k, 4 + BRANCH_OF_MAGNET[k]] = -N
    for b, (k1, k2) in enumerate(((0, 3), (1, 2))):
        A[4 + b, k1] = N
        A[4 + b, k2] = N
        A[4 + b, 4 + b] = Rb[b] + Rw
        A[4 + b, 4 + 1 - b] = Rw
    return A


def quarter_equivalent(supply: SupplyCircuit):
    """Per-magnet equivalent (u_q/u_B, R_el) of the full circuit: u_q = u_B/2,
    R_el = R_b/2 + R_w with R_b the mean branch resistance (identical magnets
    in phase and equal branches give identical fluxes)."""
    R14, R23 = supply.branch_resistances
    return 0.5, 0.25 * (R14 + R23) + supply.R_w_ohm


@njit
def quarter_circuit_k(phi, R_eff, u_B, N, G, frac, R_el):
    """Scalar kernel of :func:`quarter_circuit_rate`: returns (φ̇, i)."""
    u = frac * u_B
    phidot = (N * u / R_el - R_eff * phi) / (G + N * N / R_el)
    return phidot, (u - N * phidot) / R_el


@njit
def quarter_circuit_jac_k(N, G, frac, R_el):
    """Derivatives of the φ̇ of :func:`quarter_circuit_k` (linear in z = R_eff φ and u_B):
    returns (∂φ̇/∂z, ∂φ̇/∂u_B)."""
    den = G + N * N / R_el
    return -1.0 / den, N * frac / R_el / den


@njit
def _quarter_circuit_arr(phi, R_eff, u_B, N, G, frac, R_el):
    phidot = np.empty(phi.size)
    i = np.empty(phi.size)
    for k in range(phi.size):
        phidot[k], i[k] = quarter_circuit_k(phi[k], R_eff[k], u_B[k], N, G, frac, R_el)
    return phidot, i


def quarter_circuit_rate(phi, R_eff, u_B, magnet: MagnetCircuit, supply: SupplyCircuit):
    """Flux rate and current of the quarter circuit u_q − R_el i = N φ̇, N i = G φ̇ + R_eff φ.

    u_B is the full supply voltage; the quarter sees u_B/2 (quarter_equivalent).
    """
    frac, R_el = quarter_equivalent(supply)
    shape, (p, r, u) = flat(phi, R_eff, u_B)
    phidot, i = _quarter_circuit_arr(p, r, u, float(magnet.turns), float(magnet.G_S), float(frac), float(R_el))
    return unflat(phidot, shape), unflat(i, shape)


def quarter_time_constant(R_eff, magnet: MagnetCircuit, supply: SupplyCircuit):
    """Current/flux time constant τ = (G + N²/R_el)/R_eff of a magnet (quarter circuit)."""
    _, R_el = quarter_equivalent(supply)
    return (magnet.G_S + magnet.turns**2 / R_el) / np.asarray(R_eff)


def full_time_constants(R_eff, magnet: MagnetCircuit, supply: SupplyCircuit):
    """Time constants of the linear full circuit at frozen geometry: −1/eig of
    ∂φ̇/∂φ (4 values, ascending)."""
    R_eff = np.asarray(R_eff, dtype=float)
    J = np.zeros((4, 4))
    base, _ = full_circuit_rates(np.zeros(4), R_eff, 0.0, magnet, supply)
    for k in range(4):
        e = np.zeros(4)
        e[k] = 1.0
        J[:, k] = full_circuit_rates(e, R_eff, 0.0, magnet, supply)[0] - base
    return np.sort(-1.0 / np.linalg.eigvals(J).real)
