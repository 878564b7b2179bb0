"""Calibration parameters and the reparametrisations that keep them in their physical range.

The optimiser works on an unconstrained value u; the physical value is

- `lower + (upper - lower) sigmoid(u)` with both bounds (e.g. epsilon and e in (0, 1]:
  the sigmoid never reaches the ends, so an optimum at the bound shows as a large |u|),
- `lower + softplus(u)` with a lower bound only (a positive stiffness, a modulus),
- `u` without bounds.

A scale (`scale`) makes u dimensionless for parameters of large magnitude: with a lower
bound only, theta = lower + scale softplus(u); without bounds, theta = scale u.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

__all__ = ["Parameter", "KNOWN_PARAMETERS", "parameter"]


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One calibrated parameter.

    **Arguments:**

    - `name`: label (the key in `calibration.json`).
    - `initial`: start value in physical units; must lie strictly inside the bounds.
    - `lower`, `upper`: bounds in physical units, or None (open side).
    - `scale`: typical magnitude (physical units) for the unbounded and lower-bounded maps.
    """

    name: str
    initial: float
    lower: float | None = None
    upper: float | None = None
    scale: float = 1.0

    def __post_init__(self):
        for label, v in (("initial", self.initial), ("lower", self.lower), ("upper", self.upper),
                         ("scale", self.scale)):
            if v is not None and not math.isfinite(v):
                raise ValueError(f"parameter {self.name}: {label} must be finite, got {v}")
        if not self.scale > 0:
            raise ValueError(f"parameter {self.name}: scale must be positive, got {self.scale}")
        if self.upper is not None and self.lower is None:
            raise ValueError(f"parameter {self.name}: an upper bound needs a lower bound too")
        if self.lower is not None and self.upper is not None and not self.lower < self.upper:
            raise ValueError(f"parameter {self.name}: lower {self.lower} >= upper {self.upper}")
        inside = ((self.lower is None or self.initial > self.lower)
                  and (self.upper is None or self.initial < self.upper))
        if not inside:
            raise ValueError(
                f"parameter {self.name}: start value {self.initial} must lie strictly inside "
                f"({self.lower}, {self.upper})")

    def to_physical(self, u):
        """Physical value from the unconstrained u (differentiable)."""
        if self.lower is None:
            return self.scale * u
        if self.upper is None:
            return self.lower + self.scale * jax.nn.softplus(u)
        return self.lower + (self.upper - self.lower) * jax.nn.sigmoid(u)

    def to_unconstrained(self, value: float) -> float:
        """Inverse of `to_physical` for a value strictly inside the bounds."""
        if self.lower is None:
            return value / self.scale
        if self.upper is None:
            x = (value - self.lower) / self.scale
            # softplus^-1(x) = log(expm1(x)), written stably for large x
            return x + math.log(-math.expm1(-x))
        t = (value - self.lower) / (self.upper - self.lower)
        return math.log(t) - math.log1p(-t)

    def derivative(self, u):
        """d theta / d u at u (chain rule for the standard errors)."""
        return jax.grad(lambda v: self.to_physical(v))(jnp.asarray(u, dtype=float))


# Physical ranges of the parameters the command line knows: (lower, upper, scale).
KNOWN_PARAMETERS = {
    "epsilon": (0.0, 1.0, 1.0),  # KP penetration scaling (eq. 32), (0, 1]
    "restitution": (0.0, 1.0, 1.0),  # coefficient of restitution e, (0, 1]
    "friction": (0.0, None, 0.1),  # mu > 0
    "young_modulus": (0.0, None, 1e11),  # E > 0 [Pa]
}


def parameter(name: str, initial: float) -> Parameter:
    """A `Parameter` with the range of `KNOWN_PARAMETERS[name]`; unknown names raise."""
    if name not in KNOWN_PARAMETERS:
        raise ValueError(f"unknown parameter {name!r}; known: {sorted(KNOWN_PARAMETERS)}")
    lower, upper, scale = KNOWN_PARAMETERS[name]
    return Parameter(name, float(initial), lower, upper, scale)
