"""Case types of a sweep: what one case's parameters mean and how a batch of them runs.

A case type declares its parameters with defaults, which of them may differ inside one
vmapped batch (`batched`: array leaves of the same shape) and which define a group (all
others: method choices, Delta s, Delta theta, profiles, which change array sizes or the
compiled program). `run_batch(group, cases, devices)` returns one metrics dict per case.

`StaticCase` (`"static"`): the wheelset pressed down by a vertical load per wheel
(`sweep.static_batch`, paper §7.1). Metrics per wheel side (the zone with the larger
normal force): penetration, normal force, patch length and width, area, maximum pressure,
creep forces; the solved height and roll.

`"simulate"` (scenario + overrides -> metrics, `sweep._simulate`) uses the same interface.
"""

from __future__ import annotations

import abc
import functools
import math

import numpy as np

__all__ = ["CASE_TYPES", "CaseType", "StaticCase", "case_type"]


class CaseType(abc.ABC):
    """Interface of a case type (see the module docstring): `name`, `parameters` {name:
    default}, `batched` (names that may differ inside a batch)."""

    name: str
    parameters: dict
    batched: tuple

    @abc.abstractmethod
    def validate(self, params: dict) -> None:
        """Raise ValueError for a bad completed parameter set (before any computation)."""

    @abc.abstractmethod
    def run_batch(self, group: dict, cases: list, devices, size: int) -> list:
        """Metrics dicts of `cases` (batched parameters) sharing the `group` parameters,
        computed on `devices` (a list of jax devices) as one batch padded to `size`."""

    def complete(self, params: dict) -> dict:
        """`params` over the defaults; unknown names raise ValueError; then `validate`."""
        unknown = sorted(set(params) - set(self.parameters))
        if unknown:
            raise ValueError(f"unknown {self.name} case parameter(s) {unknown}; known: "
                             f"{sorted(self.parameters)}")
        full = {**self.parameters, **params}
        self.validate(full)
        return full

    def split(self, params: dict):
        """(group dict, batched dict) of a completed case."""
        group = {k: v for k, v in params.items() if k not in self.batched}
        return group, {k: params[k] for k in self.batched}


def _number(params, name, low=-math.inf, high=math.inf, *, low_open=False):
    v = params[name]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"case parameter {name} must be a finite number, got {v!r}")
    if not ((v > low) if low_open else (v >= low)) or v > high:
        raise ValueError(f"case parameter {name} = {v} outside [{low}, {high}]")


class StaticCase(CaseType):
    name = "static"
    parameters = {
        # batched (array leaves)
        "shift_m": 0.0, "yaw_rad": 0.0, "vertical_load_N": 1e4, "epsilon": 0.55,
        "friction": 0.3, "speed_m_s": 2.0,
        # grouped (static settings, array sizes, profiles)
        "method": "hertz", "kp_scaling": "constant", "kp_quadrature": "polar",
        "tangential": "default",
        "ds_m": 1e-4, "dtheta_deg": 5.0, "max_half_width_m": 0.02,
        "wheel": "s1002", "rail": "uic60", "rail_cant": "default",
        "nominal_radius_m": 0.46, "profile_distance_m": 1.5, "gauge_m": 1.435,
        "gauge_depth_m": 0.014, "young_modulus_Pa": 208e9, "poisson_ratio": 0.3,
        "shear_modulus_Pa": 80e9,
    }
    batched = ("shift_m", "yaw_rad", "vertical_load_N", "epsilon", "friction", "speed_m_s")

    def validate(self, p):
        _number(p, "shift_m", -0.05, 0.05)
        _number(p, "yaw_rad", -0.05, 0.05)
        _number(p, "vertical_load_N", 0.0, 5e5, low_open=True)
        _number(p, "epsilon", 0.0, 1.0, low_open=True)
        _number(p, "friction", 0.0, 2.0, low_open=True)
        _number(p, "speed_m_s", 0.0, 200.0, low_open=True)
        _number(p, "ds_m", 0.0, 2e-3, low_open=True)
        _number(p, "dtheta_deg", 0.0, 90.0, low_open=True)
        for name in ("nominal_radius_m", "profile_distance_m", "gauge_m", "gauge_depth_m",
                     "young_modulus_Pa", "shear_modulus_Pa", "max_half_width_m"):
            _number(p, name, 0.0, low_open=True)
        _number(p, "poisson_ratio", 0.0, 0.5)
        if p["method"] not in ("hertz", "nonhertz"):
            raise ValueError(f"method must be 'hertz' or 'nonhertz', got {p['method']!r}")
        if p["kp_scaling"] not in ("constant", "ellipticity"):
            raise ValueError(f"kp_scaling must be 'constant' or 'ellipticity', got "
                             f"{p['kp_scaling']!r}")
        if p["kp_quadrature"] not in ("polar", "strips"):
            raise ValueError(f"kp_quadrature must be 'polar' or 'strips', got "
                             f"{p['kp_quadrature']!r}")
        if p["tangential"] not in ("default", "polach", "kbtnh"):
            raise ValueError(f"tangential must be 'default', 'polach' or 'kbtnh', got "
                             f"{p['tangential']!r}")
        if p["rail_cant"] != "default":
            _number(p, "rail_cant", 0.0, 0.1)

    def run_batch(self, group, cases, devices, size):
        from ._shard import pad_batch, padded_size, run_sharded
        from ._static import STATIC_METRICS, static_batch, static_start

        model, geometry, track = _static_setup(tuple(sorted(group.items())))
        # padded here already, so that the start values' search compiles once per group too
        n = padded_size(len(cases), size, len(devices))
        cols = {k: pad_batch(np.array([c[k] for c in cases], dtype=float), n)
                for k in self.batched}
        start = np.asarray(static_start(geometry, track, cols["shift_m"], cols["yaw_rad"]))

        def fn(start, shift, yaw, load, eps, mu, speed):
            return static_batch(model, geometry, track, shift, yaw, load, epsilon=eps,
                                friction=mu, speed=speed, start=start)

        out = run_sharded(fn, [start] + [cols[k] for k in self.batched], devices, size)
        rows = []
        for i in range(len(cases)):
            m = {"converged": bool(out["converged"][i]), "height_m": float(out["height"][i]),
                 "roll_rad": float(out["roll"][i])}
            for s, side in enumerate(("left", "right")):
                for name, label in STATIC_METRICS.items():
                    m[f"{side}_{label}"] = float(out[name][i, s])
                m[f"{side}_vertical_force_N"] = float(out["vertical_force"][i, s])
                m[f"{side}_n_contacts"] = int(out["n_contacts"][i, s])
                m[f"{side}_zone"] = geometry.zone_names[int(out["zone"][i, s])]
                m[f"{side}_truncated"] = bool(out["truncated"][i, s])
            rows.append(m)
        return rows


@functools.lru_cache(maxsize=8)
def _static_setup(group_items):
    """(model, geometry, track) of a static group, cached per process (Dask workers too)."""
    from ..contact import ContactModel
    from ..geometry import WheelsetGeometry
    from ..materials import Material
    from ..profiles import rail_profile, split_tread_flange, wheel_profile
    from ..track import tangent_track

    g = dict(group_items)
    geometry = WheelsetGeometry.build(
        split_tread_flange(wheel_profile(g["wheel"])), nominal_radius=g["nominal_radius_m"],
        profile_distance=g["profile_distance_m"])
    cant = None if g["rail_cant"] == "default" else g["rail_cant"]
    track = tangent_track(rail_profile(g["rail"], cant), gauge=g["gauge_m"],
                          gauge_depth=g["gauge_depth_m"])
    model = ContactModel(
        method=g["method"], kp_scaling=g["kp_scaling"], kp_quadrature=g["kp_quadrature"],
        ds=g["ds_m"],
        dtheta=math.radians(g["dtheta_deg"]), max_half_width=g["max_half_width_m"],
        tangential=None if g["tangential"] == "default" else g["tangential"],
        material=Material(g["young_modulus_Pa"], g["poisson_ratio"], g["shear_modulus_Pa"]))
    return model, geometry, track


CASE_TYPES = ("static", "simulate")


@functools.cache
def case_type(name: str) -> CaseType:
    """The case type `name` of `CASE_TYPES` (ValueError naming the known ones otherwise)."""
    if name == "static":
        return StaticCase()
    if name == "simulate":
        from ._simulate import SimulateCase

        return SimulateCase()
    raise ValueError(f"unknown case type {name!r}; known: {list(CASE_TYPES)}")
