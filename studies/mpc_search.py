"""Setting search for the MPC baselines (``mpc``, ``feedforward-adaptive+mpc``) on training lines.

Usage: python studies/mpc_search.py --variant mpc|feedforward-adaptive+mpc [--out FILE.json] [--cache DIR]

The `realistic` line config, default actuator, 1 km episodes at 250 and 300 km/h. The
model is identified (and the base fitted) on the env's draws of episode seeds 0.. (the
fit's own training lines); every setting is scored on the draws of episode seeds 500 and
501 (two other training lines, as the on-line gain search of ``feedforward-adaptive``).
Printed per setting: the mean sigma (N) of the 20 Hz contact force over the four episodes,
its change against the reference (passive for ``mpc``, ``feedforward-adaptive`` for the
other), the largest contact loss, and the share of steps with a constrained solve. The rule
(written before the search): the lowest mean sigma, provided no episode loses contact.
The second grid (``rho_delta`` in {1, 10} at ``rho`` 1 and 3, ``ar_order`` 20) was added after the
first grid's picks were seen to sit at the command limit most of the time (a chatter the
sigma alone did not show); it is scored by the same rule, and ``--delta-only`` runs it alone.
Grid: the command price ``rho`` in {0.3, 1, 3} x the disturbance model ``ar_order`` in
{0 (held constant), 20}; ``horizon`` 20 steps (100 ms, beyond the 15 ms of actuator delay and
lag and the response's main lobe), ``taps`` 60 (300 ms: the identified response has decayed
to about 1 % of its peak by then), ``filter_hz`` 20 (the scored band).
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings

import gymnasium as gym
import numpy as np

import cpvt_env  # noqa: F401
from cpvt_agents import PassiveController
from cpvt_agents.evaluate_episode import run_episode
from cpvt_agents.line_feedforward import AdaptiveLineFeedforward
from cpvt_agents.mpc import MPCController
from cpvt_train.evaluate import _episode_figures

GRID = [{"rho": rho, "ar_order": ar} for ar in (0, 20) for rho in (0.3, 1.0, 3.0)]
# a price on the command's steps, added after the first grid's picks chattered at the command limit
# (mpc alone: at the limit 60-69 % of the steps at 275 and 300 km/h on the realistic suite)
GRID_DELTA = [{"rho": rho, "ar_order": 20, "rho_delta": rd} for rho in (1.0, 3.0) for rd in (1.0, 10.0)]
SPEEDS = (250.0, 300.0)
SEEDS = (500, 501)  # episode seeds: the env draws a training line and a start from each


def _score(env, ctrl) -> dict:
    figs = [_episode_figures(run_episode(env, ctrl, s)) for s in SEEDS]  # the scorecard's own figures
    return {"std_N": [f["std_N"] for f in figs], "loss_pct": [f["loss_pct"] for f in figs],
            "limit_pct": [f["command_saturation_pct"] for f in figs]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", choices=("mpc", "feedforward-adaptive+mpc"), required=True)
    ap.add_argument("--out", default=None, help="write the results as JSON here")
    ap.add_argument("--delta-only", action="store_true", help="only the second grid (rho_delta)")
    ap.add_argument("--cache", default=None, help="a fit cache directory (the base's fit and the identification "
                    "are then done once per speed and setting; cpvt_agents.fit_cache)")
    args = ap.parse_args(argv)
    from cpvt_agents.fit_cache import fit_cache

    with fit_cache(args.cache):
        return _search(args)


def _search(args) -> int:
    with_base = args.variant != "mpc"
    results = {"variant": args.variant, "seeds": list(SEEDS), "speeds_kmh": list(SPEEDS), "rows": []}
    warnings.simplefilter("ignore")
    envs = {v: gym.make("cpvt_env/ActivePantographLine-v0", line="realistic", speed_kmh=v, span_length=True,
                        final_metrics=True) for v in SPEEDS}
    ref = {v: _score(envs[v], AdaptiveLineFeedforward().fit(envs[v], 0) if with_base else PassiveController())
           for v in SPEEDS}
    ref_sigma = float(np.mean([ref[v]["std_N"] for v in SPEEDS]))
    results["reference"] = {"name": "feedforward-adaptive" if with_base else "passive", "std_N": ref_sigma,
                            "per_speed": {str(v): ref[v] for v in SPEEDS}}
    print(f"{results['reference']['name']}: sigma {ref_sigma:.3f} N")
    print("| rho | ar_order | rho_delta | σ (N) | Δσ vs reference | max loss (%) | command at limit (%) "
          "| constrained steps (%) | VAF (%) | forecast skill (%) |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for kw in (GRID_DELTA if args.delta_only else GRID + GRID_DELTA):
        row = dict(kw, per_speed={})
        for v in SPEEDS:
            ctrl = MPCController(base=AdaptiveLineFeedforward() if with_base else None, **kw).fit(envs[v], 0)
            sc = _score(envs[v], ctrl)
            steps = len(SEEDS) * envs[v].unwrapped.episode_m / (v / 3.6 * ctrl.control_dt)
            row["per_speed"][str(v)] = dict(sc, constrained_pct=100.0 * ctrl._law.constrained_solves / steps,
                                            **ctrl.identification)
        ps = row["per_speed"].values()
        row["std_N"] = float(np.mean([s for p in ps for s in p["std_N"]]))
        row["max_loss_pct"] = float(max(s for p in ps for s in p["loss_pct"]))
        results["rows"].append(row)
        print(f"| {kw['rho']:g} | {kw['ar_order']} | {kw.get('rho_delta', 0.0):g} | {row['std_N']:.3f} "
              f"| {100 * (row['std_N'] / ref_sigma - 1):+.1f} % | {row['max_loss_pct']:.3f} "
              f"| {np.mean([v for p in ps for v in p['limit_pct']]):.1f} | {np.mean([p['constrained_pct'] for p in ps]):.0f} "
              f"| {np.mean([p['vaf_pct'] for p in ps]):.1f} | {np.mean([p['forecast_skill_pct'] for p in ps]):.1f} |",
              flush=True)
    ok = [r for r in results["rows"] if r["max_loss_pct"] == 0.0]
    best = min(ok, key=lambda r: r["std_N"]) if ok else None
    results["pick"] = None if best is None else {k: best[k] for k in ("rho", "ar_order", "rho_delta") if k in best}
    print(f"pick: {results['pick']}")
    if args.out:
        from cpvt_env.io import write_json

        write_json(args.out, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
