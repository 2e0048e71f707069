"""Feedback on the measured contact force: PID with a filtered derivative.

``u = -(Kp e + Ki ∫e dt + Kd de/dt)`` with ``e`` the measured force minus the
target (N) and ``u`` the commanded actuator force (N), the derivative filtered
by a first-order low-pass (``tau_d_s``). Gains come from the documented grid
search ``studies/pid_search.py`` (default actuator, 300 km/h): proportional
action alone only amplifies the dropper-passing band through the 15 ms of lag
and delay; derivative action (phase lead) is what helps. Defaults Kp = 0.05,
Kd = 0.05 s (sigma -25 % at 300 km/h); the loop stays stable (saturation-limited)
at 64x that Kp. See ``docs/control.md``.
"""

from __future__ import annotations

import numpy as np

from cpvt_env.envs.observation import FORCE_ERROR, decode

from .base import Controller



class PIDController(Controller):
    name = "pid"

    def __init__(self, kp: float = 0.05, ki: float = 0.0, kd: float = 0.05, tau_d_s: float = 0.005,
                 max_force_N: float = 100.0, control_dt: float = 0.005):
        self.kp, self.ki, self.kd, self.tau_d = kp, ki, kd, tau_d_s
        self.max_force, self.dt = max_force_N, control_dt
        self.reset()

    def reset(self):
        self._i = 0.0
        self._d = 0.0
        self._e_prev = None

    def fit(self, env, seed: int = 0):
        u = env.unwrapped
        self.max_force, self.dt = u.actuator["max_force_N"], u.control_dt
        return self

    def predict(self, obs):
        e = decode(obs, FORCE_ERROR)
        self._i += e * self.dt
        if self._e_prev is not None and self.kd:
            a = self.dt / (self.tau_d + self.dt)
            self._d += a * ((e - self._e_prev) / self.dt - self._d)
        self._e_prev = e
        u = -(self.kp * e + self.ki * self._i + self.kd * self._d)
        return np.array([np.clip(u / self.max_force, -1.0, 1.0)], np.float32)
