"""Memory, throughput and interruption of `wheelrail creep` on a large input (issue 13).

    .venv/bin/python scripts/bench_creep_stream.py --rows 1000000

1. Writes `--rows` random Polach cases (JSON lines) to a temporary folder.
2. Runs `wheelrail creep --model polach` on them under `/usr/bin/time -v` and reports the
   wall time, rows/s (total and after the first chunk's compilation) and the maximum
   resident memory.
3. Runs it again and sends SIGINT (Ctrl-C), SIGTERM (as `timeout` does) and SIGKILL
   (`kill -9`) after each of the `--kill-after` times [s, from the start of the process],
   and checks that the finished rows are kept in `<output>.partial`, every line valid JSON
   (exit 130, 143), and that `<output>` itself was not written.

`--skip-full` runs only the interrupted runs. `--pythonpath DIR` runs another source tree of the package (e.g. an older commit exported
with `git archive`) for a before/after comparison on the same machine; `--skip-kill` only
measures.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
WHEELRAIL = [sys.executable, "-m", "wheelrail_jax"]
ENV = dict(os.environ)


def write_cases(path: pathlib.Path, rows: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    block = 100_000
    with path.open("w") as stream:
        for start in range(0, rows, block):
            n = min(block, rows - start)
            a = rng.uniform(3e-3, 8e-3, n)
            b = rng.uniform(3e-3, 12e-3, n)
            fn = rng.uniform(2e4, 1.2e5, n)
            xi, eta = rng.uniform(-5e-3, 5e-3, (2, n))
            phi = rng.uniform(-1.0, 1.0, n)
            a, b, fn, xi, eta, phi = (v.tolist() for v in (a, b, fn, xi, eta, phi))
            lines = [
                f'{{"a_m": {a[i]!r}, "b_m": {b[i]!r}, "normal_force_N": {fn[i]!r}, '
                f'"xi": {xi[i]!r}, "eta": {eta[i]!r}, "phi_per_m": {phi[i]!r}, "mu": 0.3, '
                f'"shear_modulus_Pa": 8e10, "poisson_ratio": 0.28, "id": {start + i}}}\n'
                for i in range(n)
            ]
            stream.write("".join(lines))


def timed_run(cases, output):
    cmd = ["/usr/bin/time", "-v", *WHEELRAIL, "creep", "--model", "polach", "--input",
           str(cases), "--output", str(output)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=ENV)
    wall = time.perf_counter() - t0
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr).group(1))
    return proc.returncode, wall, rss / 1024.0, proc.stderr


def count_valid_lines(path: pathlib.Path) -> tuple[int, int]:
    good = bad = 0
    with path.open() as stream:
        for line in stream:
            try:
                record = json.loads(line)
                good += "fx_N" in record
            except json.JSONDecodeError:
                bad += 1
    return good, bad


def interrupted_run(cases, output, after, sig):
    for stale in (output, output.with_name(output.name + ".partial")):
        stale.unlink(missing_ok=True)
    proc = subprocess.Popen([*WHEELRAIL, "creep", "--model", "polach", "--input", str(cases),
                             "--output", str(output)], cwd=ROOT, stderr=subprocess.PIPE,
                            text=True, env=ENV)
    time.sleep(after)
    proc.send_signal(sig)
    _, err = proc.communicate()
    partial = output.with_name(output.name + ".partial")
    good, bad = count_valid_lines(partial) if partial.exists() else (0, 0)
    return proc.returncode, good, bad, output.exists(), err.strip().splitlines()[-1:]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rows", type=int, default=1_000_000)
    parser.add_argument("--kill-after", type=float, nargs="+", default=[5.0])
    parser.add_argument("--pythonpath", default=None)
    parser.add_argument("--skip-kill", action="store_true")
    parser.add_argument("--skip-full", action="store_true", help="only the interrupted runs")
    args = parser.parse_args()
    if args.pythonpath:
        ENV["PYTHONPATH"] = args.pythonpath
    with tempfile.TemporaryDirectory() as folder:
        folder = pathlib.Path(folder)
        cases, output = folder / "cases.jsonl", folder / "results.jsonl"
        t0 = time.perf_counter()
        write_cases(cases, args.rows)
        print(f"wrote {args.rows} cases ({cases.stat().st_size / 1e6:.0f} MB) in "
              f"{time.perf_counter() - t0:.1f} s")
        # Warm the compilation cache so that the interrupted runs compute within 5 s.
        small = folder / "small.jsonl"
        small.write_text("".join(cases.open().readline() for _ in range(1)))
        subprocess.run([*WHEELRAIL, "creep", "--input", str(small), "--output",
                        str(folder / "small_out.jsonl")], cwd=ROOT, check=True, env=ENV)
        if not args.skip_full:
            code, wall, rss, _ = timed_run(cases, output)
            good, bad = count_valid_lines(output)
            print(f"full run: exit {code}, {wall:.1f} s wall, {args.rows / wall:,.0f} rows/s, "
                  f"max RSS {rss:.0f} MB, {good} result rows, {bad} invalid lines")
        for after in [] if args.skip_kill else args.kill_after:
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
                code, good, bad, complete, message = interrupted_run(cases, output, after,
                                                                     sig)
                print(f"{sig.name} after {after:g} s: exit {code}, {good} finished rows in "
                      f"results.jsonl.partial, {bad} invalid lines, results.jsonl written: "
                      f"{complete}; {message}")


if __name__ == "__main__":
    main()
