"""cpvt benchmark: suites as configs, test seeds reserved, passive runs cached by content."""

import json
import math

import numpy as np
import pytest
import yaml

from cpvt_env.cli import main
from cpvt_env.errors import ConfigError
from cpvt_train.benchmark import TEST_SEEDS, benchmark, format_card, load_suite, passive_key

SHORT = {"first_span": 5, "last_span": 5}  # one controlled span, to keep the test short


def _suite(tmp_path, **case):
    c = dict(name="short", env="cpvt_env/ActivePantograph-v0", speeds_kmh=[250, 300], actuator="default",
             env_kwargs=dict(SHORT), episodes=1)
    c.update(case)
    p = tmp_path / "short.yaml"
    p.write_text(yaml.safe_dump({"name": "short", "description": "a test suite", "cases": [c]}))
    return str(p)


@pytest.mark.parametrize("name", ["ideal", "realistic", "robustness", "trailing", "catenaries"])
def test_shipped_suites_load(name):
    s = load_suite(name)
    assert s["name"] == name and s["cases"]


def test_bad_suites_are_one_line_errors(tmp_path, capsys):
    with pytest.raises(ConfigError, match=r"cases\[0\]: unknown key\(s\) speed"):
        load_suite(_suite(tmp_path, speed=300))
    with pytest.raises(ConfigError, match=r"track_classes: .*only on the CPVT env"):
        load_suite(_suite(tmp_path, track_classes=[1, 2]))
    assert main(["benchmark", "--controller", "pid", "--suite", "nope", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "unknown benchmark suite 'nope' (available: catenaries, ideal, realistic, robustness, trailing)" in err and err.count("\n") == 1


def test_training_on_a_test_seed_is_refused(tmp_path, capsys):
    code = main(["train", "--config", "td3_activepantograph", "--seed", str(TEST_SEEDS.start), "--timesteps", "10",
                 "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2 and "is a test seed" in err and err.count("\n") == 1
    assert not (tmp_path / "run").exists()


def test_scorecard_and_passive_cache(tmp_path):
    """The scorecard has the issue's fields; the passive episodes are computed once and shared
    between controllers (the passive controller then scores exactly 0 %); seeds outside the
    test range are flagged."""
    suite = _suite(tmp_path)
    cache = tmp_path / "cache"
    card, traces = benchmark("pid", suite, cache_dir=str(cache))
    assert len(list((cache / "passive").glob("*.json"))) == 2  # two rows, one episode each
    fields = {"line", "line_seed", "speed_kmh", "track_class", "actuator", "pantograph", "episodes",
              "std_reduction_pct", "mean_shift_N", "raw_std_N", "passive_raw_std_N", "min_N", "loss_pct",
              "actuator_rms_N", "actuator_hf_rms_N", "command_limit_pct"}
    assert fields <= set(card["cases"][0]) and card["summary"]["std_reduction_pct"]["min"] <= \
        card["summary"]["std_reduction_pct"]["mean"]
    assert card["cases"][0]["seeds"] == [TEST_SEEDS.start] and not card["seeds_in_training_range"]
    assert card["cases"][0]["std_reduction_pct"] > 5.0 and traces
    mtimes = sorted(p.stat().st_mtime_ns for p in (cache / "passive").glob("*.json"))
    card0, _ = benchmark("passive", suite, cache_dir=str(cache))
    assert sorted(p.stat().st_mtime_ns for p in (cache / "passive").glob("*.json")) == mtimes  # read, not recomputed
    assert [c["std_reduction_pct"] for c in card0["cases"]] == [0.0, 0.0]
    assert [c["passive_std_N"] for c in card0["cases"]] == [c["passive_std_N"] for c in card["cases"]]
    card2, _ = benchmark("passive", suite, seeds=[7], cache_dir=str(cache))
    assert card2["seeds_in_training_range"] == [7]
    # the key follows the physics: a different catenary tension is another entry
    k1 = passive_key("cpvt_env/ActivePantograph-v0", dict(SHORT), 300.0, None, 1)
    k2 = passive_key("cpvt_env/ActivePantograph-v0", dict(SHORT, sensor_noise_N=9.0), 300.0, None, 1)
    k3 = passive_key("cpvt_env/ActivePantograph-v0", dict(SHORT, first_span=4), 300.0, None, 1)
    assert k1 == k2 != k3


def test_cli_benchmark_writes_report(tmp_path, capsys):
    out = tmp_path / "bm"
    code = main(["benchmark", "--controller", "pid", "--suite", _suite(tmp_path, speeds_kmh=[300]), "--json",
                 "--cache", str(tmp_path / "c"), "--out", str(out)])
    assert code == 0
    card = json.loads(capsys.readouterr().out)
    assert card["controller"] == "pid" and len(card["cases"]) == 1
    assert {p.name for p in out.iterdir()} >= {"scorecard.json", "scorecard.csv", "report.md",
                                               "reduction_vs_speed.png", "force_trace.png"}


LINE_SHORT = dict(line="realistic", line_length_m=2000.0, episode_m=150.0, run_in_m=50.0)


def test_line_suite_rows_per_line_and_cache(tmp_path):
    """On the line env the seeds are line seeds: one row per line, each on that line (its
    passive run keyed by the line config's content and the line seed), the report shading the
    overlaps; the passive controller scores exactly 0 against the cached passive runs."""
    suite = _suite(tmp_path, env="cpvt_env/ActivePantographLine-v0", speeds_kmh=[300], env_kwargs=LINE_SHORT,
                   episodes=2)
    cache = tmp_path / "cache"
    card, traces = benchmark("pid", suite, cache_dir=str(cache))
    rows = card["cases"]
    assert [r["line_seed"] for r in rows] == [TEST_SEEDS.start, TEST_SEEDS.start + 1]
    assert all(r["line"] == "realistic" and r["episodes"] == 1 for r in rows)
    assert rows[0]["passive_std_N"] != rows[1]["passive_std_N"]  # two different lines
    assert len(list((cache / "passive").glob("*.json"))) == 2
    assert card["summary"]["by_speed"]["300"]["rows"] == 2
    assert traces[0]["line_seed"] == TEST_SEEDS.start and "overlaps_m" in traces[0]
    from cpvt_env.line import generate_line, load_line

    line = generate_line(load_line("realistic"), TEST_SEEDS.start, LINE_SHORT["line_length_m"])
    assert traces[0]["overlaps_m"] == [[a, b] for a, b, _ in line.overlaps]  # the episode ran on that test line
    card0, _ = benchmark("passive", suite, cache_dir=str(cache))
    assert [r["std_reduction_pct"] for r in card0["cases"]] == [0.0, 0.0]
    for r, r0 in zip(rows, card0["cases"]):  # the σ split between overlaps and open line, both recombining to σ
        w = r["overlap_pct"] / 100
        parts = [(r["std_N"], r["std_overlap_N"], r["std_open_N"]),
                 (r["passive_std_N"], r["passive_std_overlap_N"], r["passive_std_open_N"])]
        for sd, ov, op in parts:
            assert math.isclose(sd**2, w * (ov or 0.0) ** 2 + (1 - w) * (op or 0.0) ** 2, rel_tol=1e-9)
        assert (r["std_overlap_N"] is None) == (r["overlap_pct"] == 0.0) == (r0["std_reduction_overlap_pct"] is None)
        assert r0["std_reduction_open_pct"] == 0.0 and r0["std_reduction_overlap_pct"] in (None, 0.0)
        if r["std_overlap_N"] is not None:  # the cut is passive's σ less the controller's, over passive's
            p_ov, c_ov = r["passive_std_overlap_N"], r["std_overlap_N"]
            assert math.isclose(r["std_reduction_overlap_pct"], 100 * (p_ov - c_ov) / p_ov, rel_tol=1e-12)
        assert math.isclose(r["std_reduction_open_pct"],
                            100 * (r["passive_std_open_N"] - r["std_open_N"]) / r["passive_std_open_N"], rel_tol=1e-12)
    assert "std_reduction_overlap_pct" not in card["summary"] and "overlaps" not in format_card(card)  # none here
    k1 = passive_key("cpvt_env/ActivePantographLine-v0", LINE_SHORT, 300.0, None, 5)
    k2 = passive_key("cpvt_env/ActivePantographLine-v0", dict(LINE_SHORT, span_length=True, position_error_m=1.0),
                     300.0, None, 5)
    k3 = passive_key("cpvt_env/ActivePantographLine-v0", dict(LINE_SHORT, line="re330_nominal"), 300.0, None, 5)
    k4 = passive_key("cpvt_env/ActivePantographLine-v0", LINE_SHORT, 300.0, None, 6)
    k5 = passive_key("cpvt_env/ActivePantographLine-v0", dict(LINE_SHORT, run_in_m=60.0), 300.0, None, 5)
    k6 = passive_key("cpvt_env/ActivePantographLine-v0", dict(LINE_SHORT, line_seeds=(7, 7)), 300.0, None, 5)
    import yaml as _y

    from cpvt_env.config import config_root

    cfg = _y.safe_load((config_root() / "line" / "realistic.yaml").read_text())
    k7 = passive_key("cpvt_env/ActivePantographLine-v0", dict(LINE_SHORT, line=cfg), 300.0, None, 5)
    cfg["tolerances"]["span_length_m"] = [-1.0, 1.0]
    k8 = passive_key("cpvt_env/ActivePantographLine-v0", dict(LINE_SHORT, line=cfg), 300.0, None, 5)
    assert k1 == k2 == k7 and len({k1, k3, k4, k5, k6, k8}) == 6  # the line config's content, not its name
    out = tmp_path / "bm"
    from cpvt_train.benchmark import write_card

    names = {p.name for p in write_card(card, traces, out)}
    assert {"scorecard.json", "report.md", "force_trace.png"} <= names
    assert "| 300 | - | 1000000 |" in (out / "report.md").read_text()


@pytest.mark.parametrize("env_id, kw", [
    ("cpvt_env/ActivePantographLine-v0", dict(LINE_SHORT, episode_m=100.0, speed_kmh=300.0)),
    ("cpvt_env/ActivePantograph-v0", dict(SHORT, speed_kmh=300.0)),
])
def test_observation_options_leave_the_passive_physics(env_id, kw):
    """The passive cache shares one run across the options in NOT_PHYSICS that shape only what
    a controller sees (the observation, the target, bookkeeping). Set together, they leave a
    passive episode's contact force and metrics bit-identical."""
    import gymnasium as gym

    from cpvt_agents import PassiveController
    from cpvt_agents.evaluate_episode import run_episode
    from cpvt_train.benchmark import NOT_PHYSICS

    obs_only = {"preview_m": [2.0, 4.0], "preview_scale": "line_rms", "section_progress": True, "span_length": True,
                "wave_speed_ratio": True, "displacement_reference": "run_in", "target_force_N": 110.0,
                "overlap_position": True}
    assert set(obs_only) <= NOT_PHYSICS
    eps = [run_episode(gym.make(env_id, **dict(kw, **extra)), PassiveController(), 1000)
           for extra in ({}, obs_only)]
    assert np.array_equal(eps[0]["raw_force_N"], eps[1]["raw_force_N"]) and len(eps[0]["raw_force_N"]) > 100
    assert eps[0]["metrics"] == eps[1]["metrics"]
    assert passive_key(env_id, kw, 300.0, None, 1000) == passive_key(env_id, dict(kw, **obs_only), 300.0, None, 1000)


def test_the_fits_of_a_suite_are_cached_and_shared(tmp_path, monkeypatch):
    """A second benchmark reads the feedforward fits the first stored in the cache's fits/
    (the same scorecard, no refit), and feedforward-adaptive shares the fit of feedforward."""
    from cpvt_agents.line_feedforward import LineFeedforwardController

    suite = _suite(tmp_path, env="cpvt_env/ActivePantographLine-v0", speeds_kmh=[300], env_kwargs=LINE_SHORT,
                   episodes=1)
    cache = tmp_path / "cache"
    card, _ = benchmark("feedforward", suite, cache_dir=str(cache))
    assert len(list((cache / "fits").glob("line-feedforward-*.npz"))) == 1

    def refit(self, env, seed):
        raise AssertionError("refitted")

    monkeypatch.setattr(LineFeedforwardController, "_ilc", refit)
    again, _ = benchmark("feedforward", suite, cache_dir=str(cache))
    assert again["cases"] == card["cases"]
    adaptive, _ = benchmark("feedforward-adaptive", suite, cache_dir=str(cache))
    assert adaptive["cases"][0]["std_reduction_pct"] != card["cases"][0]["std_reduction_pct"]  # it learns on-line
    with pytest.raises(AssertionError, match="refitted"):
        benchmark("feedforward", suite, cache_dir=None)


def test_a_catenary_row_from_cached_fits_is_the_row_fitted(tmp_path):
    """On the catenary env a fit also fills the env's run-in cache, which a fit read from the
    cache does not: the scorecard is the same either way (and without any cache)."""
    suite = _suite(tmp_path, speeds_kmh=[300])
    cache = tmp_path / "cache"
    fitted, _ = benchmark("feedforward", suite, cache_dir=str(cache))
    assert len(list((cache / "fits").glob("feedforward-*.npz"))) == 1
    read, _ = benchmark("feedforward", suite, cache_dir=str(cache))
    uncached, _ = benchmark("feedforward", suite, cache_dir=None)
    assert fitted["cases"] == read["cases"] == uncached["cases"]
    assert fitted["cases"][0]["std_reduction_pct"] > 20.0  # a fitted table, not zeros


def test_cli_cache_options(tmp_path, capsys):
    """cpvt evaluate stores its fit in --cache DIR/fits and reads it the second time (the same
    rows); --cache with --no-cache is a one-line error, exit 2, for each command that has them."""
    args = ["evaluate", "--controller", "feedforward", "--speeds", "300", "--env-kwargs",
            json.dumps(SHORT), "--json", "--cache", str(tmp_path / "c")]
    assert main(args + ["--out", str(tmp_path / "e1")]) == 0
    first = json.loads(capsys.readouterr().out)
    (entry,) = (tmp_path / "c" / "fits").glob("feedforward-*.npz")
    mtime = entry.stat().st_mtime_ns
    assert main(args + ["--out", str(tmp_path / "e2")]) == 0
    assert json.loads(capsys.readouterr().out)["rows"] == first["rows"] and entry.stat().st_mtime_ns == mtime
    for cmd in (["evaluate", "--controller", "pid"], ["benchmark", "--controller", "pid", "--suite", "ideal"],
                ["train", "--config", "td3_activepantograph"]):
        code = main(cmd + ["--cache", str(tmp_path / "c"), "--no-cache", "--out", str(tmp_path / "x")])
        err = capsys.readouterr().err
        assert code == 2 and "--cache and --no-cache: give one of the two" in err and err.count("\n") == 1, cmd
    assert not (tmp_path / "x").exists()
    (tmp_path / "f").write_text("a file")
    for bad, msg in ((str(tmp_path / "f"), "exists and is not a directory"), ("", "--cache: give a directory")):
        code = main(["evaluate", "--controller", "pid", "--cache", bad, "--out", str(tmp_path / "x")])
        err = capsys.readouterr().err
        assert code == 2 and msg in err and err.count("\n") == 1, bad


def test_overlap_split_of_a_line_episode():
    """The σ of a line episode split between overlaps and open line: both about the stretch
    mean, recombining to the metrics' σ (so the filter is the env's), None where the stretch
    has no overlap; the two test lines were chosen for a stretch without and with one."""
    import gymnasium as gym

    from cpvt_agents import PassiveController
    from cpvt_agents.evaluate_episode import run_episode
    from cpvt_train.evaluate import _episode_figures

    env = gym.make("cpvt_env/ActivePantographLine-v0", line="realistic", line_length_m=2000.0, episode_m=400.0,
                   run_in_m=50.0, speed_kmh=300.0)
    seen = []
    for s in (0, 2):
        ep = run_episode(env, PassiveController(), s, {"line_seed": TEST_SEEDS.start + s})
        f = _episode_figures(ep, env)
        xa, xb = ep["section"]
        inside = [min(b, xb) - max(a, xa) for a, b, _ in env.unwrapped.line.overlaps if b > xa and a < xb]
        assert math.isclose(f["overlap_pct"], 100 * sum(inside) / (xb - xa), abs_tol=0.5)  # by samples, not metres
        w = f["overlap_pct"] / 100
        assert math.isclose(f["std_N"] ** 2, w * (f["std_overlap_N"] or 0.0) ** 2 + (1 - w) * f["std_open_N"] ** 2,
                            rel_tol=1e-9)
        seen.append(f["std_overlap_N"] is not None)
        if f["std_overlap_N"] is not None:
            assert 0 < f["overlap_var_pct"] < 100
    assert seen == [False, True]
    assert _episode_figures(ep).keys() < f.keys()  # without the env: the figures of before
    env.close()


def test_line_summary_of_the_overlaps_is_over_rows_with_one(tmp_path):
    """Of two test lines, one with an overlap in its 400 m stretch: the summary of the overlap
    split is that row's, and the card and the report say so."""
    suite = _suite(tmp_path, env="cpvt_env/ActivePantographLine-v0", speeds_kmh=[300],
                   env_kwargs=dict(LINE_SHORT, episode_m=400.0))
    card, traces = benchmark("pid", suite, seeds=[TEST_SEEDS.start + 1, TEST_SEEDS.start], cache_dir=None)
    no_ov, ov = card["cases"]
    assert no_ov["std_overlap_N"] is None and ov["std_overlap_N"] is not None and 0 < ov["overlap_pct"] < 100
    summ = card["summary"]
    assert summ["std_reduction_overlap_pct"]["rows"] == 1
    assert summ["std_reduction_overlap_pct"]["mean"] == ov["std_reduction_overlap_pct"]
    assert summ["overlap_var_pct"]["mean"] == ov["overlap_var_pct"]  # not averaged with the row without
    line = f"σ reduction in the overlaps: mean {ov['std_reduction_overlap_pct']:.1f} %"
    assert line in format_card(card)
    from cpvt_train.benchmark import write_card

    write_card(card, traces, tmp_path / "bm")
    assert line in (tmp_path / "bm" / "report.md").read_text()
    header = (tmp_path / "bm" / "scorecard.csv").read_text().splitlines()[0].split(",")
    assert {"std_overlap_N", "std_open_N", "std_reduction_overlap_pct"} <= set(header)
