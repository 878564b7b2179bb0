"""Flags for physically implausible contact states (issue 13): post-processing of concrete
results, for command-line output, reports and simulation logs.

A result can be numerically converged and still describe no real contact: a wheel shifted
20-45 mm puts the contact point beyond the flange tip, a prescribed height can press the
wheel 20 mm into the rail. `contact_flags` marks, per side and zone, the states no
wheel-rail contact has; `flag_messages` turns them into one line each.

Flags (bool arrays of the contact arrays' shape, `batch + (2, n_zones)`; only zones that
touch, `in_contact` or a penetration above -1 um, are flagged):

- `not_converged`: the contact search did not converge (`ContactPoints.converged`).
- `penetration_implausible`: penetration above `PENETRATION_LIMIT` (1 mm; wheel-rail
  contacts under service loads stay below about 0.2 mm, the paper's largest is 0.13 mm).
- `off_wheel_profile`, `off_rail_profile`: the contact point lies outside the profile's
  tabulated range `[y_min, y_max]` (the profile is extrapolated there).
- `flange_climbing`: the wheel contact point lies past the steepest point of the flange
  (its largest flange angle, 70 deg at y = -39.7 mm on S1002) towards the tip, by more than
  1 mm: the wheel stands on the rounded flange tip, which no equilibrium of a running
  wheelset has (Nadal's limit is reached at the steepest point; beyond it the wheel climbs
  onto the rail head and derails). Large lateral shifts (20-45 mm on S1002/UIC60) give it.
- `beyond_flange_tip`: the wheel contact point lies past the flange tip (the deepest wheel
  point) on the back of the flange.
- `truncated`: the non-Hertzian patch reached its window (`ContactResult.truncated`).
- `kbtnh_clipped`: a KBTNH input lay outside the table and was clipped.
- `penetration_without_contact`: a positive penetration with `in_contact` False; the
  message gives the reason (one of the flags above).
"""

from __future__ import annotations

import numpy as np

__all__ = ["FLAGS", "PENETRATION_LIMIT", "contact_flags", "flag_messages", "flange_steepest",
           "flange_tip"]

# Largest penetration [m] accepted as a plausible wheel-rail contact.
PENETRATION_LIMIT = 1e-3

FLAGS = ("not_converged", "penetration_implausible", "off_wheel_profile", "off_rail_profile",
         "flange_climbing", "beyond_flange_tip", "truncated", "kbtnh_clipped",
         "penetration_without_contact")

# Tolerances [m] past the flange tip, and past the steepest flange point, before a contact
# point is flagged.
_TIP_TOLERANCE = 1e-4
_CLIMB_TOLERANCE = 1e-3
# A zone within 1 um of touching counts (the rigid, zero-load contacts of `rigid_contact`).
_TOUCH_TOLERANCE = 1e-6


def flange_tip(geometry) -> float:
    """Lateral wheel-profile coordinate y [m] of the flange tip: the knot of largest z
    (deepest point, z downwards) over all wheel zones of a `WheelsetGeometry`."""
    best_y, best_z = 0.0, -np.inf
    for zone in geometry.wheel_zones:
        y, z = zone.knots
        i = int(np.argmax(z))
        if z[i] > best_z:
            best_y, best_z = float(y[i]), float(z[i])
    return best_y


def flange_steepest(geometry) -> float:
    """Lateral coordinate y [m] of the steepest wheel-profile point between the flange tip
    and the tread (largest |dz/dy| at the knots of the zone holding the tip)."""
    tip = flange_tip(geometry)
    best_y, best_slope = tip, -1.0
    for zone in geometry.wheel_zones:
        y, z = zone.knots
        if y.size < 3 or not (y[0] <= tip <= y[-1]):
            continue
        slope = np.abs(np.gradient(z, y))
        flank = y > tip
        if np.any(flank):
            i = np.flatnonzero(flank)[np.argmax(slope[flank])]
            if slope[i] > best_slope:
                best_y, best_slope = float(y[i]), float(slope[i])
    return best_y


def _array(value, shape, default=False):
    return np.broadcast_to(np.asarray(default if value is None else value), shape)


def contact_flags(geometry, track, contacts, result=None, *,
                  penetration_limit: float = PENETRATION_LIMIT) -> dict[str, np.ndarray]:
    """Flags of implausible states (module docstring) for concrete contact results.

    **Arguments:**

    - `geometry`: the `WheelsetGeometry`; `track`: the `RailDatabase` (its `rail` profile's
      range is used where it has one).
    - `contacts`: `ContactPoints` (arrays `batch + (2, n_zones)`).
    - `result`: the `ContactResult` (optional; gives `truncated`, `kbtnh_clipped`).
    - `penetration_limit` [m].

    **Returns:** dict flag name -> bool array of shape `batch + (2, n_zones)`.
    """
    pen = np.asarray(contacts.penetration, dtype=float)
    shape = pen.shape
    active = np.asarray(contacts.in_contact, dtype=bool)
    touching = active | (pen > -_TOUCH_TOLERANCE)
    wheel_y = np.asarray(contacts.wheel_y, dtype=float)
    off_wheel = np.zeros(shape, dtype=bool)
    for z, zone in enumerate(geometry.wheel_zones):
        yz = wheel_y[..., z]
        off_wheel[..., z] = (yz < zone.y_min) | (yz > zone.y_max)
    rail = getattr(track, "rail", None)
    rail_y = np.asarray(contacts.rail_y, dtype=float)
    off_rail = (np.zeros(shape, dtype=bool) if rail is None
                else (rail_y < rail.y_min) | (rail_y > rail.y_max))
    converged = _array(contacts.converged, shape, True).astype(bool)
    flags = {
        "not_converged": touching & ~converged,
        "penetration_implausible": touching & (pen > penetration_limit),
        "off_wheel_profile": touching & off_wheel,
        "off_rail_profile": touching & off_rail,
        "flange_climbing": touching & (wheel_y < flange_steepest(geometry) - _CLIMB_TOLERANCE)
        & (wheel_y >= flange_tip(geometry) - _TIP_TOLERANCE),
        "beyond_flange_tip": touching & (wheel_y < flange_tip(geometry) - _TIP_TOLERANCE),
        "truncated": touching & _array(getattr(result, "truncated", None), shape).astype(bool),
        "kbtnh_clipped": touching & _array(getattr(result, "kbtnh_clipped", None),
                                           shape).astype(bool),
    }
    flags["penetration_without_contact"] = (pen > 0.0) & ~active
    return flags


_TEXT = {
    "not_converged": "the contact search did not converge",
    "penetration_implausible": "penetration {pen:.3g} mm is above the plausible limit of "
                               "{limit:.3g} mm",
    "off_wheel_profile": "wheel contact point y = {wy:.2f} mm lies outside the wheel "
                         "profile's range",
    "off_rail_profile": "rail contact point y = {ry:.2f} mm lies outside the rail profile's "
                        "range",
    "flange_climbing": "wheel contact point y = {wy:.2f} mm lies past the steepest flange "
                       "point (y = {steep:.2f} mm), on the flange tip: the wheel climbs onto "
                       "the rail head (derailment)",
    "beyond_flange_tip": "wheel contact point y = {wy:.2f} mm lies beyond the flange tip "
                         "(y = {tip:.2f} mm)",
    "truncated": "the contact patch reached its window and was truncated (raise "
                 "--max-half-width)",
    "kbtnh_clipped": "a KBTNH input lay outside the table and was clipped",
}


def flag_messages(flags, index, contacts, geometry, *,
                  penetration_limit: float = PENETRATION_LIMIT) -> list[str]:
    """One message per raised flag at `index` (a tuple into the flag arrays, e.g.
    `(side, zone)` or `(case, side, zone)`)."""
    values = {
        "pen": float(np.asarray(contacts.penetration)[index]) * 1e3,
        "limit": penetration_limit * 1e3,
        "wy": float(np.asarray(contacts.wheel_y)[index]) * 1e3,
        "ry": float(np.asarray(contacts.rail_y)[index]) * 1e3,
        "tip": flange_tip(geometry) * 1e3,
        "steep": flange_steepest(geometry) * 1e3,
    }
    messages = [_TEXT[name].format(**values) for name in FLAGS[:-1] if flags[name][index]]
    if flags["penetration_without_contact"][index]:
        reason = "for the reasons above" if messages else "(the search rejected the point)"
        messages.append(f"positive penetration {values['pen']:.3g} mm but not counted as a "
                        f"contact {reason}")
    return messages
