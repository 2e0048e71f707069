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

import time

from line_study import main as study_main
from line_study import pct_error, timed_row, worst_overlap

from cpvt_env.config import load_config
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
        rows.append({"element_m": element_m, "window": None if window is None else list(window),
                     **timed_row(res, wall)})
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
        out.append(head + f"| {pct_error(r, ref, 'std_N')} | {pct_error(r, ref, 'max_N')} | {pct_error(r, ref, 'min_N')} "
                   f"| {worst_overlap(r, ref, 0, 2)} / {worst_overlap(r, ref, 1, 2)} "
                   f"| {r['n_dof_max']} |")
    return "\n".join(out)


if __name__ == "__main__":
    study_main(__doc__, "line_mesh", "re330_nominal", 1, run, table)
