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
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import wheelrail_jax  # noqa: F401
from wheelrail_jax.contact import ContactModel, static_contact
from wheelrail_jax.geometry import WheelsetGeometry
from wheelrail_jax.profiles._library import rail_profile, wheel_profile
from wheelrail_jax.profiles._split import split_tread_flange
from wheelrail_jax.rigid import rigid_contact
from wheelrail_jax.track import tangent_track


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


def row(label, sol, zone=0, side=1):
    r = sol.result
    f = lambda v: float(np.asarray(v)[side, zone])  # noqa: E731
    return (f"{label:>22} {f(r.penetration) * 1e6:8.2f} {f(r.normal_force):8.1f} "
            f"{f(r.length) * 1e3:6.2f} {f(r.width) * 1e3:6.2f} {f(r.a) * 1e3:6.2f} "
            f"{f(r.b) * 1e3:6.2f} {f(r.psi):6.3f} {f(r.max_pressure) / 1e6:7.1f}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--loads", type=float, nargs="+", default=[5440.0, 10301.0, 23985.0])
    args = parser.parse_args(argv)
    geometry = WheelsetGeometry.build(split_tread_flange(wheel_profile("s1002")),
                                      nominal_radius=0.43, profile_distance=1.5)
    track = tangent_track(rail_profile("uic50", 1 / 20))
    print(f"{'method':>22} {'delta um':>8} {'N':>8} {'L mm':>6} {'W mm':>6} {'a mm':>6} "
          f"{'b mm':>6} {'psi':>6} {'pmax MPa':>7}")
    z_rigid = float(rigid_contact(geometry, track, 0.0).z)
    for load in args.loads:
        print(f"--- load {load:.0f} N per wheel")
        _, sol = solve_height(ContactModel(method="hertz"), geometry, track, load, z_rigid)
        print(row("hertz", sol))
        for ds in (1e-4, 2e-4, 3e-4):
            model = ContactModel(method="nonhertz", ds=ds, dtheta=math.radians(10.0))
            z, sol = solve_height(model, geometry, track, load, z_rigid)
            print(row(f"KP ds={ds * 1e3:.1f} dth=10", sol))
            forces = [float(sol.result.normal_force[1, 0])]
            for dth in (5.0, 2.5):
                m = ContactModel(method="nonhertz", ds=ds, dtheta=math.radians(dth))
                s2 = static_contact(m, geometry, track, height=z)
                print(row(f"KP ds={ds * 1e3:.1f} dth={dth} (same z)", s2))
                forces.append(float(s2.result.normal_force[1, 0]))
            spread = (max(forces) - min(forces)) / forces[0]
            print(f"{'':>22} spread of N over dtheta 10/5/2.5 deg: {spread * 100:.3f} % "
                  f"({max(forces) - min(forces):.1f} N)", flush=True)
        model = ContactModel(method="nonhertz", kp_scaling="ellipticity", ds=1e-4,
                             dtheta=math.radians(10.0))
        print(row("KP-ellip ds=0.1 dth=10", solve_height(model, geometry, track, load, z_rigid)[1]),
              flush=True)


if __name__ == "__main__":
    main()
