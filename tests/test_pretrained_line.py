"""The shipped line controllers (agents/pretrained_line*): safe files, small, and working on test lines."""

import gymnasium as gym
import numpy as np
import pytest

import cpvt_env  # noqa: F401  (registers the ids)
from cpvt_agents import PassiveController, make_controller
from cpvt_agents.evaluate_episode import run_episode
from cpvt_agents.registry import (PRETRAINED_LINE, PRETRAINED_LINE_V1, PRETRAINED_LINE_V2, PRETRAINED_LINE_V3,
                                  PRETRAINED_LINE_V4)

LINE = "cpvt_env/ActivePantographLine-v0"
pytestmark = pytest.mark.skipif(not PRETRAINED_LINE.is_file(), reason="no shipped line controller")


@pytest.mark.parametrize("model", [PRETRAINED_LINE_V4, PRETRAINED_LINE_V3, PRETRAINED_LINE_V2, PRETRAINED_LINE_V1])
def test_shipped_files_are_data_and_small(model):
    files = sorted(p.name for p in model.parent.iterdir())
    assert not [f for f in files if f.endswith((".pkl", ".zip"))]  # no pickle
    assert {"model.policy.pt", "model.json", "model.norm.npz", "config.yaml", "feedforward_schedule.npz"} <= set(files)
    assert sum(p.stat().st_size for p in model.parent.iterdir()) < 5 * 2**20


def test_runs_on_a_test_line_and_beats_passive():
    from cpvt_train.benchmark import controller_options

    ctrl = make_controller("pretrained-line-v3", env_id=LINE)
    opts = ctrl.env_options()
    assert opts.get("span_length") is True and "actuator_ranges" not in opts and "odometry_error_pct" not in opts
    assert opts["line"] == ["realistic", "ideal"] and opts["wave_speed_ratio"] is True  # trained on the mix
    env = gym.make(LINE, **dict(controller_options(ctrl, LINE), line="realistic", episode_m=300.0,
                                line_length_m=2000.0, run_in_m=100.0))
    ctrl.fit(env)
    reset = {"line_seed": 1_000_000, "speed_kmh": 300.0}
    passive = run_episode(env, PassiveController(), 1_000_000, reset)["metrics"]
    a = run_episode(env, ctrl, 1_000_000, reset)
    b = run_episode(env, ctrl, 1_000_000, reset)
    assert np.array_equal(a["command_N"], b["command_N"])  # deterministic
    assert a["metrics"]["std_N"] < 0.8 * passive["std_N"], (a["metrics"]["std_N"], passive["std_N"])
    assert a["metrics"]["loss_pct"] == 0.0


def test_on_a_catenary_env_its_schedule_is_refitted_there():
    """A line schedule's tables belong to the realistic line's catenary: on the EN 50318
    catenary env, fit() refits them on that env's training draws (the policy kept), which
    makes the controller better than passive there; on the line env nothing is refitted."""
    from cpvt_train.benchmark import controller_options

    ctrl = make_controller("pretrained-line-v2")  # trained on realistic lines only: one schedule
    env = gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0,
                   **controller_options(ctrl, "cpvt_env/ActivePantograph-v0"))
    shipped = ctrl.schedule
    ctrl.fit(env, seed=1000)
    assert ctrl.schedule is not shipped and list(ctrl.schedule.speeds) == [300.0]
    passive = run_episode(env, PassiveController(), 1_000_000)["metrics"]["std_N"]
    assert run_episode(env, ctrl, 1_000_000)["metrics"]["std_N"] < 0.9 * passive
    line_env = gym.make(LINE, **dict(ctrl.env_options(), episode_m=100.0, line_length_m=2000.0, run_in_m=50.0))
    ctrl.fit(line_env)
    assert ctrl.schedule is shipped


def test_the_mix_model_uses_each_catenarys_tables():
    """The mix model (v3) carries one schedule per catenary of its mix: on a realistic line it plays
    the Re330-like member as shipped; on the EN 50318 catenary env it refits its tables there
    (LineScheduleSet.refit: the member of that env's catenary) and beats passive."""
    from cpvt_agents.line_schedule import LineScheduleSet
    from cpvt_train.benchmark import controller_options

    ctrl = make_controller("pretrained-line-v3", env_id=LINE)
    shipped = ctrl.schedule
    assert isinstance(shipped, LineScheduleSet)
    line_env = gym.make(LINE, **dict(controller_options(ctrl, LINE), line="realistic", episode_m=100.0,
                                     line_length_m=2000.0, run_in_m=50.0))
    ctrl.fit(line_env)
    assert sorted(shipped.catenaries) == ["en50318", "re330_like"]
    assert ctrl.schedule is shipped.member("re330_like")
    env = gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0,
                   **controller_options(ctrl, "cpvt_env/ActivePantograph-v0"))
    ctrl.fit(env, seed=1000)
    assert list(ctrl.schedule.speeds) == [300.0]
    passive = run_episode(env, PassiveController(), 1_000_000)["metrics"]["std_N"]
    assert run_episode(env, ctrl, 1_000_000)["metrics"]["std_N"] < 0.8 * passive


def test_each_line_model_keeps_the_target_it_was_trained_with():
    """v3 and v2 were trained on the quasi-static target (its config says so); v1 was trained
    before that default and its run's config has no target_force_N, so on the line env it keeps
    the fixed 120 N it was trained with. On a catenary env a line model meets that env's default
    (passive_mean), as before."""
    from cpvt_train.benchmark import controller_options

    for name, target in (("pretrained-line-v3", "quasi_static"), ("pretrained-line-v2", "quasi_static"),
                         ("pretrained-line-v1", 120.0)):
        ctrl = make_controller(name, env_id=LINE)
        assert ctrl.env_id == LINE
        assert ctrl.env_options()["target_force_N"] == target
        assert controller_options(ctrl, LINE)["target_force_N"] == target
        assert "target_force_N" not in controller_options(ctrl, "cpvt_env/ActivePantograph-v0")
