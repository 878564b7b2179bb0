"""Calibration of contact parameters against a measured time history of a simulation.

Data: a CSV whose first column is `time_s` (increasing, from 0 or later) and whose other
columns use the names of `wheelrail simulate`'s results.csv; supported are the normal forces
`ws<i>_<side>_<zone>_N_N` and the lateral displacements `ws<i>_y_m`. The simulation is the
pure `simulate.solve` (diffrax, `ForwardMode` adjoint: few parameters, so forward-mode
derivatives, jax-notes item 10) from the scenario's initial state; the normal forces come
from the model's own contact evaluation at the saved states. Residuals per column are
scaled by the column's RMS and the square root of its length, so every column weighs as
its relative RMS error.

Parameters (`SIMULATION_PARAMETERS`): the contact model's array leaves `restitution` (e of
eq. 43/50), `friction`, `epsilon`, `young_modulus`.
"""

from __future__ import annotations

import csv
import dataclasses
import pathlib
import re

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._core import calibrate
from ._params import parameter

__all__ = ["SIMULATION_PARAMETERS", "TimeSeriesData", "read_time_series",
           "simulation_model_values", "calibrate_simulation"]

SIMULATION_PARAMETERS = ("restitution", "friction", "epsilon", "young_modulus")
_NORMAL = re.compile(r"^ws(\d+)_(left|right)_(\w+)_N_N$")
_LATERAL = re.compile(r"^ws(\d+)_y_m$")


@dataclasses.dataclass(frozen=True)
class TimeSeriesData:
    """`time` (n,) [s] and `columns` {results.csv name: (n,) values}."""

    time: np.ndarray
    columns: dict


def read_time_series(path) -> TimeSeriesData:
    """Read the CSV of the module docstring; errors name the file, line and column."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise OSError(f"data file {path} not found")
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows or rows[0][:1] != ["time_s"]:
        raise ValueError(f"{path}: the first column must be time_s")
    header = [h.strip() for h in rows[0]]
    if len(header) < 2:
        raise ValueError(f"{path}: give at least one measured column besides time_s")
    for name in header[1:]:
        if not (_NORMAL.match(name) or _LATERAL.match(name)):
            raise ValueError(f"{path}: column {name!r} is not supported; use normal forces "
                             "ws<i>_<side>_<zone>_N_N or lateral displacements ws<i>_y_m")
    values = []
    for n, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ValueError(f"{path}, line {n}: {len(row)} values for {len(header)} columns")
        try:
            v = [float(x) for x in row]
        except ValueError:
            raise ValueError(f"{path}, line {n}: a value is not a number") from None
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{path}, line {n}: a value is not finite")
        values.append(v)
    if len(values) < 2:
        raise ValueError(f"{path}: at least two time samples are needed")
    table = np.asarray(values)
    time = table[:, 0]
    if time[0] < 0 or np.any(np.diff(time) <= 0):
        raise ValueError(f"{path}: time_s must start at 0 or later and increase")
    return TimeSeriesData(time, {h: table[:, k] for k, h in enumerate(header) if k})


def _with_values(model, values):
    for name in SIMULATION_PARAMETERS:
        if name in values:
            v = jnp.asarray(values[name], dtype=float)
            where = ((lambda m: m.contact.material.young_modulus) if name == "young_modulus"
                     else (lambda m, name=name: getattr(m.contact, name)))
            model = eqx.tree_at(where, model, v)
    return model


def _selectors(model, names):
    """(kind, wheelset, side, zone) per column name, checked against the model."""
    zones = list(model.geometry.zone_names)
    out = []
    for name in names:
        m = _NORMAL.match(name)
        i = int(m.group(1) if m else _LATERAL.match(name).group(1)) - 1
        if not 0 <= i < model.num_wheelsets:
            raise ValueError(f"column {name}: the model has {model.num_wheelsets} wheelset(s)")
        if m and m.group(3) not in zones:
            raise ValueError(f"column {name}: the model's zones are {zones}")
        out.append(("N", i, 0 if m.group(2) == "left" else 1, zones.index(m.group(3))) if m
                   else ("y", i, 0, 0))
    return tuple(out)


@eqx.filter_jit
def _columns(model, y0, ts, drop_first, selectors, solver, rtol, atol, max_step):
    import diffrax

    from ..simulate import solve

    ys, result = solve(model, y0, ts, solver=solver, rtol=rtol, atol=atol, max_step=max_step)
    if drop_first:
        ys = jax.tree_util.tree_map(lambda v: v[1:], ys)
    normal = jax.vmap(lambda y: model.contacts(y, model.motions(y)).normal_force)(ys)
    ok = result == diffrax.RESULTS.successful
    cols = [normal[:, i, side, zone] if kind == "N" else ys.q[:, i, 1]
            for kind, i, side, zone in selectors]
    return [jnp.where(ok, c, jnp.inf) for c in cols]


def simulation_model_values(scenario, data: TimeSeriesData, values: dict, model=None) -> dict:
    """Simulated columns {name: (n,)} of `data` for the parameter `values`; `model`: the
    scenario's `VehicleModel` (built when None)."""
    from ..simulate import build_model, initial_state

    model = build_model(scenario) if model is None else model
    y0 = initial_state(model, scenario)
    model = _with_values(model, values)
    drop_first = bool(data.time[0] > 0)
    ts = jnp.asarray(np.concatenate([[0.0], data.time]) if drop_first else data.time)
    sc = scenario.solver
    cols = _columns(model, y0, ts, drop_first, _selectors(model, list(data.columns)),
                    sc.name, sc.rtol, sc.atol, sc.max_step_s)
    return dict(zip(data.columns, cols))


def calibrate_simulation(scenario, data: TimeSeriesData, start: dict, **options):
    """Calibrate `start` {name: initial value} (names of `SIMULATION_PARAMETERS`) of the
    `scenario` (`simulate.Scenario`) against `data`; `options` for `calibrate`.

    **Returns:** `(Calibration, {column: fitted values})`.
    """
    bad = sorted(set(start) - set(SIMULATION_PARAMETERS))
    if bad or not start:
        raise ValueError(f"simulation calibration parameters must be among "
                         f"{list(SIMULATION_PARAMETERS)}, got {sorted(start)}")
    from ..simulate import build_model

    model = build_model(scenario)
    scale = {k: float(np.sqrt(np.mean(v**2))) or 1.0 for k, v in data.columns.items()}

    def residuals(values):
        sim = simulation_model_values(scenario, data, values, model)
        return jnp.concatenate([(sim[k] - data.columns[k]) / (scale[k] * np.sqrt(v.size))
                                for k, v in data.columns.items()])

    result = calibrate(residuals, [parameter(k, v) for k, v in start.items()], **options)
    fitted = {k: np.asarray(v) for k, v in
              simulation_model_values(scenario, data, result.params, model).items()}
    return result, fitted
