"""Robustness of controllers tuned on the nominal EN 50318 catenary, at 300 km/h:
evaluated on catenaries with non-identical spans and with a measured-position error.
The feedforward is fitted on the nominal line (seeds 1000...); a trained model
(``pretrained`` or a ``.zip``) is used as shipped. Passive runs use the same
perturbed catenaries (same seeds).

Usage: python studies/robustness.py [--episodes 3] [--controllers feedforward,pretrained]
"""

from __future__ import annotations

import argparse
import warnings

import gymnasium as gym
import numpy as np

import cpvt_env  # noqa: F401
from cpvt_agents import PassiveController, make_controller
from cpvt_agents.evaluate_episode import run_episode
from cpvt_train.benchmark import controller_options

CASES = [
    ("nominal", {}),
    ("spans ±2 %, droppers ±0.2 m, tensions ±3 %, steady arms ±20 %",
     {"catenary_perturbation": {"span_length_pct": 2, "dropper_shift_m": 0.2, "tension_pct": 3, "steady_arm_pct": 20}}),
    ("spans ±1 %, droppers ±0.1 m", {"catenary_perturbation": {"span_length_pct": 1, "dropper_shift_m": 0.1}}),
    ("tensions ±3 %, steady arms ±20 %", {"catenary_perturbation": {"tension_pct": 3, "steady_arm_pct": 20}}),
    ("position error σ 0.3 m", {"position_error_m": 0.3}),
]
ENV = "cpvt_env/ActivePantograph-v0"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--controllers", default="feedforward")
    ap.add_argument("--speed", type=float, default=300.0)
    args = ap.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctrls = {}
        for name in args.controllers.split(","):
            c = make_controller(name, env_id=ENV, env_kwargs={})  # a scheduled one: its expert for this env
            kw = controller_options(c, ENV)  # the observation layout it was trained on, without line options
            ctrls[name] = (c.fit(gym.make(ENV, speed_kmh=args.speed, **kw), seed=1000), kw)
        print(f"{args.speed:g} km/h, {args.episodes} episodes per case (seeds 0..{args.episodes - 1})\n")
        print("| case | controller | σ passive (N) | σ controlled (N) | σ reduction, mean (min … max) | mean shift (N) |")
        print("|---|---|---:|---:|---:|---:|")
        for label, case_kw in CASES:
            # passive once per case: observation options draw nothing, so every controller's env
            # gives the passive run the same catenary and noise for a seed
            base = gym.make(ENV, speed_kmh=args.speed, **case_kw)
            passive = [run_episode(base, PassiveController(), s)["metrics"] for s in range(args.episodes)]
            for name, (ctrl, kw) in ctrls.items():
                env = gym.make(ENV, speed_kmh=args.speed, **kw, **case_kw)
                p, c, dm = [], [], []
                for s in range(args.episodes):
                    mp = passive[s]
                    mc = run_episode(env, ctrl, s)["metrics"]
                    p.append(mp["std_N"]); c.append(mc["std_N"]); dm.append(mc["mean_N"] - mp["mean_N"])
                red = 100 * (1 - np.array(c) / np.array(p))
                print(f"| {label} | {name} | {np.mean(p):.2f} | {np.mean(c):.2f} | {red.mean():.1f} % "
                      f"({red.min():.1f} … {red.max():.1f}) | {np.mean(dm):+.2f} |", flush=True)


if __name__ == "__main__":
    main()
