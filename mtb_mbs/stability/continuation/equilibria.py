"""Pseudo-arclength continuation of equilibria F(x, p) = 0 (H, LP, BP
detected and refined); see :mod:`mtb_mbs.stability.continuation`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mtb_mbs.stability.branch import Branch, SpecialPoint
from mtb_mbs.stability.continuation.corrector import _NoConvergence, _constraint, _mp_update, _predict
from mtb_mbs.stability.continuation.detection import _detect
from mtb_mbs.stability.continuation.options import ContinuationOptions
from mtb_mbs.stability.continuation.problem import ContinuationError, ContinuationProblem
from mtb_mbs.stability.eigen import critical_pair


@dataclass
class _EqPoint:
    z: np.ndarray
    tau: np.ndarray
    eig: np.ndarray
    vecs: np.ndarray
    det: float
    iters: int
    sec: np.ndarray | None = None


def _eq_scaled(problem):
    s = np.concatenate([problem.x_scale, [problem.p_scale]])
    n = problem.n

    def H(z):
        x, p = z[:n] * s[:n], z[n] * s[n]
        return problem.f(x, p) / problem.x_scale

    def Hz(z):
        x, p = z[:n] * s[:n], z[n] * s[n]
        J = np.empty((n, n + 1))
        J[:, :n] = problem.fx(x, p) * s[None, :n] / problem.x_scale[:, None]
        J[:, n] = problem.fp(x, p) * s[n] / problem.x_scale
        return J
    return s, H, Hz


def _eq_point(problem, z, tau_prev, Hz):
    n = problem.n
    s = np.concatenate([problem.x_scale, [problem.p_scale]])
    J = Hz(z)
    A = np.vstack([J, tau_prev[None, :]])
    rhs = np.zeros(n + 1); rhs[-1] = 1.0
    tau = np.linalg.solve(A, rhs)
    tau /= np.linalg.norm(tau)
    Jx = J[:, :n] * problem.x_scale[:, None] / s[None, :n]   # unscaled ∂F/∂x
    w, V = np.linalg.eig(Jx)
    return tau, w, V, float(np.linalg.det(np.vstack([J, tau[None, :]])))


def _newton_fixed_p(problem, p, x, tol, max_iter):
    """Equilibrium F(x, p) = 0 at fixed p (Newton, scaled step test)."""
    x = np.array(x, float)
    for _ in range(max_iter):
        dx = np.linalg.solve(problem.fx(x, p), -problem.f(x, p))
        x = x + dx
        if np.max(np.abs(dx) / problem.x_scale) < tol:
            return x
    raise ContinuationError(f"no equilibrium found at {problem.param_name} = {p:g} "
                            "(Newton did not converge from x_guess)")


def _track(prev, new, vecs=None):
    """Reorder ``new`` eigenvalues to follow ``prev`` (greedy nearest neighbour)."""
    if prev is None:
        order = np.lexsort((-new.imag, -new.real))
        return new[order], (None if vecs is None else vecs[:, order])
    idx = []
    free = list(range(len(new)))
    for lam in prev:
        j = min(free, key=lambda k: abs(new[k] - lam))
        idx.append(j); free.remove(j)
    idx = np.array(idx)
    return new[idx], (None if vecs is None else vecs[:, idx])


def continue_equilibria(problem: ContinuationProblem, v_start: float, v_end: float,
                        options: ContinuationOptions | None = None, x_guess=None) -> Branch:
    """Branch of equilibria F(x, p) = 0 from p = v_start towards v_end
    (pseudo-arclength; H, LP, BP detected and refined).  Measure: the state
    ``problem.measure`` (e.g. α0).  Stops at v_end, the option bounds, after
    ``max_steps`` or when the step falls below ``ds_min``."""
    o = options or ContinuationOptions()
    problem.check_p(v_start, "v_start"); problem.check_p(v_end, "v_end")
    if v_start == v_end:
        raise ContinuationError("v_start == v_end: nothing to continue")
    n = problem.n
    s, H, Hz = _eq_scaled(problem)
    direction = 1.0 if v_end > v_start else -1.0
    p_lo = max(min(v_start, v_end), o.p_min, problem.p_bounds[0])
    p_hi = min(max(v_start, v_end), o.p_max, problem.p_bounds[1])
    if problem.steady is not None:
        x0 = np.asarray(problem.steady(v_start, x_guess), float)
    else:
        x0 = _newton_fixed_p(problem, v_start, problem.x_guess if x_guess is None else x_guess,
                             o.newton_tol, 4 * o.max_newton_iter)
    z0 = np.concatenate([x0 / s[:n], [v_start / s[n]]])
    J0 = Hz(z0)
    dx = np.linalg.solve(J0[:, :n], -J0[:, n])
    tau0 = np.concatenate([dx, [1.0]]) * direction
    tau0 /= np.linalg.norm(tau0)

    def correct(z_pred, tau):
        z = z_pred.copy()
        d = tau
        for it in range(1, o.max_newton_iter + 1):
            J = Hz(z)
            d = _mp_update(o, J, d)
            row, c = _constraint(o, d, z, z_pred, n)
            r = np.concatenate([H(z), [c]])
            A = np.vstack([J, row[None, :]])
            dz = np.linalg.solve(A, -r)
            z = z + dz
            if not np.all(np.isfinite(z)):
                break
            if np.max(np.abs(dz)) < o.newton_tol:
                return z, it
        raise _NoConvergence

    def make(z, tau_prev, it, prev_eig):
        tau, w, V, det = _eq_point(problem, z, tau_prev, Hz)
        w, V = _track(prev_eig, w, V)
        return _EqPoint(z=z, tau=tau, eig=w, vecs=V, det=det, iters=it)

    def step_from(pt, ds):
        d, zp = _predict(o, pt, ds, n)
        zc, it = correct(zp, d)
        new = make(zc, pt.tau, it, pt.eig)
        new.sec = (zc - pt.z) / np.linalg.norm(zc - pt.z)
        return new

    def hopf_test(pt):
        c = critical_pair(pt.eig)
        return np.nan if c is None else float(pt.eig[c].real)

    tests = {"H": hopf_test, "LP": lambda pt: float(pt.tau[n]), "BP": lambda pt: pt.det}
    p_of = lambda pt: float(pt.z[n] * s[n])  # noqa: E731
    pts = [make(z0, tau0, 0, None)]
    special = []
    ds = o.ds
    reason = "max_steps"
    for _ in range(o.max_steps):
        cur = pts[-1]
        try:
            new = step_from(cur, ds)
        except (_NoConvergence, np.linalg.LinAlgError, ValueError):
            ds *= 0.5
            if ds < o.ds_min:
                reason = "step size below ds_min"
                break
            continue
        p_new = p_of(new)
        if not (p_lo - 1e-12 <= p_new <= p_hi + 1e-12):
            # land exactly on the window end (natural-parameter corrector)
            p_end = p_hi if p_new > p_hi else p_lo
            frac = (p_end - p_of(cur)) / (p_new - p_of(cur))
            landed = False
            if 0 < frac < 1:
                try:
                    xg = (cur.z[:n] + frac * (new.z[:n] - cur.z[:n])) * s[:n]
                    xe = _newton_fixed_p(problem, p_end, xg, o.newton_tol, 4 * o.max_newton_iter)
                    new = make(np.concatenate([xe / s[:n], [p_end / s[n]]]), cur.tau, 0, cur.eig)
                    landed = True
                except (ContinuationError, np.linalg.LinAlgError):
                    pass
            reason = "reached v_end" if abs(p_end - v_end) < 1e-12 else "parameter bound"
            if o.detect:
                if landed:
                    # the last point was solved at p_end, not reached by an arclength step: refine
                    # between cur and it in the parameter itself (p linear in the step variable), so
                    # that the bracket of the test functions is the one evaluated (an arclength step
                    # of frac·ds need not reach p_end where the state changes fast, e.g. near standstill)
                    p_c = p_of(cur)

                    def step_end(d, cur=cur, new=new, p_c=p_c, p_end=p_end):
                        t = d / ds
                        xg = (cur.z[:n] + t * (new.z[:n] - cur.z[:n])) * s[:n]
                        try:
                            xe = _newton_fixed_p(problem, p_c + t * (p_end - p_c), xg, o.newton_tol,
                                                 4 * o.max_newton_iter)
                        except ContinuationError:
                            raise _NoConvergence from None
                        return make(np.concatenate([xe / s[:n], [(p_c + t * (p_end - p_c)) / s[n]]]),
                                    cur.tau, 0, cur.eig)
                    special += _detect(tests, cur, new, len(pts) - 1, step_end, ds, p_of, o.refine_tol)
                else:
                    special += _detect(tests, cur, new, len(pts) - 1, lambda d: step_from(cur, d), ds,
                                       p_of, o.refine_tol)
            pts.append(new)
            break
        if o.detect:
            special += _detect(tests, cur, new, len(pts) - 1, lambda d: step_from(cur, d), ds,
                               p_of, o.refine_tol)
        pts.append(new)
        ds = min(ds * 1.5, o.ds_max) if new.iters <= 3 else max(ds * 0.7, o.ds_min)
    X = np.array([pt.z[:n] * s[:n] for pt in pts])
    P = np.array([p_of(pt) for pt in pts])
    sp_objs = []
    for label, pt, idx in special:
        x = pt.z[:n] * s[:n]
        per = np.nan
        vec = None
        if label == "H":
            c = critical_pair(pt.eig)
            per = 2 * np.pi / pt.eig[c].imag
            vec = pt.vecs[:, c]
        sp_objs.append(SpecialPoint(label=label, param=p_of(pt), measure=float(x[problem.measure]),
                                    period_s=per, index=idx, x=x, eigvec=vec, values=pt.eig))
    return Branch(kind="equilibrium", param_name=problem.param_name, param=P,
                  measure=X[:, problem.measure], stable=np.array([np.max(pt.eig.real) < 0 for pt in pts]),
                  values=[pt.eig for pt in pts], states=X,
                  arclength=np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(
                      np.array([pt.z for pt in pts]), axis=0), axis=1))]),
                  points=sp_objs, measure_name=problem.measure_name, stop_reason=reason)
