"""Adaptive meshes for the collocation of periodic orbits (AUTO-07p's mesh
adaptation; Russell & Christiansen 1978, de Boor 1973).

The local error of degree-m collocation on an interval of width h is
≈ C h^{m+1} |u^{(m+1)}|.  It is equidistributed by placing the N mesh points
so that every interval carries the same share of

    Θ = ∫_0^1 ω(τ) dτ,   ω = |u^{(m+1)}(τ)|^{1/(m+1)},

with u^{(m+1)} estimated from the jumps of the (piecewise constant) m-th
derivative of the collocation polynomial between neighbouring intervals
(periodic), divided by the mean width of the two intervals.  The state is
measured in scaled units (x / x_scale), the norm is Euclidean over the
components.  A floor ``uniform`` · mean(ω) keeps a share of the intervals in
the smooth parts (e.g. the slow phase of a stick-slip cycle), so that the
stiff directions stay resolved there too.  The solution is carried over to
the new mesh by evaluating the old piecewise polynomial at the new nodes.
"""
from __future__ import annotations

from math import comb

import numpy as np

from mtb_mbs.stability.collocation import evaluate_piecewise, node_index, node_times


def mth_derivative(tau: np.ndarray, U: np.ndarray, m: int) -> np.ndarray:
    """The (constant) m-th derivative of the degree-m polynomial on every
    interval, (N, n): m-th forward difference of the m + 1 equally spaced
    nodes over (h/m)^m."""
    h = np.diff(tau)
    N = h.size
    coef = np.array([(-1) ** (m - i) * comb(m, i) for i in range(m + 1)], float)
    blocks = U[node_index(N, m)]                              # (N, m+1, n)
    return np.einsum("i,jin->jn", coef, blocks) / (h / m)[:, None] ** m


def monitor(tau: np.ndarray, U: np.ndarray, m: int, uniform: float = 0.0) -> np.ndarray:
    """Piecewise constant monitor ω_j (N,) of the equidistribution (module docstring)."""
    h = np.diff(tau)
    Dm = mth_derivative(tau, U, m)
    prev = np.concatenate([[h.size - 1], np.arange(h.size - 1)])   # periodic neighbour j − 1
    nxt = np.concatenate([np.arange(1, h.size), [0]])              # j + 1
    hm = 0.5 * (h + h[prev])                                  # mean width at mesh point j
    dD = Dm - Dm[prev]
    d = np.sqrt(np.einsum("jn,jn->j", dD, dD)) / hm           # |u^{(m+1)}| at mesh point j
    w = (0.5 * (d + d[nxt])) ** (1.0 / (m + 1))
    if uniform > 0:
        w = w + uniform * max(float(np.sum(w * h)), 1e-300)
    if not np.any(w > 0):
        w = np.ones_like(w)
    return w


def equidistribute(tau: np.ndarray, w: np.ndarray, N_new: int | None = None) -> np.ndarray:
    """New mesh (N_new + 1,) with equal ∫ω over every interval (ω piecewise
    constant on the old mesh)."""
    N_new = tau.size - 1 if N_new is None else int(N_new)
    h = np.diff(tau)
    cum = np.concatenate([[0.0], np.cumsum(w * h)])
    target = np.linspace(0.0, cum[-1], N_new + 1)
    new = np.interp(target, cum, tau)
    new[0], new[-1] = 0.0, 1.0
    return new


def remesh(tau: np.ndarray, U: np.ndarray, m: int, *, N_new: int | None = None,
           uniform: float = 0.05, others=()):
    """Adapted mesh for the solution (tau, U) and the solution (and every
    array of ``others``, e.g. the tangent's state part) interpolated onto it.
    Returns (tau_new, U_new, [others_new])."""
    new = equidistribute(tau, monitor(tau, U, m, uniform), N_new)
    t_nodes = node_times(new, m)
    U_new = evaluate_piecewise(tau, U, m, t_nodes[:-1])
    U_new = np.vstack([U_new, U_new[:1]])                   # u(1) = u(0): periodic node
    outs = []
    for V in others:
        Vn = evaluate_piecewise(tau, V, m, t_nodes[:-1])
        outs.append(np.vstack([Vn, Vn[:1]]))
    return new, U_new, outs


def imbalance(tau: np.ndarray, U: np.ndarray, m: int, uniform: float = 0.05) -> float:
    """max_j ∫_j ω / mean_j ∫_j ω: 1 on an equidistributed mesh; large when the
    solution's sharp features have moved away from where the mesh is fine."""
    q = monitor(tau, U, m, uniform) * np.diff(tau)
    return float(q.max() / q.mean())


def error_estimate(tau: np.ndarray, U: np.ndarray, m: int) -> float:
    """max_j h_j^{m+1} |u^{(m+1)}|_j (scaled units): an estimate of the
    largest local collocation error (up to the scheme's constant)."""
    h = np.diff(tau)
    w = monitor(tau, U, m, 0.0)
    return float(np.max((h * w) ** (m + 1)))
