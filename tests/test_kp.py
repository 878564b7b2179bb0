"""Kik-Piotrowski patch (eq. 32-33) and normal force (eq. 44-50) on strips.

References: Hertz for a sphere (exact for eps = 0.5), continuity across strip entry and
exit (paper §4.2, §7.1.1), convergence in dtheta (paper Fig. 10), finite-difference
gradients.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail_jax  # noqa: F401  (x64)
from wheelrail_jax.materials import Material
from wheelrail_jax.normal import DampingState
from wheelrail_jax.normal._kp import kp_damped_normal_force, kp_normal_force, kp_pressure
from wheelrail_jax.patch._kp import kp_patch_from_profiles, rolling_radius_q
from wheelrail_jax.profiles import Profile

R0 = 0.46
MATERIAL = Material()
FLAT = jnp.array([[-1.0, 0.0], [0.0, -1.0]])  # y_c = -y, g = -z at a horizontal contact


def _sphere_profiles(radius=R0):
    y = np.linspace(-0.03, 0.03, 601)
    wheel = Profile.from_points(y, -(radius - np.sqrt(radius**2 - y**2)), "wheel")
    rail = Profile.from_points(y, 0.0 * y, "rail")
    return wheel, rail


def _hertz_sphere(delta, radius=R0):
    a = math.sqrt(radius * delta)
    force = 4.0 / 3.0 * float(MATERIAL.contact_modulus) * math.sqrt(radius) * delta**1.5
    p0 = 2.0 * float(MATERIAL.contact_modulus) * a / (math.pi * radius)
    return a, force, p0


@pytest.mark.parametrize("quadrature", ["polar", "strips"])
@pytest.mark.parametrize("delta", [2e-5, 8e-5])
def test_sphere_reproduces_hertz(delta, quadrature):
    """eps = 0.5 on a sphere against a plane: patch radius, force and p0 of Hertz (< 1 %),
    with the paper's polar quadrature (eq. 49) and with the strip quadrature."""
    wheel, rail = _sphere_profiles()

    @jax.jit
    def run(d):
        patch = kp_patch_from_profiles(
            wheel, rail, 0.0, 0.0, FLAT, FLAT, d, R0, 0.5, ds=1e-4, max_half_width=0.02
        )
        return patch, kp_normal_force(patch, MATERIAL, dtheta=math.radians(5.0),
                                      quadrature=quadrature)

    patch, normal = run(delta)
    a, force, p0 = _hertz_sphere(delta)
    assert bool(patch.in_contact) and not bool(patch.truncated)
    assert float(patch.width) / (2 * a) == pytest.approx(1.0, rel=1e-2)
    assert float(patch.length) / (2 * a) == pytest.approx(1.0, rel=1e-2)
    assert float(patch.area) / (math.pi * a * a) == pytest.approx(1.0, rel=1e-2)
    assert float(normal.force) / force == pytest.approx(1.0, rel=1e-2)
    assert float(normal.p0) / p0 == pytest.approx(1.0, rel=1e-2)
    # eq. 44 integrates to the force
    xs = np.linspace(-a, a, 401)
    xx, yy = np.meshgrid(xs, xs)
    p = kp_pressure(patch, normal.p0, jnp.asarray(xx), jnp.asarray(yy))
    assert float(jnp.sum(p)) * (xs[1] - xs[0]) ** 2 / force == pytest.approx(1.0, rel=1e-2)


def _elliptic_gap(ratio, ds=1e-4, delta=3e-5):
    """g_und = A y^2 on the strips (lateral curvature sum A = ratio x longitudinal 1/(2 R))."""
    from wheelrail_jax.patch._strips import strip_grid

    y = strip_grid(ds, 0.02)
    longitudinal = 0.5 / R0
    lateral = ratio * longitudinal
    return y, lateral * y**2, lateral, longitudinal, delta


@pytest.mark.parametrize("ratio", [0.2, 3.0, 10.0])
def test_ellipticity_scaling_reproduces_hertz_ellipses(ratio):
    """On an elliptic gap (A != B) the ellipticity-scaled patch is the Hertz ellipse and the
    KP force and pressure are Hertz's (< 1 %), while the paper's constant eps = 0.5 gives
    the width predicted by the KP boundary, 2 b sqrt(0.5 / eps_y) with eps_y = A b^2 / delta
    (formulas.md §3.4; eps_x + eps_y = 1)."""
    from wheelrail_jax.patch._hertz import hertz_ellipse_from_penetration
    from wheelrail_jax.patch._kp import kp_patch

    y, g, lateral, longitudinal, delta = _elliptic_gap(ratio)
    hertz = hertz_ellipse_from_penetration(lateral, longitudinal, delta, MATERIAL)
    a, b = float(hertz.a), float(hertz.b)
    eps_x, eps_y = longitudinal * a**2 / delta, lateral * b**2 / delta
    assert eps_x + eps_y == pytest.approx(1.0, abs=1e-9)

    def run(scaling):
        patch = kp_patch(y, g, delta, R0, 0.5, ds=1e-4, scaling=scaling)
        return patch, kp_normal_force(patch, MATERIAL, dtheta=math.radians(5.0))

    patch, normal = jax.jit(run, static_argnums=0)("ellipticity")
    assert float(patch.length) / (2 * a) == pytest.approx(1.0, rel=1e-2)
    assert float(patch.width) / (2 * b) == pytest.approx(1.0, rel=1e-2)
    assert float(patch.area) / (math.pi * a * b) == pytest.approx(1.0, rel=1e-2)
    assert float(normal.force) / float(hertz.normal_force) == pytest.approx(1.0, rel=1e-2)
    assert float(normal.max_pressure) / float(hertz.max_pressure) == pytest.approx(1.0, rel=1e-2)
    assert float(patch.epsilon[len(y) // 2]) == pytest.approx(eps_x, rel=1e-3)

    patch, _ = jax.jit(run, static_argnums=0)("constant")
    assert float(patch.width) / (2 * b) == pytest.approx(math.sqrt(0.5 / eps_y), rel=2e-3)
    assert abs(float(patch.width) / (2 * b) - 1.0) > 0.09  # the KP aspect-ratio error


def test_scaling_is_checked():
    from wheelrail_jax.patch._kp import kp_patch

    y, g, *_ = _elliptic_gap(1.0)
    with pytest.raises(ValueError, match="scaling"):
        kp_patch(y, g, 1e-5, R0, ds=1e-4, scaling="kpec")


@pytest.mark.parametrize("quadrature", ["polar", "strips"])
@pytest.mark.parametrize("scaling", ["constant", "ellipticity"])
def test_no_contact_gives_zero_without_nan(scaling, quadrature):
    wheel, rail = _sphere_profiles()

    def force(d):
        patch = kp_patch_from_profiles(
            wheel, rail, 0.0, 0.0, FLAT, FLAT, d, R0, ds=2e-4, max_half_width=0.01,
            scaling=scaling,
        )
        return kp_normal_force(patch, MATERIAL, dtheta=math.radians(10.0),
                               quadrature=quadrature).force

    value_and_grad = jax.jit(jax.value_and_grad(force))
    for d in (-1e-5, 0.0):
        value, grad = value_and_grad(d)
        assert float(value) == 0.0 and np.isfinite(float(grad))


# --- An emulated 2-D contact: a shifted wheel on a crowned rail, profiles of varying
# curvature, the contact point found where the slopes match (a stand-in for the search).
def _curved_profiles():
    y = np.linspace(-0.025, 0.025, 501)
    wheel = Profile.from_points(y, -(0.05 * y + y**2 / (2 * 0.5) + 3.0 * y**3), "wheel")
    rail = Profile.from_points(y, 0.3 - np.sqrt(0.3**2 - y**2), "rail")
    return wheel, rail


def _emulated_contact(wheel, rail, shift, lowering):
    """Contact of the wheel profile moved by (shift, lowering) [m] (y, z) over the rail."""

    def slope_gap(yw):
        return wheel.dz(yw) - rail.dz(yw + shift)

    def newton(_, yw):
        return yw - slope_gap(yw) / (wheel.d2z(yw) - rail.d2z(yw + shift))

    yw = jax.lax.fori_loop(0, 12, newton, -0.1 * shift)
    yr = yw + shift
    slope = wheel.dz(yw)
    norm = jnp.sqrt(1.0 + slope**2)
    patch_map = jnp.array([[-1.0, -slope], [slope, -1.0]]) / norm
    delta = (wheel.z(yw) + lowering - rail.z(yr)) / norm
    return yw, yr, patch_map, delta, rolling_radius_q(wheel, yw, R0)


def _make_kp(ds=1e-4, dtheta=5.0, limiting=True, scaling="constant", quadrature="polar"):
    wheel, rail = _curved_profiles()

    def evaluate(shift, lowering, epsilon=0.55):
        yw, yr, m, delta, radius = _emulated_contact(wheel, rail, shift, lowering)
        patch = kp_patch_from_profiles(
            wheel, rail, yw, yr, m, m, delta, radius, epsilon,
            ds=ds, max_half_width=0.015, limiting=limiting, scaling=scaling,
        )
        normal = kp_normal_force(patch, MATERIAL, dtheta=math.radians(dtheta),
                                 quadrature=quadrature)
        return normal.force, jnp.sum(patch.inside)

    return evaluate


def _events(count_of, lo, hi, n_scan=40):
    """Parameter values where the number of strips in the patch changes (bisected, all
    events at once)."""
    xs = np.linspace(lo, hi, n_scan)
    counts = np.asarray(count_of(jnp.asarray(xs)))
    idx = np.flatnonzero(np.diff(counts) != 0)
    a, b, ca = xs[idx], xs[idx + 1], counts[idx]
    for _ in range(45):
        m = 0.5 * (a + b)
        same = np.asarray(count_of(jnp.asarray(np.pad(m, (0, n_scan - m.size)))))[: m.size] == ca
        a, b = np.where(same, m, a), np.where(same, b, m)
    return list(0.5 * (a + b))


def _jump_metric(force_of, x_event, h=1e-9, k=4):
    """Largest change of the increment N(x + h) - N(x) across the event, relative to N:
    a smooth N gives ~ N'' h^2 (about 1e-12 here), a jump or a sqrt onset much more."""
    xs = x_event + h * (np.arange(-k, k + 1) - 0.5)
    xs = np.pad(xs, (0, 40 - xs.size), mode="edge")
    n = np.asarray(force_of(jnp.asarray(xs)))[: 2 * k + 1]
    inc = np.diff(n)
    return float(np.max(np.abs(np.diff(inc))) / np.mean(n)), n


@pytest.fixture(scope="module")
def continuity_functions():
    def functions(ev):
        return {
            "delta": jax.jit(jax.vmap(lambda lw: ev(2e-3, lw))),
            "shift": jax.jit(jax.vmap(lambda s: ev(s, 6e-5))),
            "grad_delta": jax.jit(jax.grad(lambda lw: ev(2e-3, lw)[0])),
            "grad_shift": jax.jit(jax.grad(lambda s: ev(s, 6e-5)[0])),
        }

    kinds = {True: {}, False: {}, "ellipticity": {"scaling": "ellipticity"},
             "strips": {"quadrature": "strips"}}
    return {
        kind: functions(_make_kp(ds=2e-4, dtheta=10.0, limiting=kind is not False, **extra))
        for kind, extra in kinds.items()
    }


@pytest.mark.parametrize("kind", [pytest.param(True, id="constant"),
                                  pytest.param("strips", id="strips"),
                                  pytest.param("ellipticity", id="ellipticity", marks=pytest.mark.slow)])
@pytest.mark.parametrize("variable", ["delta", "shift"])
def test_force_continuous_across_strip_entry_and_exit(continuity_functions, variable, kind):
    """Relative jump of N below 1e-6 per 1e-9 m of motion, finite derivative, at strip
    entries (penetration rising) and at entries and exits on both sides (lateral shift),
    for the paper's constant eps, the ellipticity scaling and the strip quadrature."""
    fun = continuity_functions[kind][variable]
    grad = continuity_functions[kind]["grad_" + variable]
    lo, hi = (4e-5, 6.5e-5) if variable == "delta" else (1.5e-3, 2.5e-3)
    events = _events(lambda xs: fun(xs)[1], lo, hi)
    assert len(events) >= 2, "the sweep must cross strip boundaries"
    for x in events:
        jump, n = _jump_metric(lambda xs: fun(xs)[0], x)
        assert jump < 1e-6, f"jump {jump:.2e} of N at {variable} = {x}"
        g = float(grad(x))
        fd = (n[-1] - n[0]) / (len(n) - 1) / 1e-9
        assert np.isfinite(g)
        assert g == pytest.approx(fd, rel=1e-3, abs=1e-3 * abs(fd) + 1e-6 * np.mean(n) / 1e-9)


@pytest.mark.parametrize("variable", ["delta", "shift"])
def test_without_limiting_strips_the_force_jumps(continuity_functions, variable):
    """The same check fails when the limiting strips are dropped (paper §4.2, §7.1.1)."""
    fun = continuity_functions[False][variable]
    lo, hi = (4e-5, 6.5e-5) if variable == "delta" else (1.5e-3, 2.5e-3)
    events = _events(lambda xs: fun(xs)[1], lo, hi)
    assert len(events) >= 2
    jumps = [_jump_metric(lambda xs: fun(xs)[0], x)[0] for x in events]
    assert min(jumps) > 1e-4, jumps


def _polar_quadrature_numpy(x_lead_sq, ds, dtheta):
    """Eq. 48-49 written out ray by ray in NumPy: trapezoid weights over
    theta_i = i pi / N_theta, radii r_j = j ds to the grid's half-width, x_L^2 interpolated
    linearly on the strips at y = r cos theta and the square root of the linear
    interpolant of x_L^2 - x^2 integrated exactly on every radial interval."""
    m = x_lead_sq.size
    n = (m - 1) // 2
    n_theta = math.ceil(math.pi / dtheta - 1e-9)
    radii = np.arange(n + 1) * ds
    numerator = denominator = 0.0
    for i in range(n_theta + 1):
        theta = i * math.pi / n_theta
        weight = 0.5 if i in (0, n_theta) else 1.0
        t = radii * math.cos(theta) / ds + n
        u = np.interp(t, np.arange(m), x_lead_sq) - (radii * math.sin(theta)) ** 2
        for j in range(n):
            a, b = u[j], u[j + 1]
            if a <= 0.0 and b <= 0.0:
                continue
            if a > 0.0 and b > 0.0:
                piece = (2 / 3) * ds * (b**1.5 - a**1.5) / (b - a) if b != a else ds * a**0.5
            else:
                piece = (2 / 3) * ds * max(a, b) ** 1.5 / abs(b - a)
            denominator += weight * piece
            numerator += weight * piece * (j + 0.5) * ds
    return numerator / denominator


@pytest.mark.parametrize("dtheta_deg", [5.0, 20.0, 25.0])  # N_theta even, odd, odd
def test_polar_integral_follows_eq49_on_an_asymmetric_patch(dtheta_deg):
    """The batched, mirrored polar integral (one gather for the rays theta and pi - theta)
    equals eq. 49 evaluated ray by ray, for even and odd numbers of rays, on a patch that
    is not symmetric about x_c (g_und with a cubic term)."""
    from wheelrail_jax.patch._kp import kp_patch
    from wheelrail_jax.patch._strips import strip_grid

    ds, delta = 2e-4, 4e-5
    y = strip_grid(ds, 0.01)
    g_und = 2.0 * y**2 + 150.0 * y**3
    patch = kp_patch(y, g_und, delta, R0, 0.55, ds=ds)
    sides = sorted([float(-patch.y_lower), float(patch.y_upper)])
    assert sides[0] < 0.8 * sides[1]  # asymmetric
    dtheta = math.radians(dtheta_deg)
    force = kp_normal_force(patch, MATERIAL, dtheta=dtheta).force
    ratio = _polar_quadrature_numpy(np.asarray(patch.x_lead_sq), ds, dtheta)
    expected = math.pi * float(MATERIAL.contact_modulus) * delta * ratio
    assert float(force) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("dtheta_deg", [5.0, 25.0])  # N_theta even, odd
def test_polar_integral_of_a_large_batch_follows_eq49(dtheta_deg):
    """From `_CONSTANT_INDEX_CONTACTS` contacts on, the polar points gather each contact's
    strips by constant indices instead of one row for all contacts: the forces of such a
    batch (asymmetric patches, some without contact) equal eq. 49 ray by ray and the same
    patches evaluated in batches of a few."""
    from wheelrail_jax.normal._kp import _CONSTANT_INDEX_CONTACTS
    from wheelrail_jax.patch._kp import kp_patch
    from wheelrail_jax.patch._strips import strip_grid

    ds = 2e-4
    y = strip_grid(ds, 0.01)
    count = _CONSTANT_INDEX_CONTACTS + 3
    deltas = jnp.linspace(-1e-5, 8e-5, count)
    cubic = jnp.linspace(-150.0, 150.0, count)
    patches = jax.vmap(lambda d, c: kp_patch(y, 2.0 * y**2 + c * y**3, d, R0, 0.55, ds=ds))(
        deltas, cubic)
    dtheta = math.radians(dtheta_deg)
    batched = kp_normal_force(patches, MATERIAL, dtheta=dtheta)
    few = [kp_normal_force(jax.tree_util.tree_map(lambda v: v[i:i + 4], patches), MATERIAL,
                           dtheta=dtheta) for i in range(0, count, 4)]
    np.testing.assert_allclose(batched.force, np.concatenate([f.force for f in few]),
                               rtol=1e-13, atol=0.0)
    np.testing.assert_allclose(batched.p0, np.concatenate([f.p0 for f in few]), rtol=1e-13)
    assert np.all(np.asarray(batched.force)[np.asarray(deltas) <= 0.0] == 0.0)
    for i in (count // 3, count - 1):
        ratio = _polar_quadrature_numpy(np.asarray(patches.x_lead_sq[i]), ds, dtheta)
        expected = math.pi * float(MATERIAL.contact_modulus) * float(deltas[i]) * ratio
        assert float(batched.force[i]) == pytest.approx(expected, rel=1e-12)


def _asymmetric_patch(ds, delta, shape):
    from wheelrail_jax.patch import kp_patch, strip_grid

    y = strip_grid(ds, 0.01)
    gaps = {"cubic": 2.0 * y**2 + 150.0 * y**3, "sphere": 0.5 / R0 * y**2,
            "flat": 4.0 * y**2 + 3e4 * y**4}
    return kp_patch(y, gaps[shape], delta, R0, 0.5 if shape == "sphere" else 0.55, ds=ds)


@pytest.mark.parametrize("shape", ["cubic", "sphere", "flat"])
def test_strip_quadrature_converges_to_the_polar_integral(shape):
    """The strip quadrature (exact over x) against eq. 48 on the same patch integrated on a
    converged polar grid (0.25 deg, Delta r = Delta s / 20): within 4e-4 at
    Delta s = 0.2 mm, second order in Delta s, and below eq. 49's error at 5 deg."""
    errors = {}
    for ds in (2e-4, 1e-4):
        for delta in (2e-5, 8e-5):
            patch = _asymmetric_patch(ds, delta, shape)
            reference = float(kp_normal_force(patch, MATERIAL, dtheta=math.radians(0.25),
                                              dr=ds / 20).force)
            strips = kp_normal_force(patch, MATERIAL, quadrature="strips")
            polar = float(kp_normal_force(patch, MATERIAL, dtheta=math.radians(5.0)).force)
            errors[ds, delta] = abs(float(strips.force) / reference - 1.0)
            assert errors[ds, delta] < 4e-4
            assert errors[ds, delta] < 0.5 * abs(polar / reference - 1.0)
            assert not bool(strips.truncated)
    for delta in (2e-5, 8e-5):
        assert errors[1e-4, delta] < errors[2e-4, delta] / 3.0


@pytest.mark.parametrize("curvature", [30.0, 60.0])
def test_strip_quadrature_on_narrow_patches(curvature):
    """Narrow, long patches (0.85-1.7 mm wide, 4-9 strips: flange contacts) against the
    converged polar grid: the strip quadrature within 2e-3 and a quarter of eq. 49's error
    at 5 deg (which reaches 2 % here)."""
    from wheelrail_jax.patch import kp_patch, strip_grid

    for ds in (2e-4, 1e-4):
        y = strip_grid(ds, 0.01)
        for delta in (2e-5, 4e-5):
            patch = kp_patch(y, curvature * y**2 + 300.0 * y**3, delta, R0, 0.55, ds=ds)
            assert float(patch.width) < 2e-3
            reference = float(kp_normal_force(patch, MATERIAL, dtheta=math.radians(0.25),
                                              dr=ds / 20).force)
            strips = float(kp_normal_force(patch, MATERIAL, quadrature="strips").force)
            polar = float(kp_normal_force(patch, MATERIAL, dtheta=math.radians(5.0)).force)
            error = abs(strips / reference - 1.0)
            assert error < 2e-3
            assert error < 0.25 * abs(polar / reference - 1.0)


def test_strip_quadrature_p0_and_batches():
    """p0 (eq. 45) of the strip quadrature against the converged polar grid (same
    denominator), and a batch of patches equals the patches one by one."""
    patch = _asymmetric_patch(2e-4, 4e-5, "cubic")
    strips = kp_normal_force(patch, MATERIAL, quadrature="strips")
    reference = kp_normal_force(patch, MATERIAL, dtheta=math.radians(0.25), dr=1e-5)
    assert float(strips.p0) == pytest.approx(float(reference.p0), rel=4e-4)
    patches = jax.vmap(lambda d: _asymmetric_patch(2e-4, d, "cubic"))(jnp.array([2e-5, 6e-5]))
    batched = kp_normal_force(patches, MATERIAL, quadrature="strips").force
    single = [float(kp_normal_force(_asymmetric_patch(2e-4, d, "cubic"), MATERIAL,
                                    quadrature="strips").force) for d in (2e-5, 6e-5)]
    np.testing.assert_allclose(batched, single, rtol=1e-13)
    with pytest.raises(ValueError, match="quadrature"):
        kp_normal_force(patch, MATERIAL, quadrature="cartesian")


def test_convergence_in_dtheta():
    """Fixed penetration: N over dtheta in {10, 5, 2.5} deg spreads by less than 0.2 %."""
    forces = []
    for dtheta in (10.0, 5.0, 2.5):
        ev = jax.jit(_make_kp(ds=1e-4, dtheta=dtheta))
        forces.append(float(ev(2e-3, 6e-5)[0]))
    forces = np.array(forces)
    assert np.ptp(forces) / forces[0] < 2e-3, forces


def test_gradients_match_finite_differences(continuity_functions):
    """d N / d (shift, lowering, epsilon) against central differences (small steps); the
    single-contact function agrees with the vmapped one."""
    ev = _make_kp(ds=2e-4, dtheta=10.0)

    def force(p):
        return ev(p[0], p[1], p[2])[0]

    p = jnp.array([2e-3, 5.3e-5, 0.55])
    grad = np.asarray(jax.jit(jax.grad(force))(p))
    f = jax.jit(force)
    for i, h in enumerate((1e-8, 1e-10, 1e-6)):
        e = jnp.zeros(3).at[i].set(h)
        fd = (float(f(p + e)) - float(f(p - e))) / (2 * h)
        assert grad[i] == pytest.approx(fd, rel=1e-4)
    lowering = jnp.array([3e-5, 5.3e-5, 9e-5] + [9e-5] * 37)
    batched = np.asarray(continuity_functions[True]["delta"](lowering)[0])[:3]
    single = [float(f(jnp.array([2e-3, lw, 0.55]))) for lw in lowering[:3]]
    np.testing.assert_allclose(batched, single, rtol=1e-12)


def test_damped_force_eq50():
    state = DampingState(jnp.array([0.0, 0.1, 0.1, 0.1]))
    elastic = jnp.full(4, 1000.0)
    delta_dot = jnp.array([0.05, 0.05, -0.05, -1.0])
    out = kp_damped_normal_force(elastic, delta_dot, state, 0.75)
    # first instant of a contact: reference = delta_dot itself
    factor = 0.75 * (1 - 0.75**2)
    np.testing.assert_allclose(out, [1000 * (1 + factor), 1000 * (1 + factor * 0.5),
                                     1000 * (1 - factor * 0.5), 0.0])


def test_damped_force_calibrated_law_restitutes_e():
    """Eq. 50 with the calibrated law: chi(e) solves ln((1+chi)/(1-chi e)) = chi (1+e),
    the exact restitution of a single impact for any elastic law."""
    from wheelrail_jax.normal import calibrated_damping_coefficient

    e = 0.6
    chi = float(calibrated_damping_coefficient(e))
    assert np.log((1 + chi) / (1 - chi * e)) == pytest.approx(chi * (1 + e), rel=1e-10)
    state = DampingState(jnp.array([0.2]))
    out = kp_damped_normal_force(jnp.array([1000.0]), jnp.array([0.1]), state, e, law="calibrated")
    np.testing.assert_allclose(out, [1000 * (1 + chi * 0.5)], rtol=1e-12)


@pytest.mark.slow  # spheres at four batch shapes; the pipeline test below covers the window in the default suite
@pytest.mark.parametrize("scaling", ["constant", "ellipticity"])
def test_window_gives_the_full_grid_results(scaling):
    """Spheres of patch radius 3-14 mm at ds = 0.2 mm: `kp_contacts` on a 10 mm window
    (with its fall back to the full +-20 mm grid for the batch holding the large patch),
    and the per-contact window for the patch that fits, give the full grid's force, p0,
    extents, area and length; a patch beyond the full grid stays flagged `truncated`."""
    from wheelrail_jax.normal._kp import kp_contacts
    from wheelrail_jax.patch._sdec import sdec_parameters

    wheel, rail = _sphere_profiles()
    ds, half = 2e-4, 0.02

    def full(deltas):
        def one(d):
            patch = kp_patch_from_profiles(wheel, rail, 0.0, 0.0, FLAT, FLAT, d, R0, 0.5, ds=ds,
                                           max_half_width=half, scaling=scaling)
            return patch, kp_normal_force(patch, MATERIAL, dtheta=math.radians(5.0))
        return jax.vmap(one)(deltas)

    def windowed(deltas):
        n = deltas.shape[0]
        return kp_contacts(wheel, rail, jnp.zeros(n), jnp.zeros(n), jnp.broadcast_to(FLAT, (n, 2, 2)),
                           jnp.broadcast_to(FLAT, (n, 2, 2)), deltas, jnp.full(n, R0), 0.5,
                           MATERIAL, ds=ds, max_half_width=half, dtheta=math.radians(5.0),
                           scaling=scaling, window=0.01)

    small = jnp.array([2e-5, 5e-5, 1e-4])  # patch radii about 3, 4.8, 6.8 mm
    large = jnp.array([2e-5, 4e-4])  # 13.6 mm: beyond the window
    for deltas in (small, large):
        ref_patch, ref = full(deltas)
        patch, normal = jax.jit(windowed)(deltas)
        assert patch.y.shape[-1] == 101
        assert not bool(jnp.any(normal.truncated))
        for a, b in ((normal.force, ref.force), (normal.p0, ref.p0),
                     (patch.width, ref_patch.width), (patch.area, ref_patch.area),
                     (patch.length, ref_patch.length), (patch.y_upper, ref_patch.y_upper),
                     (sdec_parameters(patch).a, sdec_parameters(ref_patch).a)):
            np.testing.assert_allclose(a, b, rtol=1e-12)
    # Per contact, the window alone flags the patch that outgrows it.
    patch = kp_patch_from_profiles(wheel, rail, 0.0, 0.0, FLAT, FLAT, 4e-4, R0, 0.5, ds=ds,
                                   max_half_width=half, scaling=scaling, window=0.01)
    assert bool(patch.truncated)
    # Beyond the full grid (patch radius ~ 21 mm): flagged.
    _, normal = jax.jit(windowed)(jnp.array([1e-4, 1e-3]))
    assert bool(normal.truncated[1]) and not bool(normal.truncated[0])
    with pytest.raises(ValueError, match="window"):
        kp_patch_from_profiles(wheel, rail, 0.0, 0.0, FLAT, FLAT, 1e-4, R0, ds=ds,
                               max_half_width=half, window=0.03)


def test_chunks_give_the_batch_results_and_skip_contactless_chunks():
    """`kp_contacts` in chunks of 3 contacts (the last one padded): the forces, extents and
    their derivatives equal the unchunked batch; a chunk without contact returns exact
    zeros and the strip grid, and its contacts' gradients are zero, not NaN."""
    from wheelrail_jax.normal._kp import kp_contacts

    wheel, rail = _sphere_profiles()
    deltas = jnp.array([2e-5, 0.0, 5e-5, -1e-5, 0.0, -2e-5, 3e-5, 4e-5])  # chunk 2 is contactless

    def batch(d, chunk):
        n = d.shape[0]
        return kp_contacts(wheel, rail, jnp.zeros(n), jnp.zeros(n), jnp.broadcast_to(FLAT, (n, 2, 2)),
                           jnp.broadcast_to(FLAT, (n, 2, 2)), d, jnp.full(n, R0), 0.5, MATERIAL,
                           ds=4e-4, max_half_width=0.01, dtheta=math.radians(10.0), window=None,
                           chunk=chunk)

    whole, chunked = batch(deltas, 128), batch(deltas, 3)
    for a, b in ((chunked[1].force, whole[1].force), (chunked[1].p0, whole[1].p0),
                 (chunked[0].width, whole[0].width), (chunked[0].area, whole[0].area)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=0.0)
    assert bool(jnp.all(chunked[1].force[3:6] == 0.0)) and not bool(jnp.any(chunked[1].in_contact[3:6]))
    assert bool(jnp.all(chunked[0].g_und[3:6] == 0.0))
    np.testing.assert_array_equal(chunked[0].y[4], whole[0].y[0])
    grads = [jax.grad(lambda d, c=c: jnp.sum(batch(d, c)[1].force))(deltas) for c in (128, 3)]
    assert bool(jnp.all(jnp.isfinite(grads[1])))
    np.testing.assert_allclose(grads[1], grads[0], rtol=1e-12, atol=0.0)
    assert bool(jnp.all(grads[1][3:6] == 0.0)) and bool(jnp.all(grads[1][jnp.array([0, 2, 6, 7])] > 0))
    with pytest.raises(ValueError, match="chunk"):
        batch(deltas, 0)


def test_pipeline_window_and_contactless_zone_match_the_full_grid():
    """`evaluate_contacts` on S1002 / UIC60 1:40 with the flange clear of the rail: the
    10 mm strip window gives the full +-20 mm grid's forces, patches and SDEC to 1e-12;
    the flange zone, skipped without contact, reports finite zeros; a 4 mm window that
    the tread patch outgrows is recomputed on the full grid (`WindowOverflow.FULL_GRID`,
    the default: the full grid's results), on the next window of a tuple (4 mm, 10 mm),
    or flagged `truncated` (`FLAG`), never silently cut."""
    import wheelrail_jax as wr
    from wheelrail_jax.rigid import planar_contact_height

    geometry = wr.WheelsetGeometry.build(wr.split_tread_flange(wr.s1002()), nominal_radius=0.46,
                                         profile_distance=1.5)
    track = wr.tangent_track(wr.uic60(cant=1 / 40))
    z0, roll0 = planar_contact_height(geometry, track, 2e-3)
    state = wr.WheelsetState(y=2e-3, z=z0 - 6e-5, roll=roll0)
    velocity, omega = jnp.array([10.0, 0.0, 0.0]), jnp.array([0.0, 10.0 / 0.46, 0.0])

    def run(window, overflow=wr.WindowOverflow.FULL_GRID):
        model = wr.ContactModel(method="nonhertz", ds=4e-4, dtheta=math.radians(10.0),
                                strip_window=window, window_overflow=overflow)
        return jax.jit(lambda s: wr.evaluate_contacts(model, geometry, track, s, velocity, omega))(state)

    full, windowed = run(None), run(0.01)
    recomputed, cascade, narrow = run(0.004), run((0.004, 0.01), "flag"), run(0.004, "flag")
    tread, flange = (slice(None), 0), (slice(None), 1)
    assert bool(jnp.all(full.in_contact[tread])) and not bool(jnp.any(full.in_contact[flange]))
    assert windowed.patch.y.shape[-1] == 51 and full.patch.y.shape[-1] == 101
    assert recomputed.patch.y.shape[-1] == cascade.patch.y.shape[-1] == narrow.patch.y.shape[-1] == 21
    for res in (windowed, recomputed, cascade):
        for name in ("normal_force", "max_pressure", "a", "b", "psi", "length", "width", "area",
                     "fx", "fy", "mz", "force"):
            np.testing.assert_allclose(getattr(res, name), getattr(full, name), rtol=1e-12,
                                       atol=1e-12, err_msg=name)
        assert not bool(jnp.any(res.truncated))
    np.testing.assert_allclose(recomputed.patch.g_und[tread], full.patch.g_und[tread][..., 40:61],
                               rtol=1e-13, atol=0.0)
    for res in (full, windowed, recomputed):
        for name in ("normal_force", "a", "b", "length", "width", "area", "fx", "fy"):
            value = getattr(res, name)[flange]
            assert bool(jnp.all(value == 0.0)), name
        assert all(bool(jnp.all(jnp.isfinite(v))) for v in jax.tree_util.tree_leaves(res)
                   if jnp.issubdtype(v.dtype, jnp.floating) and v is not res.contacts.unknowns)
    assert bool(jnp.all(narrow.truncated[tread]))
    assert not np.allclose(narrow.normal_force[tread], full.normal_force[tread], rtol=1e-3)
    with pytest.raises(ValueError, match="strip_window"):
        wr.ContactModel(method="nonhertz", ds=4e-4, strip_window=0.003)
    with pytest.raises(ValueError, match="increase"):
        wr.ContactModel(method="nonhertz", ds=4e-4, strip_window=(0.01, 0.004))
    with pytest.raises(ValueError, match="window_overflow"):
        wr.ContactModel(method="nonhertz", ds=4e-4, strip_window=0.004, window_overflow="cut")


def test_pipeline_strip_quadrature_agrees_with_eq49():
    """`evaluate_contacts` with `kp_quadrature="strips"` on S1002 / UIC60 1:40: the same
    patches as the polar rule, normal forces within eq. 49's discretisation error (2e-3),
    contact forces and their derivative finite, the flange zone still zero."""
    import wheelrail_jax as wr
    from wheelrail_jax.rigid import planar_contact_height

    geometry = wr.WheelsetGeometry.build(wr.split_tread_flange(wr.s1002()), nominal_radius=0.46,
                                         profile_distance=1.5)
    track = wr.tangent_track(wr.uic60(cant=1 / 40))
    z0, roll0 = planar_contact_height(geometry, track, 2e-3)
    velocity, omega = jnp.array([10.0, 0.0, 0.0]), jnp.array([0.0, 10.0 / 0.46, 0.0])

    def run(quadrature):
        model = wr.ContactModel(method="nonhertz", ds=2e-4, strip_window=0.01,
                                kp_quadrature=quadrature)

        def normal(lowering):
            state = wr.WheelsetState(y=2e-3, z=z0 - lowering, roll=roll0)
            return wr.evaluate_contacts(model, geometry, track, state, velocity, omega)

        return jax.jit(normal)(6e-5), jax.jit(jax.grad(lambda d: jnp.sum(normal(d).normal_force)))(6e-5)

    (polar, _), (strips, slope) = run("polar"), run("strips")
    tread, flange = (slice(None), 0), (slice(None), 1)
    np.testing.assert_allclose(strips.area, polar.area, rtol=1e-14)
    np.testing.assert_allclose(strips.normal_force[tread], polar.normal_force[tread], rtol=2e-3)
    assert not np.allclose(strips.normal_force[tread], polar.normal_force[tread], rtol=1e-9)
    assert bool(jnp.all(strips.normal_force[flange] == 0.0))
    assert np.isfinite(float(slope)) and float(slope) > 0.0
