"""KBTNH tables: the file format, loading/saving and the generation driver (paper §6.2, Tab. 2).

A table holds the normalised creep forces f_x = F_x/(mu N), f_y = F_y/(mu N) and the spin moment
m_z = M_z/(mu c N) about the junction point Q of SDEC patches (see
`wheelrail_jax.tangential._sdec` for the patch, psi and the normalisation rho = G c/p_max) on a
5-D grid (g, psi, v, alpha, chi), with xi_n = v cos(alpha), eta_n = v sin(alpha). Only
xi_n >= 0 (alpha in [-pi/2, pi/2]) and chi >= 0 are stored; the rest follows from the
symmetries of Tab. 3 (`wheelrail_jax.tangential.kbtnh_lookup`).

A table may store its creepage axes in **scaled** units (`format_version` 2): the v and chi
axes then hold u_v = k_v(g) v and u_chi = k_chi(g) chi, with per-g factors from Kalker's linear
coefficients (`creep_scales`), k_v = sqrt(c11 c22)(g)/sqrt(c11 c22)(1) and
k_chi = hypot(c23, c33)(g)/hypot(c23, c33)(1). An elongated patch (g = 10: c11 about 3x,
c23 about 10x the g = 1 values) saturates at much smaller normalised creepages than a round
one; in scaled units the creep curves of all shapes bend over the same nodes, so one tensor
grid resolves them all and the interpolation across g compares like with like.

File format (`numpy.savez_compressed`, `.npz`), `format_version` 1 (unscaled) or 2 (scaled):

| key | content |
|---|---|
| `format_version` | int, 1 or 2 |
| `g`, `psi`, `v`, `alpha`, `chi` | 1-D ascending grid axes (alpha in rad; v, chi scaled in version 2) |
| `v_scale`, `chi_scale` | version 2 only: (n_g,) factors k_v, k_chi at the g nodes (linear in g between) |
| `values` | (n_g, n_psi, n_v, n_alpha, n_chi, 3) float64: f_x, f_y, m_z (forces on the wheel) |
| `poisson_ratio` | float, nu of the generating solver (the normalised problem depends on nu) |
| `metadata` | JSON string: normalisation, material, solver and settings, grid name, timing, versions |
"""

from __future__ import annotations

import functools
import hashlib
import json
import pathlib
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "FORMAT_VERSION",
    "PAPER_GRID",
    "EXTENDED_GRID",
    "KbtnhTable",
    "load_table",
    "save_table",
    "table_grid",
    "grid_scaling",
    "creep_scales",
    "shape_solver",
    "generate_table",
    "merge_tables",
]

FORMAT_VERSION = 2
AXES = ("g", "psi", "v", "alpha", "chi")
OUTPUTS = ("f_x", "f_y", "m_z")

# Tab. 2 of the paper.
PAPER_GRID = {
    "g": (0.2, 0.5, 0.75, 1.0, 2.0, 3.0, 4.0, 5.0),
    "psi": (-0.9, -0.8, -0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6, 0.8, 0.9),
    "v": (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.7, 0.9, 1.1, 1.4, 1.7, 2.0, 2.5, 3.0, 3.5, 4.0,
          5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 12.0),
    "alpha": tuple(np.pi * k / 6.0 for k in range(-3, 4)),
    "chi": (0.0, 0.25, 0.5, 1.0, 1.25, 1.5, 1.75, 2.0),
}

# Extended domain: g from 0.1 to 10 (the paper's conclusions ask for g > 5; flange contact of
# the curve simulation, Fig. 21, has g = 5-10) with the paper's psi and alpha axes and scaled
# creepage axes (`creep_scales`): v and chi nodes dense where the creep curves bend
# (u < 2), sparse towards full slip, and chi up to 20 in scaled units, which is normalised
# chi >= 2.5 at every g (flange spin).
EXTENDED_GRID = {
    "g": (0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.5, 8.0, 10.0),
    "psi": PAPER_GRID["psi"],
    "v": (0.0, 0.1, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0, 1.3, 1.7, 2.2, 3.0, 4.5, 7.0, 12.0),
    "alpha": PAPER_GRID["alpha"],
    "chi": (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.5, 7.0, 12.0, 20.0),
    "creep_scaling": "kalker",
}

SCALINGS = ("none", "kalker")

_GRIDS = {"paper": PAPER_GRID, "extended": EXTENDED_GRID}

# Nominal patch used to generate the normalised table (the result does not depend on it).
_NOMINAL_C = 5e-3
_NOMINAL_N = 1e4
_NOMINAL_MU = 0.3

DEFAULT_SETTINGS = {
    "fastsim": {"n_strips": 64, "n_x": 64},
    # mx_max > mx refines the grid along x on elongated patches (`exact_grid_size`).
    "exact": {"mx": 24, "my": 24, "tol": 1e-5, "batch": 8, "mx_max": 48},
}


class KbtnhTable(eqx.Module):
    """A KBTNH table: grid axes and values as array leaves (differentiable, jit-friendly).

    **Arguments:**

    - `g`, `psi`, `v`, `alpha`, `chi`: 1-D ascending axes (alpha [rad]).
    - `values`: (n_g, n_psi, n_v, n_alpha, n_chi, 3): f_x, f_y, m_z.
    - `poisson_ratio` (static float): nu of the generating solver.
    - `metadata` (static JSON string): provenance.
    - `v_scale`, `chi_scale`: (n_g,) creepage scale factors at the g nodes when the v and chi
      axes are scaled (format 2), or None (axes in normalised units).
    """

    g: jax.Array
    psi: jax.Array
    v: jax.Array
    alpha: jax.Array
    chi: jax.Array
    values: jax.Array
    poisson_ratio: float = eqx.field(static=True)
    metadata: str = eqx.field(static=True, default="{}")
    v_scale: jax.Array | None = None
    chi_scale: jax.Array | None = None

    def __check_init__(self):
        if isinstance(self.values, jax.core.Tracer):
            return
        if (self.v_scale is None) != (self.chi_scale is None):
            raise ValueError("table needs both v_scale and chi_scale, or neither")
        if self.v_scale is not None and not isinstance(self.v_scale, jax.core.Tracer):
            n_g = int(np.size(self.g))
            for name in ("v_scale", "chi_scale"):
                k = np.asarray(getattr(self, name))
                if k.shape != (n_g,) or not np.all(np.isfinite(k) & (k > 0)):
                    raise ValueError(f"table {name} must be ({n_g},) positive, got {k.shape}")
        shape = tuple(int(np.shape(getattr(self, k))[-1]) for k in AXES) + (3,)
        if tuple(np.shape(self.values)) != shape:
            raise ValueError(f"table values have shape {np.shape(self.values)}, axes need {shape}")
        for k in AXES:
            ax = np.asarray(getattr(self, k))
            # v and chi may be per g slab, (n_g, n), in scaled units (`merge_tables`).
            per_slab = k in ("v", "chi") and ax.ndim == 2 and self.v_scale is not None
            if per_slab and ax.shape[0] != shape[0]:
                raise ValueError(f"table axis {k!r} per g slab needs {shape[0]} rows")
            if not (ax.ndim == 1 or per_slab) or ax.shape[-1] < 2 or not np.all(
                    np.diff(ax, axis=-1) > 0):
                raise ValueError(f"table axis {k!r} must be 1-D (v, chi: or one row per g), "
                                 "ascending, >= 2 points")
        if np.ndim(self.v) != np.ndim(self.chi):
            raise ValueError("table axes v and chi must both be 1-D or both per g slab")
        if not np.all(np.isfinite(np.asarray(self.values))):
            raise ValueError("table values contain NaN or inf")

    @property
    def info(self) -> dict:
        """The metadata as a dict."""
        return json.loads(self.metadata)


def _grid_dict(grid) -> dict:
    if isinstance(grid, str):
        if grid not in _GRIDS:
            raise ValueError(f"unknown grid {grid!r}; choose one of {sorted(_GRIDS)}")
        grid = _GRIDS[grid]
    return grid


def grid_scaling(grid) -> str:
    """The creepage scaling of a grid: its optional "creep_scaling" entry, "none" (v and chi
    axes in normalised units, the default) or "kalker" (scaled units, `creep_scales`)."""
    scaling = _grid_dict(grid).get("creep_scaling", "none")
    if scaling not in SCALINGS:
        raise ValueError(f"unknown creep_scaling {scaling!r}; choose one of {SCALINGS}")
    return scaling


def creep_scales(g, scaling, poisson_ratio):
    """Creepage scale factors (k_v, k_chi) at the shapes `g` (numpy, host side).

    "kalker": k_v = sqrt(c11 c22)(g)/sqrt(c11 c22)(1), k_chi = hypot(c23, c33)(g)/hypot(c23,
    c33)(1), Kalker's linear coefficients at `poisson_ratio`: the initial slopes of the creep
    force (c11, c22) and of the spin force and moment (c23, c33) relative to a round patch,
    so that u = k v reaches full slip near the same u for every g. "none": ones.
    """
    g = np.asarray(g, dtype=float)
    if scaling == "none":
        return np.ones_like(g), np.ones_like(g)
    if scaling != "kalker":
        raise ValueError(f"unknown creep_scaling {scaling!r}; choose one of {SCALINGS}")
    from .tangential._kalker import kalker_coefficients

    def raw(x):
        c11, c22, c23, c33 = (np.asarray(c) for c in kalker_coefficients(x, poisson_ratio))
        return np.sqrt(c11 * c22), np.hypot(c23, c33)

    kv, kc = raw(g)
    kv1, kc1 = raw(np.ones(1))
    return kv / kv1[0], kc / kc1[0]


def table_grid(grid) -> dict:
    """The grid axes as float arrays: `grid` is "paper" (Tab. 2), "extended" or a dict of the
    five axes (and optionally "creep_scaling", see `grid_scaling`)."""
    grid = _grid_dict(grid)
    grid_scaling(grid)
    out = {}
    for k in AXES:
        if k not in grid:
            raise ValueError(f"grid lacks axis {k!r}")
        ax = np.asarray(grid[k], dtype=float)
        if ax.ndim != 1 or ax.size < 2 or not np.all(np.diff(ax) > 0):
            raise ValueError(f"grid axis {k!r} must be 1-D, ascending, >= 2 points")
        out[k] = ax
    if out["g"][0] <= 0 or out["v"][0] < 0 or out["chi"][0] < 0:
        raise ValueError("grid needs g > 0, v >= 0 and chi >= 0")
    if out["psi"][0] <= -1 or out["psi"][-1] >= 1:
        raise ValueError("grid needs |psi| < 1")
    if out["alpha"][0] < -np.pi / 2 - 1e-12 or out["alpha"][-1] > np.pi / 2 + 1e-12:
        raise ValueError("grid needs alpha within [-pi/2, pi/2] (xi_n >= 0)")
    return out


def save_table(table: KbtnhTable, path) -> pathlib.Path:
    """Write `table` to a compressed `.npz` file (format above); returns the path."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {k: np.asarray(getattr(table, k)) for k in AXES}
    version = 1
    if table.v_scale is not None:
        version = FORMAT_VERSION
        arrays.update(v_scale=np.asarray(table.v_scale), chi_scale=np.asarray(table.chi_scale))
    np.savez_compressed(
        path, format_version=np.int64(version), values=np.asarray(table.values),
        poisson_ratio=np.float64(table.poisson_ratio), metadata=np.str_(table.metadata), **arrays,
    )
    return path


def load_table(path) -> KbtnhTable:
    """Read a table written by `save_table`; malformed files raise ValueError."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise OSError(f"table file {path} not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            content = {k: data[k] for k in data.files}
    except Exception as err:  # zip/npy errors of many kinds
        raise ValueError(f"{path} is not a KBTNH table file: {err}") from err
    missing = [k for k in (*AXES, "values", "format_version", "poisson_ratio", "metadata")
               if k not in content]
    if missing:
        raise ValueError(f"{path} lacks {missing}")
    version = int(content["format_version"])
    if version not in (1, FORMAT_VERSION):
        raise ValueError(f"{path}: table format {version}, this library reads 1 to "
                         f"{FORMAT_VERSION}")
    scales = {}
    if version >= 2:
        if "v_scale" not in content or "chi_scale" not in content:
            raise ValueError(f"{path} lacks ['v_scale', 'chi_scale'] (format {version})")
        scales = {k: jnp.asarray(content[k], dtype=float) for k in ("v_scale", "chi_scale")}
    return KbtnhTable(
        **{k: jnp.asarray(content[k], dtype=float) for k in AXES},
        values=jnp.asarray(content["values"], dtype=float),
        poisson_ratio=float(content["poisson_ratio"]),
        metadata=str(content["metadata"]),
        **scales,
    )


def _creepage_batch(axes, v_scale=1.0, chi_scale=1.0):
    """Normalised creepages (n_v n_alpha n_chi, 3): xi_n, eta_n, chi in table order, for a
    shape whose scale factors are `v_scale`, `chi_scale` (axes in scaled units)."""
    v, al, chi = np.meshgrid(axes["v"] / v_scale, axes["alpha"], axes["chi"] / chi_scale,
                             indexing="ij")
    return np.stack([v * np.cos(al), v * np.sin(al), chi], axis=-1).reshape(-1, 3)


def exact_grid_size(g: float, settings: dict) -> tuple[int, int]:
    """Solver grid (mx, my) of the exact solver on a shape g = a/b.

    mx = settings["mx"] on round and wide patches; on elongated ones (g > 1) the elements
    along the rolling direction are refined as mx g^(1/3), rounded to a multiple of 4 and
    capped at settings["mx_max"] (default mx: no refinement). At g = 5-10 the 24 x 24 grid
    has up to 3-4 % of mu N discretisation error in f_y and m_z against 64 x 32, 48 x 24 under
    0.8 % (measured, tables/README.md).
    """
    mx, my = int(settings["mx"]), int(settings["my"])
    mx_max = int(settings.get("mx_max", mx))
    if g > 1.0 and mx_max > mx:
        mx = min(mx_max, max(mx, 4 * int(round(mx * g ** (1.0 / 3.0) / 4.0))))
    return mx, my


def shape_solver(solver: str, g: float, psi: float, settings: dict, material):
    """A function mapping normalised creepages (B, 3) -> (f_x, f_y, m_z) (B, 3) on one shape.

    The shape (g, psi) is built at a nominal size (c = 5 mm, N = 10 kN, mu = 0.3) with the
    material's G and nu; by similarity (see `_sdec`) the normalised result is independent of
    that choice. `solver` is "fastsim" (strip-wise FASTSIM, elliptic bound, three
    flexibilities of the equivalent ellipse a, b) or "exact" (`wheelrail_jax.rolling`).
    """
    from .tangential._sdec import sdec_denormalise, sdec_rho, sdec_semi_axes

    a, b_neg, b_pos = (float(x) for x in sdec_semi_axes(g, psi, _NOMINAL_C))
    n, mu, c = _NOMINAL_N, _NOMINAL_MU, _NOMINAL_C
    rho = float(sdec_rho(a, b_neg, b_pos, n, material.shear_modulus))
    scale = mu * n

    if solver == "fastsim":
        from .tangential._fastsim import fastsim_flexibilities
        from .tangential._sdec import sdec_strips

        strips = sdec_strips(a, b_neg, b_pos, n, settings["n_strips"])
        flex = fastsim_flexibilities(a, 0.5 * (b_neg + b_pos), material)
        return lambda cr: _fastsim_batch(strips, flex, rho, cr, n_x=settings["n_x"])
    if solver == "exact":
        from .tangential._sdec import sdec_exact_solver

        mx, my = exact_grid_size(float(g), settings)
        options = {k: v for k, v in settings.items() if k not in ("batch", "mx_max", "mx", "my")}
        solve = sdec_exact_solver(a, b_neg, b_pos, n, mu, material, mx=mx, my=my, **options)
        # Small batches per device: the vmapped Newton iterations run in lockstep until the
        # slowest case of a batch converges, and neighbours in table order are alike.
        size = int(settings.get("batch", 8)) * len(jax.local_devices())

        def batch(cr):
            cr = np.asarray(cr)
            out = []
            for k in range(0, cr.shape[0], size):
                part = cr[k:k + size]
                pad = size - part.shape[0]
                part = np.concatenate([part, np.repeat(part[-1:], pad, axis=0)])
                sharded, _ = _shard_rows(np.asarray(sdec_denormalise(
                    part[:, 0], part[:, 1], part[:, 2], rho, mu, c)).T)
                fx, fy, mz = solve(sharded[:, 0], sharded[:, 1], sharded[:, 2])
                res = np.stack([fx / scale, fy / scale, mz / (scale * c)], axis=-1)
                out.append(res[: size - pad])
            return np.concatenate(out)

        return batch
    raise ValueError(f"unknown solver {solver!r}; choose 'fastsim' or 'exact'")


@functools.partial(jax.jit, static_argnames="n_x")
def _fastsim_batch(strips, flex, rho, creep, *, n_x):
    """Normalised FASTSIM on one SDEC shape for a batch of normalised creepages (B, 3)."""
    from .tangential._fastsim import fastsim_strips
    from .tangential._sdec import sdec_denormalise

    mu, c, scale = _NOMINAL_MU, _NOMINAL_C, _NOMINAL_MU * _NOMINAL_N

    def one(cr):
        xi, eta, phi = sdec_denormalise(cr[0], cr[1], cr[2], rho, mu, c)
        fx, fy, mz = fastsim_strips(*strips, xi, eta, phi, mu, flex, n_x=n_x)
        return jnp.stack([fx / scale, fy / scale, mz / (scale * c)])

    return jax.vmap(one)(creep)


def _shard_rows(array):
    """Place a (B, ...) array on all local devices, split along B (padded by repeating the
    last row to a multiple of the device count); returns (array, B)."""
    devices = jax.local_devices()
    rows = array.shape[0]
    if len(devices) == 1:
        return jnp.asarray(array), rows
    pad = (-rows) % len(devices)
    if pad:
        array = np.concatenate([array, np.repeat(array[-1:], pad, axis=0)])
    mesh = jax.sharding.Mesh(np.array(devices), ("batch",))
    sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("batch"))
    return jax.device_put(jnp.asarray(array), sharding), rows


def _sharded(fun, batch):
    """Run a batched `fun` on `batch` (B, 3), split over all local devices."""
    array, rows = _shard_rows(np.asarray(batch))
    return np.asarray(fun(array))[:rows]


def _solver_source_hash(solver: str) -> str:
    """SHA-256 (16 hex digits) of the generating solver's source files: a table records the
    code that made it, and chunks of an older solver are not reused."""
    here = pathlib.Path(__file__).resolve().parent
    files = [here / "tangential" / "_sdec.py"]
    if solver == "fastsim":
        files.append(here / "tangential" / "_fastsim.py")
    else:
        files.extend(sorted((here / "rolling").glob("*.py")))
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _settings_key(axes, solver, settings, material, source_hash, scaling="none") -> str:
    """Hash of what a shape's chunk depends on (not the g, psi axes: grids sharing the
    creepage axes and their scaling share chunks)."""
    extra = {} if scaling == "none" else {"creep_scaling": scaling}
    blob = json.dumps(
        {"axes": {k: axes[k].tolist() for k in ("v", "alpha", "chi")}, "solver": solver, **extra,
         "settings": settings, "source": source_hash,
         "G": float(material.shear_modulus), "nu": float(material.poisson_ratio)},
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


# Settings a solver accepts: name -> (type, low, high). Exact: the grid, the batch size per
# device and the fields of `rolling.SolverSettings`.
SETTING_RULES = {
    "fastsim": {"n_strips": (int, 4, 2048), "n_x": (int, 4, 2048)},
    "exact": {"mx": (int, 8, 512), "my": (int, 8, 512), "mx_max": (int, 8, 1024),
              "batch": (int, 1, 4096), "tol": (float, 1e-14, 0.1),
              "max_newton": (int, 1, 1000), "krylov_dim": (int, 1, 500),
              "krylov_rtol": (float, 1e-14, 1.0), "slip_split": (float, 0.0, 1e6),
              "newton_chunk": (int, 1, 1000), "reorthogonalise": (bool, 0, 1),
              "max_halvings": (int, 0, 100), "spin_offset": (float, -1.0, 1.0)},
}


def check_table_settings(solver: str, settings) -> dict:
    """`DEFAULT_SETTINGS[solver]` updated with `settings`, checked before any work.

    **Raises** `ValueError` naming the key for an unknown key (with the accepted ones), a
    value of the wrong type (integers must be whole numbers, booleans true/false) or out of
    range (`SETTING_RULES`).
    """
    if solver not in DEFAULT_SETTINGS:
        raise ValueError(f"unknown solver {solver!r}; choose one of {sorted(DEFAULT_SETTINGS)}")
    if settings is None:
        settings = {}
    if not isinstance(settings, dict):
        raise ValueError(f"settings must be a mapping of names to values, got {settings!r}")
    rules = SETTING_RULES[solver]
    merged = dict(DEFAULT_SETTINGS[solver])
    for key, value in settings.items():
        if key not in rules:
            raise ValueError(f"setting {key!r} is not a setting of the {solver} solver; "
                             f"accepted: {', '.join(sorted(rules))}")
        kind, low, high = rules[key]
        if kind is bool:
            if not isinstance(value, bool):
                raise ValueError(f"setting {key!r} must be true or false, got {value!r}")
        else:
            number = value if isinstance(value, (int, float)) and not isinstance(
                value, bool) else None
            if number is None or not np.isfinite(number):
                raise ValueError(f"setting {key!r} must be a finite number, got {value!r}")
            if kind is int:
                if float(number) != int(number):
                    raise ValueError(f"setting {key!r} must be a whole number, got {value!r}")
                number = int(number)
            if not low <= number <= high:
                raise ValueError(f"setting {key!r} must lie in [{low:g}, {high:g}], got "
                                 f"{value!r}")
            value = kind(number)
        merged[key] = value
    return merged


def generate_table(
    grid="paper", solver="fastsim", output=None, *, settings=None, material=None,
    chunk_dir=None, progress=True,
) -> KbtnhTable:
    """Generate a KBTNH table by solving the SDEC tangential problem at every grid point.

    Work is split per shape (g, psi): each shape's creepage batch (n_v n_alpha n_chi points)
    shares the patch and the solver set-up, runs on all local devices, and is saved to
    `chunk_dir` as soon as it is done. A rerun with the same grid, solver, settings and
    material skips the finished shapes (resumable after interruption).

    **Arguments:**

    - `grid`: "paper" (Tab. 2), "extended" or a dict of the five axes.
    - `solver`: "fastsim" or "exact"; `settings`: solver settings (defaults
      `DEFAULT_SETTINGS[solver]`); `material`: `Material` (default: the paper's).
    - `output`: `.npz` path to write (optional); `chunk_dir`: folder for per-shape chunks
      (default: `<output>.chunks`, or no chunks without `output`).
    - `progress`: show a tqdm progress bar.

    **Returns:** the `KbtnhTable`.
    """
    from .materials import Material

    material = Material() if material is None else material
    axes = table_grid(grid)
    scaling = grid_scaling(grid)
    if solver not in DEFAULT_SETTINGS:
        raise ValueError(f"unknown solver {solver!r}; choose one of {sorted(DEFAULT_SETTINGS)}")
    settings = check_table_settings(solver, settings)
    # Hash the solver's source now: it is imported (and frozen) by the first shape.
    source_hash = _solver_source_hash(solver)
    key = _settings_key(axes, solver, settings, material, source_hash, scaling)
    if chunk_dir is None and output is not None:
        chunk_dir = pathlib.Path(str(output) + ".chunks")
    if chunk_dir is not None:
        chunk_dir = pathlib.Path(chunk_dir)
        chunk_dir.mkdir(parents=True, exist_ok=True)
    v_scale, chi_scale = creep_scales(axes["g"], scaling, float(material.poisson_ratio))
    ng, npsi = axes["g"].size, axes["psi"].size
    shape_out = (axes["v"].size, axes["alpha"].size, axes["chi"].size, 3)
    values = np.zeros((ng, npsi) + shape_out)
    # Largest g first: the elongated shapes (the slowest) are done, and can be checked, first.
    shapes = [(i, j) for i in reversed(range(ng)) for j in range(npsi)]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(shapes), desc=f"KBTNH {solver}", unit="shape")
    t0 = time.perf_counter()
    computed, solve_seconds, solve_total = 0, 0.0, 0.0
    for i, j in shapes:
        name = f"{key}_g{axes['g'][i]:.6g}_psi{axes['psi'][j]:+.6g}.npz"
        chunk = None if chunk_dir is None else chunk_dir / name
        if chunk is not None and chunk.is_file():
            with np.load(chunk) as done:
                values[i, j] = done["values"]
                solve_total += float(done["seconds"])
        else:
            ts = time.perf_counter()
            fun = shape_solver(solver, axes["g"][i], axes["psi"][j], settings, material)
            batch = _creepage_batch(axes, v_scale[i], chi_scale[i])
            if solver == "exact":
                out = np.asarray(fun(batch)).reshape(shape_out)
            else:
                out = _sharded(fun, batch).reshape(shape_out)
            if not np.all(np.isfinite(out)):
                raise RuntimeError(f"solver returned non-finite values at g={axes['g'][i]}, "
                                   f"psi={axes['psi'][j]}")
            values[i, j] = out
            seconds = time.perf_counter() - ts
            solve_seconds += seconds
            solve_total += seconds
            computed += 1
            if chunk is not None:
                tmp = chunk.with_name(chunk.stem + ".tmp.npz")
                np.savez(tmp, values=out, seconds=np.float64(seconds))
                tmp.replace(chunk)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    from . import __version__

    metadata = {
        "kind": "KBTNH (SDEC, paper eq. 52-56)",
        "outputs": "f_x = Fx/(mu N), f_y = Fy/(mu N), m_z = Mz/(mu c N); on the wheel; Mz about Q",
        "normalisation": "xi_n = rho xi/(mu c), eta_n = rho eta/(mu c), chi = rho phi/mu, "
        "rho = G c/p_max = 2 pi G c^3/(3 N), c = sqrt(a b), p_max = 3N/(2 pi a b); "
        "xi_n = v cos(alpha), eta_n = v sin(alpha); creepages about the junction point Q",
        "shape": "g = a/b, psi = (b_pos - b_neg)/(b_pos + b_neg), b_pos on the gauge side (+y_c)",
        "grid": grid if isinstance(grid, str) else "custom",
        "solver": solver,
        "settings": settings,
        "solver_source_sha256": source_hash,
        **({"solver_grids_by_g": {f"{g:g}": exact_grid_size(float(g), settings)
                                  for g in axes["g"]}} if solver == "exact" else {}),
        "shear_modulus_Pa": float(material.shear_modulus),
        "poisson_ratio": float(material.poisson_ratio),
        "nominal_patch": {"c_m": _NOMINAL_C, "N_N": _NOMINAL_N, "mu": _NOMINAL_MU},
        "creep_scaling": scaling,
        "g_nodes": axes["g"].tolist(),
        "cases": int(ng * npsi * np.prod(shape_out[:3])),
        "shapes_computed_this_run": computed,
        "solve_seconds_this_run": round(solve_seconds, 2),
        "solve_seconds_all_shapes": round(solve_total, 2),
        "wall_seconds_this_run": round(time.perf_counter() - t0, 2),
        "devices": [str(d) for d in jax.local_devices()],
        "library_version": __version__,
        "jax_version": jax.__version__,
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    table = KbtnhTable(
        **{k: jnp.asarray(axes[k]) for k in AXES}, values=jnp.asarray(values),
        poisson_ratio=float(material.poisson_ratio), metadata=json.dumps(metadata),
        **({} if scaling == "none" else
           {"v_scale": jnp.asarray(v_scale), "chi_scale": jnp.asarray(chi_scale)}),
    )
    if output is not None:
        save_table(table, output)
    return table


def _pad_axis(knots, values, axis, size):
    """Insert nodes at the midpoints of the widest intervals of `knots` until it has `size`
    nodes; `values` gets the linearly interpolated entries along `axis`, so the multilinear
    interpolant of the slab is unchanged."""
    knots = np.asarray(knots, dtype=float)
    while knots.size < size:
        k = int(np.argmax(np.diff(knots)))
        mid = 0.5 * (np.take(values, [k], axis=axis) + np.take(values, [k + 1], axis=axis))
        values = np.concatenate([np.take(values, np.arange(k + 1), axis=axis), mid,
                                 np.take(values, np.arange(k + 1, knots.size), axis=axis)],
                                axis=axis)
        knots = np.insert(knots, k + 1, 0.5 * (knots[k] + knots[k + 1]))
    return knots, values


def merge_tables(parts) -> KbtnhTable:
    """Combine the g slabs of several tables into one table with per-slab creepage axes.

    Used to regenerate only part of a table (e.g. the elongated shapes g > 5 on scaled axes
    and a finer solver grid) and keep the rest.

    **Arguments:** `parts`: sequence of `(table, g_min, g_max)`, the slabs of each table with
    g_min <= g <= g_max; the g ranges must not overlap, and all tables need the same psi and
    alpha axes and Poisson ratio.

    Slabs of unscaled tables get Kalker's scale factors at their g (`creep_scales`) and their
    axes are converted to scaled units, so all slabs are blended in g at the same scaled
    creepage. Slabs with fewer v or chi nodes are padded by inserting midpoints with
    linearly interpolated values (`_pad_axis`), which leaves their interpolant unchanged.

    **Returns:** the `KbtnhTable` (format 2, v and chi of shape (n_g, n)).
    """
    slabs = []
    first = parts[0][0]
    for table, g_min, g_max in parts:
        if not (np.array_equal(np.asarray(table.psi), np.asarray(first.psi))
                and np.array_equal(np.asarray(table.alpha), np.asarray(first.alpha))):
            raise ValueError("merged tables need the same psi and alpha axes")
        if table.poisson_ratio != first.poisson_ratio:
            raise ValueError("merged tables need the same Poisson ratio")
        g = np.asarray(table.g)
        info = table.info  # one dict per part: slabs of a part share it
        if table.v_scale is None:
            kv, kc = creep_scales(g, "kalker", table.poisson_ratio)
        else:
            kv, kc = np.asarray(table.v_scale), np.asarray(table.chi_scale)
        for i in np.flatnonzero((g >= g_min) & (g <= g_max)):
            v = np.asarray(table.v)
            chi = np.asarray(table.chi)
            v = v[i] if v.ndim == 2 else v * (kv[i] if table.v_scale is None else 1.0)
            chi = chi[i] if chi.ndim == 2 else chi * (kc[i] if table.v_scale is None else 1.0)
            slabs.append((float(g[i]), kv[i], kc[i], v, chi, np.asarray(table.values[i]), info))
    slabs.sort(key=lambda slab: slab[0])
    g_nodes = np.array([slab[0] for slab in slabs])
    if g_nodes.size < 2 or not np.all(np.diff(g_nodes) > 0):
        raise ValueError(f"merged g slabs must be distinct and at least two, got {g_nodes}")
    n_v = max(slab[3].size for slab in slabs)
    n_chi = max(slab[4].size for slab in slabs)
    v_rows, chi_rows, values = [], [], []
    for _, _, _, v, chi, vals, _ in slabs:
        v, vals = _pad_axis(v, vals, 1, n_v)
        chi, vals = _pad_axis(chi, vals, 3, n_chi)
        v_rows.append(v)
        chi_rows.append(chi)
        values.append(vals)
    sources = []
    for g, _, _, _, _, vals, info in slabs:
        if not (sources and sources[-1]["info"] is info):
            sources.append({"g": [], "cases": 0, "info": info})
        sources[-1]["g"].append(g)
        sources[-1]["cases"] += int(np.prod(vals.shape[:4]))
    metadata = {
        **{k: first.info[k] for k in ("kind", "outputs", "normalisation", "shape")
           if k in first.info},
        "grid": "merged",
        "creep_scaling": "kalker",
        "per_slab_axes": True,
        "poisson_ratio": first.poisson_ratio,
        "cases": int(sum(src["cases"] for src in sources)),
        # Each part's solver time in proportion to the cases taken from it.
        "solve_seconds_all_shapes": round(sum(
            src["info"].get("solve_seconds_all_shapes", 0.0) * src["cases"]
            / src["info"].get("cases", src["cases"]) for src in sources), 2),
        "parts": [{"g": src["g"], "cases_used": src["cases"], **src["info"]} for src in sources],
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    return KbtnhTable(
        g=jnp.asarray(g_nodes), psi=first.psi, v=jnp.asarray(np.stack(v_rows)),
        alpha=first.alpha, chi=jnp.asarray(np.stack(chi_rows)),
        values=jnp.asarray(np.stack(values)), poisson_ratio=first.poisson_ratio,
        metadata=json.dumps(metadata),
        v_scale=jnp.asarray(np.array([slab[1] for slab in slabs])),
        chi_scale=jnp.asarray(np.array([slab[2] for slab in slabs])),
    )
