"""Rigid (zero-load) contact geometry of a wheelset on a track, and equivalent conicity.

`rigid_contact` places the wheelset at a lateral shift (and yaw) and solves its height `z`
and roll so that both wheels just touch their rails: on each side the largest penetration
over the wheel zones (eq. 21 from `find_contacts`) is zero. It returns the contact points
(wheel and rail profile coordinates, contact angles, rolling radii) and the rolling radius
difference `delta_r = r_left - r_right`, which is positive for a positive (leftward) shift.

`equivalent_conicity` evaluates the EN 15302 equivalent conicity from a tabulated
`delta_r(y)` function (see its docstring).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .detection import ContactPoints, find_contacts, scan_gaps
from .geometry import WheelsetGeometry, WheelsetState
from .track import RailDatabase

__all__ = [
    "centred_height",
    "planar_contact_height",
    "RigidContact",
    "equivalent_conicity",
    "plot_contact_geometry",
    "plot_profiles",
    "rigid_contact",
]

COARSE_ITERATIONS = 6
RIGID_ITERATIONS = 12
_STEP_Z = 2e-3  # m per iteration
_STEP_ROLL = 4e-3  # rad per iteration
_TOL_PENETRATION = 1e-10  # m


class RigidContact(eqx.Module):
    """Rigid contact geometry for a batch of lateral shifts (leading shape `batch`).

    **Fields:**

    - `shift` [m] (lateral wheelset position y, positive to the left), `yaw` [rad].
    - `z` [m], `roll` [rad]: the solved wheelset height and roll (both wheels touching).
    - `zone` (batch, 2) int: index of the wheel zone in contact per side (0 left, 1 right).
    - `wheel_y`, `rail_y` (batch, 2) [m]: profile coordinates of the contact points.
    - `contact_angle` (batch, 2) [rad]: as in `ContactPoints` (positive towards the gauge
      side on both wheels).
    - `rolling_radius` (batch, 2) [m]: `r0 + z_w(wheel_y)`.
    - `delta_r` [m]: `r_left - r_right`.
    - `contacts`: the full `ContactPoints` (batch, 2, n_zones) at the solution.
    - `converged` (batch,) bool: both penetrations within 1e-10 m of zero and the active
      contact searches converged.
    """

    shift: jax.Array
    yaw: jax.Array
    z: jax.Array
    roll: jax.Array
    zone: jax.Array
    wheel_y: jax.Array
    rail_y: jax.Array
    contact_angle: jax.Array
    rolling_radius: jax.Array
    delta_r: jax.Array
    contacts: ContactPoints
    converged: jax.Array


def _max_penetration(contacts: ContactPoints):
    """Largest valid penetration per side over the zones, and the active zone."""
    ok = contacts.converged
    pen = jnp.where(ok, contacts.penetration, -jnp.inf)
    return jnp.max(pen, axis=-1), jnp.argmax(pen, axis=-1)


def _solve(geometry, track, shift, yaw, x):
    def fine_step(_, q):
        state = WheelsetState(x=x, y=shift, z=q[0], roll=q[1], yaw=yaw)
        contacts = find_contacts(geometry, track, state)
        pen, zone = _max_penetration(contacts)
        normal = jnp.take_along_axis(contacts.frame[..., 2], zone[:, None, None], axis=1)[:, 0]
        q_point = jnp.take_along_axis(contacts.q_point, zone[:, None, None], axis=1)[:, 0]
        # Envelope theorem: delta is stationary in the contact parameters (eq. 18), so
        # d delta / dq = -n_r . dQ/dq with dQ/dz = e_z, dQ/d roll = e_x' x (Q - c).
        centre = jnp.stack([x, shift, q[0]])
        roll_axis = jnp.stack([jnp.cos(yaw), jnp.sin(yaw), 0.0])
        d_roll = jnp.cross(roll_axis, q_point - centre)
        jac = -jnp.stack([normal[:, 2], jnp.sum(normal * d_roll, axis=-1)], axis=-1)
        dq = jnp.linalg.solve(jac, pen)
        dq = jnp.where(jnp.all(jnp.isfinite(dq)), dq, 0.0)
        return q - jnp.clip(dq, jnp.array([-_STEP_Z, -_STEP_ROLL]), jnp.array([_STEP_Z, _STEP_ROLL]))

    def coarse_step(_, q):
        # Vertical gaps of the scan: d gap / dz = 1, d gap / d roll = lateral arm.
        state = WheelsetState(x=x, y=shift, z=q[0], roll=q[1], yaw=yaw)
        gaps, points = scan_gaps(geometry, track, state)
        k = jnp.argmin(gaps, axis=-1)
        gap = jnp.take_along_axis(gaps, k[:, None], axis=-1)[:, 0]
        arm = jnp.take_along_axis(points[..., 1], k[:, None], axis=-1)[:, 0] - shift
        jac = jnp.stack([jnp.ones(2), arm], axis=-1)
        return q - jnp.linalg.solve(jac, gap)

    q0 = jnp.stack([geometry.nominal_radius, jnp.zeros_like(shift)])
    q1 = jax.lax.fori_loop(0, COARSE_ITERATIONS, coarse_step, q0)
    return jax.lax.fori_loop(0, RIGID_ITERATIONS, fine_step, q1)


def rigid_contact(
    geometry: WheelsetGeometry,
    track: RailDatabase,
    shift,
    yaw=0.0,
    *,
    x: float = 0.0,
) -> RigidContact:
    """Zero-load contact geometry as a function of lateral shift (and yaw).

    For every shift the height `z` and roll of the wheelset are found such that the largest
    penetration of each wheel is zero: 6 Newton iterations on the coarse vertical gaps of
    `scan_gaps` (robust for any initial overlap), then 12 Newton iterations on the
    penetrations of `find_contacts` (derivatives by the envelope theorem, see `_solve`).

    **Arguments:**

    - `geometry`, `track`: wheelset and track. For the classical rigid geometry of a full
      (non-convex) wheel profile give a single-zone geometry with the whole profile; with
      the split `(tread, flange)` zones the concave tread-flange transition is the
      replaced, straight one of the split.
    - `shift` [m]: lateral wheelset positions (track y, positive to the left), any shape.
    - `yaw` [rad]: yaw angle(s), broadcast against `shift`.
    - `x` [m]: longitudinal position of the wheelset centre.

    **Returns** `RigidContact` with leading shape `shift.shape`.
    """
    shift = jnp.asarray(shift, dtype=float)
    yaw = jnp.asarray(yaw, dtype=float)
    shape = jnp.broadcast_shapes(shift.shape, yaw.shape)
    if not (np.all(np.isfinite(np.asarray(shift))) and np.all(np.abs(np.asarray(shift)) < 0.05)):
        raise ValueError("shift must be finite lateral positions in metres (|shift| < 0.05 m)")
    if not np.all(np.abs(np.asarray(yaw)) <= 0.05):
        raise ValueError("yaw must be a small angle in radians (|yaw| <= 0.05)")
    flat_shift = jnp.broadcast_to(shift, shape).reshape(-1)
    flat_yaw = jnp.broadcast_to(yaw, shape).reshape(-1)
    result = _rigid_batch(geometry, track, flat_shift, flat_yaw, jnp.asarray(float(x)))
    return jax.tree_util.tree_map(lambda v: v.reshape(shape + v.shape[1:]), result)


@eqx.filter_jit
def _rigid_batch(geometry, track, shift, yaw, x):
    q = jax.vmap(lambda s, p: _solve(geometry, track, s, p, x))(shift, yaw)
    state = WheelsetState(x=x, y=shift, z=q[:, 0], roll=q[:, 1], yaw=yaw)
    contacts = find_contacts(geometry, track, state)
    pen, zone = _max_penetration(contacts)

    def pick(v):
        return jnp.take_along_axis(v, zone[..., None], axis=-1)[..., 0]

    radius = pick(contacts.rolling_radius)
    converged = jnp.all(jnp.abs(pen) < _TOL_PENETRATION, axis=-1) & jnp.all(pick(contacts.converged), axis=-1)
    return RigidContact(
        shift=shift,
        yaw=yaw,
        z=q[:, 0],
        roll=q[:, 1],
        zone=zone,
        wheel_y=pick(contacts.wheel_y),
        rail_y=pick(contacts.rail_y),
        contact_angle=pick(contacts.contact_angle),
        rolling_radius=radius,
        delta_r=radius[:, 0] - radius[:, 1],
        contacts=contacts,
        converged=converged,
    )


def centred_height(geometry: WheelsetGeometry, track: RailDatabase, samples: int = 40_001) -> float:
    """Zero-load centre height [m] of the centred, unyawed and unrolled wheelset on level
    track: the lowest height at which no cross-section point of a wheel (its first zone, the
    tread) lies below its rail, `max_Y [r0 + z_w(y_w(Y)) - z_r(y_r(Y))]` over the lateral
    track coordinate Y (profile coordinates: y to the field side, z down; both sides are
    mirror images). A host-side NumPy evaluation on `samples` points (no search, nothing to
    compile), accurate to the sample spacing squared times the curvatures (< 0.01 um)."""
    wheel, rail = geometry.wheel_zones[0], track.rail
    half, offset = 0.5 * float(geometry.profile_distance), float(track.rail_offset)
    low = max(wheel.y_min + half, rail.y_min + offset)
    high = min(wheel.y_max + half, rail.y_max + offset)
    lateral = np.linspace(low, high, samples)
    rho = float(geometry.nominal_radius) + wheel.z_numpy(lateral - half)
    return float(np.max(rho - rail.z_numpy(lateral - offset)))


def _touching_height(geometry: WheelsetGeometry, track: RailDatabase, shift: float,
                     roll: float, sign: float, samples: int) -> float:
    """Centre height [m] at which one wheel (`sign` +1 left, -1 right) of the unyawed
    wheelset at lateral `shift` and `roll` touches its rail. The plane x = 0 contains the
    axle, so it cuts each wheel along its generating profile, rotated by the roll: a
    point at wheelset-lateral `p = sign (H/2 + y_w)` and height `v = -(r0 + z_w)` lies at
    track-lateral `shift + p cos(roll) - v sin(roll)` and at `p sin(roll) + v cos(roll)`
    above the centre (profile coordinates y to the field side, z down). The height is
    the maximum over the profile of the rail top there minus that offset."""
    half, offset = 0.5 * float(geometry.profile_distance), float(track.rail_offset)
    rail = track.rail
    cos, sin = math.cos(roll), math.sin(roll)
    best = -math.inf
    for wheel in geometry.wheel_zones:
        y_w = np.linspace(wheel.y_min, wheel.y_max, samples)
        p = sign * (half + y_w)
        v = -(float(geometry.nominal_radius) + wheel.z_numpy(y_w))
        lateral = shift + p * cos - v * sin
        above = p * sin + v * cos
        y_r = sign * lateral - offset
        over = (y_r > rail.y_min) & (y_r < rail.y_max)
        if np.any(over):
            best = max(best, float(np.max(-rail.z_numpy(y_r[over]) - above[over])))
    if not math.isfinite(best):
        raise ValueError(f"at shift {shift} m no wheel zone lies over its rail")
    return best


def planar_contact_height(geometry: WheelsetGeometry, track: RailDatabase, shift: float,
                          samples: int = 20_001, iterations: int = 12) -> tuple[float, float]:
    """Zero-load height z [m] and roll [rad] of the unyawed wheelset at a lateral `shift`
    [m] on level track, from the profiles' cross-sections on the host (no search, nothing
    to compile; `_touching_height`): the roll (positive lowers the right wheel) at which
    both wheels touch at the same centre height, by secant iterations. A start point for
    load-equilibrium solvers (`contact.static_contact`); `rigid_contact` solves the
    contact equations themselves, at any yaw."""

    def heights(roll):
        return (_touching_height(geometry, track, shift, roll, 1.0, samples),
                _touching_height(geometry, track, shift, roll, -1.0, samples))

    roll0, roll1 = 0.0, 1e-3
    left, right = heights(roll0)
    f0 = left - right
    for _ in range(iterations):
        left, right = heights(roll1)
        f1 = left - right
        if f1 == f0 or abs(roll1 - roll0) < 1e-10:
            break
        roll0, roll1, f0 = roll1, roll1 - f1 * (roll1 - roll0) / (f1 - f0), f1
    return 0.5 * (left + right), roll1


def _gauss_legendre(n: int):
    nodes, weights = np.polynomial.legendre.leggauss(n)
    theta = 0.25 * np.pi * (nodes + 1.0)
    return theta, 0.25 * np.pi * weights


def equivalent_conicity(
    shift,
    delta_r,
    amplitude,
    *,
    nominal_radius: float,
    half_contact_distance: float = 0.75,
    method: str = "klingel",
):
    """Equivalent conicity tan(gamma_e) for wheelset amplitudes `amplitude` (EN 15302).

    EN 15302 defines the equivalent conicity of a wheelset/track pair at amplitude `y_hat`
    through Klingel's formula for the wavelength of the wheelset's free kinematic
    oscillation, `lambda = 2 pi sqrt(e r0 / tan(gamma_e))`, applied to the periodic solution
    with amplitude `y_hat` of the **nonlinear** kinematic equation (the standard's reference
    principle, with the integration example of its Annex B)

        d^2 y / dx^2 = - delta_r(y) / (2 e r0),

    hence `tan(gamma_e) = e r0 (2 pi / lambda)^2`. With `W(y) = int_0^y delta_r du`, the
    energy integral gives the half-wavelengths without time stepping (`y = y_hat sin(theta)`
    removes the end-point singularity; 64-point Gauss-Legendre in theta):

        lambda = 2 (T+ + T-),   T+ = int_0^{pi/2} y_hat cos(theta) sqrt(e r0)
                                     / sqrt(W(y_hat) - W(y_hat sin theta)) dtheta,

    and `T-` likewise for the negative excursion to `-y_-` with `W(-y_-) = W(y_hat)` (equal
    to `y_hat` for an odd `delta_r`). For a linear `delta_r = 2 gamma y` this returns `gamma`
    exactly.

    `method="harmonic"` gives instead the first-harmonic (describing-function)
    linearisation `tan(gamma_e) = 1 / (2 pi y_hat) int_0^{2 pi} delta_r(y_hat sin p) sin p dp`,
    which equals a linear regression of `delta_r` weighted by the time a sinusoidal motion
    spends at each `y`.

    **Arguments:**

    - `shift` (n,) [m]: increasing lateral positions at which `delta_r` is tabulated; they
      must cover `[-max(amplitude), max(amplitude)]` (and the turning point `-y_-`).
    - `delta_r` (n,) [m]: rolling radius difference `r_left - r_right` at those positions
      (positive for a positive shift), linearly interpolated between them.
    - `amplitude` [m]: amplitudes `y_hat > 0`, any shape.
    - `nominal_radius` r0 [m]; `half_contact_distance` e [m]: half the lateral distance of
      the contact points (0.75 m for standard gauge).
    - `method`: `"klingel"` (default) or `"harmonic"`.

    **Returns** `tan(gamma_e)` with the shape of `amplitude` (NumPy); `nan` where the
    oscillation does not exist (`delta_r` not restoring).
    """
    y = np.asarray(shift, dtype=float)
    dr = np.asarray(delta_r, dtype=float)
    amp = np.asarray(amplitude, dtype=float)
    if y.ndim != 1 or y.shape != dr.shape or y.size < 3:
        raise ValueError("shift and delta_r must be 1-D arrays of equal length (>= 3)")
    if not (np.all(np.isfinite(y)) and np.all(np.isfinite(dr))):
        raise ValueError("shift and delta_r must be finite")
    if not np.all(np.diff(y) > 0):
        raise ValueError("shift must be strictly increasing")
    if not np.all((amp > 0) & np.isfinite(amp)):
        raise ValueError("amplitudes must be positive")
    if np.max(amp) > min(-y[0], y[-1]) + 1e-12:
        raise ValueError(
            f"amplitude {np.max(amp)} m exceeds the tabulated shift range [{y[0]}, {y[-1]}] m"
        )
    if not (nominal_radius > 0 and half_contact_distance > 0):
        raise ValueError("nominal_radius and half_contact_distance must be positive")
    er0 = half_contact_distance * nominal_radius
    theta, weights = _gauss_legendre(64)
    flat = amp.reshape(-1)

    if method == "harmonic":
        phase = theta * 4.0  # nodes on [0, 2 pi]
        w_phase = weights * 4.0
        out = np.array(
            [np.sum(w_phase * np.interp(a * np.sin(phase), y, dr) * np.sin(phase)) / (2 * np.pi * a) for a in flat]
        )
        return out.reshape(amp.shape)
    if method != "klingel":
        raise ValueError(f"method must be 'klingel' or 'harmonic', got {method!r}")

    # W(y) = int_0^y delta_r, exact (piecewise quadratic) for the piecewise-linear delta_r.
    nodes = np.union1d(y, [0.0])
    dr_nodes = np.interp(nodes, y, dr)
    slopes = np.diff(dr_nodes) / np.diff(nodes)
    w_nodes = np.concatenate([[0.0], np.cumsum(0.5 * (dr_nodes[1:] + dr_nodes[:-1]) * np.diff(nodes))])
    w_nodes -= w_nodes[np.searchsorted(nodes, 0.0)]

    def energy(v):
        k = np.clip(np.searchsorted(nodes, v, side="right") - 1, 0, nodes.size - 2)
        u = v - nodes[k]
        return w_nodes[k] + dr_nodes[k] * u + 0.5 * slopes[k] * u**2

    fine = np.linspace(y[0], y[-1], 40 * y.size)

    def half(a, direction):
        drop = energy(a * direction) - energy(direction * a * np.sin(theta))
        if np.any(drop <= 0):
            return np.nan
        return np.sum(weights * a * np.cos(theta) * np.sqrt(er0 / drop))

    out = []
    for a in flat:
        level = energy(a)
        negative = fine[fine <= 0][::-1]
        above = np.flatnonzero(energy(negative) >= level)
        if above.size == 0 or level <= 0:
            out.append(np.nan)
            continue
        k = above[0]
        # Linear interpolation of the turning point -y_- between grid points.
        y1, y0 = negative[k], negative[k - 1] if k > 0 else negative[k]
        w1, w0 = energy(y1), energy(y0)
        turning = y0 + (level - w0) * (y1 - y0) / (w1 - w0) if w1 != w0 else y1
        wavelength = 2.0 * (half(a, 1.0) + half(-turning, -1.0))
        out.append(er0 * (2.0 * np.pi / wavelength) ** 2)
    return np.asarray(out).reshape(amp.shape)


def plot_contact_geometry(result: RigidContact, ax=None):
    """Plot contact positions on wheel and rail, contact angles and delta_r against the
    lateral shift (matplotlib). Returns the figure."""
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(2, 2, figsize=(10, 7), constrained_layout=True)
    else:
        fig = np.ravel(ax)[0].figure
    ax = np.asarray(ax).reshape(2, 2)
    shift_mm = np.asarray(result.shift) * 1e3
    for k, label in enumerate(("left", "right")):
        ax[0, 0].plot(shift_mm, np.asarray(result.wheel_y[:, k]) * 1e3, ".-", label=f"wheel {label}")
        ax[0, 1].plot(shift_mm, np.asarray(result.rail_y[:, k]) * 1e3, ".-", label=f"rail {label}")
        ax[1, 0].plot(shift_mm, np.degrees(np.asarray(result.contact_angle[:, k])), ".-", label=label)
    ax[1, 1].plot(shift_mm, np.asarray(result.delta_r) * 1e3, ".-k")
    ax[0, 0].set_ylabel("wheel contact y_w [mm]")
    ax[0, 1].set_ylabel("rail contact y_r [mm]")
    ax[1, 0].set_ylabel("contact angle [deg]")
    ax[1, 1].set_ylabel("delta r = r_left - r_right [mm]")
    for a in ax.ravel():
        a.set_xlabel("lateral shift [mm]")
        a.grid(True, alpha=0.3)
    for a in (ax[0, 0], ax[0, 1], ax[1, 0]):
        a.legend()
    return fig


def plot_profiles(geometry: WheelsetGeometry, track: RailDatabase, contacts: ContactPoints, state: WheelsetState, side: int = 1, ax=None):
    """Draw the wheel zone profiles and the rail profile of one side in the track's
    cross-section (y, z in mm) with the contact points of `contacts` (one state, shape
    (2, n_zones)). Returns the figure."""
    import matplotlib.pyplot as plt

    from .geometry import wheelset_rotation

    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 5), constrained_layout=True)
    else:
        fig = ax.figure
    sign = 1.0 if side == 0 else -1.0
    rotation = np.asarray(wheelset_rotation(state.roll, state.yaw))
    centre = np.asarray(state.position)
    half = float(geometry.profile_distance) / 2.0
    r0 = float(geometry.nominal_radius)
    for k, zone in enumerate(geometry.wheel_zones):
        yw = np.linspace(zone.y_min, zone.y_max, 400)
        zw = np.asarray(zone.z(yw))
        pts = centre + (sign * (half + yw))[:, None] * rotation[:, 1] - (r0 + zw)[:, None] * rotation[:, 2]
        ax.plot(pts[:, 1] * 1e3, pts[:, 2] * 1e3, label=f"wheel {geometry.zone_names[k]}")
    rail = track.rail
    yr = np.linspace(rail.y_min, rail.y_max, 400)
    r, _, n, b = (np.asarray(v) for v in track.rail_frame(float(np.asarray(state.x)), side))
    pts = r + yr[:, None] * (-n) + np.asarray(rail.z(yr))[:, None] * (-b)
    ax.plot(pts[:, 1] * 1e3, pts[:, 2] * 1e3, "k", label="rail")
    for k in range(contacts.penetration.shape[-1]):
        q = np.asarray(contacts.q_point[side, k])
        p = np.asarray(contacts.p_point[side, k])
        style = "o" if bool(contacts.in_contact[side, k]) else "x"
        ax.plot([q[1] * 1e3, p[1] * 1e3], [q[2] * 1e3, p[2] * 1e3], style + "-", color=f"C{k}")
    ax.set_xlabel("track y [mm]")
    ax.set_ylabel("track z [mm]")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig
