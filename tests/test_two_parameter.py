"""Two-parameter continuation of Hopf points (thesis §3.5.3, MODEL §7).

(1) Analytic: x' = y, y' = −x + c y with c(v, p) = p − (v − 1)²; Re λ = c/2,
    so the Hopf curve is p = (v − 1)², fold (minimum of p) at p = 0, v = 1,
    frequency 1/(2π) Hz on the curve.
(2) Minimal model with the damping ratio ζ as second parameter: where the
    curve crosses the reference ζ = 1 % (where the reference brake's minimal
    model has its Hopf pair) it must reproduce the one-parameter Hopf points
    (velocity sweep + Brent), every point must satisfy Re λ_crit = 0 when
    re-evaluated on a freshly built model, and the fold in ζ must separate
    "two Hopf points" from "stable everywhere" (docs/model_reduced.md §4:
    critical ζ dry 1.673 %, steep2 2.729 %, measured there independently as the
    root in ζ of max_v Re λ_crit(v, ζ), one-parameter maximization in v).
"""
from functools import lru_cache

import numpy as np
import pytest

from mtb_mbs.model.params import ParameterError, load_params, params_from_dict
from mtb_mbs.reduced import make_model
from mtb_mbs.stability.continuation import ContinuationOptions
from mtb_mbs.stability.eigen import eigen_analysis
from mtb_mbs.stability.hopf import KMH, find_hopf_points
from mtb_mbs.stability.two_parameter import HopfCurveError, continue_hopf_curve

ZETA = "damping.modal_damping_ratio"


class Oscillator:
    """Linear oscillator with velocity- and parameter-dependent damping."""

    def __init__(self, p):
        self.p = p

    def rhs(self, t, x, v):
        c = self.p - (v - 1.0) ** 2
        return np.array([x[1], -x[0] + c * x[1]])

    def steady_state(self, v, guess=None):
        return np.zeros(2)


def test_analytic_hopf_curve_and_fold():
    opts = ContinuationOptions(ds=0.05, ds_max=0.2, p_min=-1.0, p_max=1.5)
    c = continue_hopf_curve(Oscillator, None, 1.0, 2.0 / KMH, opts,
                            v_max_kmh=2.3 / KMH, g_tol=1e-10)
    assert len(c) > 10
    # the curve passes through the fold to the other side (v < 1)
    assert c.v_v.min() < 0.7 and c.v_v.max() > 2.0
    assert np.max(np.abs(c.p - (c.v_v - 1.0) ** 2)) < 1e-6
    np.testing.assert_allclose(c.freq_hz, 1 / (2 * np.pi), atol=1e-6)
    f = c.minimum_parameter()
    assert f is not None and f.kind == "min" and c.maximum_parameter() is None
    assert abs(f.param) < 1e-4 and abs(f.v_v - 1.0) < 1e-2
    # refined crossings of p = 0.25: v = 1 ± 0.5
    np.testing.assert_allclose(c.velocities_at(0.25), [1.5, 0.5], atol=1e-6)
    d = c.to_dict()
    assert d["folds"][0]["kind"] == "min" and len(d["p"]) == len(c)


def test_bad_input_is_a_clear_error():
    with pytest.raises(HopfCurveError, match="v_guess_kmh"):
        continue_hopf_curve(Oscillator, None, 1.0, -3.0)
    with pytest.raises(HopfCurveError, match="direction"):
        continue_hopf_curve(Oscillator, None, 1.0, 7.2, direction="up")
    with pytest.raises(ParameterError, match="no_such_key"):
        continue_hopf_curve(lambda P: make_model("minimal", P), "damping.no_such_key", 0.01, 10.0)
    with pytest.raises(ValueError, match="no Hopf point"):
        # no Hopf point at p = −0.5 (c < 0 for every v)
        continue_hopf_curve(Oscillator, None, -0.5, 7.2,
                            ContinuationOptions(p_min=-1.0, p_max=1.0))


@lru_cache(None)
def base(ch):
    return load_params(overrides={"friction.characteristic": ch})


def model(ch, zeta):
    return make_model("minimal", params_from_dict({ZETA: zeta}, base=base(ch)))


@lru_cache(None)
def zeta_curve(ch, v_guess_kmh):
    opts = ContinuationOptions(ds=0.05, ds_max=0.3, p_min=0.0015, p_max=0.05)
    return continue_hopf_curve(lambda P: make_model("minimal", P), ZETA, ZETA_REF, v_guess_kmh,
                               opts, params=base(ch), v_max_kmh=60.0)


ZETA_REF = load_params().damping.modal_damping_ratio
CASES = [("dry", 21.0), ("steep2", 16.0)]


@pytest.mark.parametrize("ch,v_guess", CASES)
def test_minimal_hopf_curve_in_damping_ratio(ch, v_guess):
    c = zeta_curve(ch, v_guess)
    # crossings of the reference ζ = 1 % equal the one-parameter Hopf points
    assert ZETA_REF == 0.01
    ref = find_hopf_points(model(ch, ZETA_REF), v_max_kmh=60.0, n=120)
    got = np.array(c.velocities_at(ZETA_REF)) / KMH
    assert len(ref) == 2 and got.size == 2
    np.testing.assert_allclose(got, [h.v_kmh for h in ref], atol=0.05)
    # every curve point is a Hopf point of a freshly built model
    for p, v in zip(c.p, c.v_v):
        e = eigen_analysis(model(ch, float(p)), float(v))
        assert abs(e.crit_real) < 1e-6
    # one fold: the critical damping ratio (a maximum of ζ on the curve)
    f = c.maximum_parameter()
    assert f is not None and len(c.folds) == 1
    v_lo, v_hi = sorted(got * KMH)
    assert v_lo < f.v_v < v_hi and 27.5 < f.freq_hz < 28.5
    # the fold is the critical damping ratio (checked by its definition, not against a stored number):
    # just below it the state at v_fold is unstable, just above it no velocity of the window is
    d = 3e-5
    assert eigen_analysis(model(ch, f.param - d), f.v_v).crit_real > 0
    m_above = model(ch, f.param + d)
    vs = f.v_v + np.linspace(-0.5, 0.5, 11)
    assert max(eigen_analysis(m_above, v).crit_real for v in vs) < 0


def test_steeper_friction_needs_more_damping():
    """steep2 (steeper falling characteristic) has the larger critical ζ and
    its Hopf curve lies at lower velocities (docs/model_reduced.md §4)."""
    dry, st2 = zeta_curve("dry", 21.0), zeta_curve("steep2", 16.0)
    assert st2.maximum_parameter().param > dry.maximum_parameter().param
    assert st2.maximum_parameter().v_v < dry.maximum_parameter().v_v


def exp_law_params(delta, base=load_params()):
    return params_from_dict({"friction.characteristic": "custom",
                             "friction.custom": {"law": "exponential", "mu_s": 0.2, "mu_k": 0.08,
                                                 "delta_mu_s_per_m": delta}}, base=base)


def test_minimal_hopf_curve_in_delta_mu_has_a_minimal_friction_gradient():
    """Thesis §3.5.3 (Fig. 12): the Hopf curve H(δ_μ, v_v) has a fold δ_μ,H*
    below which no Hopf point exists.  Minimal model, reference damping,
    exponential law: checked against one-parameter sweeps on both sides and
    against the energy balance at low speed, where the falling friction's
    negative damping F_N0 |μ'(0)| l_y² = F_N0 (μ_s − μ_k) δ_μ l_y² (x-only
    friction, lever arm l_y = |η_P|) meets the structural damping d_T:
    δ_μ,H* ≈ d_T / (F_N0 (μ_s − μ_k) l_y²) (the weak EM coupling neglected)."""
    opts = ContinuationOptions(ds=0.05, ds_max=0.3, p_min=0.02, p_max=2.0)
    m1 = make_model("minimal", exp_law_params(1.0))
    h1 = find_hopf_points(m1, v_max_kmh=60.0, v_min_kmh=0.5, n=120)
    assert len(h1) == 1
    c = continue_hopf_curve(lambda P: make_model("minimal", P), exp_law_params, 1.0,
                            h1[0].v_kmh, opts, v_min_kmh=0.01, v_max_kmh=60.0)
    assert np.max(np.abs(c.crit_real)) < 1e-6
    f = c.minimum_parameter()
    assert f is not None and c.maximum_parameter() is None
    F_N0 = m1.evaluate(m1.steady_state(f.v_v)[:, None], f.v_v).F_N.sum()
    l_y = abs(m1.lever_arms()[0, 1])
    delta_energy = m1.d_T / (F_N0 * (0.2 - 0.08) * l_y ** 2)
    assert f.param == pytest.approx(delta_energy, rel=0.02)
    d = 0.01 * f.param
    below = find_hopf_points(make_model("minimal", exp_law_params(f.param - d)),
                             v_max_kmh=5.0, v_min_kmh=0.02, n=200)
    above = find_hopf_points(make_model("minimal", exp_law_params(f.param + d)),
                             v_max_kmh=5.0, v_min_kmh=0.02, n=200)
    assert below == [] and len(above) == 2
    assert above[1].v_v < f.v_v < above[0].v_v


class RingOscillator(Oscillator):
    """c(v, p) = 1/4 − (v − 2)² − p²: the Hopf curve is a circle of radius
    1/2 about (v, p) = (2, 0), with a maximum and a minimum of p at v = 2."""

    def rhs(self, t, x, v):
        c = 0.25 - (v - 2.0) ** 2 - self.p ** 2
        return np.array([x[1], -x[0] + c * x[1]])


def test_closed_hopf_curve_has_both_folds():
    opts = ContinuationOptions(ds=0.05, ds_max=0.2, p_min=-1.0, p_max=1.0, max_steps=400)
    c = continue_hopf_curve(RingOscillator, None, 0.3, 2.4 / KMH, opts, g_tol=1e-10,
                            p_scale=1.0)   # arclength in (v [m/s], p) units
    assert "closed curve" in c.stop_reason
    np.testing.assert_allclose(np.hypot(c.v_v - 2.0, c.p), 0.5, atol=1e-6)
    assert c.arclength[-1] == pytest.approx(np.pi, rel=1e-2)   # circumference 2π·0.5
    hi, lo = c.maximum_parameter(), c.minimum_parameter()
    assert hi.param == pytest.approx(0.5, abs=1e-6) and hi.v_v == pytest.approx(2.0, abs=1e-2)
    assert lo.param == pytest.approx(-0.5, abs=1e-6) and lo.v_v == pytest.approx(2.0, abs=1e-2)
    assert len(c.folds) == 2
