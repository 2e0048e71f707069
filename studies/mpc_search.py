"""Setting search for the MPC baselines (``mpc``, ``feedforward-adaptive+mpc``) on training lines.

Usage: python studies/mpc_search.py --variant mpc|feedforward-adaptive+mpc --stage 1|2|3
       [--out FILE.json] [--cache DIR]

The `realistic` line config, default actuator, 1 km episodes. The model is identified (and
the base fitted) on the env's draws of episode seeds 0.. (the fit's own training lines);
every setting is scored on the draws of episode seeds 500 and 501 (two other training lines,
as the on-line gain search of ``feedforward-adaptive``). Printed per setting: the mean sigma
(N) of the 20 Hz contact force over the episodes, its change against the reference (passive
for ``mpc``, ``feedforward-adaptive`` for the other), the largest contact loss, the time at
the command limit, and the share of steps with a constrained solve. Fixed: ``horizon`` 20
steps (100 ms, beyond the 15 ms of actuator delay and lag and the response's main lobe),
``taps`` 60 (300 ms: the identified response has decayed to about 1 % of its peak by then),
``filter_hz`` 20 (the scored band).

Three stages, each with its rule written before it ran:
1. ``rho`` in {0.3, 1, 3} x ``ar_order`` in {0 (held constant), 20}, at 250 and 300 km/h; the
   lowest mean sigma, provided no episode loses contact.
2. ``rho_delta`` (a price on the command's steps) in {1, 10} at ``rho`` 1 and 3, ``ar_order``
   20, at 250 and 300 km/h, by stage 1's rule. Added after stage 1's picks were seen to sit at
   the command limit most of the time on the `realistic` suite (a chatter sigma did not show).
3. ``rho`` in {1, 3, 10} x ``rho_delta`` in {0, 1, 10}, ``ar_order`` 20, at 250, 275, 300 and
   325 km/h: the lowest mean sigma, provided no episode loses contact and the command is at
   its limit at most ``LIMIT_PCT`` (10 %) of the steps at every speed. Added after stage 2's
   pick chattered too (on the training lines at 250 km/h, on the test lines at 275 and
   300 km/h): the chatter is now part of the rule, and every speed of the suite is searched.
   ``mpc``'s default is this stage's pick; over the base it has none (the base alone loses
   contact on one of the episodes, and so does every candidate), and stage 1's setting stays.

The model here is identified on episode seeds 0-2, ``cpvt benchmark``'s on 1000-1002 (its
``FIT_SEED``): both training lines, but not the same ones, and the base variant's chatter at
300 km/h turns on that (``docs/control.md``). Kept as run, so that the figures can be rerun.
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

STAGES = {  # stage: (grid, speeds km/h, command-limit bound % or None)
    1: ([{"rho": rho, "ar_order": ar} for ar in (0, 20) for rho in (0.3, 1.0, 3.0)], (250.0, 300.0), None),
    2: ([{"rho": rho, "ar_order": 20, "rho_delta": rd} for rho in (1.0, 3.0) for rd in (1.0, 10.0)],
        (250.0, 300.0), None),
    3: ([{"rho": rho, "ar_order": 20, "rho_delta": rd} for rho in (1.0, 3.0, 10.0) for rd in (0.0, 1.0, 10.0)],
        (250.0, 275.0, 300.0, 325.0), 10.0),
}
LIMIT_PCT = 10.0  # %; assumption: about twice the baselines' own time at the limit (3-6 % on the realistic suite)
SEEDS = (500, 501)  # episode seeds: the env draws a training line and a start from each


def _score(env, ctrl) -> dict:
    figs = [_episode_figures(run_episode(env, ctrl, s)) for s in SEEDS]  # the scorecard's own figures
    return {"std_N": [f["std_N"] for f in figs], "loss_pct": [f["loss_pct"] for f in figs],
            "limit_pct": [f["command_saturation_pct"] for f in figs]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", choices=("mpc", "feedforward-adaptive+mpc"), required=True)
    ap.add_argument("--out", default=None, help="write the results as JSON here")
    ap.add_argument("--stage", type=int, choices=sorted(STAGES), required=True, help="the search stage (see above)")
    ap.add_argument("--cache", default=None, help="a fit cache directory (the base's fit and the identification "
                    "are then done once per speed and setting; cpvt_agents.fit_cache)")
    args = ap.parse_args(argv)
    from cpvt_agents.fit_cache import fit_cache

    with fit_cache(args.cache):
        return _search(args)


def _search(args) -> int:
    with_base = args.variant != "mpc"
    grid, speeds, limit_bound = STAGES[args.stage]
    results = {"variant": args.variant, "stage": args.stage, "seeds": list(SEEDS), "speeds_kmh": list(speeds),
               "limit_bound_pct": limit_bound, "rows": []}
    warnings.simplefilter("ignore")
    envs = {v: gym.make("cpvt_env/ActivePantographLine-v0", line="realistic", speed_kmh=v, span_length=True,
                        final_metrics=True) for v in speeds}
    ref = {v: _score(envs[v], AdaptiveLineFeedforward().fit(envs[v], 0) if with_base else PassiveController())
           for v in speeds}
    ref_sigma = float(np.mean([ref[v]["std_N"] for v in speeds]))
    results["reference"] = {"name": "feedforward-adaptive" if with_base else "passive", "std_N": ref_sigma,
                            "per_speed": {str(v): ref[v] for v in speeds}}
    print(f"{results['reference']['name']}: sigma {ref_sigma:.3f} N")
    print("| rho | ar_order | rho_delta | σ (N) | Δσ vs reference | max loss (%) | at limit, worst speed (%) "
          "| constrained steps (%) | VAF (%) | forecast skill (%) |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for kw in grid:
        row = dict(kw, per_speed={})
        for v in speeds:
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
              f"| {max(np.mean(p['limit_pct']) for p in ps):.1f} | {np.mean([p['constrained_pct'] for p in ps]):.0f} "
              f"| {np.mean([p['vaf_pct'] for p in ps]):.1f} | {np.mean([p['forecast_skill_pct'] for p in ps]):.1f} |",
              flush=True)
    def allowed(r):
        limits = [np.mean(p["limit_pct"]) for p in r["per_speed"].values()]
        return r["max_loss_pct"] == 0.0 and (limit_bound is None or max(limits) <= limit_bound)

    ok = [r for r in results["rows"] if allowed(r)]
    best = min(ok, key=lambda r: r["std_N"]) if ok else None
    results["pick"] = None if best is None else {k: best[k] for k in ("rho", "ar_order", "rho_delta") if k in best}
    print(f"pick: {results['pick']}")
    if args.out:
        from cpvt_env.io import write_json

        write_json(args.out, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
