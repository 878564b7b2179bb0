"""Rigid contact geometry and equivalent conicity: S1002 on UIC60 1:40 against CONTACT."""

import json

import jax.numpy as jnp
import numpy as np
import pytest
from _mbench import parse_ref_out

from wheelrail_jax.detection import find_contacts
from wheelrail_jax.geometry import WheelsetGeometry, WheelsetState
from wheelrail_jax.profiles import s1002, split_tread_flange, uic50, uic60
from wheelrail_jax.rigid import (
    equivalent_conicity,
    planar_contact_height,
    plot_contact_geometry,
    rigid_contact,
)
from wheelrail_jax.track import tangent_track

R0 = 0.46
SHIFTS = np.round(np.arange(-20, 21) * 0.5e-3, 12)  # -10 ... 10 mm


@pytest.fixture(scope="module")
def setup():
    tread, flange = split_tread_flange(s1002())
    geometry = WheelsetGeometry.build((tread, flange), nominal_radius=R0, profile_distance=1.5)
    track = tangent_track(uic60(cant=1 / 40))
    return geometry, track


@pytest.fixture(scope="module")
def rigid(setup):
    return rigid_contact(*setup, SHIFTS)


def test_rigid_geometry_against_reference_rows(rigid, shared_dir):
    """Zero-load rows of mbench_s1002_uic60_public.json (CONTACT's profiles and rail
    placement; y_ws towards the right rail = -shift)."""
    data = json.loads((shared_dir / "data/contact-reference/mbench_s1002_uic60_public.json").read_text())
    assert rigid.converged.all()
    for row in data["rigid_geometry"]:
        i = int(np.argmin(np.abs(SHIFTS + row["y_ws_mm"] * 1e-3)))
        assert abs(float(rigid.z[i]) - (R0 - row["z_ws_mm"] * 1e-3)) < 3e-6
        assert abs(float(rigid.roll[i]) - row["roll_ws_rad"]) < 5e-6
        for k, side in enumerate(("left", "right")):
            ref = row[side]
            assert abs(float(rigid.rail_y[i, k]) * 1e3 - ref["y_r_profile"]) < 0.05
            assert abs(float(rigid.wheel_y[i, k]) * 1e3 - ref["y_w_profile"]) < 0.05
            assert abs(float(rigid.rolling_radius[i, k]) * 1e3 - ref["rolling_radius_mm"]) < 0.005
            sign = 1.0 if side == "left" else -1.0
            assert abs(sign * float(rigid.contact_angle[i, k]) - ref["contact_angle_tr_rad"]) < 1e-3
        assert abs(-float(rigid.delta_r[i]) * 1e3 - row["delta_r_mm"]) < 0.01


def test_planar_height_matches_the_contact_search(setup, rigid):
    """The cross-section construction on the host (`planar_contact_height`, no contact
    equations) against `rigid_contact` (eq. 18 solved for both wheels) at zero yaw, on
    tread and flange contacts: height and roll within 1 nm and 1 nrad."""
    for k in range(0, len(SHIFTS), 4):
        z, roll = planar_contact_height(*setup, float(SHIFTS[k]))
        assert z == pytest.approx(float(rigid.z[k]), abs=1e-9), SHIFTS[k]
        assert roll == pytest.approx(float(rigid.roll[k]), abs=1e-9), SHIFTS[k]
    assert set(np.asarray(rigid.zone)[::4].ravel()) == {0, 1}  # both zones were checked


def test_rigid_geometry_features(rigid):
    """README of the reference data: delta_r 0.55 mm at 0.5 mm, 3.70 at 5.0, 16.9 at 6.5;
    jumps between 0 and 0.5 mm, 4.5 and 5.0 mm, 6.0 and 6.5 mm (flange, 1.18 rad);
    mirror symmetry in the shift."""
    y_ws = -SHIFTS * 1e3
    dr = -np.asarray(rigid.delta_r) * 1e3  # r_right - r_left
    for y, expected in ((0.5, 0.55), (5.0, 3.70), (6.5, 16.9)):
        assert abs(dr[np.argmin(np.abs(y_ws - y))] - expected) < 0.01 + 0.003 * expected  # README rounding
    np.testing.assert_allclose(np.asarray(rigid.delta_r), -np.asarray(rigid.delta_r)[::-1], atol=1e-9)
    right = np.asarray(rigid.rail_y[:, 1]) * 1e3
    idx = {y: int(np.argmin(np.abs(y_ws - y))) for y in (0.0, 0.5, 4.5, 5.0, 6.0, 6.5)}
    assert right[idx[0.0]] - right[idx[0.5]] > 10.0
    assert right[idx[4.5]] - right[idx[5.0]] > 10.0
    assert abs(float(rigid.contact_angle[idx[6.5], 1]) - 1.18) < 0.01
    assert int(rigid.zone[idx[6.5], 1]) == 1 and int(rigid.zone[idx[6.0], 1]) == 0


def test_zero_load_height_against_contact(setup, shared_dir):
    """CONTACT's zero-load start value of z_ws per case (the benchmark's roll and yaw):
    the height at which the wheel's largest penetration is zero, to 3 um."""
    geometry, track = setup
    worst = 0.0
    for k, side in enumerate(("left", "right")):
        cases = parse_ref_out(shared_dir / f"data/contact-examples/mbench_a22_{side}.ref_out")
        y = -np.array([c["y_ws"] for c in cases]) * 1e-3
        roll = np.array([c["roll"] for c in cases])
        yaw = -np.array([c["yaw"] for c in cases])
        z = np.full(len(cases), R0 - 0.0002)
        for _ in range(4):
            c = find_contacts(geometry, track, WheelsetState(y=y, z=z, roll=roll, yaw=yaw))
            pen = np.asarray(c.penetration[:, k])
            zone = np.argmax(pen, axis=1)
            n_z = np.asarray(c.frame[np.arange(len(cases)), k, zone, 2, 2])
            z = z + pen[np.arange(len(cases)), zone] / n_z
        ref = np.array([R0 - c["z_ws_rigid"] * 1e-3 for c in cases])
        worst = max(worst, float(np.max(np.abs(z - ref))))
        np.testing.assert_allclose(z, ref, atol=3e-6)
    print(f"\nworst zero-load z_ws deviation from CONTACT: {worst * 1e6:.2f} um")


def test_conicity_linear_and_cubic():
    y = np.linspace(-0.012, 0.012, 481)
    amplitude = np.array([0.001, 0.003, 0.006])
    for method in ("klingel", "harmonic"):
        got = equivalent_conicity(y, 2 * 0.2 * y, amplitude, nominal_radius=0.46, method=method)
        np.testing.assert_allclose(got, 0.2, rtol=1e-6)
    # delta_r = 2 (g y + c y^3): harmonic balance gives g + 3/4 c y_hat^2 exactly; the
    # Klingel wavelength of this Duffing oscillator agrees to first order in c.
    g, c = 0.1, 300.0
    dr = 2 * (g * y + c * y**3)
    harmonic = equivalent_conicity(y, dr, amplitude, nominal_radius=0.46, method="harmonic")
    np.testing.assert_allclose(harmonic, g + 0.75 * c * amplitude**2, rtol=1e-4)
    klingel = equivalent_conicity(y, dr, amplitude[:1], nominal_radius=0.46)
    np.testing.assert_allclose(klingel, g + 0.75 * c * amplitude[:1] ** 2, rtol=2e-3)


def test_conicity_against_direct_integration(rigid):
    """EN 15302 principle: the wavelength of the nonlinear kinematic oscillation,
    integrated step by step (scipy), gives the same conicity as the quadrature."""
    from scipy.integrate import solve_ivp

    shift = np.asarray(rigid.shift)
    dr = np.asarray(rigid.delta_r)
    e, r0 = 0.75, R0
    for amp in (0.002, 0.004):
        gamma = float(equivalent_conicity(shift, dr, amp, nominal_radius=r0, half_contact_distance=e))

        def rhs(_, q):
            return [q[1], -np.interp(q[0], shift, dr) / (2 * e * r0)]

        def crossing(_, q):
            return q[0]

        crossing.direction = 1.0
        sol = solve_ivp(rhs, (0, 500.0), [-amp, 0.0], events=crossing, rtol=1e-10, atol=1e-13, max_step=0.5)
        events = sol.t_events[0]
        wavelength = events[1] - events[0]
        expected = e * r0 * (2 * np.pi / wavelength) ** 2
        np.testing.assert_allclose(gamma, expected, rtol=2e-3)
        assert 0.05 < gamma < 0.5


def test_conicity_bad_inputs():
    y = np.linspace(-0.01, 0.01, 21)
    with pytest.raises(ValueError):
        equivalent_conicity(y, 0.2 * y, 0.02, nominal_radius=0.46)
    with pytest.raises(ValueError):
        equivalent_conicity(y[::-1], 0.2 * y, 0.002, nominal_radius=0.46)
    with pytest.raises(ValueError):
        equivalent_conicity(y, 0.2 * y, 0.002, nominal_radius=0.46, method="fft")
    with pytest.raises(ValueError):
        rigid_contact(None, None, jnp.array([0.1]))


def test_plot(rigid, tmp_path):
    fig = plot_contact_geometry(rigid)
    fig.savefig(tmp_path / "rigid.png")
    assert (tmp_path / "rigid.png").stat().st_size > 1000


def test_centred_height_matches_contact_start_value():
    """The host-side zero-load height of the centred wheelset (S1002 r0 = 0.46 m on UIC60
    1:40) against CONTACT's start value z_ws = r0 - 0.1821 mm (formulas.md §8.4) and
    against the contact search (zero penetration there)."""
    from wheelrail_jax import WheelsetGeometry, WheelsetState, find_contacts, s1002, split_tread_flange
    from wheelrail_jax import tangent_track, uic60
    from wheelrail_jax.rigid import centred_height

    geometry = WheelsetGeometry.build(split_tread_flange(s1002()), nominal_radius=0.46)
    track = tangent_track(uic60(cant=1 / 40))
    z = centred_height(geometry, track)
    assert abs(z - (0.46 - 0.1821e-3)) < 1.5e-6
    tread = find_contacts(geometry, track, WheelsetState(z=z)).penetration[:, 0]
    np.testing.assert_allclose(np.asarray(tread), 0.0, atol=2e-8)


@pytest.mark.slow
def test_convex_tread_keeps_the_tread_contact_continuous_up_to_flange_contact():
    """S1002 on UIC50 1:20. A tread that keeps the throat flatter than 13.5 mm (the default
    split) has a second gap minimum in the throat: as the wheelset shifts towards the
    flange the tread contact jumps from u = +6.4 mm to the throat (u < -15 mm) before the
    flange touches. The strictly convex tread of Fig. 9a (radius 2 m: the throat replaced
    by a straight line) has one minimum, and the contact moves by less than 1.5 mm per
    0.25 mm of shift up to the flange contact (6.25-6.5 mm)."""
    track = tangent_track(uic50(cant=0.05), gauge=1.435)
    shifts = jnp.arange(0.0, 6.26e-3, 0.25e-3)
    steps = {}
    for radius in (0.0135, 2.0):
        geometry = WheelsetGeometry.build(split_tread_flange(s1002(), conformal_radius=radius),
                                          nominal_radius=0.43, profile_distance=1.5)
        u = np.asarray(rigid_contact(geometry, track, shifts).contacts.wheel_y[:, 0, 0])
        steps[radius] = np.abs(np.diff(u))
    assert steps[0.0135].max() > 0.015
    assert steps[2.0].max() < 1.5e-3
