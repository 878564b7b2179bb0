"""Where the KBTNH table comes from: one function for the library and the command line.

The default tables of `tables/` (see `tables/README.md`) are package data: `setup.py` maps
the package `wheelrail_jax._tables` to that folder, so that a regular (wheel) install and an
editable install both reach them through `importlib.resources`, from any working directory.
"""

from __future__ import annotations

import importlib.resources
import os
import pathlib

__all__ = ["find_kbtnh_table", "KBTNH_TABLE_ENV", "SHIPPED_KBTNH_TABLE"]

KBTNH_TABLE_ENV = "WHEELRAIL_KBTNH_TABLE"
# The paper's grid (Tab. 2) extended to g = 0.1 ... 10, 24 x 24 exact solver (tables/README.md).
SHIPPED_KBTNH_TABLE = "kbtnh_extended_exact.npz"

_HOW = (
    "pass a table (ContactModel(kbtnh_table=...), wheelrail static --kbtnh-table PATH), "
    f"set ${KBTNH_TABLE_ENV}, generate one with `wheelrail tables generate`, "
    "or use tangential='polach'"
)


def find_kbtnh_table(path=None) -> pathlib.Path:
    """The KBTNH table file to use.

    **Arguments:** `path`: a table file (str or path-like), or None. Precedence: `path`, then
    the environment variable `$WHEELRAIL_KBTNH_TABLE` when set and not empty, then the table
    shipped inside the installed package (`SHIPPED_KBTNH_TABLE`, from `tables/`).

    **Returns:** the absolute `pathlib.Path` of an existing file (not loaded: use
    `wheelrail_jax.tables.load_table`).

    **Raises:** `FileNotFoundError` naming the file, where it came from and the ways to provide
    a table, when the chosen file does not exist.
    """
    if path is not None:
        source = "the given path"
    elif os.environ.get(KBTNH_TABLE_ENV):
        path, source = os.environ[KBTNH_TABLE_ENV], f"${KBTNH_TABLE_ENV}"
    else:
        path, source = _shipped(SHIPPED_KBTNH_TABLE), "the table shipped with wheelrail-jax"
    resolved = pathlib.Path(path).expanduser().resolve()
    if not resolved.is_file():
        raise FileNotFoundError(f"KBTNH table {resolved} ({source}) not found: {_HOW}")
    return resolved


def _shipped(name: str) -> pathlib.Path:
    try:
        resource = importlib.resources.files("wheelrail_jax._tables") / name
    except ModuleNotFoundError as err:
        # e.g. an editable install made before the tables became package data
        raise FileNotFoundError(
            "the package data wheelrail_jax._tables is not installed (reinstall wheelrail-jax, "
            f"`pip install .` or `pip install -e .`), or {_HOW}"
        ) from err
    # pip unpacks installs to the file system; numpy needs a file path.
    return pathlib.Path(str(resource))
