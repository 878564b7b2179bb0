"""wheelrail-jax: differentiable Hertzian and non-Hertzian wheel-rail contact in JAX.

The package follows the pipeline of Magalhães et al. (2020), Fig. 1: profiles -> track ->
geometry/detection -> patch -> normal -> creepage -> tangential -> contact. Numerical
kernels live in the subpackages; this module re-exports the user API.

float64 is switched on at import: penetrations are micrometres. The names below load on
first use, so that importing the package (and `wheelrail --help`) does not import JAX.
`enable_compilation_cache()` switches on JAX's persistent compilation cache
(`wheelrail_jax.compilation`).
"""

import os as _os
import sys as _sys
from typing import TYPE_CHECKING

# float64 before the first JAX array: set now if JAX is loaded, else through the variable
# JAX reads when it is imported (importing JAX here would cost seconds for `wheelrail --help`).
if "jax" in _sys.modules:
    _sys.modules["jax"].config.update("jax_enable_x64", True)
else:
    _os.environ["JAX_ENABLE_X64"] = "1"

# The user API, imported from its module on first use (PEP 562). A new export is a name
# here and in `__all__`.
_EXPORTS = {
    "compilation": ("enable_compilation_cache",),
    "contact": ("ContactModel", "ContactResult", "CreepLaw", "DampingLaw", "KPQuadrature",
                "KPScaling", "Method", "StaticSolution", "WindowOverflow",
                "default_kbtnh_table", "evaluate_contacts", "static_contact", "wheelset_load"),
    "creepage": ("creepages",),
    "detection": ("ContactPoints", "find_contacts", "scan_gaps"),
    "geometry": ("WheelsetGeometry", "WheelsetState", "wheelset_rotation"),
    "materials": ("Material",),
    "normal": ("DampingState", "LankaraniNikravesh", "calibrated_damping_coefficient",
               "damping_coefficient", "damping_factor", "hertz_normal_force",
               "kp_damped_normal_force", "kp_normal_force", "kp_pressure",
               "lankarani_nikravesh_factor", "lankarani_nikravesh_force",
               "reference_velocity_rate", "update_reference_velocity"),
    "patch": ("HertzEllipse", "KPPatch", "SDECParameters", "hertz_coefficients",
              "hertz_ellipse", "hertz_ellipse_from_penetration", "hertz_stiffness", "kp_patch",
              "kp_patch_from_profiles", "sdec_parameters", "undeformed_distance"),
    "profiles": ("Profile", "ProfileError", "TreadFlangeSplit", "cant_profile", "gauge_point",
                 "plot_profiles", "rail_profile", "read_profile", "s1002",
                 "split_tread_flange", "tread_flange_split", "uic50", "uic60",
                 "wheel_profile", "write_profile_csv"),
    "multibody": ("MotionState", "VehicleModel", "VehicleParameters", "build_vehicle"),
    "rigid": ("RigidContact", "centred_height", "equivalent_conicity", "rigid_contact"),
    "simulate": ("Scenario", "SimulationResult", "load_scenario", "scenario_names"),
    "tables": ("KbtnhTable", "generate_table", "load_table", "save_table"),
    "tangential": ("Polach", "fastsim_ellipse", "fastsim_grid", "fastsim_strips",
                   "kalker_coefficients", "kalker_linear", "kbtnh_forces", "kbtnh_lookup",
                   "polach", "sdec_rho", "sdec_semi_axes", "sdec_shape"),
    "track": ("RailDatabase", "curved_track", "tangent_track"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}
# `simulate` is the subpackage and, called, runs a simulation (`simulate.simulate`).
_SUBPACKAGES = ("rolling", "tables", "simulate", "multibody")


def _load_all() -> None:
    """Import every module of the user API (what `import wheelrail_jax` did before the
    exports became lazy). Run before tracing code that imports library modules inside a
    jitted function: a module with JAX constants first imported under a trace leaks
    tracers. The first attribute access of the package calls it."""
    import importlib

    for module in _EXPORTS:
        importlib.import_module(f".{module}", __name__)
    for module in _SUBPACKAGES:
        importlib.import_module(f".{module}", __name__)


def __getattr__(name):
    import importlib

    # The compilation cache must be switchable before JAX and equinox are imported.
    if (name in _MODULE_OF and _MODULE_OF[name] != "compilation") or name in _SUBPACKAGES:
        _load_all()
    if name in _MODULE_OF:
        value = getattr(importlib.import_module(f".{_MODULE_OF[name]}", __name__), name)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(f".{name}", __name__)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names load lazily
    from . import rolling, tables  # noqa: F401
    from .compilation import enable_compilation_cache  # noqa: F401
    from .contact import (  # noqa: F401
        ContactModel, ContactResult, StaticSolution, default_kbtnh_table, evaluate_contacts,
        static_contact,
    )

__version__ = "0.1.0"

__all__ = [
    # profiles and track
    "Profile", "ProfileError", "TreadFlangeSplit", "cant_profile", "gauge_point",
    "plot_profiles", "rail_profile", "read_profile", "s1002", "split_tread_flange",
    "tread_flange_split", "uic50", "uic60", "wheel_profile", "write_profile_csv",
    "RailDatabase", "curved_track", "tangent_track",
    # geometry and contact search
    "WheelsetGeometry", "WheelsetState", "wheelset_rotation", "ContactPoints",
    "find_contacts", "scan_gaps", "RigidContact", "centred_height", "equivalent_conicity",
    "rigid_contact",
    # patches and normal contact
    "Material", "HertzEllipse", "hertz_coefficients", "hertz_ellipse",
    "hertz_ellipse_from_penetration", "hertz_stiffness", "KPPatch", "kp_patch",
    "kp_patch_from_profiles", "undeformed_distance", "SDECParameters", "sdec_parameters",
    "hertz_normal_force", "lankarani_nikravesh_force", "LankaraniNikravesh",
    "lankarani_nikravesh_factor", "damping_factor", "damping_coefficient",
    "calibrated_damping_coefficient", "DampingState", "update_reference_velocity",
    "reference_velocity_rate", "kp_normal_force", "kp_damped_normal_force", "kp_pressure",
    # creepages and tangential contact
    "creepages", "kalker_coefficients", "kalker_linear", "Polach", "polach",
    "fastsim_ellipse", "fastsim_grid", "fastsim_strips", "kbtnh_forces", "kbtnh_lookup",
    "sdec_rho", "sdec_semi_axes", "sdec_shape",
    "KbtnhTable", "generate_table", "load_table", "save_table",
    # pipeline
    "enable_compilation_cache", "ContactModel", "ContactResult", "Method", "CreepLaw",
    "KPQuadrature", "KPScaling", "DampingLaw", "StaticSolution", "WindowOverflow",
    "default_kbtnh_table",
    "evaluate_contacts", "static_contact", "wheelset_load",
    # dynamics
    "VehicleParameters", "VehicleModel", "MotionState", "build_vehicle", "Scenario",
    "SimulationResult", "load_scenario", "scenario_names", "simulate",
    # subpackages
    "rolling", "tables", "multibody",
    "__version__",
]
