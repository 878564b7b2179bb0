"""Calibration of contact parameters against measured static contact quantities.

Data: a CSV with columns `shift_m, yaw_rad, vertical_load_N, side, quantity, value`, one
measured value per row; `side` is `left` or `right`, `quantity` one of `QUANTITIES`. Rows
with the same (shift, yaw, load) form one static case (`sweep.static_batch`: the wheelset
pressed down by the load per wheel, paper §7.1); the model value of a row is that of the
zone with the larger normal force on its side. The residuals are relative,
r = (model - measured) / measured, so quantities of different units weigh alike.

Calibrated parameters (`PARAMETERS`): `epsilon` (KP scaling, eq. 32, constant scaling),
`young_modulus` [Pa], `friction` (enters only through the vertical part of the creep
forces, so static data hardly determine it: its standard error is then large or None).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import pathlib

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..sweep import static_batch, static_start
from ._core import Calibration, calibrate
from ._params import parameter

__all__ = ["QUANTITIES", "PARAMETERS", "StaticData", "read_static_data", "static_model_values",
           "static_residuals", "calibrate_static"]

# CSV quantity -> static_batch metric
QUANTITIES = {
    "penetration_m": "penetration",
    "patch_length_m": "length",
    "patch_width_m": "width",
    "area_m2": "area",
    "max_pressure_Pa": "max_pressure",
    "normal_force_N": "normal_force",
}
PARAMETERS = ("epsilon", "young_modulus", "friction")
COLUMNS = ("shift_m", "yaw_rad", "vertical_load_N", "side", "quantity", "value")
SIDES = {"left": 0, "right": 1}


@dataclasses.dataclass(frozen=True)
class StaticData:
    """Measured static quantities, one entry per row: `shift`, `yaw`, `load` (m), `side`
    (m, 0 left / 1 right), `quantity` (m, names of `QUANTITIES`), `value` (m, SI).
    `cases` (k, 3) are the distinct (shift, yaw, load) and `case` (m,) each row's index."""

    shift: np.ndarray
    yaw: np.ndarray
    load: np.ndarray
    side: np.ndarray
    quantity: np.ndarray
    value: np.ndarray

    def __post_init__(self):
        for name in ("shift", "yaw", "load", "value"):
            v = np.asarray(getattr(self, name), dtype=float)
            if not np.all(np.isfinite(v)):
                row = int(np.flatnonzero(~np.isfinite(v))[0])
                raise ValueError(f"data row {row + 1}: {name} is not finite")
        bad = sorted(set(np.asarray(self.quantity).tolist()) - set(QUANTITIES))
        if bad:
            raise ValueError(f"unknown quantity {bad}; use one of {list(QUANTITIES)}")
        if np.asarray(self.value).size == 0:
            raise ValueError("no data rows")
        if np.any(np.asarray(self.value) <= 0):
            row = int(np.flatnonzero(np.asarray(self.value) <= 0)[0])
            raise ValueError(f"data row {row + 1}: measured values must be positive (relative "
                             f"residuals), got {self.value[row]}")
        if np.any(np.abs(self.shift) >= 0.05) or np.any(np.abs(self.yaw) > 0.05):
            raise ValueError("shift_m must be in metres (|shift| < 0.05) and yaw_rad in "
                             "radians (|yaw| <= 0.05)")
        if np.any(np.asarray(self.load) <= 0) or np.any(np.asarray(self.load) > 5e5):
            raise ValueError("vertical_load_N must lie in (0, 500 kN] per wheel")

    @property
    def _case_index(self):
        keys = np.stack([self.shift, self.yaw, self.load], axis=-1)
        return np.unique(keys, axis=0, return_inverse=True)

    @property
    def cases(self) -> np.ndarray:
        return self._case_index[0]

    @property
    def case(self) -> np.ndarray:
        return self._case_index[1].reshape(-1)


def read_static_data(path) -> StaticData:
    """Read the CSV of the module docstring; errors name the file, row and column."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise OSError(f"data file {path} not found")
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        header = [h.strip() for h in (reader.fieldnames or [])]
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            raise ValueError(f"{path}: missing column(s) {missing}; the columns are "
                             f"{', '.join(COLUMNS)}")
        cols = {c: [] for c in COLUMNS}
        for n, row in enumerate(reader, start=2):
            row = {k.strip(): (v or "").strip() for k, v in row.items() if k is not None}
            for c in ("shift_m", "yaw_rad", "vertical_load_N", "value"):
                try:
                    v = float(row[c])
                except ValueError:
                    raise ValueError(f"{path}, line {n}: {c} = {row[c]!r} is not a number") from None
                if not math.isfinite(v):
                    raise ValueError(f"{path}, line {n}: {c} = {row[c]!r} is not finite")
                cols[c].append(v)
            if row["side"] not in SIDES:
                raise ValueError(f"{path}, line {n}: side must be 'left' or 'right', got "
                                 f"{row['side']!r}")
            if row["quantity"] not in QUANTITIES:
                raise ValueError(f"{path}, line {n}: unknown quantity {row['quantity']!r}; use "
                                 f"one of {', '.join(QUANTITIES)}")
            cols["side"].append(SIDES[row["side"]])
            cols["quantity"].append(row["quantity"])
    if not cols["value"]:
        raise ValueError(f"{path}: no data rows")
    try:
        return StaticData(np.array(cols["shift_m"]), np.array(cols["yaw_rad"]),
                          np.array(cols["vertical_load_N"]), np.array(cols["side"]),
                          np.array(cols["quantity"]), np.array(cols["value"]))
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


def static_model_values(model, geometry, track, data: StaticData, values: dict, start=None):
    """Model values (m,) of the data rows for the parameter `values` {name: scalar};
    `start`: the cases' `static_start` (computed when None)."""
    cases = data.cases
    if start is None:
        start = static_start(geometry, track, cases[:, 0], cases[:, 1])
    if "young_modulus" in values:
        model = eqx.tree_at(lambda m: m.material.young_modulus, model,
                            jnp.asarray(values["young_modulus"], dtype=float))
    out = static_batch(model, geometry, track, cases[:, 0], cases[:, 1], cases[:, 2],
                       epsilon=values.get("epsilon"), friction=values.get("friction"),
                       start=start)
    table = jnp.stack([out[QUANTITIES[q]] for q in QUANTITIES], axis=0)  # (q, k, 2)
    index = {q: i for i, q in enumerate(QUANTITIES)}
    qi = np.array([index[q] for q in data.quantity])
    return table[qi, data.case, data.side]


def static_residuals(model, geometry, track, data: StaticData):
    """Residual function r(values) = (model - measured) / measured (m,) for `calibrate`."""
    measured = jnp.asarray(data.value, dtype=float)
    start = static_start(geometry, track, data.cases[:, 0], data.cases[:, 1])

    def residuals(values):
        return static_model_values(model, geometry, track, data, values, start) / measured - 1.0

    return residuals


def calibrate_static(model, geometry, track, data: StaticData, start: dict, **options):
    """Calibrate `start` {name: initial value} (names of `PARAMETERS`) against `data`.

    **Arguments:** `model` (`ContactModel`, non-Hertzian for epsilon), `geometry`, `track`;
    `data` (`StaticData`); `start`; `options` for `calibrate` (max_iterations, progress, ...).

    **Returns:** `(Calibration, fitted values (m,))`.
    """
    bad = sorted(set(start) - set(PARAMETERS))
    if bad or not start:
        raise ValueError(f"static calibration parameters must be among {list(PARAMETERS)}, "
                         f"got {sorted(start)}")
    if "epsilon" in start and (model.method != "nonhertz" or model.kp_scaling != "constant"):
        raise ValueError("epsilon enters only the non-Hertzian method with the constant KP "
                         "scaling (method='nonhertz', kp_scaling='constant')")
    params = [parameter(name, value) for name, value in start.items()]
    result: Calibration = calibrate(static_residuals(model, geometry, track, data), params,
                                    **options)
    fitted = np.asarray(static_model_values(model, geometry, track, data, result.params))
    return result, fitted
