"""Poincaré sections (mtb_mbs.stability.poincare) on systems written here
with known attractors: a limit cycle (fixed point of the map), a torus with
two incommensurate frequencies (invariant closed curve), a 2:1 resonance
(period-2 points), and a random cloud; then the minimal model's limit cycle."""
import numpy as np
import pytest

from mtb_mbs.stability.poincare import PoincareError, classify, poincare_section


class TwoOscillators:
    """Two decoupled Hopf normal forms (r_i' = r_i(μ_i − r_i²), θ_i' = ω_i):
    limit cycle r1 = 1 in (x0, x1) at ω_1 = 1; the second oscillator either
    decays (μ_2 < 0: plain limit cycle) or sits on r2 = √μ_2 at ω_2."""
    n_mech = 1
    state_names = ("x0", "x1", "x2", "x3")

    def __init__(self, mu2, w2):
        self.mu2, self.w2 = mu2, w2

    def rhs(self, t, x, v_v):
        x = np.asarray(x, float)
        r1 = x[0] ** 2 + x[1] ** 2
        r2 = x[2] ** 2 + x[3] ** 2
        g1 = 1.0 - r1
        g2 = self.mu2 - r2
        return np.array([g1 * x[0] - x[1], x[0] + g1 * x[1],
                         g2 * x[2] - self.w2 * x[3], self.w2 * x[2] + g2 * x[3]])


X0 = [0.5, 0.0, 0.3, 0.0]


def section(system, **kw):
    # Σ = {x1 = 0, ẋ1 > 0} i.e. θ1 = 0: once per revolution of the first oscillator
    return poincare_section(system, 1.0, X0, t_transient=40.0, t_record=kw.pop("t_record", 400.0),
                            coord=1, level=0.0, method="DOP853", rtol=1e-10, **kw)


def test_limit_cycle_is_a_fixed_point():
    r = section(TwoOscillators(mu2=-0.5, w2=np.sqrt(2.0)), t_record=60.0)
    assert r.points.shape[0] >= 9
    np.testing.assert_allclose(r.return_times, 2 * np.pi, rtol=1e-7)   # ω_1 = 1
    np.testing.assert_allclose(r.points[:, 0], 1.0, rtol=1e-7)          # r1 = 1 on θ1 = 0
    assert r.classify() == "fixed point"


def test_incommensurate_frequencies_give_a_closed_curve():
    r = section(TwoOscillators(mu2=0.25, w2=np.sqrt(2.0)))
    assert r.points.shape[0] >= 60
    # the curve is the circle r2 = √μ2 = 0.5 in (x2, x3)
    np.testing.assert_allclose(np.hypot(r.points[:, 2], r.points[:, 3]), 0.5, rtol=1e-6)
    assert r.classify() == "quasi-periodic (closed curve)"


def test_two_to_one_resonance_is_period_2():
    r = section(TwoOscillators(mu2=0.25, w2=0.5), t_record=120.0)
    assert r.classify() == "periodic-2"


def test_random_cloud_is_undetermined_and_few_points_too():
    rng = np.random.default_rng(1)
    assert classify(rng.normal(size=(300, 4))) == "chaotic/undetermined"
    t = np.arange(10) * np.sqrt(2) * 2 * np.pi
    assert classify(np.column_stack([np.cos(t), np.sin(t)])) == "chaotic/undetermined"


def test_bad_input():
    s = TwoOscillators(-0.5, 1.4)
    with pytest.raises(PoincareError, match="t_record"):
        poincare_section(s, 1.0, X0, t_record=0.0)
    with pytest.raises(PoincareError, match="coord"):
        poincare_section(s, 1.0, X0, coord=7, level=0.0)


def test_minimal_model_cycle_is_a_fixed_point():
    """ζ = 0.2 %, steep2 at 12 km/h: a stable limit cycle (docs/model_reduced.md §4)
    — section α = α0, α̇ > 0 gives one point, the plot draws (α, α̇)."""
    import matplotlib
    matplotlib.use("Agg")
    from mtb_mbs.model.params import load_params
    from mtb_mbs.reduced import make_model
    m = make_model("minimal", load_params(overrides={"friction.characteristic": "steep2",
                                                      "damping.modal_damping_ratio": 0.002}))
    v = 12 / 3.6
    r = poincare_section(m, v, np.asarray(m.steady_state(v)) + [0.045, 0, 0], t_transient=10.0,
                         t_record=1.0, rtol=1e-10, method="DOP853")
    assert r.coord == 0 and abs(r.level - m.steady_state(v)[0]) < 1e-12
    assert r.points.shape[0] > 20
    # the return time is the cycle's period: independent scipy run of the same ODE from the last
    # section point over 5 periods, upward crossings of α = α0 located on the dense output
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq
    from mtb_mbs.stability import eigen_analysis
    a0 = m.steady_state(v)[0]
    T = float(np.mean(r.return_times))
    sol = solve_ivp(lambda t, x: m.rhs(t, x, v), (0.0, 5.5 * T), r.points[-1], method="DOP853",
                    rtol=1e-10, atol=1e-12 * np.asarray(m.x_scale), dense_output=True)
    tt = np.linspace(0.5 * T, 5.5 * T, 5001)
    y = sol.sol(tt)[0] - a0
    up = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    tc = [brentq(lambda t: sol.sol(t)[0] - a0, tt[i], tt[i + 1], xtol=1e-13) for i in up]
    assert len(tc) == 5
    # continues the recorded returns (the cycle still settles slowly: drift ~1e-6 per period)
    np.testing.assert_allclose(np.diff(tc), r.return_times[-1], rtol=1e-5)
    np.testing.assert_allclose(sol.sol(tc[-1]), r.points[-1], rtol=1e-3)       # back on the point
    assert np.ptp(r.return_times) < 1e-4 * T                               # settled: one fixed point
    # a finite-amplitude cycle of the tuned frame mode: within 10 % of the linear critical frequency
    f_lin = eigen_analysis(m, v).crit_freq_hz
    assert abs(1 / np.mean(r.return_times) / f_lin - 1) < 0.1
    assert r.classify(tol=1e-3) == "fixed point"
    ax = r.plot(0)
    assert ax.get_xlabel() == "alpha_rad" and ax.get_ylabel() == "alphadot_rad_s"
