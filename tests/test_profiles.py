"""S1002, its tread/flange split, the arc-built rails, and JAX transforms of profiles.

References: the S1002 piecewise definition and its published checks (formulas.md §1.1),
CONTACT's Manchester-benchmark files (formulas.md §1.2, §2.2), closed-form arc radii,
finite differences.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from wheelrail_jax.profiles import (
    Profile,
    ProfileError,
    cant_profile,
    gauge_point,
    read_profile,
    s1002,
    s1002_height,
    s1002_points,
    split_tread_flange,
    tread_flange_split,
    uic50,
    uic60,
)
from wheelrail_jax.profiles._s1002 import _BREAKS_MM

MM = 1e-3
UM = 1e-6


def _raw_points(path):
    """Columns between point.begin and point.end, parsed independently of the reader."""
    rows, inside = [], False
    for line in path.read_text().splitlines():
        text = line.split("!", 1)[0].strip()
        if text == "point.begin":
            inside = True
        elif text == "point.end":
            inside = False
        elif inside and text:
            rows.append([float(v) for v in text.split()[:2]])
    return np.array(rows) * MM


# --- S1002 -------------------------------------------------------------------------------


def test_s1002_definition_reference_values():
    # formulas.md §1.1: F(0) = 0, F(60) = -2.63568, flange tip F = 28 at S = -55,
    # flange back F(-70) = AH = 9.519259302 mm.
    z = s1002_height(np.array([0.0, 60.0, -55.0, -70.0]) * MM)
    np.testing.assert_allclose(z / MM, [0.0, -2.63568, 28.0, 9.519259302], atol=1e-5)
    # Published continuity: |jump| < 1.2e-4 mm at every breakpoint.
    for s in _BREAKS_MM[1:-1]:
        left, right = s1002_height(np.array([s - 1e-9, s + 1e-9]) * MM)
        assert abs(left - right) < 1.3e-4 * MM
    with pytest.raises(ValueError):
        s1002_height(0.061)


def test_s1002_spline_matches_definition_within_1um():
    wheel = s1002()
    assert wheel.kind == "wheel" and wheel.name == "s1002"
    dense = np.linspace(wheel.y_min, wheel.y_max, 400_001)
    offsets = np.array([-1e-5, -1e-7, -1e-9, 0, 1e-9, 1e-7, 1e-5])
    near = (_BREAKS_MM[1:-1, None] * MM + offsets).ravel()
    y = np.concatenate([dense, near])
    error = np.abs(np.asarray(wheel.z(jnp.asarray(y))) - s1002_height(y))
    print(f"S1002 spline vs definition: max {error.max() / UM:.3f} um")
    assert error.max() < 1 * UM


def test_s1002_slopes_and_curvatures_match_the_sections():
    wheel = s1002()
    # Flank line E: slope -2.747477419 (70.0 deg).
    assert float(wheel.dz(-0.039)) == pytest.approx(-2.747477419, rel=1e-5)
    # Circle centres: flange tip R12 (G), flange root R20 (F), throat R13 (D).
    for y, radius in ((-0.055, -0.012), (-0.045, -0.020), (-0.0365, 0.013)):
        assert 1.0 / float(wheel.signed_curvature(y)) == pytest.approx(radius, rel=1e-3)
    assert float(wheel.d2z(0.045)) == pytest.approx(0.0, abs=1e-3)  # 1:15 line A


def test_s1002_points_validation():
    with pytest.raises(ValueError):
        s1002_points(spacing=0.0)
    y, z = s1002_points()
    assert np.all(np.diff(y) > 0) and y[0] == pytest.approx(-0.06965) and y[-1] == 0.060


def test_s1002_matches_contact_benchmark_file_within_1um(shared_dir):
    path = shared_dir / "data/profiles/MBench_S1002_v3.prw"
    raw = _raw_points(path)
    # Documented processing: mirror.y = 1, inversion = 1 -> y = -y_file, z = z_file.
    y, z = -raw[:, 0], raw[:, 1]
    spline_error = np.abs(np.asarray(s1002().z(jnp.asarray(y))) - z)
    definition_error = np.abs(s1002_height(y) - z)
    print(f"S1002 spline vs MBench file: max {spline_error.max() / UM:.4f} um; "
          f"definition vs file {definition_error.max() / UM:.4f} um")
    assert spline_error.max() < 1 * UM
    # The reader applies the same header options.
    read = read_profile(path)
    y_read, z_read = read.knots
    assert read.kind == "wheel"
    assert np.abs(np.asarray(s1002().z(jnp.asarray(y_read))) - z_read).max() < 1 * UM


# --- tread / flange split ----------------------------------------------------------------


@pytest.fixture(scope="module")
def split():
    return tread_flange_split(s1002())


def test_split_names_and_points(split):
    assert (split.tread.name, split.flange.name) == ("s1002-tread", "s1002-flange")
    assert split.tread.kind == split.flange.kind == "wheel"
    # Flange part ends on the flank line E, before the R13 throat (-38.4267 mm).
    assert -39.764e-3 < split.flange_end < -38.4267e-3
    # Tread starts where the throat is flatter than R13.5: inside section C (-35 ... -26),
    # flangeward of the benchmark's extreme tread contacts (S = -31.1 mm in CONTACT's
    # mbench_a22_right case 13, -31.3 mm rigid; formulas.md §8.2, §8.4).
    assert -35e-3 < split.tread_start < -31.5e-3
    assert split.flange_end < split.crossing_y < split.tread_start
    print(f"split: flange_end {split.flange_end / MM:.3f} mm, tread_start "
          f"{split.tread_start / MM:.3f} mm, crossing ({split.crossing_y / MM:.3f}, "
          f"{split.crossing_z / MM:.3f}) mm")


def test_split_parts_coincide_with_s1002_away_from_transition(split):
    tread_y = np.linspace(split.tread_start, split.tread.y_max, 100_001)
    # The flange part's extension is the flank line itself, up to the throat.
    flange_y = np.linspace(split.flange.y_min, -38.4267e-3, 100_001)
    tread_error = np.abs(np.asarray(split.tread.z(jnp.asarray(tread_y))) - s1002_height(tread_y))
    flange_z = np.asarray(split.flange.z(jnp.asarray(flange_y)))
    flange_error = np.abs(flange_z - s1002_height(flange_y))
    print(f"tread part vs S1002 {tread_error.max() / UM:.3f} um, flange part "
          f"{flange_error.max() / UM:.3f} um")
    assert tread_error.max() < 1 * UM and flange_error.max() < 1 * UM


def test_split_parts_have_no_near_duplicate_knots(split):
    # A knot doubled to within round-off (once 1.4e-14 m apart at the tread's ramp end)
    # gives an interval with c3 ~ 1e13 and makes the spline ring around it; the finest
    # intended spacing is the ramps' 20 um.
    for part in (split.tread, split.flange):
        spacing = np.diff(part.knot_positions())
        assert spacing.min() > 10 * UM, part.name
        assert np.abs(np.asarray(part.rows)[:, 1]).max() < 1e8, part.name


def test_split_parts_are_convex_in_the_contact_sense(split):
    # z down, wheel material at z < z(y): convex where z'' <= 0.
    y = np.linspace(split.flange.y_min, split.flange.y_max, 200_001)
    kappa = np.asarray(split.flange.signed_curvature(jnp.asarray(y)))
    # Pointwise: only the spline's ringing next to S1002's curvature jumps is positive.
    print(f"flange part: max signed curvature {kappa.max():.2f} 1/m")
    assert kappa.max() < 5.0
    # Averaged over 0.5 mm (the slope change across the window) it is convex throughout.
    window = 0.5 * MM
    start = y[y < y[-1] - window]
    slope = np.asarray(split.flange.dz(jnp.asarray(start + 0.5 * window)))
    mean_d2z = (np.asarray(split.flange.dz(jnp.asarray(start + window)))
                - np.asarray(split.flange.dz(jnp.asarray(start)))) / window
    mean_kappa = mean_d2z / (1 + slope**2) ** 1.5
    print(f"flange part: max window-averaged curvature {mean_kappa.max():.3f} 1/m at "
          f"{start[np.argmax(mean_kappa)] / MM:.3f} mm")
    assert mean_kappa.max() < 0.5
    # Tread part: every concave part is flatter than the R13 rail corners (13.5 mm limit).
    y = np.linspace(split.tread.y_min, split.tread.y_max, 200_001)
    kappa = np.asarray(split.tread.signed_curvature(jnp.asarray(y)))
    assert kappa.max() <= 1.0 / 0.0135
    field = y > 15e-3
    assert kappa[field].max() < 1.0  # convex (or straight, up to spline ringing) beyond 15 mm
    # The extensions have null curvature beyond their 1 mm ramps.
    line = y < split.tread_start - 1.5e-3
    print(f"tread extension: max |curvature| {np.abs(kappa[line]).max():.2e} 1/m")
    assert np.abs(kappa[line]).max() < 0.05


def test_split_parts_cross_once_and_stay_inside_the_wheel(split):
    lo = max(split.tread.y_min, split.flange.y_min)
    hi = min(split.tread.y_max, split.flange.y_max)
    y = np.linspace(lo, hi, 20_001)
    gap = np.asarray(split.tread.z(jnp.asarray(y)) - split.flange.z(jnp.asarray(y)))
    side = np.sign(gap[gap != 0.0])  # a sample may fall exactly on the crossing
    assert np.count_nonzero(np.diff(side) != 0) == 1
    assert gap[0] < 0 < gap[-1]
    crossing = y[np.flatnonzero(gap >= 0.0)[0]]
    assert crossing == pytest.approx(split.crossing_y, abs=1e-5)
    # The envelope never lies outside the real wheel (no spurious contact in the throat).
    y = np.linspace(split.flange_end, split.tread_start, 5001)
    envelope = np.maximum(np.asarray(split.tread.z(jnp.asarray(y))),
                          np.asarray(split.flange.z(jnp.asarray(y))))
    deviation = s1002_height(y) - envelope
    print(f"throat: envelope below S1002 by at most {deviation.max() / MM:.3f} mm")
    assert deviation.min() > -1 * UM and deviation.max() < 1.2 * MM


def test_strictly_convex_split_starts_at_the_tread_inflection():
    # Independent reference: the zero of F'' of section B (polynomial), near S = +14 mm.
    from wheelrail_jax.profiles._s1002 import _B

    d2 = np.polynomial.polynomial.polyder(np.array(_B), 2)
    roots = np.polynomial.polynomial.polyroots(d2)
    inflection = min(r.real for r in roots if abs(r.imag) < 1e-9 and 0 < r.real < 32) * MM
    parts = tread_flange_split(s1002(), conformal_radius=math.inf)
    # The tread starts where the throat's concave radius exceeds 2 m, just before it.
    assert inflection - 2 * MM < parts.tread_start < inflection
    assert float(parts.tread.signed_curvature(parts.tread_start)) < 0.5
    y = np.linspace(parts.tread.y_min, parts.tread.y_max, 100_001)
    assert np.asarray(parts.tread.signed_curvature(jnp.asarray(y))).max() < 1.0


def test_split_rejects_rails_and_bad_arguments():
    with pytest.raises(ProfileError):
        split_tread_flange(uic60())
    with pytest.raises(ValueError):
        split_tread_flange(s1002(), overlap=0.0)


# --- rails -------------------------------------------------------------------------------


def _normal_distances(profile, points):
    """Distance of each point to a dense polyline of the profile; NaN where the nearest
    polyline point is an end point (outside the common range)."""
    y = np.linspace(profile.y_min, profile.y_max, 200_001)
    z = np.asarray(profile.z(jnp.asarray(y)))
    result = np.full(len(points), np.nan)
    for k, (py, pz) in enumerate(points):
        window = np.flatnonzero(np.abs(y - py) < 2 * MM)
        if window.size == 0:
            continue
        d = np.hypot(y[window] - py, z[window] - pz)
        i = window[int(np.argmin(d))]
        if 0 < i < y.size - 1:
            # Refine on the segment pair around the nearest sample.
            a, b = np.array([y[i - 1], z[i - 1]]), np.array([y[i + 1], z[i + 1]])
            t = np.clip(np.dot([py, pz] - a, b - a) / np.dot(b - a, b - a), 0, 1)
            result[k] = np.hypot(*(a + t * (b - a) - [py, pz]))
    return result


def test_uic60_matches_contact_benchmark_file_within_10um(shared_dir):
    points = _raw_points(shared_dir / "data/profiles/MBench_UIC60_v3.prr")
    rail = uic60(1 / 40)
    assert rail.kind == "rail" and rail.name == "uic60"
    distance = _normal_distances(rail, points)
    common = np.isfinite(distance)
    print(f"UIC60 1:40 vs MBench file: max normal distance {np.nanmax(distance) / UM:.2f} um "
          f"over {common.sum()} of {len(points)} points")
    assert common.sum() > 0.75 * len(points)
    assert np.nanmax(distance) < 10 * UM


def test_gauge_point_matches_contact(shared_dir):
    # CONTACT / formulas.md §1.2: the MBench UIC60 point at z = 14 mm lies at y = -43.031 mm.
    from_file = gauge_point(read_profile(shared_dir / "data/profiles/MBench_UIC60_v3.prr"))
    # (-43.031 is a linear interpolation between the file's points, rounded to 1 um.)
    assert from_file == pytest.approx(-43.031 * MM, abs=3 * UM)
    built = gauge_point(uic60(1 / 40))
    print(f"gauge point: file {from_file / MM:.4f} mm, arc-built {built / MM:.4f} mm")
    assert built == pytest.approx(-43.031 * MM, abs=10 * UM)
    with pytest.raises(ProfileError):
        gauge_point(uic60(), depth=0.05)
    with pytest.raises(ProfileError):
        gauge_point(s1002())


def test_upright_uic60_arcs():
    rail = uic60(0.0)
    assert float(rail.z(0.0)) == pytest.approx(0.0, abs=1e-12)
    y = np.linspace(-30e-3, 30e-3, 601)
    np.testing.assert_allclose(np.asarray(rail.z(jnp.asarray(y))),
                               np.asarray(rail.z(jnp.asarray(-y))), atol=1e-9)
    # Radii of the crown (|y| < 10.5 mm), the side arcs, the corners.
    for y0, radius in ((0.0, 0.300), (5e-3, 0.300), (-18e-3, 0.080), (20e-3, 0.080),
                       (-31e-3, 0.013), (33e-3, 0.013)):
        assert 1.0 / float(rail.signed_curvature(y0)) == pytest.approx(radius, rel=2e-3)
    # Head width at 14 mm below the crown lies on the R13 arc, centre (23.016, 14.909) mm
    # (formulas.md §2.2, rounded to 1 um).
    width = 2 * (23.016e-3 + math.sqrt(13e-3**2 - (14.909e-3 - 14e-3) ** 2))
    assert -2 * gauge_point(rail) == pytest.approx(width, abs=5 * UM)


def test_canted_rails():
    for cant in (1 / 40, 1 / 20):
        rail = uic60(cant)
        assert float(rail.z(0.0)) == pytest.approx(0.0, abs=1e-10)
        assert float(rail.dz(0.0)) == pytest.approx(0.0, abs=1e-6)  # origin at the top
        if cant == 1 / 40:
            # Two code paths agree: rotating the upright knots versus building canted arcs.
            rotated = cant_profile(uic60(0.0), cant)
            y = np.linspace(max(rail.y_min, rotated.y_min) + 0.2 * MM,
                            min(rail.y_max, rotated.y_max) - 0.2 * MM, 5001)
            difference = np.asarray(rail.z(jnp.asarray(y)) - rotated.z(jnp.asarray(y)))
            assert np.abs(difference).max() < 1 * UM
        # The upright crown point lies, canted, at y = -R sin(t), z = R (1 - cos t) from the
        # new top (closed form for a top on the R300 crown; formulas.md §2.2: 7.5 mm at 1:40).
        if cant == 1 / 40:
            t = math.atan(cant)
            crown_z = float(rail.z(-0.3 * math.sin(t)))
            assert crown_z == pytest.approx(0.3 * (1 - math.cos(t)), abs=0.1 * UM)
    with pytest.raises(ValueError):
        uic60(-0.01)


def test_uic50_head():
    rail = uic50(0.0)
    assert rail.name == "uic50"
    for y0, radius in ((0.0, 0.300), (-18e-3, 0.080), (31e-3, 0.013)):
        assert 1.0 / float(rail.signed_curvature(y0)) == pytest.approx(radius, rel=2e-3)
    # Flank tangent points 70 mm apart, 1:20 flanks below.
    y = np.linspace(rail.y_min, rail.y_max, 200_001)
    z = np.asarray(rail.z(jnp.asarray(y)))
    flank = (z > 20e-3) & (y > 0)
    slope = np.polyfit(z[flank], y[flank], 1)[0]
    assert slope == pytest.approx(1 / 20, rel=1e-4)
    canted = uic50()  # 1:20: the gauge flank is vertical, the profile stops at 88 deg
    end_angle = math.degrees(math.atan(abs(float(canted.dz(canted.y_min)))))
    assert end_angle == pytest.approx(88.0, abs=0.05)
    assert gauge_point(canted) < -40e-3


# --- JAX ---------------------------------------------------------------------------------


@eqx.filter_jit
def _derivatives(profile, ys):
    h = 1e-7
    return (
        jax.vmap(jax.grad(profile.z))(ys),
        profile.dz(ys),
        jax.vmap(jax.grad(profile.dz))(ys),
        profile.d2z(ys),
        (profile.z(ys + h) - profile.z(ys - h)) / (2 * h),  # central differences
        jax.vmap(jax.grad(profile.z))(ys + 0.2),  # far beyond the end
    )


@pytest.mark.parametrize("which", ["s1002", "tread", "flange", "uic60"])
def test_jit_vmap_grad(which, split):
    profile = {"s1002": s1002(), "tread": split.tread, "flange": split.flange,
               "uic60": uic60()}[which]
    y = jnp.linspace(profile.y_min + 1e-4, profile.y_max - 1e-4, 257)
    grad_z, dz, grad_dz, d2z, fd, grad_beyond = (np.asarray(a) for a in _derivatives(profile, y))
    np.testing.assert_allclose(grad_z, dz, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(grad_dz, d2z, rtol=1e-9, atol=1e-9)
    assert np.all(np.abs(fd - dz) < 1e-5 * (1 + np.abs(dz)))
    # Beyond the ends the profile continues along its end tangent.
    np.testing.assert_allclose(grad_beyond, float(profile.dz(profile.y_max)), rtol=1e-12)


def test_numpy_evaluation_matches_jax(split):
    # The construction code evaluates splines in NumPy; it must agree with the JAX methods.
    for profile in (s1002(), split.tread, uic60()):
        y = np.linspace(profile.y_min - 2e-3, profile.y_max + 2e-3, 3001)
        for nu, method in enumerate((profile.z, profile.dz, profile.d2z)):
            expected = np.asarray(method(jnp.asarray(y)))
            np.testing.assert_allclose(profile._numpy_eval(y, nu), expected, rtol=1e-9, atol=1e-12)
        y_knots, z_knots = profile.knots
        assert y_knots.shape == z_knots.shape
        np.testing.assert_allclose(z_knots, np.asarray(profile.z(jnp.asarray(y_knots))),
                                   atol=1e-15)


def test_evaluation_tables_are_built_once_not_in_traced_code(split):
    """The spline's coefficient rows and interval table are arrays of the `Profile` (and
    the stacked zones of `WheelsetGeometry`): a traced evaluation only gathers from them.
    Rebuilt inside a compiled loop, they were copied at every evaluation (issue 12: a
    third of the non-Hertzian pipeline's time)."""
    from wheelrail_jax.geometry import WheelsetGeometry, profile_values

    geometry = WheelsetGeometry.build(split[:2])
    zones = geometry.stacked_zones
    np.testing.assert_array_equal(zones.rows[0, : split.tread.rows.shape[0]], split.tread.rows)
    y = jnp.linspace(-0.01, 0.01, 5)
    for traced in (lambda y: split.tread.z_and_slope(y),
                   lambda y: profile_values(split.flange, y),
                   lambda y: jax.vmap(lambda zone: profile_values(zone, y))(zones)):
        primitives = {e.primitive.name for e in jax.make_jaxpr(traced)(y).jaxpr.eqns}
        assert "gather" in primitives
        assert not primitives & {"concatenate", "transpose"}, primitives


def test_table_evaluation_equals_interpax(split):
    """The profile's own evaluation (coefficient rows and bucket table: `z`, `dz`, `d2z`,
    `z_and_slope`) equals interpax's not-a-knot spline through the same knots, evaluated
    by interpax (its own interval search), on the knots, between them and with the linear
    continuation beyond both ends; the derivative of z is the slope."""
    import interpax

    for base in (s1002(), split.flange, split.tread, uic60()):
        y_knots, z_knots = base.knots
        profile = Profile.from_points(y_knots, z_knots, kind=base.kind)
        reference = interpax.CubicSpline(jnp.asarray(y_knots), jnp.asarray(z_knots),
                                         bc_type="not-a-knot")
        y = np.concatenate([np.linspace(profile.y_min - 3e-3, profile.y_max + 3e-3, 2001),
                            y_knots])
        yc = jnp.asarray(np.clip(y, profile.y_min, profile.y_max))
        y = jnp.asarray(y)
        slope_ref = reference(yc, 1)
        z_ref = reference(yc) + slope_ref * (y - yc)
        d2z_ref = jnp.where(y == yc, reference(yc, 2), 0.0)
        z, slope = profile.z_and_slope(y)
        np.testing.assert_allclose(z, z_ref, rtol=0, atol=1e-13)
        np.testing.assert_allclose(profile.z(y), z_ref, rtol=0, atol=1e-13)
        np.testing.assert_allclose(slope, slope_ref, rtol=1e-9, atol=1e-11)
        np.testing.assert_allclose(profile.dz(y), slope_ref, rtol=1e-9, atol=1e-11)
        np.testing.assert_allclose(profile.d2z(y), d2z_ref, rtol=1e-7, atol=1e-7)
        grad = jax.vmap(jax.grad(lambda v: profile.z(v)))(y)
        np.testing.assert_allclose(grad, slope, rtol=1e-12, atol=1e-14)


def test_interval_table_equals_binary_search(split):
    """`Profile.interval` (bucket table, no search loop) returns the interval of
    `searchsorted(knots, y, "right") - 1` everywhere, on and next to every knot (the S1002
    tread has two knots 1.4e-14 m apart), and the stacked zones of the contact search
    evaluate each zone's spline exactly."""
    from wheelrail_jax.geometry import StackedSplines, profile_values

    rng = np.random.default_rng(3)
    for profile in (s1002(), split.tread, split.flange, uic50(cant=1 / 20), uic60()):
        knots = profile.knot_positions()
        y = np.concatenate([rng.uniform(profile.y_min, profile.y_max, 20000), knots,
                            np.nextafter(knots, -np.inf), np.nextafter(knots, np.inf)])
        y = np.clip(y, profile.y_min, profile.y_max)
        expected = np.clip(np.searchsorted(knots, y, side="right") - 1, 0, knots.size - 2)
        np.testing.assert_array_equal(np.asarray(profile.interval(jnp.asarray(y))), expected)
    zones = (split.tread, split.flange)
    stacked = StackedSplines.stack(zones)
    for k, zone in enumerate(zones):
        one = jax.tree_util.tree_map(lambda v, k=k: v[k], stacked)
        y = jnp.linspace(zone.y_min - 1e-3, zone.y_max + 1e-3, 4001)
        for got, expected in zip(jax.vmap(lambda v: profile_values(one, v))(y),
                                 (zone.z(y), zone.dz(y), zone.d2z(y))):
            np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)
