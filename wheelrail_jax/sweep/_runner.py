"""Running a study: batches of cases in this process or on Dask workers, resumable.

Layout of the output folder `out_dir`:

- `cases/<key>.json`: one record per finished case (written by this process as soon as
  its batch returns): `key`, `status` (`"ok"`, `"not_converged"` or `"failed"`), `error`,
  `wall_time_s` (its batch's wall time divided by the cases in it, compilation included),
  `batch_size`, `devices`, `params`, `metrics`.
- `results.parquet` (pyarrow) and `results.csv`: the tidy table, one row per case of the
  study in its order, columns `key, status, error, wall_time_s, batch_size, devices`, then
  the parameters, then the metrics.

Rerunning resumes: cases with a record are skipped (failed ones are retried with
`retry_failed=True`). A failing batch is rerun case by case so that one bad case fails
alone, with its error recorded; it never stops the study.

Where the batches run (`workers`, `scheduler`):

- `workers=0`: in this process, every batch vmapped and sharded over `jax.devices()`;
- `workers=N` (N >= 1): an embedded Dask `LocalCluster` of N worker processes (one thread
  each; every worker shards its batches over its own devices; with this process's
  persistent compilation cache on, the workers use the same folder);
- `scheduler="tcp://host:8786"`: an existing Dask cluster, started for example with
  `dask scheduler` on one machine and `dask worker tcp://host:8786 --nthreads 1` on each
  machine (the workers need this package installed).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
import time
import traceback

from ._cases import case_type
from ._study import Study

__all__ = ["SweepSummary", "run_batch_task", "run_sweep", "write_table"]


@dataclasses.dataclass(frozen=True)
class SweepSummary:
    """`computed` (cases run now), `skipped` (already recorded), `failed` (cases of the
    study whose record says failed), `table` (path of results.parquet), `records` (all)."""

    computed: int
    skipped: int
    failed: int
    table: pathlib.Path
    records: list


def run_batch_task(type_name: str, group: dict, cases: list, size: int,
                   cache_dir: str | None = None) -> list:
    """Run one batch (on any process): records `{status, error, wall_time_s, batch_size,
    devices, metrics}` per case, in order. Importable by Dask workers. `cache_dir`: the
    submitting process's persistent compilation cache folder, switched on in a worker that
    has none, so that workers read the programs compiled before them."""
    import jax

    if cache_dir and not jax.config.jax_compilation_cache_dir:
        from ..compilation import enable_compilation_cache

        enable_compilation_cache(cache_dir)
    kind = case_type(type_name)
    devices = jax.devices()
    t0 = time.perf_counter()
    try:
        metrics = kind.run_batch(group, [kind.split(c)[1] for c in cases], devices, size)
        errors = [None] * len(cases)
    except Exception:  # noqa: BLE001  (recorded, never stops the study)
        if len(cases) > 1:
            return [r for c in cases for r in run_batch_task(type_name, group, [c], size)]
        metrics, errors = [{}], [traceback.format_exc(limit=3).strip()]
    wall = (time.perf_counter() - t0) / len(cases)
    out = []
    for m, err in zip(metrics, errors):
        status = "failed" if err else ("ok" if m.get("converged", True) else "not_converged")
        out.append({"status": status, "error": err, "wall_time_s": wall, "batch_size": size,
                    "devices": len(devices), "metrics": m})
    return out


def _write_record(folder: pathlib.Path, record: dict) -> None:
    tmp = folder / f".{record['key']}.json.tmp"
    tmp.write_text(json.dumps(_strict(record), sort_keys=True))
    os.replace(tmp, folder / f"{record['key']}.json")


def _strict(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _strict(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_strict(x) for x in v]
    return v


def _batches(study: Study, pending: list):
    """(group, [(key, params)]) chunks of at most batch_size cases sharing a group."""
    kind = case_type(study.case_type)
    groups: dict = {}
    for key, params in pending:
        group = kind.split(params)[0]
        groups.setdefault(json.dumps(group, sort_keys=True), (group, []))[1].append((key, params))
    for group, members in groups.values():
        for i in range(0, len(members), study.batch_size):
            yield group, members[i:i + study.batch_size]


def run_sweep(
    study: Study,
    out_dir,
    *,
    workers: int = 0,
    scheduler: str | None = None,
    progress: bool = True,
    retry_failed: bool = False,
    limit: int | None = None,
) -> SweepSummary:
    """Run the cases of `study` that have no record in `out_dir` and write the tables.

    **Arguments:** `study` (`Study`, e.g. from `load_study`); `out_dir` (created);
    `workers`: 0 = this process, N >= 1 = an embedded Dask LocalCluster of N processes;
    `scheduler`: address of an existing Dask scheduler (overrides `workers`); `progress`:
    tqdm bar counting cases; `retry_failed`: rerun cases recorded as failed; `limit`: run
    at most this many new cases (whole batches are cut; the rest waits for a rerun).

    **Returns:** `SweepSummary`.
    """
    from tqdm.auto import tqdm

    if not (isinstance(workers, int) and workers >= 0):
        raise ValueError(f"workers must be an integer >= 0, got {workers!r}")
    out = pathlib.Path(out_dir)
    folder = out / "cases"
    folder.mkdir(parents=True, exist_ok=True)
    records = {}
    for key in study.keys:
        path = folder / f"{key}.json"
        if path.is_file():
            rec = json.loads(path.read_text())
            if not (retry_failed and rec["status"] == "failed"):
                records[key] = rec
    pending = [(k, p) for k, p in zip(study.keys, study.cases) if k not in records]
    skipped = len(study.cases) - len(pending)
    if limit is not None:
        pending = pending[:max(int(limit), 0)]
    batches = list(_batches(study, pending))
    bar = tqdm(total=len(study.cases), initial=len(records), desc=study.name, unit="case",
               disable=not progress)
    computed = 0

    def store(members, results):
        nonlocal computed
        for (key, params), res in zip(members, results):
            rec = {"key": key, "params": params, **res}
            _write_record(folder, rec)
            records[key] = json.loads(json.dumps(_strict(rec)))
            computed += 1
        bar.update(len(members))

    try:
        if batches and scheduler is None and workers == 0:
            for group, members in batches:
                store(members, run_batch_task(study.case_type, group,
                                              [p for _, p in members], study.batch_size))
        elif batches:
            _run_dask(study, batches, store, workers, scheduler)
    finally:
        bar.close()
    table = write_table(study, records, out)
    failed = sum(1 for k in study.keys if records.get(k, {}).get("status") == "failed")
    return SweepSummary(computed, skipped, failed, table,
                        [records[k] for k in study.keys if k in records])


def _run_dask(study, batches, store, workers, scheduler):
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    import jax

    cache_dir = jax.config.jax_compilation_cache_dir
    try:
        futures = {}
        for group, members in batches:
            fut = client.submit(run_batch_task, study.case_type, group,
                                [p for _, p in members], study.batch_size, cache_dir,
                                pure=False)
            futures[fut] = members
        for fut in as_completed(futures):
            store(futures[fut], fut.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def write_table(study: Study, records: dict, out_dir) -> pathlib.Path:
    """`results.parquet` and `results.csv` of the recorded cases of `study` (module
    docstring); returns the Parquet path."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    out = pathlib.Path(out_dir)
    kind = case_type(study.case_type)
    rows = [records[k] for k in study.keys if k in records]
    # histories (`series_*`) stay in the case records
    metric_names = list(dict.fromkeys(m for r in rows for m in r["metrics"]
                                      if not m.startswith("series_")))
    columns = {name: [r.get(name) for r in rows]
               for name in ("key", "status", "error", "wall_time_s", "batch_size", "devices")}
    for name in kind.parameters:
        values = [r["params"].get(name) for r in rows]
        # a parameter given as number in one case and as word in another: write text
        if len({type(v) for v in values if v is not None} - {int, float}) and any(
                isinstance(v, (int, float)) for v in values):
            values = [None if v is None else str(v) for v in values]
        columns[name] = values
    for name in metric_names:
        columns[name] = [r["metrics"].get(name) for r in rows]
    table = pa.table({k: pa.array(v) for k, v in columns.items()})
    path = out / "results.parquet"
    pq.write_table(table, path)
    pacsv.write_csv(table, out / "results.csv")
    return path
