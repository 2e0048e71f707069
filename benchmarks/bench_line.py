"""Line runs (tension sections streamed): the whole user path, builds included.

Usage: python benchmarks/bench_line.py [--line re330_nominal] [--speed 300] [--seed 1]
                                       [--lengths 3,6,12] [--repeats 3] [--json]

Times ``simulate_line(...)`` (exact mode: whole sections; generation, every section's
build and the run, as ``cpvt simulate --line`` does) for each length and prints length,
sections, simulated s, wall s, build s, real-time factor (simulated s / wall s) and
n_dof_max (the most DOFs stacked at once). In the same run it measures the per-DOF step
cost of single catenaries: ``Simulation(system, speed).advance(4000)``, best of
``--repeats``, divided by 4000 * ``system.structure.n_dof`` (ns per DOF-step), for
en50318 (band 5), re330_like_unstitched and re330_like (stitched, kernel band 7).
One warm-up run loads the compiled code first. The kernel is single-threaded.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from cpvt_env.line_sim import simulate_line  # noqa: E402
from cpvt_env.simulation import Simulation, get_system, resolve_configs  # noqa: E402

STEP_CATENARIES = ("en50318", "re330_like_unstitched", "re330_like")
STEP_N = 4000


def step_cost(cat: str, speed: float, repeats: int) -> dict:
    system = get_system(*resolve_configs(cat, "en50318", "default"))
    Simulation(system, speed).advance(200)  # warm-up (compiled code, this band width)
    walls = []
    for _ in range(repeats):
        s = Simulation(system, speed)
        t0 = time.perf_counter()
        s.advance(STEP_N)
        walls.append(time.perf_counter() - t0)
    n = system.structure.n_dof
    return {"catenary": cat, "n_dof": n, "bandwidth": system.bandwidth,
            "us_per_step": min(walls) / STEP_N * 1e6, "ns_per_dof_step": min(walls) / (STEP_N * n) * 1e9}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--line", default="re330_nominal")
    ap.add_argument("--speed", type=float, default=300.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--lengths", default="3,6,12", help="km, comma-separated")
    ap.add_argument("--repeats", type=int, default=3, help="best of, for the step cost")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    lengths = [float(v) for v in args.lengths.split(",")]

    simulate_line(args.line, speed_kmh=args.speed, seed=args.seed, length_m=1000.0 * min(lengths))  # warm-up
    rows = []
    for km in lengths:
        res, ln = simulate_line(args.line, speed_kmh=args.speed, seed=args.seed, length_m=1000.0 * km)
        rows.append({"length_km": km, "sections": len(res.sections), "simulated_s": res.simulated_s,
                     "wall_s": res.wall_s, "build_s": res.build_s, "real_time_factor": res.simulated_s / res.wall_s,
                     "wall_s_per_simulated_s": res.wall_s / res.simulated_s, "n_dof_max": res.info["n_dof_max"]})
    steps = [step_cost(c, args.speed, args.repeats) for c in STEP_CATENARIES]
    out = {"line": args.line, "speed_kmh": args.speed, "seed": args.seed, "runs": rows, "step_cost": steps}
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"{args.line}, seed {args.seed}, {args.speed:g} km/h, exact mode, builds included")
    print("| length km | sections | simulated s | wall s | build s | real-time factor | wall s / simulated s | n_dof_max |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['length_km']:g} | {r['sections']} | {r['simulated_s']:.1f} | {r['wall_s']:.1f} | {r['build_s']:.1f} "
              f"| {r['real_time_factor']:.2f} | {r['wall_s_per_simulated_s']:.3f} | {r['n_dof_max']} |")
    print()
    print(f"per-DOF step cost, advance({STEP_N}), best of {args.repeats}")
    print("| catenary | n_dof | half bandwidth | µs / step | ns / DOF-step |")
    print("|---|---:|---:|---:|---:|")
    for s in steps:
        print(f"| {s['catenary']} | {s['n_dof']} | {s['bandwidth']} | {s['us_per_step']:.1f} | {s['ns_per_dof_step']:.2f} |")


if __name__ == "__main__":
    main()
