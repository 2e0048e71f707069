"""Shared parts of the line studies that compare runs of one line against a reference run
(``studies/window_ends.py``, ``studies/line_mesh.py``): the row kept per run, the % errors
of the table, and the command line (line, seed, length, speed, --out, --overwrite)."""

from __future__ import annotations

import argparse
from pathlib import Path

from cpvt_env.io import write_json


def timed_row(res, wall_s: float) -> dict:
    """What a study keeps of one line run (a LineResult) that took ``wall_s`` (builds included):
    times, the leading pantograph's metrics, and each overlap's (max, min) force in N."""
    d = res.to_dict()
    return {"wall_s": wall_s, "build_s": d["build_s"], "simulated_s": d["simulated_s"],
            "n_dof_max": d["info"].get("n_dof_max"), "metrics": d["pantographs"][0]["metrics"],
            "overlaps": [(o["pantographs"][0]["max_N"], o["pantographs"][0]["min_N"]) for o in d["overlaps"]]}


def pct_error(row: dict, ref: dict, key: str) -> str:
    """``row``'s metric ``key`` against ``ref``'s, in % (signed, two decimals)."""
    return f"{100 * (row['metrics'][key] / ref['metrics'][key] - 1):+.2f} %"


def worst_overlap(row: dict, ref: dict, i: int, digits: int) -> str:
    """The largest % change among the overlaps of the overlap force maximum (``i = 0``) or
    minimum (``i = 1``), with ``digits`` decimals; "—" for a line without overlaps."""
    errs = [100 * (a[i] / b[i] - 1) for a, b in zip(row["overlaps"], ref["overlaps"])]
    return f"{max(errs, key=abs):+.{digits}f} %" if errs else "—"


def main(doc: str, stem: str, default_line: str, default_seed: int, run, table) -> None:
    """Command line of a line study: ``run(line, seed, length_km, speed) -> rows`` is written to
    ``--out/stem.json`` (refused over an earlier one without ``--overwrite``) and
    ``table(rows)`` printed."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--line", default=default_line)
    ap.add_argument("--seed", type=int, default=default_seed)
    ap.add_argument("--length-km", type=float, default=5.0)
    ap.add_argument("--speed", type=float, default=300.0)
    ap.add_argument("--out", default=f"runs/{stem}")
    ap.add_argument("--overwrite", action="store_true", help=f"replace an earlier {stem}.json in --out")
    args = ap.parse_args()
    path = Path(args.out) / f"{stem}.json"
    if path.exists() and not args.overwrite:
        raise SystemExit(f"{path} exists: give another --out, or --overwrite")
    rows = run(args.line, args.seed, args.length_km, args.speed)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, {"line": args.line, "seed": args.seed, "length_km": args.length_km,
                      "speed_kmh": args.speed, "rows": rows})
    print(f"\n{args.line}, seed {args.seed}, {args.length_km:g} km, {args.speed:g} km/h\n")
    print(table(rows))
