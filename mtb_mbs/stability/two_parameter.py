"""Two-parameter continuation of Hopf points: the curve H(p, v_v) (thesis
§3.5.3, Fig. 12 red curve; MODEL §7).

At each (v_v, p) the quasi-steady state x0(v_v, p) solves f(x0, v_v, p) = 0
(Newton, :func:`mtb_mbs.stability.steady.steady_state`) and the Hopf test
function is the real part of the critical complex pair of the Jacobian
(:mod:`mtb_mbs.stability.eigen`),

    g(v_v, p) = Re λ_crit(∂f/∂x(x0(v_v, p), v_v, p)).

Because x0 is eliminated by the inner Newton, the Hopf curve of the extended
system (f = 0, Re λ_crit = 0) is the zero set g = 0 in the (v_v, p) plane.  It
is followed by pseudo-arclength continuation in scaled variables
z = (v_v/v_s, p/p_s): tangent predictor z + Δs τ, Newton corrector on

    [g(z); τ·(z − z_pred)] = 0,

with ∇g by central differences; τ ⟂ ∇g, oriented by the previous tangent, so
the continuation passes folds of the curve.  A fold in p (dp/ds = 0, e.g. the
minimal friction parameter δ_μ,H* for Hopf points to exist, thesis §3.5.3,
or the critical damping ratio) is detected by a sign change of τ_p and refined
as the extremum of p*(v_v), the root of g(v_v, ·) = 0 near the curve.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import minimize_scalar

from mtb_mbs.stability.continuation import ContinuationError, ContinuationOptions
from mtb_mbs.stability.eigen import eigen_of_jacobian
from mtb_mbs.stability.jacobian import system_jacobian
from mtb_mbs.stability import zero_set as zs
from mtb_mbs.stability.steady import steady_state

KMH = 1.0 / 3.6  # m/s per km/h


class HopfCurveError(ContinuationError):
    """Bad input or a Hopf-curve continuation that cannot start."""


@dataclass
class HopfFold:
    """Fold of the Hopf curve in p: p extremal along the curve ("min" or "max")."""
    param: float
    v_v: float              # m/s
    freq_hz: float
    kind: str

    @property
    def v_kmh(self) -> float:
        return self.v_v / KMH

    def as_dict(self) -> dict:
        return {"param": float(self.param), "v_kmh": float(self.v_kmh),
                "freq_hz": float(self.freq_hz), "kind": self.kind}


@dataclass
class HopfCurve:
    """Points (p_i, v_v,i) with Re λ_crit = 0, in continuation order."""
    param_name: str
    p: np.ndarray               # (m,) parameter (SI)
    v_v: np.ndarray             # (m,) m/s
    freq_hz: np.ndarray         # (m,) frequency of the critical pair
    crit_real: np.ndarray       # (m,) residual Re λ_crit [1/s]
    states: np.ndarray          # (m, n) quasi-steady states
    arclength: np.ndarray       # (m,) scaled arclength
    folds: list = field(default_factory=list)
    stop_reason: str = ""
    _solve_v: Callable | None = field(default=None, repr=False, compare=False)

    def __len__(self) -> int:
        return int(np.size(self.p))

    @property
    def v_kmh(self) -> np.ndarray:
        return np.asarray(self.v_v) / KMH

    def minimum_parameter(self) -> HopfFold | None:
        """The fold with the smallest p among the minima of p along the curve
        (thesis δ_μ,H*: below it there is no Hopf point); None if none."""
        f = [x for x in self.folds if x.kind == "min"]
        return min(f, key=lambda x: x.param) if f else None

    def maximum_parameter(self) -> HopfFold | None:
        """The fold with the largest p among the maxima (e.g. the critical
        damping ratio above which there is no Hopf point); None if none."""
        f = [x for x in self.folds if x.kind == "max"]
        return max(f, key=lambda x: x.param) if f else None

    def velocities_at(self, p: float) -> list[float]:
        """Refined velocities [m/s] where the curve crosses the parameter value
        p (g(v, p) = 0 solved from each bracketing curve segment), descending."""
        out = []
        d = np.asarray(self.p) - p
        for i in range(len(d) - 1):
            if d[i] == 0.0:
                out.append(float(self.v_v[i]))
            elif d[i] * d[i + 1] < 0.0:
                t = d[i] / (d[i] - d[i + 1])
                v0 = self.v_v[i] + t * (self.v_v[i + 1] - self.v_v[i])
                out.append(self._solve_v(v0, p, self.states[i]) if self._solve_v else float(v0))
        if len(d) and d[-1] == 0.0:
            out.append(float(self.v_v[-1]))
        return sorted(out, reverse=True)

    def to_dict(self) -> dict:
        """JSON-able summary."""
        lst = lambda a: [float(x) for x in np.asarray(a, float)]
        return {"param_name": self.param_name, "p": lst(self.p), "v_kmh": lst(self.v_kmh),
                "freq_hz": lst(self.freq_hz), "crit_real": lst(self.crit_real),
                "arclength": lst(self.arclength), "folds": [f.as_dict() for f in self.folds],
                "stop_reason": self.stop_reason}

    def plot(self, ax=None, *, color="C3", label: str | None = "H", param_label: str | None = None):
        """Hopf curve in the (p, v_v [km/h]) plane (thesis Fig. 12c), folds
        marked.  Returns the axes."""
        import matplotlib.pyplot as plt
        if ax is None:
            _, ax = plt.subplots()
        ax.plot(self.p, self.v_kmh, "-", color=color, lw=1.5, label=label)
        for f in self.folds:
            ax.plot([f.param], [f.v_kmh], "o", color="k", ms=4)
            ax.annotate(f"fold {f.param:.4g}", (f.param, f.v_kmh), textcoords="offset points",
                        xytext=(4, 4), fontsize=8)
        ax.set_xlabel(param_label or self.param_name)
        ax.set_ylabel("v_v [km/h]")
        return ax


def _model_builder(model_factory, p_name_or_setter, params):
    """p -> model.  str: dotted key into the parameter set (factory(params));
    callable: setter(p) -> params, factory(params); None: factory(p)."""
    if p_name_or_setter is None:
        return model_factory, "p"
    if isinstance(p_name_or_setter, str):
        from mtb_mbs.model.params import load_params, params_from_dict
        base = load_params() if params is None else params
        key = p_name_or_setter
        return (lambda p: model_factory(params_from_dict({key: float(p)}, base=base))), key
    if callable(p_name_or_setter):
        setter = p_name_or_setter
        return (lambda p: model_factory(setter(float(p)))), getattr(setter, "__name__", "p")
    raise HopfCurveError(f"p_name_or_setter = {p_name_or_setter!r}: a dotted parameter key, "
                         "a callable p -> params, or None (model_factory(p) -> model)")


def continue_hopf_curve(model_factory: Callable, p_name_or_setter, p_start: float,
                        v_guess_kmh: float, options: ContinuationOptions | None = None, *,
                        params=None, param_name: str | None = None,
                        v_min_kmh: float = 0.5, v_max_kmh: float = 150.0,
                        p_scale: float | None = None, v_scale_m_per_s: float = 1.0,
                        direction: str = "both", g_tol: float = 1e-7,
                        fd_step: float = 1e-4, max_models: int = 256) -> HopfCurve:
    """Continue the Hopf curve g(v_v, p) = Re λ_crit(x0(v_v, p)) = 0.

    ``model_factory``/``p_name_or_setter`` build the model at p (see
    :func:`_model_builder`; e.g. ``make_model`` with ``"damping.modal_damping_ratio"``
    and ``params=...``).  The start point is the Hopf point at p_start nearest
    to ``v_guess_kmh`` (Newton in v_v).  ``options``: ds/ds_min/ds_max (scaled
    arclength), p_min/p_max (parameter window), max_steps (per direction),
    max_newton_iter; velocities are kept in
    (v_min_kmh, v_max_kmh).  ``direction``: "both", "forward" (dp/ds > 0 at
    the start; dv/ds < 0 if the start is a fold) or "backward".  Corrector
    convergence: |g| < g_tol [1/s] at the iterate (the arclength condition is
    linear, hence exact after every step; g_tol above the finite-difference
    noise of Re λ, ≈ 1e-8 1/s for the reduced models).  ``fd_step``:
    central-difference step of ∇g in scaled units.
    """
    o = options or ContinuationOptions(ds=0.05, ds_max=0.3)
    if direction not in ("both", "forward", "backward"):
        raise HopfCurveError(f"direction = {direction!r}: allowed both, forward, backward")
    if not (np.isfinite(v_min_kmh) and 0 < v_min_kmh < v_max_kmh):
        raise HopfCurveError(f"v_min_kmh = {v_min_kmh}, v_max_kmh = {v_max_kmh}: need "
                             "0 < v_min_kmh < v_max_kmh")
    if not (np.isfinite(v_guess_kmh) and v_min_kmh < v_guess_kmh < v_max_kmh):
        raise HopfCurveError(f"v_guess_kmh = {v_guess_kmh}: must lie in ({v_min_kmh}, {v_max_kmh})")
    if not (np.isfinite(p_start) and o.p_min < p_start < o.p_max):
        raise HopfCurveError(f"p_start = {p_start}: must lie in (p_min, p_max) = ({o.p_min}, {o.p_max})")
    for k, v in (("g_tol", g_tol), ("fd_step", fd_step), ("v_scale_m_per_s", v_scale_m_per_s)):
        if not (np.isfinite(v) and v > 0):
            raise HopfCurveError(f"{k} = {v!r}: must be finite > 0")
    build, default_name = _model_builder(model_factory, p_name_or_setter, params)
    name = param_name or default_name
    if p_scale is not None and not (np.isfinite(p_scale) and p_scale > 0):
        raise HopfCurveError(f"p_scale = {p_scale!r}: must be finite > 0")
    ps = float(p_scale) if p_scale else (abs(p_start) if p_start != 0 else 1.0)
    vs = float(v_scale_m_per_s)
    scale = np.array([vs, ps])
    v_lo, v_hi = v_min_kmh * KMH, v_max_kmh * KMH

    cache: dict = {}

    def model_at(p):
        k = float(p)
        if k not in cache:
            if len(cache) >= max_models:
                cache.clear()
            cache[k] = build(k)
        return cache[k]

    def evaluate(z, guess):
        """(g, (freq, x0)) at scaled z = (v/vs, p/ps); guess: a previous (freq, x0) or None."""
        v, p = z * scale
        if not (v > 0 and np.isfinite(p)):
            raise zs.Fail()
        try:
            # a predictor or Newton iterate may leave the parameter's allowed range (e.g. δ_μ < 0
            # beyond a fold near p = 0): a failed point, so the step is shortened, not an abort
            m = model_at(p)
            x0 = np.asarray(steady_state(m, v, None if guess is None else guess[1]), float)
            e = eigen_of_jacobian(system_jacobian(m, x0, v), v, x0)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            raise zs.Fail() from None
        if e.crit is None:
            raise zs.Fail()
        return e.crit_real, (e.crit_freq_hz, x0)

    # -- start: Hopf point at p_start nearest to the velocity guess --------------
    model_at(p_start)     # a bad parameter key or value at the start is the user's error: raised as is
    z0 = np.array([v_guess_kmh * KMH / vs, p_start / ps])
    try:
        st = zs.solve_1d(evaluate, z0, 0, None, g_tol, fd_step)
        start = zs.ZeroPoint(st.z, st.g, st.data, zs.gradient(evaluate, st.z, st.data, fd_step))
    except zs.Fail:
        raise HopfCurveError(f"no Hopf point found near v_guess_kmh = {v_guess_kmh} at "
                             f"{name} = {p_start} (Newton on Re λ_crit failed)") from None

    def inside(z):
        v, p = z * scale
        if not (v_lo < v < v_hi):
            return "velocity bound"
        if not (o.p_min < p < o.p_max):
            return "parameter bound"
        return None

    def run(sign):
        t0 = zs.tangent(start.grad, np.array([0.0, 1.0]))
        if abs(t0[1]) < 1e-12:
            t0 = zs.tangent(start.grad, np.array([-1.0, 0.0]))
        return zs.follow(evaluate, start, sign * t0, ds=o.ds, ds_min=o.ds_min, ds_max=o.ds_max,
                         max_steps=o.max_steps, max_newton_iter=o.max_newton_iter, g_tol=g_tol,
                         fd_step=fd_step, inside=inside, closed_check=sign > 0)

    fw, r_fw = run(+1.0) if direction in ("both", "forward") else ([start], "")
    closed = r_fw == "closed curve"
    bw, r_bw = (run(-1.0) if direction in ("both", "backward") and not closed
                else ([start], ""))
    if closed:
        fw = fw + [start]          # close the loop (fold detection on the last segment)
    pts = bw[::-1] + fw[1:]
    reason = "; ".join(f"{d}: {r}" for d, r in (("backward", r_bw), ("forward", r_fw)) if r)
    Z = np.array([q.z for q in pts])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Z, axis=0), axis=1))])

    def p_star(v, p_guess, guess):
        q = zs.solve_1d(evaluate, np.array([v / vs, p_guess / ps]), 1, guess, g_tol, fd_step)
        return q.z[1] * ps, q.data[0]

    folds = []
    for i, kind in zs.fold_brackets(pts, 1):
        va, vb = sorted((Z[i][0] * vs, Z[i + 1][0] * vs))
        pad = 0.25 * (vb - va)
        pg = 0.5 * (Z[i][1] + Z[i + 1][1]) * ps
        sgn = -1.0 if kind == "max" else 1.0
        guess = pts[i].data
        try:
            res = minimize_scalar(lambda v: sgn * p_star(v, pg, guess)[0],
                                  bounds=(max(va - pad, v_lo), min(vb + pad, v_hi)),
                                  method="bounded", options={"xatol": 1e-6 * vs})
            pf, ff = p_star(res.x, pg, guess)
            folds.append(HopfFold(param=float(pf), v_v=float(res.x), freq_hz=float(ff), kind=kind))
        except zs.Fail:
            j = i if sgn * Z[i][1] < sgn * Z[i + 1][1] else i + 1
            folds.append(HopfFold(param=float(Z[j][1] * ps), v_v=float(Z[j][0] * vs),
                                  freq_hz=float(pts[j].data[0]), kind=kind + " (unrefined)"))

    def solve_v(v0, p, guess):
        q = zs.solve_1d(evaluate, np.array([v0 / vs, p / ps]), 0,
                        None if guess is None else (np.nan, guess), g_tol, fd_step)
        return float(q.z[0] * vs)

    return HopfCurve(param_name=name, p=Z[:, 1] * ps, v_v=Z[:, 0] * vs,
                     freq_hz=np.array([q.data[0] for q in pts]),
                     crit_real=np.array([q.g for q in pts]),
                     states=np.array([q.data[1] for q in pts]), arclength=s, folds=folds,
                     stop_reason=reason, _solve_v=solve_v)
