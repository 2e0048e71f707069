"""Any stable-baselines3 policy as a controller (deterministic actions), including
residual policies trained over a feedforward schedule (``agents.residual``)."""

from __future__ import annotations

import math

from pathlib import Path

import numpy as np

from cpvt_env import LINE_ENV_ID
from cpvt_env.envs import is_line_env
from cpvt_env.errors import InputError

from .base import Controller
from .residual import residual_command, with_feedforward

PRE_QUASI_STATIC_TARGET_N = 120.0  # N: the line env's default target_force_N until 2026-12-19


def run_env_kwargs(cfg: dict) -> dict:
    """The env options a training run's config (``config.yaml``) trained with: its
    ``env_kwargs``, with the fixed 120 N target of the line env's runs from before the
    quasi-static default (training runs now write the target they used)."""
    kw = dict(cfg.get("env_kwargs") or {})
    if cfg.get("env_id") == LINE_ENV_ID and "target_force_N" not in kw:
        kw["target_force_N"] = PRE_QUASI_STATIC_TARGET_N
    return kw


class SB3Controller(Controller):
    """A trained SAC, TD3 or PPO policy as a controller.

    By default only the safe form is read (``agents.safe_model``): ``STEM.policy.pt``
    (weights, ``torch.load(weights_only=True)``), ``STEM.json`` (network settings) and
    ``STEM.norm.npz`` (observation statistics), where ``path`` is ``STEM.zip``,
    ``STEM.policy.pt`` or ``STEM``. An SB3 ``.zip`` and a ``vecnormalize.pkl`` are
    pickles that can run code when loaded: they are read only with
    ``trust_pickle=True`` (CLI ``--trust-pickle``), and only when no safe form exists.

    When the training config (``config.yaml``, beside the model or, for
    ``checkpoints/`` and ``eval/`` models, in the run directory above) has a
    ``residual`` section, the feedforward schedule beside it
    (``feedforward_schedule.npz``) is added to the policy's scaled correction, as
    in training.

    ``online_gain`` (line schedules only; default: the training config's ``residual.online_gain``,
    none if it has none): the schedule keeps learning on-line under the policy, span by span, as
    ``feedforward-adaptive`` does (:class:`~cpvt_agents.line_schedule.AdaptiveLineSchedule`);
    the policy is unchanged.

    ``base`` (line schedules only): ``"schedule"`` (default) keeps the shipped schedule's tables
    under the policy; ``"fitted"`` fits, at :meth:`fit` on a line env of one speed, the
    ``feedforward`` baseline's table on that env's training lines and runs the policy over it
    (:class:`~cpvt_agents.line_schedule.FittedLineTable`; with ``online_gain`` it keeps learning
    on-line). On a catenary env both refit the schedule there, as before.

    ``residual_gain`` (residual models only; default none: 1, as trained): the policy's
    correction is multiplied by this factor at run time (the command ``u_ff + gain * scale *
    residual``, clipped as in training); the policy is unchanged. A gain below 1 keeps less of
    a correction learned over another base than the one the model runs over."""

    name = "sb3"

    def __init__(self, path: str | Path, trust_pickle: bool = False, zoo_params: str | Path | None = None,
                 online_gain: float | None = None, base: str = "schedule", residual_gain: float | None = None):
        from .safe_model import has_safe_form, load_policy, stem_of

        self.path = Path(path)
        if online_gain is not None:
            from .line_feedforward import check_online_gain

            online_gain = check_online_gain(online_gain)
        self.online_gain = online_gain
        self.residual_gain = None if residual_gain is None else check_residual_gain(residual_gain)  # before loading
        from .line_schedule import BASES

        if base not in BASES:
            raise InputError(f"base must be one of {', '.join(BASES)}, got {base!r}")
        self.base = base
        self._zoo = Path(zoo_params) if zoo_params is not None else None
        stem = stem_of(self.path)
        if has_safe_form(self.path):
            self.model, self.settings, norm = load_policy(self.path)  # .model: the policy; .predict as SB3's
            self.obs_rms = None
            if norm is not None and norm["norm_obs"]:
                self.obs_rms = _Stats(norm["obs_mean"], norm["obs_var"])
                self.clip_obs, self.eps = float(norm["clip_obs"]), float(norm["epsilon"])
        elif not self.path.is_file():
            raise FileNotFoundError(f"controller model not found: {self.path}")
        else:
            self._load_pickled(stem, trust_pickle)
        self.env_kwargs, self.schedule, self.scale = {}, None, 0.0
        self.env_id = None  # the env it was trained on, where its run says so
        if self._zoo is not None:  # an rl-zoo3 run: env options from its config.yml / args.yml
            self.env_kwargs = zoo_env_kwargs(self._zoo)
        else:
            self._read_run_config()
        for what, given in (("online_gain", self.online_gain is not None), ("base 'fitted'", base == "fitted")):
            if given and not hasattr(self.schedule, "span_index"):
                raise ValueError(f"{self.path}: {what} needs a residual model over a line schedule")
        if self.residual_gain is not None:
            if self.schedule is None:
                raise ValueError(f"{self.path}: residual_gain needs a residual model (a feedforward schedule under "
                                 "the policy)")
            self.scale *= self.residual_gain

    def _read_run_config(self) -> None:
        """The training run's ``config.yaml`` (beside the model, or in the run directory above
        ``checkpoints/`` and ``eval/``): its env id and options (observation layout, actuator)
        and, for a residual, the feedforward schedule beside it."""
        run_dir = self.path.parent
        if not (run_dir / "config.yaml").is_file() and run_dir.name in ("checkpoints", "eval"):
            run_dir = run_dir.parent
        cfg_path = run_dir / "config.yaml"
        if not cfg_path.is_file():
            return
        from cpvt_env.config import read_yaml_file

        cfg = read_yaml_file(cfg_path)
        if not isinstance(cfg, dict):
            raise InputError(f"{cfg_path}: not a training config (a mapping)")
        self.env_kwargs = run_env_kwargs(cfg)  # its observation keeps the target it trained on
        self.env_id = cfg.get("env_id")
        if cfg.get("residual"):
            from .line_schedule import load_schedule

            sched = run_dir / "feedforward_schedule.npz"
            if not sched.is_file():
                raise FileNotFoundError(f"residual model {self.path} needs {sched.name} beside it")
            self.schedule, self.scale = load_schedule(sched), float(cfg["residual"]["scale"])
            trained_gain = cfg["residual"].get("online_gain")
            if self.online_gain is None and trained_gain is not None:  # the base it was trained over
                from .line_feedforward import check_online_gain

                self.online_gain = check_online_gain(trained_gain, f"{cfg_path}: residual.online_gain")

    def _load_pickled(self, stem: Path, trust_pickle: bool) -> None:
        """The SB3 zip and the ``vecnormalize.pkl`` beside it: these unpickle, so only with
        ``trust_pickle`` (the user's explicit flag); otherwise the one-line refusal."""
        from .safe_model import refuse_pickle

        if not trust_pickle:
            refuse_pickle(self.path)
        import pickle

        from stable_baselines3 import PPO, SAC, TD3

        last = None
        for cls in (SAC, TD3, PPO):
            try:
                self.model = cls.load(str(self.path), device="cpu")
                break
            except Exception as exc:  # noqa: BLE001 - try the next algorithm
                last = exc
        else:
            raise InputError(f"{self.path}: not a SAC, TD3 or PPO model ({str(last).splitlines()[0][:200]})")
        self.obs_rms = None
        for norm in (*((self._zoo / "vecnormalize.pkl",) if self._zoo is not None else ()),
                     self.path.with_name("vecnormalize.pkl"),
                     self.path.with_name(self.path.name.replace("rl_model_", "rl_model_vecnormalize_")
                                         .replace(".zip", ".pkl"))):
            if norm.is_file() and norm != self.path:
                try:
                    with open(norm, "rb") as fh:
                        vn = pickle.load(fh)
                    self.obs_rms, self.clip_obs, self.eps = vn.obs_rms, vn.clip_obs, vn.epsilon
                except Exception as exc:  # noqa: BLE001 - a damaged or foreign pickle
                    raise InputError(f"{norm}: not a readable VecNormalize file ({type(exc).__name__})") from None
                break

    # per-episode draws and training-only settings, which an evaluation sets itself
    TRAINING_ONLY = ("speed_kmh", "final_metrics", "track_class", "catenary_perturbation", "position_error_m",
                     "actuator_ranges", "odometry_error_pct", "balise_spacing_m", "line_seed", "line_seeds",
                     "line_weights")

    def env_options(self) -> dict:
        """The training env's options that shape the observation (preview, section progress,
        actuator, ...), without its per-episode randomisation. A line mix stays (without its
        weights): a scoring env names its own line, and :meth:`fit` refuses one that mixes
        catenaries."""
        return {k: v for k, v in self.env_kwargs.items() if k not in self.TRAINING_ONLY}

    def predict(self, obs):
        o = np.asarray(obs, np.float32)
        u_ff = 0.0
        if self.schedule is not None:
            u_ff = float(self.schedule.predict(o)[0])
            o = with_feedforward(o, u_ff)
        if self.obs_rms is not None:
            o = np.clip((o - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.eps), -self.clip_obs, self.clip_obs)
        a, _ = self.model.predict(o.astype(np.float32), deterministic=True)
        a = np.asarray(a, np.float32).reshape(1)
        if self.schedule is not None:
            a = np.array([residual_command(u_ff, a[0], self.scale)[1]], np.float32)
            env_max = getattr(self, "_env_max", None)
            if env_max is not None and env_max != self.schedule.max_force:
                # the command in N (the residual arithmetic works in fractions of the schedule's limit)
                # saturates at this env's actuator limit instead of being scaled by it
                a = np.clip(a * np.float32(self.schedule.max_force / env_max), -1.0, 1.0).astype(np.float32)
        return a

    def fit(self, env, seed: int = 0):
        """Records the env's actuator force limit (see :meth:`predict`) and checks that a line
        schedule's observation layout is this env's. A line schedule on a catenary env (not a
        generated line: its tables belong to another catenary) is refitted there first, on the
        env's own training draws from ``seed``, as the ``feedforward`` baseline is; the policy is
        kept (:meth:`LineFeedforwardSchedule.refit`; a set of schedules refits its member for
        that catenary). On a line env a set gives the schedule of the env's catenary."""
        self._env_max = float(env.unwrapped.actuator["max_force_N"])
        shipped = getattr(self, "_line_schedule", self.schedule)  # what a fit before may have replaced
        if shipped is not None and hasattr(shipped, "span_index"):
            from .line_schedule import LineScheduleSet

            self._line_schedule = base = shipped
            if not is_line_env(env):
                sched = base.refit(env, seed)
            elif isinstance(base, LineScheduleSet):  # the tables of the env's catenary
                cats = sorted(env.unwrapped.catenaries)
                if len(cats) > 1:
                    raise ValueError(f"{self.path}: trained on a line mix; score it on lines of one catenary "
                                     f"(the env's line option mixes {', '.join(cats)}: name one line config)")
                if cats[0] not in base.catenaries:
                    raise ValueError(f"{self.path}: its feedforward schedules are for catenaries "
                                     f"{', '.join(base.catenaries)}; the env's line option runs on {cats[0]}")
                sched = base.member(cats[0])
            else:
                sched = base
            sched.fit(env)
            sched._env_max = sched.max_force  # the residual arithmetic works in its units
            if self.base == "fitted" and is_line_env(env):
                from .line_schedule import FittedLineTable

                self.schedule = FittedLineTable(sched.max_force, self.online_gain).fit(env, seed)
                return self
            if self.online_gain is not None:
                from .line_schedule import AdaptiveLineSchedule

                sched = AdaptiveLineSchedule(sched, self.online_gain)
            self.schedule = sched
        return self

    def reset(self) -> None:
        """A new episode: an adaptive schedule goes back to its fitted tables."""
        reset = getattr(self.schedule, "reset", None)  # a schedule set (before fit) holds no episode state
        if reset is not None:
            reset()


def check_residual_gain(value, name: str = "residual_gain") -> float:
    """``value`` as a residual gain: a finite number in (0, 2] (not a bool; assumption: up to
    twice the trained correction, a bound and not a tested range); a one-line ``ValueError``
    naming ``name`` otherwise."""
    from .line_feedforward import number_or_nan

    gain = number_or_nan(value)
    if not (math.isfinite(gain) and 0 < gain <= 2):
        raise ValueError(f"{name} must be a number in (0, 2], got {value!r}")
    return gain


class _Stats:
    """Observation statistics (mean, var) as ``VecNormalize.obs_rms`` holds them."""

    def __init__(self, mean, var):
        self.mean, self.var = mean, var


def _zoo_yaml(path: Path) -> dict:
    """rl-zoo3's ``config.yml``/``args.yml`` (an OrderedDict dumped by PyYAML) read without
    constructing Python objects: the tag's list of pairs becomes a dict."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    def ordered(loader, suffix, node):
        (pairs,) = loader.construct_sequence(node, deep=True) if isinstance(node, yaml.SequenceNode) else ([],)
        return {k: v for k, v in pairs}

    Loader.add_multi_constructor("tag:yaml.org,2002:python/object/apply:collections.", ordered)
    try:
        data = yaml.load(path.read_text(), Loader=Loader)
    except (OSError, yaml.YAMLError) as exc:
        raise InputError(f"{path}: not a readable rl-zoo3 file ({type(exc).__name__})") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: not an rl-zoo3 config (a mapping)")
    return data


def zoo_env_kwargs(params_dir: Path) -> dict:
    """The env options of an rl-zoo3 run (``--env-kwargs`` in args.yml, else the
    hyperparameters' ``env_kwargs`` in config.yml)."""
    args = _zoo_yaml(params_dir / "args.yml") if (params_dir / "args.yml").is_file() else {}
    cfg = _zoo_yaml(params_dir / "config.yml") if (params_dir / "config.yml").is_file() else {}
    kw = args.get("env_kwargs") or cfg.get("env_kwargs") or {}
    if not isinstance(kw, dict):
        raise InputError(f"{params_dir}: env_kwargs is not a mapping")
    return dict(kw)
