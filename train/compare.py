"""Scorecards of several controllers side by side (``studies/scorecards.py``).

:func:`comparison` takes ``cpvt benchmark`` cards (:func:`cpvt_train.benchmark.benchmark`) of
one or more suites and groups, per suite, each controller's rows by case, speed and track class.
A group's σ reduction is the mean over its rows (a line case has one row per line), and its
contact loss is the largest of them. :func:`comparison_markdown` prints one table per suite.
"""

from __future__ import annotations

import numpy as np


def _group_key(row: dict) -> tuple:
    return row["case"], float(row["speed_kmh"]), row["track_class"]


def comparison(cards: list[dict]) -> dict:
    """``{suite: {"controllers": [names], "groups": [{"case", "speed_kmh", "track_class", "by":
    {controller: {"std_reduction_pct", "loss_pct_max", "rows"}}}], "summaries": {controller:
    {"std_reduction_pct", "cases_selected"}}}}`` with groups and controllers in the cards' order.
    A ``ValueError`` for two cards of one controller on one suite."""
    out: dict = {}
    for card in cards:
        suite = out.setdefault(card["suite"], {"controllers": [], "groups": [], "summaries": {}})
        name = card["controller"]
        if name in suite["controllers"]:
            raise ValueError(f"two scorecards of {name} on suite {card['suite']}")
        suite["controllers"].append(name)
        suite["summaries"][name] = {"std_reduction_pct": card["summary"]["std_reduction_pct"],
                                    "cases_selected": card.get("cases_selected")}
        index = {(g["case"], g["speed_kmh"], g["track_class"]): g for g in suite["groups"]}
        rows: dict = {}
        for row in card["cases"]:
            rows.setdefault(_group_key(row), []).append(row)
        for key, rs in rows.items():
            if key not in index:
                index[key] = {"case": key[0], "speed_kmh": key[1], "track_class": key[2], "by": {}}
                suite["groups"].append(index[key])
            index[key]["by"][name] = {"std_reduction_pct": float(np.mean([r["std_reduction_pct"] for r in rs])),
                                      "loss_pct_max": float(max(r["loss_pct"] for r in rs)), "rows": len(rs)}
    return out


def comparison_markdown(cards: list[dict]) -> str:
    """One Markdown table per suite: a row per (case, speed, class), a column per controller, each
    cell the σ reduction against passive (%, mean over the group's rows), with the largest
    contact loss (%) in square brackets where there is any; '–' where the controller has no such
    row. The last row is each card's summary, mean (worst row); a card of a selection of its
    suite's cases is marked with '*' and named below the table."""
    parts = []
    for suite, data in comparison(cards).items():
        names = data["controllers"]
        lines = [f"#### `{suite}`", "", "| case | km/h | class | " + " | ".join(f"`{n}`" for n in names) + " |",
                 "|---|---:|---:|" + "---:|" * len(names)]
        for g in data["groups"]:
            cells = []
            for n in names:
                b = g["by"].get(n)
                if b is None:
                    cells.append("–")
                    continue
                loss = f" [{b['loss_pct_max']:.3f}]" if b["loss_pct_max"] > 0 else ""
                cells.append(f"{b['std_reduction_pct']:.1f}{loss}")
            cls = "-" if g["track_class"] is None else str(g["track_class"])
            lines.append(f"| {g['case']} | {g['speed_kmh']:g} | {cls} | " + " | ".join(cells) + " |")
        cells, notes = [], []
        for n in names:
            s = data["summaries"][n]
            mark = "*" if s["cases_selected"] else ""
            cells.append(f"{s['std_reduction_pct']['mean']:.1f} ({s['std_reduction_pct']['min']:.1f}){mark}")
            if mark:
                notes.append(f"`{n}`: cases {', '.join(s['cases_selected'])} only")
        lines.append("| **suite mean (worst row)** | | | " + " | ".join(cells) + " |")
        if notes:
            lines += ["", "\\* over a selection of the suite's cases: " + "; ".join(notes) + "."]
        parts.append("\n".join(lines))
    return "\n\n".join(parts) + "\n"
