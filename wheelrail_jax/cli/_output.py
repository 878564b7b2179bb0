"""Output layer shared by every `wheelrail` subcommand: valid output only, no lost work.

Reuse these in new subcommands (e.g. `wheelrail simulate`):

- `dumps_strict(document, *, indent=None) -> str`: strict JSON (RFC 8259: no NaN, no
  Infinity). A non-finite number becomes `null` and, when the document is a dict, a
  message naming its place is appended to `document["warnings"]`.
- `strict_json(value) -> (clean, places)`: the same replacement without serialising.
- `check_output_path(path, option="--output") -> pathlib.Path | None`: raise `ValueError`
  before any work when a file cannot be written there (missing folder, a folder in its
  place, no write permission); `None` for `-` (stdout).
- `RowStream(path, fmt, fields=None)`: context manager writing JSON lines or CSV rows in
  batches as they are computed (`write(rows)` flushes each batch), so memory stays bounded.
  A file is written as `<path>.partial` and renamed to `path` only when the block ends
  normally: after Ctrl-C, SIGTERM, an error or a `kill -9`, the finished rows are kept in
  `<path>.partial`, whose name marks them incomplete (the message says so), and `path` is
  never a truncated file. `rows_written` counts the rows.
- `Terminated`: the `KeyboardInterrupt` that `RowStream.write` raises at its next batch
  after a SIGTERM (Ctrl-C likewise raises `KeyboardInterrupt` there; `handle_signals`);
  outside a stream both signals keep their default action. `cli.main` turns both into a
  one-line message and exit status 130 (SIGINT) or 143 (SIGTERM). A long loop needs
  nothing more than writing through `RowStream` (or saving its own chunks atomically, as
  `tables generate` does).
- `report_errors(command, messages, limit=20)`: per-row errors on stderr, at most `limit`.
- `FloatFriendlyParser`: `argparse.ArgumentParser` that takes any number a program prints
  (`-1.9e-10`, `-.5`, `-inf`) as an option's value rather than as an option name.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import math
import os
import pathlib
import re
import signal
import sys

__all__ = [
    "FloatFriendlyParser",
    "RowStream",
    "Terminated",
    "check_output_path",
    "dumps_row",
    "dumps_strict",
    "handle_signals",
    "report_errors",
    "strict_json",
]

# A negative number as Python, C or JavaScript print it, including exponents and inf/nan.
_NEGATIVE_NUMBER = re.compile(
    r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$|^-(?:inf|infinity|nan)$", re.IGNORECASE
)


class FloatFriendlyParser(argparse.ArgumentParser):
    """An `ArgumentParser` whose options accept negative numbers in any notation.

    argparse treats `-1.9e-10` as an option name (its pattern only knows `-1` and `-1.5`), so
    `--creepages -1.9e-10 0 0` fails with "expected 3 arguments". Subparsers created with
    `add_subparsers` inherit the class.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER


def strict_json(value, place: str = ""):
    """`(clean, places)`: `value` with every non-finite float (Python or NumPy) replaced by
    None, numpy scalars and arrays turned into Python values, and the list of the places
    (`contacts[0].fx_N`) where a replacement happened."""
    places: list[str] = []

    def walk(v, where):
        if isinstance(v, bool) or v is None or isinstance(v, (str, int)):
            return v
        if isinstance(v, float):
            if math.isfinite(v):
                return v
            places.append(where or "<document>")
            return None
        if isinstance(v, dict):
            return {k: walk(x, f"{where}.{k}" if where else str(k)) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [walk(x, f"{where}[{i}]") for i, x in enumerate(v)]
        tolist = getattr(v, "tolist", None)  # numpy scalars and arrays
        if tolist is not None:
            return walk(tolist(), where)
        raise TypeError(f"cannot write {type(v).__name__} as JSON at {where or '<document>'}")

    return walk(value, place), places


def dumps_strict(document, *, indent=None) -> str:
    """Strict JSON text of `document`; non-finite numbers become null with a warning.

    **Arguments:**

    - `document`: JSON-like data (dicts, lists, numbers, strings, numpy values).
    - `indent`: as for `json.dumps`.

    **Returns:** the text; a dict document gets a `warnings` list entry per replaced value.
    """
    clean, places = strict_json(document)
    if places and isinstance(clean, dict):
        clean.setdefault("warnings", [])
        clean["warnings"] = list(clean["warnings"]) + [
            f"{p}: not a finite number (NaN or infinity), written as null" for p in places
        ]
    return json.dumps(clean, indent=indent, allow_nan=False)


_STRICT_ENCODER = json.JSONEncoder(allow_nan=False)  # built once: json.dumps builds one per call


def dumps_row(row: dict) -> str:
    """One JSON line for a result row; a non-finite value becomes null and marks the row
    failed (`error` names the keys), so that no row looks valid when it is not."""
    try:
        return _STRICT_ENCODER.encode(row)
    except (ValueError, TypeError):
        clean, places = strict_json(row)
        if places:
            message = f"non-finite result ({', '.join(places)})"
            clean["error"] = f"{clean['error']}; {message}" if clean.get("error") else message
        return json.dumps(clean, allow_nan=False)


def check_output_path(path, option: str = "--output") -> pathlib.Path | None:
    """Check that a file can be written at `path`, before any computation.

    **Arguments:** `path` (str or path; `-` or None means stdout and is not checked),
    `option`: the option's name for the message.

    **Returns:** the `pathlib.Path` (None for stdout). **Raises** `ValueError` naming the
    option and the reason.
    """
    if path is None or str(path) == "-":
        return None
    target = pathlib.Path(path)
    if str(path).strip() == "":
        raise ValueError(f"{option}: empty file name")
    if target.is_dir():
        raise ValueError(f"{option} {target}: is a folder, give a file name")
    folder = target.parent if str(target.parent) else pathlib.Path(".")
    if not folder.is_dir():
        raise ValueError(f"{option} {target}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {target}: folder {folder} is not writable")
    if target.exists() and not os.access(target, os.W_OK):
        raise ValueError(f"{option} {target}: file exists and is not writable")
    return target


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that the same clean-up runs (exit status 143)."""

    exit_status = 143


# Signals received while a `RowStream` is open; its next `write` raises (an exception
# raised from the handler itself could land inside JAX's C++ code or a finaliser, where it
# crashes the process or is swallowed).
_TERMINATION_REQUESTED: list[int] = []


@contextlib.contextmanager
def handle_signals():
    """While the block runs, Ctrl-C (SIGINT) and SIGTERM only set a flag that
    `RowStream.write` turns into `KeyboardInterrupt` or `Terminated` at its next batch, so
    that the finished rows are kept, the exit message runs (also under `timeout` or
    `kill`), and the exception never lands inside JAX's C++ code or a finaliser, where
    Python swallows it or the process crashes. A second Ctrl-C raises at once. Every
    `RowStream` runs in this block; outside a stream the signals keep their default
    action (SIGTERM ends the process even during a long compilation). Main thread only."""
    try:
        previous = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)

        def request_termination(signum, frame):
            _TERMINATION_REQUESTED.append(signum)

        def request_interrupt(signum, frame):
            if _TERMINATION_REQUESTED:
                signal.default_int_handler(signum, frame)
            _TERMINATION_REQUESTED.append(signum)

        signal.signal(signal.SIGTERM, request_termination)
        signal.signal(signal.SIGINT, request_interrupt)
    except ValueError:  # not the main thread
        yield
        return
    _TERMINATION_REQUESTED.clear()
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous[0])
        signal.signal(signal.SIGINT, previous[1])
        _TERMINATION_REQUESTED.clear()


def report_errors(command: str, messages, limit: int = 20) -> None:
    """Print per-row error messages on stderr: the first `limit`, then a count."""
    count = 0
    for message in messages:
        count += 1
        if count <= limit:
            print(f"wheelrail {command}: {message}", file=sys.stderr)
    if count > limit:
        print(f"wheelrail {command}: ... {count - limit} more failed rows (see the 'error' "
              "field of the output)", file=sys.stderr)


class RowStream:
    """Write result rows in batches; a file appears under its name only when complete.

    **Arguments:**

    - `path`: output file, or `-` for stdout (written directly).
    - `fmt`: `"jsonl"` or `"csv"`.
    - `fields`: CSV columns (default: the keys of the first batch, in order, plus `error`);
      keys a later row adds that are not columns are dropped from the CSV (JSON lines keep
      every key).
    - `command`: name used in the message on an incomplete run.

    Use as `with RowStream(path, fmt) as out: out.write(rows)`. Rows are dicts; JSON lines go
    through `dumps_row` (non-finite values become null and mark the row failed), CSV cells
    that are not finite are left empty and the row's `error` says why.
    """

    def __init__(self, path, fmt: str, fields=None, *, command: str = "") -> None:
        if fmt not in ("jsonl", "csv"):
            raise ValueError(f"unknown output format {fmt!r}")
        self.path = None if str(path) == "-" else pathlib.Path(path)
        self.partial_path = None if self.path is None else self.path.with_name(
            self.path.name + ".partial")
        self.fmt = fmt
        self.fields = list(fields) if fields is not None else None
        self.command = command
        self.rows_written = 0
        self._stream = None
        self._csv = None
        self._signals = None

    def __enter__(self) -> "RowStream":
        if self.path is None:
            self._stream = sys.stdout
        else:
            self._stream = open(self.partial_path, "w", encoding="utf-8", newline="")
        self._signals = handle_signals()
        self._signals.__enter__()
        return self

    def _csv_writer(self, rows):
        if self._csv is None:
            if self.fields is None:
                fields = []
                for row in rows:
                    fields.extend(k for k in row if k not in fields and k != "error")
                self.fields = fields + ["error"]
            elif "error" not in self.fields:
                self.fields.append("error")
            self._csv = csv.DictWriter(self._stream, fieldnames=self.fields,
                                       lineterminator="\n", extrasaction="ignore")
            self._csv.writeheader()
        return self._csv

    def write(self, rows) -> None:
        """Write a batch of row dicts and flush it to the file."""
        if _TERMINATION_REQUESTED:
            if _TERMINATION_REQUESTED[0] == signal.SIGINT:
                raise KeyboardInterrupt
            raise Terminated()
        rows = list(rows)
        if not rows:
            return
        if self.fmt == "jsonl":
            self._stream.write("".join(dumps_row(r) + "\n" for r in rows))
        else:
            writer = self._csv_writer(rows)
            for row in rows:
                writer.writerow(_csv_cells(row))
        self._stream.flush()
        self.rows_written += len(rows)

    def __exit__(self, kind, error, traceback) -> bool:
        self._signals.__exit__(None, None, None)
        if self._stream is not sys.stdout:
            self._stream.close()
            if kind is None:
                os.replace(self.partial_path, self.path)
            else:
                what = "interrupted" if issubclass(kind, KeyboardInterrupt) else "stopped"
                name = f"wheelrail {self.command}" if self.command else "wheelrail"
                print(f"{name}: {what}; {self.rows_written} finished rows kept in "
                      f"{self.partial_path} (incomplete; {self.path} not written)",
                      file=sys.stderr)
        elif self._stream is not None:
            self._stream.flush()
        return False


def _csv_cells(row: dict) -> dict:
    if any(isinstance(v, (list, tuple)) for v in row.values()):  # e.g. warnings
        row = {k: "; ".join(map(str, v)) if isinstance(v, (list, tuple)) else v
               for k, v in row.items()}
    bad = [k for k, v in row.items() if isinstance(v, float) and not math.isfinite(v)]
    if not bad:
        return row
    cells = {k: ("" if k in bad else v) for k, v in row.items()}
    message = f"non-finite result ({', '.join(bad)})"
    cells["error"] = f"{row['error']}; {message}" if row.get("error") else message
    return cells
