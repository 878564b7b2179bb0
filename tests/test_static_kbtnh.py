"""The paper's non-Hertzian method with the KBTNH (KP normal + SDEC + KBTNH tangential) in
the contact pipeline: default table, SDEC wiring (psi sign, b_pos on the gauge side),
left/right symmetry, Kalker's linear theory at small creepage, saturation at large
creepage, and CONTACT's Manchester benchmark (KPEC normal + exact tangential).

References are independent of the table: Kalker's linear theory (`kalker_linear`), FASTSIM
strip-wise on the pipeline's own KP patch, Coulomb's bound mu N and CONTACT's forces.
Tolerances come from the accuracy measured in tables/README.md (16 x 16 solver grid: about
1 % of mu N median, 3-4 % p95; interpolation of the same size).
"""

import json
import math

import numpy as np
import pytest

import wheelrail_jax  # noqa: F401  (x64)
from wheelrail_jax.cli import main
from wheelrail_jax.contact import ContactModel, default_kbtnh_table, static_contact
from wheelrail_jax.geometry import WheelsetGeometry
from wheelrail_jax.materials import Material
from wheelrail_jax.profiles._library import rail_profile, wheel_profile
from wheelrail_jax.profiles._split import split_tread_flange
from wheelrail_jax.tangential import (
    fastsim_flexibilities,
    fastsim_strips,
    kalker_linear,
    kbtnh_forces,
)
from wheelrail_jax.track import tangent_track

MAT = Material()  # 208 GPa, 0.3, 80 GPa: the table's material
MU = 0.3


# One worker runs the module: each module fixture compiles its static solve once.
pytestmark = pytest.mark.xdist_group("static-kbtnh")


def test_nonhertz_defaults_to_kbtnh_with_the_shipped_table():
    model = ContactModel(method="nonhertz")
    assert model.tangential == "kbtnh"
    assert model.kbtnh_table is default_kbtnh_table()  # cached, loaded once
    assert ContactModel(method="hertz").tangential == "polach"
    assert ContactModel(method="hertz").kbtnh_table is None
    assert ContactModel(method="nonhertz", tangential="polach").kbtnh_table is None
    with pytest.raises(ValueError, match="tangential"):
        ContactModel(method="nonhertz", tangential="fastsim")


def test_missing_table_is_a_clear_error(tmp_path, monkeypatch, capsys):
    missing = tmp_path / "none.npz"
    monkeypatch.setenv("WHEELRAIL_KBTNH_TABLE", str(missing))
    with pytest.raises(OSError, match="not found"):
        ContactModel(method="nonhertz")
    ContactModel(method="nonhertz", tangential="polach")  # needs no table
    monkeypatch.delenv("WHEELRAIL_KBTNH_TABLE")
    assert main(["static", "--vertical-load", "1e4", "--kbtnh-table", str(missing)]) == 2
    assert "not found" in capsys.readouterr().err
    assert main(["static", "--vertical-load", "1e4", "--tangential", "polach",
                 "--kbtnh-table", str(missing)]) == 2
    assert "--tangential kbtnh" in capsys.readouterr().err


# --- (a) small creepage: Kalker's linear theory on the SDEC ellipse (psi = 0) ---------------

@pytest.mark.parametrize("g", [0.35, 1.0, 1.5, 4.0])
def test_small_creepage_matches_kalker_linear(g):
    """psi = 0 (the SDEC is an ellipse, Q its centre), normalised creepage v = 0.05 (inside
    the table's first v interval [0, 0.1], where the interpolation is linear in v).

    Expected deviation: at the node v = 0.1 the exact |F| is already |F|/(mu N) ~ 0.16-0.2,
    where the exact creep curve lies a few % below its tangent, plus the 16 x 16 grid's
    discretisation error of the creep coefficients (a few %). Measured: -1.3 ... -5.1 %
    (16 x 16 table), -0.9 ... -6.8 % (24 x 24), largest at g = 4 (largest |F| at the node).
    Tolerance 8 % of the linear force, i.e. below 0.016 mu N, inside the README's median
    1 % / p95 3 % of mu N."""
    table = default_kbtnh_table()
    n = 1e4
    c = 5e-3
    a, b = c * math.sqrt(g), c / math.sqrt(g)
    pmax = 3 * n / (2 * math.pi * a * b)
    k = MAT.shear_modulus / (MU * pmax)  # xi_n = k xi
    v = 0.05
    for xi_n, eta_n in ((v, 0.0), (0.0, v), (-v, 0.0), (0.0, -v)):
        xi, eta = xi_n / k, eta_n / k
        fx, fy, _, clipped = kbtnh_forces(table, a, b, b, n, xi, eta, 0.0, MU, MAT)
        rx, ry, _ = kalker_linear(a, b, xi, eta, 0.0, MAT.shear_modulus, MAT.poisson_ratio)
        assert not bool(clipped)
        ref, got, other = (rx, fx, fy) if xi_n else (ry, fy, fx)
        assert abs(float(ref)) > 0.05 * MU * n
        assert float(got) == pytest.approx(float(ref), rel=0.08)
        assert abs(float(other)) < 1e-3 * MU * n


# --- (b) large creepage: saturation at mu N ----------------------------------------------

@pytest.mark.parametrize("g, psi", [(0.2, 0.0), (1.0, 0.4), (3.0, -0.6), (8.0, 0.8)])
def test_large_creepage_saturates_at_mu_n(g, psi):
    """v = 3.5 (deep in full sliding at every g, inside the table), no spin: |F| within 2 %
    of mu N and F opposite to the creepage (Coulomb), on the table's alpha nodes (every
    30 deg, all four quadrants through the symmetries) and between them, where the lookup
    keeps the interpolated magnitude of (f_x, f_y) instead of cutting the chord of the
    saturated circle (which would drop |f| to cos(15 deg) = 0.966 midway)."""
    table = default_kbtnh_table()
    n, c = 2e4, 4e-3
    a, b = c * math.sqrt(g), c / math.sqrt(g)
    b_neg, b_pos = b * (1 - psi), b * (1 + psi)
    k = MAT.shear_modulus / (MU * 3 * n / (2 * math.pi * a * b))
    for deg in (0.0, 30.0, 90.0, 150.0, 210.0, 270.0, 300.0, 50.0, 105.0, 200.0, 345.0):
        alpha = math.radians(deg)
        xi, eta = 3.5 * math.cos(alpha) / k, 3.5 * math.sin(alpha) / k
        fx, fy, _, clipped = kbtnh_forces(table, a, b_neg, b_pos, n, xi, eta, 0.0, MU, MAT)
        assert not bool(clipped)
        f = math.hypot(float(fx), float(fy))
        assert f == pytest.approx(MU * n, rel=0.02), deg
        cos = -(float(fx) * xi + float(fy) * eta) / (f * math.hypot(xi, eta))
        assert cos > 0.999


# --- SDEC wiring in the pipeline ----------------------------------------------------------

@pytest.fixture(scope="module")
def centred():
    """Centred S1002 wheelset on UIC60 1:40 at a prescribed height, braking slightly (xi > 0)
    with the kinematic spin of the contact angle; default non-Hertzian model (KBTNH)."""
    geometry = WheelsetGeometry.build(split_tread_flange(wheel_profile("s1002")),
                                      nominal_radius=0.46)
    track = tangent_track(rail_profile("uic60", 1 / 40))
    model = ContactModel(method="nonhertz", ds=3e-4, dtheta=math.radians(10.0))
    sol = static_contact(model, geometry, track, height=0.45979, speed=2.0,
                         axle_spin=0.9995 * 2.0 / 0.46)
    return model, sol.result


def test_left_and_right_wheels_give_identical_forces(centred):
    """Both wheels of a centred wheelset see the same (mirror) problem: creepages, SDEC
    and fx, fy, mz agree in their contact frames; physical lateral forces are opposite."""
    _, r = centred
    assert bool(np.all(np.asarray(r.in_contact)[:, 0]))
    for name in ("normal_force", "a", "b", "psi", "xi", "eta", "phi", "fx", "fy", "mz"):
        v = np.asarray(getattr(r, name))[:, 0]
        assert v[0] == pytest.approx(v[1], rel=1e-9, abs=1e-12), name
    n = float(r.normal_force[0, 0])
    assert float(r.xi[0, 0]) > 0 and float(r.fx[0, 0]) < -0.05 * MU * n  # braking wheel
    assert abs(float(r.phi[0, 0])) > 1e-3 and abs(float(r.fy[0, 0])) > 1e-3 * MU * n
    assert abs(float(r.mz[0, 0])) > 0
    assert not bool(np.any(np.asarray(r.kbtnh_clipped)))
    force = np.asarray(r.force)[:, 0]
    assert force[0, 1] == pytest.approx(-force[1, 1], rel=1e-9, abs=1e-9)
    assert force[0, 0] == pytest.approx(force[1, 0], rel=1e-9)


def test_psi_sign_matches_fastsim_on_the_kp_patch(centred):
    """The sign of psi is what couples pure spin to Fx on an asymmetric patch (w_x = -phi y):
    the KBTNH on the pipeline's SDEC (b_pos = b (1 + psi) on the gauge side, as wired in
    `evaluate_contacts`) must agree with FASTSIM strip-wise on the KP patch itself (y from
    Q towards the gauge side). FASTSIM and the exact theory differ by tens of %, so the
    check is on the sign and a band 0.7-1.4 (measured 0.94); psi flipped fails it."""
    model, r = centred
    p = r.patch
    side = 0
    y = np.asarray(p.y)[side, 0]
    x_half = np.where(np.asarray(p.inside)[side, 0], np.asarray(p.x_lead)[side, 0], 0.0)
    n = float(r.normal_force[side, 0])
    a, b, psi = (float(np.asarray(v)[side, 0]) for v in (r.a, r.b, r.psi))
    assert abs(psi) > 0.2  # asymmetric enough to matter
    # SDEC-like pressure on each strip: semi-elliptic in x, peak proportional to x_L.
    p_strip = x_half * n / (0.5 * math.pi * float(np.sum(x_half**2)) * p.ds)
    flex = fastsim_flexibilities(a, b, model.material)
    rho_over_mu = MAT.shear_modulus * math.sqrt(a * b) / (3 * n / (2 * math.pi * a * b)) / MU
    phi = 0.25 / rho_over_mu  # chi = 0.25, a table node
    fx_fs, _, _ = fastsim_strips(y, x_half, p.ds, p_strip, 0.0, 0.0, phi, MU, flex)
    fx_kb, _, _, _ = kbtnh_forces(model.kbtnh_table, a, b * (1 - psi), b * (1 + psi), n,
                                  0.0, 0.0, phi, MU, model.material)
    fx_flip, _, _, _ = kbtnh_forces(model.kbtnh_table, a, b * (1 + psi), b * (1 - psi), n,
                                    0.0, 0.0, phi, MU, model.material)
    assert abs(float(fx_fs)) > 0.01 * MU * n
    ratio = float(fx_kb) / float(fx_fs)
    print(f"pure spin chi = 0.25, psi = {psi:.3f}: Fx KBTNH {float(fx_kb):.1f} N, FASTSIM "
          f"{float(fx_fs):.1f} N, psi flipped {float(fx_flip):.1f} N")
    assert 0.7 < ratio < 1.4  # measured 0.94
    assert float(fx_flip) / float(fx_fs) < 0


# --- (c) Manchester benchmark against CONTACT's KPEC + exact tangential -------------------

def _contact_records(shared_dir):
    path = shared_dir / "data" / "contact-reference" / "mbench_s1002_uic60_public.json"
    if not path.is_file():
        pytest.skip("mbench_s1002_uic60_public.json not available")
    return {r["id"]: r for r in json.loads(path.read_text())["records"]}


@pytest.fixture(scope="module")
def mbench_kbtnh(shared_dir):
    """Left wheel of cases 7 (y_ws = 3 mm) and 15 (7 mm), single tread patches. The wheelset
    is placed at CONTACT's roll and at the height that gives CONTACT's normal force on the
    left wheel (secant on N^(2/3), linear in the approach), with CONTACT's creepages
    prescribed (moved from its reference point to our contact point Q: xi_Q = xi - phi ds)."""
    records = _contact_records(shared_dir)
    prof = shared_dir / "data" / "profiles"
    geometry = WheelsetGeometry.build(
        split_tread_flange(wheel_profile(prof / "MBench_S1002_v3.prw")), nominal_radius=0.46)
    track = tangent_track(rail_profile(prof / "MBench_UIC60_v3.prr"))
    g, nu = 82e9, 0.28
    model = ContactModel(method="nonhertz", material=Material(2 * g * (1 + nu), nu, g))
    from wheelrail_jax.rigid import planar_contact_height

    out = {}
    for case in (7, 15):
        rec = records[f"mbench_kpec_left_case{case:02d}"]
        inp, pat = rec["inputs"], rec["outputs"]["patches"][0]
        shift, yaw, roll = -inp["y_ws_mm"] * 1e-3, -inp["yaw_ws_rad"], inp["roll_ws_rad"]
        # CONTACT (module 1): rail = body 1, creepages of the rail relative to the wheel, s
        # towards the track centre on the left; ours: wheel relative to rail, y_c likewise.
        xi, eta, phi = -pat["xi"], -pat["eta"], -pat["phi_per_mm"] * 1e3
        target = pat["Fn_N"]
        z0 = planar_contact_height(geometry, track, shift)[0]  # unyawed: a start only

        def solve(z, creep):
            return static_contact(model, geometry, track, shift=shift, yaw=yaw, height=z,
                                  roll=roll, creepage_override=creep).result

        def left_force(z):
            return float(solve(z, (xi, eta, phi)).normal_force[0, 0])

        # CONTACT's roll and yaw differ from the planar start: step down into contact, then secant.
        z = z0
        while left_force(z) < 0.3 * target:
            z -= 2e-5
            assert z > z0 - 5e-4, "no contact on the left wheel"
        zs = [z, z - 1e-5]
        ns = [left_force(v) for v in zs]
        for _ in range(8):
            r23 = [max(v, 1.0) ** (2 / 3) for v in ns]
            z_new = zs[-1] + (target ** (2 / 3) - r23[-1]) * (zs[-1] - zs[-2]) / (r23[-1] - r23[-2])
            zs.append(z_new)
            ns.append(float(solve(z_new, (xi, eta, phi)).normal_force[0, 0]))
            if abs(ns[-1] - target) < 1e-3 * target:
                break
        res = solve(zs[-1], (xi, eta, phi))
        # s of our Q relative to CONTACT's reference point (left: s ~ -y of our track frame)
        ds = (-float(res.contacts.q_point[0, 0, 1]) * 1e3 - pat["y_track_mm"]) * 1e-3
        res = solve(zs[-1], (xi - phi * ds, eta, phi))
        out[case] = (res, pat)
    return out


@pytest.mark.parametrize("case", [7, 15])
def test_manchester_benchmark_forces_against_contact_kpec(mbench_kbtnh, case):
    """Fx, Fy on the rail (CONTACT's signs: -ours on the left wheel) within 3.5 % of mu N,
    and the force direction within 1 deg. Both cases are in full sliding in CONTACT
    (n_adhesion = 0): |F| = mu N along the slip direction. Measured (16 x 16 and 24 x 24
    tables): the direction agrees to about 0.1 deg; |F| is 2.3-2.7 % below mu N, the chord
    of the table's alpha interpolation (creepage directions -81 and -40 deg lie between the
    30-deg nodes; see `test_large_creepage_saturates_at_mu_n`), whose largest deficit,
    1 - cos(15 deg) = 3.4 %, sets the bound."""
    res, pat = mbench_kbtnh[case]
    n = float(res.normal_force[0, 0])
    assert n == pytest.approx(pat["Fn_N"], rel=2e-3)
    assert bool(res.in_contact[0, 0]) and not bool(res.in_contact[0, 1])
    fx_rail, fy_rail = -float(res.fx[0, 0]), -float(res.fy[0, 0])
    scale = MU * pat["Fn_N"]
    dev = (abs(fx_rail - pat["Fx_N"]) / scale, abs(fy_rail - pat["Fy_N"]) / scale)
    print(f"case {case}: ours Fx {fx_rail:.1f} Fy {fy_rail:.1f} N, CONTACT {pat['Fx_N']:.1f} "
          f"{pat['Fy_N']:.1f} N; |dFx|/(mu N) {dev[0]:.4f}, |dFy|/(mu N) {dev[1]:.4f}; "
          f"g {float(res.g[0, 0]):.3f} psi {float(res.psi[0, 0]):.3f}")
    assert max(dev) < 0.035
    turn = math.atan2(fy_rail, fx_rail) - math.atan2(pat["Fy_N"], pat["Fx_N"])
    assert abs(math.degrees(turn)) < 1.0
