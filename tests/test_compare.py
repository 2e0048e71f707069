"""cpvt benchmark --cases, and the scorecards of several controllers side by side
(cpvt_train.compare, studies/scorecards.py)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from cpvt_env.cli import main
from cpvt_env.errors import InputError
from cpvt_train.benchmark import TEST_SEEDS, benchmark, load_suite, parse_names, select_cases
from cpvt_train.compare import comparison, comparison_markdown

ROOT = Path(__file__).resolve().parents[1]
SHORT = {"first_span": 5, "last_span": 5}  # one controlled span, to keep the test short
LINE_SHORT = dict(line="realistic", line_length_m=2000.0, episode_m=150.0, run_in_m=50.0)


def _mixed_suite(tmp_path):
    """A catenary-env case and a line case, each one row and one episode."""
    cases = [dict(name="span", env="cpvt_env/ActivePantograph-v0", speeds_kmh=[300], actuator="default",
                  env_kwargs=dict(SHORT), episodes=1),
             dict(name="line", env="cpvt_env/ActivePantographLine-v0", speeds_kmh=[300], actuator="default",
                  env_kwargs=dict(LINE_SHORT), episodes=1)]
    p = tmp_path / "mixed.yaml"
    p.write_text(yaml.safe_dump({"name": "mixed", "description": "a test suite", "cases": cases}))
    return str(p)


def test_select_cases_refuses_what_the_suite_has_not(tmp_path):
    suite = load_suite(_mixed_suite(tmp_path))
    assert [c["name"] for c in select_cases(suite, ["line", "span"])["cases"]] == ["span", "line"]  # suite order
    for bad, msg in ((["nope"], "has no case 'nope' \\(its cases: span, line\\)"), (["span", "span"], "distinct"),
                     ([], "distinct"), ([""], "distinct"), ("line", "a list of distinct case names")):
        with pytest.raises(InputError, match=msg):
            select_cases(suite, bad)
    assert parse_names(" span , line", "--cases") == ["span", "line"]
    for text, msg in (("a,,b", "--cases: an empty name in 'a,,b'"), (" , ", "an empty name"), ("", "an empty name"),
                      ("a,b,a", "--cases: 'a' given twice in 'a,b,a'")):
        with pytest.raises(InputError, match=msg):
            parse_names(text, "--cases")


def test_benchmark_of_selected_cases(tmp_path, capsys):
    """--cases runs those cases only, and the card says so; a controller for the line env only
    is refused on a catenary-env case with the --cases that runs the others."""
    path = _mixed_suite(tmp_path)
    card, _ = benchmark("pid", path, cache_dir=None, cases=["span"])
    assert [c["case"] for c in card["cases"]] == ["span"] and card["cases_selected"] == ["span"]
    full, _ = benchmark("pid", path, cache_dir=None, cases=["line", "span"])  # every case named: the whole suite
    assert full["cases_selected"] is None and full["cases"][0] == card["cases"][0]  # the same row, bit for bit
    assert main(["benchmark", "--controller", "feedforward-adaptive", "--suite", path, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "case span: feedforward-adaptive runs on the line env only" in err and "(--cases line runs" in err
    assert err.count("\n") == 1 and not (tmp_path / "o").exists()
    assert main(["benchmark", "--controller", "feedforward-adaptive", "--suite", path, "--cases", "span",
                 "--out", str(tmp_path / "o")]) == 2  # the hint names the suite's other cases, not the selection's
    assert "(--cases line runs" in capsys.readouterr().err
    assert main(["benchmark", "--controller", "pid", "--suite", path, "--cases", "span,x", "--out",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "--cases: suite mixed has no case 'x'" in err and err.count("\n") == 1


def _card(controller, rows, selected=None, suite="s"):
    cases = [dict(case=c, speed_kmh=v, track_class=k, std_reduction_pct=r, loss_pct=l) for c, v, k, r, l in rows]
    red = [r[3] for r in rows]
    return {"suite": suite, "controller": controller, "cases_selected": selected, "cases": cases,
            "summary": {"std_reduction_pct": {"mean": sum(red) / len(red), "min": min(red)}}}


def test_comparison_groups_rows_by_case_speed_and_class():
    a = _card("a", [("line", 300, None, 10.0, 0.0), ("line", 300, None, 20.0, 0.05), ("span", 250, None, 40.0, 0.0),
                    ("track", 300, 1, 30.0, 0.0), ("track", 300, 2, 31.0, 0.0)])
    b = _card("b", [("line", 300, None, 50.0, 0.0), ("line", 300, None, 60.0, 0.0)], selected=["line"])
    c = _card("a", [("x", 300, None, 1.0, 0.0)], suite="t")
    data = comparison([a, b, c])
    assert list(data) == ["s", "t"] and data["s"]["controllers"] == ["a", "b"]
    groups = data["s"]["groups"]
    assert [(g["case"], g["track_class"]) for g in groups] == [("line", None), ("span", None), ("track", 1), ("track", 2)]
    assert groups[0]["by"]["a"] == {"std_reduction_pct": 15.0, "loss_pct_max": 0.05, "rows": 2}
    assert groups[0]["by"]["b"]["std_reduction_pct"] == 55.0 and "b" not in groups[1]["by"]
    md = comparison_markdown([a, b, c])
    assert "| line | 300 | - | 15.0 [0.050] | 55.0 |" in md
    assert "| span | 250 | - | 40.0 | – |" in md and "| track | 300 | 2 | 31.0 | – |" in md
    assert "| **suite mean (worst row)** | | | 26.2 (10.0) | 55.0 (50.0)* |" in md
    assert "`b`: cases line only" in md and "#### `t`" in md
    with pytest.raises(ValueError, match="two scorecards of a on suite s"):
        comparison([a, a])


def test_scorecards_study_runs_what_each_controller_can(tmp_path):
    """The study runs every controller on the cases it can, writes each card and the tables, and
    refuses to write over an earlier run."""
    path = _mixed_suite(tmp_path)
    out = tmp_path / "sc"
    cmd = [sys.executable, str(ROOT / "studies" / "scorecards.py"), "--controllers", "pid,feedforward-adaptive",
           "--suites", path, "--cache", str(tmp_path / "cache"), "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    record = json.loads((out / "scorecards.json").read_text())
    runs = record["runs"]["mixed"]
    assert runs["pid"]["skipped"] == {} and runs["pid"]["cases_selected"] is None
    assert runs["feedforward-adaptive"]["cases_selected"] == ["line"]
    assert "line env only" in runs["feedforward-adaptive"]["skipped"]["span"]
    card = json.loads((out / "feedforward-adaptive__mixed" / "scorecard.json").read_text())
    assert [c["case"] for c in card["cases"]] == ["line"] and card["cases"][0]["line_seed"] == TEST_SEEDS.start
    md = (out / "scorecards.md").read_text()
    assert "| span | 300 | - |" in md and md.count("–") == 1 and "`feedforward-adaptive`: cases line only" in md
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert again.returncode == 2 and "pass --overwrite" in again.stderr and again.stderr.count("\n") == 1
    assert json.loads((out / "scorecards.json").read_text()) == record  # left as it was
    bad = subprocess.run(cmd[:3] + ["nosuch", *cmd[4:-1], str(tmp_path / "other")], capture_output=True, text=True,
                         timeout=120)
    assert bad.returncode == 2 and bad.stderr.startswith("error: --controllers: unknown controller 'nosuch'")
    assert bad.stderr.count("\n") == 1 and not (tmp_path / "other").exists()
