"""Wheel and rail profiles (paper §3)."""

from ._io import read_profile, write_profile_csv
from ._library import cant_profile, plot_profiles, rail_profile, wheel_profile
from ._profile import (
    Profile,
    ProfileError,
    ProfileKind,
    bucket_rows,
    coefficient_rows,
    cubic_values,
    table_interval,
)
from ._rails import (
    UIC50_HEAD,
    UIC60_HEAD,
    RailHead,
    gauge_point,
    rail_head_points,
    uic50,
    uic60,
)
from ._s1002 import s1002, s1002_height, s1002_points
from ._split import TreadFlangeSplit, split_tread_flange, tread_flange_split

__all__ = [
    "Profile",
    "ProfileError",
    "ProfileKind",
    "RailHead",
    "TreadFlangeSplit",
    "UIC50_HEAD",
    "UIC60_HEAD",
    "cant_profile",
    "gauge_point",
    "plot_profiles",
    "rail_profile",
    "rail_head_points",
    "read_profile",
    "s1002",
    "s1002_height",
    "s1002_points",
    "split_tread_flange",
    "bucket_rows",
    "coefficient_rows",
    "cubic_values",
    "table_interval",
    "tread_flange_split",
    "uic50",
    "uic60",
    "wheel_profile",
    "write_profile_csv",
]
