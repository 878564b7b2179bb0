"""Benchmark of the contact search (eq. 18): microseconds per wheelset state and per contact
(side x zone) at batch sizes 1, 64, 1024 and 4096, compilation excluded.

S1002 (tread and flange zones) on UIC60 1:40, tangent track; random states with shifts in
+-8 mm, yaw in +-5 mrad and the wheelset near its zero-load height. Each batch size is
compiled first, then timed over repeated calls ending in `block_until_ready`. Ratios are
against batch 1 in the same process. `warm` is the search warm-started from the solution
of states 1 um away (`find_contacts(..., guess=...)`, as a simulation carries it from
step to step); `fallback` says when the warm start fell back to the full search.

    python scripts/bench_contact_search.py [--sizes 1 64 1024 4096] [--min-time 1.0]
"""

from __future__ import annotations

import argparse
import time

import jax
import numpy as np

import wheelrail_jax  # noqa: F401  (float64)
from wheelrail_jax.detection import find_contacts
from wheelrail_jax.geometry import WheelsetGeometry, WheelsetState
from wheelrail_jax.profiles import s1002, split_tread_flange, uic60
from wheelrail_jax.track import tangent_track


def states(n: int, seed: int = 0) -> WheelsetState:
    rng = np.random.default_rng(seed)
    y = rng.uniform(-0.008, 0.008, n)
    return WheelsetState(
        x=rng.uniform(0.0, 10.0, n),
        y=y,
        z=0.46 - 0.0001 + 0.5 * np.maximum(np.abs(y) - 0.006, 0.0),
        roll=-0.07 * y,
        yaw=rng.uniform(-0.005, 0.005, n),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 4096])
    parser.add_argument("--min-time", type=float, default=1.0, help="seconds of timed calls per size")
    args = parser.parse_args()

    geometry = WheelsetGeometry.build(split_tread_flange(s1002()), nominal_radius=0.46, profile_distance=1.5)
    track = tangent_track(uic60(cant=1 / 40))
    contacts_per_state = 2 * geometry.num_zones
    print(f"device: {jax.devices()[0].device_kind} ({jax.default_backend()}), "
          f"{contacts_per_state} contacts (side x zone) per state")
    print(f"{'batch':>6} {'compile s':>10} {'calls':>6} {'us/state':>10} {'us/contact':>11} "
          f"{'vs batch 1':>11} {'warm us/contact':>16}")
    baseline = None
    for n in args.sizes:
        state = states(n)
        t0 = time.perf_counter()
        out = find_contacts(geometry, track, state)
        jax.block_until_ready(out)
        compile_s = time.perf_counter() - t0
        calls, elapsed = 0, 0.0
        while elapsed < args.min_time or calls < 3:
            t0 = time.perf_counter()
            jax.block_until_ready(find_contacts(geometry, track, state))
            elapsed += time.perf_counter() - t0
            calls += 1
        per_state = elapsed / calls / n * 1e6
        baseline = baseline or per_state
        converged = float(np.mean(np.asarray(out.converged)))
        near = WheelsetState(x=state.x, y=state.y + 1e-6, z=state.z, roll=state.roll, yaw=state.yaw)
        guess = find_contacts(geometry, track, near).unknowns
        warm = find_contacts(geometry, track, state, guess=guess)
        jax.block_until_ready(warm)
        calls_w, elapsed_w = 0, 0.0
        while elapsed_w < args.min_time or calls_w < 3:
            t0 = time.perf_counter()
            jax.block_until_ready(find_contacts(geometry, track, state, guess=guess))
            elapsed_w += time.perf_counter() - t0
            calls_w += 1
        warm_us = elapsed_w / calls_w / n * 1e6 / contacts_per_state
        fallback = "" if bool(np.all(np.asarray(warm.warm_start))) else " fallback"
        print(f"{n:6d} {compile_s:10.2f} {calls:6d} {per_state:10.2f} {per_state / contacts_per_state:11.2f} "
              f"{baseline / per_state:10.1f}x {warm_us:16.2f}{fallback}   (converged {converged:.1%})")


if __name__ == "__main__":
    main()
