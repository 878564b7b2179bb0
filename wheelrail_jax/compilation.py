"""JAX's persistent compilation cache in the user's cache folder.

Compiling the contact pipeline takes most of a short run's wall time. With the persistent
cache a program compiled once is read back from disk by later processes (tracing still
runs; only XLA's compilation is skipped).

- The `wheelrail` command switches the cache on by default; `--no-cache` on any
  subcommand or the environment variable `WHEELRAIL_NO_COMPILATION_CACHE=1` turns it off.
- Library users and notebooks call `wheelrail_jax.enable_compilation_cache()` once, before
  their first computation.
- The folder is `$WHEELRAIL_CACHE_DIR` if set, else `$XDG_CACHE_HOME/wheelrail-jax/jax`,
  else `~/.cache/wheelrail-jax/jax`. Deleting it is always safe (entries are keyed by the
  program, the JAX version and the device, and are rebuilt when missing).
- Equinox's runtime checks (`eqx.error_if`, used by diffrax on its inputs) compile to host
  callbacks, and JAX does not store a program with host callbacks: a simulation's step
  function would be compiled again in every process. So the cache also sets
  `EQX_ON_ERROR=nan` where it is not set and equinox is not imported yet: a failed check
  then gives non-finite values (a simulation reports them as a failed run, saying where)
  instead of an exception. Measured (2-core CPU, `wheelrail simulate --scenario
  wheelset_tangent --duration 0.05`, second process): 53 s of compilation without, 19 s
  with. Set `EQX_ON_ERROR=raise` to keep the exceptions.

Stored programs. The cache skips XLA's compilation, not JAX's tracing, and tracing the
loaded static solve took most of a second `wheelrail static` (13 of 18 s). So where
`enable_compilation_cache` has switched the cache on in a process (the `wheelrail` command
by default; library users only after calling it), the load balance of
`contact.static_contact` (`vertical_load=...`) also stores its traced program with
`jax.export` in `<cache folder>/wheelrail-programs/`, and a later process with the same
inputs calls the stored program instead of tracing; compiling it then reads the cache
above (`wheelrail_jax._stored`):

- An entry is keyed by the function, the inputs' pytree structure and static values, the
  array shapes and dtypes, the versions of JAX and of the traced libraries, the backend and
  device kind, `jax_enable_x64` (and the other dtype and precision settings),
  `EQX_ON_ERROR` and a hash of the package's source files (taken at the first stored call
  of a process), so editing the code never serves a stale program. Only calls with
  concrete inputs use it: differentiated or otherwise traced calls trace as before. The
  results are those of the traced program (bitwise, checked by the tests).
- A missing, unreadable, damaged or mismatched entry is traced again and rewritten (atomic
  replace); a function that cannot be exported (host callbacks, e.g. equinox's checks
  with `EQX_ON_ERROR=raise`) runs as a normal jitted function.
- `wheelrail static --vertical-load` also starts reading the program of its last run with
  the same options in a background thread while it builds the profiles: deserialising the
  non-Hertzian solve's executable takes about 2 s.
- Each function keeps its 16 most recently used entries (`_stored.MAX_ENTRIES`); older
  ones are deleted when a new one is stored.
- `--no-cache` and `WHEELRAIL_NO_COMPILATION_CACHE=1` switch stored programs off too.
- Entries are pickles (JAX's own serialisation needs the optional `flatbuffers` package):
  like the compiled programs beside them they are code, so the folder must be the user's
  own. Deleting it is always safe. Measured (2-core CPU, `wheelrail static --rail uic60
  --shift 0.002 --vertical-load 10000 --method nonhertz --ds 2e-4`): second process
  18 s without stored programs, 5.6 s with (2026-12-18, beside other work), 3.8-4.0 s
  after the strip and spline changes of the same day.
"""

from __future__ import annotations

import os
import pathlib
import sys

__all__ = ["cache_disabled_by_environment", "default_cache_dir", "enable_compilation_cache",
           "stored_programs_dir"]

_DISABLE_ENV = "WHEELRAIL_NO_COMPILATION_CACHE"
_PROGRAMS_FOLDER = "wheelrail-programs"
# The folder `enable_compilation_cache` switched on in this process (stored programs are on
# only there: module docstring).
_enabled: dict[str, pathlib.Path] = {}


def default_cache_dir() -> pathlib.Path:
    """The cache folder: `$WHEELRAIL_CACHE_DIR`, `$XDG_CACHE_HOME/wheelrail-jax/jax` or
    `~/.cache/wheelrail-jax/jax`."""
    explicit = os.environ.get("WHEELRAIL_CACHE_DIR")
    if explicit:
        return pathlib.Path(explicit).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "wheelrail-jax" / "jax"


def cache_disabled_by_environment() -> bool:
    """True when `WHEELRAIL_NO_COMPILATION_CACHE` is set to anything but '', '0', 'false'."""
    return os.environ.get(_DISABLE_ENV, "").strip().lower() not in ("", "0", "false", "no")


def enable_compilation_cache(path=None, *, min_compile_time_s: float = 0.1) -> pathlib.Path:
    """Switch on JAX's persistent compilation cache.

    **Arguments:**

    - `path`: cache folder (default `default_cache_dir()`); created if missing.
    - `min_compile_time_s`: programs that compile faster than this [s] are not stored
      (JAX's own default is 1 s; the pipeline has many programs of 0.1-1 s).

    **Returns:** the folder. **Raises** `OSError` when it cannot be created or written.
    Call it before the first computation: JAX fixes the cache at its first compilation.
    When JAX is not imported yet, the settings go into the environment variables JAX reads
    at import (`JAX_COMPILATION_CACHE_DIR`, ...), so that this call stays cheap; they are
    then inherited by child processes too. Before equinox is imported it also sets
    `EQX_ON_ERROR=nan` unless set, and it switches on stored programs for this process
    (module docstring).
    """
    folder = pathlib.Path(path).expanduser() if path is not None else default_cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OSError(f"compilation cache folder {folder} is not writable")
    settings = {
        "jax_compilation_cache_dir": str(folder),
        "jax_persistent_cache_min_compile_time_secs": float(min_compile_time_s),
        "jax_persistent_cache_min_entry_size_bytes": 0,
    }
    if "jax" in sys.modules:
        for name, value in settings.items():
            sys.modules["jax"].config.update(name, value)
    else:  # JAX reads these variables when it is imported; importing it here costs seconds
        for name, value in settings.items():
            os.environ[name.upper()] = str(value)
    if "equinox" not in sys.modules:  # equinox reads it at import (module docstring)
        os.environ.setdefault("EQX_ON_ERROR", "nan")
    _enabled["folder"] = folder
    return folder


def stored_programs_dir() -> pathlib.Path | None:
    """The folder of stored traced programs (module docstring), or None when they are off:
    `enable_compilation_cache` was not called in this process, or
    `WHEELRAIL_NO_COMPILATION_CACHE` is set now."""
    folder = _enabled.get("folder")
    if folder is None or cache_disabled_by_environment():
        return None
    return folder / _PROGRAMS_FOLDER
