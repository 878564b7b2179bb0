"""Benchmark: what a simulation's right-hand side sees, one contact evaluation per call.

    python scripts/bench_rhs.py [--wheelsets 1 2 4] [--loop 200] [--repeats 5] [--quick]
                                [--window 0.006 0.01] [--overflow flag]

One `evaluate_contacts` evaluation of 1, 2 and 4 wheelsets inside a compiled
`lax.fori_loop` of `--loop` calls (no Python dispatch): S1002 split into tread and flange
zones on UIC50 1:20 (`uic50(cant=1/20)`), r0 = 0.43 m, every wheelset 50 um below rigid
contact (27-31 kN per tread with the KP model, about 2.7x the bogie load), the lateral shift
changing by a few micrometres from one iteration to the next so that nothing is constant
folded. The carry accumulates the vertical forces (nothing is dead code).

Rows:

- `hertz` and `nonhertz` at the paper's nine (Delta s, Delta theta), the contact search
  started cold (coarse scan) at every call;
- `nonhertz ... strips`: the non-Hertzian pipeline with the KP force by the strip
  quadrature (`ContactModel(kp_quadrature="strips")`, no Delta theta) at each Delta s;
- `... warm`: the same with the search warm-started from the previous call's solution,
  carried through the loop (`find_contacts(..., guess=...)`, and `evaluate_contacts(...,
  guess=...)` when the pipeline accepts it; otherwise the row is not printed);
- `search cold` / `search warm`: the contact search alone.

Times are microseconds per evaluation (all wheelsets together), the minimum over
`--repeats` rounds in which every row's loop runs once (interleaved: robust on a shared
machine whose speed changes, and fair to the ratios); compilation is timed separately.
Ratios are against the Hertzian row of the same search mode in the same run.
`--window` sets the non-Hertzian rows' strip windows (`ContactModel.strip_window`: one
half-width, or several tried in turn), default the full +-20 mm grid; `--overflow` what a
patch reaching the last window does (`ContactModel.window_overflow`: `full_grid`, the
default, or `flag`). The simulations use `--window 0.01 --overflow flag`
(`normal.DEFAULT_WINDOW`); the patches here stay inside 6 mm.

On the 2-vCPU development VM a process runs at one of two speeds, drawn at start-up: the
Hertzian row takes 39-42 us or 58-66 us for 2 wheelsets, and the non-Hertzian rows slow
down less, so a slow process shows smaller ratios. Compare ratios of fast processes.
"""

from __future__ import annotations

import argparse
import inspect
import math
import time

import jax
import jax.numpy as jnp

import wheelrail_jax as wr
from wheelrail_jax.detection import find_contacts

from _bars import report_bar  # scripts/_bars.py (the script's folder is on sys.path)

COMBINATIONS = [(ds, dth) for ds in (1e-4, 2e-4, 3e-4) for dth in (10.0, 5.0, 2.5)]


def setup(n_wheelsets: int):
    geometry = wr.WheelsetGeometry.build(
        wr.split_tread_flange(wr.s1002()), nominal_radius=0.43, profile_distance=1.5
    )
    track = wr.tangent_track(wr.uic50(cant=1 / 20))
    shift = jnp.linspace(0.0, 3e-3, n_wheelsets)
    rigid = wr.rigid_contact(geometry, track, shift)
    base = dict(x=jnp.linspace(0.0, 10.0, n_wheelsets), y=shift, z=rigid.z - 5e-5,
                roll=rigid.roll)
    return geometry, track, base


def state_at(base, i):
    # a few micrometres of lateral motion per call: every evaluation differs
    wiggle = 5e-6 * jnp.sin(0.1 * i)
    return wr.WheelsetState(x=base["x"], y=base["y"] + wiggle, z=base["z"], roll=base["roll"])


def accepts_guess(fun) -> bool:
    return "guess" in inspect.signature(fun).parameters


def make_loop(kind, model, geometry, track, base, loop: int):
    """A jitted function running `loop` evaluations; returns the accumulated forces."""
    n = base["y"].shape[0]
    speed = 20.0
    velocity = jnp.broadcast_to(jnp.array([speed, 0.0, 0.0]), (n, 3))
    omega = jnp.broadcast_to(jnp.array([0.0, speed / 0.43, 0.0]), (n, 3))

    def initial_guess():
        return find_contacts(geometry, track, state_at(base, 0)).unknowns

    if kind in ("cold", "warm"):
        def body(i, carry):
            acc, guess = carry
            state = state_at(base, i)
            if kind == "warm":
                res = wr.evaluate_contacts(model, geometry, track, state, velocity, omega,
                                           guess=guess)
                guess = res.contacts.unknowns
            else:
                res = wr.evaluate_contacts(model, geometry, track, state, velocity, omega)
            return acc + jnp.sum(res.force[..., 2]), guess
    else:  # search only
        def body(i, carry):
            acc, guess = carry
            state = state_at(base, i)
            if kind == "search warm":
                c = find_contacts(geometry, track, state, guess=guess)
                guess = c.unknowns
            else:
                c = find_contacts(geometry, track, state)
            return acc + jnp.sum(c.penetration), guess

    @jax.jit
    def run():
        needs_guess = kind in ("warm", "search warm")
        guess = initial_guess() if needs_guess else jnp.zeros(())
        acc, _ = jax.lax.fori_loop(0, loop, body, (jnp.zeros(()), guess))
        return acc

    return run


def compile_loop(run):
    """Compile (and run once) a loop; returns the seconds it took."""
    t0 = time.perf_counter()
    jax.block_until_ready(run())
    return time.perf_counter() - t0


def time_loops(runs: dict, repeats: int, loop: int) -> dict:
    """Microseconds per evaluation of each compiled loop: the minimum over `repeats`
    rounds, every round running every loop once (interleaved, so that a change of the
    machine's speed affects all rows alike and the ratios stay fair)."""
    best = {name: math.inf for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            t0 = time.perf_counter()
            jax.block_until_ready(run())
            best[name] = min(best[name], time.perf_counter() - t0)
    return {name: t / loop * 1e6 for name, t in best.items()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--wheelsets", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--loop", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true",
                        help="only Delta s = 0.2 mm, Delta theta = 5 deg for nonhertz")
    parser.add_argument("--window", type=float, nargs="+", default=None,
                        help="strip window(s) [m] of the non-Hertzian rows (ContactModel."
                             "strip_window; default: the full +-20 mm grid)")
    parser.add_argument("--overflow", choices=[o.value for o in wr.WindowOverflow],
                        default=wr.WindowOverflow.FULL_GRID.value,
                        help="ContactModel.window_overflow of the non-Hertzian rows")
    args = parser.parse_args(argv)
    combos = [(2e-4, 5.0)] if args.quick else COMBINATIONS
    window = None if args.window is None else tuple(args.window)
    warm = accepts_guess(find_contacts)
    warm_pipeline = warm and accepts_guess(wr.evaluate_contacts)
    modes = ["cold"] + (["warm"] if warm_pipeline else [])
    print(f"device: {jax.devices()[0].device_kind} ({jax.default_backend()}); "
          f"fori_loop of {args.loop} evaluations; us per evaluation (minimum of {args.repeats}"
          f" interleaved rounds); non-Hertzian strip window: "
          f"{'full grid' if args.window is None else ', '.join(f'{w * 1e3:g}' for w in args.window) + ' mm'}"
          f"{'' if args.window is None else f' ({args.overflow} beyond)'}")
    print(f"{'wheelsets':>9} {'row':>28} {'us/eval':>9} {'ratio':>6} {'compile s':>9}")
    for n in args.wheelsets:
        geometry, track, base = setup(n)
        rows = {}  # label -> (run, ratio baseline label)
        for kind in ["search cold"] + (["search warm"] if warm else []):
            rows[kind] = (make_loop(kind, None, geometry, track, base, args.loop), None)
        for mode in modes:
            hertz = "hertz " + mode
            rows[hertz] = (make_loop(mode, wr.ContactModel(method="hertz"), geometry, track,
                                     base, args.loop), hertz)
            for ds, dth in combos:
                model = wr.ContactModel(method="nonhertz", ds=ds, dtheta=math.radians(dth),
                                        strip_window=window, window_overflow=args.overflow)
                rows[f"nonhertz {ds * 1e3:.1f}mm/{dth:g}deg {mode}"] = (
                    make_loop(mode, model, geometry, track, base, args.loop), hertz)
            for ds in sorted({ds for ds, _ in combos}):
                model = wr.ContactModel(method="nonhertz", ds=ds, kp_quadrature="strips",
                                        strip_window=window, window_overflow=args.overflow)
                rows[f"nonhertz {ds * 1e3:.1f}mm strips {mode}"] = (
                    make_loop(mode, model, geometry, track, base, args.loop), hertz)
        compile_s = {label: compile_loop(run) for label, (run, _) in rows.items()}
        us = time_loops({label: run for label, (run, _) in rows.items()}, args.repeats,
                        args.loop)
        for label, (_, baseline) in rows.items():
            ratio = f"{us[label] / us[baseline]:6.2f}" if baseline else f"{'':>6}"
            print(f"{n:9d} {label:>28} {us[label]:9.1f} {ratio} {compile_s[label]:9.2f}",
                  flush=True)
        if n == 2:
            mode = modes[-1]
            hertz = us["hertz " + mode]
            print(report_bar(f"2 wheelsets, Hertz, {mode} search", hertz, 100.0, "us"))
            for label in (f"nonhertz 0.2mm/5deg {mode}", f"nonhertz 0.2mm strips {mode}"):
                print(report_bar(f"2 wheelsets, {label} / Hertz", us[label] / hertz, 2.0, "x"))


if __name__ == "__main__":
    main()
