"""Parameter set: TOML loading, overrides, clear errors on bad input."""
import dataclasses
import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mtb_mbs.cli import main
from mtb_mbs.model.params import (
    BrakeParams,
    ParameterError,
    load_params,
    params_from_dict,
    params_hash,
    params_to_dict,
)


def write(tmp_path, text, name="p.toml"):
    f = tmp_path / name
    f.write_text(text)
    return f


def test_reference_round_trip_through_dict_and_json():
    p = load_params()
    d = json.loads(json.dumps(params_to_dict(p)))
    assert params_from_dict(d) == p
    assert params_hash(params_from_dict(d)) == params_hash(p)


def test_toml_overrides_key_by_key(tmp_path):
    f = write(tmp_path, """
[frame]
magnet_mass_kg = 200
[frame.track_rod]
I_m4 = 2.0e-5
[elements]
n_e = 7
[friction]
characteristic = "steep1"
""")
    p = load_params(f)
    ref = BrakeParams()
    assert p.frame.magnet_mass_kg == 200.0
    assert p.frame.track_rod.I_m4 == 2.0e-5
    assert p.frame.track_rod.A_m2 == ref.frame.track_rod.A_m2  # untouched keys stay
    assert p.elements.n_e == 7 and p.friction.characteristic == "steep1"
    assert p.magnet == ref.magnet
    # dotted overrides on top, and dataclasses.replace for variants
    p2 = load_params(f, overrides={"frame.magnet_mass_kg": 150.0, "supply": {"u_B_V": 100.0}})
    assert p2.frame.magnet_mass_kg == 150.0 and p2.supply.u_B_V == 100.0
    p3 = dataclasses.replace(p2, damping=dataclasses.replace(p2.damping, modal_damping_ratio=0.02))
    assert p3.damping.modal_damping_ratio == 0.02


def test_section_of_a_scenario_file(tmp_path):
    f = write(tmp_path, "[params.magnet]\nturns = 400\n[solver]\nmethod = 'DOPRI5'\n")
    assert load_params(f, section="params").magnet.turns == 400.0


def test_custom_tabulated_friction_from_csv_relative_to_file(tmp_path):
    (tmp_path / "mu.csv").write_text("v,mu\n0,0.2\n5,0.15\n20,0.1\n")
    f = write(tmp_path, '[friction]\ncharacteristic = "custom"\n[friction.custom]\nlaw = "tabulated"\ncsv = "mu.csv"\n')
    p = load_params(f)
    assert p.friction.law.mu(0.0) == pytest.approx(0.2)


@pytest.mark.parametrize("text,key", [
    ("[frame]\nmagnet_mass_kg = -3\n", "frame.magnet_mass_kg"),
    ("[frame]\npad_stiffness_N_per_m = -1e6\n", "frame.pad_stiffness_N_per_m"),
    ("[frame.track_rod]\nI_m4 = 0\n", "frame.track_rod.I_m4"),
    ("[frame.conn_beam]\nE_Pa = -1\n", "frame.conn_beam.E_Pa"),
    ("[elements]\npole_width_m = 0\n", "elements.pole_width_m"),
    ("[magnet]\nG_S = 0\n", "magnet.G_S"),
    ("[magnet]\nG_S = -2\n", "magnet.G_S"),
    ("[elements]\nn_e = 1\n", "elements.n_e"),
    ("[elements]\nn_e = 4.5\n", "elements.n_e"),
    ("[friction]\ncharacteristic = 'slippery'\n", "friction.characteristic"),
    ("[friction]\neps_v_m_per_s = 0\n", "friction.eps_v_m_per_s"),
    ("[frame]\nmagnet_mass = 3\n", "frame.magnet_mass"),
    ("[nonsense]\na = 1\n", "nonsense"),
    ("[frame]\nmagnet_mass_kg = 'heavy'\n", "frame.magnet_mass_kg"),
    ("[friction]\nlateral = 1\n", "friction.lateral"),
    ("[damping]\nmodal_damping_ratio = 1.5\n", "damping.modal_damping_ratio"),
])
def test_bad_values_name_file_and_key(tmp_path, text, key):
    f = write(tmp_path, text)
    with pytest.raises(ParameterError) as err:
        load_params(f)
    msg = str(err.value)
    assert str(f) in msg and key in msg, msg


def test_non_monotone_tabulated_friction_is_rejected(tmp_path):
    (tmp_path / "mu.csv").write_text("v,mu\n0,0.2\n5,0.25\n20,0.1\n")
    f = write(tmp_path, '[friction]\ncharacteristic = "custom"\n[friction.custom]\nlaw = "tabulated"\ncsv = "mu.csv"\n')
    with pytest.raises(ParameterError, match="mu"):
        load_params(f)


def test_malformed_toml_names_the_file(tmp_path):
    f = write(tmp_path, "[frame\nmagnet_mass_kg = 3\n")
    with pytest.raises(ParameterError, match="malformed TOML"):
        load_params(f)
    with pytest.raises(ParameterError, match="no such"):
        load_params(tmp_path / "missing.toml")


def test_cli_reports_bad_file_without_traceback(tmp_path, capsys):
    f = write(tmp_path, "[params.magnet]\nG_S = -1\n")
    assert main(["params", "--scenario", str(f)]) == 2
    err = capsys.readouterr().err
    assert "magnet.G_S" in err and "Traceback" not in err


SECTIONS = {
    "frame": ["magnet_mass_kg", "gauge_m", "magnet_pitch_m", "pad_stiffness_N_per_m", "track_rod", "foo"],
    "elements": ["n_e", "gap_m", "pole_width_m", "endpiece_length_m"],
    "magnet": ["G_S", "turns", "iron_reluctance_per_H", "Rv_inf_per_H", "lead_decay"],
    "air_gap": ["s0_m", "s_h_m", "y_h_m"],
    "supply": ["u_B_V", "R_14_ohm", "R_w_ohm"],
    "friction": ["characteristic", "eps_v_m_per_s", "lateral", "custom"],
    "damping": ["modal_damping_ratio"],
    "bogus": ["x"],
}
values = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                   st.text(max_size=5), st.booleans(), st.lists(st.integers(), max_size=3),
                   st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.sampled_from(sorted(SECTIONS)), st.data(), min_size=1, max_size=3), st.data())
def test_random_malformed_input_gives_only_parameter_errors(tables, data):
    d = {}
    for sec in tables:
        keys = data.draw(st.lists(st.sampled_from(SECTIONS[sec]), min_size=1, max_size=3, unique=True))
        d[sec] = {k: data.draw(values) for k in keys}
    try:
        p = params_from_dict(d, source="random.toml")
    except ParameterError as exc:
        assert "random.toml" in str(exc)
        return
    # accepted input is a valid parameter set: it survives the dict/JSON round trip unchanged
    assert isinstance(p, BrakeParams)
    assert params_from_dict(json.loads(json.dumps(params_to_dict(p)))) == p


def test_two_elements_with_reference_endpieces_name_file_and_key(tmp_path):
    f = write(tmp_path, "[elements]\nn_e = 2\n")
    with pytest.raises(ParameterError) as err:
        load_params(f)
    assert str(f) in str(err.value) and "endpiece_length_m" in str(err.value)
    ok = write(tmp_path, "[elements]\nn_e = 2\nendpiece_length_m = 0.495\n", name="ok.toml")
    assert load_params(ok).elements.n_e == 2
