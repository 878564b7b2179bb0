"""Static contact analysis (paper §7.1) and the `wheelrail static` command.

The Manchester-benchmark comparison against CONTACT (penetration within 5 % of the exact
solution, patch length and width within 15 % for single tread patches) solves the load
balance with the full pipeline, 0.1 s per case and model after one compilation per model.
`scripts/mbench_static.py` prints every shift.
"""

import json
import math
import pathlib
import sys

import numpy as np
import pytest

import wheelrail_jax  # noqa: F401  (x64)
from wheelrail_jax.cli import main
from wheelrail_jax.contact import ContactModel, static_contact
from wheelrail_jax.geometry import WheelsetGeometry
from wheelrail_jax.materials import Material
from wheelrail_jax.profiles._library import rail_profile, wheel_profile
from wheelrail_jax.profiles._split import split_tread_flange
from wheelrail_jax.track import tangent_track

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "scripts"))


def test_model_rejects_bad_settings():
    with pytest.raises(ValueError, match="method"):
        ContactModel(method="kp")
    with pytest.raises(ValueError, match="ds"):
        ContactModel(ds=0.01)
    with pytest.raises(ValueError, match="epsilon"):
        ContactModel(epsilon=1.5)
    with pytest.raises(ValueError, match="max_half_width"):
        ContactModel(max_half_width=0.2)
    with pytest.raises(ValueError, match="kp_quadrature"):
        ContactModel(kp_quadrature="cartesian")


@pytest.mark.parametrize(
    "extra, message",
    [
        ([], "--vertical-load"),
        (["--vertical-load", "1e4", "--ds=-1e-4"], "ds"),
        (["--height", "460"], "height"),
        (["--vertical-load", "-5"], "load"),
        (["--vertical-load", "1e4", "--shift", "3"], "shift"),
        (["--vertical-load", "1e4", "--kp-scaling", "kpec"], "--kp-scaling"),
        (["--vertical-load", "1e4", "--kp-quadrature", "trapezoid"], "--kp-quadrature"),
    ],
)
def test_cli_bad_input_is_a_clean_error(capsys, extra, message):
    try:
        code = main(["static", *extra])
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    assert code == 2
    assert message in capsys.readouterr().err


def test_centred_wheelset_at_prescribed_height_is_symmetric():
    """Both wheels of a centred wheelset see the same problem in their contact frames;
    KP force, patch and SDEC agree with the Hertz path's contact point."""
    geometry = WheelsetGeometry.build(split_tread_flange(wheel_profile("s1002")), nominal_radius=0.46)
    track = tangent_track(rail_profile("uic60", 1 / 40))
    model = ContactModel(method="nonhertz", ds=3e-4, dtheta=math.radians(10.0))
    sol = static_contact(model, geometry, track, height=0.45978)
    r = sol.result
    assert bool(np.all(np.asarray(r.in_contact)[:, 0]))
    for name in ("penetration", "normal_force", "length", "width", "a", "b", "psi", "max_pressure"):
        v = np.asarray(getattr(r, name))[:, 0]
        assert v[0] == pytest.approx(v[1], rel=1e-9, abs=1e-12), name
    assert float(r.normal_force[0, 0]) > 1e3
    # vertical force of each wheel: the z components of its contact forces
    assert float(sol.vertical_force[0]) == pytest.approx(float(np.sum(r.force[0, :, 2])))
    assert not bool(np.any(np.asarray(r.truncated)))


@pytest.fixture(scope="module")
def mbench(shared_dir):
    """`solve(case, model)` (cached) and CONTACT's references, from the benchmark script."""
    import functools

    from mbench_static import benchmark_case

    solve, refs = benchmark_case(shared_dir)
    return functools.lru_cache(maxsize=None)(solve), refs


def _contact(contacts, side):
    found = [c for c in contacts if c["side"] == side]
    assert len(found) == 1, contacts
    assert found[0]["converged"] and not found[0]["truncated"]
    return found[0]


# CONTACT reports extents in whole 0.2 mm elements; sizes are compared where they span at
# least 5 elements (below that the element size alone is a 20 % uncertainty).
MIN_ELEMENTS_MM = 1.0


def _check(c, ref, size_rel):
    assert c["delta_um"] == pytest.approx(ref["approach_mm"] * 1e3, rel=0.05)
    if size_rel is not None:
        for key in ("length_mm", "width_mm"):
            if ref[key] >= MIN_ELEMENTS_MM:
                assert c[key] == pytest.approx(ref[key], rel=size_rel), key


def _model_marks(model):
    """The cases of one model share its compilation (about 40 s; the solves take 0.1 s):
    one xdist worker runs them (`--dist loadgroup` in pyproject.toml), each model on its
    own. The ellipticity scaling (the project's extension of the paper's KP) is checked in
    the `slow` suite."""
    marks = [pytest.mark.xdist_group(f"mbench-{model}")]
    return marks + [pytest.mark.slow] if model == "nh-ellip" else marks


def _left(case, model, marks=()):
    return pytest.param(case, model, marks=[*marks, *_model_marks(model)], id=f"{model}-{case}")


# Single tread patches: the left wheel except case 1 (y_ws = 0), where CONTACT's patch also
# covers a second undeformed-distance lobe (width 15.8 mm), which the paper's KP criterion
# g_und < eps delta excludes (the paper's §4.2 leaves such conformal contacts to future work).
# The paper's constant eps = 0.55 makes narrow tread patches (a/b ~ 2) too wide by
# sqrt(0.55 / eps_y) (formulas.md §3.4): 17.6 % at case 21; the ellipticity scaling meets
# the bar at every case.
WIDE_KP = pytest.mark.xfail(strict=True, reason="constant-eps KP width 1.176 of CONTACT's")
LEFT_CASES = [_left(case, m) for m in ("hertz", "nh-ellip") for case in range(2, 22)] + [
    _left(case, "nonhertz", [WIDE_KP] if case == 21 else []) for case in range(2, 22)
]
@pytest.mark.parametrize("case, model", LEFT_CASES)
def test_manchester_left_tread(mbench, case, model):
    """Left wheel, 10 kN: penetration within 5 % of CONTACT's exact approach; for the
    non-Hertzian patches, length and width within 15 %."""
    solve, refs = mbench
    c = _contact(solve(case, model), "left")
    assert c["zone"] == "tread"
    _check(c, refs["left"][case - 1], None if model == "hertz" else 0.15)


RIGHT_TREAD = [3, 4, 5, 6, 7, 8, 9, 10, 12, 13]


def _right(case, model, failing):
    marks = [pytest.mark.xfail(strict=True, reason=failing[case])] if case in failing else []
    return pytest.param(case, model, marks=[*marks, *_model_marks(model)], id=f"{model}-{case}")


# Measured widths outside 15 % (`scripts/mbench_static.py`): the paper's KP is too wide on
# the narrow patches, the ellipticity scaling too narrow on the teardrop patch of case 3
# (y_ws = 1 mm, a long tail towards the gauge side that its eps(y) parabola cuts off).
RIGHT_FAILING = {
    "nonhertz": {5: "width 1.16", 6: "width 1.17", 12: "width 1.32", 13: "width 1.21"},
    "nh-ellip": {3: "width 0.79 (teardrop patch)"},
}


@pytest.mark.parametrize("case, model", [_right(c, m, RIGHT_FAILING.get(m, {}))
                                         for m in ("hertz", "nonhertz", "nh-ellip")
                                         for c in RIGHT_TREAD])
def test_manchester_right_tread(mbench, case, model):
    """Right wheel, single tread patches (y_ws = 1-4.5, 5.5, 6 mm; `mbench_a22_right.ref_out`,
    beyond the left-wheel benchmark): penetration within 5 % of CONTACT's exact approach;
    non-Hertzian length and width within 15 %."""
    solve, refs = mbench
    c = _contact(solve(case, model), "right")
    assert c["zone"] == "tread"
    _check(c, refs["right"][case - 1], None if model == "hertz" else 0.15)


@pytest.mark.slow
@pytest.mark.xdist_group("mbench-nh-ellip")
@pytest.mark.parametrize("case", range(14, 22))
def test_manchester_right_flange_ellipticity(mbench, case):
    """Right wheel in flange contact (y_ws >= 6.5 mm): the ellipticity-scaled KP penetration
    within 5 % and length within 15 % of CONTACT's exact solution (the width, 4 elements,
    is not compared). The normal force here depends on the tangential model through the
    vertical balance at a 1.1 rad contact angle, which is not compared."""
    solve, refs = mbench
    c = _contact(solve(case, "nh-ellip"), "right")
    assert c["zone"] == "flange"
    _check(c, refs["right"][case - 1], 0.15)


@pytest.mark.slow
@pytest.mark.xdist_group("mbench-nh-ellip")
@pytest.mark.parametrize("record", ["left_case01", "left_case07", "left_case15",
                                    "right_case07", "right_case15", "right_y5"])
def test_ellipticity_scaling_against_contact_kpec(shared_dir, mbench, record):
    """The ellipticity-scaled KP against CONTACT's own KPEC (the same idea in CONTACT;
    `mbench_s1002_uic60_public.json` and, at y_ws = 5 mm, `mbench_a22_kpec.ref_out`):
    penetration within 5 %, extents within 15 %, at y_ws = 0 too, where both include the
    second lobe."""
    solve, refs = mbench
    if record == "right_y5":
        case, ref = 11, refs["kpec"][5.0]
    else:
        data = json.loads((shared_dir / "data" / "contact-reference"
                           / "mbench_s1002_uic60_public.json").read_text())
        rec = {r["id"]: r for r in data["records"]}[f"mbench_kpec_{record}"]
        pat = rec["outputs"]["patches"][0]
        case = rec["inputs"]["case"]
        ref = {"approach_mm": pat["penetration_mm"], "length_mm": pat["extent"]["length_x"],
               "width_mm": pat["extent"]["width_s"]}
    _check(_contact(solve(case, "nh-ellip"), record.split("_")[0]), ref, 0.15)


@pytest.mark.slow
def test_cli_json_output(tmp_path, capsys):
    plot = tmp_path / "patch.png"
    code = main(["static", "--wheel", "s1002", "--rail", "uic60", "--rail-cant", "0.025",
                 "--vertical-load", "10000", "--method", "nonhertz", "--ds", "2e-4",
                 "--dtheta-deg", "10", "--json", "--plot", str(plot)])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["wheelset"]["converged"]
    contacts = out["contacts"]
    assert {c["side"] for c in contacts} == {"left", "right"}
    for c in contacts:
        for key in ("zone", "position_m", "contact_angle_rad", "penetration_m", "normal_force_N",
                    "max_pressure_Pa", "xi", "eta", "phi_per_m", "fx_N", "fy_N", "mz_Nm"):
            assert key in c
        for key in ("length_m", "width_m", "a_m", "b_m", "y0_m", "g", "psi", "strips"):
            assert key in c["patch"]
        assert c["normal_force_N"] == pytest.approx(1e4, rel=0.02)
    assert plot.stat().st_size > 1000


def test_free_rolling_spins_about_the_yawed_axle():
    """The default angular velocity is V/r0 about the wheelset's own (yawed) axle, so a yaw
    angle gives the lateral creepage of a yawed wheel, |eta| = sin(yaw) (eq. 35), of
    opposite signs on the two wheels (yaw breaks the mirror symmetry); an angular velocity
    about the track's y axis instead would give eta of the order of yaw^2 only."""
    geometry = WheelsetGeometry.build(split_tread_flange(wheel_profile("s1002")), nominal_radius=0.46)
    track = tangent_track(rail_profile("uic60", 1 / 40))
    model = ContactModel(method="hertz")
    yaw = 4e-3
    r = static_contact(model, geometry, track, height=0.45979, yaw=yaw).result
    eta = np.asarray(r.eta)[:, 0]
    assert bool(np.all(np.asarray(r.in_contact)[:, 0]))
    assert abs(eta[0]) == pytest.approx(math.sin(yaw), rel=0.02)
    assert eta[1] == pytest.approx(-eta[0], rel=0.02)
    with pytest.raises(ValueError, match="axle_spin"):
        static_contact(model, geometry, track, height=0.45979, axle_spin=4.0,
                       angular_velocity=[0.0, 4.0, 0.0])


@pytest.mark.slow
@pytest.mark.parametrize("case", [7, 15])
def test_manchester_benchmark_kinematic_creepages(shared_dir, case):
    """Left wheel, 10 kN, CONTACT's pitch rate about the axle: our creepages at Q against
    CONTACT's at its reference point (module 1: rail relative to wheel, so negated on the
    left). Measured: eta within 1.1 %, xi within 5 %, phi within 5 %."""
    path = shared_dir / "data" / "contact-reference" / "mbench_s1002_uic60_public.json"
    rec = {r["id"]: r for r in json.loads(path.read_text())["records"]}[
        f"mbench_kpec_left_case{case:02d}"]
    inp, pat = rec["inputs"], rec["outputs"]["patches"][0]
    prof = shared_dir / "data" / "profiles"
    geometry = WheelsetGeometry.build(
        split_tread_flange(wheel_profile(prof / "MBench_S1002_v3.prw")), nominal_radius=0.46)
    g, nu = 82e9, 0.28
    model = ContactModel(method="hertz", material=Material(2 * g * (1 + nu), nu, g))
    sol = static_contact(model, geometry, tangent_track(rail_profile(prof / "MBench_UIC60_v3.prr")),
                         shift=-inp["y_ws_mm"] * 1e-3, yaw=-inp["yaw_ws_rad"], vertical_load=1e4,
                         axle_spin=-inp["vpitch_rad_per_s"])
    r = sol.result
    assert float(r.eta[0, 0]) == pytest.approx(-pat["eta"], rel=0.015)
    assert float(r.xi[0, 0]) == pytest.approx(-pat["xi"], rel=0.06)
    assert float(r.phi[0, 0]) == pytest.approx(-pat["phi_per_mm"] * 1e3, rel=0.06)


@pytest.mark.slow
@pytest.mark.parametrize("tangential, scaling, quadrature",
                         [(None, "constant", "polar"), ("polach", "ellipticity", "strips")])
def test_cli_json_names_the_tangential_model(capsys, tangential, scaling, quadrature):
    extra = [] if tangential is None else ["--tangential", tangential]
    code = main(["static", "--vertical-load", "10000", "--method", "nonhertz", "--ds", "3e-4",
                 "--dtheta-deg", "10", "--kp-scaling", scaling, "--kp-quadrature", quadrature,
                 "--json", *extra])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["wheelset"]["tangential"] == (tangential or "kbtnh")
    assert out["wheelset"]["kp_scaling"] == scaling
    assert out["wheelset"]["kp_quadrature"] == quadrature
    assert ("kbtnh_table" in out["wheelset"]) == (tangential is None)
    for c in out["contacts"]:
        assert c["kbtnh_clipped"] is False
        assert abs(c["fx_N"]) < 0.3 * c["normal_force_N"]
