"""Least-squares calibration (`wheelrail_jax.calibrate`, `wheelrail calibrate`).

References: scipy's `curve_fit` (an independent Levenberg-Marquardt with the same
covariance definition) on a closed-form model, and synthetic static contact data made by
the model at a known epsilon, recovered from a start 27 % away.
"""

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail_jax  # noqa: F401  (x64)
from wheelrail_jax.calibrate import Parameter, calibrate, parameter, read_static_data
from wheelrail_jax.cli import main


def test_reparametrisations_round_trip_and_respect_bounds():
    for p in (Parameter("e", 0.8, 0.0, 1.0), Parameter("k", 3e6, 0.0, None, 1e6),
              Parameter("x", -2.0), Parameter("b", 1.5, 1.0, 4.0)):
        u = p.to_unconstrained(p.initial)
        assert float(p.to_physical(u)) == pytest.approx(p.initial, rel=1e-12)
        h = 1e-6
        fd = (float(p.to_physical(u + h)) - float(p.to_physical(u - h))) / (2 * h)
        assert float(p.derivative(u)) == pytest.approx(fd, rel=1e-6)
    e = Parameter("e", 0.8, 0.0, 1.0)
    assert 0.0 < float(e.to_physical(40.0)) <= 1.0 and float(e.to_physical(-40.0)) > 0.0
    with pytest.raises(ValueError, match="strictly inside"):
        Parameter("e", 1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="unknown parameter"):
        parameter("stiffness", 1.0)


def _decay_problem(noise):
    t = np.linspace(0.0, 2.0, 25)
    rng = np.random.default_rng(3)
    y = 2.5 * np.exp(-1.3 * t) + 0.4 + noise * rng.standard_normal(t.size)
    return t, y


@pytest.mark.parametrize("optimizer", ["lm", "adam"])
def test_matches_scipy_curve_fit_values_and_standard_errors(optimizer):
    """y = A exp(-k t) + c with noise: identified values and Gauss-Newton standard errors
    equal scipy's curve_fit (pcov scaled by the residual variance, as here)."""
    import optax
    from scipy.optimize import curve_fit

    t, y = _decay_problem(0.02)

    def model(t, a, k, c):
        return a * np.exp(-k * t) + c

    popt, pcov = curve_fit(model, t, y, p0=[1.0, 0.5, 0.0])
    params = [Parameter("a", 1.0, 0.0, None), Parameter("k", 0.5, 0.0, 5.0),
              Parameter("c", 0.0)]

    def residuals(v):
        return v["a"] * jnp.exp(-v["k"] * t) + v["c"] - y

    if optimizer == "lm":
        res = calibrate(residuals, params, progress=False)
        assert res.iterations < 40
    else:
        res = calibrate(residuals, params, optimizer=optax.adam(0.05), max_iterations=3000,
                        progress=False, ftol=0.0)
    assert res.converged or optimizer == "adam"
    for k, name in enumerate("akc"):
        assert res.params[name] == pytest.approx(popt[k], rel=1e-5 if optimizer == "lm" else 1e-3)
        assert res.std_error[name] == pytest.approx(math.sqrt(pcov[k, k]),
                                                    rel=1e-4 if optimizer == "lm" else 1e-2)
    assert res.history[-1] <= res.history[0]


def test_noisy_loss_stops_at_its_floor():
    """A loss with a non-smooth floor (as an adaptive-step simulation's, where steps are
    accepted and rejected by noise): the fit stops there, at the minimum to the noise level;
    with patience = 1 it stops at the first evaluation that does not improve the best loss."""
    t, y = _decay_problem(0.0)
    params = [Parameter("a", 1.0, 0.0, None), Parameter("k", 0.5, 0.0, 5.0)]

    def residuals(v):
        exact = v["a"] * jnp.exp(-v["k"] * t) + 0.4 - y
        return exact + jax.lax.stop_gradient(1e-6 * jnp.sin(1e9 * v["a"] + 7.0 * t))

    res = calibrate(residuals, params, progress=False, max_iterations=200)
    assert res.converged and res.iterations < 60
    assert res.params["a"] == pytest.approx(2.5, rel=1e-5)
    assert res.params["k"] == pytest.approx(1.3, rel=1e-5)
    first = calibrate(residuals, params, progress=False, max_iterations=200, patience=1)
    assert first.converged and first.message == "no improvement in 1 evaluations"
    h = first.history
    assert h[-1] > min(h[:-1]) and all(b <= a for a, b in zip(h[:-2], h[1:-1]))
    with pytest.raises(ValueError, match="patience"):
        calibrate(residuals, params, progress=False, patience=0)


def test_report_is_strict_json_and_plot(tmp_path):
    t, y = _decay_problem(0.0)
    params = [Parameter("a", 1.0, 0.0, None), Parameter("k", 0.5, 0.0, 5.0), Parameter("c", 0.0)]

    def residuals(v):
        return v["a"] * jnp.exp(-v["k"] * t) + v["c"] - y

    res = calibrate(residuals, params, progress=False)
    assert res.converged
    assert res.params["k"] == pytest.approx(1.3, rel=1e-8)
    fitted = np.asarray(residuals(res.params)) + y
    res.write(tmp_path, measured=y, fitted=fitted)
    text = (tmp_path / "calibration.json").read_text()
    out = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
    assert set(out) == {"params", "std_error", "loss", "iterations", "converged"}
    assert set(out["params"]) == {"a", "k", "c"} and out["converged"] is True
    assert (tmp_path / "fit.png").stat().st_size > 5000
    # one parameter the residuals do not depend on: no standard error (JSON null)
    res = calibrate(lambda v: v["a"] * jnp.exp(-1.3 * t) + 0.4 - y + 0.0 * v["b"],
                    [Parameter("a", 1.0), Parameter("b", 0.3)], progress=False)
    assert res.to_json()["std_error"]["b"] is None
    assert res.params["a"] == pytest.approx(2.5, rel=1e-8)


COLUMNS = "shift_m,yaw_rad,vertical_load_N,side,quantity,value\n"


@pytest.mark.parametrize("body, message", [
    ("shift_m,yaw_rad,side,quantity,value\n0,0,left,penetration_m,1e-4\n", "vertical_load_N"),
    (COLUMNS + "0,0,1e4,left,stress,1e-4\n", "unknown quantity 'stress'"),
    (COLUMNS + "0,0,1e4,left,penetration_m,nan\n", "not finite"),
    (COLUMNS + "0,0,1e4,middle,penetration_m,1e-4\n", "side"),
    (COLUMNS + "0,0,1e4,left,penetration_m,abc\n", "not a number"),
    (COLUMNS, "no data rows"),
    (COLUMNS + "2,0,1e4,left,penetration_m,1e-4\n", "metres"),
])
def test_bad_csv_is_a_clean_error(tmp_path, capsys, body, message):
    path = tmp_path / "data.csv"
    path.write_text(body)
    with pytest.raises(ValueError, match=message):
        read_static_data(path)
    code = main(["calibrate", "static", "--data", str(path), "--params", "epsilon",
                 "--out", str(tmp_path / "out")])
    assert code == 2
    assert message.split("'")[0] in capsys.readouterr().err


def test_cli_rejects_unknown_parameter(tmp_path, capsys):
    path = tmp_path / "data.csv"
    path.write_text(COLUMNS + "0,0,1e4,left,penetration_m,1e-4\n")
    code = main(["calibrate", "static", "--data", str(path), "--params", "stiffness",
                 "--out", str(tmp_path)])
    assert code == 2 and "stiffness" in capsys.readouterr().err


@pytest.mark.slow  # minutes of compilation: outside the 15-minute default suite
def test_recovers_epsilon_from_synthetic_static_data(tmp_path, capsys):
    """Data: penetration, patch length, width and area of the left wheel at three shifts,
    made by the non-Hertzian model at eps = 0.55 with 0.3 % noise; start 0.70 (27 % away);
    recovered within 1 %, through the command line."""
    from wheelrail_jax.calibrate import StaticData, static_model_values
    from wheelrail_jax.contact import ContactModel
    from wheelrail_jax.geometry import WheelsetGeometry
    from wheelrail_jax.profiles import rail_profile, split_tread_flange, wheel_profile
    from wheelrail_jax.track import tangent_track

    ds, dtheta_deg = 4e-4, 15.0
    model = ContactModel(method="nonhertz", ds=ds, dtheta=math.radians(dtheta_deg),
                         tangential="polach")
    geometry = WheelsetGeometry.build(split_tread_flange(wheel_profile("s1002")),
                                      nominal_radius=0.46)
    track = tangent_track(rail_profile("uic60", None))
    quantities = ["penetration_m", "patch_length_m", "patch_width_m", "area_m2"]
    shifts = [0.0015, 0.003, 0.0045]
    rows = [(s, 0.0, 1e4, 0, q) for s in shifts for q in quantities]
    data = StaticData(*(np.array([r[k] for r in rows]) for k in range(5)),
                      np.ones(len(rows)))
    exact = np.asarray(static_model_values(model, geometry, track, data, {"epsilon": 0.55}))
    noisy = exact * (1.0 + 0.003 * np.random.default_rng(7).standard_normal(exact.size))
    path = tmp_path / "measured.csv"
    path.write_text(COLUMNS + "".join(f"{s},{y},{w},left,{q},{float(v)!r}\n"
                                      for (s, y, w, _, q), v in zip(rows, noisy)))
    out = tmp_path / "calib"
    code = main(["calibrate", "static", "--data", str(path), "--params", "epsilon=0.70",
                 "--method", "nonhertz", "--ds", str(ds), "--dtheta-deg", str(dtheta_deg),
                 "--tangential", "polach", "--out", str(out), "--no-progress"])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    saved = json.loads((out / "calibration.json").read_text())
    assert printed == saved and saved["converged"]
    eps = saved["params"]["epsilon"]
    assert eps == pytest.approx(0.55, rel=0.01)
    # the standard error is of the size of the noise's effect, and covers the error
    assert 0.0 < saved["std_error"]["epsilon"] < 0.01
    assert abs(eps - 0.55) < 4 * saved["std_error"]["epsilon"]
    assert (out / "fit.png").stat().st_size > 5000
