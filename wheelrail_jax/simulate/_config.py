"""Scenario files: load a shipped scenario or a user's TOML file into a `Scenario`, and check
it before any work.

A TOML table `[x]` is the `Scenario` field `x` (`initial`, `track`, `wheel`, `contact`,
`solver`, `vehicle`); the top-level keys are `name`, `description`, `model`, `duration_s`,
`speed_m_s` and `gravity_m_s2`. Every key carries its unit in its name (SI). A key that a
file leaves out takes the dataclass default, except `model`, `duration_s` and `speed_m_s`,
which a user's file must give. Every error is a `ValueError` whose message starts with the
full key (`contact.restitution: must lie in (0, 1], got 1.5`).

The shipped scenarios (`scenarios/*.toml` in this package) are the paper's §7.2 runs; each
lists every key, so `scenario_template(name)` is a complete template.
"""

from __future__ import annotations

import dataclasses
import difflib
import enum
import importlib.resources
import math
import numbers
import os
import pathlib
import tomllib
import typing

from ._scenario import ModelKind, Scenario, TrackKind

__all__ = ["load_scenario", "scenario_names", "scenario_template", "validate_scenario",
           "with_values"]

REQUIRED_KEYS = ("model", "duration_s", "speed_m_s")
METHODS = ("hertz", "nonhertz")
DAMPING_LAWS = ("lankarani_nikravesh", "flores", "calibrated")
KP_SCALINGS = ("constant", "ellipticity")
KP_QUADRATURES = ("polar", "strips")
# Built-in profile names (`profiles.wheel_profile`, `profiles.rail_profile`).
WHEEL_NAMES = ("s1002",)
RAIL_NAMES = ("60e1", "uic50", "uic60")
_SCENARIO_DIR = "scenarios"


# ------------------------------------------------------------------------- key structure


def _hints(cls) -> dict:
    return typing.get_type_hints(cls)


def _is_section(hint) -> bool:
    return isinstance(hint, type) and dataclasses.is_dataclass(hint)


def _all_keys(cls=Scenario, prefix: str = "") -> list[str]:
    """Every dotted key of a scenario file, tables included (`contact`, `contact.ds_m`)."""
    keys = []
    for name, hint in _hints(cls).items():
        keys.append(prefix + name)
        if _is_section(hint):
            keys.extend(_all_keys(hint, f"{prefix}{name}."))
    return keys


def _suggest(key: str, siblings) -> str:
    """` (did you mean 'contact.restitution'?)` or an empty string."""
    prefix, _, leaf = key.rpartition(".")
    leaves = {}
    for other in _all_keys():
        if other != key:
            leaves.setdefault(other.rpartition(".")[2], other)
    if leaf in leaves:  # the key of another table (`restitution` at the top level)
        return f" (did you mean '{leaves[leaf]}'?)"
    close = difflib.get_close_matches(leaf, list(siblings), n=1, cutoff=0.6)
    if close:
        return f" (did you mean '{prefix + '.' if prefix else ''}{close[0]}'?)"
    close = difflib.get_close_matches(leaf, list(leaves), n=1, cutoff=0.75)
    return f" (did you mean '{leaves[close[0]]}'?)" if close else ""


def _show(value) -> str:
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, enum.Enum):
        return repr(value.value)
    return repr(value)


# ------------------------------------------------------------------------- conversion


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, enum.Enum)) and \
        type(value).__name__ != "bool_"


def _convert(value, hint, key: str):
    """`value` as the field type `hint`; `ValueError` naming `key` when it cannot be."""
    if _is_section(hint):
        if isinstance(value, hint):
            return _normalise(value, hint, key + ".")
        if isinstance(value, dict):
            return _build(hint, value, key + ".")
        raise ValueError(f"{key}: expected a table [{key}], got {_show(value)}")
    if isinstance(value, dict):
        raise ValueError(f"{key}: expected a single value, got a table")
    if hint is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{key}: expected true or false, got {_show(value)}")
        return value
    if hint is float:
        if not _is_number(value):
            raise ValueError(f"{key}: expected a number, got {_show(value)}")
        return float(value)
    if hint is int:
        if _is_number(value) and float(value).is_integer():
            return int(value)
        raise ValueError(f"{key}: expected an integer, got {_show(value)}")
    if hint is str:
        if isinstance(value, enum.Enum):
            value = value.value
        if not isinstance(value, (str, os.PathLike)):
            raise ValueError(f"{key}: expected a string, got {_show(value)}")
        return os.fspath(value)
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        choices = [m.value for m in hint]
        if isinstance(value, hint):
            return value
        if isinstance(value, str) and value.strip().lower() in choices:
            return hint(value.strip().lower())
        hint_text = _suggest_value(value, choices)
        raise ValueError(f"{key}: must be one of {', '.join(map(repr, choices))}, got "
                         f"{_show(value)}{hint_text}")
    if typing.get_origin(hint) is tuple:
        size = len(typing.get_args(hint))
        if isinstance(value, (list, tuple)) and len(value) == size and all(
                _is_number(v) for v in value):
            return tuple(float(v) for v in value)
        raise ValueError(f"{key}: expected an array of {size} numbers, got {_show(value)}")
    raise TypeError(f"{key}: unsupported field type {hint!r}")  # a new field type


def _suggest_value(value, choices) -> str:
    if not isinstance(value, str):
        return ""
    close = difflib.get_close_matches(value.strip().lower(), choices, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _build(cls, data: dict, prefix: str):
    hints = _hints(cls)
    for name in data:
        if name not in hints:
            raise ValueError(f"unknown key '{prefix}{name}'{_suggest(prefix + name, hints)}")
    return cls(**{name: _convert(data[name], hints[name], prefix + name)
                  for name in hints if name in data})


def _normalise(obj, cls, prefix: str = ""):
    """`obj` with every field converted to its declared type (enum strings to enums, ints to
    floats, lists to tuples)."""
    hints = _hints(cls)
    return dataclasses.replace(obj, **{name: _convert(getattr(obj, name), hint, prefix + name)
                                       for name, hint in hints.items()})


# ------------------------------------------------------------------------- range checks


_UNITS = (("_n_s_m", "N s/m"), ("_kg_m2", "kg m^2"), ("_m_s2", "m/s^2"), ("_m_s", "m/s"),
          ("_n_m", "N/m"), ("_kg", "kg"), ("_hz", "Hz"), ("_pa", "Pa"), ("_deg", "deg"),
          ("_rad", "rad"), ("_s", "s"), ("_m", "m"))


def _unit(key: str) -> str:
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return unit
    return ""


def _interval(low, high, low_open, high_open) -> str:
    if math.isinf(high):
        return f"{'>' if low_open else '>='} {low:g}"
    return f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"


def _inside(v, low, high, low_open, high_open) -> bool:
    return math.isfinite(v) and (v > low if low_open else v >= low) and (
        v < high if high_open else v <= high)


def _unit_hint(key: str, v: float, bounds) -> str:
    """A hint when `v` is likely in the wrong unit (mm for m, GPa for Pa, deg for rad)."""
    if not math.isfinite(v) or v == 0:
        return ""
    candidates = []
    if key.endswith("_m"):
        candidates.append((v * 1e-3, f"is it in millimetres? {v:g} mm = {v * 1e-3:g} m"))
    if key.endswith("_pa"):
        candidates.append((v * 1e9, f"is it in GPa? {v:g} GPa = {v * 1e9:g} Pa"))
    if key.endswith("_rad"):
        candidates.append((math.radians(v),
                           f"is it in degrees? {v:g} deg = {math.radians(v):g} rad"))
    if key.endswith("_m_s"):
        candidates.append((v / 3.6, f"is it in km/h? {v:g} km/h = {v / 3.6:.4g} m/s"))
    if key == "track.rail_inclination" and v > 1:
        candidates.append((1 / v, f"give the inclination as a ratio: 1:{v:g} is {1 / v:g}"))
    for value, text in candidates:
        if _inside(value, *bounds):
            return f" ({text})"
    return ""


def _check(key: str, value: float, low=-math.inf, high=math.inf, low_open=False,
           high_open=False, what: str = "") -> None:
    bounds = (low, high, low_open, high_open)
    if _inside(value, *bounds):
        return
    unit = _unit(key)
    if not math.isfinite(value):
        raise ValueError(f"{key}: must be a finite number, got {value!r}")
    text = what or f"must lie {_interval(*bounds)}{' ' + unit if unit else ''}"
    raise ValueError(f"{key}: {text}, got {value!r}{_unit_hint(key, value, bounds)}")


def _get(scenario: Scenario, key: str):
    value = scenario
    for part in key.split("."):
        value = getattr(value, part)
    return value


# (key, low, high, low_open, high_open): ranges of the plain numbers.
_RANGES = (
    ("duration_s", 0.0, 3600.0, True, False),
    ("speed_m_s", 0.1, 150.0, False, False),
    ("gravity_m_s2", 0.0, 30.0, True, False),
    ("initial.s_m", -1e6, 1e6, False, False),
    ("initial.lateral_m", -0.02, 0.02, True, True),
    ("initial.lift_m", 0.0, 0.05, False, True),
    ("initial.yaw_rad", -0.05, 0.05, False, False),
    ("track.rail_inclination", 0.0, 0.1, False, False),
    ("track.gauge_m", 1.0, 1.8, False, False),
    ("track.spacing_m", 0.0, 5.0, True, False),
    ("track.length_m", 0.0, 1e6, False, False),
    ("track.transition_in_m", 0.0, 1e4, False, False),
    ("track.curve_length_m", 0.0, 1e5, False, False),
    ("track.transition_out_m", 0.0, 1e4, False, False),
    ("track.cant_m", 0.0, 0.2, False, False),
    ("track.tangent_before_m", 0.0, 1e5, False, False),
    ("track.tangent_after_m", 0.0, 1e5, False, False),
    ("wheel.nominal_radius_m", 0.2, 0.7, False, False),
    ("wheel.profile_distance_m", 1.0, 1.8, False, False),
    ("wheel.tread_conformal_radius_m", 0.0, 1e3, True, False),
    ("contact.restitution", 0.0, 1.0, True, False),
    ("contact.friction", 0.0, 1.0, False, False),
    ("contact.epsilon", 0.0, 1.0, True, False),
    ("contact.ds_m", 0.0, 2e-3, True, False),
    ("contact.dtheta_deg", 0.0, 90.0, True, False),
    ("contact.young_modulus_pa", 1e9, 1e12, False, False),
    ("contact.poisson_ratio", 0.0, 0.5, False, True),
    ("contact.shear_modulus_pa", 1e9, 1e12, False, False),
    ("solver.rtol", 0.0, 1e-2, True, False),
    ("solver.atol", 0.0, 1e-2, True, False),
    ("solver.max_step_s", 0.0, 1.0, False, False),
    ("solver.output_rate_hz", 1.0, 1e4, False, False),
    ("solver.chunk_s", 0.0, 3600.0, True, False),
    ("solver.max_steps_per_chunk", 1.0, 1e9, False, False),
    ("vehicle.wheelset_mass_kg", 0.0, 1e5, True, False),
    ("vehicle.frame_mass_kg", 0.0, 1e5, True, False),
    ("vehicle.carbody_mass_kg", 0.0, 1e6, True, False),
    ("vehicle.wheelbase_m", 0.5, 10.0, False, False),
    ("vehicle.bogie_distance_m", 1.0, 50.0, False, False),
    ("vehicle.primary_half_spacing_m", 0.0, 2.0, True, False),
    ("vehicle.secondary_half_spacing_m", 0.0, 2.0, True, False),
    ("vehicle.frame_height_m", 0.0, 5.0, True, False),
    ("vehicle.carbody_height_m", 0.0, 10.0, True, False),
)
# Triples: every component in the range.
_TRIPLE_RANGES = (
    ("vehicle.wheelset_inertia_kg_m2", 0.0, 1e6, True),
    ("vehicle.frame_inertia_kg_m2", 0.0, 1e7, True),
    ("vehicle.carbody_inertia_kg_m2", 0.0, 1e8, True),
    ("vehicle.primary_stiffness_n_m", 0.0, 1e10, False),
    ("vehicle.primary_damping_n_s_m", 0.0, 1e9, False),
    ("vehicle.secondary_stiffness_n_m", 0.0, 1e10, False),
    ("vehicle.secondary_damping_n_s_m", 0.0, 1e9, False),
)
_CHOICES = (("contact.method", METHODS), ("contact.damping_law", DAMPING_LAWS),
            ("contact.kp_scaling", KP_SCALINGS), ("contact.kp_quadrature", KP_QUADRATURES))


def _check_profile(key: str, value: str, names, base: pathlib.Path | None) -> str:
    """The profile `value` as a known name or an existing file (relative paths from `base`,
    the scenario file's folder); `ValueError` otherwise."""
    if value.strip().lower() in names:
        return value
    path = pathlib.Path(value).expanduser()
    if base is not None and not path.is_absolute() and (base / path).is_file():
        return str(base / path)
    if path.is_file():
        return value
    if path.exists():
        raise ValueError(f"{key}: {value!r} is not a file")
    looks_like_path = path.suffix != "" or os.sep in value or "/" in value
    if looks_like_path:
        where = f" (nor relative to {base})" if base is not None and not path.is_absolute() \
            else ""
        raise ValueError(f"{key}: profile file not found: {value!r}{where}")
    raise ValueError(f"{key}: unknown profile {value!r}: use one of {', '.join(names)} or a "
                     f"profile file{_suggest_value(value, names)}")


def _model_length(scenario: Scenario) -> float:
    """Distance from the leading to the trailing wheelset [m]."""
    v = scenario.vehicle
    return {ModelKind.WHEELSET: 0.0, ModelKind.BOGIE: v.wheelbase_m,
            ModelKind.VEHICLE: v.bogie_distance_m + v.wheelbase_m}[scenario.model]


def _check_track_extent(scenario: Scenario) -> None:
    """The whole run, every wheelset included, lies on the track."""
    track, half = scenario.track, 0.5 * _model_length(scenario)
    s0 = scenario.initial.s_m
    s1 = s0 + scenario.speed_m_s * scenario.duration_s
    if track.kind is TrackKind.CURVE:
        start = -track.tangent_before_m
        end = track.transition_in_m + track.curve_length_m + track.transition_out_m + \
            track.tangent_after_m
        if s0 - half < start:
            raise ValueError(
                f"initial.s_m: the trailing wheelset starts at s = {s0 - half:g} m, before "
                f"the track's start at s = {start:g} m (-track.tangent_before_m)")
        if s1 + half > end:
            raise ValueError(
                f"track.tangent_after_m: the leading wheelset reaches s = {s1 + half:g} m, "
                f"beyond the track's end at s = {end:g} m; lengthen the tangent after the "
                "curve or shorten duration_s")
    elif track.length_m > 0 and track.length_m < s1 - s0 + 2 * half:
        raise ValueError(
            f"track.length_m: {track.length_m:g} m is shorter than the run needs "
            f"({s1 - s0 + 2 * half:g} m = speed x duration + model length; 0 = automatic)")


def validate_scenario(scenario: Scenario, *, base_dir: str | os.PathLike | None = None
                      ) -> Scenario:
    """Check every value of `scenario` (types, ranges, units, choices, profile names).

    **Arguments:**

    - `scenario`: a `Scenario` (e.g. from `load_scenario`, then `dataclasses.replace`).
    - `base_dir`: folder that relative profile paths are taken from (the scenario file's
      folder; default: the working directory).

    **Returns:** the scenario with its values in their declared types (enum names as
    `ModelKind`, `TrackKind`, `SolverName`; integers as floats; arrays as tuples; relative
    profile paths resolved). Use the returned object.

    **Raises** `ValueError` whose message starts with the full key, e.g.
    `contact.restitution: must lie in (0, 1], got 1.5`, with a hint where the value is
    likely in the wrong unit (`contact.ds_m` given in millimetres).
    """
    if not isinstance(scenario, Scenario):
        raise ValueError(f"expected a Scenario, got {type(scenario).__name__}")
    scenario = _normalise(scenario, Scenario)
    for key, low, high, low_open, high_open in _RANGES:
        _check(key, _get(scenario, key), low, high, low_open, high_open)
    for key, low, high, low_open in _TRIPLE_RANGES:
        for axis, v in zip("xyz", _get(scenario, key)):
            _check(key, v, low, high, low_open, False,
                   f"every component must be {'>' if low_open else '>='} {low:g} "
                   f"{_unit(key)} (component {axis})")
    radius = scenario.track.radius_m
    if not (math.isfinite(radius) and abs(radius) >= 50.0):
        km = f" (is it in kilometres? {radius:g} km = {radius * 1e3:g} m)" \
            if 0.05 <= abs(radius) < 50 else ""
        raise ValueError(f"track.radius_m: |radius| must be at least 50 m (positive: curve to "
                         f"the left, negative: to the right), got {radius!r}{km}")
    for key, choices in _CHOICES:
        value = _get(scenario, key)
        if value not in choices:
            raise ValueError(f"{key}: must be one of {', '.join(map(repr, choices))}, got "
                             f"{value!r}{_suggest_value(value, choices)}")
    base = pathlib.Path(base_dir) if base_dir is not None else None
    track = dataclasses.replace(scenario.track, rail=_check_profile(
        "track.rail", scenario.track.rail, RAIL_NAMES, base))
    wheel = dataclasses.replace(scenario.wheel, profile=_check_profile(
        "wheel.profile", scenario.wheel.profile, WHEEL_NAMES, base))
    scenario = dataclasses.replace(scenario, track=track, wheel=wheel)

    solver = scenario.solver
    interval = 1.0 / solver.output_rate_hz
    if scenario.duration_s < interval * (1 - 1e-9):
        raise ValueError(f"duration_s: {scenario.duration_s!r} s is shorter than one output "
                         f"interval (1/solver.output_rate_hz = {interval:g} s)")
    if solver.chunk_s < interval * (1 - 1e-9):
        raise ValueError(f"solver.chunk_s: {solver.chunk_s!r} s is shorter than one output "
                         f"interval (1/solver.output_rate_hz = {interval:g} s)")
    if solver.max_step_s > solver.chunk_s:
        raise ValueError(f"solver.max_step_s: {solver.max_step_s!r} s exceeds solver.chunk_s "
                         f"= {solver.chunk_s!r} s")
    v = scenario.vehicle
    if scenario.model is ModelKind.VEHICLE and v.bogie_distance_m <= v.wheelbase_m:
        raise ValueError(f"vehicle.bogie_distance_m: {v.bogie_distance_m!r} m must exceed "
                         f"vehicle.wheelbase_m = {v.wheelbase_m!r} m (the bogies overlap)")
    _check_track_extent(scenario)
    return scenario


# ------------------------------------------------------------------------- loading


def _scenario_dir():
    return importlib.resources.files("wheelrail_jax.simulate").joinpath(_SCENARIO_DIR)


def scenario_names() -> list[str]:
    """Names of the shipped scenarios (`wheelset_tangent`, `bogie_tangent`,
    `vehicle_curve`: the paper's §7.2 runs), sorted."""
    return sorted(p.name[:-5] for p in _scenario_dir().iterdir() if p.name.endswith(".toml"))


def _unknown_scenario(name: str) -> ValueError:
    names = scenario_names()
    return ValueError(f"unknown scenario {name!r}: use one of {', '.join(names)} or the path "
                      f"of a TOML file{_suggest_value(name, names)}")


def scenario_template(name: str) -> str:
    """The TOML text of the shipped scenario `name`, with comments: every key with its unit,
    usable as a template for `load_scenario` (loading it back gives the same scenario).

    **Raises** `ValueError` for an unknown name."""
    if name not in scenario_names():
        raise _unknown_scenario(name)
    return _scenario_dir().joinpath(f"{name}.toml").read_text(encoding="utf-8")


def _parse(text: str, origin: str, base_dir=None, default_name: str | None = None
           ) -> Scenario:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{origin}: not valid TOML: {err}") from None
    scenario = _build(Scenario, data, "")
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise ValueError(f"missing key '{missing[0]}' (required in a scenario file: "
                         f"{', '.join(REQUIRED_KEYS)})")
    if default_name is not None and "name" not in data:
        scenario = dataclasses.replace(scenario, name=default_name)
    return validate_scenario(scenario, base_dir=base_dir)


def load_scenario(source: str | os.PathLike | Scenario) -> Scenario:
    """A checked `Scenario` from a shipped scenario name or a TOML file.

    **Arguments:**

    - `source`: a name of `scenario_names()` (`"wheelset_tangent"`), the path of a TOML
      scenario file (keys as in `scenario_template`; `model`, `duration_s` and `speed_m_s`
      required; relative profile paths are taken from the file's folder), or a `Scenario`
      (validated and returned).

    **Returns:** the `Scenario`, validated by `validate_scenario`. A file without `name` is
    named after its stem.

    **Raises** `ValueError` naming the offending key (unknown key, with the closest known
    one; missing required key; wrong type; out of range; wrong unit), `FileNotFoundError`
    for a missing file.
    """
    if isinstance(source, Scenario):
        return validate_scenario(source)
    text_source = os.fspath(source)
    if not isinstance(source, os.PathLike) and text_source in scenario_names():
        return _parse(scenario_template(text_source), f"scenario {text_source!r}")
    path = pathlib.Path(text_source).expanduser()
    if not path.exists():
        if path.suffix or os.sep in text_source or "/" in text_source:
            raise FileNotFoundError(f"scenario file not found: {text_source}")
        raise _unknown_scenario(text_source)
    if not path.is_file():
        raise ValueError(f"{text_source}: is a folder, not a scenario file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{text_source}: not a text (UTF-8 TOML) file") from None
    return _parse(text, str(path), path.parent, default_name=path.stem)


def with_values(scenario: Scenario, values: typing.Mapping[str, object]) -> Scenario:
    """`scenario` with the dotted keys of `values` replaced and checked
    (`{"contact.restitution": 1.0, "solver.name": "kvaerno5"}`); the keys and the checks are
    those of a scenario file.

    **Raises** `ValueError` naming the key for an unknown key or a bad value."""
    data = _as_tables(scenario)
    keys = _all_keys()
    for key, value in values.items():
        if key not in keys:
            parent = key.rpartition(".")[0]
            siblings = [k.rpartition(".")[2] for k in keys if k.rpartition(".")[0] == parent]
            raise ValueError(f"unknown key '{key}'{_suggest(key, siblings)}")
        table = data
        *parents, leaf = key.split(".")
        for part in parents:
            table = table[part]
        if isinstance(table.get(leaf), dict):
            raise ValueError(f"{key}: is a table; give its keys ('{key}.<key>')")
        table[leaf] = value
    return validate_scenario(_build(Scenario, data, ""))


def _as_tables(obj) -> dict:
    out = {}
    for field in dataclasses.fields(obj):
        value = getattr(obj, field.name)
        out[field.name] = _as_tables(value) if dataclasses.is_dataclass(value) else value
    return out
