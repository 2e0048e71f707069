"""Gymnasium environment: API checks, determinism, equivalence with cpvt simulate, vector envs."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import cpvt_env  # noqa: F401  (registers the ids)

FAST = dict(first_span=5, last_span=5, final_metrics=False)


def make(env_id="cpvt_env/ActivePantograph-v0", **kw):
    return gym.make(env_id, **kw)


@pytest.mark.parametrize("kw", [
    dict(speed_kmh=300.0),
    dict(speed_kmh=(250.0, 320.0), actuator="harsh", preview_m=(5.0, 10.0)),
    dict(speed_kmh=280.0, preview_m=(2.0,), section_progress=True, position_error_m=0.2),
    dict(speed_kmh=250.0, actuator="ideal", actuator_stage=1, target_force_N="static_uplift"),
])
def test_gymnasium_and_sb3_check_env(kw):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = make(**kw, **FAST)
    gym_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=True)


def test_cpvt_id_check_env():
    env = make("cpvt_env/ActivePantographCPVT-v0", speed_kmh=300.0, track_class=(3, 6), **FAST)
    gym_check_env(env.unwrapped, skip_render_check=True)


def rollout(env, seed, policy=lambda o, k: np.array([0.3 * np.sin(0.1 * k)], np.float32)):
    obs, _ = env.reset(seed=seed)
    out, k = [obs], 0
    while True:
        obs, r, term, trunc, info = env.step(policy(obs, k))
        out.append(np.append(obs, r))
        k += 1
        if term or trunc:
            return np.array(out[1:]), info


def test_same_seed_same_trajectory_different_seed_differs():
    env = make(speed_kmh=(250.0, 320.0), **FAST)
    a, _ = rollout(env, 3)
    b, _ = rollout(env, 3)
    c, _ = rollout(env, 4)
    assert np.array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_zero_action_reproduces_simulate():
    """A zero-action episode is the passive run; its final metrics come from a run-out of
    0.29 s (the analysis filter's settling to 1e-6, run_out_steps) instead of the rest of
    the line, and agree with cpvt simulate within 1e-7, relative or absolute (measured: 1e-9 relative)."""
    env = make(speed_kmh=300.0)
    _, info = rollout(env, 0, policy=lambda o, k: np.zeros(1, np.float32))
    ref = cpvt_env.simulate("en50318", "en50318", 300.0).metrics
    assert info["metrics"].keys() == ref.keys()
    for k, v in ref.items():
        assert info["metrics"][k] == pytest.approx(v, rel=1e-7, abs=1e-9), k
    sim = env.unwrapped.sim
    assert sim.total_steps - sim.steps_done > 2000  # the rest of the line (~2600 steps) is not simulated


def test_observation_inside_bounds_and_actions_checked():
    env = make(speed_kmh=320.0, actuator="harsh", **FAST)
    obs_all, _ = rollout(env, 1, policy=lambda o, k: np.array([np.sign(np.sin(0.3 * k))], np.float32))
    assert np.abs(obs_all[:, :-1]).max() < 20.0  # bounds are +-100: far away
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan], np.float32))
    _, _, _, _, info = env.step(np.array([3.0], np.float32))
    assert info["action_clipped"] == 1
    assert set(info["reward_terms"]) == {"force", "loss", "effort"}


def test_section_progress_runs_from_zero_to_one():
    env = make(speed_kmh=300.0, preview_m=(3.0,), section_progress=True, **FAST)
    obs0, _ = env.reset(seed=0)
    assert obs0.shape == (11,) and obs0[-1] == 0.0
    obs_all, _ = rollout(env, 0)
    p = obs_all[:, -2]  # the last column of rollout() is the reward
    assert np.all(np.diff(p) > 0) and p[-1] == pytest.approx(1.0, abs=1e-12)
    # 250 km/h: the section is not a whole number of control steps; the last value is still 1
    p = rollout(make(speed_kmh=250.0, section_progress=True, **FAST), 0)[0][:, -2]
    assert np.all(np.diff(p) > 0) and p.max() == 1.0 and p[-2] < 1.0
    with pytest.raises(ValueError, match="section_progress must be true or false"):
        make(speed_kmh=300.0, section_progress="false")


def test_reward_filter_is_a_causal_lowpass_of_every_physics_step():
    from scipy.signal import butter, sosfilt, sosfilt_zi

    env = make(speed_kmh=300.0, reward_filter_hz=20.0, **FAST)
    sos = butter(2, 20.0, fs=1000.0, output="sos")
    for episode in range(2):  # the filter restarts at rest on the new episode's force
        env.reset(seed=episode)
        k0 = env.unwrapped.sim.steps_done
        used = [env.step(np.array([0.2 * np.sin(0.3 * k)], np.float32))[4]["reward_force_N"] for k in range(40)]
        f = env.unwrapped.sim.contact_force_history(k0 - 1)  # the force at reset, then every physics step
        y, _ = sosfilt(sos, f[1:], zi=sosfilt_zi(sos) * f[0])
        assert np.allclose(used, y[env.unwrapped.n_sub - 1::env.unwrapped.n_sub], rtol=1e-12, atol=1e-9)
    raw = make(speed_kmh=300.0, **FAST)
    raw.reset(seed=0)
    assert raw.step(np.zeros(1, np.float32))[4]["reward_force_N"] == raw.unwrapped.sim.state.c_lam[0]
    for bad in (900.0, True, -5.0, "20"):
        with pytest.raises(ValueError, match="reward_filter_hz"):
            make(speed_kmh=300.0, reward_filter_hz=bad)


def test_control_dt_and_render_fps():
    env = make(speed_kmh=300.0, control_hz=100.0, **FAST)
    assert env.unwrapped.control_dt == pytest.approx(0.01)
    assert env.unwrapped.metadata["render_fps"] == 100
    with pytest.raises(ValueError, match="must divide the physics rate"):
        make(speed_kmh=300.0, control_hz=300.0, **FAST)


def test_subproc_matches_dummy_vec_env():
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    def fns():
        return [lambda: gym.make("cpvt_env:cpvt_env/ActivePantograph-v0", speed_kmh=(260.0, 320.0), **FAST)
                for _ in range(2)]

    out = []
    for cls in (DummyVecEnv, SubprocVecEnv):
        venv = cls(fns())
        venv.seed(11)
        obs = [np.concatenate([venv.reset(), np.zeros((2, 1))], axis=1)]
        for k in range(40):
            o, r, d, _ = venv.step(np.full((2, 1), 0.2 * np.sin(0.2 * k), np.float32))
            # DummyVecEnv buffers rewards as float32, SubprocVecEnv passes float64: compare as float32
            obs.append(np.concatenate([o, r.astype(np.float32)[:, None]], axis=1))
        venv.close()
        out.append(np.array(obs))
    assert np.array_equal(out[0], out[1])


def test_render_rgb_array():
    env = make(speed_kmh=300.0, render_mode="rgb_array", **FAST)
    env.reset(seed=0)
    env.step(np.zeros(1, np.float32))
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8


def test_catenary_perturbation_makes_spans_non_identical():
    env = make(speed_kmh=300.0, catenary_perturbation={"span_length_pct": 2, "dropper_shift_m": 0.2,
                                                        "tension_pct": 3, "steady_arm_pct": 20}, **FAST)
    env.reset(seed=1)
    x1 = env.unwrapped.system.cat.x[env.unwrapped.system.cat.support_nodes].copy()
    t1 = env.unwrapped.system.catenary_cfg["contact_wire"]["tension_N"]
    env.reset(seed=2)
    x2 = env.unwrapped.system.cat.x[env.unwrapped.system.cat.support_nodes]
    spans = np.diff(x2)
    assert not np.allclose(np.diff(x1), 60.0) and not np.array_equal(x1, x2)
    assert np.all(np.abs(spans / 60.0 - 1) <= 0.02 + 1e-12)
    assert abs(t1 / 20000.0 - 1) <= 0.03 + 1e-12
    with pytest.raises(ValueError, match="catenary_perturbation keys"):
        make(speed_kmh=300.0, catenary_perturbation={"sag": 1}, **FAST)


def test_irregular_span_config_rules(tmp_path):
    import yaml

    from cpvt_env import ConfigError
    from cpvt_env.config import load_config

    cfg = load_config("catenary", "en50318")
    cfg.pop("_source")
    cfg["irregular_spans"] = {"span_lengths_m": [60.0] * 9}
    p = tmp_path / "c.yaml"
    p.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError, match="irregular_spans.span_lengths_m needs 10 values, got 9"):
        load_config("catenary", str(p))
    cfg["irregular_spans"] = {"dropper_shifts_m": [6.0] + [0.0] * 89}
    p.write_text(yaml.safe_dump(cfg))
    with pytest.raises(ConfigError, match="droppers of span 1 leave their span or change order"):
        load_config("catenary", str(p))


def test_cpvt_env_actuator_follows_the_delay_and_lag_law():
    """Both ids run the actuator inside the compiled driver; on the CPVT id the force history
    is the command history through the delay line and the exact first-order lag."""
    env = make("cpvt_env/ActivePantographCPVT-v0", speed_kmh=300.0, actuator="harsh", track_class=3,
               **dict(FAST, final_metrics=True))
    pol = lambda o, k: np.array([np.sin(0.3 * k)], np.float32)  # noqa: E731
    _, info = rollout(env, 5, pol)
    u = env.unwrapped
    cmds = np.repeat(info["command_N_history"], u.n_sub)
    nd = int(round(u.actuator["delay_s"] / u.system.dt))
    a = 1.0 - np.exp(-u.system.dt / u.actuator["lag_s"])
    f, ref = 0.0, []
    for c in np.concatenate([np.zeros(nd), cmds])[: len(cmds)]:
        f += a * (c - f)
        ref.append(f)
    assert np.array_equal(info["actuator_force_N_history"], np.array(ref))


def test_reset_options_speed_and_track():
    env = make("cpvt_env/ActivePantographCPVT-v0", speed_kmh=(250.0, 320.0), **FAST)
    _, info = env.reset(seed=3, options={"speed_kmh": 260.0, "track_class": 2, "track_seed": 11})
    u = env.unwrapped
    assert info["speed_kmh"] == 260.0 and u._episode_track == {"track_class": 2, "seed": 11}
    with pytest.raises(ValueError, match="track_class must be a whole number in 1..6"):
        env.reset(options={"track_class": 9})
    with pytest.raises(ValueError, match="reset options: unknown"):
        env.reset(options={"speed": 260.0})
    with pytest.raises(ValueError, match="needs the CPVT id"):
        make(speed_kmh=300.0, **FAST).reset(options={"track_seed": 1})
