"""Periodic orbits and long simulations of the full 28-state model (issue 10 item 4; thesis
§3.5.2, Paper D).

* :func:`cycle_branch` — the cycles born at the upper Hopf point of the full model
  (:class:`mtb_mbs.mbs.full_system.FullSystem`, exact Jacobians at every Gauss point,
  ``rhs_jacobian_batch``) continued in v_v by collocation, with Floquet multipliers and the
  cost of the continuation (wall time, Jacobian evaluations, linear solves).
* :func:`constant_velocity_scenario` — the shipped critical braking scenario turned into a run
  at constant velocity without the [excitation] disturbance (the orbit check needs the
  autonomous system the orbit belongs to).
* :func:`run_from` — that scenario simulated from a given state (Exudyn DOPRI5, or the compiled
  RODAS4 for long records), states on the output grid.
* :func:`oscillation_of` — period (upward zero crossings of a coordinate about its mean,
  linearly interpolated) and half peak-to-peak amplitude over the last periods of a record.
* :func:`section` — Poincaré section Σ = {ψ_3 = ψ_3,0, ψ̇_3 > 0} of a record (thesis Eq. 13
  with the full model's corner yaw), points interpolated linearly between output samples.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from mtb_mbs.stability.continuation import (Collocation, ContinuationOptions, ContinuationProblem,
                                            continue_cycles, continue_equilibria)

KMH = 1.0 / 3.6
#: state indices of the full model x = (q, q̇, φ), q = (x_k, y_k, ψ_k)_{k=1..4}
PSI = (2, 5, 8, 11)
PSI_DOT = (14, 17, 20, 23)


def full_system(params):
    from mtb_mbs.mbs.full_system import FullSystem
    return FullSystem(params)


@dataclass
class FullBranch:
    system: object
    equilibria: object
    cycles: object
    wall_s: float


def cycle_branch(system, *, v_max_kmh: float = 30.0, v_min_kmh: float = 0.5, max_steps: int = 400,
                 ntst: int = 40, max_wall_s: float = 900.0, ds_max: float = 1.0,
                 progress: bool = False) -> FullBranch:
    """Equilibria from v_max to v_min (H points detected) and the cycle branch from the upper
    Hopf point of the full model, measured by the yaw of corner 1 (ψ_1)."""
    t0 = time.perf_counter()
    pb = ContinuationProblem.velocity(system, measure=PSI[0])
    eq = continue_equilibria(pb, v_max_kmh * KMH, v_min_kmh * KMH,
                             ContinuationOptions(ds=0.2, ds_max=1.0, progress=progress))
    H = eq.of("H")
    if not H:
        return FullBranch(system, eq, None, time.perf_counter() - t0)
    top = max(H, key=lambda h: h.param)
    cb = continue_cycles(pb, options=ContinuationOptions(ds=0.5, ds_max=ds_max, max_steps=max_steps,
                                                         p_min=0.5 * v_min_kmh * KMH, max_wall_s=max_wall_s,
                                                         progress=progress),
                         from_hopf=top, method=Collocation(ntst=ntst))
    return FullBranch(system, eq, cb, time.perf_counter() - t0)


def constant_velocity_scenario(v_kmh: float, duration_s: float, *, params=None, method: str = "DOPRI5",
                               rtol: float = 1e-8, atol: float = 1e-10, max_step_s: float = 1e-3,
                               output_rate_hz: float = 5000.0, base: str = "critical_braking"):
    """The shipped ``base`` scenario at constant v_kmh for duration_s, no disturbance, no current
    shutdown (``params`` replaces its parameter set when given)."""
    from mtb_mbs.model.disturbance import Disturbance
    from mtb_mbs.model.scenario import Manoeuvre, SolverOptions, load_scenario
    sc = load_scenario(base)
    man = Manoeuvre(initial_velocity_kmh=float(v_kmh), final_velocity_kmh=float(v_kmh), deceleration_m_s2=0.0,
                    duration_s=float(duration_s), current_shutdown_s=None, voltage_step_s=None,
                    initial_state="steady", perturbation_yaw_rad=0.0)
    sol = SolverOptions(method=method, rtol=rtol, atol=atol, max_step_s=max_step_s, min_step_s=1e-12,
                        output_rate_hz=output_rate_hz)
    return dataclasses.replace(sc, params=sc.params if params is None else params, manoeuvre=man,
                               solver=sol, excitation=Disturbance())


def run_from(scenario, x0):
    """(t, X (nt, 28), wall_s, real-time factor) of the scenario simulated from x0."""
    from mtb_mbs.mbs.simulate import run
    r = run(scenario, x0=np.asarray(x0, float), progress=False, postprocess=False)
    X = np.hstack([r.q, r.qd, r.phi])
    return r.t, X, r.wall_total_s, r.real_time_factor


def _crossings(t, y, level):
    """Upward crossings of y through level, linearly interpolated (times, indices k: y[k] < level <= y[k+1])."""
    s = y - level
    k = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    w = -s[k] / (s[k + 1] - s[k])
    return t[k] + w * (t[k + 1] - t[k]), k, w


def oscillation_of(t, y, n_periods: int = 10):
    """(mean period, half peak-to-peak amplitude) of y over its last n_periods periods."""
    tc, _, _ = _crossings(t, y, float(np.mean(y[len(y) // 2:])))
    if tc.size < n_periods + 1:
        raise ValueError(f"record has {tc.size} upward crossings; need {n_periods + 1}")
    tc = tc[-(n_periods + 1):]
    sel = (t >= tc[0]) & (t <= tc[-1])
    return float(np.mean(np.diff(tc))), 0.5 * float(np.ptp(y[sel]))


def section(t, X, *, coord: int = PSI[2], level: float | None = None):
    """Points (m, 28) and times of the record on Σ = {x[coord] = level, ẋ[coord] > 0}
    (default: ψ_3 about its mean; the upward direction is ẋ > 0 by construction)."""
    y = X[:, coord]
    lev = float(np.mean(y)) if level is None else float(level)
    tc, k, w = _crossings(t, y, lev)
    P = X[k] + w[:, None] * (X[k + 1] - X[k])
    return P, tc
