"""Predictor (tangent or secant) and corrector conditions (pseudo-arclength,
Moore–Penrose, natural parameter) shared by the equilibrium and cycle
continuation (thesis §3.5.1 and its footnote).
"""
from __future__ import annotations

import numpy as np


class _NoConvergence(Exception):
    pass


#: corrector conditions: pseudo-arclength τ·(z − z_pred) = 0; Moore–Penrose
#: (MatCont, thesis §3.5.1 footnote: each Newton step orthogonal to the current
#: tangent, which is updated with the Jacobian); natural parameter p = p_pred.
CORRECTORS = ("arclength", "moore-penrose", "natural")


def _predict(o, pt, ds, ip):
    """Predictor direction d (unit, from the tangent or the secant) and z_pred.
    Natural-parameter steps move p by ds (scaled) along d."""
    d = pt.tau if (o.predictor == "tangent" or pt.sec is None) else pt.sec
    if o.corrector == "natural":
        if abs(d[ip]) < 1e-8:
            raise _NoConvergence          # at a fold: natural continuation cannot pass
        return d, pt.z + ds * d / abs(d[ip])
    return d, pt.z + ds * d


def _constraint(o, d, z, z_pred, ip):
    """(row, residual) of the extra equation of the corrector."""
    if o.corrector == "natural":
        row = np.zeros_like(z); row[ip] = 1.0
        return row, float(z[ip] - z_pred[ip])
    if o.corrector == "moore-penrose":
        return d, 0.0
    return d, float(d @ (z - z_pred))


def _mp_update(o, J, d):
    """Moore–Penrose: the tangent of the current Jacobian (oriented like d)."""
    if o.corrector != "moore-penrose":
        return d
    rhs = np.zeros(J.shape[0] + 1); rhs[-1] = 1.0
    t = np.linalg.solve(np.vstack([J, d[None, :]]), rhs)
    return t / np.linalg.norm(t)
