"""Figures of the continuation and Poincaré tools (thesis Fig. 10b, Fig. 11):

* docs/figures/minimal_bifurcation_diagram.png — minimal model, reference
  damping ζ = 1 %, friction steep2: equilibrium branch α0(v) and the cycle branch (max/min α)
  from the upper to the lower Hopf point, stable solid, unstable dashed.
* docs/figures/frame_poincare_2ms.png — brake frame model without lateral
  friction and structural damping at v_v = 2 m/s: section β_3 = β_3,0,
  β̇_3 > 0 in (β_1, β̇_1), recorded 4–7 s after a kick (with the re-calibrated
  frame already a fixed point: the motion has settled on a periodic orbit).

Run: python docs/make_continuation_figures.py  (≈ 1 min on one core).

``make_hopf_curve_figure()`` writes docs/figures/hopf_curve_minimal.png (thesis
Fig. 12c analogue, two-parameter Hopf curve of the minimal model) on demand.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
OUT = ROOT / "docs" / "figures"
KMH = 1.0 / 3.6


def bifurcation_diagram():
    import matplotlib.pyplot as plt
    from mtb_mbs.model.params import load_params
    from mtb_mbs.reduced import make_model
    from mtb_mbs.stability.continuation import (ContinuationOptions, ContinuationProblem,
                                                continue_cycles, continue_equilibria)
    m = make_model("minimal", load_params(overrides={"friction.characteristic": "steep2"}))
    pb = ContinuationProblem.velocity(m)
    t0 = time.perf_counter()
    eq = continue_equilibria(pb, 30 * KMH, 0.5 * KMH, ContinuationOptions(ds=0.2, ds_max=1.0))
    t1 = time.perf_counter()
    H = max(eq.of("H"), key=lambda h: h.param)
    cb = continue_cycles(pb, options=ContinuationOptions(ds=0.5, ds_max=1.0, max_steps=1000,
                                                         p_min=0.1), from_hopf=H)
    t2 = time.perf_counter()
    print(f"equilibria: {len(eq)} points in {t1 - t0:.2f} s; cycles (collocation): {len(cb)} "
          f"points in {t2 - t1:.2f} s ({cb.stop_reason})")
    for b in (eq, cb):
        for sp in b.special_points():
            print(f"  {b.kind:11s} {sp['label']:4s} v = {sp['v_kmh']:8.3f} km/h "
                  f"f = {sp['freq_hz']:.3f} Hz")
    print(f"  max amplitude {cb.amplitude.max() * 1e3:.1f} mrad at "
          f"{cb.param_kmh[np.argmax(cb.amplitude)]:.2f} km/h; trivial multiplier error "
          f"{np.max(np.abs(cb.trivial_multiplier[:-1] - 1)):.1e}")
    fig, ax = plt.subplots(figsize=(7, 4.5))
    eq.plot(ax, label="equilibria α0")
    cb.plot(ax, label="cycles max/min α")
    ax.set_ylabel("α [rad]")
    ax.set_title("minimal model, steep2, ζ = 1 %: supercritical Hopf points joined by stable cycles",
                 fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    p = OUT / "minimal_bifurcation_diagram.png"
    fig.savefig(p, dpi=110); plt.close(fig)
    return p


def frame_poincare():
    import matplotlib.pyplot as plt
    from mtb_mbs.reduced import make_model
    from mtb_mbs.stability.poincare import poincare_section
    m = make_model("frame", None, lateral_friction=False, structural_damping=False)
    t0 = time.perf_counter()
    r = poincare_section(m, 2.0, t_transient=4.0, t_record=3.0, rtol=1e-7)
    print(f"frame Poincaré 2 m/s: {r.points.shape[0]} points in {time.perf_counter() - t0:.1f} s, "
          f"mean return time {np.mean(r.return_times) * 1e3:.2f} ms, class: {r.classify()}")
    fig, ax = plt.subplots(figsize=(6, 4.5))
    r.plot(0, ax=ax, c=r.times, cmap="viridis")
    ax.text(0.02, 0.95, f"colour: time 4–7 s after the kick; classified: {r.classify()}\n"
            "(earlier frame, pivot 0.124 m: a drifting closed curve, settling after ≈ 20 s)",
            transform=ax.transAxes, fontsize=7, va="top")
    fig.tight_layout()
    p = OUT / "frame_poincare_2ms.png"
    fig.savefig(p, dpi=110); plt.close(fig)
    return p


def make_hopf_curve_figure(path="docs/figures/hopf_curve_minimal.png", *, zeta: float | None = None,
                           mu_s: float = 0.20, mu_k: float = 0.08, delta_start: float = 1.0,
                           delta_max: float = 20.0, v_min_kmh: float = 0.01):
    """Thesis Fig. 12c analogue for the minimal model: Hopf curve in
    (δ_μ [s/m], v_v) for the exponential law μ = μ_k + (μ_s − μ_k) exp(−δ_μ v)
    (MODEL §4) at modal damping ratio ``zeta`` (None: reference set), with the
    fold δ_μ,H* marked.  Writes ``path`` (PNG); returns the curve."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mtb_mbs.model.params import load_params, params_from_dict
    from mtb_mbs.reduced import make_model
    from mtb_mbs.stability.continuation import ContinuationOptions
    from mtb_mbs.stability.hopf import find_hopf_points
    from mtb_mbs.stability.two_parameter import HopfCurveError, continue_hopf_curve
    base = load_params(overrides=None if zeta is None else {"damping.modal_damping_ratio": zeta})

    def setter(d):
        return params_from_dict({"friction.characteristic": "custom",
                                 "friction.custom": {"law": "exponential", "mu_s": mu_s,
                                                     "mu_k": mu_k, "delta_mu_s_per_m": d}},
                                base=base)
    hp = find_hopf_points(make_model("minimal", setter(delta_start)), v_max_kmh=60,
                          v_min_kmh=v_min_kmh * 2, n=200)
    if not hp:
        raise HopfCurveError(f"no Hopf point at delta_mu = {delta_start} s/m, zeta = {zeta}")
    curve = continue_hopf_curve(lambda P: make_model("minimal", P), setter, delta_start,
                                hp[0].v_kmh, ContinuationOptions(ds=0.05, ds_max=0.3, p_min=1e-3,
                                                                 p_max=delta_max, max_steps=300),
                                v_min_kmh=v_min_kmh, v_max_kmh=60.0,
                                param_name="friction.custom.delta_mu_s_per_m")
    fig, ax = plt.subplots(figsize=(6, 4))
    curve.plot(ax, param_label="δ_μ [s/m]")
    ax.set_yscale("log")
    ax.text(0.98, 0.95, "unstable inside the curve", transform=ax.transAxes, ha="right",
            va="top", fontsize=8)
    z = base.damping.modal_damping_ratio
    ax.set_title(f"minimal model: Hopf curve H(δ_μ, v_v), μ_s={mu_s}, μ_k={mu_k}, ζ={z * 100:g} %",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return curve


if __name__ == "__main__":
    import matplotlib
    matplotlib.use("Agg")
    OUT.mkdir(parents=True, exist_ok=True)
    for f in (bifurcation_diagram, frame_poincare):
        print("wrote", f())
