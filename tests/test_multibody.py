"""Multibody dynamics against closed forms: free motion seen from a curved track, energy
conservation of the suspension, restitution of a wheelset drop, the penetration rate."""

import dataclasses

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail_jax as wr
from wheelrail_jax.multibody import (
    MotionState,
    VehicleParameters,
    body_motion,
    body_pose,
    build_vehicle,
    generalized_acceleration,
)
from wheelrail_jax.simulate import solve


@pytest.fixture(scope="module")
def geometry():
    return wr.WheelsetGeometry.build(wr.split_tread_flange(wr.s1002()), nominal_radius=0.43)


def test_free_body_seen_from_a_curve():
    """A body without forces moves on a straight line; in the coordinates of a circular
    curve (R = 200 m) its lateral offset is R - sqrt(R^2 + d^2) after a distance d, its
    arc length R atan(d / R) and its relative yaw -atan(d / R) (exact rigid-body
    kinematics in track coordinates, centrifugal and Coriolis terms included)."""
    radius, speed = 200.0, 20.0
    track = wr.curved_track(wr.uic60(), radius=radius, transition_in=10.0, curve_length=300.0,
                            tangent_before=5.0, tangent_after=5.0, spacing=0.5)
    s0 = 60.0
    mass, inertia = 1000.0, jnp.array([500.0, 300.0, 600.0])

    def rates(t, y, args):
        q, qd = y
        motion = body_motion(track, q, qd)
        return qd, generalized_acceleration(motion, mass, inertia, jnp.zeros(3), jnp.zeros(3))

    q0 = jnp.array([s0, 0.0, 0.5, 0.0, 0.0, 0.0])
    # Moving along the tangent without rotating: relative yaw rate -V/R.
    qd0 = jnp.array([speed, 0.0, 0.0, 0.0, -speed / radius, 0.0])
    ts = jnp.linspace(0.0, 2.0, 9)
    sol = diffrax.diffeqsolve(diffrax.ODETerm(rates), diffrax.Tsit5(), 0.0, 2.0, 1e-3, (q0, qd0),
                              stepsize_controller=diffrax.PIDController(rtol=1e-10, atol=1e-12),
                              saveat=diffrax.SaveAt(ts=ts))
    q = np.asarray(sol.ys[0])
    d = speed * np.asarray(ts)
    angle = np.arctan(d / radius)
    np.testing.assert_allclose(q[:, 1], radius - np.hypot(radius, d), atol=1e-8)
    np.testing.assert_allclose(q[:, 0], s0 + radius * angle, atol=1e-8)
    np.testing.assert_allclose(q[:, 4], -angle, atol=1e-10)
    np.testing.assert_allclose(q[:, 2], 0.5, atol=1e-10)


def test_kinematics_match_automatic_differentiation():
    """The analytic velocities, Jacobians and velocity terms of `body_motion` equal the
    derivatives of the pose (`body_pose`) by forward-mode differentiation, in a clothoid
    with superelevation and at large yaw, roll and pitch."""
    track = wr.curved_track(wr.uic60(), radius=-150.0, transition_in=40.0, curve_length=50.0,
                            cant=0.12, tangent_before=5.0, tangent_after=5.0, spacing=0.5)
    rng = np.random.default_rng(3)
    for s in (12.3, 45.0, 71.9):
        q = jnp.asarray(np.r_[s, 0.02 * rng.standard_normal(2) + [0.0, 0.4], 0.3 * rng.standard_normal(3)])
        qd = jnp.asarray(np.r_[15.0, rng.standard_normal(5)])
        m = body_motion(track, q, qd)
        position = lambda x: body_pose(track, x)[0]
        rotation = lambda x: body_pose(track, x)[1]
        np.testing.assert_allclose(m["jac_r"], jax.jacfwd(position)(q), atol=1e-9)
        rot, rot_dot = jax.jvp(rotation, (q,), (qd,))
        skew = np.asarray(rot_dot @ rot.T)
        np.testing.assert_allclose(m["angular_velocity"], [skew[2, 1], skew[0, 2], skew[1, 0]], atol=1e-9)
        velocity = lambda x: jax.jvp(position, (x,), (qd,))[1]
        np.testing.assert_allclose(m["bias_r"], jax.jvp(velocity, (q,), (qd,))[1], atol=1e-8)

        def omega(x, v):
            r, r_dot = jax.jvp(rotation, (x,), (v,))
            w = r_dot @ r.T
            return jnp.stack([w[2, 1], w[0, 2], w[1, 0]])

        np.testing.assert_allclose(m["jac_w"], jax.jacfwd(lambda v: omega(q, v))(qd), atol=1e-9)
        np.testing.assert_allclose(m["bias_w"], jax.jvp(lambda x: omega(x, qd), (q,), (qd,))[1], atol=1e-8)


def test_suspension_conserves_energy(geometry):
    """Bogie without dampers, gravity and contact: kinetic plus spring energy (preload
    included) is conserved from a random initial perturbation."""
    params = dataclasses.replace(VehicleParameters(), primary_damping_n_s_m=(0.0, 0.0, 0.0))
    assert params.primary_damping_n_s_m == (0.0, 0.0, 0.0)
    track = wr.tangent_track(wr.uic50(cant=0.05), length=100.0, s_start=-20.0)
    model = build_vehicle("bogie", params, geometry, track, None, wheelset_height=0.43, gravity=0.0)
    rng = np.random.default_rng(1)
    q = np.zeros((3, 6))
    q[:, 0] = np.asarray(model.offsets)
    q[:, 2] = np.asarray(model.heights)
    q[:, 1:] += 1e-3 * rng.standard_normal((3, 5))
    qd = 1e-2 * rng.standard_normal((3, 6))
    qd[:, 0] += 5.0
    qd[:2, 5] += 5.0 / 0.43
    y0 = MotionState(jnp.asarray(q), jnp.asarray(qd), jnp.zeros((2, 2, 2)))
    ts = jnp.linspace(0.0, 0.3, 7)
    sol = diffrax.diffeqsolve(diffrax.ODETerm(lambda t, y, m: m.rates(t, y)), diffrax.Tsit5(), 0.0, 0.3,
                              1e-4, y0, args=model, saveat=diffrax.SaveAt(ts=ts),
                              stepsize_controller=diffrax.PIDController(rtol=1e-10, atol=1e-12),
                              max_steps=100_000)
    energy = np.asarray(jax.vmap(model.energy)(sol.ys))
    # Energy exchanges between bodies: the springs did work.
    assert np.ptp(np.asarray(sol.ys.q[:, :, 1])) > 1e-4
    np.testing.assert_allclose(energy, energy[0], rtol=1e-8)


def _drop(model, e, speed, gap=1e-4, steps=600):
    """Vertical velocities and heights of a wheelset falling at `speed` [m/s] onto the
    rails from `gap` [m] above its zero-load height (no friction, no gravity)."""
    model = eqx.tree_at(lambda m: m.contact.restitution, model, jnp.asarray(e))
    q = np.zeros((1, 6))
    q[0, 2] = float(model.heights[0]) + gap
    qd = np.zeros((1, 6))
    qd[0, 0] = 10.0
    qd[0, 2] = -speed
    qd[0, 5] = 10.0 / 0.43
    y0 = MotionState(jnp.asarray(q), jnp.asarray(qd), jnp.zeros((1, 2, 2)))
    ts = jnp.linspace(0.0, 0.018, steps)
    ys, result = _solve(model, y0, ts)
    assert result == diffrax.RESULTS.successful
    return np.asarray(ys.qd[:, 0, 2]), np.asarray(ys.q[:, 0, 2])


_solve = eqx.filter_jit(lambda m, y, ts: solve(m, y, ts, rtol=1e-9, atol=1e-11))


@pytest.mark.slow  # two minutes of compilation; the laws' restitution is in test_restitution.py
def test_drop_restitution(geometry):
    """A frictionless wheelset falling onto the rails without gravity, so that the impact
    is isolated: with e = 1 it leaves with the impact velocity (no energy lost); with the
    calibrated damping law with e times it (the law's restitution definition, both
    contacts acting together)."""
    track = wr.tangent_track(wr.uic50(cant=0.05), length=60.0, s_start=-10.0)
    contact = wr.ContactModel(method="hertz", friction=1e-9, damping_law="calibrated", restitution=1.0)
    rigid = wr.rigid_contact(geometry, track, jnp.asarray(0.0), jnp.asarray(0.0))
    model = build_vehicle("wheelset", VehicleParameters(), geometry, track, contact,
                          wheelset_height=float(rigid.z), gravity=0.0)
    v_impact = np.sqrt(2 * 9.81 * 3e-4)  # a 0.3 mm fall
    nominal = float(rigid.z)  # contact begins and ends at the zero-load height
    for e in (1.0, 0.75):
        zd, z = _drop(model, e, v_impact)
        first = np.argmax(z < nominal)
        assert first > 0 and np.all(zd[:first] == pytest.approx(-v_impact, rel=1e-9))
        last = first + np.argmax(z[first:] > nominal)
        assert last > first, "the wheelset did not leave the rails"
        weight = (nominal - z[last - 1]) / (z[last] - z[last - 1])
        leaving = zd[last - 1] + weight * (zd[last] - zd[last - 1])
        np.testing.assert_allclose(leaving / v_impact, e, rtol=1e-2)
        assert np.all(zd[last:] == pytest.approx(leaving, rel=1e-2))  # free flight after


def test_penetration_rate_is_the_search_derivative(geometry):
    """The penetration rate used for damping equals the time derivative of the searched
    penetration (forward-mode derivative of `find_contacts`) along the motion."""
    track = wr.tangent_track(wr.uic50(cant=0.05))
    x0 = jnp.array([0.0, 5e-4, 0.4297 - 5e-5, 0.0, 2e-3, 0.3])
    xdot = jnp.array([10.0, 0.05, -0.02, 0.01, -0.02, 10.0 / 0.43])

    def penetration(x):
        st = wr.WheelsetState(x=x[0], y=x[1], z=x[2], roll=x[3], yaw=x[4], spin=x[5])
        return wr.find_contacts(geometry, track, st).penetration

    d, d_dot = jax.jvp(penetration, (x0,), (xdot,))
    st = wr.WheelsetState(x=x0[0], y=x0[1], z=x0[2], roll=x0[3], yaw=x0[4], spin=x0[5])
    # angular velocity in track axes: yaw rate about z, roll rate about the yawed x axis,
    # spin about the yawed and rolled axle
    rot_z = wr.wheelset_rotation(0.0, x0[4])
    omega = xdot[4] * jnp.array([0.0, 0.0, 1.0]) + xdot[3] * rot_z[:, 0] + xdot[5] * wr.wheelset_rotation(x0[3], x0[4])[:, 1]
    res = wr.evaluate_contacts(wr.ContactModel(), geometry, track, st, xdot[:3], omega,
                               damping=wr.DampingState.zeros((2, 2)))
    active = np.asarray(res.in_contact)
    assert active[:, 0].all()  # both treads
    np.testing.assert_allclose(np.asarray(res.penetration_rate)[active], np.asarray(d_dot)[active], rtol=1e-6,
                               atol=1e-9)
