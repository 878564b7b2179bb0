"""Command-line options shared by the commands that build a wheelset on tangent track."""

from __future__ import annotations

import pathlib

# The values of the library's choice enums (`contact.Method`, `CreepLaw`, `KPScaling`,
# `KPQuadrature`), written out so that parsing and `--help` do not import JAX;
# tests/test_cli_static.py checks that they agree.
METHODS = ("hertz", "nonhertz")
CREEP_LAWS = ("polach", "kbtnh")
KP_SCALINGS = ("constant", "ellipticity")
KP_QUADRATURES = ("polar", "strips")


def add_wheelset_options(parser) -> None:
    """`--wheel`, `--rail`, `--rail-cant`, `--nominal-radius`, `--profile-distance`,
    `--gauge`, `--gauge-depth` (SI units)."""
    parser.add_argument("--wheel", default="s1002", help="wheel profile name or file (default s1002)")
    parser.add_argument("--rail", default="uic60", help="rail profile name or file (default uic60)")
    parser.add_argument("--rail-cant", type=float, default=None,
                        help="rail inclination [-], e.g. 0.025 for 1:40 (default: the rail's own, "
                             "1/40 UIC60, 1/20 UIC50; a file is taken as it is)")
    parser.add_argument("--nominal-radius", type=float, default=0.46, help="wheel radius r0 [m]")
    parser.add_argument("--profile-distance", type=float, default=1.5,
                        help="distance H between the wheels' profile origins [m]")
    parser.add_argument("--gauge", type=float, default=1.435, help="track gauge [m]")
    parser.add_argument("--gauge-depth", type=float, default=0.014,
                        help="depth of the gauge measuring point below the rail top [m]")


def check_profile_source(value, option: str) -> None:
    """A value that names a file (a path separator or an extension) must exist: report a
    missing file as missing, not as an unknown profile name."""
    text = str(value)
    path = pathlib.Path(text)
    if path.exists():
        if not path.is_file():
            raise ValueError(f"{option} {text}: is not a file")
        return
    if "/" in text or "\\" in text or path.suffix:
        raise ValueError(f"{option}: profile file not found: {text}")


def build_wheelset(args):
    """`(geometry, track)`: the split wheel on the parsed dimensions, on tangent track."""
    from ..geometry import WheelsetGeometry
    from ..profiles import rail_profile, split_tread_flange, wheel_profile
    from ..track import tangent_track

    check_profile_source(args.wheel, "--wheel")
    check_profile_source(args.rail, "--rail")
    geometry = WheelsetGeometry.build(
        split_tread_flange(wheel_profile(args.wheel)), nominal_radius=args.nominal_radius,
        profile_distance=args.profile_distance,
    )
    track = tangent_track(rail_profile(args.rail, args.rail_cant), gauge=args.gauge,
                          gauge_depth=args.gauge_depth)
    return geometry, track
