"""A study: a case type and the list of its cases, from a TOML file or from Python.

    type = "static"          # case type (`sweep.CASE_TYPES`)
    name = "epsilon-shift"   # optional label
    batch_size = 8           # cases per vmapped batch (padded: one compilation per group)

    [base]                   # parameters shared by every case (over the type's defaults)
    method = "nonhertz"
    ds_m = 2e-4

    [grid]                   # product of these lists
    shift_m = [0.0, 0.002, 0.004]
    epsilon = [0.5, 0.55]

    [[cases]]                # and/or a list of parameter sets
    shift_m = 0.006
    epsilon = 0.6

The cases are the grid's product (when `[grid]` is given) followed by the `[[cases]]`
entries, each over `[base]`; without either, the base alone. Identical cases are kept once.
Every case is keyed by a hash of its case type and complete parameters (`case_key`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import pathlib
import tomllib

from ._cases import case_type

__all__ = ["Study", "case_key", "load_study"]


def case_key(type_name: str, params: dict) -> str:
    """16 hex digits of the SHA-256 of the case type and its complete parameters."""
    text = json.dumps({"type": type_name, "params": params}, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclasses.dataclass(frozen=True)
class Study:
    """`case_type` name, `cases` (complete parameter dicts, in order), `batch_size`, `name`.
    Build with `Study.build` or `load_study`, which validate every case."""

    case_type: str
    cases: tuple
    batch_size: int = 8
    name: str = "study"

    @classmethod
    def build(cls, case_type_name: str, *, base=None, grid=None, cases=None, batch_size=8,
              name="study") -> "Study":
        """Expand and validate (see the module docstring for the meaning of `base`, `grid`,
        `cases`). Raises ValueError naming the first bad case."""
        kind = case_type(case_type_name)
        if not (isinstance(batch_size, int) and 1 <= batch_size <= 4096):
            raise ValueError(f"batch_size must be an integer in [1, 4096], got {batch_size!r}")
        base = dict(base or {})
        raw = []
        if grid:
            names = list(grid)
            for name_, values in grid.items():
                if not isinstance(values, list) or not values:
                    raise ValueError(f"grid entry {name_} must be a non-empty list, got {values!r}")
            raw += [dict(zip(names, combo)) for combo in itertools.product(*grid.values())]
        raw += [dict(c) for c in (cases or [])]
        if not grid and not cases:
            raw = [{}]
        seen, complete = set(), []
        for k, overrides in enumerate(raw):
            try:
                params = kind.complete({**base, **overrides})
            except ValueError as err:
                raise ValueError(f"case {k} ({overrides}): {err}") from None
            key = case_key(case_type_name, params)
            if key not in seen:
                seen.add(key)
                complete.append(params)
        return cls(case_type_name, tuple(complete), batch_size, name)

    @property
    def keys(self) -> list:
        return [case_key(self.case_type, p) for p in self.cases]


def load_study(path) -> Study:
    """Read a study TOML file (module docstring); errors name the file."""
    path = pathlib.Path(path)
    try:
        config = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{path}: not valid TOML: {err}") from None
    unknown = sorted(set(config) - {"type", "name", "batch_size", "base", "grid", "cases"})
    if unknown:
        raise ValueError(f"{path}: unknown top-level key(s) {unknown}")
    if "type" not in config:
        raise ValueError(f"{path}: give the case type, e.g. type = \"static\"")
    try:
        return Study.build(config["type"], base=config.get("base"), grid=config.get("grid"),
                           cases=config.get("cases"), batch_size=config.get("batch_size", 8),
                           name=config.get("name", path.stem))
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
