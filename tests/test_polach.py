"""Polach's creep forces (eq. 51; formulas.md §4) against Kalker, CONTACT and the formulas."""

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from wheelrail_jax.tangential import Polach, kalker_coefficients, kalker_linear, polach

# The tractcurv case of CONTACT (formulas.md §4.4): a/b = 0.5, N = 106.7 kN, mu = 0.33.
A, B, N, G, NU, MU = 6.304e-3, 12.61e-3, 106.7e3, 82e9, 0.28, 0.33


def reference_polach(a, b, q, xi, eta, phi, mu, g, nu):
    """Direct transcription of formulas.md §4.1-4.2 (Polach's signs), no safeguards."""
    c11, c22, c23, _ = (float(v) for v in kalker_coefficients(a / b, nu))
    s = np.hypot(xi, eta)
    c_jj = np.sqrt((c11 * xi / s) ** 2 + (c22 * eta / s) ** 2)
    s_yc = eta + phi * a if abs(eta + phi * a) > abs(eta) else eta
    s_c = np.hypot(xi, s_yc)
    eps = g * np.pi * a * b * c_jj * s_c / (4 * q * mu)
    f = 2 * q * mu / np.pi * (eps / (1 + eps**2) + np.arctan(eps))
    k_s = 1 + 6.3 * (1 - np.exp(-a / b))
    eps_m = 8 / 3 * g * b * np.sqrt(a * b) * c23 * abs(s_yc) / (q * mu * k_s)
    d = (eps_m**2 - 1) / (eps_m**2 + 1)
    k_m = abs(eps_m) * (d**3 / 3 - d**2 / 2 + 1 / 6) - np.sqrt((1 - d**2) ** 3) / 3
    f_ys = -9 / 16 * a * q * mu * k_m * k_s * phi / s_c
    return f * xi / s_c, f * eta / s_c + f_ys


@pytest.mark.parametrize("xi, eta, phi", [
    (1e-3, 0.0, 0.0), (0.0, 2e-3, 0.0), (1e-3, -5e-4, 0.0), (5e-4, 1e-3, 0.2),
    (-2e-3, 1e-3, -0.5), (1e-4, -1e-4, 1.0), (3e-3, 2e-3, -0.1), (0.0, 1e-4, -0.05),
])
def test_matches_the_formulas(xi, eta, phi):
    fx, fy, mz = polach(A, B, N, xi, eta, phi, MU, G, NU)
    ref_x, ref_y = reference_polach(A, B, N, xi, eta, phi, MU, G, NU)
    # Forces on the wheel oppose Polach's (creepage-directed) forces.
    np.testing.assert_allclose([fx, fy], [-ref_x, -ref_y], rtol=1e-12, atol=1e-9)
    assert float(mz) == 0.0


@pytest.mark.parametrize("xi, eta, phi", [
    (1e-7, 0.0, 0.0), (0.0, 1e-7, 0.0), (0.0, 0.0, 1e-5), (0.0, 1e-7, 1e-5),
    (0.0, 1e-7, -3e-5), (-1e-7, 0.0, 0.0),
])
def test_small_creepage_is_kalker_linear_theory(xi, eta, phi):
    fx, fy, _ = polach(A, B, N, xi, eta, phi, MU, G, NU)
    kx, ky, _ = kalker_linear(A, B, xi, eta, phi, G, NU)
    scale = max(abs(float(kx)), abs(float(ky)))
    assert abs(float(fx - kx)) <= 0.01 * scale
    assert abs(float(fy - ky)) <= 0.01 * scale
    # Jacobian at zero creepage equals Kalker's coefficients (c11, c22, c23 terms).
    jac = jax.jacfwd(lambda c: jnp.stack(polach(A, B, N, c[0], c[1], c[2], MU, G, NU)[:2]))(
        jnp.zeros(3))
    ljac = jax.jacfwd(lambda c: jnp.stack(kalker_linear(A, B, c[0], c[1], c[2], G, NU)[:2]))(
        jnp.zeros(3))
    np.testing.assert_allclose(jac, ljac, rtol=1e-12)


def test_large_creepage_saturates_at_mu_n():
    for angle in np.radians([0.0, 30.0, 90.0, 200.0]):
        creep = jnp.logspace(-3, 1, 9)
        fx, fy, _ = polach(A, B, N, creep * np.cos(angle), creep * np.sin(angle), 0.0, MU, G, NU)
        magnitude = np.hypot(fx, fy) / (MU * N)
        assert np.all(np.diff(magnitude) > 0) and np.all(magnitude < 1.0)
        assert magnitude[-1] == pytest.approx(1.0, abs=1e-3)
        # Direction opposite to the creepage.
        np.testing.assert_allclose(np.arctan2(-fy, -fx) % (2 * np.pi), angle % (2 * np.pi),
                                   atol=1e-9)


def _tractcurv_series_1(shared_dir):
    path = shared_dir / "data/contact-examples/tractcurv.ref_out"
    if not path.is_file():
        pytest.skip("tractcurv.ref_out not available")
    text = path.read_text()
    blocks = re.split(r"\n Case +\d+\n", text)[1:31]
    xi, ratio = [], []
    for block in blocks:
        kinematics = re.search(r"CHI +DQ +VELOC +CKSI +CETA +CPHI\n(.*)\n", block).group(1)
        forces = re.search(r"FX/FSTAT/FN.*\n(.*)\n", block).group(1)
        assert re.search(r"MATER +0", block), "series 1 is the exact theory"
        xi.append(float(kinematics.split()[3]))
        ratio.append(float(forces.split()[1]))
    return np.array(xi), np.array(ratio)


def test_against_contact_traction_curve(shared_dir):
    xi, contact = _tractcurv_series_1(shared_dir)  # FX / (mu FN) on body 1 = the wheel
    fx, fy, _ = polach(A, B, N, xi, 0.0, 0.0, MU, G, NU)
    deviation = np.asarray(fx) / (MU * N) - contact
    worst = int(np.argmax(np.abs(deviation)))
    print(f"worst deviation {deviation[worst]:+.4f} mu N at xi = {xi[worst]:.2e} "
          f"(CONTACT {contact[worst]:.4f}, Polach {fx[worst] / (MU * N):.4f})")
    assert np.max(np.abs(deviation)) < 0.08
    # The formulas author's Polach values (formulas.md §4.4, |F_x|/N).
    quoted = {4e-4: .0885, 8e-4: .1628, 1.2e-3: .2174, 2.0e-3: .2783, 4e-3: .3192}
    for x, value in quoted.items():
        force = polach(A, B, N, x, 0.0, 0.0, MU, G, NU)[0]
        assert -float(force) / N == pytest.approx(value, abs=6e-4)


def test_polach_2005_options():
    creep = jnp.array([1e-7, 1e-3, 1e-2, 0.1, 1.0])
    base = polach(A, B, N, creep, 0.0, 0.0, MU, G, NU)[0]
    same = polach(A, B, N, creep, 0.0, 0.0, MU, G, NU, model=Polach(k_a=1.0, k_s=1.0))[0]
    np.testing.assert_allclose(same, base, rtol=1e-14)
    reduced = polach(A, B, N, creep, 0.0, 0.0, MU, G, NU, model=Polach(k_a=0.54, k_s=0.16))[0]
    # Initial slope (k_A + k_S)/2 of Kalker's; same saturation mu N.
    assert float(reduced[0] / base[0]) == pytest.approx((0.54 + 0.16) / 2, rel=1e-6)
    assert np.all(np.abs(reduced) < np.abs(base))
    # Falling friction: mu -> mu0 A at large slip velocity, mu0 at zero.
    falling = Polach(friction_ratio=0.38, friction_decay=0.7, falling_friction=True)
    fx = polach(A, B, N, jnp.array([1e-7, 50.0]), 0.0, 0.0, 0.36, G, NU, speed=10.0,
                model=falling)[0]
    assert float(-fx[1]) == pytest.approx(0.36 * 0.38 * N, rel=2e-3)
    kx = kalker_linear(A, B, 1e-7, 0.0, 0.0, G, NU)[0]
    assert float(fx[0]) == pytest.approx(float(kx), rel=1e-4)
    mu_used = falling.friction_coefficient(0.36, 0.01, 10.0)
    assert float(mu_used) == pytest.approx(0.36 * (0.62 * np.exp(-0.07) + 0.38))
    # The friction used at any finite creepage: the closed form below the bound, the
    # saturated mu0 A where eta + phi a would overflow (at speed 0: mu0).
    assert float(falling.friction_used(0.01, 0.0, 0.0, A, 0.36, 10.0)) == pytest.approx(
        float(mu_used), rel=1e-14)
    assert float(falling.friction_used(0.0, 1.65e308, 1.58e308, 0.09, 0.36, 10.0)) == (
        pytest.approx(0.36 * 0.38, rel=1e-14))
    assert float(falling.friction_used(0.0, 1.65e308, 1.58e308, 0.09, 0.36, 0.0)) == 0.36
    with pytest.raises(ValueError, match="speed"):
        polach(A, B, N, 1e-3, 0.0, 0.0, MU, G, NU, model=falling)
    with pytest.raises(ValueError, match="k_S <= k_A"):
        Polach(k_a=0.2, k_s=0.5)


def _forces(p):
    fx, fy, _ = polach(p[0], p[1], p[2], p[3], p[4], p[5], p[6], G, NU)
    return jnp.stack([fx, fy])


_JACFWD = jax.jit(jax.jacfwd(_forces))
_FORCES = jax.jit(jax.vmap(_forces))


@pytest.mark.parametrize("creep", [(1e-3, 5e-4, 0.3), (2e-3, -1e-3, -0.4), (1e-4, 0.0, 0.0),
                                   (0.0, 0.0, 0.5)])
def test_gradients_match_finite_differences(creep):
    """d(Fx, Fy) / d(a, b, N, xi, eta, phi, mu) against central differences."""
    p = jnp.array([A, B, N, *creep, MU])
    jac = np.asarray(_JACFWD(p))
    steps = 1e-6 * jnp.maximum(jnp.abs(p), jnp.array([0, 0, 0, 1e-3, 1e-3, 1e-3, 0]))
    shifts = jnp.diag(steps)
    plus, minus = _FORCES(p + shifts), _FORCES(p - shifts)
    fd = np.asarray((plus - minus) / (2 * steps[:, None])).T
    np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-7 * np.abs(jac).max())


def test_reverse_mode_matches_forward_mode():
    p = jnp.array([A, B, N, 1e-3, -5e-4, 0.2, MU])
    np.testing.assert_allclose(jax.jacrev(_forces)(p), _JACFWD(p), rtol=1e-10, atol=1e-6)


def test_no_contact_gives_zero_forces_and_finite_gradients():
    fx, fy, mz = polach(jnp.zeros(2), jnp.zeros(2), jnp.array([0.0, 1e4]), 1e-3, 1e-3, 0.1,
                        MU, G, NU)
    np.testing.assert_array_equal(np.stack([fx, fy, mz]), 0.0)
    grad = jax.grad(lambda q: polach(A, B, q, 1e-3, 0.0, 0.1, MU, G, NU)[1])(0.0)
    assert np.isfinite(grad)
    grad = jax.grad(lambda x: polach(A, B, N, x, 0.0, 0.0, MU, G, NU)[0])(0.0)
    assert np.isfinite(grad)
    with pytest.raises(ValueError, match="normal_force"):
        polach(A, B, -1.0, 1e-3, 0.0, 0.0, MU, G, NU)


def test_batched_jit_vmap():
    creep = jnp.linspace(-5e-3, 5e-3, 33)
    run = jax.jit(jax.vmap(lambda x, e: jnp.stack(polach(A, B, N, x, e, 0.1, MU, G, NU))))
    batch = np.asarray(run(creep, creep[::-1]))
    direct = np.stack(polach(A, B, N, creep, creep[::-1], 0.1, MU, G, NU), axis=1)
    np.testing.assert_allclose(batch, direct, rtol=1e-13, atol=1e-9)
