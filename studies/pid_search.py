"""Documented gain search for the PID baseline (default actuator, 300 km/h, one episode, seed 7).

Usage: python studies/pid_search.py
Prints sigma of the filtered contact force for a grid of Kp (N/N) and Kd (N·s/N), and the
smallest Kp at which the loop fails (numerical blow-up or contact loss): the gain margin
of the chosen gain is that Kp over the chosen one.
"""

from __future__ import annotations

import warnings

import gymnasium as gym

import cpvt_env  # noqa: F401
from cpvt_agents import PassiveController, PIDController
from cpvt_agents.evaluate_episode import run_episode


def main() -> None:
    env = gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0)
    passive = run_episode(env, PassiveController(), 7)["metrics"]["std_N"]
    print(f"passive sigma {passive:.2f} N")
    print("| Kp (N/N) | Kd (N·s/N) | σ (N) | Δσ vs passive | loss (%) |")
    print("|---:|---:|---:|---:|---:|")
    for kp in (0.0, 0.05, 0.2, 0.8, 3.2):
        for kd in (0.0, 0.003, 0.012, 0.025, 0.05, 0.1, 0.2):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    m = run_episode(env, PIDController(kp=kp, kd=kd).fit(env), 7)["metrics"]
                    print(f"| {kp:g} | {kd:g} | {m['std_N']:.2f} | {100 * (m['std_N'] / passive - 1):+.1f} % | {m['loss_pct']:.2f} |")
                except RuntimeError as exc:
                    print(f"| {kp:g} | {kd:g} | failed | {exc} | |")


if __name__ == "__main__":
    main()
