"""``cpvt reproduce table7|table8|table9|table10``: the seed paper's Tables 7-10
(``configs/reference/seed_tables.yaml``) beside ours.

Our runs: Table 7, CP with the ``re250_like`` catenary and a DSA-380 pantograph;
Table 8, the same on the coupled CPVT model over a class-6 track (FRA, seed 0),
as % differences to our Table 7; Table 9, CPVT on a perfect track with a short
bridge centred on the analysis section, as % differences to CP; Table 10, the
same with the long viaduct ``viaduct_8x20m``. "range" is max - min of the
filtered contact force. Table 8 averages five irregularity realisations (seeds
0-4) and gives their spread, since one realisation moves some figures by a few %.
``catenary`` (``cpvt reproduce --catenary NAME``) replaces ``re250_like`` in every run,
e.g. ``re250_stitched_like`` (docs/validation.md, "Table 7 with a stitched Re250-like
catenary").
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import yaml

from .config import config_root
from .cpvt import simulate_cpvt
from .errors import InputError
from .simulation import simulate

TABLES = ("table7", "table8", "table9", "table10")


def paper_tables() -> dict:
    with open(config_root() / "reference" / "seed_tables.yaml", encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def _stats(m: dict) -> dict:
    out = {k: m[k] for k in ("mean_N", "std_N", "max_N", "min_N", "panto_disp_range_mm")}
    out["range_N"] = m["max_N"] - m["min_N"]
    return out


def _pct(new: float, ref: float) -> float:
    return 100.0 * (new - ref) / ref if ref != 0 else float("nan")


def reproduce(table: str, speeds=None, catenary="re250_like", pantograph="dsa380_seed", vehicle="ave_s103",
              track="seed_table4", seeds=(0, 1, 2, 3, 4), progress: bool = False) -> dict:
    """Rows ``{speed_kmh, metric, paper, ours, ...}`` for one table (see the module doc)."""
    if table not in TABLES:
        raise InputError(f"unknown table {table!r} (available: {', '.join(TABLES)})")
    ref = paper_tables()
    all_speeds = ref["speeds_kmh"]
    speeds = all_speeds if speeds is None else [int(s) for s in speeds]
    for s in speeds:
        if s not in all_speeds:
            raise InputError(f"--speeds: the paper's tables have {', '.join(map(str, all_speeds))} km/h, not {s}")
    rows = []
    kw = dict(catenary=catenary, pantograph=pantograph)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 300 and 325 km/h exceed 70 % of the re250_like wave speed: known
        for s in speeds:
            i = all_speeds.index(s)
            cp = _stats(simulate(speed_kmh=s, progress=progress, **kw).metrics)
            if table == "table7":
                for k, vals in ref["table7"].items():
                    rows.append({"speed_kmh": s, "metric": k, "paper": vals[i], "ours": cp[k],
                                 "diff_pct": _pct(cp[k], vals[i])})
            elif table == "table8":  # mean over the irregularity realisations, with their spread
                runs = [_stats(simulate_cpvt(speed_kmh=s, vehicle=vehicle, track=track, track_class=6, seed=sd,
                                             progress=progress, **kw).metrics) for sd in seeds]
                for k in ref["table8"]["values"]:
                    vals = [r[k] for r in runs]
                    diffs = [_pct(v, cp[k]) for v in vals]
                    rows.append({"speed_kmh": s, "metric": k, "paper": ref["table8"]["values"][k][i],
                                 "ours": sum(vals) / len(vals), "paper_diff_pct": ref["table8"]["diff_pct"][k][i],
                                 "ours_diff_pct": sum(diffs) / len(diffs), "ours_diff_pct_min": min(diffs),
                                 "ours_diff_pct_max": max(diffs), "ours_cp": cp[k]})
            elif table == "table9":
                for j, b in enumerate(ref["table9"]["bridges"]):
                    r = _stats(simulate_cpvt(speed_kmh=s, vehicle=vehicle, track=track, bridge=b,
                                             progress=progress, **kw).metrics)
                    for k, vals in ref["table9"]["diff_pct"][str(s)].items():
                        rows.append({"speed_kmh": s, "bridge": b, "metric": k, "paper_diff_pct": vals[j],
                                     "ours_diff_pct": _pct(r[k], cp[k]), "ours": r[k], "ours_cp": cp[k]})
            else:
                r = _stats(simulate_cpvt(speed_kmh=s, vehicle=vehicle, track=track, bridge="viaduct_8x20m",
                                         progress=progress, **kw).metrics)
                for k in ref["table10"]["values"]:
                    rows.append({"speed_kmh": s, "metric": k, "paper": ref["table10"]["values"][k][i], "ours": r[k],
                                 "paper_diff_pct": ref["table10"]["diff_pct"][k][i], "ours_diff_pct": _pct(r[k], cp[k])})
    return {"table": table.removeprefix("table"), "catenary": catenary, "pantograph": pantograph,
            "vehicle": vehicle, "track": track, "seeds": list(seeds) if table == "table8" else None, "rows": rows}


def format_table(result: dict) -> str:
    rows = result["rows"]
    cols = [c for c in ("speed_kmh", "bridge", "metric", "paper", "ours", "diff_pct", "paper_diff_pct",
                        "ours_diff_pct", "ours_diff_pct_min", "ours_diff_pct_max") if any(c in r for r in rows)]
    head = f"Table {result['table']} (paper) beside ours: {result['catenary']} + {result['pantograph']}"
    lines = [head, "  " + " ".join(f"{c[:18]:>18}" for c in cols)]
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c, "")
            cells.append(f"{v:>18.2f}" if isinstance(v, float) else f"{str(v):>18}")
        lines.append("  " + " ".join(cells))
    return "\n".join(lines)


def plot(result: dict, path: Path) -> Path:
    """Paper beside ours: values against speed (Table 7) or % differences (Tables 8-10)."""
    from .plotting import plt  # Figure objects, no pyplot

    rows = result["rows"]
    metrics = list(dict.fromkeys(r["metric"] for r in rows))
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 3.2), squeeze=False)
    for ax, m in zip(axes[0], metrics):
        sel = [r for r in rows if r["metric"] == m]
        groups = list(dict.fromkeys(r.get("bridge", "") for r in sel))
        for gi, g in enumerate(groups):
            rs = [r for r in sel if r.get("bridge", "") == g]
            sp = [r["speed_kmh"] for r in rs]
            pk, ok = ("paper", "ours") if result["table"] == "7" else ("paper_diff_pct", "ours_diff_pct")
            lab = f" {g}" if g else ""
            ax.plot(sp, [r[pk] for r in rs], "o--", color=f"C{gi}", label=f"paper{lab}")
            ax.plot(sp, [r[ok] for r in rs], "s-", color=f"C{gi}", label=f"ours{lab}")
        ax.set_title(m, fontsize=9)
        ax.set_xlabel("speed (km/h)")
        ax.set_ylabel("value" if result["table"] == "7" else "difference to CP (%)")
    axes[0, -1].legend(fontsize=6)
    fig.suptitle(f"Table {result['table']}: paper (dashed) and ours (solid)")
    fig.tight_layout()
    from .io import savefig

    savefig(fig, path, dpi=100)
    plt.close(fig)
    return path


def write(result: dict, out_dir) -> list[Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"table{result['table']}"
    p_json, p_csv = out / f"{stem}.json", out / f"{stem}.csv"
    from .io import csv_text, write_json, write_text

    write_json(p_json, result)
    cols = list(dict.fromkeys(k for r in result["rows"] for k in r))  # first-seen order
    write_text(p_csv, csv_text(cols, [[r.get(c, "") for c in cols] for r in result["rows"]]))
    return [p_json, p_csv, plot(result, out / f"{stem}.png")]
