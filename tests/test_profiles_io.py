"""Profile readers and writer, the name registry and the plotting helper.

Malformed files are written to temporary files; every case must raise `ProfileError`
naming the file (and the line where one applies).
"""

import math

import numpy as np
import pytest

from wheelrail_jax.profiles import (
    Profile,
    ProfileError,
    plot_profiles,
    rail_profile,
    read_profile,
    s1002,
    uic50,
    uic60,
    wheel_profile,
    write_profile_csv,
)

MM = 1e-3

_PRW_TEMPLATE = """! test profile
  header.begin
    version = 1
    type    = {type}   ! 0 rail, 1 wheel
  header.end
  spline.begin
    approx.smooth  = +0.0e+00
    file           = 'x.txt'
{options}
    units.len.f    = {units}
    units.ang.f    = +1.0e+00
    point.begin
{points}
    point.end
  spline.end
"""


def _circle_points_mm(n=41):
    """Points of an R300 crown, |y| <= 30 mm, z down (mm)."""
    y = np.linspace(-30.0, 30.0, n)
    return y, 300.0 - np.sqrt(300.0**2 - y**2)


def _write_prw(tmp_path, y, z, name="p.prr", type_=0, options="", units="+1.0e+03"):
    points = "\n".join(f"{a:.9E}\t{b:.9E}" for a, b in zip(y, z))
    path = tmp_path / name
    path.write_text(_PRW_TEMPLATE.format(type=type_, options=options, units=units, points=points))
    return path


def test_simpack_header_options_are_applied(tmp_path):
    y, z = _circle_points_mm()
    options = """    shift.y = +2.0
    shift.z = +1.0
    mirror.y = 1
    mirror.z = 0
    inversion = 1
    bound.y.min = +1.0
    bound.y.max = +0.0"""
    profile = read_profile(_write_prw(tmp_path, y, z, options=options))
    assert profile.kind == "rail" and profile.name == "p"
    y_read, z_read = profile.knots
    expected_y, expected_z = -(y + 2.0) * MM, (z + 1.0) * MM
    order = np.argsort(expected_y)
    np.testing.assert_allclose(y_read, expected_y[order], atol=1e-12)
    np.testing.assert_allclose(z_read, expected_z[order], atol=1e-12)


def test_simpack_rotation_clipping_and_metres(tmp_path):
    y, z = _circle_points_mm()
    angle = 0.01
    options = f"""    rotate = {angle!r}
    bound.y.min = -0.020
    bound.y.max = +0.020
    bound.z.min = -0.001
    bound.z.max = +0.005"""
    profile = read_profile(_write_prw(tmp_path, y * MM, z * MM, options=options,
                                      units="1.0"), kind="rail")
    y_read, z_read = profile.knots
    y_rot = y * math.cos(angle) - z * math.sin(angle)
    z_rot = y * math.sin(angle) + z * math.cos(angle)
    keep = (np.abs(y_rot) <= 20.0) & (z_rot >= -1.0) & (z_rot <= 5.0)
    np.testing.assert_allclose(y_read, y_rot[keep] * MM, atol=1e-12)
    np.testing.assert_allclose(z_read, z_rot[keep] * MM, atol=1e-12)


def test_kind_from_header_and_extension(tmp_path):
    y, z = _circle_points_mm()
    assert read_profile(_write_prw(tmp_path, y, z, name="w.prr", type_=1)).kind == "wheel"
    path = _write_prw(tmp_path, y, z, name="w.prr", type_=1)
    with pytest.raises(ProfileError, match="is a wheel profile .header type = 1"):
        read_profile(path, kind="rail")
    assert read_profile(path, kind="wheel").kind == "wheel"


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "case, text, line",
    [
        ("no points section", "header.begin\n type = 0\nheader.end\n", None),
        ("unterminated points", "spline.begin\npoint.begin\n1 2\n2 3\n", None),
        ("too few points", "point.begin\n0 0\n10 1\n20 2\npoint.end\n", None),
        ("unparsable", "point.begin\n0 0\n10 1\nten 2\n30 3\npoint.end\n", 4),
        ("nan", "point.begin\n0 0\n10 nan\n20 2\n30 3\npoint.end\n", 3),
        ("one column", "point.begin\n0 0\n10\n20 2\n30 3\npoint.end\n", 3),
        ("non-monotonic", "point.begin\n0 0\n10 1\n5 2\n30 3\n40 4\npoint.end\n", 4),
        ("bad type",
         "header.begin\n type = 3\nheader.end\npoint.begin\n0 0\n10 1\n20 2\n30 3\npoint.end\n", 2),
    ],
)
def test_malformed_simpack_files(tmp_path, case, text, line):
    path = _write(tmp_path, "bad.prr", text)
    with pytest.raises(ProfileError) as error:
        read_profile(path)
    message = str(error.value)
    assert str(path) in message, case
    if line is not None:
        assert f"{path}:{line}:" in message, (case, message)


def test_wrong_units_are_reported(tmp_path):
    y, z = _circle_points_mm()
    # Millimetre numbers declared as metres: a 60 m wide rail.
    with pytest.raises(ProfileError, match="millimetres"):
        read_profile(_write_prw(tmp_path, y, z, units="1.0"))
    # Metre numbers in a millimetre table: a 0.06 mm wide rail.
    table = _write(tmp_path, "m.csv", "\n".join(f"{a},{b}" for a, b in zip(y * MM, z * MM)))
    with pytest.raises(ProfileError, match="metres given") as error:
        read_profile(table, kind="rail")
    assert str(table) in str(error.value)
    assert read_profile(table, kind="rail", units="m").y_max == pytest.approx(0.030)
    with pytest.raises(ProfileError):
        read_profile(table, kind="rail", units="inch")


def _miniprof(rows, header=("MiniProf Rail", "XYPoints={n}", "ColumnDef=X,Y")):
    head = "\n".join(h.format(n=len(rows)) for h in header)
    return head + "\n\n" + "\n".join(rows) + "\n"


def test_miniprof_reader_with_mirroring(shared_dir, tmp_path):
    reference = read_profile(shared_dir / "data/profiles/MBench_UIC60_v3.prr")
    y, z = reference.knots
    # A MiniProf-style copy: lateral towards the track centre, vertical up (both mirrored).
    rows = [f"{-a / MM:.7f},{-b / MM:.7f}" for a, b in zip(y[::-1], z[::-1])]
    path = _write(tmp_path, "uic60.ban", _miniprof(rows))
    rail = read_profile(path, mirror_y=True, mirror_z=True)
    assert rail.kind == "rail"
    y_read, z_read = rail.knots
    np.testing.assert_allclose(y_read, y, atol=1e-9)
    np.testing.assert_allclose(z_read, z, atol=1e-9)
    assert read_profile(_write(tmp_path, "w.whl", _miniprof(rows))).kind == "wheel"


@pytest.mark.parametrize(
    "case, text, line",
    [
        ("no header", "1,2\n2,3\n3,4\n4,5\n", None),
        ("header after data", "XYPoints=4\n\n0,0\n10,1\nA=1\n20,2\n30,3\n", 5),
        ("no data", "XYPoints=4\nColumnDef=X,Y\n", None),
        ("count mismatch", "XYPoints=5\nColumnDef=X,Y\n\n0,0\n10,1\n20,2\n30,3\n", 1),
        ("wrong columns", "XYPoints=4\nColumnDef=Y,X\n\n0,0\n10,1\n20,2\n30,3\n", 2),
        ("three values", "XYPoints=4\n\n0,0\n10,1,5\n20,2\n30,3\n", 4),
        ("unparsable", "XYPoints=4\n\n0,0\n10,x\n20,2\n30,3\n", 4),
    ],
)
def test_malformed_miniprof_files(tmp_path, case, text, line):
    path = _write(tmp_path, "bad.ban", text)
    with pytest.raises(ProfileError) as error:
        read_profile(path)
    message = str(error.value)
    assert str(path) in message, case
    if line is not None:
        assert f"{path}:{line}:" in message, (case, message)


@pytest.mark.parametrize(
    "case, text, line",
    [
        ("empty", "# nothing\n", None),
        ("three columns", "y,z\n0,0,0\n10,1,1\n20,2,2\n30,3,3\n", 2),
        ("nan", "0,0\n10,1\n20,nan\n30,3\n", 3),
        ("non-monotonic", "0 0\n10 1\n10 2\n30 3\n", 3),
        ("too few", "0;0\n10;1\n20;2\n", None),
    ],
)
def test_malformed_tables(tmp_path, case, text, line):
    path = _write(tmp_path, "bad.csv", text)
    with pytest.raises(ProfileError) as error:
        read_profile(path, kind="wheel")
    message = str(error.value)
    assert str(path) in message, case
    if line is not None:
        assert f"{path}:{line}:" in message, (case, message)


def test_table_needs_kind_and_missing_file(tmp_path):
    path = _write(tmp_path, "ok.csv", "0,0\n10,1\n20,2\n30,3\n")
    with pytest.raises(ProfileError, match="kind"):
        read_profile(path)
    with pytest.raises(ProfileError, match="cannot read"):
        read_profile(tmp_path / "missing.csv", kind="rail")


def test_csv_round_trip(tmp_path):
    for profile in (s1002(), uic60()):
        path = tmp_path / f"{profile.name}.csv"
        write_profile_csv(profile, path)
        back = read_profile(path, kind=profile.kind)
        assert back.kind == profile.kind and back.name == profile.name
        y, z = profile.knots
        y_back, z_back = back.knots
        np.testing.assert_allclose(y_back, y, rtol=0, atol=1e-15)
        np.testing.assert_allclose(z_back, z, rtol=0, atol=1e-15)
        dense = np.linspace(profile.y_min, profile.y_max, 10_001)
        np.testing.assert_allclose(np.asarray(back.z(dense)), np.asarray(profile.z(dense)),
                                   atol=1e-13)
    write_profile_csv(uic60(), tmp_path / "m.csv", units="m")
    in_metres = read_profile(tmp_path / "m.csv", kind="rail", units="m")
    assert in_metres.y_min == pytest.approx(uic60().y_min)


def test_registry(shared_dir, tmp_path):
    assert wheel_profile("S1002") is s1002()
    assert rail_profile("uic60") is uic60(1 / 40)
    assert rail_profile("UIC50") is uic50(1 / 20)
    assert rail_profile("uic60", cant=1 / 20) is uic60(1 / 20)
    assert rail_profile("60E1", cant=0.0) is uic60(0.0)
    path = shared_dir / "data/profiles/MBench_UIC60_v3.prr"
    rail = rail_profile(str(path))
    assert isinstance(rail, Profile) and rail.kind == "rail"
    wheel = wheel_profile(shared_dir / "data/profiles/MBench_S1002_v3.prw")
    assert wheel.kind == "wheel"
    with pytest.raises(ProfileError, match="unknown wheel"):
        wheel_profile("s1003")
    with pytest.raises(ProfileError, match="unknown rail"):
        rail_profile(tmp_path / "none.prr")
    with pytest.raises(ValueError):
        rail_profile("uic60", cant=0.5)


def test_plot_profiles():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, ax = plt.subplots()
    assert plot_profiles(ax, s1002(), uic60()) is ax
    assert len(ax.lines) == 2 and ax.yaxis_inverted()
    assert [line.get_label() for line in ax.lines] == ["s1002", "uic60"]
    plt.close(figure)
