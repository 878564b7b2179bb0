"""`wheelrail_jax.diagnostics`: flags of implausible contact states on the S1002 wheel and
UIC60 rail, from hand-made contact points (no search: the flags only read them)."""

import types

import numpy as np
import pytest

from wheelrail_jax.diagnostics import (
    PENETRATION_LIMIT,
    contact_flags,
    flag_messages,
    flange_steepest,
    flange_tip,
)


@pytest.fixture(scope="module")
def wheelset():
    from wheelrail_jax.geometry import WheelsetGeometry
    from wheelrail_jax.profiles import s1002, split_tread_flange, uic60
    from wheelrail_jax.track import tangent_track

    geometry = WheelsetGeometry.build(split_tread_flange(s1002()))
    return geometry, tangent_track(uic60(1 / 40))


def points(pen, wheel_y, rail_y, in_contact, converged=True):
    """ContactPoints-like arrays (2 sides, 2 zones: tread, flange)."""
    shape = (2, 2)
    return types.SimpleNamespace(
        penetration=np.broadcast_to(np.asarray(pen, float), shape),
        wheel_y=np.broadcast_to(np.asarray(wheel_y, float), shape),
        rail_y=np.broadcast_to(np.asarray(rail_y, float), shape),
        in_contact=np.broadcast_to(np.asarray(in_contact), shape),
        converged=np.broadcast_to(np.asarray(converged), shape),
    )


def test_flange_points_of_s1002(wheelset):
    geometry, _ = wheelset
    # S1002: flange tip 28 mm below the rolling circle at y = -55.1 mm, steepest flank 70 deg
    # at y = -39.7 mm (the profile's knots).
    assert flange_tip(geometry) == pytest.approx(-55.1e-3, abs=0.2e-3)
    assert flange_steepest(geometry) == pytest.approx(-39.7e-3, abs=0.3e-3)


def test_plausible_tread_contact_has_no_flag(wheelset):
    geometry, track = wheelset
    c = points([[20e-6, -1e-3]] * 2, [[3e-3, -38e-3]] * 2, -7e-3, [[True, False]] * 2)
    flags = contact_flags(geometry, track, c)
    assert not any(np.any(v) for v in flags.values())
    assert flag_messages(flags, (0, 0), c, geometry) == []


def test_each_implausible_state_is_flagged(wheelset):
    geometry, track = wheelset
    # side 0 tread: 20 mm penetration; side 0 flange: on the flange tip rounding;
    # side 1 tread: positive penetration, search not converged, so not in contact;
    # side 1 flange: beyond the flange tip and off the rail.
    pen = [[20e-3, 10e-6], [30e-6, 50e-6]]
    wheel_y = [[3e-3, -52e-3], [3e-3, -60e-3]]
    rail_y = [[-7e-3, -30e-3], [-7e-3, 0.2]]
    in_contact = [[True, True], [False, True]]
    converged = [[True, True], [False, True]]
    result = types.SimpleNamespace(truncated=np.array([[False, True], [False, False]]),
                                   kbtnh_clipped=np.array([[True, False], [False, False]]))
    c = points(pen, wheel_y, rail_y, in_contact, converged)
    flags = contact_flags(geometry, track, c, result)
    expected = {
        "penetration_implausible": [[True, False], [False, False]],
        "kbtnh_clipped": [[True, False], [False, False]],
        "flange_climbing": [[False, True], [False, False]],
        "truncated": [[False, True], [False, False]],
        "beyond_flange_tip": [[False, False], [False, True]],
        "off_rail_profile": [[False, False], [False, True]],
        "not_converged": [[False, False], [True, False]],
        "penetration_without_contact": [[False, False], [True, False]],
        "off_wheel_profile": [[False, False], [False, False]],
    }
    for name, value in expected.items():
        np.testing.assert_array_equal(flags[name], value, err_msg=name)
    text = flag_messages(flags, (0, 0), c, geometry)
    assert any(f"above the plausible limit of {PENETRATION_LIMIT * 1e3:g} mm" in m
               for m in text)
    last = flag_messages(flags, (1, 0), c, geometry)
    assert "did not converge" in last[0] and "not counted as a contact" in last[-1]


def test_positive_penetration_without_contact_always_has_a_reason(wheelset):
    geometry, track = wheelset
    c = points(1e-5, 3e-3, -7e-3, False)
    flags = contact_flags(geometry, track, c)
    message = flag_messages(flags, (0, 0), c, geometry)
    assert flags["penetration_without_contact"].all()
    assert message and "not counted as a contact" in message[-1] and "rejected" in message[-1]
