"""EN 50318 acceptance check: run the reference case at each speed and compare
every metric with its range from ``configs/validation/en50318_2002.yaml``."""

from __future__ import annotations

import json
from pathlib import Path

from .analysis import METRIC_KEYS
from .config import load_config
from .errors import InputError
from .simulation import Result, resolve_configs, simulate


def _inside(value: float, rng: list[float]) -> bool:
    return rng[0] <= value <= rng[1]


def validate_en50318(speeds: list[float] | None = None, dt: float | None = None, element_length: float | None = None,
                     simulation: str = "default", progress: bool = False) -> tuple[dict, dict[float, Result]]:
    """Run the EN 50318:2002 reference case; returns (report dict, results by speed).

    The report has the public JSON shape of ``cpvt validate en50318``.
    """
    ranges = load_config("validation", "en50318_2002")
    by_speed = {float(c["speed_kmh"]): c for c in ranges["cases"]}
    speeds = sorted(by_speed) if speeds is None else [float(s) for s in speeds]
    for s in speeds:
        if s not in by_speed:
            raise InputError(
                f"--speeds: EN 50318:2002 defines ranges at {', '.join(f'{v:g}' for v in sorted(by_speed))} km/h, not {s:g}"
            )
    cat, pan, sim = resolve_configs(ranges["catenary"], ranges["pantograph"], simulation, dt, element_length)
    cases, results = [], {}
    for s in speeds:
        res = simulate(cat, pan, s, simulation=sim, progress=progress)
        results[s] = res
        ref = by_speed[s]
        metrics = {}
        for key in METRIC_KEYS:
            val = res.metrics[key]
            metrics[key] = {"value": val, "range": ref[key], "pass": _inside(val, ref[key])}
        cases.append({
            "speed_kmh": s,
            "pass": all(m["pass"] for m in metrics.values()),
            "simulated_s": res.simulated_s,
            "wall_s": res.wall_s,
            "metrics": metrics,
            "indicators": res.indicators,
            "panto_disp_range_mm": res.metrics["panto_disp_range_mm"],
            "iterations_per_step": res.info["iterations_per_step"],
        })
    report = {
        "standard": ranges["standard"],
        "pass": all(c["pass"] for c in cases),
        "cases": cases,
        "settings": {"dt_s": sim["time_step_s"], "element_length_m": sim["element_length_m"],
                     "spectral_radius": sim["spectral_radius"], "filter": sim["filter"],
                     "catenary": cat["_source"], "pantograph": pan["_source"], "ranges": ranges["_source"]},
    }
    return report, results


def write_report(report: dict, results: dict[float, Result], out_dir: str | Path) -> list[Path]:
    """Write ``en50318.json``, ``en50318.csv`` and the two PNG figures to ``out_dir``."""
    from .io import write_json, write_text
    from .plotting import plot_contact_force, plot_support_uplift

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "en50318.json", out / "en50318.csv"]
    write_json(paths[0], report)
    lines = ["speed_kmh,metric,range_lo,range_hi,value,pass"]
    for c in report["cases"]:
        for k, m in c["metrics"].items():
            lines.append(f"{c['speed_kmh']:g},{k},{m['range'][0]:g},{m['range'][1]:g},{m['value']:.6g},{m['pass']}")
    write_text(paths[1], "\n".join(lines) + "\n")
    paths.append(plot_contact_force(results, out / "en50318_contact_force.png"))
    paths.append(plot_support_uplift(results, out / "en50318_uplift.png"))
    return paths


def format_table(report: dict) -> str:
    """Terminal table: metric, range, value, pass, for each speed."""
    rows = []
    for c in report["cases"]:
        rows.append(f"{report['standard']} at {c['speed_kmh']:g} km/h  "
                    f"(simulated {c['simulated_s']:.2f} s in {c['wall_s']:.2f} s)")
        rows.append(f"  {'metric':<14} {'range':>16} {'value':>10}  pass")
        for k, m in c["metrics"].items():
            rng = f"{m['range'][0]:g} .. {m['range'][1]:g}"
            rows.append(f"  {k:<14} {rng:>16} {m['value']:>10.2f}  {'yes' if m['pass'] else 'NO'}")
        ind = c["indicators"]
        rows.append(f"  EN 50367-style: sigma/Fm = {ind['sigma_over_mean']:.3f} (limit 0.3), "
                    f"Fm - 3 sigma > 0: {'yes' if ind['stat_min_positive'] else 'no'}")
        rows.append("")
    rows.append("overall: " + ("PASS" if report["pass"] else "FAIL (see the metrics marked NO)"))
    return "\n".join(rows)
