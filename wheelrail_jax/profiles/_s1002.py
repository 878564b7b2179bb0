"""The S1002 wheel profile generated from its piecewise standard definition.

The definition (EN 13715 / UIC 510-2 as tabulated with coefficients credited to H. Netter,
DLR; `formulas.md` §1.1) gives the radial offset `F(S)` [mm] from the tape circle as a
function of the lateral coordinate `S` [mm], `S` positive towards the field side and `F`
positive radially outwards. In the `Profile` convention (`docs/conventions.md`) this is
directly `y = S`, `z = F` (radius `r0 + z`), converted to metres.

Eight sections, from the field side to the flange back:

| section | S range [mm] | shape |
|---|---|---|
| A | 32.15796 ... 60 | line, slope 1:15 |
| B | -26 ... 32.15796 | polynomial of degree 8 (tread) |
| C | -35 ... -26 | polynomial of degree 7 (throat) |
| D | -38.426669071 ... -35 | circle R13 (throat) |
| E | -39.764473993 ... -38.426669071 | line (flange flank, 70 deg) |
| F | -49.662510381 ... -39.764473993 | circle R20 |
| G | -62.764705882 ... -49.662510381 | circle R12 (flange tip, F = 28 at S = -55) |
| H | -70 ... -62.764705882 | circle R20.5 (flange back) |

The tangent of section H becomes vertical at the flange back, S = -70 mm, where z(y) has
an infinite slope; the generated profile therefore stops at `S = -69.65 mm` (slope 5.3),
which covers the CONTACT Manchester-benchmark file (first point at S = -69.6126 mm).
"""

from __future__ import annotations

import functools

import numpy as np

from ._profile import Profile, not_a_knot_spline

# Section breakpoints S [mm], field side first.
_BREAKS_MM = np.array(
    [60.0, 32.15796, -26.0, -35.0, -38.426669071, -39.764473993, -49.662510381,
     -62.764705882, -70.0]
)
# First point of the generated profile at the flange back [mm] (see the module docstring).
_S_MIN_MM = -69.65
_S_MAX_MM = 60.0

# Coefficients of formulas.md §1.1.
_AA, _BA = 1.364323640, 0.066666667
_B = (0.0, -3.358537058e-02, 1.565681624e-03, -2.810427944e-05, 5.844240864e-08,
      -1.562379023e-08, 5.309217349e-15, -5.957839843e-12, 2.646656573e-13)
_C = (-4.320221063e03, -1.038384026e03, -1.065501873e02, -6.051367875, -2.054332446e-01,
      -4.169739389e-03, -4.687195829e-05, -2.252755540e-07)
_AD, _BD, _CD = 16.446, 13.0, 26.210665
_AE, _BE = 93.576667419, 2.747477419
_AF, _BF, _CF = 8.834924130, 20.0, 58.558326413
_AG, _BG, _CG = 16.0, 12.0, 55.0
_AH, _BH, _CH = 9.519259302, 20.5, 49.5


def _circle(s, a, b, c, sign):
    return a + sign * np.sqrt(np.maximum(b**2 - (s + c) ** 2, 0.0))


def _sections_mm(s):
    return [
        _AA - _BA * s,
        np.polynomial.polynomial.polyval(s, _B),
        np.polynomial.polynomial.polyval(s, _C),
        _circle(s, _AD, _BD, _CD, -1.0),
        -_AE - _BE * s,
        _circle(s, _AF, _BF, _CF, 1.0),
        _circle(s, _AG, _BG, _CG, 1.0),
        _circle(s, _AH, _BH, _CH, 1.0),
    ]


def _s1002_mm(s):
    s = np.asarray(s, dtype=np.float64)
    sections = _sections_mm(s)
    conditions = [s >= b for b in _BREAKS_MM[1:-1]]
    return np.select(conditions, sections[:-1], default=sections[-1])


def s1002_height(y):
    """The analytic S1002 profile z(y) [m] (NumPy; `formulas.md` §1.1).

    **Arguments:**

    - `y`: lateral coordinate(s) [m], positive towards the field side, origin on the tape
      circle; valid on [-0.070, 0.060].

    **Returns** the radial offset `z` [m] from the tape circle (radius `r0 + z`), e.g.
    `z(0) = 0`, `z(-0.055) = 0.028` (flange tip), `z(0.060) = -0.00263568`.

    **Raises** `ValueError` for points outside [-70, 60] mm.
    """
    s = np.asarray(y, dtype=np.float64) * 1e3
    if np.any(s < _BREAKS_MM[-1] - 1e-9) or np.any(s > _BREAKS_MM[0] + 1e-9):
        raise ValueError("S1002 is defined for -0.070 <= y <= 0.060 m")
    return _s1002_mm(s) * 1e-3


def _spline_values(y, z, y_eval):
    # NumPy evaluation: eager JAX would recompile for every refinement round's sizes.
    return not_a_knot_spline(y, z)(y_eval)


def s1002_points(spacing: float = 2.5e-4, tolerance: float = 1e-7, max_rounds: int = 12):
    """Knots `(y, z)` [m] for a cubic spline that reproduces S1002 within `tolerance`.

    The knots include every section breakpoint, are at most `spacing` apart, and are
    refined (intervals halved) until the not-a-knot spline through them deviates from
    `s1002_height` by less than `tolerance` at 8 test points inside every interval. The
    curvature jumps at the breakpoints and the steep flange back need the refinement.

    **Arguments:**

    - `spacing`: largest knot spacing [m] (default 0.25 mm).
    - `tolerance`: largest spline error [m] at the test points (default 0.1 um).
    - `max_rounds`: refinement rounds before giving up.

    **Returns** `(y, z)`, 1-D NumPy arrays in ascending `y` from -69.65 to 60 mm.

    **Raises** `ValueError` for a non-positive `spacing` or `tolerance`, or when the
    refinement does not reach `tolerance`.
    """
    if not spacing > 0 or not tolerance > 0:
        raise ValueError("spacing and tolerance must be positive")
    breaks = np.concatenate([[_S_MIN_MM], _BREAKS_MM[-2:0:-1], [_S_MAX_MM]]) * 1e-3
    knots = [breaks[0]]
    for a, b in zip(breaks[:-1], breaks[1:]):
        n = max(int(np.ceil((b - a) / spacing)), 1)
        knots.extend(np.linspace(a, b, n + 1)[1:])
    y = np.asarray(knots)
    # The published coefficients leave value jumps of up to 0.12 um at the breakpoints
    # (formulas.md §1.1); a knot there takes the mean of the two adjacent sections.
    inner = _BREAKS_MM[1:-1]
    sides = np.array(_sections_mm(inner))
    index = np.arange(inner.size)
    break_z = 0.5e-3 * (sides[index, index] + sides[index + 1, index])
    frac = np.arange(1, 9) / 9.0
    for _ in range(max_rounds):
        z = s1002_height(y)
        at_break = np.isin(y, inner * 1e-3)
        z[at_break] = break_z[np.searchsorted(-inner * 1e-3, -y[at_break])]
        y_test = (y[:-1, None] + np.diff(y)[:, None] * frac).ravel()
        error = np.abs(_spline_values(y, z, y_test) - s1002_height(y_test))
        bad = np.any(error.reshape(-1, frac.size) > tolerance, axis=1)
        if not np.any(bad):
            return y, z
        midpoints = 0.5 * (y[:-1] + y[1:])[bad]
        y = np.sort(np.concatenate([y, midpoints]))
    raise ValueError(f"S1002 spline did not reach the tolerance {tolerance:g} m")


@functools.lru_cache(maxsize=8)
def s1002(spacing: float = 2.5e-4, tolerance: float = 1e-7) -> Profile:
    """The S1002 wheel profile as a `Profile` of kind `"wheel"` named `"s1002"`.

    Built from `s1002_points(spacing, tolerance)`; see there and the module docstring.
    Domain: y from -69.65 mm (flange back) to +60 mm (field side). The result is cached
    (profiles are immutable).
    """
    y, z = s1002_points(spacing, tolerance)
    return Profile.from_points(y, z, kind="wheel", name="s1002")
