"""Wheel-rail contact search: the four equations of eq. 18, per side and per wheel zone.

For every side (left, right) and wheel zone (tread, flange) the potential contact point is
the pair Q (wheel, parameters `s_w`, `y_w`) and P (rail, `s_r`, `y_r`) at which the rail
normal `n_r` and the distance `d = P - Q` (eq. 17) are both perpendicular to the wheel
tangents `t_ws`, `t_wu` (eq. 18):

    n_r . t_ws = 0,  n_r . t_wu = 0,  d . t_ws = 0,  d . t_wu = 0.

**Algorithm.** (1) A robust initial guess: a vectorised scan over the zone's profile
(`SCAN_POINTS` samples) in the plane through the axle and the rail's downward normal,
taking the wheel point with the smallest gap to the rail, measured along the rail
profile's z axis where the point lies over the rail profile and as the distance to
`RAIL_SAMPLES` rail points where it lies beside it (a flange next to the gauge face).
(2) Newton iterations on the four unknowns (`lax.while_loop`, at most
`NEWTON_ITERATIONS`, stopping once every slot has converged; Jacobian by forward mode,
solved in closed form, steps limited to a few millimetres). (3) Implicit
differentiation: the iterations run on `stop_gradient`-ed inputs; the solution `x*` gets,
through a custom JVP, exactly the implicit-function-theorem derivative
`dx/dp = -J^{-1} dF/dp` with the Jacobian at `x*`, and no gradient flows through the
iterations (first derivatives, forward and reverse mode). Without derivatives nothing is
evaluated for it. Every zone of both wheels is solved in one `vmap` (the zone splines
stacked, `geometry.StackedSplines`).

**Warm start** (`guess`, for a simulation that carries the previous solution): the scan is
skipped and at most `WARM_ITERATIONS` Newton steps start from the guess. The warm
solution is accepted only if every slot of the call converged, stayed finite and moved
less than `_WARM_MOVE` from its guess (a poor guess, e.g. a contact point jumping to
another part of the zone); otherwise the whole call falls back to the full search (one
`lax.cond` on a scalar, so the scan runs only when needed). A warm start follows the
stationary point of eq. 18 nearest the guess: a second, deeper minimum appearing elsewhere
in the same zone (a jump of the contact point within a zone) is not detected unless it
makes the Newton iteration move or fail.

Penetration (eq. 21) is returned signed, `delta = n_r . d`: at the solution `d` is parallel
to `n_r`, so `|delta| = |d|`; positive means the surfaces overlap (`in_contact`, the
criterion `n_r^T d > 0` of §4.1), negative is the closest distance between separated
surfaces.
"""

from __future__ import annotations

import inspect

import equinox as eqx
import jax
import jax.numpy as jnp

from .geometry import (WheelsetGeometry, WheelsetState, _rx, _rz, profile_values,
                       rail_surface, wheel_surface)
from .track import SIDE_SIGNS, RailDatabase

__all__ = ["ContactPoints", "find_contacts", "scan_gaps"]

NEWTON_ITERATIONS = 10  # most Newton steps from the scan
WARM_ITERATIONS = 6  # most Newton steps from a guess
_CHUNK = 512  # wheelset states per vmapped chunk
SCAN_POINTS = 128
RAIL_SAMPLES = 64
# Step limits per Newton iteration: wheel angle [rad], y_w [m], s_r [m], y_r [m].
_STEP_LIMIT = (0.05, 0.004, 0.05, 0.004)
# Convergence: |n.t| below _TOL_ANGLE [-], |d.t| below _TOL_LENGTH [m].
_TOL_ANGLE = 1e-9
_TOL_LENGTH = 1e-9
# Largest move from a warm-start guess still accepted: angle [rad], y_w, s_r, y_r [m].
_WARM_MOVE = (0.02, 0.003, 0.02, 0.003)


class ContactPoints(eqx.Module):
    """Potential contact points, one per side and zone: every array has leading shape
    `batch + (2, n_zones)` (sides: 0 left, 1 right; zones as in the geometry, usually
    0 tread, 1 flange); vectors add a trailing (3,), frames (3, 3) or (3, 2).

    **Fields:**

    - `in_contact` (bool): `n_r^T d > 0` (§4.1), the Newton iteration converged and both
      points lie on their tabulated profiles.
    - `penetration` [m]: eq. 21, signed (`n_r . d`): positive in contact, otherwise minus
      the closest distance.
    - `wheel_y`, `rail_y` [m]: lateral profile coordinates of Q and P (conventions: towards
      the field side; the flange and the gauge face are at negative y).
    - `wheel_angle` s_w [rad]: material angle of Q about the axle (0 at the bottom of the
      non-spinning wheel; the physical angle minus the spin angle). `rail_s` [m]: arc
      length of P.
    - `q_point`, `p_point` (3,) [m]: Q and P in track coordinates.
    - `frame` (3, 3): columns `x_c = t_ws`, `y_c = t_wu` (towards the gauge side),
      `n_c = n_r` (out of the rail into the wheel), eq. 18 and conventions.md.
    - `wheel_axes`, `rail_axes` (3, 2): directions of the profile's y and z axes at Q and P in
      track coordinates, so that a wheel profile point y lies at
      `q_point + wheel_axes @ [y - wheel_y, z_w(y) - z_w(wheel_y)]` in the cross-section
      through Q (exactly, in the wheel's axial plane through Q; the rail likewise with
      `p_point` in its cross-section), as needed for eq. 22-30.
    - `contact_angle` [rad]: angle of `n_c` from the track plane's normal in the
      cross-section, positive when `n_c` leans towards the gauge side (track centre), so
      tread contacts are small positive angles and flange contacts about +1.2 rad on both
      sides. CONTACT's `DELTCP(TR)` equals `contact_angle` on the left and
      `-contact_angle` on the right.
    - `rolling_radius` [m]: `r0 + z_w(wheel_y)`.
    - `curvature_wheel_rolling` (eq. 9), `curvature_wheel_lateral` (eq. 10),
      `curvature_rail_lateral` (eq. 16) [1/m]: signed, convex positive.
    - `A`, `B` [1/m]: eq. 20, `A = (kappa_ru + kappa_wu) / 2` (lateral),
      `B = (kappa_rs + kappa_ws) / 2` (rolling, `kappa_rs = 0`, eq. 15).
    - `rolling_radius_q` R_Q [m]: eq. 33, `(r0 + z_w) sqrt(1 + z_w'^2)`.
    - `residual`: Euclidean norm of eq. 18 at the solution (lengths in m); `converged`:
      every term below 1e-9 (dimensionless terms) or 1e-9 m.
    - `unknowns` (4,): the solved unknowns of eq. 18, `[alpha, y_w, s_r, y_r]` (alpha the
      physical angle about the axle, `wheel_angle + spin` [rad]; y_w, s_r, y_r [m]), the
      `guess` of a warm-started `find_contacts`.
    - `warm_start` (bool): the solution came from the `guess` (False: the full search ran,
      no guess was given or the call fell back, module docstring).
    """

    in_contact: jax.Array
    penetration: jax.Array
    wheel_y: jax.Array
    rail_y: jax.Array
    wheel_angle: jax.Array
    rail_s: jax.Array
    q_point: jax.Array
    p_point: jax.Array
    frame: jax.Array
    wheel_axes: jax.Array
    rail_axes: jax.Array
    contact_angle: jax.Array
    rolling_radius: jax.Array
    curvature_wheel_rolling: jax.Array
    curvature_wheel_lateral: jax.Array
    curvature_rail_lateral: jax.Array
    A: jax.Array
    B: jax.Array
    rolling_radius_q: jax.Array
    residual: jax.Array
    converged: jax.Array
    unknowns: jax.Array
    warm_start: jax.Array


def _surfaces(x, zone, geometry, track, side, sign, centre, rotation):
    alpha, y_w, s_r, y_r = x
    w = wheel_surface(
        zone, geometry.nominal_radius, 0.5 * geometry.profile_distance, sign, centre, rotation, alpha, y_w
    )
    r = rail_surface(track, side, s_r, y_r)
    d = r["point"] - w["point"]
    n = r["normal"]
    residual = jnp.stack([n @ w["t_ws"], n @ w["t_wu"], d @ w["t_ws"], d @ w["t_wu"]])
    return residual, w, r


def _residual(x, *args):
    """Eq. 18 at `x = [alpha, y_w, s_r, y_r]`."""
    return _surfaces(x, *args)[0]


def _nearest_s(track, point, side, s_hint):
    """Arc length of the rail point nearest `point`; from `s_hint` without a search over
    the database when a hint is given."""
    if s_hint is None:
        return track.nearest_s(point, side)
    if "s_hint" in inspect.signature(track.nearest_s).parameters:
        return track.nearest_s(point, side, s_hint=s_hint)
    s = s_hint
    for _ in range(2):  # projections onto the interpolated rail line, as nearest_s
        r, t, _, _ = track.rail_frame(s, side)
        s = s + jnp.dot(point - r, t)
    return s


def _scan(zone, geometry, track, side, sign, centre, rotation, s_hint=None):
    """Minimum-gap scan over the zone profile (see the module docstring).

    Returns the initial guess `[alpha, y_w, s_r, y_r]`, the smallest gap [m] (along the
    rail profile's z axis; negative for overlap) and the track position (3,) of the wheel
    point attaining it."""
    axle = rotation[:, 1]
    origin = centre + sign * 0.5 * geometry.profile_distance * axle
    s0 = _nearest_s(track, origin, side, s_hint)
    r, t, n, b = track.rail_frame(s0, side)
    down = -b - jnp.dot(-b, axle) * axle
    down = down / jnp.linalg.norm(down)
    down_body = rotation.T @ down
    alpha0 = jnp.arctan2(-down_body[0], -down_body[2])
    y_w = jnp.linspace(zone.y_min, zone.y_max, SCAN_POINTS)
    rho = geometry.nominal_radius + profile_values(zone, y_w)[0]
    points = origin + (sign * y_w)[:, None] * axle + rho[:, None] * down
    rel = points - r
    y_r = rel @ (-n)
    depth = rel @ (-b)
    along = rel @ t
    rail = track.rail
    gap = profile_values(rail, y_r)[0] - depth
    over_rail = rail.contains(y_r)
    # Wheel points beside the rail (e.g. a flange next to the gauge face): their distance
    # to the rail profile, from rail samples in the cross-section, as squared distances in
    # the cross-section's (y, z) plus the along-track offset. A loop over the samples with
    # a running minimum: XLA's CPU reductions (min, argmin) over the full
    # (SCAN_POINTS, RAIL_SAMPLES) matrix were 10x slower; the nearest sample is searched
    # only for the chosen point.
    y_rail = jnp.linspace(rail.y_min, rail.y_max, RAIL_SAMPLES)
    z_rail = profile_values(rail, y_rail)[0]

    def nearer(k, smallest):
        return jnp.minimum(smallest, (y_r - y_rail[k]) ** 2 + (depth - z_rail[k]) ** 2)

    dist2 = jax.lax.fori_loop(0, RAIL_SAMPLES, nearer, jnp.full_like(y_r, jnp.inf), unroll=8)
    gap = jnp.where(over_rail, gap, jnp.sqrt(dist2 + along**2))
    i = jnp.argmin(gap)
    nearest = jnp.argmin((y_r[i] - y_rail) ** 2 + (depth[i] - z_rail) ** 2)
    y_r_best = jnp.where(over_rail[i], y_r[i], y_rail[nearest])
    s_r = s0 + along[i]
    return jnp.stack([alpha0, y_w[i], s_r, y_r_best]), gap[i], points[i]


def _freeze(tree):
    """`stop_gradient` on every array leaf of a pytree (profiles carry static fields)."""
    return jax.tree_util.tree_map(lambda v: jax.lax.stop_gradient(v) if eqx.is_array(v) else v, tree)


def _det4(m):
    """Determinants of 4x4 matrices `m` (..., 4, 4) by 2x2 minors (Laplace expansion over
    the first two rows): elementwise arithmetic only."""
    def minor(r0, r1, i, j):
        return m[..., r0, i] * m[..., r1, j] - m[..., r0, j] * m[..., r1, i]

    s = {(i, j): minor(0, 1, i, j) for i in range(4) for j in range(i + 1, 4)}
    c = {(i, j): minor(2, 3, i, j) for i in range(4) for j in range(i + 1, 4)}
    return (s[0, 1] * c[2, 3] - s[0, 2] * c[1, 3] + s[0, 3] * c[1, 2]
            + s[1, 2] * c[0, 3] - s[1, 3] * c[0, 2] + s[2, 3] * c[0, 1])


def _solve4(jac, f):
    """`jac^{-1} f` for a 4x4 system, by Cramer's rule on the row- and column-equilibrated
    matrix. A LAPACK solve (`jnp.linalg.solve`) of one 4x4 system cost about three times
    the whole Jacobian evaluation inside a compiled loop on the CPU. Non-finite where the
    matrix is singular."""
    row = jnp.max(jnp.abs(jac), axis=1, keepdims=True)
    row = jnp.where(row > 0.0, row, 1.0)
    a = jac / row
    b = f / row[:, 0]
    col = jnp.max(jnp.abs(a), axis=0, keepdims=True)
    col = jnp.where(col > 0.0, col, 1.0)
    a = a / col
    replace = jnp.arange(4)[:, None, None] == jnp.arange(4)[None, None, :]
    mats = jnp.concatenate([a[None], jnp.where(replace, b[None, :, None], a[None])])
    dets = _det4(mats)
    return dets[1:] / dets[0] / col[0]


def _converged(f):
    return jnp.all(jnp.abs(f[:2]) < _TOL_ANGLE) & jnp.all(jnp.abs(f[2:]) < _TOL_LENGTH)


def _newton(x0, fun, iterations: int):
    """Newton iteration from `x0`: at least one step, at most `iterations`, stopping once
    converged.

    Each step evaluates the Jacobian at the iterate and eq. 18 alone at the next one, so
    the Jacobian is never evaluated at the last iterate, which needs only the
    convergence test: a warm start that converges in one step costs one Jacobian and two
    residuals. The last iterate is corrected by one more (chord) step with the last
    Jacobian, taking a converged residual of up to 1e-9 down to round-off. Returns that
    solution and whether it converged (finite, every term of eq. 18 below the
    tolerances)."""
    limit = jnp.asarray(_STEP_LIMIT)

    def unfinished(carry):
        _, _, _, k, stop = carry
        return (k < iterations) & ~stop

    def step(carry):
        x, f, _, k, _ = carry
        jac = jax.jacfwd(fun)(x)
        dx = _solve4(jac, f)
        finite = jnp.all(jnp.isfinite(dx))
        x = x - jnp.clip(jnp.where(finite, dx, 0.0), -limit, limit)
        f = fun(x)
        return x, f, jac, k + 1, _converged(f) | ~finite

    f0 = fun(x0)
    x, f, jac, _, _ = jax.lax.while_loop(
        unfinished, step, (x0, f0, jnp.zeros((4, 4), f0.dtype), 0, jnp.zeros((), bool)))
    ok = jnp.all(jnp.isfinite(x)) & jnp.all(jnp.isfinite(f)) & _converged(f)
    dx = _solve4(jac, f)
    x = jnp.where(ok & jnp.all(jnp.isfinite(dx)), x - dx, x)
    return jnp.where(jnp.all(jnp.isfinite(x)), x, x0), ok


@eqx.filter_custom_jvp
def _implicit_solution(x_star, converged, args):
    """The converged solution `x*` of eq. 18, whose derivative is the implicit-function
    value `dx/dp = -J^{-1} dF/dp` (J: the Jacobian at `x*`, `args`: the live inputs of
    `_residual`); zero where the iteration did not converge. Without derivatives it costs
    nothing."""
    return x_star


@_implicit_solution.def_jvp
def _implicit_solution_jvp(primals, tangents):
    x_star, converged, args = primals
    jac = jax.jacfwd(lambda v: _residual(v, *args))(x_star)
    # The inverse and the mask come from primal values only, so that the rule is linear in
    # the tangents (reverse mode transposes it); a singular Jacobian gives a zero inverse,
    # so no non-finite coefficient meets a zero cotangent.
    eye = jnp.eye(4, dtype=jac.dtype)
    inverse = jax.vmap(lambda column: _solve4(jac, column), out_axes=1)(eye)
    usable = converged & jnp.all(jnp.isfinite(inverse))
    inverse = jnp.where(usable, inverse, 0.0)
    _, residual_tangent = eqx.filter_jvp(lambda a: _residual(x_star, *a), (args,), (tangents[2],))
    return x_star, -(inverse @ residual_tangent)


def _outputs(x_star, converged, zone, geometry, track, side, sign, centre, rotation, spin):
    """Every output field for one slot at the solution, differentiable in the live inputs."""
    args = (zone, geometry, track, side, sign, centre, rotation)
    x = _implicit_solution(x_star, converged, args)
    res, w, r = _surfaces(x, *args)
    alpha, y_w, s_r, y_r = x
    d = r["point"] - w["point"]
    n = r["normal"]
    penetration = n @ d
    on_profiles = zone.contains(y_w) & track.rail.contains(y_r)
    in_contact = (penetration > 0) & converged & on_profiles
    kappa_ws = w["curvature_rolling"]
    kappa_wu = w["curvature_lateral"]
    kappa_ru = r["curvature_lateral"]
    return dict(
        in_contact=in_contact,
        penetration=penetration,
        wheel_y=y_w,
        rail_y=y_r,
        wheel_angle=alpha - spin,
        rail_s=s_r,
        q_point=w["point"],
        p_point=r["point"],
        frame=jnp.stack([w["t_ws"], w["t_wu"], n], axis=-1),
        wheel_axes=w["axes"],
        rail_axes=r["axes"],
        contact_angle=jnp.arctan2(n @ r["gauge_dir"], n @ r["up"]),
        rolling_radius=w["radius"],
        curvature_wheel_rolling=kappa_ws,
        curvature_wheel_lateral=kappa_wu,
        curvature_rail_lateral=kappa_ru,
        A=0.5 * (kappa_ru + kappa_wu),
        B=0.5 * kappa_ws,
        rolling_radius_q=w["radius"] * jnp.sqrt(1.0 + w["slope"] ** 2),
        residual=jnp.linalg.norm(res),
        converged=converged,
        unknowns=x,
    )


_NAMES = ("x", "y", "z", "roll", "yaw", "spin")


def _flat_state(state: WheelsetState, names=_NAMES):
    shape = state.batch_shape
    leaves = [jnp.broadcast_to(jnp.asarray(getattr(state, k), dtype=float), shape).reshape(-1) for k in names]
    return shape, leaves


def _per_side_and_zone(geometry, fn, *slot_args):
    """`fn(zone, side, sign, *slot_args[side, zone])` over sides and zones, one `vmap` each
    (the zones as `StackedSplines`): leading axes (2, n_zones); `slot_args` have leading
    axes (2, n_zones)."""
    zones = geometry.stacked_zones

    def per_side(side, sign, *side_args):
        return jax.vmap(lambda zone, *a: fn(zone, side, sign, *a))(zones, *side_args)

    return jax.vmap(per_side)(jnp.arange(2), jnp.asarray(SIDE_SIGNS), *slot_args)


def _over_batch(fn, *args):
    """`fn` over the leading axis of `args`: one vmap up to `_CHUNK` states, vmapped
    chunks of `_CHUNK` beyond (one vmap over 2048 or more states never finished executing
    on XLA:CPU, jaxlib 0.10.2; chunks of 512 run at the same speed)."""
    n = jax.tree_util.tree_leaves(args)[0].shape[0]
    if n <= _CHUNK:
        return jax.vmap(fn)(*args)
    return jax.lax.map(lambda a: fn(*a), args, batch_size=_CHUNK)


def _placement(x, y, z, roll, yaw):
    return jnp.stack([x, y, z]), _rz(yaw) @ _rx(roll)


def find_contacts(
    geometry: WheelsetGeometry,
    track: RailDatabase,
    state: WheelsetState,
    guess=None,
    s_hint=None,
) -> ContactPoints:
    """Solve eq. 18 for both wheels and every wheel zone of a (batch of) wheelset state(s).

    **Arguments:**

    - `geometry`: `WheelsetGeometry` (r0, H, wheel zone profiles).
    - `track`: `RailDatabase` (rail profile and rail frames).
    - `state`: `WheelsetState`; its fields broadcast to a batch shape `batch`.
    - `guess`: optional warm start, shape `batch + (2, n_zones, 4)`: unknowns
      `[alpha, y_w, s_r, y_r]` per slot, e.g. the `unknowns` of a previous call (with s_r
      advanced by the distance travelled, if wanted). The coarse scan is skipped; where
      any slot of the call does not converge from it (or it is non-finite, or the solution
      moves far from it) the whole call falls back to the full search (module docstring).
      No derivative flows through the guess.
    - `s_hint`: optional arc length [m] near the wheelset centre, broadcastable to
      `batch`: the initial rail position is refined from it (`RailDatabase.nearest_s`
      with a hint) instead of a search over every node of the database (long tracks).

    **Returns** `ContactPoints` with leading shape `batch + (2, n_zones)`.

    Pure and jit/vmap-able (use `eqx.filter_jit`; batch over several wheelsets with
    `eqx.filter_vmap` over `geometry`); differentiable with respect to the state, the
    wheelset dimensions, the profiles and the track by implicit differentiation of eq. 18
    (not through the Newton iterations), forward and reverse mode, with or without a warm
    start.
    """
    shape, leaves = _flat_state(state)
    n = leaves[0].shape[0]
    if guess is not None:
        expected = tuple(shape) + (2, geometry.num_zones, 4)
        if tuple(jnp.shape(guess)) != expected:
            raise ValueError(f"guess must have shape batch + (2, n_zones, 4) = {expected}, "
                             f"got {tuple(jnp.shape(guess))}")
        guess = jnp.reshape(jnp.asarray(guess, dtype=float), (n, 2, geometry.num_zones, 4))
    if s_hint is not None:
        try:
            s_hint = jnp.broadcast_to(jnp.asarray(s_hint, dtype=float), shape).reshape(-1)
        except ValueError as err:
            raise ValueError(f"s_hint must broadcast to the batch shape {shape}, got shape "
                             f"{jnp.shape(s_hint)}") from err
    out = _find_flat(geometry, track, guess, s_hint, *leaves)
    out = jax.tree_util.tree_map(lambda v: v.reshape(shape + v.shape[1:]), out)
    return ContactPoints(**out)


@eqx.filter_jit
def _find_flat(geometry, track, guess, s_hint, *leaves):
    """`find_contacts` on flat (n,) state arrays; compiled once per batch size."""
    geo, trk = _freeze((geometry, track))
    frozen = [jax.lax.stop_gradient(v) for v in leaves]
    hint = None if s_hint is None else jax.lax.stop_gradient(s_hint)

    def cold(x, y, z, roll, yaw, spin, h):
        centre, rotation = _placement(x, y, z, roll, yaw)

        def slot(zone, side, sign):
            args = (zone, geo, trk, side, sign, centre, rotation)
            x0 = _scan(*args, s_hint=h)[0]
            return _newton(x0, lambda v: _residual(v, *args), NEWTON_ITERATIONS)

        return _per_side_and_zone(geo, slot)

    def warm(x, y, z, roll, yaw, spin, g):
        centre, rotation = _placement(x, y, z, roll, yaw)
        move = jnp.asarray(_WARM_MOVE)

        def slot(zone, side, sign, g):
            args = (zone, geo, trk, side, sign, centre, rotation)
            x_star, ok = _newton(g, lambda v: _residual(v, *args), WARM_ITERATIONS)
            return x_star, ok & jnp.all(jnp.abs(x_star - g) <= move)

        return _per_side_and_zone(geo, slot, g)

    def full_search():
        return _over_batch(cold, *frozen, hint)

    if guess is None:
        x_star, converged = full_search()
        used_guess = jnp.zeros((), bool)
    else:
        start = jax.lax.stop_gradient(guess)
        warm_solution = _over_batch(warm, *frozen, start)
        used_guess = jnp.all(warm_solution[1])
        x_star, converged = jax.lax.cond(used_guess, lambda: warm_solution, full_search)

    def final(x, y, z, roll, yaw, spin, xs, ok):
        centre, rotation = _placement(x, y, z, roll, yaw)
        return _per_side_and_zone(
            geometry,
            lambda zone, side, sign, xs, ok: _outputs(
                xs, ok, zone, geometry, track, side, sign, centre, rotation, spin),
            xs, ok,
        )

    out = _over_batch(final, *leaves, x_star, converged)
    out["warm_start"] = jnp.broadcast_to(used_guess, converged.shape)
    return out


def scan_gaps(geometry: WheelsetGeometry, track: RailDatabase, state: WheelsetState):
    """Smallest scanned gap per side and zone and the wheel point attaining it.

    The coarse first stage of `find_contacts` (`SCAN_POINTS` samples per zone). Returns the
    gap [m] along the rail profile's z axis, negative for overlap, shape
    `batch + (2, n_zones)`, and the points `batch + (2, n_zones, 3)` (track coordinates).
    It is robust for any overlap, unlike eq. 18, so `rigid_contact` uses it to approach
    the solution before the exact search.
    """
    shape, leaves = _flat_state(state, ("x", "y", "z", "roll", "yaw"))

    def single(x, y, z, roll, yaw):
        centre = jnp.stack([x, y, z])
        rotation = _rz(yaw) @ _rx(roll)
        return _per_side_and_zone(
            geometry, lambda zone, side, sign: _scan(zone, geometry, track, side, sign, centre, rotation)[1:]
        )

    gaps, points = jax.vmap(single)(*leaves)
    return gaps.reshape(shape + gaps.shape[1:]), points.reshape(shape + points.shape[1:])
