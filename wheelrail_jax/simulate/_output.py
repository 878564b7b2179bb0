"""Results on disk: `results.csv` appended block by block, `summary.json` as strict JSON.

A run's folder holds

- `results.csv`: a header of column names (`time_s` first), then one row per output time,
  written after every integration chunk, flushed and `fsync`ed, so that a run killed at any
  moment keeps every finished block (at most the last, unfinished line is cut; the reader
  drops it). Only finite values are written.
- `summary.json`: written when the writer opens (`status: "running"`), updated after every
  block (rows and last time) and replaced by the run's summary at the end; always through a
  temporary file and a rename, so it is never half written. A summary still saying
  `running` marks a run that was killed before it could finish. Strict JSON (RFC 8259): a
  non-finite number is written as `null` and named in `warnings`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import io
import json
import math
import os
import pathlib
import tempfile
import typing

import numpy as np

__all__ = ["NonFiniteResultError", "ResultsWriter", "check_output_dir", "read_results",
           "strict_json_document"]

RESULTS_FILE = "results.csv"
SUMMARY_FILE = "summary.json"
STATUSES = ("running", "completed", "interrupted", "failed")
_FORMAT = "%.12g"  # 12 significant digits: micrometres of a 1000 m arc length


class NonFiniteResultError(ValueError):
    """A block holds a NaN or an infinity; the rows before it were written, the rest not.
    `time_s` is the output time of the first bad row (None without a `time_s` column) and
    `column` its column."""

    def __init__(self, message: str, column: str, time_s: float | None):
        super().__init__(message)
        self.column = column
        self.time_s = time_s


def strict_json_document(document: dict) -> dict:
    """`document` as JSON-ready data: numpy scalars and arrays, enums, paths, dataclasses and
    tuples turned into plain values; every non-finite number replaced by None and named in
    the document's `warnings` list (`"summary.wall_s: not a finite number (nan), written as
    null"`)."""
    warnings: list[str] = []

    def walk(v, where):
        if v is None or isinstance(v, (bool, str)):
            return v
        if isinstance(v, enum.Enum):
            return walk(v.value, where)
        if isinstance(v, os.PathLike):
            return os.fspath(v)
        if isinstance(v, (int, np.integer)) and not isinstance(v, np.bool_):
            return int(v)
        if isinstance(v, np.bool_):
            return bool(v)
        if isinstance(v, (float, np.floating)):
            if math.isfinite(v):
                return float(v)
            warnings.append(f"{where}: not a finite number ({float(v)}), written as null")
            return None
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            v = {f.name: getattr(v, f.name) for f in dataclasses.fields(v)}
        if isinstance(v, typing.Mapping):
            return {str(k): walk(x, f"{where}.{k}") for k, x in v.items()}
        if isinstance(v, np.ndarray):
            v = v.tolist()
        if isinstance(v, (list, tuple)):
            return [walk(x, f"{where}[{i}]") for i, x in enumerate(v)]
        raise TypeError(f"{where}: cannot write {type(v).__name__} as JSON")

    clean = walk(dict(document), "summary")
    if warnings:
        clean["warnings"] = list(clean.get("warnings") or []) + warnings
    return clean


def _write_atomic(path: pathlib.Path, text: str) -> None:
    """Write `text` to `path` through a temporary file in the same folder and a rename."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def _fsync_dir(folder: pathlib.Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # not possible on every platform; the rename itself is atomic
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def check_output_dir(out_dir) -> pathlib.Path:
    """Create `out_dir` (and its parents) if needed and check that files can be written in
    it; `ValueError` naming the folder and the reason otherwise. Cheap: call it before any
    computation."""
    folder = pathlib.Path(out_dir).expanduser()
    if str(out_dir).strip() == "":
        raise ValueError("output folder: empty name")
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"output folder {folder}: exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"output folder {folder}: cannot be created ({err.strerror or err})"
                         ) from None
    for name in (RESULTS_FILE, SUMMARY_FILE):
        target = folder / name
        if target.is_dir():
            raise ValueError(f"output folder {folder}: {name} is a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-test.", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise ValueError(f"output folder {folder}: not writable ({err.strerror or err})"
                         ) from None
    return folder


class ResultsWriter:
    """Streams a simulation's results to `out_dir/results.csv` and `out_dir/summary.json`.

    **Arguments:**

    - `out_dir`: output folder; created if missing. Checked at once: a folder that cannot
      be written raises `ValueError` before any work. An earlier run's files there are
      replaced.
    - `columns`: the CSV column names in order (`time_s` first; unique; no commas, quotes
      or white space).

    **Use:** `append(block)` after every chunk, `finish(summary)` at the end (or use it as a
    context manager: leaving the block by an exception without `finish` writes the summary
    with status `interrupted` for `KeyboardInterrupt`, `failed` otherwise, and re-raises).
    `rows` counts the rows written, `last_time_s` is the last row's time.
    """

    def __init__(self, out_dir, columns: typing.Sequence[str]):
        columns = [str(c) for c in columns]
        if not columns:
            raise ValueError("results: no columns")
        bad = [c for c in columns if not c or any(ch in c for ch in ',"\'\n\r\t ')]
        if bad:
            raise ValueError(f"results: column name {bad[0]!r} cannot be written to CSV")
        duplicates = sorted({c for c in columns if columns.count(c) > 1})
        if duplicates:
            raise ValueError(f"results: duplicate column {duplicates[0]!r}")
        self.out_dir = check_output_dir(out_dir)
        self.columns = tuple(columns)
        self.results_path = self.out_dir / RESULTS_FILE
        self.summary_path = self.out_dir / SUMMARY_FILE
        self.rows = 0
        self.last_time_s: float | None = None
        self.error: NonFiniteResultError | None = None
        self.finished = False
        self._file = open(self.results_path, "w", encoding="utf-8", newline="\n")
        try:
            self._file.write(",".join(self.columns) + "\n")
            self._sync()
            self._write_progress()
        except BaseException:
            self._file.close()
            raise

    # ------------------------------------------------------------------ rows

    def _sync(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def _write_progress(self) -> None:
        _write_atomic(self.summary_path, json.dumps(strict_json_document({
            "status": "running", "rows": self.rows, "last_time_s": self.last_time_s,
            "note": "the run has not finished (or was killed): results.csv holds the rows "
                    "computed so far"}), indent=2) + "\n")

    def append(self, block: typing.Mapping[str, np.ndarray]) -> int:
        """Write a block of rows: `block` maps every column name to a 1-D array, all of one
        length. Rows are written, flushed and `fsync`ed before this returns.

        **Returns:** the number of rows written.

        **Raises** `ValueError` for missing or unknown columns, ragged lengths or a
        `time_s` that does not increase; `NonFiniteResultError` when a value is NaN or
        infinite: the rows before the first such row are written, the block's other rows
        are not, and `finish` then reports the run as failed.
        """
        if self.finished:
            raise ValueError("results: append after finish")
        missing = [c for c in self.columns if c not in block]
        if missing:
            raise ValueError(f"results: block lacks column {missing[0]!r}")
        extra = [k for k in block if k not in self.columns]
        if extra:
            raise ValueError(f"results: unknown column {extra[0]!r}")
        arrays = [np.asarray(block[c], dtype=np.float64) for c in self.columns]
        for name, a in zip(self.columns, arrays):
            if a.ndim != 1:
                raise ValueError(f"results: column {name!r} must be 1-D, got shape {a.shape}")
            if a.shape != arrays[0].shape:
                raise ValueError(f"results: column {name!r} has {a.size} values, "
                                 f"{self.columns[0]!r} has {arrays[0].size}")
        if arrays[0].size == 0:
            return 0
        data = np.stack(arrays, axis=1)
        finite = np.isfinite(data)
        good = data.shape[0] if finite.all() else int(np.argmin(finite.all(axis=1)))
        if "time_s" in self.columns:
            t = data[:, self.columns.index("time_s")]
            steps = np.diff(t[:good]) if good else np.empty(0)
            if np.any(steps <= 0) or (good and self.last_time_s is not None
                                      and t[0] <= self.last_time_s):
                raise ValueError("results: time_s must increase from row to row (block "
                                 f"starts at {t[0]!r} s after {self.last_time_s!r} s)")
        self._write_rows(data[:good])
        if good < data.shape[0]:
            column = self.columns[int(np.argmin(finite[good]))]
            time_s = float(data[good, self.columns.index("time_s")]) \
                if "time_s" in self.columns else None
            at = f"at t = {time_s!r} s" if time_s is not None and math.isfinite(time_s) \
                else f"in row {self.rows + 1}"
            self.error = NonFiniteResultError(
                f"non-finite value ({data[good, self.columns.index(column)]}) in column "
                f"{column!r} {at}; {self.rows} finite rows kept", column, time_s)
            raise self.error
        return good

    def _write_rows(self, data: np.ndarray) -> None:
        if data.shape[0] == 0:
            return
        text = io.StringIO()
        np.savetxt(text, data, fmt=_FORMAT, delimiter=",")
        self._file.write(text.getvalue())
        self._sync()
        self.rows += data.shape[0]
        if "time_s" in self.columns:
            self.last_time_s = float(data[-1, self.columns.index("time_s")])
        self._write_progress()

    # ------------------------------------------------------------------ end

    def finish(self, summary: typing.Mapping) -> dict:
        """Close `results.csv` and write `summary` to `summary.json` atomically as strict
        JSON.

        **Arguments:** `summary`: the run's summary (`status` one of `completed`,
        `interrupted`, `failed`; numbers, strings, lists, dicts, numpy values, enums,
        dataclasses). `rows` (the rows in results.csv) is added. After a non-finite block
        a `completed` status becomes `failed` with the reason.

        **Returns:** the JSON document written.
        """
        if self.finished:
            raise ValueError("results: finish called twice")
        document = dict(summary)
        status = document.get("status")
        if status not in STATUSES[1:]:
            raise ValueError(f"summary.status: must be one of {', '.join(STATUSES[1:])}, got "
                             f"{status!r}")
        if self.error is not None and status == "completed":
            document.update(status="failed", reason=str(self.error),
                            stopped_at_s=self.last_time_s)
        document["rows"] = self.rows
        clean = strict_json_document(document)
        self._file.close()
        _write_atomic(self.summary_path, json.dumps(clean, indent=2, allow_nan=False) + "\n")
        self.finished = True
        return clean

    def close(self) -> None:
        """Close the CSV file without a final summary (`summary.json` keeps `running`)."""
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> "ResultsWriter":
        return self

    def __exit__(self, kind, error, traceback) -> bool:
        if not self.finished and kind is not None:
            status = "interrupted" if issubclass(kind, KeyboardInterrupt) else "failed"
            self.finish({"status": status, "stopped_at_s": self.last_time_s,
                         "reason": f"{kind.__name__}: {error}" if str(error) else kind.__name__})
        self.close()
        return False


def read_results(out_dir) -> tuple[dict[str, np.ndarray], dict]:
    """Read a run's folder back (NumPy only).

    **Arguments:** `out_dir`: a folder written by `ResultsWriter`.

    **Returns:** `(columns, summary)`: `columns` maps each CSV column name, in file order,
    to a float64 array (one value per row); `summary` is the content of `summary.json`
    (`{"status": "unknown", ...}` when the file is missing). A last line cut by a killed run
    is dropped and named in `summary["warnings"]`.

    **Raises** `FileNotFoundError` without `results.csv`, `ValueError` for a malformed file.
    """
    folder = pathlib.Path(out_dir)
    path = folder / RESULTS_FILE
    if not path.is_file():
        raise FileNotFoundError(f"results file not found: {path}")
    text = path.read_text(encoding="utf-8")
    warnings = []
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    elif len(lines) > 1:  # no newline at the end: a line cut by a killed run
        lines.pop()
        warnings.append(f"{path}: the last line was incomplete and was dropped")
    if not lines:
        raise ValueError(f"{path}: empty file (no header)")
    names = lines[0].split(",")
    if len(set(names)) != len(names) or not all(names):
        raise ValueError(f"{path}: header with empty or duplicate column names")
    rows = lines[1:]
    try:
        data = np.loadtxt(rows, delimiter=",", dtype=np.float64, ndmin=2) if rows else \
            np.empty((0, len(names)))
    except ValueError as err:
        raise ValueError(f"{path}: malformed row ({err})") from None
    if data.shape[1] != len(names):
        raise ValueError(f"{path}: rows have {data.shape[1]} values, the header "
                         f"{len(names)} names")
    columns = {name: data[:, i].copy() for i, name in enumerate(names)}
    summary_path = folder / SUMMARY_FILE
    if summary_path.is_file():
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    else:
        summary = {"status": "unknown", "reason": f"{summary_path} is missing"}
    if warnings:
        summary["warnings"] = list(summary.get("warnings") or []) + warnings
    return columns, summary
