"""Contact options of the literature's corner model (Paper E, thesis §3.2), each against its closed form:

* intermediate elements with lateral clearance (``elements.intermediate_clearance``): aligned on the
  rail head, so no air-gap offset from the magnet's motion and no lateral force on the magnet; the
  lateral-friction damping of the yaw then comes from the endpieces only;
* per-element friction characteristics (``friction.endpiece_characteristic``);
* the motional eddy MMF at each element's sliding speed (``magnet.motional_speed = "sliding"``).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from electromagnetics.airgap import air_gap_dy
from mtb_mbs.model import core as mc
from mtb_mbs.model.friction import characteristic
from mtb_mbs.model.params import ParameterError, load_params

V = 3.0  # m/s


def _core(overrides=None, **kw):
    return mc.core_from_params(load_params(overrides=overrides or {}), **kw)


def _steady(core, v=V):
    q = np.zeros((4, 3))
    phi = mc.steady_flux(core, q, v, 110.0)
    return q, phi


@pytest.mark.parametrize("kinematics", ["exact", "linear"])
def test_clearance_removes_the_air_gap_offset_and_lateral_force(kinematics):
    """A yawed and laterally offset magnet: the aligned intermediate elements keep Δy = 0, the gap s0 and
    F_y = 0; the endpieces see Δy = y + ξ sin ψ (exact) / y + ξψ (linear) and the self-centring force."""
    on = _core({"elements.intermediate_clearance": True}, kinematics=kinematics)
    off = _core({"elements.intermediate_clearance": False}, kinematics=kinematics)
    q = np.zeros((4, 3))
    q[:, 1], q[:, 2] = 2e-3, 8e-3
    qd = np.zeros((4, 3))
    qd[:, 1], qd[:, 2] = 0.02, 0.3
    phi = mc.steady_flux(off, np.zeros((4, 3)), V, 110.0)
    e_on = mc.evaluate(on, q, qd, phi, V, 110.0)
    e_off = mc.evaluate(off, q, qd, phi, V, 110.0)
    cs = on.contacts
    mid = cs.clearance
    assert mid.tolist() == [False, True, True, True, False]
    xi = cs.xi_m
    dy_body = q[0, 1] + (xi * np.sin(q[0, 2]) if kinematics == "exact" else xi * q[0, 2])
    np.testing.assert_allclose(e_off.dy[0], dy_body, rtol=1e-13)
    np.testing.assert_allclose(e_on.dy[0], np.where(mid, 0.0, dy_body), rtol=1e-13, atol=0)
    np.testing.assert_allclose(e_on.gap[0][mid], on.air_gap.s0_m, rtol=1e-14)
    assert np.all(e_on.F_y[:, mid] == 0.0) and np.all(np.abs(e_off.F_y[:, mid]) > 0)
    # no lateral sliding at the aligned elements: v_r,y = 0, the friction is longitudinal
    assert np.all(e_on.v_r[:, mid, 1] == 0.0) and np.all(e_on.F_R[:, mid, 1] == 0.0)
    # the longitudinal contact velocity is the body's at the element, as without clearance
    np.testing.assert_allclose(e_on.u_dot[..., 0], e_off.u_dot[..., 0], rtol=1e-14)


def test_clearance_air_gap_derivative_by_closed_form():
    """∂s_e/∂y of every element at a lateral offset y0: s_h (y0/y_h²)/sqrt(1 + (y0/y_h)²) for the
    endpieces (rigid), 0 for the aligned intermediate elements (central differences of the core)."""
    core = _core({"elements.intermediate_clearance": True}, kinematics="linear")
    y0, h = 3e-3, 1e-7
    ag = core.air_gap
    closed = ag.s_h_m * (y0 / ag.y_h_m**2) / np.sqrt(1 + (y0 / ag.y_h_m) ** 2)
    assert air_gap_dy(np.array([y0]), ag)[0] == pytest.approx(closed, rel=1e-12)

    def gaps(y):
        q = np.zeros((4, 3))
        q[:, 1] = y
        return mc.evaluate(core, q, np.zeros((4, 3)), np.full(4, 5e-3), V, 110.0).gap[0]

    ds = (gaps(y0 + h) - gaps(y0 - h)) / (2 * h)
    expect = np.where(core.contacts.clearance, 0.0, closed)
    np.testing.assert_allclose(ds, expect, rtol=1e-6, atol=1e-12)


def test_clearance_lateral_friction_yaw_damping_by_closed_form():
    """Yaw damping of the lateral friction at the quasi-steady state (linear kinematics, ε_v ≪ v):
    −∂Q_ψ/∂ψ̇ = Σ_e μ_e F_N,e ξ_e² / sqrt(v² + ε²) over the elements that transmit lateral friction
    (all without clearance, the endpieces with clearance); the longitudinal velocity of the contact
    points does not change with ψ̇ (η_e = 0)."""
    for clearance in (False, True):
        core = _core({"elements.intermediate_clearance": clearance}, kinematics="linear")
        q, phi = _steady(core)
        ev = mc.evaluate(core, q, q, phi, V, 110.0)
        h = 1e-4

        def Qpsi(psid):
            qd = np.zeros((4, 3))
            qd[:, 2] = psid
            return mc.evaluate(core, q, qd, phi, V, 110.0).Q[:, 2]

        c_num = -(Qpsi(h) - Qpsi(-h)) / (2 * h)
        cs = core.contacts
        mu = np.array([law.mu(V) for law in core.contact_laws])
        transmit = ~cs.clearance
        c_closed = np.sum((mu * ev.F_N * cs.xi_m**2 / np.hypot(V, core.eps_v_m_per_s))[:, transmit], axis=1)
        np.testing.assert_allclose(c_num, c_closed, rtol=1e-6)
    # the endpieces carry what remains: with clearance it is their share alone
    core_on = _core({"elements.intermediate_clearance": True}, kinematics="linear")
    assert core_on.contacts.clearance.sum() == core_on.contacts.n - 2


def test_clearance_removes_the_magnetic_lateral_stiffness_of_the_aligned_elements():
    """k_e = F_z,e ∂²s/∂Δy²(0) per element; the aligned elements contribute nothing (MODEL §3)."""
    on = _core({"elements.intermediate_clearance": True})
    off = _core({"elements.intermediate_clearance": False})
    q, phi = _steady(off)
    ev = mc.evaluate(off, q, q, phi, 0.0, 110.0)
    k_e = ev.F_z[0] * on.air_gap.s_h_m / on.air_gap.y_h_m**2  # ∂²s/∂Δy² at Δy = 0 = s_h / y_h²
    xi = on.contacts.xi_m
    K_on = mc.magnetic_lateral_stiffness(on, phi)
    K_off = mc.magnetic_lateral_stiffness(off, phi)
    rig = ~on.contacts.clearance
    assert K_off[1, 1] == pytest.approx(k_e.sum(), rel=1e-12)
    assert K_on[1, 1] == pytest.approx(k_e[rig].sum(), rel=1e-12)
    assert K_on[2, 2] == pytest.approx(np.sum(k_e[rig] * xi[rig] ** 2), rel=1e-12)


def test_endpiece_characteristic_sets_the_endpieces_friction():
    """friction.endpiece_characteristic: F_R,x = −μ_end(v) F_N at the endpieces and −μ(v) F_N at the
    intermediate elements (regularized Coulomb, MODEL §4); default: every element with μ."""
    core = _core({"friction.characteristic": "dry", "friction.endpiece_characteristic": "steep2"})
    q, phi = _steady(core)
    ev = mc.evaluate(core, q, q, phi, V, 110.0)
    r = V / np.hypot(V, core.eps_v_m_per_s)
    mu = np.array([characteristic("steep2").mu(V)] + [characteristic("dry").mu(V)] * 3 + [characteristic("steep2").mu(V)])
    np.testing.assert_allclose(ev.F_R[..., 0], -mu * ev.F_N * r, rtol=1e-12)
    base = _core({"friction.characteristic": "dry"})
    evb = mc.evaluate(base, q, q, phi, V, 110.0)
    np.testing.assert_allclose(evb.F_R[..., 0], -characteristic("dry").mu(V) * evb.F_N * r, rtol=1e-12)
    # the energy split's friction evaluation uses the same per-contact laws
    np.testing.assert_allclose(mc.contact_friction(core, ev.v_r, ev.F_N), ev.F_R, rtol=1e-12)


def test_endpiece_law_with_python_mu_path():
    """A tabulated endpiece law (μ evaluated outside the kernels) gives the same forces as the kernel path
    for an equal closed-form law on the other contacts."""
    core = _core({"friction.endpiece_characteristic": "custom",
                  "friction.endpiece_custom": {"law": "tabulated", "v_kmh": [0, 5, 10, 40], "mu": [0.4, 0.3, 0.1, 0.08]}})
    q, phi = _steady(core)
    ev = mc.evaluate(core, q, q, phi, V, 110.0)
    law = core.endpiece_law
    r = V / np.hypot(V, core.eps_v_m_per_s)
    assert ev.F_R[0, 0, 0] == pytest.approx(-law.mu(V) * ev.F_N[0, 0] * r, rel=1e-12)
    assert ev.F_R[0, 2, 0] == pytest.approx(-core.law.mu(V) * ev.F_N[0, 2] * r, rel=1e-12)


def test_motional_eddy_mmf_at_the_sliding_speed():
    """magnet.motional_speed = "sliding": N i − G φ̇ − w_e R_v(|v_r,e|) φ = R_e φ_e per branch, so with
    a longitudinal magnet velocity ẋ the element fluxes follow R_v(v_v + ẋ), by the closed form
    φ_e = φ (R_eff − w_e R_v,e)/R_e, R_eff = (1 + Σ w_e R_v,e/R_e)/Σ 1/R_e; at the quasi-steady state
    (ẋ = 0) both options coincide; "vehicle" keeps R_v(v_v) whatever ẋ."""
    veh = _core({"magnet.motional_speed": "vehicle"})
    sld = _core({"magnet.motional_speed": "sliding"})
    q, phi = _steady(veh)
    np.testing.assert_array_equal(mc.evaluate(veh, q, q, phi, V, 110.0).phi_e, mc.evaluate(sld, q, q, phi, V, 110.0).phi_e)
    qd = np.zeros((4, 3))
    qd[:, 0] = -1.2  # magnets moving backwards: the rail slides slower under them
    e_s = mc.evaluate(sld, q, qd, phi, V, 110.0)
    e_v = mc.evaluate(veh, q, qd, phi, V, 110.0)
    mg, cs = sld.magnet, sld.contacts
    R = e_s.R[0]
    v_slip = np.abs(V + qd[0, 0])
    Rv_e = mg.Rv_inf_per_H * v_slip / (v_slip + mg.v_e_m_per_s) * np.ones(cs.n)
    R_eff = (1 + np.sum(cs.w_motional * Rv_e / R)) / np.sum(1 / R)
    np.testing.assert_allclose(e_s.phi_e[0], phi[0] * (R_eff - cs.w_motional * Rv_e) / R, rtol=1e-12)
    np.testing.assert_allclose(e_s.R_eff[0], R_eff, rtol=1e-12)
    Rv = mg.Rv_inf_per_H * V / (V + mg.v_e_m_per_s)
    R_eff_v = (1 + Rv * np.sum(cs.w_motional / R)) / np.sum(1 / R)
    np.testing.assert_allclose(e_v.phi_e[0], phi[0] * (R_eff_v - cs.w_motional * Rv) / R, rtol=1e-12)
    # slower sliding: less motional MMF, the leading element (largest weight) regains the most flux share
    share_s, share_v = e_s.phi_e[0] / phi[0], e_v.phi_e[0] / phi[0]
    assert share_s[0] - share_v[0] > share_s[-1] - share_v[-1]


def test_one_contact_models_refuse_per_element_friction():
    from mtb_mbs.reduced import make_model
    from mtb_mbs.reduced.common import ModelError

    p = load_params(overrides={"friction.endpiece_characteristic": "steep2"})
    with pytest.raises(ModelError, match="endpiece_characteristic"):
        make_model("minimal", p)
    corner = make_model("corner", p)  # the corner model keeps the endpieces apart
    assert [law is characteristic("steep2") for law in corner.core.contact_laws] == [True, False, True]


@pytest.mark.parametrize("overrides, match", [
    ({"friction.endpiece_characteristic": "glue"}, r"friction\.endpiece_characteristic = 'glue'.*allowed"),
    ({"friction.endpiece_characteristic": "custom"}, r"needs a \[friction\.endpiece_custom\] table"),
    ({"friction.endpiece_custom": {"law": "stribeck"}}, r"endpiece_custom is given"),
    ({"magnet.motional_speed": "element"}, r"magnet\.motional_speed = 'element'.*vehicle, sliding"),
    ({"elements.intermediate_clearance": 1}, r"elements\.intermediate_clearance.*true or false"),
])
def test_bad_contact_options_name_key_and_range(overrides, match):
    with pytest.raises(ParameterError, match=match):
        load_params(overrides=overrides)
