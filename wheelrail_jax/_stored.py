"""Jitted functions whose traced program is stored with `jax.export` across processes.

`stored_jit(fn)` behaves as `eqx.filter_jit(fn)`. Where stored programs are on
(`compilation.stored_programs_dir`, module docstring of `wheelrail_jax.compilation`) and
every input leaf is concrete, a call looks up an entry for its key (function, pytree
structure and static values, shapes and dtypes, library versions, backend, settings,
package source) and compiles its exported program, whose XLA compilation comes from the
persistent compilation cache; the outputs are rebuilt from the array leaves it returns.
Without a usable entry the call exports `fn` for these inputs (one trace, as the jitted
path would), stores the entry and runs it: the first call and later ones run the same
program.

An entry is a pickle of a dict: the key's text (checked on reading, so that a hash
collision or a stale file is only a miss), the pickled `jax.export.Exported` without its
VJP (stored programs serve concrete calls, never differentiated ones) and, pickled apart,
the output treedef with the output leaves that are not arrays. Each function keeps its
`MAX_ENTRIES` most recently used entries (a read refreshes an entry's time; older ones are
deleted when a new one is stored), so that a folder does not grow with every source
change or input shape. Equinox modules flatten
with a sentinel for absent wrapper fields that is compared by identity, so it is pickled
by reference; an output structure that does not survive pickling unchanged is not stored.

Deserialising a large program's executable (the loaded non-Hertzian solve: about 2 s) can
overlap the caller's work before the call: `prefetch(name, hint)` lowers the entry that the
last call of `name` under the same `hint` used (a small pointer file) and compiles it in a
background thread. The call still computes its own key and uses the prefetched program
only if the keys agree.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import hashlib
import importlib.metadata
import io
import json
import os
import pathlib
import pickle
import sys
import tempfile

import jax
from jax import export

from ._checks import is_concrete
from .compilation import stored_programs_dir

__all__ = ["MAX_ENTRIES", "prefetch", "stored_jit"]

_FORMAT = 2
# Distributions whose code is traced into the programs or computes their constants (SciPy
# fits the splines); their versions enter the key.
_TRACED_DISTRIBUTIONS = ("jax", "jaxlib", "numpy", "equinox", "optimistix", "lineax",
                         "scipy", "diffrax", "optax")
# JAX settings that change what a trace produces.
_TRACE_SETTINGS = ("jax_enable_x64", "jax_default_matmul_precision",
                   "jax_numpy_dtype_promotion", "jax_numpy_rank_promotion")
_EQX_MISSING_ID = "equinox-missing"
_UNEXPORTABLE = "unexportable"
# Entries kept per function (module docstring).
MAX_ENTRIES = 16
# GIL switch interval [s] while a prefetch runs (`prefetch`).
_PREFETCH_SWITCH_INTERVAL = 1e-4
# name -> (pointer file, (key, future of the compiled program, outputs pickle) or None),
# from `prefetch`
_prefetched: dict[str, tuple[pathlib.Path, tuple | None]] = {}


@functools.lru_cache(maxsize=1)
def _eqx_missing():
    """Equinox's sentinel for absent wrapper fields in a module's treedef (module
    docstring); with another layout of equinox such treedefs fail the round trip and are
    not stored."""
    try:
        from equinox._module._flatten import MISSING
    except ImportError:
        return object()
    return MISSING


class _Pickler(pickle.Pickler):
    def persistent_id(self, obj):
        return _EQX_MISSING_ID if obj is _eqx_missing() else None


class _Unpickler(pickle.Unpickler):
    def persistent_load(self, pid):
        if pid != _EQX_MISSING_ID:
            raise pickle.UnpicklingError(f"unknown persistent id {pid!r}")
        return _eqx_missing()


def _dumps(value) -> bytes:
    buffer = io.BytesIO()
    _Pickler(buffer, protocol=pickle.HIGHEST_PROTOCOL).dump(value)
    return buffer.getvalue()


def _loads(data: bytes):
    return _Unpickler(io.BytesIO(data)).load()


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:32]


@functools.lru_cache(maxsize=1)
def _source_hash() -> str:
    """SHA-256 of the package's Python files (relative paths and contents), taken once per
    process at its first use: the code a process traces is the code it imported, not a
    later edit."""
    root = pathlib.Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


@functools.lru_cache(maxsize=1)
def _versions() -> tuple[tuple[str, str], ...]:
    def version(name):
        try:
            return importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            return "absent"

    return tuple((name, version(name)) for name in _TRACED_DISTRIBUTIONS)


def _environment() -> dict:
    """The parts of a key that do not depend on the inputs, JSON-ready."""
    device = jax.devices()[0]
    return json.loads(json.dumps({
        "format": _FORMAT,
        "versions": _versions(),
        "backend": [jax.default_backend(), device.platform, device.device_kind],
        "settings": [str(getattr(jax.config, s)) for s in _TRACE_SETTINGS],
        "eqx_on_error": os.environ.get("EQX_ON_ERROR", "raise"),
        "source": _source_hash(),
    }))


def _key_text(name: str, static: bytes, arrays) -> str:
    """The key of a call (module docstring) as canonical JSON text.

    **Arguments:** `name`: the function's module and qualified name; `static`: pickle of
    the input treedef and the non-array leaves; `arrays`: the array leaves."""
    return json.dumps({
        **_environment(),
        "function": name,
        "static": hashlib.sha256(static).hexdigest(),
        "arrays": [[list(a.shape), str(a.dtype), bool(getattr(a, "weak_type", False))]
                   for a in arrays],
    }, sort_keys=True)


def _read(path: pathlib.Path):
    """The entry at `path` (`{"key", "exported", "outputs"}`: text and two pickles) if it is
    readable and well formed, else None (its key is the caller's to check)."""
    try:
        entry = pickle.loads(path.read_bytes())
        if (isinstance(entry, dict) and isinstance(entry.get("key"), str)
                and isinstance(entry.get("exported"), bytes)
                and isinstance(entry.get("outputs"), bytes)):
            return entry
    except Exception:  # missing, unreadable or damaged: traced again and rewritten
        pass
    return None


def _replace_file(path: pathlib.Path, data: bytes) -> None:
    """Write `data` to `path` atomically (temporary file + rename); a folder that cannot be
    written stores nothing (the program still runs; the next process traces again)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
        try:
            with os.fdopen(handle, "wb") as file:
                file.write(data)
            os.replace(temporary, path)
        except BaseException:
            os.unlink(temporary)
            raise
    except OSError:
        pass


def _write(path: pathlib.Path, key: str, exported, outputs) -> None:
    """Store an entry: the exported program and the outputs' `(treedef, static leaves)`,
    pickled apart (the exported part loads without importing the modules of the outputs'
    classes), and only if the outputs survive pickling unchanged (module docstring)."""
    try:
        exported_data, outputs_data = pickle.dumps(exported), _dumps(outputs)
        same = _loads(outputs_data) == outputs
    except Exception:  # e.g. an output leaf that cannot be pickled
        return
    if same:
        entry = {"key": key, "exported": exported_data, "outputs": outputs_data}
        _replace_file(path, pickle.dumps(entry))
        _prune(path)


def _prune(path: pathlib.Path) -> None:
    """Delete the entries of `path`'s function beyond the `MAX_ENTRIES` most recently used
    (best effort: another process may be reading or deleting them too)."""
    function = path.name.rsplit("-", 1)[0]
    try:
        found = [(p.stat().st_mtime, p) for p in path.parent.glob(f"{function}-*.pkl")]
    except OSError:
        return
    for _, old in sorted(found, reverse=True)[MAX_ENTRIES:]:
        try:
            old.unlink()
        except OSError:
            pass


def _export(fn, leaves, in_tree, array_index):
    """Trace `fn` at these inputs: `(exported, (out_tree, out_static))`, or None where it
    cannot be exported."""
    from equinox import is_array

    recorded = []

    def flat(*arrays):
        full = list(leaves)
        for i, a in zip(array_index, arrays):
            full[i] = a
        out, out_tree = jax.tree_util.tree_flatten(fn(*jax.tree_util.tree_unflatten(in_tree, full)))
        recorded.append((out_tree, [(i, v) for i, v in enumerate(out) if not is_array(v)]))
        return [v for v in out if is_array(v)]

    try:
        exported = export.export(jax.jit(flat))(*(leaves[i] for i in array_index))
    except Exception:  # e.g. host callbacks; a genuine error is raised again by filter_jit
        return None
    # The VJP builder is a closure (not picklable) and is never needed: concrete calls only.
    return dataclasses.replace(exported, _get_vjp=None), recorded[0]


def _lower(exported):
    """The exported call lowered for its input avals (`.compile()` gives the program)."""
    specs = [jax.ShapeDtypeStruct(a.shape, a.dtype, weak_type=a.weak_type)
             for a in exported.in_avals]
    return jax.jit(exported.call).lower(*specs)


def _load(path: pathlib.Path, key: str):
    """`(compiled, outputs)` from the entry at `path` if it holds `key`, else None."""
    entry = _read(path)
    if entry is None or entry["key"] != key:
        return None
    try:
        program = _lower(pickle.loads(entry["exported"])).compile(), _loads(entry["outputs"])
    except Exception:  # a damaged program: traced and stored again
        return None
    try:
        os.utime(path)  # recently used: kept by `_prune`
    except OSError:
        pass
    return program


def _run(program, arrays):
    """Call a compiled program and rebuild its outputs."""
    compiled, (out_tree, out_static) = program
    out_arrays = iter(compiled(*arrays))
    static = dict(out_static)
    out = [static[i] if i in static else next(out_arrays) for i in range(out_tree.num_leaves)]
    return jax.tree_util.tree_unflatten(out_tree, out)


def prefetch(name: str, hint: str) -> None:
    """Lower the program that the last call of the stored function `name` under `hint`
    used, and start compiling it in a background thread (module docstring); the next call
    of `name` takes it if its key agrees, and records its entry for `hint`. Nothing happens
    while stored programs are off or where no usable entry is recorded.

    **Arguments:** `name`: `module.qualname` of the function given to `stored_jit`;
    `hint`: text that identifies the caller's configuration (the command-line options),
    so that a repeated command finds its program before its inputs exist.
    """
    folder = stored_programs_dir()
    if folder is None:
        return
    pointer = folder / f"{name.rpartition('.')[2]}-{_digest(name + chr(0) + hint)}.last"
    found = None
    try:
        target = folder / pointer.read_text().strip()
        entry = _read(target) if target.parent == folder else None
        key = json.loads(entry["key"])
        if all(key.get(k) == v for k, v in _environment().items()):
            # Lowered here, so that only XLA's part (reading the compilation cache) runs
            # beside the caller's Python work; its deserialisation takes the GIL back very
            # often, and with Python's 5 ms switch interval a busy main thread starves it
            # (5 s instead of 2 s, measured).
            lowered = _lower(pickle.loads(entry["exported"]))
            previous = sys.getswitchinterval()
            sys.setswitchinterval(_PREFETCH_SWITCH_INTERVAL)
            executor = concurrent.futures.ThreadPoolExecutor(max_workers=1)
            future = executor.submit(lowered.compile)
            future.add_done_callback(lambda _: sys.setswitchinterval(previous))
            executor.shutdown(wait=False)
            found = entry["key"], future, entry["outputs"]
    except Exception:  # no pointer or entry, or not loadable: the call looks up its own
        pass
    _prefetched[name] = (pointer, found)


def stored_jit(fn):
    """`eqx.filter_jit(fn)` whose traced program is stored across processes (module
    docstring).

    **Arguments:** `fn`: a pure function of pytrees (arrays are traced, other leaves are
    static, as for `eqx.filter_jit`); its outputs' non-array leaves must not depend on the
    array values.

    **Returns:** the wrapped function. Calls with a traced input leaf, with
    `jax_disable_jit`, or while stored programs are off run `eqx.filter_jit(fn)`.
    """
    import equinox as eqx  # here, not at import: `prefetch` starts before equinox loads

    jitted = eqx.filter_jit(fn)
    name = f"{fn.__module__}.{fn.__qualname__}"
    programs = {}  # key -> (compiled, (out_tree, out_static)), or _UNEXPORTABLE

    def obtain(folder, key, leaves, in_tree, array_index):
        """The program for `key`: prefetched, stored, or exported now and stored."""
        path = folder / f"{fn.__qualname__}-{_digest(key)}.pkl"
        pointer, found = _prefetched.pop(name, (None, None))
        if found is not None and found[0] == key:  # the pointer names this entry already
            try:
                return found[1].result(), _loads(found[2])
            except Exception:  # not compiled, or damaged outputs: looked up below
                pass
        program = _load(path, key)
        if program is None:
            exported = _export(fn, leaves, in_tree, array_index)
            if exported is None:
                return _UNEXPORTABLE
            _write(path, key, *exported)
            program = _lower(exported[0]).compile(), exported[1]
        if pointer is not None:
            _replace_file(pointer, path.name.encode())
        return program

    @functools.wraps(fn)
    def call(*args):
        folder = stored_programs_dir()
        leaves, in_tree = jax.tree_util.tree_flatten(args)
        if folder is None or jax.config.jax_disable_jit or not is_concrete(*leaves):
            return jitted(*args)
        array_index = [i for i, v in enumerate(leaves) if eqx.is_array(v)]
        arrays = [leaves[i] for i in array_index]
        try:
            static = _dumps((in_tree, [(i, v) for i, v in enumerate(leaves)
                                       if not eqx.is_array(v)]))
        except Exception:  # a static leaf that cannot be pickled: no stable key
            return jitted(*args)
        key = _key_text(name, static, arrays)
        if key not in programs:
            programs[key] = obtain(folder, key, leaves, in_tree, array_index)
        if programs[key] is _UNEXPORTABLE:
            return jitted(*args)
        return _run(programs[key], arrays)

    return call
