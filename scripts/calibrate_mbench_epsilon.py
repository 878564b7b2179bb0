"""KP scaling epsilon calibrated against CONTACT's exact normal solutions of the Manchester
benchmark (S1002 on UIC60 1:40, case A-2.2, left wheel, 10 kN per wheel).

    python scripts/calibrate_mbench_epsilon.py [--shared ../shared] [--cases 2 3 ...]
        [--ds 1e-4] [--dtheta-deg 5]

Data (`mbench_a22_left.ref_out`, parsed by `scripts/mbench_static.py`): per case the
approach (penetration) and the patch length and width of CONTACT's elements in contact;
single tread patches, cases 2-21 (case 1, y_ws = 0, has a second lobe the KP criterion
excludes; see tests/test_static.py). Extents under 1 mm (5 elements) are left out, as in
tests/test_static.py. Residuals: relative, (model - CONTACT) / CONTACT.

The constant KP scaling (the paper's eq. 32) is calibrated (`calibrate.calibrate_static`,
Levenberg-Marquardt, forward-mode derivatives through the load balance) and printed beside
the paper's 0.55 with the RMS relative residual per quantity. The ellipticity scaling
(`kp_scaling="ellipticity"`) has no epsilon (eps(y) follows from the gap), so it is
printed with its fit quality as it is.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

QUANTITIES = ("penetration_m", "patch_length_m", "patch_width_m")
REF_KEYS = {"penetration_m": "approach_mm", "patch_length_m": "length_mm",
            "patch_width_m": "width_mm"}
MIN_EXTENT_MM = 1.0


def benchmark_data(shared, cases):
    """`(StaticData, geometry, track, material)` of the left-wheel benchmark cases."""
    from mbench_static import parse_ref_out

    import wheelrail_jax  # noqa: F401
    from wheelrail_jax.calibrate import StaticData
    from wheelrail_jax.geometry import WheelsetGeometry
    from wheelrail_jax.materials import Material
    from wheelrail_jax.profiles import rail_profile, split_tread_flange, wheel_profile
    from wheelrail_jax.track import tangent_track

    shared = pathlib.Path(shared)
    refs = parse_ref_out(shared / "data" / "contact-examples" / "mbench_a22_left.ref_out")
    rows = []
    for case in cases:
        ref = refs[case - 1]
        for q in QUANTITIES:
            v = ref[REF_KEYS[q]]
            if q != "penetration_m" and v < MIN_EXTENT_MM:
                continue
            rows.append((-ref["y_ws_mm"] * 1e-3, -ref["yaw_rad"], 1e4, 0, q, v * 1e-3))
    data = StaticData(*(np.array([r[k] for r in rows]) for k in range(6)))
    prof = shared / "data" / "profiles"
    geometry = WheelsetGeometry.build(split_tread_flange(wheel_profile(prof / "MBench_S1002_v3.prw")),
                                      nominal_radius=0.46, profile_distance=1.5)
    track = tangent_track(rail_profile(prof / "MBench_UIC60_v3.prr"))
    g, nu = 82e9, 0.28
    return data, geometry, track, Material(2 * g * (1 + nu), nu, g)


def rms_by_quantity(data, model_values):
    rel = np.asarray(model_values) / data.value - 1.0
    return {q: float(np.sqrt(np.mean(rel[data.quantity == q] ** 2))) for q in QUANTITIES
            if np.any(data.quantity == q)}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--shared", default=str(pathlib.Path(__file__).resolve().parents[2] / "shared"))
    parser.add_argument("--cases", type=int, nargs="+", default=list(range(2, 22)))
    parser.add_argument("--ds", type=float, default=1e-4)
    parser.add_argument("--dtheta-deg", type=float, default=5.0)
    parser.add_argument("--start", type=float, default=0.55, help="start value of epsilon")
    args = parser.parse_args(argv)

    from wheelrail_jax.calibrate import calibrate_static, static_model_values
    from wheelrail_jax.contact import ContactModel

    data, geometry, track, material = benchmark_data(args.shared, args.cases)
    settings = dict(method="nonhertz", material=material, ds=args.ds,
                    dtheta=math.radians(args.dtheta_deg), tangential="polach")
    print(f"Manchester benchmark, left wheel, cases {args.cases[0]}-{args.cases[-1]}: "
          f"{data.value.size} CONTACT values ({', '.join(QUANTITIES)}), ds = {args.ds} m, "
          f"dtheta = {args.dtheta_deg} deg", flush=True)

    constant = ContactModel(kp_scaling="constant", **settings)
    t0 = time.perf_counter()
    result, fitted = calibrate_static(constant, geometry, track, data, {"epsilon": args.start},
                                      max_iterations=30, progress=False)
    wall = time.perf_counter() - t0
    paper = np.asarray(static_model_values(constant, geometry, track, data, {"epsilon": 0.55}))
    ellip = ContactModel(kp_scaling="ellipticity", **settings)
    ellip_values = np.asarray(static_model_values(ellip, geometry, track, data, {}))

    eps, se = result.params["epsilon"], result.std_error["epsilon"]
    print(f"\nconstant KP scaling: epsilon = {eps:.4f} +- {se:.4f} (Gauss-Newton standard error), "
          f"paper 0.55; {result.iterations} evaluations, converged: {result.converged} "
          f"({result.message}), {wall:.0f} s")
    print(f"\n{'model':>28} " + " ".join(f"{q:>16}" for q in QUANTITIES) + "   (RMS relative residual)")
    for label, values in ((f"constant, calibrated {eps:.3f}", fitted),
                          ("constant, paper 0.55", paper),
                          ("ellipticity (no epsilon)", ellip_values)):
        rms = rms_by_quantity(data, values)
        print(f"{label:>28} " + " ".join(f"{rms.get(q, math.nan):16.4f}" for q in QUANTITIES))


if __name__ == "__main__":
    main()
