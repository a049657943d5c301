"""Numerical continuation of equilibria and periodic orbits in one parameter
(thesis §3.5.1 Eq. 9-12, MODEL §7), BifurcationKit-style: a *problem*
(:class:`ContinuationProblem`: the system ẋ = F(x, p) and which parameter p
is freed), *options* (:class:`ContinuationOptions`: steps, bounds,
tolerances) and the *algorithm* (:func:`continue_equilibria`,
:func:`continue_cycles`) are kept apart; results are
:class:`mtb_mbs.stability.branch.Branch` objects.

Equilibria: pseudo-arclength continuation of F(x, p) = 0 in scaled
variables z = (x/x_s, p/p_s): tangent predictor z + Δs τ, Newton corrector
on [F; τ·(z − z_pred)] = 0 (the augmented Jacobian also gives the next
tangent, oriented by the previous one), which also passes folds.
``ContinuationOptions.corrector`` = "moore-penrose" (MatCont's corrector,
thesis §3.5.1 footnote: Newton steps orthogonal to the tangent updated at
every iterate) or "natural" (p fixed at the predicted value: natural-parameter
continuation, stops at a fold); ``predictor`` = "tangent" or "secant".  Test functions (sign changes, refined by the secant method on the step
length): H: Re of the critical complex pair; LP: dp/ds; BP: det of the
augmented Jacobian.  Eigenvalues are tracked from point to point by nearest
neighbour.

Periodic orbits (shooting): unknowns (x0, T, p) with x0 on the Poincaré
hyperplane through the previous orbit's point, normal to the flow there,
    φ(T; x0, p) − x0 = 0,   (x0 − x_ref)·f(x_ref) = 0,   τ·(z − z_pred) = 0
(pseudo-arclength condition; thesis §3.5.1 and its footnote).  φ, the
monodromy matrix M(T) = ∂φ/∂x0 (Eq. 10, Ṁ = A(t) M, M(0) = I) and ∂φ/∂p come
from one integration of the variational equations; the Floquet multipliers are
the eigenvalues of M, the trivial one (eigenvector along f(x0)) is reported
separately.  The corrector is a chord Newton with the last Jacobian, refreshed
when it stalls.  Test functions: LPC: dp/ds (a real multiplier at +1); PD:
Π(μ_i + 1); NS: Π_{i<j}(μ_i μ_j − 1) with a complex pair on the unit circle;
BPC: det of the augmented Jacobian without a fold.  Start at a Hopf point
(orbit x_H + ε Re(q e^{iωt}) from the critical eigenvector q) or at a given
orbit (e.g. :func:`mtb_mbs.stability.periodic.find_periodic_orbit`).
"""
from __future__ import annotations

from dataclasses import dataclass, replace, fields, is_dataclass
from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp

from mtb_mbs.stability.branch import Branch, SpecialPoint
from mtb_mbs.stability.eigen import critical_pair, jacobian_fd

KMH = 1.0 / 3.6


class ContinuationError(ValueError):
    """Bad continuation input or a continuation that cannot start."""


# ---------------------------------------------------------------------------
# problem
# ---------------------------------------------------------------------------
class ContinuationProblem:
    """ẋ = F(x, p) with the freed parameter p.

    ``rhs(t, x, p)``; ``x_scale`` typical magnitude of each state (scaling of
    the continuation variables, finite-difference steps); ``p_scale`` that of
    p; ``steady(p, guess)`` optional equilibrium solver; ``p_bounds`` the
    range where F is defined (e.g. (0, ∞) for the velocity); ``measure`` the
    state index of the bifurcation-diagram ordinate.
    """

    def __init__(self, rhs: Callable, x_guess, *, x_scale=None, p_scale: float = 1.0,
                 param_name: str = "p", p_bounds=(-np.inf, np.inf), vectorized: bool = False,
                 steady: Callable | None = None, measure: int = 0, measure_name: str | None = None,
                 state_names=None):
        self._rhs = rhs
        self.x_guess = np.asarray(x_guess, float)
        n = self.x_guess.size
        self.x_scale = (np.maximum(np.abs(self.x_guess), 1e-6) if x_scale is None
                        else np.asarray(x_scale, float))
        if self.x_scale.shape != (n,) or np.any(~(self.x_scale > 0)):
            raise ContinuationError(f"x_scale: expected {n} positive values, got {x_scale!r}")
        if not (p_scale > 0):
            raise ContinuationError(f"p_scale = {p_scale}: must be > 0")
        if not (0 <= int(measure) < n):
            raise ContinuationError(f"measure = {measure}: state index in [0, {n - 1}]")
        self.n = n
        self.p_scale = float(p_scale)
        self.param_name = param_name
        self.p_bounds = (float(p_bounds[0]), float(p_bounds[1]))
        self.vectorized = bool(vectorized)
        self.steady = steady
        self.measure = int(measure)
        names = state_names or [f"x{k}" for k in range(n)]
        self.state_names = tuple(names)
        self.measure_name = measure_name or self.state_names[self.measure]

    # -- factories ------------------------------------------------------------
    @classmethod
    def velocity(cls, model, *, measure: int = 0, v_scale_m_per_s: float = 1.0):
        """Reduced model (``model.rhs(t, x, v_v)``) with the vehicle velocity
        v_v [m/s] freed (defined for v_v > 0)."""
        x0 = np.asarray(model.steady_state(1.0), float)
        return cls(lambda t, x, v: model.rhs(t, x, v), x0,
                   x_scale=getattr(model, "x_scale", None), p_scale=v_scale_m_per_s,
                   param_name="v_v", p_bounds=(1e-6, np.inf),
                   vectorized=bool(getattr(model, "vectorized", False)),
                   steady=lambda v, guess=None: model.steady_state(v, guess), measure=measure,
                   state_names=getattr(model, "state_names", None))

    @classmethod
    def named_parameter(cls, factory: Callable, params, key: str, v_v: float, *,
                        measure: int = 0, p_scale: float | None = None, p_bounds=(-np.inf, np.inf)):
        """Freed parameter ``key`` (dotted path into the frozen parameter
        dataclass, e.g. ``"damping.modal_damping_ratio"``) at fixed v_v [m/s];
        ``factory(params) -> model`` builds the model (memoized per value)."""
        p0 = float(_get_field(params, key))
        cache: dict = {}

        def model_at(p):
            k = float(p)
            if k not in cache:
                if len(cache) > 64:
                    cache.clear()
                cache[k] = factory(_with_field(params, key, k))
            return cache[k]
        m0 = model_at(p0)
        x0 = np.asarray(m0.steady_state(v_v), float)
        return cls(lambda t, x, p: model_at(p).rhs(t, x, v_v), x0,
                   x_scale=getattr(m0, "x_scale", None),
                   p_scale=p_scale or max(abs(p0), 1e-6), param_name=key, p_bounds=p_bounds,
                   vectorized=bool(getattr(m0, "vectorized", False)),
                   steady=lambda p, guess=None: model_at(p).steady_state(v_v, guess),
                   measure=measure, state_names=getattr(m0, "state_names", None))

    # -- evaluations ----------------------------------------------------------
    def f(self, x, p):
        return np.asarray(self._rhs(0.0, x, p), float)

    def fx(self, x, p):
        return jacobian_fd(self._rhs, x, p, scale=self.x_scale, vectorized=self.vectorized)

    def f_fx(self, x, p):
        """F and ∂F/∂x (central differences, step 1e-6·max(|x|, x_scale));
        one call of the rhs with 2n+1 columns when it is vectorized."""
        if not self.vectorized:
            return self.f(x, p), self.fx(x, p)
        n = self.n
        h = 1e-6 * np.maximum(np.abs(x), self.x_scale)
        X = np.repeat(np.asarray(x, float)[:, None], 2 * n + 1, axis=1)
        idx = np.arange(n)
        X[idx, 1 + idx] += h
        X[idx, 1 + n + idx] -= h
        F = np.asarray(self._rhs(0.0, X, p), float)
        return F[:, 0], (F[:, 1:n + 1] - F[:, n + 1:]) / (2.0 * h)[None, :]

    def fp(self, x, p):
        h = 1e-6 * max(abs(p), self.p_scale)
        return (self.f(x, p + h) - self.f(x, p - h)) / (2 * h)

    def check_p(self, p, what="parameter"):
        lo, hi = self.p_bounds
        if not (np.isfinite(p) and lo < p < hi):
            raise ContinuationError(f"{what} {self.param_name} = {p!r} outside the allowed "
                                    f"range ({lo:g}, {hi:g})")


def _get_field(obj, key):
    for part in key.split("."):
        if not hasattr(obj, part):
            raise ContinuationError(f"parameter key {key!r}: no field {part!r}")
        obj = getattr(obj, part)
    return obj


def _with_field(obj, key, value):
    head, _, rest = key.partition(".")
    if not is_dataclass(obj) or head not in {f.name for f in fields(obj)}:
        raise ContinuationError(f"parameter key {key!r}: no field {head!r}")
    if not rest:
        return replace(obj, **{head: value})
    return replace(obj, **{head: _with_field(getattr(obj, head), rest, value)})


# ---------------------------------------------------------------------------
# options
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class ContinuationOptions:
    """Step control (arclength in scaled units z = (x/x_s, [T/T_0,] p/p_s)),
    parameter window, tolerances and detection switches."""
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
    n_samples: int = 400              # cycles: samples per period for max/min/amplitude

    def __post_init__(self):
        def bad(key, val, rng):
            raise ContinuationError(f"ContinuationOptions.{key} = {val!r}: allowed {rng}")
        for k in ("ds", "ds_min", "ds_max", "newton_tol", "refine_tol", "rtol", "amplitude_stop"):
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
        if self.corrector not in CORRECTORS:
            bad("corrector", self.corrector, ", ".join(CORRECTORS))
        if self.predictor not in ("tangent", "secant"):
            bad("predictor", self.predictor, "tangent, secant")
        if self.method not in ("RK45", "DOP853", "Radau", "BDF", "LSODA", "RK23"):
            bad("method", self.method, "RK45, DOP853, Radau, BDF, LSODA, RK23")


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


# ---------------------------------------------------------------------------
# equilibria
# ---------------------------------------------------------------------------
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
            if 0 < frac < 1:
                try:
                    xg = (cur.z[:n] + frac * (new.z[:n] - cur.z[:n])) * s[:n]
                    xe = _newton_fixed_p(problem, p_end, xg, o.newton_tol, 4 * o.max_newton_iter)
                    new = make(np.concatenate([xe / s[:n], [p_end / s[n]]]), cur.tau, 0, cur.eig)
                except (ContinuationError, np.linalg.LinAlgError):
                    pass
            reason = "reached v_end" if abs(p_end - v_end) < 1e-12 else "parameter bound"
            if o.detect:
                special += _detect(tests, cur, new, len(pts) - 1, lambda d: step_from(cur, d),
                                   frac * ds if 0 < frac < 1 else ds, p_of, o.refine_tol)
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


# ---------------------------------------------------------------------------
# periodic orbits
# ---------------------------------------------------------------------------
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

    def __init__(self, problem, T_s, o: ContinuationOptions):
        self.pb = problem
        self.n = problem.n
        self.xs = problem.x_scale
        self.ps = problem.p_scale
        self.Ts = T_s
        self.o = o

    def flow(self, u0, T, p, dense=False):
        xs = self.xs
        f = lambda t, u: self.pb.f(u * xs, p) / xs  # noqa: E731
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
        lo, hi = self.pb.p_bounds
        if not (lo < p < hi) or not T > 0:
            raise _NoConvergence
        uT = self.flow(u0, T, p).y[:, -1]
        return np.concatenate([uT - u0, [g_ref @ (u0 - u_ref)]])

    def jacobian(self, z, u_ref, g_ref):
        n = self.n
        u0, T, p = z[:n], z[n] * self.Ts, z[n + 1] * self.ps
        uT, Mt, w, xm = self.variational(u0, T, p)
        J = np.zeros((n + 1, n + 2))
        J[:n, :n] = Mt - np.eye(n)
        J[:n, n] = self.pb.f(uT * self.xs, p) / self.xs * self.Ts
        J[:n, n + 1] = w
        J[n, :n] = g_ref
        M = Mt * self.xs[:, None] / self.xs[None, :]
        return J, M, xm, uT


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


def _pd_test(pt):
    return float(np.prod(pt.mult + 1.0).real)


def _ns_test(pt):
    m = pt.mult
    val = 1.0
    for i in range(len(m)):
        for j in range(i + 1, len(m)):
            val *= (m[i] * m[j] - 1.0)
    return float(np.real(val))


def continue_cycles(problem: ContinuationProblem, v_start: float | None = None,
                    options: ContinuationOptions | None = None, *, from_hopf: SpecialPoint | None = None,
                    orbit=None, direction: float = -1.0, amplitude0: float | None = None) -> Branch:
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
    ``ds_min``.  Stability: all non-trivial multipliers inside the unit circle.
    """
    o = options or ContinuationOptions()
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
        if hasattr(orbit, "x_section"):
            x0, T0 = np.asarray(orbit.x_section, float), float(orbit.period_s)
        else:
            x0, T0 = np.asarray(orbit[0], float), float(orbit[1])
        u0 = x0 / xs
        fu = problem.f(x0, p0) / xs
        g = fu / np.linalg.norm(fu)
        u_ref = u0.copy()
    else:
        raise ContinuationError("continue_cycles: give from_hopf= or orbit= (with v_start)")
    problem.check_p(p0, "start parameter")
    if not (T0 > 0 and np.isfinite(T0)):
        raise ContinuationError(f"start period {T0!r}: must be finite > 0")
    sh = _Shooting(problem, T0, o)
    amp_stop = o.amplitude_stop
    p_lo = max(o.p_min, problem.p_bounds[0])
    p_hi = min(o.p_max, problem.p_bounds[1])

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
    tests = {"LPC": lambda pt: float(pt.tau[n + 1]), "PD": _pd_test, "NS": _ns_test,
             "BPC": lambda pt: pt.det}
    p_of = lambda pt: float(pt.z[n + 1] * sh.ps)  # noqa: E731
    amp = lambda pt: 0.5 * (pt.xmax - pt.xmin) / xs[problem.measure]  # noqa: E731
    pts = [first]
    special = []
    ds = o.ds
    reason = "max_steps"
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
        if o.detect:
            found = _detect(tests, cur, new, len(pts) - 1, lambda d: step_from(cur, d), ds,
                            p_of, o.refine_tol)
            a_max = max(amp(q) for q in pts)
            hopf_end = [(lab, pt, idx) for lab, pt, idx in found
                        if lab in ("LPC", "BPC") and amp(pt) < max(10 * amp_stop, 0.02 * a_max)]
            if hopf_end:
                # the branch turns back into the equilibria: it ended at a Hopf point
                _, pt, idx = min(hopf_end, key=lambda e: amp(e[1]))
                special.append(("H", pt, idx))
                pts.append(pt)
                reason = "amplitude -> 0: Hopf point reached"
                break
            for label, pt, idx in found:
                if label == "NS" and not np.any((np.abs(pt.mult.imag) > 1e-8)
                                                & (np.abs(np.abs(pt.mult) - 1) < 1e-2)):
                    continue         # a real pair with μ_i μ_j = 1 (neutral saddle), not NS
                special.append((label, pt, idx))
        pts.append(new)
        if amp(new) < amp_stop and amp(new) < amp(cur):
            reason = "amplitude below amplitude_stop: Hopf point reached"
            break
        if new.iters <= 6:
            ds = min(ds * 1.5, o.ds_max)
        elif new.iters > 9:
            ds = max(ds * 0.7, o.ds_min)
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
