"""Levenberg-Marquardt as an optax gradient transformation.

`levenberg_marquardt()` consumes, besides the gradient, the residuals and their Jacobian
(optax "extra args" `residuals=`, `jacobian=`) and returns the damped Gauss-Newton step

    du = -(J^T J + lambda diag(J^T J))^-1 J^T r

from the best point seen so far. The damping lambda lives in the optimiser state: a step
that lowered the loss is kept and lambda shrinks; one that raised it is undone (the update
leads back to the best point with a step of larger lambda). The usual optax optimisers
(`optax.adam`, ...) work in the same loop on the plain gradient J^T r.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax

__all__ = ["levenberg_marquardt", "LMState"]


class LMState(NamedTuple):
    damping: jax.Array
    best_loss: jax.Array
    best_params: jax.Array
    best_residuals: jax.Array
    best_jacobian: jax.Array
    accepted: jax.Array


def levenberg_marquardt(
    damping: float = 1e-3, increase: float = 10.0, decrease: float = 3.0
) -> optax.GradientTransformationExtraArgs:
    """Levenberg-Marquardt step for least squares on a flat parameter vector.

    **Arguments:** `damping`: initial lambda [-]; `increase`, `decrease`: factors applied to
    lambda after a rejected and an accepted step.

    **Returns:** an `optax.GradientTransformationExtraArgs` whose `update(grads, state,
    params, *, residuals, jacobian)` needs the residual vector r (m,) and its Jacobian
    (m, n) at `params` (n,). `state.accepted` tells whether the point `params` was kept.
    The accept/reject choice is a Python branch: call `update` eagerly (as `calibrate`
    does), not under `jax.jit`.
    """

    def init(params):
        n = params.shape[0]
        return LMState(
            damping=jnp.asarray(damping, dtype=float),
            best_loss=jnp.asarray(jnp.inf),
            best_params=jnp.zeros(n),
            best_residuals=jnp.zeros(0),
            best_jacobian=jnp.zeros((0, n)),
            accepted=jnp.asarray(True),
        )

    def update(grads, state, params=None, *, residuals, jacobian, **_):
        del grads
        loss = 0.5 * jnp.sum(residuals**2)
        accept = bool(loss <= state.best_loss)
        if accept:
            lam = state.damping / decrease if jnp.isfinite(state.best_loss) else state.damping
            best = (loss, params, residuals, jacobian)
        else:
            lam = state.damping * increase
            best = (state.best_loss, state.best_params, state.best_residuals,
                    state.best_jacobian)
        _, p, r, j = best
        jtj = j.T @ j
        diag = jnp.diag(jnp.maximum(jnp.diag(jtj), 1e-300))
        step = -jnp.linalg.solve(jtj + lam * diag, j.T @ r)
        new_state = LMState(jnp.asarray(lam), best[0], p, r, j, jnp.asarray(accept))
        return (p - params) + step, new_state

    return optax.GradientTransformationExtraArgs(init, update)
