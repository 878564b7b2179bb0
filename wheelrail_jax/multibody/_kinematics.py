"""Rigid bodies in track-following coordinates.

Every body has six coordinates relative to the track frame at its own arc length
(`RailDatabase.reference_frame`),

    q = (s, y, z, roll, yaw, pitch),

with global position and orientation

    r = c(s) + T(s) [0, y, z],      A = T(s) R_z(yaw) R_x(roll) R_y(pitch),

`c(s)` the centreline, `T(s) = R_z(heading) R_x(bank)` the track frame (tangent, left in
the superelevated track plane, up). `y` is the lateral displacement in the track plane (+
left), `z` the height above it, roll, yaw and pitch are relative to the track; for a
wheelset the pitch is its spin angle about the axle. The order yaw-roll-pitch is that of
`geometry.wheelset_rotation`. These coordinates stay small wherever the track goes (a curve
turns the heading by a radian or more), so the integrator's tolerances act on
millimetres, and no small-angle assumption is made anywhere: the equations of motion below
are exact rigid-body dynamics for these coordinates.

**Kinematics.** With the track frame's rotation per unit arc length in its own axes,
`k = (bank', heading' sin(bank), heading' cos(bank))` (`T' = T [k]x`), and `p = (0, y, z)`,

    v = sdot c' + T (sdot k x p + pdot),
    omega = T (sdot k + w_b),  w_b = yawdot e_z + rolldot a1 + pitchdot a2,

`a1 = R_z(yaw) e_x`, `a2 = R_z(yaw) R_x(roll) e_y`. Differentiating once more gives the
accelerations `J_r qddot + c_r` and `J_w qddot + c_w` with the velocity terms

    c_r = sdot^2 c'' + T [sdot k x (sdot k x p + pdot) + sdot^2 k' x p + sdot k x pdot],
    c_w = T [sdot k x w_b + sdot^2 k' + rolldot a1_dot + pitchdot a2_dot],

all written out below from the centreline's interpolants and their first two derivatives
(`RailDatabase.centreline`), without automatic differentiation (it made the right-hand
side 10x slower to run and to compile).

**Equations of motion.** With the Jacobians `v = J_r(q) qdot`, `omega = J_w(q) qdot`
(global velocity and angular velocity) and their velocity terms `c_r`, `c_w`, the virtual
work of the Newton-Euler equations gives

    M(q) qddot = J_r^T (F - m c_r) + J_w^T (tau - I_g c_w - omega x I_g omega),
    M = m J_r^T J_r + J_w^T I_g J_w,   I_g = A I_body A^T,

with the applied force F and moment tau (about the centre of mass, global axes).
`tests/test_multibody.py` checks the kinematics against a body moving on a straight line
seen from a curve, and the energy balance of the suspension.
"""

from __future__ import annotations

import jax.numpy as jnp

from ..track import track_rotation

__all__ = ["body_pose", "body_motion", "generalized_acceleration", "euler_zxy"]


def _rotation_zxy(yaw, roll, pitch):
    cz, sz = jnp.cos(yaw), jnp.sin(yaw)
    cx, sx = jnp.cos(roll), jnp.sin(roll)
    cy, sy = jnp.cos(pitch), jnp.sin(pitch)
    rz = jnp.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    rx = jnp.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    ry = jnp.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    return rz @ rx @ ry


def body_pose(track, q):
    """Global position (3,) [m] and rotation (3, 3) of a body with track coordinates
    `q = (s, y, z, roll, yaw, pitch)` (6,)."""
    origin, frame = track.reference_frame(q[0])
    position = origin + frame @ jnp.stack([jnp.zeros_like(q[1]), q[1], q[2]])
    return position, frame @ _rotation_zxy(q[4], q[3], q[5])


def body_motion(track, q, qd):
    """Pose and motion of a body (module docstring).

    **Returns** a dict: `position` (3,), `rotation` (3, 3), `velocity` (3,) [m/s],
    `angular_velocity` (3,) [rad/s] (global axes), `jac_r`, `jac_w` (3, 6) (velocity and
    angular velocity per unit coordinate rate), `bias_r`, `bias_w` (3,) (the velocity
    terms c_r, c_w)."""
    c, c_s, c_ss, (h, h_s, h_ss), (b, b_s, b_ss) = track.centreline(q[0])
    frame = track_rotation(h, b)
    sb, cb = jnp.sin(b), jnp.cos(b)
    k = jnp.stack([b_s, h_s * sb, h_s * cb])
    k_s = jnp.stack([b_ss, h_ss * sb + h_s * b_s * cb, h_ss * cb - h_s * b_s * sb])
    sd, yd, zd, rolld, yawd, pitchd = qd
    zero = jnp.zeros_like(q[1])
    p = jnp.stack([zero, q[1], q[2]])
    p_dot = jnp.stack([zero, yd, zd])
    cy, sy = jnp.cos(q[4]), jnp.sin(q[4])
    cr, sr = jnp.cos(q[3]), jnp.sin(q[3])
    e_z = jnp.array([0.0, 0.0, 1.0])
    a1 = jnp.stack([cy, sy, zero])
    a2 = jnp.stack([-sy * cr, cy * cr, sr])
    a1_dot = yawd * jnp.stack([-sy, cy, zero])
    a2_dot = yawd * jnp.stack([-cy * cr, -sy * cr, zero]) + rolld * jnp.stack([sy * sr, -cy * sr, cr])
    w_b = yawd * e_z + rolld * a1 + pitchd * a2
    none = jnp.zeros(3)
    k_x_p = jnp.cross(k, p)
    rel_velocity = sd * k_x_p + p_dot
    jac_r = jnp.stack([c_s + frame @ k_x_p, frame[:, 1], frame[:, 2], none, none, none], axis=1)
    jac_w = jnp.stack([frame @ k, none, none, frame @ a1, frame[:, 2], frame @ a2], axis=1)
    bias_r = sd**2 * c_ss + frame @ (
        sd * jnp.cross(k, rel_velocity) + sd**2 * jnp.cross(k_s, p) + sd * jnp.cross(k, p_dot)
    )
    bias_w = frame @ (sd * jnp.cross(k, w_b) + sd**2 * k_s + rolld * a1_dot + pitchd * a2_dot)
    return dict(
        position=c + frame @ p,
        rotation=frame @ _rotation_zxy(q[4], q[3], q[5]),
        velocity=sd * c_s + frame @ rel_velocity,
        angular_velocity=frame @ (sd * k + w_b),
        jac_r=jac_r,
        jac_w=jac_w,
        bias_r=bias_r,
        bias_w=bias_w,
    )


def generalized_acceleration(motion, mass, inertia, force, moment):
    """`qddot` (6,) of one body from the applied global `force` (3,) [N] and `moment`
    (3,) [N m] about its centre of mass; `inertia` (3,) principal moments [kg m^2] about
    the body axes (roll, pitch, yaw)."""
    rotation = motion["rotation"]
    inertia_g = (rotation * inertia) @ rotation.T
    omega = motion["angular_velocity"]
    jr, jw = motion["jac_r"], motion["jac_w"]
    mass_matrix = mass * jr.T @ jr + jw.T @ inertia_g @ jw
    rhs = jr.T @ (force - mass * motion["bias_r"]) + jw.T @ (
        moment - inertia_g @ motion["bias_w"] - jnp.cross(omega, inertia_g @ omega)
    )
    return jnp.linalg.solve(mass_matrix, rhs)


def euler_zxy(rotation):
    """Angles `(yaw, roll, pitch)` of `rotation = R_z(yaw) R_x(roll) R_y(pitch)` (global
    axes; |roll| < pi/2), as `geometry.WheelsetState` uses them."""
    roll = jnp.arcsin(jnp.clip(rotation[2, 1], -1.0, 1.0))
    yaw = jnp.arctan2(-rotation[0, 1], rotation[1, 1])
    pitch = jnp.arctan2(-rotation[2, 0], rotation[2, 2])
    return yaw, roll, pitch
