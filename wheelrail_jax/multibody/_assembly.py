"""Wheelset, bogie and vehicle assemblies (paper §7.2) and their equations of motion.

Bodies are ordered wheelsets first (leading first), then bogie frames, then the carbody:

- wheelset: `[ws1]`;
- bogie: `[ws1, ws2, frame]` (ws1 at +wheelbase/2 ahead of the frame's centre);
- vehicle: `[ws1, ws2, ws3, ws4, frame1, frame2, carbody]` (bogie 1 leading, at
  +bogie_distance/2).

**Suspension.** Linear spring-damper elements act between an attachment point on an upper
body `a` (frame, carbody) and one on a lower body `b` (wheelset, frame) that coincide in
the nominal configuration. With `d = P_b - P_a` (global) and the element axes those of
body `a` (`A_a`), the element's deflection is `D = A_a^T d` and its rate
`D' = A_a^T (d' - omega_a x d)`; the force on `a` is `A_a (K D + C D' + f0)` and the
opposite force acts on `b`, both at the attachment points, with the couple `d x F` of the
two offset points on `a` (so angular momentum is conserved). `K`, `C` are diagonal (the
three directions of Tab. 4); the preload `f0` carries the weight of the bodies above at the
nominal configuration (primary: per axle box, a quarter of the frame and of the share of
the carbody; secondary: a quarter of the carbody), so the bodies start in equilibrium on
their springs and only the wheel-rail contact settles.

**Contact.** Each wheelset's contacts (tread and flange of both wheels) are evaluated by
`contact.evaluate_contacts` with its global pose, velocity and angular velocity and the
damping state of eq. 43/50 (the reference approach velocity per contact, an ODE state
whose rate the pipeline returns). Forces and moments act at the contact points
(`contact.wheelset_load`).

**Gravity** acts along the global -z axis; on superelevated track its component in the
track plane pulls the bodies towards the low rail.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..contact import ContactModel, evaluate_contacts, wheelset_load
from ..geometry import WheelsetGeometry, WheelsetState
from ..normal import DampingState
from ..track import RailDatabase
from ._kinematics import body_motion, euler_zxy, generalized_acceleration
from ._parameters import VehicleParameters

__all__ = ["MODEL_KINDS", "SpringDampers", "VehicleModel", "build_vehicle", "MotionState"]

MODEL_KINDS = ("wheelset", "bogie", "vehicle")


class SpringDampers(eqx.Module):
    """Linear spring-damper elements (three directions each) between pairs of bodies.

    **Fields:** `body_a`, `body_b` (static tuples of body indices; a is the upper body
    whose axes are the element axes); `point_a`, `point_b` (n, 3) [m] attachment points in
    the bodies' axes; `stiffness` (n, 3) [N/m], `damping` (n, 3) [N s/m], `preload` (n, 3)
    [N] (force on body a in its axes at zero deflection)."""

    body_a: tuple = eqx.field(static=True)
    body_b: tuple = eqx.field(static=True)
    point_a: jax.Array
    point_b: jax.Array
    stiffness: jax.Array
    damping: jax.Array
    preload: jax.Array

    @property
    def count(self) -> int:
        return len(self.body_a)


class MotionState(eqx.Module):
    """ODE state: `q`, `qd` (n_bodies, 6) track coordinates and their rates (see
    `multibody._kinematics`), `reference` (n_wheelsets, 2, n_zones) [m/s] the damping
    reference velocities of eq. 43/50."""

    q: jax.Array
    qd: jax.Array
    reference: jax.Array


class VehicleModel(eqx.Module):
    """A multibody model on a track: bodies, suspension, wheels and contact.

    Build with `build_vehicle`. Physical parameters are array leaves (differentiable:
    masses, inertias, suspension values, gravity, the contact model's parameters); the
    structure (kind, body names) is static.

    **Fields:** `kind`, `body_names` (static); `mass` (n,) [kg]; `inertia` (n, 3) [kg m^2];
    `elements` (`SpringDampers`); `offsets` (n,) [m] nominal arc-length offsets of the
    bodies from the model's centre; `heights` (n,) [m] nominal heights above the track
    plane (wheelsets: the zero-load contact height); `gravity` [m/s^2]; `contact`
    (`ContactModel`, or None for a model without wheel-rail contact, e.g. to study the
    suspension alone); `geometry` (`WheelsetGeometry`); `track` (`RailDatabase`).
    """

    kind: str = eqx.field(static=True)
    body_names: tuple = eqx.field(static=True)
    num_wheelsets: int = eqx.field(static=True)
    mass: jax.Array
    inertia: jax.Array
    elements: SpringDampers
    offsets: jax.Array
    heights: jax.Array
    gravity: jax.Array
    contact: ContactModel | None
    geometry: WheelsetGeometry
    track: RailDatabase

    @property
    def num_bodies(self) -> int:
        return len(self.body_names)

    def motions(self, state: MotionState):
        """`body_motion` of every body, batched (leading axis n_bodies)."""
        return jax.vmap(lambda q, qd: body_motion(self.track, q, qd))(state.q, state.qd)

    def wheelset_states(self, motions):
        """Global `WheelsetState` (batch n_wheelsets) and velocities of the wheelsets."""
        n = self.num_wheelsets
        pos = motions["position"][:n]
        yaw, roll, pitch = jax.vmap(euler_zxy)(motions["rotation"][:n])
        state = WheelsetState(x=pos[:, 0], y=pos[:, 1], z=pos[:, 2], roll=roll, yaw=yaw, spin=pitch)
        return state, motions["velocity"][:n], motions["angular_velocity"][:n]

    def contacts(self, state: MotionState, motions=None, **search):
        """Contact results of all wheelsets (`ContactResult`, batch (n_wheelsets,)). The
        search starts from each wheelset's own arc length (no pass over the track
        database); `search` may add a warm start (`guess`)."""
        motions = self.motions(state) if motions is None else motions
        ws, v, w = self.wheelset_states(motions)
        search.setdefault("s_hint", state.q[: self.num_wheelsets, 0])
        return evaluate_contacts(
            self.contact, self.geometry, self.track, ws, v, w,
            damping=DampingState(state.reference), **search,
        )

    def _suspension(self, motions):
        """Forces and moments (n_bodies, 3) of the spring-dampers, global axes."""
        el = self.elements
        forces = jnp.zeros((self.num_bodies, 3))
        moments = jnp.zeros((self.num_bodies, 3))
        if el.count == 0:
            return forces, moments
        ia, ib = np.asarray(el.body_a), np.asarray(el.body_b)
        rot_a, rot_b = motions["rotation"][ia], motions["rotation"][ib]
        arm_a = jnp.einsum("nij,nj->ni", rot_a, el.point_a)
        arm_b = jnp.einsum("nij,nj->ni", rot_b, el.point_b)
        w_a, w_b = motions["angular_velocity"][ia], motions["angular_velocity"][ib]
        d = motions["position"][ib] + arm_b - motions["position"][ia] - arm_a
        d_dot = (motions["velocity"][ib] + jnp.cross(w_b, arm_b)
                 - motions["velocity"][ia] - jnp.cross(w_a, arm_a))
        deflection = jnp.einsum("nji,nj->ni", rot_a, d)
        rate = jnp.einsum("nji,nj->ni", rot_a, d_dot - jnp.cross(w_a, d))
        local = el.stiffness * deflection + el.damping * rate + el.preload
        on_a = jnp.einsum("nij,nj->ni", rot_a, local)
        forces = forces.at[ia].add(on_a).at[ib].add(-on_a)
        # The couple d x F of the two offset attachment points goes to body a, so that the
        # element conserves angular momentum (and its springs energy).
        moments = moments.at[ia].add(jnp.cross(arm_a, on_a) + jnp.cross(d, on_a))
        moments = moments.at[ib].add(jnp.cross(arm_b, -on_a))
        return forces, moments

    def rates(self, t, state: MotionState, search=None):
        """Right-hand side of the equations of motion: `d state / dt` (a `MotionState`).

        Pure in `(t, state)` and the model's parameters; `search` passes warm-start
        options to the contact search (`guess`, `s_hint`)."""
        del t
        motions = self.motions(state)
        forces, moments = self._suspension(motions)
        n = self.num_wheelsets
        reference_rate = jnp.zeros_like(state.reference)
        if self.contact is not None:
            result = self.contacts(state, motions, **(search or {}))
            ws, _, _ = self.wheelset_states(motions)
            contact_force, contact_moment = wheelset_load(result, ws)
            forces = forces.at[:n].add(contact_force)
            moments = moments.at[:n].add(contact_moment)
            reference_rate = result.damping_rate
        forces = forces.at[:, 2].add(-self.mass * self.gravity)
        qdd = jax.vmap(generalized_acceleration)(motions, self.mass, self.inertia, forces, moments)
        return MotionState(q=state.qd, qd=qdd, reference=reference_rate)

    def energy(self, state: MotionState):
        """Kinetic plus gravitational potential energy [J] of the bodies, plus the elastic
        energy of the suspension springs (contact elasticity not included)."""
        motions = self.motions(state)
        rot = motions["rotation"]
        omega_body = jnp.einsum("nji,nj->ni", rot, motions["angular_velocity"])
        kinetic = 0.5 * jnp.sum(self.mass * jnp.sum(motions["velocity"] ** 2, -1)) + 0.5 * jnp.sum(
            self.inertia * omega_body**2
        )
        potential = jnp.sum(self.mass * self.gravity * motions["position"][:, 2])
        el = self.elements
        if el.count:
            ia, ib = np.asarray(el.body_a), np.asarray(el.body_b)
            d = (motions["position"][ib] + jnp.einsum("nij,nj->ni", rot[ib], el.point_b)
                 - motions["position"][ia] - jnp.einsum("nij,nj->ni", rot[ia], el.point_a))
            deflection = jnp.einsum("nji,nj->ni", rot[ia], d)
            potential = potential + jnp.sum(0.5 * el.stiffness * deflection**2 + el.preload * deflection)
        return kinetic + potential


def build_vehicle(
    kind: str,
    parameters: VehicleParameters,
    geometry: WheelsetGeometry,
    track: RailDatabase,
    contact: ContactModel,
    *,
    wheelset_height: float,
    gravity: float = 9.81,
) -> VehicleModel:
    """Assemble a wheelset, bogie or vehicle (see the module docstring).

    **Arguments:** `kind` (`"wheelset"`, `"bogie"`, `"vehicle"`); `parameters`
    (`VehicleParameters`, ML95 defaults); `geometry`, `track`, `contact`;
    `wheelset_height` [m]: the wheelsets' nominal centre height above the track plane (the
    zero-load contact height of the centred wheelset, `rigid.rigid_contact`); `gravity`
    [m/s^2]. `contact=None` builds the model without wheel-rail contact.
    """
    if kind not in MODEL_KINDS:
        raise ValueError(f"model kind must be one of {MODEL_KINDS}, got {kind!r}")
    p = parameters
    _check_parameters(p)
    half_base, half_bogies = 0.5 * p.wheelbase_m, 0.5 * p.bogie_distance_m
    ws = ("wheelset", p.wheelset_mass_kg, p.wheelset_inertia_kg_m2, wheelset_height)
    frame = ("frame", p.frame_mass_kg, p.frame_inertia_kg_m2, p.frame_height_m)
    if kind == "wheelset":
        layout = [(ws, 0.0)]
    elif kind == "bogie":
        layout = [(ws, half_base), (ws, -half_base), (frame, 0.0)]
    else:
        layout = [(ws, half_bogies + half_base), (ws, half_bogies - half_base),
                  (ws, -half_bogies + half_base), (ws, -half_bogies - half_base),
                  (frame, half_bogies), (frame, -half_bogies),
                  (("carbody", p.carbody_mass_kg, p.carbody_inertia_kg_m2, p.carbody_height_m), 0.0)]
    names, mass, inertia, heights, offsets = [], [], [], [], []
    for (name, m, i, h), x in layout:
        names.append(name)
        mass.append(m)
        inertia.append(i)
        heights.append(h)
        offsets.append(x)
    num_ws = names.count("wheelset")
    counts = {}
    labels = []
    for name in names:
        counts[name] = counts.get(name, 0) + 1
        labels.append(f"{name}{counts[name]}" if names.count(name) > 1 else name)

    elements = []  # (a, b, point_a, point_b, k, c, f0)
    carbody_share = p.carbody_mass_kg / 2.0 if kind == "vehicle" else 0.0
    frames = [k for k, n in enumerate(names) if n == "frame"]
    for f in frames:
        wheelsets = [k for k in range(num_ws) if abs(offsets[k] - offsets[f]) < half_base + 1e-9]
        load = gravity * (p.frame_mass_kg + carbody_share) / 4.0
        for w in wheelsets:
            for side in (1.0, -1.0):
                y = side * p.primary_half_spacing_m
                elements.append((f, w, (offsets[w] - offsets[f], y, heights[w] - heights[f]), (0.0, y, 0.0),
                                 p.primary_stiffness_n_m, p.primary_damping_n_s_m, (0.0, 0.0, load)))
    if kind == "vehicle":
        car = names.index("carbody")
        load = gravity * p.carbody_mass_kg / 4.0
        for f in frames:
            for side in (1.0, -1.0):
                y = side * p.secondary_half_spacing_m
                elements.append((car, f, (offsets[f] - offsets[car], y, heights[f] - heights[car]), (0.0, y, 0.0),
                                 p.secondary_stiffness_n_m, p.secondary_damping_n_s_m, (0.0, 0.0, load)))

    def column(k, width=3):
        return jnp.asarray(np.array([e[k] for e in elements], dtype=float).reshape(-1, width))

    springs = SpringDampers(
        body_a=tuple(e[0] for e in elements),
        body_b=tuple(e[1] for e in elements),
        point_a=column(2), point_b=column(3), stiffness=column(4), damping=column(5), preload=column(6),
    )
    return VehicleModel(
        kind=kind,
        body_names=tuple(labels),
        num_wheelsets=num_ws,
        mass=jnp.asarray(mass, dtype=float),
        inertia=jnp.asarray(inertia, dtype=float),
        elements=springs,
        offsets=jnp.asarray(offsets, dtype=float),
        heights=jnp.asarray(heights, dtype=float),
        gravity=jnp.asarray(float(gravity)),
        contact=contact,
        geometry=geometry,
        track=track,
    )


def _check_parameters(p: VehicleParameters) -> None:
    for field in dataclasses.fields(p):
        value = np.asarray(getattr(p, field.name), dtype=float)
        if not np.all(np.isfinite(value)):
            raise ValueError(f"vehicle.{field.name} must be finite, got {value}")
        # masses, inertias and lengths > 0; stiffness [N/m] and damping [N s/m] >= 0
        positive = field.name.endswith(("_kg", "_kg_m2", "_m")) and not field.name.endswith(("_n_m", "_n_s_m"))
        if positive and not np.all(value > 0):
            raise ValueError(f"vehicle.{field.name} must be positive, got {value}")
        if not positive and not np.all(value >= 0):
            raise ValueError(f"vehicle.{field.name} must be non-negative, got {value}")
