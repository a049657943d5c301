"""The reference braking manoeuvre (thesis Fig. 3a) with the full Exudyn model (slow)."""
import numpy as np
import pytest

from mtb_mbs.mbs.assembly import Drive, build_model
from mtb_mbs.mbs.linearize import linearize
from mtb_mbs.report.results import summarize
from mtb_mbs.model.scenario import load_scenario
from mtb_mbs.mbs.simulate import run


SCENARIOS = ("reference_braking", "critical_braking")
_RUNS = {}


def _braking(name):
    if name not in _RUNS:
        sc = load_scenario(name)
        res = run(sc, progress=False)
        _RUNS[name] = (sc, res, summarize(res, res.rows))
    return _RUNS[name]


@pytest.fixture(scope="module", params=SCENARIOS)
def scenario_name(request):
    return request.param


@pytest.fixture(scope="module")
def braking():
    return _braking("reference_braking")


def _sweep(name):
    sc = load_scenario(name)
    m = build_model(sc.params, Drive(v0_m_s=sc.manoeuvre.v0_m_s, u_on_V=sc.params.supply.u_B_V))
    out, x = [], None
    v_top = sc.manoeuvre.v0_m_s * 3.6
    for v_kmh in [v for v in (100, 70, 50, 35, 25, 18, 12, 8, 5, 3, 2) if v <= v_top]:
        lin = linearize(m, v_kmh / 3.6, x_guess=x)
        x = lin.x0
        out.append((v_kmh, lin.critical, lin.critical_frequency_hz, bool(np.max(lin.eigenvalues.real) > 0),
                    [abs(e.imag) / (2 * np.pi) for e in lin.eigenvalues if e.real > 0 and e.imag > 1.0]))
    return out


@pytest.mark.slow
def test_summary_agrees_with_linearization(scenario_name):
    """Growing vibrations in the simulated manoeuvre if and only if the quasi-steady states along it
    are unstable somewhere (the manoeuvre is slow: −1.5 m/s²); when they grow, the dominant
    brake-force frequency is the critical eigenfrequency (±2 Hz) and the onset lies in the unstable range."""
    sc, res, s = _braking(scenario_name)
    sweep = _sweep(scenario_name)
    unstable = [v for v, lam, f, u, fs in sweep if u]
    assert s["vibrations_grow"] == bool(unstable), (s, sweep)
    if unstable:
        # the vibration's frequency is one of the unstable eigenfrequencies
        f_unstable = [f for v, lam, f, u, fs in sweep for f in fs]
        assert min(abs(s["dominant_frequency_hz"] - f) for f in f_unstable) < 2.0
        assert min(unstable) - 5 <= s["vibration_onset_velocity_kmh"] <= max(unstable) + 10
    # the brake force rises as the velocity falls (falling friction characteristic, thesis §3.1)
    r = res.rows
    Fb, v = r["F_brake"], r["v_v"]
    assert np.mean(Fb[(v > 0.8 * sc.manoeuvre.v0_m_s)]) < np.mean(Fb[(v < 10 / 3.6) & (v > 2 / 3.6)])
    # after the current shutdown the attraction vanishes and the brake force decays
    t_off = sc.manoeuvre.current_shutdown_s
    assert Fb[-1] < 0.2 * Fb[np.searchsorted(r["t"], t_off) - 1]
    assert s["energy_input_J"] == pytest.approx(r["E_mech"][-1])


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="reference parameter set: quasi-steady states stable over 100-0 km/h "
                                        "(lateral friction at the distributed elements damps the yaw mode), "
                                        "see docs/model.md section 6; critical_braking shows the growth")
def test_thesis_fig3a_growing_28hz_vibrations(braking):
    """Thesis §3.1/§3.2: vibrations grow below some velocity, the brake force oscillates at ≈ 28 Hz."""
    sc, res, s = braking
    assert s["vibrations_grow"]
    assert s["dominant_frequency_hz"] == pytest.approx(28.0, abs=2.0)
