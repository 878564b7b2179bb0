import os
import pathlib

from wheelrail_jax.compilation import enable_compilation_cache

# One persistent compilation cache for the whole run: the xdist workers and the CLI,
# notebook and install subprocesses (which inherit the variables) compile each program once.
_CACHE = pathlib.Path(__file__).resolve().parents[1] / ".pytest_cache" / "jax-compilation"
os.environ.setdefault("WHEELRAIL_CACHE_DIR", str(_CACHE))
# The suite compiles some hundred programs and runs most for milliseconds: without LLVM's
# optimisation passes a cold run takes about 15 % less time (the quick demo: 283 s against
# 330 s). Level 0 changes the machine code, not the arithmetic (no fast-math either way).
# XLA_FLAGS="" tests the optimised code; the benchmarks in scripts/ never use this.
os.environ.setdefault("XLA_FLAGS", "--xla_backend_optimization_level=0")
enable_compilation_cache(os.environ["WHEELRAIL_CACHE_DIR"])

import jax  # noqa: E402
import pytest  # noqa: E402

jax.config.update("jax_enable_x64", True)

SHARED = pathlib.Path(__file__).resolve().parents[1].parent / "shared"


@pytest.fixture(scope="session")
def shared_dir() -> pathlib.Path:
    """The read-only reference folder ../shared; tests that need it skip without it."""
    if not SHARED.is_dir():
        pytest.skip("../shared reference data not available")
    return SHARED


def shared_file(relative: str) -> pathlib.Path:
    path = SHARED / relative
    if not path.is_file():
        pytest.skip(f"reference file {relative} not available")
    return path
