"""Undeformed distance on strips around the contact point (paper §4.2, eq. 22-31, Fig. 5-6).

The contact-patch frame has its origin at the wheel contact point Q, `y_c` along the wheel's
lateral tangent (field side -> gauge side) and `g` along the rail normal n_c (out of the rail
into the wheel); the rail point P lies at (0, delta). Each body's profile, written in its own
profile coordinates (y, z) (docs/conventions.md: y towards the field side, z downwards), is
mapped into that plane by a 2x2 matrix

    [y_c, g]^T = M @ [y - y_ref, z(y) - z(y_ref)]^T,

the (y_c, g) rows of B = A_cp^-1 A_w A_w^side of eq. 24 restricted to the profile plane. For
the paper's profile coordinates (u, f) = (-y, -z) the same matrix acts on the negated deltas,
so `M = -B[1:3, 1:3]`. With `frame` (columns x_c, y_c, n_c) and `axes` (3x2: the directions of
the profile's y and z axes in track coordinates) M = frame[:, 1:3]^T @ axes
(`profile_to_patch_map`). The rail uses its **own** axes (the paper writes the wheel's B in
eq. 28-30 for both bodies; with the rail's own profile axes the rail points are placed exactly
when the wheel is rolled or yawed relative to the rail).

For every strip y_i eq. 25 (wheel) and eq. 29 (rail), `M[0] @ [dy, dz(y)] = y_i`, are solved
for the profile coordinate y by a fixed number of Newton iterations, vectorised over the
strips, from the root of the profile's osculating parabola at the reference point, and
eq. 26/30 give the ordinates. The derivatives of the solved coordinates are those of the
implicit function at the solution (the Newton loop is not differentiated). The undeformed
distance (eq. 31) is

    g_und(y_i) = g_w(y_i) - g_r(y_i) + delta = g_w(y_i) - (g_r(y_i) - delta),

which is 0 at y = 0 and does not depend on delta once Q and P are fixed.

Strips: a fixed, uniform grid y_i = i * ds, i = -n ... n, with y = 0 included and
n = ceil(max_half_width / ds) (`strip_grid`), so every array size is static.
"""

from __future__ import annotations

import functools
import math

import equinox as eqx
import jax
import jax.numpy as jnp

from ..geometry import profile_values
from ..profiles import Profile

__all__ = [
    "strip_count",
    "strip_grid",
    "profile_to_patch_map",
    "solve_profile_strips",
    "undeformed_distance",
    "LimitingStrips",
    "limiting_strips",
]

# Newton iterations (profile evaluations) for eq. 25/29 from the osculating-parabola start,
# the last one applied to z along its tangent; tests/test_strips.py checks the result to
# 1e-10 m on circles inclined by up to 1.1 rad (flange contact) over +-15 mm. On S1002 on
# UIC50 1:20 and UIC60 1:40 (tread and flange zones, shifts 0-7.5 mm, 50 um below rigid
# contact) two agree with twelve to 2.7e-16 m where g_und < 30 um, to 1.2e-9 m where it is
# below 0.1 mm and to 1.6e-5 m where it is below 1 mm (three: 6.5e-18, 6.5e-18, 4.4e-7 m);
# static results move by at most 2e-13 relative against three, and a compiled loop of
# `evaluate_contacts` for two wheelsets takes 100 instead of 108 us (2026-12-18).
DEFAULT_NEWTON_ITERATIONS = 2


def strip_count(ds: float, max_half_width: float) -> int:
    """Number n of strips on each side of y = 0: the grid has 2n + 1 strips.

    **Arguments:**

    - `ds`: strip width Delta s [m] (> 0).
    - `max_half_width`: largest distance [m] from the contact point that a patch may reach
      on either side (the documented maximum patch width is twice this).

    **Raises** `ValueError` for non-positive or inconsistent values.
    """
    ds = float(ds)
    max_half_width = float(max_half_width)
    if not (math.isfinite(ds) and ds > 0.0):
        raise ValueError(f"strip width ds must be a positive length [m], got {ds}")
    if not (math.isfinite(max_half_width) and max_half_width > ds):
        raise ValueError(
            f"max_half_width must exceed the strip width ds={ds} m, got {max_half_width} m"
        )
    if ds > 5e-3:
        raise ValueError(f"strip width ds={ds} m is too coarse (was millimetres given?)")
    return int(math.ceil(max_half_width / ds - 1e-9))


def strip_grid(ds: float, max_half_width: float):
    """Strip centres y_i = i ds, i = -n ... n [m], shape `(2n + 1,)`, y = 0 at index n."""
    n = strip_count(ds, max_half_width)
    return jnp.arange(-n, n + 1, dtype=jnp.float64) * ds


def profile_to_patch_map(frame, axes):
    """The 2x2 map M from profile (dy, dz) deltas to contact-patch (y_c, g) coordinates.

    **Arguments:**

    - `frame`: contact frame, shape `(..., 3, 3)`, columns x_c, y_c, n_c in track coordinates.
    - `axes`: shape `(..., 3, 2)`, directions in track coordinates of the profile's y and z
      axes at the contact point (wheel or rail).

    **Returns:** M, shape `(..., 2, 2)`: rows (y_c, n_c) . axes (eq. 24 in the profile plane).
    """
    return jnp.swapaxes(frame[..., :, 1:3], -1, -2) @ axes


def solve_profile_strips(profile: Profile, y_ref, patch_map, y_strips, iterations: int):
    """Solve eq. 25 / 29 for one body on every strip and return the ordinate (eq. 26 / 30).

    **Arguments:**

    - `profile`: the body's `Profile`.
    - `y_ref`: profile coordinate [m] of its contact point (Q for the wheel, P for the rail).
    - `patch_map`: 2x2 map M of the module docstring.
    - `y_strips`: strip coordinates y_i [m], shape `(n,)`.
    - `iterations`: number of Newton iterations (static, >= 1), each one profile
      evaluation.

    **Returns:** `(y_profile, g)`: the profile coordinate of each strip point [m] and its
    ordinate g relative to the body's reference point [m], shapes `(n,)`.
    """
    reference = profile_values(profile, y_ref)
    y = _newton_points(profile, y_ref, reference, patch_map, y_strips, iterations)
    z_ref = reference[0]
    m = patch_map
    # The last Newton step moves z along its tangent instead of evaluating the profile
    # again: the difference is of the order of the step squared (below 1e-16 m on patch
    # strips once the previous steps have converged).
    z, step, dz = _newton_step(profile, y_ref, z_ref, m, y_strips, y)
    g = m[1, 0] * (y + step - y_ref) + m[1, 1] * (z + dz * step - z_ref)
    return y + step, g


def _bounded(slope):
    return jnp.where(jnp.abs(slope) > 1e-3, slope, jnp.where(slope >= 0, 1e-3, -1e-3))


def _newton_step(profile, y_ref, z_ref, m, y_strips, y):
    """`(z, step, dz)` of a Newton step for eq. 25 / 29 at the profile coordinates `y`."""
    z, dz = profile.z_and_slope(y)
    lateral = m[0, 0] * (y - y_ref) + m[0, 1] * (z - z_ref)
    return z, -(lateral - y_strips) / _bounded(m[0, 0] + m[0, 1] * dz), dz


@functools.partial(jax.custom_jvp, nondiff_argnums=(5,))
def _newton_points(profile, y_ref, reference, m, y_strips, iterations):
    """The strip points' profile coordinates after `iterations - 1` Newton steps from the
    root of the profile's osculating parabola at the reference point, whose `(z, z', z'')`
    are `reference` (`geometry.profile_values`; a d^2 + b d = y_i
    with b the tangent's projection, ~ +-1: y_c is the wheel's tangent there, solved in
    the cancellation-free form; the linear root where the parabola does not reach the
    strip). The derivative is the implicit function's, dy = -dF / F_y on the residual F
    of eq. 25 / 29 (`_newton_points_jvp`)."""
    z_ref, dz_ref, d2z_ref = reference
    b = _bounded(m[0, 0] + m[0, 1] * dz_ref)
    a = 0.5 * m[0, 1] * d2z_ref
    disc = b * b + 4.0 * a * y_strips
    reach = disc > 0.0
    root = jnp.sqrt(jnp.where(reach, disc, 1.0))
    y0 = y_ref + jnp.where(reach, 2.0 * y_strips / (b + jnp.sign(b) * root), y_strips / b)
    # A trip count that XLA cannot fold: it removes a loop of one trip, and then fuses the
    # start into every element that the evaluation gathers (2.5x an evaluation's time).
    trips = jnp.where(jnp.isnan(y_ref), 0, iterations - 1)
    return jax.lax.while_loop(
        lambda c: c[0] < trips,
        lambda c: (c[0] + 1, c[1] + _newton_step(profile, y_ref, z_ref, m, y_strips, c[1])[1]),
        (0, y0),
    )[1]


@_newton_points.defjvp
def _newton_points_jvp(iterations, primals, tangents):
    profile, y_ref, reference, m, y_strips = primals
    y = _newton_points(profile, y_ref, reference, m, y_strips, iterations)

    def residual(profile, y_ref, reference, m, y_strips):
        z, slope = profile.z_and_slope(y)
        return m[0, 0] * (y - y_ref) + m[0, 1] * (z - reference[0]) - y_strips, slope

    _, residual_dot, slope = jax.jvp(residual, primals, tangents, has_aux=True)
    return y, -residual_dot / _bounded(m[0, 0] + m[0, 1] * slope)


def undeformed_distance(
    wheel: Profile,
    rail: Profile,
    wheel_y,
    rail_y,
    wheel_map,
    rail_map,
    y_strips,
    iterations: int = DEFAULT_NEWTON_ITERATIONS,
):
    """Undeformed distance g_und on the strips (eq. 22-31) for one contact.

    **Arguments:**

    - `wheel`, `rail`: the zone's wheel profile and the rail profile.
    - `wheel_y`, `rail_y`: profile coordinates [m] of Q (wheel) and P (rail).
    - `wheel_map`, `rail_map`: 2x2 maps M from profile deltas to (y_c, g) (module docstring;
      `profile_to_patch_map`), shape `(2, 2)`.
    - `y_strips`: strip coordinates y_i [m] (`strip_grid`), shape `(n,)`.
    - `iterations`: Newton iterations per strip (static).

    **Returns:** `(g_und, on_profiles)`: g_und [m], shape `(n,)` (0 at y = 0), and a bool mask
    telling where both strip points lie on the tabulated profiles (elsewhere the profiles'
    tangent extensions were used).

    Batch with `jax.vmap` over contacts (profiles unbatched).
    """
    yw, gw = solve_profile_strips(wheel, wheel_y, wheel_map, y_strips, iterations)
    yr, gr = solve_profile_strips(rail, rail_y, rail_map, y_strips, iterations)
    on_profiles = wheel.contains(yw) & rail.contains(yr)
    return gw - gr, on_profiles


# Interpenetration assigned beyond the last strip when the limiting strips are switched off:
# a metre of "gap" makes the interpolated edge fall on the last strip itself.
_CUT_OFF = -1.0


class LimitingStrips(eqx.Module):
    """The patch's lateral extent on the strip grid (Fig. 6).

    **Fields** (shapes `(...)` unless stated):

    - `inside`: bool, `(..., n)`, strips of the contiguous patch containing y = 0.
    - `interpenetration`: `(..., n)` [m], eps delta - g_und on the patch strips, continued
      outside them so that its linear interpolant on the grid is positive exactly on
      (y_lower, y_upper) (see `limiting_strips`).
    - `y_lower`, `y_upper` [m]: the patch edges on the y_c axis (the limiting points).
    - `truncated`: bool, the patch reaches the end of the strip array (its true width exceeds
      the maximum patch width; the edge is then the last strip).
    """

    inside: jax.Array
    interpenetration: jax.Array
    y_lower: jax.Array
    y_upper: jax.Array
    truncated: jax.Array


def _one_side(h, y, ds, limiting: bool):
    """Extent on one side of y = 0; `h`, `y` run outwards from the centre strip (index 0)."""
    positive = h > 0.0
    size = h.shape[0]
    # the run of positive strips from the centre: up to the first one that is not
    count = jnp.where(jnp.all(positive), size, jnp.argmin(positive))
    inside = jnp.arange(size) < count
    last = jnp.maximum(count - 1, 0)
    truncated = count == size
    first_out = jnp.minimum(last + 1, size - 1)
    h_last = h[last]
    h_out = h[first_out]
    # Limiting point: linear interpolation of g_und = eps delta between the last strip in
    # contact and the first one outside (paper Fig. 6).
    denom = h_last - h_out
    safe = (denom > 0.0) & ~truncated
    frac = jnp.where(safe, h_last / jnp.where(safe, denom, 1.0), 0.0)
    step = jnp.sign(y[-1] - y[0]) * ds
    edge = y[last] + step * frac if limiting else y[last]
    edge = jnp.where(count > 0, edge, 0.0)
    if limiting:
        # Outside the patch, min(h, h at the first strip out) keeps the interpolant
        # non-positive beyond the limiting point; it equals the running minimum outwards on
        # the two strips after the patch, the only ones an interpolation with a point of the
        # patch reaches (strip intervals, or polar radii Delta r <= Delta s apart), so the
        # patch, its force and their derivatives change continuously when a strip enters.
        continued = jnp.where(inside, h, jnp.minimum(h, jnp.minimum(h_out, 0.0)))
    else:
        continued = jnp.where(inside, h, _CUT_OFF)
    return inside, continued, edge, truncated & (count > 0)


def limiting_strips(y_strips, interpenetration, ds: float, limiting: bool = True):
    """Contiguous patch around y = 0 and its two limiting strips (paper §4.2, Fig. 6).

    A strip is in contact where `h = eps delta - g_und > 0`. The patch is the run of such
    strips that contains y = 0 (a second, separate lobe belongs to another contact). Each
    edge lies where the linear interpolation of g_und between the last strip in contact and
    the first one outside equals eps delta, so the limiting strip between the last strip
    and the edge is narrower than ds and the patch extent is continuous in every input.

    **Arguments:**

    - `y_strips`: strip grid [m], shape `(2n + 1,)` with y = 0 at index n (`strip_grid`).
    - `interpenetration`: `h = eps delta - g_und` [m] on the grid, shape `(2n + 1,)`.
    - `ds`: strip width [m] (static).
    - `limiting`: static; `False` drops the limiting strips (the patch ends on its last
      strip), which makes the patch jump when a strip enters. Only for demonstrating that
      jump (paper §4.2, §7.1.1); never use it in a simulation.

    **Returns:** `LimitingStrips`. No contact (h(0) <= 0): no strip inside, edges 0.
    """
    n = (y_strips.shape[0] - 1) // 2
    # both sides, outwards from the centre strip, in one vectorised evaluation
    sides = jnp.stack([interpenetration[n:], interpenetration[n::-1]])
    grids = jnp.stack([y_strips[n:], y_strips[n::-1]])
    inside, continued, edge, truncated = jax.vmap(
        lambda h, y: _one_side(h, y, ds, limiting))(sides, grids)
    join = lambda v: jnp.concatenate([v[1, :0:-1], v[0]])  # noqa: E731
    return LimitingStrips(
        inside=join(inside),
        interpenetration=join(continued),
        y_lower=edge[1],
        y_upper=edge[0],
        truncated=truncated[0] | truncated[1],
    )
