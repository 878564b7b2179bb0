"""Calibration against a simulated time history (`calibrate.calibrate_simulation`,
`wheelrail calibrate simulate`): the coefficient of restitution e of a wheelset dropped
onto the rails (Hertzian contact, the first 60 ms: fall, impacts, bounces), recovered from
a synthetic normal-force history made with e = 0.8 plus 1 % noise, from a start 25 % away.
"""

import numpy as np
import pytest

import wheelrail_jax  # noqa: F401  (x64)
from wheelrail_jax.calibrate import (
    TimeSeriesData,
    calibrate_simulation,
    read_time_series,
    simulation_model_values,
)
from wheelrail_jax.cli import main

COLUMN = "ws1_left_tread_N_N"


@pytest.mark.slow  # minutes of compilation: outside the 15-minute default suite
def test_recovers_restitution_from_a_synthetic_wheelset_drop(tmp_path):
    from wheelrail_jax.simulate import load_scenario, with_values

    scenario = with_values(load_scenario("wheelset_tangent"),
                           {"contact.method": "hertz", "duration_s": 0.06})
    t = np.arange(1, 61) * 1e-3
    exact = np.asarray(simulation_model_values(
        scenario, TimeSeriesData(t, {COLUMN: np.ones(t.size)}), {"restitution": 0.8})[COLUMN])
    assert exact.max() > 2e4 and exact[0] == 0.0  # a drop: free fall, then impacts
    rms = float(np.sqrt(np.mean(exact**2)))
    noisy = exact + 0.01 * rms * np.random.default_rng(11).standard_normal(t.size)
    result, fitted = calibrate_simulation(scenario, TimeSeriesData(t, {COLUMN: noisy}),
                                          {"restitution": 0.6}, progress=False)
    assert result.converged
    assert result.params["restitution"] == pytest.approx(0.8, rel=0.02)
    assert result.std_error["restitution"] is not None
    assert np.sqrt(np.mean((fitted[COLUMN] - noisy) ** 2)) < 0.03 * rms
    result.write(tmp_path, measured=noisy, fitted=fitted[COLUMN])
    assert (tmp_path / "fit.png").stat().st_size > 5000


@pytest.mark.parametrize("body, message", [
    ("t,ws1_left_tread_N_N\n0,1\n", "first column must be time_s"),
    ("time_s,ws1_left_tread_force\n0,1\n0.1,2\n", "not supported"),
    ("time_s,ws1_y_m\n0,1\n0.1,nan\n", "not finite"),
    ("time_s,ws1_y_m\n0.1,1\n0.05,2\n", "increase"),
])
def test_bad_time_history_is_a_clean_error(tmp_path, capsys, body, message):
    path = tmp_path / "data.csv"
    path.write_text(body)
    with pytest.raises(ValueError, match=message):
        read_time_series(path)
    code = main(["calibrate", "simulate", "--scenario", "wheelset_tangent", "--data", str(path),
                 "--params", "restitution", "--out", str(tmp_path / "out")])
    assert code == 2 and message in capsys.readouterr().err
