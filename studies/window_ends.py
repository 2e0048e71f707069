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

import time

from line_study import main as study_main
from line_study import pct_error, timed_row, worst_overlap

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
        rows.append({"window": name, "ends": ends if window else None, **timed_row(res, wall)})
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
        out.append(f"| `--window {r['window']}` {r['ends']} {head}| {pct_error(r, ref, 'mean_N')} "
                   f"| {pct_error(r, ref, 'std_N')} | {pct_error(r, ref, 'max_N')} | {pct_error(r, ref, 'min_N')} "
                   f"| {worst_overlap(r, ref, 0, 1)} / {worst_overlap(r, ref, 1, 1)} | {r['n_dof_max']} |")
    return "\n".join(out)


if __name__ == "__main__":
    study_main(__doc__, "window_ends", "re330_nominal", 1, run, table)
