"""``cpvt train``: stable-baselines3 training from an rl-zoo3 hyperparameter file with cpvt's
additions (``configs/train/<algo>_<env>.yaml``, read by ``train/config.py``).

Everything is checked before anything is written: the config, the
hyperparameters against the SB3 algorithm's constructor (by building the model
once on one env, which also checks ``policy_kwargs`` and the env options), the
output directory (writable, not another run's, locked against a second command).

Writes to ``--out`` (every file through a temporary file and a rename):
``config.yaml`` (the resolved config and the command's arguments),
``feedforward_schedule.npz`` (with a ``residual`` section: the ILC schedule,
fitted before training), the final model ``model.zip`` (SB3's pickle format)
with its safe form beside it (``model.policy.pt``, ``model.json``,
``model.norm.npz``: see ``agents/safe_model.py``), ``vecnormalize.pkl``
(SB3's pickle of the statistics, for SB3 users), ``checkpoints/`` and ``eval/``
(EvalCallback results, the evaluation episodes' monitor files and the best model, also
in the safe form), ``monitor/`` (a ``Monitor`` file per training env, with ``INFO_KEYS``),
and ``logs/``: SB3's logger output, ``progress.csv`` always, TensorBoard events when
tensorboard is installed (stdout too). Each evaluation runs the fixed seeds
``seed + 10000 + i`` and logs ``eval/sigma_N``, ``eval/passive_sigma_N`` (passive on the
same seeds, run once at the start), ``eval/sigma_reduction_pct``, ``eval/mean_shift_N``
and ``eval/actuator_rms_N``; each log interval ``rollout/episode_force_std_N``.

A checkpoint ``checkpoints/rl_model_N_steps.*`` is complete once its
``.complete.json`` exists (written last). It holds the model (zip and safe
form), the normalisation statistics, ``.train.pt`` (optimiser states, step and
update counters, torch and action-space RNG states; ``torch.load(weights_only=True)``),
``.rng.npz`` (numpy's and Python's global RNG states) and, with
``save_replay_buffer: true``, ``.replay.npz`` (the replay buffer).
``--resume RUN_DIR`` rebuilds the model from the config and restores the latest
complete checkpoint (no pickle is read), then trains up to the total
``--timesteps`` (default: the config's ``n_timesteps``). What is not restored:
the envs' mid-episode state. The resumed run starts a fresh episode at the
checkpoint, so after it the run differs from an uninterrupted one of the same
seed (up to the checkpoint the two are identical; ``tests/test_hardening.py``).
"""

from __future__ import annotations

import contextlib
import copy
import importlib.util
import inspect
import json
import random
import warnings
from pathlib import Path

import numpy as np

import yaml

import cpvt_env  # noqa: F401  (registers the ids)
from cpvt_env import LINE_ENV_ID
from cpvt_env.errors import ConfigError, CpvtError, InputError
from cpvt_train.config import load_train_config
from cpvt_env.io import atomic_path, prepare_out_dir, torch_save, write_json, write_npz, write_text

ALGOS = {"sac": "SAC", "td3": "TD3", "ppo": "PPO"}
INFO_KEYS = ("episode_force_std_N",)
BATCHED_IDS = ("cpvt_env/ActivePantograph-v0", "cpvt_env/ActivePantographCPVT-v0", LINE_ENV_ID)  # BatchedVecEnv's


def _batched_env_class(env_id: str):
    """The sub-env class of ``BatchedVecEnv`` for ``env_id`` (one of ``BATCHED_IDS``)."""
    from cpvt_env.envs import ActivePantographCPVTEnv, ActivePantographEnv
    from cpvt_env.envs.line_env import ActivePantographLineEnv

    return dict(zip(BATCHED_IDS, (ActivePantographEnv, ActivePantographCPVTEnv, ActivePantographLineEnv)))[env_id]


SCHEDULE_FILE = "feedforward_schedule.npz"


def fit_schedule(cfg: dict, path: Path, progress: bool = True, cache_dir: str | None = None) -> Path:
    """Fit the ILC feedforward schedule a residual config asks for (seeds ``fit_seed``...,
    never the training or evaluation seeds) and save it to ``path``. With ``cache_dir`` each
    speed's fit is read from ``cache_dir/fits`` when done before (:mod:`cpvt_agents.fit_cache`:
    bit for bit the fit; the fit seed is the config's, so every seed of a sweep fits the same)."""
    import gymnasium as gym

    from cpvt_agents.fit_cache import fit_cache_in

    from cpvt_agents.feedforward import FeedforwardSchedule
    from cpvt_agents.line_schedule import LineFeedforwardSchedule

    res = cfg["residual"]
    # fitted on the nominal line (the line is known), without training-time randomisation; on the
    # line env: on training lines, with the exact position and the preset actuator
    kw = {k: v for k, v in cfg["env_kwargs"].items()
          if k not in ("speed_kmh", "catenary_perturbation", "position_error_m", "odometry_error_pct",
                       "actuator_ranges")}
    kw["final_metrics"] = False
    schedule_cls = FeedforwardSchedule
    if cfg["env_id"] == LINE_ENV_ID:  # the line-indexed tables, the same interface
        schedule_cls = LineFeedforwardSchedule
        kw["span_length"] = True

    def fit(kwargs, label=""):  # one grid of tables on the env of kwargs (label: a set member's catenary)
        def report(i, n, speed, sigma):
            if progress:
                print(f"feedforward schedule {label + ' ' if label else ''}{i}/{n}: {speed:g} km/h, raw sigma "
                      f"{sigma:.2f} N in the last pass", flush=True)

        return schedule_cls.fit_grid(lambda s: gym.make(cfg["env_id"], speed_kmh=s, **kwargs), res["speeds_kmh"],
                                     seed=res["fit_seed"], progress=report, iterations=res["fit_iterations"])

    with fit_cache_in(cache_dir):
        if cfg["env_id"] == LINE_ENV_ID and isinstance(kw.get("line"), (list, tuple)):
            sched = _fit_schedule_set(kw, fit)
        else:
            sched = fit(kw)
    with atomic_path(path, ".npz") as tmp:
        sched.save(tmp)
    return path


def _fit_schedule_set(kw: dict, fit):
    """A line mix's schedules, one per catenary (:class:`~cpvt_agents.line_schedule.LineScheduleSet`):
    each fitted by ``fit(kwargs, label)`` on the mix's lines of that catenary (with their
    weights; the span classes of the first of them)."""
    from cpvt_agents.line_schedule import LineScheduleSet

    from cpvt_env.envs.line_env import catenary_name, line_mix

    cfgs, weights = line_mix(kw["line"], kw.get("line_weights"))
    groups: dict = {}
    for i, c in enumerate(cfgs):
        groups.setdefault(catenary_name(c), []).append(i)
    schedules = {}
    for cat, idx in groups.items():
        if len(idx) == 1:
            sub = {k: v for k, v in kw.items() if k != "line_weights"}
            sub["line"] = kw["line"][idx[0]]
        else:
            sub = dict(kw, line=[kw["line"][i] for i in idx], line_weights=[float(weights[i]) for i in idx])
        schedules[cat] = fit(sub, cat)
    return LineScheduleSet(schedules)


def _vec_env(cfg: dict, seed: int, n_envs: int | None = None, schedule: Path | None = None,
             monitor_dir: Path | None = None, env_kwargs: dict | None = None, kind: str | None = None):
    """The training (or evaluation) VecEnv: ``vec_env`` dummy/subproc (``make_vec_env``, a
    ``Monitor`` per env with ``INFO_KEYS``, writing ``monitor_dir/N.monitor.csv``) or batched
    (``BatchedVecEnv`` in one ``VecMonitor``); residual configs add the feedforward schedule
    (``ResidualWrapper`` per env, ``ResidualVecEnvWrapper`` on the batched env)."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    n = n_envs or cfg["n_envs"]
    kwargs = dict(cfg["env_kwargs"], **(env_kwargs or {}))
    kind = kind or cfg["vec_env"]
    env_id = cfg["env_id"]
    if kind == "batched":
        from cpvt_env.envs.sb3_vec import BatchedVecEnv

        if env_id not in BATCHED_IDS:
            raise ConfigError(f"vec_env: batched runs {', '.join(BATCHED_IDS)}, not {env_id}")
        venv = BatchedVecEnv(n, env_class=_batched_env_class(env_id), **kwargs)
        venv.seed(seed)
        if monitor_dir is not None:
            monitor_dir.mkdir(parents=True, exist_ok=True)
        venv = VecMonitor(venv, filename=str(monitor_dir / "batched") if monitor_dir is not None else None,
                          info_keywords=INFO_KEYS)
        if cfg.get("residual"):
            from cpvt_agents.residual import ResidualVecEnvWrapper

            venv = ResidualVecEnvWrapper(venv, str(schedule), cfg["residual"]["scale"],
                                         cfg["residual"].get("online_gain"))
        return venv
    wrapper, wrapper_kwargs = None, None
    if cfg.get("residual"):
        from cpvt_agents.residual import ResidualWrapper

        wrapper, wrapper_kwargs = ResidualWrapper, {"schedule": str(schedule), "scale": cfg["residual"]["scale"],
                                                    "online_gain": cfg["residual"].get("online_gain")}
    if env_id.startswith("cpvt_env/") and kind == "subproc":  # children import the package first
        env_id = "cpvt_env:" + env_id
    cls = SubprocVecEnv if kind == "subproc" and n > 1 else DummyVecEnv
    return make_vec_env(env_id, n_envs=n, seed=seed, env_kwargs=kwargs, vec_env_cls=cls,
                        monitor_dir=str(monitor_dir) if monitor_dir is not None else None,
                        monitor_kwargs={"info_keywords": INFO_KEYS, "override_existing": not _APPEND_MONITOR[0]},
                        wrapper_class=wrapper, wrapper_kwargs=wrapper_kwargs)


def _check_before_training(cfg: dict, src: str, resume: str | None):
    """One-line ConfigErrors for what would otherwise fail minutes later; returns (noise_type, noise_std) or None."""
    hp = cfg["hyperparams"]
    if cfg["env_id"] != LINE_ENV_ID and (cfg.get("env_kwargs") or {}).get("line") is not None:
        raise ConfigError(f"{src}: env_kwargs.line: train on generated lines with the env id {LINE_ENV_ID}")
    noise = None
    if "noise_type" in hp or "noise_std" in hp:
        kind, std = hp.get("noise_type"), hp.get("noise_std", 0.1)
        if cfg["algo"] == "ppo":
            raise ConfigError(f"{src}: hyperparams.noise_type: PPO takes no action noise (SAC, TD3 only)")
        if kind not in ("normal", "ornstein-uhlenbeck"):
            raise ConfigError(f"{src}: hyperparams.noise_type must be normal or ornstein-uhlenbeck, got {kind!r}")
        if isinstance(std, bool) or not isinstance(std, (int, float)) or not std > 0:
            raise ConfigError(f"{src}: hyperparams.noise_std must be a positive number, got {std!r}")
        noise = (kind, float(std))
    res = cfg.get("residual")
    if res:
        sp = cfg["env_kwargs"].get("speed_kmh", 300.0)
        lo, hi = (min(sp), max(sp)) if isinstance(sp, (list, tuple)) else (sp, sp)
        if lo < res["speeds_kmh"][0] or hi > res["speeds_kmh"][-1]:
            raise ConfigError(f"{src}: residual.speeds_kmh ({res['speeds_kmh'][0]:g}..{res['speeds_kmh'][-1]:g}) "
                              f"must cover env_kwargs.speed_kmh ({lo:g}..{hi:g})")
        if resume and not (Path(resume) / SCHEDULE_FILE).is_file():
            raise ConfigError(f"{src}: residual: --resume {resume} has no {SCHEDULE_FILE}")
        if res.get("online_gain") is not None and cfg["env_id"] != LINE_ENV_ID:
            raise ConfigError(f"{src}: residual.online_gain: an on-line base needs the line env ({LINE_ENV_ID}); "
                              "a catenary-env schedule does not learn on-line")
    return noise


# constructor arguments train() sets itself
RESERVED_HP = ("policy", "env", "seed", "device", "verbose", "tensorboard_log", "policy_kwargs", "_init_setup_model")
# keys of the resumed run's config that must match (they shape the network, the env or the normalisation)
RESUME_KEYS = ("algo", "env_id", "env_kwargs", "policy", "policy_kwargs", "normalize_obs", "residual", "n_envs")


def _hyperparams(cfg: dict, src: str, noise, n_act: int) -> dict:
    """The algorithm's keyword arguments, names checked against its constructor's signature."""
    import stable_baselines3 as sb3

    Algo = getattr(sb3, ALGOS[cfg["algo"]])
    allowed = set(inspect.signature(Algo.__init__).parameters) - {"self"}
    hp = {k: v for k, v in cfg["hyperparams"].items() if k not in ("noise_type", "noise_std")}
    for k in hp:
        if k in RESERVED_HP:
            raise ConfigError(f"{src}: hyperparams.{k}: set by cpvt train itself (use the config's own key or --{k})")
        if k not in allowed:
            raise ConfigError(f"{src}: hyperparams.{k}: not an argument of {Algo.__name__} "
                              f"(allowed: {', '.join(sorted(allowed - set(RESERVED_HP)))})")
    if noise is not None:
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        noise_cls = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
        hp["action_noise"] = noise_cls[noise[0]](np.zeros(n_act), noise[1] * np.ones(n_act))
    return hp


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0][:300]}" if text else type(exc).__name__


def _dry_run(cfg: dict, src: str, noise) -> None:
    """Builds the env once (every env option) and the model once on it (hyperparameters,
    policy_kwargs), before anything is written; one-line ConfigErrors."""
    import gymnasium as gym
    import stable_baselines3 as sb3
    from stable_baselines3.common.vec_env import DummyVecEnv

    try:
        env = gym.make(cfg["env_id"], **cfg["env_kwargs"])
    except (ValueError, TypeError, CpvtError) as exc:
        raise ConfigError(f"{src}: env_kwargs: {exc}") from None
    except gym.error.Error as exc:
        raise ConfigError(f"{src}: env_id: {exc}") from None
    if cfg.get("residual"):  # the policy sees one more element (the feedforward command)
        from gymnasium import spaces

        lo, hi = env.observation_space.low, env.observation_space.high
        env = gym.wrappers.TransformObservation(
            env, lambda o: np.append(o, 0.0).astype(np.float32),
            spaces.Box(np.append(lo, -1.0).astype(np.float32), np.append(hi, 1.0).astype(np.float32)))
    hp = _hyperparams(cfg, src, noise, env.action_space.shape[0])
    Algo = getattr(sb3, ALGOS[cfg["algo"]])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = Algo(cfg["policy"], DummyVecEnv([lambda: env]), device="cpu", verbose=0,
                         policy_kwargs=copy.deepcopy(cfg["policy_kwargs"]) or None, **hp)
    except Exception as exc:  # noqa: BLE001 - SB3 raises TypeError, ValueError, AssertionError, KeyError ...
        raise ConfigError(f"{src}: hyperparams/policy_kwargs/policy rejected by {Algo.__name__} "
                          f"({_one_line(exc)})") from None
    del model
    env.close()


# ----------------------------------------------------------------------------- checkpoints
CHECKPOINT_GLOB = "rl_model_*_steps.complete.json"


def checkpoint_stem(ck_dir: Path, steps: int) -> Path:
    return Path(ck_dir) / f"rl_model_{steps}_steps"


def latest_checkpoint(run_dir) -> Path | None:
    """The stem of the newest complete checkpoint in ``run_dir/checkpoints`` (or None)."""
    found = []
    for marker in (Path(run_dir) / "checkpoints").glob(CHECKPOINT_GLOB):
        try:
            steps = int(marker.name.split("_")[2])
            info = json.loads(marker.read_text())
        except (ValueError, IndexError, OSError):
            continue
        stem = marker.with_name(marker.name[: -len(".complete.json")])
        if all((stem.parent / f).is_file() for f in info.get("files", ())):
            found.append((steps, stem))
    return max(found)[1] if found else None


def _get(obj, dotted: str):
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def save_checkpoint(model, venv, stem: Path, save_replay: bool) -> Path:
    """A complete, resumable checkpoint (see the module docstring); the marker is written last."""
    from cpvt_agents.safe_model import save_safe

    from stable_baselines3.common.vec_env import VecNormalize

    stem.parent.mkdir(parents=True, exist_ok=True)
    vn = venv if isinstance(venv, VecNormalize) else None
    files = []
    with atomic_path(stem.with_name(stem.name + ".zip"), ".zip") as tmp:
        model.save(str(tmp))
    files.append(stem.name + ".zip")
    files += [p.name for p in save_safe(model, stem, vn).values() if p.is_file()]
    if vn is not None:  # SB3's CheckpointCallback name, for SB3 users (cpvt reads .norm.npz)
        pkl = stem.with_name(stem.name.replace("rl_model_", "rl_model_vecnormalize_") + ".pkl")
        with atomic_path(pkl) as tmp:
            vn.save(str(tmp))
        files.append(pkl.name)
    state_names, tensor_names = model._get_torch_save_params()
    state = {"format": "cpvt-train-state", "num_timesteps": int(model.num_timesteps),
             "n_updates": int(getattr(model, "_n_updates", 0)), "episode_num": int(getattr(model, "_episode_num", 0)),
             "state_dicts": {n: _get(model, n).state_dict() for n in state_names if n != "policy"},
             "tensors": {n: _get(model, n).detach().clone() for n in tensor_names},
             "torch_rng": __import__("torch").get_rng_state(),
             "action_space_rng": model.action_space.np_random.bit_generator.state}
    torch_save(state, stem.with_name(stem.name + ".train.pt"))
    np_state = np.random.get_state()
    py_state = random.getstate()
    noise = getattr(model, "action_noise", None)
    extra = {"noise_prev": np.asarray(noise.noise_prev)} if noise is not None and hasattr(noise, "noise_prev") else {}
    write_npz(stem.with_name(stem.name + ".rng.npz"), np_keys=np_state[1], np_pos=np.array(np_state[2]),
              np_has_gauss=np.array(np_state[3]), np_gauss=np.array(np_state[4]),
              py_version=np.array(py_state[0]), py_state=np.array(py_state[1], np.uint64),
              py_gauss=np.array(np.nan if py_state[2] is None else py_state[2]), **extra)
    files += [stem.name + ".train.pt", stem.name + ".rng.npz"]
    rb = getattr(model, "replay_buffer", None)
    if save_replay and rb is not None:
        arrays = {k: getattr(rb, k) for k in ("observations", "next_observations", "actions", "rewards", "dones",
                                              "timeouts") if getattr(rb, k, None) is not None}
        write_npz(stem.with_name(stem.name + ".replay.npz"), pos=np.array(rb.pos), full=np.array(rb.full), **arrays)
        files.append(stem.name + ".replay.npz")
    write_json(stem.with_name(stem.name + ".complete.json"),
               {"num_timesteps": int(model.num_timesteps), "files": files, "replay_buffer": save_replay and rb is not None})
    return stem


def restore_checkpoint(model, venv, stem: Path) -> None:
    """Sets a freshly built model (and its VecNormalize) to the checkpoint's state; no pickle is read."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    from cpvt_agents.safe_model import apply_norm, load_norm, safe_files

    where = stem.with_name(stem.name + ".train.pt")
    try:
        blob = torch.load(safe_files(stem)["policy"], map_location="cpu", weights_only=True)
        model.policy.load_state_dict(blob["state_dict"], strict=True)
        state = torch.load(where, map_location="cpu", weights_only=True)
        for n, sd in state["state_dicts"].items():
            _get(model, n).load_state_dict(sd)
        for n, t in state["tensors"].items():
            with torch.no_grad():
                _get(model, n).copy_(t)
    except Exception as exc:  # noqa: BLE001 - damaged or foreign checkpoint files
        raise InputError(f"--resume: checkpoint {stem.name} cannot be restored ({_one_line(exc)})") from None
    model.num_timesteps = state["num_timesteps"]
    model._n_updates = state["n_updates"]
    model._episode_num = state["episode_num"]
    torch.set_rng_state(state["torch_rng"])
    model.action_space.np_random.bit_generator.state = state["action_space_rng"]
    with np.load(stem.with_name(stem.name + ".rng.npz"), allow_pickle=False) as d:
        np.random.set_state(("MT19937", d["np_keys"], int(d["np_pos"]), int(d["np_has_gauss"]), float(d["np_gauss"])))
        g = float(d["py_gauss"])
        random.setstate((int(d["py_version"]), tuple(int(x) for x in d["py_state"]), None if np.isnan(g) else g))
        if "noise_prev" in d.files and getattr(model, "action_noise", None) is not None:
            model.action_noise.noise_prev = d["noise_prev"].copy()
    if isinstance(venv, VecNormalize):
        apply_norm(venv, load_norm(safe_files(stem)["norm"]))
    rp = stem.with_name(stem.name + ".replay.npz")
    rb = getattr(model, "replay_buffer", None)
    if rb is not None and rp.is_file():
        with np.load(rp, allow_pickle=False) as d:
            for k in d.files:
                if k not in ("pos", "full"):
                    if getattr(rb, k).shape != d[k].shape:
                        raise InputError(f"--resume: {rp.name}: {k} has shape {d[k].shape}, the buffer "
                                         f"{getattr(rb, k).shape} (buffer_size changed?)")
                    getattr(rb, k)[...] = d[k]
            rb.pos, rb.full = int(d["pos"]), bool(d["full"])


def passive_baseline(cfg: dict, eval_seed: int, n: int) -> list[dict]:
    """Passive episodes on the evaluation seeds ``eval_seed + i`` (the raw env: no residual, no
    normalisation): the reference of the σ reduction the training logs report."""
    import gymnasium as gym

    from cpvt_agents.base import PassiveController
    from cpvt_agents.evaluate_episode import run_episode

    env = gym.make(cfg["env_id"], **dict(cfg["env_kwargs"], final_metrics=True))
    try:
        return [run_episode(env, PassiveController(), eval_seed + i)["metrics"] for i in range(n)]
    finally:
        env.close()


def _domain_figures(infos: list[dict], passive: list[dict]) -> dict:
    """The domain metrics of the evaluation episodes (their final infos) against passive."""
    sig = np.array([i["metrics"]["std_N"] for i in infos])
    mean = np.array([i["metrics"]["mean_N"] for i in infos])
    psig = np.array([p["std_N"] for p in passive])
    pmean = np.array([p["mean_N"] for p in passive])
    act = np.concatenate([np.asarray(i.get("actuator_force_N_history", ()), float) for i in infos])
    return {"eval/sigma_N": float(sig.mean()), "eval/passive_sigma_N": float(psig.mean()),
            "eval/sigma_reduction_pct": float(100.0 * np.mean((psig - sig) / psig)),
            "eval/mean_shift_N": float(np.mean(mean - pmean)),
            "eval/actuator_rms_N": float(np.sqrt(np.mean(act**2))) if act.size else 0.0}


def _callbacks(cfg, out_dir: Path, venv, eval_env, n_envs: int, eval_seed: int, passive: list[dict]):
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

    from cpvt_agents.safe_model import save_safe

    class SafeCheckpoint(BaseCallback):
        def __init__(self, freq: int):
            super().__init__()
            self.freq, self.last = freq, None

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            if self.last is None:
                self.last = (n - n_envs) // self.freq
            if n // self.freq > self.last:
                self.last = n // self.freq
                save_checkpoint(self.model, venv, checkpoint_stem(out_dir / "checkpoints", n),
                                cfg["save_replay_buffer"])
            return True

    class SaveBest(BaseCallback):
        def _on_step(self) -> bool:
            (out_dir / "eval").mkdir(parents=True, exist_ok=True)
            with atomic_path(out_dir / "eval" / "best_model.zip", ".zip") as tmp:
                self.model.save(str(tmp))
            from stable_baselines3.common.vec_env import VecNormalize

            vn = venv if isinstance(venv, VecNormalize) else None
            save_safe(self.model, out_dir / "eval" / "best_model", vn)
            if vn is not None:  # the statistics as SB3 users load them (VecNormalize.load), beside the pickle
                with atomic_path(out_dir / "eval" / "vecnormalize.pkl") as tmp:
                    vn.save(str(tmp))
            return True

    class DomainEval(EvalCallback):
        """EvalCallback whose episodes are the fixed seeds ``eval_seed + i`` (one per eval
        sub-env), logging the domain metrics (σ, σ reduction against passive on the same
        seeds, mean shift, actuator rms) with the reward, to every logger output."""

        def _on_step(self) -> bool:
            if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
                self.eval_env.seed(eval_seed)
                self._infos = []
            return super()._on_step()

        def _log_success_callback(self, locals_, globals_) -> None:
            super()._log_success_callback(locals_, globals_)
            if locals_["done"]:
                self._infos.append(locals_["info"])
                if len(self._infos) == self.n_eval_episodes:
                    for k, v in _domain_figures(self._infos, passive).items():
                        self.logger.record(k, v)

    class EpisodeMetrics(BaseCallback):
        """``rollout/episode_force_std_N``: the mean over the episodes of the last log interval."""

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", ()):
                if "episode" in info and "episode_force_std_N" in info:
                    self.logger.record_mean("rollout/episode_force_std_N", float(info["episode_force_std_N"]))
            return True

    return [SafeCheckpoint(cfg["checkpoint_freq"]), EpisodeMetrics(),
            DomainEval(eval_env, n_eval_episodes=cfg["eval_episodes"], eval_freq=max(cfg["eval_freq"] // n_envs, 1),
                       callback_on_new_best=SaveBest(), log_path=str(out_dir / "eval"), deterministic=True)]


EVAL_SEED_OFFSET = 10_000  # evaluation episodes during training: seeds seed + 10000 + i
_APPEND_MONITOR = [False]  # a run resumed in place appends to its monitor files instead of replacing them
# what a train run writes into its directory; --overwrite removes these (and only these) first
RUN_OUTPUTS = ("checkpoints", "eval", "logs", "monitor", "model.zip", "model.policy.pt", "model.json",
               "model.norm.npz", "vecnormalize.pkl", "feedforward_schedule.npz", "config.yaml")
LOG_DIR = "logs"


def _logger(out_dir: Path, start_step: int):
    """SB3's logger to stdout, ``logs/progress.csv`` and (when tensorboard is installed)
    TensorBoard events in ``logs/``. A resumed run keeps the earlier ``progress.csv`` as
    ``progress.until_N.csv``."""
    from stable_baselines3.common.logger import configure

    logs = out_dir / LOG_DIR
    old = logs / "progress.csv"
    if start_step > 0 and old.is_file():
        old.replace(logs / f"progress.until_{start_step}.csv")
    formats = ["stdout", "csv"] + (["tensorboard"] if importlib.util.find_spec("tensorboard") else [])
    return configure(str(logs), formats)


def _plain(v):
    """A config value as config.yaml stores it (tuples as lists ...), for comparisons."""
    return yaml.safe_load(yaml.safe_dump(v))


def _check_resume(cfg: dict, src: str, resume: Path) -> Path:
    if not resume.is_dir():
        raise ConfigError(f"--resume {resume}: not a directory")
    stem = latest_checkpoint(resume)
    if stem is None:
        raise ConfigError(f"--resume {resume}: no complete checkpoint in {resume / 'checkpoints'} "
                          f"({CHECKPOINT_GLOB} with its files)")
    old_cfg_path = resume / "config.yaml"
    if old_cfg_path.is_file():
        from cpvt_env.config import read_yaml_file

        old = read_yaml_file(old_cfg_path) or {}
        if isinstance(old.get("env_kwargs"), dict):  # the options it trained with (a line run's target)
            from cpvt_agents.sb3 import run_env_kwargs

            old["env_kwargs"] = run_env_kwargs(old)
        if isinstance(old.get("residual"), dict):  # a run from before a key was added: the key's default
            old["residual"] = dict(old["residual"])
            for key in set(cfg.get("residual") or {}) - set(old["residual"]):
                if cfg["residual"][key] is None:
                    old["residual"][key] = None
        for k in RESUME_KEYS:
            if k in old and _plain(old.get(k)) != _plain(cfg.get(k)):
                diff = ""
                if isinstance(old.get(k), dict) and isinstance(cfg.get(k), dict):
                    keys = sorted(str(x) for x in set(old[k]) | set(cfg[k])
                                  if _plain(old[k].get(x)) != _plain(cfg[k].get(x)))
                    diff = f" (in {', '.join(keys)})" if keys else ""
                raise ConfigError(f"{src}: {k} differs from the resumed run's ({old_cfg_path}){diff}; "
                                  "resume with the config the run was trained with")
    return stem


def _check_seeds_not_test(cfg: dict, seed: int) -> None:
    """Every seed a run uses (its envs seed .. seed + n_envs - 1, its evaluation episodes from
    seed + 10000, a residual schedule's fit seeds) stays out of cpvt benchmark's test seeds."""
    from cpvt_train.benchmark import TEST_SEEDS

    n_envs = int(cfg.get("n_envs", 1) or 1)
    ranges = [("--seed (its envs)", seed, seed + n_envs),
              ("--seed (its evaluation episodes, seed + 10000 ..)", seed + EVAL_SEED_OFFSET,
               seed + EVAL_SEED_OFFSET + int(cfg.get("eval_episodes", 0) or 0))]
    res = cfg.get("residual") or {}
    if res.get("fit_seed") is not None:
        n_fit = max(1, len(res.get("speeds_kmh", []) or [1])) * max(1, int(res.get("fit_iterations", 1) or 1))
        ranges.append(("residual.fit_seed", int(res["fit_seed"]), int(res["fit_seed"]) + n_fit))
    for what, lo, hi in ranges:
        if lo < TEST_SEEDS.stop and hi > TEST_SEEDS.start:
            raise InputError(f"{what}: seeds {lo}..{hi - 1} reach the test seeds {TEST_SEEDS.start}..{TEST_SEEDS.stop - 1} "
                             f"reserved for cpvt benchmark; choose a seed below {TEST_SEEDS.start - EVAL_SEED_OFFSET - 1000}")


def _line_env_default(option: str):
    """The line env's default for ``option`` (its signature)."""
    from cpvt_env.envs.line_env import ActivePantographLineEnv

    return inspect.signature(ActivePantographLineEnv.__init__).parameters[option].default


def train(config: str, timesteps: int | None = None, seed: int | None = None, out: str | None = None,
          resume: str | None = None, progress: bool = True, overwrite: bool = False,
          cache_dir: str | None = None) -> Path:
    """Checks everything, then trains (see the module docstring); returns the final model's path.
    ``seed`` defaults to 0, or with ``resume`` to the resumed run's seed (another one is refused).
    ``cache_dir``: a residual config's schedule fits are cached there (:func:`fit_schedule`)."""
    cfg = load_train_config(config)
    src = cfg.get("_source", config)
    if cfg["env_id"] == LINE_ENV_ID:  # the run's config.yaml records the target it trains on, default or not
        cfg["env_kwargs"] = dict(cfg["env_kwargs"])
        cfg["env_kwargs"].setdefault("target_force_N", _line_env_default("target_force_N"))
    if resume:
        prev = None
        with contextlib.suppress(OSError, yaml.YAMLError, TypeError, KeyError, ValueError):
            prev = int(yaml.safe_load((Path(resume) / "config.yaml").read_text())["seed"])
        if seed is not None and prev is not None and seed != prev:
            raise InputError(f"--seed {seed}: the run in {resume} was trained with seed {prev}; resume it with that "
                             f"seed (or leave --seed out)")
        seed = prev if seed is None and prev is not None else seed
    seed = 0 if seed is None else int(seed)
    _check_seeds_not_test(cfg, seed)
    noise = _check_before_training(cfg, src, resume)
    resume_dir = Path(resume) if resume else None
    stem = _check_resume(cfg, src, resume_dir) if resume_dir is not None else None
    out_dir = Path(out) if out is not None else (resume_dir or Path("runs/train"))
    in_place = resume_dir is not None and out_dir.resolve() == resume_dir.resolve()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # EN 50119 speed warnings inside the speed range are known
        _dry_run(cfg, src, noise)
    n_total = int(timesteps or cfg["n_timesteps"])
    lock = prepare_out_dir(out_dir, "train", overwrite=overwrite, resume=in_place)
    _APPEND_MONITOR[0] = in_place
    if overwrite and not in_place:  # replace the earlier run: its checkpoints must not be resumed into this one
        import shutil

        for name in RUN_OUTPUTS:
            p = out_dir / name
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()
    try:
        resolved = dict(cfg, n_timesteps=n_total, seed=seed, resumed_from=str(stem) if stem else None)
        resolved.pop("_source", None)
        # written before training, so checkpoints can be evaluated while the run goes on
        write_text(out_dir / "config.yaml", yaml.safe_dump({"config": config, **resolved}, sort_keys=False))
        lock.commit()  # from here on the directory holds this run (its checkpoints can be resumed)
        return _train(cfg, src, out_dir, n_total, seed, stem, resume_dir, noise, progress, cache_dir)
    finally:
        lock.release()


def _train(cfg, src, out_dir: Path, n_total: int, seed: int, stem, resume_dir, noise, progress: bool,
           cache_dir: str | None = None) -> Path:
    import stable_baselines3 as sb3
    from stable_baselines3.common.vec_env import VecNormalize

    from cpvt_agents.safe_model import save_safe

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # EN 50119 speed warnings inside the speed range are known
        schedule = None
        if cfg.get("residual"):
            schedule = out_dir / SCHEDULE_FILE
            if resume_dir is not None:
                if (resume_dir / SCHEDULE_FILE).resolve() != schedule.resolve():
                    with atomic_path(schedule) as tmp:
                        tmp.write_bytes((resume_dir / SCHEDULE_FILE).read_bytes())
            else:
                try:
                    fit_schedule(cfg, schedule, progress, cache_dir)
                except (ValueError, TypeError) as exc:  # a bad env option
                    raise ConfigError(f"{src}: env_kwargs: {exc}") from None
        eval_seed = seed + EVAL_SEED_OFFSET
        try:
            venv = _vec_env(cfg, seed, schedule=schedule, monitor_dir=out_dir / "monitor")
            # one sub-env per evaluation episode, seeded eval_seed + i at every evaluation (DomainEval)
            eval_env = _vec_env(cfg, eval_seed, n_envs=cfg["eval_episodes"], schedule=schedule,
                                monitor_dir=out_dir / "eval" / "monitor", env_kwargs={"final_metrics": True},
                                kind="batched" if cfg["vec_env"] == "batched" else "dummy")
        except (ValueError, TypeError) as exc:
            raise ConfigError(f"{src}: env_kwargs: {exc}") from None
        passive = passive_baseline(cfg, eval_seed, cfg["eval_episodes"])
        if cfg["normalize_obs"]:
            venv = VecNormalize(venv, norm_obs=True, norm_reward=False)
            eval_env = VecNormalize(eval_env, norm_obs=True, norm_reward=False, training=False)
        Algo = getattr(sb3, ALGOS[cfg["algo"]])
        hp = _hyperparams(cfg, src, noise, venv.action_space.shape[0])
        model = Algo(cfg["policy"], venv, seed=seed, device="cpu", verbose=0,
                     policy_kwargs=copy.deepcopy(cfg["policy_kwargs"]) or None, **hp)
        if stem is not None:
            restore_checkpoint(model, venv, stem)
        model.set_logger(_logger(out_dir, model.num_timesteps))
        if cfg["normalize_obs"]:
            eval_env.obs_rms = venv.obs_rms
        n_envs = venv.num_envs
        show = progress and all(importlib.util.find_spec(m) is not None for m in ("rich", "tqdm"))
        if progress and not show:
            print("(no progress bar: rich is not installed; pip install -e '.[train]')", flush=True)
        remaining = n_total - model.num_timesteps
        try:
            if remaining > 0:
                model.learn(total_timesteps=remaining,
                            callback=_callbacks(cfg, out_dir, venv, eval_env, n_envs, eval_seed, passive),
                            progress_bar=show, reset_num_timesteps=stem is None, log_interval=1)
        finally:
            model.logger.close()  # progress.csv and the TensorBoard writer flushed and closed
        ck = checkpoint_stem(out_dir / "checkpoints", model.num_timesteps)
        if not (ck.parent / (ck.name + ".complete.json")).is_file():
            save_checkpoint(model, venv, ck, cfg["save_replay_buffer"])  # the final state, resumable
        with atomic_path(out_dir / "model.zip", ".zip") as tmp:
            model.save(str(tmp))
        vn = venv if cfg["normalize_obs"] else None
        if vn is not None:
            with atomic_path(out_dir / "vecnormalize.pkl") as tmp:
                venv.save(str(tmp))
        save_safe(model, out_dir / "model", vn)
        venv.close()
        eval_env.close()
    return out_dir / "model.zip"
