"""Hysteresis damping of the normal contact force (Lankarani-Nikravesh, eq. 41-43 and 50).

The damped force of the paper is `N = max(N_el * f, 0)` with the factor

    f = 1 + 3 (1 - e^2) / 4 * delta_dot / delta_dot_max,

`N_el` the elastic force (Hertz eq. 39 or Kik-Piotrowski eq. 48), `e` the coefficient of
restitution and `delta_dot_max` the largest approach velocity of the current contact
(eq. 43: "the maximum value of delta_dot during the contact", so that the ratio is <= 1).

## How the history is carried

`delta_dot_max` depends on the past of the contact, so it is explicit state, one value per
contact (`DampingState`). The design has two parts:

1. **The force uses the running maximum including the present**:
   `reference = max(state.delta_dot_max, delta_dot)` (`reference_velocity`). The ratio
   `delta_dot / reference` is then <= 1 at every instant, whatever the state lags behind, and
   the first instant of a contact (state 0, `delta_dot` = impact velocity) is already right.
   With `reference = 0` (no approach recorded, e.g. a contact that starts while separating)
   the ratio is taken as 0, i.e. no damping, never NaN.
2. **The state only has to remember past maxima.** Two interchangeable updates are given:
   - `update_reference_velocity` (discrete, exact): between integration steps (a manual step
     loop, or the `step` of a diffrax solver driven by the caller), set
     `delta_dot_max <- max(delta_dot_max, delta_dot)` while in contact and 0 when the contact
     is lost;
   - `reference_velocity_rate` (continuous, event-free): `delta_dot_max` becomes an extra ODE
     state with the rate `relu(delta_dot - delta_dot_max) / rise_time` in contact and
     `-delta_dot_max / reset_time` out of contact. It follows rises of `delta_dot` with the
     lag `rise_time`; because of part 1 the lag does not matter while `delta_dot` rises, and
     after the peak the state holds the peak to within `rise_time` times the rate of rise.
     It is Lipschitz (no events), so adaptive solvers handle it. Choose `rise_time` well below
     the contact duration (the default 1e-6 s suits 1e-3 s wheel-rail impacts: the peak is
     then held to 3e-6 of the restitution at e = 0.5) and `reset_time` below the
     time between two contacts; a long `reset_time` keeps free flight non-stiff for explicit
     solvers (the fast `rise_time` only acts at the start of a contact).

## Accuracy of the restitution

Eq. 43 is derived for small losses: on a single Hertz impact the measured coefficient of
restitution exceeds the prescribed e (about +1.5 % at e = 0.9, +9 % at e = 0.75, +45 % at
e = 0.5; `tests/test_normal_hertz.py`). `damping_factor(..., law="flores")` offers the
Flores et al. (2011) coefficient `8 (1 - e) / (5 e)` in place of `3 (1 - e^2) / 4`
(P. Flores, M. Machado, M.T. Silva, J.M. Martins, Multibody Syst. Dyn. 25 (2011) 357-375),
which keeps the same force form and follows e more closely (-0.7 %, -1.9 %, -6 %).

## The calibrated law (`law="calibrated"`)

All laws share the Hunt-Crossley form `N = N_el(delta) (1 + chi delta_dot / delta_dot_max)`
and differ only in `chi(e)`. On a single impact of a mass m at approach velocity v0
(`delta_dot_max = v0`: the approach velocity only decreases during compression) the
restitution depends on chi alone. For Hertz (`N_el = K delta^1.5`) the scales
`delta* = (m v0^2 / K)^(2/5)`, `t* = delta* / v0` and `delta = delta* u`, `t = t* tau` turn
`m delta'' = -K delta^1.5 (1 + chi delta' / v0)` into

    u'' = -u^1.5 (1 + chi u'),   u(0) = 0, u'(0) = 1,   e = -u'(tau_exit),

free of K, m and v0. With `w = u'` the equation separates, `w dw / (1 + chi w) = -u^1.5 du`,
and the left side integrates over the closed path u: 0 -> u_max -> 0 to zero, so
`int_1^-e w / (1 + chi w) dw = 0`, i.e. (the exact Hunt-Crossley restitution)

    chi - ln(1 + chi) = -chi e - ln(1 - chi e),   equivalently
    ln((1 + chi) / (1 - chi e)) = chi (1 + e),   0 < chi e < 1.

The argument never uses the shape of `N_el(delta)`, so the relation holds as well for the
Kik-Piotrowski force of eq. 50, or any elastic force that depends on delta only.
(`1 + chi w` stays positive: `w = -1/chi` is a fixed point, so the `max(., 0)` of eq. 43 is
inactive.) Expanding for small chi gives `1 - e^2 = (4/3) chi + O(chi^2)`, which is the
Lankarani-Nikravesh coefficient `chi = 3 (1 - e^2) / 4` to first order in `1 - e`;
for e -> 0, `chi e -> 1` (`chi ~ 1/e`). `calibrated_damping_coefficient` solves this
relation for chi by a few Newton steps (no table, no ODE at run time) and differentiates it
through the implicit function theorem, so the force reproduces the requested e on a single
impact for any e in (0, 1]. Values: chi = 3.087, 1.4328, 0.49591, 0.16648 at
e = 0.3, 0.5, 0.75, 0.9 (LN: 0.682, 0.5625, 0.328, 0.1425; Flores: 3.73, 1.6, 0.533, 0.178).
A diffrax integration of the dimensional impact (1109 kg, Hertz K of the paper's wheel on a
R300 rail crown, v0 = 0.01 and 0.1 m/s, reference velocity carried with
`reference_velocity_rate`) restitutes e to 2e-5 with it (`tests/test_restitution.py`).

Sign convention: `delta` is the penetration (eq. 21, > 0 in contact) and `delta_dot` its rate,
positive while the bodies approach.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .._checks import check_range

__all__ = [
    "DAMPING_LAWS",
    "DampingState",
    "calibrated_damping_coefficient",
    "damping_coefficient",
    "damping_factor",
    "lankarani_nikravesh_factor",
    "reference_velocity",
    "reference_velocity_rate",
    "update_reference_velocity",
]


class DampingState(eqx.Module):
    """History state of the damped normal models (eq. 43, 50).

    **Arguments:**

    - `delta_dot_max`: largest approach velocity [m/s] of the current contact, shape
      `(...)`, one value per contact; 0 when out of contact.

    Build the initial state with `DampingState.zeros(shape)`.
    """

    delta_dot_max: jax.Array = eqx.field(converter=jnp.asarray)

    @classmethod
    def zeros(cls, shape=()) -> "DampingState":
        """State for `shape` contacts that are not in contact."""
        return cls(jnp.zeros(shape))


def reference_velocity(delta_dot_max, delta_dot):
    """Reference velocity of eq. 43: the largest approach velocity including the present one.

    **Arguments:**

    - `delta_dot_max`: stored maximum [m/s] (`DampingState.delta_dot_max`), shape `(...)`.
    - `delta_dot`: present penetration rate [m/s], positive when approaching, shape `(...)`.

    **Returns:** `max(delta_dot_max, delta_dot, 0)` [m/s].
    """
    return jnp.maximum(jnp.maximum(delta_dot_max, delta_dot), 0.0)


def lankarani_nikravesh_factor(delta_dot, delta_dot_max, restitution):
    """Damping factor `1 + 3 (1 - e^2)/4 * delta_dot / delta_dot_max` of eq. 43 and 50.

    **Arguments:**

    - `delta_dot`: penetration rate [m/s], positive when approaching, shape `(...)`.
    - `delta_dot_max`: reference velocity [m/s] >= 0 (the largest approach velocity of the
      contact, see `reference_velocity`), shape `(...)`.
    - `restitution`: coefficient of restitution e [-], in [0, 1].

    **Returns:** the factor [-], shape `(...)`. Where `delta_dot_max` is 0 (no approach
    recorded) the ratio is taken as 0 and the factor is 1, with finite gradients. The factor
    is not clipped here; the damped force applies `max(., 0)` (eq. 43).
    """
    positive = delta_dot_max > 0.0
    ratio = jnp.where(positive, delta_dot / jnp.where(positive, delta_dot_max, 1.0), 0.0)
    return 1.0 + 0.75 * (1.0 - restitution**2) * ratio


DAMPING_LAWS = ("lankarani_nikravesh", "flores", "calibrated")

# Branch switch of the Newton solve of the restitution relation (see `_chi_of_restitution`).
_SWITCH = 0.4
_NEWTON_STEPS = 5
# phi_hat / psi_hat switch to their Taylor series below this argument (cancellation).
_SERIES_BELOW = 0.1
_SERIES_TERMS = 16


def _cubic_remainder(x, sign):
    """`(f(x) - x^2/2) / x^3 = sum_{k>=3} sign^k x^(k-3) / k` for `f(x) = x - log1p(x)`
    (sign = -1) or `f(x) = -x - log1p(-x)` (sign = +1, x < 1); Taylor series near 0."""
    small = jnp.abs(x) < _SERIES_BELOW
    xs = jnp.where(small, x, 0.0)
    series = jnp.zeros_like(xs)
    for k in reversed(range(3, 3 + _SERIES_TERMS)):  # Horner
        series = series * xs + sign**k / k
    xl = jnp.where(small, _SERIES_BELOW, x)
    if sign < 0:
        closed = (xl - jnp.log1p(xl) - 0.5 * xl**2) / xl**3
    else:
        closed = (-xl - jnp.log1p(-xl) - 0.5 * xl**2) / xl**3
    return jnp.where(small, series, closed)


def _near_elastic_residual(q, e):
    """Residual of the restitution relation in `q = chi e / (1 - e)`, divided by its trivial
    double root at e = 1, so that it is regular there (root q = 3/2 at e = 1)."""
    a = q * (1.0 - e) / e  # chi
    b = q * (1.0 - e)  # chi e
    return 0.5 * (1.0 + e) + q * (_cubic_remainder(a, -1) / e - e**2 * _cubic_remainder(b, 1))


def _lossy_residual(lam, e):
    """Residual of the relation in `lam = -ln(1 - chi e)`; regular as chi e -> 1."""
    chi = -jnp.expm1(-lam) / e
    return chi * (1.0 + e) - jnp.log1p(chi) - lam


@jax.jit
def _chi_of_restitution(e):
    """chi(e) by Newton's method: in lam for e < 0.4 (chi e close to 1, started from
    chi = 1/e), in q for e >= 0.4 (started from q = 3/2 - 0.15 (1 - e)^2); 5 steps reach
    rounding (checked for e in (0, 1] against a bracketing solver, tests/test_restitution.py)."""
    e_lossy = jnp.minimum(e, _SWITCH)
    e_elastic = jnp.maximum(e, _SWITCH)

    def newton(_, unknowns):
        lam, q = unknowns
        # dS/dq in closed form (S = F e^2 / (q^2 (1-e)^3), F = chi - ln(1+chi) + chi e
        # + ln(1 - chi e), dF/dchi = chi/(1+chi) - e chi e/(1 - chi e)), free of cancellation.
        value = _near_elastic_residual(q, e_elastic)
        chi = q * (1.0 - e_elastic) / e_elastic
        rebound = q * (1.0 - e_elastic)
        slope = ((1.0 + e_elastic) * (1.0 - q) / ((1.0 + chi) * (1.0 - rebound))
                 - 2.0 * value) / q
        q = q - value / slope
        chi_l = -jnp.expm1(-lam) / e_lossy
        slope_lam = ((1.0 + e_lossy) - 1.0 / (1.0 + chi_l)) * jnp.exp(-lam) / e_lossy - 1.0
        lam = lam - _lossy_residual(lam, e_lossy) / slope_lam
        return lam, q

    chi0 = 1.0 / e_lossy
    lam0 = chi0 * (1.0 + e_lossy) - jnp.log1p(chi0)
    q0 = 1.5 - 0.15 * (1.0 - e_elastic) ** 2
    lam, q = jax.lax.fori_loop(0, _NEWTON_STEPS, newton, (lam0, q0))
    chi_lossy = -jnp.expm1(-lam) / e_lossy
    chi_elastic = q * (1.0 - e_elastic) / e_elastic
    return jnp.where(e < _SWITCH, chi_lossy, chi_elastic)


@jax.custom_jvp
def _calibrated_chi(e):
    return _chi_of_restitution(e)


@_calibrated_chi.defjvp
def _calibrated_chi_jvp(primals, tangents):
    # Implicit function theorem on chi - ln(1+chi) + chi e + ln(1 - chi e) = 0:
    # dchi/de = -chi e (1 + chi) / ((1 + e) (chi e - (1 - e))). The last factor is written
    # without cancellation on each side (e - (1 - chi e), 1 - chi e = (1+chi) exp(-chi(1+e))).
    (e,), (e_dot,) = primals, tangents
    chi = _calibrated_chi(e)
    gap = jnp.where(
        e < _SWITCH,
        e - (1.0 + chi) * jnp.exp(-chi * (1.0 + e)),
        chi * e - (1.0 - e),
    )
    elastic = e >= 1.0
    slope = jnp.where(
        elastic, -1.5, -chi * e * (1.0 + chi) / ((1.0 + e) * jnp.where(elastic, 1.0, gap))
    )
    return chi, slope * e_dot


def calibrated_damping_coefficient(restitution):
    """Damping coefficient chi(e) for which a single impact restitutes exactly e.

    Solves the exact Hunt-Crossley restitution relation of the module notes,
    `ln((1 + chi) / (1 - chi e)) = chi (1 + e)`, for the non-trivial root chi > 0
    (chi = 0 at e = 1). It replaces `3 (1 - e^2) / 4` of eq. 43 / 50 and agrees with it to
    first order in `1 - e`. Smooth and differentiable in e (implicit function theorem,
    `dchi/de = -3/2` at e = 1), jit/vmap-able, no table.

    **Arguments:**

    - `restitution`: coefficient of restitution e in (0, 1] [-], shape `(...)`.

    **Returns:** chi [-], shape `(...)`; chi ~ 1/e as e -> 0.

    **Raises** `ValueError` for a concrete e outside (0, 1].
    """
    check_range("the coefficient of restitution", restitution, 0.0, 1.0, low_open=True)
    return _calibrated_chi(jnp.asarray(restitution, dtype=float))


def damping_coefficient(restitution, law="lankarani_nikravesh"):
    """The coefficient chi(e) of the damping factor `1 + chi delta_dot / delta_dot_max`.

    **Arguments:**

    - `restitution`: coefficient of restitution e [-], shape `(...)`: in [0, 1] for
      `"lankarani_nikravesh"`, in (0, 1] for `"flores"` and `"calibrated"`.
    - `law`: one of `DAMPING_LAWS`:
      - `"lankarani_nikravesh"` (default, eq. 43/50): chi = 3 (1 - e^2) / 4;
      - `"flores"`: chi = 8 (1 - e) / (5 e) (Flores et al. 2011);
      - `"calibrated"`: `calibrated_damping_coefficient(e)`, exact restitution on a single
        impact (module notes).

    **Returns:** chi [-], shape `(...)`. **Raises** `ValueError` for an unknown law.
    """
    if law == "lankarani_nikravesh":
        return 0.75 * (1.0 - restitution**2)
    if law == "flores":
        return 8.0 * (1.0 - restitution) / (5.0 * restitution)
    if law == "calibrated":
        return calibrated_damping_coefficient(restitution)
    raise ValueError(f"unknown damping law {law!r}; expected one of {DAMPING_LAWS}")


def damping_factor(delta_dot, delta_dot_max, restitution, law="lankarani_nikravesh"):
    """Hysteresis damping factor `1 + chi(e) * delta_dot / delta_dot_max`.

    **Arguments:** as `lankarani_nikravesh_factor`, plus

    - `law`: `"lankarani_nikravesh"` (eq. 43/50: chi = 3 (1 - e^2) / 4), `"flores"`
      (chi = 8 (1 - e) / (5 e), e > 0) or `"calibrated"` (chi from the exact single-impact
      restitution, e > 0); see `damping_coefficient` and the module notes.

    **Returns:** the factor [-], shape `(...)`.
    """
    if law == "lankarani_nikravesh":
        return lankarani_nikravesh_factor(delta_dot, delta_dot_max, restitution)
    chi = damping_coefficient(restitution, law)
    positive = delta_dot_max > 0.0
    ratio = jnp.where(positive, delta_dot / jnp.where(positive, delta_dot_max, 1.0), 0.0)
    return 1.0 + chi * ratio


def update_reference_velocity(state: DampingState, delta_dot, in_contact) -> DampingState:
    """Discrete update of the history state between integration steps.

    **Arguments:**

    - `state`: `DampingState` before the step.
    - `delta_dot`: penetration rate [m/s] at the end of the step, shape `(...)`.
    - `in_contact`: bool, shape `(...)`, whether the contact is active at the end of the step.

    **Returns:** the new state: the running maximum of the approach velocity while in
    contact, reset to 0 when the contact is lost.
    """
    running = jnp.maximum(state.delta_dot_max, jnp.maximum(delta_dot, 0.0))
    return DampingState(jnp.where(in_contact, running, 0.0))


def reference_velocity_rate(
    delta_dot_max, delta_dot, in_contact, rise_time=1e-6, reset_time=1e-3
):
    """Time derivative of `delta_dot_max` when it is carried as an ODE state (event-free).

    **Arguments:**

    - `delta_dot_max`: the state [m/s], shape `(...)`.
    - `delta_dot`: penetration rate [m/s], shape `(...)`.
    - `in_contact`: bool, shape `(...)`.
    - `rise_time`: lag [s] of the peak follower while in contact.
    - `reset_time`: decay time [s] of the state while out of contact.

    **Returns:** `d delta_dot_max / dt` [m/s^2]: `relu(delta_dot - delta_dot_max)/rise_time`
    in contact, `-delta_dot_max/reset_time` out of contact. Use it with `reference_velocity` in the
    force so that the lag only acts after the peak (see the module notes).
    """
    rise = jnp.maximum(delta_dot - delta_dot_max, 0.0) / rise_time
    return jnp.where(in_contact, rise, -delta_dot_max / reset_time)
