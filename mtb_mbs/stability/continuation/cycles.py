"""Pseudo-arclength shooting continuation of periodic orbits (LPC, PD, NS,
BPC detected; Floquet multipliers from the monodromy matrix); see
:mod:`mtb_mbs.stability.continuation`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from scipy.integrate import solve_ivp

from mtb_mbs.stability.branch import Branch, SpecialPoint
from mtb_mbs.stability.continuation.corrector import _NoConvergence, _constraint, _mp_update, _predict
from mtb_mbs.stability.continuation.detection import (_detect, _drop_neutral_saddles, _ns_test,
                                                      _pd_test, _split_multipliers)
from mtb_mbs.stability.continuation.options import ContinuationOptions
from mtb_mbs.stability.continuation.problem import ContinuationError, ContinuationProblem
from mtb_mbs.stability.continuation.cycles_collocation import (BudgetExhausted, Collocation,
                                                               continue_cycles_collocation,
                                                               budget_reason, orbit_guess,
                                                               parameter_bounds, progress_bar,
                                                               warn_partial)


@dataclass
class _CyclePoint:
    z: np.ndarray               # (x0/x_s, T/T_s, p/p_s)
    tau: np.ndarray
    J: np.ndarray               # (n+1, n+2) Jacobian of [shooting; phase] at z
    M: np.ndarray               # monodromy (unscaled)
    mult: np.ndarray            # non-trivial multipliers
    trivial: complex
    g_ref: np.ndarray           # phase-condition normal (scaled) used at this point
    u_ref: np.ndarray
    xmax: float
    xmin: float
    det: float
    iters: int
    sec: np.ndarray | None = None


class _Shooting:
    """Flow, monodromy and parameter sensitivity in scaled coordinates."""

    def __init__(self, problem, T_s, o: ContinuationOptions, bounds=None, T_max=np.inf,
                 deadline=np.inf):
        self.pb = problem
        self.n = problem.n
        self.xs = problem.x_scale
        self.ps = problem.p_scale
        self.Ts = T_s
        self.o = o
        self.bounds = problem.p_bounds if bounds is None else bounds
        self.T_max = T_max
        self.deadline = deadline

    def check(self, T, p):
        """Iterates outside the hard bounds fail the step; the wall-time budget
        (checked at every rhs call of the integrations) ends the continuation."""
        lo, hi = self.bounds
        if not (lo < p < hi) or not (0.0 < T < self.T_max):
            raise _NoConvergence
        self.budget()

    def budget(self):
        if time.perf_counter() > self.deadline:
            raise BudgetExhausted

    def flow(self, u0, T, p, dense=False):
        xs = self.xs

        def f(t, u):
            self.budget()
            return self.pb.f(u * xs, p) / xs
        sol = solve_ivp(f, (0.0, T), u0, method=self.o.method, rtol=self.o.rtol,
                        atol=self.o.rtol, dense_output=dense)
        if not sol.success:
            raise _NoConvergence
        return sol

    def variational(self, u0, T, p):
        """u(T), M̃ = S⁻¹ M S, w̃ = S⁻¹ ∂x/∂p p_s, and samples of x[measure]."""
        n, xs, ps = self.n, self.xs, self.ps
        pb = self.pb

        hp = 1e-6 * max(abs(p), ps)

        def f(t, y):
            self.budget()
            u = y[:n]
            x = u * xs
            F, A = pb.f_fx(x, p)
            A = A * xs[None, :] / xs[:, None]
            Fp = (pb.f(x, p + hp) - F) / hp          # forward difference, O(1e-6) relative
            Mt = y[n:n + n * n].reshape(n, n)
            w = y[n + n * n:]
            return np.concatenate([F / xs, (A @ Mt).ravel(), A @ w + Fp * ps / xs])
        y0 = np.concatenate([u0, np.eye(n).ravel(), np.zeros(n)])
        ts = np.linspace(0.0, T, self.o.n_samples + 1)
        sol = solve_ivp(f, (0.0, T), y0, method=self.o.method, rtol=self.o.rtol,
                        atol=self.o.rtol, t_eval=ts)
        if not sol.success:
            raise _NoConvergence
        y = sol.y[:, -1]
        xm = sol.y[pb.measure] * xs[pb.measure]
        return y[:n], y[n:n + n * n].reshape(n, n), y[n + n * n:], xm

    def residual(self, z, u_ref, g_ref):
        n = self.n
        u0, T, p = z[:n], z[n] * self.Ts, z[n + 1] * self.ps
        self.check(T, p)
        uT = self.flow(u0, T, p).y[:, -1]
        return np.concatenate([uT - u0, [g_ref @ (u0 - u_ref)]])

    def jacobian(self, z, u_ref, g_ref):
        n = self.n
        u0, T, p = z[:n], z[n] * self.Ts, z[n + 1] * self.ps
        self.check(T, p)
        uT, Mt, w, xm = self.variational(u0, T, p)
        J = np.zeros((n + 1, n + 2))
        J[:n, :n] = Mt - np.eye(n)
        J[:n, n] = self.pb.f(uT * self.xs, p) / self.xs * self.Ts
        J[:n, n + 1] = w
        J[n, :n] = g_ref
        M = Mt * self.xs[:, None] / self.xs[None, :]
        return J, M, xm, uT


def continue_cycles(problem: ContinuationProblem, v_start: float | None = None,
                    options: ContinuationOptions | None = None, *, from_hopf: SpecialPoint | None = None,
                    orbit=None, direction: float = -1.0, amplitude0: float | None = None,
                    method: str | Collocation = "collocation") -> Branch:
    """Branch of periodic orbits by pseudo-arclength continuation, by
    orthogonal collocation (``method`` = "collocation" or a
    :class:`~mtb_mbs.stability.continuation.cycles_collocation.Collocation`
    with its mesh; the default: stiff stick-slip cycles, AUTO-class speed) or
    by shooting (``method`` = "shooting": :func:`continue_cycles_shooting`).
    Arguments and results as :func:`continue_cycles_shooting`; the budget
    (options.max_steps, max_wall_s, period_max_s) applies to both."""
    if isinstance(method, Collocation):
        return continue_cycles_collocation(problem, v_start, options, from_hopf=from_hopf,
                                           orbit=orbit, direction=direction, amplitude0=amplitude0,
                                           method=method)
    if method == "collocation":
        return continue_cycles_collocation(problem, v_start, options, from_hopf=from_hopf,
                                           orbit=orbit, direction=direction, amplitude0=amplitude0)
    if method == "shooting":
        return continue_cycles_shooting(problem, v_start, options, from_hopf=from_hopf, orbit=orbit,
                                        direction=direction, amplitude0=amplitude0)
    raise ContinuationError(f"continue_cycles: method = {method!r}: allowed 'collocation', "
                            "'shooting' or a Collocation(ntst=, ncol=, ...)")


def continue_cycles_shooting(problem: ContinuationProblem, v_start: float | None = None,
                             options: ContinuationOptions | None = None, *,
                             from_hopf: SpecialPoint | None = None, orbit=None,
                             direction: float = -1.0, amplitude0: float | None = None) -> Branch:
    """Branch of periodic orbits by pseudo-arclength shooting continuation.

    Start either ``from_hopf`` (an ``"H"`` point of :func:`continue_equilibria`;
    first orbit x_H + ε Re(q e^{iωt}), ε from ``amplitude0`` [units of the
    measured state, default 2·x_scale]; the branch leaves the Hopf point along
    the amplitude, the parameter direction follows from the corrector) or from
    ``orbit`` at p = v_start: a :class:`~mtb_mbs.stability.periodic.PeriodicOrbit`
    or a tuple (x0, T); then ``direction`` (sign of dp at the start) orients
    the branch.  Measures: max of x[measure] over the orbit (``measure``),
    min (``measure_min``), half peak-to-peak (``amplitude``).  Stops when the
    amplitude falls below ``amplitude_stop`` (a Hopf point reached), at the
    parameter bounds, after ``max_steps`` or when the step falls below
    ``ds_min``, or on the budget (max_steps points, max_wall_s seconds: the
    partial branch, a stop_reason and a RuntimeWarning saying so).  Newton
    iterates may not leave the problem's range, the window [p_min, p_max]
    widened by its width, nor periods outside (0, 2 period_max_s) (default 20 × the
    start period).  Stability: all non-trivial multipliers inside the unit circle.
    """
    o = options or ContinuationOptions()
    t_start = time.perf_counter()
    n = problem.n
    xs = problem.x_scale
    if from_hopf is not None:
        if from_hopf.label != "H" or from_hopf.eigvec is None:
            raise ContinuationError("from_hopf: expected a Hopf point ('H') with its eigenvector")
        p0 = float(from_hopf.param)
        T0 = float(from_hopf.period_s)
        q = np.asarray(from_hopf.eigvec) / xs
        # normalise so that Re q has unit norm and Re q ⟂ Im q (phase of the orbit at t = 0)
        th = 0.5 * np.arctan2(-2 * (q.real @ q.imag), (q.real @ q.real - q.imag @ q.imag))
        q = q * np.exp(1j * th)
        q = q / np.linalg.norm(q.real)
        eps = (2.0 if amplitude0 is None else amplitude0 / xs[problem.measure])
        eps = eps / max(abs(q.real[problem.measure]), abs(q[problem.measure]), 1e-3)
        uH = from_hopf.x / xs
        u0 = uH + eps * q.real
        g = -q.imag / np.linalg.norm(q.imag)          # flow direction at t = 0
        u_ref = u0.copy()
    elif orbit is not None:
        if v_start is None:
            raise ContinuationError("continue_cycles: v_start is required with orbit=")
        p0 = float(v_start)
        x0, T0 = orbit_guess(orbit)
        u0 = x0 / xs
        fu = problem.f(x0, p0) / xs
        g = fu / np.linalg.norm(fu)
        u_ref = u0.copy()
    else:
        raise ContinuationError("continue_cycles: give from_hopf= or orbit= (with v_start)")
    problem.check_p(p0, "start parameter")
    if not (T0 > 0 and np.isfinite(T0)):
        raise ContinuationError(f"start period {T0!r}: must be finite > 0")
    p_lo, p_hi, h_lo, h_hi = parameter_bounds(problem, o)
    T_max = 20.0 * T0 if o.period_max_s is None else float(o.period_max_s)
    sh = _Shooting(problem, T0, o, bounds=(h_lo, h_hi), T_max=2.0 * T_max,
                   deadline=t_start + float(o.max_wall_s))
    amp_stop = o.amplitude_stop

    def newton(z_pred, tau, u_ref, g_ref, J, oc=o):
        """Chord Newton on [shooting; phase; arclength] with Jacobian J (n+1, n+2)."""
        z = z_pred.copy()
        fresh = J is None
        if J is None:
            J = sh.jacobian(z, u_ref, g_ref)[0]
        rn_old = np.inf
        d = tau
        for it in range(1, o.max_newton_iter + 1):
            d = _mp_update(oc, J, d)
            row, c = _constraint(oc, d, z, z_pred, n + 1)
            r = np.concatenate([sh.residual(z, u_ref, g_ref), [c]])
            A = np.vstack([J, row[None, :]])
            dz = np.linalg.solve(A, -r)
            step = np.max(np.abs(dz))
            if step > 0.5 * rn_old and not fresh:
                J = sh.jacobian(z, u_ref, g_ref)[0]
                fresh = True
                continue
            z = z + dz
            if step > 0.1 * rn_old and not fresh and step > 1e3 * o.newton_tol:
                J = sh.jacobian(z, u_ref, g_ref)[0]     # slow contraction: refresh
                fresh = True
            if not np.all(np.isfinite(z)):
                break
            if step < o.newton_tol:
                return z, it
            rn_old = step
        raise _NoConvergence

    def make(z, tau_prev, it, u_ref, g_ref):
        J, M, xm, uT = sh.jacobian(z, u_ref, g_ref)
        A = np.vstack([J, tau_prev[None, :]])
        rhs = np.zeros(n + 2); rhs[-1] = 1.0
        tau = np.linalg.solve(A, rhs)
        tau /= np.linalg.norm(tau)
        p = z[n + 1] * sh.ps
        triv, mult = _split_multipliers(M, problem.f(z[:n] * xs, p))
        det = float(np.linalg.det(np.vstack([J, tau[None, :]])))
        return _CyclePoint(z=z, tau=tau, J=J, M=M, mult=mult, trivial=triv, g_ref=g_ref,
                           u_ref=u_ref, xmax=float(xm.max()), xmin=float(xm.min()), det=det,
                           iters=it)

    def step_from(pt, ds):
        u_ref = pt.z[:n]
        fu = problem.f(u_ref * xs, pt.z[n + 1] * sh.ps) / xs
        g_ref = fu / np.linalg.norm(fu)
        Jr = pt.J.copy(); Jr[n, :n] = g_ref; Jr[n, n:] = 0.0
        d, zp = _predict(o, pt, ds, n + 1)
        zc, it = newton(zp, d, u_ref, g_ref, Jr)
        new = make(zc, pt.tau, it, u_ref, g_ref)
        new.sec = (zc - pt.z) / np.linalg.norm(zc - pt.z)
        return new

    # first point
    z0 = np.concatenate([u0, [1.0], [p0 / sh.ps]])
    try:
        if from_hopf is not None:
            # tangent at the Hopf point: along the amplitude (Re q), dT = dp = 0;
            # correct the first orbit with the arclength condition on the amplitude
            tau_h = np.concatenate([q.real / np.linalg.norm(q.real), [0.0, 0.0]])
            zp = z0
            zc, it = newton(zp, tau_h, u_ref, g, None, replace(o, corrector="arclength"))
            first = make(zc, tau_h, it, u_ref, g)
            # orient: continue away from the Hopf point (amplitude grows)
            if first.tau[:n] @ q.real < 0:
                first.tau = -first.tau
        else:
            J = sh.jacobian(z0, u_ref, g)[0]
            _, _, Vt = np.linalg.svd(J)
            tau = Vt[-1]
            if tau[n + 1] * direction < 0:
                tau = -tau
            zc, it = newton(z0, tau, u_ref, g, J)
            first = make(zc, tau, it, u_ref, g)
            if first.tau[n + 1] * direction < 0:
                first.tau = -first.tau
    except BudgetExhausted:
        raise ContinuationError(f"continue_cycles: wall-time budget max_wall_s = {o.max_wall_s:g} s "
                                "exhausted before the first orbit converged") from None
    tests = {"LPC": lambda pt: float(pt.tau[n + 1]), "PD": _pd_test, "NS": _ns_test,
             "BPC": lambda pt: pt.det}
    p_of = lambda pt: float(pt.z[n + 1] * sh.ps)  # noqa: E731
    amp = lambda pt: 0.5 * (pt.xmax - pt.xmin) / xs[problem.measure]  # noqa: E731
    pts = [first]
    special = []
    ds = o.ds
    reason = f"max_steps = {o.max_steps} reached (budget): partial branch"
    bar = progress_bar(o.progress, o.max_steps, problem.param_name, "shooting")
    try:
        for _ in range(o.max_steps):
            cur = pts[-1]
            try:
                new = step_from(cur, ds)
            except (_NoConvergence, np.linalg.LinAlgError, ContinuationError):
                ds *= 0.5
                if ds < o.ds_min:
                    reason = "step size below ds_min"
                    break
                continue
            p_new = p_of(new)
            if not (p_lo < p_new < p_hi):
                reason = "parameter bound"
                break
            if new.z[n] * sh.Ts > T_max:
                reason = f"period bound period_max_s = {T_max:g} s"
                break
            if o.detect:
                found = _detect(tests, cur, new, len(pts) - 1, lambda d: step_from(cur, d), ds,
                                p_of, o.refine_tol)
                a_max = max(amp(q) for q in pts)
                # a Hopf end: the branch turns in p where the amplitude vanishes. A step may stop short of
                # it (e.g. 4 % of the largest amplitude on the dry reference branch) and the corrector then
                # retraces the branch (the same orbits, phase-shifted): also a fold reached with the
                # amplitude falling, below a tenth of the branch's largest, ends the branch there
                hopf_end = [(lab, pt, idx) for lab, pt, idx in found
                            if lab in ("LPC", "BPC") and (amp(pt) < max(10 * amp_stop, 0.02 * a_max)
                                                          or (amp(pt) < 0.1 * a_max and amp(new) < amp(cur)))]
                if hopf_end:
                    # the branch turns back into the equilibria: it ended at a Hopf point
                    _, pt, idx = min(hopf_end, key=lambda e: amp(e[1]))
                    special.append(("H", pt, idx))
                    pts.append(pt)
                    reason = "amplitude -> 0: Hopf point reached"
                    break
                special += _drop_neutral_saddles(found)
            pts.append(new)
            bar.update(1)
            if amp(new) < amp_stop and amp(new) < amp(cur):
                reason = "amplitude below amplitude_stop: Hopf point reached"
                break
            if new.iters <= 6:
                ds = min(ds * 1.5, o.ds_max)
            elif new.iters > 9:
                ds = max(ds * 0.7, o.ds_min)
    except BudgetExhausted:
        reason = budget_reason(o.max_wall_s, len(pts), problem.param_name, p_of(pts[-1]))
    finally:
        bar.close()
    warn_partial(reason)
    U = np.array([pt.z[:n] * xs for pt in pts])
    P = np.array([p_of(pt) for pt in pts])
    Tarr = np.array([pt.z[n] * sh.Ts for pt in pts])
    sp_objs = [SpecialPoint(label=lab, param=p_of(pt), measure=pt.xmax, period_s=pt.z[n] * sh.Ts,
                            index=idx, x=pt.z[:n] * xs, values=pt.mult)
               for lab, pt, idx in special]
    return Branch(kind="cycle", param_name=problem.param_name, param=P,
                  measure=np.array([pt.xmax for pt in pts]),
                  measure_min=np.array([pt.xmin for pt in pts]),
                  amplitude=np.array([0.5 * (pt.xmax - pt.xmin) for pt in pts]),
                  stable=np.array([bool(np.all(np.abs(pt.mult) < 1.0)) for pt in pts]),
                  values=[pt.mult for pt in pts], states=U, period_s=Tarr,
                  trivial_multiplier=np.array([pt.trivial.real for pt in pts]),
                  arclength=np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(
                      np.array([pt.z for pt in pts]), axis=0), axis=1))]),
                  points=sp_objs, measure_name=f"max/min {problem.measure_name}",
                  stop_reason=reason)
