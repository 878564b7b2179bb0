"""Input checks shared by the API boundary of every module."""

import math

import jax
import numpy as np


def is_concrete(*values) -> bool:
    """True when no value is a JAX tracer, so it can be checked in Python before jit."""
    return not any(isinstance(v, jax.core.Tracer) for v in values)


def check_range(name, value, low=-math.inf, high=math.inf, *, low_open=False,
                high_open=False) -> None:
    """Raise `ValueError` unless every element of `value` is finite and within the interval
    from `low` to `high` (ends excluded where `*_open`). Tracers are not checked (the check
    runs before jit at the API boundary)."""
    if not is_concrete(value):
        return
    v = np.asarray(value, dtype=float)
    ok = np.isfinite(v)
    ok &= (v > low) if low_open else (v >= low)
    ok &= (v < high) if high_open else (v <= high)
    if not np.all(ok):
        if math.isinf(high):
            interval = f"{'>' if low_open else '>='} {low:g}"
        else:
            interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        raise ValueError(f"{name} must be finite and {interval}, got {v}")
