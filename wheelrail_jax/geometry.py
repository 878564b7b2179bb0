"""Wheelset and wheel/rail surface geometry (paper §3, eq. 2-16).

Frames and signs follow `docs/conventions.md`: track x forward, y left, z up; side sign
`+1` left (index 0), `-1` right (index 1); profile coordinates `y` towards the field side,
`z` down, for both sides (the left side is the mirror image).

**Wheelset state and rotation order.** The wheelset centre is at `(x, y, z)` in track
coordinates; its orientation is

    A_w = R_z(yaw) R_x(roll) R_y(spin),

i.e. yaw about the track's z axis, then roll about the yawed x axis, then the rotation
(spin) about the axle. Positive roll lowers the right wheel, positive yaw turns the
front to the left. At rest (all angles zero) the wheelset frame coincides with the track
axes; the wheel profile origins (tape circles) lie at `+-H/2` on the axle (eq. 3) and the
nominal rolling radius is `r0`, so a wheelset standing on level rails with their tops at
z = 0 has `z ~ r0`.

**Wheel surface (eq. 2-10).** A wheel point is given by its angle `s_w` about the axle
(material angle; 0 at the bottom of the non-spinning wheel) and its profile coordinate
`y_w`. With `B = R_z(yaw) R_x(roll)` and the physical angle `alpha = s_w + spin`,

    Q = c + B [ -rho sin(alpha),  sign (H/2 + y_w),  -rho cos(alpha) ],  rho = r0 + z_w(y_w)

(eq. 2-4 in this frame). The tangents are `t_ws = B R_y(alpha) e_x` (rolling direction,
about +x, eq. 6) and `t_wu = B R_y(alpha) [0, -sign, -z_w'] / sqrt(1 + z_w'^2)` (lateral,
towards the gauge side; the paper's eq. 7 tangent points the other way, to the field side).
The paper writes the same surfaces with `u = y` and `f_w = -(r0 + z_w)` and one
transformation matrix per side (eq. 5); the formulas here are the same geometry written
once for both sides with the side sign (docs/conventions.md).

**Rail surface (eq. 11-16).** `P = r(s_r) + y_r e_y + z_r(y_r) e_z` with the rail database
frame (`e_y = -n`, `e_z = -b`, see `wheelrail_jax.track`), and the outward rail normal
(out of the rail, into the wheel, eq. 13)

    n_r = (z_r'(y_r) e_y - e_z) / sqrt(1 + z_r'^2).

**Curvatures (eq. 9, 10, 15, 16)** are returned signed, positive where the surface is
convex towards the other body (the paper's eq. 10 and 16 take absolute values, which is
the same for the convex tread and flange zones): wheel rolling `1 / (rho sqrt(1 + z_w'^2))`,
wheel lateral `-z_w'' / (1 + z_w'^2)^1.5`, rail lateral `z_r'' / (1 + z_r'^2)^1.5`, rail
longitudinal 0.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._arrays import host_array
from ._checks import is_concrete
from .profiles import Profile, bucket_rows, cubic_values, table_interval

__all__ = [
    "StackedSplines",
    "WheelsetGeometry",
    "WheelsetState",
    "profile_values",
    "rail_surface",
    "wheel_surface",
    "wheelset_rotation",
]


class WheelsetGeometry(eqx.Module):
    """Wheelset dimensions and wheel profiles per contact zone.

    **Fields:**

    - `nominal_radius` r0 [m]: wheel radius at the profile origin (`y_w = 0`), e.g. 0.460
      (Manchester benchmark) or 0.430 (paper).
    - `profile_distance` H [m]: distance between the two wheels' profile origins (eq. 3),
      1.500 for S1002 wheels with a 1360 mm back-to-back distance.
    - `wheel_zones`: tuple of wheel `Profile`s searched independently (paper §4.1), usually
      `(tread, flange)` from `split_tread_flange`, or a single full profile. Both wheels
      use the same profiles (mirrored on the left).
    - `zone_names`: static labels of the zones.
    - `stacked_zones`: the zones' splines stacked for the contact search
      (`StackedSplines`), built once by `build`.

    Build with `WheelsetGeometry.build`, which validates.
    """

    nominal_radius: jax.Array
    profile_distance: jax.Array
    wheel_zones: tuple
    stacked_zones: "StackedSplines"
    zone_names: tuple = eqx.field(static=True)

    @classmethod
    def build(
        cls,
        wheel_zones,
        *,
        nominal_radius: float = 0.460,
        profile_distance: float = 1.500,
        zone_names=None,
    ) -> "WheelsetGeometry":
        """Validate and build.

        **Arguments:**

        - `wheel_zones`: a wheel `Profile` or a sequence of them (e.g. `(tread, flange)`).
        - `nominal_radius` [m] (0.2 ... 1.0), `profile_distance` [m] (1.0 ... 2.0).
        - `zone_names`: labels; default `("tread", "flange")` for two zones, the profile
          names otherwise.
        """
        if isinstance(wheel_zones, Profile):
            wheel_zones = (wheel_zones,)
        wheel_zones = tuple(wheel_zones)
        if not wheel_zones:
            raise ValueError("at least one wheel zone profile is needed")
        for zone in wheel_zones:
            if not isinstance(zone, Profile) or zone.kind != "wheel":
                raise ValueError("wheel zones must be wheel Profiles (kind='wheel')")
        if not (np.isfinite(nominal_radius) and 0.2 <= nominal_radius <= 1.0):
            raise ValueError(f"nominal_radius must be in metres (0.2 ... 1.0 m), got {nominal_radius}")
        if not (np.isfinite(profile_distance) and 1.0 <= profile_distance <= 2.0):
            raise ValueError(f"profile_distance must be in metres (1.0 ... 2.0 m), got {profile_distance}")
        if zone_names is None:
            if len(wheel_zones) == 2:
                zone_names = ("tread", "flange")
            else:
                zone_names = tuple(z.name or f"zone{k}" for k, z in enumerate(wheel_zones))
        zone_names = tuple(str(n) for n in zone_names)
        if len(zone_names) != len(wheel_zones):
            raise ValueError("zone_names must have one name per wheel zone")
        return cls(
            nominal_radius=jnp.asarray(float(nominal_radius)),
            profile_distance=jnp.asarray(float(profile_distance)),
            wheel_zones=wheel_zones,
            stacked_zones=StackedSplines.stack(wheel_zones),
            zone_names=zone_names,
        )

    @property
    def num_zones(self) -> int:
        return len(self.wheel_zones)


class WheelsetState(eqx.Module):
    """Wheelset position and orientation in track coordinates (any common batch shape).

    **Fields** (arrays, broadcast against each other):

    - `x`, `y`, `z` [m]: position of the wheelset centre.
    - `roll` [rad] (about x, positive lowers the right wheel), `yaw` [rad] (about z,
      positive turns the front left), `spin` [rad] (rotation about the axle); rotation
      order `R_z(yaw) R_x(roll) R_y(spin)`.
    """

    x: jax.Array = eqx.field(converter=jnp.asarray, default=0.0)
    y: jax.Array = eqx.field(converter=jnp.asarray, default=0.0)
    z: jax.Array = eqx.field(converter=jnp.asarray, default=0.46)
    roll: jax.Array = eqx.field(converter=jnp.asarray, default=0.0)
    yaw: jax.Array = eqx.field(converter=jnp.asarray, default=0.0)
    spin: jax.Array = eqx.field(converter=jnp.asarray, default=0.0)

    def __check_init__(self):
        leaves = (self.x, self.y, self.z, self.roll, self.yaw, self.spin)
        if not is_concrete(*leaves):
            return
        for name, value in zip(("x", "y", "z", "roll", "yaw", "spin"), leaves):
            if not np.all(np.isfinite(np.asarray(value))):
                raise ValueError(f"wheelset state {name} must be finite")
        if np.any(np.abs(np.asarray(self.roll)) > 0.2) or np.any(np.abs(np.asarray(self.yaw)) > 0.2):
            raise ValueError("wheelset roll and yaw must be small angles in radians (|angle| <= 0.2)")

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return jnp.broadcast_shapes(*(jnp.shape(v) for v in jax.tree_util.tree_leaves(self)))

    @property
    def position(self):
        """Centre position, shape `batch_shape + (3,)`."""
        shape = self.batch_shape
        return jnp.stack([jnp.broadcast_to(v, shape) for v in (self.x, self.y, self.z)], axis=-1)


def _rx(a):
    c, s = jnp.cos(a), jnp.sin(a)
    one, zero = jnp.ones_like(a), jnp.zeros_like(a)
    return jnp.stack(
        [jnp.stack([one, zero, zero], -1), jnp.stack([zero, c, -s], -1), jnp.stack([zero, s, c], -1)], -2
    )


def _ry(a):
    c, s = jnp.cos(a), jnp.sin(a)
    one, zero = jnp.ones_like(a), jnp.zeros_like(a)
    return jnp.stack(
        [jnp.stack([c, zero, s], -1), jnp.stack([zero, one, zero], -1), jnp.stack([-s, zero, c], -1)], -2
    )


def _rz(a):
    c, s = jnp.cos(a), jnp.sin(a)
    one, zero = jnp.ones_like(a), jnp.zeros_like(a)
    return jnp.stack(
        [jnp.stack([c, -s, zero], -1), jnp.stack([s, c, zero], -1), jnp.stack([zero, zero, one], -1)], -2
    )


def wheelset_rotation(roll, yaw, spin=0.0):
    """`A_w = R_z(yaw) R_x(roll) R_y(spin)` (3, 3) (eq. 3): columns are the wheelset axes
    in track coordinates."""
    return _rz(jnp.asarray(yaw)) @ _rx(jnp.asarray(roll)) @ _ry(jnp.asarray(spin))


class StackedSplines(eqx.Module):
    """Several profiles' splines in one set of arrays, padded to a common size, so that
    the contact search evaluates every wheel zone in one `vmap` instead of one program per
    zone (half the kernels of a two-zone search on the CPU).

    **Fields** (leading axis: profiles; under `vmap` one profile's arrays):
    `rows` (n, K - 1, 5), the spline intervals as `Profile.rows` (padding
    beyond `y_max`), `y_min`, `y_max` (n,) [m], `last` (n,) int, the index of each
    profile's last real interval, and the interval tables of `Profile.interval`:
    `buckets` (n, buckets, 1 + span) (`profiles.bucket_rows`) and `interval_step` (n,) [m].
    """

    rows: jax.Array
    y_min: jax.Array
    y_max: jax.Array
    last: jax.Array
    buckets: jax.Array
    interval_step: jax.Array

    @classmethod
    def stack(cls, profiles) -> "StackedSplines":
        """Stack `profiles` (a sequence of `Profile`) with NumPy, outside any trace: a
        stack built inside a compiled loop would be copied at every evaluation."""
        size = max(p.rows.shape[0] for p in profiles)
        starts = [np.asarray(p.buckets)[:, 0].astype(np.int64) for p in profiles]
        count = max(start.size for start in starts)
        span = max(p.buckets.shape[1] - 1 for p in profiles)

        def padded(p, own_start):
            rows = np.asarray(p.rows)
            # Padding intervals start beyond y_max, where no clipped argument reaches them.
            extra = np.zeros((size - rows.shape[0], 5))
            extra[:, 0] = p.y_max + 1.0 + np.arange(size - rows.shape[0])
            # Padding buckets repeat the last one, which y_max can reach.
            start = np.full(count, own_start[-1], np.int64)
            start[:own_start.size] = own_start
            return np.concatenate([rows, extra]), bucket_rows(p.knot_positions(), start, span)

        rows, buckets = zip(*(padded(p, start) for p, start in zip(profiles, starts)))
        return cls(
            rows=host_array(np.stack(rows)),
            y_min=host_array([p.y_min for p in profiles]),
            y_max=host_array([p.y_max for p in profiles]),
            last=host_array([p.rows.shape[0] - 1 for p in profiles]),
            buckets=host_array(np.stack(buckets)),
            interval_step=host_array([p.interval_step for p in profiles]),
        )

    def contains(self, y):
        """True where `y` lies on the tabulated profile (one profile's arrays)."""
        return (y >= self.y_min) & (y <= self.y_max)

    def interval(self, y_clipped):
        """`Profile.interval` for one profile's arrays."""
        return table_interval(self.buckets, self.y_min, self.interval_step, y_clipped,
                              self.last)


def profile_values(profile, y):
    """`(z, z', z'')` of a profile at `y` in one spline-interval lookup.

    The same values as `profile.z`, `profile.dz` and `profile.d2z` (linear continuation
    beyond the ends, curvature zero there), evaluated from the spline's piecewise-cubic
    coefficients with a single lookup (`Profile.interval`); this keeps the contact search's
    compiled graph small. `profile`: a `Profile` or one profile of `StackedSplines` (inside
    a `vmap`).
    """
    y = jnp.asarray(y, dtype=float)
    yc = jnp.clip(y, profile.y_min, profile.y_max)
    z_c, dz, d2z = cubic_values(profile.rows, profile.interval(yc), yc)
    inside = (y >= profile.y_min) & (y <= profile.y_max)
    return z_c + dz * (y - yc), dz, jnp.where(inside, d2z, 0.0)


def wheel_surface(profile, r0, half_distance, sign, centre, rotation, alpha, y_w):
    """Point and tangents of a wheel surface (eq. 2-10).

    **Arguments:**

    - `profile`: wheel (zone) `Profile` or one profile of `StackedSplines`; `r0` [m]
      nominal radius; `half_distance` H/2 [m]; `sign`: +1 left wheel, -1 right wheel.
    - `centre` (3,) [m] and `rotation` (3, 3): wheelset centre and the non-spinning rotation
      `R_z(yaw) R_x(roll)`.
    - `alpha` [rad]: physical angle of the point about the axle (0 at the bottom), i.e. the
      material angle `s_w` plus the spin angle; `y_w` [m]: profile coordinate.

    **Returns** a dict with `point` Q, `t_ws`, `t_wu` (eq. 6-7), `axes` (3, 2) (profile y and
    z directions at Q), `radius` rho = r0 + z_w, `slope` z_w', `curvature_rolling` (eq. 9)
    and `curvature_lateral` (eq. 10, signed, convex positive).
    """
    z, dz, d2z = profile_values(profile, y_w)
    rho = r0 + z
    ca, sa = jnp.cos(alpha), jnp.sin(alpha)
    zero = jnp.zeros_like(alpha)
    axis_y = rotation @ jnp.stack([zero, sign * jnp.ones_like(alpha), zero])
    axis_z = rotation @ jnp.stack([-sa, zero, -ca])
    point = centre + sign * half_distance * rotation[:, 1] + y_w * axis_y + rho * axis_z
    t_ws = rotation @ jnp.stack([ca, zero, -sa])
    norm = jnp.sqrt(1.0 + dz**2)
    t_wu = -(axis_y + dz * axis_z) / norm
    return dict(
        point=point,
        t_ws=t_ws,
        t_wu=t_wu,
        axes=jnp.stack([axis_y, axis_z], axis=-1),
        radius=rho,
        slope=dz,
        curvature_rolling=1.0 / (rho * norm),
        curvature_lateral=-d2z / norm**3,
    )


def rail_surface(track, side, s_r, y_r):
    """Point and normal of a rail surface (eq. 11-16).

    **Arguments:** `track`: `RailDatabase`; `side`: 0 left / 1 right; `s_r` [m]: arc length;
    `y_r` [m]: rail profile coordinate.

    **Returns** a dict with `point` P, `normal` n_r (eq. 13, out of the rail), `axes` (3, 2)
    (profile y and z directions), `up` and `gauge_dir` (the track plane's normal b and the
    in-plane direction n towards the gauge side), `slope` z_r' and `curvature_lateral`
    (eq. 16, signed, convex positive).
    """
    profile = track.rail
    r, _, n, b = track.rail_frame(s_r, side)
    e_y, e_z = -n, -b
    z, dz, d2z = profile_values(profile, y_r)
    norm = jnp.sqrt(1.0 + dz**2)
    point = r + y_r * e_y + z * e_z
    normal = (dz * e_y - e_z) / norm
    return dict(
        point=point,
        normal=normal,
        axes=jnp.stack([e_y, e_z], axis=-1),
        up=b,
        gauge_dir=n,
        slope=dz,
        curvature_lateral=d2z / norm**3,
    )
