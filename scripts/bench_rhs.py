"""Benchmark: what a simulation's right-hand side sees, one contact evaluation per call.

    python scripts/bench_rhs.py [--wheelsets 1 2 4] [--loop 200] [--repeats 3] [--quick]

One `evaluate_contacts` evaluation of 1, 2 and 4 wheelsets inside a compiled
`lax.fori_loop` of `--loop` calls (no Python dispatch): S1002 split into tread and flange
zones on UIC50 1:20 (`uic50(cant=1/20)`), r0 = 0.43 m, every wheelset 50 um below rigid
contact (27-31 kN per tread with the KP model, about 2.7x the bogie load), the lateral shift
changing by a few micrometres from one iteration to the next so that nothing is constant
folded. The carry accumulates the vertical forces (nothing is dead code).

Rows:

- `hertz` and `nonhertz` at the paper's nine (Delta s, Delta theta), the contact search
  started cold (coarse scan) at every call;
- `... warm`: the same with the search warm-started from the previous call's solution,
  carried through the loop (`find_contacts(..., guess=...)`, and `evaluate_contacts(...,
  guess=...)` when the pipeline accepts it; otherwise the row is not printed);
- `search cold` / `search warm`: the contact search alone.

Times are microseconds per evaluation (all wheelsets together), the minimum over
`--repeats` runs of the loop (robust on a shared machine); compilation is timed
separately. Ratios are against the Hertzian row of the same search mode in the same run.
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


def time_loop(run, repeats: int, loop: int):
    t0 = time.perf_counter()
    jax.block_until_ready(run())
    compile_s = time.perf_counter() - t0
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(run())
        best = min(best, time.perf_counter() - t0)
    return compile_s, best / loop * 1e6


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--wheelsets", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--loop", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true",
                        help="only Delta s = 0.2 mm, Delta theta = 5 deg for nonhertz")
    args = parser.parse_args(argv)
    combos = [(2e-4, 5.0)] if args.quick else COMBINATIONS
    warm = accepts_guess(find_contacts)
    warm_pipeline = warm and accepts_guess(wr.evaluate_contacts)
    modes = ["cold"] + (["warm"] if warm_pipeline else [])
    print(f"device: {jax.devices()[0].device_kind} ({jax.default_backend()}); "
          f"fori_loop of {args.loop} evaluations; us per evaluation (minimum of {args.repeats})")
    print(f"{'wheelsets':>9} {'row':>24} {'us/eval':>9} {'ratio':>6} {'compile s':>9}")
    for n in args.wheelsets:
        geometry, track, base = setup(n)
        searches = ["search cold"] + (["search warm"] if warm else [])
        for kind in searches:
            c_s, us = time_loop(make_loop(kind, None, geometry, track, base, args.loop),
                                args.repeats, args.loop)
            print(f"{n:9d} {kind:>24} {us:9.1f} {'':>6} {c_s:9.2f}", flush=True)
        hertz_model = wr.ContactModel(method="hertz")
        for mode in modes:
            c_s, t_hertz = time_loop(make_loop(mode, hertz_model, geometry, track, base, args.loop),
                                     args.repeats, args.loop)
            print(f"{n:9d} {'hertz ' + mode:>24} {t_hertz:9.1f} {1.0:6.2f} {c_s:9.2f}", flush=True)
            for ds, dth in combos:
                model = wr.ContactModel(method="nonhertz", ds=ds, dtheta=math.radians(dth))
                c_s, us = time_loop(make_loop(mode, model, geometry, track, base, args.loop),
                                    args.repeats, args.loop)
                label = f"nonhertz {ds * 1e3:.1f}mm/{dth:g}deg {mode}"
                print(f"{n:9d} {label:>24} {us:9.1f} {us / t_hertz:6.2f} {c_s:9.2f}", flush=True)


if __name__ == "__main__":
    main()
