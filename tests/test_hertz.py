"""Hertz ellipse (eq. 19-20): elliptic integrals, m and n, semi-axes, stiffness, pressure."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.special import ellipe, ellipk, ellipkm1

from wheelrail_jax import Material
from wheelrail_jax.patch import (
    elliptic_integrals,
    hertz_coefficients,
    hertz_ellipse,
    hertz_ellipse_from_penetration,
    hertz_stiffness,
)

# Classical Hertz table (formulas.md §3.1; Timoshenko & Goodier): theta [deg] -> (m, n).
CLASSICAL = {
    10: (6.6115, 0.3110), 15: (4.8077, 0.3657), 20: (3.8160, 0.4121), 25: (3.1788, 0.4540),
    30: (2.7306, 0.4931), 35: (2.3961, 0.5306), 40: (2.1357, 0.5673), 45: (1.9265, 0.6038),
    50: (1.7541, 0.6407), 55: (1.6094, 0.6783), 60: (1.4858, 0.7171), 65: (1.3788, 0.7575),
    70: (1.2851, 0.7999), 75: (1.2020, 0.8448), 80: (1.1278, 0.8927), 85: (1.0609, 0.9442),
    90: (1.0, 1.0),
}
STEEL = Material()


def test_elliptic_integrals_match_scipy():
    k_prime = np.array([1.0, 0.99, 0.9, 0.5, 0.1, 1e-2])
    big_k, big_e = elliptic_integrals(jnp.asarray(k_prime))
    m = 1.0 - k_prime**2
    np.testing.assert_allclose(big_k, ellipk(m), rtol=1e-14)
    np.testing.assert_allclose(big_e, ellipe(m), rtol=1e-14)
    tiny = np.array([1e-4, 1e-6, 1e-8])  # scipy's ellipk(1 - k'^2) loses digits there
    np.testing.assert_allclose(elliptic_integrals(jnp.asarray(tiny))[0], ellipkm1(tiny**2),
                               rtol=1e-13)


@pytest.mark.parametrize("theta", sorted(CLASSICAL))
def test_m_n_reproduce_classical_table(theta):
    m_ref, n_ref = CLASSICAL[theta]
    c = np.cos(np.radians(theta))
    smaller, larger = 1.0 - c, 1.0 + c  # any scale: only the ratio matters
    # B (longitudinal) < A (lateral): the rolling direction x has the major semi-axis.
    m, n, _ = hertz_coefficients(larger, smaller)
    np.testing.assert_allclose([m, n], [m_ref, n_ref], rtol=1e-3)
    # Swapped curvatures swap the axes.
    m, n, _ = hertz_coefficients(smaller, larger)
    np.testing.assert_allclose([m, n], [n_ref, m_ref], rtol=1e-3)


def test_axis_ratio_solves_the_eccentricity_equation():
    """Independent check with scipy: the returned b/a satisfies the Hertz relation."""
    ratios = np.array([1.0001, 1.5, 3.0, 10.0, 100.0, 1e4])
    m, n, r = hertz_coefficients(ratios, 1.0)  # lateral curvature larger -> a major
    k_prime = np.asarray(n / m)
    e2 = 1.0 - k_prime**2
    big_k, big_e = ellipk(e2), ellipe(e2)
    np.testing.assert_allclose((big_e / k_prime**2 - big_k) / (big_k - big_e), ratios, rtol=1e-9)
    np.testing.assert_allclose(m, (2 * big_e / (np.pi * k_prime**2)) ** (1 / 3), rtol=1e-12)
    np.testing.assert_allclose(r, 2 * big_k / (np.pi * m), rtol=1e-12)


def test_tabulated_coefficients_solve_the_hertz_relation_everywhere():
    """The interpolated table (module docstring) against scipy at 3000 random curvature
    ratios from 1 to 1e8, between and near the nodes, and its slope against the
    derivative of the exact relation."""
    rng = np.random.default_rng(7)
    ratios = np.exp(np.concatenate([rng.uniform(0.0, np.log(1e8), 2000),
                                    rng.uniform(0.0, 1e-2, 1000)]))
    m, n, r = (np.asarray(v) for v in hertz_coefficients(ratios, 1.0))
    k_prime = n / m
    # K from ellipkm1(k'^2): ellipk(1 - k'^2) loses digits for slender ellipses
    big_k, big_e = ellipkm1(k_prime**2), ellipe(1.0 - k_prime**2)
    np.testing.assert_allclose((big_e / k_prime**2 - big_k) / (big_k - big_e), ratios, rtol=1e-9)
    np.testing.assert_allclose(m, (2 * big_e / (np.pi * k_prime**2)) ** (1 / 3), rtol=1e-12)
    np.testing.assert_allclose(r, 2 * big_k / (np.pi * m), rtol=1e-12)
    slope = jax.vmap(jax.grad(lambda lat: hertz_coefficients(lat, 1.0)[0]))(jnp.asarray(ratios))
    h = 1e-6 * ratios
    fd = (np.asarray(hertz_coefficients(ratios + h, 1.0)[0])
          - np.asarray(hertz_coefficients(ratios - h, 1.0)[0])) / (2 * h)
    np.testing.assert_allclose(slope, fd, rtol=1e-6)


def test_sphere_is_exact_hertz():
    radius = 0.46
    curvature = 1.0 / (2.0 * radius)
    estar = float(STEEL.contact_modulus)
    k_sphere = 4.0 / 3.0 * estar * np.sqrt(radius)
    assert float(hertz_stiffness(curvature, curvature, STEEL)) == pytest.approx(k_sphere, rel=1e-14)
    delta = np.array([1e-6, 5e-5, 2e-4])
    patch = hertz_ellipse_from_penetration(curvature, curvature, delta, STEEL)
    np.testing.assert_allclose(patch.normal_force, k_sphere * delta**1.5, rtol=1e-14)
    np.testing.assert_allclose(patch.a, np.sqrt(radius * delta), rtol=1e-14)
    np.testing.assert_allclose(patch.b, np.sqrt(radius * delta), rtol=1e-14)


def test_direct_hertz_solution():
    """formulas.md §3.2: A = 1/920, B = 1/600 mm^-1 (x, y), N = 50 kN, E = 210 GPa."""
    material = Material(210e9, 0.3, 80e9)
    patch = hertz_ellipse(1 / 0.600, 1 / 0.920, 50e3, material)
    assert float(patch.a) == pytest.approx(5.684e-3, rel=2e-4)
    assert float(patch.b) == pytest.approx(4.276e-3, rel=2e-4)
    assert float(patch.penetration) == pytest.approx(6.559e-5, rel=2e-4)
    assert float(patch.stiffness) == pytest.approx(2.9765e6 * 1e3**1.5, rel=1e-4)
    assert float(patch.max_pressure) == pytest.approx(982e6, rel=1e-3)
    # p0 = 3 N / (2 pi a b) and N = K delta^1.5 hold exactly.
    assert float(patch.max_pressure) == pytest.approx(
        3 * 50e3 / (2 * np.pi * float(patch.a) * float(patch.b)), rel=1e-13)
    assert float(patch.stiffness * patch.penetration**1.5) == pytest.approx(50e3, rel=1e-13)


def test_force_and_penetration_forms_agree():
    lat = jnp.array([1 / 0.3, 1 / 0.3, 1 / 0.08, 2.0])
    lon = jnp.array([1 / 0.92, 1 / 0.2, 1 / 0.92, 2.0])
    force = jnp.array([1e4, 5e4, 8e4, 100.0])
    by_force = hertz_ellipse(lat, lon, force, STEEL)
    by_delta = hertz_ellipse_from_penetration(lat, lon, by_force.penetration, STEEL)
    for name in ("a", "b", "normal_force", "max_pressure", "stiffness"):
        np.testing.assert_allclose(getattr(by_delta, name), getattr(by_force, name), rtol=1e-12)


def test_no_contact_is_zero_with_finite_gradients():
    patch = hertz_ellipse_from_penetration(2.0, 1.0, jnp.array([-1e-5, 0.0]), STEEL)
    for name in ("a", "b", "normal_force", "max_pressure"):
        np.testing.assert_array_equal(getattr(patch, name), 0.0)
    assert not np.any(patch.in_contact)
    for delta in (-1e-5, 0.0):
        grad = jax.grad(lambda d: hertz_ellipse_from_penetration(2.0, 1.0, d, STEEL).normal_force)(
            delta)
        assert np.isfinite(grad) and grad == 0.0
    grad = jax.grad(lambda n: hertz_ellipse(2.0, 1.0, n, STEEL).a)(0.0)
    assert np.isfinite(grad)


@pytest.mark.parametrize("lat, lon", [(3.0, 1.1), (1.1, 3.0), (2.0, 2.0), (500.0, 1.0)])
def test_gradients_match_finite_differences(lat, lon):
    def outputs(x):
        patch = hertz_ellipse(x[0], x[1], x[2], STEEL)
        return jnp.stack([patch.a, patch.b, patch.penetration, patch.stiffness])

    x = jnp.array([lat, lon, 2e4])
    jac = np.asarray(jax.jacfwd(outputs)(x))
    for j in range(3):
        h = 1e-6 * float(x[j])
        fd = (outputs(x.at[j].add(h)) - outputs(x.at[j].add(-h))) / (2 * h)
        np.testing.assert_allclose(jac[:, j], fd, rtol=2e-6, atol=1e-12 * np.abs(jac).max())


def test_batched_and_jitted():
    lat = jnp.linspace(0.5, 20.0, 64)
    lon = jnp.full(64, 1 / 0.92)
    run = jax.jit(jax.vmap(lambda a, b: hertz_ellipse(a, b, 1e4, STEEL).a))
    np.testing.assert_allclose(run(lat, lon), hertz_ellipse(lat, lon, 1e4, STEEL).a, rtol=1e-14)


def test_bad_curvature_is_rejected():
    with pytest.raises(ValueError, match="lateral curvature"):
        hertz_ellipse(-1.0, 1.0, 1e4, STEEL)
    with pytest.raises(ValueError, match="longitudinal curvature"):
        hertz_coefficients(1.0, 0.0)
