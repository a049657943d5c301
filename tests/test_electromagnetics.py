"""Electromagnetic building blocks against analytic results (MODEL.md §3)."""
import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from electromagnetics.airgap import air_gap, air_gap_dy, air_gap_dyy
from electromagnetics.circuit import (
    full_circuit_matrix,
    full_circuit_rates,
    quarter_circuit_rate,
    quarter_equivalent,
    quarter_time_constant,
)
from electromagnetics.forces import magnetic_energy
from electromagnetics.mec import effective_reluctance, element_fluxes, motional_weights
from electromagnetics.params import AirGap, ElectromagneticsError, MagnetCircuit, SupplyCircuit
from electromagnetics.steady import steady_state_full
from mtb_mbs.model import core as mc
from mtb_mbs.model.params import load_params


@pytest.fixture(scope="module")
def ref():
    return load_params()


def test_air_gap_derivatives_match_finite_differences():
    gap = AirGap()
    dy = np.linspace(-0.03, 0.03, 13)
    h = 1e-7
    fd = (air_gap(dy + h, 0, gap) - air_gap(dy - h, 0, gap)) / (2 * h)
    np.testing.assert_allclose(air_gap_dy(dy, gap), fd, rtol=1e-6, atol=1e-12)
    fd2 = (air_gap_dy(dy + h, gap) - air_gap_dy(dy - h, gap)) / (2 * h)
    np.testing.assert_allclose(air_gap_dyy(dy, gap), fd2, rtol=1e-5)
    # limits: s(0) = s0, slope s_h/y_h far off centre, linear in lift-off
    assert air_gap(0.0, 0.0, gap) == pytest.approx(gap.s0_m)
    assert air_gap_dy(10.0, gap) == pytest.approx(gap.s_h_m / gap.y_h_m, rel=1e-5)
    assert air_gap(0.0, 2e-3, gap) - air_gap(0.0, 0.0, gap) == pytest.approx(2e-3)


@pytest.mark.parametrize("kinematics", ["exact", "linear"])
@pytest.mark.parametrize("q", [(0.0, 0.0, 0.0), (0.002, 0.004, 0.006), (-0.001, -0.006, -0.01)])
def test_magnetic_forces_are_minus_gradient_of_energy_at_constant_flux(ref, kinematics, q):
    """Q = −∂W/∂q with W = ½ Σ R_e φ_e², φ_e frozen, for a tilted, offset magnet;
    also element by element (each element's force from its own energy)."""
    core = mc.core_from_params(ref, kinematics=kinematics, friction_on=False)
    q4 = np.tile(np.asarray(q, float), (4, 1))
    zero = np.zeros((4, 3))
    phi = mc.steady_flux(core, zero, 0.0, ref.supply.u_B_V)
    ev = mc.evaluate(core, q4, zero, phi, 0.0, ref.supply.u_B_V)
    phi_e = ev.phi_e.copy()

    def energy_per_element(qq):
        dy, _, _, _ = mc.contact_kinematics(core, qq, zero)
        _, R, _, _ = mc.magnet_reluctances(core, dy, 0.0)
        return 0.5 * R * phi_e**2

    for j in range(3):
        h = 1e-7
        qp, qm = q4.copy(), q4.copy()
        qp[:, j] += h
        qm[:, j] -= h
        dW = (energy_per_element(qp) - energy_per_element(qm)) / (2 * h)  # (4, n_e)
        np.testing.assert_allclose(ev.Q[:, j], -dW.sum(axis=1), rtol=1e-5, atol=1e-6 * np.abs(ev.F_z).max())
        # element-wise: the generalized force of element e alone
        rho = mc.contact_kinematics(core, q4, zero)
        Fp = ev.F_point
        Qe = [Fp[..., 0], Fp[..., 1], rho[2] * Fp[..., 1] - rho[3] * Fp[..., 0]][j]
        np.testing.assert_allclose(Qe, -dW, rtol=1e-5, atol=1e-6 * np.abs(ev.F_z).max())
    assert np.all(ev.F_y * ev.dy <= 0), "self-centring: lateral force points back to the centre line"


def test_energy_function_consistency(ref):
    R = np.array([3e5, 2e5])
    phi = np.array([0.01, 0.02])
    assert magnetic_energy(R, phi) == pytest.approx(0.5 * (3e5 * 1e-4 + 2e5 * 4e-4))


def test_element_fluxes_sum_to_total_and_satisfy_branch_equations():
    rng = np.random.default_rng(1)
    R = rng.uniform(1e5, 3e5, size=(3, 5))
    w = motional_weights(5, 1.2)
    assert w.mean() == pytest.approx(1.0) and np.all(np.diff(w) < 0)
    Rv = np.array([0.0, 5e3, 2e4])
    phi = np.array([0.05, 0.06, 0.07])
    R_eff = effective_reluctance(R, w, Rv)
    phi_e = element_fluxes(phi, R, w, Rv)
    np.testing.assert_allclose(phi_e.sum(axis=1), phi, rtol=1e-12)
    mmf = R_eff * phi  # = N i − G φ̇
    np.testing.assert_allclose(mmf[:, None] - w * Rv[:, None] * phi[:, None], R * phi_e, rtol=1e-12)
    # no motion: fluxes split in proportion to the permeances
    np.testing.assert_allclose(phi_e[0] / phi[0], (1 / R[0]) / np.sum(1 / R[0]))


def test_six_by_six_solve_equals_the_reduced_solve():
    magnet, supply = MagnetCircuit(), SupplyCircuit(R_14_ohm=12.0, R_23_ohm=15.0, R_w_ohm=0.8)
    rng = np.random.default_rng(2)
    for _ in range(5):
        R_eff = rng.uniform(2e4, 5e4, 4)
        phi = rng.uniform(0.02, 0.08, 4)
        u = rng.uniform(0, 150)
        A = full_circuit_matrix(R_eff, magnet, supply)
        b = np.concatenate([-R_eff * phi, [u, u]])
        x = np.linalg.solve(A, b)
        phidot, i = full_circuit_rates(phi, R_eff, u, magnet, supply)
        np.testing.assert_allclose(phidot, x[:4], rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(i, x[4:], rtol=1e-10)


def test_full_circuit_reduces_to_quarter_circuit_for_identical_magnets():
    magnet, supply = MagnetCircuit(), SupplyCircuit()
    R_eff, phi, u = 3.2e4, 0.05, 110.0
    phidot, i = full_circuit_rates(np.full(4, phi), np.full(4, R_eff), u, magnet, supply)
    pq, iq = quarter_circuit_rate(phi, R_eff, u, magnet, supply)
    np.testing.assert_allclose(phidot, pq, rtol=1e-12)
    np.testing.assert_allclose(i, iq, rtol=1e-12)


def test_branch_currents_split_by_ohms_law_when_branches_differ():
    magnet = MagnetCircuit()
    supply = SupplyCircuit(R_14_ohm=11.0, R_23_ohm=16.0, R_w_ohm=1.0)
    R_eff = np.array([3.0e4, 3.5e4, 4.0e4, 2.8e4])  # magnets differ as well
    phi_ss, i_ss = steady_state_full(R_eff, 110.0, magnet, supply)
    # Ohm: u − R_w (i14 + i23) = R_14 i14 = R_23 i23
    i14, i23 = i_ss
    assert 110.0 - 1.0 * (i14 + i23) == pytest.approx(11.0 * i14)
    assert 11.0 * i14 == pytest.approx(16.0 * i23)
    # integrating the coupled circuit from zero flux reaches that steady state
    sol = solve_ivp(lambda t, x: full_circuit_rates(x, R_eff, 110.0, magnet, supply)[0],
                    (0, 20.0), np.zeros(4), method="Radau", rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(sol.y[:, -1], phi_ss, rtol=1e-6)
    _, i_end = full_circuit_rates(sol.y[:, -1], R_eff, 110.0, magnet, supply)
    np.testing.assert_allclose(i_end, i_ss, rtol=1e-6)


def test_flux_step_response_matches_analytic_time_constant(ref):
    magnet, supply = ref.magnet, ref.supply
    R_eff = 3.15e4
    tau = quarter_time_constant(R_eff, magnet, supply)
    frac, R_el = quarter_equivalent(supply)
    phi_inf = magnet.turns * frac * supply.u_B_V / R_el / R_eff
    t = np.linspace(0, 3 * tau, 31)
    sol = solve_ivp(lambda t, x: [quarter_circuit_rate(x[0], R_eff, supply.u_B_V, magnet, supply)[0]],
                    (0, t[-1]), [0.0], t_eval=t, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(sol.y[0], phi_inf * (1 - np.exp(-t / tau)), rtol=1e-6, atol=1e-9 * phi_inf)
    # the current obeys Ohm's law in the steady state
    _, i = quarter_circuit_rate(phi_inf, R_eff, supply.u_B_V, magnet, supply)
    assert i == pytest.approx(frac * supply.u_B_V / R_el)


@pytest.mark.parametrize("cls,kw", [
    (AirGap, {"s0_m": 0.0}), (AirGap, {"y_h_m": -1.0}), (MagnetCircuit, {"G_S": 0.0}),
    (MagnetCircuit, {"G_S": -5.0}), (MagnetCircuit, {"turns": -1}), (SupplyCircuit, {"R_14_ohm": 0.0}),
    (MagnetCircuit, {"lead_decay": float("nan")}),
])
def test_bad_parameters_name_the_key(cls, kw):
    key = next(iter(kw))
    with pytest.raises(ElectromagneticsError, match=key):
        cls(**kw)
