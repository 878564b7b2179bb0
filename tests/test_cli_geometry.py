"""`wheelrail geometry`: JSON and table output, plot, and clean errors."""

import json

import pytest

from wheelrail_jax.cli import main


# One worker runs the module: its fixture compiles the rigid geometry once (`--dist loadgroup`).
pytestmark = pytest.mark.xdist_group("cli-geometry")


@pytest.fixture(scope="module")
def output(tmp_path_factory):
    """One run of the issue's command (S1002 / UIC60 1:40, +-10 mm in 0.5 mm steps)."""
    import contextlib
    import io

    plot = tmp_path_factory.mktemp("plot") / "geometry.png"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["geometry", "--wheel", "s1002", "--rail", "uic60", "--rail-cant", "0.025",
                   "--shift-min", "-0.010", "--shift-max", "0.010", "--shift-step", "0.0005",
                   "--json", "--plot", str(plot)])
    assert rc == 0
    return json.loads(buf.getvalue()), plot


def test_json_records(output):
    data, _ = output
    rows = data["contacts"]
    assert len(rows) == 41 * 2 * 2
    keys = {"shift_m", "side", "zone", "in_contact", "wheel_u_m", "rail_u_m", "contact_angle_rad",
            "rolling_radius_m", "penetration_m"}
    assert all(keys <= row.keys() for row in rows)
    assert {row["side"] for row in rows} == {"left", "right"}
    assert {row["zone"] for row in rows} == {"tread", "flange"}
    # Every wheel touches at least one zone at every shift (zero load).
    for shift in {row["shift_m"] for row in rows}:
        for side in ("left", "right"):
            assert any(r["in_contact"] for r in rows if r["shift_m"] == shift and r["side"] == side)
    # Centred wheelset: tread contact at y_w = +3.25 mm, y_r = -7.29 mm, delta = 0.0243 rad
    # (contact-reference rigid_geometry, y_ws = 0), identical on both wheels.
    centre = [r for r in rows if abs(r["shift_m"]) < 1e-12 and r["zone"] == "tread"]
    for r in centre:
        assert r["in_contact"]
        assert abs(r["wheel_u_m"] - 3.2466e-3) < 0.05e-3
        assert abs(r["rail_u_m"] + 7.286e-3) < 0.05e-3
        assert abs(r["contact_angle_rad"] - 0.0243) < 1e-3
        assert abs(r["rolling_radius_m"] - 0.4599065) < 5e-6
    # 7 mm towards the right rail (shift -7 mm): right flange contact, y_r = -41.53 mm.
    flange = [r for r in rows if abs(r["shift_m"] + 0.007) < 1e-12 and r["side"] == "right" and r["zone"] == "flange"]
    assert flange[0]["in_contact"] and abs(flange[0]["rail_u_m"] + 41.53e-3) < 0.05e-3
    # Mirror symmetry of the left and right records.
    by_key = {(round(r["shift_m"], 6), r["side"], r["zone"]): r for r in rows}
    for (shift, side, zone), r in by_key.items():
        other = by_key[(round(-shift, 6) + 0.0, "right" if side == "left" else "left", zone)]
        assert abs(r["rail_u_m"] - other["rail_u_m"]) < 1e-9


def test_plot_written(output):
    _, plot = output
    assert plot.stat().st_size > 5000


def test_table_and_errors(capsys):
    rc = main(["geometry"])  # defaults: the same 41 shifts as above (compiled once)
    assert rc == 0
    text = capsys.readouterr().out
    assert "shift mm" in text and "tread" in text and "flange" in text
    for bad in (["--shift-step", "0"], ["--shift-min", "0.01", "--shift-max", "-0.01"],
                ["--shift-max", "10"], ["--nominal-radius", "460"], ["--wheel", "no_such_profile"],
                ["--gauge", "1435"]):
        assert main(["geometry", *bad]) == 2
        assert "error" in capsys.readouterr().err


def test_large_shifts_are_flagged(output, capsys):
    """Shifts of 20-45 mm stand the wheel on its flange tip (S1002/UIC60 1:40): every such
    contact carries a warning, and a positive penetration beside in_contact = false says why.
    41 shifts, as in the fixture, so the compiled search is reused."""
    rc = main(["geometry", "--rail-cant", "0.025", "--shift-min", "0.005", "--shift-max",
               "0.045", "--shift-step", "0.001", "--json"])
    assert rc == 0
    rows = json.loads(capsys.readouterr().out)["contacts"]
    left_flange = {round(r["shift_m"] * 1e3): r for r in rows
                   if r["side"] == "left" and r["zone"] == "flange"}
    for shift in range(20, 46):
        r = left_flange[shift]
        assert r["in_contact"]
        # on the tip's rounding (climbing) or past the tip: flagged either way
        assert any("flange tip" in w for w in r["warnings"]), (shift, r)
    for r in rows:
        if r["penetration_m"] > 0 and not r["in_contact"]:
            assert any("not counted as a contact" in w for w in r["warnings"]), r
    # The fixture's centred wheelset has plausible contacts only.
    data, _ = output
    centre = [r for r in data["contacts"] if abs(r["shift_m"]) < 1e-12]
    assert all(r["warnings"] == [] for r in centre)
