"""Rail database (Tab. 1): placement by gauge, interpolation, curves, cant, irregularities."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from wheelrail_jax.profiles import uic60
from wheelrail_jax.track import curved_track, rail_origin_offset, tangent_track


@pytest.fixture(scope="module")
def rail():
    return uic60(cant=1 / 40)


def test_rail_placement_matches_contact(rail):
    """CONTACT places the Manchester UIC60 1:40 rails at y = +-760.5326 mm for gauge 1435
    mm measured 14 mm below the top (mbench ref_out / contact-reference README)."""
    offset = rail_origin_offset(rail, gauge=1.435, gauge_depth=0.014)
    assert abs(offset - 0.7605326) < 10e-6
    track = tangent_track(rail)
    r, t, n, b = track.rail_frame(jnp.array([0.0, 3.3]), 0)
    np.testing.assert_allclose(r[:, 1], offset, atol=1e-15)
    np.testing.assert_allclose(r[:, 0], [0.0, 3.3], atol=1e-12)
    np.testing.assert_allclose(n, [[0, -1, 0]] * 2, atol=1e-15)  # left rail: gauge side is -y
    np.testing.assert_allclose(b, [[0, 0, 1]] * 2, atol=1e-15)
    r, _, n, _ = track.rail_frame(1.0, 1)
    np.testing.assert_allclose(r, [1.0, -offset, 0.0], atol=1e-12)
    np.testing.assert_allclose(n, [0, 1, 0], atol=1e-15)
    ey, ez = track.profile_axes(1.0, 1)
    np.testing.assert_allclose(ey, [0, -1, 0], atol=1e-15)  # right rail's field side is -y
    np.testing.assert_allclose(ez, [0, 0, -1], atol=1e-15)


def test_hermite_interpolation_of_irregularities(rail):
    """Nodes are reproduced exactly; between them a smooth irregularity (a 20 m sine) is
    followed to 2e-7 m and its slope to 0.5 % (nodal slopes by central differences); the
    interpolant is C1 at nodes."""
    s_nodes = np.arange(201) * 0.5
    k = 2 * np.pi / 20.0
    lat = np.stack([np.zeros(201), 1e-3 * np.sin(k * s_nodes)])
    track = tangent_track(rail, length=100.0, spacing=0.5, s_start=0.0, lateral_irregularity=lat)
    s = jnp.array([10.0, 10.25, 10.4, 37.1])
    r, *_ = jax.jit(lambda tr, s: tr.rail_frame(s, 1))(track, s)
    expected = -track.rail_offset + 1e-3 * np.sin(k * np.asarray(s))
    np.testing.assert_allclose(r[:, 1], expected, atol=2e-7)
    np.testing.assert_allclose(r[0, 1], -track.rail_offset + lat[1, 20], atol=1e-15)
    g = jax.grad(lambda s: track.rail_frame(s, 1)[0][1])(10.25)
    np.testing.assert_allclose(g, 1e-3 * k * np.cos(k * 10.25), rtol=5e-3)
    y = lambda s: track.rail_frame(s, 1)[0][1]
    left, right = jax.grad(y)(10.5 - 1e-9), jax.grad(y)(10.5 + 1e-9)
    np.testing.assert_allclose(left, right, rtol=1e-6)


def test_vertical_irregularity_moves_rail(rail):
    vert = np.zeros(201)
    vert[100] = 2e-3
    track = tangent_track(rail, length=100.0, spacing=0.5, s_start=0.0, vertical_irregularity=vert)
    r, *_ = track.rail_frame(jnp.array([50.0, 50.25, 60.0]), 0)
    np.testing.assert_allclose(r[[0, 2], 2], [2e-3, 0.0], atol=1e-15)
    assert 0.0 < float(r[1, 2]) < 2e-3


def test_arc_between_nodes(rail):
    """Between grid nodes the rails of a circular arc stay on their circles (chords of a
    linear interpolation would be 0.1 mm inside on R = 300 m at 0.5 m spacing)."""
    radius = 300.0
    curve = curved_track(rail, radius=radius, transition_in=0.0, curve_length=100.0,
                         tangent_before=5.0, tangent_after=5.0, spacing=0.5)

    def circle(p):  # centre and radius of the circle through three points (x, y)
        (ax, ay), (bx, by), (cx, cy) = p
        d = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
        ux = ((ax**2 + ay**2) * (by - cy) + (bx**2 + by**2) * (cy - ay) + (cx**2 + cy**2) * (ay - by)) / d
        uy = ((ax**2 + ay**2) * (cx - bx) + (bx**2 + by**2) * (ax - cx) + (cx**2 + cy**2) * (bx - ax)) / d
        return np.array([ux, uy]), np.hypot(ax - ux, ay - uy)

    for side in (0, 1):
        for s0 in (20.0, 50.0, 80.5):
            nodes, *_ = curve.rail_frame(jnp.array([s0 - 0.5, s0, s0 + 0.5]), side)
            centre, rad = circle(np.asarray(nodes)[:, :2])
            np.testing.assert_allclose(rad, radius - (1.0 if side == 0 else -1.0) * float(curve.rail_offset), rtol=1e-3)
            mid, *_ = curve.rail_frame(jnp.array([s0 - 0.25, s0 + 0.25]), side)
            np.testing.assert_allclose(np.hypot(*(np.asarray(mid)[:, :2] - centre).T), rad, atol=1e-8)
    origin, rot = curve.reference_frame(50.0)
    np.testing.assert_allclose(np.asarray(rot.T @ rot), np.eye(3), atol=1e-12)


def test_curve_geometry(rail):
    """Circular arc of radius R: constant distance from its centre; clothoid curvature
    linear in s; cant height difference in the circular part; continuity of heading."""
    radius, l1, lc, cant = 400.0, 60.0, 80.0, 0.12
    track = curved_track(rail, radius=radius, transition_in=l1, curve_length=lc, cant=cant, spacing=0.25)
    s = np.asarray(track.s_start) + np.asarray(track.spacing) * np.arange(track.num_nodes)
    centre_line = 0.5 * (np.asarray(track.position[0]) + np.asarray(track.position[1]))
    heading = np.unwrap(np.arctan2(np.asarray(track.tangent[0, :, 1]), np.asarray(track.tangent[0, :, 0])))
    kappa = np.gradient(heading, s)
    arc = (s > l1 + 1) & (s < l1 + lc - 1)
    np.testing.assert_allclose(kappa[arc], 1 / radius, rtol=1e-6)
    ramp = (s > 1) & (s < l1 - 1)
    np.testing.assert_allclose(kappa[ramp], s[ramp] / (l1 * radius), rtol=1e-5)
    # Points of the arc lie on a circle of radius R (centre from three points).
    p = centre_line[arc][:, :2]
    a, b, c = p[0], p[len(p) // 2], p[-1]
    mat = 2 * np.array([b - a, c - a])
    rhs = np.array([b @ b - a @ a, c @ c - a @ a])
    centre = np.linalg.solve(mat, rhs)
    np.testing.assert_allclose(np.linalg.norm(p - centre, axis=1), radius, rtol=1e-9)
    # Left curve: the right (outer) rail is raised; height difference over the rail
    # distance 2a is cant * 2a / cant_base.
    dz = np.asarray(track.position[1, :, 2] - track.position[0, :, 2])
    np.testing.assert_allclose(dz[arc], cant * 2 * float(track.rail_offset) / 1.5, rtol=1e-9)
    # Frames stay orthonormal and the track-plane normal tilts to the curve centre (+y side).
    b_vec = np.asarray(track.binormal[0])
    np.testing.assert_allclose(np.linalg.norm(b_vec, axis=1), 1.0, atol=1e-12)
    assert np.all(np.einsum("ij,ij->i", b_vec, np.asarray(track.tangent[0])) < 1e-12)
    # Right curve mirrors it.
    right = curved_track(rail, radius=-radius, transition_in=l1, curve_length=lc, cant=cant, spacing=0.25)
    np.testing.assert_allclose(np.asarray(right.position[1, :, 1]), -np.asarray(track.position[0, :, 1]), atol=1e-9)


def test_bad_inputs(rail):
    with pytest.raises(ValueError):
        tangent_track(rail, gauge=1435.0)
    with pytest.raises(ValueError):
        tangent_track(rail, rail_offset=760.5)
    with pytest.raises(ValueError):
        tangent_track(rail, length=-1.0)
    with pytest.raises(ValueError):
        tangent_track(rail, length=10.0, spacing=0.5, lateral_irregularity=np.zeros(5))
    with pytest.raises(ValueError):
        tangent_track(rail, length=10.0, spacing=0.5, vertical_irregularity=np.full(21, 5.0))
    with pytest.raises(ValueError):
        curved_track(rail, radius=10.0, transition_in=10.0, curve_length=10.0)
    with pytest.raises(ValueError):
        curved_track(rail, radius=300.0, transition_in=10.0, curve_length=10.0, cant=150.0)


def test_contact_search_on_a_curve_matches_tangent_track(rail):
    """A wheelset centred on the circular arc of a 1000 m curve (no cant), yawed to the
    track heading, sees the same contact geometry as on tangent track."""
    from wheelrail_jax.detection import find_contacts
    from wheelrail_jax.geometry import WheelsetGeometry, WheelsetState
    from wheelrail_jax.profiles import s1002, split_tread_flange

    geometry = WheelsetGeometry.build(split_tread_flange(s1002()), nominal_radius=0.46, profile_distance=1.5)
    curve = curved_track(rail, radius=1000.0, transition_in=30.0, curve_length=50.0)
    s = 55.0
    r_left, t_left, _, _ = curve.rail_frame(s, 0)
    r_right, _, _, _ = curve.rail_frame(s, 1)
    centre = 0.5 * (np.asarray(r_left) + np.asarray(r_right))
    heading = float(np.arctan2(t_left[1], t_left[0]))
    assert heading > 0.039  # well into the curve (0.015 + 0.025 rad)
    state = WheelsetState(x=[centre[0], 0.0], y=[centre[1], 0.0], z=0.46 - 1e-4, yaw=[heading, 0.0])
    on_curve = find_contacts(geometry, curve, state)
    on_tangent = find_contacts(geometry, tangent_track(rail), state)
    assert bool(np.all(on_curve.converged[0]))
    np.testing.assert_allclose(on_curve.penetration[0], on_tangent.penetration[1], atol=1e-9)
    np.testing.assert_allclose(on_curve.rail_y[0], on_tangent.rail_y[1], atol=1e-7)
    np.testing.assert_allclose(on_curve.rail_s[0, :, 0], s, atol=1e-6)
