"""Hertz normal force (eq. 39) and its Lankarani-Nikravesh damped form (eq. 43).

The stiffness K of `N = K delta^1.5` comes from the Hertz ellipse
(`wheelrail_jax.patch.hertz_stiffness`). Penetration `delta` > 0 in contact (eq. 21) and its
rate `delta_dot` > 0 while approaching. For `delta <= 0` every force is exactly 0 with finite
gradients. The history of the damped model is handled as described in
`wheelrail_jax.normal._damping`.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .._checks import check_range
from ._damping import (
    DAMPING_LAWS,
    DampingState,
    damping_factor,
    reference_velocity,
    update_reference_velocity,
)

__all__ = [
    "LankaraniNikravesh",
    "hertz_normal_force",
    "lankarani_nikravesh_force",
]


def _pow_1_5(delta):
    """delta^1.5 for delta > 0 and 0 otherwise; first and second derivatives finite."""
    positive = delta > 0.0
    return jnp.where(positive, jnp.where(positive, delta, 1.0) ** 1.5, 0.0)


def hertz_normal_force(penetration, stiffness):
    """Hertz normal force `N = K delta^1.5` (eq. 39).

    **Arguments:**

    - `penetration`: delta [m], shape `(...)`; delta <= 0 gives N = 0.
    - `stiffness`: K [N/m^1.5], broadcastable.

    **Returns:** N [N] >= 0, shape `(...)`.
    """
    return stiffness * _pow_1_5(jnp.asarray(penetration, dtype=float))


def lankarani_nikravesh_force(
    penetration,
    penetration_rate,
    stiffness,
    restitution,
    delta_dot_max,
    law="lankarani_nikravesh",
):
    """Lankarani-Nikravesh force in the railway form of eq. 43 (stateless).

    `N = max(K delta^1.5 [1 + 3 (1 - e^2)/4 * delta_dot / ref], 0)` with
    `ref = max(delta_dot_max, delta_dot)`, so that `delta_dot / ref <= 1` as eq. 43 requires.

    **Arguments:**

    - `penetration`: delta [m], shape `(...)`; delta <= 0 gives N = 0.
    - `penetration_rate`: delta_dot [m/s], positive when approaching.
    - `stiffness`: K [N/m^1.5].
    - `restitution`: coefficient of restitution e in [0, 1].
    - `delta_dot_max`: reference approach velocity [m/s] >= 0: the stored maximum of the
      current contact (`DampingState.delta_dot_max`) or, for static analyses, a user-given
      value. With 0 and `delta_dot <= 0` the force is undamped.
    - `law`: `"lankarani_nikravesh"` (eq. 43) or `"flores"` (same form with the Flores et al.
      2011 coefficient, closer to e at low restitution) or `"calibrated"` (same form with the
      coefficient that restitutes exactly e on a single impact, e in (0, 1]); see
      `damping_factor`.

    **Returns:** N [N] >= 0, shape `(...)`.
    """
    _check_restitution(restitution, positive=law != "lankarani_nikravesh")
    rate = jnp.asarray(penetration_rate, dtype=float)
    reference = reference_velocity(delta_dot_max, rate)
    factor = damping_factor(rate, reference, restitution, law)
    return jnp.maximum(hertz_normal_force(penetration, stiffness) * factor, 0.0)


def _check_restitution(restitution, positive=False):
    check_range("the coefficient of restitution", restitution, 0.0, 1.0, low_open=positive)


class LankaraniNikravesh(eqx.Module):
    """Hertz contact with Lankarani-Nikravesh damping (eq. 43), with its history state.

    **Arguments:**

    - `restitution`: coefficient of restitution e in [0, 1] (array leaf, differentiable).
    - `law`: static, `"lankarani_nikravesh"` (eq. 43, default), `"flores"` or `"calibrated"`
      (exact single-impact restitution; see `wheelrail_jax.normal._damping`).

    Use `force(delta, delta_dot, K, state)` in a right-hand side (pure, batched over
    contacts) and `update(state, delta, delta_dot)` between integration steps; or carry
    `state.delta_dot_max` as an ODE state with `reference_velocity_rate`.
    """

    restitution: jax.Array = eqx.field(converter=jnp.asarray, default=0.9)
    law: str = eqx.field(static=True, default="lankarani_nikravesh")

    def __check_init__(self):
        if self.law not in DAMPING_LAWS:
            raise ValueError(f"unknown damping law {self.law!r}; expected one of {DAMPING_LAWS}")
        _check_restitution(self.restitution, positive=self.law != "lankarani_nikravesh")

    def force(self, penetration, penetration_rate, stiffness, state: DampingState):
        """Normal force [N] (eq. 43) with the reference velocity from `state`."""
        return lankarani_nikravesh_force(
            penetration,
            penetration_rate,
            stiffness,
            self.restitution,
            state.delta_dot_max,
            self.law,
        )

    def update(self, state: DampingState, penetration, penetration_rate) -> DampingState:
        """History update between steps: running maximum in contact, reset out of it."""
        in_contact = jnp.asarray(penetration) > 0.0
        return update_reference_velocity(state, penetration_rate, in_contact)
