"""The line env's user path, one env against the native vector env, as ratios measured in one
run (this machine's speed swings by a third between runs).

Usage: python benchmarks/bench_line_vector.py [--sizes 1,2,4] [--steps 6000] [--episode-m 300]
                                              [--rounds 2] [--json]

Each case runs ``--steps`` env steps in all (sub-envs together) with random actions,
whole episodes: resets (line generation, section builds, the run-in), the builds of the
sections reached during an episode, episode ends and autoresets all included. Options:
those of ``configs/train/td3_residual_line.yaml`` (random realistic training lines,
2 km long, speeds 195-330 km/h, odometry, actuator draws), with episodes of
``--episode-m`` (default 300 m, so that resets weigh as in training's kilometre episodes
and more). Cases:

* ``single``: ``gym.make("cpvt_env/ActivePantographLine-v0", ...)``, episode after episode;
* ``vector N``: ``gym.make_vec(..., num_envs=N, vectorization_mode="vector_entry_point")``.

Reported: env steps per second (median over ``--rounds``, the cases interleaved), the
ratio to ``single``, and for the vector env the share of its wall time in section builds
(serial, Python). The kernel spreads the sub-envs' runs over the cores; this box has 2.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import cpvt_env  # noqa: E402
from cpvt_env import LINE_ENV_ID  # noqa: E402

TRAINING_OPTIONS = dict(line="realistic", line_length_m=2000.0, run_in_m=200.0, speed_kmh=(195.0, 330.0),
                        final_metrics=False, preview_m=[2.0, 4.0, 6.0], section_progress=True, span_length=True,
                        position_error_m=0.1, odometry_error_pct=0.1, balise_spacing_m=500.0,
                        actuator_ranges={"lag_s": [0.005, 0.02], "delay_s": [0.0, 0.01],
                                         "sensor_noise_N": [1.0, 5.0]})


def single(steps: int, seed: int, **kw) -> tuple[float, float]:
    """(env steps per second, share of wall time in section builds) of one env."""
    env = gym.make(LINE_ENV_ID, **kw).unwrapped
    rng = np.random.default_rng(seed)
    builds, done, ep = 0.0, 0, 0
    t0 = time.perf_counter()
    while done < steps:
        env.reset(seed=seed + ep)
        ep += 1
        while done < steps:
            _, _, te, tr, _ = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
            done += 1
            if te or tr:
                break
        builds += env.sim.build_s
    wall = time.perf_counter() - t0
    return done / wall, builds / wall


def vector(n: int, steps: int, seed: int, **kw) -> tuple[float, float]:
    """(env steps per second, share of wall time in section builds) of the vector env."""
    venv = gym.make_vec(LINE_ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    envs = venv.unwrapped.envs
    rng = np.random.default_rng(seed)
    builds = 0.0
    t0 = time.perf_counter()
    venv.reset(seed=seed)
    sims = [e.sim for e in envs]
    for _ in range(steps // n):
        _, _, te, tr, _ = venv.step(rng.uniform(-1, 1, (n, 1)).astype(np.float32))
        for i in np.nonzero(te | tr)[0]:
            builds += sims[i].build_s  # the finished episode's run (autoreset made a new one)
            sims[i] = envs[i].sim
    wall = time.perf_counter() - t0
    builds += sum(s.build_s for s in sims)
    venv.close()
    return (steps // n) * n / wall, builds / wall


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1,2,4")
    ap.add_argument("--steps", type=int, default=6000)
    ap.add_argument("--episode-m", type=float, default=300.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    sizes = [int(s) for s in a.sizes.split(",")]
    kw = dict(TRAINING_OPTIONS, episode_m=a.episode_m)
    single(300, 0, **kw)  # warm-up: compiled code loaded
    rows = {"single": [], **{f"vector {n}": [] for n in sizes}}
    for r in range(a.rounds):
        rows["single"].append(single(a.steps, 100 * r, **kw))
        for n in sizes:
            rows[f"vector {n}"].append(vector(n, a.steps, 100 * r, **kw))
    base = statistics.median(v[0] for v in rows["single"])
    out = {"steps": a.steps, "episode_m": a.episode_m, "rounds": a.rounds, "cores": os.cpu_count(),
           "cases": {k: {"steps_per_s": statistics.median(v[0] for v in vals),
                         "ratio_to_single": statistics.median(v[0] for v in vals) / base,
                         "build_share": statistics.median(v[1] for v in vals),
                         "steps_per_s_each_round": [v[0] for v in vals]} for k, vals in rows.items()}}
    if a.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"line env, {a.steps} env steps per case, {a.episode_m:g} m episodes, median of {a.rounds} rounds")
        print(f"{'case':<10} {'steps/s':>8} {'ratio':>6} {'builds':>7}")
        for k, v in out["cases"].items():
            print(f"{k:<10} {v['steps_per_s']:8.0f} {v['ratio_to_single']:6.2f} {100 * v['build_share']:6.0f}%")
    return out


if __name__ == "__main__":
    main()
