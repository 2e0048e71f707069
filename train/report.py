"""``python -m cpvt_train.report``: an evaluation report of passive, classical and trained
controllers (Markdown + PNG), as ``make demo`` writes to ``runs/demo/``.

Usage: python -m cpvt_train.report --out runs/demo [--model runs/demo/train/model.zip] [--speeds 250,300]

Controllers: pid, feedforward, the shipped ``pretrained`` model and ``--model``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cpvt_env.io import write_text

from .evaluate import evaluate, write


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="runs/demo")
    ap.add_argument("--model", default=None, help="an SB3 model.zip to include")
    ap.add_argument("--speeds", default="250,300")
    ap.add_argument("--episodes", type=int, default=1)
    args = ap.parse_args()
    speeds = [int(s) for s in args.speeds.split(",")]
    out = Path(args.out)
    from cpvt_agents.registry import PRETRAINED

    controllers = ["pid", "feedforward"] + (["pretrained"] if PRETRAINED.is_file() else []) + \
        ([args.model] if args.model else [])
    lines = ["# Active pantograph control: evaluation report", "",
             "EN 50318 catenary and pantograph, default (realistic) actuator: ±100 N, 10 ms lag, 5 ms delay, "
             "2 N sensor noise. σ of the 20 Hz filtered contact force over the two central spans, "
             f"against passive on the same seeds ({args.episodes} episode(s) per speed).", "",
             "| controller | speed (km/h) | σ passive (N) | σ (N) | σ reduction (%) | mean shift (N) | "
             "raw σ passive / ctl (N) | actuator rms (N) | > 20 Hz rms (N) | saturation (%) | command at limit (%) | "
             "loss (%) |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    figs = []
    for name in controllers:
        res, traces = evaluate(name, speeds=speeds, episodes=args.episodes)
        label = Path(name).parent.name + "/" + Path(name).name if name.endswith(".zip") else name
        sub = out / ("eval_" + label.replace("/", "_").replace(".zip", ""))
        write(res, traces, sub)
        for r in res["rows"]:
            lines.append(f"| {label} | {r['speed_kmh']} | {r['passive_std_N']:.2f} | {r['std_N']:.2f} | "
                         f"{r['std_reduction_pct']:.1f} | {r['mean_N'] - r['passive_mean_N']:+.2f} | "
                         f"{r['passive_raw_std_N']:.2f} / {r['raw_std_N']:.2f} | {r['actuator_rms_N']:.1f} | "
                         f"{r['actuator_hf_rms_N']:.1f} | {r['saturation_pct']:.1f} | "
                         f"{r['command_saturation_pct']:.1f} | {r['loss_pct']:.2f} |")
        figs += [f"![{label}: contact force, passive and controlled]({sub.name}/contact_force.png)", ""]
    write_text(out / "report.md", "\n".join(lines + [""] + figs))
    print(f"wrote {out / 'report.md'}")


if __name__ == "__main__":
    main()
