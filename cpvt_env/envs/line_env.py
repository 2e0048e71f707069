"""Active pantograph control along a generated line: ``cpvt_env/ActivePantographLine-v0``.

Each episode draws a line seed (``line_seeds``), generates that line (tension
sections, overlaps, tolerances: :mod:`cpvt_env.line`), draws the speed and a start
position, and runs the pantograph along it with
:class:`~cpvt_env.line_sim.LineSimulation` (the sections it can touch streamed,
exact). After a passive run-in of ``run_in_m`` the agent controls an actuator on
the head for ``episode_m`` metres; a short passive run-out follows for the
zero-phase analysis filter, and ``info["metrics"]`` holds the EN 50317 metrics of
the controlled stretch.

Observation: the nine fixed elements of :class:`~cpvt_env.envs.observation.ObservationLayout`
(measured force minus the target, head and frame motion, actuator force, speed,
and the span phase), with the phase taken from the *line database*: the measured
position's distance past the last support over the length of the span it is in
(not a nominal span length). Action: one number in [-1, 1], the command as a
share of the actuator's ``max_force_N``. Reward: as the catenary env's, per
control step ``-((F - target) / 100 N)^2 - loss - 0.01 (f_act / max_force)^2``.

Options (all checked at construction, one-line ``ValueError`` naming the option):

============================  ==================  ==============================================
option                        default             meaning
============================  ==================  ==============================================
``line``                      ``"realistic"``     line config NAME or PATH (``configs/line``)
``line_seeds``                ``(0, 999_999)``    inclusive range the episode's line seed is drawn from
``line_length_m``             3000.0              length of each generated line, m
``speed_kmh``                 ``(250.0, 325.0)``  km/h, a number or a (low, high) range drawn per episode
``pantograph``                ``"en50318"``       pantograph config
``simulation``                ``"default"``       numerical settings config
``actuator``                  ``"default"``       preset of the catenary env (``ACTUATOR_PRESETS``)
``control_hz``                200.0               control rate; must divide the physics rate
``episode_m``                 1000.0              controlled stretch per episode, m
``run_in_m``                  200.0               passive run-in before it, m
``target_force_N``            120.0               N; assumption: the EN 50318 pantograph's static uplift
``position_error_m``          0.0                 m, std of the measured position's offset per episode
``preview_m``                 ``()``              m ahead: static elasticity there minus its span's mean, / mean
``section_progress``          ``False``           append the share of the controlled stretch done
============================  ==================  ==============================================

The preview reads the line database too: the static elasticity along each
section's own contact wire (:func:`cpvt_env.line.line_elasticity`, 1 m apart),
of the section whose wire is the running one at the previewed position (between
its overlaps' crossing points), against the mean over the span there. It is
computed once per line (a few seconds for 3 km).

``reset(options={"line_seed": S, "speed_kmh": V})`` fixes the episode's line and speed.
Training seeds and test seeds: ``cpvt_env`` keeps 1_000_000..1_999_999 for tests;
the default range here stays below it.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..analysis import contact_metrics
from ..errors import CpvtError, SimulationError
from ..line import generate_line, load_line
from ..line_sim import LineSimulation
from ..simulation import ActuatorSpec, resolve_configs
from .active_pantograph import ACTUATOR_PRESETS, F_SCALE, OBS_BOUND, ActivePantographEnv, run_out_steps
from .observation import ObservationLayout

RESET_OPTIONS = frozenset({"line_seed", "speed_kmh"})


def _range(name, value, lo, hi, integer=False):
    """(low, high) of a number or a 2-sequence inside [lo, hi]; ValueError naming ``name``."""
    vals = tuple(value) if isinstance(value, (tuple, list)) else (value, value)
    ok = len(vals) == 2 and all(not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating))
                                and math.isfinite(v) and lo <= v <= hi for v in vals) and vals[0] <= vals[1]
    if integer:
        ok = ok and all(float(v).is_integer() for v in vals)
    if not ok:
        raise ValueError(f"{name} must be a number or a (low, high) pair in [{lo:g}, {hi:g}], got {value!r}")
    return (int(vals[0]), int(vals[1])) if integer else (float(vals[0]), float(vals[1]))


def _positive(name, value, lo=0.0, hi=math.inf):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not (math.isfinite(value) and lo < value <= hi):
        raise ValueError(f"{name} must be a number in ({lo:g}, {hi:g}], got {value!r}")
    return float(value)


class ActivePantographLineEnv(gym.Env):
    """Active pantograph control along a generated line (see the module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, line="realistic", line_seeds=(0, 999_999), line_length_m=3000.0, speed_kmh=(250.0, 325.0),
                 pantograph="en50318", simulation="default", actuator="default", control_hz=200.0,
                 episode_m=1000.0, run_in_m=200.0, target_force_N=120.0, position_error_m=0.0, preview_m=(),
                 section_progress=False):
        super().__init__()
        try:
            self.line_cfg = load_line(line)
            _, self.pan_cfg, self.sim_cfg = resolve_configs("en50318", pantograph, simulation)
        except CpvtError as exc:
            raise ValueError(str(exc)) from None
        self.line_seeds = _range("line_seeds", line_seeds, 0, 999_999, integer=True)
        self.line_length_m = _positive("line_length_m", line_length_m, 600.0, 60_000.0)
        self.speed_range = _range("speed_kmh", speed_kmh, 1.0, 600.0)
        if actuator not in ACTUATOR_PRESETS:
            raise ValueError(f"actuator must be one of {', '.join(ACTUATOR_PRESETS)}, got {actuator!r}")
        self.actuator = dict(ACTUATOR_PRESETS[actuator])
        dt = self.sim_cfg["time_step_s"]
        cz = _positive("control_hz", control_hz)
        n_sub = round(1.0 / (cz * dt))
        if n_sub < 1 or abs(n_sub * dt * cz - 1.0) > 1e-6:
            raise ValueError(f"control_hz = {control_hz} must divide the physics rate {1 / dt:g} Hz")
        self.n_sub, self.dt = int(n_sub), dt
        self.episode_m = _positive("episode_m", episode_m, 10.0)
        self.run_in_m = _positive("run_in_m", run_in_m, 0.0)
        self.target = _positive("target_force_N", target_force_N, 0.0, 1000.0)
        if isinstance(position_error_m, bool) or not (isinstance(position_error_m, (int, float))
                                                      and math.isfinite(position_error_m) and position_error_m >= 0):
            raise ValueError(f"position_error_m must be a non-negative number, got {position_error_m!r}")
        self.position_error_m = float(position_error_m)
        if not isinstance(preview_m, (tuple, list)) or not all(
                not isinstance(d, bool) and isinstance(d, (int, float)) and math.isfinite(d) and 0 <= d <= 100
                for d in preview_m):
            raise ValueError(f"preview_m must be a list of distances in [0, 100] m, got {preview_m!r}")
        self.preview_m = tuple(float(d) for d in preview_m)
        if not isinstance(section_progress, (bool, np.bool_)):
            raise ValueError(f"section_progress must be true or false, got {section_progress!r}")
        self.section_progress = bool(section_progress)
        self.layout = ObservationLayout(self.actuator["max_force_N"], len(self.preview_m), self.section_progress)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (len(self.layout),), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._run_out = run_out_steps(self.sim_cfg["filter"], dt)
        self._lines: dict = {}  # line seed -> Line (a few kept)
        self._previews: dict = {}  # line seed -> (running-wire positions, elasticity, span means) for the preview
        self.sim = None

    # ------------------------------------------------------------------
    def _line(self, seed: int):
        if seed not in self._lines:
            if len(self._lines) >= 8:
                self._lines.pop(next(iter(self._lines)))
            self._lines[seed] = generate_line(self.line_cfg, seed, self.line_length_m)
        return self._lines[seed]

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        opts = dict(options or {})
        unknown = set(opts) - RESET_OPTIONS
        if unknown:
            raise ValueError(f"reset options: unknown {sorted(unknown)}; allowed: {sorted(RESET_OPTIONS)}")
        rng = self.np_random
        lo, hi = self.line_seeds
        line_seed = opts.get("line_seed", int(rng.integers(lo, hi + 1)))
        if isinstance(line_seed, bool) or not isinstance(line_seed, (int, np.integer)) or line_seed < 0:
            raise ValueError(f"reset options: line_seed must be a whole number >= 0, got {line_seed!r}")
        speed = opts.get("speed_kmh", float(rng.uniform(*self.speed_range)))
        if isinstance(speed, bool) or not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
            raise ValueError(f"reset options: speed_kmh must be a positive number of km/h, got {speed!r}")
        try:
            line = self._line(int(line_seed))
        except CpvtError as exc:
            raise ValueError(f"line seed {line_seed}: {exc}") from None
        smax = float(line.spans_m.max())
        first, last = line.masts_m[0], line.masts_m[-1]
        run_out_m = self._run_out * self.dt * speed / 3.6
        a = first + 2 * smax + self.run_in_m  # the controlled stretch starts here at the earliest
        b = last - 2 * smax - run_out_m - self.episode_m
        if b <= a:
            raise ValueError(f"line_length_m: a {line.length_m:.0f} m line is too short for a run-in of "
                             f"{self.run_in_m:g} m and an episode of {self.episode_m:g} m")
        x_ctrl = float(rng.uniform(a, b))
        spec = ActuatorSpec(dof=0, delay_steps=int(round(self.actuator["delay_s"] / self.dt)),
                            lag_s=self.actuator["lag_s"])
        self.sim = LineSimulation(line, self.pan_cfg, self.sim_cfg, float(speed),
                                  start_m=x_ctrl - self.run_in_m, actuators=[spec])
        self.sim.advance(int(round(self.run_in_m / (self.sim.speed_ms * self.dt))))
        self.line, self.speed_kmh, self.line_seed = line, float(speed), int(line_seed)
        if self.preview_m:
            self._preview = self._preview_table(int(line_seed), line)
        self._x_err = float(rng.normal(0.0, self.position_error_m)) if self.position_error_m > 0 else 0.0
        self._start_step = self.sim.steps_done
        self._end_step = self._start_step + int(self.episode_m / (self.sim.speed_ms * self.dt))
        self._done = False
        self._noise, self._noise_pos = np.zeros(0), 0
        return self._obs(), self._info({})

    def _preview_table(self, seed: int, line):
        """(x (m), elasticity (mm/N), its mean over the span at x) along the running wire of the line."""
        if seed not in self._previews:
            from ..line import line_elasticity

            if len(self._previews) >= 8:
                self._previews.pop(next(iter(self._previews)))
            res = line_elasticity(line, self.sim_cfg["element_length_m"], step_m=1.0)
            crossings = [m for (_, _, m) in line.overlaps]
            xs, es = [], []
            for k, prof in enumerate(res["profiles"]):
                x, e = np.asarray(prof["x_m"]), np.asarray(prof["elasticity_mm_per_N"])
                r0 = crossings[k - 1] if k > 0 else -np.inf
                r1 = crossings[k] if k < len(crossings) else np.inf
                keep = (x >= r0) & (x < r1)
                xs.append(x[keep])
                es.append(e[keep])
            x, e = np.concatenate(xs), np.concatenate(es)
            masts = line.masts_m
            span = np.clip(np.searchsorted(masts, x, side="right") - 1, 0, len(masts) - 2)
            means = np.bincount(span, weights=e, minlength=len(masts) - 1) / np.maximum(
                np.bincount(span, minlength=len(masts) - 1), 1)
            self._previews[seed] = (x, e, means[span])
        return self._previews[seed]

    _measured_force = ActivePantographEnv._measured_force  # the same sensor noise, drawn in blocks from np_random

    def _obs(self) -> np.ndarray:
        m = self.sim.measurements(0)
        x = m.x_m + self._x_err  # measured position, located in the line database
        masts = self.line.masts_m
        k = min(max(int(np.searchsorted(masts, x, side="right")) - 1, 0), len(masts) - 2)
        ph = 2 * math.pi * (x - masts[k]) / (masts[k + 1] - masts[k])
        sc = self.layout.scales
        o = [(self._measured_force(m.contact_force_N) - self.target) / sc[0], m.head_disp_m / sc[1],
             m.head_vel_m_s / sc[2], m.frame_disp_m / sc[3], m.frame_vel_m_s / sc[4],
             self.sim.actuator_force(0) / sc[5], self.speed_kmh / sc[6], math.sin(ph), math.cos(ph)]
        if self.preview_m:
            px, pe, pm = self._preview
            for d in self.preview_m:
                o.append((np.interp(x + d, px, pe) - np.interp(x + d, px, pm)) / np.interp(x + d, px, pm))
        if self.section_progress:
            o.append(min(1.0, (self.sim.steps_done - self._start_step) / max(self._end_step - self._start_step, 1)))
        o = np.array(o)
        return np.clip(np.nan_to_num(o), -OBS_BOUND, OBS_BOUND).astype(np.float32)

    def _info(self, terms: dict) -> dict:
        return {"reward_terms": terms, "line_seed": self.line_seed, "speed_kmh": self.speed_kmh,
                "x_m": self.sim.measurements(0).x_m, "actuator_force_N": self.sim.actuator_force(0)}

    def step(self, action):
        if self.sim is None or self._done:
            raise RuntimeError("call reset() before step() (and after an episode ended)")
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.size != 1 or not math.isfinite(a[0]):
            raise ValueError(f"action must be one finite number in [-1, 1], got {action!r}")
        self.sim.set_command(float(np.clip(a[0], -1.0, 1.0)) * self.actuator["max_force_N"])
        k0 = self.sim.steps_done
        try:
            self.sim.advance(self.n_sub)
        except SimulationError as exc:
            self._done = True
            info = self._info({})
            info["failure"] = str(exc)
            return self._obs(), -10.0, True, False, info
        fh = self.force_history(k0)
        F = float(fh[-1])
        f_act = self.sim.actuator_force(0)
        terms = {"force": -((F - self.target) / F_SCALE) ** 2, "loss": -float(np.any(fh <= 0.0)),
                 "effort": -0.01 * (f_act / self.actuator["max_force_N"]) ** 2}
        truncated = self.sim.steps_done >= self._end_step
        info = self._info(terms)
        if truncated:
            self._done = True
            info["metrics"] = self._final_metrics()
        return self._obs(), float(sum(terms.values())), False, truncated, info

    def force_history(self, start: int) -> np.ndarray:
        """Total contact force (N) on the head for steps ``start .. steps_done - 1``."""
        lam = self.sim.hist.lam[start:self.sim.steps_done]
        return lam.sum(axis=1)  # one pantograph: every slot's contact is its

    def _final_metrics(self) -> dict:
        """EN 50317 metrics of the controlled stretch, after a passive run-out for the filter."""
        sim = self.sim
        sim.switch_off_actuators()
        sim.advance(min(self._run_out, sim.total_steps - sim.steps_done))
        m = sim.steps_done
        h = sim.hist
        F = h.lam[:m].sum(axis=1)
        x0 = h.x[self._start_step]
        x1 = h.x[min(self._end_step, m) - 1]
        ana, _ = contact_metrics(h.t[:m], h.x[:m], F, h.y[:m, 0], np.zeros(0), np.zeros((m, 0)), (x0, x1),
                                 self.sim_cfg["filter"])
        met = {k: v for k, v in ana["metrics"].items() if k != "uplift_max_mm"}
        met["raw_std_N"] = ana["indicators"]["raw_std_N"]
        met["section_m"] = [float(x0), float(x1)]
        return met
