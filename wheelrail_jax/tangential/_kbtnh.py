"""KBTNH: creep forces of SDEC patches by interpolation in a precomputed table (paper §6.2,
eq. 52-56, Tab. 2-3).

The table (`wheelrail_jax.tables.KbtnhTable`) stores f_x, f_y, m_z on (g, psi, v, alpha, chi)
for xi_n >= 0 and chi >= 0 only. Other inputs use the two symmetries of the steady-rolling
problem on an SDEC patch (both verified with the solvers in tests/test_kbtnh.py):

1. **Reversal**: (xi, eta, phi) -> -(xi, eta, phi) reverses all tractions:
   (f_x, f_y, m_z) -> -(f_x, f_y, m_z).
2. **Mirror y -> -y** (b_neg <-> b_pos, so psi -> -psi): eta -> -eta, phi -> -phi, and
   (f_x, f_y, m_z) -> (f_x, -f_y, -m_z).

Reversal first brings xi_n >= 0, then the mirror brings chi >= 0. These reproduce the
16 cells of Tab. 3, except the cell (xi >= 0, chi < 0, eta < 0, psi < 0), which the paper
lists as (f_x^3, -f_y^3, -m_z^3); the mirror maps it to cell 1 (eta > 0, psi > 0), i.e.
(f_x^1, -f_y^1, -m_z^1), which is what is implemented (a misprint in Tab. 3).

Tables with scaled creepage axes (`wheelrail_jax.tables`, format 2) store u_v = k_v(g) v and
u_chi = k_chi(g) chi; the lookup scales v and chi with the factors interpolated linearly in g
between the g nodes (exact at the nodes) before interpolating.

Outside the table's domain each input (g, psi, v, chi after scaling; alpha is always inside
after the symmetries) is clipped to its axis range (the paper truncates, §7) and the
evaluation is flagged `clipped`; NaN inputs are flagged too.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._checks import is_concrete
from .._safe import safe_norm
from ._sdec import check_sdec_axes, sdec_pmax

__all__ = ["kbtnh_lookup", "kbtnh_lookup_reduced", "kbtnh_forces"]


def _locate(x, knots):
    """Interval index i and weight t in [0, 1] of x (already inside the knots' range).

    `knots` (n,), or per point (..., n). The search compares against all interior knots
    (a few dozen at most), cheaper than a binary search on CPU and branch-free."""
    idx = jnp.sum(x[..., None] >= knots[..., 1:-1], axis=-1)
    if knots.ndim == 1:
        return idx, (x - knots[idx]) / (knots[idx + 1] - knots[idx])
    ends = jnp.take_along_axis(knots, jnp.stack([idx, idx + 1], axis=-1), axis=-1)
    return idx, (x - ends[..., 0]) / (ends[..., 1] - ends[..., 0])


def kbtnh_lookup_reduced(table, g, psi, v, alpha, chi):
    """Multilinear interpolation in the stored domain (no symmetry), with clipping.

    **Arguments:** `table`: `KbtnhTable`; `g`, `psi`, `v`, `alpha` [rad], `chi`: arrays of one
    broadcast shape (alpha in [-pi/2, pi/2], chi >= 0 for meaningful results); `v` and `chi`
    normalised (eq. 52-53), scaled here when the table's axes are scaled. With per-slab axes
    (v, chi of shape (n_g, n)), each of the two bracketing g slabs is interpolated on its own
    axes at the same scaled creepage, then the two are blended in g.

    **Returns:** `(values, clipped)`: values (..., 3) = (f_x, f_y, m_z); `clipped` (...) bool,
    True where any input was outside the table's range (of a g slab with non-zero weight) and
    clipped to it.
    """
    g, psi, v, alpha, chi = jnp.broadcast_arrays(
        *(jnp.asarray(u, dtype=float) for u in (g, psi, v, alpha, chi)))
    clipped = jnp.zeros(g.shape, dtype=bool)

    def clip_locate(x, knots):
        xc = jnp.clip(x, knots[..., 0], knots[..., -1])
        i, t = _locate(xc, knots)
        return i, t, xc != x

    i_g, t_g, out_g = clip_locate(g, table.g)
    i_p, t_p, out_p = clip_locate(psi, table.psi)
    i_a, t_a, out_a = clip_locate(alpha, table.alpha)
    clipped = out_g | out_p | out_a
    if table.v_scale is not None:
        # Scale factors of this g, linear between the g nodes (exact at the nodes).
        v = v * ((1.0 - t_g) * table.v_scale[i_g] + t_g * table.v_scale[i_g + 1])
        chi = chi * ((1.0 - t_g) * table.chi_scale[i_g] + t_g * table.chi_scale[i_g + 1])
    per_slab = table.v.ndim == 2
    # (index, weight) of v and chi for the lower and the upper g slab.
    loc_v, loc_c = [], []
    if per_slab:  # the axes of both bracketing slabs, one slice gather each
        slabs_v, slabs_c = (_two_rows(axes, i_g) for axes in (table.v, table.chi))
    for bit in (0, 1):
        if per_slab:
            iv, tv, ov = clip_locate(v, slabs_v[..., bit, :])
            ic, tc, oc = clip_locate(chi, slabs_c[..., bit, :])
            # A slab only counts where it has weight (g on a node uses one slab).
            live = (t_g < 1.0) if bit == 0 else (t_g > 0.0)
            clipped = clipped | ((ov | oc) & live)
        elif bit == 0:
            iv, tv, ov = clip_locate(v, table.v)
            ic, tc, oc = clip_locate(chi, table.chi)
            clipped = clipped | ov | oc
        loc_v.append((iv, tv))
        loc_c.append((ic, tc))
    # Values in the table's order (g, psi, v, alpha, chi, 3): the two chi nodes of both
    # alpha nodes lie in one contiguous block of stride_alpha + 6 numbers, so the 32 corners
    # are one gather of 8 slices per point (one per g, psi, v corner).
    shape = table.values.shape[:5]
    strides = [3 * int(s) for s in np.cumprod((1,) + shape[:0:-1])[::-1]]
    s_a = strides[3]
    base_gpa = i_g * strides[0] + i_p * strides[1] + i_a * s_a
    starts, weights, t_chi = [], [], []
    for corner in range(8):
        bg, bp, bv = ((corner >> k) & 1 for k in range(3))
        (iv, tv), (ic, tc) = loc_v[bg], loc_c[bg]
        starts.append(base_gpa + bg * strides[0] + bp * strides[1] + (iv + bv) * strides[2]
                      + ic * strides[4])
        weights.append((t_g if bg else 1.0 - t_g) * (t_p if bp else 1.0 - t_p)
                       * (tv if bv else 1.0 - tv))
        t_chi.append(tc)
    blocks = _slices(table.values.reshape(-1), jnp.stack(starts, axis=-1), s_a + 6)
    # (..., corner, alpha node, chi node, component)
    corners = jnp.concatenate([blocks[..., 0:6], blocks[..., s_a:s_a + 6]], axis=-1).reshape(
        blocks.shape[:-1] + (2, 2, 3))
    t_chi = jnp.stack(t_chi, axis=-1)
    w = jnp.stack(weights, axis=-1)[..., None] * jnp.stack([1.0 - t_chi, t_chi], axis=-1)
    # One contraction: XLA materialises it once instead of re-summing the corners in
    # every consumer of the two alpha-node values.
    nodes = jnp.einsum("...kc,...kacf->...af", w, corners)
    return _blend_alpha(nodes[..., 0, :], nodes[..., 1, :], t_a), clipped


def _slices(flat, starts, size):
    """`flat[start:start + size]` for each of the `starts` (...,): shape (..., size), as one
    slice gather (far cheaper on CPU than `size` scalar gathers)."""
    take = jax.vmap(lambda start: jax.lax.dynamic_slice(flat, (start,), (size,)))
    return take(starts.reshape(-1)).reshape(starts.shape + (size,))


def _two_rows(axes, i):
    """Rows i and i + 1 of the per-slab `axes` (n_g, n) for each point: (..., 2, n)."""
    n = axes.shape[1]
    return _slices(axes.reshape(-1), i * n, 2 * n).reshape(i.shape + (2, n))


def _blend_alpha(lo, hi, t):
    """Blend the values on two alpha nodes: linear, with the tangential force (f_x, f_y)
    rescaled to the linearly interpolated magnitude. Near full slip the force turns with
    alpha at |f| = 1; a straight chord between nodes 30 degrees apart would cut |f| by up to
    1 - cos(15 deg) = 3.4 %. Equal or zero end values are kept exactly."""
    out = (1.0 - t)[..., None] * lo + t[..., None] * hi
    target = ((1.0 - t) * safe_norm(lo[..., 0], lo[..., 1])
              + t * safe_norm(hi[..., 0], hi[..., 1]))
    chord = safe_norm(out[..., 0], out[..., 1])
    ok = chord > 1e-12 * (1.0 + target)
    ratio = jnp.where(ok, target / jnp.where(ok, chord, 1.0), 1.0)
    return jnp.concatenate([out[..., :2] * ratio[..., None], out[..., 2:]], axis=-1)


def kbtnh_lookup(table, g, psi, xi_n, eta_n, chi):
    """Normalised KBTNH: (f_x, f_y, m_z) for any signs of xi_n, eta_n, chi and psi (Tab. 3).

    **Arguments:**

    - `table`: `KbtnhTable`.
    - `g` = a/b, `psi` = (b_pos - b_neg)/(2b): shape (eq. 54); `xi_n`, `eta_n`, `chi`:
      normalised creepages of eq. 52 about the junction point Q. Broadcastable arrays.

    **Returns:** `(f_x, f_y, m_z, clipped)`: f = F/(mu N), m_z = M_z/(mu c N) on the wheel
    (eq. 56), and the bool flag of clipped (out-of-domain) evaluations.
    """
    xi_n, eta_n, chi, g, psi = jnp.broadcast_arrays(
        *(jnp.asarray(u, dtype=float) for u in (xi_n, eta_n, chi, g, psi)))
    s_rev = jnp.where(xi_n < 0.0, -1.0, 1.0)
    xi_r, eta_r, chi_r = s_rev * xi_n, s_rev * eta_n, s_rev * chi
    s_mir = jnp.where(chi_r < 0.0, -1.0, 1.0)
    eta_r, chi_r, psi_r = s_mir * eta_r, s_mir * chi_r, s_mir * psi
    v = safe_norm(xi_r, eta_r)
    pos = v > 0.0
    alpha = jnp.where(pos, jnp.arctan2(jnp.where(pos, eta_r, 0.0), jnp.where(pos, xi_r, 1.0)), 0.0)
    # The barrier keeps XLA from re-computing the reduction inside each of the gathers.
    g, psi_r, v, alpha, chi_r = jax.lax.optimization_barrier((g, psi_r, v, alpha, chi_r))
    vals, clipped = kbtnh_lookup_reduced(table, g, psi_r, v, alpha, chi_r)
    return (s_rev * vals[..., 0], s_rev * s_mir * vals[..., 1], s_rev * s_mir * vals[..., 2],
            clipped)


def check_poisson_ratio(table, poisson_ratio) -> None:
    """Raise ValueError unless a concrete `poisson_ratio` equals the table's (to 1e-9); the
    KBTNH values hold for one nu only (`wheelrail_jax.tangential._sdec`, similarity)."""
    if not is_concrete(poisson_ratio):
        return
    nu = np.asarray(poisson_ratio, dtype=float)
    if not np.all(np.abs(nu - table.poisson_ratio) <= 1e-9):
        raise ValueError(
            f"KBTNH table was computed for Poisson's ratio {table.poisson_ratio:g}, the material "
            f"has {nu}; the normalised creep forces depend on it: use a material with "
            f"nu = {table.poisson_ratio:g} or generate a table for this nu "
            "(wheelrail tables generate)")


def kbtnh_forces(table, a, b_neg, b_pos, normal_force, xi, eta, phi, mu, material):
    """KBTNH creep forces on the wheel for an SDEC patch (eq. 52-56).

    **Arguments:**

    - `table`: `KbtnhTable` (e.g. `wheelrail_jax.tables.load_table(...)`).
    - `a`: semi-axis in the rolling direction [m]; `b_neg`, `b_pos`: lateral semi-axes below
      (field side) and above (gauge side) the junction line y_c = 0 [m].
    - `normal_force` N [N] (>= 0); `xi`, `eta` [-], `phi` [1/m]: creepages of the wheel
      relative to the rail about the junction point Q (docs/conventions.md); `mu` [-].
    - `material`: `Material` (G enters rho). The normalised problem depends on Poisson's ratio,
      so a concrete `material.poisson_ratio` other than `table.poisson_ratio` (0.3 for the
      shipped tables) raises ValueError; generate a table for that nu instead.

    All arguments broadcast; concrete geometry is checked (positive semi-axes) before tracing.
    No contact (N <= 0) gives zero forces.

    **Returns:** `(Fx, Fy, Mz, clipped)` [N, N, N m, bool]: forces on the wheel in the contact
    frame, Mz about the normal through Q (positive x_c -> y_c), and the out-of-domain flag.
    """
    if is_concrete(a, b_neg, b_pos):
        check_sdec_axes(a, b_neg, b_pos)
    check_poisson_ratio(table, material.poisson_ratio)
    a, b_neg, b_pos, n, xi, eta, phi, mu = jnp.broadcast_arrays(
        *(jnp.asarray(u, dtype=float) for u in (a, b_neg, b_pos, normal_force, xi, eta, phi, mu)))
    in_contact = n > 0.0
    n_safe = jnp.where(in_contact, n, 1.0)
    b = 0.5 * (b_neg + b_pos)
    c = jnp.sqrt(a * b)
    # G/(mu p_max) = rho/(mu c) of eq. 52, rho = G c/p_max.
    k = material.shear_modulus / (mu * sdec_pmax(a, b_neg, b_pos, n_safe))
    fx, fy, mz, clipped = kbtnh_lookup(table, a / b, (b_pos - b_neg) / (2.0 * b), k * xi, k * eta,
                                       k * c * phi)
    scale = jnp.where(in_contact, mu * n, 0.0)
    return scale * fx, scale * fy, scale * c * mz, clipped & in_contact
