"""`wheelrail tables generate`: build a KBTNH table (wheelrail_jax.tables.generate_table)."""

from __future__ import annotations

import json
import pathlib
import sys

from ._output import check_output_path


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "tables", help="generate KBTNH creep-force tables",
        description="Generate KBTNH tables of SDEC creep forces (paper eq. 52-56, Tab. 2).",
    )
    sub = parser.add_subparsers(dest="tables_command", required=True)
    gen = sub.add_parser(
        "generate", help="solve the SDEC tangential problem on a grid and write a .npz table",
        description="Resumable: finished shapes are kept in <output>.chunks and skipped when "
        "the same command is run again (also after Ctrl-C, which exits with status 130). "
        "Settings, grid and output path are checked before any work.",
    )
    gen.add_argument("--grid", default="paper",
                     help="'paper' (Tab. 2), 'extended', or a JSON file with the axes "
                     "g, psi, v, alpha [rad], chi (default: paper)")
    gen.add_argument("--solver", choices=("exact", "fastsim"), default="exact")
    gen.add_argument("--output", required=True, help="output .npz file")
    gen.add_argument("--settings", default=None,
                     help="JSON object of solver settings, e.g. '{\"mx\": 32, \"my\": 32}'")
    gen.add_argument("--chunk-dir", default=None, help="folder for per-shape chunks")
    gen.add_argument("--no-progress", action="store_true", help="no progress bar")
    gen.set_defaults(func=run)


def _grid_argument(value: str):
    if value in ("paper", "extended"):
        return value
    path = pathlib.Path(value)
    if not path.is_file():
        raise ValueError(f"--grid must be 'paper', 'extended' or a JSON file, got {value!r}")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"grid file {path}: {err}") from err


def _count_chunks(folder: pathlib.Path) -> int:
    if not folder.is_dir():
        return 0
    return sum(1 for f in folder.glob("*.npz") if not f.name.endswith(".tmp.npz"))


def run(args) -> int:
    from ..tables import check_table_settings, generate_table, table_grid

    grid = _grid_argument(args.grid)
    settings = None
    if args.settings:
        try:
            settings = json.loads(args.settings)
        except json.JSONDecodeError as err:
            raise ValueError(f"--settings is not JSON: {err}") from err
        if not isinstance(settings, dict):
            raise ValueError("--settings must be a JSON object")
    output = pathlib.Path(args.output)
    if output.suffix != ".npz":
        raise ValueError(f"--output must end in .npz, got {output}")
    check_output_path(output)
    chunks = pathlib.Path(args.chunk_dir) if args.chunk_dir else pathlib.Path(f"{output}.chunks")
    # The chunk folder is created by the run; an existing one must take new chunks.
    check_output_path(chunks / "chunk.npz" if chunks.is_dir() else chunks, "--chunk-dir")
    try:
        settings = check_table_settings(args.solver, settings)
        table_grid(grid)
    except ValueError as err:
        raise ValueError(f"--settings/--grid: {err}") from None
    before = _count_chunks(chunks)
    try:
        table = generate_table(grid, args.solver, output, settings=settings,
                               chunk_dir=chunks, progress=not args.no_progress)
    except KeyboardInterrupt:
        done = _count_chunks(chunks)
        print(f"wheelrail tables generate: {done - before} shapes solved in this run, {done} "
              f"kept in {chunks}; run the same command again to resume", file=sys.stderr)
        raise
    info = table.info
    print(f"wrote {output}: {info['cases']} cases, {info['shapes_computed_this_run']} shapes "
          f"solved in this run ({info['solve_seconds_this_run']} s; all shapes "
          f"{info['solve_seconds_all_shapes']} s)")
    return 0
