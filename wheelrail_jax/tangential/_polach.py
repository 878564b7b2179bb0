"""Polach's creep-force model (paper eq. 51; formulas.md §4) with the 2005 extension.

Polach 1999 (VSD 33 Suppl.), with spin, in Polach's own signs (force along the creepage):

    s = sqrt(xi^2 + eta^2),  c_jj = sqrt((c11 xi / s)^2 + (c22 eta / s)^2)
    s_yC = eta + phi a  if |eta + phi a| > |eta|  else eta,   s_C = sqrt(xi^2 + s_yC^2)
    eps = G pi a b c_jj s_C / (4 Q mu)
    F = (2 Q mu / pi) [k_A eps / (1 + (k_A eps)^2) + arctan(k_S eps)]      (k_A = k_S = 1: 1999)
    K_S = 1 + 6.3 (1 - exp(-a/b)),  eps_M = (8/3) G b sqrt(a b) c23 |s_yC| / (Q mu K_S)
    delta_M = (eps_M^2 - 1) / (eps_M^2 + 1)
    K_M = |eps_M| (delta_M^3/3 - delta_M^2/2 + 1/6) - sqrt((1 - delta_M^2)^3) / 3
    F_yS = -(9/16) a Q mu K_M K_S phi / s_C
    F_x = F xi / s_C,   F_y = F eta / s_C + F_yS,   M_z = 0                  (eq. 51)

Polach 2005 (Wear 258): the reduction factors k_A (adhesion area) and k_S (slip area),
k_S <= k_A <= 1, and a friction coefficient falling with the slip velocity w = s_C V:
`mu = mu0 [(1 - A) exp(-B w) + A]`, A = mu_inf / mu0, B [s/m].

Returned forces act **on the wheel** (docs/conventions.md: opposite to the creepage of the
wheel relative to the rail): `fx = -F_x`, `fy = -F_y`, `mz = 0`. For small creepage they
reduce to Kalker's linear theory for pure longitudinal, pure lateral and lateral + spin
creepage (`kalker_linear`); for combined xi and eta Polach's c_jj mixes c11 and c22.

Singular points are resolved without NaN: at s = 0 (pure spin or no creepage) c_jj is
taken as c11 in F_x and c22 in F_y (its limits along each axis, which makes the Jacobian at
zero creepage Kalker's); F / s_C and the spin term are evaluated in closed forms that are
finite at s_C = 0; `Q mu = 0` or `a b = 0` (no contact) gives zero forces. Creepages beyond 1e30 (any
finite value, up to 1e308) give the saturated force of that direction.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._kalker import kalker_coefficients
from .._checks import check_range, is_concrete
from .._safe import safe_ratio, safe_sqrt

__all__ = ["Polach", "polach"]


# Creepage magnitude [-] above which the saturated force is evaluated at this magnitude.
_CREEP_LIMIT = 1e30


def _bounded_creepages(xi, eta, phi, a):
    """Creepages beyond _CREEP_LIMIT scaled down along their direction."""
    size = jnp.maximum(jnp.maximum(jnp.abs(xi), jnp.abs(eta)), jnp.abs(phi) * a)
    scale = jnp.where(size > _CREEP_LIMIT, _CREEP_LIMIT / jnp.where(size > 0.0, size, 1.0), 1.0)
    return xi * scale, eta * scale, phi * scale


def _safe_hypot(x, y):
    """sqrt(x^2 + y^2) without overflow for any finite x, y; gradient 0 at the origin."""
    m = jnp.maximum(jnp.abs(x), jnp.abs(y))
    nonzero = m > 0.0
    m_s = jnp.where(nonzero, m, 1.0)
    u = jnp.where(nonzero, (x / m_s) ** 2 + (y / m_s) ** 2, 1.0)  # >= 1 where used
    return jnp.where(nonzero, m_s * jnp.sqrt(u), 0.0)


def _arctan_over(z):
    """arctan(z) / z, smooth at z = 0."""
    small = jnp.abs(z) < 1e-4
    z_safe = jnp.where(small, 1.0, z)
    z2 = z * z
    return jnp.where(small, 1.0 - z2 / 3.0 + z2 * z2 / 5.0, jnp.arctan(z_safe) / z_safe)


def _spin_shape(eps_m):
    """K_M / |eps_M| as a smooth function of |eps_M| >= 0 (-> -2/3 at 0).

    With delta_M = 1 - u, u = 2 / (1 + eps_M^2), the polynomial of K_M is u^2/2 - u^3/3 and
    the root term 8 eps_M^2 / (3 (1 + eps_M^2)^3), which sum to -2 / (3 (1 + eps_M^2)^2):
    the closed form has no cancellation at large spin (the polynomial form lost all digits
    beyond eps_M ~ 1e4)."""
    return -2.0 / (3.0 * (1.0 + eps_m * eps_m) ** 2)


class Polach(eqx.Module):
    """Polach's creep-force model (1999 with spin; 2005 factors and falling friction).

    **Arguments** (array leaves, differentiable):

    - `k_a`: reduction factor k_A in the adhesion area (0 < k_A <= 1; 1 = Polach 1999).
    - `k_s`: reduction factor k_S in the slip area (0 < k_S <= k_A; 1 = Polach 1999).
    - `friction_ratio`: A = mu_inf / mu0 of the falling friction law.
    - `friction_decay`: B [s/m] of the falling friction law.
    - `falling_friction`: static bool; True applies `mu = mu0 [(1 - A) exp(-B w) + A]` with
      w = s_C V (then `speed` is required), False keeps mu constant.
    - `spin`: static bool; False drops the spin terms (s_yC = eta, F_yS = 0).

    Call it as `model(a, b, normal_force, xi, eta, phi, mu, shear_modulus, poisson_ratio,
    speed=None)`, see `polach`.
    """

    k_a: jax.Array = eqx.field(converter=jnp.asarray, default=1.0)
    k_s: jax.Array = eqx.field(converter=jnp.asarray, default=1.0)
    friction_ratio: jax.Array = eqx.field(converter=jnp.asarray, default=1.0)
    friction_decay: jax.Array = eqx.field(converter=jnp.asarray, default=0.0)
    falling_friction: bool = eqx.field(static=True, default=False)
    spin: bool = eqx.field(static=True, default=True)

    def __check_init__(self):
        if not is_concrete(self.k_a, self.k_s, self.friction_ratio, self.friction_decay):
            return
        k_a, k_s = np.asarray(self.k_a), np.asarray(self.k_s)
        if not np.all((k_a > 0) & (k_a <= 1) & (k_s > 0) & (k_s <= k_a)):
            raise ValueError(f"Polach factors need 0 < k_S <= k_A <= 1, got {k_a}, {k_s}")
        if not np.all(np.asarray(self.friction_ratio) > 0):
            raise ValueError("friction_ratio A = mu_inf / mu0 must be positive")
        if not np.all(np.asarray(self.friction_decay) >= 0):
            raise ValueError("friction_decay B must be >= 0 s/m")

    def modified_creepage(self, xi, eta, phi, a):
        """Polach's lateral creepage with spin s_yC and total creepage s_C [-]."""
        if self.spin:
            eta_spin = eta + phi * a
            s_yc = jnp.where(jnp.abs(eta_spin) > jnp.abs(eta), eta_spin, eta)
        else:
            s_yc = eta
        return s_yc, _safe_hypot(xi, s_yc)

    def friction_used(self, xi, eta, phi, a, mu, speed=None):
        """The friction coefficient the forces use at these creepages [-] (any finite
        creepage: the saturated ones are bounded as in the force evaluation)."""
        xi, eta, phi = _bounded_creepages(*(jnp.asarray(v, dtype=float) for v in
                                            (xi, eta, phi)), jnp.asarray(a, dtype=float))
        _, s_c = self.modified_creepage(xi, eta, phi, a)
        return self.friction_coefficient(mu, s_c, speed)

    def friction_coefficient(self, mu, total_creepage, speed=None):
        """Friction coefficient used: mu, or mu0 [(1 - A) exp(-B s_C V) + A] when falling."""
        if not self.falling_friction:
            return jnp.asarray(mu, dtype=float)
        w = total_creepage * jnp.abs(jnp.asarray(speed, dtype=float))
        ratio, decay = self.friction_ratio, self.friction_decay
        return mu * ((1.0 - ratio) * jnp.exp(-decay * w) + ratio)

    def __call__(
        self, a, b, normal_force, xi, eta, phi, mu, shear_modulus, poisson_ratio, speed=None
    ):
        """Tangential forces on the wheel, see `polach` for the arguments."""
        if self.falling_friction and speed is None:
            raise ValueError("falling friction needs the rolling speed V (argument `speed`)")
        for name, value in (("a", a), ("b", b), ("normal_force", normal_force), ("mu", mu)):
            check_range(name, value, 0.0)
        check_range("shear_modulus", shear_modulus, 0.0, low_open=True)
        if is_concrete(poisson_ratio):
            nu = np.asarray(poisson_ratio, dtype=float)
            if not np.all((nu >= 0.0) & (nu <= 0.5)):
                raise ValueError(f"Poisson's ratio must lie in [0, 0.5], got {nu}")
        args = (a, b, normal_force, xi, eta, phi, mu, shear_modulus, poisson_ratio)
        args = tuple(jnp.asarray(v, dtype=float) for v in args)
        speed = jnp.zeros(()) if speed is None else jnp.asarray(speed, dtype=float)
        return _polach_forces(self, *args, speed)


@eqx.filter_jit
def _polach_forces(self, a, b, q, xi, eta, phi, mu0, g, poisson_ratio, speed):
    # Compiled once per shape: outside jit the many small operations dispatch slowly.
    active = (a > 0.0) & (b > 0.0) & (q > 0.0) & (mu0 > 0.0)
    a_s, b_s = jnp.where(active, a, 1.0), jnp.where(active, b, 1.0)
    # Creepages beyond _CREEP_LIMIT are scaled down along their direction: the force has
    # saturated to double precision long before, and squares of 1e300 would overflow.
    xi, eta, phi = _bounded_creepages(xi, eta, phi, a_s)
    c11, c22, c23, _ = kalker_coefficients(a_s / b_s, poisson_ratio)

    s = safe_sqrt(xi**2 + eta**2)
    norm = safe_sqrt((c11 * xi) ** 2 + (c22 * eta) ** 2)
    # At s = 0, c_jj is the limit along the direction of each force component, so that
    # the Jacobian at zero creepage is Kalker's (c11 for Fx, c22 for Fy).
    c_jj_x = safe_ratio(norm, s, default=c11)
    c_jj_y = safe_ratio(norm, s, default=c22)
    s_yc, s_c = self.modified_creepage(xi, eta, phi, a_s)
    mu_eff = self.friction_coefficient(mu0, s_c, speed)
    q_mu = jnp.where(active, q * mu_eff, 1.0)

    def force_over_creepage(c_jj):
        # F / s_C = (G a b c_jj / 2) [k_A / (1 + (k_A eps)^2) + k_S arctan(k_S eps)/(k_S eps)]
        eps = g * jnp.pi * a_s * b_s * c_jj * s_c / (4.0 * q_mu)
        shape = self.k_a / (1.0 + (self.k_a * eps) ** 2) + self.k_s * _arctan_over(
            self.k_s * eps
        )
        return 0.5 * g * a_s * b_s * c_jj * shape

    fx = force_over_creepage(c_jj_x) * xi
    fy = force_over_creepage(c_jj_y) * eta
    if self.spin:
        spin_factor = 1.0 + 6.3 * (1.0 - jnp.exp(-a_s / b_s))
        eps_m = 8.0 / 3.0 * g * b_s * jnp.sqrt(a_s * b_s) * c23 * jnp.abs(s_yc) / (
            q_mu * spin_factor
        )
        # F_yS = -(9/16) a Q mu K_M K_S phi / s_C with K_M = |eps_M| * shape_M.
        direction = safe_ratio(jnp.abs(s_yc), s_c, default=1.0)
        f_ys = -1.5 * g * (a_s * b_s) ** 1.5 * c23 * phi * _spin_shape(eps_m) * direction
        fy = fy + f_ys
    zero = jnp.zeros_like(fx)
    return jnp.where(active, -fx, zero), jnp.where(active, -fy, zero), zero


def polach(
    a,
    b,
    normal_force,
    xi,
    eta,
    phi,
    mu,
    shear_modulus,
    poisson_ratio,
    speed=None,
    model: Polach | None = None,
):
    """Polach creep forces on the wheel (eq. 51), batched over contacts.

    **Arguments** (broadcastable, shape `(...)`):

    - `a`, `b`: semi-axes [m] of the contact ellipse (a along x_c, b along y_c); 0 = no
      contact.
    - `normal_force`: Q [N] >= 0.
    - `xi`, `eta` [-], `phi` [1/m]: creepages of the wheel relative to the rail (eq. 34-36).
    - `mu`: friction coefficient (mu0 of the falling law) [-].
    - `shear_modulus` G [Pa], `poisson_ratio` nu [-].
    - `speed`: rolling speed V [m/s]; needed only with falling friction.
    - `model`: `Polach` options (default: Polach 1999 with spin).

    **Returns:** `(fx, fy, mz)` [N, N, N m] on the wheel in the contact frame; `mz = 0`
    (Polach gives no spin moment, eq. 51).
    """
    model = Polach() if model is None else model
    return model(a, b, normal_force, xi, eta, phi, mu, shear_modulus, poisson_ratio, speed)
