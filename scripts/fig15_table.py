"""The paper's Fig. 15 (eq. 58) from a finished run of the shipped Fig. 15 sweep.

    wheelrail sweep --config wheelrail_jax/sweep/studies/fig15_bogie_tangent.toml --out fig15/
    python scripts/fig15_table.py fig15/

Prints, per run, the time ratio t_sim / t_fastest (integration wall time without
compilation) and the error ratio of the left leading wheel's normal force (reference:
non-Hertzian, Delta s = 0.1 mm, Delta theta = 2.5 deg, per restitution), beside the
paper's values (`sweep.fig15_table`).
"""

from __future__ import annotations

import argparse
import json
import pathlib


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", help="output folder of the sweep")
    args = parser.parse_args(argv)

    from wheelrail_jax.sweep import fig15_table

    records = [json.loads(p.read_text())
               for p in sorted(pathlib.Path(args.out, "cases").glob("*.json"))]
    rows = fig15_table(records)
    if not rows:
        raise SystemExit(f"no finished runs in {args.out}/cases")

    def f(v):
        return f"{v:8.3f}" if v is not None else f"{'-':>8}"

    print(f"{'method':>9} {'ds mm':>6} {'dth deg':>7} {'e':>5} {'t_ratio':>8} {'paper':>8} "
          f"{'err_ratio':>9} {'paper':>8}")
    for r in sorted(rows, key=lambda r: (r["restitution"], r["method"], r["ds_mm"] or 0,
                                         -(r["dtheta_deg"] or 0))):
        print(f"{r['method']:>9} {r['ds_mm'] or '-':>6} {r['dtheta_deg'] or '-':>7} "
              f"{r['restitution']:5.2f} {f(r['t_ratio'])} {f(r['paper_t_ratio'])} "
              f"{f(r['error_ratio']):>9} {f(r['paper_error_ratio'])}")


if __name__ == "__main__":
    main()
