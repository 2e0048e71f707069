"""Residual control: a learned correction on top of the ILC feedforward schedule.

``ResidualWrapper`` wraps an active-pantograph env. The policy's action ``a`` in
[-1, 1] is a correction of at most ``scale`` (a fraction of ``max_force_N``)
added to the feedforward command ``u_ff``; the env receives
``clip(u_ff + scale * a, -1, 1)``. The observation gains one element, ``u_ff``
(as a fraction of ``max_force_N``), so the policy knows what the feedforward is
about to do. Out-of-range residual actions are clipped and counted in
``info["residual_clipped"]``; NaN or infinite ones raise ``ValueError``.
"""

from __future__ import annotations

import math
import os

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .feedforward import FeedforwardSchedule


def with_feedforward(obs: np.ndarray, u_ff: float) -> np.ndarray:
    """The policy's observation: ``obs`` with the feedforward command ``u_ff`` appended (float32)."""
    out = np.empty(obs.shape[0] + 1, np.float32)
    out[:-1] = obs
    out[-1] = u_ff
    return out


def residual_command(u_ff: float, action: float, scale: float) -> tuple[float, float]:
    """(residual clipped to [-1, 1], command ``clip(u_ff + scale * residual, -1, 1)``), both as
    fractions of ``max_force_N``: the one arithmetic of training and of ``SB3Controller``."""
    r = max(-1.0, min(1.0, float(action)))
    return r, max(-1.0, min(1.0, u_ff + scale * r))


class ResidualWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """``schedule``: a :class:`FeedforwardSchedule` or the path of its ``.npz``; ``scale``: the
    largest correction as a fraction of ``max_force_N``."""

    def __init__(self, env: gym.Env, schedule, scale: float = 0.3):
        gym.utils.RecordConstructorArgs.__init__(self, schedule=schedule, scale=scale)
        super().__init__(env)
        if not (math.isfinite(scale) and 0 < scale <= 2):
            raise ValueError(f"residual scale must be in (0, 2], got {scale!r}")
        self.schedule = FeedforwardSchedule.load(schedule) if isinstance(schedule, (str, os.PathLike)) else schedule
        self.scale = float(scale)
        u = env.unwrapped
        span_m = u.cat_cfg["spans"]["length_m"]
        if self.schedule.max_force != u.actuator["max_force_N"] or self.schedule.span_m != span_m:
            raise ValueError(f"feedforward schedule fitted for max_force_N {self.schedule.max_force:g} and spans of "
                             f"{self.schedule.span_m:g} m; this env has {u.actuator['max_force_N']:g} N and "
                             f"{span_m:g} m")
        lo, hi = env.observation_space.low, env.observation_space.high
        self.observation_space = spaces.Box(np.append(lo, -1.0).astype(np.float32),
                                            np.append(hi, 1.0).astype(np.float32), dtype=np.float32)
        self._u_ff = 0.0
        self._clipped = 0

    def _augment(self, obs: np.ndarray) -> np.ndarray:
        self._u_ff = float(self.schedule.predict(obs)[0])
        return with_feedforward(obs, self._u_ff)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._clipped = 0
        return self._augment(obs), info

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (1,) or not math.isfinite(a[0]):
            raise ValueError(f"residual action must be one finite number in [-1, 1], got {action!r}")
        if abs(a[0]) > 1.0:
            self._clipped += 1
        r, total = residual_command(self._u_ff, a[0], self.scale)
        obs, reward, term, trunc, info = self.env.step(np.array([total], np.float32))
        info["feedforward_action"], info["residual_action"], info["residual_clipped"] = self._u_ff, r, self._clipped
        return self._augment(obs), reward, term, trunc, info
