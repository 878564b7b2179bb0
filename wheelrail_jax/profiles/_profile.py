"""Cross-section profiles as cubic splines evaluable in JAX (paper §3, eq. 8-10, 14-16)."""

from __future__ import annotations

from typing import Literal

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import scipy.interpolate

from .._arrays import host_array

ProfileKind = Literal["wheel", "rail"]

# Valid profile spans (m): CONTACT accepts 5 to 500 mm; anything above 1 m was almost
# certainly given in millimetres.
_MIN_SPAN_M = 5e-3
_MAX_SPAN_M = 0.5


class ProfileError(ValueError):
    """A profile's points or file are malformed."""


class Profile(eqx.Module):
    """A wheel or rail cross-section z(y) as a not-a-knot cubic spline.

    Coordinates (the CONTACT / S1002 right-side convention, for both sides of the track):

    - `y` [m]: lateral, positive towards the **field side**; the flange (wheel) and the
      gauge face (rail) lie at negative `y`.
    - `z` [m]: vertical, positive **downwards**.
      Wheel: radial offset from the nominal rolling circle, so the radius is `r0 + z(y)`
      (the S1002 flange tip has z = +28 mm). Rail: depth below the profile origin (z = 0
      at the top of the rail for the standard rails).

    Outside `[y_min, y_max]` the profile continues along its end tangents (value and
    slope continuous, curvature zero), so Newton iterations that wander off a profile stay
    finite; `contains(y)` tells whether a point is on the real profile.

    Build with `Profile.from_points`, which validates and fits the spline once
    (`not_a_knot_spline`: SciPy, in NumPy; fitting with interpax dispatched and compiled
    some ten small programs per profile, about 1 s of every `wheelrail` call). The spline
    is held as two tables, so that a compiled program gathers from them instead of
    rebuilding them at every evaluation (inside a simulation's loop XLA does not hoist that
    copy out of a `lax.cond`; it cost about 8 us per profile evaluation site on the CPU):
    `rows`, the spline's intervals as rows `[x_i, c3, c2, c1, c0]` (`coefficient_rows`),
    and `buckets`, the interval table of `interval` (`bucket_rows`: each bucket's first
    interval and the knots that may follow it), with its static bucket width
    `interval_step`. Every evaluation (`z`, `dz`, `d2z`, `z_and_slope`, and
    `geometry.profile_values`) goes through them. They are derived together from the
    knots: build a changed profile with `from_points`, never by replacing one field.
    """

    rows: jax.Array
    buckets: jax.Array
    y_min: float = eqx.field(static=True)
    y_max: float = eqx.field(static=True)
    kind: str = eqx.field(static=True)
    interval_step: float = eqx.field(static=True)
    name: str = eqx.field(static=True, default="")

    @classmethod
    def from_points(
        cls,
        y,
        z,
        kind: ProfileKind,
        name: str = "",
    ) -> "Profile":
        """Validate profile points (in metres) and build the spline.

        **Arguments:**

        - `y`, `z`: 1-D arrays of lateral and vertical coordinates [m] in the convention of
          the class docstring. Points may be given in ascending or descending `y`.
        - `kind`: `"wheel"` or `"rail"`.
        - `name`: label used in messages and plots.

        **Raises** `ProfileError` for fewer than 4 points, non-finite values, a `y` that is
        not strictly monotonic, or a span outside 5 mm ... 0.5 m (wrong units).
        """
        if kind not in ("wheel", "rail"):
            raise ProfileError(f"profile kind must be 'wheel' or 'rail', got {kind!r}")
        y = np.asarray(y, dtype=np.float64)
        z = np.asarray(z, dtype=np.float64)
        label = name or kind
        if y.ndim != 1 or z.ndim != 1 or y.shape != z.shape:
            raise ProfileError(f"{label}: y and z must be 1-D arrays of equal length")
        if y.size < 4:
            raise ProfileError(f"{label}: a profile needs at least 4 points, got {y.size}")
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(z))):
            bad = int(np.flatnonzero(~(np.isfinite(y) & np.isfinite(z)))[0])
            raise ProfileError(f"{label}: non-finite coordinate at point {bad}")
        dy = np.diff(y)
        if np.all(dy < 0):
            y, z, dy = y[::-1], z[::-1], -dy[::-1]
        if not np.all(dy > 0):
            bad = int(np.flatnonzero(dy <= 0)[0]) if np.any(dy > 0) else 0
            raise ProfileError(
                f"{label}: lateral coordinates must be strictly monotonic; "
                f"breaks between points {bad} and {bad + 1} (y = {y[bad]:.6g}, {y[bad + 1]:.6g} m)"
            )
        span = float(y[-1] - y[0])
        if span > _MAX_SPAN_M or float(np.ptp(z)) > _MAX_SPAN_M:
            raise ProfileError(
                f"{label}: profile spans {span:.4g} m laterally and {float(np.ptp(z)):.4g} m "
                "vertically; coordinates must be in metres (were millimetres given?)"
            )
        if span < _MIN_SPAN_M:
            raise ProfileError(
                f"{label}: profile spans only {span * 1e3:.4g} mm; at least 5 mm is needed "
                "(were metres given where millimetres were expected?)"
            )
        spline = not_a_knot_spline(y, z)
        start, step, span = _interval_table(y)
        return cls(rows=host_array(coefficient_rows(y, spline.c)),
                   buckets=host_array(bucket_rows(y, start, span)), y_min=float(y[0]),
                   y_max=float(y[-1]), kind=kind, interval_step=step, name=name)

    def interval(self, y_clipped):
        """Index i of the spline interval `[x_i, x_i+1)` holding `y_clipped` (in `[y_min,
        y_max]`; the last interval holds `y_max`): `searchsorted(x, y, "right") - 1`, from
        the bucket table `buckets` (the interval at each bucket's left edge) and at most
        `buckets.shape[1] - 1` comparisons with the following knots. No search loop: on the
        CPU a binary search is a loop of small kernels, and the contact search and the
        strip solver look up an interval at every Newton step."""
        return table_interval(self.buckets, self.y_min, self.interval_step, y_clipped,
                              self.rows.shape[0] - 1)

    def knot_positions(self) -> np.ndarray:
        """The spline's knots y [m] as a NumPy array (K,)."""
        return np.append(np.asarray(self.rows)[:, 0], self.y_max)

    @property
    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """The spline's knots `(y, z)` [m] as NumPy arrays."""
        x = self.knot_positions()
        return x, self._numpy_eval(x)

    def _numpy_eval(self, y, nu: int = 0) -> np.ndarray:
        """NumPy evaluation of z (nu=0), dz (1) or d2z (2) with the same end extension as
        the JAX methods; for construction code that must not trace or compile."""
        x = self.knot_positions()
        y = np.asarray(y, dtype=np.float64)
        yc = np.clip(y, self.y_min, self.y_max)
        i = np.clip(np.searchsorted(x, yc) - 1, 0, x.size - 2)
        value, slope, curvature = cubic_values(np.asarray(self.rows), i, yc)
        if nu == 0:
            return value + slope * (y - yc)
        if nu == 1:
            return slope
        return np.where(y == yc, curvature, 0.0)

    def z_numpy(self, y) -> np.ndarray:
        """z(y) [m] evaluated with NumPy (no tracing), for setup code."""
        return self._numpy_eval(y)

    def _clip(self, y):
        return jnp.clip(y, self.y_min, self.y_max)

    def _values(self, y):
        """`(z, z', z'')` of the spline at `y` clipped to the profile, and the clipped y."""
        yc = self._clip(y)
        return cubic_values(self.rows, self.interval(yc), yc), yc

    def z(self, y):
        """Profile height z(y) [m], linearly extended beyond the ends."""
        return self.z_and_slope(y)[0]

    def dz(self, y):
        """Slope dz/dy [-]."""
        return self._values(y)[0][1]

    def z_and_slope(self, y):
        """`(z(y), dz/dy(y))` with one interval lookup (`interval`) for both (the hot loop
        of the strip solver)."""
        (value, slope, _), yc = self._values(y)
        return value + slope * (y - yc), slope

    def d2z(self, y):
        """Second derivative d2z/dy2 [1/m]; zero beyond the ends."""
        return jnp.where(self.contains(y), self._values(y)[0][2], 0.0)

    def angle(self, y):
        """Tangent angle atan(dz/dy) [rad] (eq. 8 and 14)."""
        return jnp.arctan(self.dz(y))

    def curvature(self, y):
        """Unsigned curvature |z''| / (1 + z'^2)^1.5 [1/m] (eq. 10 and 16)."""
        return jnp.abs(self.signed_curvature(y))

    def signed_curvature(self, y):
        """Signed curvature z'' / (1 + z'^2)^1.5 [1/m] (z downwards: a rail crown is
        positive); zero beyond the ends."""
        (_, slope, second), _ = self._values(y)
        return jnp.where(self.contains(y), second, 0.0) / (1.0 + slope**2) ** 1.5

    def contains(self, y):
        """True where `y` lies on the tabulated profile."""
        return (y >= self.y_min) & (y <= self.y_max)


def not_a_knot_spline(y, z) -> scipy.interpolate.CubicSpline:
    """The profile's cubic spline through `(y, z)` [m] (NumPy arrays, `y` ascending): the
    not-a-knot end conditions, fitted in NumPy so that building a profile compiles
    nothing."""
    return scipy.interpolate.CubicSpline(y, z, bc_type="not-a-knot")


def _interval_table(knots: np.ndarray):
    """Bucket table of `Profile.interval`: buckets of the mean knot spacing (finer where
    that would put more than 4 knots in a bucket), the interval at each bucket's left
    edge (less a guard of 1e-9 of the span against rounding) and the largest number of
    knots within a bucket and its guards."""
    span = float(knots[-1] - knots[0])
    guard = 1e-9 * span
    for buckets in (knots.size, 2 * knots.size, 4 * knots.size, 8 * knots.size):
        step = span / buckets
        edges = knots[0] + step * np.arange(buckets + 1)
        below = np.searchsorted(knots, edges - guard, side="right")
        above = np.searchsorted(knots, edges + guard, side="right")
        count = int(np.max(above[1:] - below[:-1]))
        if count <= 4:
            break
    start = np.clip(below[:-1] - 1, 0, knots.size - 2)
    return tuple(int(v) for v in start), step, max(count, 1)


def bucket_rows(knots, interval_start, span: int):
    """Rows `[start, x_start+1, ..., x_start+span]` of the interval table (`Profile.interval`):
    the interval at each bucket's left edge (as a float, exact) and the knots that may
    follow it within the bucket, so that a lookup gathers one contiguous row (separate
    gathers of the start and of each knot cost 1.7x the time on the CPU). `knots` (K,)
    [m], `interval_start` (buckets,) int, `span`, all NumPy or Python values; a NumPy
    array of shape `(buckets, 1 + span)`."""
    start = np.asarray(interval_start, dtype=np.int64)
    following = np.minimum(start[:, None] + np.arange(1, span + 1), knots.shape[-1] - 1)
    return np.concatenate([start.astype(np.float64)[:, None], np.asarray(knots)[following]],
                          axis=1)


def coefficient_rows(knots, coef):
    """The spline's intervals as rows `[x_i, c3, c2, c1, c0]` (highest power first),
    shape `(K - 1, 5)`, from the knots (K,) and the spline's coefficients (4, K - 1) as NumPy
    arrays: one contiguous row per evaluation (`cubic_values`)."""
    return np.concatenate([np.asarray(knots)[:-1, None], np.asarray(coef).T], axis=1)


def cubic_values(rows, i, y_clipped):
    """`(z, z', z'')` [m, -, 1/m] of the spline interval `i` at `y_clipped`, from
    `coefficient_rows` (one row gather; NumPy arrays give NumPy results); the callers
    continue z linearly beyond the ends."""
    row = rows[i]
    t = y_clipped - row[..., 0]
    c3, c2, c1, c0 = (row[..., k] for k in range(1, 5))
    return (((c3 * t + c2) * t + c1) * t + c0, (3.0 * c3 * t + 2.0 * c2) * t + c1,
            6.0 * c3 * t + 2.0 * c2)


def table_interval(bucket_table, y_min, step, y_clipped, last):
    """`Profile.interval` on arrays (also for `geometry.StackedSplines`): `bucket_table`
    from `bucket_rows`, `y_min` and `step` [m] of the buckets, `last` the index of the
    last real interval."""
    bucket = jnp.clip(jnp.floor((y_clipped - y_min) / step).astype(jnp.int32), 0,
                      bucket_table.shape[0] - 1)
    row = bucket_table[bucket]
    passed = jnp.sum(row[..., 1:] <= y_clipped[..., None], axis=-1)
    return jnp.clip(row[..., 0].astype(jnp.int32) + passed, 0, last)
