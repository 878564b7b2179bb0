"""KBTNH interpolation: the symmetries of Tab. 3 checked with the solvers, exactness at the
nodes, the out-of-domain flag, physical scaling and differentiability."""

import itertools
import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import wheelrail_jax  # noqa: F401
from wheelrail_jax import Material
from wheelrail_jax.tables import generate_table, load_table, shape_solver
from wheelrail_jax.tangential._kbtnh import kbtnh_forces, kbtnh_lookup
from wheelrail_jax.tangential._sdec import sdec_rho, sdec_semi_axes

SMALL_GRID = {
    "g": (0.5, 2.0),
    "psi": (-0.6, 0.0, 0.6),
    "v": (0.0, 0.4, 1.0, 3.0),
    "alpha": tuple(np.pi * k / 6 for k in range(-3, 4)),
    "chi": (0.0, 0.5, 1.5),
}
FASTSIM_SETTINGS = {"n_strips": 32, "n_x": 32}


def _exact_available():
    try:
        from wheelrail_jax.rolling import tangential_solve  # noqa: F401
    except ImportError:
        return False
    return True


SOLVERS = ["fastsim"] + (["exact"] if _exact_available() else [])
SETTINGS = {"fastsim": FASTSIM_SETTINGS,
            "exact": {"mx": 16, "my": 16, "tol": 1e-9, "max_newton": 40, "batch": 8}}


@pytest.fixture(scope="module")
def small_table():
    return generate_table(SMALL_GRID, "fastsim", settings=FASTSIM_SETTINGS, progress=False)


def _solve(solver, g, psi, creep):
    fun = shape_solver(solver, g, psi, SETTINGS[solver], Material())
    return np.asarray(fun(jnp.asarray(np.atleast_2d(creep), dtype=float)))


@pytest.mark.parametrize("solver", SOLVERS)
def test_symmetries_with_solver(solver):
    """Reversal (all creepages -> -) and mirror y -> -y (psi, eta, phi -> -) are symmetries;
    eta -> -eta alone or psi -> -psi alone are not (so the table needs both signs of psi)."""
    g, psi = 2.0, 0.4
    creep = np.array([[0.3, 0.5, 0.8], [0.9, -0.2, 0.4], [0.1, 0.05, 1.5]])
    base = _solve(solver, g, psi, creep)
    reversed_ = _solve(solver, g, psi, -creep)
    mirrored = _solve(solver, g, -psi, creep * [1, -1, -1])
    tol = 1e-9 if solver == "fastsim" else 1e-6
    assert np.allclose(reversed_, -base, atol=tol)
    assert np.allclose(mirrored, base * [1, -1, -1], atol=tol)
    not_sym_eta = _solve(solver, g, psi, creep * [1, -1, 1])
    not_sym_psi = _solve(solver, g, -psi, creep)
    assert np.max(np.abs(not_sym_eta - base * [1, -1, 1])) > 0.02
    assert np.max(np.abs(not_sym_psi - base)) > 0.02


def test_table3_all_sign_cells(small_table):
    """All 16 sign cells of Tab. 3 (xi, eta, chi, psi) at node magnitudes: the lookup through
    the symmetries equals a direct solve at the signed inputs."""
    g, v, alpha, chi = 2.0, 1.0, np.pi / 6, 0.5
    mag = np.array([v * np.cos(alpha), v * np.sin(alpha), chi])
    for s_xi, s_eta, s_chi, s_psi in itertools.product((1, -1), repeat=4):
        psi = 0.6 * s_psi
        creep = mag * [s_xi, s_eta, s_chi]
        direct = _solve("fastsim", g, psi, creep)[0]
        fx, fy, mz, clipped = kbtnh_lookup(small_table, g, psi, *creep)
        assert not bool(clipped)
        assert np.allclose([float(fx), float(fy), float(mz)], direct, atol=1e-10), \
            (s_xi, s_eta, s_chi, s_psi)


def test_interpolation_between_nodes(small_table):
    """Multilinear: exact at nodes, between neighbours on each axis, and continuous across
    the symmetry planes xi = 0 and chi = 0."""
    vals = np.asarray(small_table.values)
    fx, fy, mz, _ = kbtnh_lookup(small_table, 2.0, 0.0, 0.7 * np.cos(0.0), 0.0, 0.5)
    ref = 0.5 * (vals[1, 1, 1, 3, 1] + vals[1, 1, 2, 3, 1])
    assert np.allclose([float(fx), float(fy), float(mz)], ref, atol=1e-12)
    for creep_a, creep_b in (((1e-9, 0.5, 0.4), (-1e-9, 0.5, 0.4)),
                             ((0.3, 0.5, 1e-9), (0.3, 0.5, -1e-9))):
        a = np.array(kbtnh_lookup(small_table, 1.0, 0.3, *creep_a)[:3])
        b = np.array(kbtnh_lookup(small_table, 1.0, 0.3, *creep_b)[:3])
        assert np.allclose(a, b, atol=1e-6)


def test_clipping_flag(small_table):
    out = kbtnh_lookup(small_table, jnp.array([1.0, 3.0, 1.0, 1.0]),
                       jnp.array([0.0, 0.0, 0.95, 0.0]), jnp.array([0.5, 0.5, 0.5, 5.0]),
                       0.0, jnp.array([0.2, 0.2, 0.2, -3.0]))
    assert out[3].tolist() == [False, True, True, True]
    at_edge = kbtnh_lookup(small_table, 2.0, 0.0, 0.5, 0.0, 0.2)
    beyond = kbtnh_lookup(small_table, 7.0, 0.0, 0.5, 0.0, 0.2)
    assert np.allclose(np.array(at_edge[:3]), np.array(beyond[:3]))


def test_forces_scaling_and_no_contact(small_table):
    """eq. 56 and eq. 52: physical forces follow mu N f and mu c N m_z at the normalised
    inputs; N = 0 gives zeros (finite gradients)."""
    mat = Material()
    g, psi, c, n, mu = 2.0, 0.6, 4e-3, 2e4, 0.25
    a, bn, bp = (float(v) for v in sdec_semi_axes(g, psi, c))
    rho = float(sdec_rho(a, bn, bp, n, mat.shear_modulus))
    xi_n, eta_n, chi = 0.3, -0.4, 0.5
    xi, eta, phi = xi_n * mu * c / rho, eta_n * mu * c / rho, chi * mu / rho
    fx, fy, mz, clipped = kbtnh_forces(small_table, a, bn, bp, n, xi, eta, phi, mu, mat)
    ref = kbtnh_lookup(small_table, g, psi, xi_n, eta_n, chi)
    assert float(fx) == pytest.approx(mu * n * float(ref[0]), rel=1e-10)
    assert float(fy) == pytest.approx(mu * n * float(ref[1]), rel=1e-10)
    assert float(mz) == pytest.approx(mu * c * n * float(ref[2]), rel=1e-10)
    zero = kbtnh_forces(small_table, a, bn, bp, 0.0, xi, eta, phi, mu, mat)
    assert [float(u) for u in zero[:3]] == [0.0, 0.0, 0.0] and not bool(zero[3])
    grad = jax.grad(lambda nn: kbtnh_forces(small_table, a, bn, bp, nn, xi, eta, phi, mu,
                                            mat)[1])(0.0)
    assert np.isfinite(float(grad))
    with pytest.raises(ValueError, match="b_pos"):
        kbtnh_forces(small_table, a, bn, -bp, n, xi, eta, phi, mu, mat)


def test_jit_vmap_grad(small_table):
    f = jax.jit(lambda *u: kbtnh_lookup(small_table, *u)[1])
    x = jnp.linspace(-1.0, 1.0, 64)
    assert f(1.0 + 0 * x, 0.5 * x, x, 0.7 * x, x).shape == (64,)
    grad = jax.grad(lambda e: kbtnh_lookup(small_table, 1.3, 0.2, 0.35, e, 0.4)[1])(0.25)
    h = 1e-6
    fd = (kbtnh_lookup(small_table, 1.3, 0.2, 0.35, 0.25 + h, 0.4)[1]
          - kbtnh_lookup(small_table, 1.3, 0.2, 0.35, 0.25 - h, 0.4)[1]) / (2 * h)
    assert float(grad) == pytest.approx(float(fd), rel=1e-5)
    g0 = jax.grad(lambda e: kbtnh_lookup(small_table, 1.3, 0.2, e, e, 0.0)[0])(0.0)
    assert np.isfinite(float(g0))


SHIPPED = pathlib.Path(__file__).resolve().parents[1] / "tables"


def test_shipped_tables_load():
    files = sorted(SHIPPED.glob("kbtnh_*.npz"))
    if not files:
        pytest.skip("no shipped tables yet")
    for path in files:
        table = load_table(path)
        assert table.info["poisson_ratio"] == pytest.approx(table.poisson_ratio)
        # Zero creepage gives zero force; saturation bounds |f| by about 1 (discretisation).
        vals = np.asarray(table.values)
        assert np.allclose(vals[:, :, 0, :, 0, :], 0.0, atol=1e-9)
        assert np.max(np.hypot(vals[..., 0], vals[..., 1])) < 1.03


def _cli_cases(tmp_path, rows):
    import json

    path = tmp_path / "cases.jsonl"
    path.write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    return path


def test_cli_creep_models(tmp_path, small_table, capsys, monkeypatch):
    """`wheelrail creep --model fastsim|kbtnh|exact` on SDEC keys; kbtnh with the table
    named by $WHEELRAIL_KBTNH_TABLE, checked against kbtnh_forces."""
    import json

    from wheelrail_jax.cli import main
    from wheelrail_jax.tables import save_table

    table_path = save_table(small_table, tmp_path / "small.npz")
    monkeypatch.setenv("WHEELRAIL_KBTNH_TABLE", str(table_path))
    case = {"a_m": 5.6e-3, "b_neg_m": 1.1e-3, "b_pos_m": 4.5e-3, "normal_force_N": 1e4,
            "xi": 2e-4, "eta": -1e-4, "phi_per_m": 0.2, "mu": 0.3, "shear_modulus_Pa": 8e10,
            "poisson_ratio": 0.3, "mx": 16, "my": 16}
    bad = {**case, "b_pos_m": 0.0}
    cases = _cli_cases(tmp_path, [case, bad])
    out = {}
    for model in ("fastsim", "kbtnh") + (("exact",) if _exact_available() else ()):
        dest = tmp_path / f"{model}.jsonl"
        code = main(["creep", "--model", model, "--input", str(cases), "--output", str(dest)])
        assert code == 1  # the bad line
        rows = [json.loads(t) for t in dest.read_text().splitlines()]
        assert "b_pos_m" in rows[1]["error"]
        out[model] = rows[0]
    ref = kbtnh_forces(small_table, case["a_m"], case["b_neg_m"], case["b_pos_m"], 1e4,
                       case["xi"], case["eta"], case["phi_per_m"], 0.3, Material())
    assert out["kbtnh"]["fx_N"] == pytest.approx(float(ref[0]), rel=1e-9)
    assert out["kbtnh"]["mz_Nm"] == pytest.approx(float(ref[2]), rel=1e-9)
    # FASTSIM and the exact theory agree roughly (within 0.1 mu N here).
    for key in ("fx_N", "fy_N"):
        assert abs(out.get("exact", out["fastsim"])[key] - out["fastsim"][key]) < 0.1 * 0.3e4


def test_shipped_exact_table_sign_cells():
    """The shipped exact table, looked up at node magnitudes in all 16 sign cells of Tab. 3,
    equals fresh exact solves at the signed inputs (with the table's solver settings)."""
    path = SHIPPED / "kbtnh_paper_exact.npz"
    if not path.is_file() or not _exact_available():
        pytest.skip("shipped exact table or exact solver not available")
    table = load_table(path)
    settings = table.info["settings"]
    g, psi, v, alpha, chi = 2.0, 0.4, 0.9, -np.pi / 3, 1.25
    mag = np.array([v * np.cos(alpha), v * np.sin(alpha), chi])
    signs = np.array(list(itertools.product((1, -1), repeat=3)))
    for s_psi in (1, -1):
        creep = mag * signs
        fun = shape_solver("exact", g, s_psi * psi, settings, Material())
        direct = np.asarray(fun(jnp.asarray(creep)))
        fx, fy, mz, clipped = kbtnh_lookup(table, g, s_psi * psi, *creep.T)
        assert not np.any(np.asarray(clipped))
        assert np.allclose(np.stack([fx, fy, mz], axis=-1), direct, atol=1e-6), s_psi


SCALED_GRID = {**SMALL_GRID, "g": (1.0, 4.0, 8.0), "creep_scaling": "kalker"}


@pytest.fixture(scope="module")
def scaled_table():
    return generate_table(SCALED_GRID, "fastsim", settings=FASTSIM_SETTINGS, progress=False)


def test_scaled_axes_exact_at_nodes(scaled_table):
    """A table on scaled creepage axes (u = k(g) v, k from Kalker's coefficients) equals a
    direct solve at its nodes in every sign cell, and its scale factors follow c11, c22,
    c23, c33 (an elongated patch saturates at smaller normalised creepage)."""
    from wheelrail_jax.tangential import kalker_coefficients

    kv, kc = np.asarray(scaled_table.v_scale), np.asarray(scaled_table.chi_scale)
    c = np.array([np.asarray(kalker_coefficients(g, 0.3)) for g in (1.0, 8.0)])
    assert kv[0] == pytest.approx(1.0) and kc[0] == pytest.approx(1.0)
    assert kv[2] == pytest.approx(np.sqrt(c[1, 0] * c[1, 1] / (c[0, 0] * c[0, 1])))
    assert kc[2] == pytest.approx(np.hypot(c[1, 2], c[1, 3]) / np.hypot(c[0, 2], c[0, 3]))
    assert 2.0 < kv[2] < 4.0 and 4.0 < kc[2] < 10.0
    g, psi = 4.0, 0.6
    mag = np.array([1.0 * np.cos(np.pi / 6) / kv[1], 1.0 * np.sin(np.pi / 6) / kv[1],
                    0.5 / kc[1]])
    for s_xi, s_eta, s_chi, s_psi in itertools.product((1, -1), repeat=4):
        creep = mag * [s_xi, s_eta, s_chi]
        direct = _solve("fastsim", g, psi * s_psi, creep)[0]
        out = kbtnh_lookup(scaled_table, g, psi * s_psi, *creep)
        assert not bool(out[3])
        assert np.allclose([float(u) for u in out[:3]], direct, atol=1e-10)


@pytest.mark.parametrize("which", ["small", "scaled"])
def test_clipping_every_axis(small_table, scaled_table, which):
    """Each axis out of range is flagged (g below and above, |psi| > psi_max, v and chi above
    the scaled range at that g, NaN); inside is not."""
    table = small_table if which == "small" else scaled_table
    g_lo, g_hi = float(table.g[0]), float(table.g[-1])
    g_mid = 0.5 * (g_lo + g_hi)
    scale = (1.0, 1.0) if table.v_scale is None else [
        float(np.interp(g_mid, np.asarray(table.g), np.asarray(k)))
        for k in (table.v_scale, table.chi_scale)]
    v_max = float(table.v[-1]) / scale[0]
    chi_max = float(table.chi[-1]) / scale[1]
    cases = [  # (g, psi, xi, eta, chi, flagged)
        (g_mid, 0.1, 0.2 * v_max, 0.1 * v_max, 0.3 * chi_max, False),
        (0.9 * g_lo, 0.1, 0.1, 0.0, 0.1, True),
        (1.1 * g_hi, 0.1, 0.1, 0.0, 0.1, True),
        (g_mid, 0.95, 0.1, 0.0, 0.1, True),
        (g_mid, -0.95, 0.1, 0.0, 0.1, True),
        (g_mid, 0.1, -1.01 * v_max, 0.0, 0.1, True),
        (g_mid, 0.1, 0.0, 1.01 * v_max, 0.1, True),
        (g_mid, 0.1, 0.1, 0.0, -1.01 * chi_max, True),
        (g_mid, 0.1, 0.1, 0.0, 0.99 * chi_max, False),
        (g_mid, np.nan, 0.1, 0.0, 0.1, True),
    ]
    arr = np.array(cases, dtype=float)
    flags = np.asarray(kbtnh_lookup(table, *arr[:, :5].T)[3])
    assert flags.tolist() == [bool(c[5]) for c in cases]


def test_poisson_ratio_must_match(small_table):
    """The normalised problem depends on nu: a material with another Poisson ratio is an
    error at the API boundary, before jit; under jit the concrete check is skipped."""
    a, bn, bp = (float(v) for v in sdec_semi_axes(2.0, 0.3, 4e-3))
    args = (a, bn, bp, 1e4, 1e-4, 0.0, 0.1, 0.3)
    with pytest.raises(ValueError, match="Poisson's ratio 0.3"):
        kbtnh_forces(small_table, *args, Material(poisson_ratio=0.25))
    out = kbtnh_forces(small_table, *args, Material())
    assert np.isfinite(float(out[0]))


def test_merge_tables_keeps_each_part(small_table, scaled_table, tmp_path):
    """Merging slabs of an unscaled and a scaled table (different v, chi axes) gives a table
    whose lookups equal each part's on its own slabs, survives save/load, and is blended in g
    at the same scaled creepage between the parts."""
    from wheelrail_jax.tables import merge_tables, save_table

    merged = merge_tables([(small_table, 0.0, 1.0), (scaled_table, 3.0, 10.0)])
    assert np.asarray(merged.g).tolist() == [0.5, 4.0, 8.0]
    assert merged.v.ndim == 2 and merged.chi.shape[0] == 3
    merged = load_table(save_table(merged, tmp_path / "merged.npz"))
    rng = np.random.default_rng(3)
    creep = rng.uniform(-0.3, 0.3, (40, 3))
    psi = rng.uniform(-0.6, 0.6, 40)
    for g, part in ((0.5, small_table), (4.0, scaled_table), (6.0, scaled_table)):
        a = np.stack(kbtnh_lookup(merged, g, psi, *creep.T)[:3], axis=-1)
        b = np.stack(kbtnh_lookup(part, g, psi, *creep.T)[:3], axis=-1)
        assert np.allclose(a, b, atol=1e-12), g
    # Between the parts: the blend of the two slabs at the scaled creepage u = k(g) v (on
    # an alpha node, where the lookup is multilinear).
    g, kv = 2.25, np.interp(2.25, [0.5, 4.0], np.asarray(merged.v_scale)[:2])
    kc = np.interp(2.25, [0.5, 4.0], np.asarray(merged.chi_scale)[:2])
    xi_n, eta_n, chi = 0.2, 0.0, 0.15
    lo = kbtnh_lookup(small_table, 0.5, 0.0, *(np.array([xi_n, eta_n, chi])
                                               * [kv, kv, kc] / np.array(
        [merged.v_scale[0], merged.v_scale[0], merged.chi_scale[0]])))
    hi = kbtnh_lookup(scaled_table, 4.0, 0.0, *(np.array([xi_n, eta_n, chi]) * [kv, kv, kc]
                                                / np.array([merged.v_scale[1]] * 2
                                                           + [merged.chi_scale[1]])))
    mid = kbtnh_lookup(merged, g, 0.0, xi_n, eta_n, chi)
    assert np.allclose(np.array(mid[:3]), 0.5 * (np.array(lo[:3]) + np.array(hi[:3])), atol=1e-12)
    grad = jax.grad(lambda e: kbtnh_lookup(merged, 2.5, 0.2, 0.1, e, 0.1)[1])(0.05)
    h = 1e-6
    fd = (kbtnh_lookup(merged, 2.5, 0.2, 0.1, 0.05 + h, 0.1)[1]
          - kbtnh_lookup(merged, 2.5, 0.2, 0.1, 0.05 - h, 0.1)[1]) / (2 * h)
    assert float(grad) == pytest.approx(float(fd), rel=1e-5)


# Elongated patches (g = 5-10, flange contact): creep curves saturate at small normalised
# creepages (spin near chi = 0.1 at g = 9), pure spin and spin-dominated points included.
ELONGATED_POINTS = [  # (g, psi, xi_n, eta_n, chi)
    (9.0, -0.5, 0.0, 0.0, 0.03),
    (9.0, -0.5, 0.0, 0.0, -0.08),
    (9.0, -0.5, 0.0, 0.0, 0.2),
    (9.0, -0.5, 0.1, -0.05, 0.06),
    (9.0, -0.5, -0.05, 0.12, -0.1),
    (9.0, -0.5, 0.08, 0.03, 0.0),
    (7.25, 0.3, 0.0, 0.0, -0.06),
    (7.25, 0.3, 0.15, 0.05, 0.12),
    (7.25, 0.3, -0.02, -0.1, 0.05),
]


def test_shipped_extended_table_elongated_patches():
    """The shipped extended table against fresh exact solves (its own solver settings) on
    elongated patches between its g and psi nodes: |df_x|, |df_y| <= 0.03 and |dm_z| <= 0.04
    (the table of 2026-12-14, on unscaled axes, was off by up to 0.2 in f_y here)."""
    from wheelrail_jax.tables import DEFAULT_SETTINGS

    path = SHIPPED / "kbtnh_extended_exact.npz"
    if not path.is_file() or not _exact_available():
        pytest.skip("shipped extended table or exact solver not available")
    table = load_table(path)
    points = np.array(ELONGATED_POINTS)
    for g, psi in sorted({(p[0], p[1]) for p in ELONGATED_POINTS}):
        rows = points[(points[:, 0] == g) & (points[:, 1] == psi)]
        fun = shape_solver("exact", g, psi, DEFAULT_SETTINGS["exact"], Material())
        direct = np.asarray(fun(jnp.asarray(rows[:, 2:])))
        fx, fy, mz, clipped = kbtnh_lookup(table, g, psi, *rows[:, 2:].T)
        assert not np.any(np.asarray(clipped))
        err = np.abs(np.stack([fx, fy, mz], axis=-1) - direct)
        assert np.all(err[:, :2] <= 0.03) and np.all(err[:, 2] <= 0.04), (g, psi, err)


def test_alpha_blend_keeps_full_slip_magnitude(small_table):
    """Between alpha nodes the tangential force keeps the interpolated magnitude: at full
    slip without spin |f| stays 1 within the solver's discretisation (a straight chord
    between nodes 30 degrees apart would lose up to 3.4 %), and the direction follows the
    exact solution (FASTSIM at the same point)."""
    g, psi, v, chi = 2.0, 0.0, 3.0 * (1.0 - 1e-12), 0.0  # the last v node, inside
    alpha = np.radians(np.linspace(0.0, 30.0, 7))
    xi, eta = v * np.cos(alpha), v * np.sin(alpha)
    fx, fy, mz, clipped = kbtnh_lookup(small_table, g, psi, xi, eta, chi)
    assert not np.any(np.asarray(clipped))
    mag = np.hypot(np.asarray(fx), np.asarray(fy))
    nodes = np.hypot(*np.asarray(small_table.values)[1, 1, 3, 3:5, 0, :2].T)
    assert np.all(np.abs(mag - np.interp(alpha, [0.0, np.radians(30.0)], nodes)) < 1e-9)
    direct = _solve("fastsim", g, psi, np.stack([xi, eta, 0 * xi], axis=-1))
    assert np.max(np.abs(np.stack([fx, fy], axis=-1) - direct[:, :2])) < 0.01
