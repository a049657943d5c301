"""Time simulation at constant vehicle velocity (thesis §3.5) with
:func:`scipy.integrate.solve_ivp`; limit-cycle amplitude, mean attraction
force and stick share (MODEL §4: share of time with |v_r| < 2 ε_v).

The system must provide ``rhs(t, x, v_v)``; for the statistics also
``observables(X (N, k), v_v) -> {"F_z_total": (N,), "v_slip": (N, n_c)}``
and ``eps_v_m_per_s``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from mtb_mbs.stability.steady import VelocityError, steady_state

METHODS = ("LSODA", "Radau", "BDF", "RK45", "DOP853", "RK23")


@dataclass
class SimResult:
    t: np.ndarray          # (nt,)
    X: np.ndarray          # (nt, k)
    v_v: float
    x_steady: np.ndarray   # quasi-steady state at v_v
    method: str
    nfev: int


def simulate(system, v_v: float, t_end_s: float, *, x_init=None,
             perturbation: float = 1e-4, coord: int = 0, method: str = "LSODA",
             rtol: float = 1e-7, atol=None, max_step_s: float | None = None,
             n_out: int | None = None, u_func=None) -> SimResult:
    """Integrate from the quasi-steady state plus ``perturbation`` in
    coordinate ``coord`` (or from ``x_init``) over [0, t_end_s].

    ``method`` ∈ METHODS ('LSODA' and 'Radau'/'BDF' are stiff-capable; stick
    phases with a small ε_v are stiff).  Output on ``n_out`` equidistant
    points (default 2000 per second, at least 2000).  The result is checked
    for NaN/inf.
    """
    if method not in METHODS:
        raise ValueError(f"method = {method!r}; allowed: {', '.join(METHODS)}")
    if not (np.isfinite(t_end_s) and t_end_s > 0):
        raise ValueError(f"t_end_s = {t_end_s}: must be > 0")
    if not (np.isfinite(v_v) and v_v > 0):
        raise VelocityError(f"v_v = {v_v} m/s: time simulation needs v_v > 0")
    x_s = np.asarray(steady_state(system, v_v), float)
    if x_init is None:
        x_init = x_s.copy()
        sc = getattr(system, "x_scale", None)
        s = 1.0 if sc is None else float(np.asarray(sc)[coord])
        x_init[coord] += perturbation * s
    x_init = np.asarray(x_init, float)
    if atol is None:
        sc = getattr(system, "x_scale", None)
        atol = 1e-9 if sc is None else 1e-7 * np.asarray(sc, float)
    if n_out is None:
        n_out = max(2000, int(2000 * t_end_s))
    t_eval = np.linspace(0.0, t_end_s, n_out)
    f = (lambda t, x: system.rhs(t, x, v_v)) if u_func is None else \
        (lambda t, x: system.rhs(t, x, v_v, u_B=u_func(t, x)))
    kw = {} if max_step_s is None else {"max_step": max_step_s}
    sol = solve_ivp(f, (0.0, t_end_s), x_init, method=method, t_eval=t_eval,
                    rtol=rtol, atol=atol, **kw)
    if not sol.success or not np.all(np.isfinite(sol.y)):
        raise RuntimeError(f"time simulation failed at v_v = {v_v} m/s: {sol.message}")
    return SimResult(t=sol.t, X=sol.y.T, v_v=float(v_v), x_steady=x_s,
                     method=method, nfev=int(sol.nfev))


def limit_cycle_stats(system, sim: SimResult, *, coord: int = 0,
                      tail: float = 0.3) -> dict:
    """Statistics over the last ``tail`` fraction of the simulation:
    amplitude (half peak-to-peak of ``coord``), mean and quasi-steady total
    attraction force [N], stick share (max over contact points of the share
    of time with |v_r| < 2 ε_v), the smallest sliding speed |v_r| reached, and
    a growth indicator (amplitude of the last vs. the previous tail)."""
    if not 0 < tail <= 0.5:
        raise ValueError(f"tail = {tail}: allowed (0, 0.5]")
    n = len(sim.t)
    i0 = int((1 - tail) * n)
    y = sim.X[i0:, coord]
    y_prev = sim.X[int((1 - 2 * tail) * n):i0, coord]
    obs = system.observables(sim.X[i0:], sim.v_v)
    obs0 = system.observables(sim.x_steady[None, :], sim.v_v)
    eps = float(system.eps_v_m_per_s)
    stick = np.abs(obs["v_slip"]) < 2 * eps
    return {
        "amplitude": 0.5 * float(y.max() - y.min()),
        "amplitude_previous": 0.5 * float(y_prev.max() - y_prev.min()),
        "mean_attraction_N": float(np.mean(obs["F_z_total"])),
        "steady_attraction_N": float(obs0["F_z_total"][0]),
        "stick_share": float(np.max(np.mean(stick, axis=0))),
        "min_slip_speed_m_s": float(np.min(np.abs(obs["v_slip"]))),
    }
