"""Leading against trailing pantograph on the EN 50318 catenary (CP model).

Two EN 50318 pantographs at 100, 150, 200 and 250 m at 250, 300 and 325 km/h. The
10-span reference line is too short for the longer spacings (the trailing one must
pass the two central spans while the leading one is still on the line), so the line
here has 20 spans of the same design (assumption: the reference span repeated; the
analysis section is again the two central spans). Both pantographs' statistics are
over the same section.

Usage: python studies/trailing_pantograph.py [--out runs/trailing] [--spans 20]
Writes trailing.json and prints a Markdown table (docs/validation.md carries it).
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

from cpvt_env.config import load_config
from cpvt_env.io import write_json
from cpvt_env.simulation import simulate

SPEEDS = (250.0, 300.0, 325.0)
SPACINGS = (100.0, 150.0, 200.0, 250.0)


def run(spans: int) -> list[dict]:
    cat = load_config("catenary", "en50318")
    cat = dict(cat, spans=dict(cat["spans"], number=spans))
    rows = []
    for v in SPEEDS:
        single = simulate(cat, "en50318", v).metrics
        for s in SPACINGS:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = simulate(cat, "en50318", v, pantographs=2, spacing_m=s)
            lead, trail = (p["metrics"] for p in res.info["pantographs"])
            rows.append({"speed_kmh": v, "spacing_m": s, "single_std_N": single["std_N"],
                         "leading_std_N": lead["std_N"], "trailing_std_N": trail["std_N"],
                         "trailing_over_leading": trail["std_N"] / lead["std_N"],
                         "leading_mean_N": lead["mean_N"], "trailing_mean_N": trail["mean_N"],
                         "trailing_min_N": trail["min_N"], "trailing_max_N": trail["max_N"],
                         "trailing_loss_pct": trail["loss_pct"], "leading_loss_pct": lead["loss_pct"]})
    return rows


def table(rows: list[dict]) -> str:
    out = ["| speed (km/h) | spacing (m) | σ single (N) | σ leading (N) | σ trailing (N) | trailing / leading "
           "| min trailing (N) | loss trailing (%) |", "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        out.append(f"| {r['speed_kmh']:g} | {r['spacing_m']:g} | {r['single_std_N']:.2f} | {r['leading_std_N']:.2f} "
                   f"| {r['trailing_std_N']:.2f} | {r['trailing_over_leading']:.2f} | {r['trailing_min_N']:.1f} "
                   f"| {r['trailing_loss_pct']:.2f} |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/trailing")
    ap.add_argument("--spans", type=int, default=20)
    args = ap.parse_args()
    rows = run(args.spans)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "trailing.json", {"spans": args.spans, "rows": rows})
    print(table(rows))


if __name__ == "__main__":
    main()
