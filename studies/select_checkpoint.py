"""Pick the checkpoint of a ``cpvt train`` run to ship, on validation seeds.

Every checkpoint in ``RUN/checkpoints`` (and the final model) is evaluated on
the catenary–pantograph env at ``--speeds`` with the validation seeds
``--seeds`` (never the evaluation seeds of ``cpvt evaluate`` in the docs, nor the
training, evaluation-callback or feedforward-fit seeds). Score: the mean sigma
reduction against passive over the speeds; checkpoints that lose contact or
shift the mean by more than ``--max-mean-shift`` N at any speed are ruled out.

Usage: python studies/select_checkpoint.py RUN [--speeds 250,275,300,325] [--seeds 100,101]
"""

from __future__ import annotations

import argparse
import re
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np

import cpvt_env  # noqa: F401
from cpvt_agents import PassiveController, SB3Controller
from cpvt_agents.evaluate_episode import run_episode

ENV = "cpvt_env/ActivePantograph-v0"


def candidates(run: Path):
    """(label, model path) of every complete checkpoint and the final model, in the safe form
    (``.policy.pt`` / ``.json`` / ``.norm.npz``; SB3Controller finds the run's config.yaml and
    schedule in the run directory)."""
    steps_of = lambda p: int(re.findall(r"\d+", p.name)[0])  # noqa: E731
    for ck in sorted((run / "checkpoints").glob("rl_model_*_steps.json"), key=steps_of):
        yield str(steps_of(ck)), ck.with_name(ck.name[: -len(".json")] + ".zip")
    if (run / "model.json").is_file():
        yield "final", run / "model.zip"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("--speeds", default="250,275,300,325")
    ap.add_argument("--seeds", default="100,101")
    ap.add_argument("--max-mean-shift", type=float, default=2.0)
    args = ap.parse_args()
    run = Path(args.run)
    speeds = [float(s) for s in args.speeds.split(",")]
    seeds = [int(s) for s in args.seeds.split(",")]
    warnings.simplefilter("ignore")
    passive, envs = {}, {}
    print("| checkpoint | " + " | ".join(f"{s:g} km/h: Δσ % / Δmean N" for s in speeds) + " | score |")
    print("|---|" + "---:|" * (len(speeds) + 1))
    best = None
    for label, model in candidates(run):
        ctrl = SB3Controller(model)
        kw = ctrl.env_options()
        cells, reds, ok = [], [], True
        for s in speeds:
            if s not in envs:
                envs[s] = gym.make(ENV, speed_kmh=s, **kw)
            env = envs[s]
            if s not in passive:
                passive[s] = [run_episode(env, PassiveController(), sd)["metrics"] for sd in seeds]
            ctl = [run_episode(env, ctrl, sd)["metrics"] for sd in seeds]
            red = 100 * (1 - np.mean([m["std_N"] for m in ctl]) / np.mean([m["std_N"] for m in passive[s]]))
            dm = np.mean([m["mean_N"] for m in ctl]) - np.mean([m["mean_N"] for m in passive[s]])
            ok &= abs(dm) <= args.max_mean_shift and max(m["loss_pct"] for m in ctl) == 0.0
            reds.append(red)
            cells.append(f"{red:.1f} / {dm:+.2f}")
        score = float(np.mean(reds)) if ok else float("nan")
        print(f"| {label} | " + " | ".join(cells) + f" | {score:.1f} |", flush=True)
        if ok and (best is None or score > best[1]):
            best = (label, score)
    print(f"\nbest: {best[0]} (mean σ reduction {best[1]:.1f} %)" if best else "\nno checkpoint qualifies")


if __name__ == "__main__":
    main()
