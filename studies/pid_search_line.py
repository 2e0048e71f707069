"""Gain search for the PID baseline on training lines of the `realistic` line config.

Usage: python studies/pid_search_line.py
Default actuator, 300 km/h, 1 km episodes on the lines the line env draws for episode
seeds 0 and 1 (line seeds from the training range 0..999999; no test line). Prints, for
a grid of Kp (N/N) and Kd (N·s/N) around the catenary env's search (studies/pid_search.py),
the mean σ of the filtered contact force against passive on the same lines and starts.
"""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np

import cpvt_env  # noqa: F401
from cpvt_agents import PassiveController, PIDController
from cpvt_agents.evaluate_episode import run_episode

# Kp x Kd around the catenary env's choice (0.05, 0.05), then towards the best corner of that grid
GRID = [(kp, kd) for kp in (0.0, 0.05, 0.2) for kd in (0.025, 0.05, 0.1)] + \
    [(kp, kd) for kp in (0.2, 0.8, 1.6) for kd in (0.006, 0.012)] + [(0.8, 0.025), (1.6, 0.025)]
SEEDS = (0, 1)  # episode seeds: the env draws the line seed (training range) and the start from them


def main() -> None:
    env = gym.make("cpvt_env/ActivePantographLine-v0", line="realistic", speed_kmh=300.0)
    opts = {"speed_kmh": 300.0}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        passive, lines = [], []
        for s in SEEDS:
            passive.append(run_episode(env, PassiveController(), s, opts)["metrics"]["std_N"])
            lines.append(env.unwrapped.line_seed)
        print(f"passive sigma {np.mean(passive):.2f} N (training lines {lines})")
        print("| Kp (N/N) | Kd (N·s/N) | σ (N) | Δσ vs passive | loss (%) |")
        print("|---:|---:|---:|---:|---:|")
        for kp, kd in GRID:
            ctrl = PIDController(kp=kp, kd=kd).fit(env)
            eps = [run_episode(env, ctrl, s, opts)["metrics"] for s in SEEDS]
            sig = float(np.mean([m["std_N"] for m in eps]))
            loss = float(np.mean([m["loss_pct"] for m in eps]))
            print(f"| {kp:g} | {kd:g} | {sig:.2f} | {100 * (sig / np.mean(passive) - 1):+.1f} % | {loss:.2f} |",
                  flush=True)


if __name__ == "__main__":
    main()
