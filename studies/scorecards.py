"""Every controller on every suite: the scorecards of ``cpvt benchmark``, side by side.

Usage: python studies/scorecards.py [--controllers C1,C2,..] [--suites S1,S2,..] [--jobs N]
       [--cache DIR] [--out DIR] [--overwrite] [--trust-pickle]

For each suite and controller it runs the benchmark (test seeds, as ``cpvt benchmark --controller
C --suite S``) and writes that scorecard to ``OUT/C__S/`` (``scorecard.json``, ``.csv``,
``report.md`` and its plots). A controller that cannot run some of a suite's cases (one for the
line env only, on a suite that also has catenary-env cases) runs the others, as
``cpvt benchmark --cases`` would; the skipped cases and why are in ``OUT/scorecards.json``,
and its suite mean is marked as a selection. On a suite with no case it can run it is skipped
(``ideal`` for those controllers). Every option is checked before any episode, as ``cpvt
benchmark`` checks it, with one-line errors and exit 2: a controller that builds for no env (an
unknown name, a missing model), a case whose options or speeds the env refuses, a ``--out`` that
holds another run's results (without ``--overwrite``). Then ``OUT/scorecards.md`` holds one table per
suite (:func:`cpvt_train.compare.comparison_markdown`) and ``OUT/scorecards.json`` the same
figures.

The passive runs and the fits are read from and stored in the benchmark's cache (``--cache``,
default ``$XDG_CACHE_HOME/cpvt_env``), so a second run of the study repeats no fit. The tables of
docs/control.md, "Every controller on every suite", are this study's defaults.
"""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path

from cpvt_env.cli import _int_in, _Parser
from cpvt_env.errors import CpvtError, InputError, first_line
from cpvt_env.io import check_writable_dir, prepare_out_dir, write_json, write_text
from cpvt_train.benchmark import (benchmark, builds_on_some_env, default_cache, load_suite, parse_names,
                                  runnable_cases, select_cases, write_card)
from cpvt_train.cli import check_benchmark_cases
from cpvt_train.compare import comparison, comparison_markdown

CONTROLLERS = ("passive", "pid", "feedforward", "feedforward-adaptive", "mpc", "feedforward-adaptive+mpc",
               "pretrained", "pretrained-line")
SUITES = ("ideal", "realistic", "robustness", "trailing")


def _folder(controller: str, suite: str) -> str:
    """A folder name for a (controller, suite) card: the controller may be a path."""
    return re.sub(r"[^A-Za-z0-9+._-]", "_", controller) + "__" + suite


def plan_runs(controllers: list[str], suites: dict, trust_pickle: bool) -> list[tuple]:
    """(suite spec, controller, cases it runs, {skipped case: reason}) for every pair, every case to
    run checked as ``cpvt benchmark`` checks it. One-line :class:`InputError` for a controller that
    builds for no env at all (an unknown name, a missing model), for two suites of one name, and
    for two controllers whose cards would share a folder."""
    names = [s["name"] for s in suites.values()]
    if len(set(names)) != len(names):
        raise InputError(f"--suites: two suites of one name ({', '.join(names)})")
    folders = [_folder(c, "") for c in controllers]
    if len(set(folders)) != len(folders):
        raise InputError(f"--controllers: two controllers would write to one folder ({', '.join(folders)})")
    plan = []
    for c in controllers:
        if not builds_on_some_env(c, trust_pickle):
            _, why = runnable_cases(c, next(iter(suites.values())), trust_pickle)
            raise InputError(f"--controllers: {next(iter(why.values()))}")
        for spec, suite in suites.items():
            ok, skipped = runnable_cases(c, suite, trust_pickle)
            if ok:
                check_benchmark_cases(c, suite, select_cases(suite, ok), trust_pickle, spec)
            plan.append((spec, c, ok, skipped))
    return plan


def main(argv=None) -> int:
    ap = _Parser(prog="scorecards.py", description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default=",".join(CONTROLLERS),
                    help="comma-separated controller names or model paths, as cpvt benchmark --controller")
    ap.add_argument("--suites", default=",".join(SUITES), help="comma-separated suite names or paths")
    ap.add_argument("--jobs", type=_int_in("--jobs", 1, 1024), default=1, help="worker processes for each benchmark's rows")
    ap.add_argument("--cache", default=None, help="the benchmark's cache directory (default: its own)")
    ap.add_argument("--out", default="runs/scorecards", help="output directory (empty, or with --overwrite)")
    ap.add_argument("--overwrite", action="store_true", help="replace the results of an earlier run in --out")
    ap.add_argument("--trust-pickle", action="store_true",
                    help="allow loading an SB3 .zip / vecnormalize.pkl without the safe form (pickles can run code)")
    try:
        return _run(ap.parse_args(argv))
    except CpvtError as exc:  # a bad option, or a failure below: one line and exit 2, as the cpvt commands
        print(f"error: {first_line(exc)}", file=sys.stderr)
        return 2


def _run(args) -> int:
    controllers = parse_names(args.controllers, "--controllers")
    suites = {spec: load_suite(spec) for spec in parse_names(args.suites, "--suites")}
    cache = str(check_writable_dir(args.cache, "--cache")) if args.cache is not None else default_cache()
    plan = plan_runs(controllers, suites, args.trust_pickle)
    out = Path(args.out)
    lock = prepare_out_dir(out, "scorecards", overwrite=args.overwrite)
    try:
        cards, record = [], {}
        for i, (spec, c, ok, skipped) in enumerate(plan, 1):
            name = suites[spec]["name"]  # a suite given as a path: its own name
            entry = record.setdefault(name, {})[c] = {"skipped": skipped, "folder": None, "summary": None,
                                                      "cases_selected": None}
            if not ok:
                print(f"[{i}/{len(plan)}] {c} on {name}: no case it can run (skipped)", flush=True)
                continue
            t0 = time.perf_counter()
            card, traces = benchmark(c, spec, trust_pickle=args.trust_pickle, jobs=args.jobs, cache_dir=cache,
                                     cases=ok)
            write_card(card, traces, out / _folder(c, name))
            cards.append(card)
            entry.update(folder=_folder(c, name), summary=card["summary"], cases_selected=card["cases_selected"])
            red = card["summary"]["std_reduction_pct"]
            print(f"[{i}/{len(plan)}] {c} on {name}: {red['mean']:.1f} % (worst row {red['min']:.1f} %), "
                  f"{time.perf_counter() - t0:.0f} s", flush=True)
        table = comparison_markdown(cards) if cards else "no scorecards\n"
        write_text(out / "scorecards.md", table)
        write_json(out / "scorecards.json", {"controllers": controllers,
                                             "suites": [v["name"] for v in suites.values()],
                                             "runs": record, "comparison": comparison(cards)})
        lock.commit()
    finally:
        lock.release()
    print(table + f"\nwrote {out / 'scorecards.md'}, {out / 'scorecards.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
