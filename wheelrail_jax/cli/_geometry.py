"""`wheelrail geometry`: rigid (zero-load) contact geometry over a range of lateral shifts."""

from __future__ import annotations

import sys

import numpy as np

from ._options import add_wheelset_options, build_wheelset
from ._output import check_output_path, dumps_strict

# A zone counts as touching at zero load when its penetration exceeds -1 um.
_TOUCH_TOLERANCE = 1e-6

HELP = """Rigid wheel-rail contact geometry of a wheelset on tangent track.

For every lateral shift the wheelset height and roll are solved so that both wheels just
touch their rails (zero load); the contact search (eq. 18) is run on the wheel's tread and
flange zones. The shift is the wheelset's lateral displacement along the track y axis,
positive to the LEFT (docs/conventions.md). wheel_u_m / rail_u_m are the lateral profile
coordinates of the contact points: positive towards the field side, flange and gauge face
at negative values, for both wheels. contact_angle_rad is positive when the contact normal
leans towards the track centre. in_contact means the zone touches (penetration > -1 um).
Each record's warnings list implausible states (contact point beyond the flange tip or off
a profile, a search that did not converge, a positive penetration not counted as contact,
with the reason); the table marks such rows with '!' and lists the warnings after it."""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "geometry",
        help="rigid contact geometry against lateral shift",
        description=HELP,
        formatter_class=__import__("argparse").RawDescriptionHelpFormatter,
    )
    add_wheelset_options(parser)
    parser.add_argument("--shift-min", type=float, default=-0.010, help="smallest shift [m]")
    parser.add_argument("--shift-max", type=float, default=0.010, help="largest shift [m]")
    parser.add_argument("--shift-step", type=float, default=0.0005, help="shift step [m]")
    parser.add_argument("--yaw", type=float, default=0.0, help="wheelset yaw angle [rad]")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--plot", metavar="FILE", default=None, help="draw profiles and contact points to FILE")
    parser.set_defaults(func=run)


def _shifts(lo: float, hi: float, step: float) -> np.ndarray:
    if not (np.isfinite(lo) and np.isfinite(hi) and np.isfinite(step)):
        raise ValueError("shift range must be finite")
    if step <= 0:
        raise ValueError(f"--shift-step must be positive, got {step}")
    if hi < lo:
        raise ValueError(f"--shift-max ({hi}) is below --shift-min ({lo})")
    if max(abs(lo), abs(hi)) >= 0.05:
        raise ValueError("shifts must be given in metres (|shift| < 0.05 m)")
    n = int(np.floor((hi - lo) / step + 1e-9)) + 1
    if n > 2001:
        raise ValueError(f"{n} shifts requested; at most 2001")
    return lo + step * np.arange(n)


def compute(args):
    """Build the model from the parsed arguments and solve; returns (geometry, track,
    result)."""
    from ..rigid import rigid_contact

    shifts = _shifts(args.shift_min, args.shift_max, args.shift_step)
    if not abs(args.yaw) <= 0.05:
        raise ValueError(f"--yaw must be a small angle in radians (|yaw| <= 0.05), got {args.yaw}")
    geometry, track = build_wheelset(args)
    return geometry, track, rigid_contact(geometry, track, shifts, args.yaw)


def _records(geometry, track, result):
    from ..diagnostics import contact_flags, flag_messages

    c = result.contacts
    flags = contact_flags(geometry, track, c)
    pen = np.asarray(c.penetration)
    on_profiles = np.stack(
        [np.asarray(zone.contains(c.wheel_y[..., z])) for z, zone in enumerate(geometry.wheel_zones)], axis=-1
    ) & np.asarray(track.rail.contains(c.rail_y))
    touching = np.asarray(c.converged) & on_profiles & (pen > -_TOUCH_TOLERANCE)
    rows = []
    for i, shift in enumerate(np.asarray(result.shift)):
        for k, side in enumerate(("left", "right")):
            for z, zone in enumerate(geometry.zone_names):
                rows.append(dict(
                    shift_m=float(shift),
                    side=side,
                    zone=zone,
                    in_contact=bool(touching[i, k, z]),
                    wheel_u_m=float(c.wheel_y[i, k, z]),
                    rail_u_m=float(c.rail_y[i, k, z]),
                    contact_angle_rad=float(c.contact_angle[i, k, z]),
                    rolling_radius_m=float(c.rolling_radius[i, k, z]),
                    penetration_m=float(pen[i, k, z]),
                    warnings=flag_messages(flags, (i, k, z), c, geometry),
                ))
    return rows


def _plot(path, geometry, track, result):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax_dr) = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True)
    rail = track.rail
    yr = np.linspace(rail.y_min, rail.y_max, 500)
    ax.plot(yr * 1e3, -np.asarray(rail.z(yr)) * 1e3, "k", label=f"rail {rail.name}")
    # Wheel drawn in rail profile coordinates at the centred wheelset's zero-load position.
    i0 = int(np.argmin(np.abs(np.asarray(result.shift))))
    offset = float(track.rail_offset) - 0.5 * float(geometry.profile_distance)
    lift = float(result.z[i0]) - float(geometry.nominal_radius)
    for z, zone in enumerate(geometry.wheel_zones):
        yw = np.linspace(zone.y_min, zone.y_max, 500)
        ax.plot((yw - offset) * 1e3, (lift - np.asarray(zone.z(yw))) * 1e3, label=f"wheel {geometry.zone_names[z]}")
    shift_mm = np.asarray(result.shift) * 1e3
    sc = ax.scatter(np.asarray(result.rail_y[:, 1]) * 1e3, -np.asarray(rail.z(result.rail_y[:, 1])) * 1e3,
                    c=shift_mm, cmap="viridis", s=18, zorder=3, label="rail contact (right)")
    ax.scatter((np.asarray(result.wheel_y[:, 1]) - offset) * 1e3,
               (lift - np.asarray(geometry.wheel_zones[0].z(result.wheel_y[:, 1]))) * 1e3,
               c=shift_mm, cmap="viridis", marker="x", s=18, zorder=3, label="wheel contact (right)")
    fig.colorbar(sc, ax=ax, label="shift [mm]")
    ax.set_xlabel("rail profile y [mm] (field side +)")
    ax.set_ylabel("height [mm]")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax_dr.plot(shift_mm, np.asarray(result.delta_r) * 1e3, ".-k")
    ax_dr.set_xlabel("shift [mm] (to the left +)")
    ax_dr.set_ylabel("delta r = r_left - r_right [mm]")
    ax_dr.grid(True, alpha=0.3)
    fig.savefig(path)
    plt.close(fig)


def run(args) -> int:
    check_output_path(args.plot, "--plot")
    geometry, track, result = compute(args)
    if not bool(np.all(np.asarray(result.converged))):
        bad = np.asarray(result.shift)[~np.asarray(result.converged)]
        print(f"wheelrail geometry: warning: no zero-load solution at shifts {bad.tolist()} m", file=sys.stderr)
    rows = _records(geometry, track, result)
    if args.plot:
        _plot(args.plot, geometry, track, result)
    if args.json:
        rigid = [
            dict(shift_m=float(s), z_m=float(z), roll_rad=float(r), delta_r_m=float(d), converged=bool(ok))
            for s, z, r, d, ok in zip(
                np.asarray(result.shift), np.asarray(result.z), np.asarray(result.roll),
                np.asarray(result.delta_r), np.asarray(result.converged),
            )
        ]
        print(dumps_strict({"contacts": rows, "wheelset": rigid}, indent=1))
        return 0
    header = (f"{'shift mm':>9} {'side':>5} {'zone':>6} {'contact':>7} {'wheel y mm':>10} "
              f"{'rail y mm':>10} {'angle deg':>9} {'radius mm':>10} {'penetr. um':>10}")
    print(header)
    for row in rows:
        print(f"{row['shift_m'] * 1e3:9.2f} {row['side']:>5} {row['zone']:>6} {'yes' if row['in_contact'] else 'no':>7} "
              f"{row['wheel_u_m'] * 1e3:10.3f} {row['rail_u_m'] * 1e3:10.3f} "
              f"{np.degrees(row['contact_angle_rad']):9.3f} {row['rolling_radius_m'] * 1e3:10.3f} "
              f"{row['penetration_m'] * 1e6:10.3f}{' !' if row['warnings'] else ''}")
    print(f"\n{'shift mm':>9} {'delta r mm':>10} {'roll mrad':>9}")
    for s, d, r in zip(np.asarray(result.shift), np.asarray(result.delta_r), np.asarray(result.roll)):
        print(f"{s * 1e3:9.2f} {d * 1e3:10.4f} {r * 1e3:9.4f}")
    flagged = [row for row in rows if row["warnings"]]
    if flagged:
        print("\nwarnings (rows marked !):")
        for row in flagged:
            for message in row["warnings"]:
                print(f"  shift {row['shift_m'] * 1e3:.2f} mm {row['side']} {row['zone']}: "
                      f"{message}")
    return 0
