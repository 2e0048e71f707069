"""Training and evaluation as SB3 / rl-zoo3 / Gymnasium users expect (issue 11): logs and
run-directory layout, every model evaluable, rl-zoo3's config format, the batched VecEnv
with residual control, parallel and resumable evaluation sweeps, CLI conventions."""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import cpvt_env  # noqa: F401
from cpvt_env.cli import main
from cpvt_env.errors import ConfigError
from cpvt_train.config import from_zoo, load_train_config

ROOT = Path(__file__).resolve().parents[1]
ENV = "cpvt_env/ActivePantograph-v0"
SHORT = {"speed_kmh": 300.0, "first_span": 5, "last_span": 5, "final_metrics": False}


def _zoo_cfg(tmp_path, vec_env="dummy", n_envs=1, residual=None, n_timesteps=300, **cpvt):
    data = {"description": "tiny", ENV: {
        "n_timesteps": n_timesteps, "policy": "MlpPolicy", "n_envs": n_envs,
        "normalize": {"norm_obs": True, "norm_reward": False}, "env_kwargs": dict(SHORT),
        "learning_starts": 100, "buffer_size": 2000, "batch_size": 32, "policy_kwargs": {"net_arch": [8, 8]}},
        "cpvt": {"algo": "td3", "vec_env": vec_env, "eval_freq": 150, "eval_episodes": 2, "checkpoint_freq": 150,
                 **({"residual": residual} if residual else {}), **cpvt}}
    p = tmp_path / "cfg.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def _err(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if line.startswith("error:")]
    assert len(errors) == 1, err
    return errors[0]


# ----------------------------------------------------------------------------- config format
def test_shipped_configs_are_rl_zoo3_files_and_load_in_cpvt_train():
    ids = set()
    for p in sorted((ROOT / "configs" / "train").glob("*.yaml")):
        data = yaml.safe_load(p.read_text())
        env_id = ENV if ENV in data else "cpvt_env/ActivePantographLine-v0"
        ids.add(env_id)
        assert env_id in data and "algo" not in data  # rl-zoo3 reads data[env id]; cpvt's extras elsewhere
        zoo = data[env_id]
        assert {"n_timesteps", "policy"} <= set(zoo)
        cfg = load_train_config(p.stem)
        assert cfg["env_id"] == env_id and cfg["description"] and cfg["algo"] in ("sac", "td3", "ppo")
        assert cfg["hyperparams"] == {k: v for k, v in zoo.items() if k not in (
            "n_timesteps", "policy", "n_envs", "normalize", "env_kwargs", "policy_kwargs", "monitor_kwargs")}
    assert ids == {ENV, "cpvt_env/ActivePantographLine-v0"}


@pytest.mark.parametrize("change, fragment", [
    (lambda d: d.pop("cpvt"), "cpvt: missing section"),
    (lambda d: d[ENV].update(normalize=True), "normalize: true also normalises rewards"),
    (lambda d: d[ENV].update(policy_kwargs="dict(activation_fn=nn.Tanh)"), "not a literal mapping"),
    (lambda d: d[ENV].update(env_wrapper="x.Y"), "env_wrapper: rl-zoo3 key that cpvt train does not implement"),
    (lambda d: d["cpvt"].update(algo="a2c"), "cpvt.algo"),
    (lambda d: d.update({"other/Env-v0": {}}), "exactly one env-id section"),
])
def test_zoo_format_errors_are_one_line(tmp_path, change, fragment):
    data = yaml.safe_load(_zoo_cfg(tmp_path).read_text())
    change(data)
    with pytest.raises(ConfigError, match=None) as exc:
        from_zoo(data, "cfg.yaml")
    assert fragment in str(exc.value) and "\n" not in str(exc.value)


def test_zoo_policy_kwargs_as_rl_zoo3_text_is_read_without_eval(tmp_path):
    data = yaml.safe_load(_zoo_cfg(tmp_path).read_text())
    data[ENV]["policy_kwargs"] = "dict(net_arch=[16, 16])"
    data[ENV]["normalize"] = "{'norm_obs': True, 'norm_reward': False}"
    cfg = from_zoo(data, "cfg.yaml")
    assert cfg["policy_kwargs"] == {"net_arch": [16, 16]} and cfg["normalize_obs"] is True


# ----------------------------------------------------------------------------- training run
def test_train_logs_run_dir_and_every_saved_model_is_evaluable(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "--config", str(_zoo_cfg(tmp_path)), "--out", str(run)]) == 0
    out = capsys.readouterr().out
    assert "sigma_reduction_pct" in out and "rollout/" in out
    header = (run / "logs" / "progress.csv").read_text().splitlines()[0].split(",")
    for key in ("eval/sigma_N", "eval/passive_sigma_N", "eval/sigma_reduction_pct", "eval/mean_shift_N",
                "eval/actuator_rms_N", "eval/mean_reward", "rollout/episode_force_std_N"):
        assert key in header, key
    rows = [dict(zip(header, line.split(","))) for line in (run / "logs" / "progress.csv").read_text().splitlines()[1:]]
    ev = [r for r in rows if r["eval/sigma_N"]]
    assert len(ev) == 2 and all(float(r["eval/passive_sigma_N"]) > 0 for r in ev)
    for r in ev:  # the logged reduction is the one of the logged sigmas
        s, p = float(r["eval/sigma_N"]), float(r["eval/passive_sigma_N"])
        assert float(r["eval/sigma_reduction_pct"]) == pytest.approx(100 * (p - s) / p, rel=1e-3, abs=0.05)
    mon = (run / "monitor" / "0.monitor.csv").read_text().splitlines()
    assert mon[1] == "r,l,t,episode_force_std_N" and len(mon) > 2
    if importlib.util.find_spec("tensorboard"):
        assert list((run / "logs").glob("events.out.tfevents.*"))
    for f in ("config.yaml", "model.zip", "model.policy.pt", "model.json", "model.norm.npz", "vecnormalize.pkl",
              "eval/best_model.policy.pt", "eval/evaluations.npz", "checkpoints/rl_model_300_steps.complete.json"):
        assert (run / f).is_file(), f
    for ctrl in (run, run / "eval", run / "eval" / "best_model.zip", run / "checkpoints" / "rl_model_150_steps.zip"):
        ev_out = tmp_path / f"ev{abs(hash(str(ctrl)))}"
        assert main(["evaluate", "--controller", str(ctrl), "--speeds", "300", "--out", str(ev_out),
                     "--env-kwargs", '{"first_span": 5, "last_span": 5}']) == 0, ctrl
        assert json.loads((ev_out / "evaluation.json").read_text())["rows"][0]["speed_kmh"] == 300.0
    capsys.readouterr()
    assert main(["evaluate", "--controller", str(tmp_path), "--out", str(tmp_path / "e2")]) == 2
    assert "no model in this folder" in _err(capsys)


# ----------------------------------------------------------------------------- batched VecEnv
def _rollout(venv, steps=160, seed=3):
    venv.seed(seed)
    obs = [venv.reset()]
    rng = np.random.default_rng(0)
    rew, dones, term = [], [], []
    for _ in range(steps):  # past one episode (144 steps at these options): the auto-reset included
        o, r, d, infos = venv.step(rng.uniform(-1.5, 1.5, (venv.num_envs, 1)).astype(np.float32))
        obs.append(o)
        rew.append(r)
        dones.append(d)
        term += [(i, np.asarray(inf["terminal_observation"]), inf["residual_clipped"]) for i, inf in enumerate(infos)
                 if d[i]]
    return np.array(obs), np.array(rew), np.array(dones), term


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped")
def test_batched_residual_rollout_equals_dummy_vec_env_rollout():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecMonitor

    from cpvt_agents.residual import ResidualVecEnvWrapper, ResidualWrapper
    from cpvt_env.envs.sb3_vec import BatchedVecEnv
    from tests.test_residual import _toy_schedule

    kw = dict(SHORT, speed_kmh=[260.0, 320.0])
    dummy = make_vec_env(ENV, n_envs=2, env_kwargs=kw, wrapper_class=ResidualWrapper,
                         wrapper_kwargs={"schedule": _toy_schedule(), "scale": 0.3})
    batched = ResidualVecEnvWrapper(VecMonitor(BatchedVecEnv(2, **kw)), _toy_schedule(), 0.3)
    a, b = _rollout(dummy), _rollout(batched)
    assert a[2].any()  # an episode ended inside the rollout
    for x, y in zip(a[:3], b[:3]):
        np.testing.assert_array_equal(x, y)
    assert len(a[3]) == len(b[3]) > 0
    for (i, o, c), (j, p, d) in zip(a[3], b[3]):
        assert i == j and c == d > 0
        np.testing.assert_array_equal(o, p)


def test_sb3_learns_through_the_batched_adapter_with_residual(tmp_path, monkeypatch):
    """cpvt train with vec_env: batched (2 sub-envs) and a residual section: the model
    trains (gradient updates change the actor) and the run's monitor has the episodes."""
    import torch

    from cpvt_train import train as tr
    from tests.test_residual import _toy_schedule

    def fake_fit(cfg, path, progress=True, cache_dir=None):  # the toy schedule instead of a fit (tested elsewhere)
        _toy_schedule().save(path)
        return path

    monkeypatch.setattr(tr, "fit_schedule", fake_fit)
    cfg = _zoo_cfg(tmp_path, vec_env="batched", n_envs=2, n_timesteps=400,
                   residual={"speeds_kmh": [290.0, 310.0], "scale": 0.3})
    run = tmp_path / "run"
    tr.train(str(cfg), out=str(run), progress=False)
    first = torch.load(run / "checkpoints" / "rl_model_150_steps.policy.pt", weights_only=True)["state_dict"]
    last = torch.load(run / "model.policy.pt", weights_only=True)["state_dict"]
    assert any(not torch.equal(first[k], last[k]) for k in first)
    assert next(iter(last.values())).shape[1] == 10  # 9 observation elements + the feedforward command
    mon = (run / "monitor" / "batched.monitor.csv").read_text().splitlines()
    assert mon[1] == "r,l,t,episode_force_std_N" and len(mon) >= 4  # >= 2 episodes of 144 steps


# ----------------------------------------------------------------------------- evaluation sweeps
EVAL = ["evaluate", "--controller", "pid", "--speeds", "287.5,300", "--episodes", "2",
        "--env-kwargs", '{"first_span": 5, "last_span": 5}']


def test_evaluate_parallel_rows_equal_sequential_and_carry_spread(tmp_path):
    runs = {"seq": [], "jobs2": ["--jobs", "2"]}
    if importlib.util.find_spec("ray"):
        runs["ray"] = ["--backend", "ray", "--jobs", "2"]
    res = {}
    for name, extra in runs.items():
        assert main(EVAL + ["--out", str(tmp_path / name)] + extra) == 0
        res[name] = json.loads((tmp_path / name / "evaluation.json").read_text())
    for name in runs:
        assert res[name]["rows"] == res["seq"]["rows"] and res[name]["episodes"] == res["seq"]["episodes"]
    rows = res["seq"]["rows"]
    assert [r["speed_kmh"] for r in rows] == [287.5, 300.0]  # kept as given
    for r in rows:
        eps = [e for e in res["seq"]["episodes"] if e["speed_kmh"] == r["speed_kmh"]]
        assert [e["seed"] for e in eps] == [0, 1]
        assert r["std_N"] == pytest.approx(np.mean([e["std_N"] for e in eps]))
        assert r["std_N_sd"] == pytest.approx(np.std([e["std_N"] for e in eps], ddof=1))
        lo, hi = r["std_N_ci95"]
        assert lo < r["std_N"] < hi


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2 if hasattr(os, "sched_getaffinity") else True,
                    reason="one core: every share is 1 thread, as the default")
def test_local_workers_share_the_cores(monkeypatch):
    """Each of N local workers runs its compiled parallel loops on its share of the cores, so
    that batched envs in several workers do not oversubscribe the machine (the default would
    be every core each); a user's own NUMBA_NUM_THREADS is kept, and this process's
    environment is left as it was."""
    import numba

    from cpvt_env.parallel import run_tasks, worker_threads

    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    cores = len(os.sched_getaffinity(0))
    got = run_tasks(numba.get_num_threads, [(), ()], jobs=2)
    assert "NUMBA_NUM_THREADS" not in os.environ
    assert got == [worker_threads(2)] * 2 == [max(1, cores // 2)] * 2 and cores // 2 < cores
    monkeypatch.setenv("NUMBA_NUM_THREADS", str(cores))
    assert run_tasks(numba.get_num_threads, [(), ()], jobs=2) == [cores] * 2  # the user's setting
    assert os.environ["NUMBA_NUM_THREADS"] == str(cores)
    assert worker_threads(10 ** 6) == 1


def test_evaluate_resume_keeps_completed_rows(tmp_path):
    out = tmp_path / "sweep"
    base = ["evaluate", "--controller", "passive", "--env-kwargs", '{"first_span": 5, "last_span": 5}',
            "--out", str(out)]
    assert main(base + ["--speeds", "300"]) == 0
    part = json.loads((out / "evaluation.partial.json").read_text())
    (key, (row, eps)), = part["rows"].items()
    row["std_N"] = -1.0  # a marker: a recomputed row would not carry it
    (out / "evaluation.partial.json").write_text(json.dumps(part))
    assert main(base + ["--speeds", "300,250", "--resume"]) == 0
    rows = json.loads((out / "evaluation.json").read_text())["rows"]
    assert [r["speed_kmh"] for r in rows] == [300.0, 250.0]
    assert rows[0]["std_N"] == -1.0 and rows[1]["std_N"] > 0
    assert main(base + ["--speeds", "300", "--seed", "1", "--overwrite"]) == 0  # other settings: recomputed
    assert json.loads((out / "evaluation.json").read_text())["rows"][0]["std_N"] > 0


@pytest.mark.parametrize("argv, fragment", [
    (["--track-classes", "1,3"], "--track-classes: cpvt_env/ActivePantograph-v0 has no track"),
    (["--speeds", "600"], "wave speed"),
    (["--env-kwargs", "{bad"], "--env-kwargs: not JSON"),
    (["--env-kwargs", '{"speed_kmh": 3}'], "speed_kmh is set per row"),
    (["--actuator", "strong"], "actuator must be one of"),
    (["--catenary", "nope"], "unknown catenary config"),
    (["--env", "cpvt_env/Nope-v0"], "--env"),
    (["--ray-address", "1.2.3.4:6379"], "--ray-address needs --backend ray"),
])
def test_evaluate_user_errors_are_one_line_exit_2(tmp_path, capsys, argv, fragment):
    assert main(["evaluate", "--controller", "passive", "--out", str(tmp_path / "o")] + argv) == 2
    assert fragment in _err(capsys)


def test_reproduce_jobs_rows_equal_sequential(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["reproduce", "table7", "--speeds", "200,250", "--out", str(a)]) == 0
    assert main(["reproduce", "table7", "--speeds", "200,250", "--out", str(b), "--jobs", "2"]) == 0
    ra, rb = (json.loads(next(p.glob("*.json")).read_text()) for p in (a, b))
    assert ra == rb


# ----------------------------------------------------------------------------- rl-zoo3 round trip
@pytest.mark.skipif(importlib.util.find_spec("rl_zoo3") is None, reason="rl-zoo3 not installed (extra 'zoo')")
def test_rl_zoo3_trains_our_config_and_cpvt_evaluates_its_folder(tmp_path, capsys):
    cfg = _zoo_cfg(tmp_path)
    proc = subprocess.run([sys.executable, "-m", "rl_zoo3.train", "--algo", "td3", "--env", ENV, "--gym-packages",
                           "cpvt_env", "--conf-file", str(cfg), "-n", "200", "-f", str(tmp_path / "logs"),
                           "--seed", "1", "--eval-freq", "-1"], capture_output=True, text=True, timeout=120,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    folder = tmp_path / "logs" / "td3" / "cpvt_env-ActivePantograph-v0_1"
    assert (folder / "cpvt_env-ActivePantograph-v0.zip").is_file()
    base = ["evaluate", "--controller", str(folder), "--speeds", "300"]
    assert main(base + ["--out", str(tmp_path / "e1")]) == 2  # a pickle: refused without --trust-pickle
    assert "--trust-pickle" in _err(capsys)
    assert main(base + ["--out", str(tmp_path / "e2"), "--trust-pickle"]) == 0
    res = json.loads((tmp_path / "e2" / "evaluation.json").read_text())
    assert res["env_kwargs"]["first_span"] == 5  # the run's env options, from its config.yml


# ----------------------------------------------------------------------------- CLI conventions
def test_version_and_configs_listing(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"cpvt {cpvt_env.__version__}"
    assert main(["configs", "train"]) == 0
    out = capsys.readouterr().out
    assert "td3_residual_activepantograph" in out and "shipped pretrained controller" in out
    assert main(["configs"]) == 0
    out = capsys.readouterr().out
    assert "catenary:" in out and "EN 50318:2002 reference catenary" in out
    assert main(["configs", "nope"]) == 2
    assert "unknown kind 'nope'" in _err(capsys)


def test_help_shows_defaults_and_env_ids(capsys):
    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "cpvt_env/ActivePantographCPVT-v0" in text and "(default: runs/evaluate)" in text
    assert "(default: 1)" in text


def test_gym_make_works_without_global_backend_switch():
    import matplotlib

    before = matplotlib.get_backend()
    env = gym.make(ENV, render_mode="rgb_array", **SHORT)
    env.reset(seed=0)
    env.step(np.zeros(1, np.float32))
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3
    assert matplotlib.get_backend() == before


def test_train_seed_sweep_one_run_dir_each_and_summary(tmp_path, capsys):
    cfg = _zoo_cfg(tmp_path, n_timesteps=150)
    out = tmp_path / "sweep"
    assert main(["train", "--config", str(cfg), "--seeds", "0-1", "--jobs", "2", "--out", str(out)]) == 0
    summary = json.loads((out / "sweep.json").read_text())
    assert [r["seed"] for r in summary["rows"]] == [0, 1]
    for r in summary["rows"]:
        assert (Path(r["run_dir"]) / "model.policy.pt").is_file()
        assert r["eval/passive_sigma_N"] > 0 and "eval/sigma_reduction_pct" in r
    assert "sigma_reduction_pct" in capsys.readouterr().out
    assert main(["train", "--config", str(cfg), "--seeds", "x", "--out", str(out)]) == 2


def test_bare_ids_still_work_with_a_deprecation_warning():
    with pytest.warns(DeprecationWarning, match="use 'cpvt_env/ActivePantograph-v0'"):
        env = gym.make("ActivePantograph-v0", **SHORT)
    assert type(env.unwrapped).__name__ == "ActivePantographEnv"
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        gym.make("cpvt_env:cpvt_env/ActivePantograph-v0", **SHORT).close()  # the subprocess form: no warning


def test_render_human_without_a_display_warns_once(monkeypatch):
    import matplotlib

    monkeypatch.setattr(matplotlib, "get_backend", lambda: "agg")
    env = gym.make(ENV, render_mode="human", **SHORT)
    env.reset(seed=0)
    with pytest.warns(RuntimeWarning, match="not interactive"):
        assert env.render() is None
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.unwrapped.render()  # once only


@pytest.mark.skipif(importlib.util.find_spec("moviepy") is None, reason="moviepy not installed (extra 'video')")
def test_record_video_writes_a_file(tmp_path):
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gym.make(ENV, render_mode="rgb_array", **SHORT), str(tmp_path / "videos"),
                      step_trigger=lambda s: s == 0, video_length=10, disable_logger=True)
    env.reset(seed=0)
    for _ in range(12):
        env.step(np.zeros(1, np.float32))
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 0


def test_an_online_residual_base_needs_the_line_env(tmp_path):
    from cpvt_train import train as tr

    cfg = _zoo_cfg(tmp_path, residual={"speeds_kmh": [290.0, 310.0], "scale": 0.3, "online_gain": 0.1})
    with pytest.raises(ConfigError, match=r"residual.online_gain: an on-line base needs the line env") as exc:
        tr.train(str(cfg), out=str(tmp_path / "run"), progress=False)
    assert "\n" not in str(exc.value) and not (tmp_path / "run").exists()
