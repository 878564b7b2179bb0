"""Generate a KBTNH table into tables/ (same as `wheelrail tables generate`).

    python scripts/generate_kbtnh.py --grid paper --solver exact
    python scripts/generate_kbtnh.py --grid extended --solver exact --settings '{"mx": 24, "my": 24}'

Partial regeneration: `--g-min/--g-max` keep only those g nodes of the grid, and `--keep
TABLE:GMIN:GMAX` (repeatable) merges the slabs GMIN <= g <= GMAX of an existing table into
the output (`wheelrail_jax.tables.merge_tables`). The shipped extended table was made as

    python scripts/generate_kbtnh.py --grid extended --g-min 5 \
        --keep old_kbtnh_extended_exact.npz:0:4.5 --output tables/kbtnh_extended_exact.npz

The output defaults to tables/kbtnh_<grid>_<solver>.npz; finished shapes are kept in
<output>.chunks, so an interrupted run continues where it stopped when started again (delete
the chunks folder after the table is complete). Prints the wall time.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import wheelrail_jax  # noqa: F401  (float64)
from wheelrail_jax.tables import (
    EXTENDED_GRID,
    PAPER_GRID,
    generate_table,
    load_table,
    merge_tables,
    save_table,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", default="paper", help="paper, extended or a JSON grid file")
    parser.add_argument("--solver", default="exact", choices=("exact", "fastsim"))
    parser.add_argument("--settings", default=None, help="JSON solver settings")
    parser.add_argument("--output", default=None)
    parser.add_argument("--g-min", type=float, default=None)
    parser.add_argument("--g-max", type=float, default=None)
    parser.add_argument("--keep", action="append", default=[], metavar="TABLE:GMIN:GMAX")
    args = parser.parse_args()
    named = {"paper": PAPER_GRID, "extended": EXTENDED_GRID}
    grid = named.get(args.grid) or json.loads(pathlib.Path(args.grid).read_text())
    name = args.grid if args.grid in named else pathlib.Path(args.grid).stem
    if args.g_min is not None or args.g_max is not None:
        lo = -float("inf") if args.g_min is None else args.g_min
        hi = float("inf") if args.g_max is None else args.g_max
        grid = {**grid, "g": tuple(g for g in grid["g"] if lo <= g <= hi)}
    output = pathlib.Path(args.output or ROOT / "tables" / f"kbtnh_{name}_{args.solver}.npz")
    settings = json.loads(args.settings) if args.settings else None
    t0 = time.perf_counter()
    kept = []
    for spec in args.keep:  # read before the output may overwrite one of them
        path, g_min, g_max = spec.rsplit(":", 2)
        kept.append((load_table(path), float(g_min), float(g_max)))
    chunks = output.with_name(output.name + ".chunks")
    table = generate_table(grid, args.solver, None if kept else output, settings=settings,
                           chunk_dir=chunks)
    info = table.info
    print(f"generated {info['cases']} cases; this run {info['shapes_computed_this_run']} "
          f"shapes, {time.perf_counter() - t0:.1f} s wall; solver time over all shapes "
          f"{info['solve_seconds_all_shapes']:.1f} s; settings {info['settings']}")
    if kept:
        table = merge_tables(kept + [(table, -float("inf"), float("inf"))])
        save_table(table, output)
        print(f"merged with {args.keep}: g = {[float(g) for g in table.g]}, "
              f"{table.info['cases']} cases")
    print(f"{output}: written")


if __name__ == "__main__":
    main()
