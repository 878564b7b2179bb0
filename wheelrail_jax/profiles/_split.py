"""Split a wheel profile into the tread and flange profiles of paper §4.1 and §7 (Fig. 9a).

The contact search of eq. 18 needs surfaces on which the stationary point of the gap is a
unique minimum. The concave tread-flange transition (the throat) breaks this, so the paper
describes the wheel by two profiles, a tread and a flange, whose concave transition is
replaced by straight lines (curvature null there) and which are extended until they cross.

**Which sign is convex.** In the `Profile` convention (z downwards, wheel radius `r0 + z`)
the wheel material lies at `z < z(y)`; that region is convex where `z'' <= 0` (the flange
tip of S1002, R12, has `z'' = -1/12 mm`). A rail head (material at `z > z_r(y)`) is convex
where `z_r'' >= 0`. Near a contact the gap `g = z_r - z_w` has `g'' = z_r'' - z_w''`: the
stationary point is a unique local minimum when the wheel's concave curvature
`kappa_w = z_w'' / (1 + z_w'^2)^1.5` stays below the rail's convex curvature there.

**S1002** is convex (`z'' <= 0`) from the flange back to the end of the flank line (section
E, y = -38.43 mm), concave from there to y = +14.1 mm (R13 throat, then radii growing from
13 mm to infinity through sections C and B), convex again to +32.16 mm and straight
beyond. The tread that touches the rail in the Manchester benchmark spans y = -31 ... +23 mm
(`formulas.md` §8.2-8.4), mostly on that mildly concave part, which is non-conformal
against the rail's R80 and R13 arcs. A strictly convex tread (split at +14.1 mm) would
therefore change the tread where the wheel rolls. So:

Curvatures are averaged over a 0.5 mm window (the slope change across it), so that the
small z'' oscillations a C2 spline shows next to a curvature jump do not count.

- **Flange part**: the profile from its flange-back end up to `flange_end`, the start of
  the first window beyond the flange tip (maximum z) that is concave (averaged signed
  curvature above 0.5 1/m, radius under 2 m). For S1002 that is y = -38.92 mm, on the
  70 deg flank line half a window before the R13 throat (-38.43 mm); the continuation is
  the flank line itself, so the flange part equals S1002 up to -38.43 mm. Convex.
- **Tread part**: the profile from `tread_start` to its field-side end, continued towards
  the flange. `tread_start` is where the throat, starting at `flange_end`, becomes less
  concave than radius `conformal_radius` (default 13.5 mm, just above the R13 gauge
  corners of UIC60 and UIC50 and S1002's own R13 throat): every retained concave part of
  the tread is flatter than the rail corner it could meet. For S1002, y = -33.25 mm (in
  section C, radius 13.7 mm). `conformal_radius=inf` gives the strictly convex split
  (tread from +12.8 mm, where the concave radius passes 2 m; inflection at +14.08 mm).
- **Continuations**: each part's z'' falls linearly to zero over 1 mm beyond its junction
  (value, slope and z'' continuous, so the part's spline does not overshoot there), then
  a straight line (curvature null). Each runs `overlap` (default 2 mm) beyond the point
  where the two continuations cross, so the parts cross (Fig. 9a); for S1002 they cross at
  (-37.04, 8.18) mm, and the envelope `max(z_tread, z_flange)`, the wheel surface seen by
  the rail, lies up to 1.07 mm inside the real throat (never outside it). Contact points
  found on a continuation are not on the real wheel: compare with
  `TreadFlangeSplit.tread_start` / `flange_end`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._profile import Profile, ProfileError

# Curvature [1/m] above which the profile counts as concave: radius below 2 m.
_CONCAVE_TOL = 0.5
# The curvature is averaged over this window [m] (the slope change across it) so that the
# small z'' oscillations a cubic spline shows next to a curvature jump (e.g. at the ends
# of S1002's flank line) do not count as a change of sign.
_WINDOW = 5e-4
# Length [m] over which each extension's curvature falls linearly to zero: keeps z''
# continuous at the junction, so the part's spline does not overshoot there.
_RAMP = 1e-3
_SCAN_STEP = 1e-5
# Knot spacing [m] on the extensions, and near the junctions and on the ramps.
_LINE_SPACING = 2.5e-4
_FINE_SPACING = 2e-5


class TreadFlangeSplit(NamedTuple):
    """The two convex wheel profiles of paper §4.1 and where they were cut (all in m).

    - `tread`, `flange`: `Profile`s of kind `"wheel"`.
    - `tread_start`: the tread part equals the wheel for `y >= tread_start`.
    - `flange_end`: the flange part equals the wheel for `y <= flange_end`.
    - `crossing_y`, `crossing_z`: where the two tangent lines cross.
    """

    tread: Profile
    flange: Profile
    tread_start: float
    flange_end: float
    crossing_y: float
    crossing_z: float


def _extension(y, y0, z0, s0, k0, direction):
    """Continuation of a profile beyond `y0` (value `z0`, slope `s0`, z'' `k0`) towards
    `direction` (+1 or -1): z'' falls linearly to zero over `_RAMP`, then a straight line."""
    d = np.asarray(y, dtype=np.float64) - y0
    on_ramp = z0 + s0 * d + k0 * (0.5 * d**2 - direction * d**3 / (6.0 * _RAMP))
    end_z = z0 + direction * s0 * _RAMP + k0 * _RAMP**2 / 3.0
    end_slope = s0 + direction * k0 * _RAMP / 2.0
    on_line = end_z + end_slope * (d - direction * _RAMP)
    return np.where(direction * d <= _RAMP, on_ramp, on_line)


def _part(wheel: Profile, junction: float, direction: int, far_end: float, name: str):
    """The wheel on the side of `junction` opposite `direction`, joined to its extension
    from `junction` to `far_end`."""
    y_knots, _ = wheel.knots
    # Fine knots within _RAMP on both sides of the junction replace the wheel's own there
    # (nearly coincident knots would make the spline ring); the margin keeps a knot that
    # lies on the ramp's end to within round-off from doubling its last fine knot.
    margin = 0.5 * _FINE_SPACING
    keep = (y_knots - junction) * direction < -_RAMP - margin
    fine = _FINE_SPACING * np.arange(int(round(_RAMP / _FINE_SPACING)) + 1)
    y_kept = np.concatenate([y_knots[keep], junction - direction * fine[1:]])
    y_kept = y_kept[(y_kept >= wheel.y_min) & (y_kept <= wheel.y_max)]
    lo, hi = sorted((junction, far_end))
    n_line = max(int(math.ceil((hi - lo) / _LINE_SPACING)), 1)
    y_ext = np.linspace(lo, hi, n_line + 1)
    y_ext = np.concatenate([y_ext[np.abs(y_ext - junction) > _RAMP + margin],
                            junction + direction * fine])
    y_ext = y_ext[(y_ext >= lo) & (y_ext <= hi)]
    z0, s0, k0 = (float(wheel._numpy_eval(junction, nu)) for nu in (0, 1, 2))
    y = np.concatenate([y_kept, y_ext])
    z_ext = _extension(y_ext, junction, z0, s0, k0, direction)
    z = np.concatenate([wheel._numpy_eval(y_kept), z_ext])
    y, index = np.unique(y, return_index=True)
    return Profile.from_points(y, z[index], kind="wheel", name=name)


def _extension_of(wheel: Profile, y0: float, direction: int):
    z0, s0, k0 = (float(wheel._numpy_eval(y0, nu)) for nu in (0, 1, 2))
    return lambda y: _extension(y, y0, z0, s0, k0, direction)


def tread_flange_split(
    wheel: Profile,
    conformal_radius: float = 0.0135,
    overlap: float = 2e-3,
) -> TreadFlangeSplit:
    """Split `wheel` into tread and flange profiles (paper §4.1, Fig. 9a).

    See the module docstring for the construction and the choice of the split points.

    **Arguments:**

    - `wheel`: a wheel `Profile` (flange at negative `y`).
    - `conformal_radius`: [m] the tread keeps the throat only where it is less concave than
      this radius (default 13.5 mm); `math.inf` for a strictly convex tread.
    - `overlap`: [m] length by which each continuation runs beyond the crossing point.

    **Returns** a `TreadFlangeSplit` with parts named `"<name>-tread"`, `"<name>-flange"`.

    **Raises** `ProfileError` when `wheel` is not a wheel profile or has no concave
    transition beyond its flange tip, and `ValueError` for non-positive arguments.
    """
    if wheel.kind != "wheel":
        raise ProfileError(f"{wheel.name or 'profile'}: only a wheel profile can be split")
    if not conformal_radius > 0 or not overlap > 0:
        raise ValueError("conformal_radius and overlap must be positive")
    name = wheel.name or "wheel"
    half = 0.5 * _WINDOW
    y = np.arange(wheel.y_min + half, wheel.y_max - half, _SCAN_STEP)
    mean_d2z = (wheel._numpy_eval(y + half, 1) - wheel._numpy_eval(y - half, 1)) / _WINDOW
    kappa = mean_d2z / (1.0 + wheel._numpy_eval(y, 1) ** 2) ** 1.5
    tip = int(np.argmax(wheel._numpy_eval(y)))
    concave = np.flatnonzero(kappa[tip:] > _CONCAVE_TOL)
    if concave.size == 0:
        raise ProfileError(f"{name}: no concave tread-flange transition beyond the flange tip")
    i_flange = tip + int(concave[0])
    # The first concave window starts at y - half: convex up to there.
    flange_end = float(y[i_flange] - half)
    kappa_limit = max(1.0 / conformal_radius, _CONCAVE_TOL)
    throat = np.flatnonzero(kappa[i_flange:] >= kappa_limit)
    if throat.size == 0:
        raise ProfileError(f"{name}: no concave tread-flange transition beyond the flange tip")
    after = np.flatnonzero(kappa[i_flange + throat[0]:] < kappa_limit)
    if after.size == 0:
        raise ProfileError(f"{name}: the profile stays concave up to its field-side end")
    # The end of the first window less concave than the limit.
    tread_start = float(y[i_flange + int(throat[0]) + int(after[0])] + half)
    tread_ext = _extension_of(wheel, tread_start, -1)
    flange_ext = _extension_of(wheel, flange_end, +1)
    grid = np.linspace(flange_end, tread_start, 4001)
    gap = tread_ext(grid) - flange_ext(grid)
    sign_change = np.flatnonzero((gap[:-1] < 0) & (gap[1:] >= 0))
    if sign_change.size != 1:
        raise ProfileError(f"{name}: the tread and flange extensions do not cross once")
    lo, hi = grid[sign_change[0]], grid[sign_change[0] + 1]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if tread_ext(mid) < flange_ext(mid) else (lo, mid)
    crossing_y = 0.5 * (lo + hi)
    crossing_z = float(flange_ext(crossing_y))
    tread = _part(wheel, tread_start, -1, crossing_y - overlap, f"{name}-tread")
    flange = _part(wheel, flange_end, +1, crossing_y + overlap, f"{name}-flange")
    return TreadFlangeSplit(tread, flange, tread_start, flange_end, crossing_y, crossing_z)


def split_tread_flange(
    wheel: Profile,
    conformal_radius: float = 0.0135,
    overlap: float = 2e-3,
) -> tuple[Profile, Profile]:
    """`(tread, flange)` profiles of `wheel`; see `tread_flange_split` for the arguments."""
    parts = tread_flange_split(wheel, conformal_radius, overlap)
    return parts.tread, parts.flange
