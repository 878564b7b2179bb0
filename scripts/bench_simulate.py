"""Simulation benchmark (issue 9): wall time, compile time and real-time factor per scenario
and method, and the paper's Fig. 15 batch study (bogie on tangent track: the nine
(Delta s, Delta theta) of the non-Hertzian method and the Hertzian method, e = 0.75 and 1),
with the time ratio t_sim / t_Hertz and the error ratio of eq. 58 (reference: non-Hertzian
at 0.1 mm / 2.5 deg) printed beside the paper's values.

    python scripts/bench_simulate.py --scenarios            # the three scenarios, both methods
    python scripts/bench_simulate.py --scenarios --out runs  # and keep every run's results
    python scripts/bench_simulate.py --fig15 --duration 10  # the batch study
    python scripts/bench_simulate.py --fig15 --duration 2 --settings 0.2,5   # a subset
    python scripts/bench_simulate.py --scenarios --names bogie_tangent \
        --methods hertz nonhertz nonhertz-strips   # and the KP force by the strip quadrature

Times are wall-clock on this machine (compilation excluded from `wall_s`, reported as
`compile_s`); the real-time factor is wall / simulated time.
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import time

import numpy as np

from wheelrail_jax.simulate import load_scenario, simulate

# Fig. 15 of the paper: time ratio (e = 0.75, 1) and error ratio (e = 0.75, 1).
PAPER_FIG15 = {
    "hertz": (1.000, 1.018, None, None),
    (0.1, 10.0): (5.158, 5.228, 0.059, 0.068),
    (0.1, 5.0): (6.146, 6.152, 0.048, 0.063),
    (0.1, 2.5): (8.031, 8.055, 0.000, 0.000),
    (0.2, 10.0): (3.395, 3.542, 0.260, 0.273),
    (0.2, 5.0): (3.797, 3.870, 0.084, 0.108),
    (0.2, 2.5): (4.787, 4.750, 0.087, 0.093),
    (0.3, 10.0): (2.654, 2.709, 0.434, 0.447),
    (0.3, 5.0): (2.961, 3.060, 1.000, 1.000),
    (0.3, 2.5): (3.609, 3.706, 0.928, 0.951),
}


def run(scenario, **contact):
    sc = dataclasses.replace(scenario, contact=dataclasses.replace(scenario.contact, **contact))
    t0 = time.perf_counter()
    res = simulate(sc, progress=False)
    total = time.perf_counter() - t0
    s = res.summary
    return res, dict(status=s["status"], wall_s=s["wall_s"], compile_s=s["compile_s"],
                     total_s=total, rtf=s["real_time_factor"], steps=s["steps_accepted"],
                     rejected=s["steps_rejected"], rhs=s["rhs_evaluations"])


def error_ratio(results, reference_key, column="ws1_left_tread_N_N"):
    """Eq. 58: int |N_sim - N_ref| dt / int |N_max - N_ref| dt, N_max the least accurate."""
    ref = results[reference_key].columns[column]
    t = results[reference_key].columns["time_s"]
    err = {k: np.trapezoid(np.abs(r.columns[column] - ref), t) for k, r in results.items()}
    worst = max(err.values())
    return {k: (v / worst if worst > 0 else 0.0) for k, v in err.items()}


def scenarios(args):
    print("| scenario | method | simulated s | compile s | wall s | real-time factor | steps (rejected) | RHS evaluations |")
    print("|---|---|---|---|---|---|---|---|")
    for name in args.names:
        base = load_scenario(name)
        if args.duration:
            base = dataclasses.replace(base, duration_s=min(args.duration, base.duration_s))
        for method in args.methods:
            settings = dict(method="nonhertz", kp_quadrature="strips") \
                if method == "nonhertz-strips" else dict(method=method)
            res, r = run(base, **settings)
            if args.out:
                res.save(pathlib.Path(args.out) / f"{name}_{method}")
            print(f"| {name} | {method} | {base.duration_s:g} | {r['compile_s']:.1f} | {r['wall_s']:.1f} | "
                  f"{r['rtf']:.1f} | {r['steps']} ({r['rejected']}) | {r['rhs']} | {r['status']}", flush=True)


def fig15(args):
    base = load_scenario("bogie_tangent")
    if args.duration:
        base = dataclasses.replace(base, duration_s=args.duration)
    settings = [tuple(float(x) for x in s.split(",")) for s in args.settings] if args.settings else [
        k for k in PAPER_FIG15 if k != "hertz"]
    rows = {}
    for e in args.restitution:
        results, timing = {}, {}
        results["hertz"], timing["hertz"] = run(base, method="hertz", restitution=e)
        for ds_mm, dth in settings:
            key = (ds_mm, dth)
            results[key], timing[key] = run(base, method="nonhertz", restitution=e, ds_m=ds_mm * 1e-3,
                                            dtheta_deg=dth)
            print(f"e={e} {key}: {timing[key]}", flush=True)
        ref = (0.1, 2.5) if (0.1, 2.5) in results else None
        errors = error_ratio(results, ref) if ref else {}
        fastest = min(t["wall_s"] for t in timing.values())
        for key, t in timing.items():
            rows.setdefault(key, {})[e] = (t["wall_s"] / timing["hertz"]["wall_s"], t["wall_s"] / fastest,
                                          errors.get(key), t)
    print(f"\nbogie on tangent track, {base.duration_s:g} s simulated; ratio = wall / Hertzian wall "
          "(the paper divides by the fastest run, the Hertzian one)")
    print("| case | e | wall s | ratio to Hertz | paper time ratio | error ratio | paper error ratio |")
    print("|---|---|---|---|---|---|---|")
    for key, per_e in rows.items():
        paper = PAPER_FIG15.get(key)
        for e, (ratio, _, err, t) in per_e.items():
            col = 0 if e == 0.75 else 1
            p_time = paper[col] if paper else None
            p_err = paper[2 + col] if paper else None
            label = "Hertzian" if key == "hertz" else f"{key[0]} mm / {key[1]:g} deg"
            fmt = lambda v: "-" if v is None else f"{v:.3f}"
            print(f"| {label} | {e} | {t['wall_s']:.1f} | {ratio:.2f} | {fmt(p_time)} | {fmt(err)} | {fmt(p_err)} |")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenarios", action="store_true")
    p.add_argument("--names", nargs="+", default=["wheelset_tangent", "bogie_tangent", "vehicle_curve"])
    p.add_argument("--methods", nargs="+", default=["hertz", "nonhertz"], choices=["hertz", "nonhertz", "nonhertz-strips"])
    p.add_argument("--out", default=None, help="folder: each scenario run's results.csv and summary.json "
                   "go to OUT/NAME_METHOD")
    p.add_argument("--fig15", action="store_true")
    p.add_argument("--duration", type=float, default=None, help="simulated time [s] (default: the scenario's)")
    p.add_argument("--restitution", type=float, nargs="+", default=[0.75, 1.0])
    p.add_argument("--settings", nargs="*", default=None, help="ds_mm,dtheta_deg pairs")
    args = p.parse_args()
    if args.scenarios:
        scenarios(args)
    if args.fig15:
        fig15(args)


if __name__ == "__main__":
    main()
