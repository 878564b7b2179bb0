"""Parameter sweeps (`wheelrail_jax.sweep`, `wheelrail sweep`).

One small Hertzian static study (4 cases in batches of 2) is run in this process (one
device), in a subprocess with 4 forced host devices, and on Dask local clusters of 1 and
2 worker processes: the numbers must agree. Resuming is checked by counting the cases a
rerun computes.
"""

import csv
import io
import json
import os
import pathlib
import subprocess
import sys
import textwrap

import numpy as np
import pyarrow.parquet as pq
import pytest

import wheelrail_jax  # noqa: F401  (x64)
from wheelrail_jax.cli import main
from wheelrail_jax.sweep import Study, case_key, load_study, run_sweep, static_batch

ROOT = pathlib.Path(__file__).resolve().parents[1]
STUDY = textwrap.dedent("""
    type = "static"
    name = "small"
    batch_size = 2

    [base]
    method = "hertz"
    yaw_rad = 0.001

    [grid]
    shift_m = [0.0, 0.003]
    vertical_load_N = [6000.0, 12000.0]
""")
METRICS = ["left_penetration_m", "right_penetration_m", "left_normal_force_N",
           "left_patch_length_m", "right_patch_width_m", "left_max_pressure_Pa", "left_fy_N",
           "height_m", "roll_rad"]


def _numbers(table_path):
    t = pq.read_table(table_path).to_pydict()
    order = np.argsort(t["key"])
    return {m: np.asarray(t[m], float)[order] for m in METRICS}, [t["status"][i] for i in order]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The study run in this process on one device. A persistent compilation cache (when
    none is on yet) lets the Dask workers read this process's programs."""
    import jax

    if not jax.config.jax_compilation_cache_dir:
        wheelrail_jax.enable_compilation_cache(tmp_path_factory.mktemp("jax-cache"))
    path = tmp_path_factory.mktemp("sweep") / "study.toml"
    path.write_text(STUDY)
    summary = run_sweep(load_study(path), path.parent / "out", progress=False)
    return path, summary


def test_study_expansion_and_bad_configs(tmp_path):
    st = Study.build("static", base={"method": "hertz"},
                     grid={"shift_m": [0.0, 0.001, 0.002], "epsilon": [0.5, 0.6]},
                     cases=[{"shift_m": 0.0, "epsilon": 0.5}, {"ds_m": 2e-4}])
    assert len(st.cases) == 3 * 2 + 1  # the duplicate list entry is kept once
    assert len(set(st.keys)) == len(st.cases)
    assert case_key("static", st.cases[0]) == st.keys[0]
    for body, message in [
        ('type = "static"\n[grid]\nshift = [0.0]\n', "unknown static case parameter"),
        ('type = "dynamic"\n', "unknown case type"),
        ('type = "static"\n[grid]\nshift_m = 0.0\n', "non-empty list"),
        ('type = "static"\n[base]\nshift_m = 1.0\n', "shift_m"),
        ('type = "static"\n[base]\nmethod = "kp"\n', "method"),
        ('type = "static"\nbatch = 3\n', "unknown top-level"),
        ('[base]\n', "case type"),
        ('type = "static"\n[base\n', "TOML"),
    ]:
        path = tmp_path / "bad.toml"
        path.write_text(body)
        with pytest.raises(ValueError, match=message):
            load_study(path)


@pytest.mark.slow  # minutes of compilation: outside the 15-minute default suite
def test_static_batch_matches_static_contact(reference):
    """The vmapped load balance gives static_contact's solution case by case."""
    from wheelrail_jax.contact import ContactModel, static_contact
    from wheelrail_jax.geometry import WheelsetGeometry
    from wheelrail_jax.profiles import rail_profile, split_tread_flange, wheel_profile
    from wheelrail_jax.track import tangent_track

    geometry = WheelsetGeometry.build(split_tread_flange(wheel_profile("s1002")),
                                      nominal_radius=0.46)
    track = tangent_track(rail_profile("uic60", None))
    model = ContactModel(method="hertz")
    shifts, loads = np.array([0.0, 0.003]), np.array([6000.0, 12000.0])
    out = static_batch(model, geometry, track, shifts, 0.001, loads)
    for i in range(2):
        sol = static_contact(model, geometry, track, shift=shifts[i], yaw=0.001,
                             vertical_load=loads[i])
        r = sol.result
        zone = np.argmax(np.asarray(r.normal_force), axis=-1)
        assert bool(out["converged"][i]) and bool(sol.converged)
        assert float(out["height"][i]) == pytest.approx(float(sol.state.z), abs=1e-12)
        for name in ("penetration", "normal_force", "length", "width", "max_pressure", "fy"):
            ref = np.asarray(getattr(r, name))[[0, 1], zone]
            np.testing.assert_allclose(np.asarray(out[name][i]), ref, rtol=1e-8, atol=1e-12)
    # and the sweep's table holds the same numbers
    nums, status = _numbers(reference[1].table)
    assert status == ["ok"] * 4
    t = pq.read_table(reference[1].table).to_pydict()
    k = [i for i in range(4) if t["shift_m"][i] == 0.003 and t["vertical_load_N"][i] == 12000.0][0]
    assert t["left_penetration_m"][k] == pytest.approx(float(out["penetration"][1, 0]), rel=1e-10)


@pytest.mark.slow  # minutes of compilation: outside the 15-minute default suite
def test_four_forced_host_devices_give_the_same_numbers(reference, tmp_path):
    path, summary = reference
    code = textwrap.dedent(f"""
        import jax, wheelrail_jax
        from wheelrail_jax.sweep import load_study, run_sweep
        assert len(jax.devices()) == 4, jax.devices()
        s = run_sweep(load_study({str(path)!r}), {str(tmp_path / 'out4')!r}, progress=False)
        print(s.computed, s.records[0]["devices"])
    """)
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=4"}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=900, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.split() == ["4", "4"]
    ref, _ = _numbers(summary.table)
    got, status = _numbers(tmp_path / "out4" / "results.parquet")
    assert status == ["ok"] * 4
    for m in METRICS:
        np.testing.assert_allclose(got[m], ref[m], rtol=1e-10, atol=1e-15, err_msg=m)


@pytest.mark.slow  # minutes of compilation: outside the 15-minute default suite
def test_dask_one_and_two_workers_give_the_same_numbers(reference, tmp_path):
    path, summary = reference
    ref, _ = _numbers(summary.table)
    for workers in (1, 2):
        out = tmp_path / f"dask{workers}"
        s = run_sweep(load_study(path), out, workers=workers, progress=False)
        assert s.computed == 4
        got, status = _numbers(s.table)
        assert status == ["ok"] * 4
        for m in METRICS:
            np.testing.assert_allclose(got[m], ref[m], rtol=1e-10, atol=1e-15, err_msg=m)


@pytest.mark.slow  # minutes of compilation: outside the 15-minute default suite
def test_interrupted_sweep_resumes_and_failures_are_recorded(reference, tmp_path, capsys):
    """Part of the study, then the whole: the rerun computes only the rest (its records of
    the first part stay untouched); a case whose wheel profile does not exist fails alone
    with its error and the study goes on."""
    path, _ = reference
    config = tmp_path / "study.toml"
    config.write_text(path.read_text() + '\n[[cases]]\nwheel = "no_such_wheel"\n')
    out = tmp_path / "out"
    args = ["sweep", "--config", str(config), "--out", str(out), "--workers", "0",
            "--no-progress"]
    assert main(args + ["--limit", "2"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert (first["computed"], first["skipped"]) == (2, 0)
    before = {p.name: p.stat().st_mtime_ns for p in (out / "cases").glob("*.json")}
    assert len(before) == 2
    assert main(args) == 0
    second = json.loads(capsys.readouterr().out)
    assert (second["cases"], second["computed"], second["skipped"], second["failed"]) == (5, 3, 2, 1)
    for name, mtime in before.items():
        assert (out / "cases" / name).stat().st_mtime_ns == mtime
    t = pq.read_table(out / "results.parquet").to_pydict()
    assert len(t["key"]) == 5 and sorted(t["status"]) == ["failed"] + ["ok"] * 4
    failed = t["status"].index("failed")
    assert "no_such_wheel" in t["error"][failed]
    # a failed row's error is a traceback over several lines, in one quoted CSV field
    rows = list(csv.reader(io.StringIO((out / "results.csv").read_text())))
    assert len(rows) == 6 and "left_penetration_m" in rows[0]
    # a third run has nothing left to do
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out)["computed"] == 0


def test_fig15_ratios_follow_eq58():
    """Eq. 58 on hand-made records: errors 0.1 and 0.4 (N per unit time) against the
    reference give error ratios 0.25 and 1; time ratios against the fastest run."""
    from wheelrail_jax.sweep import fig15_table

    t = np.linspace(0.0, 2.0, 21).tolist()

    def rec(key, method, ds, dth, wall, offset):
        params = {"scenario": "bogie_tangent", "contact.method": method,
                  "contact.restitution": 1.0}
        if method == "nonhertz":
            params.update({"contact.ds_m": ds, "contact.dtheta_deg": dth})
        return {"key": key, "status": "ok", "params": params,
                "metrics": {"sim_wall_s": wall, "series_time_s": t,
                            "series_left_leading_N_N": [1e4 + offset] * len(t)}}

    rows = fig15_table([rec("h", "hertz", None, None, 2.0, 50.0),
                        rec("r", "nonhertz", 1e-4, 2.5, 16.0, 0.0),
                        rec("a", "nonhertz", 2e-4, 5.0, 8.0, 100.0),
                        rec("b", "nonhertz", 3e-4, 5.0, 6.0, -400.0)])
    by = {(r["method"], r["ds_mm"], r["dtheta_deg"]): r for r in rows}
    assert by[("hertz", None, None)]["t_ratio"] == 1.0
    assert by[("hertz", None, None)]["error_ratio"] is None
    assert by[("nonhertz", 0.1, 2.5)]["error_ratio"] == 0.0
    assert by[("nonhertz", 0.2, 5.0)]["error_ratio"] == pytest.approx(0.25)
    assert by[("nonhertz", 0.3, 5.0)]["error_ratio"] == pytest.approx(1.0)
    assert by[("nonhertz", 0.1, 2.5)]["t_ratio"] == pytest.approx(8.0)
    assert by[("nonhertz", 0.2, 5.0)]["paper_t_ratio"] == 3.870  # e = 1 column
