"""The feedforward schedule and the residual wrapper (the structure of the shipped controller)."""

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium.utils.env_checker import check_env

import cpvt_env  # noqa: F401
from cpvt_agents import FeedforwardController, SB3Controller
from cpvt_agents.evaluate_episode import run_episode
from cpvt_agents.feedforward import FeedforwardSchedule
from cpvt_agents.residual import ResidualWrapper

KW = {"first_span": 5, "last_span": 5}


def _obs(speed_kmh: float, phase: float) -> np.ndarray:
    o = np.zeros(9, np.float32)
    o[6], o[7], o[8] = speed_kmh / 400.0, np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)
    return o


def _toy_schedule(lead_s: float = 0.0) -> FeedforwardSchedule:
    phi = np.arange(240) / 240
    return FeedforwardSchedule([250.0, 300.0], [30 * np.sin(2 * np.pi * phi), 60 * np.sin(2 * np.pi * phi)],
                               span_m=60.0, lead_s=lead_s, max_force_N=100.0)


def test_schedule_interpolates_in_speed_and_phase(tmp_path):
    s = _toy_schedule()
    assert s.command_N(_obs(250.0, 0.25)) == pytest.approx(30.0, rel=1e-6)
    assert s.command_N(_obs(300.0, 0.25)) == pytest.approx(60.0, rel=1e-6)
    assert s.command_N(_obs(275.0, 0.25)) == pytest.approx(45.0, rel=1e-6)  # halfway in speed
    assert s.command_N(_obs(400.0, 0.25)) == pytest.approx(60.0, rel=1e-6)  # outside: nearest table
    assert s.command_N(_obs(100.0, 0.25)) == pytest.approx(30.0, rel=1e-6)
    assert s.command_N(_obs(275.0, 0.25)) == pytest.approx(45.0, rel=1e-6)  # the per-speed cache follows the speed
    with pytest.raises(ValueError):
        s.tables[0, 0] = 1.0  # read-only: the cached rows cannot go stale
    assert s.command_N(_obs(300.0, 0.25 + 0.5 / 240)) == pytest.approx(60 * 0.5 * (
        np.sin(2 * np.pi * 60 / 240) + np.sin(2 * np.pi * 61 / 240)), rel=1e-6)  # between bins: linear
    s.save(tmp_path / "s.npz")
    t = FeedforwardSchedule.load(tmp_path / "s.npz")
    assert np.array_equal(t.tables, s.tables) and t.lead_s == s.lead_s
    with pytest.raises(ValueError, match="speeds must increase"):
        FeedforwardSchedule([300.0, 250.0], s.tables, 60.0, 0.0, 100.0)


def test_schedule_at_a_grid_speed_is_the_fitted_table():
    """A one-speed schedule fitted by ``fit_grid`` commands what the controller it wraps commands."""
    make = lambda s: gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=s, final_metrics=False, **KW)  # noqa: E731
    sched = FeedforwardSchedule.fit_grid(make, [300.0], seed=1000, iterations=2)
    ff = FeedforwardController(iterations=2).fit(make(300.0), seed=1000)
    for phase in np.linspace(0, 1, 17):
        assert sched.predict(_obs(300.0, phase))[0] == pytest.approx(ff.predict(_obs(300.0, phase))[0], abs=1e-6)


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped")
def test_residual_wrapper_adds_scaled_correction_and_checks_input():
    env = ResidualWrapper(gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, **KW), _toy_schedule(), 0.3)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (10,) and env.observation_space.contains(obs)
    u_ff = float(obs[-1])
    _, _, _, _, info = env.step(np.array([0.5], np.float32))
    assert info["feedforward_action"] == u_ff and info["residual_action"] == 0.5
    # the env received u_ff + 0.3 * 0.5 (as float32), the actuator's command
    assert env.unwrapped.sim.actuators.buf.max() == pytest.approx(100 * np.float32(u_ff + 0.15), rel=1e-6)
    env.step(np.array([3.0], np.float32))
    assert env.step(np.array([0.0], np.float32))[4]["residual_clipped"] == 1
    with pytest.raises(ValueError, match="residual action must be one finite number"):
        env.step(np.array([np.nan], np.float32))
    with pytest.raises(ValueError, match="residual scale"):
        ResidualWrapper(env.unwrapped, _toy_schedule(), 0.0)
    with pytest.raises(ValueError, match="schedule fitted for max_force_N 100"):
        ResidualWrapper(gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, actuator="harsh", **KW),
                        _toy_schedule(), 0.3)


def test_residual_training_end_to_end(tmp_path):
    """``cpvt train`` with a residual section fits the schedule, trains, and the saved model
    acts in the plain env exactly as the wrapped policy acted in training."""
    from cpvt_train.train import train

    cfg = {"algo": "td3", "env_id": "cpvt_env/ActivePantograph-v0",
           "env_kwargs": {"speed_kmh": 300.0, "final_metrics": False, **KW},
           "residual": {"speeds_kmh": [290.0, 310.0], "scale": 0.3, "fit_iterations": 2},
           "n_envs": 1, "vec_env": "dummy", "normalize_obs": True, "n_timesteps": 400, "policy": "MlpPolicy",
           "hyperparams": {"learning_starts": 100, "batch_size": 32, "noise_type": "normal", "noise_std": 0.1},
           "policy_kwargs": {"net_arch": [16, 16]}, "eval_freq": 1000, "eval_episodes": 1, "checkpoint_freq": 1000}
    p = tmp_path / "td3_res.yaml"
    p.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "run"
    model = train(str(p), out=str(out), progress=False)
    assert (out / "feedforward_schedule.npz").is_file()
    ctrl = SB3Controller(model)
    assert ctrl.schedule is not None and ctrl.scale == 0.3
    plain = gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, **KW)
    wrapped = ResidualWrapper(gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, **KW),
                              str(out / "feedforward_schedule.npz"), 0.3)
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    vn = VecNormalize.load(str(out / "vecnormalize.pkl"), DummyVecEnv([lambda: wrapped]))
    o_plain, _ = plain.reset(seed=4)
    o_wrap, _ = wrapped.reset(seed=4)
    for _ in range(30):
        a_plain = ctrl.predict(o_plain)
        r, _ = ctrl.model.predict(vn.normalize_obs(o_wrap), deterministic=True)
        o_plain, *_ = plain.step(a_plain)
        o_wrap, *_, info = wrapped.step(r)
        assert np.array_equal(o_plain, o_wrap[:-1])
    assert np.isfinite(run_episode(plain, ctrl, 3)["metrics"]["std_N"])


def _train_cfg(tmp_path, **over):
    cfg = {"algo": "td3", "env_id": "cpvt_env/ActivePantograph-v0",
           "env_kwargs": {"speed_kmh": 300.0, "final_metrics": False, **KW},
           "residual": {"speeds_kmh": [290.0, 310.0], "scale": 0.3, "fit_iterations": 1},
           "n_envs": 1, "vec_env": "dummy", "normalize_obs": True, "n_timesteps": 200, "policy": "MlpPolicy",
           "hyperparams": {"learning_starts": 100}, "eval_freq": 1000, "eval_episodes": 1, "checkpoint_freq": 1000}
    for k, v in over.items():
        cfg[k] = v
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(cfg))
    return str(p)


@pytest.mark.parametrize("over, fragment", [
    ({"residual": {"speeds_kmh": [310.0, 320.0], "scale": 0.3}}, "residual.speeds_kmh (310..320) must cover"),
    ({"residual": {"speeds_kmh": [290.0, 310.0], "scale": 5.0}}, "residual.scale: must be <= 2"),
    ({"hyperparams": {"noise_type": "pink"}}, "hyperparams.noise_type must be normal or ornstein-uhlenbeck"),
    ({"hyperparams": {"noise_type": "normal", "noise_std": -1}}, "hyperparams.noise_std must be a positive"),
    ({"algo": "ppo", "hyperparams": {"noise_type": "normal"}}, "PPO takes no action noise"),
    ({"env_kwargs": {"speed_kmh": 300.0, "reward_filter_hz": -1.0}}, "env_kwargs: reward_filter_hz must be"),
])
def test_train_config_errors_are_one_line(over, fragment, tmp_path, capsys):
    from cpvt_env.cli import main

    assert main(["train", "--config", _train_cfg(tmp_path, **over), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and err.count("\n") == 0


def test_resume_without_schedule_and_missing_files_are_reported(tmp_path, capsys, monkeypatch):
    from cpvt_env.cli import main

    assert main(["train", "--config", _train_cfg(tmp_path), "--resume", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "has no feedforward_schedule.npz" in capsys.readouterr().err
    import cpvt_agents.registry as reg

    monkeypatch.setattr(reg, "PRETRAINED", tmp_path / "nowhere" / "model.zip")
    with pytest.raises(FileNotFoundError, match="pretrained model missing"):
        reg.make_controller("pretrained")
    # a residual model without its schedule beside it
    d = tmp_path / "res"
    d.mkdir()
    import shutil

    for f in ("model.policy.pt", "model.json", "model.norm.npz", "config.yaml"):
        shutil.copy(reg.Path(__file__).resolve().parents[1] / "agents" / "pretrained" / f, d / f)
    with pytest.raises(FileNotFoundError, match="needs feedforward_schedule.npz beside it"):
        SB3Controller(d / "model.zip")
