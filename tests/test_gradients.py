"""Gradients of static contact outputs (paper §7.1, non-Hertzian method) against central
finite differences.

Parameters: the KP scaling epsilon (eq. 32), the friction coefficient mu, and a profile
offset: a uniform lateral displacement dy of the left rail (towards the left, track y),
the track's `irregularity[0, 0, :]` leaf of `RailDatabase`. It is the differentiable
profile offset that `static_contact` supports without library changes (the wheelset
shift is a Python float there, checked before jit).

Outputs (left wheel; a single-zone wheel, the tread contact): penetration, normal force, patch length, width and area,
maximum pressure, longitudinal and lateral creep forces (KBTNH, the default creep law of
the non-Hertzian method).

Modes: forward (`jax.jacfwd`: three parameters, the cheaper choice here, used by the
calibrator) and reverse (`jax.jacrev`). With a vertical load the height and roll come from
optimistix's Newton root find, which both modes differentiate implicitly
(`optimistix.ImplicitAdjoint`); with a prescribed height there is no solve.

Tolerance: 1e-4 relative, plus an absolute floor of 1e-7 times the output's value per
unit of the parameter's scale (1, 0.3 and 1 mm) for derivatives that vanish (e.g. the
normal force under a prescribed load hardly depends on mu). Patch extents and the
maximum pressure are maxima over strips and polar nodes, piecewise smooth (jax-notes
pitfall 5); the KBTNH table is multilinear. The finite-difference steps (1e-6, 1e-6,
1e-7 m) are far below the strip width (0.4 mm here), so a kink falls inside a step with
probability of order 1e-3. The shift step is not smaller because the wheelset height
(0.46 m) is resolved only to its rounding unit, 6e-17 m: with a 1e-9 m step that noise
alone is 1e-4 of d penetration / d dy (measured: 1.7e-4; 2e-6 at 1e-7 m).
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail_jax  # noqa: F401  (x64)
from wheelrail_jax.contact import ContactModel, static_contact
from wheelrail_jax.geometry import WheelsetGeometry
from wheelrail_jax.profiles import rail_profile, wheel_profile
from wheelrail_jax.track import tangent_track

# Minutes of compilation (jacfwd/jacrev through the loaded non-Hertzian solve): outside the
# 15-minute default suite.
pytestmark = pytest.mark.slow

OUTPUTS = ("penetration", "normal_force", "length", "width", "area", "max_pressure", "fx", "fy")
P0 = np.array([0.55, 0.3, 0.0])
SCALE = np.array([1.0, 0.3, 1e-3])
STEP = np.array([1e-6, 1e-6, 1e-7])
SHIFT, YAW, LOAD = 0.002, 2e-3, 1e4


@pytest.fixture(scope="module")
def setup():
    # one zone (the whole S1002 profile; a tread contact at this shift): half the program
    # of the (tread, flange) split to compile
    geometry = WheelsetGeometry.build(wheel_profile("s1002"), nominal_radius=0.46)
    track = tangent_track(rail_profile("uic60", None))
    model = ContactModel(method="nonhertz", ds=4e-4, dtheta=math.radians(15.0),
                         max_half_width=0.015)
    return model, geometry, track


def _outputs(setup, **placement):
    model, geometry, track = setup
    left = jnp.zeros(track.irregularity.shape).at[0, 0, :].set(1.0)

    def f(p):
        m = eqx.tree_at(lambda m: (m.epsilon, m.friction), model, (p[0], p[1]))
        t = eqx.tree_at(lambda t: t.irregularity, track, track.irregularity + p[2] * left)
        r = static_contact(m, geometry, t, shift=SHIFT, yaw=YAW, **placement).result
        return jnp.stack([getattr(r, name)[0, 0] for name in OUTPUTS])

    return f


def _central(f, p0):
    cols = []
    for k in range(p0.size):
        e = np.zeros(p0.size)
        e[k] = STEP[k]
        cols.append((np.asarray(f(p0 + e)) - np.asarray(f(p0 - e))) / (2 * STEP[k]))
    return np.stack(cols, axis=1)


# The load balance holds the normal force near the load: its sensitivities are small (a
# 1e-7 m shift step moves it by 5e-4 N), and the reported results are those of the Newton
# iterate one sub-tolerance step before the solution, so the central differences of N
# resolve its derivatives only to about 1e-3 (measured: 4e-5 for dy; for epsilon see
# NORMAL_FORCE_EPSILON_STEP).
LOADED_RTOL = np.where(np.array(OUTPUTS) == "normal_force", 1e-3, 1e-4)[:, None]


def _check(jac, fd, value, rtol=1e-4):
    jac = np.asarray(jac)
    floor = 1e-7 * np.abs(value)[:, None] / SCALE[None, :]
    bad = np.abs(jac - fd) > rtol * np.abs(fd) + floor
    assert not bad.any(), "\n".join(
        f"d {OUTPUTS[i]} / d {('epsilon', 'mu', 'dy')[k]}: {jac[i, k]:.9e} vs FD {fd[i, k]:.9e}"
        for i, k in zip(*np.nonzero(bad)))


# Under the load balance N's epsilon derivative (-16.7 N) is so small that a 1e-6 step
# leaves it to the solve's tolerance: against the JVP the central difference is off by
# 7.6e-4 at 1e-6 and 1.6e-3 in this test's case, 1e-4 at 1e-5 and 5e-6 at 1e-4 (measured
# 2026-12-18). That entry uses the 1e-4 step; the others keep STEP.
NORMAL_FORCE_EPSILON_STEP = 1e-4


@pytest.fixture(scope="module")
def loaded(setup):
    f = _outputs(setup, vertical_load=LOAD)
    value = np.asarray(f(P0))
    fd = _central(f, P0)
    step = np.array([NORMAL_FORCE_EPSILON_STEP, 0.0, 0.0])
    n = OUTPUTS.index("normal_force")
    fd[n, 0] = (np.asarray(f(P0 + step))[n] - np.asarray(f(P0 - step))[n]) / (2 * step[0])
    return f, value, fd


@pytest.fixture(scope="module")
def placed(setup):
    model, geometry, track = setup
    sol = static_contact(model, geometry, track, shift=SHIFT, yaw=YAW, vertical_load=LOAD)
    placement = dict(height=float(sol.state.z), roll=float(sol.state.roll))
    f = _outputs(setup, **placement)
    value = np.asarray(f(P0))
    return f, value, _central(f, P0), placement


def test_loaded_case_is_a_single_tread_contact_with_sensitivities(loaded):
    _, value, fd = loaded
    assert value[1] == pytest.approx(LOAD, rel=0.05)  # normal force ~ the load
    assert value[0] > 5e-6 and value[2] > 5e-3 and abs(value[7]) > 10.0
    # the patch grows with epsilon, the penetration falls (more area carries the load)
    assert fd[2, 0] > 0 and fd[3, 0] > 0 and fd[0, 0] < 0


@pytest.mark.parametrize("mode", ["forward", "reverse"])
def test_loaded_gradients_through_the_newton_solve(loaded, mode):
    f, value, fd = loaded
    jac = (jax.jacfwd if mode == "forward" else jax.jacrev)(f)(jnp.asarray(P0))
    _check(jac, fd, value, LOADED_RTOL)


@pytest.mark.parametrize("mode", ["forward", pytest.param("reverse", marks=pytest.mark.slow)])
def test_prescribed_height_gradients(placed, mode):
    f, value, fd, _ = placed
    jac = (jax.jacfwd if mode == "forward" else jax.jacrev)(f)(jnp.asarray(P0))
    _check(jac, fd, value)
    # at a fixed height the normal force grows with epsilon (a larger patch)
    assert fd[1, 0] > 0


def test_no_contact_gives_zero_force_and_zero_gradients(setup, placed):
    *_, placement = placed
    f = _outputs(setup, height=placement["height"] + 1e-3, roll=placement["roll"])
    jac = np.asarray(jax.jacfwd(f)(jnp.asarray(P0)))
    assert np.all(np.asarray(f(P0)) == 0.0)
    assert np.all(np.isfinite(jac)) and np.all(jac == 0.0)
