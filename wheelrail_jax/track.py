"""Rigid track: the rail database of Tab. 1 of the paper (s -> r, t, n, b per rail).

Frames follow `docs/conventions.md`: track x forward, y to the left, z up; sides are
indexed 0 = left, 1 = right (side sign +1, -1).

For every rail the database stores, on a uniform grid of the track centreline's arc length
`s`, the position `r` of the rail profile origin and three unit vectors (paper §3, Tab. 1):

- `t`: tangent of the track centreline (normal to the rail cross-section);
- `n`: the direction of the paper's transversal profile coordinate `u_r = -y` (conventions),
  i.e. in the track plane and pointing from the field side to the **gauge side** of that rail;
- `b`: the direction of the paper's `f_r = -z`, the normal of the track plane (up, tilted by
  the superelevation).

Hence a rail profile point `(y_r, z_r)` (profile coordinates: y to the field side, z down)
lies at `r + y_r (-n) + z_r (-b)` (eq. 11-12). Both rails are parameterised by the
centreline arc length (not by each rail's own arc length); in a curve the rails' arc lengths
differ from it by the factor `1 -/+ kappa a`, which the contact search absorbs in its unknown
`s_r`.

The rail profile (with its inclination, e.g. 1:40, already in it) is placed so that the
gauge, measured between the gauge points `gauge_depth` below the top of the rails, equals the
track gauge: the profile origin lies at `a = gauge / 2 - y_gauge_point` from the centreline
(CONTACT puts the Manchester-benchmark rails at y = +-760.5326 mm for 1435 mm).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._arrays import host_array
from .profiles import Profile

__all__ = [
    "RailDatabase",
    "track_rotation",
    "curved_track",
    "rail_origin_offset",
    "tangent_track",
]

SIDE_SIGNS = (1.0, -1.0)  # index 0 = left (+y), 1 = right


def track_rotation(heading, bank):
    """`T = R_z(heading) R_x(bank)` (3, 3): columns tangent, left, up of the track frame."""
    ch, sh, cb, sb = jnp.cos(heading), jnp.sin(heading), jnp.cos(bank), jnp.sin(bank)
    zero = jnp.zeros_like(ch)
    return jnp.stack(
        [
            jnp.stack([ch, -sh * cb, sh * sb]),
            jnp.stack([sh, ch * cb, -ch * sb]),
            jnp.stack([zero, sb, cb]),
        ]
    )


class RailDatabase(eqx.Module):
    """Rail database of Tab. 1 for both rails, on a uniform grid in `s`.

    Build with `tangent_track` or `curved_track`, which validate their inputs.

    The database stores the track centreline on the grid (position, heading and its rate,
    the curvature; superelevation angle and its rate) and the irregularities of each rail.
    Between grid points every quantity is a cubic Hermite interpolant of the nodal values
    and slopes, so the centreline, the track frame and the rails are continuously
    differentiable in `s` (a circular arc of radius 300 m on a 0.5 m grid is reproduced to
    1e-9 m; linear interpolation of the rails would leave 0.1 mm chords). Beyond the ends
    the last node is extended linearly.

    **Fields:**

    - `rail`: the rail cross-section `Profile` (right-side convention, used mirrored on the
      left).
    - `s_start` [m], `spacing` [m]: the grid `s_j = s_start + j * spacing`.
    - `centre` (n, 3) [m], `heading` (n,) [rad], `curvature` (n,) [1/m] (heading rate),
      `bank` (n,) [rad] (superelevation angle, positive raises the left rail),
      `bank_rate` (n,) [rad/m]: the centreline.
    - `irregularity`, `irregularity_slope` (2, 2, n) [m, -]: per rail (left, right), the
      lateral (along the track's left direction) and vertical (along its up direction)
      rail displacement and its slope in `s`.
    - `position` (2, n, 3) [m]: rail profile origins `r` at the nodes (for searches).
    - `rail_offset` [m]: lateral distance of the profile origins from the centreline.

    The track frame `T(s) = R_z(heading) R_x(bank)` (columns: tangent, left in the track
    plane, up normal to it) is `reference_frame(s)`; the vehicle's bodies are described
    relative to it (`wheelrail_jax.multibody`).
    """

    rail: Profile
    s_start: jax.Array
    spacing: jax.Array
    centre: jax.Array
    heading: jax.Array
    curvature: jax.Array
    bank: jax.Array
    bank_rate: jax.Array
    irregularity: jax.Array
    irregularity_slope: jax.Array
    position: jax.Array
    rail_offset: jax.Array

    @property
    def num_nodes(self) -> int:
        return self.centre.shape[0]

    @property
    def s_end(self):
        return self.s_start + self.spacing * (self.num_nodes - 1)

    def _segment(self, s):
        """Interval index j and local coordinate t = (s - s_j) / spacing (outside the
        database t < 0 or t > 1: linear extrapolation)."""
        u = (s - self.s_start) / self.spacing
        j = jnp.clip(jnp.floor(u), 0, self.num_nodes - 2).astype(jnp.int32)
        return j, u - j

    def _hermite_at(self, v0, v1, m0, m1, t, derivatives: int = 0):
        """Cubic Hermite polynomial between node values v0, v1 with slopes m0, m1 [per m]
        (leading axes: channels) at local coordinate t; with `derivatives` = 2 also the
        first and second derivatives in s."""
        # where, not clip: clip's derivative is 1/2 at the ends, i.e. at every node.
        inside = jnp.where(t < 0.0, 0.0, jnp.where(t > 1.0, 1.0, t))
        h = self.spacing
        beyond = (t - inside) * h
        t2, t3 = inside**2, inside**3
        m0, m1 = m0 * h, m1 * h
        value = (2 * t3 - 3 * t2 + 1) * v0 + (t3 - 2 * t2 + inside) * m0 + (3 * t2 - 2 * t3) * v1 + (t3 - t2) * m1
        slope_end = jnp.where(t > 1.0, m1, m0) / h
        value = value + beyond * slope_end
        if not derivatives:
            return value
        is_inside = t == inside
        first = ((6 * t2 - 6 * inside) * v0 + (3 * t2 - 4 * inside + 1) * m0
                 + (6 * inside - 6 * t2) * v1 + (3 * t2 - 2 * inside) * m1) / h
        second = ((12 * inside - 6) * (v0 - v1) + (6 * inside - 4) * m0 + (6 * inside - 2) * m1) / h**2
        return value, jnp.where(is_inside, first, slope_end), jnp.where(is_inside, second, 0.0)

    def _frame_channels(self, s, side=None, derivatives: int = 0):
        """Heading, bank, the centreline point (3) and, for a `side`, that rail's lateral
        and vertical irregularity at `s` (scalar), interpolated together: one interval
        lookup and one polynomial for every channel (rows 0, 1, 2-4, 5-6)."""
        j, t = self._segment(s)

        def nodes(values, slopes):
            return values[..., j], values[..., j + 1], slopes[..., j], slopes[..., j + 1]

        heading = nodes(self.heading, self.curvature)
        centre = self.centre[j], self.centre[j + 1]
        # The centreline's slope at a node is its unit tangent (cos, sin, 0) of the heading.
        tangents = [jnp.stack([jnp.cos(h), jnp.sin(h), jnp.zeros_like(h)]) for h in heading[:2]]
        parts = [tuple(v[None] for v in heading), tuple(v[None] for v in nodes(self.bank, self.bank_rate)),
                 (centre[0], centre[1], tangents[0], tangents[1])]
        if side is not None:
            parts.append(nodes(self.irregularity[side], self.irregularity_slope[side]))
        v0, v1, m0, m1 = (jnp.concatenate([p[k] for p in parts]) for k in range(4))
        return self._hermite_at(v0, v1, m0, m1, t, derivatives)

    def centreline(self, s):
        """The centreline at arc length `s` (scalar) [m] with its derivatives in `s`.

        **Returns** `(c, c_s, c_ss, heading, bank)`: the point (3,) [m] and its first and
        second derivatives (3,) [-, 1/m]; `heading` and `bank` are each `(value, d/ds,
        d2/ds2)` [rad, rad/m, rad/m^2]. The interpolants are those of `reference_frame`.
        """
        channels = self._frame_channels(jnp.asarray(s, dtype=float), derivatives=2)
        c, c_s, c_ss = (d[2:5] for d in channels)
        return c, c_s, c_ss, tuple(d[0] for d in channels), tuple(d[1] for d in channels)

    def reference_frame(self, s):
        """Track frame at centreline arc length `s` (scalar) [m].

        **Returns** `(origin, rotation)`: the centreline point (3,) [m] and
        `T = R_z(heading) R_x(bank)` (3, 3), whose columns are the tangent, the left
        direction in the (superelevated) track plane and its upward normal.
        """
        channels = self._frame_channels(jnp.asarray(s, dtype=float))
        return channels[2:5], track_rotation(channels[0], channels[1])

    def rail_frame(self, s, side):
        """Position and frame of one rail at centreline arc length `s` (Tab. 1).

        **Arguments:**

        - `s` [m]: arc length, any shape.
        - `side`: 0 (left) or 1 (right), an int or an integer array broadcastable with `s`.

        **Returns** `(r, t, n, b)`, each of shape `s.shape + (3,)`: the rail profile origin,
        the centreline tangent, the in-plane direction towards the gauge side and the track
        plane's upward normal.
        """
        s = jnp.asarray(s, dtype=float)
        side = jnp.broadcast_to(jnp.asarray(side), s.shape)

        def one(s1, side1):
            channels = self._frame_channels(s1, side1)
            rot = track_rotation(channels[0], channels[1])
            sign = jnp.where(side1 == 0, 1.0, -1.0)
            r = channels[2:5] + rot[:, 1] * (sign * self.rail_offset + channels[5]) + rot[:, 2] * channels[6]
            return r, rot[:, 0], -sign * rot[:, 1], rot[:, 2]

        flat = jax.vmap(one)(s.reshape(-1), side.reshape(-1))
        return tuple(v.reshape(s.shape + (3,)) for v in flat)

    @property
    def tangent(self):
        """Rail tangents at the nodes, (2, n, 3)."""
        return self._node_frames()[1]

    @property
    def normal(self):
        """In-plane directions towards each rail's gauge side at the nodes, (2, n, 3)."""
        return self._node_frames()[2]

    @property
    def binormal(self):
        """Track plane normals at the nodes, (2, n, 3)."""
        return self._node_frames()[3]

    def _node_frames(self):
        s = self.s_start + self.spacing * jnp.arange(self.num_nodes)
        s2 = jnp.stack([s, s])
        side = jnp.stack([jnp.zeros(self.num_nodes, int), jnp.ones(self.num_nodes, int)])
        return self.rail_frame(s2, side)

    def profile_axes(self, s, side):
        """Directions, in track coordinates, of the rail profile's `y` (field side) and `z`
        (down) axes at `s`: `(-n, -b)`, each `s.shape + (3,)`."""
        _, _, n, b = self.rail_frame(s, side)
        return -n, -b

    def nearest_s(self, point, side, s_hint=None):
        """Arc length of the rail point nearest to `point` (3,) on rail `side`.

        Without `s_hint` the nearest grid node is found over the whole database (an
        argmin, for initial guesses); with `s_hint` [m] (an arc length near the point, e.g.
        the wheelset's own) the search starts there and needs no pass over the database.
        Both are refined by projections onto the rail line.
        """
        if s_hint is None:
            rows = self.position[side]
            j = jnp.argmin(jnp.sum((rows - point) ** 2, axis=-1))
            s = self.s_start + self.spacing * j
            passes = 2
        else:
            s = jnp.asarray(s_hint, dtype=float)
            passes = 3
        for _ in range(passes):
            r, t, _, _ = self.rail_frame(s, side)
            s = s + jnp.dot(point - r, t)
        return s


def rail_origin_offset(rail: Profile, gauge: float = 1.435, gauge_depth: float = 0.014) -> float:
    """Lateral distance [m] of the rail profile origin from the track centreline that gives
    the track gauge `gauge` [m] measured `gauge_depth` [m] below the top of the rail.

    Uses the rail's gauge point `y_g < 0` (profile coordinates) from
    `wheelrail_jax.profiles.gauge_point`: offset = gauge / 2 - y_g.
    """
    from .profiles import gauge_point

    _check_positive(gauge=gauge, gauge_depth=gauge_depth)
    if not 1.0 < gauge < 2.0:
        raise ValueError(f"track gauge must be given in metres (1 ... 2 m), got {gauge}")
    y_g = float(gauge_point(rail, depth=gauge_depth))
    return gauge / 2.0 - y_g


def _check_positive(**values):
    for name, value in values.items():
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be positive and finite, got {value}")


def _irregularity(values, n: int, name: str) -> np.ndarray:
    """Irregularity array (n,) or (2, n) -> (2, n)."""
    if values is None:
        return np.zeros((2, n))
    arr = np.asarray(values, dtype=float)
    if arr.shape == (n,):
        arr = np.broadcast_to(arr, (2, n))
    if arr.shape != (2, n):
        raise ValueError(
            f"{name} must have shape ({n},) or (2, {n}) (one value per grid point, "
            f"or per rail and grid point), got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains non-finite values")
    if np.max(np.abs(arr)) > 0.1:
        raise ValueError(f"{name} exceeds 0.1 m: irregularities must be given in metres")
    return np.array(arr)


def _build(
    rail: Profile,
    s: np.ndarray,
    centre: np.ndarray,
    heading: np.ndarray,
    curvature: np.ndarray,
    bank: np.ndarray,
    rail_offset: float,
    lateral_irregularity,
    vertical_irregularity,
) -> RailDatabase:
    n = s.size
    spacing = float(s[1] - s[0])
    irregularity = np.stack(
        [
            _irregularity(lateral_irregularity, n, "lateral_irregularity"),
            _irregularity(vertical_irregularity, n, "vertical_irregularity"),
        ],
        axis=1,
    )
    slope = np.gradient(irregularity, spacing, axis=-1)
    # Rail origins at the nodes (exact: the interpolants pass through the nodes).
    left = np.stack([-np.sin(heading) * np.cos(bank), np.cos(heading) * np.cos(bank), np.sin(bank)], -1)
    up = np.stack([np.sin(heading) * np.sin(bank), -np.cos(heading) * np.sin(bank), np.cos(bank)], -1)
    positions = [
        centre + (sign * rail_offset + irregularity[k, 0])[:, None] * left + irregularity[k, 1][:, None] * up
        for k, sign in enumerate(SIDE_SIGNS)
    ]
    return RailDatabase(
        rail=rail,
        s_start=host_array(float(s[0])),
        spacing=host_array(spacing),
        centre=host_array(centre),
        heading=host_array(heading),
        curvature=host_array(curvature),
        bank=host_array(bank),
        bank_rate=host_array(np.gradient(bank, spacing)),
        irregularity=host_array(irregularity),
        irregularity_slope=host_array(slope),
        position=host_array(np.stack(positions)),
        rail_offset=host_array(float(rail_offset)),
    )


def _grid(length: float, spacing: float, s_start: float) -> np.ndarray:
    _check_positive(length=length, spacing=spacing)
    n = int(round(length / spacing)) + 1
    if n < 2:
        raise ValueError(f"track length {length} m must hold at least one grid spacing {spacing} m")
    if n > 2_000_000:
        raise ValueError(f"{n} grid points requested; use a coarser spacing")
    return s_start + spacing * np.arange(n)


def _resolve_offset(rail, rail_offset, gauge, gauge_depth) -> float:
    if not isinstance(rail, Profile) or rail.kind != "rail":
        raise ValueError("rail must be a rail Profile (kind='rail')")
    if rail_offset is None:
        return rail_origin_offset(rail, gauge, gauge_depth)
    _check_positive(rail_offset=rail_offset)
    if not 0.5 < rail_offset < 1.0:
        raise ValueError(f"rail_offset must be in metres (0.5 ... 1 m), got {rail_offset}")
    return float(rail_offset)


def tangent_track(
    rail: Profile,
    *,
    gauge: float = 1.435,
    gauge_depth: float = 0.014,
    rail_offset: float | None = None,
    length: float = 100.0,
    spacing: float = 0.5,
    s_start: float = -10.0,
    lateral_irregularity=None,
    vertical_irregularity=None,
) -> RailDatabase:
    """Straight, level track along +x, centreline at y = z = 0 (rail tops at z = 0).

    **Arguments:**

    - `rail`: rail `Profile` (with its inclination, e.g. `uic60(cant=1/40)`).
    - `gauge` [m], `gauge_depth` [m]: track gauge and its measuring depth below the rail
      top (1.435 m, 0.014 m); used unless `rail_offset` [m] (distance of the profile origins
      from the centreline) is given.
    - `length`, `spacing`, `s_start` [m]: the database grid `s_start + j spacing`.
    - `lateral_irregularity`, `vertical_irregularity` [m]: optional alignment and level
      irregularities on the grid, shape (n,) for both rails or (2, n) per rail (left,
      right); added along the track's left and up directions.
    """
    offset = _resolve_offset(rail, rail_offset, gauge, gauge_depth)
    s = _grid(length, spacing, s_start)
    centre = np.stack([s, np.zeros_like(s), np.zeros_like(s)], axis=-1)
    zeros = np.zeros_like(s)
    return _build(rail, s, centre, zeros, zeros, zeros, offset, lateral_irregularity,
                  vertical_irregularity)


def curved_track(
    rail: Profile,
    *,
    radius: float,
    transition_in: float,
    curve_length: float,
    transition_out: float | None = None,
    cant: float = 0.0,
    cant_base: float = 1.5,
    tangent_before: float = 20.0,
    tangent_after: float = 20.0,
    gauge: float = 1.435,
    gauge_depth: float = 0.014,
    rail_offset: float | None = None,
    spacing: float = 0.5,
    lateral_irregularity=None,
    vertical_irregularity=None,
) -> RailDatabase:
    """Tangent - clothoid - circular curve - clothoid - tangent, with superelevation.

    The centreline starts at the origin heading +x; `s = 0` is the start of the entry
    transition (the database begins at `s = -tangent_before`). In the clothoids the
    curvature and the cant vary linearly with `s`.

    **Arguments:**

    - `radius` [m]: curve radius, positive for a curve to the left, negative to the right;
      |radius| >= 50 m.
    - `transition_in`, `transition_out` [m]: clothoid lengths (`transition_out` defaults to
      `transition_in`); zero gives an abrupt change of curvature.
    - `curve_length` [m]: length of the circular arc.
    - `cant` [m]: superelevation, the height of the outer rail above the inner one measured
      over `cant_base` [m] (1.5 m); the track plane is rotated by asin(cant / cant_base)
      about the centreline, the outer rail raised.
    - `tangent_before`, `tangent_after` [m]: straight track around the curve.
    - `gauge`, `gauge_depth`, `rail_offset`, `spacing`, irregularities: as in
      `tangent_track`.
    """
    if transition_out is None:
        transition_out = transition_in
    if not np.isfinite(radius) or abs(radius) < 50.0:
        raise ValueError(f"curve radius must satisfy |radius| >= 50 m, got {radius}")
    for name, value in dict(
        transition_in=transition_in,
        transition_out=transition_out,
        curve_length=curve_length,
        tangent_before=tangent_before,
        tangent_after=tangent_after,
        cant=cant,
    ).items():
        if not (np.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be non-negative and finite, got {value}")
    _check_positive(cant_base=cant_base)
    if cant >= 0.25 * cant_base:
        raise ValueError(f"cant {cant} m is implausibly large for cant_base {cant_base} m (metres?)")
    offset = _resolve_offset(rail, rail_offset, gauge, gauge_depth)
    total = tangent_before + transition_in + curve_length + transition_out + tangent_after
    s = _grid(total, spacing, -tangent_before)
    curvature_max = 1.0 / radius
    bank_max = -np.sign(radius) * np.arcsin(cant / cant_base)

    def shape(x):
        """Ramp 0 -> 1 -> 0 over the transitions and the arc (fraction of full curvature)."""
        e1 = transition_in
        e2 = e1 + curve_length
        e3 = e2 + transition_out
        ramp_in = np.clip(x / e1, 0.0, 1.0) if e1 > 0 else (x >= 0).astype(float)
        ramp_out = np.clip((e3 - x) / transition_out, 0.0, 1.0) if transition_out > 0 else (x <= e3).astype(float)
        return np.where(x < e2, ramp_in, ramp_out) * (x >= 0) * (x <= e3)

    # Heading and position integrated on a fine sub-grid (Simpson per sub-interval).
    sub = 16
    fine = np.linspace(s[0], s[-1], (s.size - 1) * sub + 1)
    kappa = curvature_max * shape(fine)
    heading_fine = np.concatenate([[0.0], np.cumsum(0.5 * (kappa[1:] + kappa[:-1]) * np.diff(fine))])
    # The clothoid's heading is exactly quadratic; trapezoid on the fine grid is enough
    # (error ~ h^2 kappa' < 1e-9 rad); positions by Simpson on midpoints.
    h = np.diff(fine)
    mid_heading = heading_fine[:-1] + 0.5 * h * kappa[:-1] + h**2 * (kappa[1:] - kappa[:-1]) / 8.0
    dx = h / 6.0 * (np.cos(heading_fine[:-1]) + 4 * np.cos(mid_heading) + np.cos(heading_fine[1:]))
    dy = h / 6.0 * (np.sin(heading_fine[:-1]) + 4 * np.sin(mid_heading) + np.sin(heading_fine[1:]))
    x = np.concatenate([[0.0], np.cumsum(dx)])
    y = np.concatenate([[0.0], np.cumsum(dy)])
    # Shift so that s = 0 (start of the transition) is at the origin.
    i0 = np.argmin(np.abs(fine))
    x, y = x - x[i0], y - y[i0]
    centre_fine = np.stack([x, y, np.zeros_like(x)], axis=-1)
    centre = centre_fine[::sub]
    heading = heading_fine[::sub]
    bank = bank_max * shape(s)
    return _build(rail, s, centre, heading, curvature_max * shape(s), bank, offset,
                  lateral_irregularity, vertical_irregularity)
