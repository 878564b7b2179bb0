"""`wheelrail simulate`: scenarios and templates, bad input refused before any work with the
key named, exit status by run status, and a short end-to-end run."""

import json
import math
import subprocess
import sys
import types

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import wheelrail_jax.simulate as sim
from wheelrail_jax.cli import main
from wheelrail_jax.simulate import ResultsWriter, load_scenario

SIDES, ZONES = ("left", "right"), ("tread", "flange")
CONTACT = ("N_N", "Fy_N", "Fz_N", "wheel_u_m", "xi", "eta", "phi_per_m")
KBTNH = ("g", "psi", "nu", "alpha", "chi")
WHEELSETS = {"wheelset": 1, "bogie": 2, "vehicle": 4}


def issue9_columns(n_wheelsets, nonhertz):
    """The results.csv columns of issue 9, item 5."""
    cols = ["time_s"]
    for i in range(1, n_wheelsets + 1):
        cols += [f"ws{i}_{q}" for q in ("s_m", "y_m", "z_m", "roll_rad", "yaw_rad")]
        for side in SIDES:
            for zone in ZONES:
                names = CONTACT + (KBTNH if nonhertz else ())
                cols += [f"ws{i}_{side}_{zone}_{q}" for q in names]
    return cols


def test_list_and_print_scenarios(tmp_path, capsys):
    assert main(["simulate", "--list-scenarios"]) == 0
    listed = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in listed] == sim.scenario_names()
    assert main(["simulate", "--print-scenario", "vehicle_curve"]) == 0
    path = tmp_path / "mine.toml"
    path.write_text(capsys.readouterr().out)
    assert load_scenario(path) == load_scenario("vehicle_curve")
    assert main(["simulate", "--print-scenario", "vehicle_curv"]) == 2
    assert "did you mean 'vehicle_curve'" in capsys.readouterr().err


def test_bad_config_gives_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('model = "bogie"\nduration_s = 1.0\nspeed_m_s = 18.3\n'
                   "[contact]\nrestituion = 0.5\n")
    proc = subprocess.run([sys.executable, "-m", "wheelrail_jax", "simulate", "--config",
                           str(bad), "--out", str(tmp_path / "run")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "wheelrail simulate: error: unknown key 'contact.restituion' (did you mean "
        "'contact.restitution'?)"]
    assert not (tmp_path / "run").exists()  # nothing made before the check


@pytest.fixture
def fake_core(monkeypatch):
    """A stand-in for the integration that writes rows through the real `ResultsWriter`, to
    test what the command does with each run status (the real core: the end-to-end test)."""
    calls = []

    def simulate(scenario, *, out_dir=None, progress=True):
        calls.append(scenario)
        columns = issue9_columns(WHEELSETS[scenario.model.value], False)
        t = np.arange(0.0, scenario.duration_s + 1e-12, 1.0 / scenario.solver.output_rate_hz)
        block = {c: np.zeros_like(t) for c in columns}
        block["time_s"] = t
        block["ws1_left_tread_N_N"] = np.full_like(t, 5440.0)
        block["ws1_y_m"] = 2e-3 * np.cos(t)
        writer = ResultsWriter(out_dir, columns)
        writer.append(block)
        status = fake_core.status
        summary = writer.finish({"status": status, "wall_s": 2.0, "compile_s": 1.0,
                                 "simulated_s": float(t[-1]), "real_time_factor": 100.0,
                                 "stopped_at_s": float(t[-1]), "reason": "test"})
        return types.SimpleNamespace(time=t, columns=block, summary=summary, status=status)

    fake_core = types.SimpleNamespace(calls=calls, status="completed")
    monkeypatch.setattr(sim, "simulate", simulate, raising=False)
    return fake_core


@pytest.mark.parametrize("status, code", [("completed", 0), ("interrupted", 130),
                                          ("failed", 1)])
def test_exit_status_follows_the_run(tmp_path, capsys, fake_core, status, code):
    fake_core.status = status
    out = tmp_path / "run"
    args = ["simulate", "--scenario", "wheelset_tangent", "--duration", "0.02",
            "--restitution", "1", "--solver", "kvaerno5", "--rtol", "1e-6", "--out", str(out)]
    assert main(args) == code
    (scenario,) = fake_core.calls
    assert scenario.duration_s == 0.02 and scenario.contact.restitution == 1.0
    assert scenario.solver.name is sim.SolverName.KVAERNO5 and scenario.solver.rtol == 1e-6
    line = capsys.readouterr().out.strip()
    assert line.startswith(f"wheelset_tangent (wheelset, hertz): {status}; 0.02 s simulated")
    assert ("stopped at t = 0.02 s: test" in line) == (status != "completed")
    assert json.loads((out / "summary.json").read_text())["status"] == status


def test_plot_option_writes_pngs(tmp_path, capsys, fake_core):
    out = tmp_path / "run"
    assert main(["simulate", "--scenario", "bogie_tangent", "--duration", "0.05", "--plot",
                 "--out", str(out)]) == 0
    printed = [line for line in capsys.readouterr().out.splitlines() if line.startswith("plot:")]
    assert len(printed) >= 3 and all(line.endswith(".png") for line in printed)
    assert (out / "normal_force_ws1_left_tread.png").is_file()


@pytest.mark.parametrize("args, message", [
    (["--restitution", "1.5"], "--restitution (contact.restitution): must lie in (0, 1]"),
    (["--ds", "0.2"], "--ds (contact.ds_m): must lie in (0, 0.002] m, got 0.2 (is it in "
                      "millimetres?"),
    (["--duration", "-1e-3"], "--duration (duration_s): must lie in (0, 3600] s"),
    (["--speed", "500"], "--speed (speed_m_s): must lie in [0.1, 150] m/s"),
    (["--solver", "rk4"], "--solver (solver.name): must be one of"),
    (["--output-rate", "0.5"], "--output-rate (solver.output_rate_hz)"),
    (["--dtheta-deg", "0"], "--dtheta-deg (contact.dtheta_deg)"),
    (["--max-step", "2"], "--max-step (solver.max_step_s)"),
])
def test_bad_options_are_refused_before_work(tmp_path, capsys, fake_core, args, message):
    out = tmp_path / "run"
    code = main(["simulate", "--scenario", "wheelset_tangent", *args, "--out", str(out)])
    assert code == 2 and not fake_core.calls and not out.exists()
    assert message in capsys.readouterr().err


def test_output_folder_is_checked_before_work(tmp_path, capsys, fake_core):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["simulate", "--scenario", "wheelset_tangent", "--out",
                 str(blocker / "run")]) == 2
    assert "cannot be created" in capsys.readouterr().err and not fake_core.calls
    assert main(["simulate", "--scenario", "wheelset_tangent"]) == 2
    assert "--out DIR is required" in capsys.readouterr().err


def _core_available():
    try:
        from wheelrail_jax.simulate import simulate  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.mark.slow  # compiles the Hertzian wheelset: 5 min of compilation on a loaded 2-core CPU
@pytest.mark.skipif(not _core_available(), reason="the simulation core is not built yet")
@pytest.mark.parametrize("method", ["hertz", "nonhertz"])
def test_end_to_end_short_wheelset_run(tmp_path, capsys, method):
    """A 0.02 s wheelset run through the command: the columns of issue 9, the summary's
    keys, strict JSON, and plots."""
    out = tmp_path / "run"
    code = main(["simulate", "--scenario", "wheelset_tangent", "--duration", "0.02",
                 "--method", method, "--output-rate", "200", "--plot", "--out", str(out)])
    assert code == 0, capsys.readouterr()
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time_s" and len(header) == len(set(header))
    assert set(header) == set(issue9_columns(1, nonhertz=method == "nonhertz"))
    columns, summary = sim.read_results(out)
    np.testing.assert_allclose(columns["time_s"], np.arange(5) * 0.005, atol=1e-12)
    assert all(np.all(np.isfinite(v)) for v in columns.values())

    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")
    summary = json.loads((out / "summary.json").read_text(), parse_constant=refuse)
    for key in ("status", "wall_s", "compile_s", "simulated_s", "steps_accepted",
                "steps_rejected", "rhs_evaluations", "real_time_factor", "method", "scenario"):
        assert key in summary, key
    assert summary["status"] == "completed" and summary["method"] == method
    assert summary["simulated_s"] == pytest.approx(0.02)
    scenario = summary["scenario"]
    assert scenario["total_mass_kg"] == pytest.approx(1109.0)  # ML95 wheelset, Tab. 4
    assert scenario["speed_m_s"] == 10.0 and scenario["gravity_m_s2"] == 9.81
    assert (out / "normal_force_ws1_left_tread.png").is_file()


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(option=st.sampled_from(["--restitution", "--speed", "--ds", "--rtol", "--atol",
                               "--max-step", "--output-rate", "--dtheta-deg"]),
       value=st.floats(allow_nan=True, allow_infinity=True))
@example(option="--output-rate", value=1.0)  # refused together with --duration 0.02
def test_any_number_for_an_option_runs_or_names_the_option(tmp_path, capsys, fake_core,
                                                           option, value):
    """Any float a program prints (`-1.9e-10`, `nan`, `-inf`) is read as the option's value
    and either accepted or refused in one line naming the option; never a traceback."""
    fake_core.calls.clear()
    code = main(["simulate", "--scenario", "wheelset_tangent", "--duration", "0.02",
                 "--method", "nonhertz", option, repr(value), "--out", str(tmp_path / "r")])
    captured = capsys.readouterr()
    if code == 0:
        assert len(fake_core.calls) == 1 and math.isfinite(value)
    else:
        assert code == 2 and not fake_core.calls
        (line,) = captured.err.strip().splitlines()
        assert line.startswith("wheelrail simulate: error: --")
        assert f"{option} " in line  # names the option, also where it conflicts with another
