"""Residual control: a learned correction on top of the ILC feedforward schedule.

``ResidualWrapper`` wraps an active-pantograph env. The policy's action ``a`` in
[-1, 1] is a correction of at most ``scale`` (a fraction of ``max_force_N``)
added to the feedforward command ``u_ff``; the env receives
``clip(u_ff + scale * a, -1, 1)``. The observation gains one element, ``u_ff``
(as a fraction of ``max_force_N``), so the policy knows what the feedforward is
about to do. Out-of-range residual actions are clipped and counted in
``info["residual_clipped"]``; NaN or infinite ones raise ``ValueError``.

With a :class:`~cpvt_agents.line_schedule.LineScheduleSet` (a line mix across catenaries)
each episode uses the schedule of its line's catenary (``catenary_name`` of the line env,
read at every reset).

``online_gain`` (line schedules only; default none): the base keeps learning on-line under the
policy, span by span, as it does at run time with ``SB3Controller(online_gain=...)``: each
episode starts an :class:`~cpvt_agents.line_schedule.AdaptiveLineSchedule` from the schedule's
tables at the episode's speed, so that the policy is trained over the base it runs over.
"""

from __future__ import annotations

import math
import os

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from cpvt_env.envs import is_line_env

from .line_feedforward import check_online_gain
from .line_schedule import AdaptiveLineSchedule, LineFeedforwardSchedule, LineScheduleSet, load_schedule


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
    largest correction as a fraction of ``max_force_N``; ``online_gain``: see the module."""

    def __init__(self, env: gym.Env, schedule, scale: float = 0.3, online_gain: float | None = None):
        gym.utils.RecordConstructorArgs.__init__(self, schedule=schedule, scale=scale, online_gain=online_gain)
        super().__init__(env)
        if not (math.isfinite(scale) and 0 < scale <= 2):
            raise ValueError(f"residual scale must be in (0, 2], got {scale!r}")
        self.schedule = load_schedule(schedule) if isinstance(schedule, (str, os.PathLike)) else schedule
        self.scale = float(scale)
        self.online_gain = _check_online(online_gain, self.schedule)
        _check_schedule(self.schedule, env)
        lo, hi = env.observation_space.low, env.observation_space.high
        self.observation_space = spaces.Box(np.append(lo, -1.0).astype(np.float32),
                                            np.append(hi, 1.0).astype(np.float32), dtype=np.float32)
        self._u_ff = 0.0
        self._clipped = 0
        self._active = _episode_schedule(self.schedule, lambda: env.unwrapped.catenary_name, self.online_gain)

    def _augment(self, obs: np.ndarray) -> np.ndarray:
        self._u_ff = float(self._active.predict(obs)[0])
        return with_feedforward(obs, self._u_ff)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._clipped = 0
        self._active = _episode_schedule(self.schedule, lambda: self.env.unwrapped.catenary_name,
                                         self.online_gain)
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


def _episode_schedule(schedule, catenary_of, online_gain: float | None = None):
    """The base for an env's present episode: a set's member for its line's catenary (the name
    ``catenary_of()`` gives, asked only of a set); with ``online_gain`` a fresh
    :class:`AdaptiveLineSchedule` on it (it starts from the schedule's tables at the episode's
    first step)."""
    member = schedule.member(catenary_of()) if isinstance(schedule, LineScheduleSet) else schedule
    return member if online_gain is None else AdaptiveLineSchedule(member, online_gain)


def _check_online(online_gain, schedule) -> float | None:
    """``online_gain`` checked (None: the schedule's fixed tables); line schedules only."""
    if online_gain is None:
        return None
    if not isinstance(schedule, (LineFeedforwardSchedule, LineScheduleSet)):
        raise ValueError("residual online_gain needs a line feedforward schedule (the line env's); a catenary-env "
                         "schedule does not learn on-line")
    return check_online_gain(online_gain, "residual online_gain")


def _check_schedule(schedule, env) -> None:
    """The schedule was fitted for this env: its actuator limit, and its spans (catenary env) or
    its observation layout (a line schedule reads ``span_length``); a set holds every catenary
    of the env's line configs."""
    u = env.unwrapped
    if isinstance(schedule, LineScheduleSet):
        if not is_line_env(env):
            raise ValueError("a line schedule set (one schedule per catenary of a line mix) runs on the line env")
        missing = sorted(set(u.catenaries) - set(schedule.catenaries))
        if missing:
            raise ValueError(f"line feedforward schedules for catenaries {', '.join(schedule.catenaries)}; this env's "
                             f"lines also run on {', '.join(missing)}")
        for member in schedule.schedules.values():
            _check_schedule(member, env)
        return
    if isinstance(schedule, LineFeedforwardSchedule):
        if schedule.max_force != u.actuator["max_force_N"]:
            raise ValueError(f"line feedforward schedule fitted for max_force_N {schedule.max_force:g}; this env "
                             f"has {u.actuator['max_force_N']:g} N")
        schedule.fit(env)  # checks the layout; the command saturates at this env's limit
        return
    if is_line_env(env):
        raise ValueError("a catenary-env feedforward schedule (one span length) on the line env: fit a "
                         "LineFeedforwardSchedule (agents/line_schedule.py) for lines")
    span_m = u.cat_cfg["spans"]["length_m"]
    if schedule.max_force != u.actuator["max_force_N"] or schedule.span_m != span_m:
        raise ValueError(f"feedforward schedule fitted for max_force_N {schedule.max_force:g} and spans of "
                         f"{schedule.span_m:g} m; this env has {u.actuator['max_force_N']:g} N and {span_m:g} m")


try:
    from stable_baselines3.common.vec_env import VecEnvWrapper as _VecEnvWrapper
except ImportError:  # pragma: no cover - SB3 is a dependency
    _VecEnvWrapper = object


class ResidualVecEnvWrapper(_VecEnvWrapper):
    """:class:`ResidualWrapper`'s arithmetic applied per sub-env of an SB3 ``VecEnv`` (for
    ``cpvt_env.envs.sb3_vec.BatchedVecEnv``, whose sub-envs cannot be wrapped one by one):
    the same observation (``with_feedforward``), the same command (``residual_command``),
    the same info keys; ``infos[i]["terminal_observation"]`` is augmented as the
    single-env wrapper's last observation is."""

    def __init__(self, venv, schedule, scale: float = 0.3, online_gain: float | None = None):
        if not (math.isfinite(scale) and 0 < scale <= 2):
            raise ValueError(f"residual scale must be in (0, 2], got {scale!r}")
        self.schedule = load_schedule(schedule) if isinstance(schedule, (str, os.PathLike)) else schedule
        self.scale = float(scale)
        self.online_gain = _check_online(online_gain, self.schedule)
        for env in venv.get_attr("unwrapped"):
            _check_schedule(self.schedule, env)
        lo, hi = venv.observation_space.low, venv.observation_space.high
        space = spaces.Box(np.append(lo, -1.0).astype(np.float32), np.append(hi, 1.0).astype(np.float32),
                           dtype=np.float32)
        super().__init__(venv, observation_space=space)
        self._u_ff = np.zeros(venv.num_envs)
        self._r = np.zeros(venv.num_envs)
        self._clipped = np.zeros(venv.num_envs, dtype=np.int64)
        self._active = [self.schedule] * venv.num_envs  # each sub-env's episode schedule

    def _augment(self, obs: np.ndarray, i: int) -> np.ndarray:
        self._u_ff[i] = float(self._active[i].predict(obs)[0])
        return with_feedforward(obs, self._u_ff[i])

    def _select(self, indices) -> None:
        """Each sub-env's base for its present episode (a set's member for its catenary; with
        ``online_gain`` a fresh adaptive one)."""
        for i in indices:
            self._active[i] = _episode_schedule(self.schedule, lambda i=i: self.venv.get_attr("catenary_name", [i])[0],
                                                self.online_gain)

    def reset(self):
        obs = self.venv.reset()
        self._clipped[:] = 0
        self._select(list(range(self.num_envs)))
        return np.stack([self._augment(o, i) for i, o in enumerate(obs)])

    def step_async(self, actions) -> None:
        a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)
        if a.shape[1] != 1 or not np.all(np.isfinite(a)):
            raise ValueError(f"residual actions must be one finite number in [-1, 1] per env, got {actions!r}")
        total = np.empty((self.num_envs, 1), np.float32)
        for i in range(self.num_envs):
            if abs(a[i, 0]) > 1.0:
                self._clipped[i] += 1
            self._r[i], total[i, 0] = residual_command(self._u_ff[i], a[i, 0], self.scale)
        self.venv.step_async(total)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        out = np.empty((self.num_envs, obs.shape[1] + 1), np.float32)
        for i in range(self.num_envs):
            info = infos[i]
            info["feedforward_action"], info["residual_action"] = float(self._u_ff[i]), float(self._r[i])
            info["residual_clipped"] = int(self._clipped[i])
            if dones[i]:  # the finished episode's schedule, then the new episode's (auto-reset)
                info["terminal_observation"] = self._augment(np.asarray(info["terminal_observation"]), i)
                self._clipped[i] = 0
                self._select([i])
            out[i] = self._augment(obs[i], i)
        return out, rewards, dones, infos
