"""Sweep throughput: static contact cases per second at batch sizes 1, 8 and 64.

    python scripts/bench_sweep.py [--method hertz|nonhertz] [--cases 128] [--batches 1 8 64]

For every batch size a static study (shift, load and epsilon varied, `--cases` cases)
runs through `sweep.run_sweep` in this process on `jax.devices()`, records and tables
included. A first sweep of the same shapes (in a scratch folder) compiles; the timed sweep
then runs from a fresh output folder, so the number is the steady throughput (compilation
is printed separately). Cases of one batch are vmapped; a batch is sharded over the
devices (use XLA_FLAGS=--xla_force_host_platform_device_count=N to split one CPU).
"""

from __future__ import annotations

import argparse
import tempfile
import time


def study(n, batch, method, ds, dtheta_deg, offset=0.0):
    from wheelrail_jax.sweep import Study

    cases = [{"shift_m": round(-0.004 + 0.008 * k / max(n - 1, 1) + offset, 9),
              "vertical_load_N": 8000.0 + 50.0 * (k % 7),
              "epsilon": 0.5 + 0.01 * (k % 5)} for k in range(n)]
    return Study.build("static", base={"method": method, "ds_m": ds, "dtheta_deg": dtheta_deg},
                       cases=cases, batch_size=batch, name=f"bench-b{batch}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--method", choices=("hertz", "nonhertz"), default="hertz")
    parser.add_argument("--cases", type=int, default=128)
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 8, 64])
    parser.add_argument("--ds", type=float, default=2e-4)
    parser.add_argument("--dtheta-deg", type=float, default=5.0)
    args = parser.parse_args(argv)

    import jax

    import wheelrail_jax  # noqa: F401
    from wheelrail_jax.sweep import run_sweep

    print(f"static {args.method} cases (ds = {args.ds} m, dtheta = {args.dtheta_deg} deg), "
          f"{len(jax.devices())} device(s) {jax.devices()[0].platform}")
    print(f"{'batch':>6} {'cases':>6} {'compile+first s':>16} {'run s':>8} {'cases/s':>9} "
          f"{'ms/case':>8}")
    for batch in args.batches:
        n = max(args.cases, batch)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            run_sweep(study(batch, batch, args.method, args.ds, args.dtheta_deg, 1e-6),
                      f"{tmp}/warm", progress=False)
            warm = time.perf_counter() - t0
            t0 = time.perf_counter()
            s = run_sweep(study(n, batch, args.method, args.ds, args.dtheta_deg), f"{tmp}/run",
                          progress=False)
            wall = time.perf_counter() - t0
        assert s.computed == n and s.failed == 0
        print(f"{batch:6d} {n:6d} {warm:16.1f} {wall:8.2f} {n / wall:9.2f} "
              f"{1e3 * wall / n:8.2f}", flush=True)


if __name__ == "__main__":
    main()
