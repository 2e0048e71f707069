"""Span-periodic feedforward learned by iterative learning control (ILC), with
optional force feedback.

The line is known in advance: the contact-force variation of a passive
pantograph repeats every span. The controller keeps a table ``u(phi)`` of
actuator force against the position in the span (``phi`` in [0, 1), from the
observation's sin/cos elements) and commands ``u(phi + lead)``, the lead
``speed * (delay + lag)`` making up for the actuator's transport delay and lag.
``fit`` learns the table over ``iterations`` episodes: after each, every bin
moves against the mean force error measured there, ``u <- u - gain * e``, then
the table is smoothed over ``smooth_bins``. Feedback (``kp``) acts on top.
"""

from __future__ import annotations

import math

import numpy as np

from cpvt_env.envs.observation import FORCE_ERROR, PHASE_COS, PHASE_SIN, SPEED, decode

from .base import Controller
from .fit_cache import cached_fit



class FeedforwardController(Controller):
    name = "feedforward"

    def __init__(self, bins: int = 240, gain: float = 0.5, iterations: int = 15, smooth_bins: int = 3,
                 kp: float = 0.0, max_force_N: float = 100.0, lead_s: float = 0.015):
        self.bins, self.gain, self.iterations, self.smooth = bins, gain, iterations, smooth_bins
        self.kp, self.max_force, self.lead_s = kp, max_force_N, lead_s
        self.table = np.zeros(bins)
        self.span_m = 60.0
        self.history: list[float] = []

    @staticmethod
    def _phase(obs) -> float:
        return (math.atan2(decode(obs, PHASE_SIN), decode(obs, PHASE_COS)) / (2 * math.pi)) % 1.0

    def predict(self, obs):
        speed_ms = decode(obs, SPEED) / 3.6
        phi = (self._phase(obs) + speed_ms * self.lead_s / self.span_m) % 1.0
        u = np.interp(phi * self.bins, np.arange(self.bins + 1), np.append(self.table, self.table[0]))
        u -= self.kp * decode(obs, FORCE_ERROR)
        return np.array([np.clip(u / self.max_force, -1.0, 1.0)], np.float32)

    def fit(self, env, seed: int = 0):
        """Learn the table on ``env`` (its own seeds ``seed, seed+1, ...``); records the sigma of each pass."""
        u = env.unwrapped
        self.max_force = u.actuator["max_force_N"]
        self.span_m = u.cat_cfg["spans"]["length_m"]
        self.lead_s = u.actuator["delay_s"] + u.actuator["lag_s"] + 0.5 * u.control_dt
        fitted = cached_fit("feedforward", env, seed, self.fit_params(), lambda: self._ilc(env, seed),
                            {"table": (self.bins,), "history": (self.iterations,)})
        self.table = np.array(fitted["table"], float)
        self.history = [float(v) for v in fitted["history"]]
        return self

    def fit_params(self) -> dict:
        """Every setting :meth:`fit`'s ILC reads, those set from the env included (the key of
        :mod:`cpvt_agents.fit_cache`)."""
        return {"bins": self.bins, "gain": self.gain, "iterations": self.iterations, "smooth_bins": self.smooth,
                "kp": self.kp, "max_force_N": self.max_force, "span_m": self.span_m, "lead_s": self.lead_s,
                "methods": {"_phase": type(self)._phase.__qualname__}}  # the one method its ILC runs on self

    def _ilc(self, env, seed: int) -> dict:
        """The ILC passes of :meth:`fit` from a zero table: {"table", "history"} (commanded by this
        class's ``predict``, as the cache's key assumes)."""
        self.table = np.zeros(self.bins)
        history = []
        for it in range(self.iterations):
            obs, _ = env.reset(seed=seed + it)
            err_sum = np.zeros(self.bins)
            cnt = np.zeros(self.bins)
            forces = []
            while True:
                obs, _, term, trunc, info = env.step(FeedforwardController.predict(self, obs))
                k = int(self._phase(obs) * self.bins) % self.bins
                err_sum[k] += decode(obs, FORCE_ERROR)
                cnt[k] += 1
                forces.append(decode(obs, FORCE_ERROR))
                if term or trunc:
                    break
            history.append(float(np.std(forces)))
            seen = cnt > 0
            self.table[seen] -= self.gain * err_sum[seen] / cnt[seen]
            if self.smooth > 1:
                kern = np.ones(self.smooth) / self.smooth
                ext = np.concatenate([self.table[-self.smooth:], self.table, self.table[:self.smooth]])
                self.table = np.convolve(ext, kern, mode="same")[self.smooth:-self.smooth]
            np.clip(self.table, -self.max_force, self.max_force, out=self.table)
        return {"table": self.table.copy(), "history": np.array(history, float)}


class FeedforwardSchedule(Controller):
    """ILC feedforward tables fitted at a grid of speeds, linearly interpolated in
    speed, so one controller serves any speed inside the grid.

    ``tables``: shape (n_speeds, bins), N; ``speeds_kmh``: shape (n_speeds,), increasing.
    Outside the grid the nearest table is used. ``save``/``load`` use a ``.npz``.
    """

    name = "feedforward_schedule"

    def __init__(self, speeds_kmh, tables, span_m: float, lead_s: float, max_force_N: float):
        self.speeds = np.array(speeds_kmh, float)
        self.tables = np.array(tables, float)
        if self.speeds.ndim != 1 or self.tables.ndim != 2 or self.tables.shape[0] != self.speeds.size \
                or np.any(np.diff(self.speeds) <= 0):
            raise ValueError("feedforward schedule: speeds must increase and match the tables' first axis")
        if not (np.all(np.isfinite(self.tables)) and np.all(np.isfinite(self.speeds))):
            raise ValueError("feedforward schedule: tables and speeds must be finite")
        self.speeds.setflags(write=False)  # command_N caches a row per speed
        self.tables.setflags(write=False)
        self.span_m, self.lead_s, self.max_force = float(span_m), float(lead_s), float(max_force_N)
        self.bins = self.tables.shape[1]
        self._row, self._row_speed = None, None  # the table at the last speed seen (constant over an episode)

    @classmethod
    def fit_grid(cls, make_env, speeds_kmh, seed: int = 0, progress=None, **ff_kwargs):
        """Fit one :class:`FeedforwardController` per speed on ``make_env(speed)``."""
        tables, ff = [], None
        for i, s in enumerate(speeds_kmh):
            env = make_env(float(s))
            ff = FeedforwardController(**ff_kwargs).fit(env, seed=seed)
            env.close()
            tables.append(ff.table.copy())
            if progress:
                progress(i + 1, len(speeds_kmh), float(s), ff.history[-1])
        return cls(speeds_kmh, tables, ff.span_m, ff.lead_s, ff.max_force)

    def table_at(self, speed_kmh: float) -> np.ndarray:
        """The table (N, shape (bins,)) at ``speed_kmh``: linear in speed between grid speeds."""
        if self.speeds.size == 1:
            return self.tables[0]
        j = int(np.clip(np.searchsorted(self.speeds, speed_kmh) - 1, 0, self.speeds.size - 2))
        w = float(np.clip((speed_kmh - self.speeds[j]) / (self.speeds[j + 1] - self.speeds[j]), 0.0, 1.0))
        return (1.0 - w) * self.tables[j] + w * self.tables[j + 1]

    def command_N(self, obs) -> float:
        """Feedforward force (N) for ``obs`` (speed and span phase, decoded with the env's layout)."""
        speed_kmh = decode(obs, SPEED)
        if speed_kmh != self._row_speed:
            self._row, self._row_speed = self.table_at(speed_kmh).tolist(), speed_kmh
        row = self._row
        phi = (FeedforwardController._phase(obs) + speed_kmh / 3.6 * self.lead_s / self.span_m) % 1.0
        pos = phi * self.bins
        k = int(pos) % self.bins
        frac = pos - int(pos)
        return (1.0 - frac) * row[k] + frac * row[(k + 1) % self.bins]

    def fit(self, env, seed: int = 0):
        """Nothing to fit; records the env's actuator force limit (the command saturates there,
        whatever limit the schedule was fitted for)."""
        self._env_max = float(env.unwrapped.actuator["max_force_N"])
        return self

    def predict(self, obs):
        env_max = getattr(self, "_env_max", self.max_force)
        return np.array([min(1.0, max(-1.0, self.command_N(obs) / env_max))], np.float32)

    def save(self, path) -> None:
        np.savez(path, speeds_kmh=self.speeds, tables=self.tables, span_m=self.span_m, lead_s=self.lead_s,
                 max_force_N=self.max_force)

    @classmethod
    def load(cls, path) -> "FeedforwardSchedule":
        from cpvt_env.errors import InputError

        try:
            with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as d:
                return cls(d["speeds_kmh"], d["tables"], float(d["span_m"]), float(d["lead_s"]),
                           float(d["max_force_N"]))
        except FileNotFoundError:
            raise
        except Exception as exc:  # noqa: BLE001 - truncated or foreign file: BadZipFile, KeyError, ValueError ...
            raise InputError(f"{path}: not a readable feedforward schedule ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0][:200] if str(exc) else ''})") from None
