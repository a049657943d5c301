"""`stability --model corner --control ...` over the default velocity range (issue 12 item 5):
velocities without an oscillatory open-loop mode are skipped with a note, the rest is analysed."""
import json

import numpy as np
import pytest

from mtb_mbs.cli.app import main
from mtb_mbs.model.params import load_params
from mtb_mbs.reduced import make_model
from mtb_mbs.stability import velocity_grid_kmh
from mtb_mbs.stability.eigen import eigen_of_jacobian
from mtb_mbs.stability.jacobian import system_jacobian

KMH = 1 / 3.6


CONDITIONS = {
    # the reference corner: the 1/v lateral friction overdamps the yaw mode near standstill
    "reference": ([], {}, {}),
    # the literature's assumptions: open loop unstable at low speed, the control must stabilize it
    "no lateral friction, zeta 0.2 %": (["--no-lateral-friction", "--set", "damping.modal_damping_ratio=0.002"],
                                        {"damping.modal_damping_ratio": 0.002}, {"lateral_friction": False}),
}


@pytest.mark.parametrize("condition", list(CONDITIONS))
@pytest.mark.parametrize("control", ["constant-force", "anti-phase"])
def test_corner_control_over_the_default_range_skips_overdamped_velocities(control, condition, capsys):
    args, overrides, options = CONDITIONS[condition]
    argv = ["stability", "--model", "corner", "--control", control, "--json", *args]
    assert main(argv) == 0
    cap = capsys.readouterr()
    res = json.loads(cap.out)
    grid = velocity_grid_kmh(150.0, 0.5, 150)
    # independently: the open loop's critical mode at every grid velocity
    model = make_model("corner", load_params(overrides=overrides or None), **options)
    none = []
    for vk in grid:
        x0 = model.steady_state(vk * KMH)
        if eigen_of_jacobian(system_jacobian(model, x0, vk * KMH), vk * KMH, x0).crit is None:
            none.append(vk)
    np.testing.assert_allclose(res["skipped_v_kmh"], none, rtol=1e-9)
    assert len(res["v_kmh"]) == len(grid) - len(none) > 100
    assert bool(none) == (condition == "reference")
    if none:
        assert f"mtb-mbs: note: --control {control}: no oscillatory mode (overdamped) at {len(none)} velocit" in cap.err
    if control == "anti-phase":
        # 1.05 x the minimal stabilizing gain: the closed loop is stable at every analysed velocity
        assert res["gain_Wb_per_rad"] == pytest.approx(1.05 * res["k_min_Wb_per_rad"])
        assert max(res["max_real"]) < 0
        if condition != "reference":
            assert res["k_min_Wb_per_rad"] > 0        # the open loop needs the control
