"""Static contact analyses (paper §7.1) as one vmapped, shardable batch.

`contact.static_contact` takes one case with Python scalars (checked before jit), so it
cannot be vmapped; `static_batch` solves the same load balance
(`contact.solve_vertical_load`) for a batch of cases with traced shift, yaw, load, epsilon
and friction, started from the rigid contact geometry lowered by 20 um, free rolling about
the wheelset's own axle at `speed` (the settings of `static_contact`, which
`tests/test_sweep.py` checks case by case).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..contact import ContactModel, solve_vertical_load
from ..geometry import WheelsetGeometry
from ..rigid import rigid_contact
from ..track import RailDatabase

__all__ = ["STATIC_METRICS", "static_batch", "static_start"]

# Per-side metrics of the zone that carries the larger normal force on that wheel.
STATIC_METRICS = {
    "penetration": "penetration_m",
    "normal_force": "normal_force_N",
    "length": "patch_length_m",
    "width": "patch_width_m",
    "area": "area_m2",
    "max_pressure": "max_pressure_Pa",
    "fx": "fx_N",
    "fy": "fy_N",
}


def static_start(geometry: WheelsetGeometry, track: RailDatabase, shift, yaw):
    """Start values (B, 2) of (height, roll): the rigid contact geometry lowered by 20 um
    (concrete `shift`, `yaw` (B,) [m, rad])."""
    rigid = rigid_contact(geometry, track, np.asarray(shift, float), np.asarray(yaw, float))
    return jnp.stack([rigid.z - 2e-5, rigid.roll], axis=-1)


def _one_case(model, geometry, track, q0, shift, yaw, load, epsilon, friction, speed,
              iterations):
    model = eqx.tree_at(lambda m: (m.epsilon, m.friction), model, (epsilon, friction))
    velocity = jnp.stack([speed, 0.0 * speed, 0.0 * speed])
    q, res, fz, converged = solve_vertical_load(
        model, geometry, track, q0, shift, yaw, load, velocity,
        speed / geometry.nominal_radius, iterations=iterations)
    # per side: the zone with the larger normal force
    zone = jnp.argmax(res.normal_force, axis=-1)

    def pick(v):
        return jnp.take_along_axis(v, zone[:, None], axis=-1)[:, 0]

    out = {name: pick(getattr(res, name)) for name in STATIC_METRICS}
    out.update(
        height=q[0], roll=q[1], vertical_force=fz, zone=zone,
        n_contacts=jnp.sum(res.in_contact, axis=-1), converged=converged,
        truncated=jnp.any(res.truncated, axis=-1),
    )
    return out


@eqx.filter_jit
def _batch(model, geometry, track, q0, shift, yaw, load, epsilon, friction, speed, iterations):
    fn = jax.vmap(_one_case, in_axes=(None, None, None, 0, 0, 0, 0, 0, 0, 0, None))
    return fn(model, geometry, track, q0, shift, yaw, load, epsilon, friction, speed, iterations)


def static_batch(
    model: ContactModel,
    geometry: WheelsetGeometry,
    track: RailDatabase,
    shift,
    yaw,
    vertical_load,
    *,
    epsilon=None,
    friction=None,
    speed=2.0,
    start=None,
    iterations: int = 40,
) -> dict:
    """Static contact of a batch of B cases, each pressed down by `vertical_load` per wheel.

    **Arguments:**

    - `model`, `geometry`, `track`: as for `contact.static_contact` (`model.method`, `ds`,
      `dtheta`, `kp_scaling`, `kp_quadrature`, `tangential` are shared by the batch).
    - `shift` [m], `yaw` [rad], `vertical_load` [N per wheel] (B,) (scalars broadcast).
    - `epsilon`, `friction`: per-case KP scaling and mu (B,); default the model's.
    - `speed` V [m/s] (B,) or scalar; the axle spins at V / r0 (free rolling).
    - `start`: (B, 2) start values of (height, roll); default `static_start` (needs
      concrete shift and yaw). Give it when differentiating with respect to shift or yaw.
    - `iterations`: maximum Newton steps (static).

    All per-case inputs may be traced (vmap, grad, sharded arrays).

    **Returns:** dict of arrays with leading axis B: per side (B, 2) (left, right) the
    metrics of `STATIC_METRICS` (of the zone with the larger normal force), `vertical_force`,
    `zone` (its index), `n_contacts`, `truncated`; per case `height` [m], `roll` [rad],
    `converged` (load balance met to 0.1 %).
    """
    shift = jnp.atleast_1d(jnp.asarray(shift, dtype=float))
    b = shift.shape[0]

    def per_case(v, default):
        v = default if v is None else v
        return jnp.broadcast_to(jnp.asarray(v, dtype=float), (b,))

    yaw = per_case(yaw, 0.0)
    load = per_case(vertical_load, 1.0)
    if start is None:
        start = static_start(geometry, track, shift, yaw)
    return _batch(model, geometry, track, jnp.asarray(start, dtype=float), shift, yaw, load,
                  per_case(epsilon, model.epsilon), per_case(friction, model.friction),
                  per_case(speed, 2.0), iterations)
