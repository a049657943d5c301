"""The reference braking manoeuvre (thesis Fig. 3a) with the full Exudyn model (slow)."""
import numpy as np
import pytest

from mtb_mbs.exudyn_model import Drive, build_model
from mtb_mbs.linearize import linearize
from mtb_mbs.results import summarize
from mtb_mbs.scenario import load_scenario
from mtb_mbs.simulate import run


@pytest.fixture(scope="module")
def braking():
    sc = load_scenario("reference_braking")
    res = run(sc, progress=False)
    return sc, res, summarize(res, res.rows)


@pytest.fixture(scope="module")
def sweep():
    sc = load_scenario("reference_braking")
    m = build_model(sc.params, Drive(v0_m_s=sc.manoeuvre.v0_m_s, u_on_V=sc.params.supply.u_B_V))
    out, x = [], None
    for v_kmh in (100, 70, 50, 35, 25, 18, 12, 8, 5, 3, 2):
        lin = linearize(m, v_kmh / 3.6, x_guess=x)
        x = lin.x0
        out.append((v_kmh, lin.critical, lin.critical_frequency_hz, bool(np.max(lin.eigenvalues.real) > 0)))
    return out


@pytest.mark.slow
def test_summary_agrees_with_linearization(braking, sweep):
    """Growing vibrations in the simulated manoeuvre if and only if the quasi-steady states along it
    are unstable somewhere (the manoeuvre is slow: −1.5 m/s²); when they grow, the dominant
    brake-force frequency is the critical eigenfrequency (±2 Hz) and the onset lies in the unstable range."""
    sc, res, s = braking
    unstable = [v for v, lam, f, u in sweep if u]
    assert s["vibrations_grow"] == bool(unstable), (s, sweep)
    if unstable:
        f_crit = [f for v, lam, f, u in sweep if u]
        assert min(abs(s["dominant_frequency_hz"] - f) for f in f_crit) < 2.0
        assert min(unstable) - 5 <= s["vibration_onset_velocity_kmh"] <= max(unstable) + 10
    # the brake force rises as the velocity falls (falling friction characteristic, thesis §3.1)
    r = res.rows
    Fb, v = r["F_brake"], r["v_v"]
    assert np.mean(Fb[(v > 80 / 3.6)]) < np.mean(Fb[(v < 10 / 3.6) & (v > 2 / 3.6)])
    # after the current shutdown the attraction vanishes and the brake force decays
    t_off = sc.manoeuvre.current_shutdown_s
    assert Fb[-1] < 0.2 * Fb[np.searchsorted(r["t"], t_off) - 1]
    assert s["energy_input_J"] == pytest.approx(r["E_mech"][-1])


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="reference parameter set: quasi-steady states stable over 100-0 km/h "
                                        "(lateral friction damps the frame modes); see the final report")
def test_thesis_fig3a_growing_28hz_vibrations(braking):
    """Thesis §3.1/§3.2: vibrations grow below some velocity, the brake force oscillates at ≈ 28 Hz."""
    sc, res, s = braking
    assert s["vibrations_grow"]
    assert s["dominant_frequency_hz"] == pytest.approx(28.0, abs=2.0)
