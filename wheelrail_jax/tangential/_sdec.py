"""SDEC patches (single double half-elliptical contact) for the tangential problem and the
normalisation of the KBTNH (paper §6.2, eq. 52-56; formulas.md §6.1).

## Geometry
Two half-ellipses with the common semi-axis `a` (rolling direction x) and lateral semi-axes
`b_neg` (y < 0) and `b_pos` (y > 0) are joined on the line y = 0. Coordinates are the contact
frame (docs/conventions.md): y points from the field side to the gauge side, and the origin is
the **junction point Q** (x = 0, y = 0), the paper's contact point: creepages refer to it and
moments are taken about it. (CONTACT's origin is the middle of the y-extent instead, which lies
at y = (b_pos - b_neg)/2 here.)

    b = (b_neg + b_pos)/2,   x_L(y) = a sqrt(1 - y^2/b_pos^2)  (y >= 0),
                             x_L(y) = a sqrt(1 - y^2/b_neg^2)  (y < 0),
    p(x, y) = p_max sqrt(x_L(y)^2 - x^2)/a,   p_max = 3N/(2 pi a b)   (CONTACT's SDEC option).

The area is pi a b and the pressure integrates to N.

## Shape parameters (eq. 54)
g = a/b and psi = (b_pos - b_neg)/(2 b) = y_m/b, where y_m = (b_pos - b_neg)/2 is the middle
of the patch's y-extent seen from the junction Q (eq. 55's y0, taken as the offset of the
patch middle from the junction; it equals CONTACT's `psi_contact`). psi > 0 when the wider half
lies on the gauge side (+y). Inverse: b = c/sqrt(g), a = c sqrt(g), b_neg = b(1 - psi),
b_pos = b(1 + psi), c = sqrt(a b).

## Normalisation (eq. 52) from the similarity of the elastic problem
Write x = c x', tractions q = mu p_max q', pressure p = p_max p'(x'; g, psi). The half-space
displacements are u = (mu p_max c/G) u'[q'; nu], so the steady-rolling slip
s = w - du/dx (per unit rolling distance) is (mu p_max/G) times

    s' = (G xi/(mu p_max) - (G c phi/(mu p_max)) y',  G eta/(mu p_max) + (G c phi/(mu p_max)) x')
         - du'/dx',

with |q'| <= p' and q' opposite to s' where s' != 0. The normalised problem depends only on
(g, psi, nu) and on

    xi_n = G xi/(mu p_max),  eta_n = G eta/(mu p_max),  chi = G c phi/(mu p_max),

and its solution gives f = F/(mu N) (since N = p_max c^2 2 pi/3) and m_z = M_z/(mu c N).
Matching eq. 52 (xi_n = rho xi/(mu c), chi = rho phi/mu) fixes the characteristic length

    rho = G c/p_max = 2 pi G c^3/(3 N).

For a Hertzian circle this is rho = (1 - nu) (pi/2) R_e, with R_e the relative radius of
curvature. Saturation |F| -> mu N sets in for xi_n of order 2 pi/c11 (about 1.5 at g = 1).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .._safe import safe_sqrt

__all__ = [
    "sdec_shape",
    "sdec_semi_axes",
    "sdec_half_length",
    "sdec_pmax",
    "sdec_rho",
    "sdec_normalise",
    "sdec_denormalise",
    "sdec_grid",
    "sdec_strips",
    "check_sdec_axes",
    "sdec_exact_solver",
]


def check_sdec_axes(a, b_neg, b_pos) -> None:
    """Raise ValueError unless the (concrete) semi-axes are finite and positive."""
    for name, v in (("a", a), ("b_neg", b_neg), ("b_pos", b_pos)):
        arr = np.asarray(v, dtype=float)
        if not np.all(np.isfinite(arr)) or not np.all(arr > 0.0):
            raise ValueError(f"SDEC semi-axis {name} must be finite and > 0 [m], got {v}")


def sdec_shape(a, b_neg, b_pos):
    """Shape parameters of an SDEC patch (eq. 54).

    **Arguments:** `a`, `b_neg`, `b_pos`: semi-axes [m] (broadcastable).

    **Returns:** `(g, psi, b, c)`: g = a/b, psi = (b_pos - b_neg)/(2b), b = (b_neg + b_pos)/2 [m],
    c = sqrt(a b) [m].
    """
    b = 0.5 * (b_neg + b_pos)
    return a / b, 0.5 * (b_pos - b_neg) / b, b, jnp.sqrt(a * b)


def sdec_semi_axes(g, psi, c):
    """Inverse of `sdec_shape`: `(a, b_neg, b_pos)` [m] from g, psi and c = sqrt(a b) [m]."""
    sg = jnp.sqrt(g)
    b = c / sg
    return c * sg, b * (1.0 - psi), b * (1.0 + psi)


def sdec_half_length(y, a, b_neg, b_pos):
    """Strip half-length x_L(y) [m] of the SDEC patch, 0 outside [-b_neg, b_pos]; y from Q."""
    bb = jnp.where(y >= 0.0, b_pos, b_neg)
    u = 1.0 - (y / bb) ** 2
    return a * safe_sqrt(u)


def sdec_pmax(a, b_neg, b_pos, normal_force):
    """p_max = 3N/(2 pi a b) [Pa], b = (b_neg + b_pos)/2."""
    return 3.0 * normal_force / (jnp.pi * a * (b_neg + b_pos))


def sdec_rho(a, b_neg, b_pos, normal_force, shear_modulus):
    """Characteristic length rho = G c/p_max = 2 pi G c^3/(3N) [m] of eq. 52 (module doc)."""
    c = jnp.sqrt(a * 0.5 * (b_neg + b_pos))
    return shear_modulus * c / sdec_pmax(a, b_neg, b_pos, normal_force)


def sdec_normalise(xi, eta, phi, rho, mu, c):
    """Normalised creepages of eq. 52: `(xi_n, eta_n, chi)` = (rho xi/(mu c), rho eta/(mu c),
    rho phi/mu). `phi` [1/m] about Q, `rho`, `c` [m]."""
    return rho * xi / (mu * c), rho * eta / (mu * c), rho * phi / mu


def sdec_denormalise(xi_n, eta_n, chi, rho, mu, c):
    """Inverse of `sdec_normalise`: physical `(xi, eta, phi)` [-, -, 1/m]."""
    return xi_n * mu * c / rho, eta_n * mu * c / rho, chi * mu / rho


def sdec_grid(a, b_neg, b_pos, normal_force, mx, my, *, scale_x=None, scale_y=None):
    """SDEC patch on a grid of `my` x `mx` rectangular elements, as CONTACT's SDEC option.

    The potential contact area is the bounding box [-a, a] x [-b_neg, b_pos] enlarged about its
    centre by `scale_x`, `scale_y` (default mx/(mx - 4), my/(my - 4): two empty rows/columns on
    each side, CONTACT's choice in the reference data). The pressure is sampled at the element
    centres and not renormalised (so its sum differs from N by the discretisation error).

    **Arguments:** semi-axes [m] and `normal_force` [N] (concrete floats); `mx`, `my` ints.

    **Returns:** `(x, y, pn)`: element centres x (mx,), y (my,) [m] from the junction Q,
    pressure pn (my, mx) [Pa] (numpy arrays).
    """
    check_sdec_axes(a, b_neg, b_pos)
    sx = mx / (mx - 4.0) if scale_x is None else scale_x
    sy = my / (my - 4.0) if scale_y is None else scale_y
    b = 0.5 * (b_neg + b_pos)
    y_mid = 0.5 * (b_pos - b_neg)
    dx = 2.0 * a * sx / mx
    dy = 2.0 * b * sy / my
    x = -a * sx + dx * (np.arange(mx) + 0.5)
    y = y_mid - b * sy + dy * (np.arange(my) + 0.5)
    xl = np.asarray(sdec_half_length(jnp.asarray(y), a, b_neg, b_pos))
    pmax = 3.0 * normal_force / (2.0 * np.pi * a * b)
    u = xl[:, None] ** 2 - x[None, :] ** 2
    pn = pmax / a * np.sqrt(np.maximum(u, 0.0))
    return x, y, pn


def sdec_strips(a, b_neg, b_pos, normal_force, n_strips):
    """SDEC patch as `n_strips` equal strips over [-b_neg, b_pos] (for strip-wise FASTSIM).

    **Returns:** `(y, x_half, width, p_strip)`: strip centres (n,), half-lengths x_L (n,) [m],
    strip width [m] and the pressure at x = 0 of each strip p_max x_L/a (n,) [Pa].
    """
    width = (b_neg + b_pos) / n_strips
    y = -b_neg + width * (jnp.arange(n_strips) + 0.5)
    x_half = sdec_half_length(y, a, b_neg, b_pos)
    p_strip = sdec_pmax(a, b_neg, b_pos, normal_force) * x_half / a
    return y, x_half, width, p_strip


def sdec_exact_solver(a, b_neg, b_pos, normal_force, mu, material, *, mx=32, my=32,
                      **solver_options):
    """Exact steady-rolling tangential solver (`wheelrail_jax.rolling`) on an SDEC patch.

    The patch and its pressure are prescribed on CONTACT's SDEC grid (`sdec_grid`), so only
    the tangential problem is solved; all creepages of one call share the influence
    operators. Coordinates from the junction Q: creepages refer to Q, Mz is about Q.

    **Arguments:** semi-axes [m], `normal_force` [N], `mu`, `material` (concrete values);
    `mx`, `my`: grid; `solver_options`: fields of `rolling.SolverSettings` (tol, max_newton,
    krylov_dim, ...; the others keep their defaults).

    **Returns:** `solve(xi, eta, phi) -> (Fx, Fy, Mz)` (numpy, (B,)) for batches (B,) of
    creepages. Cases where the Newton iteration fails are solved again by continuation from
    50 % and 80 % of their creepages (warm starts); a case that still fails raises
    RuntimeError.
    """
    from ..rolling import Grid, SolverSettings, tangential_solve

    x, y, pn = sdec_grid(a, b_neg, b_pos, normal_force, mx, my)
    grid = Grid(x0=x[0], y0=y[0], dx=x[1] - x[0], dy=y[1] - y[0], mx=int(mx), my=int(my))
    settings = SolverSettings(**solver_options)
    pressure = jnp.asarray(pn.T)  # rolling grids are (mx, my)

    def solve(xi, eta, phi):
        sol = tangential_solve(grid, pressure, xi, eta, phi, mu, material, settings=settings,
                               check=False)
        out = [np.array(v) for v in (sol.fx, sol.fy, sol.mz)]
        for i in np.flatnonzero(~np.asarray(sol.converged)):
            start = None
            for factor in (0.5, 0.8, 1.0):
                retry = tangential_solve(grid, pressure, factor * xi[i], factor * eta[i],
                                         factor * phi[i], mu, material, settings=settings,
                                         initial_traction=start, check=False)
                start = (retry.px, retry.py)
            if not bool(retry.converged):
                raise RuntimeError(
                    f"exact SDEC solver did not converge (a={a}, b_neg={b_neg}, b_pos={b_pos}, "
                    f"xi={float(xi[i])}, eta={float(eta[i])}, phi={float(phi[i])}, residual "
                    f"{float(retry.residual):.3g})")
            for k, v in enumerate((retry.fx, retry.fy, retry.mz)):
                out[k][i] = float(v)
        return tuple(out)

    return solve
