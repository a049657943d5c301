"""Generic stability toolkit on systems with analytic answers."""
import numpy as np
import pytest

from mtb_mbs.stability import (ParametricSystem, energy_linear_mode, energy_per_cycle,
                               find_hopf_points, jacobian_fd, limit_cycle_stats,
                               quasi_steady_state, simulate, velocity_sweep)
from mtb_mbs.stability.control import (ClosedLoop, ControlError, check_control,
                                       closed_loop_jacobian, feedback_gain, linearize)
from mtb_mbs.stability.hopf import KMH, velocity_grid_kmh


class Oscillator:
    """m x'' + d(v) x' + e x'^3 + k (x - x_s(v)) = 0 with a first-order lag
    state z' = (x - z)/tau.  d(v) = c (v - v1)(v - v2) is negative between
    v1 and v2: Hopf points exactly at v1, v2, frequency sqrt(k/m)/2π there."""
    n_mech = 1
    eps_v_m_per_s = 1e-3

    def __init__(self, v1=10.0, v2=30.0, c=0.02, m=1.0, k=(2 * np.pi * 5) ** 2, e=0.5):
        self.v1, self.v2, self.c, self.m, self.k, self.e = v1, v2, c, m, k, e
        self.x_scale = np.array([1e-2, 1e-1, 1e-2])
        self.x_guess = np.zeros(3)

    def d(self, v):
        return self.c * (v - self.v1) * (v - self.v2)

    def x_s(self, v):
        return 0.01 + 1e-4 * v          # steady offset moves with v

    def rhs(self, t, x, v):
        X, Xd, z = x
        f = -self.d(v) * Xd - self.e * Xd ** 3 - self.k * (X - self.x_s(v))
        return np.array([Xd, f / self.m, (X - z) / 0.05])

    def power_terms(self, X, v):
        X = np.atleast_2d(X)
        xd = X[:, 1]
        return {"damping": -self.d(v) * xd ** 2, "cubic": -self.e * xd ** 4}

    def observables(self, X, v):
        X = np.atleast_2d(X)
        return {"F_z_total": self.k * X[:, 0], "v_slip": (v + X[:, 1])[:, None]}


def test_jacobian_fd_matches_analytic():
    A = np.array([[0.0, 1.0], [-4.0, -0.3]])
    f = lambda t, x, p: A @ x + p * np.array([x[0] ** 2, 0.0])
    x0 = np.array([0.2, -0.1])
    J = jacobian_fd(f, x0, 0.5)
    J_exact = A + 0.5 * np.array([[2 * x0[0], 0.0], [0.0, 0.0]])
    np.testing.assert_allclose(J, J_exact, rtol=1e-7, atol=1e-9)
    Jv = jacobian_fd(lambda t, X, p: np.column_stack([f(t, X[:, j], p) for j in range(X.shape[1])]),
                     x0, 0.5, vectorized=True)
    np.testing.assert_allclose(Jv, J, rtol=1e-10)


def test_steady_state_and_bad_velocity():
    osc = Oscillator()
    x0 = quasi_steady_state(osc, 20.0, np.zeros(3))
    np.testing.assert_allclose(x0, [osc.x_s(20.0), 0.0, osc.x_s(20.0)], atol=1e-12)
    for bad in (0.0, -1.0, np.nan):
        with pytest.raises(ValueError, match="v_v"):
            quasi_steady_state(osc, bad, np.zeros(3))
    with pytest.raises(ValueError, match="v_min_kmh = 0.0"):
        velocity_grid_kmh(150, 0.0)


def test_hopf_points_found_and_refined():
    osc = Oscillator()
    sweep = velocity_sweep(osc, velocity_grid_kmh(150, 0.5, 40) * KMH, np.zeros(3))
    hopf = find_hopf_points(osc, sweep, tol_kmh=0.01)
    assert [h.kind for h in hopf] == ["loss", "regain"]       # braking direction
    np.testing.assert_allclose([h.v_v for h in hopf], [osc.v2, osc.v1], atol=0.01 * KMH)
    for h in hopf:
        assert h.freq_hz == pytest.approx(np.sqrt(osc.k / osc.m) / (2 * np.pi), rel=1e-6)
    inside = (sweep.v_v > osc.v1) & (sweep.v_v < osc.v2)
    assert np.all(sweep.max_real[inside] > 0) and np.all(sweep.max_real[~inside] < 0)


def test_energy_of_linear_mode_is_damping_work():
    """Harmonic mode x = A cos ωt: ΔE = -d π ω A² (quadratic part only)."""
    osc = Oscillator()
    for v in (5.0, 20.0, 40.0):
        es = energy_linear_mode(osc, v, amplitude=1e-3)
        from mtb_mbs.stability import eigen_analysis
        w = eigen_analysis(osc, v, x_guess=np.zeros(3)).eigvals[0].imag
        assert es.terms["damping"] == pytest.approx(-osc.d(v) * np.pi * w * 1e-6, rel=1e-6)
        assert abs(es.terms["cubic"]) < 1e-6 * abs(es.terms["damping"])
        assert np.sign(es.total) == np.sign(-osc.d(v))


def test_limit_cycle_amplitude_harmonic_balance():
    """ẍ + d ẋ + e ẋ³ + k x = 0, d < 0: A = sqrt(-4 d / (3 e ω²))."""
    osc = Oscillator()
    v = 20.0
    w = np.sqrt(osc.k)
    sim = simulate(osc, v, 40.0, x_init=[osc.x_s(v) + 1e-3, 0, osc.x_s(v)], method="RK45",
                   rtol=1e-8)
    st = limit_cycle_stats(osc, sim)
    A = np.sqrt(-4 * osc.d(v) / (3 * osc.e * w ** 2))
    assert st["amplitude"] == pytest.approx(A, rel=0.03)
    cycles = energy_per_cycle(osc, sim.t[-4000:], sim.X[-4000:], v)
    # on the limit cycle the energy input balances: |ΔE_total| << |ΔE_damping|
    assert len(cycles) > 5
    assert abs(cycles[-1].total) < 0.02 * abs(cycles[-1].terms["damping"])
    with pytest.raises(ValueError, match="method"):
        simulate(osc, v, 1.0, method="Euler")


class ToyQuarter:
    """α'' = -ω0² α + 2 s α' + g (φ - φ0);  φ' = C_u u + a α - p φ  (linear).
    A flux in phase with α' feeds energy (as K_EM,1 > K_EM,2 in thesis Eq. 5)."""
    n_mech = 1
    flux_index = 2
    u_B0_V = 10.0
    eps_v_m_per_s = 1e-3
    x_scale = np.array([1e-3, 1e-1, 1e-2])

    def __init__(self, s=1.0):
        self.w0, self.s, self.g, self.Cu, self.a, self.p = 2 * np.pi * 28, s, 500.0, 0.01, 2.0, 5.0

    def phi0(self):
        return self.Cu * self.u_B0_V / self.p

    def rhs(self, t, x, v, u_B=None):
        u = self.u_B0_V if u_B is None else u_B
        al, ad, ph = x
        return np.array([ad, -self.w0 ** 2 * al + 2 * self.s * ad + self.g * (ph - self.phi0()),
                         self.Cu * u + self.a * al - self.p * ph])

    def steady_state(self, v, x_guess=None):
        # α0 from -w0² α - g (φ - φ0) = 0 and C_u u + a α - p φ = 0
        A = np.array([[-self.w0 ** 2, self.g], [self.a, -self.p]])
        al, ph = np.linalg.solve(A, [self.g * self.phi0(), -self.Cu * self.u_B0_V])
        return np.array([al, 0.0, ph])


def test_constant_force_decouples_the_flux():
    toy = ToyQuarter(s=1.0)
    lin = linearize(toy, 10.0)
    K = feedback_gain(lin, "constant-force")
    ev = np.linalg.eigvals(closed_loop_jacobian(lin, K))
    # with constant flux the mechanics is α'' - 2s α' + w0² α = 0
    mech = np.roots([1.0, -2 * toy.s, toy.w0 ** 2])
    for m in mech:
        assert np.min(np.abs(ev - m)) < 1e-6 * abs(m)
    assert np.min(np.abs(ev + toy.p)) < 1e-6 * toy.p


def test_anti_phase_damps_and_rejects_bad_gain():
    toy = ToyQuarter(s=1.0)         # mechanically unstable (negative damping)
    lin = linearize(toy, 10.0)
    re = lambda k: np.linalg.eigvals(closed_loop_jacobian(lin, feedback_gain(lin, "anti-phase", k))).real.max()
    assert re(0.0) > 0
    # anti-phase flux -k/ω α' adds damping g k/ω ⇒ stable when g k/ω > 2 s
    k_needed = 2 * toy.s * lin.omega / toy.g
    assert re(2.0 * k_needed) < 0
    with pytest.raises(ControlError, match="gain"):
        check_control("anti-phase", -1.0)
    with pytest.raises(ControlError, match="allowed"):
        check_control("pid", 1.0)
    cl = ClosedLoop(toy, 10.0, "anti-phase", 3.0 * k_needed)
    sim = simulate(cl, 10.0, 2.0, perturbation=1.0, method="RK45")
    # net damping g k/ω - 2 s = 4 s: envelope decays like exp(-2 s t); the last 200 samples start
    # at t_tail, their peak is the envelope there (within 25 %: flux lag and phase of the start)
    tail = np.abs(sim.X[-200:, 0] - cl.lin.x0[0]).max()
    envelope = np.exp(-2 * toy.s * sim.t[-200]) * abs(sim.X[0, 0] - cl.lin.x0[0])
    assert tail == pytest.approx(envelope, rel=0.25)


def test_periodic_orbit_floquet_multipliers_analytic():
    """Shooting on the Poincaré map ẋ = 0: for the block-triangular system the
    non-trivial Floquet multipliers are exp(∮ tr A_xx dt) (Liouville) and
    exp(−T/τ) of the one-way lag state."""
    from scipy.integrate import solve_ivp
    from mtb_mbs.stability.periodic import find_periodic_orbit, poincare_points
    osc = Oscillator()
    v = 20.0
    sim = simulate(osc, v, 10.0, x_init=[osc.x_s(v) + 1e-3, 0, osc.x_s(v)], method="RK45", rtol=1e-8)
    po = find_periodic_orbit(osc, v, sim.X[-1], coord=1, level=0.0, period_guess_s=0.2)
    sol = solve_ivp(lambda t, y: osc.rhs(t, y, v), (0, po.period_s), po.x_section, rtol=1e-11,
                    atol=1e-13, dense_output=True)
    tt = np.linspace(0, po.period_s, 20001)
    tr = -(osc.d(v) + 3 * osc.e * sol.sol(tt)[1] ** 2) / osc.m
    expected = sorted([np.exp(np.trapezoid(tr, tt)), np.exp(-po.period_s / 0.05)])
    np.testing.assert_allclose(sorted(po.multipliers.real), expected, rtol=1e-4)
    assert po.stable
    np.testing.assert_allclose(sol.y[:, -1], po.x_section, atol=1e-8)     # closed orbit
    tp, Xp = poincare_points(sim.t, sim.X, 1, 0.0)
    assert np.all(np.diff(tp) > 0) and abs(np.diff(tp)[-1] - po.period_s) < 1e-3
