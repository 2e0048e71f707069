"""Classical controllers and the SB3 pipeline end to end (short runs)."""

import json

import gymnasium as gym
import numpy as np
import pytest
import yaml

import cpvt_env  # noqa: F401
from cpvt_agents import FeedforwardController, PassiveController, PIDController, SB3Controller
from cpvt_agents.evaluate_episode import run_episode
from cpvt_env.cli import main


@pytest.fixture(scope="module")
def env300():
    return gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0)


@pytest.fixture(scope="module")
def passive300(env300):
    return run_episode(env300, PassiveController(), 7)["metrics"]


def test_feedforward_reduces_sigma(env300, passive300):
    """ILC feedforward with the default (realistic) actuator, fitted on other seeds:
    at least 30 % less sigma at 300 km/h (measured ~60 %), mean within 3 N, no contact loss."""
    ff = FeedforwardController().fit(env300, seed=1000)
    m = run_episode(env300, ff, 7)["metrics"]
    assert m["std_N"] < 0.7 * passive300["std_N"]
    assert abs(m["mean_N"] - passive300["mean_N"]) < 3.0
    assert m["loss_pct"] == 0.0
    assert ff.history[-1] < ff.history[0]  # the learning passes improve


def test_pid_stays_stable(env300, passive300):
    """Proportional feedback alone through the 10 ms lag and 5 ms delay amplifies the
    variation (sigma grows with the gain) but stays stable up to 16x a useful gain;
    the default PD (derivative = phase lead) reduces sigma by at least 10 % (measured ~25 %)."""
    for kp, limit in ((0.2, 1.05), (3.2, 1.5)):
        m = run_episode(env300, PIDController(kp=kp, kd=0.0).fit(env300), 7)["metrics"]
        assert np.isfinite(m["std_N"]) and m["std_N"] < limit * passive300["std_N"] and m["loss_pct"] == 0.0
    m = run_episode(env300, PIDController().fit(env300), 7)["metrics"]
    assert m["std_N"] < 0.9 * passive300["std_N"]
    assert abs(m["mean_N"] - passive300["mean_N"]) < 3.0


@pytest.mark.parametrize("algo, hp", [
    ("sac", {"learning_starts": 100, "buffer_size": 5000, "batch_size": 64}),
    ("td3", {"learning_starts": 100, "buffer_size": 5000, "batch_size": 64}),
    ("ppo", {"n_steps": 256, "batch_size": 64, "n_epochs": 2}),
])
def test_short_training_saves_loads_evaluates(algo, hp, tmp_path):
    from cpvt_train.train import train

    cfg = {"algo": algo, "env_id": "cpvt_env/ActivePantograph-v0",
           "env_kwargs": {"speed_kmh": 300.0, "first_span": 5, "last_span": 5, "final_metrics": False,
                          "preview_m": [3.0]},
           "n_envs": 1, "vec_env": "dummy", "normalize_obs": True, "n_timesteps": 600, "policy": "MlpPolicy",
           "hyperparams": hp, "policy_kwargs": {"net_arch": [16, 16]}, "eval_freq": 400, "eval_episodes": 1,
           "checkpoint_freq": 300}
    p = tmp_path / f"{algo}.yaml"
    p.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "run"
    model = train(str(p), out=str(out), progress=False)
    assert model.is_file() and (out / "vecnormalize.pkl").is_file() and (out / "config.yaml").is_file()
    assert any((out / "checkpoints").iterdir())
    ctrl = SB3Controller(model)
    env = gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, first_span=5, last_span=5, preview_m=(3.0,))
    m = run_episode(env, ctrl, 3)["metrics"]
    assert np.isfinite(m["std_N"])
    # resume continues from the latest complete checkpoint (the final state, 600 steps) up to the total
    train(str(p), timesteps=800, out=str(tmp_path / "run2"), resume=str(out), progress=False)
    assert (tmp_path / "run2" / "model.zip").is_file()
    assert json.loads((tmp_path / "run2" / "model.json").read_text())["num_timesteps"] >= 800  # PPO: whole rollouts


def test_pretrained_is_shipped_small_and_beats_passive(tmp_path, capsys):
    """The shipped residual policy (agents/pretrained/): small, self-contained, and at
    300 km/h on an evaluation seed it reduces sigma by at least 50 % (measured ~62 %),
    keeps the mean within 3 N, never loses contact and lowers the unfiltered sigma."""
    from cpvt_agents.registry import PRETRAINED

    files = sorted(PRETRAINED.parent.iterdir())
    names = {f.name for f in files}
    assert {"model.policy.pt", "model.json", "model.norm.npz", "config.yaml", "feedforward_schedule.npz"} <= names
    assert not any(n.endswith((".zip", ".pkl")) for n in names)  # shipped as data only: nothing to unpickle
    assert sum(f.stat().st_size for f in files) < 5 * 2**20
    code = main(["evaluate", "--controller", "pretrained", "--speeds", "300", "--episodes", "1", "--seed", "500",
                 "--out", str(tmp_path), "--json"])
    assert code == 0
    row = json.loads(capsys.readouterr().out)["rows"][0]
    assert row["std_reduction_pct"] >= 50.0 and abs(row["mean_N"] - row["passive_mean_N"]) < 3.0
    assert row["loss_pct"] == 0.0 and row["raw_std_N"] < row["passive_raw_std_N"]


def test_evaluate_cli_json(tmp_path, capsys):
    code = main(["evaluate", "--controller", "pid", "--speeds", "300", "--episodes", "1", "--out", str(tmp_path),
                 "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["controller"] == "pid" and out["env"] == "cpvt_env/ActivePantograph-v0"
    keys = {"speed_kmh", "track_class", "episodes", "passive_std_N", "std_N", "std_reduction_pct", "passive_mean_N",
            "mean_N", "max_N", "min_N", "loss_pct", "raw_std_N", "passive_raw_std_N", "actuator_rms_N",
            "actuator_hf_rms_N", "saturation_pct"}
    assert keys <= set(out["rows"][0])
    for f in ("evaluation.json", "evaluation.csv", "contact_force.png", "reduction_vs_speed.png"):
        assert (tmp_path / f).stat().st_size > 0


@pytest.mark.parametrize("argv, fragment", [
    (["--controller", "nope"], "unknown controller 'nope'"),
    (["--controller", "missing/model.zip"], "controller model not found"),
    (["--controller", "pid", "--env", "cpvt_env/ActivePantographCPVT-v0", "--track-classes", "0"],
     "--track-classes must be in 1..6"),
    (["--controller", "pretrained-line"], "pretrained-line: trained on generated lines"),
    (["--controller", "pid", "--env-kwargs", '{"line": "ideal"}'], "line: cpvt evaluate runs the catenary envs"),
])
def test_evaluate_cli_bad_input(argv, fragment, tmp_path, capsys):
    assert main(["evaluate", *argv, "--speeds", "300", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and err.count("\n") == 0
