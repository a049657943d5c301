"""Continuation *options*: steps, bounds, tolerances, corrector and predictor."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtb_mbs.stability.continuation.corrector import CORRECTORS
from mtb_mbs.stability.continuation.problem import ContinuationError


@dataclass(frozen=True)
class ContinuationOptions:
    """Step control (arclength in scaled units z = (x/x_s, [T/T_0,] p/p_s)),
    parameter window, tolerances and detection switches; the budget of one
    continuation (``max_steps`` points, ``max_wall_s`` seconds: when it is
    exhausted the continuation stops with the partial branch and a stop_reason
    saying so) and, for cycles, the period bound ``period_max_s``."""
    ds: float = 0.05
    ds_min: float = 1e-5
    ds_max: float = 0.5
    p_min: float = -np.inf
    p_max: float = np.inf
    max_steps: int = 200
    newton_tol: float = 1e-9          # scaled Newton step
    max_newton_iter: int = 12
    detect: bool = True
    refine_tol: float = 1e-6          # |Δp| of the bisection/secant refinement (SI)
    rtol: float = 1e-10               # cycles: integrator tolerance (scaled atol = rtol)
    method: str = "DOP853"            # cycles: solve_ivp method
    corrector: str = "arclength"      # "arclength" | "moore-penrose" | "natural"
    predictor: str = "tangent"        # "tangent" | "secant"
    amplitude_stop: float = 1e-2      # cycles: stop below this amplitude (units of x_scale[measure])
    n_samples: int = 400              # cycles (shooting): samples per period for max/min/amplitude
    max_wall_s: float = 600.0         # budget: wall time of one continuation [s]
    period_max_s: float | None = None  # cycles: bound on the period (None: 20 × the start period)
    progress: bool = True             # tqdm progress bar

    def __post_init__(self):
        def bad(key, val, rng):
            raise ContinuationError(f"ContinuationOptions.{key} = {val!r}: allowed {rng}")
        for k in ("ds", "ds_min", "ds_max", "newton_tol", "refine_tol", "rtol", "amplitude_stop",
                  "max_wall_s"):
            v = getattr(self, k)
            if not (np.isfinite(v) and v > 0):
                bad(k, v, "finite > 0")
        if not self.ds_min <= self.ds <= self.ds_max:
            bad("ds", self.ds, f"[ds_min, ds_max] = [{self.ds_min}, {self.ds_max}]")
        if not self.p_min < self.p_max:
            bad("p_min", self.p_min, f"< p_max = {self.p_max}")
        for k in ("max_steps", "max_newton_iter", "n_samples"):
            if int(getattr(self, k)) < 1:
                bad(k, getattr(self, k), ">= 1")
        if self.period_max_s is not None and not (np.isfinite(self.period_max_s) and self.period_max_s > 0):
            bad("period_max_s", self.period_max_s, "None or finite > 0")
        if self.corrector not in CORRECTORS:
            bad("corrector", self.corrector, ", ".join(CORRECTORS))
        if self.predictor not in ("tangent", "secant"):
            bad("predictor", self.predictor, "tangent, secant")
        if self.method not in ("RK45", "DOP853", "Radau", "BDF", "LSODA", "RK23"):
            bad("method", self.method, "RK45, DOP853, Radau, BDF, LSODA, RK23")
