"""Parameter studies: grids or lists of cases, vmapped batches sharded over the local
devices (`jax.sharding`), spread over processes or machines with Dask distributed, results
in a resumable tidy table (Parquet and CSV). See `_runner` for the output layout and how
to start a Dask cluster, `_study` for the TOML format."""

from ._cases import CASE_TYPES, CaseType, StaticCase, case_type
from ._runner import SweepSummary, run_batch_task, run_sweep, write_table
from ._shard import pad_batch, padded_size, run_sharded
from ._simulate import PAPER_FIG15, SimulateCase, fig15_table
from ._static import STATIC_METRICS, static_batch, static_start
from ._study import Study, case_key, load_study

__all__ = [
    "CASE_TYPES",
    "CaseType",
    "StaticCase",
    "case_type",
    "SweepSummary",
    "run_batch_task",
    "run_sweep",
    "write_table",
    "pad_batch",
    "padded_size",
    "run_sharded",
    "PAPER_FIG15",
    "SimulateCase",
    "fig15_table",
    "STATIC_METRICS",
    "static_batch",
    "static_start",
    "Study",
    "case_key",
    "load_study",
]
