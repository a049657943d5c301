"""Electric supply circuits coupled to the magnet fluxes (MODEL §3; variants docs/model.md §3).

Per magnet k:  N i_b(k) = G φ̇_k + R_eff,k φ_k   (from electromagnetics.mec)
Full frame, reference wiring "series_branches", branch b = {k1, k2} ∈ {14, 23}:
    u_b − R_w (i_14 + i_23) = R_b i_b + N (φ̇_k1 + φ̇_k2),   u_b = u_B (+ Δu_b of active control).
The six unknowns (φ̇_1..4, i_14, i_23) form a linear system; eliminating
φ̇_k = (N i_b − R_eff,k φ_k)/G leaves a 2×2 system for the currents, solved
exactly (same result as the 6×6 solve, see tests).

Wiring variants (``SupplyCircuit.wiring``), the same coils R_c,k = R_b(k)/2 re-connected:
"diagonal" (branches 13, 24 in series, on one supply), "parallel" (all four coils
behind the shared wiring R_w), "individual" (four supplies, each with its own lead
R_w). In general: branches b of n_c,b coils in series, fed by source s(b), branches
of one wiring group sharing R_w:
    u_s(b) − R_w Σ_{b'∈group(b)} i_b' = R_b i_b + N Σ_{k∈b} φ̇_k,
i.e. (R_b + n_c,b N²/G) i_b + R_w Σ_{group} i_b' = u_s(b) + (N/G) Σ_{k∈b} R_eff,k φ_k:
a constant matrix, inverted once (``circuit_params``).

Current regulation (``SupplyCircuit.regulation = "current"``): each source is a
chopper regulating its current I_s = Σ_{b∈s} i_b to i*_s = g_s u_B (g_s: the
steady current per volt of the voltage-fed circuit, so the steady states stay)
with the internal-model controller C(s) = ω_c Z_s(s)/s of the nominal source
impedance Z_s(s) = R_L,s + L_N,s s/(G s + R_eff0) (R_L,s = 1/g_s, L_N,s = n_c N²/n_par,s,
R_eff0 the magnets' reluctance at standstill, centred): at that design point the
loop I_s/i*_s = ω_c/(s + ω_c) exactly (test). In states (two per source, after the
fluxes): ξ̇_s = e_s, ζ̇_s = (ω_c L_N,s e_s − R_eff0 ζ_s)/G, e_s = i*_s − I_s,
u_s = clip(ω_c R_L,s ξ_s + ζ_s, −U_max, U_max) (the voltage limit), ξ frozen while
saturated in the direction of e (conditional integration: no wind-up).

Quarter model: u − R_el i = N φ̇ (MODEL §3), with the per-magnet equivalent
(u_q/u_B, R_el) of the full circuit (``quarter_equivalent``).
The kernels ``*_k`` are the single implementation (numba-jitted when available).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from ._jit import flat, njit, unflat
from .params import REGULATIONS, WIRINGS, MagnetCircuit, SupplyCircuit

BRANCH_OF_MAGNET = np.array([0, 1, 1, 0])  # magnets 1,2,3,4 -> branch 14 (0) / 23 (1)


@njit
def series_branches_row_k(phi, R_eff, u14, u23, N, G, R14, R23, Rw, phidot, i):
    """The reference circuit (branches 14, 23 on one supply) with the branch voltages u14, u23:
    writes φ̇ into phidot (4,) and (i_14, i_23) into i (2,)."""
    a14 = R14 + Rw + 2.0 * N * N / G
    a23 = R23 + Rw + 2.0 * N * N / G
    r14 = u14 + N / G * (R_eff[0] * phi[0] + R_eff[3] * phi[3])
    r23 = u23 + N / G * (R_eff[1] * phi[1] + R_eff[2] * phi[2])
    det = a14 * a23 - Rw * Rw
    i[0] = (a23 * r14 - Rw * r23) / det
    i[1] = (a14 * r23 - Rw * r14) / det
    for k in range(4):
        phidot[k] = (N * i[BRANCH_OF_MAGNET[k]] - R_eff[k] * phi[k]) / G


@njit
def full_circuit_row_k(phi, R_eff, u, N, G, R14, R23, Rw, phidot, i):
    """Kernel of :func:`full_circuit_rates` for one frame of the reference wiring: phi, R_eff (4,),
    u scalar; writes φ̇ into phidot (4,) and (i_14, i_23) into i (2,)."""
    series_branches_row_k(phi, R_eff, u, u, N, G, R14, R23, Rw, phidot, i)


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


# ------------------------------------------------------------------ general wiring / regulation
# circuit parameter array cp (float64), built by circuit_params
_C_WIRE, _C_REG, _C_NB, _C_NS, _C_N, _C_G, _C_RW, _C_UMAX, _C_WC, _C_REFF0 = range(10)
_C_BOM = 10   # branch of each magnet (4)
_C_SOB = 14   # source of each branch (4)
_C_NC = 18    # coils in series per branch (4)
_C_RL = 22    # loop resistance R_L,s = 1/g_s per source (4)
_C_LN = 26    # loop coupling L_N,s = n_c N²/n_par,s per source (4)
_C_GS = 30    # steady current per volt g_s per source (4)
_C_H = 34     # H = A⁻¹ of the branch-current system (4×4, row major)
_C_RB = 50    # branch resistances R_b (4)
CP_SIZE = 54

WIRING_BRANCHES = {  # branch of magnet 1..4, source of each branch, wiring group of each branch
    "series_branches": ((0, 1, 1, 0), (0, 1), (0, 0)),
    "diagonal": ((0, 1, 0, 1), (0, 1), (0, 0)),
    "parallel": ((0, 1, 2, 3), (0, 0, 0, 0), (0, 0, 0, 0)),
    "individual": ((0, 1, 2, 3), (0, 1, 2, 3), (0, 1, 2, 3)),
}
SOURCE_NAMES = {"series_branches": ("14", "23"), "diagonal": ("13", "24"), "parallel": ("all",),
                "individual": ("1", "2", "3", "4")}
BRANCH_NAMES = {"series_branches": ("14", "23"), "diagonal": ("13", "24"), "parallel": ("1", "2", "3", "4"),
                "individual": ("1", "2", "3", "4")}


def topology(supply: SupplyCircuit):
    """(branch of magnet (4,), source of branch (n_b,), group of branch (n_b,), R_b (n_b,), coils per
    branch (n_b,)) of the wiring; the coils R_c,k = R_b(k)/2 of the reference re-connected."""
    bom, sob, gob = (np.asarray(a, dtype=np.int64) for a in WIRING_BRANCHES[supply.wiring])
    Rc = np.asarray(supply.coil_resistances, dtype=float)
    nb = int(sob.size)
    if supply.wiring == "series_branches":
        Rb = np.asarray(supply.branch_resistances, dtype=float)
    else:
        Rb = np.array([Rc[bom == b].sum() for b in range(nb)])
    nc = np.array([int(np.sum(bom == b)) for b in range(nb)], dtype=np.int64)
    return bom, sob, gob, Rb, nc


def n_sources(supply: SupplyCircuit) -> int:
    """Number of independent source voltages (the inputs of active control)."""
    return len(SOURCE_NAMES[supply.wiring])


def n_branches(supply: SupplyCircuit) -> int:
    return len(BRANCH_NAMES[supply.wiring])


def n_loop_states(supply: SupplyCircuit) -> int:
    """Electrical states beyond the four fluxes: two per current-regulated source, else 0."""
    return 2 * n_sources(supply) if supply.regulation == "current" else 0


def steady_conductances(supply: SupplyCircuit):
    """Steady branch currents per volt (n_b,) of the resistive network (φ̇ = 0, every source at 1 V):
    R_b i_b + R_w Σ_{group} i_b' = 1, and per source g_s = Σ_{b∈s} i_b (n_s,)."""
    bom, sob, gob, Rb, nc = topology(supply)
    nb = sob.size
    A = np.diag(Rb) + supply.R_w_ohm * (gob[:, None] == gob[None, :])
    ib = np.linalg.solve(A, np.ones(nb))
    ns = n_sources(supply)
    return ib, np.array([ib[sob == s].sum() for s in range(ns)])


def circuit_params(magnet: MagnetCircuit, supply: SupplyCircuit, R_eff_design: float = 0.0) -> np.ndarray:
    """The kernel argument cp (CP_SIZE,) of a wiring and regulation; R_eff_design (1/H): the magnets'
    effective reluctance at the current loop's design point (standstill, centred; needed for
    regulation = "current").  Memoized per (magnet, supply, R_eff_design) (frozen parameter
    sets): the reduced models evaluate the circuit once per rhs call; a copy is returned."""
    return _circuit_params(magnet, supply, float(R_eff_design)).copy()


@lru_cache(maxsize=64)
def _circuit_params(magnet: MagnetCircuit, supply: SupplyCircuit, R_eff_design: float) -> np.ndarray:
    bom, sob, gob, Rb, nc = topology(supply)
    N, G = float(magnet.turns), float(magnet.G_S)
    nb, ns = int(sob.size), n_sources(supply)
    reg = REGULATIONS.index(supply.regulation)
    if reg == 1 and not (np.isfinite(R_eff_design) and R_eff_design > 0):
        raise ValueError(f"circuit_params: current regulation needs the design reluctance R_eff_design > 0, "
                         f"got {R_eff_design!r}")
    cp = np.zeros(CP_SIZE)
    cp[_C_WIRE], cp[_C_REG], cp[_C_NB], cp[_C_NS] = WIRINGS.index(supply.wiring), reg, nb, ns
    cp[_C_N], cp[_C_G], cp[_C_RW] = N, G, float(supply.R_w_ohm)
    cp[_C_UMAX] = float(supply.voltage_limit_V)
    cp[_C_WC] = 2.0 * np.pi * float(supply.current_bandwidth_hz)
    cp[_C_REFF0] = float(R_eff_design)
    cp[_C_BOM:_C_BOM + 4] = bom
    cp[_C_SOB:_C_SOB + nb] = sob
    cp[_C_NC:_C_NC + nb] = nc
    _, g = steady_conductances(supply)
    cp[_C_GS:_C_GS + ns] = g
    cp[_C_RL:_C_RL + ns] = 1.0 / g
    for s in range(ns):
        br = np.flatnonzero(sob == s)
        cp[_C_LN + s] = nc[br].mean() * N * N / br.size
    A = np.diag(Rb + nc * N * N / G) + float(supply.R_w_ohm) * (gob[:, None] == gob[None, :])
    H = np.zeros((4, 4))
    H[:nb, :nb] = np.linalg.inv(A)
    cp[_C_H:_C_H + 16] = H.reshape(16)
    cp[_C_RB:_C_RB + nb] = Rb
    return cp


@njit
def _source_voltages(cp, u_B, du, xe, usrc, sat):
    """Source voltages: u_B (+ Δu_s of active control) with voltage regulation; the chopper outputs
    clip(ω_c R_L,s ξ_s + ζ_s, ±U_max) with current regulation (sat_s = ±1 while clipped)."""
    ns = int(cp[_C_NS])
    U = cp[_C_UMAX]
    for s in range(ns):
        sat[s] = 0.0
        if cp[_C_REG] == 0.0:
            usrc[s] = u_B + du[s] if du.size > 0 else u_B
        else:
            cmd = cp[_C_WC] * cp[_C_RL + s] * xe[s] + xe[ns + s]
            if cmd > U:
                usrc[s], sat[s] = U, 1.0
            elif cmd < -U:
                usrc[s], sat[s] = -U, -1.0
            else:
                usrc[s] = cmd


@njit
def circuit_row_k(cp, phi, R_eff, u_B, du, xe, rates, i):
    """Electrical rates of one frame for any wiring and regulation: phi, R_eff (4,), u_B scalar,
    du (n_s,) or empty (control offsets of the source voltages, voltage regulation), xe (n_loop,)
    loop states; writes (φ̇ (4), ẋe (n_loop)) into rates and the branch currents into i (n_b,).
    The reference wiring with voltage regulation is :func:`series_branches_row_k`."""
    nb, ns = int(cp[_C_NB]), int(cp[_C_NS])
    N, G = cp[_C_N], cp[_C_G]
    usrc = np.empty(ns)
    sat = np.empty(ns)
    _source_voltages(cp, u_B, du, xe, usrc, sat)
    if cp[_C_WIRE] == 0.0 and cp[_C_REG] == 0.0:   # the reference: its own 2×2 solve (bit-identical)
        series_branches_row_k(phi, R_eff, usrc[0], usrc[1], N, G, cp[_C_RB], cp[_C_RB + 1], cp[_C_RW], rates, i)
        return
    r = np.empty(nb)
    for b in range(nb):
        r[b] = usrc[int(cp[_C_SOB + b])]
    for k in range(4):
        r[int(cp[_C_BOM + k])] += N / G * (R_eff[k] * phi[k])
    for b in range(nb):
        acc = 0.0
        for c in range(nb):
            acc += cp[_C_H + 4 * b + c] * r[c]
        i[b] = acc
    for k in range(4):
        rates[k] = (N * i[int(cp[_C_BOM + k])] - R_eff[k] * phi[k]) / G
    if cp[_C_REG] == 1.0:
        for s in range(ns):
            I = 0.0
            for b in range(nb):
                if int(cp[_C_SOB + b]) == s:
                    I += i[b]
            e = cp[_C_GS + s] * u_B - I
            frozen = (sat[s] > 0.0 and e > 0.0) or (sat[s] < 0.0 and e < 0.0)
            rates[4 + s] = 0.0 if frozen else e
            rates[4 + ns + s] = (cp[_C_WC] * cp[_C_LN + s] * e - cp[_C_REFF0] * xe[ns + s]) / G


@njit
def circuit_jac_k(cp, phi, R_eff, u_B, du, xe, Jz, Jx, Ju, Jd):
    """Derivatives of :func:`circuit_row_k` (linear in z_k = R_eff,k φ_k, the loop states and the
    voltages, piecewise where the chopper clips): with n_e = 4 + n_loop electrical rates, writes
    Jz[a, l] = ∂rate_a/∂z_l (n_e, 4), Jx[a, c] = ∂rate_a/∂xe_c (n_e, n_loop), Ju[a] = ∂rate_a/∂u_B
    (n_e,) and Jd[a, s] = ∂rate_a/∂Δu_s (n_e, n_s; the input matrix of active control, zero with
    current regulation)."""
    nb, ns = int(cp[_C_NB]), int(cp[_C_NS])
    N, G = cp[_C_N], cp[_C_G]
    reg = cp[_C_REG]
    nx = 2 * ns if reg == 1.0 else 0
    usrc = np.empty(ns)
    sat = np.empty(ns)
    _source_voltages(cp, u_B, du, xe, usrc, sat)
    # branch currents i = H (P u_src + (N/G) S z): di/dz (nb, 4), di/du_src (nb, ns)
    diz = np.zeros((nb, 4))
    diu = np.zeros((nb, ns))
    for b in range(nb):
        for l in range(4):
            diz[b, l] = cp[_C_H + 4 * b + int(cp[_C_BOM + l])] * (N / G)
        for c in range(nb):
            diu[b, int(cp[_C_SOB + c])] += cp[_C_H + 4 * b + c]
    # du_src/dxe (ns, nx): ω_c R_L,s on ξ_s, 1 on ζ_s while not clipped
    dux = np.zeros((ns, nx))
    if reg == 1.0:
        for s in range(ns):
            if sat[s] == 0.0:
                dux[s, s] = cp[_C_WC] * cp[_C_RL + s]
                dux[s, ns + s] = 1.0
    Jz[:, :] = 0.0
    Jx[:, :] = 0.0
    Ju[:] = 0.0
    Jd[:, :] = 0.0
    for k in range(4):
        bk = int(cp[_C_BOM + k])
        for l in range(4):
            Jz[k, l] = N * diz[bk, l] / G - (1.0 / G if k == l else 0.0)
        for s in range(ns):
            c = N * diu[bk, s] / G      # ∂φ̇_k/∂u_src,s
            if reg == 0.0:
                Ju[k] += c
                Jd[k, s] = c
            else:
                for m in range(nx):
                    Jx[k, m] += c * dux[s, m]
    if reg == 1.0:
        # currents and errors: e_s = g_s u_B − I_s, I_s = Σ_{b∈s} i_b
        i = np.empty(nb)
        rates = np.empty(4 + nx)
        circuit_row_k(cp, phi, R_eff, u_B, du, xe, rates, i)
        for s in range(ns):
            dIz = np.zeros(4)
            dIx = np.zeros(nx)
            for b in range(nb):
                if int(cp[_C_SOB + b]) == s:
                    for l in range(4):
                        dIz[l] += diz[b, l]
                    for s2 in range(ns):
                        for m in range(nx):
                            dIx[m] += diu[b, s2] * dux[s2, m]
            I = 0.0
            for b in range(nb):
                if int(cp[_C_SOB + b]) == s:
                    I += i[b]
            e = cp[_C_GS + s] * u_B - I
            act = 0.0 if ((sat[s] > 0.0 and e > 0.0) or (sat[s] < 0.0 and e < 0.0)) else 1.0
            kz = cp[_C_WC] * cp[_C_LN + s] / G
            for l in range(4):
                Jz[4 + s, l] = -act * dIz[l]
                Jz[4 + ns + s, l] = -kz * dIz[l]
            for m in range(nx):
                Jx[4 + s, m] = -act * dIx[m]
                Jx[4 + ns + s, m] = -kz * dIx[m]
            Jx[4 + ns + s, ns + s] += -cp[_C_REFF0] / G
            Ju[4 + s] = act * cp[_C_GS + s]
            Ju[4 + ns + s] = kz * cp[_C_GS + s]


@njit
def _circuit_rows(cp, phi, R_eff, u, du, xe, nx, nb):
    rates = np.empty((phi.shape[0], 4 + nx))
    i = np.empty((phi.shape[0], nb))
    for r in range(phi.shape[0]):
        circuit_row_k(cp, phi[r], R_eff[r], u[r], du[r], xe[r], rates[r], i[r])
    return rates, i


def circuit_rates(x_el, R_eff, u_B, magnet: MagnetCircuit, supply: SupplyCircuit, *, R_eff_design: float = 0.0,
                  du=None):
    """Electrical rates (…, 4 + n_loop) and branch currents (…, n_b) of the full frame for any
    wiring and regulation: x_el = (φ_1..4, loop states) (…, 4 + n_loop), R_eff (…, 4), u_B (…),
    du (…, n_s) control offsets of the source voltages (voltage regulation)."""
    nx = n_loop_states(supply)
    nb = n_branches(supply)
    ns = n_sources(supply)
    cp = circuit_params(magnet, supply, R_eff_design)
    x_el = np.asarray(x_el, dtype=float)
    R_eff = np.asarray(R_eff, dtype=float)
    u = np.asarray(u_B, dtype=float)
    if x_el.shape[-1] != 4 + nx:
        raise ValueError(f"x_el: last axis {x_el.shape[-1]}, expected 4 + {nx} (fluxes, loop states) for "
                         f"supply.regulation = {supply.regulation!r}")
    d = np.zeros(u.shape + (0,)) if du is None else np.asarray(du, dtype=float)
    lead = np.broadcast_shapes(x_el.shape[:-1], R_eff.shape[:-1], u.shape, d.shape[:-1])
    X = np.ascontiguousarray(np.broadcast_to(x_el, lead + (4 + nx,))).reshape(-1, 4 + nx)
    R2 = np.ascontiguousarray(np.broadcast_to(R_eff, lead + (4,))).reshape(-1, 4)
    u1 = np.ascontiguousarray(np.broadcast_to(u, lead)).reshape(-1)
    nrow = int(np.prod(lead, dtype=np.int64))
    d2 = np.ascontiguousarray(np.broadcast_to(d, lead + d.shape[-1:])).reshape(nrow, d.shape[-1])
    if d2.shape[-1] not in (0, ns):
        raise ValueError(f"du: last axis {d2.shape[-1]}, expected {ns} sources ({supply.wiring})")
    rates, i = _circuit_rows(cp, np.ascontiguousarray(X[:, :4]), R2, u1, d2, np.ascontiguousarray(X[:, 4:]), nx, nb)
    return rates.reshape(lead + (4 + nx,)), i.reshape(lead + (nb,))


def circuit_jacobian(x_el, R_eff, u_B, magnet: MagnetCircuit, supply: SupplyCircuit, *, R_eff_design: float = 0.0,
                     du=None):
    """(∂rates/∂x_el (n_e, n_e), ∂rates/∂u_B (n_e,), ∂rates/∂Δu (n_e, n_s)) of one frame at frozen
    geometry (R_eff constant): the electrical block of the linearization, n_e = 4 + n_loop."""
    nx, ns = n_loop_states(supply), n_sources(supply)
    cp = circuit_params(magnet, supply, R_eff_design)
    x = np.asarray(x_el, dtype=float).reshape(4 + nx)
    R_eff = np.asarray(R_eff, dtype=float).reshape(4)
    d = np.zeros(0) if du is None else np.asarray(du, dtype=float).reshape(ns)
    ne = 4 + nx
    Jz, Jx, Ju, Jd = np.empty((ne, 4)), np.empty((ne, nx)), np.empty(ne), np.empty((ne, ns))
    circuit_jac_k(cp, np.ascontiguousarray(x[:4]), R_eff, float(u_B), d, np.ascontiguousarray(x[4:]), Jz, Jx, Ju, Jd)
    J = np.concatenate([Jz * R_eff[None, :], Jx], axis=1)
    return J, Ju, Jd


@njit
def _full_circuit_rows(phi, R_eff, u, N, G, R14, R23, Rw):
    phidot = np.empty(phi.shape)
    i = np.empty((phi.shape[0], 2))
    for r in range(phi.shape[0]):
        full_circuit_row_k(phi[r], R_eff[r], u[r], N, G, R14, R23, Rw, phidot[r], i[r])
    return phidot, i


def full_circuit_rates(phi, R_eff, u_B, magnet: MagnetCircuit, supply: SupplyCircuit):
    """Flux rates φ̇ (…,4) and branch currents (…, n_b) of the full frame with voltage regulation
    (reference wiring: (i_14, i_23)); a current-regulated supply has loop states: :func:`circuit_rates`."""
    if supply.regulation != "voltage":
        raise ValueError("full_circuit_rates: supply.regulation = 'current' has loop states; use circuit_rates")
    if supply.wiring != "series_branches":
        return circuit_rates(phi, R_eff, u_B, magnet, supply)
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
    """Per-magnet equivalent (u_q/u_B, R_el) of the full circuit (voltage-fed; identical magnets in
    phase and equal coils give identical fluxes): series branches (14/23 or 13/24): u_q = u_B/2,
    R_el = R̄_b/2 + R_w; parallel: u_q = u_B, R_el = R̄_c + 4 R_w; individual: u_q = u_B,
    R_el = R̄_c + R_w (R_b the mean branch, R_c = R_b/2 the mean coil resistance)."""
    R14, R23 = supply.branch_resistances
    Rc = 0.25 * (R14 + R23)
    if supply.wiring in ("series_branches", "diagonal"):
        return 0.5, Rc + supply.R_w_ohm
    if supply.wiring == "parallel":
        return 1.0, Rc + 4.0 * supply.R_w_ohm
    return 1.0, Rc + supply.R_w_ohm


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


def full_time_constants(R_eff, magnet: MagnetCircuit, supply: SupplyCircuit, R_eff_design: float | None = None):
    """Time constants of the linear full circuit at frozen geometry: −1/Re λ of the electrical block
    ∂(φ̇, ẋe)/∂(φ, xe) (4 values with voltage regulation, 4 + n_loop with current regulation;
    ascending). R_eff_design: the current loop's design point (default: the mean of R_eff)."""
    R_eff = np.asarray(R_eff, dtype=float)
    nx = n_loop_states(supply)
    Rd = float(np.mean(R_eff)) if R_eff_design is None else float(R_eff_design)
    x = np.zeros(4 + nx)
    J, _, _ = circuit_jacobian(x, R_eff, 0.0, magnet, supply, R_eff_design=Rd)
    return np.sort(-1.0 / np.linalg.eigvals(J).real)


def steady_loop_states(u_B: float, supply: SupplyCircuit) -> np.ndarray:
    """Loop states (n_loop,) of the steady state: e = 0, ζ_s = 0 and u_s = ω_c R_L,s ξ_s = u_B (the
    current reference is what u_B drives, so each chopper settles at u_B); empty with voltage regulation."""
    if supply.regulation != "current":
        return np.zeros(0)
    ns = n_sources(supply)
    _, g = steady_conductances(supply)
    wc = 2.0 * np.pi * float(supply.current_bandwidth_hz)
    return np.concatenate([float(u_B) * g / wc, np.zeros(ns)])   # ξ_s = u_B/(ω_c R_L,s), R_L,s = 1/g_s


def loop_state_names(supply: SupplyCircuit) -> tuple:
    """Names of the loop states (current regulation): ξ_s = ∫ e_s dt (A·s), then ζ_s (V), per source."""
    if supply.regulation != "current":
        return ()
    src = SOURCE_NAMES[supply.wiring]
    return tuple(f"xi_{s}_As" for s in src) + tuple(f"zeta_{s}_V" for s in src)


def source_voltages(cp, u_B: float, du, xe) -> np.ndarray:
    """The source voltages u_s (n_s,) of one frame (voltage regulation: u_B + Δu_s; current regulation:
    the chopper outputs of the loop states, after the voltage limit); cp from :func:`circuit_params`."""
    ns = int(cp[_C_NS])
    usrc, sat = np.empty(ns), np.empty(ns)
    d = np.zeros(0) if du is None or np.size(du) == 0 else np.ascontiguousarray(du, dtype=float).reshape(ns)
    _source_voltages(cp, float(u_B), d, np.ascontiguousarray(xe, dtype=float).reshape(-1), usrc, sat)
    return usrc


def source_currents(cp, i_branch) -> np.ndarray:
    """Source currents I_s = Σ_{b∈s} i_b (…, n_s) from the branch currents (…, n_b)."""
    i = np.asarray(i_branch, dtype=float)
    nb, ns = int(cp[_C_NB]), int(cp[_C_NS])
    sob = cp[_C_SOB:_C_SOB + nb].astype(int)
    return np.stack([i[..., sob == s].sum(axis=-1) for s in range(ns)], axis=-1)
