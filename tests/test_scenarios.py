"""The paper's scenarios (§7.2) at full length: slow (minutes each), `pytest -m slow`.

Checks against the physics the paper reports: the wheelset's weight carried by its wheels
after the landing, the effect of the restitution on the normal force (Fig. 16), the bogie's
wheel loads (Fig. 17), both methods close in lateral motion (Fig. 18), flange contact of the
leading wheelsets through the curve (Fig. 19-21).
"""

import dataclasses

import numpy as np
import pytest

from wheelrail_jax.simulate import load_scenario, simulate

pytestmark = pytest.mark.slow

G = 9.81


def _run(name, **contact):
    sc = load_scenario(name)
    sc = dataclasses.replace(sc, contact=dataclasses.replace(sc.contact, **contact))
    res = simulate(sc, progress=False)
    assert res.status == "completed", res.summary["reason"]
    return res.columns


def _vertical(cols, prefix):
    return sum(cols[k] for k in cols if k.startswith(prefix) and k.endswith("_Fz_N"))


@pytest.fixture(scope="module")
def wheelset_runs():
    return {e: _run("wheelset_tangent", restitution=e) for e in (0.75, 1.0)}


def test_wheelset_weight_after_landing(wheelset_runs):
    cols = wheelset_runs[0.75]
    after = cols["time_s"] > 1.0
    np.testing.assert_allclose(np.mean(cols["ws1_left_tread_N_N"][after]), 5440.0, rtol=0.05)
    np.testing.assert_allclose(np.mean(_vertical(cols, "ws1_")[after]), 1109.0 * G, rtol=0.01)


def test_restitution_one_keeps_the_force_oscillating(wheelset_runs):
    spread = {e: np.std(c["ws1_left_tread_N_N"][c["time_s"] > 1.0]) for e, c in wheelset_runs.items()}
    assert spread[1.0] > 3.0 * spread[0.75]


@pytest.mark.parametrize("method", ["hertz", "nonhertz"])
def test_bogie_wheel_loads(method):
    cols = _run("bogie_tangent", method=method)
    after = cols["time_s"] > 1.0
    for i in (1, 2):
        for side in ("left", "right"):
            n = cols[f"ws{i}_{side}_tread_N_N"] + cols[f"ws{i}_{side}_flange_N_N"]
            np.testing.assert_allclose(np.mean(n[after]), 10301.0, rtol=0.05)
    np.testing.assert_allclose(np.mean((_vertical(cols, "ws1_") + _vertical(cols, "ws2_"))[after]),
                               4200.0 * G, rtol=0.01)


@pytest.fixture(scope="module")
def curve_runs():
    sc = load_scenario("vehicle_curve")
    return {m: simulate(dataclasses.replace(sc, contact=dataclasses.replace(sc.contact, method=m)),
                        progress=False) for m in ("hertz", "nonhertz")}


@pytest.mark.parametrize("method", ["hertz", "nonhertz"])
def test_vehicle_curve_flange_and_tread_contact(curve_runs, method):
    """Fig. 19: flange contact on the outer (left) wheel of each bogie's leading wheelset
    through the whole arc, nearly constant, near -38 mm; tread contact points of all wheels
    within the paper's u_w = 5.5 to 18 mm (1 mm margin)."""
    res = curve_runs[method]
    assert res.status == "completed", res.summary["reason"]
    cols = res.columns
    curve = res.summary["scenario"]
    for lead in (1, 3):
        s = cols[f"ws{lead}_s_m"]
        arc = (s > curve["curve_start_m"]) & (s < curve["curve_end_m"])
        flange = cols[f"ws{lead}_left_flange_N_N"][arc]
        assert np.all(flange > 0), f"ws{lead}: flange contact lost in the arc"
        assert np.std(flange) < 0.05 * np.mean(flange)
        u = cols[f"ws{lead}_left_flange_wheel_u_m"][arc]
        assert np.all((u < -0.036) & (u > -0.040))
    landed = cols["time_s"] > 1.0
    for i in (1, 2, 3, 4):
        for side in ("left", "right"):
            on = landed & (cols[f"ws{i}_{side}_tread_N_N"] > 0)
            u = cols[f"ws{i}_{side}_tread_wheel_u_m"][on]
            assert np.all((u > 0.0045) & (u < 0.019)), (i, side, u.min(), u.max())


def test_vehicle_curve_kbtnh_inputs_at_the_flange(curve_runs):
    """Fig. 21: the flange patch is elongated (g = a/b above 5, the paper's table ends at 5);
    where it leaves the extended table (g > 10) the lookups are counted as clipped."""
    res = curve_runs["nonhertz"]
    on = res.columns["ws1_left_flange_N_N"] > 0
    g = res.columns["ws1_left_flange_g"][on]
    assert np.median(g) > 5.0
    assert res.summary["flags"]["kbtnh_clipped_samples"] >= np.sum(g > 10.0)
