"""Contact search (eq. 18): CONTACT's Manchester benchmark, symmetry, convergence,
implicit gradients, batching."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _mbench import parse_ref_out

from wheelrail_jax.detection import find_contacts
from wheelrail_jax.geometry import WheelsetGeometry, WheelsetState, profile_values
from wheelrail_jax.profiles import s1002, split_tread_flange, uic60
from wheelrail_jax.track import tangent_track

R0 = 0.46


PAD = 512  # every search in this file runs at this batch size: one compilation


def _padded(geometry, track, state):
    """`find_contacts` on the state batch padded to PAD states (compile once)."""
    shape = state.batch_shape
    n = int(np.prod(shape))
    assert n <= PAD
    flat = {}
    for name in ("x", "y", "z", "roll", "yaw", "spin"):
        v = np.broadcast_to(np.asarray(getattr(state, name), dtype=float), shape).reshape(-1)
        fill = R0 + 0.01 if name == "z" else 0.0
        flat[name] = np.concatenate([v, np.full(PAD - n, fill)])
    out = find_contacts(geometry, track, WheelsetState(**flat))
    return jax.tree_util.tree_map(lambda v: v[:n].reshape(shape + v.shape[1:]), out)


@pytest.fixture(scope="module")
def setup():
    tread, flange = split_tread_flange(s1002())
    geometry = WheelsetGeometry.build((tread, flange), nominal_radius=R0, profile_distance=1.5)
    track = tangent_track(uic60(cant=1 / 40), gauge=1.435, gauge_depth=0.014)
    return geometry, track, lambda g, t, s: _padded(g, t, s)


def _mbench_state(cases):
    """CONTACT (y right, z down, yaw about z down) -> track frame of conventions.md."""
    y = np.array([c["y_ws"] for c in cases]) * 1e-3
    z = np.array([c["z_ws"] for c in cases]) * 1e-3
    roll = np.array([c["roll"] for c in cases])
    yaw = np.array([c["yaw"] for c in cases])
    return WheelsetState(x=0.0, y=-y, z=R0 - z, roll=roll, yaw=-yaw)


def _near_jump(cases, i):
    """Cases next to a jump of the contact point: the reference rail position differs by
    more than 3 mm from a neighbouring case, and y_ws = 0 (where the mirrored wheel's jump
    between 0 and -0.5 mm lies)."""
    ycp = [c["ycp_r"] for c in cases]
    if cases[i]["y_ws"] == 0.0:
        return True
    return any(abs(ycp[i] - ycp[j]) > 3.0 for j in (i - 1, i + 1) if 0 <= j < len(cases))


@pytest.mark.parametrize("side", ["left", "right"])
def test_manchester_benchmark_contact_points(setup, shared_dir, side):
    """CONTACT A-2.2 (S1002 on UIC60 1:40, with the benchmark's yaw, roll and CONTACT's
    loaded z_ws): the eq. 18 point of the most penetrating zone against CONTACT's contact
    reference points, within 0.5 mm and 0.5 deg away from contact jumps."""
    geometry, track, find = setup
    cases = parse_ref_out(shared_dir / f"data/contact-examples/mbench_a22_{side}.ref_out")
    assert len(cases) == 21
    contacts = find(geometry, track, _mbench_state(cases))
    k_side = 0 if side == "left" else 1
    mirror = -1.0 if side == "left" else 1.0  # CONTACT mirrors the left profile coordinates
    worst = dict(rail=0.0, wheel=0.0, angle=0.0)
    for i, case in enumerate(cases):
        pen = np.asarray(contacts.penetration[i, k_side])
        zone = int(np.argmax(pen))
        assert bool(contacts.in_contact[i, k_side, zone])
        assert 0.01e-3 < pen[zone] < 0.05e-3  # CONTACT's approach is 0.016 ... 0.036 mm
        # Flange zone from 6.5 mm on the right wheel (CONTACT: delta ~ -1.16 rad).
        assert zone == (1 if side == "right" and case["y_ws"] >= 6.5 else 0)
        rail_y = float(contacts.rail_y[i, k_side, zone]) * 1e3
        wheel_y = float(contacts.wheel_y[i, k_side, zone]) * 1e3
        # CONTACT's DELTCP(TR) = contact_angle on the left, -contact_angle on the right.
        angle = float(contacts.contact_angle[i, k_side, zone]) * (1.0 if side == "left" else -1.0)
        d_rail = abs(rail_y - mirror * case["ycp_r"])
        d_wheel = abs(wheel_y - mirror * case["ycp_w"])
        d_angle = abs(np.degrees(angle - case["deltcp"]))
        # Longitudinal position of the contact under yaw.
        assert abs(float(contacts.q_point[i, k_side, zone, 0]) * 1e3 - case["xcp_tr"]) < 0.1
        if _near_jump(cases, i):
            continue
        assert d_rail < 0.5, (case["y_ws"], rail_y, case["ycp_r"])
        assert d_wheel < 0.5, (case["y_ws"], wheel_y, case["ycp_w"])
        assert d_angle < 0.5, (case["y_ws"], angle, case["deltcp"])
        worst = dict(rail=max(worst["rail"], d_rail), wheel=max(worst["wheel"], d_wheel),
                     angle=max(worst["angle"], d_angle))
    print(f"\n{side}: worst |d y_r| {worst['rail']:.3f} mm, |d y_w| {worst['wheel']:.3f} mm, "
          f"|d delta| {worst['angle']:.3f} deg (away from jumps)")


def test_mirror_symmetry(setup):
    """Mirroring the state (y, roll, yaw -> -y, -roll, -yaw) swaps the wheels exactly."""
    geometry, track, find = setup
    y = jnp.array([0.0021, -0.0047, 0.0068])
    roll = jnp.array([-2e-4, 6e-4, -5e-3])
    yaw = jnp.array([3e-3, -7e-3, 9e-3])
    z = R0 - jnp.array([0.10e-3, -0.20e-3, 3.8e-3])
    a = find(geometry, track, WheelsetState(y=y, z=z, roll=roll, yaw=yaw))
    b = find(geometry, track, WheelsetState(y=-y, z=z, roll=-roll, yaw=-yaw))
    swap = lambda v: v[:, ::-1]  # noqa: E731
    for name in ("penetration", "wheel_y", "rail_y", "contact_angle", "rolling_radius", "wheel_angle"):
        np.testing.assert_allclose(getattr(a, name), swap(getattr(b, name)), atol=1e-10, err_msg=name)
    np.testing.assert_array_equal(a.in_contact, swap(b.in_contact))
    # Positions mirror in y.
    qa, qb = np.asarray(a.q_point), np.asarray(swap(b.q_point))
    np.testing.assert_allclose(qa * [1, -1, 1], qb, atol=1e-10)
    # Contact frames: x_c and n_c mirror in y, y_c too (it points to the gauge side on both).
    fa, fb = np.asarray(a.frame), np.asarray(swap(b.frame))
    np.testing.assert_allclose(fa * np.array([1, -1, 1])[:, None], fb, atol=1e-9)


# Approximate zero-load height z_ws [mm] and roll [mrad] of S1002 on UIC60 1:40 against the
# shift towards the right rail, 0 : 0.5 : 10 mm (formulas.md §8.4); used only to place the
# wheelset near its rails.
_ZERO_LOAD_Z_MM = [0.1821, 0.1750, 0.1617, 0.1466, 0.1297, 0.1110, 0.0904, 0.0678, 0.0429, 0.0152,
                   -0.0317, -0.1242, -0.2375, -2.9819, -4.6220, -5.5905, -6.3325, -6.9467, -7.4762,
                   -7.9431, -8.3622]
_ZERO_LOAD_ROLL_MRAD = [0.0, -0.0242, -0.0541, -0.0847, -0.1163, -0.1491, -0.1837, -0.2204, -0.2596,
                        -0.3020, -0.3697, -0.4968, -0.6513, -4.2596, -6.4142, -7.6880, -8.6651,
                        -9.4754, -10.1754, -10.7941, -11.3509]


def test_converges_over_shift_and_yaw(setup):
    """Every zone on both sides converges for shifts in +-10 mm and yaw in +-10 mrad, at
    heights around zero load (from 0.2 mm clearance to 0.05 mm overlap)."""
    geometry, track, find = setup
    shift = np.linspace(-0.010, 0.010, 41)
    yaw = np.linspace(-0.010, 0.010, 5)
    s, p = np.meshgrid(shift, yaw, indexing="ij")
    table_y = np.arange(21) * 0.5e-3
    z0 = R0 - 1e-3 * np.interp(np.abs(s), table_y, _ZERO_LOAD_Z_MM)
    roll = np.sign(s) * 1e-3 * np.abs(np.interp(np.abs(s), table_y, _ZERO_LOAD_ROLL_MRAD))
    for dz in (-0.2e-3, 0.05e-3):
        c = find(geometry, track, WheelsetState(y=s, z=z0 - dz, roll=roll, yaw=p))
        assert c.converged.shape == (41, 5, 2, 2)
        bad = np.argwhere(~np.asarray(c.converged))
        assert bad.size == 0, [(s[i, j], p[i, j], k, zone) for i, j, k, zone in bad[:10]]
        assert np.all(np.isfinite(np.asarray(c.penetration)))
        assert float(jnp.max(c.residual)) < 2e-9


def test_penetration_gradient_matches_finite_differences(setup):
    """d(penetration)/d(x, y, z, roll, yaw) by implicit differentiation (forward mode, one
    jvp per state and direction) against central differences, for a tread and a flange
    contact."""
    geometry, track, find = setup
    cases = [
        (np.array([0.01, 0.002, R0 - 0.15e-3, -1e-4, 2e-3]), 0, 0),
        (np.array([0.0, -0.0070, R0 + 4.6e-3, -6.4e-3, 5e-3]), 1, 1),
    ]
    names = ("x", "y", "z", "roll", "yaw")
    steps = np.array([1e-5, 1e-7, 1e-7, 1e-6, 1e-6])
    base = np.array([q for q, _, _ in cases for _ in range(5)])  # (10, 5)
    tangent = np.tile(np.eye(5), (2, 1))

    def flat_pen(q):
        padded = jnp.concatenate([q, jnp.tile(jnp.array([0.0, 0.0, R0 + 0.01, 0.0, 0.0]), (PAD - 10, 1))])
        state = WheelsetState(**{k: padded[:, i] for i, k in enumerate(names)})
        return find_contacts(geometry, track, state).penetration[:10]

    _, dpen = jax.jvp(flat_pen, (jnp.asarray(base),), (jnp.asarray(tangent),))
    plus = find(geometry, track, WheelsetState(**{k: (base + tangent * steps[None, :] * 1)[:, i] for i, k in enumerate(names)}))
    minus = find(geometry, track, WheelsetState(**{k: (base - tangent * steps[None, :])[:, i] for i, k in enumerate(names)}))
    h = np.tile(steps, 2)
    for row in range(10):
        _, side, zone = cases[row // 5]
        fd = (float(plus.penetration[row, side, zone]) - float(minus.penetration[row, side, zone])) / (2 * h[row])
        ad = float(dpen[row, side, zone])
        assert abs(ad - fd) < 1e-5 * abs(fd) + 1e-7, (names[row % 5], cases[row // 5][1:], ad, fd)
    # d delta / dz = -cos(contact angle) for a vertical move.
    c = find(geometry, track, WheelsetState(**{k: base[[0, 5], i] for i, k in enumerate(names)}))
    for j, (_, side, zone) in enumerate(cases):
        np.testing.assert_allclose(float(dpen[5 * j + 2, side, zone]),
                                   -float(c.frame[j, side, zone, 2, 2]), rtol=1e-6)


def test_batch_shapes_and_vmap(setup):
    geometry, track, find = setup
    state = WheelsetState(y=jnp.zeros((3, 4)), z=R0 - 1e-4, yaw=jnp.linspace(-1e-3, 1e-3, 4))
    shapes = jax.eval_shape(lambda s: find_contacts(geometry, track, s), state)
    assert shapes.penetration.shape == (3, 4, 2, 2)
    assert shapes.frame.shape == (3, 4, 2, 2, 3, 3)
    assert shapes.wheel_axes.shape == (3, 4, 2, 2, 3, 2)
    assert shapes.in_contact.dtype == jnp.bool_
    # Batched states give the same as one at a time.
    c = find(geometry, track, state)
    single = find(geometry, track, WheelsetState(y=0.0, z=R0 - 1e-4, yaw=float(state.yaw[2])))
    np.testing.assert_allclose(c.penetration[1, 2], single.penetration, atol=1e-15)
    # vmap over wheelsets (array leaves of the geometry): shapes, and the effect of r0.
    radii = jnp.array([0.46, 0.4601])
    vmapped = jax.vmap(lambda r: find_contacts(eqx.tree_at(lambda g: g.nominal_radius, geometry, r),
                                               track, WheelsetState(z=R0 - 1e-4)))
    assert jax.eval_shape(vmapped, radii).penetration.shape == (2, 2, 2)
    big = eqx.tree_at(lambda g: g.nominal_radius, geometry, jnp.asarray(0.4601))
    a = find(geometry, track, WheelsetState(z=R0 - 1e-4))
    b = find(big, track, WheelsetState(z=R0 - 1e-4))
    np.testing.assert_allclose(b.penetration[:, 0] - a.penetration[:, 0], 1e-4, rtol=0.01)


def test_lifted_wheelset_has_no_contact(setup):
    geometry, track, find = setup
    c = find(geometry, track, WheelsetState(z=R0 + 0.005))
    assert not bool(jnp.any(c.in_contact))
    assert np.all(np.isfinite(np.asarray(c.penetration)))
    # Tread clearance: 5 mm plus the 0.18 mm gap at the nominal height (zero-load
    # z_ws = 0.1821 mm, CONTACT), divided by cos(contact angle) ~ 1.
    np.testing.assert_allclose(c.penetration[:, 0], -(0.005 + 0.0001821), atol=2e-6)


def test_frames_and_profile_axes(setup):
    """The contact frame is orthonormal with y_c towards the gauge side and n_c up; the
    profile axes reproduce the contact points."""
    geometry, track, find = setup
    c = find(geometry, track, WheelsetState(y=0.003, z=R0 - 1e-4, roll=2e-4, yaw=4e-3))
    frame = np.asarray(c.frame)
    eye = np.einsum("...ji,...jk->...ik", frame, frame)
    np.testing.assert_allclose(eye, np.broadcast_to(np.eye(3), eye.shape), atol=1e-12)
    assert np.all(frame[..., 2, 2] > 0.3)  # n_c up
    assert np.all(frame[0, :, 1, 1] < 0) and np.all(frame[1, :, 1, 1] > 0)  # y_c to the centre
    # Wheel point 1 mm beside Q through the wheel axes, compared with the wheel profile.
    for side in range(2):
        zone = geometry.wheel_zones[0]
        y = float(c.wheel_y[side, 0])
        dz = float(zone.z(y + 1e-3) - zone.z(y))
        p = np.asarray(c.q_point[side, 0]) + np.asarray(c.wheel_axes[side, 0]) @ [1e-3, dz]
        # That point is 1 mm further to the field side along the axle.
        axle_dir = np.asarray(c.wheel_axes[side, 0])[:, 0]
        assert abs(np.dot(p - np.asarray(c.q_point[side, 0]), axle_dir) - 1e-3) < 1e-12
    # Contact angle and curvatures of a rail crown contact: A ~ rail crown curvature / 2.
    assert np.all(np.asarray(c.rolling_radius_q[:, 0]) > 0.45)


def test_profile_values_match_profile_methods():
    wheel = s1002()
    y = jnp.linspace(wheel.y_min - 0.002, wheel.y_max + 0.002, 301)
    z, dz, d2z = profile_values(wheel, y)
    np.testing.assert_allclose(z, wheel.z(y), atol=1e-13)
    np.testing.assert_allclose(dz, wheel.dz(y), atol=1e-10)
    np.testing.assert_allclose(d2z, wheel.d2z(y), atol=1e-6)


def test_bad_inputs():
    with pytest.raises(ValueError):
        WheelsetState(yaw=0.5)
    with pytest.raises(ValueError):
        WheelsetState(z=np.nan)
    wheel = s1002()
    with pytest.raises(ValueError):
        WheelsetGeometry.build(wheel, nominal_radius=460.0)
    with pytest.raises(ValueError):
        WheelsetGeometry.build(uic60(), nominal_radius=0.46)


WARM_PAD = 64  # the warm-start tests run at this batch size


def _warm_states(n, seed):
    """Random states over +-10 mm, +-10 mrad yaw, from 0.2 mm clearance to 0.05 mm overlap
    around the zero-load height."""
    rng = np.random.default_rng(seed)
    y = rng.uniform(-0.010, 0.010, n)
    table_y = np.arange(21) * 0.5e-3
    z0 = R0 - 1e-3 * np.interp(np.abs(y), table_y, _ZERO_LOAD_Z_MM)
    roll = np.sign(y) * 1e-3 * np.abs(np.interp(np.abs(y), table_y, _ZERO_LOAD_ROLL_MRAD))
    return dict(y=y, z=z0 - rng.uniform(-0.2e-3, 0.05e-3, n), roll=roll,
                yaw=rng.uniform(-0.010, 0.010, n), x=rng.uniform(0.0, 5.0, n))


def test_warm_start_agrees_with_full_search(setup):
    """Warm-started from the solution of a nearby state (0.1 mm, 0.2 mrad, 5 um away), the
    search gives the full search's contact points to 1e-9 m wherever both converge to the
    same point of the zone, without falling back."""
    geometry, track, _ = setup
    q = _warm_states(WARM_PAD, seed=3)
    near = dict(q, y=q["y"] - 1e-4, yaw=q["yaw"] + 2e-4, z=q["z"] + 5e-6)
    previous = find_contacts(geometry, track, WheelsetState(**near))
    target = WheelsetState(**q)
    full = find_contacts(geometry, track, target)
    warm = find_contacts(geometry, track, target, guess=previous.unknowns)
    assert bool(jnp.all(warm.warm_start)) and not bool(jnp.any(full.warm_start))
    assert bool(jnp.all(warm.converged)) and bool(jnp.all(full.converged))
    # A zone can hold two stationary points of nearly equal gap (the contact point is about
    # to jump): the warm start follows the one it came from. Those are excluded here and
    # must be rare.
    same = np.abs(np.asarray(warm.wheel_y - full.wheel_y)) < 1e-3
    assert same.mean() > 0.95, same.mean()
    for name in ("penetration", "wheel_y", "rail_y", "rail_s"):
        diff = np.abs(np.asarray(getattr(warm, name) - getattr(full, name)))[same]
        assert diff.max() < 1e-9, (name, diff.max())
    diff = np.abs(np.asarray(warm.q_point - full.q_point))[same]
    assert diff.max() < 1e-9
    np.testing.assert_allclose(np.asarray(warm.wheel_angle)[same],
                               np.asarray(full.wheel_angle)[same], atol=1e-9 / R0)


def test_poor_guess_falls_back(setup):
    """A guess that does not lead to this state's solution (the tread's point given for
    the flange zone; a guess 20 mm off) makes the call fall back to the full search, with
    the full search's result; a non-finite guess too."""
    geometry, track, _ = setup
    q = _warm_states(WARM_PAD, seed=4)
    state = WheelsetState(**q)
    full = find_contacts(geometry, track, state)
    good = np.asarray(full.unknowns)
    swapped = good.copy()
    swapped[..., 1, :] = good[..., 0, :]
    shifted = good.copy()
    shifted[0, 1, 0, 1] += 0.02  # one slot, y_w 20 mm off
    broken = good.copy()
    broken[5, 0, 1, 2] = np.nan
    for guess in (swapped, shifted, broken):
        out = find_contacts(geometry, track, state, guess=guess)
        assert not bool(jnp.any(out.warm_start))
        assert bool(jnp.all(out.converged))
        np.testing.assert_allclose(out.penetration, full.penetration, atol=1e-12)
        np.testing.assert_allclose(out.unknowns, full.unknowns, atol=1e-12)
    # The exact solution as its own guess is accepted.
    assert bool(jnp.all(find_contacts(geometry, track, state, guess=good).warm_start))


def test_contact_point_gradients_in_reverse_mode(setup):
    """Reverse mode through the implicit derivative of the contact point itself (the
    penetration is stationary in the unknowns, these are not): d(y_w, A)/d(y, z, yaw) of a
    tread contact by `jax.grad` against central differences."""
    geometry, track, _ = setup
    names = ("y", "z", "yaw")
    base = jnp.array([0.002, R0 - 0.15e-3, 2e-3])
    steps = np.array([1e-7, 1e-7, 1e-6])

    def point(q):
        c = find_contacts(geometry, track, WheelsetState(**dict(zip(names, q))))
        return jnp.stack([c.wheel_y[0, 0], c.A[0, 0]])

    jac = np.stack([np.asarray(jax.grad(lambda q, k=k: point(q)[k])(base)) for k in range(2)])
    for j, h in enumerate(steps):
        e = jnp.zeros(3).at[j].set(h)
        fd = (np.asarray(point(base + e)) - np.asarray(point(base - e))) / (2 * h)
        np.testing.assert_allclose(jac[:, j], fd, rtol=1e-4, atol=1e-9 * np.abs(fd).max())


@pytest.mark.slow  # three minutes of compilation (jvp and grad of the warm path)
def test_warm_start_gradients_match_finite_differences(setup):
    """Implicit derivatives through the warm-started path: forward (jvp, the simulation's
    penetration rate) and reverse mode (grad) of the tread and flange penetrations against
    central differences of the full search."""
    geometry, track, _ = setup
    q0 = np.array([0.01, -0.0070, R0 + 4.6e-3, -6.4e-3, 5e-3])  # flange contact on the right
    q1 = np.array([0.01, 0.002, R0 - 0.15e-3, -1e-4, 2e-3])  # tread contact
    names = ("x", "y", "z", "roll", "yaw")
    base = jnp.asarray(np.stack([q0, q1]))
    guess = find_contacts(geometry, track, WheelsetState(**{k: base[:, i] + 1e-6 for i, k in enumerate(names)})).unknowns

    def pen(q):
        c = find_contacts(geometry, track, WheelsetState(**{k: q[:, i] for i, k in enumerate(names)}),
                          guess=guess)
        return jnp.stack([c.penetration[0, 1, 1], c.penetration[1, 0, 0]]), c.warm_start

    value, warm = pen(base)
    assert bool(jnp.all(warm))
    steps = np.array([1e-5, 1e-7, 1e-7, 1e-6, 1e-6])
    direction = np.array([0.3, 1.0, -0.7, 0.2, 0.5])
    tangent = jnp.asarray(np.stack([direction * steps, direction * steps]))
    _, dpen = jax.jvp(lambda q: pen(q)[0], (base,), (tangent,))
    grad = jax.grad(lambda q: jnp.sum(pen(q)[0] * jnp.array([1.0, 2.0])))(base)

    def cold(q):
        c = find_contacts(geometry, track, WheelsetState(**{k: q[:, i] for i, k in enumerate(names)}))
        return np.array([c.penetration[0, 1, 1], c.penetration[1, 0, 0]])

    fd = (cold(base + tangent) - cold(base - tangent)) / 2.0
    np.testing.assert_allclose(np.asarray(dpen), fd, rtol=1e-5, atol=1e-13)
    np.testing.assert_allclose(np.sum(np.asarray(grad) * np.asarray(tangent), axis=1),
                               fd * np.array([1.0, 2.0]), rtol=1e-5, atol=1e-13)
    np.testing.assert_allclose(value, cold(base), atol=1e-12)


@pytest.mark.slow  # two more compiled searches
def test_s_hint_gives_the_same_contacts(setup):
    """With an arc-length hint near the wheelset (no search over the database) the
    solution is the same; a hint of the wrong shape is refused."""
    geometry, track, _ = setup
    q = _warm_states(8, seed=5)
    state = WheelsetState(**q)
    full = find_contacts(geometry, track, state)
    hinted = find_contacts(geometry, track, state, s_hint=q["x"] + 0.3)
    np.testing.assert_allclose(hinted.unknowns, full.unknowns, atol=1e-12)
    with pytest.raises(ValueError):
        find_contacts(geometry, track, state, s_hint=np.zeros(3))
    with pytest.raises(ValueError):
        find_contacts(geometry, track, state, guess=np.zeros((8, 2, 4)))
