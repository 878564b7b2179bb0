"""Host data as JAX arrays without compiling a conversion."""

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["host_array"]


def host_array(value, dtype=None) -> jax.Array:
    """`value` (a NumPy array, scalar or nested sequence) as a JAX array on the default
    device, for setup code: `jnp.asarray` and `jnp.array` of host data compile a small
    conversion program for every new shape (about 15 ms each on the CPU with JAX 0.10, half
    a second of a `wheelrail static` call's setup), `jax.device_put` of the NumPy array
    does not. JAX arrays and tracers go through `jnp.asarray`.

    **Arguments:** `value`; `dtype`: optional dtype (NumPy's conversion rules).
    """
    if isinstance(value, jax.Array):
        return jnp.asarray(value, dtype)
    return jax.device_put(np.asarray(value, dtype=dtype))
