"""`scripts/reproduce_paper.py`: the report writer on small synthetic stage results (no JAX),
eq. 57 and strict JSON, and the committed report `docs/reproduction/index.md`, which must
cover every figure of the paper's §7 from a full (not quick) run. The end-to-end quick run
is slow (minutes of compilation) and carries the `slow` marker."""

from __future__ import annotations

import importlib.util
import json
import math
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
FIGURES = (10, 11, 12, 13, 15, 16, 17, 18, 19, 20, 21)
REPORT = ROOT / "docs" / "reproduction" / "index.md"


@pytest.fixture(scope="module")
def rp():
    spec = importlib.util.spec_from_file_location("reproduce_paper",
                                                  ROOT / "scripts" / "reproduce_paper.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _static():
    loads = []
    for load in (5440.0, 10301.0, 23985.0):
        scale = (load / 10301.0) ** (1 / 3)
        y = np.arange(-30, 31) * 1e-4
        x_lead = np.sqrt(np.clip(1 - (y / (1.8e-3 * scale)) ** 2, 0, None)) * 3.5e-3 * scale
        common = dict(height_m=0.43, vertical_force_N=load, normal_force_N=load)
        hertz = dict(kind="hertz", ds_m=None, dtheta_deg=None, height_solved=True,
                     penetration_m=27.9e-6 * scale ** 2, length_m=7.75e-3 * scale,
                     width_m=2.64e-3 * scale, a_m=3.87e-3 * scale, b_m=1.32e-3 * scale, psi=0.0,
                     max_pressure_Pa=960e6 * scale, **common)
        kp = [dict(kind="nonhertz", ds_m=1e-4, dtheta_deg=dth, height_solved=dth == 10.0,
                   penetration_m=26.3e-6 * scale ** 2, length_m=7.06e-3 * scale,
                   width_m=3.71e-3 * scale, a_m=3.46e-3 * scale, b_m=1.82e-3 * scale,
                   psi=0.167, max_pressure_Pa=800e6 * scale,
                   **{**common, "normal_force_N": load - k}) for k, dth in enumerate((10.0, 5.0))]
        kp[0]["patch"] = dict(y_m=y, g_und_m=y ** 2, x_lead_m=x_lead, rolling_radius_m=0.43,
                              delta_m=26.3e-6, ds_m=1e-4)
        exact = [dict(ds_m=1e-4, approach_m=27.2e-6 * scale ** 2, max_pressure_Pa=924e6 * scale,
                      normal_force_N=load, converged=True, length_m=7.5e-3 * scale,
                      width_m=3.3e-3 * scale, grid=[80, 50], y_m=y, x_lead_m=0.9 * x_lead)]
        loads.append(dict(load_N=load, cases=[hertz] + kp, exact=exact))
    return dict(loads=loads)


def _creep(rp):
    loads = []
    for k, load in enumerate((5440.0, 10301.0, 23985.0)):
        def forces(f):
            return {case: [f * v for v in values] for case, values in {
                "longitudinal": (1000.0 + 600 * k, 35.0, -0.06), "lateral": (-1.0, 1000.0, -0.55),
                "spin": (-200.0, 1000.0, 0.37)}.items()}
        rows = [dict(kind="hertz", ds_m=None, dtheta_deg=None, forces=forces(1.03))]
        rows += [dict(kind="nonhertz", ds_m=1e-4, dtheta_deg=dth, forces=forces(0.95))
                 for dth in (10.0, 5.0)]
        loads.append(dict(load_N=load, rows=rows, exact=[dict(ds_m=1e-4, forces=forces(1.0))]))
    return dict(cases={k: list(v) for k, v in rp.TAB5.items()}, friction=0.3, loads=loads)


def _sweep():
    rows = [dict(method="hertz", ds_mm=None, dtheta_deg=None, restitution=e,
                 t_ratio=1.0 if e == 0.75 else 1.1, error_ratio=None, paper_t_ratio=1.0,
                 paper_error_ratio=None) for e in (0.75, 1.0)]
    rows += [dict(method="nonhertz", ds_mm=0.2, dtheta_deg=5.0, restitution=e, t_ratio=1.5,
                  error_ratio=0.5, paper_t_ratio=3.797, paper_error_ratio=0.084)
             for e in (0.75, 1.0)]
    cases = [dict(key=f"k{i}", status="ok", reused=False, method=r["method"], ds_mm=0.2,
                  dtheta_deg=5.0, restitution=r["restitution"], sim_wall_s=20.0,
                  compile_s=60.0, wall_time_s=80.0, rms_N=None) for i, r in enumerate(rows)]
    return dict(folder="work/fig15", rows=rows, cases=cases, computed=4, skipped=0, failed=0,
                n_cases=4)


def _summary(model_mass, **scenario):
    return dict(status="completed", wall_s=10.0, compile_s=60.0, simulated_s=10.0,
                steps_accepted=100, steps_rejected=10, flags={"kbtnh_clipped_samples": 3},
                parameters=dict(vehicle=dict(wheelset_mass_kg=model_mass), gravity_m_s2=9.81,
                                wheel=dict(tread_conformal_radius_m=2.0)),
                scenario=dict(scenario))


def _run(rp, stage, method, e, analysis):
    return dict(folder=f"{stage}-{method}-e{e:g}", reused=False, status="completed",
                simulated_s=10.0, wall_s=10.0, compile_s=60.0, steps_accepted=100,
                steps_rejected=10, flags={}, method=method, restitution=e, analysis=analysis)


def _wheelset(rp):
    t = np.linspace(0, 10, 2001)
    runs = []
    for e in rp.RESTITUTIONS:
        amplitude = 5000.0 if e == 1.0 else 50.0 * np.exp(-5 * t)
        n = np.clip(5440.0 + amplitude * np.sin(200 * t), 0, None) * (t > 0.02)
        cols = {"time_s": t, "ws1_left_tread_N_N": n}
        runs.append(_run(rp, "wheelset", "nonhertz", e,
                         rp.wheelset_analysis(cols, _summary(1109.0), e)))
    return dict(scenario="wheelset_tangent", runs=runs)


def _bogie(rp):
    t = np.linspace(0, 10, 2001)
    runs = []
    for method in ("hertz", "nonhertz"):
        for e in rp.RESTITUTIONS:
            cols = {"time_s": t, "ws1_y_m": 2e-3 * np.exp(-t) * np.cos(3 * t)}
            for i in (1, 2):
                for side in ("left", "right"):
                    cols[f"ws{i}_{side}_tread_N_N"] = 10301.0 + 5 * np.sin(50 * t)
                    cols[f"ws{i}_{side}_flange_N_N"] = np.zeros_like(t)
            runs.append(_run(rp, "bogie", method, e, rp.bogie_analysis(cols, _summary(1109.0))))
    return dict(scenario="bogie_tangent", runs=runs, comparison=rp.bogie_comparison(runs))


def _curve(rp):
    t = np.linspace(0, 41, 411)
    scenario = dict(curve_start_m=60.0, curve_end_m=410.0, total_mass_kg=19560.0,
                    speed_m_s=18.3, curve_radius_m=-300.0, gravity_m_s2=9.81,
                    cant_angle_rad=math.asin(0.04))
    runs = []
    for method in ("hertz", "nonhertz"):
        for e in rp.RESTITUTIONS:
            cols = {"time_s": t}
            for i, offset in zip((1, 2, 3, 4), (6.15, 3.85, -3.85, -6.15)):
                s = -100.0 + offset + 18.3 * t
                cols[f"ws{i}_s_m"] = s
                arc = (s > 60) & (s < 410)
                for side in ("left", "right"):
                    cols[f"ws{i}_{side}_tread_N_N"] = np.full_like(t, 24000.0)
                    cols[f"ws{i}_{side}_tread_wheel_u_m"] = np.where(arc, 6.2e-3, 12.5e-3)
                    flange = arc & (side == "left") & (i in (1, 3))
                    cols[f"ws{i}_{side}_flange_N_N"] = np.where(flange, 20000.0, 0.0)
                    cols[f"ws{i}_{side}_flange_wheel_u_m"] = np.where(flange, -38.3e-3, 0.0)
            if method == "nonhertz":
                on = cols["ws1_left_flange_N_N"] > 0
                for name, value in dict(g=10.03, psi=0.01, nu=0.5, alpha=0.8, chi=-2.0).items():
                    cols[f"ws1_left_flange_{name}"] = np.where(on, value, 0.0)
            summary = _summary(1109.0, **scenario)
            runs.append(_run(rp, "curve", method, e, rp.curve_analysis(cols, summary, method)))
    u = np.linspace(-0.045, 0.03, 151)
    profiles = dict(u_m=u, s1002_z_m=np.zeros_like(u), tread_z_m=np.where(u < 0.0128, 1e-5, 0),
                    flange_z_m=np.where(u > -0.035, 1e-3, 0), tread_start_m=0.0128,
                    flange_end_m=-0.035, conformal_radius_m=2.0)
    return dict(scenario="vehicle_curve", runs=runs, profiles=profiles,
                contact_point_deviation_um=rp.profile_deviation(profiles, runs))


def _docs(rp, quick=False):
    results = {"static": _static(), "creep": _creep(rp), "sweep": _sweep(),
               "wheelset": _wheelset(rp), "bogie": _bogie(rp), "curve": _curve(rp)}
    docs = {}
    for stage, res in results.items():
        doc = dict(stage=stage, settings=rp.settings(quick), computed_utc="2026-01-01T00:00:00",
                   compute_s=12.0, results=res)
        runs = res.get("runs") or res.get("cases")
        if stage in ("sweep", "wheelset", "bogie", "curve"):
            doc.update(runs_reused=0, runs_total=len(runs))
        docs[stage] = json.loads(json.dumps(rp.strict(doc), allow_nan=False))
    return docs


def _info(quick):
    return dict(quick=quick, machine="test", jax="0", commit="abc", eqx_on_error="nan",
                total_s=1.0, finished_utc="2026-01-01T00:00:00",
                stages={"static": dict(wall_s=1.0, reused=False)})


def _headings(text):
    return {int(m) for m in re.findall(r"^## Fig\. (\d+)", text, flags=re.M)}


def test_report_from_synthetic_results_covers_every_figure(rp):
    docs = _docs(rp)
    text = rp.report_text(docs, _info(False), plots={})
    assert _headings(text) == set(FIGURES)
    assert "Not run yet" not in text and "Quick mode" not in text
    # the paper's numbers beside ours: Fig. 11's Hertzian Fy error and Fig. 15's 0.2 mm / 5 deg
    assert "(+91.1)" in text and "(3.797)" in text
    assert "10.03 to 10.03" in text  # Fig. 21: g at the outer flange
    quick = rp.report_text(_docs(rp, quick=True), _info(True), plots={})
    assert quick.index("Quick mode") < quick.index("## Fig. 10")


def test_report_without_results_names_the_missing_stages(rp):
    text = rp.report_text({stage: None for stage in rp.STAGES}, _info(False), plots={})
    assert _headings(text) == set(FIGURES)
    for stage in rp.STAGES:
        assert f"--only {stage}`" in text


def test_plots_from_synthetic_results(rp, tmp_path):
    """One figure (matplotlib takes about a second per figure); the slow end-to-end test
    draws them all."""
    written = rp.make_plots({"wheelset": _docs(rp)["wheelset"]}, tmp_path)
    assert written == {"fig16": "fig16.png"}
    assert (tmp_path / "fig16.png").stat().st_size > 1000


def test_relative_error_and_strict_json(rp, tmp_path):
    assert rp.relative_error(2.0, 1.5) == (25.0, False)
    value, flipped = rp.relative_error(0.5, -0.25)  # opposite signs: on magnitudes
    assert flipped and value == pytest.approx(50.0)
    assert rp.relative_error(None, 1.0) == (None, False)
    path = tmp_path / "doc.json"
    rp.write_json(path, {"a": [np.nan, np.float64(1.5), np.int64(2)], "b": np.array([np.inf])})
    assert json.loads(path.read_text()) == {"a": [None, 1.5, 2], "b": [None]}


def test_committed_report_covers_every_figure():
    """The committed report comes from a full run: every figure has its section and
    figure, none is missing, and it is not a quick-mode report."""
    assert REPORT.is_file(), "run `python scripts/reproduce_paper.py` and commit docs/reproduction"
    text = REPORT.read_text(encoding="utf-8")
    assert _headings(text) == set(FIGURES)
    assert "Not run yet" not in text, "a stage of the reproduction has not run"
    assert "Quick mode" not in text, "the committed report was generated with --quick"
    for image in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
        assert (REPORT.parent / image).is_file(), image
    for fig in FIGURES:
        assert (REPORT.parent / f"fig{fig}.png").is_file(), fig


@pytest.mark.slow
def test_quick_reproduction_end_to_end(tmp_path):
    out = tmp_path / "report"
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "reproduce_paper.py"),
                           "--quick", "--work", str(tmp_path / "work"), "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=3000)
    assert proc.returncode == 0, proc.stderr[-3000:]
    text = (out / "index.md").read_text(encoding="utf-8")
    assert _headings(text) == set(FIGURES) and "Quick mode" in text
    assert "Not run yet" not in text
    stored = json.loads((tmp_path / "work" / "quick" / "curve.json").read_text())
    assert {r["folder"] for r in stored["results"]["runs"]} >= {"vehicle_curve-hertz-e0.75"}
