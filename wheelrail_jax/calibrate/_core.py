"""Generic least-squares calibration: residuals of physical parameters -> identified values.

The loss is L = 1/2 sum_i r_i(theta)^2 for a user residual function r (dimensionless, e.g.
relative errors against measurements). The optimiser (optax) runs on the unconstrained u of
`Parameter`; the Jacobian dr/du comes from forward-mode differentiation (`jax.jacfwd`:
a few parameters, many residuals, and the model's implicit-function solves are cheapest to
differentiate forwards; `jacobian="reverse"` uses `jax.jacrev`).

Standard errors come from the Gauss-Newton curvature at the optimum: with J = dr/dtheta
(physical units), m residuals and n parameters, Cov = s^2 (J^T J)^-1 with the residual
variance s^2 = sum r^2 / (m - n); std_error = sqrt(diag Cov). They are None (JSON null)
without degrees of freedom (m <= n) or when J^T J is singular (a parameter the data do not
determine).
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np
import optax

from ._optim import levenberg_marquardt
from ._params import Parameter

__all__ = ["Calibration", "calibrate", "plot_fit"]


@dataclasses.dataclass
class Calibration:
    """Result of `calibrate`.

    **Fields:** `params` {name: value} (physical units), `std_error` {name: value or None},
    `loss` (final L), `iterations` (residual and Jacobian evaluations), `converged`,
    `message` (the stopping rule that ended the run), `history` (L per evaluation),
    `residuals` (m,) and `jacobian` (m, n, physical units) at the optimum.
    """

    params: dict
    std_error: dict
    loss: float
    iterations: int
    converged: bool
    message: str
    history: list
    residuals: np.ndarray
    jacobian: np.ndarray

    def to_json(self) -> dict:
        """`{"params", "std_error", "loss", "iterations", "converged"}` (strict JSON)."""
        def clean(v):
            return None if v is None or not math.isfinite(v) else float(v)

        return {
            "params": {k: clean(v) for k, v in self.params.items()},
            "std_error": {k: clean(v) for k, v in self.std_error.items()},
            "loss": clean(self.loss),
            "iterations": int(self.iterations),
            "converged": bool(self.converged),
        }

    def write(self, out_dir, *, measured=None, fitted=None, groups=None, units=None) -> None:
        """`out_dir/calibration.json`, `out_dir/loss_history.csv` and, with `measured`,
        `fitted` (m,) values and their `groups` labels, `out_dir/fit.png` (`plot_fit`)."""
        out = pathlib.Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "calibration.json").write_text(
            json.dumps(self.to_json(), indent=2, allow_nan=False) + "\n")
        rows = "\n".join(f"{k},{v:.17g}" for k, v in enumerate(self.history))
        (out / "loss_history.csv").write_text("evaluation,loss\n" + rows + "\n")
        if measured is not None:
            plot_fit(out / "fit.png", measured, fitted, groups, self.history, units=units)


def _jacobian_fn(residuals, parameters, mode):
    def fn(u):
        values = {p.name: p.to_physical(u[k]) for k, p in enumerate(parameters)}
        r = jnp.asarray(residuals(values), dtype=float).reshape(-1)
        return r, r

    return jax.jacfwd(fn, has_aux=True) if mode == "forward" else jax.jacrev(fn, has_aux=True)


def calibrate(
    residuals: Callable[[dict], jax.Array],
    parameters: Sequence[Parameter],
    *,
    optimizer: optax.GradientTransformation | None = None,
    max_iterations: int = 50,
    ftol: float = 1e-10,
    gtol: float = 1e-12,
    xtol: float = 1e-10,
    patience: int = 8,
    jacobian: str = "forward",
    progress: bool = True,
) -> Calibration:
    """Least-squares calibration of `parameters` against `residuals`.

    **Arguments:**

    - `residuals`: function of `{name: physical value (traced scalar)}` returning the
      residual vector r (m,), dimensionless (e.g. (model - measured) / measured). It is
      differentiated, so it must be written in JAX.
    - `parameters`: the `Parameter`s with start values and bounds.
    - `optimizer`: an optax transformation on the unconstrained parameters; default
      `levenberg_marquardt()`, which also receives the residuals and the Jacobian. Others
      (e.g. `optax.adam(0.05)`) get the gradient J^T r.
    - Stopping rule, checked after every evaluation: converged when the best loss improved by
      less than `ftol` times itself on an accepted step, when the gradient's largest
      component (unconstrained) is below `gtol`, or when the step's largest component is below
      `xtol` (1 + |u|), or when the best loss has not improved in `patience` consecutive
      evaluations (the floor of a noisy loss, such as an adaptive-step simulation's, where
      steps are accepted and rejected by noise); not converged after `max_iterations`.
    - `jacobian`: `"forward"` (default) or `"reverse"` mode for dr/du.
    - `progress`: tqdm bar with the loss and the current values.

    **Returns:** `Calibration` at the best point found. Raises ValueError when the residuals
    at the start are not finite.
    """
    from tqdm.auto import tqdm

    parameters = list(parameters)
    if not parameters:
        raise ValueError("give at least one parameter to calibrate")
    names = [p.name for p in parameters]
    if len(set(names)) != len(names):
        raise ValueError(f"parameter names must be unique, got {names}")
    if jacobian not in ("forward", "reverse"):
        raise ValueError(f"jacobian must be 'forward' or 'reverse', got {jacobian!r}")
    if max_iterations < 1:
        raise ValueError(f"max_iterations must be >= 1, got {max_iterations}")
    if patience < 1:
        raise ValueError(f"patience must be >= 1, got {patience}")
    jac = _jacobian_fn(residuals, parameters, jacobian)
    opt = levenberg_marquardt() if optimizer is None else optimizer
    opt = optax.with_extra_args_support(opt)

    u = jnp.asarray([p.to_unconstrained(p.initial) for p in parameters], dtype=float)
    state = opt.init(u)
    history: list[float] = []
    best = None  # (loss, u, r, J)
    stalled = 0
    converged, message = False, f"stopped after max_iterations = {max_iterations}"
    bar = tqdm(total=max_iterations, desc="calibrate", unit="eval", disable=not progress)
    try:
        for it in range(max_iterations):
            j, r = jac(u)
            loss = float(0.5 * jnp.sum(r**2))
            finite = math.isfinite(loss) and bool(jnp.all(jnp.isfinite(j)))
            if not finite:
                if best is None:
                    raise ValueError("the residuals or their derivatives are not finite at the "
                                     "start values")
                loss = math.inf
            history.append(loss)
            bar.update(1)
            improved = best is not None and loss <= best[0]
            if best is None or improved:
                previous = None if best is None else best[0]
                best = (loss, u, r, j)
                if previous is not None and previous - loss <= ftol * previous:
                    converged, message = True, "relative loss change below ftol"
            if finite:
                stalled = 0 if best[0] == loss else stalled + 1
            if stalled >= patience:
                converged, message = True, f"no improvement in {patience} evaluations"
            grad = best[3].T @ best[2]
            values = {p.name: float(p.to_physical(best[1][k])) for k, p in enumerate(parameters)}
            bar.set_postfix(loss=f"{best[0]:.3e}", **{k: f"{v:.6g}" for k, v in values.items()})
            if not converged and float(jnp.max(jnp.abs(grad))) <= gtol:
                converged, message = True, "gradient norm below gtol"
            if converged or it == max_iterations - 1:
                break
            if not finite:
                r, j = jnp.full_like(best[2], jnp.inf), best[3]
            updates, state = opt.update(j.T @ r, state, u, residuals=r, jacobian=j)
            if float(jnp.max(jnp.abs(u + updates - best[1]))) <= xtol * (
                    1.0 + float(jnp.max(jnp.abs(best[1])))):
                converged, message = True, "step below xtol"
                break
            u = optax.apply_updates(u, updates)
    finally:
        bar.close()

    loss, u_best, r, j_u = best
    dtheta = np.array([float(p.derivative(u_best[k])) for k, p in enumerate(parameters)])
    j_phys = np.asarray(j_u) / dtheta[None, :]
    values = {p.name: float(p.to_physical(u_best[k])) for k, p in enumerate(parameters)}
    return Calibration(
        params=values,
        std_error=dict(zip(names, _standard_errors(np.asarray(r), j_phys))),
        loss=float(loss),
        iterations=len(history),
        converged=converged,
        message=message,
        history=history,
        residuals=np.asarray(r),
        jacobian=j_phys,
    )


def _standard_errors(r, j):
    m, n = j.shape
    if m <= n:
        return [None] * n
    jtj = j.T @ j
    if not np.all(np.isfinite(jtj)) or np.linalg.cond(jtj) > 1e14:
        return [None] * n
    variance = float(r @ r) / (m - n)
    cov = variance * np.linalg.inv(jtj)
    return [float(math.sqrt(max(c, 0.0))) for c in np.diag(cov)]


def plot_fit(path, measured, fitted, groups=None, history=None, *, units=None) -> None:
    """Measured against fitted values, one panel per group (with the identity line), and the
    loss history, to `path` (PNG).

    **Arguments:** `measured`, `fitted` (m,); `groups` (m,) labels (e.g. the quantity) or
    None; `history`: losses per evaluation; `units`: optional {group: unit label}.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    measured, fitted = np.asarray(measured, float), np.asarray(fitted, float)
    groups = np.asarray(["value"] * measured.size if groups is None else groups)
    labels = list(dict.fromkeys(groups.tolist()))
    panels = len(labels) + (history is not None)
    cols = min(panels, 3)
    rows = math.ceil(panels / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.8 * rows), squeeze=False)
    axes = axes.ravel()
    for ax, label in zip(axes, labels):
        sel = groups == label
        ax.plot(measured[sel], fitted[sel], "o", ms=4)
        lo = min(measured[sel].min(), fitted[sel].min())
        hi = max(measured[sel].max(), fitted[sel].max())
        ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
        unit = f" [{units[label]}]" if units and label in units else ""
        ax.set_title(label)
        ax.set_xlabel(f"measured{unit}")
        ax.set_ylabel(f"fitted{unit}")
    if history is not None:
        ax = axes[len(labels)]
        h = np.asarray(history, float)
        ax.semilogy(np.arange(h.size), np.where(np.isfinite(h) & (h > 0), h, np.nan), "o-", ms=3)
        ax.set_xlabel("evaluation")
        ax.set_ylabel("loss")
        ax.set_title("loss history")
    for ax in axes[panels:]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
