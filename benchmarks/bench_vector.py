"""Benchmark of the engine's user paths, as ratios measured in one run (this machine's speed
swings by a third between runs): one env against the native vector env, CP against CPVT,
and the passive run.

Usage: python benchmarks/bench_vector.py [--rounds 3] [--sizes 1,4,16,64] [--json]

* one env: ``gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300)``, default options,
  random actions, whole episodes (resets, the passive run-out for the final metrics and
  episode ends included); env steps per second and the real-time factor (simulated
  seconds of control / wall seconds);
* vector env: ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` with
  N sub-envs, same options, autoreset included; env steps per second (N per vector step)
  and the ratio to one env;
* CP against CPVT: the cost of one env ``step`` of each id, and of whole episodes (the
  CPVT id builds a new track, its static state and an uncached run-in every episode);
* passive: ``cpvt_env.simulate`` EN 50318 at 300 km/h: real-time factor and ns per DOF-step.

Each measurement is repeated ``--rounds`` times, interleaved, and the median is reported.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import gymnasium as gym
import numpy as np

import cpvt_env

ENV_ID = "cpvt_env/ActivePantograph-v0"


def one_env(env_id: str, episodes: int, seed: int, **kw) -> tuple[float, float, float]:
    """(env steps per second, real-time factor) over whole episodes, and the mean wall time of
    one ``step`` call alone (s; the last step's run-out included, resets not)."""
    env = gym.make(env_id, speed_kmh=300.0, **kw)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    steps = 0
    in_step = 0.0
    t0 = time.perf_counter()
    for ep in range(episodes):
        env.reset(seed=seed + ep)
        while True:
            a = rng.uniform(-1, 1, 1).astype(np.float32)
            t1 = time.perf_counter()
            _, _, te, tr, _ = env.step(a)
            in_step += time.perf_counter() - t1
            steps += 1
            if te or tr:
                break
    wall = time.perf_counter() - t0
    return steps / wall, steps * env.unwrapped.control_dt / wall, in_step / steps


def vector_env(n: int, steps: int, seed: int) -> float:
    """Env steps per second of the native vector env with ``n`` sub-envs (autoresets included)."""
    v = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", speed_kmh=300.0)
    v.reset(seed=seed)
    rng = np.random.default_rng(seed)
    v.step(rng.uniform(-1, 1, (n, 1)).astype(np.float32))
    t0 = time.perf_counter()
    for _ in range(steps):
        v.step(rng.uniform(-1, 1, (n, 1)).astype(np.float32))
    wall = time.perf_counter() - t0
    v.close()
    return n * steps / wall


def passive() -> tuple[float, float]:
    res = cpvt_env.simulate("en50318", "en50318", 300.0)
    return res.simulated_s / res.wall_s, res.wall_s / res.info["steps"] / res.info["n_dof"] * 1e9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--sizes", default="1,4,16,64")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    # warm-up: compiled code, cached run-ins, typed-list code paths
    one_env(ENV_ID, 1, 0)
    one_env("cpvt_env/ActivePantographCPVT-v0", 1, 0, track_class=3)
    vector_env(2, 300, 0)
    passive()
    rec: dict[str, list[float]] = {}
    for r in range(args.rounds):
        sps, rtf, _ = one_env(ENV_ID, 3, 100 + r)
        rec.setdefault("one_env_steps_per_s", []).append(sps)
        rec.setdefault("one_env_real_time_factor", []).append(rtf)
        cp_sps, _, cp_step = one_env(ENV_ID, 2, 200 + r)
        cpvt_sps, _, cpvt_step = one_env("cpvt_env/ActivePantographCPVT-v0", 2, 200 + r, track_class=3)
        rec.setdefault("cp_step_us", []).append(cp_step * 1e6)
        rec.setdefault("cpvt_step_us", []).append(cpvt_step * 1e6)
        rec.setdefault("cpvt_over_cp_step_cost", []).append(cpvt_step / cp_step)
        rec.setdefault("cpvt_over_cp_episode_cost", []).append(cp_sps / cpvt_sps)
        for n in sizes:
            vs = vector_env(n, max(300, 2400 // n), 300 + r)
            rec.setdefault(f"vector_{n}_steps_per_s", []).append(vs)
            rec.setdefault(f"vector_{n}_over_one_env", []).append(vs / sps)
        prtf, ns = passive()
        rec.setdefault("passive_real_time_factor", []).append(prtf)
        rec.setdefault("passive_ns_per_dof_step", []).append(ns)
    out = {k: statistics.median(v) for k, v in rec.items()}
    out["rounds"] = args.rounds
    if args.json:
        print(json.dumps({"median": out, "all": rec}, indent=2))
    else:
        w = max(len(k) for k in out)
        for k, v in out.items():
            print(f"{k:<{w}}  {v:.4g}" + (f"   (all: {', '.join(f'{x:.3g}' for x in rec[k])})" if k in rec else ""))


if __name__ == "__main__":
    main()
