"""Kalker's creep coefficients c11, c22, c23, c33 and his linear theory.

Source of the values: Kalker, *Three-dimensional elastic bodies in rolling contact* (1990),
Table E.3 ("Kalker coefficients Cij of the linear theory, elliptical contact areas"), at
Poisson's ratio 0, 0.25, 0.5 and g = a/b or b/a = 0.1, 0.2, ..., 1. The c11, c22, c23 columns
are those quoted in CONTACT's `linrol` routine (eve70a/CONTACT, `src/m_hertz.f90`, gathered in
formulas.md §7.1, [V]); the c33 column is not in CONTACT and is taken from the same table as
commonly reproduced (e.g. in railway-dynamics handbooks), tagged [M]: its nodes are
consistent with Kalker's asymptote c33 -> pi^2 / (16 (1 - nu) g) for a << b.

Interpolation (smooth, jit/vmap/grad-safe):
- in the shape: a not-a-knot cubic spline (C2) of `ln c` against `t = ln(a/b)` through the 19
  table nodes a/b = 0.1 ... 1 ... 10 (the two halves of the table share a/b = 1). Both
  quantities are logarithmic because the coefficients follow power laws at the ends (c23 ~
  (a/b)^(1/2) for a << b, ~ (a/b)^(3/2) for a >> b).
- in Poisson's ratio: quadratic Lagrange interpolation of `1/c` through nu = 0, 0.25, 0.5,
  as CONTACT does (exact at the nodes).
- outside 0.1 <= a/b <= 10: Kalker's asymptotic formulas for c11, c22, c23 (formulas.md
  §7.1), scaled to be continuous with the table at the end node; c33 continues the power law
  of the last table interval.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import scipy.interpolate

from .._arrays import host_array

__all__ = ["kalker_coefficients", "kalker_linear"]

# Rows g = 0.1 ... 1.0; columns nu = 0, 0.25, 0.5.
# Case 1: a/b = g <= 1.
_C11_AB = [[2.51, 3.31, 4.85], [2.59, 3.37, 4.81], [2.68, 3.44, 4.80], [2.78, 3.53, 4.82],
           [2.88, 3.62, 4.83], [2.98, 3.72, 4.91], [3.09, 3.81, 4.97], [3.19, 3.91, 5.05],
           [3.29, 4.01, 5.12], [3.40, 4.12, 5.20]]
_C22_AB = [[2.51, 2.52, 2.53], [2.59, 2.63, 2.66], [2.68, 2.75, 2.81], [2.78, 2.88, 2.98],
           [2.88, 3.01, 3.14], [2.98, 3.14, 3.31], [3.09, 3.28, 3.48], [3.19, 3.41, 3.65],
           [3.29, 3.54, 3.82], [3.40, 3.67, 3.98]]
_C23_AB = [[0.334, 0.473, 0.731], [0.483, 0.603, 0.809], [0.607, 0.715, 0.889],
           [0.720, 0.823, 0.977], [0.827, 0.929, 1.07], [0.930, 1.03, 1.18],
           [1.03, 1.14, 1.29], [1.13, 1.25, 1.40], [1.23, 1.36, 1.51], [1.33, 1.47, 1.63]]
_C33_AB = [[6.42, 8.28, 11.7], [3.46, 4.27, 5.66], [2.49, 2.96, 3.72], [2.02, 2.32, 2.77],
           [1.74, 1.93, 2.22], [1.56, 1.68, 1.86], [1.43, 1.50, 1.60], [1.34, 1.37, 1.41],
           [1.27, 1.27, 1.26], [1.21, 1.19, 1.16]]
# Case 2: b/a = g <= 1.
_C11_BA = [[10.7, 11.7, 12.9], [6.96, 7.78, 8.82], [5.57, 6.34, 7.34], [4.84, 5.57, 6.57],
           [4.37, 5.10, 6.11], [4.06, 4.78, 5.80], [3.82, 4.54, 5.58], [3.65, 4.36, 5.42],
           [3.51, 4.22, 5.30], [3.40, 4.12, 5.20]]
_C22_BA = [[10.7, 12.8, 16.0], [6.96, 8.14, 9.79], [5.57, 6.40, 7.51], [4.84, 5.48, 6.31],
           [4.37, 4.90, 5.56], [4.06, 4.50, 5.04], [3.82, 4.21, 4.67], [3.65, 3.99, 4.39],
           [3.51, 3.81, 4.16], [3.40, 3.67, 3.98]]
_C23_BA = [[12.2, 14.6, 18.0], [5.72, 6.63, 7.89], [3.79, 4.32, 5.01], [2.88, 3.24, 3.70],
           [2.35, 2.62, 2.96], [2.01, 2.23, 2.50], [1.76, 1.95, 2.18], [1.58, 1.75, 1.94],
           [1.44, 1.59, 1.77], [1.33, 1.47, 1.63]]
_C33_BA = [[0.779, 0.526, 0.228], [0.825, 0.601, 0.341], [0.868, 0.674, 0.446],
           [0.912, 0.747, 0.549], [0.958, 0.819, 0.650], [1.01, 0.892, 0.751],
           [1.05, 0.965, 0.852], [1.10, 1.04, 0.954], [1.16, 1.11, 1.06], [1.21, 1.19, 1.16]]

_G = np.arange(1, 11) / 10.0
_NU_NODES = (0.0, 0.25, 0.5)
_T_MIN, _T_MAX = float(np.log(0.1)), float(np.log(10.0))


def _table():
    """Nodes t = ln(a/b) (19,) and ln c of shape (19, 4 coefficients, 3 nu)."""
    t = np.concatenate([np.log(_G), -np.log(_G[::-1][1:])])
    per_coefficient = []
    for ab, ba in ((_C11_AB, _C11_BA), (_C22_AB, _C22_BA), (_C23_AB, _C23_BA),
                   (_C33_AB, _C33_BA)):
        ab, ba = np.asarray(ab), np.asarray(ba)
        per_coefficient.append(np.concatenate([ab, ba[::-1][1:]], axis=0))
    return t, np.log(np.stack(per_coefficient, axis=1))


_T_NODES, _LOG_C = _table()
_T_JAX = host_array(_T_NODES)
_LOG_C_FLAT = host_array(_LOG_C.reshape(len(_T_NODES), 12))
# Knot slopes of the not-a-knot cubic spline (SciPy, in NumPy), evaluated below in Hermite
# form: the same spline, with a much smaller program than a general interpolator call.
_SLOPES = host_array(scipy.interpolate.CubicSpline(
    _T_NODES, _LOG_C.reshape(len(_T_NODES), 12), axis=0, bc_type="not-a-knot")(_T_NODES, 1))


def _spline(t):
    """Not-a-knot cubic spline of ln c through the table nodes; t (n,) -> (n, 12)."""
    i = jnp.clip(jnp.searchsorted(_T_JAX, t) - 1, 0, len(_T_NODES) - 2)
    h = (_T_JAX[i + 1] - _T_JAX[i])[:, None]
    s = (t - _T_JAX[i])[:, None] / h
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * _LOG_C_FLAT[i] + (s3 - 2 * s2 + s) * h * _SLOPES[i]
            + (3 * s2 - 2 * s3) * _LOG_C_FLAT[i + 1] + (s3 - s2) * h * _SLOPES[i + 1])


def _lagrange_inverse(c_nodes, nu):
    """Quadratic Lagrange interpolation of 1/c through nu = 0, 0.25, 0.5; c_nodes (..., 3)."""
    w0 = 8.0 * (nu - 0.25) * (nu - 0.5)
    w1 = -16.0 * nu * (nu - 0.5)
    w2 = 8.0 * nu * (nu - 0.25)
    return 1.0 / (w0 / c_nodes[..., 0] + w1 / c_nodes[..., 1] + w2 / c_nodes[..., 2])


def _asymptotes(g_ab, nu):
    """Kalker's asymptotic c11, c22, c23 for a << b (g_ab = a/b) and a >> b (formulas.md §7.1).

    Returns two tuples (small a/b, large a/b), each of three arrays."""
    pi = jnp.pi
    g = g_ab
    small = (
        pi**2 / (4.0 * (1.0 - nu)) * jnp.ones_like(g),
        pi**2 / 4.0 * jnp.ones_like(g),
        pi * jnp.sqrt(g) / (3.0 * (1.0 - nu)) * (1.0 + nu * (jnp.log(16.0 / g) - 5.0)),
    )
    gb = 1.0 / g_ab  # b/a
    lam = jnp.log(16.0 / gb**2)
    ln4 = jnp.log(4.0)
    large = (
        2.0 * pi / ((lam - 2.0 * nu) * gb) * (1.0 + (3.0 - ln4) / (lam - 2.0 * nu)),
        2.0 * pi / gb * (1.0 + (1.0 - nu) * (3.0 - ln4) / ((1.0 - nu) * lam + 2.0 * nu))
        / ((1.0 - nu) * lam + 2.0 * nu),
        2.0 * pi / (3.0 * gb**1.5 * ((1.0 - nu) * lam - 2.0 + 4.0 * nu)),
    )
    return small, large


def _table_coefficients(t, nu):
    """Spline + Lagrange evaluation at t inside the table range; returns (..., 4)."""
    shape = jnp.shape(t)
    log_c = _spline(jnp.reshape(t, (-1,))).reshape(shape + (4, 3))
    return _lagrange_inverse(jnp.exp(log_c), nu[..., None])


def _check_inputs(a_over_b, poisson_ratio):
    """Reject non-physical concrete inputs before they become NaN under jit."""
    if isinstance(a_over_b, jax.core.Tracer) or isinstance(poisson_ratio, jax.core.Tracer):
        return
    ratio, nu = np.asarray(a_over_b, dtype=float), np.asarray(poisson_ratio, dtype=float)
    if not np.all(np.isfinite(ratio) & (ratio > 0.0)):
        raise ValueError(f"a/b must be positive and finite, got {ratio}")
    if not np.all((nu >= 0.0) & (nu <= 0.5)):
        raise ValueError(f"Poisson's ratio must lie in [0, 0.5], got {nu}")


def kalker_coefficients(a_over_b, poisson_ratio):
    """Kalker's linear creep coefficients (c11, c22, c23, c33) of an elliptic contact.

    Smooth in both arguments (see the module notes for the table and the interpolation).

    **Arguments:**

    - `a_over_b`: semi-axis ratio a/b > 0 [-], a along the rolling direction x, b lateral;
      shape `(...)`. Values outside [0.1, 10] use Kalker's asymptotes.
    - `poisson_ratio`: nu [-], in [0, 0.5], broadcastable to `a_over_b`.

    **Returns:** a tuple `(c11, c22, c23, c33)` [-], each of the broadcast shape. They enter
    Kalker's linear theory as `Fx = -G c^2 c11 xi`, `Fy = -G c^2 (c22 eta + c c23 phi)`,
    `Mz = -G c^3 (-c23 eta + c c33 phi)` with c = sqrt(a b) (`kalker_linear`).
    """
    _check_inputs(a_over_b, poisson_ratio)
    a_over_b, nu = jnp.broadcast_arrays(
        jnp.asarray(a_over_b, dtype=float), jnp.asarray(poisson_ratio, dtype=float)
    )
    return _coefficients(a_over_b, nu)


@jax.jit
def _coefficients(a_over_b, nu):
    t = jnp.log(a_over_b)
    inside = _table_coefficients(jnp.clip(t, _T_MIN, _T_MAX), nu)

    # Outside the table: asymptotes scaled to the end nodes (c11, c22, c23); power law (c33).
    g_lo = jnp.full_like(t, 0.1)
    g_hi = jnp.full_like(t, 10.0)
    # Each asymptote is evaluated only in its own range, so that the unused one cannot
    # produce inf (its denominators vanish at some a/b inside the table) and NaN gradients.
    small, _ = _asymptotes(jnp.exp(jnp.clip(t, -30.0, _T_MIN)), nu)
    _, large = _asymptotes(jnp.exp(jnp.clip(t, _T_MAX, 30.0)), nu)
    small_end, _ = _asymptotes(g_lo, nu)
    _, large_end = _asymptotes(g_hi, nu)
    # Table nodes at the ends (the spline interpolates them), interpolated in nu.
    end_lo = _lagrange_inverse(jnp.exp(jnp.asarray(_LOG_C[0])), nu[..., None])
    next_lo = _lagrange_inverse(jnp.exp(jnp.asarray(_LOG_C[1])), nu[..., None])
    next_hi = _lagrange_inverse(jnp.exp(jnp.asarray(_LOG_C[-2])), nu[..., None])
    end_hi = _lagrange_inverse(jnp.exp(jnp.asarray(_LOG_C[-1])), nu[..., None])
    step = _T_NODES[1] - _T_NODES[0]
    slope_lo = (jnp.log(next_lo[..., 3]) - jnp.log(end_lo[..., 3])) / step
    slope_hi = (jnp.log(end_hi[..., 3]) - jnp.log(next_hi[..., 3])) / step

    out = []
    for k in range(3):
        below = small[k] * end_lo[..., k] / small_end[k]
        above = large[k] * end_hi[..., k] / large_end[k]
        out.append(jnp.where(t < _T_MIN, below, jnp.where(t > _T_MAX, above, inside[..., k])))
    c33_below = end_lo[..., 3] * jnp.exp(slope_lo * (jnp.minimum(t, _T_MIN) - _T_MIN))
    c33_above = end_hi[..., 3] * jnp.exp(slope_hi * (jnp.maximum(t, _T_MAX) - _T_MAX))
    out.append(jnp.where(t < _T_MIN, c33_below, jnp.where(t > _T_MAX, c33_above, inside[..., 3])))
    return tuple(out)


def kalker_linear(a, b, xi, eta, phi, shear_modulus, poisson_ratio):
    """Kalker's linear theory of rolling contact: forces and spin moment on the wheel.

    **Arguments** (all broadcastable, shape `(...)`):

    - `a`, `b`: semi-axes [m] of the contact ellipse, a along the rolling direction x_c, b
      lateral along y_c.
    - `xi`, `eta` [-], `phi` [1/m]: creepages of the wheel relative to the rail (eq. 34-36,
      docs/conventions.md).
    - `shear_modulus` G [Pa], `poisson_ratio` nu [-].

    **Returns:** `(fx, fy, mz)`: `Fx = -G c^2 c11 xi` [N], `Fy = -G c^2 (c22 eta + c c23 phi)`
    [N], `Mz = -G c^3 (-c23 eta + c c33 phi)` [N m] about the normal through the ellipse
    centre, with c = sqrt(a b), in the contact frame (positive sense x_c -> y_c).
    """
    c11, c22, c23, c33 = kalker_coefficients(a / b, poisson_ratio)
    c2 = a * b
    c = jnp.sqrt(c2)
    g = shear_modulus
    fx = -g * c2 * c11 * xi
    fy = -g * c2 * (c22 * eta + c * c23 * phi)
    mz = -g * c2 * c * (-c23 * eta + c * c33 * phi)
    return fx, fy, mz
