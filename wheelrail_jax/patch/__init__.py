"""Contact patches: the Hertz ellipse (eq. 19-20), strips with the undeformed distance and
the Kik-Piotrowski patch (eq. 22-33), and the SDEC shape parameters (eq. 55)."""

from ._hertz import (
    HertzEllipse,
    elliptic_integrals,
    elliptic_k_and_s1,
    hertz_coefficients,
    hertz_ellipse,
    hertz_ellipse_from_penetration,
    hertz_stiffness,
)
from ._strips import (
    DEFAULT_NEWTON_ITERATIONS,
    LimitingStrips,
    limiting_strips,
    profile_to_patch_map,
    strip_grid,
    undeformed_distance,
)
from ._kp import (
    DEFAULT_EPSILON,
    MIN_WINDOW_STRIPS,
    SCALINGS,
    KPPatch,
    ellipticity_epsilon,
    interpolate_on_strips,
    kp_patch,
    kp_patch_from_profiles,
    rolling_radius_q,
    sqrt_linear_integral,
    strip_window_half_width,
    strip_windows,
)
from ._sdec import (
    SDECParameters,
    sdec_from_dimensions,
    sdec_parameters,
)

__all__ = [
    "HertzEllipse",
    "elliptic_integrals",
    "elliptic_k_and_s1",
    "hertz_coefficients",
    "hertz_ellipse",
    "hertz_ellipse_from_penetration",
    "hertz_stiffness",
    "DEFAULT_NEWTON_ITERATIONS",
    "LimitingStrips",
    "limiting_strips",
    "profile_to_patch_map",
    "strip_grid",
    "undeformed_distance",
    "DEFAULT_EPSILON",
    "MIN_WINDOW_STRIPS",
    "SCALINGS",
    "KPPatch",
    "ellipticity_epsilon",
    "interpolate_on_strips",
    "kp_patch",
    "kp_patch_from_profiles",
    "rolling_radius_q",
    "sqrt_linear_integral",
    "strip_window_half_width",
    "strip_windows",
    "SDECParameters",
    "sdec_from_dimensions",
    "sdec_parameters",
]
