"""The windowed mode against whole tension sections: absorbing and clamped window ends.

One line (config, seed, length) at one speed; the exact run and six windowed runs
(150,150 / 300,300 / 450,250, each with absorbing and with clamped ends) one after the
other in this process, after a short warm-up run (the compiled code's cache load), so
that their wall times compare. The % errors are against the exact run; "worst overlap"
is the overlap whose force maximum (minimum) moved most.

Usage: python studies/window_ends.py [--line re330_nominal] [--seed 1] [--length-km 5]
       [--speed 300] [--out runs/window_ends] [--overwrite]
Writes window_ends.json and prints a Markdown table (docs/validation.md carries it).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cpvt_env.io import write_json
from cpvt_env.line_sim import simulate_line

MODES = (("exact", None, "absorbing"),
         ("150,150", (150.0, 150.0), "absorbing"), ("150,150", (150.0, 150.0), "clamped"),
         ("300,300", (300.0, 300.0), "absorbing"), ("300,300", (300.0, 300.0), "clamped"),
         ("450,250", (450.0, 250.0), "absorbing"), ("450,250", (450.0, 250.0), "clamped"))


def run(line: str, seed: int, length_km: float, speed: float) -> list[dict]:
    simulate_line(line, speed_kmh=speed, seed=seed, length_m=1500.0)  # warm-up
    rows = []
    for name, window, ends in MODES:
        t0 = time.perf_counter()
        res, _ = simulate_line(line, speed_kmh=speed, seed=seed, length_m=1000.0 * length_km, window=window,
                               window_ends=ends)
        wall = time.perf_counter() - t0
        d = res.to_dict()
        rows.append({"window": name, "ends": ends if window else None, "wall_s": wall, "build_s": d["build_s"],
                     "simulated_s": d["simulated_s"], "n_dof_max": d["info"].get("n_dof_max"),
                     "metrics": d["pantographs"][0]["metrics"],
                     "overlaps": [(o["pantographs"][0]["max_N"], o["pantographs"][0]["min_N"]) for o in d["overlaps"]]})
        print(f"{name} {ends if window else ''}: {wall:.2f} s", flush=True)
    return rows


def table(rows: list[dict]) -> str:
    ref = rows[0]
    out = ["| mode | wall s (build s) | real-time factor | ratio to exact | mean | σ | max | min "
           "| worst overlap max / min | n_dof_max |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        rt = r["simulated_s"] / r["wall_s"]
        m = r["metrics"]
        head = f"| {r['wall_s']:.2f} ({r['build_s']:.2f}) | {rt:.2f} | {ref['wall_s'] / r['wall_s']:.2f} "
        if r is ref:
            out.append(f"| exact {head}| {m['mean_N']:.2f} N | {m['std_N']:.2f} N | {m['max_N']:.1f} N "
                       f"| {m['min_N']:.1f} N | — | {r['n_dof_max']} |")
            continue

        def err(k):
            return f"{100 * (m[k] / ref['metrics'][k] - 1):+.2f} %"

        def worst(i):
            errs = [100 * (a[i] / b[i] - 1) for a, b in zip(r["overlaps"], ref["overlaps"])]
            return f"{max(errs, key=abs):+.1f} %" if errs else "—"

        out.append(f"| `--window {r['window']}` {r['ends']} {head}| {err('mean_N')} | {err('std_N')} "
                   f"| {err('max_N')} | {err('min_N')} | {worst(0)} / {worst(1)} | {r['n_dof_max']} |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--line", default="re330_nominal")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--length-km", type=float, default=5.0)
    ap.add_argument("--speed", type=float, default=300.0)
    ap.add_argument("--out", default="runs/window_ends")
    ap.add_argument("--overwrite", action="store_true", help="replace an earlier window_ends.json in --out")
    args = ap.parse_args()
    out = Path(args.out)
    if (out / "window_ends.json").exists() and not args.overwrite:
        raise SystemExit(f"{out / 'window_ends.json'} exists: give another --out, or --overwrite")
    rows = run(args.line, args.seed, args.length_km, args.speed)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "window_ends.json", {"line": args.line, "seed": args.seed, "length_km": args.length_km,
                                          "speed_kmh": args.speed, "rows": rows})
    print(f"\n{args.line}, seed {args.seed}, {args.length_km:g} km, {args.speed:g} km/h\n")
    print(table(rows))


if __name__ == "__main__":
    main()
