"""The output grid of a run is the cubic Hermite interpolant of the accepted steps
(mtb_mbs.mbs.simulate.hermite_interpolate): exact for cubics, the same interpolant as scipy's
CubicHermiteSpline, independent of the block size it is evaluated in."""
import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

import mtb_mbs.mbs.simulate as sim


def test_reproduces_a_cubic_exactly_on_uneven_steps():
    rng = np.random.default_rng(3)
    ts = np.cumsum(rng.uniform(1e-4, 3e-3, 400))
    c = rng.normal(size=(4, 3))                              # x_j(t) = c0 + c1 t + c2 t² + c3 t³

    def x(t):
        return c[0] + c[1] * t[:, None] + c[2] * t[:, None] ** 2 + c[3] * t[:, None] ** 3

    def dx(t):
        return c[1] + 2 * c[2] * t[:, None] + 3 * c[3] * t[:, None] ** 2
    t = np.linspace(ts[0], ts[-1], 2001)
    np.testing.assert_allclose(sim.hermite_interpolate(ts, x(ts), dx(ts), t), x(t), rtol=0, atol=1e-13)


@pytest.mark.parametrize("chunk", [1, 7, 4096])
def test_same_interpolant_as_scipy_in_any_block_size(chunk, monkeypatch):
    monkeypatch.setattr(sim, "HERMITE_CHUNK", chunk)
    rng = np.random.default_rng(5)
    ts = np.cumsum(rng.uniform(1e-4, 1e-2, 300))
    xs, dxs = rng.normal(size=(300, 28)), rng.normal(size=(300, 28))
    t = np.concatenate([ts[:5], np.sort(rng.uniform(ts[0], ts[-1], 997)), ts[-1:]])   # incl. the step points
    ref = CubicHermiteSpline(ts, xs, dxs, axis=0)(t)
    np.testing.assert_allclose(sim.hermite_interpolate(ts, xs, dxs, t), ref, rtol=0, atol=1e-11 * np.abs(ref).max())
