"""The contact pipeline of the paper's Fig. 1 and its static contact analysis (§7.1).

Per side and wheel zone: contact search (eq. 18, `detection.find_contacts`) -> contact patch
-> normal force -> creepages (eq. 34-38) -> tangential forces, with two methods:

- `"hertz"`: Hertz ellipse from the curvatures at the contact point (eq. 19-20) and the
  penetration, N = K_H delta^1.5 (eq. 39), Polach's creep forces (eq. 51);
- `"nonhertz"`: undeformed distance on strips (eq. 22-31), Kik-Piotrowski patch (eq. 32-33)
  and normal force (eq. 44-49), SDEC parameters (eq. 55); creep forces from the KBTNH
  (eq. 52-56, the paper's method and the default: `tangential="kbtnh"`) with the shipped
  table (`default_kbtnh_table`) or `ContactModel.kbtnh_table`, or, with
  `tangential="polach"`, from Polach on the SDEC-equivalent ellipse (semi-axes a, b of
  eq. 55: same area and aspect ratio as the KP patch), which neglects the asymmetry psi.

The SDEC enters the KBTNH as b_neg = b (1 - psi) (field side, -y_c) and b_pos = b (1 + psi)
(gauge side, +y_c), psi = (W1 - W2)/(W1 + W2) of `patch._sdec` = (b_pos - b_neg)/(2 b) of
`tangential._sdec`; the creepages refer to the contact point Q, the SDEC's junction.

`static_contact` solves the wheelset height and roll for a prescribed vertical load per
wheel (or takes a prescribed height), the static problem of the paper's §7.1 and of the
Manchester benchmark (CONTACT prescribes the vertical force in the same way).

Everything is pure JAX, batched over leading axes of the wheelset state, and
differentiable.
"""

from __future__ import annotations

import enum
import functools
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx

from ._checks import check_range, is_concrete
from ._stored import stored_jit
from .creepage import creepages
from .detection import ContactPoints, find_contacts
from .geometry import WheelsetGeometry, WheelsetState, wheelset_rotation
from .materials import Material
from .normal import (
    DampingState,
    damping_factor,
    kp_contacts,
    reference_velocity,
    reference_velocity_rate,
)
from .patch import (
    DEFAULT_EPSILON,
    KPPatch,
    hertz_ellipse_from_penetration,
    profile_to_patch_map,
    sdec_parameters,
    strip_windows,
)
from .tangential import Polach, kbtnh_forces
from .tables_location import find_kbtnh_table
from .track import RailDatabase

__all__ = [
    "ContactModel",
    "ContactResult",
    "CreepLaw",
    "DampingLaw",
    "KPQuadrature",
    "KPScaling",
    "Method",
    "WindowOverflow",
    "evaluate_contacts",
    "wheelset_load",
    "static_contact",
    "solve_vertical_load",
    "StaticSolution",
    "default_kbtnh_table",
]



class Method(str, enum.Enum):
    """Contact method: `HERTZ` (Hertz ellipse, eq. 19-20 and 39-43) or `NONHERTZ` (strips
    and the Kik-Piotrowski patch and force, eq. 22-33 and 44-50)."""

    HERTZ = "hertz"
    NONHERTZ = "nonhertz"


class CreepLaw(str, enum.Enum):
    """Tangential model: `POLACH` (eq. 51, options in `ContactModel.polach`) or `KBTNH`
    (eq. 52-56 with `ContactModel.kbtnh_table`)."""

    POLACH = "polach"
    KBTNH = "kbtnh"


class KPScaling(str, enum.Enum):
    """KP scaling of the undeformed distance: the paper's `CONSTANT` epsilon (eq. 32) or
    the strip-wise `ELLIPTICITY` scaling (exact Hertz ellipses; `patch._kp`)."""

    CONSTANT = "constant"
    ELLIPTICITY = "ellipticity"


class KPQuadrature(str, enum.Enum):
    """Quadrature of the KP normal force (eq. 48): the paper's `POLAR` trapezoidal rule
    (eq. 49, with `ContactModel.dtheta`) or the `STRIPS` rule, exact over x on every strip
    (an extension: no angular step, second-order error in Delta s, `normal._kp`)."""

    POLAR = "polar"
    STRIPS = "strips"


class WindowOverflow(str, enum.Enum):
    """What `evaluate_contacts` does where a KP patch reaches the end of the last strip
    window (`ContactModel.strip_window`): `FULL_GRID` recomputes the zone's batch on the full
    `max_half_width` grid (the results are then the full grid's), `FLAG` keeps the window's
    results and flags them `truncated`."""

    FULL_GRID = "full_grid"
    FLAG = "flag"


class DampingLaw(str, enum.Enum):
    """Hysteresis damping of the normal force (`wheelrail_jax.normal`): the paper's
    `LANKARANI_NIKRAVESH` (eq. 43, 50), `FLORES` (Flores et al. 2011) or `CALIBRATED`
    (exact single-impact restitution)."""

    LANKARANI_NIKRAVESH = "lankarani_nikravesh"
    FLORES = "flores"
    CALIBRATED = "calibrated"


def _enum(kind, field):
    def convert(value):
        try:
            return kind(value)
        except ValueError:
            choices = ", ".join(repr(m.value) for m in kind)
            raise ValueError(f"ContactModel.{field} must be one of {choices} "
                             f"({kind.__name__}), got {value!r}") from None

    return convert


def _optional_enum(kind, field):
    convert = _enum(kind, field)
    return lambda value: None if value is None else convert(value)


# Damping reference-velocity follower (`normal.reference_velocity_rate`): lag while rising
# and decay out of contact [s].
DAMPING_RISE_TIME = 1e-5
DAMPING_RESET_TIME = 1e-3


@functools.lru_cache(maxsize=4)
def _load_table_cached(path: str):
    from .tables import load_table

    return load_table(path)


def default_kbtnh_table(path=None):
    """The KBTNH table used by the non-Hertzian method (loaded once per file, cached).

    **Arguments:** `path`: optional table file; default `$WHEELRAIL_KBTNH_TABLE` when set,
    else the table shipped inside the package (`tables_location.find_kbtnh_table`).

    **Returns:** `tables.KbtnhTable`. A missing file raises FileNotFoundError naming the
    path and the ways to provide one.
    """
    return _load_table_cached(str(find_kbtnh_table(path)))


class ContactModel(eqx.Module):
    """Settings of the contact pipeline.

    Choices are typed (enums; their string values are accepted), physical parameters are
    array leaves (differentiable).

    **Arguments:**

    - `method`: static `Method`, `"hertz"` or `"nonhertz"`.
    - `material`: `Material` (E, nu for the normal problem, G, nu for the tangential one).
    - `friction`: mu [-] (array leaf).
    - `epsilon`: KP scaling [-] (default 0.55, array leaf, differentiable).
    - `kp_scaling`: static `KPScaling`, `"constant"` (the paper's eq. 32 with `epsilon`,
      default) or `"ellipticity"` (strip-wise eps(y) that makes the KP patch and force of
      an elliptic gap exactly Hertz's, after CONTACT's KPEC; `patch._kp`), an extension
      that corrects the KP patch's aspect ratio (about 15 % too wide on treads with
      eps = 0.55).
    - `ds`: strip width Delta s [m] (static, default 0.1 mm); the radial step of the KP
      integral is the same (Delta r = Delta s, as in the paper).
    - `dtheta`: angular step of the KP integral [rad] (static, default 5 deg).
    - `kp_quadrature`: static `KPQuadrature`, `"polar"` (the paper's eq. 49, default) or
      `"strips"` (exact integrals over x on every strip, an extension: five to seven times
      more accurate than eq. 49 at 5 deg and Delta s = 0.2 mm on tread patches, ten on
      narrow flange patches, and a third of its time; `dtheta` is then not used).
    - `max_half_width`: largest patch extent on either side of the contact point [m]
      (static, default 20 mm); patches reaching it are flagged `truncated`.
    - `strip_window`: static half-width [m] of a strip window around the contact point,
      or a tuple of increasing half-widths tried in turn (`normal.kp_contacts`), or None
      (default) for the full `max_half_width` grid. A window holds the same strips
      y_i = i ds and polar radii, so a patch inside it gives the full grid's results; a
      zone's batch with a patch reaching a window goes on to the next one. Simulations use
      10 mm (`normal.DEFAULT_WINDOW`, half the strips of the default grid); on tangent
      track near the bogie load the patches stay within 6 mm (a third of the strips).
    - `window_overflow`: static `WindowOverflow`, what a patch reaching the last window
      does: `"full_grid"` (default) recomputes the zone's batch on the full grid,
      `"flag"` flags it `truncated` (simulations, which count such samples in their
      summary). Every window level is a `lax.cond`: under `vmap` all branches run, so a
      vmapped batch of static cases is cheaper without a window.
    - `tangential`: static `CreepLaw`, `"kbtnh"` (eq. 52-56; default for `"nonhertz"`) or
      `"polach"` (eq. 51; default for `"hertz"`, on the Hertz ellipse or the
      SDEC-equivalent ellipse). `"kbtnh"` with `"hertz"` treats the ellipse as an SDEC
      with psi = 0.
    - `polach`: `tangential.Polach` options (1999 with spin by default; the 2005 reduction
      factors k_A, k_S and falling friction as array leaves).
    - `kbtnh_table`: `tables.KbtnhTable` for `"kbtnh"`; default `default_kbtnh_table()`
      (the shipped table or `$WHEELRAIL_KBTNH_TABLE`), loaded at construction.
    - `restitution`: coefficient of restitution e [-] of the damped normal force (eq. 43
      for Hertz, eq. 50 for KP; array leaf, default 1 = elastic). Damping acts when a
      penetration rate is known, i.e. in `evaluate_contacts` with a `damping` state.
    - `damping_law`: static `DampingLaw` (default the paper's Lankarani-Nikravesh form).
    """

    method: Method = eqx.field(static=True, default=Method.HERTZ, converter=_enum(Method, "method"))
    material: Material = Material()
    friction: jax.Array = eqx.field(converter=jnp.asarray, default=0.3)
    epsilon: jax.Array = eqx.field(converter=jnp.asarray, default=DEFAULT_EPSILON)
    kp_scaling: KPScaling = eqx.field(static=True, default=KPScaling.CONSTANT, converter=_enum(KPScaling, "kp_scaling"))
    ds: float = eqx.field(static=True, default=1e-4)
    dtheta: float = eqx.field(static=True, default=math.radians(5.0))
    kp_quadrature: KPQuadrature = eqx.field(
        static=True, default=KPQuadrature.POLAR, converter=_enum(KPQuadrature, "kp_quadrature")
    )
    max_half_width: float = eqx.field(static=True, default=0.02)
    strip_window: float | tuple[float, ...] | None = eqx.field(
        static=True, default=None, converter=lambda w: tuple(w) if isinstance(w, (list, tuple)) else w
    )
    window_overflow: WindowOverflow = eqx.field(
        static=True, default=WindowOverflow.FULL_GRID, converter=_enum(WindowOverflow, "window_overflow")
    )
    tangential: CreepLaw | None = eqx.field(static=True, default=None, converter=_optional_enum(CreepLaw, "tangential"))
    kbtnh_table: object = None
    polach: Polach = Polach()
    restitution: jax.Array = eqx.field(converter=jnp.asarray, default=1.0)
    damping_law: DampingLaw = eqx.field(
        static=True, default=DampingLaw.LANKARANI_NIKRAVESH, converter=_enum(DampingLaw, "damping_law")
    )

    def __post_init__(self):
        if self.tangential is None:
            self.tangential = CreepLaw.KBTNH if self.method == Method.NONHERTZ else CreepLaw.POLACH
        if self.tangential == CreepLaw.KBTNH and self.kbtnh_table is None:
            self.kbtnh_table = default_kbtnh_table()

    def __check_init__(self):
        if not (0.0 < self.ds <= 2e-3):
            raise ValueError(f"strip width ds must lie in (0, 2 mm] [m], got {self.ds}")
        if not (0.0 < self.dtheta <= math.pi / 2):
            raise ValueError(f"dtheta must lie in (0, pi/2] rad, got {self.dtheta}")
        if not (self.max_half_width > 10 * self.ds and self.max_half_width <= 0.05):
            raise ValueError(
                f"max_half_width must lie in (10 ds, 0.05 m], got {self.max_half_width}"
            )
        strip_windows(self.ds, self.max_half_width, self.strip_window, "strip_window")
        check_range("epsilon", self.epsilon, 0.0, 1.0, low_open=True)
        check_range("friction coefficient", self.friction, 0.0)
        check_range("the coefficient of restitution", self.restitution, 0.0, 1.0,
                    low_open=self.damping_law != DampingLaw.LANKARANI_NIKRAVESH)


class ContactResult(eqx.Module):
    """Contact results per side and zone: leading shape `batch + (2, n_zones)`.

    **Fields:** `contacts` (`ContactPoints` of the search); `in_contact` (bool);
    `penetration` delta [m]; `normal_force` N [N]; `max_pressure` [Pa]; `a`, `b` [m]
    (Hertz semi-axes or the SDEC's a, b); `y0` [m], `g`, `psi` [-] (SDEC; y0 = psi = 0 for
    Hertz, g = a/b); `length`, `width` [m] (overall patch extents along x_c and y_c);
    `area` [m^2]; `xi`, `eta` [-], `phi` [1/m] (creepages, wheel relative to rail);
    `fx`, `fy` [N], `mz` [N m] (tangential forces on the wheel, contact frame);
    `force` (..., 3) [N] (total contact force on the wheel, track coordinates);
    `truncated` (bool, non-Hertzian patch reached the maximum width); `kbtnh_clipped`
    (bool, a KBTNH input lay outside the table and was clipped; False for Polach);
    `penetration_rate` [m/s] (d delta / dt, positive approaching; 0 without a damping
    state); `damping_rate` [m/s^2] (rate of the damping state's reference velocity, for
    the ODE; 0 without a damping state); `patch` (`KPPatch` or None).
    """

    contacts: ContactPoints
    in_contact: jax.Array
    penetration: jax.Array
    normal_force: jax.Array
    max_pressure: jax.Array
    a: jax.Array
    b: jax.Array
    y0: jax.Array
    g: jax.Array
    psi: jax.Array
    length: jax.Array
    width: jax.Array
    area: jax.Array
    xi: jax.Array
    eta: jax.Array
    phi: jax.Array
    fx: jax.Array
    fy: jax.Array
    mz: jax.Array
    force: jax.Array
    truncated: jax.Array
    kbtnh_clipped: jax.Array
    penetration_rate: jax.Array
    damping_rate: jax.Array
    patch: KPPatch | None


def _nonhertz_zone(model: ContactModel, zone_profile, rail_profile, contacts: ContactPoints):
    """KP patch and force for one zone; `contacts` leaves have one leading axis. A zone
    with no contact anywhere in the batch (a flange on tangent track) skips the strips and
    the polar integral (`kp_contacts`): every result that `evaluate_contacts` reports for
    it is the no-contact zero it is anyway."""
    wheel_map = profile_to_patch_map(contacts.frame, contacts.wheel_axes)
    rail_map = profile_to_patch_map(contacts.frame, contacts.rail_axes)
    delta = jnp.where(contacts.in_contact, contacts.penetration, 0.0)
    return kp_contacts(
        zone_profile, rail_profile, contacts.wheel_y, contacts.rail_y, wheel_map, rail_map,
        delta, contacts.rolling_radius_q, model.epsilon, model.material, ds=model.ds,
        max_half_width=model.max_half_width, dtheta=model.dtheta,
        scaling=model.kp_scaling.value, window=model.strip_window,
        fallback=model.window_overflow == WindowOverflow.FULL_GRID,
        quadrature=model.kp_quadrature.value,
    )


def evaluate_contacts(
    model: ContactModel,
    geometry: WheelsetGeometry,
    track: RailDatabase,
    state: WheelsetState,
    velocity,
    angular_velocity,
    creepage_override=None,
    *,
    damping: DampingState | None = None,
    guess=None,
    s_hint=None,
) -> ContactResult:
    """The full pipeline for a (batch of) wheelset state(s): search, patch, normal force,
    creepages, tangential forces (paper Fig. 1).

    **Arguments:**

    - `model`: `ContactModel`; `geometry`, `track`, `state` as for `find_contacts`.
    - `velocity`: wheelset centre velocity [m/s], track coordinates, `batch + (3,)` or (3,).
    - `angular_velocity`: wheelset angular velocity [rad/s], track coordinates (spin about
      the axle included: +V/r0 about y for free rolling forward).
    - `creepage_override`: optional `(xi, eta, phi)` prescribed at every contact instead of
      the kinematic creepages (target creepages).
    - `damping`: optional `DampingState` (`batch + (2, n_zones)`), the reference approach
      velocity of eq. 43/50 carried by a simulation. With it the normal force is damped
      with `model.restitution` and `model.damping_law`, the penetration rate is computed
      from the motion (`penetration_rate`) and the state's rate is returned
      (`damping_rate`, `normal.reference_velocity_rate`). Without it the force is elastic.
    - `guess`, `s_hint`: optional warm start of the contact search (`find_contacts`).

    The penetration rate is the approach velocity of the wheel's material point at Q along
    the contact normal, `delta_dot = -n_c . (v + omega x (Q - c))` (rails at rest): it is
    the exact time derivative of eq. 21 at the solution of eq. 18, because the motion of
    the contact points over the surfaces is tangential to them (`tests/test_contact_rates.py`
    checks it against the search's own derivative).

    **Returns:** `ContactResult`, leading shape `batch + (2, n_zones)`.
    """
    search_options = {}
    if guess is not None:
        search_options["guess"] = guess
    if s_hint is not None:
        search_options["s_hint"] = s_hint
    contacts = find_contacts(geometry, track, state, **search_options)
    shape = contacts.penetration.shape
    active = contacts.in_contact
    delta = jnp.where(active, contacts.penetration, 0.0)
    mat = model.material

    centre = state.position[..., None, None, :]
    rel = contacts.q_point - centre
    v = jnp.broadcast_to(jnp.asarray(velocity, dtype=float), state.batch_shape + (3,))
    w = jnp.broadcast_to(jnp.asarray(angular_velocity, dtype=float), state.batch_shape + (3,))
    normal_dir = jnp.where(active[..., None], contacts.frame[..., :, 2], 0.0)
    point_velocity = v[..., None, None, :] + jnp.cross(w[..., None, None, :], rel)
    delta_dot = jnp.where(active, -jnp.sum(normal_dir * point_velocity, axis=-1), 0.0)

    if model.method == Method.HERTZ:
        ellipse = hertz_ellipse_from_penetration(contacts.A, contacts.B, delta, mat)
        elastic = jnp.where(active, ellipse.normal_force, 0.0)
        a, b = ellipse.a, ellipse.b
        y0 = psi = jnp.zeros(shape)
        max_pressure = ellipse.max_pressure
        length, width = 2.0 * a, 2.0 * b
        area = jnp.pi * a * b
        truncated = jnp.zeros(shape, bool)
        patch = None
    else:
        flat = jax.tree_util.tree_map(
            lambda v: v.reshape((-1,) + v.shape[len(shape) - 1:]) if eqx.is_array(v) else v,
            contacts,
        )
        patches, normals = [], []
        for k, zone in enumerate(geometry.wheel_zones):
            zone_contacts = jax.tree_util.tree_map(
                lambda v, k=k: v[:, k] if eqx.is_array(v) else v, flat
            )
            p, nrm = _nonhertz_zone(model, zone, track.rail, zone_contacts)
            patches.append(p)
            normals.append(nrm)

        def stack(*v):
            out = jnp.stack(v, axis=1)
            return out.reshape(shape + out.shape[2:])

        patch = jax.tree_util.tree_map(stack, *patches)
        normal = jax.tree_util.tree_map(stack, *normals)
        sdec = sdec_parameters(patch)
        elastic = jnp.where(active, normal.force, 0.0)
        a, b, y0, psi = sdec.a, sdec.b, sdec.y0, sdec.psi
        max_pressure = jnp.where(active, normal.max_pressure, 0.0)
        length, width, area = patch.length, patch.width, patch.area
        truncated = active & normal.truncated

    if damping is None:
        normal_force = elastic
        delta_dot = jnp.zeros(shape)
        damping_rate = jnp.zeros(shape)
    else:
        stored = jnp.broadcast_to(damping.delta_dot_max, shape)
        reference = reference_velocity(stored, delta_dot)
        factor = damping_factor(delta_dot, reference, model.restitution, model.damping_law.value)
        normal_force = jnp.maximum(elastic * factor, 0.0)
        # Eq. 43/50 scale the pressure with the force: the patch stays that of the
        # penetration, the maximum pressure follows the damped force.
        max_pressure = max_pressure * jnp.where(elastic > 0, factor, 1.0)
        damping_rate = reference_velocity_rate(
            stored, delta_dot, active, DAMPING_RISE_TIME, DAMPING_RESET_TIME
        )
    g = jnp.where(b > 0, a / jnp.where(b > 0, b, 1.0), 0.0)

    speed = jnp.linalg.norm(v, axis=-1)
    xi, eta, phi = creepages(
        v[..., None, None, :], w[..., None, None, :], rel, contacts.frame, speed[..., None, None]
    )
    if creepage_override is not None:
        xi, eta, phi = (jnp.broadcast_to(jnp.asarray(c, dtype=float), shape) for c in creepage_override)

    if model.tangential == CreepLaw.KBTNH:
        # SDEC semi-axes: b_neg on the field side (-y_c), b_pos on the gauge side (+y_c).
        ok = active & (a > 0)
        b_neg = jnp.where(ok, b * (1.0 - psi), 1.0)
        b_pos = jnp.where(ok, b * (1.0 + psi), 1.0)
        fx, fy, mz, clipped = kbtnh_forces(
            model.kbtnh_table, jnp.where(ok, a, 1.0), b_neg, b_pos,
            jnp.where(ok, normal_force, 0.0), xi, eta, phi, model.friction, mat,
        )
        clipped = clipped & ok
    else:
        fx, fy, mz = model.polach(
            jnp.where(active, a, 0.0), jnp.where(active, b, 0.0), normal_force, xi, eta, phi,
            model.friction, mat.shear_modulus, mat.poisson_ratio,
            speed[..., None, None] if model.polach.falling_friction else None,
        )
        clipped = jnp.zeros(shape, bool)
    fx, fy, mz = (jnp.where(active, f, 0.0) for f in (fx, fy, mz))
    # Inactive zones may carry non-finite search derivatives: select, do not multiply by 0.
    frame = jnp.where(active[..., None, None], contacts.frame, 0.0)
    force = (
        normal_force[..., None] * frame[..., :, 2]
        + fx[..., None] * frame[..., :, 0]
        + fy[..., None] * frame[..., :, 1]
    )
    return ContactResult(
        contacts=contacts,
        in_contact=active,
        penetration=delta,
        normal_force=normal_force,
        max_pressure=max_pressure,
        a=a, b=b, y0=y0, g=g, psi=psi,
        length=length, width=width, area=area,
        xi=xi, eta=eta, phi=phi,
        fx=fx, fy=fy, mz=mz,
        force=force,
        truncated=truncated,
        kbtnh_clipped=clipped,
        penetration_rate=delta_dot,
        damping_rate=damping_rate,
        patch=patch,
    )


def wheelset_load(result: ContactResult, state: WheelsetState):
    """Net contact load on a wheelset from its contacts: force [N] and moment about the
    wheelset centre [N m], each `batch + (3,)`, track coordinates. The moment includes the
    spin moments `m_z n_c` of the tangential models (zero for Polach)."""
    centre = state.position[..., None, None, :]
    active = result.in_contact[..., None]
    arm = jnp.where(active, result.contacts.q_point - centre, 0.0)
    normal_dir = jnp.where(active, result.contacts.frame[..., :, 2], 0.0)
    moment = jnp.cross(arm, result.force) + result.mz[..., None] * normal_dir
    return jnp.sum(result.force, axis=(-3, -2)), jnp.sum(moment, axis=(-3, -2))


class StaticSolution(eqx.Module):
    """Result of `static_contact`: `state` (the solved `WheelsetState`), `result`
    (`ContactResult`), `vertical_force` (2,) [N] (z component of the contact forces on
    each wheel, left, right), `converged` (bool)."""

    state: WheelsetState
    result: ContactResult
    vertical_force: jax.Array
    converged: jax.Array


def _check_static_inputs(shift, yaw, load, height):
    if not (math.isfinite(shift) and abs(shift) < 0.05):
        raise ValueError(f"shift must be a lateral position in metres (|shift| < 0.05), got {shift}")
    if not (math.isfinite(yaw) and abs(yaw) <= 0.05):
        raise ValueError(f"yaw must be a small angle in radians (|yaw| <= 0.05), got {yaw}")
    if (load is None) == (height is None):
        raise ValueError("give exactly one of the vertical load per wheel and the height")
    if load is not None and not (math.isfinite(load) and 0.0 < load <= 5e5):
        raise ValueError(f"vertical load per wheel must lie in (0, 500 kN] [N], got {load}")


def _vertical(model, geometry, track, q, shift, yaw, velocity, angular_velocity, override):
    state = WheelsetState(y=shift, z=q[0], roll=q[1], yaw=yaw)
    if jnp.ndim(angular_velocity) == 0:
        # spin about the wheelset's own (yawed and rolled) axle
        angular_velocity = angular_velocity * wheelset_rotation(q[1], yaw)[:, 1]
    res = evaluate_contacts(model, geometry, track, state, velocity, angular_velocity, override)
    return res, jnp.sum(res.force[..., 2], axis=-1)


@eqx.filter_jit
def _evaluate_at(model, geometry, track, q, shift, yaw, velocity, angular_velocity, override):
    return _vertical(model, geometry, track, q, shift, yaw, velocity, angular_velocity, override)


def solve_vertical_load(model, geometry, track, q0, shift, yaw, load, velocity,
                        angular_velocity, override=None, iterations: int = 40,
                        differentiable: bool = True):
    """Height and roll of a wheelset pressed down by `load` on each wheel: the load balance
    of `static_contact`, as a pure function of arrays (vmap it over cases, as
    `sweep.static_batch` does).

    **Arguments:** `model`, `geometry`, `track` as for `evaluate_contacts`; `q0` (2,) start
    (height [m], roll [rad]); `shift` [m], `yaw` [rad]; `load` [N per wheel]; `velocity`
    (3,) [m/s]; `angular_velocity` (3,) [rad/s], or a scalar spin [rad/s] about the
    wheelset's own (rolled, yawed) axle; `override`: prescribed creepages or None;
    `iterations`: maximum Newton steps (static); `differentiable` (static): evaluate the
    results again at the solution so that their derivatives follow the implicit function
    theorem through `q` (the pipeline is traced twice); False returns those of the last
    Newton evaluation, one step below the tolerances before `q`, without derivatives.

    Optimistix Newton on the residual (F_z^(2/3) - W^(2/3)) 1e-3 of each wheel, nearly
    linear in the penetration (Hertz: F ~ delta^(3/2)).

    **Returns:** `(q, result, vertical_force, converged)`: `q` (2,) at the solution, with the
    implicit-function derivative; `result` (`ContactResult`) and `vertical_force` (2,) [N];
    `converged` (bool): Newton succeeded and each wheel carries `load` to 0.1 %.
    """
    target = load ** (2.0 / 3.0)

    def residual(q, _):
        res, fz = _vertical(model, geometry, track, q, shift, yaw, velocity, angular_velocity,
                            override)
        pos = fz > 0
        root = jnp.where(pos, jnp.where(pos, fz, 1.0) ** (2.0 / 3.0), 0.0)
        return (root - target) * 1e-3, (res, fz)

    solver = optx.Newton(rtol=1e-10, atol=1e-9)
    sol = optx.root_find(residual, solver, q0, max_steps=iterations, throw=False, has_aux=True)
    res, fz = sol.aux  # optimistix does not differentiate its aux
    ok = (sol.result == optx.RESULTS.successful) & jnp.all(jnp.abs(fz - load) < 1e-3 * load)
    if differentiable:
        res, fz = _vertical(model, geometry, track, sol.value, shift, yaw, velocity,
                            angular_velocity, override)
    return sol.value, res, fz, ok


# Jitted, and its traced program stored across processes where the compilation cache is on
# (`compilation`): tracing the loaded solve is most of a second `wheelrail static`.
_solve_load = stored_jit(solve_vertical_load)


def static_contact(
    model: ContactModel,
    geometry: WheelsetGeometry,
    track: RailDatabase,
    *,
    shift: float = 0.0,
    yaw: float = 0.0,
    vertical_load: float | None = None,
    height: float | None = None,
    roll: float | None = None,
    speed: float = 2.0,
    angular_velocity=None,
    axle_spin: float | None = None,
    creepage_override=None,
    iterations: int = 40,
) -> StaticSolution:
    """Static contact analysis (paper §7.1): the wheelset at a lateral `shift` and `yaw`,
    either pressed down by `vertical_load` per wheel or placed at `height`.

    With `vertical_load` the height z and the roll angle are solved (optimistix Newton)
    so that the vertical contact force on each wheel (normal and tangential parts, summed
    over its zones) equals the load, as CONTACT does for the Manchester benchmark. The
    unknowns start from the zero-load geometry of the profiles' cross-sections
    (`rigid.planar_contact_height`, nothing to compile) lowered by 20 um (more with yaw);
    where that does not converge (a curved, canted or irregular track), from the contact
    search's rigid geometry (`rigid.rigid_contact`). The residual is written with
    F^(2/3), nearly linear in the penetration. Shift, yaw, load and speeds are traced, so
    repeated calls compile once.

    **Arguments:**

    - `model`, `geometry`, `track`: see `evaluate_contacts`.
    - `shift` [m] (track y, positive to the left), `yaw` [rad].
    - `vertical_load` [N per wheel] or `height` [m] (z of the wheelset centre; then
      `roll` [rad], default 0, is used as given).
    - `speed` V [m/s] (forward); `axle_spin` [rad/s]: rotation rate about the wheelset's
      own axle (yawed and rolled; default V/r0, free rolling), or `angular_velocity`
      [rad/s] (3,), the full angular velocity in track coordinates (then `axle_spin` must
      be None); `creepage_override`: `(xi, eta, phi)` targets.
    - `iterations`: maximum Newton steps (static).

    **Returns:** `StaticSolution`.
    """
    _check_static_inputs(float(shift), float(yaw), vertical_load, height)
    from .rigid import planar_contact_height, rigid_contact

    velocity = jnp.array([float(speed), 0.0, 0.0])
    if angular_velocity is None:
        spin = float(speed) / float(geometry.nominal_radius) if axle_spin is None else axle_spin
        if not math.isfinite(float(spin)):
            raise ValueError(f"axle_spin must be finite [rad/s], got {spin}")
        angular_velocity = jnp.asarray(float(spin))
    elif axle_spin is not None:
        raise ValueError("give at most one of axle_spin and angular_velocity")
    else:
        angular_velocity = jnp.asarray(angular_velocity, dtype=float)
        if angular_velocity.shape != (3,):
            raise ValueError(f"angular_velocity must be a (3,) vector [rad/s], got shape "
                             f"{angular_velocity.shape}")
    override = None
    if creepage_override is not None:
        override = tuple(jnp.asarray(float(c)) for c in creepage_override)
    shift_a, yaw_a = jnp.asarray(float(shift)), jnp.asarray(float(yaw))

    if height is not None:
        q = jnp.array([float(height), 0.0 if roll is None else float(roll)])
        res, fz = _evaluate_at(model, geometry, track, q, shift_a, yaw_a, velocity,
                               angular_velocity, override)
        converged = jnp.asarray(True)
    else:
        def planar_start():
            z0, roll0 = planar_contact_height(geometry, track, float(shift))
            # The planar estimate ignores the yaw (tens of um high at 24 mrad in flange
            # contact): start deeper in proportion.
            return jnp.array([z0 - 2e-5 - 4e-3 * abs(float(yaw)), roll0])

        def rigid_start():  # exact on curved, canted or irregular track; compiles a search
            rigid = rigid_contact(geometry, track, shift_a, yaw_a)
            return jnp.stack([rigid.z - 2e-5, rigid.roll])

        load = jnp.asarray(float(vertical_load))
        # Differentiated (traced inputs): the results at the solution, whose derivatives
        # follow the implicit function theorem through `q`.
        traced = not is_concrete(*jax.tree_util.tree_leaves((model, geometry, track)))
        for start in (planar_start, rigid_start):
            q, res, fz, converged = _solve_load(
                model, geometry, track, start(), shift_a, yaw_a, load, velocity,
                angular_velocity, override, iterations, traced,
            )
            if bool(converged):
                break
    state = WheelsetState(y=shift, z=q[0], roll=q[1], yaw=yaw)
    return StaticSolution(state=state, result=res, vertical_force=fz, converged=converged)
