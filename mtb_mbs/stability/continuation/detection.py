"""Special-point detection: sign changes of test functions between two
continuation points, refined by the secant method on the step length; the
Floquet test functions of PD and NS and the split of the trivial multiplier.
"""
from __future__ import annotations

import numpy as np

from mtb_mbs.stability.continuation.corrector import _NoConvergence


def _secant_refine(step, g0: float, g1: float, ds1: float, test, p_of, tol: float,
                   max_iter: int = 40):
    """Root of test(step(s)) for s in (0, ds1) (Illinois regula falsi);
    g0, g1 = test at s = 0 and s = ds1.  Returns the point at the root."""
    a, b, ga, gb = 0.0, ds1, g0, g1
    pa = None
    best = None
    side = 0
    for _ in range(max_iter):
        s = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
        if not (min(a, b) < s < max(a, b)):
            s = 0.5 * (a + b)
        try:
            pt = step(s)
        except _NoConvergence:
            s = 0.5 * (a + b)
            pt = step(s)
        gs = test(pt)
        best = pt
        if not np.isfinite(gs):
            break
        if np.sign(gs) == np.sign(gb):
            b, gb = s, gs
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a, ga = s, gs
            if side == +1:
                gb *= 0.5
            side = +1
        pn = p_of(pt)
        if pa is not None and abs(pn - pa) < tol:
            break
        pa = pn
        if gs == 0.0:
            break
    return best

def _detect(tests, cur, new, idx, step, ds, p_of, tol):
    out = []
    lp_here = False
    for label, fn in tests.items():
        g0, g1 = fn(cur), fn(new)
        if not (np.isfinite(g0) and np.isfinite(g1)) or g0 == 0 or np.sign(g0) == np.sign(g1):
            continue
        if label in ("LP", "LPC"):
            lp_here = True
        if label in ("BP", "BPC") and lp_here:
            continue
        try:
            pt = _secant_refine(step, g0, g1, ds, fn, p_of, tol)
        except (_NoConvergence, np.linalg.LinAlgError, ValueError):
            pt = new
        out.append((label, pt, idx))
    return out


def _pd_test(pt):
    return float(np.prod(pt.mult + 1.0).real)


def _ns_test(pt):
    m = pt.mult
    val = 1.0
    for i in range(len(m)):
        for j in range(i + 1, len(m)):
            val *= (m[i] * m[j] - 1.0)
    return float(np.real(val))


def _split_multipliers(M, fx0):
    """Floquet multipliers of M; the trivial one has its eigenvector along f(x0)."""
    w, V = np.linalg.eig(M)
    fn = fx0 / (np.linalg.norm(fx0) or 1.0)
    cosang = np.abs(fn @ V.conj()) / np.linalg.norm(V, axis=0)
    # trivial: eigenvector parallel to f; among near-parallel take the one nearest 1
    cand = np.flatnonzero(cosang > 0.9 * cosang.max())
    k = int(cand[np.argmin(np.abs(w[cand] - 1.0))])
    rest = np.delete(w, k)
    return w[k], rest[np.argsort(-np.abs(rest))]


def _drop_neutral_saddles(found):
    """Detected points without the "NS" sign changes of Π(μ_i μ_j − 1) that come
    from a real pair with μ_i μ_j = 1 (a neutral saddle, not a Neimark–Sacker
    point: no complex pair on the unit circle)."""
    return [(label, pt, idx) for label, pt, idx in found
            if label != "NS" or np.any((np.abs(pt.mult.imag) > 1e-8)
                                       & (np.abs(np.abs(pt.mult) - 1) < 1e-2))]
