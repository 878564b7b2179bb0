"""Scenario files (`wheelrail_jax.simulate`): the shipped paper scenarios, the template round
trip, and an error naming the key for every kind of bad input."""

import dataclasses
import math
import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wheelrail_jax.multibody import VehicleParameters
from wheelrail_jax.simulate import (
    ModelKind,
    Scenario,
    SolverName,
    TrackKind,
    load_scenario,
    scenario_names,
    scenario_template,
    validate_scenario,
    with_values,
)

REQUIRED = 'model = "wheelset"\nduration_s = 1.0\nspeed_m_s = 10.0\n'


def write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_shipped_scenarios_are_the_papers():
    assert scenario_names() == ["bogie_tangent", "vehicle_curve", "wheelset_tangent"]
    wheelset, bogie, vehicle = (load_scenario(n) for n in
                                ("wheelset_tangent", "bogie_tangent", "vehicle_curve"))
    # Paper §7.2: speeds, durations, models and tracks.
    assert (wheelset.model, wheelset.speed_m_s, wheelset.duration_s) == (
        ModelKind.WHEELSET, 10.0, 10.0)
    assert (bogie.model, bogie.speed_m_s, bogie.duration_s) == (ModelKind.BOGIE, 18.3, 10.0)
    assert (vehicle.model, vehicle.speed_m_s, vehicle.duration_s) == (
        ModelKind.VEHICLE, 18.3, 41.0)
    assert wheelset.track.kind is bogie.track.kind is TrackKind.TANGENT
    assert wheelset.contact.method == "hertz" and wheelset.contact.restitution == 0.75
    curve = vehicle.track
    assert curve.kind is TrackKind.CURVE and vehicle.initial.s_m == -100.0
    assert (curve.radius_m, curve.transition_in_m, curve.curve_length_m, curve.transition_out_m,
            curve.cant_m, curve.tangent_before_m, curve.tangent_after_m) == (
        -300.0, 60.0, 350.0, 60.0, 0.06, 120.0, 300.0)
    for s in (wheelset, bogie, vehicle):
        assert s.initial.lateral_m == 0.002  # 2 mm misalignment
        assert (s.track.rail, s.track.rail_inclination) == ("uic50", 0.05)  # UIC50 1:20
        assert (s.wheel.profile, s.wheel.nominal_radius_m) == ("s1002", 0.43)
        assert (s.solver.name, s.solver.rtol, s.solver.atol, s.solver.output_rate_hz) == (
            SolverName.TSIT5, 1e-7, 1e-7, 200.0)
        # ML95 masses of Tab. 4: wheelset 1109 kg, bogie system 4200 kg, vehicle 19 560 kg.
        v = s.vehicle
        assert v.wheelset_mass_kg == 1109.0
        assert v.frame_mass_kg + 2 * v.wheelset_mass_kg == pytest.approx(4200.0)
        assert v.carbody_mass_kg + 2 * (v.frame_mass_kg + 2 * v.wheelset_mass_kg) == \
            pytest.approx(19560.0)


def test_vehicle_curve_radius_from_the_flange_force():
    """The comment's argument: half the centrifugal force of the car at 18.3 m/s is the
    paper's 11.2 kN flange force for R near 300 m."""
    s = load_scenario("vehicle_curve")
    mass = 19560.0
    radius = mass * s.speed_m_s ** 2 / (2 * 11.2e3)
    assert abs(radius - abs(s.track.radius_m)) / radius < 0.05
    assert "R = m V^2 / (2 x 11.2 kN)" in scenario_template("vehicle_curve")


def _keys(cls, prefix=""):
    out = set()
    for f in dataclasses.fields(cls):
        t = f.default_factory() if f.default is dataclasses.MISSING else f.default
        if dataclasses.is_dataclass(t):
            out |= _keys(type(t), f"{prefix}{f.name}.")
        else:
            out.add(prefix + f.name)
    return out


def _file_keys(data, prefix=""):
    out = set()
    for k, v in data.items():
        out |= _file_keys(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k}
    return out


@pytest.mark.parametrize("name", ["wheelset_tangent", "bogie_tangent", "vehicle_curve"])
def test_template_is_complete_and_round_trips(tmp_path, name):
    text = scenario_template(name)
    assert _file_keys(tomllib.loads(text)) == _keys(Scenario)  # every key listed
    loaded = load_scenario(write(tmp_path, text, "mine.toml"))
    assert loaded == load_scenario(name)
    assert validate_scenario(loaded) == loaded


def test_defaults_fill_missing_keys_and_name_from_file(tmp_path):
    s = load_scenario(write(tmp_path, REQUIRED, "my_run.toml"))
    assert s.name == "my_run"
    assert s.contact == Scenario().contact and s.vehicle == VehicleParameters()
    assert isinstance(s.duration_s, float) and s.model is ModelKind.WHEELSET


BAD = [
    # unknown keys, with the closest known key
    ("[contact]\nrestituion = 0.5\n",
     "unknown key 'contact.restituion' (did you mean 'contact.restitution'?)"),
    ("restitution = 0.5\n", "unknown key 'restitution' (did you mean 'contact.restitution'?)"),
    ("[contcat]\nmethod = 'hertz'\n", "unknown key 'contcat' (did you mean 'contact'?)"),
    ("[solver]\nfoo = 1\n", "unknown key 'solver.foo'"),
    # wrong types
    ("[solver]\nrtol = 'abc'\n", "solver.rtol: expected a number, got 'abc'"),
    ("[solver]\nrtol = true\n", "solver.rtol: expected a number, got true"),
    ("[solver]\nmax_steps_per_chunk = 2.5\n", "solver.max_steps_per_chunk: expected an integer"),
    ("contact = 3\n", "contact: expected a table [contact], got 3"),
    ("[contact.restitution]\nx = 1\n", "contact.restitution: expected a single value"),
    ("[vehicle]\nprimary_stiffness_n_m = [1.0, 2.0]\n",
     "vehicle.primary_stiffness_n_m: expected an array of 3 numbers"),
    ("[track]\nrail = 50\n", "track.rail: expected a string, got 50"),
    # out of range
    ("[contact]\nrestitution = 1.5\n", "contact.restitution: must lie in (0, 1], got 1.5"),
    ("[contact]\nrestitution = 0.0\n", "contact.restitution: must lie in (0, 1], got 0.0"),
    ("[solver]\nrtol = 0.1\n", "solver.rtol: must lie in (0, 0.01], got 0.1"),
    ("[solver]\natol = nan\n", "solver.atol: must be a finite number, got nan"),
    ("[solver]\noutput_rate_hz = 20000\n", "solver.output_rate_hz: must lie in [1, 10000] Hz"),
    ("[contact]\ndtheta_deg = 120\n", "contact.dtheta_deg: must lie in (0, 90] deg"),
    ("[initial]\nlift_m = -0.001\n", "initial.lift_m: must lie in [0, 0.05) m"),
    ("[vehicle]\nwheelset_mass_kg = 0\n", "vehicle.wheelset_mass_kg: must lie in (0, 100000] kg"),
    ("[vehicle]\nprimary_stiffness_n_m = [1.0, -2.0, 3.0]\n",
     "vehicle.primary_stiffness_n_m: every component must be >= 0 N/m (component y)"),
    ("[track]\nkind = 'curve'\nradius_m = 30.0\n", "track.radius_m: |radius| must be at least 50"),
    # choices, with the closest choice
    ("[contact]\nmethod = 'hertzian'\n",
     "contact.method: must be one of 'hertz', 'nonhertz', got 'hertzian' (did you mean 'hertz'?)"),
    ("[contact]\ndamping_law = 'ln'\n", "contact.damping_law: must be one of"),
    ("[contact]\nkp_scaling = 'elliptic'\n", "contact.kp_scaling: must be one of"),
    ("[contact]\nkp_quadrature = 'trapezoid'\n", "contact.kp_quadrature: must be one of"),
    ("[solver]\nname = 'tsit'\n", "solver.name: must be one of 'tsit5', 'dopri5', 'kvaerno5', "
                                  "got 'tsit' (did you mean 'tsit5'?)"),
    ("[track]\nkind = 'helix'\n", "track.kind: must be one of 'tangent', 'curve'"),
    # profiles: a known name or an existing file
    ("[track]\nrail = 'uic5'\n", "track.rail: unknown profile 'uic5'"),
    ("[wheel]\nprofile = 'missing_wheel.prw'\n",
     "wheel.profile: profile file not found: 'missing_wheel.prw'"),
    # likely unit mistakes get a hint
    ("[contact]\nds_m = 0.2\n", "(is it in millimetres? 0.2 mm = 0.0002 m)"),
    ("[initial]\nlateral_m = 2.0\n", "initial.lateral_m: must lie in (-0.02, 0.02) m, got 2.0 "
                                     "(is it in millimetres? 2 mm = 0.002 m)"),
    ("[contact]\nyoung_modulus_pa = 208\n", "(is it in GPa? 208 GPa = 2.08e+11 Pa)"),
    ("[initial]\nyaw_rad = 1.0\n", "(is it in degrees?"),
    ("[track]\nrail_inclination = 20\n", "(give the inclination as a ratio: 1:20 is 0.05)"),
    ("[track]\nkind = 'curve'\nradius_m = 0.3\n", "(is it in kilometres? 0.3 km = 300 m)"),
    # consistency of the run
    ("[solver]\nchunk_s = 0.001\n", "solver.chunk_s: 0.001 s is shorter than one output interval"),
    ("[solver]\nmax_step_s = 0.5\n", "solver.max_step_s: 0.5 s exceeds solver.chunk_s"),
]


@pytest.mark.parametrize("extra, message", BAD, ids=[m[:40] for _, m in BAD])
def test_bad_config_names_the_key(tmp_path, extra, message):
    path = write(tmp_path, REQUIRED + extra)
    with pytest.raises(ValueError) as info:
        load_scenario(path)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("missing", ["model", "duration_s", "speed_m_s"])
def test_missing_required_key(tmp_path, missing):
    text = "".join(line + "\n" for line in REQUIRED.splitlines()
                   if not line.startswith(missing))
    with pytest.raises(ValueError, match=f"missing key '{missing}'"):
        load_scenario(write(tmp_path, text))


def test_run_must_fit_on_the_curve(tmp_path):
    text = 'model = "vehicle"\nduration_s = 41.0\nspeed_m_s = 30.0\n[track]\nkind = "curve"\n'
    with pytest.raises(ValueError, match=r"track\.tangent_after_m: the leading wheelset "
                                         r"reaches s = 1236\.15 m, beyond the track's end "
                                         r"at s = 770 m"):
        load_scenario(write(tmp_path, text))
    text = 'model = "vehicle"\nduration_s = 1.0\nspeed_m_s = 10.0\n[initial]\ns_m = -118.0\n' \
        '[track]\nkind = "curve"\n'
    with pytest.raises(ValueError, match=r"initial\.s_m: the trailing wheelset starts at "
                                         r"s = -124\.15 m"):
        load_scenario(write(tmp_path, text))


def test_sources(tmp_path):
    with pytest.raises(ValueError, match="unknown scenario 'wheelset_tangnet'.*did you mean "
                                         "'wheelset_tangent'"):
        load_scenario("wheelset_tangnet")
    with pytest.raises(FileNotFoundError, match="scenario file not found"):
        load_scenario(tmp_path / "absent.toml")
    with pytest.raises(ValueError, match="is a folder"):
        load_scenario(tmp_path)
    with pytest.raises(ValueError, match="not valid TOML"):
        load_scenario(write(tmp_path, 'model = "wheelset\n'))
    with pytest.raises(ValueError, match="unknown scenario"):
        scenario_template("nope")


def test_relative_profile_path_is_taken_from_the_file_folder(tmp_path, monkeypatch):
    (tmp_path / "cfg").mkdir()
    (tmp_path / "cfg" / "my_rail.txt").write_text("0 0\n")
    monkeypatch.chdir(tmp_path)
    s = load_scenario(write(tmp_path / "cfg", REQUIRED + '[track]\nrail = "my_rail.txt"\n'))
    assert s.track.rail == str(tmp_path / "cfg" / "my_rail.txt")


def test_validate_python_built_scenarios():
    s = load_scenario("wheelset_tangent")
    bad = dataclasses.replace(s, contact=dataclasses.replace(s.contact, restitution="0.5"))
    with pytest.raises(ValueError, match="contact.restitution: expected a number, got '0.5'"):
        validate_scenario(bad)
    loose = dataclasses.replace(s, model="bogie", duration_s=2, solver=dataclasses.replace(
        s.solver, name="kvaerno5"))
    checked = validate_scenario(loose)
    assert checked.model is ModelKind.BOGIE and checked.solver.name is SolverName.KVAERNO5
    assert isinstance(checked.duration_s, float)
    with pytest.raises(ValueError, match="expected a Scenario"):
        validate_scenario({"model": "wheelset"})


def test_with_values():
    s = load_scenario("bogie_tangent")
    changed = with_values(s, {"contact.restitution": 1, "solver.name": "kvaerno5",
                              "duration_s": 0.5})
    assert changed.contact.restitution == 1.0 and changed.solver.name is SolverName.KVAERNO5
    assert changed.duration_s == 0.5 and changed.speed_m_s == s.speed_m_s
    with pytest.raises(ValueError, match="unknown key 'contact.restituion' .*'contact.restitution'"):
        with_values(s, {"contact.restituion": 1.0})
    with pytest.raises(ValueError, match="contact: is a table"):
        with_values(s, {"contact": 1.0})


@settings(max_examples=60, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True))
def test_any_restitution_is_accepted_in_range_or_refused_by_name(e):
    s = load_scenario("wheelset_tangent")
    try:
        out = with_values(s, {"contact.restitution": e})
    except ValueError as err:
        assert str(err).startswith("contact.restitution: ")
        assert not (math.isfinite(e) and 0 < e <= 1)
    else:
        assert 0 < out.contact.restitution <= 1


def test_speed_in_km_per_hour_gets_a_hint():
    with pytest.raises(ValueError, match=r"speed_m_s: must lie in \[0\.1, 150\] m/s, got 300\.0 "
                                         r"\(is it in km/h\? 300 km/h = 83\.33 m/s\)"):
        with_values(load_scenario("bogie_tangent"), {"speed_m_s": 300.0})
