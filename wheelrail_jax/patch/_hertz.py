"""The Hertz contact ellipse (paper eq. 19-20; formulas.md §3.1-3.2).

Near the contact point the undeformed distance is `h = B x^2 + A y^2` with the paper's
curvature sums of eq. 20:

- `A = (kappa_{r,u} + kappa_{w,u}) / 2`: **lateral** (profile direction u, contact axis y_c),
- `B = (kappa_{r,s} + kappa_{w,s}) / 2`: **longitudinal** (rolling direction s, axis x_c),

both in 1/m and positive for a non-conformal contact. The semi-axes are (eq. 19)

    a = m c0 (along x_c),  b = n c0 (along y_c),  c0 = [3 pi N (h_w + h_r) / (4 (A + B))]^(1/3)
                                                       = [3 N / (4 E* (A + B))]^(1/3),

with `h_w + h_r = 1 / (pi E*)` for equal materials. The semi-axis in the direction of the
smaller curvature is the major one: with `m_maj, n_min` the classical Hertz coefficients
(Timoshenko & Goodier), `(m, n) = (m_maj, n_min)` when `B < A` and `(n_min, m_maj)` when
`B > A`.

The classical coefficients come from the complete elliptic integrals K(e), E(e) of the
ellipse eccentricity e (minor/major = k' = sqrt(1 - e^2)):

    rho = max(A, B) / min(A, B) = [E / k'^2 - K] / [K - E],
    m_maj = [2 E / (pi k'^2)]^(1/3),  n_min = m_maj k',  r = 2 K / (pi m_maj),

with the approach `delta = r (A + B) c0^2` and the stiffness `N = K_H delta^1.5`,
`K_H = (4/3) E* (A + B)^(-1/2) r^(-3/2)` (formulas.md §3.2).

K and E are computed with the arithmetic-geometric mean (12 fixed steps, exact to round-off
down to k' = 1e-8), written so that `K - E` and `E - k'^2 K` carry no cancellation near the
circle. The coefficients as functions of `ln rho` are tabulated once per process (on first
use, in NumPy): at 4097 uniform nodes over `0 <= ln rho <= ln 1e8`, k' is solved from rho by
Newton's method on `ln rho(ln k')` in complex arithmetic with a complex step of 1e-40, so
each node carries m_maj, n_min and r and their exact derivatives in `ln rho`. The JAX
functions evaluate the cubic Hermite interpolant of that table: relative error below 1e-13
against the Newton solution (`tests/test_hertz.py`), derivatives continuous, and one
gather instead of the 8 Newton steps of 12 AGM steps each (243 small kernels on the CPU,
23-36 us for the 8 contact slots of two wheelsets inside a simulation's step, against
about 2 us).
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..materials import Material
from .._checks import is_concrete

__all__ = [
    "HertzEllipse",
    "elliptic_integrals",
    "elliptic_k_and_s1",
    "hertz_coefficients",
    "hertz_ellipse",
    "hertz_ellipse_from_penetration",
    "hertz_stiffness",
]

_AGM_STEPS = 12
# Curvature ratios beyond this (a/b beyond about 1e-5) are clipped: the contact is then a line.
_MAX_RATIO = 1e8


def _agm(k_prime, xp=jnp, steps=_AGM_STEPS):
    """K(e) and S1 = (1 - E/K) / e^2 for the complementary modulus k' in (0, 1].

    AGM (fixed steps) with a_0 = 1, b_0 = k', c_n^2 = e^2 q_n; S1 = sum_n 2^(n-1) q_n is
    free of the 0/0 at the circle (S1 = 1/2 at k' = 1). `xp`: `jax.numpy`, or `numpy` for
    the complex-step table."""
    m = 1.0 - k_prime**2
    a, b, q, weight, s1 = 1.0, k_prime, 1.0, 0.5, 0.5
    for _ in range(steps):
        a_next = 0.5 * (a + b)
        q = q**2 * m / (16.0 * a_next**2)
        weight = 2.0 * weight
        a, b, s1 = a_next, xp.sqrt(a * b), s1 + weight * q
    return xp.pi / (2.0 * a), s1


def elliptic_integrals(k_prime):
    """Complete elliptic integrals K(e), E(e) from the complementary modulus k' = sqrt(1-e^2).

    **Arguments:**

    - `k_prime`: k' in (0, 1], shape `(...)` (scipy's `ellipk(1 - k'^2)`, `ellipe(...)`).

    **Returns:** `(K, E)`, each of shape `(...)`.
    """
    return _elliptic_integrals(jnp.asarray(k_prime, dtype=float))


def elliptic_k_and_s1(k_prime, steps: int = _AGM_STEPS):
    """K(e) and S1 = (1 - E(e)/K(e)) / e^2 from the complementary modulus k' = sqrt(1 - e^2),
    so that K - E = e^2 K S1 without the cancellation at e -> 0 (S1 = 1/2 at k' = 1).

    **Arguments:** `k_prime` in (0, 1], shape `(...)`; `steps`: static number of AGM steps
    (the AGM converges quadratically: 6 steps reach double precision from k' = 1e-3,
    7 steps from k' = 1e-5).

    **Returns:** `(K, S1)`, each of shape `(...)`. Differentiable in k'.
    """
    return _agm(jnp.asarray(k_prime, dtype=float), steps=steps)


@jax.jit
def _elliptic_integrals(k_prime):
    big_k, s1 = _agm(k_prime)
    return big_k, big_k * (1.0 - (1.0 - k_prime**2) * s1)


_TABLE_NODES = 4097
_TABLE_STEP = np.log(_MAX_RATIO) / (_TABLE_NODES - 1)


@functools.cache
def _coefficient_table() -> np.ndarray:
    """(6, `_TABLE_NODES`): m_maj, n_min, r at `ln rho = j * _TABLE_STEP` and their
    derivatives in `ln rho` (module docstring)."""
    complex_step = 1e-40
    log_rho = _TABLE_STEP * np.arange(_TABLE_NODES) + 1j * complex_step

    def log_ratio(u):  # ln rho as a function of u = ln k'
        k_prime = np.exp(u)
        _, s1 = _agm(k_prime, np)
        return np.log((1.0 - s1) / (k_prime**2 * s1))

    u = -2.0 / 3.0 * log_rho
    for _ in range(40):
        slope = (log_ratio(u + 1e-7) - log_ratio(u - 1e-7)) / 2e-7
        u = u - (log_ratio(u) - log_rho) / slope
    k_prime = np.exp(u)
    big_k, s1 = _agm(k_prime, np)
    big_e = big_k * (1.0 - (1.0 - k_prime**2) * s1)
    m_major = (2.0 * big_e / (np.pi * k_prime**2)) ** (1.0 / 3.0)
    values = np.stack([m_major, m_major * k_prime, 2.0 * big_k / (np.pi * m_major)])
    return np.concatenate([values.real, values.imag / complex_step])


def _check_curvatures(curvature_lateral, curvature_longitudinal):
    if not is_concrete(curvature_lateral, curvature_longitudinal):
        return
    for name, value in (("lateral", curvature_lateral), ("longitudinal", curvature_longitudinal)):
        v = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(v) & (v > 0.0)):
            raise ValueError(
                f"the {name} curvature sum must be positive and finite for a Hertz contact "
                f"(non-conformal), got {v} 1/m"
            )


def hertz_coefficients(curvature_lateral, curvature_longitudinal):
    """Hertz coefficients m, n (eq. 19) and the approach coefficient r.

    **Arguments:**

    - `curvature_lateral`: A of eq. 20 [1/m], > 0, shape `(...)`.
    - `curvature_longitudinal`: B of eq. 20 [1/m], > 0, broadcastable.

    **Returns:** `(m, n, r)` [-]: the semi-axes are `a = m c0` along x_c (rolling) and
    `b = n c0` along y_c (lateral); the approach is `delta = r (A + B) c0^2`. The classical
    table (formulas.md §3.1) is `(m, n)` for `B < A` and `(n, m)` for `B > A`, at
    `cos(theta) = |B - A| / (A + B)`. Smooth in both curvatures, including A = B.
    """
    _check_curvatures(curvature_lateral, curvature_longitudinal)
    lat, lon = jnp.broadcast_arrays(
        jnp.asarray(curvature_lateral, dtype=float),
        jnp.asarray(curvature_longitudinal, dtype=float),
    )
    return _coefficients(lat, lon)


@jax.jit
def _coefficients(lat, lon):
    tiny = jnp.finfo(lat.dtype).tiny
    signed = jnp.log(jnp.maximum(lat, tiny)) - jnp.log(jnp.maximum(lon, tiny))
    # |signed| with the right-hand derivative at 0, so that A = B gets the one-sided slope
    # (m and n are smooth there; a plain abs would give a zero gradient).
    log_rho = jnp.minimum(jnp.where(signed >= 0.0, signed, -signed), np.log(_MAX_RATIO))
    position = log_rho / _TABLE_STEP
    j = jnp.clip(jnp.floor(position), 0, _TABLE_NODES - 2).astype(jnp.int32)
    t = position - j
    table = jnp.asarray(_coefficient_table())
    v0, v1 = table[:3, j], table[:3, j + 1]
    d0, d1 = table[3:, j] * _TABLE_STEP, table[3:, j + 1] * _TABLE_STEP
    t2, t3 = t * t, t * t * t
    m_major, n_minor, r = ((2 * t3 - 3 * t2 + 1) * v0 + (t3 - 2 * t2 + t) * d0
                           + (3 * t2 - 2 * t3) * v1 + (t3 - t2) * d1)
    x_is_major = signed >= 0.0  # B <= A: the rolling direction has the smaller curvature
    m = jnp.where(x_is_major, m_major, n_minor)
    n = jnp.where(x_is_major, n_minor, m_major)
    return m, n, r


def hertz_stiffness(curvature_lateral, curvature_longitudinal, material: Material):
    """Hertz stiffness K_H of `N = K_H delta^1.5` (eq. 39; formulas.md §3.2).

    **Arguments:**

    - `curvature_lateral`, `curvature_longitudinal`: A, B of eq. 20 [1/m], shape `(...)`.
    - `material`: `Material` (uses E and nu through E* = E / (2 (1 - nu^2))).

    **Returns:** K_H [N/m^1.5], shape `(...)`. For a sphere of radius R against a plane
    (A = B = 1/(2R)) it is (4/3) E* sqrt(R).
    """
    _, _, r = hertz_coefficients(curvature_lateral, curvature_longitudinal)
    total = jnp.asarray(curvature_lateral) + jnp.asarray(curvature_longitudinal)
    return 4.0 / 3.0 * material.contact_modulus / (jnp.sqrt(total) * r**1.5)


class HertzEllipse(eqx.Module):
    """A Hertz contact patch (all fields shape `(...)`, SI units).

    - `a`: semi-axis [m] along the rolling direction x_c; `b`: semi-axis [m] along y_c.
    - `normal_force` N [N]; `penetration` delta [m] (approach); `max_pressure` p0 [Pa]
      = 3 N / (2 pi a b); `stiffness` K_H [N/m^1.5].
    - `in_contact`: bool; where False, a, b, N and p0 are 0.
    """

    a: jax.Array
    b: jax.Array
    normal_force: jax.Array
    penetration: jax.Array
    max_pressure: jax.Array
    stiffness: jax.Array
    in_contact: jax.Array


def _positive_part_pow(x, power):
    """x^power for x > 0, 0 otherwise, with finite gradients at and below 0."""
    positive = x > 0.0
    return jnp.where(positive, jnp.where(positive, x, 1.0) ** power, 0.0)


def hertz_ellipse(curvature_lateral, curvature_longitudinal, normal_force, material: Material):
    """Hertz ellipse for a given normal force (eq. 19-20).

    **Arguments:**

    - `curvature_lateral`, `curvature_longitudinal`: A, B of eq. 20 [1/m], shape `(...)`.
    - `normal_force`: N [N], shape `(...)`; N <= 0 gives an empty patch (`in_contact` False).
    - `material`: `Material`.

    **Returns:** `HertzEllipse`.
    """
    if is_concrete(normal_force) and not np.all(np.isfinite(np.asarray(normal_force))):
        raise ValueError("the normal force must be finite")
    m, n, r = hertz_coefficients(curvature_lateral, curvature_longitudinal)
    total = jnp.asarray(curvature_lateral) + jnp.asarray(curvature_longitudinal)
    estar = material.contact_modulus
    force = jnp.asarray(normal_force, dtype=float)
    c0 = _positive_part_pow(3.0 * force / (4.0 * estar * total), 1.0 / 3.0)
    return _assemble(m, n, r, total, c0, estar)


def hertz_ellipse_from_penetration(
    curvature_lateral, curvature_longitudinal, penetration, material: Material
):
    """Hertz ellipse and normal force for a given penetration (eq. 19-21, 39).

    **Arguments:**

    - `curvature_lateral`, `curvature_longitudinal`: A, B of eq. 20 [1/m], shape `(...)`.
    - `penetration`: delta [m] (eq. 21), shape `(...)`; delta <= 0 is no contact (zeros and
      `in_contact` False, finite gradients).
    - `material`: `Material`.

    **Returns:** `HertzEllipse` with `N = K_H delta^1.5`.
    """
    m, n, r = hertz_coefficients(curvature_lateral, curvature_longitudinal)
    total = jnp.asarray(curvature_lateral) + jnp.asarray(curvature_longitudinal)
    delta = jnp.asarray(penetration, dtype=float)
    c0 = _positive_part_pow(delta / (r * total), 0.5)
    return _assemble(m, n, r, total, c0, material.contact_modulus)


def _assemble(m, n, r, total, c0, estar):
    in_contact = c0 > 0.0
    a, b = m * c0, n * c0
    force = 4.0 / 3.0 * estar * total * c0**3
    penetration = r * total * c0**2
    stiffness = 4.0 / 3.0 * estar / (jnp.sqrt(total) * r**1.5)
    # p0 = 3 N / (2 pi a b) = 2 E* (A + B) c0 / (pi m n), linear in c0 (no 0/0 at c0 = 0).
    max_pressure = 2.0 * estar * total * c0 / (jnp.pi * m * n)
    return HertzEllipse(a, b, force, penetration, max_pressure, stiffness, in_contact)
