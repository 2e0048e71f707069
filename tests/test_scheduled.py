"""The controller scheduled by catenary design (agents/scheduled.py, the shipped ``pretrained-line``):
which expert each catenary gets, that the user's path is the expert's bit for bit, and the
refusals at the boundary."""

import json

import gymnasium as gym
import numpy as np
import pytest

import cpvt_env  # noqa: F401  (registers the ids)
from cpvt_agents import make_controller
from cpvt_agents.evaluate_episode import run_episode
from cpvt_agents.registry import PRETRAINED_LINE, PRETRAINED_LINE_V2, PRETRAINED_LINE_V3
from cpvt_agents.scheduled import ScheduledController, read_manifest
from cpvt_env.elasticity import elasticity
from cpvt_env.errors import InputError

LINE = "cpvt_env/ActivePantographLine-v0"
CAT = "cpvt_env/ActivePantograph-v0"
SHORT = {"episode_m": 100.0, "line_length_m": 2000.0, "run_in_m": 50.0}
pytestmark = pytest.mark.skipif(not PRETRAINED_LINE.is_file(), reason="no shipped line controller")


def test_each_catenary_gets_the_expert_of_the_nearest_nonuniformity():
    """The gate against an independent computation: each catenary's non-uniformity from
    cpvt_env.elasticity, the expert whose catenary's is nearest. The two catenaries the
    experts were trained on get their own expert."""
    ctrl = make_controller("pretrained-line")
    assert isinstance(ctrl, ScheduledController) and ctrl.catenaries == ["re330_like", "en50318"]
    assert [e.path for e in ctrl.experts] == [PRETRAINED_LINE_V2, PRETRAINED_LINE_V3]
    ref = [elasticity(c)["nonuniformity_pct"] for c in ctrl.catenaries]
    assert ref[0] < 20.0 < 35.0 < ref[1]  # stitched Re330-like against unstitched EN 50318
    for cat in ("re330_like", "en50318", "re330_like_unstitched", "re250_like", "re250_stitched_like"):
        u = elasticity(cat)["nonuniformity_pct"]
        assert ctrl.select(cat) == int(np.argmin([abs(u - f) for f in ref])), cat
    assert ctrl.select("re330_like") == 0 and ctrl.select("en50318") == 1
    documented = {"re330_like": 0, "re250_stitched_like": 0, "re330_like_unstitched": 1, "en50318": 1,
                  "re250_like": 1}  # agents/pretrained_line/README.md's table
    assert {c: ctrl.select(c) for c in documented} == documented


@pytest.mark.parametrize("env_id, kw, expert", [
    (LINE, {"line": "realistic"}, 0), (LINE, {}, 0), (LINE, {"line": "ideal"}, 1), (LINE, {"line": ["ideal"]}, 1),
    (CAT, {}, 1), (CAT, {"line": "realistic"}, 0), (CAT, {"catenary": "re330_like"}, 0),
    ("cpvt_env/ActivePantographCPVT-v0", {"catenary": "re330_like"}, 0)])
def test_for_env_gives_the_expert_itself(env_id, kw, expert):
    ctrl = make_controller("pretrained-line")
    assert ctrl.for_env(env_id, kw) is ctrl.experts[expert]
    via = make_controller("pretrained-line", env_id=env_id, env_kwargs=kw)
    assert via.path == [PRETRAINED_LINE_V2, PRETRAINED_LINE_V3][expert]
    assert via.env_options() == make_controller(["pretrained-line-v2", "pretrained-line-v3"][expert]).env_options()


def test_fit_on_a_built_env_runs_the_expert_bit_for_bit():
    """Built with the expert's options, the scheduled controller's episode is the expert's;
    built with the other expert's layout, the env is refused in one line."""
    from cpvt_train.benchmark import controller_options

    from cpvt_agents.sb3 import SB3Controller

    entry = json.loads(PRETRAINED_LINE.read_text())["experts"][0]
    v2 = SB3Controller(PRETRAINED_LINE_V2, online_gain=entry.get("online_gain"), base=entry.get("base", "schedule"),
                       residual_gain=entry.get("residual_gain"))  # the manifest's Re330-like expert
    env = gym.make(LINE, **dict(controller_options(v2, LINE), line="realistic", speed_kmh=300.0, **SHORT))
    reset = {"line_seed": 1_000_000, "speed_kmh": 300.0}
    ref = run_episode(env, v2.fit(env), 1_000_000, reset)
    sched = make_controller("pretrained-line").fit(env)
    got = run_episode(env, sched, 1_000_000, reset)
    assert np.array_equal(ref["command_N"], got["command_N"]) and ref["metrics"] == got["metrics"]
    v3 = make_controller("pretrained-line-v3", env_id=LINE)
    wrong = gym.make(LINE, **dict(controller_options(v3, LINE), line="realistic", **SHORT))
    with pytest.raises(ValueError, match="not built for the expert .*observation elements.*displacement_reference"):
        make_controller("pretrained-line").fit(wrong)
    moved = gym.make(LINE, **dict(controller_options(v2, LINE), line="realistic", preview_m=[1.0, 3.0, 5.0], **SHORT))
    with pytest.raises(ValueError, match=r"not built for the expert .*preview_m \(1.0, 3.0, 5.0\)") as err:
        make_controller("pretrained-line").fit(moved)  # as many elements as the expert's, other distances
    assert "observation elements" not in str(err.value)


def test_unselected_and_bad_inputs_are_refused_in_one_line(tmp_path):
    ctrl = make_controller("pretrained-line")
    with pytest.raises(InputError, match="for_env"):
        ctrl.env_options()
    with pytest.raises(RuntimeError, match="fit"):
        ctrl.predict(np.zeros(12, np.float32))
    with pytest.raises(InputError, match="mixes en50318, re330_like|mixes re330_like, en50318"):
        ctrl.for_env(LINE, {"line": ["ideal", "realistic"]})
    with pytest.raises(InputError, match="unknown line config .no_such_line"):
        ctrl.for_env(LINE, {"line": "no_such_line"})
    with pytest.raises(InputError, match="a scheduled controller runs on"):
        ctrl.for_env("CartPole-v1", {})
    with pytest.raises(ValueError, match="env_kwargs needs the env_id"):
        make_controller("pretrained-line", env_kwargs={})
    with pytest.raises(InputError, match="env_kwargs must be a mapping"):
        ctrl.for_env(LINE, ["line", "realistic"])
    good = json.loads(PRETRAINED_LINE.read_text())
    cases = {
        "not json": "{", "kind": dict(good, kind="other"),
        "entries": dict(good, experts=[{"catenary": "en50318"}]),
        "extra key": dict(good, experts=[dict(good["experts"][0], trust="yes")]),
        "no experts": dict(good, experts=[]),
        "unknown top-level key": dict(good, trust_pickle=True), "description": dict(good, description=5),
        "twice the same catenary": dict(good, experts=[good["experts"][0], good["experts"][0]]),
    }
    for what, data in cases.items():
        path = tmp_path / f"{what}.json"
        path.write_text(data if isinstance(data, str) else json.dumps(data))
        with pytest.raises(InputError) as err:
            read_manifest(path)
        assert "\n" not in str(err.value) and str(path) in str(err.value), what
    missing = tmp_path / "missing"
    missing.mkdir()
    (missing / "scheduled.json").write_text(json.dumps(dict(good, experts=[{"catenary": "en50318",
                                                                           "model": "nowhere/model.policy.pt"}])))
    with pytest.raises(InputError, match=r"experts\[0\].model: no model in the safe form") as err:
        make_controller(str(missing))  # a folder with a scheduled.json is a scheduled controller
    assert "\n" not in str(err.value)
    for label, expert in {"catenary": {"catenary": "no_such_catenary", "model": str(PRETRAINED_LINE_V3)},
                          "": {"catenary": "en50318", "model": str(PRETRAINED_LINE_V3.parent.parent / "pretrained"
                                                                   / "model.policy.pt"), "online_gain": 0.1}}.items():
        (missing / "scheduled.json").write_text(json.dumps(dict(good, experts=[expert])))
        with pytest.raises(InputError, match=r"experts\[0\]" + (f".{label}" if label else
                                                                 ": .*online_gain needs a residual model")) as err:
            make_controller(str(missing))
        assert "\n" not in str(err.value)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "scheduled.json").write_text(json.dumps(dict(good, experts=[{"catenary": "en50318",
                                                                        "model": str(PRETRAINED_LINE_V3)}])))
    one = make_controller(str(mine))
    assert one.for_env(LINE, {"line": "realistic"}).path == PRETRAINED_LINE_V3  # one expert: every catenary's
    (mine / "cats").mkdir()
    (mine / "cats" / "mine.yaml").write_text((PRETRAINED_LINE.parents[2] / "configs" / "catenary"
                                              / "en50318.yaml").read_text())
    (mine / "scheduled.json").write_text(json.dumps(dict(good, experts=[
        {"catenary": "re330_like", "model": str(PRETRAINED_LINE_V2)},
        {"catenary": "cats/mine.yaml", "model": str(PRETRAINED_LINE_V3)}])))
    two = make_controller(str(mine))  # a catenary path is taken from the manifest's folder, as a model path
    assert two.catenaries[1] == str((mine / "cats" / "mine.yaml").resolve()) and two.select("en50318") == 1
    (mine / "scheduled.json").write_text(json.dumps(dict(good, experts=[
        {"catenary": "en50318", "model": str(PRETRAINED_LINE_V3)},
        {"catenary": "cats/mine.yaml", "model": str(PRETRAINED_LINE_V3)}])))
    with pytest.raises(InputError, match=r"experts\[1\].catenary .* non-uniformity of experts\[0\].*never be picked"):
        make_controller(str(mine))  # the same catenary under another name


def test_an_expert_listed_for_a_catenary_it_never_trained_on_is_refused(tmp_path):
    """v2 was trained on realistic (Re330-like) lines only: listed for EN 50318 it is refused;
    v3 (a mix of Re330-like and EN 50318 lines) is accepted for either, and for a copy of
    EN 50318 under another name; a model without its training config cannot be checked."""
    good = json.loads(PRETRAINED_LINE.read_text())

    def manifest(*experts):
        (tmp_path / "scheduled.json").write_text(json.dumps(dict(good, experts=list(experts))))
        return str(tmp_path)

    with pytest.raises(InputError, match=r"experts\[0\]: listed for catenary 'en50318', but its model was "
                                         r"trained on re330_like only") as err:
        make_controller(manifest({"catenary": "en50318", "model": str(PRETRAINED_LINE_V2)}))
    assert "\n" not in str(err.value)
    (tmp_path / "copy.yaml").write_text((PRETRAINED_LINE.parents[2] / "configs" / "catenary" / "en50318.yaml")
                                        .read_text().replace("name: en50318", "name: my_copy"))
    for cat in ("re330_like", "copy.yaml"):
        assert make_controller(manifest({"catenary": cat, "model": str(PRETRAINED_LINE_V3)})).experts
    bare = tmp_path / "bare"
    bare.mkdir()
    for f in PRETRAINED_LINE_V2.parent.glob("model.*"):  # the safe form without config.yaml
        (bare / f.name).write_bytes(f.read_bytes())
    with pytest.raises(InputError, match=r"experts\[0\].model: no training config \(config.yaml\)"):
        make_controller(manifest({"catenary": "re330_like", "model": str(bare / "model.policy.pt")}))
    (bare / "config.yaml").write_text("env_id: cpvt_env/ActivePantograph-v0\nenv_kwargs: {catenary: no_such}\n")
    with pytest.raises(InputError, match=r"experts\[0\].model: its training env's catenary: .*no_such") as err:
        make_controller(manifest({"catenary": "re330_like", "model": str(bare / "model.policy.pt")}))
    assert "\n" not in str(err.value)
    longer = (PRETRAINED_LINE.parents[2] / "configs" / "catenary" / "re330_like.yaml").read_text()
    assert "  number: 10 " in longer
    (tmp_path / "longer.yaml").write_text(longer.replace("  number: 10 ", "  number: 20 "))
    assert make_controller(manifest({"catenary": "longer.yaml", "model": str(PRETRAINED_LINE_V2)})).experts  # 20 spans


def test_benchmark_rows_are_the_experts(tmp_path):
    """The scorecard path (benchmark_row) of the scheduled controller gives the expert's rows,
    on a line case (the Re330-like expert) and a catenary-env case (the EN 50318 one)."""
    from cpvt_train.benchmark import benchmark_row

    line_case = {"name": "short", "env": LINE, "env_kwargs": dict(line="realistic", **SHORT)}
    cat_case = {"name": "short_cat", "env": CAT, "env_kwargs": {"first_span": 4, "last_span": 4}}
    shipped = json.loads(PRETRAINED_LINE.read_text())
    alone = tmp_path / "re330_expert_alone"
    alone.mkdir()
    (alone / "scheduled.json").write_text(json.dumps(dict(shipped, experts=[
        dict(shipped["experts"][0], model=str(PRETRAINED_LINE_V2))])))  # with its online_gain, if any
    for case, expert in ((line_case, str(alone)), (cat_case, "pretrained-line-v3")):
        seeds = [1_000_000]
        a, _ = benchmark_row("pretrained-line", case, 300.0, None, seeds, False, str(tmp_path))
        b, _ = benchmark_row(expert, case, 300.0, None, seeds, False, str(tmp_path))
        assert a == b, case["name"]


def test_an_adaptive_base_starts_from_the_schedule_and_keeps_learning():
    """online_gain 0: the adaptive base commands what the fixed schedule does (its tables
    interpolated at the episode's speed instead of its commands: the same up to rounding); a
    positive gain changes the commands once spans have been run, and every episode starts again
    from the schedule's tables (two runs of one episode are identical)."""
    from cpvt_agents.sb3 import SB3Controller
    from cpvt_train.benchmark import controller_options

    kw = dict(line="realistic", episode_m=400.0, line_length_m=2000.0, run_in_m=50.0)
    reset = {"line_seed": 1_000_000, "speed_kmh": 313.0}  # between two speeds of the grid
    fixed = SB3Controller(PRETRAINED_LINE_V2)
    env = gym.make(LINE, **dict(controller_options(fixed, LINE), **kw))
    ref = run_episode(env, fixed.fit(env), 1_000_000, reset)["command_N"]
    zero = SB3Controller(PRETRAINED_LINE_V2, online_gain=0.0).fit(env)
    np.testing.assert_allclose(run_episode(env, zero, 1_000_000, reset)["command_N"], ref, rtol=0, atol=1e-6)
    learning = SB3Controller(PRETRAINED_LINE_V2, online_gain=0.1).fit(env)
    a = run_episode(env, learning, 1_000_000, reset)["command_N"]
    assert learning.schedule._ff.online_updates >= 4
    b = run_episode(env, learning, 1_000_000, reset)["command_N"]
    assert np.array_equal(a, b) and not np.allclose(a, ref, atol=1e-3)


def test_manifest_online_gain_is_checked(tmp_path):
    good = json.loads(PRETRAINED_LINE.read_text())
    for bad in (-0.1, float("nan"), True, "0.1", 10 ** 400):
        path = tmp_path / "m.json"
        path.write_text(json.dumps(dict(good, experts=[dict(good["experts"][0], online_gain=bad)])))
        with pytest.raises(InputError, match="online_gain must be a non-negative number"):
            read_manifest(path)
    path.write_text(json.dumps(dict(good, experts=[{"catenary": "re330_like", "model": str(PRETRAINED_LINE_V2),
                                                    "online_gain": 0.1}])))
    assert ScheduledController(path).experts[0].online_gain == 0.1


def test_an_adaptive_base_on_a_catenary_env_starts_from_the_refitted_table():
    """On a catenary env the schedule is refitted there with its unmeasured bins filled
    (``fill_unseen``); the adaptive base at gain 0 commands what that refitted schedule does."""
    from cpvt_agents.sb3 import SB3Controller
    from cpvt_train.benchmark import controller_options

    fixed = SB3Controller(PRETRAINED_LINE_V3)
    env = gym.make(CAT, **dict(controller_options(fixed, CAT), speed_kmh=300.0, first_span=4, last_span=4))
    ref = run_episode(env, fixed.fit(env, seed=1000), 3)["command_N"]
    zero = SB3Controller(PRETRAINED_LINE_V3, online_gain=0.0).fit(env, seed=1000)
    assert zero.schedule.schedule.controllers[0].fill_unseen
    np.testing.assert_allclose(run_episode(env, zero, 3)["command_N"], ref, rtol=0, atol=1e-6)


def test_a_fitted_base_is_the_feedforward_baselines_table_under_the_policy(tmp_path):
    """``base="fitted"``: on a line env of one speed the residual's base is the ``feedforward``
    baseline's table fitted on that env's training lines (its command bit for bit), the policy
    over it commands otherwise than over the shipped schedule, and with ``online_gain`` each
    episode starts again from the fitted table. Refusals: an env of a speed range, an unknown
    base, a model with no line schedule, a bad manifest entry."""
    from cpvt_agents.line_feedforward import LineFeedforwardController
    from cpvt_agents.registry import PRETRAINED
    from cpvt_agents.sb3 import SB3Controller
    from cpvt_train.benchmark import controller_options

    probe = SB3Controller(PRETRAINED_LINE_V2)
    kw = dict(controller_options(probe, LINE), line="re330_regular", episode_m=100.0, line_length_m=2000.0,
              run_in_m=50.0)
    env = gym.make(LINE, **kw, speed_kmh=300.0)
    reset = {"line_seed": 1_000_000, "speed_kmh": 300.0}
    fitted = SB3Controller(PRETRAINED_LINE_V2, base="fitted").fit(env, seed=1000)
    ff = LineFeedforwardController().fit(env, seed=1000)
    ep = run_episode(env, fitted, 1_000_000, reset)
    ff_ep = run_episode(env, ff, 1_000_000, reset)
    obs = [env.reset(seed=1_000_000, options=reset)[0]]
    for a in np.asarray(ff_ep["command_N"]) / env.unwrapped.actuator["max_force_N"]:
        o, *_ = env.step(np.array([a], np.float32))
        obs.append(o)
    for o in obs[::10]:
        assert np.array_equal(fitted.schedule.predict(o), ff.predict(o))
    shipped = run_episode(env, probe.fit(env), 1_000_000, reset)["command_N"]
    assert not np.allclose(ep["command_N"], shipped, atol=1e-3)
    learning = SB3Controller(PRETRAINED_LINE_V2, base="fitted", online_gain=0.1).fit(env, seed=1000)
    a = run_episode(env, learning, 1_000_000, reset)["command_N"]
    assert learning.schedule._ff.online_updates >= 1
    assert np.array_equal(a, run_episode(env, learning, 1_000_000, reset)["command_N"])
    harsh = gym.make(LINE, **kw, speed_kmh=300.0, actuator="harsh")  # a 50 N limit under the schedule's 100 N
    on_harsh = SB3Controller(PRETRAINED_LINE_V2, base="fitted").fit(harsh, seed=1000)
    ff_harsh = LineFeedforwardController().fit(harsh, seed=1000)
    limit = harsh.unwrapped.actuator["max_force_N"]
    assert limit < on_harsh.schedule.units
    o = harsh.reset(seed=1_000_000, options=reset)[0]
    for _ in range(200):
        np.testing.assert_allclose(on_harsh.schedule.predict(o) * on_harsh.schedule.units,
                                   ff_harsh.predict(o) * limit, rtol=1e-6, atol=1e-4)  # the same N
        o, *_ = harsh.step(ff_harsh.predict(o))
    fitted.fit(harsh, seed=1000)  # a second fit starts again from the shipped schedule, on this env
    assert fitted.schedule._ff.max_force == limit
    np.testing.assert_array_equal(fitted.schedule.predict(o), on_harsh.schedule.predict(o))
    harsh.close()
    learning.reset()
    with pytest.raises(ValueError, match="fitted at 300 km/h and this episode runs at 250 km/h"):
        run_episode(env, learning, 1_000_000, dict(reset, speed_kmh=250.0))
    env.close()
    ranged = gym.make(LINE, **kw, speed_kmh=(250.0, 300.0))
    with pytest.raises(ValueError, match="needs an env of one speed"):
        SB3Controller(PRETRAINED_LINE_V2, base="fitted").fit(ranged, seed=1000)
    ranged.close()
    with pytest.raises(InputError, match="base must be one of schedule, fitted, got 'table'"):
        SB3Controller(PRETRAINED_LINE_V2, base="table")
    with pytest.raises(ValueError, match="base 'fitted' needs a residual model over a line schedule"):
        SB3Controller(PRETRAINED, base="fitted")
    good = json.loads(PRETRAINED_LINE.read_text())
    path = tmp_path / "m.json"
    for bad in ("table", 1, ["fitted"]):
        path.write_text(json.dumps(dict(good, experts=[dict(good["experts"][0], base=bad)])))
        with pytest.raises(InputError, match=r"experts\[0\].base must be one of schedule, fitted"):
            read_manifest(path)
    path.write_text(json.dumps(dict(good, experts=[dict(good["experts"][0], base=None)])))
    assert read_manifest(path)[0]["base"] == "schedule"  # null: not given, as online_gain
    path.write_text(json.dumps(dict(good, experts=[dict(good["experts"][0], model=str(PRETRAINED_LINE_V2),
                                                        base="fitted")])))
    assert ScheduledController(path).experts[0].base == "fitted"


def test_residual_gain_scales_the_policys_correction(tmp_path):
    """residual_gain g: the command is u_ff + g * scale * residual (the same policy, the same
    base), so where nothing clips the correction over the base is g times the trained one;
    bad gains are one-line errors, in the constructor and in a manifest."""
    from cpvt_agents.sb3 import SB3Controller
    from cpvt_train.benchmark import controller_options

    full, half = SB3Controller(PRETRAINED_LINE_V2), SB3Controller(PRETRAINED_LINE_V2, residual_gain=0.5)
    assert half.scale == 0.5 * full.scale and full.residual_gain is None and half.residual_gain == 0.5
    env = gym.make(LINE, **dict(controller_options(full, LINE), speed_kmh=300.0, **SHORT))
    full.fit(env), half.fit(env)
    obs, _ = env.reset(seed=0)
    checked = 0
    for _ in range(60):
        u_ff = float(full.schedule.predict(np.asarray(obs, np.float32))[0])
        a1, a5 = float(full.predict(obs)[0]), float(half.predict(obs)[0])
        if max(abs(a1), abs(a5)) < 0.99:
            assert a5 - u_ff == pytest.approx(0.5 * (a1 - u_ff), abs=1e-6)
            checked += 1
        obs, _, term, trunc, _ = env.step(np.array([a1], np.float32))
        if term or trunc:
            break
    assert checked > 30
    env.close()
    for bad in (0, -0.5, 2.5, float("nan"), True, "0.5"):
        with pytest.raises(ValueError, match=r"residual_gain must be a number in \(0, 2\]") as exc:
            SB3Controller(PRETRAINED_LINE_V2, residual_gain=bad)
        assert "\n" not in str(exc.value)
    shipped = json.loads(PRETRAINED_LINE.read_text())
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "scheduled.json").write_text(json.dumps(dict(shipped, experts=[
        dict(shipped["experts"][0], model=str(PRETRAINED_LINE_V2), residual_gain=0.0)])))
    with pytest.raises(InputError, match=r"experts\[0\]\.residual_gain must be a number in \(0, 2\], got 0\.0"):
        read_manifest(bad / "scheduled.json")


@pytest.mark.parametrize("gains, msg", [("0.5,x", "must be comma-separated numbers"),
                                        ("1,3", r"must be a number in \(0, 2\]")])
def test_the_residual_gain_study_refuses_bad_gains_in_one_line(gains, msg, tmp_path):
    import re
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    r = subprocess.run([sys.executable, str(root / "studies" / "residual_base.py"), "--residual-gains", gains,
                        "--out", str(tmp_path / "o.json")], capture_output=True, text=True, cwd=root)
    last = r.stderr.strip().splitlines()[-1]
    assert r.returncode == 2 and re.search(msg, last) and last.startswith("residual_base.py: error: --residual-gains")
    assert not (tmp_path / "o.json").exists()


def test_a_model_trained_over_an_online_base_runs_over_one(tmp_path):
    """A run whose config.yaml has residual.online_gain runs its policy over the schedule learning
    on-line, as trained, unless another online_gain is given; a bad trained gain is one line."""
    import yaml

    from cpvt_agents.line_schedule import AdaptiveLineSchedule, LineFeedforwardSchedule
    from cpvt_agents.sb3 import SB3Controller
    from cpvt_train.benchmark import controller_options

    run = tmp_path / "run"
    run.mkdir()
    for f in PRETRAINED_LINE_V2.parent.iterdir():
        (run / f.name).write_bytes(f.read_bytes())
    cfg = yaml.safe_load((run / "config.yaml").read_text())
    assert cfg["residual"].get("online_gain") is None
    cfg["residual"]["online_gain"] = 0.1
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    trained = SB3Controller(run / "model.policy.pt")
    assert trained.online_gain == 0.1 and SB3Controller(PRETRAINED_LINE_V2).online_gain is None
    assert SB3Controller(run / "model.policy.pt", online_gain=0.0).online_gain == 0.0
    env = gym.make(LINE, **dict(controller_options(trained, LINE), speed_kmh=300.0, **SHORT))
    trained.fit(env)
    assert isinstance(trained.schedule, AdaptiveLineSchedule) and trained.schedule.online_gain == 0.1
    assert isinstance(SB3Controller(PRETRAINED_LINE_V2).fit(env).schedule, LineFeedforwardSchedule)
    env.close()
    cfg["residual"]["online_gain"] = -1
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(ValueError, match=r"config.yaml: residual.online_gain must be a non-negative number") as exc:
        SB3Controller(run / "model.policy.pt")
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("extra, msg", [
    (["--controllers", "pretrained-line,no-such-controller"], "no-such-controller"),
    (["--controllers", "pretrained-line,pretrained-line"], "--controllers must be distinct"),
    (["--controllers", "pretrained-line", "--residual-gains", "1"], "give one of them")])
def test_the_residual_study_refuses_bad_controllers_in_one_line(extra, msg, tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    r = subprocess.run([sys.executable, str(root / "studies" / "residual_base.py"), *extra,
                        "--out", str(tmp_path / "o.json")], capture_output=True, text=True, cwd=root)
    last = r.stderr.strip().splitlines()[-1]
    assert r.returncode == 2 and msg in last and last.startswith("residual_base.py: error:"), r.stderr
    assert not (tmp_path / "o.json").exists()
