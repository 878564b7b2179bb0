"""Simulation cases (`"simulate"`) and the paper's batch study of Fig. 15 (eq. 58).

A case is a scenario (`scenario`: a shipped name or a TOML path) and any scenario keys in
dotted form (`"contact.method"`, `"contact.ds_m"`, `"contact.restitution"`,
`"duration_s"`), checked by `simulate.with_values` before any run. Simulations are not
vmapped (adaptive solves stepped in lockstep are slower than a loop on CPUs, jax-notes
item 11): each case is a batch of its own, and Dask spreads them over processes.

Metrics: `sim_status`, `sim_wall_s` (integration without compilation, the simulator's
`wall_s`), `compile_s`, `steps_accepted`, `steps_rejected`, and the normal force of the left
wheel of the leading wheelset (tread plus flange) as `series_time_s` and
`series_left_leading_N_N` (kept in the case records, left out of the table), with its
maximum `left_leading_N_max_N`.

`fig15_table(records)`: eq. 58, t_ratio = t_sim / t_fastest over the whole batch and
error_ratio = int |N_sim - N_ref| dt / int |N_max - N_ref| dt per restitution, the reference
being the non-Hertzian run at Delta s = 0.1 mm, Delta theta = 2.5 deg and N_max the run
farthest from it.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ._cases import CaseType

__all__ = ["PAPER_FIG15", "SimulateCase", "fig15_table"]

# Fig. 15 of the paper: (method, ds [mm], dtheta [deg]) -> (t_ratio e=0.75, e=1, error e=0.75, e=1)
PAPER_FIG15 = {
    ("hertz", None, None): (1.000, 1.018, None, None),
    ("nonhertz", 0.1, 10.0): (5.158, 5.228, 0.059, 0.068),
    ("nonhertz", 0.1, 5.0): (6.146, 6.152, 0.048, 0.063),
    ("nonhertz", 0.1, 2.5): (8.031, 8.055, 0.000, 0.000),
    ("nonhertz", 0.2, 10.0): (3.395, 3.542, 0.260, 0.273),
    ("nonhertz", 0.2, 5.0): (3.797, 3.870, 0.084, 0.108),
    ("nonhertz", 0.2, 2.5): (4.787, 4.750, 0.087, 0.093),
    ("nonhertz", 0.3, 10.0): (2.654, 2.709, 0.434, 0.447),
    ("nonhertz", 0.3, 5.0): (2.961, 3.060, 1.000, 1.000),
    ("nonhertz", 0.3, 2.5): (3.609, 3.706, 0.928, 0.951),
}


def _simulate_api():
    from .. import simulate as sim

    if not hasattr(sim, "simulate"):
        raise ValueError("case type 'simulate' needs wheelrail_jax.simulate.simulate, which "
                         "this installation does not provide")
    return sim


class SimulateCase(CaseType):
    name = "simulate"
    parameters = {"scenario": "bogie_tangent"}
    batched = ()

    def complete(self, params):
        """Any dotted scenario key besides `scenario`; checked by `validate`."""
        full = {**self.parameters, **params}
        self.validate(full)
        return full

    def validate(self, params):
        sim = _simulate_api()
        overrides = {k: v for k, v in params.items() if k != "scenario"}
        sim.with_values(sim.load_scenario(params["scenario"]), overrides)

    def run_batch(self, group, cases, devices, size):
        sim = _simulate_api()
        overrides = {k: v for k, v in group.items() if k != "scenario"}
        scenario = sim.with_values(sim.load_scenario(group["scenario"]), overrides)
        rows = []
        for _ in cases:
            t0 = time.perf_counter()
            res = sim.simulate(scenario, progress=False)
            total = time.perf_counter() - t0
            cols = res.columns
            normal = sum(v for k, v in cols.items()
                         if k.startswith("ws1_left_") and k.endswith("_N_N"))
            s = res.summary
            rows.append({
                "converged": res.status == "completed",
                "sim_status": res.status,
                "sim_wall_s": float(s.get("wall_s", total)),
                "compile_s": float(s.get("compile_s", 0.0)),
                "steps_accepted": int(s.get("steps_accepted", 0)),
                "steps_rejected": int(s.get("steps_rejected", 0)),
                "left_leading_N_max_N": float(np.max(normal)),
                "series_time_s": np.asarray(res.time, float).tolist(),
                "series_left_leading_N_N": np.asarray(normal, float).tolist(),
            })
        return rows


def _label(params):
    method = params.get("contact.method", "hertz")
    if method == "hertz":
        return ("hertz", None, None)
    return ("nonhertz", round(1e3 * params.get("contact.ds_m", 2e-4), 3),
            float(params.get("contact.dtheta_deg", 5.0)))


def fig15_table(records: list) -> list:
    """Eq. 58 for the records of a Fig. 15 study (module docstring): one dict per run with
    `method`, `ds_mm`, `dtheta_deg`, `restitution`, `t_ratio`, `error_ratio` (None for the
    Hertzian runs and without a reference) and the paper's values `paper_t_ratio`,
    `paper_error_ratio`."""
    done = [r for r in records if r["status"] == "ok"]
    if not done:
        return []
    fastest = min(r["metrics"]["sim_wall_s"] for r in done)
    out = []
    for e in sorted({r["params"].get("contact.restitution", 0.75) for r in done}):
        runs = [r for r in done if r["params"].get("contact.restitution", 0.75) == e]
        ref = [r for r in runs if _label(r["params"]) == ("nonhertz", 0.1, 2.5)]
        errors = {}
        if ref:
            t_ref = np.asarray(ref[0]["metrics"]["series_time_s"])
            n_ref = np.asarray(ref[0]["metrics"]["series_left_leading_N_N"])
            for r in runs:
                if r["params"].get("contact.method", "hertz") == "nonhertz":
                    n = np.interp(t_ref, r["metrics"]["series_time_s"],
                                  r["metrics"]["series_left_leading_N_N"])
                    errors[r["key"]] = float(np.trapezoid(np.abs(n - n_ref), t_ref))
        worst = max(errors.values(), default=0.0)
        col = 0 if math.isclose(e, 0.75) else 1 if math.isclose(e, 1.0) else None
        for r in runs:
            label = _label(r["params"])
            paper = PAPER_FIG15.get(label)
            out.append({
                "method": label[0], "ds_mm": label[1], "dtheta_deg": label[2],
                "restitution": e,
                "t_ratio": r["metrics"]["sim_wall_s"] / fastest,
                "error_ratio": errors[r["key"]] / worst if r["key"] in errors and worst > 0
                else None,
                "paper_t_ratio": None if paper is None or col is None else paper[col],
                "paper_error_ratio": None if paper is None or col is None else paper[2 + col],
            })
    return out
