"""Environment speed: steps per second of one env and of SubprocVecEnv with 2 workers,
and the env's overhead over the bare physics of a control step.

Usage: python benchmarks/bench_env.py [--rounds 7] [--steps 400] [--json]

Default settings: EN 50318, 300 km/h, 200 Hz control over 1 ms physics, default
actuator. Episodes run without the final passive run-out (``final_metrics=False``),
as in training. Measured, in ``--rounds`` interleaved rounds of ``--steps`` control
steps each, so that drifts of this shared machine's speed hit every reading alike:
- the env step;
- the physics of a control step, amortised over one long call;
- the physics in the env's call pattern: one simulator call per control step, with
  the actuator model;
- the env inside the shipped controller's ``ResidualWrapper`` (schedule lookup), with
  the shipped model's env options (elasticity preview, section progress); the policy's
  forward pass is not included.
Reported: the median of each, and the median of the per-round overhead ratios.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import cpvt_env  # noqa: F401
from cpvt_env.simulation import ActuatorSpec, Simulation, get_system, resolve_configs


def _env_block(env, steps: int) -> float:
    act = np.zeros(1, np.float32)
    t = 0.0
    for _ in range(steps):
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(act)
        t += time.perf_counter() - t0
        if term or trunc:
            env.reset()
    return t / steps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    env = gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, final_metrics=False)
    env.reset(seed=0)
    n_sub = env.unwrapped.n_sub
    system = get_system(*resolve_configs("en50318", "en50318"))
    from cpvt_agents.registry import PRETRAINED
    from cpvt_agents.residual import ResidualWrapper

    renv = None
    if PRETRAINED.is_file():  # the shipped controller's env options (preview, section progress) and scale
        from cpvt_agents import SB3Controller

        shipped = SB3Controller(PRETRAINED)
        renv = ResidualWrapper(gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, final_metrics=False,
                                        **shipped.env_options()), shipped.schedule, shipped.scale)
        renv.reset(seed=0)
    spec = [ActuatorSpec(dof=0, delay_steps=5, lag_s=0.01)]
    _env_block(env, 50)
    rows = []
    for _ in range(args.rounds):
        e = _env_block(env, args.steps)
        sim = Simulation(system, 300.0)
        t0 = time.perf_counter()
        k = sim.advance(n_sub * args.steps)
        amort = (time.perf_counter() - t0) / (k / n_sub)
        sim2 = Simulation(system, 300.0, actuators=spec)
        sim2.advance(n_sub)
        t0 = time.perf_counter()
        for _ in range(args.steps):
            sim2.set_command(0.0)
            sim2.advance(n_sub)
        calls = (time.perf_counter() - t0) / args.steps
        r = _env_block(renv, args.steps) if renv is not None else float("nan")
        rows.append((e, amort, calls, r))
    a = np.array(rows)
    med = np.median(a, axis=0)
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = SubprocVecEnv([lambda: gym.make("cpvt_env:ActivePantograph-v0", speed_kmh=300.0, final_metrics=False)
                          for _ in range(2)])
    venv.reset()
    a2 = np.zeros((2, 1), np.float32)
    for _ in range(50):
        venv.step(a2)
    t0 = time.perf_counter()
    m = args.steps * 2
    for _ in range(m):
        venv.step(a2)
    sub_sps = 2 * m / (time.perf_counter() - t0)
    venv.close()
    out = {
        "env_steps_per_s": 1.0 / med[0],
        "env_step_us": med[0] * 1e6,
        "physics_per_control_step_us": med[1] * 1e6,
        "physics_in_control_calls_us": med[2] * 1e6,
        "env_overhead_pct": 100.0 * float(np.median(a[:, 0] / a[:, 1] - 1.0)),
        "env_overhead_vs_calls_pct": 100.0 * float(np.median(a[:, 0] / a[:, 2] - 1.0)),
        "real_time_factor": env.unwrapped.control_dt / med[0],
        "residual_env_step_us": med[3] * 1e6,
        "residual_wrapper_overhead_pct": 100.0 * float(np.median(a[:, 3] / a[:, 0] - 1.0)),
        "subproc2_steps_per_s": sub_sps,
        "rounds": args.rounds,
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k_, v in out.items():
            print(f"{k_:<30} {v:.4g}")


if __name__ == "__main__":
    main()
