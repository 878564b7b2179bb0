"""KBTNH benchmark and accuracy report.

    python scripts/bench_kbtnh.py --table tables/kbtnh_extended_exact.npz \
        [--baseline OTHER.npz] [--shapes 40] [--creep 8] [--cache /tmp/kbtnh_refs.npz]

Prints, all measured in this process:
1. solver milliseconds per case (the reference settings and FASTSIM as a baseline) for one
   shape's creepage batch, which shares the patch set-up;
2. each table's full generation time (recorded in its metadata while it was generated);
3. interpolation nanoseconds per point at batch 1024 (value and gradient; `--lookup-only`
   prints only this);
4. **error table by g band** (0.1-1, 1-5, 5-10): each table against fresh exact solves at
   random points of CONTACT's SDEC design (the one of ../shared/.../sdec_exact_public.json):
   per shape g log-uniform in the band, psi uniform in [-0.9, 0.9]; per point 22 % pure spin
   (about Q), 18 % no spin, 60 % mixed, (xi_n, eta_n) = s (cos alpha, sin alpha) with alpha
   uniform in [0, 2 pi), chi = kappa s with |kappa| log-uniform in [0.03, 1] and a random
   sign (pure spin: chi = +-s), and the scale s set by bisection (exact solver, 16 x 16) so
   that |F|/(mu N) (pure spin: max(|F|/(mu N), |Mz|/Mz_fullslip)) hits a target uniform in
   [0.05, 0.99]: creepages from small to saturated, all sign cells. Median, p95 and max of
   |df_x|, |df_y| (= |dF|/(mu N)) and |dm_z| (= |dMz|/(mu c N)); points outside a table's
   domain are counted and left out of its statistics;
5. the older uniform design (v uniform in [0, 12], chi uniform in [-2, 2]) in the same bands;
6. with ../shared present: the solver and the tables against CONTACT's SDEC exact records;
7. with `--convergence`: the solver's grid convergence on those records.

The reference solver settings default to `tables.DEFAULT_SETTINGS["exact"]` (24 x 24,
refined along x up to 48 x 24 on elongated patches); `--own-settings` also compares each
generated (unmerged) table with fresh solves at its own settings.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import pathlib
import time

import jax
import jax.numpy as jnp
import numpy as np

import wheelrail_jax  # noqa: F401
from wheelrail_jax import Material
from wheelrail_jax.tables import (
    DEFAULT_SETTINGS,
    _creepage_batch,
    exact_grid_size,
    load_table,
    shape_solver,
    table_grid,
)
from wheelrail_jax.tangential import kbtnh_lookup, sdec_grid, sdec_semi_axes, sdec_shape

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data" / "contact-reference" / "sdec_exact_public.json"
BANDS = ((0.1, 1.0), (1.0, 5.0), (5.0, 10.0))
PLACEMENT = {"mx": 16, "my": 16, "tol": 1e-4, "batch": 8}


def _best_time(fun, *args, repeat=5, number=20):
    jax.block_until_ready(fun(*args))
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            out = fun(*args)
        jax.block_until_ready(out)
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def solver_speed(solver, settings, batch, g=1.0):
    t0 = time.perf_counter()
    fun = shape_solver(solver, g, 0.4, settings, Material())
    jax.block_until_ready(fun(jnp.asarray(batch[:8])))
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    np.asarray(fun(jnp.asarray(batch)))
    return setup, (time.perf_counter() - t0) / batch.shape[0]


def lookup_speed(table, n=1024):
    rng = np.random.default_rng(1)
    g_lo, g_hi = float(table.g[0]), float(table.g[-1])
    args = [jnp.asarray(rng.uniform(lo, hi, n)) for lo, hi in
            ((g_lo, g_hi), (-0.9, 0.9), (-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0))]
    value = jax.jit(lambda *a: kbtnh_lookup(table, *a))
    grad = jax.jit(jax.vmap(jax.grad(lambda *a: kbtnh_lookup(table, *a)[1], argnums=(2, 3, 4))))
    # Best of 30: single runs of this half-millisecond call vary by 1.5x on a shared CPU.
    return (_best_time(value, *args, repeat=30, number=50) / n,
            _best_time(grad, *args, repeat=30, number=50) / n)


def print_lookup_speed(tables):
    print("3. interpolation at batch 1024 (best of 30 runs of 50 calls):")
    for p, t in tables.items():
        t_val, t_grad = lookup_speed(t)
        print(f"  {p}: {t_val * 1e9:.0f} ns/point, gradient {t_grad * 1e9:.0f} ns/point")


def _full_slip_spin_moment(g, psi, n_grid=240):
    """Mz_fullslip/(mu c N) of pure spin about Q: int p r dA/(N c) on a fine SDEC grid."""
    a, bn, bp = (float(u) for u in sdec_semi_axes(g, psi, 1.0))
    x, y, p = sdec_grid(a, bn, bp, 1.0, n_grid, n_grid, scale_x=1.0, scale_y=1.0)
    r = np.hypot(x[None, :], y[:, None])
    return float(np.sum(p * r) / np.sum(p))


def contact_design(g_lo, g_hi, n_shapes, n_creep, seed):
    """Random shapes and creepage directions/targets of CONTACT's SDEC design (module doc)."""
    rng = np.random.default_rng(seed)
    g = np.exp(rng.uniform(np.log(g_lo), np.log(g_hi), n_shapes))
    psi = rng.uniform(-0.9, 0.9, n_shapes)
    kind = rng.choice(3, size=(n_shapes, n_creep), p=[0.22, 0.18, 0.60])  # spin, none, mixed
    alpha = rng.uniform(0.0, 2 * np.pi, (n_shapes, n_creep))
    kappa = np.exp(rng.uniform(np.log(0.03), 0.0, (n_shapes, n_creep)))
    sign = rng.choice((-1.0, 1.0), size=(n_shapes, n_creep))
    target = rng.uniform(0.05, 0.99, (n_shapes, n_creep))
    direction = np.stack([np.cos(alpha), np.sin(alpha), sign * kappa], axis=-1)
    direction[kind == 1, 2] = 0.0
    direction[kind == 0] = np.stack([0 * alpha, 0 * alpha, sign], axis=-1)[kind == 0]
    return np.stack([g, psi], axis=-1), direction, target, kind == 0


def place(shapes, direction, target, pure_spin, steps=14):
    """Scale s of each direction so that the measure hits its target (log bisection)."""
    mat = Material()
    creep = np.empty_like(direction)
    for k, (g, psi) in enumerate(shapes):
        fun = shape_solver("exact", g, psi, PLACEMENT, mat)
        m_fs = _full_slip_spin_moment(g, psi)
        lo = np.full(target.shape[1], np.log(1e-3))
        hi = np.full(target.shape[1], np.log(50.0))

        def measure(s):
            out = np.asarray(fun(jnp.asarray(direction[k] * s[:, None])))
            m = np.hypot(out[:, 0], out[:, 1])
            return np.where(pure_spin[k], np.maximum(m, np.abs(out[:, 2]) / m_fs), m)

        goal = np.minimum(target[k], 0.97 * measure(np.exp(hi)))  # reachable targets
        for _ in range(steps):
            mid = 0.5 * (lo + hi)
            above = measure(np.exp(mid)) > goal
            hi = np.where(above, mid, hi)
            lo = np.where(above, lo, mid)
        creep[k] = direction[k] * np.exp(0.5 * (lo + hi))[:, None]
    return creep


def uniform_design(g_lo, g_hi, n_shapes, n_creep, seed, v_max=12.0, chi_max=2.0):
    rng = np.random.default_rng(seed)
    shapes = np.stack([np.exp(rng.uniform(np.log(g_lo), np.log(g_hi), n_shapes)),
                       rng.uniform(-0.9, 0.9, n_shapes)], axis=-1)
    v = rng.uniform(0.0, v_max, (n_shapes, n_creep))
    alpha = rng.uniform(-np.pi, np.pi, (n_shapes, n_creep))
    chi = rng.uniform(-chi_max, chi_max, (n_shapes, n_creep))
    return shapes, np.stack([v * np.cos(alpha), v * np.sin(alpha), chi], axis=-1)


def references(shapes, creep, settings):
    mat = Material()
    return np.stack([np.asarray(shape_solver("exact", g, psi, settings, mat)(jnp.asarray(cr)))
                     for (g, psi), cr in zip(shapes, creep)])


class Cache:
    """Placed points and reference solves, stored in an .npz keyed by their inputs."""

    def __init__(self, path):
        self.path = None if path is None else pathlib.Path(path)
        self.data = {}
        if self.path is not None and self.path.is_file():
            with np.load(self.path) as f:
                self.data = {k: f[k] for k in f.files}

    def get(self, name, inputs, make):
        key = name + "_" + hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()[:12]
        if key not in self.data:
            self.data[key] = make()
            if self.path is not None:
                np.savez(self.path, **self.data)
        return self.data[key]


def errors(table, shapes, creep, ref, keep_outside=False):
    err, outside = [], 0
    for (g, psi), cr, rf in zip(shapes, creep, ref):
        fx, fy, mz, clipped = kbtnh_lookup(table, g, psi, cr[:, 0], cr[:, 1], cr[:, 2])
        inside = ~np.asarray(clipped)
        outside += int(np.sum(~inside))
        err.append(np.abs(np.stack([fx, fy, mz], axis=-1) - rf)[inside | keep_outside])
    return np.concatenate(err), outside


def _row(label, err, outside):
    med, p95, mx = (np.median(err, 0), np.percentile(err, 95, 0), np.max(err, 0))
    cells = " | ".join(f"{med[i]:.4f} / {p95[i]:.4f} / {mx[i]:.4f}" for i in range(3))
    print(f"| {label} | {err.shape[0]} | {outside} | {cells} |")


def contact_comparison(table, settings, solve=True):
    records = json.loads(SHARED.read_text())["records"]
    mat = Material()
    rows = []
    for rec in records:
        inp, out = rec["inputs"], rec["outputs"]
        a, bn, bp = (inp[k] * 1e-3 for k in ("a_mm", "b_neg_mm", "b_pos_mm"))
        n, mu = inp["N_N"], inp["mu"]
        g, psi, b, c = (float(v) for v in sdec_shape(a, bn, bp))
        pmax = 3 * n / (2 * np.pi * a * b)
        k = inp["G_MPa"] * 1e6 / (mu * pmax)
        phi = inp["phi_per_mm"] * 1e3
        # CONTACT's creepages refer to the middle of the width; the junction Q lies at
        # y0 there, so xi_Q = xi - phi y0 (eta unchanged).
        xi_q = inp["xi"] - phi * inp["y0_mm"] * 1e-3
        cr = np.array([[k * xi_q, k * inp["eta"], k * c * phi]])
        ref = np.array([out["Fx_N"] / (mu * n), out["Fy_N"] / (mu * n),
                        out["Mz_junction_Nmm"] * 1e-3 / (mu * c * n)])
        mine = (np.asarray(shape_solver("exact", g, psi, settings, mat)(jnp.asarray(cr)))[0]
                if solve else np.full(3, np.nan))
        look = kbtnh_lookup(table, g, psi, *cr[0])
        tab = np.array([float(u) for u in look[:3]])
        rows.append((np.abs(mine - ref), np.abs(tab - ref), bool(look[3]), mine))
    return rows


def _stats(name, err):
    med, p95, mx = np.median(err, axis=0), np.percentile(err, 95, axis=0), np.max(err, axis=0)
    for i, out in enumerate(("f_x", "f_y", "m_z")):
        print(f"  {name} {out}: median {med[i]:.4f}  p95 {p95[i]:.4f}  max {mx[i]:.4f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--table", default=str(ROOT / "tables" / "kbtnh_extended_exact.npz"))
    parser.add_argument("--baseline", action="append", default=[], help="more tables to compare")
    parser.add_argument("--shapes", type=int, default=40, help="random shapes per g band")
    parser.add_argument("--creep", type=int, default=8, help="random creepages per shape")
    parser.add_argument("--bands", default="0,1,2", help="g bands to check (0: 0.1-1, 1: 1-5, "
                        "2: 5-10)")
    parser.add_argument("--settings", default=None, help="JSON reference solver settings")
    parser.add_argument("--own-settings", action="store_true")
    parser.add_argument("--cache", default=None, help=".npz cache of points and references")
    parser.add_argument("--skip-speed", action="store_true")
    parser.add_argument("--skip-uniform", action="store_true")
    parser.add_argument("--skip-contact", action="store_true")
    parser.add_argument("--convergence", action="store_true")
    parser.add_argument("--lookup-only", action="store_true",
                        help="only the interpolation time (section 3)")
    args = parser.parse_args()
    settings = {**DEFAULT_SETTINGS["exact"], **json.loads(args.settings or "{}")}
    paths = [args.table] + args.baseline
    tables = {p: load_table(p) for p in paths}
    cache = Cache(args.cache)
    for p, t in tables.items():
        info = t.info
        print(f"table {p}: grid {info['grid']}, {info['cases']} cases, axes v {t.v.shape}, "
              f"chi {t.chi.shape}, creep scaling {info.get('creep_scaling', 'none')}; "
              f"generation (recorded) {info['solve_seconds_all_shapes']:.0f} s solver time = "
              f"{1e3 * info['solve_seconds_all_shapes'] / info['cases']:.2f} ms/case")
        for part in info.get("parts", []):
            print(f"  slabs g = {part['g']} from grid {part['grid']}, settings "
                  f"{part['settings']}, created {part['created_utc']}")

    if args.lookup_only:
        print_lookup_speed(tables)
        return
    if not args.skip_speed:
        print("1. solver time per case (one shape, batch of 1260 table creepages):")
        ext = table_grid("extended")
        batch = _creepage_batch(ext)
        _, fs_case = solver_speed("fastsim", {"n_strips": 64, "n_x": 64}, batch)
        print(f"  fastsim 64x64 strips, g = 1: {fs_case * 1e3:.3f} ms/case")
        for g in (1.0, 8.0):
            setup, per_case = solver_speed("exact", settings, batch, g)
            print(f"  exact {exact_grid_size(g, settings)} at g = {g:g}: {per_case * 1e3:.2f} "
                  f"ms/case (set-up + compile {setup:.1f} s)")
        print_lookup_speed(tables)

    bands = [BANDS[int(b)] for b in args.bands.split(",")]
    print(f"4. error against fresh exact solves, CONTACT's SDEC design, {args.shapes} shapes x "
          f"{args.creep} points per band; reference settings {settings}")
    print("| table | band | points | outside | f_x median / p95 / max | f_y | m_z |")
    print("|---|---|---|---|---|---|---|")
    for band in bands:
        inputs = {"band": band, "n": [args.shapes, args.creep], "seed": 11}
        shapes, direction, target, spin = contact_design(*band, args.shapes, args.creep, 11)
        creep = cache.get("creep", inputs, lambda: place(shapes, direction, target, spin))
        ref = cache.get("ref", {**inputs, "settings": settings},
                        lambda: references(shapes, creep, settings))
        for p, t in tables.items():
            err, outside = errors(t, shapes, creep, ref)
            _row(f"{pathlib.Path(p).name} | {band[0]:g}-{band[1]:g}", err, outside)
            if outside:
                _row(f"{pathlib.Path(p).name} incl. clipped | {band[0]:g}-{band[1]:g}",
                     errors(t, shapes, creep, ref, keep_outside=True)[0], outside)
            if args.own_settings and "settings" in t.info and t.info["settings"] != settings:
                own = cache.get("ref", {**inputs, "settings": t.info["settings"]},
                                lambda: references(shapes, creep, t.info["settings"]))
                _row(f"{pathlib.Path(p).name} vs own {t.info['settings']} | "
                     f"{band[0]:g}-{band[1]:g}", *errors(t, shapes, creep, own))
        mask = spin.astype(bool)
        for p, t in tables.items():
            parts = [errors(t, shapes[k:k + 1], creep[k:k + 1][:, mask[k]],
                            ref[k:k + 1][:, mask[k]])
                     for k in range(shapes.shape[0]) if mask[k].any()]
            _row(f"{pathlib.Path(p).name} pure spin only | {band[0]:g}-{band[1]:g}",
                 np.concatenate([e for e, _ in parts]), sum(o for _, o in parts))

    if not args.skip_uniform:
        print("5. uniform design (v in [0, 12], chi in [-2, 2]), 12 shapes x 32 per band:")
        print("| table | band | points | outside | f_x median / p95 / max | f_y | m_z |")
        print("|---|---|---|---|---|---|---|")
        for band in bands:
            shapes, creep = uniform_design(*band, 12, 32, 7)
            ref = cache.get("uref", {"band": band, "settings": settings},
                            lambda: references(shapes, creep, settings))
            for p, t in tables.items():
                _row(f"{pathlib.Path(p).name} | {band[0]:g}-{band[1]:g}",
                     *errors(t, shapes, creep, ref))

    if SHARED.is_file() and not args.skip_contact:
        print("6. against CONTACT SDEC exact (30 records, g 0.2-5, 64x64, |d|/(mu N), "
              "|dMz|/(mu c N) about Q):")
        for p, t in tables.items():
            rows = contact_comparison(t, settings, solve=p == paths[0])
            if p == paths[0]:
                _stats("exact solver", np.array([r[0] for r in rows]))
            inside = [r[1] for r in rows if not r[2]]
            _stats(f"{pathlib.Path(p).name} ({len(inside)} inside)", np.array(inside))
        if args.convergence:
            print("7. grid convergence of the exact solver on the CONTACT records:")
            results = {}
            for m in (16, 24, 32):
                rows = contact_comparison(tables[paths[0]], {**settings, "mx": m, "my": m,
                                                             "mx_max": m})
                results[m] = np.array([r[3] for r in rows])
                _stats(f"{m}x{m} vs CONTACT 64x64", np.array([r[0] for r in rows]))
            for m in (16, 24):
                _stats(f"{m}x{m} vs 32x32", np.abs(results[m] - results[32]))


if __name__ == "__main__":
    main()
