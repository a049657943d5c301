"""Checks and metrics of the validation: a measured difference against its
tolerance (:class:`Check`), relative state differences, eigenvalue matching,
the dense scipy reference trajectory.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import linear_sum_assignment


KMH = 1.0 / 3.6

TOL_STEADY = 1e-6        # relative
TOL_EIG = 1e-4           # relative
TOL_HOPF_KMH = 0.1
TOL_FREQ_REL = 1e-3      # critical frequency at the Hopf points, relative
TOL_TIME = 1e-4          # relative L2


@dataclass
class Check:
    """One measured difference against its tolerance."""
    case: str
    quantity: str
    measured: float
    tolerance: float
    unit: str = "rel"
    detail: str = ""

    @property
    def passed(self) -> bool:
        return bool(np.isfinite(self.measured) and self.measured <= self.tolerance)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["passed"] = self.passed
        return d


# ------------------------------------------------------------------ measures
def rel_state_difference(x_a, x_b, n_mech: int, x_ref=None) -> float:
    """max over the groups (positions+velocities, fluxes) of ‖a − b‖/‖b − x_ref‖
    (x_ref = 0: states; x_ref = steady state: trajectories)."""
    a, b = np.atleast_2d(x_a), np.atleast_2d(x_b)
    r = np.zeros(b.shape[1]) if x_ref is None else np.asarray(x_ref)
    out = 0.0
    for sl in (slice(0, 2 * n_mech), slice(2 * n_mech, None)):
        den = np.linalg.norm(b[:, sl] - r[sl])
        out = max(out, float(np.linalg.norm(a[:, sl] - b[:, sl]) / max(den, 1e-300)))
    return out


def match_eigenvalues(lam_a, lam_b):
    """Pair the two spectra (min-cost assignment on |λ_a − λ_b|); returns
    (pairs (n, 2) complex, max relative difference |Δλ|/max(|λ|, 1 1/s))."""
    lam_a, lam_b = np.asarray(lam_a), np.asarray(lam_b)
    C = np.abs(lam_a[:, None] - lam_b[None, :])
    i, j = linear_sum_assignment(C)
    d = C[i, j] / np.maximum(np.abs(lam_a[i]), 1.0)
    return np.column_stack([lam_a[i], lam_b[j]]), float(d.max())


def dense_reference(system, v_v, x_init, t_end_s, rtol=1e-10):
    """scipy solve_ivp DOP853 (dense output) on the reduced model's own rhs."""
    atol = 1e-3 * rtol * np.asarray(system.x_scale, float)
    sol = solve_ivp(lambda t, x: system.rhs(t, x, v_v), (0.0, t_end_s), x_init, method="DOP853",
                    rtol=rtol, atol=atol, dense_output=True)
    if not sol.success:
        raise RuntimeError(f"scipy reference failed: {sol.message}")
    return sol
