"""A wheel built from the source tree, installed into a fresh virtual environment, works from
any directory: the shipped KBTNH table is package data (`wheelrail_jax._tables`).

The fresh environment sees the test environment's packages through a `.pth` file (no
download; `venv --system-site-packages` would expose the base interpreter's packages, not this
environment's), while wheelrail_jax itself comes from the wheel: the test checks that the
import and the table resolve inside the new environment, not in the source tree.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig

import pytest

pytest.importorskip("setuptools", minversion="70.1")  # builds the wheel, no build isolation

ROOT = pathlib.Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.xdist_group("install")


def _strict_json(text: str):
    def bad(value):
        raise ValueError(f"non-standard JSON constant {value}")

    return json.loads(text, parse_constant=bad)


def _run(cmd, cwd, env, timeout=600):
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"{cmd} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(bin folder of a fresh venv with the wheel installed, environment, working folder)."""
    base = tmp_path_factory.mktemp("install")
    # Build from a copy: setuptools writes build/ and *.egg-info beside the sources.
    src = base / "src"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.chunks")
    for name in ("wheelrail_jax", "tables"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    dist = base / "dist"
    env = {k: v for k, v in os.environ.items() if not k.startswith("WHEELRAIL_KBTNH")}
    env.pop("PYTHONPATH", None)
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
          "--no-index", "-q", "-w", str(dist), str(src)], base, env)
    (wheel,) = dist.glob("wheelrail_jax-*.whl")

    venv = base / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], base, env)
    python = venv / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps",
          "--no-index", "-q", str(wheel)], base, env)
    purelib = pathlib.Path(_run([str(python), "-c",
                                 "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                base, env).strip())
    parent = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (purelib / "_test_parent_env.pth").write_text("\n".join(sorted(parent)) + "\n")
    work = base / "work"
    work.mkdir()
    return venv / "bin", env, work


def test_wheel_ships_tables_and_kbtnh_creep_runs(installed):
    bindir, env, work = installed
    where = _strict_json(_run([str(bindir / "python"), "-c", (
        "import json, wheelrail_jax, wheelrail_jax.tables_location as t; "
        "print(json.dumps([wheelrail_jax.__file__, str(t.find_kbtnh_table())]))")], work, env))
    venv = bindir.parent.resolve()
    for path in where:
        assert pathlib.Path(path).resolve().is_relative_to(venv), (path, venv)
    assert pathlib.Path(where[1]).name == "kbtnh_extended_exact.npz"

    # The shipped table answers from another folder; full sliding (xi = 0.05, far beyond
    # saturation) gives |Fx| = mu N (to the table's 1 % accuracy) whatever its values.
    cases = work / "cases.jsonl"
    cases.write_text(json.dumps({
        "a_m": 6e-3, "b_neg_m": 4e-3, "b_pos_m": 4e-3, "normal_force_N": 1e4, "xi": 0.05,
        "eta": 0.0, "phi_per_m": 0.0, "mu": 0.3, "shear_modulus_Pa": 8e10}) + "\n")
    (row,) = [_strict_json(line) for line in _run(
        [str(bindir / "wheelrail"), "creep", "--model", "kbtnh", "--input", str(cases)],
        work, env).splitlines() if line.strip()]
    assert "error" not in row, row
    assert abs(row["fx_N"]) == pytest.approx(0.3 * 1e4, rel=1e-2)
    assert abs(row["fy_N"]) < 1e-6 * 0.3 * 1e4


@pytest.mark.slow  # the whole non-Hertzian pipeline compiles in the fresh environment
def test_wheel_static_nonhertz_runs(installed):
    bindir, env, work = installed
    out = _strict_json(_run([str(bindir / "wheelrail"), "static", "--method", "nonhertz",
                             "--vertical-load", "10000", "--json"], work, env))
    wheelset = out["wheelset"]
    assert wheelset["converged"] and wheelset["tangential"] == "kbtnh"
    # The shipped table was found: it merges the extended grid's g <= 4 slabs with the
    # regenerated g >= 5 slabs (tables/README.md).
    assert wheelset["kbtnh_table"]["grid"] == "merged"
    # Equilibrium, independent of the solver's own residual: on a centred wheelset the
    # vertical load is carried by the normal forces, N cos(contact angle) per wheel.
    for side in ("left", "right"):
        carried = sum(c["normal_force_N"] * math.cos(c["contact_angle_rad"])
                      for c in out["contacts"] if c["side"] == side)
        assert carried == pytest.approx(10000.0, rel=5e-3)


@pytest.mark.slow  # minutes of compilation: outside the 15-minute default suite
def test_wheel_simulate_runs(installed):
    bindir, env, work = installed
    if "simulate" not in _run([str(bindir / "wheelrail"), "--help"], work, env):
        pytest.skip("`wheelrail simulate` does not exist yet (not in `wheelrail --help`)")
    probe = subprocess.run([str(bindir / "python"), "-c",
                            "from wheelrail_jax.simulate import simulate"],
                           cwd=work, env=env, capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"the simulation core is not built yet: {probe.stderr.strip()[-200:]}")
    out = work / "run"
    # The shipped scenario is package data too; 0.02 s of a Hertzian wheelset run.
    _run([str(bindir / "wheelrail"), "simulate", "--scenario", "wheelset_tangent",
          "--duration", "0.02", "--method", "hertz", "--output-rate", "200", "--out", str(out)],
         work, env)
    summary = _strict_json((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["simulated_s"] == pytest.approx(0.02)
    rows = (out / "results.csv").read_text().splitlines()
    assert rows[0].split(",")[0] == "time_s" and len(rows) == 1 + 5  # t = 0, 5 ms, ..., 20 ms
    values = [float(v) for row in rows[1:] for v in row.split(",")]
    assert all(math.isfinite(v) for v in values)
