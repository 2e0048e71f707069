"""The controller interface."""

from __future__ import annotations

import numpy as np


class Controller:
    """``predict(obs)`` returns an action in [-1, 1] (shape (1,), float32); ``reset()``
    starts a new episode. ``fit(env)`` (optional) prepares the controller on an env;
    ``env_options()`` gives the env options its observation layout needs."""

    name = "controller"

    def reset(self) -> None:
        pass

    def predict(self, obs: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def fit(self, env, seed: int = 0) -> "Controller":
        return self

    def env_options(self) -> dict:
        """Env keyword arguments this controller needs (its observation layout); none by default."""
        return {}

    def for_env(self, env_id: str, env_kwargs: dict | None = None) -> "Controller":
        """The controller to run on the env ``gym.make(env_id, **env_kwargs)`` would build: itself;
        a scheduled controller (:mod:`cpvt_agents.scheduled`) gives its expert for that env."""
        return self


class PassiveController(Controller):
    """Zero actuator force."""

    name = "passive"

    def predict(self, obs):
        return np.zeros(1, np.float32)
