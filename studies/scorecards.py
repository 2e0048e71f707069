"""Every controller on every suite: the scorecards of ``cpvt benchmark``, side by side.

Usage: python studies/scorecards.py [--controllers C1,C2,..] [--suites S1,S2,..] [--jobs N]
       [--cache DIR] [--out DIR] [--overwrite]

For each suite and controller it runs the benchmark (test seeds, as ``cpvt benchmark --controller
C --suite S``) and writes that scorecard to ``OUT/C__S/`` (``scorecard.json``, ``.csv``,
``report.md`` and its plots). A controller that cannot run some of a suite's cases (one for the
line env only, on a suite that also has catenary-env cases) runs the others, as
``cpvt benchmark --cases`` would; the skipped cases and why are in ``OUT/scorecards.json``,
and its suite mean is marked as a selection. Then ``OUT/scorecards.md`` holds one table per
suite (:func:`cpvt_train.compare.comparison_markdown`) and ``OUT/scorecards.json`` the same
figures.

The passive runs and the fits are read from and stored in the benchmark's cache (``--cache``,
default ``$XDG_CACHE_HOME/cpvt_env``), so a second run of the study repeats no fit. The tables of
docs/control.md, "Every controller on every suite", are this study's defaults.
"""

from __future__ import annotations

import argparse
import re
import time
from pathlib import Path

from cpvt_env.errors import InputError
from cpvt_env.io import write_json, write_text
from cpvt_train.benchmark import benchmark, default_cache, load_suite, runnable_cases, write_card
from cpvt_train.compare import comparison, comparison_markdown

CONTROLLERS = ("passive", "pid", "feedforward", "feedforward-adaptive", "mpc", "feedforward-adaptive+mpc",
               "pretrained", "pretrained-line")
SUITES = ("ideal", "realistic", "robustness", "trailing")


def _names(text: str, what: str) -> list[str]:
    names = [n.strip() for n in text.split(",")]
    if not all(names) or len(set(names)) != len(names):
        raise InputError(f"{what} must be distinct comma-separated names, got {text!r}")
    return names


def _folder(controller: str, suite: str) -> str:
    """A folder name for a (controller, suite) card: the controller may be a path."""
    return re.sub(r"[^A-Za-z0-9+._-]", "_", controller) + "__" + suite


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default=",".join(CONTROLLERS))
    ap.add_argument("--suites", default=",".join(SUITES))
    ap.add_argument("--jobs", type=int, default=1, help="worker processes for each benchmark's rows")
    ap.add_argument("--cache", default=None, help="the benchmark's cache directory (default: its own)")
    ap.add_argument("--out", default="runs/scorecards")
    ap.add_argument("--overwrite", action="store_true", help="replace the tables of an earlier run in --out")
    args = ap.parse_args(argv)
    out = Path(args.out)
    try:  # a bad option: one line and exit 2, as the cpvt commands
        controllers = _names(args.controllers, "--controllers")
        suites = {s: load_suite(s) for s in _names(args.suites, "--suites")}
        if args.jobs < 1:
            raise InputError(f"--jobs must be at least 1, got {args.jobs}")
        if out.exists() and any(out.iterdir()) and not args.overwrite:
            raise InputError(f"--out {out} holds the results of an earlier run; pass --overwrite to replace them")
        plan = [(s, c, *runnable_cases(c, suite)) for s, suite in suites.items() for c in controllers]
        for c in controllers:  # a bad name, or a model file missing, fails on every case: here, before any episode
            if all(not ok for _, cc, ok, _ in plan if cc == c):
                reasons = [r for _, cc, _, skipped in plan if cc == c for r in skipped.values()]
                raise InputError(f"--controllers: {c} runs on no case of these suites: {reasons[0]}")
    except (InputError, ValueError, OSError) as exc:
        ap.error(str(exc).splitlines()[0])
    cache = args.cache or default_cache()
    cards, record = [], {}
    for i, (s, c, ok, skipped) in enumerate(plan, 1):
        name = suites[s]["name"]  # a suite given as a path: its own name
        entry = record.setdefault(name, {})[c] = {"skipped": skipped}
        if not ok:
            print(f"[{i}/{len(plan)}] {c} on {name}: no case it can run (skipped)", flush=True)
            continue
        t0 = time.perf_counter()
        card, traces = benchmark(c, s, jobs=args.jobs, cache_dir=cache,
                                 cases=ok if len(ok) < len(suites[s]["cases"]) else None)
        write_card(card, traces, out / _folder(c, name))
        cards.append(card)
        entry.update(folder=_folder(c, name), summary=card["summary"], cases_selected=card["cases_selected"])
        red = card["summary"]["std_reduction_pct"]
        print(f"[{i}/{len(plan)}] {c} on {name}: {red['mean']:.1f} % (worst row {red['min']:.1f} %), "
              f"{time.perf_counter() - t0:.0f} s", flush=True)
    table = comparison_markdown(cards) if cards else "no scorecards\n"
    write_text(out / "scorecards.md", table)
    write_json(out / "scorecards.json", {"controllers": controllers, "suites": [v["name"] for v in suites.values()],
                                         "runs": record,
                                         "comparison": comparison(cards)})
    print(table + f"\nwrote {out / 'scorecards.md'}, {out / 'scorecards.json'}")


if __name__ == "__main__":
    main()
