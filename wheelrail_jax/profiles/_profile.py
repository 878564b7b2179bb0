"""Cross-section profiles as cubic splines evaluable in JAX (paper §3, eq. 8-10, 14-16)."""

from __future__ import annotations

from typing import Literal

import equinox as eqx
import interpax
import jax.numpy as jnp
import numpy as np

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

    Build with `Profile.from_points`, which validates; the fields are the spline and
    its domain.
    """

    spline: interpax.CubicSpline
    y_min: float = eqx.field(static=True)
    y_max: float = eqx.field(static=True)
    kind: str = eqx.field(static=True)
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
        spline = interpax.CubicSpline(jnp.asarray(y), jnp.asarray(z), bc_type="not-a-knot")
        return cls(spline=spline, y_min=float(y[0]), y_max=float(y[-1]), kind=kind, name=name)

    @property
    def knots(self) -> tuple[np.ndarray, np.ndarray]:
        """The spline's knots `(y, z)` [m] as NumPy arrays."""
        x = np.asarray(self.spline.x)
        return x, self._numpy_eval(x)

    def _numpy_eval(self, y, nu: int = 0) -> np.ndarray:
        """NumPy evaluation of z (nu=0), dz (1) or d2z (2) with the same end extension as
        the JAX methods; for construction code that must not trace or compile."""
        x, c = np.asarray(self.spline.x), np.asarray(self.spline.c)
        y = np.asarray(y, dtype=np.float64)
        yc = np.clip(y, self.y_min, self.y_max)
        i = np.clip(np.searchsorted(x, yc) - 1, 0, x.size - 2)
        t = yc - x[i]
        value = ((c[0, i] * t + c[1, i]) * t + c[2, i]) * t + c[3, i]
        slope = (3.0 * c[0, i] * t + 2.0 * c[1, i]) * t + c[2, i]
        if nu == 0:
            return value + slope * (y - yc)
        if nu == 1:
            return slope
        return np.where(y == yc, 6.0 * c[0, i] * t + 2.0 * c[1, i], 0.0)

    def z_numpy(self, y) -> np.ndarray:
        """z(y) [m] evaluated with NumPy (no tracing), for setup code."""
        return self._numpy_eval(y)

    def _clip(self, y):
        return jnp.clip(y, self.y_min, self.y_max)

    def z(self, y):
        """Profile height z(y) [m], linearly extended beyond the ends."""
        yc = self._clip(y)
        return self.spline(yc) + self.spline(yc, 1) * (y - yc)

    def dz(self, y):
        """Slope dz/dy [-]."""
        return self.spline(self._clip(y), 1)

    def z_and_slope(self, y):
        """`(z(y), dz/dy(y))` with one interval search for both (the hot loop of the strip
        solver); equal to `z` and `dz` to round-off. The search is interpax's (side "right",
        interval i - 1) with JAX's default binary search: on the project's CPU the unrolled
        variant was 5-9x slower from 200 to 2*10^5 points, inside a compiled loop and in
        one call alike."""
        x, c = self.spline.x, self.spline.c
        yc = self._clip(y)
        i = jnp.clip(jnp.searchsorted(x, yc, side="right"), 1,
                     x.shape[0] - 1) - 1
        t = yc - x[i]
        value = ((c[0, i] * t + c[1, i]) * t + c[2, i]) * t + c[3, i]
        slope = (3.0 * c[0, i] * t + 2.0 * c[1, i]) * t + c[2, i]
        return value + slope * (y - yc), slope

    def d2z(self, y):
        """Second derivative d2z/dy2 [1/m]; zero beyond the ends."""
        inside = (y >= self.y_min) & (y <= self.y_max)
        return jnp.where(inside, self.spline(self._clip(y), 2), 0.0)

    def angle(self, y):
        """Tangent angle atan(dz/dy) [rad] (eq. 8 and 14)."""
        return jnp.arctan(self.dz(y))

    def curvature(self, y):
        """Unsigned curvature |z''| / (1 + z'^2)^1.5 [1/m] (eq. 10 and 16)."""
        slope = self.dz(y)
        return jnp.abs(self.d2z(y)) / (1.0 + slope**2) ** 1.5

    def signed_curvature(self, y):
        """Signed curvature z'' / (1 + z'^2)^1.5 [1/m] (z downwards: a rail crown is
        positive)."""
        slope = self.dz(y)
        return self.d2z(y) / (1.0 + slope**2) ** 1.5

    def contains(self, y):
        """True where `y` lies on the tabulated profile."""
        return (y >= self.y_min) & (y <= self.y_max)
