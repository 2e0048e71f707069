"""Mesh convergence on a line: whole tension sections (exact mode) meshed at 0.25, 0.5 and
1.0 m, and the 150,150 window at 1.0 m, against the 0.25 m run.

One line (config, seed, length) at one speed, every run one after the other in this process
after a short warm-up run (the compiled code's cache load), so that their wall times
compare. The % errors are against the 0.25 m run; "worst overlap" is the overlap whose
force maximum (minimum) moved most. The default simulation config's other settings
(dt = 1 ms, ...) are kept.

Usage: python studies/line_mesh.py [--line re330_nominal] [--seed 1] [--length-km 5]
       [--speed 300] [--out runs/line_mesh] [--overwrite]
Writes line_mesh.json and prints a Markdown table (docs/validation.md carries it).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cpvt_env.config import load_config
from cpvt_env.io import write_json
from cpvt_env.line_sim import simulate_line

# (element length m, window): the reference first
MODES = ((0.25, None), (0.5, None), (1.0, None), (1.0, (150.0, 150.0)))


def run(line: str, seed: int, length_km: float, speed: float) -> list[dict]:
    base = load_config("simulation", "default")
    simulate_line(line, speed_kmh=speed, seed=seed, length_m=1500.0)  # warm-up
    rows = []
    for element_m, window in MODES:
        t0 = time.perf_counter()
        res, _ = simulate_line(line, speed_kmh=speed, seed=seed, length_m=1000.0 * length_km,
                               simulation=dict(base, element_length_m=element_m), window=window)
        wall = time.perf_counter() - t0
        d = res.to_dict()
        rows.append({"element_m": element_m, "window": None if window is None else list(window), "wall_s": wall,
                     "build_s": d["build_s"], "simulated_s": d["simulated_s"], "n_dof_max": d["info"].get("n_dof_max"),
                     "metrics": d["pantographs"][0]["metrics"],
                     "overlaps": [(o["pantographs"][0]["max_N"], o["pantographs"][0]["min_N"]) for o in d["overlaps"]]})
        print(f"{element_m:g} m {'exact' if window is None else window}: {wall:.2f} s", flush=True)
    return rows


def table(rows: list[dict]) -> str:
    ref = rows[0]
    out = ["| element, mode | wall s (build s) | real-time factor | σ | max | min | worst overlap max / min | n_dof_max |",
           "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        m = r["metrics"]
        mode = "exact" if r["window"] is None else f"`--window {r['window'][0]:g},{r['window'][1]:g}`"
        head = f"| {r['element_m']:g} m, {mode} | {r['wall_s']:.2f} ({r['build_s']:.2f}) | {r['simulated_s'] / r['wall_s']:.2f} "
        if r is ref:
            out.append(head + f"| {m['std_N']:.2f} N | {m['max_N']:.1f} N | {m['min_N']:.1f} N | — | {r['n_dof_max']} |")
            continue

        def err(k):
            return f"{100 * (m[k] / ref['metrics'][k] - 1):+.2f} %"

        def worst(i):
            errs = [100 * (a[i] / b[i] - 1) for a, b in zip(r["overlaps"], ref["overlaps"])]
            return f"{max(errs, key=abs):+.2f} %" if errs else "—"

        out.append(head + f"| {err('std_N')} | {err('max_N')} | {err('min_N')} | {worst(0)} / {worst(1)} "
                   f"| {r['n_dof_max']} |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--line", default="re330_nominal")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--length-km", type=float, default=5.0)
    ap.add_argument("--speed", type=float, default=300.0)
    ap.add_argument("--out", default="runs/line_mesh")
    ap.add_argument("--overwrite", action="store_true", help="replace an earlier line_mesh.json in --out")
    args = ap.parse_args()
    out = Path(args.out)
    if (out / "line_mesh.json").exists() and not args.overwrite:
        raise SystemExit(f"{out / 'line_mesh.json'} exists: give another --out, or --overwrite")
    rows = run(args.line, args.seed, args.length_km, args.speed)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "line_mesh.json", {"line": args.line, "seed": args.seed, "length_km": args.length_km,
                                        "speed_kmh": args.speed, "rows": rows})
    print(f"\n{args.line}, seed {args.seed}, {args.length_km:g} km, {args.speed:g} km/h\n")
    print(table(rows))


if __name__ == "__main__":
    main()
