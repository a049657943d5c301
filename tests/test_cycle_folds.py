"""Two-parameter continuation of folds of cycles (mtb_mbs.stability.continuation.cycle_folds)
and the plane zero-set follower it shares with the Hopf curves (mtb_mbs.stability.zero_set).

Analytic case: the Bautin (generalized Hopf) normal form in Cartesian coordinates,

    ẋ = β₁x − y + (β₂r² − r⁴)x,   ẏ = x + β₁y + (β₂r² − r⁴)y,   r² = x² + y²,

has cycles r² with β₁ + β₂r² − r⁴ = 0 and period 2π.  For β₂ > 0 the Hopf point β₁ = 0 is
subcritical; the unstable small cycles fold onto the stable large ones where
d(β₁)/d(r²) = 0: r² = β₂/2, on the curve β₁ = −β₂²/4 (the LPC curve), which ends at the
Bautin point β₁ = β₂ = 0 with zero amplitude.  Multiplier of the fold: exactly 1.
"""
import numpy as np
import pytest

from mtb_mbs.stability import zero_set as zs
from mtb_mbs.stability.continuation import (ContinuationOptions, ContinuationProblem, continue_cycles)
from mtb_mbs.stability.continuation.cycle_folds import LPCCurveError, continue_lpc_curve


def bautin(beta2):
    def rhs(t, X, b1):
        X = np.asarray(X, float)
        x, y = X[0], X[1]
        r2 = x * x + y * y
        g = b1 + beta2 * r2 - r2 * r2
        return np.stack([g * x - y, x + g * y])
    return ContinuationProblem(rhs, np.zeros(2), x_scale=np.array([0.1, 0.1]), p_scale=0.1,
                               param_name="beta1", vectorized=True)


def branch_with_fold(beta2=1.0):
    """The cycles at β₂ from r = 1.2 (stable, β₁ = r⁴ − β₂r²) towards the Hopf point through the fold."""
    pb = bautin(beta2)
    r = 1.2
    b1 = r ** 4 - beta2 * r ** 2
    cb = continue_cycles(pb, v_start=b1, orbit=(np.array([r, 0.0]), 2 * np.pi), direction=-1.0,
                         options=ContinuationOptions(ds=0.05, ds_max=0.2, max_steps=300, p_min=-1.0,
                                                     p_max=2.0, progress=False))
    return pb, cb


def test_bautin_branch_has_the_analytic_fold():
    _, cb = branch_with_fold(1.0)
    lpc = cb.of("LPC")
    assert len(lpc) == 1
    assert abs(lpc[0].param + 0.25) < 1e-6
    assert cb.of("H") and abs(cb.of("H")[0].param) < 1e-3        # the subcritical Hopf point at β₁ = 0


def test_lpc_curve_follows_the_analytic_fold_curve_to_the_bautin_point():
    _, cb = branch_with_fold(1.0)
    lp = cb.of("LPC")[0]
    curve = continue_lpc_curve(bautin, 1.0, cb.orbits[lp.index], cb.orbits[lp.index + 1],
                               ContinuationOptions(ds=0.05, ds_max=0.2, max_steps=80, p_min=0.05, p_max=2.0,
                                                   progress=False),
                               q_scale=1.0, v_min_kmh=-1e9)
    q, b1 = curve.q, curve.v_v
    assert len(curve) > 10 and q.min() < 0.2 and q.max() > 1.9       # both directions, to the window
    np.testing.assert_allclose(b1, -q ** 2 / 4, atol=2e-6)          # β₁ = −β₂²/4
    np.testing.assert_allclose(curve.amplitude, np.sqrt(q / 2), rtol=1e-5)   # r² = β₂/2
    np.testing.assert_allclose(curve.period_s, 2 * np.pi, rtol=1e-8)
    assert np.max(curve.fold_multiplier_error()) < 1e-5             # one multiplier = 1 on the curve


def test_lpc_curve_ends_where_the_amplitude_vanishes():
    """Towards β₂ → 0 the fold curve runs into the Bautin point (zero amplitude)."""
    _, cb = branch_with_fold(0.5)
    lp = cb.of("LPC")[0]
    curve = continue_lpc_curve(bautin, 0.5, cb.orbits[lp.index], cb.orbits[lp.index + 1],
                               ContinuationOptions(ds=0.05, ds_max=0.2, max_steps=200, p_min=-1.0, p_max=0.6,
                                                   progress=False),
                               q_scale=1.0, v_min_kmh=-1e9, direction="backward", amplitude_min=0.2)
    assert "amplitude -> 0" in curve.stop_reason
    assert curve.amplitude.min() < 0.2 * np.sqrt(0.25)            # the start fold's r = √(β₂/2) = 0.5
    np.testing.assert_allclose(curve.v_v, -curve.q ** 2 / 4, atol=2e-6)


def test_lpc_curve_needs_a_fold():
    """β₂ < 0: supercritical, β₁ = r⁴ − β₂r² is monotone in r: no fold to start from."""
    pb = bautin(-0.5)
    with pytest.warns(RuntimeWarning, match="max_steps"):
        cb = continue_cycles(pb, v_start=1.0 + 0.5, orbit=(np.array([1.0, 0.0]), 2 * np.pi), direction=-1.0,
                             options=ContinuationOptions(ds=0.05, ds_max=0.2, max_steps=20, p_min=-1.0,
                                                         p_max=3.0, progress=False))
    assert not cb.of("LPC")
    with pytest.raises(LPCCurveError, match="no fold of cycles"):
        continue_lpc_curve(bautin, -0.5, cb.orbits[3], cb.orbits[4], q_scale=1.0, v_min_kmh=-1e9,
                           options=ContinuationOptions(p_min=-2.0, p_max=2.0, progress=False))
    with pytest.raises(LPCCurveError, match="neighbour"):
        continue_lpc_curve(bautin, -0.5, cb.orbits[3], None, q_scale=1.0,
                           options=ContinuationOptions(p_min=-2.0, p_max=2.0, progress=False))


def test_zero_set_follower_traces_a_circle_and_reports_its_folds():
    """g = z₀² + z₁² − 1: the follower closes the circle; the folds of z₁ are at z₀ = 0."""
    def ev(z, d):
        return float(z @ z - 1.0), None
    start = zs.ZeroPoint(np.array([1.0, 0.0]), 0.0, None, np.array([2.0, 0.0]))
    pts, why = zs.follow(ev, start, np.array([0.0, 1.0]), ds=0.1, ds_min=1e-6, ds_max=0.2, max_steps=200,
                         max_newton_iter=10, g_tol=1e-12, fd_step=1e-6, inside=lambda z: None)
    assert why == "closed curve"
    Z = np.array([p.z for p in pts])
    np.testing.assert_allclose(np.hypot(Z[:, 0], Z[:, 1]), 1.0, atol=1e-10)
    kinds = [k for _, k in zs.fold_brackets(pts, 1)]
    assert kinds == ["max", "min"]
