"""``cpvt train --seeds 0-4``: one training run per seed (``OUT/seed_N``), as local processes or
Ray tasks (``cpvt_env.parallel.run_tasks``), then a summary table of each run's last
evaluation (``OUT/sweep.json``)."""

from __future__ import annotations

import csv
from pathlib import Path

from cpvt_env.io import write_json

from .config import load_train_config

COLS = ("eval/sigma_N", "eval/passive_sigma_N", "eval/sigma_reduction_pct", "eval/mean_shift_N",
        "eval/actuator_rms_N", "eval/mean_reward")


def _one(config: str, timesteps, seed: int, out: str, overwrite: bool, cache_dir: str | None = None) -> str:
    from .train import train

    return str(train(config, timesteps, seed, out, None, progress=False, overwrite=overwrite, cache_dir=cache_dir))


def last_eval(run_dir: Path) -> dict:
    """The last row of ``logs/progress.csv`` that has evaluation figures."""
    path = Path(run_dir) / "logs" / "progress.csv"
    if not path.is_file():
        return {}
    with path.open(newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r.get("eval/sigma_N")]
    return {k: float(rows[-1][k]) for k in COLS if rows and rows[-1].get(k)} if rows else {}


def sweep(config: str, seeds, timesteps, out: str, overwrite: bool, jobs: int, backend: str,
          ray_address: str | None, cache_dir: str | None = None) -> str:
    from cpvt_env.parallel import run_tasks

    load_train_config(config)  # a bad config fails once, here, not in every worker
    out = Path(out)
    tasks = [(config, timesteps, s, str(out / f"seed_{s}"), overwrite, cache_dir) for s in seeds]
    run_tasks(_one, tasks, jobs, backend, ray_address)
    rows = [{"seed": s, "run_dir": str(out / f"seed_{s}"), **last_eval(out / f"seed_{s}")} for s in seeds]
    write_json(out / "sweep.json", {"config": config, "rows": rows})
    head = f"{'seed':>5} " + " ".join(f"{c.split('/')[1]:>20}" for c in COLS)
    lines = [head] + [f"{r['seed']:>5} " + " ".join(f"{r.get(c, float('nan')):>20.2f}" for c in COLS) for r in rows]
    return "\n".join(lines) + f"\nwrote {out / 'sweep.json'}"
