"""Issue 12: model files that cannot run code, results never lost or spliced,
one-line errors (exit 2) for user errors, env options validated at construction."""

from __future__ import annotations

import json
import math
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import cpvt_env  # noqa: F401
from cpvt_env.cli import main

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "agents" / "pretrained"


def _one_line_err(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    return err


# ----------------------------------------------------------------------------- model files are data
class _Payload:
    """Unpickling this writes a marker file: stands for any code an attacker could run."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (Path.write_text, (Path(self.marker), "code ran"))


def test_crafted_pickle_is_refused_without_the_flag_and_no_code_runs(tmp_path, capsys):
    marker = tmp_path / "marker"
    payload = pickle.dumps(_Payload(marker))
    pickle.loads(payload)  # the payload is real: unpickling it runs code
    assert marker.is_file()
    marker.unlink()
    d = tmp_path / "model_dir"
    d.mkdir()
    (d / "vecnormalize.pkl").write_bytes(payload)
    (d / "model.zip").write_bytes(payload)
    code = main(["evaluate", "--controller", str(d / "model.zip"), "--speeds", "300", "--out", str(tmp_path / "o")])
    assert code == 2
    err = _one_line_err(capsys)
    assert "--trust-pickle" in err and "can run arbitrary code" in err
    assert not marker.exists()
    from cpvt_agents import make_controller
    from cpvt_agents.safe_model import UnsafeModelError

    with pytest.raises(UnsafeModelError):
        make_controller(str(d / "model.zip"))
    assert not marker.exists()


def test_shipped_model_loads_without_pickle_and_acts_as_the_pickled_model():
    """The safe form of the shipped controller gives, on 500 observations (two episodes and
    perturbed copies), the actions the pickled SB3 model and vecnormalize.pkl gave
    (tests/data/pretrained_reference_actions.npz, written from them at the conversion), to
    float32 rounding: bit for bit on the CPU that wrote them, while torch's float32 kernels
    for another instruction set (AVX2 against AVX-512) round differently, by up to 4.6e-7
    measured on an AMD EPYC without AVX-512. A wrong weight or normalisation statistic moves
    the actions by orders of magnitude more than the 1e-5 allowed."""
    from cpvt_agents import make_controller

    ref = np.load(ROOT / "tests" / "data" / "pretrained_reference_actions.npz")
    ctrl = make_controller("pretrained")
    got = np.array([ctrl.predict(o) for o in ref["obs"]])
    assert got.dtype == ref["actions"].dtype and got.shape == ref["actions"].shape
    assert np.abs(got - ref["actions"]).max() <= 1e-5
    # and no .zip or .pkl is needed: the controller was built from .pt / .json / .npz only
    assert not list(SHIPPED.glob("*.zip")) and not list(SHIPPED.glob("*.pkl"))


@pytest.mark.parametrize("victim, damage, fragment", [
    ("model.policy.pt", "truncate", "not a readable weights file"),
    ("model.norm.npz", "garbage", "not a readable normalisation file"),
    ("feedforward_schedule.npz", "truncate", "not a readable feedforward schedule"),
    ("model.json", "garbage", "not a readable model settings file"),
])
def test_damaged_model_files_are_one_line_errors(victim, damage, fragment, tmp_path, capsys):
    d = tmp_path / "m"
    shutil.copytree(SHIPPED, d)
    data = (d / victim).read_bytes()
    (d / victim).write_bytes(data[: len(data) // 2] if damage == "truncate" else b"\x00garbage" * 10)
    assert main(["evaluate", "--controller", str(d / "model.zip"), "--speeds", "300", "--out", str(tmp_path / "o")]) == 2
    assert fragment in _one_line_err(capsys)


# ----------------------------------------------------------------------------- outputs
def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    from cpvt_env.io import atomic_path, write_text

    p = tmp_path / "a.json"
    write_text(p, "old")
    with pytest.raises(RuntimeError):
        with atomic_path(p) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash while writing")
    assert p.read_text() == "old" and sorted(x.name for x in tmp_path.iterdir()) == ["a.json"]


IRR = ["irregularity", "--length", "50", "--dx", "0.5"]


def test_out_that_cannot_be_written_is_refused_before_the_work(tmp_path, capsys, monkeypatch):
    import cpvt_env.validation as val

    monkeypatch.setattr(val, "validate_en50318", lambda *a, **k: pytest.fail("work started"))
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["validate", "en50318", "--out", str(f)]) == 2
    assert "exists and is not a directory" in _one_line_err(capsys)
    assert main(["validate", "en50318", "--out", str(tmp_path / ("n" * 300))]) == 2
    assert "cannot write there" in _one_line_err(capsys)
    if os.geteuid() != 0:  # root writes into read-only directories
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        assert main(["validate", "en50318", "--out", str(ro / "x")]) == 2
        assert "cannot write there" in _one_line_err(capsys)


def test_out_with_another_runs_results_needs_overwrite_and_a_lock_refuses_a_second_writer(tmp_path, capsys):
    out = tmp_path / "irr"
    assert main([*IRR, "--out", str(out)]) == 0
    before = (out / "irregularity.csv").read_bytes()
    capsys.readouterr()
    assert main([*IRR, "--seed", "3", "--out", str(out)]) == 2
    assert "holds the results of a 'cpvt irregularity' run" in _one_line_err(capsys)
    assert (out / "irregularity.csv").read_bytes() == before
    assert main([*IRR, "--seed", "3", "--out", str(out), "--overwrite"]) == 0
    assert (out / "irregularity.csv").read_bytes() != before
    capsys.readouterr()
    # a live writer holds the lock: the second command refuses
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / ".cpvt.lock").write_text(json.dumps({"pid": holder.pid, "command": "evaluate"}))
        assert main([*IRR, "--out", str(out), "--overwrite"]) == 2
        assert f"another command (pid {holder.pid}) is writing there" in _one_line_err(capsys)
    finally:
        holder.kill()
        holder.wait()
    # its process gone, the lock is stale and taken over; and released afterwards
    assert main([*IRR, "--out", str(out), "--overwrite"]) == 0
    assert not (out / ".cpvt.lock").exists()


# ----------------------------------------------------------------------------- configs
@pytest.mark.parametrize("content, fragment", [
    (b"spans:\n  length_m: 65\xff\xfe\n", "not UTF-8 text"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "binary file, not YAML text"),
])
def test_non_utf8_or_binary_yaml_is_one_line(content, fragment, tmp_path, capsys):
    p = tmp_path / "bad.yaml"
    p.write_bytes(content)
    assert main(["simulate", "--catenary", str(p), "--speed", "300", "--out", str(tmp_path / "o")]) == 2
    assert fragment in _one_line_err(capsys)


def test_dict_configs_go_through_the_schema():
    from cpvt_env.config import load_config
    from cpvt_env.errors import ConfigError
    from cpvt_env.simulation import resolve_configs

    cat = {k: v for k, v in load_config("catenary", "en50318").items() if k != "_source"}
    assert resolve_configs(cat)[0]["spans"] == cat["spans"]  # a valid dict passes unchanged
    bad = dict(cat, spans=dict(cat["spans"], length_m=-65.0))
    with pytest.raises(ConfigError, match="catenary=<dict>: spans.length_m"):
        resolve_configs(bad)
    with pytest.raises(ConfigError, match="unknown"):
        resolve_configs(dict(cat, typo_key=1))


# ----------------------------------------------------------------------------- env options
@pytest.mark.parametrize("kw, fragment", [
    ({"actuator_stage": 2}, "actuator_stage must be in 0..1"),
    ({"actuator_stage": 100000000}, "actuator_stage must be in 0..1"),
    ({"actuator_stage": True}, "actuator_stage must be an integer"),
    ({"target_force_N": math.nan}, "target_force_N must be finite"),
    ({"target_force_N": math.inf}, "target_force_N must be finite"),
    ({"reward_weights": {"force": math.nan}}, "reward_weights.force must be finite"),
    ({"reward_weights": {"forse": 1.0}}, "reward_weights: unknown key(s) forse"),
    ({"preview_m": (math.nan,)}, "preview_m[0] must be finite"),
    ({"speed_kmh": "300"}, "speed_kmh must be a real number"),
    ({"speed_kmh": 300 + 0j}, "speed_kmh must be a real number, got a complex number"),
    ({"speed_kmh": (195.0, 330.0, 400.0)}, "range of two numbers, got 3 values"),
    ({"speed_kmh": (330.0, 195.0)}, "speed_kmh range (330, 195): low must not exceed high"),
    ({"actuator": {"max_force_N": 50}}, "actuator must be a preset name (default, ideal, harsh), got a dict"),
    ({"catenary_perturbation": {"steady_arm_pct": 150}}, "steady_arm_pct = 150 must be <= 100"),
    ({"catenary_perturbation": {"tension_pct": 150}}, "tension_pct = 150 must be <= 99"),
])
def test_env_options_refused_at_construction(kw, fragment):
    with pytest.raises(ValueError) as exc:
        gym.make("cpvt_env/ActivePantograph-v0", **kw)
    assert fragment in str(exc.value) and "\n" not in str(exc.value)


def test_track_class_out_of_range_refused_at_construction_and_stages_counted_per_pantograph():
    from cpvt_env.envs.options import validate_env_options

    with pytest.raises(ValueError, match=r"track_class\[1\] must be in 1..6"):
        gym.make("cpvt_env/ActivePantographCPVT-v0", track_class=[1, 9])
    # the three-stage DSA380 has a stage 2; the two-stage EN 50318 does not
    assert validate_env_options({"actuator_stage": 2, "pantograph": "dsa380"})["actuator_stage"] == 2
    with pytest.raises(ValueError, match="0..1"):
        validate_env_options({"actuator_stage": 2, "pantograph": "en50318"})


# ----------------------------------------------------------------------------- cpvt train
def _cfg(tmp_path, name="c.yaml", **over):
    cfg = {"algo": "td3", "env_id": "cpvt_env/ActivePantograph-v0",
           "env_kwargs": {"speed_kmh": 300.0, "first_span": 5, "last_span": 5, "final_metrics": False},
           "n_envs": 1, "vec_env": "dummy", "normalize_obs": True, "n_timesteps": 600, "policy": "MlpPolicy",
           "hyperparams": {"learning_starts": 100, "buffer_size": 2000, "batch_size": 32},
           "policy_kwargs": {"net_arch": [8, 8]}, "eval_freq": 100000, "eval_episodes": 1, "checkpoint_freq": 200,
           "save_replay_buffer": True}
    cfg.update(over)
    p = tmp_path / name
    p.write_text(yaml.safe_dump(cfg))
    return p


@pytest.mark.parametrize("over, fragment", [
    ({"hyperparams": {"learning_rate": 1e-3, "batch_sise": 32}}, "hyperparams.batch_sise: not an argument of TD3"),
    ({"hyperparams": {"seed": 3}}, "hyperparams.seed: set by cpvt train itself"),
    ({"policy_kwargs": {"net_arch": "wide"}}, "rejected by TD3"),
    ({"env_kwargs": {"speed_kmh": 300.0, "reward_weights": {"forse": 1.0}}}, "env_kwargs: reward_weights: unknown"),
    ({"env_kwargs": {"actuator_stage": 5}}, "env_kwargs: actuator_stage must be in 0..1"),
])
def test_train_checks_everything_before_writing(over, fragment, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--config", str(_cfg(tmp_path, **over)), "--out", str(out)]) == 2
    assert fragment in _one_line_err(capsys)
    assert not out.exists()


def test_train_into_another_run_is_refused_and_its_config_kept(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.yaml").write_text("an earlier run's config\n")
    (out / "model.zip").write_text("its model")
    assert main(["train", "--config", str(_cfg(tmp_path)), "--out", str(out)]) == 2
    assert "pass --overwrite or --resume" in _one_line_err(capsys)
    assert (out / "config.yaml").read_text() == "an earlier run's config\n"
    assert main(["train", "--config", str(_cfg(tmp_path)), "--out", str(tmp_path / "x"), "--resume", str(out)]) == 2
    assert "no complete checkpoint" in _one_line_err(capsys)


def _policy_state(stem: Path) -> dict:
    import torch

    return torch.load(f"{stem}.policy.pt", weights_only=True)["state_dict"]


def test_sigkill_after_a_checkpoint_then_resume(tmp_path):
    """A run killed with SIGKILL after its 200-step checkpoint resumes from its latest complete
    checkpoint and finishes at 600 steps. Up to the checkpoint it is bit-identical to an
    uninterrupted run of the same seed (weights, optimiser, replay buffer, statistics).
    The stated difference: the envs' mid-episode state is not checkpointed, so the resumed
    run starts a fresh episode there and its later steps differ from the uninterrupted run's."""
    import torch

    from cpvt_train.train import checkpoint_stem, train

    cfg = _cfg(tmp_path)
    full = tmp_path / "full"
    train(str(cfg), seed=3, out=str(full), progress=False)
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "cpvt_env", "train", "--config", str(cfg), "--seed", "3",
                             "--out", str(killed)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    marker = killed / "checkpoints" / "rl_model_200_steps.complete.json"
    t0 = time.time()
    while not marker.exists() and proc.poll() is None and time.time() - t0 < 120:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert marker.exists() and not (killed / "model.json").exists()  # killed after the checkpoint, before the end
    from cpvt_train.train import latest_checkpoint

    resumed_from = latest_checkpoint(killed)
    steps = int(resumed_from.name.split("_")[2])
    a, b = checkpoint_stem(full / "checkpoints", steps), resumed_from
    sa, sb = _policy_state(a), _policy_state(b)
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    ta, tb = (torch.load(f"{s}.train.pt", weights_only=True) for s in (a, b))
    assert ta["num_timesteps"] == tb["num_timesteps"] == steps and ta["n_updates"] == tb["n_updates"]
    with np.load(f"{a}.replay.npz") as ra, np.load(f"{b}.replay.npz") as rb:
        assert all(np.array_equal(ra[k], rb[k]) for k in ra.files)
    with np.load(f"{a}.norm.npz") as na, np.load(f"{b}.norm.npz") as nb:
        assert all(np.array_equal(na[k], nb[k]) for k in na.files)
    # resume in place: the lock of the killed process is stale and taken over
    assert main(["train", "--config", str(cfg), "--seed", "3", "--resume", str(killed)]) == 0
    done = json.loads((killed / "model.json").read_text())
    assert done["num_timesteps"] == 600
    assert yaml.safe_load((killed / "config.yaml").read_text())["resumed_from"] == str(resumed_from)
    # the stated difference after the resume point (fresh episode at the checkpoint)
    fa, fb = _policy_state(full / "model"), _policy_state(killed / "model")
    assert not all(torch.equal(fa[k], fb[k]) for k in fa)
    # the resumed run's final model is a safe model like any other
    from cpvt_agents import SB3Controller

    ctrl = SB3Controller(killed / "model.zip")
    env = gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, first_span=5, last_span=5)
    o, _ = env.reset(seed=0)
    assert np.all(np.isfinite(ctrl.predict(o)))
