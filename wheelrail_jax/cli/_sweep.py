"""`wheelrail sweep`: a parameter study from a TOML file (`wheelrail_jax/sweep/_study.py`).

    wheelrail sweep --config study.toml --out results/ [--workers 2 | --scheduler ADDRESS]

Cases that share array shapes run as vmapped batches sharded over the local devices; the
batches are spread over Dask workers: an embedded local cluster of `--workers N` processes
(default 1; 0 runs in this process), or an existing cluster with `--scheduler
tcp://HOST:8786` (start one with `dask scheduler`, and `dask worker tcp://HOST:8786
--nthreads 1` on each machine). Results: `OUT/results.parquet`, `OUT/results.csv`, one
row per case, and `OUT/cases/*.json`; rerunning resumes (finished cases are skipped).
"""

from __future__ import annotations

import argparse
import json


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep", help="parameter study: batched, sharded, on Dask workers, resumable",
        description=__doc__.split("\n\n")[2],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--config", required=True, help="study TOML file")
    p.add_argument("--out", required=True, help="output folder (rerun to resume)")
    p.add_argument("--workers", type=int, default=1,
                   help="Dask worker processes of an embedded local cluster (0: this process)")
    p.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    p.add_argument("--batch-size", type=int, default=None,
                   help="cases per batch (default: the study file's batch_size, else 8)")
    p.add_argument("--retry-failed", action="store_true", help="rerun cases recorded as failed")
    p.add_argument("--limit", type=int, default=None, help="run at most this many new cases")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    import dataclasses

    from ..sweep import load_study, run_sweep

    if args.workers < 0:
        raise ValueError(f"--workers must be >= 0, got {args.workers}")
    study = load_study(args.config)
    if args.batch_size is not None:
        if not 1 <= args.batch_size <= 4096:
            raise ValueError(f"--batch-size must lie in [1, 4096], got {args.batch_size}")
        study = dataclasses.replace(study, batch_size=args.batch_size)
    summary = run_sweep(study, args.out, workers=args.workers, scheduler=args.scheduler,
                        progress=not args.no_progress, retry_failed=args.retry_failed,
                        limit=args.limit)
    print(json.dumps({"cases": len(study.cases), "computed": summary.computed,
                      "skipped": summary.skipped, "failed": summary.failed,
                      "table": str(summary.table)}))
    return 0
