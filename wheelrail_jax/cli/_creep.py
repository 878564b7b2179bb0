"""`wheelrail creep`: tangential creep forces for a batch of contacts from a file.

    wheelrail creep --model polach --input cases.jsonl --output results.jsonl

One case per JSON line (or CSV row). Keys (SI units): `a_m`, `b_m` (semi-axes, a along the
rolling direction x, b lateral), `normal_force_N`, `xi`, `eta`, `phi_per_m` (creepages of the
wheel relative to the rail), `mu`, `shear_modulus_Pa`, `poisson_ratio`; each model lists the
keys it needs (`wheelrail creep --list-models`). Output per case: `line`, `fx_N`, `fy_N`,
`mz_Nm` (on the wheel, contact axes, moment about the patch centre) plus model-specific
fields; `id`, `case` and `name` are copied through. A bad line (a missing, unknown or
non-numeric key, a value out of range) gives an output record with `error` (naming the
line and the key) and a message on stderr; so does a result that is not finite. The other
lines are still computed and the exit code is 1.

Rows are read, evaluated and written in chunks of 4096 (`_output.RowStream`), so memory
stays bounded for any input size; a file output is written as `<output>.partial` and
renamed when complete. Ctrl-C (or SIGTERM) stops with exit status 130 (143) and keeps the
finished rows in `<output>.partial`.

## Adding models

`MODELS` maps a name to a `CreepModel`: the required input keys, optional keys with
defaults, and `evaluate(columns) -> outputs`, a vectorised function of 1-D float arrays (one
entry per case) returning 1-D arrays, at least `fx_N`, `fy_N`, `mz_Nm` (listed in
`outputs`, the CSV columns). All valid lines are evaluated in one call per chunk, padded
to a few fixed sizes so that jit compiles rarely.
The optional module `wheelrail_jax.cli._creep_rolling` may define its own `MODELS` dict
(values `CreepModel` or mappings of its fields); it is merged when the command is built.
Value checks for the common keys are in `KEY_CHECKS`; a model may add its own (`checks`).
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import importlib
import itertools
import json
import math
import operator
import os
import pathlib
import secrets
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping

import numpy as np

from ._output import RowStream, check_output_path, report_errors

__all__ = ["CreepModel", "KEY_CHECKS", "MODELS", "available_models", "evaluate_chunks",
           "evaluate_records"]

# Padded batch sizes; larger inputs are split into chunks of the largest size.
_PAD_SIZES = (16, 256, 4096)
_PASSTHROUGH = ("id", "case", "name")


@dataclasses.dataclass(frozen=True)
class _RangeCheck:
    """A value check: `check(v)` gives None or the message for one value, `check.valid(a)`
    the mask of valid values of an array (a chunk's column at once)."""

    valid: Callable[[np.ndarray], np.ndarray]
    message: str

    def __call__(self, value: float) -> str | None:
        return None if self.valid(np.float64(value)) else self.message


_positive = _RangeCheck(lambda v: v > 0.0, "must be > 0")
_nonnegative = _RangeCheck(lambda v: v >= 0.0, "must be >= 0")
_poisson = _RangeCheck(lambda v: (0.0 <= v) & (v < 0.5), "must lie in [0, 0.5)")
_unit_interval = _RangeCheck(lambda v: (0.0 < v) & (v <= 1.0), "must lie in (0, 1]")


# Checks applied to every key of this name that a model reads (finite is always required).
KEY_CHECKS: dict[str, Callable[[float], str | None]] = {
    "a_m": _positive,
    "b_m": _positive,
    "b_neg_m": _positive,
    "b_pos_m": _positive,
    "normal_force_N": _nonnegative,
    "mu": _nonnegative,
    "shear_modulus_Pa": _positive,
    "poisson_ratio": _poisson,
    "k_a": _unit_interval,
    "k_s": _unit_interval,
    "friction_ratio": _positive,
    "friction_decay_s_per_m": _nonnegative,
    "speed_m_per_s": _nonnegative,
}


@dataclasses.dataclass(frozen=True)
class CreepModel:
    """A creep-force model usable by `wheelrail creep`.

    **Arguments:**

    - `required`: input keys every case must give.
    - `evaluate`: `evaluate(columns) -> outputs`; `columns` maps each required and optional
      key to a 1-D float array (one entry per case, padded), `outputs` maps output keys
      (at least `fx_N`, `fy_N`, `mz_Nm`) to 1-D arrays of the same length.
    - `optional`: optional keys and their defaults.
    - `checks`: extra value checks `key -> check(value) -> message or None`.
    - `case_check`: check of a whole case `check(values) -> message or None` (relations
      between keys); the message should name the key.
    - `case_valid`: optional vectorised `case_check`: `case_valid(columns) -> mask` of the
      cases that pass (a chunk at once); the cases it rejects get `case_check`'s message.
    - `description`: one line for `--list-models`.
    - `outputs`: the output keys, in the order of the CSV columns.
    - `flags`: output keys whose nonzero value adds a warning (`key -> message`) to the row.
    """

    required: tuple[str, ...]
    evaluate: Callable[[dict[str, np.ndarray]], dict[str, np.ndarray]]
    optional: Mapping[str, float] = dataclasses.field(default_factory=dict)
    checks: Mapping[str, Callable[[float], str | None]] = dataclasses.field(
        default_factory=dict
    )
    case_check: Callable[[dict[str, float]], str | None] | None = None
    case_valid: Callable[[dict[str, np.ndarray]], np.ndarray] | None = None
    description: str = ""
    outputs: tuple[str, ...] = ("fx_N", "fy_N", "mz_Nm")
    flags: Mapping[str, str] = dataclasses.field(default_factory=dict)


def _evaluate_polach(columns):
    import jax.numpy as jnp

    outputs = _polach_batch(*(jnp.asarray(columns[k]) for k in _POLACH_ARGS))
    fx, fy, mz, mu_used = (np.asarray(v) for v in outputs)
    limit = mu_used * columns["normal_force_N"]
    safe = np.where(limit > 0, limit, 1.0)
    ratio = np.where(limit > 0, np.hypot(fx, fy) / safe, 0.0)
    return {"fx_N": fx, "fy_N": fy, "mz_Nm": mz, "mu_used": mu_used, "f_over_mu_n": ratio}


def _polach_factor_order(values):
    """k_S <= k_A (Polach 2005), for one case or for columns of cases."""
    return values["k_s"] <= values["k_a"]


_POLACH_ARGS = (
    "a_m", "b_m", "normal_force_N", "xi", "eta", "phi_per_m", "mu", "shear_modulus_Pa",
    "poisson_ratio", "k_a", "k_s", "friction_ratio", "friction_decay_s_per_m", "speed_m_per_s",
)


def _polach_batch_impl(a, b, n, xi, eta, phi, mu, g, nu, k_a, k_s, ratio, decay, speed):
    from ..tangential import Polach

    model = Polach(k_a=k_a, k_s=k_s, friction_ratio=ratio, friction_decay=decay,
                   falling_friction=True)
    fx, fy, mz = model(a, b, n, xi, eta, phi, mu, g, nu, speed=speed)
    return fx, fy, mz, model.friction_used(xi, eta, phi, a, mu, speed)


def _lazy_jit(function):
    compiled = {}

    def wrapper(*args):
        if "f" not in compiled:
            import jax

            from .. import _load_all

            _load_all()  # no library module may be imported for the first time under jit
            compiled["f"] = jax.jit(function)
        return compiled["f"](*args)

    return wrapper


_polach_batch = _lazy_jit(_polach_batch_impl)


def _linear_batch_impl(a, b, xi, eta, phi, g, nu):
    from ..tangential import kalker_coefficients, kalker_linear

    return kalker_linear(a, b, xi, eta, phi, g, nu) + kalker_coefficients(a / b, nu)


_linear_batch = _lazy_jit(_linear_batch_impl)


def _evaluate_linear(columns):
    import jax.numpy as jnp

    keys = ("a_m", "b_m", "xi", "eta", "phi_per_m", "shear_modulus_Pa", "poisson_ratio")
    fx, fy, mz, c11, c22, c23, c33 = (
        np.asarray(v) for v in _linear_batch(*(jnp.asarray(columns[k]) for k in keys))
    )
    return {"fx_N": fx, "fy_N": fy, "mz_Nm": mz, "c11": c11, "c22": c22, "c23": c23,
            "c33": c33}


MODELS: dict[str, CreepModel] = {
    "polach": CreepModel(
        required=("a_m", "b_m", "normal_force_N", "xi", "eta", "phi_per_m", "mu",
                  "shear_modulus_Pa", "poisson_ratio"),
        optional={"k_a": 1.0, "k_s": 1.0, "friction_ratio": 1.0,
                  "friction_decay_s_per_m": 0.0, "speed_m_per_s": 0.0},
        evaluate=_evaluate_polach,
        outputs=("fx_N", "fy_N", "mz_Nm", "mu_used", "f_over_mu_n"),
        case_check=lambda v: None if _polach_factor_order(v) else (
            f"key 'k_s': must be <= k_a = {v['k_a']}, got {v['k_s']}"
        ),
        case_valid=_polach_factor_order,
        description="Polach 1999 with spin (eq. 51); optional 2005 k_a, k_s and falling "
        "friction mu0 [(1 - friction_ratio) exp(-friction_decay_s_per_m * w) + "
        "friction_ratio], w = s_C * speed_m_per_s",
    ),
    "linear": CreepModel(
        required=("a_m", "b_m", "xi", "eta", "phi_per_m", "shear_modulus_Pa",
                  "poisson_ratio"),
        evaluate=_evaluate_linear,
        outputs=("fx_N", "fy_N", "mz_Nm", "c11", "c22", "c23", "c33"),
        description="Kalker's linear theory (no friction limit)",
    ),
}


def _as_model(name, value) -> CreepModel:
    if isinstance(value, CreepModel):
        return value
    if isinstance(value, Mapping):
        return CreepModel(**value)
    raise TypeError(f"creep model {name!r} must be a CreepModel, got {type(value).__name__}")


def available_models() -> dict[str, CreepModel]:
    """`MODELS` merged with the optional `wheelrail_jax.cli._creep_rolling.MODELS`."""
    models = dict(MODELS)
    try:
        extra = importlib.import_module("wheelrail_jax.cli._creep_rolling")
    except ModuleNotFoundError as err:
        if err.name != "wheelrail_jax.cli._creep_rolling":
            raise
    else:
        for name, value in getattr(extra, "MODELS", {}).items():
            models[name] = _as_model(name, value)
    return models


# --------------------------------------------------------------------------- reading


def _open_text(path):
    if str(path) == "-":
        return sys.stdin
    return open(path, encoding="utf-8", errors="replace", newline="")


# A chunk of lines is parsed in one `json.loads` call, the lines joined by a separator no
# input can contain (a random token per process). A line that is not exactly one JSON value
# (`[1` then `2]`, or `1, 2`) moves a separator off the top level, the chunk's parse no
# longer alternates values and tokens, and that chunk is parsed line by line instead.
_TOKEN = secrets.token_hex(16)
_SEPARATOR = f',"{_TOKEN}",'
_PARSE_CHUNK = 4096


def _parse_line(number, text) -> tuple[int, dict | str]:
    try:
        record = json.loads(text)
    except json.JSONDecodeError as err:
        return number, f"invalid JSON ({err.msg})"
    except (ValueError, RecursionError) as err:  # huge integers, deep nesting
        return number, f"invalid JSON ({type(err).__name__}: {str(err)[:80]})"
    if not isinstance(record, dict):
        return number, "a case must be a JSON object"
    return number, record


def _parse_chunk(numbers, texts) -> list[tuple[int, dict | str]]:
    try:
        parsed = json.loads("[" + _SEPARATOR.join(texts) + "]")
    except (ValueError, RecursionError):
        parsed = None
    if (parsed is not None and len(parsed) == 2 * len(texts) - 1
            and parsed[1::2].count(_TOKEN) == len(texts) - 1
            and all(type(record) is dict for record in parsed[0::2])):
        return list(zip(numbers, parsed[0::2]))
    return [_parse_line(number, text) for number, text in zip(numbers, texts)]


def _read_jsonl(path) -> Iterator[tuple[int, dict | str]]:
    """Yield (line number, dict or error message) for each non-blank line."""
    stream = _open_text(path)
    try:
        lines = ((n, t) for n, t in enumerate(stream, start=1) if not t.isspace())
        while chunk := list(itertools.islice(lines, _PARSE_CHUNK)):
            numbers, texts = zip(*chunk)
            yield from _parse_chunk(numbers, texts)
    finally:
        if stream is not sys.stdin:
            stream.close()


def _read_csv(path, allowed=None) -> Iterator[tuple[int, dict | str]]:
    """Yield (line number, dict of texts or error message) per data row. With `allowed`,
    a header column outside it raises `ValueError` naming it (before any work)."""
    stream = _open_text(path)
    try:
        reader = csv.DictReader(stream)
        try:
            fields = reader.fieldnames
        except csv.Error as err:
            raise ValueError(f"{path}: unreadable CSV header ({err})") from None
        if fields is None:
            return
        if allowed is not None:
            for name in fields:
                message = _unknown_key_message((name or "").strip(), allowed)
                if message:
                    raise ValueError(f"{path}: column {message}")
        while True:
            try:
                row = next(reader)
            except StopIteration:
                break
            except csv.Error as err:
                yield reader.line_num, f"unreadable CSV row ({err})"
                continue
            number = reader.line_num
            if None in row:
                yield number, "more fields than the header"
                continue
            values = {}
            for key, text in row.items():
                text = "" if text is None else text.strip()
                if text != "":
                    values[key.strip()] = text
            if values:
                yield number, values
    finally:
        if stream is not sys.stdin:
            stream.close()


def _to_float(value):
    """Float of a JSON number or CSV text; None when it is not a number."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float, str)):
        try:
            return float(value)
        except (ValueError, OverflowError):
            return None
    return None


class _Keys(frozenset):
    """The keys a case may hold: the model's own, `_PASSTHROUGH`, and those of the other
    models (so that one case file serves several models; they are ignored)."""

    own: tuple[str, ...] = ()


def _allowed_keys(model: CreepModel) -> _Keys:
    own = tuple(model.required) + tuple(k for k in model.optional if k not in model.required)
    others = set()
    for other in available_models().values():
        others.update(other.required, other.optional)
    keys = _Keys(set(own) | others | set(_PASSTHROUGH))
    keys.own = own
    return keys


def _unknown_key_message(key, allowed) -> str | None:
    """None for a known key, else "'key': unknown ..." with the closest known key."""
    if key in allowed:
        return None
    own = getattr(allowed, "own", ()) or tuple(sorted(allowed))
    close = difflib.get_close_matches(str(key), own, n=1) or difflib.get_close_matches(
        str(key), sorted(allowed), n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return f"'{str(key)[:60]}': unknown key{hint}; this model reads {', '.join(own)}"


def _validate(record, model: CreepModel, allowed=None):
    """Float values of the model's keys, or an error message naming the key."""
    allowed = _allowed_keys(model) if allowed is None else allowed
    if not allowed.issuperset(record):
        key = next(k for k in record if k not in allowed)
        return f"key {_unknown_key_message(key, allowed)}"
    values = {}
    keys = list(model.required) + [k for k in model.optional if k not in model.required]
    for key in keys:
        if key not in record:
            if key in model.required:
                return f"key '{key}': missing"
            values[key] = float(model.optional[key])
            continue
        value = _to_float(record[key])
        if value is None:
            return f"key '{key}': not a number ({str(record[key])[:60]!r})"
        if not math.isfinite(value):
            return f"key '{key}': must be finite, got {value}"
        for check in (KEY_CHECKS.get(key), model.checks.get(key)):
            message = check(value) if check is not None else None
            if message:
                return f"key '{key}': {message}, got {value}"
        values[key] = value
    if model.case_check is not None:
        message = model.case_check(values)
        if message:
            return message
    return values


def _padded_size(n):
    for size in _PAD_SIZES:
        if n <= size:
            return size
    return _PAD_SIZES[-1]


_NUMBER_TYPES = frozenset((float, int, str))


def _fast_validate(records, model: CreepModel, allowed):
    """Vectorised checks of a chunk: `(values (n, k) array, ok mask)` for the model's keys in
    `allowed.own` order (required, then optional); rows not `ok` go through `_validate` for
    their message."""
    own = allowed.own
    required = own[:len(model.required)]
    optional = own[len(required):]
    defaults = tuple(float(model.optional[k]) for k in optional)
    # One C-level lookup per row for the required keys (a dict get per key costs 10 times
    # more in a million-row file); optional keys only where a row has any.
    take = operator.itemgetter(*required) if len(required) > 1 else (
        lambda record: (record[required[0]],))
    rows, ok = [], np.zeros(len(records), dtype=bool)
    for i, (_, record) in enumerate(records):
        values = None
        if type(record) is dict and allowed.issuperset(record):
            try:
                values = take(record)
            except KeyError:  # a required key missing: `_validate` names it
                pass
        if values is not None:
            if record.keys().isdisjoint(optional):
                values += defaults
            else:
                values += tuple(record.get(k, d) for k, d in zip(optional, defaults))
            ok[i] = _NUMBER_TYPES.issuperset(map(type, values))
        rows.append(values if ok[i] else (0.0,) * len(own))
    try:
        with np.errstate(all="ignore"):
            matrix = np.array(rows, dtype=float).reshape(len(records), len(own))
    except (ValueError, OverflowError):  # a text that is not a number: row by row
        return np.zeros((len(records), len(own))), np.zeros(len(records), dtype=bool)
    ok &= np.all(np.isfinite(matrix), axis=1)
    for j, key in enumerate(own):
        for check in (KEY_CHECKS.get(key), model.checks.get(key)):
            if isinstance(check, _RangeCheck):
                ok &= check.valid(matrix[:, j])
            elif check is not None:
                ok &= np.equal(np.frompyfunc(check, 1, 1)(matrix[:, j]), None)
    if model.case_valid is not None:
        ok &= np.asarray(model.case_valid(dict(zip(own, matrix.T))), dtype=bool)
    elif model.case_check is not None:
        for i in np.flatnonzero(ok):
            if model.case_check(dict(zip(own, matrix[i].tolist()))):
                ok[i] = False
    return matrix, ok


def _evaluate_chunk(records, model: CreepModel, allowed) -> list[dict]:
    """Validate and evaluate up to `_PAD_SIZES[-1]` `(line, record)` pairs in one call."""
    own = allowed.own
    matrix, ok = _fast_validate(records, model, allowed)
    results, valid = [], []
    for i, (line, record) in enumerate(records):
        out = {"line": line}
        if isinstance(record, dict):
            for k in _PASSTHROUGH:
                if k in record:
                    out[k] = record[k]
            if ok[i]:
                valid.append((i, None))
                results.append(out)
                continue
            checked = _validate(record, model, allowed)
        else:
            checked = record
        if isinstance(checked, str):
            out["error"] = f"line {line}: {checked}"
        else:
            matrix[i] = [checked[k] for k in own]
            valid.append((i, None))
        results.append(out)
    if not valid:
        return results
    index = np.array([i for i, _ in valid])
    size = _padded_size(len(valid))
    picked = matrix[np.concatenate([index, np.full(size - len(valid), index[-1])])]
    columns = {k: picked[:, j] for j, k in enumerate(own)}
    outputs = model.evaluate(columns)
    names = list(outputs)
    arrays = [np.asarray(outputs[k], dtype=float)[:len(valid)] for k in names]
    finite = np.all(np.isfinite(np.stack(arrays)), axis=0) if arrays else np.ones(0, bool)
    flagged = [(model.flags[k], np.asarray(outputs[k])[:len(valid)] != 0) for k in names
               if k in model.flags]
    rows_out = [results[i] for i in index.tolist()]
    for out, values in zip(rows_out, zip(*(a.tolist() for a in arrays))):
        out.update(zip(names, values))
    # Only the few failed or flagged rows need more than their values.
    for row in np.flatnonzero(~finite).tolist():
        out = rows_out[row]
        bad = [k for k, a in zip(names, arrays) if not math.isfinite(a[row])]
        for k in bad:
            out[k] = None
        out["error"] = (f"line {out['line']}: the model gave a non-finite result "
                        f"({', '.join(bad)}); the inputs are outside its valid range")
    if flagged:
        for row in np.flatnonzero(np.any([mask for _, mask in flagged], axis=0)).tolist():
            rows_out[row]["warnings"] = [message for message, mask in flagged if mask[row]]
    return results


def evaluate_chunks(records: Iterable, model: CreepModel) -> Iterator[list[dict]]:
    """Validate and evaluate `(line, record)` pairs lazily, one chunk of output dicts (in
    input order, with `error` for bad lines) per `_PAD_SIZES[-1]` input lines."""
    allowed = _allowed_keys(model)
    records = iter(records)
    while True:
        chunk = list(itertools.islice(records, _PAD_SIZES[-1]))
        if not chunk:
            return
        yield _evaluate_chunk(chunk, model, allowed)


def evaluate_records(records, model: CreepModel) -> list[dict]:
    """Validate and evaluate a list of `(line, record)` pairs with one model.

    **Returns:** a list of output dicts in input order (with `error` for bad lines).
    """
    return [row for chunk in evaluate_chunks(records, model) for row in chunk]


# --------------------------------------------------------------------------- writing


def _format_of(path, override):
    if override:
        return override
    suffix = pathlib.Path(str(path)).suffix.lower()
    if suffix == ".csv":
        return "csv"
    if suffix in (".jsonl", ".json", ".ndjson", "") or str(path) == "-":
        return "jsonl"
    raise ValueError(f"cannot tell the format of {path} from its extension; use --format")


# --------------------------------------------------------------------------- command


def register(subparsers):
    models = available_models()
    parser = subparsers.add_parser(
        "creep",
        help="tangential creep forces for a batch of contacts (JSON lines or CSV)",
        description=__doc__.split("\n\n")[0],
    )
    parser.add_argument("--model", default="polach", choices=sorted(models))
    parser.add_argument("--input", help="cases file (.jsonl or .csv; '-' = stdin)")
    parser.add_argument("--output", default="-",
                        help="results file ('-' = stdout); written as <output>.partial "
                        "and renamed when complete")
    parser.add_argument("--format", choices=("jsonl", "csv"),
                        help="format of input and output (default: from the extensions)")
    parser.add_argument("--list-models", action="store_true",
                        help="list the models and their input keys, then exit")
    parser.set_defaults(func=run)


def check_paths(input_path, output_path) -> None:
    """Input exists, output writable and not the input (before any work)."""
    if str(input_path) != "-":
        source = pathlib.Path(input_path)
        if not source.exists():
            raise OSError(f"input file not found: {input_path}")
        if not source.is_file():
            raise OSError(f"input is not a file: {input_path}")
    target = check_output_path(output_path)
    if target is not None and str(input_path) != "-" and target.exists() and os.path.samefile(
            target, input_path):
        raise ValueError(f"--output {target} is the input file")


def run(args) -> int:
    models = available_models()
    if args.list_models:
        for name, model in sorted(models.items()):
            optional = ", ".join(f"{k}={v}" for k, v in model.optional.items())
            print(f"{name}: {model.description}\n  required: {', '.join(model.required)}")
            if optional:
                print(f"  optional: {optional}")
        return 0
    if not args.input:
        raise ValueError("--input is required")
    model = models[args.model]
    in_format = _format_of(args.input, args.format)
    out_format = _format_of(args.output, args.format)
    check_paths(args.input, args.output)
    if in_format == "csv":
        records = _read_csv(args.input, _allowed_keys(model))
    else:
        records = _read_jsonl(args.input)
    chunks = evaluate_chunks(records, model)
    first = next(chunks, [])
    errors = []
    seen = [k for k in _PASSTHROUGH if any(k in r for r in first)]
    extra = [k for r in first for k in r if k not in model.outputs and k != "line"]
    fields = ["line", *seen, *model.outputs,
              *dict.fromkeys(k for k in extra if k not in seen and k != "error")]
    with RowStream(args.output, out_format, fields=fields, command="creep") as out:
        for chunk in itertools.chain([first], chunks):
            out.write(chunk)
            errors.extend(r["error"] for r in chunk if "error" in r)
    report_errors("creep", errors)
    return 1 if errors else 0
