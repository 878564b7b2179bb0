"""A vmapped batch sharded over the local devices (`jax.sharding`, 1-D mesh)."""

from __future__ import annotations

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

__all__ = ["pad_batch", "padded_size", "run_sharded"]


def padded_size(batch: int, size: int | None, devices: int) -> int:
    """max(batch, size) rounded up to a multiple of the device count."""
    return -(-max(batch, size or 0) // devices) * devices


def pad_batch(a, length: int):
    """`a` (numpy) padded along axis 0 to `length` by repeating its last row."""
    a = np.asarray(a)
    return np.concatenate([a, np.repeat(a[-1:], length - a.shape[0], axis=0)], axis=0)


def run_sharded(fn, arrays, devices=None, size=None):
    """`fn(*arrays)` with every array's leading (batch) axis split over `devices`.

    The batch is padded to `size` (default its own length) rounded up to a multiple of the
    device count by repeating its last case (a valid input, so padding cannot fail), so
    that every batch of a group has one shape and compiles once; the padded rows are
    dropped from the result.

    **Arguments:** `fn`: a batched function of arrays with a common leading axis B,
    returning a pytree of arrays with leading axis B; `arrays`: the inputs (numpy or JAX);
    `devices`: default `jax.devices()`; `size`: padded batch length.

    **Returns:** the output pytree as numpy arrays with leading axis B.
    """
    devices = list(jax.devices() if devices is None else devices)
    arrays = [np.asarray(a) for a in arrays]
    b = arrays[0].shape[0]
    padded = padded_size(b, size, len(devices))
    mesh = Mesh(np.array(devices), ("case",))

    def put(a):
        a = pad_batch(a, padded)
        spec = PartitionSpec("case", *([None] * (a.ndim - 1)))
        return jax.device_put(a, NamedSharding(mesh, spec))

    out = fn(*(put(a) for a in arrays))
    return jax.tree_util.tree_map(lambda v: np.asarray(v)[:b], out)
