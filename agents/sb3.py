"""Any stable-baselines3 policy as a controller (deterministic actions), including
residual policies trained over a feedforward schedule (``agents.residual``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .base import Controller
from .residual import residual_command, with_feedforward


class SB3Controller(Controller):
    """Loads an SB3 ``.zip`` (SAC, TD3 or PPO, found from the file) and, when a
    ``vecnormalize.pkl`` lies beside it, applies its observation normalisation.
    When the training config beside it (``config.yaml``) has a ``residual``
    section, the feedforward schedule beside it (``feedforward_schedule.npz``)
    is added to the policy's scaled correction, as in training."""

    name = "sb3"

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"controller model not found: {self.path}")
        from stable_baselines3 import PPO, SAC, TD3

        last = None
        for cls in (SAC, TD3, PPO):
            try:
                self.model = cls.load(str(self.path), device="cpu")
                break
            except Exception as exc:  # noqa: BLE001 - try the next algorithm
                last = exc
        else:
            raise ValueError(f"{self.path}: not a SAC, TD3 or PPO model ({last})")
        self.env_kwargs, self.schedule, self.scale = {}, None, 0.0
        cfg_path = self.path.with_name("config.yaml")
        if cfg_path.is_file():  # the training run's env options (observation layout, actuator)
            import yaml

            cfg = yaml.safe_load(cfg_path.read_text())
            self.env_kwargs = dict(cfg.get("env_kwargs") or {})
            if cfg.get("residual"):
                from .feedforward import FeedforwardSchedule

                sched = self.path.with_name("feedforward_schedule.npz")
                if not sched.is_file():
                    raise FileNotFoundError(f"residual model {self.path} needs {sched.name} beside it")
                self.schedule, self.scale = FeedforwardSchedule.load(sched), float(cfg["residual"]["scale"])
        self.obs_rms = None
        norm = self.path.with_name("vecnormalize.pkl")
        if norm.is_file():
            import pickle

            with open(norm, "rb") as fh:
                vn = pickle.load(fh)
            self.obs_rms, self.clip_obs, self.eps = vn.obs_rms, vn.clip_obs, vn.epsilon

    # per-episode draws and training-only settings, which an evaluation sets itself
    TRAINING_ONLY = ("speed_kmh", "final_metrics", "track_class", "catenary_perturbation", "position_error_m")

    def env_options(self) -> dict:
        """The training env's options that shape the observation (preview, section progress,
        actuator, ...), without its per-episode randomisation."""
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
        return a
