"""Vehicle parameters: the ML95 metro vehicle of the paper's Tab. 4, with documented
defaults for what Tab. 4 does not give.

From Tab. 4 (Magalhães et al. 2020): masses (vehicle 19 560 kg, bogie system 4200 kg,
wheelset 1109 kg, so frame 4200 - 2 x 1109 = 1982 kg and carbody 19 560 - 2 x 4200 =
11 160 kg), nominal wheel radius 0.43 m, distance between wheel profiles 1.5 m, and the
primary (PS) and secondary (SS) suspension stiffness and damping in three directions. The
primary values are taken per axle box (four per bogie) and the secondary ones per side (two
per bogie): with them the static deflections are 14.5 mm (primary: 18.5 kN per axle box
over 1.28 MN/m) and 109 mm (secondary: 27.4 kN per air spring over 0.25 MN/m), and the
carbody bounces at 1.5 Hz, the usual ranges for a metro car. Per wheelset or per bogie the
deflections would be 58 mm and 219 mm, which a metro car cannot have.

Not in Tab. 4 (defaults with their rationale):

- Inertias [kg m^2], (roll, pitch, yaw) about the centre of mass: wheelset (650, 90, 650),
  frame (1000, 1200, 1800), carbody (14 000, 250 000, 250 000). The wheelset's are those
  of a 1.1 t metro wheelset (a solid axle and two 0.86 m wheels: spin inertia
  ~ 2 x 0.5 x 330 kg x 0.43^2 + axle ~ 90; roll/yaw dominated by the wheels at +-0.75 m,
  ~ 2 x 330 x 0.75^2 + ...); frame and carbody scale those of the Manchester benchmark
  vehicle (Iwnicki 1998) by mass and length (a 16 m carbody).
- Wheelbase 2.3 m and bogie centre distance 10.0 m (typical of 16 m metro cars).
- Suspension element positions: primary at the axle boxes, +-1.0 m from the wheelset's
  centre along the axle, at axle height; secondary +-1.0 m from the bogie centre, at the
  frame's centre height.
- Heights of the centres of mass above the rail top: frame 0.60 m, carbody 1.50 m.
"""

from __future__ import annotations

import dataclasses

__all__ = ["VehicleParameters"]


@dataclasses.dataclass(frozen=True)
class VehicleParameters:
    """Masses, inertias, suspension and layout of the vehicle (ML95 defaults).

    Triples are (longitudinal x, lateral y, vertical z) for stiffness [N/m] and damping
    [N s/m], and (roll, pitch, yaw) = about (x, y, z) for inertias [kg m^2]. Stiffness and
    damping are per element: per axle box (primary, four per bogie) and per side
    (secondary, two per bogie)."""

    wheelset_mass_kg: float = 1109.0
    wheelset_inertia_kg_m2: tuple[float, float, float] = (650.0, 90.0, 650.0)
    frame_mass_kg: float = 1982.0
    frame_inertia_kg_m2: tuple[float, float, float] = (1000.0, 1200.0, 1800.0)
    carbody_mass_kg: float = 11160.0
    carbody_inertia_kg_m2: tuple[float, float, float] = (14000.0, 250000.0, 250000.0)
    wheelbase_m: float = 2.3
    bogie_distance_m: float = 10.0
    primary_stiffness_n_m: tuple[float, float, float] = (12.42e6, 2.06e6, 1.28e6)
    primary_damping_n_s_m: tuple[float, float, float] = (172.58e3, 70.29e3, 55.41e3)
    primary_half_spacing_m: float = 1.0
    secondary_stiffness_n_m: tuple[float, float, float] = (0.075e6, 0.75e6, 0.25e6)
    secondary_damping_n_s_m: tuple[float, float, float] = (26.038e3, 26.038e3, 68.538e3)
    secondary_half_spacing_m: float = 1.0
    frame_height_m: float = 0.60
    carbody_height_m: float = 1.50
