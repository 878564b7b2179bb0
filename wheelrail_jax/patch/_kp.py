"""Kik-Piotrowski contact patch on strips (paper §4.2, eq. 32-33, Fig. 6).

The patch is symmetric about the y_c axis; its leading edge on strip y is (eq. 32)

    x_L(y) = sqrt(2 R_Q (eps delta - g_und(y))),

with R_Q the wheel's rolling radius at Q measured in the contact plane (eq. 33) and eps the
KP penetration scaling (0.55 in the paper; eps = 0.5 is exact for a sphere).

Between strips the squared half-length x_L^2 = 2 R_Q h, h = eps delta - g_und, is
interpolated linearly, which is the paper's linear interpolation of g_und; its zeros are the
limiting points of Fig. 6, so the interpolated edge meets the y_c axis there. Integrals over
y of sqrt(x_L^2) use the exact integral of the square root of that linear interpolant on
every interval (`sqrt_linear_integral`), which is continuous and continuously differentiable
when a strip enters or leaves the patch.

Scaling (`scaling`, static):

- `"constant"`: the paper's eq. 32 with one eps for the whole patch. No single eps
  reproduces a Hertz ellipse: on an elliptic gap the boundary g = eps delta of the exact
  solution needs eps_x = B_x a^2 / delta along the rolling direction and eps_y = A b^2 / delta
  laterally (eps_x + eps_y = 1; 0.5 each only for a circle; formulas.md §3.4), so with
  eps = 0.55 the width of a patch longer than wide (a/b ~ 2 on a tread) comes out
  sqrt(0.55 / eps_y) ~ 15 % too large and its length too small.
- `"ellipticity"`: an extension beyond the paper after CONTACT's KPEC (Vollebregt;
  formulas.md §5.4): an equivalent Hertz problem is built from the patch of eps0 = 0.5
  (lateral curvature A = eps0 delta / w^2, w its half-width; longitudinal 1/(2 R_Q)),
  its semi-axes a, b (eq. 19, prescribed approach delta) give eps_x and eps_y, and every
  strip gets

      eps(y) = clip(eps_x - (eps_x - eps_y) ((y - y_mid) / b)^2, 0, 1),

  y_mid the centre of the eps0 patch. On an elliptic gap the patch is then exactly the Hertz
  ellipse and, since the KP pressure on it is Hertz's, the force of eq. 48 is Hertz's too;
  on a non-elliptic gap it keeps the shape of g_und. `epsilon` is not used.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .._checks import check_range
from .._safe import safe_sqrt
from ..profiles import Profile
from ._hertz import hertz_coefficients
from ._strips import (
    DEFAULT_NEWTON_ITERATIONS,
    limiting_strips,
    strip_count,
    strip_grid,
    undeformed_distance,
)

__all__ = [
    "DEFAULT_EPSILON",
    "SCALINGS",
    "KPPatch",
    "ellipticity_epsilon",
    "kp_patch",
    "kp_patch_from_profiles",
    "rolling_radius_q",
    "sqrt_linear_integral",
    "interpolate_on_strips",
    "MIN_WINDOW_STRIPS",
    "strip_window_half_width",
    "strip_windows",
]

DEFAULT_EPSILON = 0.55
# A strip window narrower than ten strips cannot hold a patch worth resolving.
MIN_WINDOW_STRIPS = 10
SCALINGS = ("constant", "ellipticity")
# Scaling of the patch that defines the equivalent Hertz problem (exact for a circle).
_EPSILON_HERTZ = 0.5


def rolling_radius_q(wheel: Profile, wheel_y, nominal_radius):
    """R_Q of eq. 33: the wheel radius at Q divided by the cosine of the profile slope.

    With the paper's f_w = -(r0 + z_w(y)): R_Q = -f_w sqrt(1 + f_w'^2)
    = (r0 + z_w(y_Q)) sqrt(1 + z_w'(y_Q)^2) [m].

    **Arguments:** `wheel` profile, `wheel_y` = y_Q [m], `nominal_radius` r0 [m].
    """
    return (nominal_radius + wheel.z(wheel_y)) * jnp.sqrt(1.0 + wheel.dz(wheel_y) ** 2)


def sqrt_linear_integral(u, width):
    """Exact integrals of sqrt(max(l, 0)) over the intervals between consecutive nodes of `u`
    (last axis), l linear on each interval of length `width` from u_k to u_k+1:
    `(2/3) width (P(u_k+1) - P(u_k)) / (u_k+1 - u_k)`, P(u) = max(u, 0)^1.5, written without
    cancellation and with finite gradients everywhere (also u_k = u_k+1 and zeros); each
    node's root is computed once. Returns shape `u.shape[:-1] + (n - 1,)`.
    """
    pos = u > 0.0
    root = safe_sqrt(u, pos)
    a, b, sa, sb = u[..., :-1], u[..., 1:], root[..., :-1], root[..., 1:]
    pa, pb = pos[..., :-1], pos[..., 1:]
    both = pa & pb
    one = pa ^ pb
    # both > 0: (b^1.5 - a^1.5)/(b - a) = (a + sqrt(ab) + b)/(sqrt(a) + sqrt(b));
    # one end in contact: the root lies inside, P(end in contact) / |b - a|. One division.
    numerator = jnp.where(both, a + sa * sb + b, jnp.where(one, a * sa + b * sb, 0.0))
    denominator = jnp.where(both, sa + sb, jnp.where(one, jnp.abs(b - a), 1.0))
    return (2.0 / 3.0) * width * (numerator / denominator)


def interpolate_on_strips(values, y, ds: float, outside=-1.0):
    """Linear interpolation of grid `values` (shape `(2n + 1,)`, uniform step `ds`, y = 0 at
    index n) at points `y` (any shape) by direct indexing; `outside` beyond the grid."""
    m = values.shape[0]
    n = (m - 1) // 2
    t = y / ds + n
    k = jnp.clip(jnp.floor(t), 0, m - 2).astype(jnp.int32)
    frac = t - k
    v = values[k] * (1.0 - frac) + values[k + 1] * frac
    return jnp.where((t >= 0.0) & (t <= m - 1), v, outside)


class KPPatch(eqx.Module):
    """A Kik-Piotrowski contact patch on a uniform strip grid (eq. 32), one contact
    (leading axes `(...)` when batched).

    **Fields:**

    - `y`: strip centres [m], `(..., n)`, y = 0 (the contact point Q) at index n // 2.
    - `g_und`: undeformed distance (eq. 31) [m], `(..., n)`.
    - `x_lead_sq`: x_L^2 = 2 R_Q h [m^2] on the grid, `(..., n)`: positive on the patch
      strips and continued outside them (`limiting_strips`) so that its linear interpolant
      is positive exactly between the limiting points.
    - `x_lead`: x_L(y_i) [m], `(..., n)`, 0 off the patch.
    - `inside`: bool `(..., n)`, strips of the patch.
    - `y_lower`, `y_upper`: the limiting points [m] (patch edges on y_c; y_lower <= 0 <= y_upper).
    - `x_lead_0`: x_L(0) [m], the half-length at Q.
    - `area`: patch area A_cp = 2 int x_L dy [m^2].
    - `length`: overall extent in x_c, 2 max_i x_L(y_i) [m]; `width`: y_upper - y_lower [m].
    - `delta`: penetration [m]; `rolling_radius`: R_Q [m].
    - `epsilon`: KP scaling on every strip [-], `(..., n)` (constant, or eps(y) with the
      ellipticity scaling); the patch is where g_und < epsilon delta.
    - `in_contact`: bool, delta > 0 and a non-empty patch.
    - `truncated`: bool, the patch (or, with the ellipticity scaling, its eps0 = 0.5
      patch) reaches the end of the strip array (wider than the maximum patch width): its
      extent, force and SDEC are then underestimated.
    - `off_profile`: bool, a patch strip used a profile's tangent extension (the patch
      reaches beyond a profile's tabulated end).
    - `ds`: strip width [m] (static).
    """

    y: jax.Array
    g_und: jax.Array
    x_lead_sq: jax.Array
    x_lead: jax.Array
    inside: jax.Array
    y_lower: jax.Array
    y_upper: jax.Array
    x_lead_0: jax.Array
    area: jax.Array
    length: jax.Array
    width: jax.Array
    delta: jax.Array
    rolling_radius: jax.Array
    epsilon: jax.Array
    in_contact: jax.Array
    truncated: jax.Array
    off_profile: jax.Array
    ds: float = eqx.field(static=True)

    def x_lead_sq_at(self, y):
        """Interpolated x_L(y)^2 [m^2] at `y` [m] (any shape; negative off the patch)."""
        return interpolate_on_strips(self.x_lead_sq, y, self.ds)

    def x_lead_at(self, y):
        """Interpolated leading edge x_L(y) [m] at `y` (0 off the patch)."""
        return safe_sqrt(self.x_lead_sq_at(y))


def ellipticity_epsilon(y_strips, g_und, delta, rolling_radius, *, ds: float):
    """The strip-wise scaling eps(y) of the `"ellipticity"` scaling (module docstring).

    **Arguments:** `y_strips` (strip grid [m]), `g_und` [m] on it, `delta` [m], `rolling_radius`
    R_Q [m], `ds` [m] (static), as for `kp_patch`.

    **Returns:** eps(y) [-], shape `(2n + 1,)`, in [0, 1]; eps0 = 0.5 everywhere without
    contact. Continuous in every input (the eps0 patch has limiting strips too).
    """
    return _ellipticity_epsilon(y_strips, g_und, delta, rolling_radius, ds)[0]


def _ellipticity_epsilon(y_strips, g_und, delta, rolling_radius, ds):
    """`ellipticity_epsilon` and whether its eps0 patch reached the end of the strips."""
    delta = jnp.asarray(delta, dtype=jnp.float64)
    base = limiting_strips(y_strips, _EPSILON_HERTZ * delta - g_und, ds)
    half = 0.5 * (base.y_upper - base.y_lower)
    y_mid = 0.5 * (base.y_upper + base.y_lower)
    ok = (delta > 0.0) & (half > 0.0)
    safe_delta = jnp.where(ok, delta, 1.0)
    safe_half = jnp.where(ok, half, 1.0)
    lateral = _EPSILON_HERTZ * safe_delta / safe_half**2
    longitudinal = 0.5 / rolling_radius
    m, n, r = hertz_coefficients(lateral, longitudinal)
    # Hertz at approach delta: a = m c0, b = n c0, delta = r (A + B) c0^2 (eq. 19)
    approach = r * (lateral + longitudinal)
    eps_x = longitudinal * m**2 / approach
    eps_y = lateral * n**2 / approach
    b = n * jnp.sqrt(safe_delta / approach)
    eps = jnp.clip(eps_x - (eps_x - eps_y) * ((y_strips - y_mid) / b) ** 2, 0.0, 1.0)
    return jnp.where(ok, eps, _EPSILON_HERTZ), ok & base.truncated


def kp_patch(
    y_strips,
    g_und,
    delta,
    rolling_radius,
    epsilon=DEFAULT_EPSILON,
    *,
    ds: float,
    on_profiles=None,
    limiting: bool = True,
    scaling: str = "constant",
) -> KPPatch:
    """KP patch (eq. 32) from the undeformed distance on strips, for one contact.

    **Arguments:**

    - `y_strips`: strip grid [m], shape `(2n + 1,)` (`strip_grid(ds, max_half_width)`).
    - `g_und`: undeformed distance [m] on the grid (`undeformed_distance`).
    - `delta`: penetration [m] (eq. 21); `delta <= 0` gives an empty patch.
    - `rolling_radius`: R_Q [m] (eq. 33, `rolling_radius_q`).
    - `epsilon`: KP scaling [-] (default 0.55; not used with `scaling="ellipticity"`).
    - `ds`: strip width [m] (static, keyword).
    - `on_profiles`: optional bool mask from `undeformed_distance`.
    - `limiting`: static; `False` drops the limiting strips (only for demonstrating the
      resulting jumps, see `limiting_strips`).
    - `scaling`: static, `"constant"` (the paper's eq. 32) or `"ellipticity"` (eps(y) that
      reproduces Hertz ellipses, module docstring).

    **Returns:** `KPPatch`, differentiable in `g_und`, `delta`, `rolling_radius` and
    `epsilon`. Batch with `jax.vmap`.
    """
    if scaling not in SCALINGS:
        raise ValueError(f"scaling must be one of {SCALINGS}, got {scaling!r}")
    if scaling == "constant":
        check_range("KP scaling epsilon", epsilon, 0.0, 1.0, low_open=True)
        eps = jnp.broadcast_to(jnp.asarray(epsilon, dtype=jnp.float64), g_und.shape)
        base_truncated = False
    else:
        eps, base_truncated = _ellipticity_epsilon(y_strips, g_und, delta, rolling_radius, ds)
    h = eps * delta - g_und
    ext = limiting_strips(y_strips, h, ds, limiting)
    two_r = 2.0 * rolling_radius
    q = two_r * ext.interpenetration
    inside = ext.inside
    x_lead = safe_sqrt(q, inside & (q > 0.0))
    n = (y_strips.shape[0] - 1) // 2
    x_lead_0 = safe_sqrt(q[n])
    # Area: exact integral of the square root of the interpolated x_L^2 on each interval.
    # Outside the patch the continued values are <= 0 and contribute nothing; with the
    # limiting strips switched off the cut-off makes the last interval vanish.
    area = 2.0 * jnp.sum(sqrt_linear_integral(q, ds))
    in_contact = (delta > 0.0) & (x_lead_0 > 0.0)
    off = jnp.zeros((), bool) if on_profiles is None else jnp.any(inside & ~on_profiles)
    zero = jnp.zeros_like(x_lead_0)
    return KPPatch(
        y=y_strips,
        g_und=g_und,
        x_lead_sq=q,
        x_lead=x_lead,
        inside=inside,
        y_lower=jnp.where(in_contact, ext.y_lower, zero),
        y_upper=jnp.where(in_contact, ext.y_upper, zero),
        x_lead_0=x_lead_0,
        area=jnp.where(in_contact, area, zero),
        length=2.0 * jnp.max(x_lead),
        width=jnp.where(in_contact, ext.y_upper - ext.y_lower, zero),
        delta=jnp.asarray(delta, dtype=jnp.float64),
        rolling_radius=jnp.asarray(rolling_radius, dtype=jnp.float64),
        epsilon=eps,
        in_contact=in_contact,
        truncated=in_contact & (ext.truncated | base_truncated),
        off_profile=in_contact & off,
        ds=float(ds),
    )


def strip_windows(ds: float, max_half_width: float, window, name: str = "strip window"
                  ) -> tuple[float, ...]:
    """The strip windows [m] tried in turn (`normal.kp_contacts`): `window` is a half-width,
    a tuple (or list) of increasing half-widths, or None (the full grid). Each is checked as by
    `strip_window_half_width`; a window as wide as `max_half_width` is the full grid, the
    last level. Raises ValueError naming `name`."""
    widths = tuple(window) if isinstance(window, (tuple, list)) else (window,)
    if not widths or (len(widths) > 1 and None in widths):
        raise ValueError(f"{name} must be a half-width, increasing half-widths [m] or None, "
                         f"got {window!r}")
    levels = tuple(strip_window_half_width(ds, max_half_width, w, name) for w in widths)
    if any(b <= a for a, b in zip(levels, levels[1:])):
        raise ValueError(f"{name} half-widths must increase, got {window!r}")
    narrower = tuple(w for w in levels if w < max_half_width)
    return narrower + ((float(max_half_width),) if len(narrower) < len(levels) else ())


def strip_window_half_width(ds: float, max_half_width: float, window: float | None,
                            name: str = "strip window") -> float:
    """The half-width [m] of the strips evaluated: `window`, or `max_half_width` (the full
    grid) for None. Raises ValueError (static; its message names the window `name`) unless
    the window holds at least `MIN_WINDOW_STRIPS` strips of width `ds` [m] and is no wider
    than `max_half_width` [m]."""
    if window is None:
        return float(max_half_width)
    window = float(window)
    if not MIN_WINDOW_STRIPS * ds <= window <= max_half_width:
        raise ValueError(
            f"{name} {window} m must lie in [{MIN_WINDOW_STRIPS} ds, max_half_width] = "
            f"[{MIN_WINDOW_STRIPS * ds}, {max_half_width}] m"
        )
    return window


def kp_patch_from_profiles(
    wheel: Profile,
    rail: Profile,
    wheel_y,
    rail_y,
    wheel_map,
    rail_map,
    delta,
    rolling_radius,
    epsilon=DEFAULT_EPSILON,
    *,
    ds: float = 1e-4,
    max_half_width: float = 0.02,
    iterations: int = DEFAULT_NEWTON_ITERATIONS,
    limiting: bool = True,
    scaling: str = "constant",
    window: float | None = None,
) -> KPPatch:
    """Strips (eq. 22-31) and KP patch (eq. 32) in one call, for one contact.

    **Arguments:**

    - `wheel`, `rail`: the zone's wheel profile and the rail profile (`Profile`).
    - `wheel_y`, `rail_y`: profile coordinates [m] of Q and P.
    - `wheel_map`, `rail_map`: 2x2 maps from profile (dy, dz) deltas to contact-patch
      (y_c, g) coordinates (`profile_to_patch_map`; the rail uses its own axes).
    - `delta`: penetration [m]; `rolling_radius`: R_Q [m]; `epsilon` [-].
    - `ds`: strip width Delta s [m] (static, default 0.1 mm).
    - `max_half_width`: largest patch extent [m] on either side of Q (static, default
      20 mm: the maximum patch width is 40 mm); a patch reaching it is flagged `truncated`.
    - `iterations`: Newton iterations for eq. 25/29 (static).
    - `limiting`, `scaling`: static, see `kp_patch`.
    - `window`: static half-width [m] of the strip window actually evaluated (default
      `max_half_width`): the strips are the same grid `y_i = i ds`, only fewer of them,
      so a patch inside the window gives the same results as on the full grid (the patch
      is the strip run containing Q plus the limiting strips, eq. 32 and Fig. 6). A patch
      reaching the window's end is flagged `truncated`; `normal.kp_contacts` then
      recomputes the batch on the full `max_half_width` grid.

    **Returns:** `KPPatch`.
    """
    strip_count(ds, max_half_width)
    y = strip_grid(ds, strip_window_half_width(ds, max_half_width, window))
    g_und, on_profiles = undeformed_distance(
        wheel, rail, wheel_y, rail_y, wheel_map, rail_map, y, iterations
    )
    return kp_patch(
        y, g_und, delta, rolling_radius, epsilon, ds=ds, on_profiles=on_profiles,
        limiting=limiting, scaling=scaling,
    )

