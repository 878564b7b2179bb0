"""Scenario description of a simulation: plain, immutable dataclasses that map one to one
onto the TOML scenario files (`wheelrail_jax/simulate/scenarios/*.toml`).

Every quantity is SI; key names carry their unit (`_m`, `_s`, `_kg`, `_n_m`, ...). A table
`[x]` of the TOML file is the dataclass field `x`; the vehicle's parameters (`[vehicle]`) are
those of `wheelrail_jax.multibody.VehicleParameters` (ML95 defaults of the paper's Tab. 4).
"""

from __future__ import annotations

import dataclasses
import enum

from ..multibody import VehicleParameters

__all__ = [
    "ModelKind",
    "TrackKind",
    "SolverName",
    "InitialConditions",
    "TrackConfig",
    "WheelConfig",
    "ContactConfig",
    "SolverConfig",
    "Scenario",
]


class ModelKind(str, enum.Enum):
    """Multibody assembly: one wheelset, a bogie (frame + 2 wheelsets), a vehicle
    (carbody + 2 bogies)."""

    WHEELSET = "wheelset"
    BOGIE = "bogie"
    VEHICLE = "vehicle"


class TrackKind(str, enum.Enum):
    TANGENT = "tangent"
    CURVE = "curve"


class SolverName(str, enum.Enum):
    """diffrax solvers: explicit adaptive (default Tsit5) or implicit (Kvaerno5)."""

    TSIT5 = "tsit5"
    DOPRI5 = "dopri5"
    KVAERNO5 = "kvaerno5"


@dataclasses.dataclass(frozen=True)
class InitialConditions:
    """`lateral_m`: initial lateral misalignment of every body (track y, + left);
    `lift_m`: height of the wheels above first contact at t = 0 (bodies drop);
    `yaw_rad`: initial yaw of the wheelsets relative to the track; `s_m`: arc length of the
    model's centre along the track centreline at t = 0."""

    s_m: float = 0.0
    lateral_m: float = 0.002
    lift_m: float = 2e-4
    yaw_rad: float = 0.0


@dataclasses.dataclass(frozen=True)
class TrackConfig:
    """Track (paper §3; `wheelrail_jax.track`). `rail`: profile name (`uic60`, `uic50`) or
    file path; `rail_inclination`: rail cant of the profile (1/20 = 0.05); curve fields are
    used for `kind = curve` (`track.curved_track`); `length_m` for tangent track (0: from
    speed and duration)."""

    kind: TrackKind = TrackKind.TANGENT
    rail: str = "uic50"
    rail_inclination: float = 0.05
    gauge_m: float = 1.435
    spacing_m: float = 0.25
    length_m: float = 0.0
    radius_m: float = -300.0
    transition_in_m: float = 60.0
    curve_length_m: float = 350.0
    transition_out_m: float = 60.0
    cant_m: float = 0.06
    tangent_before_m: float = 120.0
    tangent_after_m: float = 300.0


@dataclasses.dataclass(frozen=True)
class WheelConfig:
    """Wheel profile (name `s1002` or file path), split into tread and flange (Fig. 9a);
    nominal radius r0 and distance between the profile origins H (Tab. 4).

    `tread_conformal_radius_m` is `profiles.tread_flange_split`'s `conformal_radius`: the
    tread part keeps the throat where it is flatter than this radius. The default 13.5 mm
    keeps S1002's throat from y = -33.25 mm (the tread the Manchester benchmark touches);
    2 m or more gives the strictly convex tread of the paper's Fig. 9a (S1002: from
    +12.8 mm, the rest of the throat replaced by a straight line), on which the tread
    contact moves continuously up to flange contact instead of jumping to the throat."""

    profile: str = "s1002"
    nominal_radius_m: float = 0.43
    profile_distance_m: float = 1.5
    tread_conformal_radius_m: float = 0.0135


@dataclasses.dataclass(frozen=True)
class ContactConfig:
    """Contact model (see `wheelrail_jax.ContactModel`): `method` hertz | nonhertz;
    restitution e and its damping law (`lankarani_nikravesh` eq. 43/50, `flores`,
    `calibrated`); friction mu; KP epsilon and scaling; strip width ds; the KP force's
    quadrature (`polar`, the paper's eq. 49 with step dtheta, or `strips`)."""

    method: str = "hertz"
    restitution: float = 0.75
    damping_law: str = "lankarani_nikravesh"
    friction: float = 0.3
    epsilon: float = 0.55
    kp_scaling: str = "constant"
    kp_quadrature: str = "polar"
    ds_m: float = 2e-4
    dtheta_deg: float = 5.0
    young_modulus_pa: float = 208e9
    poisson_ratio: float = 0.3
    shear_modulus_pa: float = 80e9


@dataclasses.dataclass(frozen=True)
class SolverConfig:
    """Integration (diffrax): solver, tolerances (the paper: 1e-7), optional maximum step
    (0 = none; the paper: 1e-4 s), output rate (the paper: 200 Hz) and the length of the
    chunks after which results are appended to disk. `warm_start`: the contact search of
    every right-hand side starts from the contact points at the chunk's start (Newton only,
    with the full search as fallback), instead of a coarse scan."""

    name: SolverName = SolverName.TSIT5
    rtol: float = 1e-7
    atol: float = 1e-7
    max_step_s: float = 0.0
    output_rate_hz: float = 200.0
    chunk_s: float = 0.25
    max_steps_per_chunk: int = 200_000
    warm_start: bool = True


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A simulation: model, duration, speed, initial state, track, wheel, contact, solver and
    vehicle parameters. Build from TOML with `load_scenario`; `dataclasses.replace` for
    variants."""

    name: str = "custom"
    description: str = ""
    model: ModelKind = ModelKind.WHEELSET
    duration_s: float = 10.0
    speed_m_s: float = 10.0
    gravity_m_s2: float = 9.81
    initial: InitialConditions = InitialConditions()
    track: TrackConfig = TrackConfig()
    wheel: WheelConfig = WheelConfig()
    contact: ContactConfig = ContactConfig()
    solver: SolverConfig = SolverConfig()
    vehicle: VehicleParameters = dataclasses.field(default_factory=lambda: VehicleParameters())
