"""Which base a line residual policy does best over: a probe on validation lines.

Usage: python studies/residual_base.py [--model pretrained-line-v2] [--speeds 250,275,300,325]
       [--seeds 700000-700004] [--line realistic] [--residual-gains G1,G2,..] [--controllers C1,C2,..]
       [--out residual_base.json]

The policy's weights stay as shipped; only the base under it changes: its schedule (as shipped,
linear in speed between the grid's tables), the line-indexed table fitted at the row's speed on
training lines (fit seed 1000, as the ``feedforward`` baseline), the same learning on-line
(``online_gain`` 0.1, as ``feedforward-adaptive``), and the schedule's tables learning on-line
(``SB3Controller(online_gain=0.1)``); the fitted bases are ``SB3Controller(base="fitted")``.
Each base alone is scored too. The cases are the ``realistic`` suite's (1 km after a 200 m
run-in, default actuator) on the ``--line`` config (default ``realistic``; ``re330_regular``
for the regular line of docs/control.md). The line seeds must be of
the training range (default 700000-700004, lines no scorecard uses), so that a choice made
here is not made on test lines. Prints a Markdown table (σ reduction against passive per speed,
mean over the lines, worst row, mean shift) and writes the per-line figures as JSON.

``--residual-gains``: instead, the policy over the fitted base learning on-line (the
Re330-like expert of ``pretrained-line``) with its correction multiplied by each gain
(``SB3Controller(residual_gain=g)``), and that base alone (gain 0).

``--controllers``: instead, each named controller as ``cpvt benchmark --controller`` runs it
(a registry name, a model path, or a folder with a ``scheduled.json``), fitted with the same
fit seed, on an env with its own observation options (the passive runs on ``--model``'s, which
only shape the observation): candidates for a shipped controller.

In every mode the fits are read from and stored in the commands' default cache
(``$XDG_CACHE_HOME/cpvt_env/fits``).
"""

from __future__ import annotations

import argparse
import warnings

import gymnasium as gym
import numpy as np

import cpvt_env  # noqa: F401
from cpvt_agents import PassiveController, make_controller
from cpvt_agents.base import Controller
from cpvt_agents.evaluate_episode import run_episode
from cpvt_agents.fit_cache import fit_cache_in
from cpvt_agents.sb3 import SB3Controller
from cpvt_env.errors import InputError
from cpvt_env.io import write_json
from cpvt_env.line import load_line
from cpvt_train.benchmark import check_training_seed, controller_options, default_cache
from cpvt_train.evaluate import FIT_SEED

LINE = "cpvt_env/ActivePantographLine-v0"
CASE = dict(line="realistic", line_length_m=3000.0, episode_m=1000.0, run_in_m=200.0)  # the realistic suite's


class Alone(Controller):
    """A base commanding alone (its reset per episode)."""

    def __init__(self, base):
        self.base = base

    def reset(self):
        self.base.reset()

    def predict(self, obs):
        return self.base.predict(obs)


def case_of(line: str) -> dict:
    """The realistic suite's case on the line config ``line``."""
    return dict(CASE, line=line)


def controllers(model_name: str, env) -> dict:
    model = make_controller(model_name, env_id=LINE).fit(env, seed=FIT_SEED)
    over_table = SB3Controller(model.path, base="fitted").fit(env, seed=FIT_SEED)
    over_adaptive = SB3Controller(model.path, base="fitted", online_gain=0.1).fit(env, seed=FIT_SEED)
    adaptive_schedule = SB3Controller(model.path, online_gain=0.1).fit(env, seed=FIT_SEED)
    return {  # the bases alone are the fitted bases' own tables (one fit each; every episode resets them)
        "the schedule alone": Alone(model.schedule),
        "the table at speed alone (feedforward)": Alone(over_table.schedule._ff),
        "adaptive alone (feedforward-adaptive)": Alone(over_adaptive.schedule._ff),
        f"{model_name} over the schedule (shipped)": model,
        f"{model_name} over the table at speed": over_table,
        f"{model_name} over adaptive": over_adaptive,
        f"{model_name} over the schedule, adaptive": adaptive_schedule,
    }


def gain_controllers(model_name: str, env, gains) -> dict:
    """The policy over the fitted base learning on-line at each residual gain, and that base alone."""
    out = {}
    for g in gains:
        ctrl = SB3Controller(make_controller(model_name, env_id=LINE).path, base="fitted", online_gain=0.1,
                             residual_gain=g).fit(env, seed=FIT_SEED)
        out.setdefault("adaptive alone (feedforward-adaptive)", Alone(ctrl.schedule._ff))
        out[f"{model_name} over adaptive, residual_gain {g:g}"] = ctrl
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="pretrained-line-v2")
    ap.add_argument("--speeds", default="250,275,300,325")
    ap.add_argument("--seeds", default="700000-700004")
    ap.add_argument("--line", default="realistic", help="the line config of the case (configs/line/NAME.yaml)")
    ap.add_argument("--residual-gains", default=None, metavar="G1,G2,..",
                    help="score the policy over the adaptive fitted base at these residual gains instead")
    ap.add_argument("--controllers", default=None, metavar="C1,C2,..",
                    help="score these controllers (names, model paths, scheduled.json folders) instead")
    ap.add_argument("--out", default="residual_base.json")
    args = ap.parse_args()
    if args.controllers is not None and args.residual_gains is not None:
        ap.error("--controllers and --residual-gains: give one of them")
    speeds = [float(s) for s in args.speeds.split(",")]
    a, _, b = args.seeds.partition("-")
    seeds = list(range(int(a), int(b or a) + 1))
    try:  # a bad option: one line and exit 2, as the cpvt commands
        for s in seeds:
            check_training_seed(s, "--seeds")
        load_line(args.line)
        gains = None
        if args.residual_gains is not None:
            from cpvt_agents.sb3 import check_residual_gain

            try:
                values = [float(g) for g in args.residual_gains.split(",")]
            except ValueError:
                raise InputError(f"--residual-gains must be comma-separated numbers, got {args.residual_gains!r}") \
                    from None
            gains = [check_residual_gain(v, "--residual-gains") for v in values]
        named = None
        if args.controllers is not None:
            named = [c.strip() for c in args.controllers.split(",")]
            if not all(named) or len(set(named)) != len(named):
                raise InputError(f"--controllers must be distinct comma-separated names, got {args.controllers!r}")
            for c in named:  # a bad name fails here, before any episode (a scheduled one: its expert here)
                make_controller(c, env_id=LINE, env_kwargs=dict(case_of(args.line), speed_kmh=speeds[0]))
        elif getattr(make_controller(args.model, env_id=LINE), "online_gain", None) is not None:
            raise InputError(f"--model {args.model}: trained over a base learning on-line, so its bases below would "
                             "all learn on-line: score it with --controllers")
    except (InputError, ValueError, OSError) as exc:
        ap.error(str(exc).splitlines()[0])
    case = case_of(args.line)
    warnings.simplefilter("ignore")
    res: dict = {}
    for speed in speeds:
        probe = make_controller(args.model, env_id=LINE)
        env = gym.make(LINE, **dict(controller_options(probe, LINE), **case, speed_kmh=speed))
        reset = lambda s: {"line_seed": s, "speed_kmh": speed}  # noqa: E731
        pas = [run_episode(env, PassiveController(), s, reset(s))["metrics"] for s in seeds]
        envs = {}
        with fit_cache_in(default_cache()):
            if named:
                ctrls = {}
                for c in named:
                    ctrl = make_controller(c, env_id=LINE, env_kwargs=dict(case, speed_kmh=speed))
                    kw = dict(controller_options(ctrl, LINE), **case, speed_kmh=speed)
                    envs[c] = gym.make(LINE, **kw)
                    ctrls[c] = ctrl.fit(envs[c], seed=FIT_SEED)
            else:
                ctrls = gain_controllers(args.model, env, gains) if gains else controllers(args.model, env)
        for name, ctrl in ctrls.items():
            on = envs.get(name, env)
            ms = [run_episode(on, ctrl, s, reset(s))["metrics"] for s in seeds]
            res.setdefault(name, {})[speed] = {
                "std_reduction_pct": [100 * (p["std_N"] - m["std_N"]) / p["std_N"] for p, m in zip(pas, ms)],
                "mean_shift_N": [m["mean_N"] - p["mean_N"] for p, m in zip(pas, ms)],
                "loss_pct": [m["loss_pct"] for m in ms], "min_N": [m["min_N"] for m in ms]}
        for e in (env, *envs.values()):
            e.close()
    write_json(args.out, {"model": args.model if not named else None, "line": args.line, "seeds": seeds, "speeds_kmh": speeds,
                          "controllers": res})
    print("| controller | " + " | ".join(f"{s:g}" for s in speeds) + " | mean (worst row) | mean shift N per speed |")
    print("|---|" + "---:|" * len(speeds) + "---|---|")
    for name, rows in res.items():
        red = [float(np.mean(rows[s]["std_reduction_pct"])) for s in speeds]
        worst = min(min(rows[s]["std_reduction_pct"]) for s in speeds)
        shift = ", ".join(f"{np.mean(rows[s]['mean_shift_N']):+.2f}" for s in speeds)
        print(f"| {name} | " + " | ".join(f"{r:.1f}" for r in red) + f" | {np.mean(red):.1f} ({worst:.1f}) | {shift} |")


if __name__ == "__main__":
    main()
