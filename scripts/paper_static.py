"""The paper's static normal problem (§7.1.1, Fig. 10): S1002 on UIC50 at 1:20, centred
wheelset, loads of 5440, 10301 and 23985 N per wheel (wheelset, bogie, vehicle).

    python scripts/paper_static.py [--loads 5440 10301 23985]

The centred wheelset is symmetric (roll 0), so the height is found by secant iterations on
F^(2/3) (nearly linear in the penetration) with `static_contact(height=...)`, which compiles
once per model. Hertz: height solved for the load. Non-Hertzian: for each Delta s in
{0.1, 0.2, 0.3} mm the height is solved with Delta theta = 10 deg; at that height (same penetration) the force is
recomputed with Delta theta = 5 and 2.5 deg, as in the paper, and the spread of N over
Delta theta is printed; the ellipticity-scaled KP (`kp_scaling="ellipticity"`, an extension)
is added at Delta s = 0.1 mm. Printed per load: penetration, normal force, patch length and width,
SDEC a, b, psi, maximum pressure (right wheel tread; the centred wheelset is symmetric).
Parameters of the paper's Tab. 4: r0 = 0.430 m, H = 1.5 m, E = 208 GPa, nu = 0.3,
G = 80 GPa, eps = 0.55.

`paper_problem`, `case_model`, `paper_cases` and `quantities` are reused by
`scripts/reproduce_paper.py`.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import wheelrail_jax  # noqa: F401
from wheelrail_jax.contact import ContactModel, static_contact
from wheelrail_jax.geometry import WheelsetGeometry
from wheelrail_jax.profiles import rail_profile, split_tread_flange, wheel_profile
from wheelrail_jax.rigid import rigid_contact
from wheelrail_jax.track import tangent_track

PAPER_LOADS = (5440.0, 10301.0, 23985.0)
DS_VALUES = (1e-4, 2e-4, 3e-4)
DTHETA_DEG = (10.0, 5.0, 2.5)
# The contact reported: right wheel (side 1), tread (zone 0).
SIDE, ZONE = 1, 0


def paper_problem():
    """`(geometry, track)`: S1002 (tread and flange parts) with r0 = 0.43 m and H = 1.5 m
    on UIC50 at 1:20."""
    geometry = WheelsetGeometry.build(split_tread_flange(wheel_profile("s1002")),
                                      nominal_radius=0.43, profile_distance=1.5)
    return geometry, tangent_track(rail_profile("uic50", 1 / 20))


def case_model(kind, ds=None, dtheta_deg=None):
    """The `ContactModel` of a case: `kind` "hertz", "nonhertz" or "ellipticity" (the
    ellipticity-scaled KP), strip width `ds` [m] and `dtheta_deg` [deg] for the KP ones."""
    if kind == "hertz":
        return ContactModel(method="hertz")
    return ContactModel(method="nonhertz", ds=ds, dtheta=math.radians(dtheta_deg),
                        kp_scaling="ellipticity" if kind == "ellipticity" else "constant")


def solve_height(model, geometry, track, load, z_rigid, tol=1e-2):
    """Secant iterations on F^(2/3) - load^(2/3) for the wheelset height [m]."""

    def residual(z):
        sol = static_contact(model, geometry, track, height=z)
        return float(np.asarray(sol.vertical_force)[1]) ** (2 / 3) - load ** (2 / 3), sol

    z0, z1 = z_rigid - 1e-5, z_rigid - 3e-5
    f0, _ = residual(z0)
    f1, sol = residual(z1)
    for _ in range(12):
        z0, z1 = z1, z1 - f1 * (z1 - z0) / (f1 - f0)
        f0, (f1, sol) = f1, residual(z1)
        if abs(float(np.asarray(sol.vertical_force)[1]) - load) < tol:
            break
    return z1, sol


def paper_cases(load, geometry, track, ds_values=DS_VALUES, dthetas=DTHETA_DEG,
                ellipticity=True):
    """The paper's cases at one load per wheel [N], in order: Hertz (height solved); per
    Delta s [m] the first Delta theta [deg] with the height solved, then the others at that
    height (same penetration); the ellipticity-scaled KP at the first Delta s (optional).

    Yields dicts `kind` ("hertz", "nonhertz", "ellipticity"), `ds` [m], `dtheta_deg`
    (None for Hertz), `height_solved`, `model`, `height` [m], `solution`
    (`StaticSolution`)."""
    z_rigid = float(rigid_contact(geometry, track, 0.0).z)
    model = case_model("hertz")
    z, sol = solve_height(model, geometry, track, load, z_rigid)
    yield dict(kind="hertz", ds=None, dtheta_deg=None, height_solved=True, model=model,
               height=z, solution=sol)
    for ds in ds_values:
        for k, dth in enumerate(dthetas):
            model = case_model("nonhertz", ds, dth)
            if k == 0:
                z, sol = solve_height(model, geometry, track, load, z_rigid)
            else:
                sol = static_contact(model, geometry, track, height=z)
            yield dict(kind="nonhertz", ds=ds, dtheta_deg=dth, height_solved=k == 0,
                       model=model, height=z, solution=sol)
    if ellipticity:
        ds, dth = ds_values[0], dthetas[0]
        model = case_model("ellipticity", ds, dth)
        z, sol = solve_height(model, geometry, track, load, z_rigid)
        yield dict(kind="ellipticity", ds=ds, dtheta_deg=dth, height_solved=True,
                   model=model, height=z, solution=sol)


def quantities(sol, zone=ZONE, side=SIDE):
    """Penetration [m], normal force [N], patch length and width [m], SDEC a, b [m], psi,
    maximum pressure [Pa] and vertical force [N] of one contact of a `StaticSolution`."""
    r = sol.result
    f = lambda v: float(np.asarray(v)[side, zone])  # noqa: E731
    return dict(penetration_m=f(r.penetration), normal_force_N=f(r.normal_force),
                length_m=f(r.length), width_m=f(r.width), a_m=f(r.a), b_m=f(r.b),
                psi=f(r.psi), max_pressure_Pa=f(r.max_pressure),
                vertical_force_N=float(np.asarray(sol.vertical_force)[side]))


def row(label, sol, zone=ZONE, side=SIDE):
    q = quantities(sol, zone, side)
    return (f"{label:>22} {q['penetration_m'] * 1e6:8.2f} {q['normal_force_N']:8.1f} "
            f"{q['length_m'] * 1e3:6.2f} {q['width_m'] * 1e3:6.2f} {q['a_m'] * 1e3:6.2f} "
            f"{q['b_m'] * 1e3:6.2f} {q['psi']:6.3f} {q['max_pressure_Pa'] / 1e6:7.1f}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--loads", type=float, nargs="+", default=list(PAPER_LOADS))
    args = parser.parse_args(argv)
    geometry, track = paper_problem()
    print(f"{'method':>22} {'delta um':>8} {'N':>8} {'L mm':>6} {'W mm':>6} {'a mm':>6} "
          f"{'b mm':>6} {'psi':>6} {'pmax MPa':>7}")
    for load in args.loads:
        print(f"--- load {load:.0f} N per wheel")
        forces = []
        for case in paper_cases(load, geometry, track):
            sol, ds = case["solution"], case["ds"]
            if case["kind"] == "hertz":
                label = "hertz"
            elif case["kind"] == "ellipticity":
                label = f"KP-ellip ds={ds * 1e3:.1f} dth={case['dtheta_deg']:g}"
            elif case["height_solved"]:
                label = f"KP ds={ds * 1e3:.1f} dth={case['dtheta_deg']:g}"
            else:
                label = f"KP ds={ds * 1e3:.1f} dth={case['dtheta_deg']} (same z)"
            print(row(label, sol), flush=True)
            if case["kind"] != "nonhertz":
                continue
            forces.append(float(sol.result.normal_force[SIDE, ZONE]))
            if len(forces) == len(DTHETA_DEG):
                spread = (max(forces) - min(forces)) / forces[0]
                print(f"{'':>22} spread of N over dtheta 10/5/2.5 deg: {spread * 100:.3f} % "
                      f"({max(forces) - min(forces):.1f} N)", flush=True)
                forces = []


if __name__ == "__main__":
    main()
