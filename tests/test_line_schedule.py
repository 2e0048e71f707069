"""The line-indexed ILC schedule over speeds, and the residual wrapper on the line env."""

import gymnasium as gym
import numpy as np
import pytest

import cpvt_env  # noqa: F401  (registers the ids)
from cpvt_agents.line_feedforward import LineFeedforwardController
from cpvt_agents.line_schedule import LineFeedforwardSchedule, load_schedule
from cpvt_agents.residual import ResidualWrapper

SHORT = dict(line="realistic", episode_m=150.0, line_length_m=2000.0, run_in_m=50.0, span_length=True,
             final_metrics=False)


@pytest.fixture(scope="module")
def schedule():
    make = lambda v: gym.make("cpvt_env/ActivePantographLine-v0", speed_kmh=v, **SHORT)  # noqa: E731
    return LineFeedforwardSchedule.fit_grid(make, [250.0, 300.0], seed=0, iterations=2)


def _obs(env, seed, speed):
    obs, _ = env.reset(seed=seed, options={"speed_kmh": speed})
    out = [obs]
    for _ in range(60):
        obs, *_ = env.step(np.zeros(1, np.float32))
        out.append(obs)
    return out


def test_schedule_interpolates_in_speed_and_saves(schedule, tmp_path):
    """At a grid speed the schedule is that speed's controller; between, the linear blend of the
    two; outside, the nearest; the .npz round trip (no pickle) gives the same commands."""
    env = gym.make("cpvt_env/ActivePantographLine-v0", speed_kmh=(250.0, 300.0), **SHORT)
    c250, c300 = schedule.controllers
    assert not np.array_equal(c250.tables, c300.tables)
    for obs in _obs(env, 3, 275.0):
        want = 0.5 * c250.command_N(obs) + 0.5 * c300.command_N(obs)
        assert schedule.command_N(obs) == pytest.approx(want, abs=1e-9)
    for obs in _obs(env, 4, 250.0)[::10]:
        assert schedule.command_N(obs) == c250.command_N(obs)
    p = tmp_path / "s.npz"
    schedule.save(p)
    again = load_schedule(p)
    assert isinstance(again, LineFeedforwardSchedule)
    for obs in _obs(env, 5, 290.0)[::5]:
        assert again.command_N(obs) == schedule.command_N(obs)
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    from cpvt_env.errors import InputError

    with pytest.raises(InputError, match="not a readable"):
        load_schedule(tmp_path / "bad.npz")


def test_residual_wrapper_on_lines(schedule):
    """The policy's observation is the env's plus the schedule's command; the env gets
    clip(u_ff + scale * a); a layout without span_length where the schedule reads it is refused."""
    env = gym.make("cpvt_env/ActivePantographLine-v0", speed_kmh=300.0, **SHORT)
    w = ResidualWrapper(env, schedule, scale=0.3)
    obs, _ = w.reset(seed=1)
    assert obs.shape == (env.observation_space.shape[0] + 1,)
    assert obs[-1] == pytest.approx(schedule.predict(obs[:-1])[0])
    for a in (0.5, -1.0, 0.0):
        u_ff = float(obs[-1])
        obs, _, _, _, info = w.step(np.array([a], np.float32))
        assert info["feedforward_action"] == pytest.approx(u_ff)
        assert info["actuator_force_N"] is not None
        assert env.unwrapped._cmd_hist[-1] == pytest.approx(100.0 * np.clip(u_ff + 0.3 * a, -1, 1), rel=1e-6)
    other = gym.make("cpvt_env/ActivePantographLine-v0", speed_kmh=300.0, **dict(SHORT, preview_m=[2.0]))
    with pytest.raises(ValueError, match="span_length"):
        ResidualWrapper(other, schedule)


def test_schedule_needs_matching_controllers():
    a = LineFeedforwardController(classes_m=[50.0, 60.0])
    b = LineFeedforwardController(classes_m=[50.0, 65.0])
    with pytest.raises(ValueError, match="same classes"):
        LineFeedforwardSchedule([250.0, 300.0], [a, b])
    with pytest.raises(ValueError, match="speeds must increase"):
        LineFeedforwardSchedule([300.0, 250.0], [a, a])


def test_controller_names_on_the_line_env_and_training_only_options(tmp_path):
    """make_controller picks the line variants on the line env; a line model's randomised
    training options never reach its scoring env."""
    from cpvt_agents import make_controller
    from cpvt_agents.feedforward import FeedforwardController
    from cpvt_agents.line_feedforward import AdaptiveLineFeedforward
    from cpvt_agents.sb3 import SB3Controller

    line = "cpvt_env/ActivePantographLine-v0"
    assert type(make_controller("feedforward", env_id=line)) is LineFeedforwardController
    assert type(make_controller("feedforward-adaptive", env_id=line)) is AdaptiveLineFeedforward
    assert make_controller("feedforward+pid", env_id=line).kp == 0.1
    assert type(make_controller("feedforward")) is FeedforwardController
    assert (make_controller("pid", env_id=line).kp, make_controller("pid", env_id=line).kd) == (0.2, 0.025)
    assert (make_controller("pid").kp, make_controller("pid").kd) == (0.05, 0.05)
    with pytest.raises(ValueError, match="line env only"):
        make_controller("feedforward-adaptive")
    kept = {"preview_m": [2.0], "span_length": True, "section_progress": True}
    drawn = {"actuator_ranges": {"lag_s": [0.0, 0.02]}, "odometry_error_pct": 0.1, "balise_spacing_m": 500.0,
             "position_error_m": 0.1, "speed_kmh": [200.0, 330.0], "final_metrics": False, "line_seeds": [0, 9]}
    ctrl = SB3Controller.__new__(SB3Controller)
    ctrl.env_kwargs = dict(kept, **drawn)
    assert ctrl.env_options() == kept


def test_catenary_env_render_modes_still_reach_gymnasium():
    env = gym.make("cpvt_env/ActivePantograph-v0", render_mode="rgb_array")
    assert env.unwrapped.render_mode == "rgb_array"
    with pytest.raises(ValueError, match="line env's options apply: catenary") as e:
        gym.make("cpvt_env/ActivePantograph-v0", line="ideal", catenary="en50318")
    assert "\n" not in str(e.value)


def _resumable_run(tmp_path, config: dict):
    """A run folder with ``config`` as its config.yaml and one complete (empty) checkpoint."""
    import yaml

    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "rl_model_10_steps.complete.json").write_text('{"files": []}')
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    return run


def test_resuming_a_line_run_from_before_the_quasi_static_default(tmp_path):
    """A line run whose config.yaml has no target_force_N trained on the fixed 120 N of then:
    it resumes with a config that pins 120 N, and a config on another target is refused in one
    line that names the option."""
    from cpvt_train.config import load_train_config
    from cpvt_env.errors import ConfigError
    from cpvt_train.train import _check_resume

    cfg = load_train_config("td3_residual_line")  # pins target_force_N: 120.0
    old = {k: v for k, v in cfg.items() if k != "_source"}
    old["env_kwargs"] = {k: v for k, v in cfg["env_kwargs"].items() if k != "target_force_N"}
    run = _resumable_run(tmp_path, old)
    assert _check_resume(cfg, "cfg", run).name == "rl_model_10_steps"
    other = dict(cfg, env_kwargs=dict(cfg["env_kwargs"], target_force_N="quasi_static"))
    with pytest.raises(ConfigError, match=r"env_kwargs differs .*\(in target_force_N\)") as e:
        _check_resume(other, "cfg", run)
    assert "\n" not in str(e.value)


def test_residual_wrapper_base_learns_online(schedule):
    """With online_gain the base under the policy is an AdaptiveLineSchedule started afresh each
    episode: its commands are those of one run alongside on the same observations, they leave
    the fixed schedule's once a span has been learned, and a reset goes back to the fixed tables."""
    from cpvt_agents.line_schedule import AdaptiveLineSchedule

    env = gym.make("cpvt_env/ActivePantographLine-v0", speed_kmh=300.0, **SHORT)
    w = ResidualWrapper(env, schedule, scale=0.3, online_gain=0.1)
    for episode in range(2):
        ref = AdaptiveLineSchedule(schedule, 0.1)
        obs, _ = w.reset(seed=7)
        assert obs[-1] == ref.predict(obs[:-1])[0]
        assert obs[-1] == pytest.approx(schedule.predict(obs[:-1])[0])  # the fixed tables at the start
        apart = 0
        for k in range(400):
            obs, _, term, trunc, info = w.step(np.array([0.3 * np.sin(0.05 * k)], np.float32))
            assert obs[-1] == ref.predict(obs[:-1])[0]
            apart += obs[-1] != schedule.predict(obs[:-1])[0]
            if term or trunc:
                break
        assert apart > 0, "the base never learned"
    with pytest.raises(ValueError, match="online_gain"):
        ResidualWrapper(env, schedule, online_gain=-0.1)


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped")
def test_batched_online_base_equals_one_env_per_wrapper(schedule):
    """Training's batched wrapper with online_gain gives each sub-env its own learning base,
    started afresh at its auto-reset: the rollout equals one ResidualWrapper per env."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecMonitor

    from cpvt_agents.residual import ResidualVecEnvWrapper
    from cpvt_env.envs.line_env import ActivePantographLineEnv
    from cpvt_env.envs.sb3_vec import BatchedVecEnv

    kw = dict(SHORT, speed_kmh=[260.0, 300.0], episode_m=60.0)
    dummy = make_vec_env("cpvt_env/ActivePantographLine-v0", n_envs=2, env_kwargs=kw, wrapper_class=ResidualWrapper,
                         wrapper_kwargs={"schedule": schedule, "scale": 0.3, "online_gain": 0.1})
    batched = ResidualVecEnvWrapper(VecMonitor(BatchedVecEnv(2, env_class=ActivePantographLineEnv, **kw)), schedule,
                                    0.3, online_gain=0.1)
    fixed = ResidualVecEnvWrapper(VecMonitor(BatchedVecEnv(2, env_class=ActivePantographLineEnv, **kw)), schedule,
                                  0.3)
    out = []
    for venv in (dummy, batched, fixed):
        venv.seed(3)
        obs, rng, dones, terms = [venv.reset()], np.random.default_rng(0), [], []
        for _ in range(400):
            o, _, d, infos = venv.step(rng.uniform(-1, 1, (2, 1)).astype(np.float32))
            obs.append(o)
            dones.append(d)
            terms += [np.asarray(inf["terminal_observation"]) for i, inf in enumerate(infos) if d[i]]
        out.append((np.array(obs), np.array(dones), terms))
    (a, da, ta), (b, db, tb), (f, _, _) = out
    assert da.sum() >= 2  # episodes ended inside the rollout: the auto-reset's fresh base is compared
    assert not np.array_equal(a[:, :, -1], f[:, :, -1])  # the base learned: its commands left the fixed tables
    np.testing.assert_array_equal(da, db)
    np.testing.assert_array_equal(a, b)
    assert len(ta) == len(tb) and all(np.array_equal(x, y) for x, y in zip(ta, tb))


def test_resuming_a_residual_run_from_before_online_gain(tmp_path):
    """A run whose residual section has no online_gain (older than the key) resumes with the same
    config; a config that asks for an on-line base is refused in one line naming the key."""
    from cpvt_env.errors import ConfigError
    from cpvt_train.config import load_train_config
    from cpvt_train.train import _check_resume

    cfg = load_train_config("td3_residual_line_qs")
    assert cfg["residual"]["online_gain"] is None
    old = {k: v for k, v in cfg.items() if k != "_source"}
    old["residual"] = {k: v for k, v in cfg["residual"].items() if k != "online_gain"}
    run = _resumable_run(tmp_path, old)
    assert _check_resume(cfg, "cfg", run).name == "rl_model_10_steps"
    online = dict(cfg, residual=dict(cfg["residual"], online_gain=0.1))
    with pytest.raises(ConfigError, match=r"residual differs .*\(in online_gain\)") as e:
        _check_resume(online, "cfg", run)
    assert "\n" not in str(e.value)
