"""The plain full-model right-hand side ``mtb_mbs.mbs.full_rhs.FullModel``:

- ``rhs`` against the right-hand side of the ASSEMBLED Exudyn system (to round-off),
  also after the drive changed at a fixed state (issue 9 item 7a: the ODE2 force cache
  must not return forces of the old inputs);
- ``jacobian`` (incl. ∂/∂v_v, ∂/∂u_B) against differences of ``rhs``, and the eigenvalues
  of the linearization against an independent 8th-order difference Jacobian of the
  assembled Exudyn RHS (≤ 1e-9 relative, issue 9 item 7b);
- the quasi-steady state of Newton's method is a static balance.
"""
from __future__ import annotations

import numpy as np
import pytest

from mtb_mbs.model import core as mc
from mtb_mbs.mbs.assembly import Drive, build_model
from mtb_mbs.mbs.full_rhs import FullModel
from mtb_mbs.mbs.linearize import AssembledRHS, constant_inputs, jacobian, quasi_steady_state
from mtb_mbs.model.params import load_params

from finite_differences import d8

@pytest.fixture(scope="module")
def params():
    return load_params()


@pytest.fixture(scope="module")
def model(params):
    return build_model(params, Drive(v0_m_s=30 / 3.6))


@pytest.fixture(scope="module")
def fm(model):
    return FullModel.from_model(model)


def _perturbed(x0, rng):
    x = x0.copy()
    x[:12] += rng.normal(size=12) * 2e-4
    x[12:24] += rng.normal(size=12) * 2e-2
    x[24:] *= 1.0 + 0.05 * rng.normal(size=4)
    return x


def test_full_model_built_from_params_equals_the_assembled_models(params, model, fm):
    """FullModel(params) assembles the same matrices and core as the Exudyn model."""
    fp = FullModel(params, u_nominal_V=model.drive.u_on_V)
    np.testing.assert_array_equal(fp.K, model.K_total)
    np.testing.assert_array_equal(fp.D, model.D_total)
    np.testing.assert_array_equal(fp.mass_diag, model.mass_diag)
    x = _perturbed(quasi_steady_state(model, 30 / 3.6), np.random.default_rng(3))
    np.testing.assert_array_equal(fp.rhs(x, 8.0, 110.0), fm.rhs(x, 8.0, 110.0))


def test_full_model_rhs_equals_assembled_exudyn_rhs(model, fm):
    """Same ẋ as Exudyn's assembled system (K, D, pads, masses, both user functions) to
    round-off, at states off equilibrium, for several inputs at the SAME state and time:
    the ODE2 force cache is keyed on v_v and u_B too (issue 9 item 7a)."""
    rng = np.random.default_rng(11)
    x0 = quasi_steady_state(model, 30 / 3.6)
    for k in range(3):
        x = _perturbed(x0, rng)
        for v, u in ((30 / 3.6, 110.0), (12 / 3.6, 110.0), (12 / 3.6, 60.0), (30 / 3.6, 110.0)):
            with constant_inputs(model, v, u):
                fa = AssembledRHS(model)(0.0, x)
            fp = fm.rhs(x, v, u)
            scale = np.concatenate([np.full(12, np.abs(fp[:12]).max()), np.full(12, np.abs(fp[12:24]).max()),
                                    np.full(4, np.abs(fp[24:]).max())])
            np.testing.assert_array_less(np.abs(fa - fp) / scale, 1e-12)
    # and the inputs do change the forces at that state (the test above can fail)
    assert np.abs(fm.rhs(x, 30 / 3.6, 110.0)[12:24] - fm.rhs(x, 12 / 3.6, 60.0)[12:24]).max() > \
        1e-3 * np.abs(fm.rhs(x, 30 / 3.6, 110.0)[12:24]).max()


def test_full_model_jacobian_equals_differences_of_rhs(model, fm):
    """J (28, 30) = ∂ẋ/∂(x, v_v, u_B) against 8th-order differences of FullModel.rhs."""
    rng = np.random.default_rng(5)
    x = _perturbed(quasi_steady_state(model, 30 / 3.6), rng)
    v, u = 9.0, 105.0
    J = fm.jacobian(x, v, u)
    assert J.shape == (28, 30)
    z0 = np.concatenate([x, [v, u]])
    h = np.concatenate([np.full(12, 1e-5), np.full(12, 1e-2), np.full(4, 1e-4), [1e-2, 1.0]])

    def F(z):
        return fm.rhs(z[:28], z[28], z[29])

    Jfd = np.column_stack([d8(F, z0, np.eye(30)[k], h[k]) for k in range(30)])
    row_scale = np.abs(Jfd).max(axis=1, keepdims=True) + 1e-300
    np.testing.assert_array_less(np.abs(J - Jfd) / row_scale, 1e-9)
    np.testing.assert_array_equal(fm.state_jacobian(x, v, u), J[:, :28])


@pytest.mark.parametrize("v_kmh", [40.0, 5.0])
def test_eigenvalues_exact_against_assembled_exudyn_differences(model, fm, v_kmh):
    """All 28 eigenvalues of the exact linearization agree with those of an independent
    8th-order difference Jacobian of the assembled Exudyn RHS to ≤ 1e-9 relative
    (the former central differences with 1e-6 relative steps: ≈ 2e-7 in the flux rows)."""
    v = v_kmh / 3.6
    u = model.drive.u_on_V
    x0 = quasi_steady_state(model, v)
    A = jacobian(model, x0, v)
    h = np.concatenate([np.full(12, 1e-5), np.full(12, 1e-2), np.full(4, 1e-4)])
    with constant_inputs(model, v, u):
        f = AssembledRHS(model)
        Afd = np.column_stack([d8(lambda x: f(0.0, x), x0, np.eye(28)[k], h[k]) for k in range(28)])
    ev = np.sort_complex(np.linalg.eigvals(A))
    ev_fd = np.linalg.eigvals(Afd)
    err = [np.min(np.abs(ev_fd - lam)) / abs(lam) for lam in ev]
    assert max(err) <= 1e-9, max(err)


def test_quasi_steady_state_newton(model, fm):
    """Newton's quasi-steady state: q̇ = 0, M q̈ = 0 and φ̇ = 0 to round-off; K q₀ carries the
    contact forces; the flux equals the core's steady flux at the deflected geometry."""
    v, u = 25 / 3.6, model.drive.u_on_V
    x0 = fm.steady_state(v, u)
    assert np.all(x0[12:24] == 0.0)
    f = fm.rhs(x0, v, u)
    Q, _ = mc.evaluate_rates(model.core, x0[:12].reshape(4, 3), np.zeros((4, 3)), x0[24:], v, u)
    assert np.abs(model.mass_diag * f[12:24]).max() < 1e-9 * np.abs(Q).max()
    assert np.abs(f[24:]).max() < 1e-12 * np.abs(x0[24:]).max()
    np.testing.assert_allclose(x0[24:], mc.steady_flux(model.core, x0[:12].reshape(4, 3), v, u), rtol=1e-10)
    # a different start converges to the same state
    x1 = fm.steady_state(v, u, x_guess=x0 + 1e-4)
    np.testing.assert_allclose(x1, x0, rtol=1e-9, atol=1e-15)
