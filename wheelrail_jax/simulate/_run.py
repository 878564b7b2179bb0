"""Running a scenario: the model, the chunked diffrax integration and the results.

`simulate` builds the vehicle model of a `Scenario` (`multibody.build_vehicle`), starts the
bodies above the rails with the scenario's lateral misalignment and drops them (paper
§7.2), and integrates the equations of motion with diffrax in chunks of
`solver.chunk_s` simulated seconds. One compiled chunk function serves every chunk (the
chunk's start and end times and output instants are traced; `tests/test_simulate.py`
checks that no chunk recompiles). After every chunk the samples at `output_rate_hz` are
appended to `results.csv` (when `out_dir` is given) and a progress bar advances on
simulated time. An interruption (Ctrl-C), a solver failure or a non-finite state ends
the run with `status` `interrupted` or `failed` and the reason, keeping every sample
computed before it.

`solve` is the pure, differentiable core (one diffrax solve saved at given times) for
gradients and calibration: forward-mode (`diffrax.ForwardMode`, the default there) or
reverse-mode (`diffrax.RecursiveCheckpointAdjoint`) adjoints.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import pathlib
import time

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..contact import ContactModel, WindowOverflow
from ..geometry import WheelsetGeometry
from ..materials import Material
from ..multibody import MotionState, VehicleModel, build_vehicle
from ..normal import DEFAULT_WINDOW
from ..patch import MIN_WINDOW_STRIPS, strip_windows
from ..profiles import rail_profile, split_tread_flange, wheel_profile
from ..rigid import centred_height
from ..tangential import sdec_rho
from ..track import curved_track, tangent_track
from ._output import NonFiniteResultError
from ._scenario import ModelKind, Scenario, SolverName, TrackKind

__all__ = ["SimulationResult", "build_model", "initial_state", "output_columns", "simulate", "solve"]

SIDES = ("left", "right")
# Rows kept per wheelset at t = 0 behind the leading wheelset on tangent track [m].
_TRACK_MARGIN = 30.0


@dataclasses.dataclass
class SimulationResult:
    """Results of `simulate`: `time` (n,) [s]; `columns` (the `results.csv` columns, SI
    units in their names, `time_s` first); `summary` (the `summary.json` content);
    `status` (`completed`, `interrupted`, `failed`)."""

    time: np.ndarray
    columns: dict
    summary: dict
    status: str

    def save(self, out_dir) -> pathlib.Path:
        """Write `results.csv` and `summary.json` into `out_dir` (no pandas needed)."""
        from ._output import ResultsWriter

        writer = ResultsWriter(pathlib.Path(out_dir), list(self.columns))
        writer.append(self.columns)
        writer.finish(self.summary)
        return pathlib.Path(out_dir)


def _track(scenario: Scenario):
    tc = scenario.track
    rail = rail_profile(tc.rail, tc.rail_inclination)
    if tc.kind == TrackKind.CURVE:
        return curved_track(
            rail, radius=tc.radius_m, transition_in=tc.transition_in_m, curve_length=tc.curve_length_m,
            transition_out=tc.transition_out_m, cant=tc.cant_m, tangent_before=tc.tangent_before_m,
            tangent_after=tc.tangent_after_m, gauge=tc.gauge_m, spacing=tc.spacing_m,
        )
    travel = scenario.speed_m_s * scenario.duration_s
    # Rounded up to 100 m: runs of similar lengths share array shapes (and compilations).
    length = tc.length_m or 100.0 * math.ceil(
        (travel + 2 * _TRACK_MARGIN + scenario.vehicle.bogie_distance_m + scenario.vehicle.wheelbase_m) / 100.0)
    start = scenario.initial.s_m - _TRACK_MARGIN - 0.5 * (scenario.vehicle.bogie_distance_m
                                                          + scenario.vehicle.wheelbase_m)
    return tangent_track(rail, gauge=tc.gauge_m, length=length, spacing=tc.spacing_m, s_start=start)


def contact_model(scenario: Scenario) -> ContactModel:
    """The `ContactModel` of a scenario's `[contact]` table. Non-Hertzian patches are
    evaluated on a strip window of `normal.DEFAULT_WINDOW` (10 mm) around the contact
    point where the strip width allows it (ds <= 1 mm); samples whose patch reaches it
    are counted in the summary's `flags.truncated_patch_samples`."""
    c = scenario.contact
    material = Material(young_modulus=c.young_modulus_pa, poisson_ratio=c.poisson_ratio,
                        shear_modulus=c.shear_modulus_pa)
    return ContactModel(
        method=c.method, material=material, friction=c.friction, epsilon=c.epsilon,
        kp_scaling=c.kp_scaling, kp_quadrature=c.kp_quadrature, ds=c.ds_m,
        dtheta=math.radians(c.dtheta_deg),
        strip_window=DEFAULT_WINDOW if DEFAULT_WINDOW >= MIN_WINDOW_STRIPS * c.ds_m else None,
        window_overflow=WindowOverflow.FLAG,
        restitution=c.restitution, damping_law=c.damping_law,
    )


def build_model(scenario: Scenario) -> VehicleModel:
    """The `multibody.VehicleModel` of a scenario (profiles, track, contact, vehicle)."""
    wc = scenario.wheel
    geometry = WheelsetGeometry.build(
        split_tread_flange(wheel_profile(wc.profile),
                           conformal_radius=wc.tread_conformal_radius_m),
        nominal_radius=wc.nominal_radius_m,
        profile_distance=wc.profile_distance_m,
    )
    track = _track(scenario)
    return build_vehicle(
        ModelKind(scenario.model).value, scenario.vehicle, geometry, track, contact_model(scenario),
        wheelset_height=centred_height(geometry, track), gravity=scenario.gravity_m_s2,
    )


def initial_state(model: VehicleModel, scenario: Scenario) -> MotionState:
    """Bodies at their nominal heights plus `initial.lift_m` (wheels clear of the rails),
    shifted laterally by `initial.lateral_m`, moving at the scenario's speed, wheelsets
    spinning at V/r0 (paper §7.2)."""
    ini = scenario.initial
    n, nw = model.num_bodies, model.num_wheelsets
    q = np.zeros((n, 6))
    qd = np.zeros((n, 6))
    q[:, 0] = ini.s_m + np.asarray(model.offsets)
    q[:, 1] = ini.lateral_m
    q[:, 2] = np.asarray(model.heights) + ini.lift_m
    q[:nw, 4] = ini.yaw_rad
    qd[:, 0] = scenario.speed_m_s
    qd[:nw, 5] = scenario.speed_m_s / float(model.geometry.nominal_radius)
    return MotionState(q=jnp.asarray(q), qd=jnp.asarray(qd),
                       reference=jnp.zeros((nw, 2, model.geometry.num_zones)))


def _solver(name):
    name = SolverName(name)
    if name == SolverName.KVAERNO5:
        # jax-notes: Newton with the controller's tolerances is 8x faster than the default.
        import optimistix as optx

        return diffrax.Kvaerno5(root_finder=diffrax.with_stepsize_controller_tols(optx.Newton)())
    return diffrax.Dopri5() if name == SolverName.DOPRI5 else diffrax.Tsit5()


def _stages(name) -> int:
    """Right-hand-side evaluations per step attempt (FSAL explicit methods: 6)."""
    return {SolverName.TSIT5: 6, SolverName.DOPRI5: 6, SolverName.KVAERNO5: 7}[SolverName(name)]


def _controller(sc):
    return diffrax.PIDController(rtol=sc.rtol, atol=sc.atol,
                                 dtmax=sc.max_step_s if sc.max_step_s > 0 else None)


def _term():
    return diffrax.ODETerm(lambda t, y, model: model.rates(t, y))


def _warm_term():
    """Right-hand side with a warm-started contact search: `args = (model, unknowns, s0)`,
    the contact unknowns and the wheelsets' arc lengths at the chunk's start; the guess's
    rail arc length moves with each wheelset."""

    def rates(t, y, args):
        model, unknowns, s0 = args
        shift = (y.q[: model.num_wheelsets, 0] - s0)[:, None, None]
        guess = unknowns.at[..., 2].add(shift)
        return model.rates(t, y, search={"guess": guess})

    return diffrax.ODETerm(rates)


def solve(model: VehicleModel, y0: MotionState, ts, *, solver=SolverName.TSIT5, rtol=1e-7, atol=1e-7,
          max_step=0.0, max_steps=200_000, adjoint=None):
    """Pure, differentiable integration from `ts[0]` saving the `MotionState` at `ts` (n,).

    **Arguments:** `model`, `y0`; `ts` [s] increasing; `solver` (`SolverName`), `rtol`,
    `atol`, `max_step` [s] (0: none), `max_steps`; `adjoint`: a diffrax adjoint (default
    `diffrax.ForwardMode()`, the cheap choice for few parameters, jax-notes 10; use
    `diffrax.RecursiveCheckpointAdjoint()` for reverse mode).

    **Returns** `(ys, result)`: states at `ts` (leading axis n) and the diffrax result code
    (`result == diffrax.RESULTS.successful` when the solve finished).
    """
    ts = jnp.asarray(ts, dtype=float)
    controller = diffrax.PIDController(rtol=rtol, atol=atol, dtmax=max_step if max_step > 0 else None)
    sol = diffrax.diffeqsolve(
        _term(), _solver(solver), ts[0], ts[-1], _FIRST_STEP, y0, args=model,
        stepsize_controller=controller, saveat=diffrax.SaveAt(ts=ts), max_steps=max_steps,
        adjoint=diffrax.ForwardMode() if adjoint is None else adjoint, throw=False,
    )
    return sol.ys, sol.result


# Compiled chunk functions, reused by runs of the same structure (model's static part, array
# shapes, solver settings): a sweep or a test suite compiles each kind of run once.
_COMPILED: dict = {}
# First step of every chunk [s]; the PID controller's state carries its history over.
_FIRST_STEP = 1e-5


def _chunk(model, y0, controller_state, t0, t1, ts, unknowns, solver_config):
    """Integrate from t0 to t1 and evaluate the outputs at `ts`: (raw outputs at ts, states at
    ts, y(t1), controller state, (accepted, rejected) steps, result). `unknowns`: the
    contact unknowns at y0 for the warm start (non-finite: full search)."""
    if solver_config.warm_start:
        term, args = _warm_term(), (model, unknowns, y0.q[: model.num_wheelsets, 0])
    else:
        term, args = _term(), model
    sol = diffrax.diffeqsolve(
        term, _solver(solver_config.name), t0, t1, _FIRST_STEP, y0, args=args,
        stepsize_controller=_controller(solver_config),
        saveat=diffrax.SaveAt(ts=ts, t1=True, controller_state=True),
        max_steps=solver_config.max_steps_per_chunk, controller_state=controller_state, throw=False,
    )
    final = jax.tree_util.tree_map(lambda v: v[-1], sol.ys)
    saved = jax.tree_util.tree_map(lambda v: v[:-1], sol.ys)
    stats = jnp.stack([sol.stats["num_accepted_steps"], sol.stats["num_rejected_steps"]])
    raw = jax.vmap(lambda y: _sample_outputs(model, y))(saved)
    return raw, saved, final, sol.controller_state, stats, sol.result


def _compiled_chunk(model, y0, controller_state, ts, unknowns, solver_config):
    """The compiled `_chunk` for this structure (cached), and whether it was compiled now."""
    dynamic, static = eqx.partition(model, eqx.is_array)
    leaves = jax.tree_util.tree_leaves((dynamic, y0, controller_state, ts, unknowns))
    try:
        key = (static, jax.tree_util.tree_structure(dynamic), solver_config,
               tuple((jnp.shape(v), jnp.result_type(v)) for v in leaves))
        hash(key)
    except TypeError:  # an unhashable static part: compile without caching
        key = None
    if key is not None and key in _COMPILED:
        return _COMPILED[key], False

    def chunk(dyn, y, state, t0, t1, times, guess):
        return _chunk(eqx.combine(dyn, static), y, state, t0, t1, times, guess, solver_config)

    zero = jnp.asarray(0.0)
    compiled = jax.jit(chunk).lower(dynamic, y0, controller_state, zero, zero, ts, unknowns).compile()
    wrapped = lambda m, *args: compiled(eqx.partition(m, eqx.is_array)[0], *args)
    if key is not None:
        _COMPILED[key] = wrapped
    return wrapped, True


def _kbtnh_inputs(res, model: VehicleModel):
    """The KBTNH inputs of eq. 52-54 at each contact: g, psi, v, alpha, chi."""
    mat, mu = model.contact.material, model.contact.friction
    ok = res.in_contact & (res.a > 0) & (res.b > 0)
    a = jnp.where(ok, res.a, 1.0)
    b = jnp.where(ok, res.b, 1.0)
    n = jnp.where(ok, res.normal_force, 1.0)
    rho = sdec_rho(a, b * (1 - res.psi), b * (1 + res.psi), n, mat.shear_modulus)
    c = jnp.sqrt(a * b)
    xi_n, eta_n = rho * res.xi / (mu * c), rho * res.eta / (mu * c)
    v = jnp.hypot(xi_n, eta_n)
    alpha = jnp.arctan2(eta_n, jnp.where(v > 0, xi_n, 1.0))
    chi = rho * res.phi / mu
    return {k: jnp.where(ok, x, 0.0) for k, x in
            dict(g=res.g, psi=res.psi, nu=v, alpha=alpha, chi=chi).items()}


def _sample_outputs(model: VehicleModel, y: MotionState):
    """Per-sample quantities (one state): arrays keyed by column suffix."""
    motions = model.motions(y)
    res = model.contacts(y, motions)
    nw = model.num_wheelsets
    frames = jax.vmap(lambda s: model.track.reference_frame(s)[1])(y.q[:nw, 0])
    force = res.force  # (nw, 2, nz, 3)
    out = dict(
        s=y.q[:nw, 0], y=y.q[:nw, 1], z=y.q[:nw, 2] - model.heights[:nw], roll=y.q[:nw, 3],
        yaw=y.q[:nw, 4],
        N=res.normal_force,
        Fy=jnp.einsum("wszk,wk->wsz", force, frames[:, :, 1]),
        Fz=jnp.einsum("wszk,wk->wsz", force, frames[:, :, 2]),
        wheel_u=jnp.where(res.in_contact, res.contacts.wheel_y, 0.0),
        xi=res.xi, eta=res.eta, phi=res.phi,
        in_contact=res.in_contact, converged=res.contacts.converged | ~res.in_contact,
        unknowns=res.contacts.unknowns,
        clipped=res.kbtnh_clipped, truncated=res.truncated,
    )
    out.update(_kbtnh_inputs(res, model))
    return out


def output_columns(model: VehicleModel, ts, ys: MotionState) -> dict:
    """The `results.csv` columns (issue 9 / README) for states `ys` at times `ts`."""
    raw = jax.tree_util.tree_map(np.asarray, _outputs_jit(model, ys))
    return _columns(model, np.asarray(ts), raw)


@eqx.filter_jit
def _outputs_jit(model, ys):
    return jax.vmap(lambda y: _sample_outputs(model, y))(ys)


def _columns(model: VehicleModel, ts, raw) -> dict:
    cols = {"time_s": ts}
    nonhertz = model.contact.method == "nonhertz"
    zones = model.geometry.zone_names
    for i in range(model.num_wheelsets):
        w = f"ws{i + 1}"
        cols[f"{w}_s_m"] = raw["s"][:, i]
        cols[f"{w}_y_m"] = raw["y"][:, i]
        cols[f"{w}_z_m"] = raw["z"][:, i]
        cols[f"{w}_roll_rad"] = raw["roll"][:, i]
        cols[f"{w}_yaw_rad"] = raw["yaw"][:, i]
        for si, side in enumerate(SIDES):
            for zi, zone in enumerate(zones):
                p = f"{w}_{side}_{zone}"
                for key, suffix in (("N", "N_N"), ("Fy", "Fy_N"), ("Fz", "Fz_N"), ("wheel_u", "wheel_u_m"),
                                    ("xi", "xi"), ("eta", "eta"), ("phi", "phi_per_m")):
                    cols[f"{p}_{suffix}"] = raw[key][:, i, si, zi]
                if nonhertz:
                    for key in ("g", "psi", "nu", "alpha", "chi"):
                        cols[f"{p}_{key}"] = raw[key][:, i, si, zi]
    return cols


def _flag_counts(raw) -> dict:
    return {
        "samples_in_contact": int(np.sum(raw["in_contact"])),
        "kbtnh_clipped_samples": int(np.sum(raw["clipped"])),
        "truncated_patch_samples": int(np.sum(raw["truncated"])),
        "search_not_converged_samples": int(np.sum(~raw["converged"])),
    }


def _plain(value):
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def _scenario_summary(scenario: Scenario, model: VehicleModel) -> dict:
    info = {
        "name": scenario.name,
        "model": ModelKind(scenario.model).value,
        "total_mass_kg": float(np.sum(np.asarray(model.mass))),
        "speed_m_s": scenario.speed_m_s,
        "gravity_m_s2": scenario.gravity_m_s2,
    }
    tc = scenario.track
    if tc.kind == TrackKind.CURVE:
        info.update(
            curve_radius_m=tc.radius_m,
            cant_angle_rad=math.asin(tc.cant_m / 1.5),
            curve_start_m=tc.transition_in_m,
            curve_end_m=tc.transition_in_m + tc.curve_length_m,
        )
    return info


def simulate(scenario, *, out_dir=None, progress=True) -> SimulationResult:
    """Run a scenario (paper §7.2) and return its results.

    **Arguments:**

    - `scenario`: a `Scenario`, the name of a shipped scenario (`wheelset_tangent`,
      `bogie_tangent`, `vehicle_curve`) or the path of a TOML scenario file.
    - `out_dir`: optional folder; `results.csv` grows after every chunk and `summary.json`
      is written at the end (also after an interruption or a failure).
    - `progress`: show a progress bar on simulated time (tqdm).

    **Returns:** `SimulationResult`. Ctrl-C ends the run early with status `interrupted`
    (the samples so far are kept and written); a solver failure or a non-finite state
    gives `failed` with the time and the reason.
    """
    from ._config import load_scenario, validate_scenario

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    scenario = validate_scenario(scenario)
    writer = None
    model = build_model(scenario)
    columns_order = list(_columns(model, np.zeros(0), _empty_raw(model)))
    if out_dir is not None:
        from ._output import ResultsWriter

        writer = ResultsWriter(pathlib.Path(out_dir), columns_order)
    sc = scenario.solver
    y = initial_state(model, scenario)
    per_chunk = max(1, int(round(sc.chunk_s * sc.output_rate_hz)))
    dt_out = 1.0 / sc.output_rate_hz
    n_total = int(math.floor(scenario.duration_s * sc.output_rate_hz + 1e-9)) + 1

    term, solver = _term(), _solver(sc.name)
    controller_state = _controller(sc).init(term, 0.0, dt_out, y, _FIRST_STEP, model, solver.func,
                                            solver.error_order(term))[1]
    t_start = time.perf_counter()
    # No contact points before the first chunk: a non-finite guess makes its search full.
    unknowns = jnp.full((model.num_wheelsets, 2, model.geometry.num_zones, 4), jnp.nan)
    compiled, _ = _compiled_chunk(model, y, controller_state, jnp.zeros(per_chunk), unknowns, sc)
    compile_s = time.perf_counter() - t_start

    blocks, flags = [], None
    accepted = rejected = 0
    status, reason, t_done = "completed", None, 0.0
    bar = _progress(progress, scenario.duration_s)

    def emit(ts, raw):
        nonlocal flags
        cols = _columns(model, ts, raw)
        counts = _flag_counts(raw)
        flags = counts if flags is None else {k: flags[k] + counts[k] for k in flags}
        if writer is not None:
            writer.append(cols)
        blocks.append(cols)

    t_run = time.perf_counter()
    done = 0  # samples emitted; chunk k integrates from the last one to its own last
    try:
        while done < n_total:
            count = min(per_chunk, n_total - done)
            times = (done + np.arange(per_chunk)) * dt_out
            times[count:] = times[count - 1]
            t0, t1 = max(done - 1, 0) * dt_out, times[count - 1]
            raw, saved, final, controller_state, stats, result = compiled(
                model, y, controller_state, jnp.asarray(t0), jnp.asarray(t1), jnp.asarray(times), unknowns)
            accepted += int(stats[0])
            rejected += int(stats[1])
            ok = bool(result == diffrax.RESULTS.successful)
            raw = jax.tree_util.tree_map(np.asarray, raw)
            finite = np.all(np.isfinite(np.asarray(saved.q).reshape(per_chunk, -1)), axis=1)
            finite &= np.all(np.isfinite(raw["N"].reshape(per_chunk, -1)), axis=1)
            # diffrax fills the samples after a failure with inf: keep the finite prefix.
            good = count if finite[:count].all() else int(np.argmin(finite[:count]))
            if good:
                emit(times[:good], jax.tree_util.tree_map(lambda v: v[:good], raw))
                t_done = float(times[good - 1])
            if not ok or good < count:
                status = "failed"
                cause = f"solver stopped: {_result_message(result)}" if not ok else "non-finite state or force"
                reason = f"{cause} after t = {t_done:.6g} s"
                break
            y = final
            unknowns = jnp.asarray(raw["unknowns"][count - 1])  # at t1, the next chunk's start
            done += count
            bar.update(float(t1) - bar.n)
    except KeyboardInterrupt:
        status, reason = "interrupted", f"interrupted by the user (Ctrl-C) after t = {t_done:.6g} s"
    except NonFiniteResultError as err:
        status, reason = "failed", f"{err} (after t = {t_done:.6g} s)"
    finally:
        bar.close()
    wall = time.perf_counter() - t_run
    columns = {k: np.concatenate([b[k] for b in blocks] or [np.zeros(0)]) for k in columns_order}
    summary = {
        "status": status,
        "stopped_at_s": t_done if status != "completed" else None,
        "reason": reason,
        "wall_s": wall,
        "compile_s": compile_s,
        "simulated_s": t_done,
        "steps_accepted": accepted,
        "steps_rejected": rejected,
        "rhs_evaluations": _stages(sc.name) * (accepted + rejected),
        "real_time_factor": wall / t_done if t_done > 0 else None,
        "method": scenario.contact.method,
        "flags": flags,
        "parameters": _plain(scenario),
        "scenario": _scenario_summary(scenario, model),
    }
    if flags and flags["truncated_patch_samples"]:
        summary["warnings"] = [
            f"{flags['truncated_patch_samples']} contact samples had a non-Hertzian patch reaching "
            f"the strip window ({_window_text(model.contact)}): their patch and force are cut "
            "there (flags.truncated_patch_samples)"
        ]
    if writer is not None:
        summary = writer.finish(summary)
    return SimulationResult(time=columns["time_s"], columns=columns, summary=summary, status=status)


def _window_text(contact: ContactModel) -> str:
    last = strip_windows(contact.ds, contact.max_half_width, contact.strip_window)[-1]
    if contact.window_overflow == WindowOverflow.FULL_GRID or last == contact.max_half_width:
        return f"max_half_width = {contact.max_half_width * 1e3:g} mm"
    return f"{last * 1e3:g} mm around the contact point"


def _result_message(result) -> str:
    for name in ("max_steps_reached", "singular", "breakdown", "dt_min_reached", "nonlinear_divergence",
                 "nonlinear_max_steps_reached"):
        if hasattr(diffrax.RESULTS, name) and bool(result == getattr(diffrax.RESULTS, name)):
            return name.replace("_", " ")
    return "solver failure"


def _empty_raw(model: VehicleModel):
    nw, nz = model.num_wheelsets, model.geometry.num_zones
    shapes = dict(s=(0, nw), y=(0, nw), z=(0, nw), roll=(0, nw), yaw=(0, nw))
    raw = {k: np.zeros(v) for k, v in shapes.items()}
    for key in ("N", "Fy", "Fz", "wheel_u", "xi", "eta", "phi", "g", "psi", "nu", "alpha", "chi"):
        raw[key] = np.zeros((0, nw, 2, nz))
    return raw


def _progress(enabled: bool, total: float):
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="s", desc="simulated", disable=not enabled,
                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]")
