"""Linearization of the assembled model incl. flux states: quasi-steady state, Jacobian,
eigenvalues, and agreement of the predicted growth rate/frequency with the simulation."""
import dataclasses

import numpy as np
import pytest

from mtb_mbs.model import core as mc
from mtb_mbs.mbs.assembly import Drive, build_model
from mtb_mbs.mbs.linearize import AssembledRHS, constant_inputs, jacobian, linearize, quasi_steady_state
from mtb_mbs.model.params import load_params
from mtb_mbs.model.scenario import load_scenario
from mtb_mbs.mbs.simulate import run


@pytest.fixture(scope="module")
def model():
    return build_model(load_params(), Drive(v0_m_s=40 / 3.6))


def test_quasi_steady_state_is_an_equilibrium(model):
    v = 40 / 3.6
    x0 = quasi_steady_state(model, v)
    with constant_inputs(model, v, model.drive.u_on_V):
        f = AssembledRHS(model)(0.0, x0)
    ev = mc.evaluate(model.core, x0[:12].reshape(4, 3), np.zeros((4, 3)), x0[24:], v, model.drive.u_on_V)
    F = np.abs(ev.Q).max()
    # static balance K q0 = Q(q0, φ0) and φ̇ = 0
    np.testing.assert_allclose(model.K_total @ x0[:12], ev.Q.reshape(12), atol=1e-6 * F)
    assert np.abs(f[24:]).max() < 1e-9 * np.abs(x0[24:]).max()
    # the frame is pushed rearward by friction: the pads carry the total friction force
    F_pad = model.pad_forces(x0[:12], np.zeros(12))
    assert F_pad.sum() == pytest.approx(-ev.F_R[..., 0].sum(), rel=1e-6)
    # the flux equals the core's steady flux at the deflected geometry
    np.testing.assert_allclose(x0[24:], mc.steady_flux(model.core, x0[:12].reshape(4, 3), v, model.drive.u_on_V),
                               rtol=1e-8)


def test_jacobian_flux_rows_match_core(model):
    """Rows of φ̇ in the Jacobian equal 4th-order central differences of the core's φ̇ directly
    (steps 1e-3 of the state scale: truncation ≈ 1e-12, round-off ≈ 1e-13 relative)."""
    v = 40 / 3.6
    u = model.drive.u_on_V
    x0 = quasi_steady_state(model, v)
    A = jacobian(model, x0, v)

    def phidot(x):
        return mc.evaluate(model.core, x[:12].reshape(4, 3), x[12:24].reshape(4, 3), x[24:], v, u).phidot

    for j in (1, 2, 13, 24, 27):
        h = 1e-3 * (1e-3 if j < 12 else (1e-1 if j < 24 else abs(x0[j])))
        e = np.zeros(28)
        e[j] = h
        col = (8 * (phidot(x0 + e) - phidot(x0 - e)) - (phidot(x0 + 2 * e) - phidot(x0 - 2 * e))) / (12 * h)
        np.testing.assert_allclose(A[24:, j], col, rtol=1e-7, atol=1e-9 * np.abs(A[24:]).max())
    # kinematic rows: d q/dt = q̇
    np.testing.assert_allclose(A[:12, 12:24], np.eye(12), atol=1e-9)


def test_predicted_growth_rate_and_frequency_match_simulation():
    """In the unstable window of the constant_velocity scenario (no lateral friction, steep2,
    7 km/h) the critical eigenvalue predicts the simulated growth rate (±5 %; measured 0.04 %) and
    frequency (±0.2 %: zero crossings on the 1 ms output grid over ≈1.4 s; measured 3e-4).
    Linear regime: with the reference lever arm l_y = 0.337 m the pair grows at ≈ 2.9 1/s, so the
    start amplitude is 1e-5 rad (0.8 mrad after 1.5 s; from 2e-4 it reached 14 mrad, where the air gap's
    nonlinearity lowers the frequency by 0.2 %)."""
    sc = load_scenario("constant_velocity")
    v = sc.manoeuvre.v0_m_s
    m = build_model(sc.params, Drive(v0_m_s=v, u_on_V=sc.params.supply.u_B_V))
    lin = linearize(m, v)
    lam = lin.critical
    assert lam.real > 0.05, lam
    w, V = np.linalg.eig(lin.A)
    k = int(np.argmin(np.abs(w - lam)))
    vk = V[:, k] / V[np.argmax(np.abs(V[:12, k])), k]   # phase: displacement part real-dominant
    vec = np.real(vk) / np.abs(vk[2:12:3]).max()
    x_init = lin.x0 + 1e-5 * vec
    T = 1.5
    sc2 = dataclasses.replace(sc, manoeuvre=dataclasses.replace(sc.manoeuvre, duration_s=T, perturbation_yaw_rad=0.0),
                              solver=dataclasses.replace(sc.solver, rtol=1e-8, atol=1e-11))
    res = run(sc2, progress=False, model=m, x0=x_init, postprocess=False)
    t = res.t
    y = (res.q - lin.x0[:12]) @ np.real(vk[:12])   # projection onto the mode's displacement shape
    period = 2 * np.pi / lam.imag

    def amp(t0):
        sel = (t >= t0) & (t < t0 + 3 * period)
        return 0.5 * (y[sel].max() - y[sel].min())

    rate = np.log(amp(T - 3 * period - 1e-3) / amp(0.05)) / (T - 3 * period - 1e-3 - 0.05)
    assert rate == pytest.approx(lam.real, rel=0.05)
    yc = y - y.mean()
    zc = np.nonzero((yc[:-1] < 0) & (yc[1:] >= 0))[0]
    f_sim = (len(zc) - 1) / (t[zc[-1]] - t[zc[0]])
    assert f_sim == pytest.approx(lin.critical_frequency_hz, rel=2e-3)


def test_flux_states_in_the_full_jacobian():
    """The four flux states give four real eigenvalues of the full Jacobian (two slow circuit
    modes, two fast eddy-current exchange modes within the series branches) that Exudyn's ODE2
    eigenvalue analysis cannot see; they equal the eigenvalues of the flux block with the
    mechanics frozen within 1 % (weak mechanical coupling at the quasi-steady state; measured 0.13 %)."""
    m = build_model(load_params(), Drive(v0_m_s=20 / 3.6))
    lin = linearize(m, 20 / 3.6)
    ev = lin.eigenvalues
    real = np.sort(ev[np.abs(ev.imag) < 1e-6].real)
    flux_only = np.sort(np.linalg.eigvals(lin.A[24:, 24:]).real)
    assert real.size == 4
    np.testing.assert_allclose(real, flux_only, rtol=0.01)
    assert np.all(real < 0)
    # slow modes: the circuit time constant 0.1-1 s (MODEL §9: 0.2-0.6 s)
    assert 0.1 < -1 / real.max() < 1.0
