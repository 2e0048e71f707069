"""Learning curve of a `cpvt train` run: PNG and CSV from its logs.

Usage: python studies/learning_curve.py RUN_DIR [--out PNG]
Reads RUN_DIR/logs/progress.csv (the SB3 logger's CSV: the evaluation callback's
eval/sigma_reduction_pct and eval/mean_shift_N at each evaluation) and
RUN_DIR/monitor/*.monitor.csv (each training episode's return and raw force σ), and
plots both against env steps, with the wall time of the run. Writes RUN_DIR/learning_curve.png
(or --out) and prints the evaluation rows as a Markdown table.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from cpvt_env.io import savefig


def read_run(run: Path) -> tuple[list[dict], np.ndarray]:
    """(evaluation rows of progress.csv, monitor rows as (steps, return, raw σ N, wall s))."""
    rows = [r for r in csv.DictReader(open(run / "logs" / "progress.csv")) if r.get("eval/sigma_reduction_pct")]
    mon = []
    for f in sorted((run / "monitor").glob("*.monitor.csv")):
        lines = f.read_text().splitlines()[1:]  # the first line is Monitor's JSON header
        for r in csv.DictReader(lines):
            mon.append((int(r["l"]), float(r["r"]), float(r.get("episode_force_std_N") or "nan"), float(r["t"])))
    m = np.array(mon, float).reshape(-1, 4)
    if m.size:
        m = m[np.argsort(m[:, 3])]
        m[:, 0] = np.cumsum(m[:, 0])
    return rows, m


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    run = Path(a.run)
    if not (run / "logs" / "progress.csv").is_file():
        print(f"{run}: no logs/progress.csv (not a cpvt train run)", file=sys.stderr)
        return 2
    rows, m = read_run(run)
    fig = Figure(figsize=(8, 3.2))
    ax1, ax2 = fig.subplots(1, 2)
    if m.size:
        ax1.plot(m[:, 0], m[:, 2], ".", ms=3, label="training episode (raw σ)")
        ax1.set_xlabel("env steps")
        ax1.set_ylabel("raw force σ per control step (N)")
        ax1.set_title(f"training episodes ({m[-1, 3] / 60:.0f} min wall)", fontsize=9)
    steps = [float(r["time/total_timesteps"]) for r in rows]
    ax2.plot(steps, [float(r["eval/sigma_reduction_pct"]) for r in rows], "o-", label="σ reduction")
    ax2.set_xlabel("env steps")
    ax2.set_ylabel("eval σ reduction vs passive (%)")
    ax2.set_title("evaluation episodes (training-range lines)", fontsize=9)
    fig.tight_layout()
    out = Path(a.out) if a.out else run / "learning_curve.png"
    savefig(fig, out, dpi=100)
    print("| env steps | σ reduction (%) | mean shift (N) |\n|---:|---:|---:|")
    for r in rows:
        print(f"| {int(float(r['time/total_timesteps']))} | {float(r['eval/sigma_reduction_pct']):.1f} "
              f"| {float(r['eval/mean_shift_N']):+.2f} |")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
