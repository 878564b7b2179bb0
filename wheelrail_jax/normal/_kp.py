"""Kik-Piotrowski normal contact (paper §5.2, eq. 44-50, Fig. 7).

Pressure (eq. 44), semi-elliptic along the rolling direction on every strip:

    p(x, y) = p0 sqrt(x_L(y)^2 - x^2) / x_L(0).

The load follows from requiring the elastic approach at Q (the point of maximum
interpenetration) to equal delta (Boussinesq, both bodies). In polar coordinates centred at Q
(x = r sin(theta), y = r cos(theta), eq. 47) the 1/r kernel cancels and, over the half plane
x >= 0 (the patch is symmetric about the y_c axis), eq. 48 reads

    N = pi E delta / (2 (1 - nu^2)) * int int r S dr dtheta / int int S dr dtheta,
    S(r, theta) = sqrt(x_L(r cos theta)^2 - (r sin theta)^2),

and p0 = pi E delta x_L(0) / (2 (1 - nu^2)) / (2 int int S dr dtheta) (eq. 45; the full-plane
integral is twice the half-plane one). pi E / (2 (1 - nu^2)) = pi E* with
E* = `Material.contact_modulus`.

Quadrature (eq. 49): rays theta_i = i dtheta, i = 0 ... N_theta, N_theta = pi / dtheta
(rounded up to an integer, the step then shrinks to pi / N_theta), combined by the trapezoidal
rule (end weights 1/2: on the symmetric patch this is the periodic trapezoidal rule over the
full circle); radii r_j = j dr, j = 0 ... N_r, with N_r dr >= the maximum patch half-width,
all sizes static and the integrand masked outside the patch. x_L^2 at (r cos theta) is
interpolated linearly on the uniform strip grid by direct indexing (the limiting strips are
the zeros of that interpolant). On each radial interval the trapezoidal rule is applied to
the linear interpolant of u = x_L^2 - x^2 under the square root, integrated exactly
(`sqrt_linear_integral`): inside the patch this is a second-order rule like the trapezoid,
and on the interval that contains the patch edge only the part with u > 0 counts, so the
integrals, the force and p0 are continuous and continuously differentiable when the edge
crosses a radial node (a plain trapezoidal rule would jump there as the strips' limiting
strips would without interpolation). The r weight of the numerator is taken at the interval
midpoint.

Strip quadrature (`quadrature="strips"`, an extension beyond the paper): the integrals of
eq. 46 over x are exact on every strip,

    int_0^x_L S dx = pi x_L^2 / 4,   int_0^x_L S / r dx = c (K(k) - E(k)) = x_L^2 K S1 / c,

c = sqrt(x_L^2 + y^2), k = x_L / c (complete elliptic integrals by the AGM,
`patch.elliptic_k_and_s1`), so eq. 48 becomes two integrals over y of the same linear
interpolant of x_L^2 that eq. 49 samples. On each strip interval the positive part q of
that interpolant is integrated exactly against 1 (M0) and against the kernel's logarithmic
singularity at Q, -ln|y| (M_log); the remaining smooth factors are taken at the centroid
y_bar of q on the interval:

    denominator = sum_k H(y_bar_k) M0_k + M_log,k / c(y_bar_k),  H = (K S1 + ln|y|) / c,
    numerator = (pi / 4) sum_k M0_k.

The rule has no angular step and no radial grid; its error is second order in Delta s
(against the converged polar integral of the same patch: 1e-5 to 3.5e-4 at Delta s = 0.2 mm,
five to seven times below eq. 49's at Delta theta = 5 deg; on narrow flange patches of a
few strips up to 2e-3, where eq. 49 at 5 deg is off by up to 2 %, `tests/test_kp.py`), and
it is continuous and continuously differentiable when a strip enters or leaves the patch.
"""

from __future__ import annotations

import functools
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._safe import safe_ratio, safe_sqrt
from ..materials import Material
from ..patch import (
    DEFAULT_EPSILON,
    DEFAULT_NEWTON_ITERATIONS,
    KPPatch,
    elliptic_k_and_s1,
    interpolate_on_strips,
    kp_patch_from_profiles,
    sqrt_linear_integral,
    strip_grid,
    strip_windows,
)
from ._damping import DampingState, damping_factor, reference_velocity

__all__ = [
    "DEFAULT_CHUNK",
    "DEFAULT_WINDOW",
    "KP_QUADRATURES",
    "KPNormal",
    "kp_angle_count",
    "kp_contacts",
    "kp_radius_count",
    "kp_normal_force",
    "kp_pressure",
    "kp_damped_normal_force",
]


# Half-width [m] of the simulations' strip window: no patch of the shipped scenarios reaches
# it. A 6 mm window first holds the bogie's patches on tangent track, but in the vehicle's
# 300 m curve 13 % of the contact samples reach 6 mm and their zone's batch is then
# evaluated twice: 6 then 10 mm took 62.8-67.4 s there against 56.1-58.2 s (2026-12-18).
DEFAULT_WINDOW = 0.01
# Quadratures of eq. 48: the paper's polar trapezoidal rule (eq. 49) or exact strip integrals.
KP_QUADRATURES = ("polar", "strips")
# AGM steps of the strip quadrature: double precision for k' >= 1e-5 (`patch.elliptic_k_and_s1`).
_STRIP_AGM_STEPS = 7


def kp_angle_count(dtheta: float) -> int:
    """Number of angular sectors N_theta = pi / dtheta (rounded up) of eq. 49.

    **Raises** `ValueError` unless 0 < dtheta <= pi/2 [rad].
    """
    dtheta = float(dtheta)
    if not (math.isfinite(dtheta) and 0.0 < dtheta <= math.pi / 2):
        raise ValueError(f"angular step dtheta must lie in (0, pi/2] rad, got {dtheta}")
    return int(math.ceil(math.pi / dtheta - 1e-9))


def kp_radius_count(dr: float, max_radius: float) -> int:
    """Number of radial steps N_r with N_r dr >= max_radius.

    **Raises** `ValueError` for a non-positive or too coarse dr (> 5 mm).
    """
    dr = float(dr)
    if not (math.isfinite(dr) and 0.0 < dr <= 5e-3):
        raise ValueError(f"radial step dr must lie in (0, 5 mm] [m], got {dr}")
    return int(math.ceil(max_radius / dr - 1e-9))


class KPNormal(eqx.Module):
    """Result of the KP normal model for one contact (leading axes `(...)` when batched).

    **Fields:** `force` N [N] (eq. 48-49, undamped), `p0` [Pa] (eq. 45, the pressure at Q),
    `max_pressure` [Pa] (p0 times the longest strip over x_L(0)), `in_contact` (bool),
    `truncated` (bool: the patch reached the end of the strip array or of the radial grid).
    """

    force: jax.Array
    p0: jax.Array
    max_pressure: jax.Array
    in_contact: jax.Array
    truncated: jax.Array


# From this many contacts on, the polar points gather each contact's strip values by
# constant indices (`_constant_index_values`).
_CONSTANT_INDEX_CONTACTS = 128

# Contacts per evaluation in `kp_contacts`: chunks without contact are skipped.
DEFAULT_CHUNK = 128


def _polar_integrals(patch: KPPatch, dtheta: float, dr: float, max_radius: float):
    """Numerator and denominator of eq. 48 (trapezoidal rule eq. 49) for patches with any
    leading batch axes `(...)`, and whether the patch reaches the last radius.

    Up to `_CONSTANT_INDEX_CONTACTS` contacts, the contacts go into the last axis of one
    table of strip pairs `(x_L^2(y_k), x_L^2(y_k+1))`, so every polar point of all contacts
    is one gather of a contiguous row (`interpolate_on_strips` per contact gathers each
    value separately: 2.2x the time for four contacts on the CPU). The same rows hold the
    mirrored strips, so one gather serves the rays theta and pi - theta (y -> -y; 0.8x the
    time). The polar points' strip intervals and weights are NumPy constants of the static
    grid (`_polar_grid`; computed in the loop they cost 6 us of the 88 of a two-wheelset
    call). For more contacts those rows outgrow the cache (`_constant_index_values`). The
    values are those of `interpolate_on_strips`."""
    n_theta = kp_angle_count(dtheta)
    n_r = kp_radius_count(dr, max_radius)
    step = math.pi / n_theta
    half = n_theta // 2 + 1  # rays 0 ... pi/2; the others are their mirror images
    weights = np.full((n_theta + 1,), step)
    weights[[0, -1]] = 0.5 * step
    r = np.arange(n_r + 1) * dr
    r_mid = 0.5 * (r[:-1] + r[1:])
    # (numerator, denominator) weights of every radial interval of every ray: one
    # contraction (the two sums over r and theta were 2-4 us slower for four contacts)
    ray_weights = np.stack([weights[:, None] * r_mid,
                            np.broadcast_to(weights[:, None], (n_theta + 1, n_r))])
    batch = patch.x_lead_sq.shape[:-1]
    values = patch.x_lead_sq.reshape((-1, patch.x_lead_sq.shape[-1]))  # (contacts, m)
    if values.shape[0] >= _CONSTANT_INDEX_CONTACTS:
        u = _all_rays(*_constant_index_values(values, patch.ds, half, step, n_r, dr), 1, n_theta)
    else:
        values = values.T  # (m, contacts)
        m, count = values.shape
        k, frac, on_grid, x_sq = _polar_grid(m, patch.ds, half, step, n_r, dr)
        frac, on_grid, x_sq = frac[..., None], on_grid[..., None], x_sq[..., None]
        mirrored = values[::-1]
        table = jnp.concatenate([values[:-1], values[1:], mirrored[:-1], mirrored[1:]], axis=1)
        rows = table[k]  # (half rays, r, 4 contacts)

        def interpolated(first):
            low, high = rows[..., first:first + count], rows[..., first + count:first + 2 * count]
            return jnp.where(on_grid, low * (1.0 - frac) + high * frac, -1.0) - x_sq

        u = jnp.moveaxis(_all_rays(interpolated(0), interpolated(2 * count), 0, n_theta), -1, 0)
    # u: (contacts, theta, r)
    pieces = sqrt_linear_integral(u, dr)
    numerator, denominator = jnp.einsum("ctr,ktr->kc", pieces, ray_weights)
    radial_truncation = jnp.any(u[..., -1] > 0.0, axis=-1)
    return tuple(v.reshape(batch) for v in (numerator, denominator, radial_truncation))


def _polar_grid(m: int, ds: float, half: int, step: float, n_r: int, dr: float):
    """The polar points of rays 0 ... pi/2 on a grid of `m` strips (Q at the middle one):
    the strip interval k and weight of the linear interpolation at y = r cos(theta), whether
    y lies on the grid, and x^2 = (r sin(theta))^2. NumPy arrays (half, n_r + 1)."""
    theta = np.arange(half) * step
    r = np.arange(n_r + 1) * dr
    t = r[None, :] * np.cos(theta)[:, None] / ds + (m - 1) // 2
    k = np.clip(np.floor(t), 0, m - 2).astype(np.int32)
    return k, t - k, (t >= 0.0) & (t <= m - 1), (r[None, :] * np.sin(theta)[:, None]) ** 2


def _all_rays(direct, mirror, axis: int, n_theta: int):
    """The rays 0 ... pi/2 (`direct`) and the rays pi - theta (`mirror`, the same angles
    on the mirrored strips) joined along `axis` into the rays 0 ... pi in order; theta =
    pi/2 (even `n_theta`) is its own mirror."""
    mirror = jnp.flip(mirror, axis=axis)
    if n_theta % 2 == 0:
        mirror = jax.lax.slice_in_dim(mirror, 1, None, axis=axis)
    return jnp.concatenate([direct, mirror], axis=axis)


def _constant_index_values(values, ds, half, step, n_r, dr):
    """`_polar_integrals`' interpolated `x_L^2 - x^2` on the rays 0 ... pi/2 and on their
    mirror images, shapes `(contacts, half rays, r)`, for many contacts `values` (contacts,
    m): each contact's strips gathered at indices that depend only on the static grid
    (NumPy constants), 0.6x the time of the shared rows at 1024 contacts and 1.4x at 4
    (2-core CPU, 2026-12-18)."""
    k, frac, on_grid, x_sq = _polar_grid(values.shape[-1], ds, half, step, n_r, dr)

    def interpolated(v):
        return jnp.where(on_grid, v[:, k] * (1.0 - frac) + v[:, k + 1] * frac, -1.0) - x_sq

    return interpolated(values), interpolated(values[:, ::-1])


# Gauss-Legendre nodes and weights on [0, 1] for -ln|y| on an edge interval away from Q.
_GAUSS_NODES = (0.5 - 0.5 * math.sqrt(0.6), 0.5, 0.5 + 0.5 * math.sqrt(0.6))
_GAUSS_WEIGHTS = (5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0)


@functools.cache
def _log_weights(intervals: int, ds: float):
    """Weights (w_a, w_b) with int q (-ln|y|) dy = q_a w_a + q_b w_b on every strip interval
    [y_a, y_a + ds] of the grid (y = 0 at node `intervals // 2`), q linear from q_a to q_b:
    in closed form on the two intervals that end at Q, by 30-point Gauss-Legendre (exact to
    round-off: -ln|y| is smooth there) on the others. NumPy arrays of shape (intervals,)."""
    centre = intervals // 2
    y_a = (np.arange(intervals) - centre) * ds
    nodes, weights = np.polynomial.legendre.leggauss(30)
    t, w = 0.5 * (nodes + 1.0), 0.5 * weights
    y = np.abs(y_a[:, None] + ds * t)
    log = -np.log(np.where(y > 0.0, y, 1.0))
    w_a, w_b = ds * (log * (1.0 - t)) @ w, ds * (log * t) @ w
    near, far = ds * (0.75 - 0.5 * math.log(ds)), ds * (0.25 - 0.5 * math.log(ds))
    w_a[centre], w_b[centre] = near, far  # [0, ds]: Q at its start
    w_a[centre - 1], w_b[centre - 1] = far, near  # [-ds, 0]: Q at its end
    return w_a, w_b


def _edge_log_moment(q_inner, s_inner, s_cross):
    """int q (-ln s) ds over an edge interval, q falling linearly from `q_inner` at
    s = `s_inner` to 0 at the limiting point s = `s_cross` > s_inner (s = |y|): in closed
    form where the interval starts at Q, by three Gauss points elsewhere."""
    length = s_cross - s_inner
    at_q = s_inner == 0.0
    safe_cross = jnp.where(s_cross > 0.0, s_cross, 1.0)
    closed = q_inner * s_cross * (0.75 - 0.5 * jnp.log(safe_cross))
    gauss = 0.0
    for node, weight in zip(_GAUSS_NODES, _GAUSS_WEIGHTS):
        s = s_inner + node * length
        gauss = gauss - weight * (1.0 - node) * jnp.log(jnp.where(s > 0.0, s, 1.0))
    return jnp.where(at_q, closed, q_inner * length * gauss)


def _strip_integrals(patch: KPPatch):
    """Numerator and denominator of eq. 48 by the strip quadrature (module docstring), for
    patches with any leading batch axes; the strip grid has y = 0 at its centre node.

    On every interval whose two nodes are in the patch, int q (-ln|y|) dy is a constant
    weighting of the nodes' q (`_log_weights`). The patch has one edge interval on each
    side at most (its x_L^2 is positive only on the strip run containing Q): those two are
    integrated per contact (`_edge_log_moment`), so no logarithm is taken per interval but
    the regular part's. Every expression stays well conditioned when the positive part of
    an interval shrinks to nothing."""
    q = patch.x_lead_sq
    ds = patch.ds
    m = q.shape[-1]
    centre = (m - 1) // 2
    y_a = (jnp.arange(m - 1) - centre) * ds
    q_a, q_b = q[..., :-1], q[..., 1:]
    pos_a, pos_b = q_a > 0.0, q_b > 0.0
    edge = pos_a ^ pos_b
    # the part of each interval where q > 0, with q linear from q_0 at y_0 to q_1 at y_1
    crossing = y_a + ds * safe_ratio(q_a, q_a - q_b, edge)
    y_0 = jnp.where(pos_a, y_a, crossing)
    y_1 = jnp.where(pos_b, y_a + ds, crossing)
    q_0 = jnp.where(pos_a, q_a, 0.0)
    q_1 = jnp.where(pos_b, q_b, 0.0)
    length = jnp.where(pos_a | pos_b, y_1 - y_0, 0.0)
    total = q_0 + q_1
    present = total > 0.0
    moment_0 = 0.5 * length * total
    # centroid of q on the interval, and q there
    fraction = safe_ratio(q_0 + 2.0 * q_1, 3.0 * total, present)
    y_bar = jnp.where(present, y_0 + fraction * length, 1.0)
    q_bar = jnp.where(present, q_0 + (q_1 - q_0) * fraction, 1.0)
    s_bar = jnp.abs(y_bar)
    c_bar = jnp.sqrt(q_bar + s_bar**2)
    big_k, s1 = elliptic_k_and_s1(s_bar / c_bar, _STRIP_AGM_STEPS)
    regular = (big_k * s1 + jnp.log(s_bar)) / c_bar
    w_a, w_b = _log_weights(m - 1, ds)
    log_full = jnp.where(pos_a & pos_b, q_a * w_a + q_b * w_b, 0.0)
    inv_c = jnp.where(present, 1.0 / c_bar, 0.0)
    denominator = jnp.sum(regular * moment_0 + log_full * inv_c, axis=-1)
    # the edge intervals, one per side: the inner node's q and |y|, the limiting point, 1/c
    q_inner = jnp.where(pos_a, q_a, q_b)
    s_inner = jnp.abs(jnp.where(pos_a, y_a, y_a + ds))
    for side in (jnp.arange(m - 1) < centre, jnp.arange(m - 1) >= centre):
        mask = edge & side
        pick = lambda v, mask=mask: jnp.sum(jnp.where(mask, v, 0.0), axis=-1)  # noqa: E731
        moment = _edge_log_moment(pick(q_inner), pick(s_inner), pick(jnp.abs(crossing)))
        denominator = denominator + moment * pick(inv_c)
    return 0.25 * jnp.pi * jnp.sum(moment_0, axis=-1), denominator


def _quadrature_name(quadrature: str) -> str:
    """The quadrature's name, or ValueError unless it is one of `KP_QUADRATURES`."""
    if quadrature not in KP_QUADRATURES:
        raise ValueError(f"KP quadrature must be one of {KP_QUADRATURES}, got {quadrature!r}")
    return str(getattr(quadrature, "value", quadrature))


def kp_normal_force(
    patch: KPPatch,
    material: Material = Material(),
    *,
    dtheta: float = math.radians(5.0),
    dr: float | None = None,
    max_radius: float | None = None,
    quadrature: str = "polar",
) -> KPNormal:
    """KP normal force (eq. 48, trapezoidal rule eq. 49), p0 (eq. 45), for one contact.

    **Arguments:**

    - `patch`: `KPPatch` (`kp_patch`).
    - `material`: `Material` (E and nu are used).
    - `dtheta`: angular step [rad] (static, default 5 deg; the paper uses 10, 5 and 2.5 deg).
    - `dr`: radial step [m] (static; default the strip width, as in the paper, dr = ds).
    - `max_radius`: radial extent [m] of the polar grid (static; default the strip grid's
      half-width, i.e. the maximum patch half-width).
    - `quadrature`: static, `"polar"` (the paper's eq. 49, default) or `"strips"` (exact
      integrals over x on every strip, module docstring; `dtheta`, `dr` and `max_radius`
      are then not used).

    **Returns:** `KPNormal`; zero force and pressures without contact. Differentiable in the
    patch (hence in eps, delta, R_Q and the profile positions) and in the material. A
    patch with leading batch axes gives results with those axes (faster than `jax.vmap`
    on the CPU, `_polar_integrals`).
    """
    if _quadrature_name(quadrature) == "strips":
        numerator, denominator = _strip_integrals(patch)
        radial_truncation = False
    else:
        dr = patch.ds if dr is None else float(dr)
        half_width = 0.5 * (patch.y.shape[-1] - 1) * patch.ds
        max_radius = half_width if max_radius is None else float(max_radius)
        numerator, denominator, radial_truncation = _polar_integrals(
            patch, dtheta, dr, max_radius)
    contact = patch.in_contact & (denominator > 0.0)
    safe_den = jnp.where(contact, denominator, 1.0)
    stiffness = jnp.pi * material.contact_modulus * patch.delta
    force = jnp.where(contact, stiffness * numerator / safe_den, 0.0)
    p0 = jnp.where(contact, stiffness * patch.x_lead_0 / (2.0 * safe_den), 0.0)
    ratio = jnp.max(patch.x_lead, axis=-1) / jnp.where(contact, patch.x_lead_0, 1.0)
    max_pressure = jnp.where(contact, p0 * ratio, 0.0)
    return KPNormal(
        force=force,
        p0=p0,
        max_pressure=max_pressure,
        in_contact=contact,
        truncated=contact & (patch.truncated | radial_truncation),
    )


def kp_pressure(patch: KPPatch, p0, x, y):
    """KP pressure field (eq. 44) p(x, y) = p0 sqrt(x_L(y)^2 - x^2) / x_L(0) [Pa].

    **Arguments:** `patch` (`KPPatch`), `p0` [Pa] (`KPNormal.p0`), `x`, `y`: points [m] in
    the contact-patch frame (broadcastable). Zero outside the patch.
    """
    u = interpolate_on_strips(patch.x_lead_sq, y, patch.ds) - jnp.asarray(x) ** 2
    root = safe_sqrt(u, (u > 0.0) & (patch.x_lead_0 > 0.0))
    return p0 * root / jnp.where(patch.x_lead_0 > 0.0, patch.x_lead_0, 1.0)


def kp_damped_normal_force(
    elastic_force,
    delta_dot,
    state: DampingState,
    restitution,
    law: str = "lankarani_nikravesh",
):
    """Damped KP force of eq. 50: `max(N_KP (1 + 3 (1 - e^2)/4 delta_dot/delta_dot_max), 0)`.

    The history follows `normal._damping` (the same design as the damped Hertz force of
    eq. 43): the reference velocity is the running maximum of the approach velocity
    including the present one, `max(state.delta_dot_max, delta_dot)`, so the ratio is <= 1.

    **Arguments:**

    - `elastic_force`: N_KP [N] (`KPNormal.force`), shape `(...)`.
    - `delta_dot`: penetration rate [m/s], positive approaching, shape `(...)`.
    - `state`: `DampingState` (stored maximum approach velocity per contact).
    - `restitution`: coefficient of restitution e in [0, 1].
    - `law`: damping law of `normal.damping_factor`; the default is the paper's eq. 50,
      `"calibrated"` restitutes e exactly in a single impact.

    **Returns:** the damped normal force [N], shape `(...)`. Update the state between
    steps with `update_reference_velocity` (or integrate `reference_velocity_rate`).
    """
    reference = reference_velocity(state.delta_dot_max, delta_dot)
    factor = damping_factor(delta_dot, reference, restitution, law)
    return jnp.maximum(elastic_force * factor, 0.0)


def kp_contacts(
    wheel,
    rail,
    wheel_y,
    rail_y,
    wheel_map,
    rail_map,
    delta,
    rolling_radius,
    epsilon=DEFAULT_EPSILON,
    material: Material = Material(),
    *,
    ds: float = 1e-4,
    max_half_width: float = 0.02,
    dtheta: float = math.radians(5.0),
    scaling: str = "constant",
    window: float | tuple[float, ...] | None = DEFAULT_WINDOW,
    fallback: bool = True,
    iterations: int = DEFAULT_NEWTON_ITERATIONS,
    quadrature: str = "polar",
    chunk: int = DEFAULT_CHUNK,
):
    """KP patches (eq. 22-33) and normal forces (eq. 44-49) of a batch of contacts, on
    patch-sized arrays.

    Every contact is first evaluated on a strip window of half-width `window` around its
    contact point (same strips y_i = i ds, polar radii up to the window, Delta r = ds): a
    patch inside the window gives the same results as on the full grid. `window` may be a
    tuple of increasing half-widths: if any patch of the batch reaches a window's end
    (strips or radii), the whole batch is evaluated on the next one (one `lax.cond` on a
    scalar each: under an outer `vmap` every branch runs). With `fallback` a patch
    reaching the last window sends the batch to the full `max_half_width` grid, where a
    patch reaching its end is flagged `truncated`; with `fallback=False` the last window
    is all: a patch reaching it is flagged `truncated`. Each level is a copy of the
    patch and force in the compiled program: in a simulation's loop a level not taken
    costs 1-6 us per call and 3-7 s of compilation (2-core CPU, 2026-12-18).

    Batches of more than `chunk` contacts are evaluated `chunk` contacts at a time
    (`lax.map`; the fallback then applies per chunk). A chunk, or a batch of at most
    `chunk` contacts, with no contact in it (delta <= 0 everywhere: a flange zone on
    tangent track) skips the strips and the force (one `lax.cond` on a scalar; under an
    outer `vmap` both branches run): its contacts get the no-contact zeros, and their
    strip arrays are zero except the grid `y` (elsewhere `g_und` and `x_lead_sq` hold the
    non-contact's values).

    **Arguments:** as `patch.kp_patch_from_profiles` and `kp_normal_force`, with a leading
    batch axis on `wheel_y`, `rail_y` (n,), `wheel_map`, `rail_map` (n, 2, 2), `delta`,
    `rolling_radius` (n,); `epsilon` a scalar or (n,); `window` [m] (static: a half-width
    or a tuple of increasing ones; None, or windows as wide as `max_half_width`: the full
    grid only); `fallback`, `quadrature` (static); `chunk` (static, >= 1) contacts per
    evaluation.

    **Returns:** `(KPPatch, KPNormal)` with leading axis n. The patch's strip arrays (`y`,
    `g_und`, `x_lead_sq`, `x_lead`, `inside`, `epsilon`) cover the window only; its scalar
    fields (extents, area, x_L(0), length) and the force are those of the full grid.
    """
    wheel_y = jnp.asarray(wheel_y, dtype=jnp.float64)
    if wheel_y.ndim != 1:
        raise ValueError(f"kp_contacts takes a batch of contacts (n,), got shape {wheel_y.shape}")
    if not (isinstance(chunk, int) and chunk >= 1):
        raise ValueError(f"chunk must be a positive number of contacts, got {chunk!r}")
    _quadrature_name(quadrature)
    n = wheel_y.shape[0]
    inputs = tuple(jnp.broadcast_to(jnp.asarray(v, dtype=jnp.float64), (n,) + shape)
                   for v, shape in ((wheel_y, ()), (rail_y, ()), (wheel_map, (2, 2)),
                                    (rail_map, (2, 2)), (delta, ()), (rolling_radius, ()),
                                    (epsilon, ())))
    levels = strip_windows(ds, max_half_width, window)
    first_grid = levels[0]

    def run(half_width, args):
        def one(yw, yr, mw, mr, d, radius, e):
            return kp_patch_from_profiles(
                wheel, rail, yw, yr, mw, mr, d, radius, e, ds=ds, max_half_width=max_half_width,
                iterations=iterations, scaling=scaling, window=half_width,
            )

        patch = jax.vmap(one)(*args)
        return patch, kp_normal_force(patch, material, dtheta=dtheta, quadrature=quadrature)

    def cropped(result, m):
        patch, normal = result
        start = (patch.y.shape[-1] - m) // 2
        crop = lambda v: v[:, start:start + m]  # noqa: E731
        fields = lambda p: (p.y, p.g_und, p.x_lead_sq, p.x_lead, p.inside, p.epsilon)  # noqa: E731
        return eqx.tree_at(fields, patch, tuple(crop(v) for v in fields(patch))), normal

    def from_level(level, args):
        """The first of `levels[level:]` (then the full grid, with `fallback`) that holds
        every patch of the batch."""
        result = run(levels[level], args)
        if level + 1 < len(levels):
            wider = lambda: from_level(level + 1, args)  # noqa: E731
        elif fallback and levels[level] < max_half_width:
            wider = lambda: run(max_half_width, args)  # noqa: E731
        else:
            return result
        m = result[0].y.shape[-1]
        return jax.lax.cond(jnp.any(result[1].truncated), lambda: cropped(wider(), m),
                            lambda: result)

    def evaluated(args):
        def no_contact():
            shapes = jax.eval_shape(lambda: from_level(0, args))
            zeros = jax.tree_util.tree_map(lambda v: jnp.zeros(v.shape, v.dtype), shapes)
            grid = strip_grid(ds, first_grid)
            return eqx.tree_at(lambda r: r[0].y, zeros, jnp.broadcast_to(grid, zeros[0].y.shape))

        return jax.lax.cond(jnp.any(args[4] > 0.0), lambda: from_level(0, args), no_contact)

    if n <= chunk:
        return evaluated(inputs)
    count = -(-n // chunk)
    # padding contacts repeat the last one, without contact
    padded = [jnp.concatenate([v, jnp.repeat(v[-1:], count * chunk - n, axis=0)]) for v in inputs]
    padded[4] = padded[4].at[n:].set(0.0)
    chunks = jax.lax.map(evaluated, tuple(v.reshape((count, chunk) + v.shape[1:]) for v in padded))
    return jax.tree_util.tree_map(lambda v: v.reshape((count * chunk,) + v.shape[2:])[:n], chunks)
