"""Extra `wheelrail creep` models on SDEC patches: `exact`, `fastsim`, `kbtnh`.

Input keys (SI): `a_m` (semi-axis along the rolling direction), `b_neg_m`, `b_pos_m` (lateral
semi-axes below and above the junction line y_c = 0; y_c points from the field side to the
gauge side), `normal_force_N`, `xi`, `eta`, `phi_per_m`, `mu`, `shear_modulus_Pa` and, for
`exact` and `fastsim`, `poisson_ratio`. An ellipse is b_neg_m = b_pos_m. The junction point
(x = 0, y = 0) is the contact point Q: the creepages refer to it (rigid slip xi - phi y,
eta + phi x) and `mz_Nm` is about it. Outputs `fx_N`, `fy_N`, `mz_Nm` on the wheel.
"""

from __future__ import annotations

import numpy as np

from ..tables_location import KBTNH_TABLE_ENV, SHIPPED_KBTNH_TABLE, find_kbtnh_table

_SDEC_KEYS = ("a_m", "b_neg_m", "b_pos_m", "normal_force_N", "xi", "eta", "phi_per_m", "mu",
              "shear_modulus_Pa")


def _material(g, nu):
    from ..materials import Material

    # E only enters normal models; keep it consistent with G and nu.
    return Material(young_modulus=2.0 * g * (1.0 + nu), poisson_ratio=nu, shear_modulus=g)


def _fastsim_one(a, bn, bp, n, xi, eta, phi, mu, g, nu):
    import jax.numpy as jnp

    from ..tangential import fastsim_flexibilities, fastsim_strips
    from ..tangential import sdec_strips

    mat = _material(g, nu)
    strips = sdec_strips(a, bn, bp, n, 64)
    flex = fastsim_flexibilities(a, 0.5 * (bn + bp), mat)
    fx, fy, mz = fastsim_strips(*strips, xi, eta, phi, mu, flex, n_x=64)
    return jnp.stack([fx, fy, mz])


_COMPILED = {}


def _evaluate_fastsim(columns):
    import jax
    import jax.numpy as jnp

    if "fastsim" not in _COMPILED:
        from .. import _load_all

        _load_all()  # _fastsim_one imports inside the trace
        _COMPILED["fastsim"] = jax.jit(jax.vmap(_fastsim_one))
    args = [jnp.asarray(columns[k]) for k in _SDEC_KEYS + ("poisson_ratio",)]
    out = np.asarray(_COMPILED["fastsim"](*args))
    return {"fx_N": out[:, 0], "fy_N": out[:, 1], "mz_Nm": out[:, 2]}


def _evaluate_kbtnh(columns):
    import jax
    import jax.numpy as jnp

    from ..materials import Material
    from ..tables import load_table
    from ..tangential import kbtnh_forces

    path = find_kbtnh_table()
    if _COMPILED.get("kbtnh_path") != path:
        table = load_table(path)

        def run(a, bn, bp, n, xi, eta, phi, mu, g):
            mat = Material(young_modulus=2.0 * g * 1.3, poisson_ratio=table.poisson_ratio,
                           shear_modulus=g)
            return kbtnh_forces(table, a, bn, bp, n, xi, eta, phi, mu, mat)

        _COMPILED["kbtnh"] = jax.jit(run)
        _COMPILED["kbtnh_path"] = path
    fx, fy, mz, clipped = _COMPILED["kbtnh"](*(jnp.asarray(columns[k]) for k in _SDEC_KEYS))
    return {"fx_N": np.asarray(fx), "fy_N": np.asarray(fy), "mz_Nm": np.asarray(mz),
            "clipped": np.asarray(clipped, dtype=float)}


def _evaluate_exact(columns):
    from ..tangential import sdec_exact_solver

    n_cases = len(columns["a_m"])
    out = {k: np.zeros(n_cases) for k in ("fx_N", "fy_N", "mz_Nm")}
    done = {}
    for i in range(n_cases):
        key = tuple(float(columns[k][i]) for k in _SDEC_KEYS + ("poisson_ratio", "mx", "my"))
        if key not in done:  # padded rows repeat the last case
            a, bn, bp, n, xi, eta, phi, mu, g, nu, mx, my = key
            if n <= 0.0:
                done[key] = (0.0, 0.0, 0.0)
            else:
                solve = sdec_exact_solver(a, bn, bp, n, mu, _material(g, nu), mx=int(mx),
                                          my=int(my))
                fx, fy, mz = (float(np.asarray(v)[0]) for v in
                              solve(np.array([xi]), np.array([eta]), np.array([phi])))
                done[key] = (fx, fy, mz)
        out["fx_N"][i], out["fy_N"][i], out["mz_Nm"][i] = done[key]
    return out


def _grid_size(v):
    return None if v == int(v) and 8 <= v <= 512 else "must be an integer in [8, 512]"


MODELS = {
    "fastsim": {
        "required": _SDEC_KEYS + ("poisson_ratio",),
        "evaluate": _evaluate_fastsim,
        "description": "FASTSIM (Kalker 1982, three flexibilities of the ellipse a, "
        "(b_neg+b_pos)/2) strip-wise on the SDEC patch (64 strips x 64 elements), "
        "elliptic traction bound",
    },
    "kbtnh": {
        "required": _SDEC_KEYS,
        "evaluate": _evaluate_kbtnh,
        "outputs": ("fx_N", "fy_N", "mz_Nm", "clipped"),
        "flags": {"clipped": "kbtnh_clipped: an input lay outside the table's domain and was "
                             "clipped to it"},
        "description": "KBTNH table interpolation (eq. 52-56) on the SDEC patch; table "
        f"${KBTNH_TABLE_ENV} or the shipped {SHIPPED_KBTNH_TABLE}; output clipped = 1 outside "
        "its domain",
    },
    "exact": {
        "required": _SDEC_KEYS + ("poisson_ratio",),
        "optional": {"mx": 32.0, "my": 32.0},
        "checks": {"mx": _grid_size, "my": _grid_size},
        "evaluate": _evaluate_exact,
        "description": "exact half-space steady rolling (wheelrail_jax.rolling) on the SDEC "
        "patch with its prescribed pressure, mx x my elements",
    },
}
