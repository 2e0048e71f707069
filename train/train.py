"""``cpvt train``: stable-baselines3 training from an rl-zoo3-style YAML config
(``configs/train/<algo>_<env>.yaml``).

Writes to ``--out``: ``config.yaml`` (the resolved config and the command's
arguments; written first), ``feedforward_schedule.npz`` (with a ``residual``
section: the ILC schedule, fitted before training), ``model.zip``,
``vecnormalize.pkl`` (observation statistics, when normalised),
``checkpoints/``, ``eval/`` (EvalCallback logs and the best model) and
TensorBoard logs in ``tb/`` when tensorboard is installed.
Episode metrics reach the logs through ``Monitor(info_keywords=...)``.
``--resume DIR`` continues from the model and statistics saved in DIR.
"""

from __future__ import annotations

import importlib.util
import warnings
from pathlib import Path

import yaml

import cpvt_env  # noqa: F401  (registers the ids)
from cpvt_env.config import load_config
from cpvt_env.errors import ConfigError

ALGOS = {"sac": "SAC", "td3": "TD3", "ppo": "PPO"}
INFO_KEYS = ("episode_force_std_N",)


SCHEDULE_FILE = "feedforward_schedule.npz"


def fit_schedule(cfg: dict, path: Path, progress: bool = True) -> Path:
    """Fit the ILC feedforward schedule a residual config asks for (seeds ``fit_seed``...,
    never the training or evaluation seeds) and save it to ``path``."""
    import gymnasium as gym

    from agents.feedforward import FeedforwardSchedule

    res = cfg["residual"]
    # fitted on the nominal line (the line is known), without training-time randomisation
    kw = {k: v for k, v in cfg["env_kwargs"].items()
          if k not in ("speed_kmh", "catenary_perturbation", "position_error_m")}
    kw["final_metrics"] = False

    def report(i, n, speed, sigma):
        if progress:
            print(f"feedforward schedule {i}/{n}: {speed:g} km/h, raw sigma {sigma:.2f} N in the last pass", flush=True)

    sched = FeedforwardSchedule.fit_grid(lambda s: gym.make(cfg["env_id"], speed_kmh=s, **kw), res["speeds_kmh"],
                                         seed=res["fit_seed"], progress=report, iterations=res["fit_iterations"])
    sched.save(path)
    return path


def _vec_env(cfg: dict, seed: int, n_envs: int | None = None, schedule: Path | None = None):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    wrapper, wrapper_kwargs = None, None
    if cfg.get("residual"):
        from agents.residual import ResidualWrapper

        wrapper, wrapper_kwargs = ResidualWrapper, {"schedule": str(schedule), "scale": cfg["residual"]["scale"]}

    env_id = cfg["env_id"]
    if "/" in env_id and cfg["vec_env"] == "subproc":  # children import the package through the module form
        env_id = "cpvt_env:" + env_id.split("/", 1)[1]
    cls = SubprocVecEnv if cfg["vec_env"] == "subproc" and (n_envs or cfg["n_envs"]) > 1 else DummyVecEnv
    return make_vec_env(env_id, n_envs=n_envs or cfg["n_envs"], seed=seed, env_kwargs=cfg["env_kwargs"],
                        vec_env_cls=cls, monitor_kwargs={"info_keywords": INFO_KEYS},
                        wrapper_class=wrapper, wrapper_kwargs=wrapper_kwargs)


def _check_before_training(cfg: dict, src: str, resume: str | None):
    """One-line ConfigErrors for what would otherwise fail minutes later; returns (noise_type, noise_std) or None."""
    hp = cfg["hyperparams"]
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
    return noise


def train(config: str, timesteps: int | None = None, seed: int = 0, out: str = "runs/train",
          resume: str | None = None, progress: bool = True) -> Path:
    import stable_baselines3 as sb3
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecNormalize

    cfg = load_config("train", config)
    src = cfg.get("_source", config)
    noise = _check_before_training(cfg, src, resume)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    n_total = int(timesteps or cfg["n_timesteps"])
    resolved = dict(cfg, n_timesteps=n_total, seed=seed, resumed_from=resume)
    resolved.pop("_source", None)
    # written first, so checkpoints can be evaluated while the run goes on
    (out_dir / "config.yaml").write_text(yaml.safe_dump({"config": config, **resolved}, sort_keys=False))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # EN 50119 speed warnings inside the speed range are known
        schedule = None
        if cfg.get("residual"):
            schedule = out_dir / SCHEDULE_FILE
            if resume:
                import shutil

                if (Path(resume) / SCHEDULE_FILE).resolve() != schedule.resolve():
                    shutil.copyfile(Path(resume) / SCHEDULE_FILE, schedule)
            else:
                try:
                    fit_schedule(cfg, schedule, progress)
                except (ValueError, TypeError) as exc:  # a bad env option
                    raise ConfigError(f"{src}: env_kwargs: {exc}") from None
        try:
            venv = _vec_env(cfg, seed, schedule=schedule)
            eval_env = _vec_env(cfg, seed + 10_000, n_envs=1, schedule=schedule)
        except (ValueError, TypeError) as exc:
            raise ConfigError(f"{src}: env_kwargs: {exc}") from None
        if cfg["normalize_obs"]:
            if resume:
                venv = VecNormalize.load(str(Path(resume) / "vecnormalize.pkl"), venv)
            else:
                venv = VecNormalize(venv, norm_obs=True, norm_reward=False)
            eval_env = VecNormalize(eval_env, norm_obs=True, norm_reward=False, training=False)
            eval_env.obs_rms = venv.obs_rms
        Algo = getattr(sb3, ALGOS[cfg["algo"]])
        tb = str(out_dir / "tb") if importlib.util.find_spec("tensorboard") else None
        if resume:
            model = Algo.load(str(Path(resume) / "model.zip"), env=venv, device="cpu", tensorboard_log=tb)
        else:
            hp = {k: v for k, v in cfg["hyperparams"].items() if k not in ("noise_type", "noise_std")}
            if noise is not None:
                import numpy as np
                from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

                noise_cls = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
                n_act = venv.action_space.shape[0]
                hp["action_noise"] = noise_cls[noise[0]](np.zeros(n_act), noise[1] * np.ones(n_act))
            model = Algo(cfg["policy"], venv, seed=seed, device="cpu", verbose=0, tensorboard_log=tb,
                         policy_kwargs=cfg["policy_kwargs"] or None, **hp)
        n_envs = venv.num_envs
        callbacks = [
            CheckpointCallback(max(cfg["checkpoint_freq"] // n_envs, 1), str(out_dir / "checkpoints"),
                               save_vecnormalize=True),
            EvalCallback(eval_env, n_eval_episodes=cfg["eval_episodes"], eval_freq=max(cfg["eval_freq"] // n_envs, 1),
                         best_model_save_path=str(out_dir / "eval"), log_path=str(out_dir / "eval"), deterministic=True),
        ]
        show = progress and importlib.util.find_spec("rich") is not None
        model.learn(total_timesteps=n_total, callback=callbacks, progress_bar=show,
                    reset_num_timesteps=resume is None)
        model.save(str(out_dir / "model.zip"))
        if cfg["normalize_obs"]:
            venv.save(str(out_dir / "vecnormalize.pkl"))
        venv.close()
        eval_env.close()
    return out_dir / "model.zip"
