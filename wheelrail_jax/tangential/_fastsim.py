"""FASTSIM: Kalker's simplified theory of rolling contact (Kalker 1982, VSD 11:1-13).

The contact is a bed of independent springs with flexibilities L1, L2, L3 (formulas.md §7.2).
Each strip y of the patch is marched from its leading edge (+x, where material enters) to its
trailing edge; the traction grows with the rigid slip until it reaches the traction bound
mu p_n and then slides.

Signs follow docs/conventions.md (and CONTACT's module 3): creepages of the wheel (body 1)
relative to the rail, forces on the wheel, rigid slip w = (xi - phi y, eta + phi x) about the
origin of the given coordinates, Mz = sum (x p_y - y p_x) dA about that origin. In the linear
regime Fx = -G a b c11 xi.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._safe import safe_norm

__all__ = [
    "Flexibilities",
    "fastsim_flexibilities",
    "fastsim_march",
    "fastsim_grid",
    "fastsim_strips",
    "fastsim_ellipse",
]

_BOUNDS = ("elliptic", "parabolic")
_MODES = ("three", "one")


class Flexibilities(eqx.Module):
    """FASTSIM flexibilities [m^3/N] and the length c = sqrt(a b) [m] that weights spin in the
    single-flexibility mode (formulas.md §7.2)."""

    l1: jax.Array
    l2: jax.Array
    l3: jax.Array
    c: jax.Array


def fastsim_flexibilities(a, b, material) -> Flexibilities:
    """Kalker's flexibilities for an ellipse of semi-axes `a` (rolling direction) and `b` [m].

    L1 = 8a/(3 G c11), L2 = 8a/(3 G c22), L3 = pi a^2/(4 G c c23), c = sqrt(a b), with c11, c22,
    c23 from Kalker's linear theory at a/b and the material's Poisson ratio.

    **Arguments:**

    - `a`, `b`: semi-axes [m], scalars or broadcastable arrays.
    - `material`: `wheelrail_jax.Material` (uses `shear_modulus`, `poisson_ratio`).
    """
    from ._kalker import kalker_coefficients

    a = jnp.asarray(a, dtype=float)
    b = jnp.asarray(b, dtype=float)
    g_mod = material.shear_modulus
    c11, c22, c23, _ = kalker_coefficients(a / b, material.poisson_ratio)
    c = jnp.sqrt(a * b)
    return Flexibilities(
        l1=8.0 * a / (3.0 * g_mod * c11),
        l2=8.0 * a / (3.0 * g_mod * c22),
        l3=jnp.pi * a**2 / (4.0 * g_mod * c * c23),
        c=c,
    )


def _effective_flexibilities(xi, eta, phi, flex: Flexibilities, flexibility: str):
    if flexibility == "three":
        return flex.l1, flex.l2, flex.l3
    # One weighted flexibility L = (L1|xi| + L2|eta| + L3 c|phi|) / sqrt(xi^2 + eta^2 + c^2 phi^2)
    num = flex.l1 * jnp.abs(xi) + flex.l2 * jnp.abs(eta) + flex.l3 * flex.c * jnp.abs(phi)
    den = safe_norm(jnp.hypot(xi, eta), flex.c * phi)
    pos = den > 0.0
    lone = jnp.where(pos, num / jnp.where(pos, den, 1.0), flex.l1)
    return lone, lone, lone


def fastsim_march(x, y, dx, bound, xi, eta, phi, mu, flex: Flexibilities, *, flexibility="three",
                  spin_offset=0.0):
    """FASTSIM on points ordered along strips, leading edge first.

    **Arguments:**

    - `x`: (n_strips, n_x) longitudinal positions [m], column 0 at the leading edge (+x).
    - `y`: (n_strips,) strip positions [m].
    - `dx`: (n_strips,) marching step [m] (= element length), per strip.
    - `bound`: (n_strips, n_x) normal pressure p_n [Pa] at the points; points with p_n = 0 are
      outside the contact and reset the springs.
    - `xi`, `eta` [-], `phi` [1/m]: creepages (scalars); `mu` friction coefficient.
    - `flex`: `Flexibilities`; `flexibility`: "three" (L1, L2, L3) or "one" (weighted L).
    - `spin_offset`: the spin part of the lateral slip is taken at x + spin_offset dx (0: the
      element centre; CONTACT's FASTSIM uses 1/6, as its exact steady-rolling solver). The
      difference is first order in dx.

    **Returns:** tractions `(px, py)` [Pa], each (n_strips, n_x), on the wheel.
    """
    if flexibility not in _MODES:
        raise ValueError(f"flexibility must be one of {_MODES}, got {flexibility!r}")
    l1, l2, l3 = _effective_flexibilities(xi, eta, phi, flex, flexibility)
    limit = mu * bound

    def step(p, col):
        x_k, lim_k = col
        # Trial (adhesion) traction: the springs stretch by the rigid slip over one step.
        tx = p[0] - dx * (xi / l1 - phi * y / l3)
        ty = p[1] - dx * (eta / l2 + phi * (x_k + spin_offset * dx) / l3)
        mag = safe_norm(tx, ty)
        slips = mag > lim_k
        scale = jnp.where(slips, lim_k / jnp.where(slips, mag, 1.0), 1.0)
        new = (tx * scale, ty * scale)
        return new, new

    zeros = jnp.zeros(jnp.shape(y), dtype=float)
    _, (px, py) = jax.lax.scan(step, (zeros, zeros), (x.T, limit.T))
    return px.T, py.T


def _totals(px, py, x, y, area):
    fx = jnp.sum(px * area)
    fy = jnp.sum(py * area)
    mz = jnp.sum((x * py - y[:, None] * px) * area)
    return fx, fy, mz


def fastsim_grid(pn, x, y, xi, eta, phi, mu, flex: Flexibilities, *, flexibility="three",
                 spin_offset=0.0):
    """FASTSIM on a rectangular grid of element centres (CONTACT's discretisation, DQ = DX).

    **Arguments:**

    - `pn`: (n_y, n_x) traction bound p_n [Pa] at element centres (0 outside the contact).
    - `x`: (n_x,) ascending, uniformly spaced element centres [m]; `y`: (n_y,) [m].
    - `xi`, `eta`, `phi`, `mu`, `flex`, `flexibility`, `spin_offset`: as in `fastsim_march`.

    **Returns:** `(Fx, Fy, Mz)` [N, N, N m] on the wheel, Mz about the origin.
    """
    x = jnp.asarray(x, dtype=float)
    y = jnp.asarray(y, dtype=float)
    dx = x[1] - x[0]
    dy = y[1] - y[0] if y.shape[0] > 1 else jnp.asarray(1.0)
    xs = jnp.broadcast_to(x[::-1], pn.shape)
    px, py = fastsim_march(
        xs, y, jnp.full(y.shape, dx), pn[:, ::-1], xi, eta, phi, mu, flex,
        flexibility=flexibility, spin_offset=spin_offset,
    )
    return _totals(px, py, xs, y, dx * dy)


def fastsim_strips(
    y, x_half, width, p_strip, xi, eta, phi, mu, flex: Flexibilities, *, n_x=64,
    bound="elliptic", flexibility="three",
):
    """FASTSIM strip-wise on a patch given as strips (KP, SDEC or elliptic patches).

    Each strip i spans x in [-x_half_i, x_half_i] and is cut into `n_x` equal elements; the
    traction bound is p_strip_i sqrt(1 - x^2/x_half_i^2) ("elliptic", Hertz/KP/SDEC pressure)
    or p_strip_i (1 - x^2/x_half_i^2) ("parabolic", Kalker's original FASTSIM bound).

    **Arguments:**

    - `y`: (n_strips,) strip centres [m]; `x_half`: (n_strips,) half-lengths x_L(y) [m], 0 for
      empty strips; `width`: (n_strips,) or scalar strip width [m].
    - `p_strip`: (n_strips,) pressure at x = 0 of each strip [Pa]. For a KP patch
      (`wheelrail_jax.patch.KPPatch`): y = patch.y, x_half = patch.x_lead (0 outside),
      width = patch.ds, p_strip = the KP pressure on the strip's centre line.
    - `xi`, `eta` [-], `phi` [1/m]: creepages about the origin y = 0, x = 0; `mu`: friction.
    - `flex`: `Flexibilities`; `n_x` (static): elements per strip; `bound`, `flexibility`.

    **Returns:** `(Fx, Fy, Mz)` [N, N, N m] on the wheel, Mz about the origin.
    """
    if bound not in _BOUNDS:
        raise ValueError(f"bound must be one of {_BOUNDS}, got {bound!r}")
    y = jnp.asarray(y, dtype=float)
    x_half = jnp.asarray(x_half, dtype=float)
    width = jnp.broadcast_to(jnp.asarray(width, dtype=float), y.shape)
    # Element centres, leading edge first: x_k = x_L (1 - (2k+1)/n_x).
    s = 1.0 - (2.0 * np.arange(n_x) + 1.0) / n_x
    xs = x_half[:, None] * s[None, :]
    if bound == "elliptic":
        shape = np.sqrt(1.0 - s**2)
    else:
        shape = 1.0 - s**2
    pn = jnp.asarray(p_strip, dtype=float)[:, None] * shape[None, :]
    dx = 2.0 * x_half / n_x
    px, py = fastsim_march(xs, y, dx, pn, xi, eta, phi, mu, flex, flexibility=flexibility)
    return _totals(px, py, xs, y, (dx * width)[:, None])


def fastsim_ellipse(
    a, b, normal_force, xi, eta, phi, mu, material, *, n_strips=64, n_x=64,
    bound="elliptic", flexibility="three",
):
    """FASTSIM on a Hertzian ellipse of semi-axes `a` (rolling direction) and `b` [m].

    The bound is the Hertz pressure 3N/(2 pi a b) sqrt(1 - x^2/a^2 - y^2/b^2) ("elliptic") or
    Kalker's parabolic 2N/(pi a b)(1 - x^2/a^2 - y^2/b^2) ("parabolic"); both integrate to N.

    **Arguments:**

    - `a`, `b` [m]; `normal_force` N [N]; `xi`, `eta` [-], `phi` [1/m] about the centre;
      `mu`; `material`: `Material`.
    - `n_strips`, `n_x` (static): discretisation; `bound`, `flexibility` as in `fastsim_strips`.

    **Returns:** `(Fx, Fy, Mz)` [N, N, N m] on the wheel, Mz about the centre.
    """
    a = jnp.asarray(a, dtype=float)
    b = jnp.asarray(b, dtype=float)
    t = -1.0 + (2.0 * np.arange(n_strips) + 1.0) / n_strips
    y = b * t
    x_half = a * np.sqrt(1.0 - t**2)
    if bound == "elliptic":
        p_strip = 3.0 * normal_force / (2.0 * jnp.pi * a * b) * np.sqrt(1.0 - t**2)
    else:
        p_strip = 2.0 * normal_force / (jnp.pi * a * b) * (1.0 - t**2)
    flex = fastsim_flexibilities(a, b, material)
    return fastsim_strips(
        y, x_half, 2.0 * b / n_strips, p_strip, xi, eta, phi, mu, flex,
        n_x=n_x, bound=bound, flexibility=flexibility,
    )
