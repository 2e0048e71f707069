"""Gymnasium environment: an actuator force on the pantograph head (or frame)
to reduce the variation of the contact force.

Ids (registered on ``import cpvt_env``):

* ``cpvt_env/ActivePantograph-v0``: catenary–pantograph model;
* ``cpvt_env/ActivePantographCPVT-v0``: the pantograph rides on the coupled
  vehicle–track model over an irregular track (random class and realisation).

## Action

``Box(-1, 1, (1,), float32)``: the commanded actuator force as a fraction of
``max_force_N``. Values outside [-1, 1] are clipped (counted in
``info["action_clipped"]``); NaN or infinite actions raise ``ValueError``.
The command passes a transport delay ``delay_s`` and a first-order lag
``lag_s`` (integrated exactly per physics step), then acts on the head
(``actuator_stage=0``) or another stage.

Actuator presets (no sourced figures exist; the literature stresses lag, delay
and saturation; all are assumptions):

| preset | max_force_N | lag_s | delay_s | sensor_noise_N |
|---|---:|---:|---:|---:|
| ``default`` | 100 | 0.010 | 0.005 | 2 |
| ``ideal`` | 100 | 0 | 0 | 0 |
| ``harsh`` | 50 | 0.020 | 0.010 | 5 |

## Observation (float32, every element scaled to order one; ``env.layout`` is this table as data)

| index | element | scaling |
|---:|---|---|
| 0 | measured contact force minus the target force (sensor noise ``sensor_noise_N`` rms, Gaussian) | / 100 N |
| 1 | head displacement from its static position at the start (``displacement_reference="start"``, default), or from its mean over the second half of the passive run-in (``"run_in"``) | / 0.05 m |
| 2 | head velocity | / 0.5 m/s |
| 3 | frame (bottom stage) displacement, from the same reference as the head's | / 0.05 m |
| 4 | frame velocity | / 0.5 m/s |
| 5 | actuator force (after lag) | / ``max_force_N`` |
| 6 | train speed | / 400 km/h |
| 7, 8 | sin, cos of 2π (position in the span) / span length | - |
| 9.. | optional (``preview_m``): static elasticity of the catenary at each preview distance ahead, minus its mean along the span | / mean (``preview_scale="span_mean"``, default), or / mean / its rms along the span (``"line_rms"``: unit rms on every catenary) |
| next | optional (``section_progress=True``): share of the controlled section's physics steps done, 0 at ``reset`` and 1 at its end (the position along the line is known; time-aware policies need it for the truncated horizon) | - |
| next | optional (``wave_speed_ratio=True``): train speed over the contact wire's design wave speed sqrt(T / m) (the catenary config's tension and mass per length) | - |
| next | optional (``span_length=True``): length of the span (the catenary's, m), as the line env gives it, so that controllers of the line env run here too | / 60 m |
| next two | optional (``overlap_position=True``): ``in_overlap`` and ``overlap_progress`` as the line env gives them; always 0 here (the catenary is one tension section, without an overlap), so that controllers of the line env run here too | - |

Bounds are ±``OBS_BOUND`` (100), far outside anything the simulator produces
(tests check it).

## Reward (per control step; each term in ``info``)

``r = - w_force ((F - F_target) / F_scale)² - w_loss [F = 0] - w_effort (f_act / max_force_N)²``

with the raw contact force ``F`` at the end of the control step (``info["reward_force_N"]``), ``F_scale``
= 100 N, ``F_target`` = ``target_force_N``: a number, ``"passive_mean"``
(default: the mean contact force of a passive run of the same configuration
over the controlled section, so the controller is not rewarded for shifting the
mean), ``"static_uplift"`` or ``"en50367"`` (0.00047 v² + 90 N, v in km/h).
Weights ``reward_weights={"force": 1, "loss": 1, "effort": 0.01}`` by default.
With ``reward_filter_hz`` (default ``None``) ``F`` is instead the contact force
through a causal second-order Butterworth low-pass at that cutoff, run on every
physics step (e.g. 20 Hz, the band EN 50317 assesses): the force content above
it, which an actuator behind a 10 ms lag cannot shape, then no longer adds noise
to the reward. The observation keeps the raw measured force.

## Episodes

``reset`` puts the pantograph at the start of the line in static equilibrium
and runs it passively up to the controlled section (default: the analysis
section of ``cpvt simulate``, the two central spans; ``first_span``,
``last_span`` change it). For a deterministic configuration (CP, fixed speed)
that run-in is computed once and restored from a cache. Control then runs at
``control_hz`` (default 200 Hz, ``env.control_dt`` s) over the physics step
(the simulation config's, default 1 ms). The episode ends with
``truncated=True`` at the end of the controlled section; then, with
``final_metrics=True`` (default), the run continues passively (actuator off)
for the time the analysis low-pass needs to settle (``run_out_steps``: 0.29 s
with the default 20 Hz, 4th-order filter), not to the end of the line, and
``info["metrics"]`` holds the metrics of ``cpvt simulate`` over the controlled
section (a zero-action episode reproduces them within 1e-7 relative; tested).
Stepping after the end raises ``RuntimeError``: call ``reset``.
``terminated=True`` only on a numerical failure (``info["failure"]`` says what).

## Randomisation (all from ``self.np_random``)

``speed_kmh`` a number or a ``(low, high)`` range; ``position_error_m``: the
measured position along the line (observation elements 7, 8 and the preview)
is off by one offset per episode drawn from N(0, position_error_m²); for the
CPVT id, ``track_class`` a class or a list to draw from and a fresh
irregularity seed every episode. (Catenary perturbations that make spans
non-identical: ``catenary_perturbation={"span_length_pct": 2, "dropper_shift_m":
0.2, "tension_pct": 3, "steady_arm_pct": 20}`` (any subset) draws, per episode,
uniform deviations within those bounds: each span's length (its droppers
stretched with it), each dropper's position, both wires' tensions, and each
steady arm's stiffness. The observation's span phase stays the nominal one: the
controller is not told. Such episodes build their catenary (about 1 s).)

## Several pantographs

``pantographs`` (default 1) identical pantographs run ``spacing_m`` (default
200 m) apart on the CP id; ``controlled_pantograph`` (``"leading"`` or
``"trailing"``, the last one) carries the actuator and the sensors, the others
stay passive; its controlled section is where it passes the analysis section.
A line too short for the spacing is refused with the length it needs.

## reset(options=...)

Keys: ``speed_kmh`` (this episode's speed instead of a draw); on the CPVT id
``track_class`` (1..6) and ``track_seed`` (the irregularity's seed) instead of
the draws. Unknown keys raise ``ValueError``.

## Vector env

``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point", **options)``
gives :class:`~cpvt_env.envs.vector.ActivePantographVectorEnv`: N envs advanced
in one batched compiled call, ``AutoresetMode.SAME_STEP``.

## Version history

* v0: first release. Added later, off by default (the default observation layout
  and reward are unchanged): ``section_progress``, ``reward_filter_hz``,
  ``info["reward_force_N"]`` and, at the final step, ``info["command_N_history"]``;
  ``pantographs``, ``spacing_m``, ``controlled_pantograph``, ``reset(options=
  {"speed_kmh"})``, the vector entry point, ``displacement_reference`` and
  ``wave_speed_ratio`` (2026-12-20), ``preview_scale`` (2026-12-20), ``overlap_position``
  (2026-12-24; their defaults keep the earlier observations). The final run-out was shortened
  from the rest of the line to the filter's settling time: observations,
  rewards and actuator forces are bit-identical to before, ``info["metrics"]``
  within 1e-7 relative (measured 1e-9 to 4e-9).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..errors import InputError, SimulationError
from ..simulation import (ActuatorSpec, Simulation, check_train_fits, contact_wire_wave_speed, default_section,
                          get_system, resolve_configs)
from .observation import FORCE_ERROR, ObservationLayout
from .options import preview_rms

RESET_OPTIONS = frozenset({"speed_kmh", "track_class", "track_seed"})  # keys reset(options=...) takes
RUNIN_CACHE_SIZE = 16  # cached run-ins (one per speed) an env keeps


def run_out_steps(filter_cfg: dict, dt: float, rel_tol: float = 1e-6) -> int:
    """Physics steps of passive run-out after the controlled section: the time in which the
    slowest mode of the analysis low-pass (Butterworth, ``cutoff_Hz``, ``order``) decays to
    ``rel_tol``. The zero-phase filter's backward pass starts at the end of the run, so its
    start transient has decayed by that factor at the section's end; the env's final
    metrics then agree with a run to the end of the line (``cpvt simulate``) within the
    tolerance tested in tests/test_env.py. At 20 Hz, 4th order: 0.29 s."""
    n = int(filter_cfg["order"])
    sigma = 2.0 * math.pi * float(filter_cfg["cutoff_Hz"]) * math.sin(math.pi / (2 * n))  # 1/s
    return int(math.ceil(math.log(1.0 / rel_tol) / sigma / dt))

OBS_BOUND = 100.0
ACTUATOR_PRESETS = {
    "default": {"max_force_N": 100.0, "lag_s": 0.010, "delay_s": 0.005, "sensor_noise_N": 2.0},
    "ideal": {"max_force_N": 100.0, "lag_s": 0.0, "delay_s": 0.0, "sensor_noise_N": 0.0},
    "harsh": {"max_force_N": 50.0, "lag_s": 0.020, "delay_s": 0.010, "sensor_noise_N": 5.0},
}
F_SCALE = FORCE_ERROR.scale  # N


def _interactive_backend(name: str) -> bool:
    """Whether matplotlib's backend ``name`` opens windows."""
    try:
        from matplotlib.backends import BackendFilter, backend_registry

        return name.lower() in {b.lower() for b in backend_registry.list_builtin(BackendFilter.INTERACTIVE)}
    except ImportError:  # matplotlib < 3.9
        return name.lower() not in ("agg", "pdf", "ps", "svg", "pgf", "cairo", "template")


class ActivePantographEnv(gym.Env):
    """Active pantograph control on the catenary–pantograph(–vehicle–track) simulator.

    See the module docstring for every option, observation element, the action,
    the reward terms and the version history.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 200}

    def __init__(self, speed_kmh=300.0, catenary="en50318", pantograph="en50318", simulation="default",
                 actuator="default", max_force_N=None, lag_s=None, delay_s=None, sensor_noise_N=None,
                 actuator_stage=0, control_hz=200.0, target_force_N="passive_mean", reward_weights=None,
                 reward_filter_hz=None,
                 first_span=None, last_span=None, preview_m=(), section_progress=False, position_error_m=0.0,
                 span_length=False, catenary_perturbation=None, final_metrics=True, vehicle=None,
                 track="seed_table4", track_class=(1, 2, 3, 4, 5, 6), pantographs=1, spacing_m=200.0,
                 controlled_pantograph="leading", displacement_reference="start", wave_speed_ratio=False,
                 preview_scale="span_mean", overlap_position=False, render_mode=None):
        super().__init__()
        # every option through one validation layer (cpvt_env/envs/options.py) before anything is built
        from .options import validate_env_options

        validate_env_options({k: v for k, v in locals().items() if k not in ("self", "__class__")})
        if actuator not in ACTUATOR_PRESETS:
            raise ValueError(f"actuator must be one of {', '.join(ACTUATOR_PRESETS)}, got {actuator!r}")
        act = dict(ACTUATOR_PRESETS[actuator])
        for k, v in (("max_force_N", max_force_N), ("lag_s", lag_s), ("delay_s", delay_s),
                     ("sensor_noise_N", sensor_noise_N)):
            if v is not None:
                if not (math.isfinite(v) and v >= 0) or (k == "max_force_N" and v <= 0):
                    raise ValueError(f"{k} must be a non-negative number (max_force_N positive), got {v!r}")
                act[k] = float(v)
        self.actuator = act
        self.cat_cfg, self.pan_cfg, sim_cfg = resolve_configs(catenary, pantograph, simulation)
        if first_span is not None or last_span is not None:
            sim_cfg = dict(sim_cfg, analysis={"first_span": first_span, "last_span": last_span})
        self.sim_cfg = sim_cfg
        if controlled_pantograph not in ("leading", "trailing"):
            raise ValueError(f"controlled_pantograph must be 'leading' or 'trailing', got {controlled_pantograph!r}")
        if vehicle is not None and pantographs != 1:
            raise ValueError("pantographs: the CPVT id carries one pantograph (several run on the CP id)")
        self.pantographs, self.spacing_m = pantographs, spacing_m if pantographs != 1 else 0.0
        self.system = get_system(self.cat_cfg, self.pan_cfg, sim_cfg, pantographs, self.spacing_m)
        self._ctrl = 0 if controlled_pantograph == "leading" else self.system.n_pantographs - 1
        self.controlled_index = self._ctrl  # index of the controlled pantograph (0 = leading)
        self.controlled_pantograph = controlled_pantograph
        self.section = default_section(self.system)
        dt = self.system.dt
        n_sub = control_hz and round(1.0 / (control_hz * dt))
        if not n_sub or n_sub < 1 or abs(n_sub * dt * control_hz - 1.0) > 1e-6:
            raise ValueError(f"control_hz = {control_hz} must divide the physics rate {1 / dt:g} Hz")
        self.n_sub = int(n_sub)
        self.control_dt = self.n_sub * dt
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / self.control_dt)))
        self.speed_spec = speed_kmh
        self.actuator_stage = int(actuator_stage)
        self.target_spec = target_force_N
        w = {"force": 1.0, "loss": 1.0, "effort": 0.01}
        w.update(reward_weights or {})
        self._reward_sos = None
        if reward_filter_hz is not None:
            nyq = 0.5 / self.system.dt
            if isinstance(reward_filter_hz, bool) or not (isinstance(reward_filter_hz, (int, float, np.number))
                                                          and 0 < reward_filter_hz < nyq):
                raise ValueError(f"reward_filter_hz must be a number in (0, {nyq:g}) Hz, got {reward_filter_hz!r}")
            from scipy.signal import butter, sosfilt_zi

            sos = butter(2, float(reward_filter_hz), fs=1.0 / self.system.dt, output="sos")
            self._reward_sos = sos[0]
            self._reward_zi = sosfilt_zi(sos)[0]  # filter state at rest on a unit input
        self.reward_filter_hz = reward_filter_hz
        self.weights = w
        self.preview_m = tuple(float(d) for d in preview_m)
        if not (math.isfinite(position_error_m) and position_error_m >= 0):
            raise ValueError(f"position_error_m must be a non-negative number, got {position_error_m!r}")
        self.position_error_m = float(position_error_m)
        allowed = {"span_length_pct", "dropper_shift_m", "tension_pct", "steady_arm_pct"}
        if catenary_perturbation is not None and not set(catenary_perturbation) <= allowed:
            raise ValueError(f"catenary_perturbation keys must be among {sorted(allowed)}, got {sorted(catenary_perturbation)}")
        self.perturbation = dict(catenary_perturbation) if catenary_perturbation else None
        self.final_metrics = bool(final_metrics)
        self.vehicle, self.track = vehicle, track
        self.track_classes = (track_class,) if isinstance(track_class, int) else tuple(track_class)
        self.render_mode = render_mode
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        if not isinstance(section_progress, (bool, np.bool_)):
            raise ValueError(f"section_progress must be true or false, got {section_progress!r}")
        self.section_progress = bool(section_progress)
        self.span_length = bool(span_length)
        self.displacement_reference = displacement_reference
        self._disp_ref = (0.0, 0.0)
        self.wave_speed_ratio = bool(wave_speed_ratio)
        self.preview_scale = preview_scale
        self._wave_speed = contact_wire_wave_speed(self.cat_cfg)  # m/s, the design value
        self.overlap_position = bool(overlap_position)  # its elements stay 0: no overlap on this catenary
        self.layout = ObservationLayout(self.actuator["max_force_N"], len(self.preview_m), self.section_progress,
                                        self.span_length, self.wave_speed_ratio, self.overlap_position)
        self._ws_index = self.layout.index("wave_speed_ratio") if self.wave_speed_ratio else None
        self._span_index = self.layout.index("span_length") if self.span_length else None
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (len(self.layout),), np.float32)
        self._run_out_steps = run_out_steps(self.sim_cfg["filter"], self.system.dt)
        v_max = max(speed_kmh) if isinstance(speed_kmh, (tuple, list)) else speed_kmh
        self._run_out_m_max = self._run_out_steps * self.system.dt * float(v_max) / 3.6
        self._check_line_length(self.system)
        self._span = self.cat_cfg["spans"]["length_m"]
        self._runin_cache: dict = {}
        self._target_cache: dict = {}
        self._elasticity = None
        if self.preview_m:
            xs = np.linspace(0.0, self._span, 61)
            x_mid = (self.cat_cfg["spans"]["number"] // 2) * self._span
            e = np.array([self.system.static_flexibility(x_mid + xi) for xi in xs])
            em = e.mean()
            # preview_scale "line_rms": along one span period (the last sample is the first's)
            self._elasticity = (xs, e, em, preview_rms(e[:-1], em, preview_scale))
        self.sim = None
        self._pending_run_out = 0

    # ------------------------------------------------------------------
    def _draw_speed(self) -> float:
        s = self.speed_spec
        if isinstance(s, (tuple, list)):
            return float(self.np_random.uniform(s[0], s[1]))
        return float(s)

    def _check_line_length(self, system) -> None:
        """Refuse a line too short for the pantographs (the run-out included)."""
        run_out_m = self._run_out_m_max
        try:
            check_train_fits(system, self.section, run_out_m)
        except InputError as exc:
            raise ValueError(f"spacing_m: {exc}") from None

    def _actuator_spec(self) -> ActuatorSpec:
        lag = self.actuator["lag_s"]
        return ActuatorSpec(dof=self.system.stage_dof(self._ctrl, self.actuator_stage),
                            delay_steps=int(round(self.actuator["delay_s"] / self.system.dt)), lag_s=lag)

    def _steps_to(self, sim, x_m: float) -> int:
        """Physics steps until the controlled pantograph reaches ``x_m``."""
        off = float(self.system.contacts[1][self._ctrl])
        return int(math.floor((x_m - off - sim.x0) / (sim.speed_ms * self.system.dt)))

    def _new_simulation(self, speed_kmh: float, track: dict | None = None):
        """A simulation for the episode and the physics steps of run-in it still needs to
        reach the controlled section: 0 when restored from a cached run-in (deterministic
        configuration: CP, fixed speed, nominal catenary)."""
        if self.vehicle is None:
            key = round(speed_kmh, 9)
            cached = self._runin_cache.get(key)
            if cached is not None:
                sim, snap = cached
                return sim.restored_copy(snap), 0
            sim = Simulation(self.system, speed_kmh, actuators=[self._actuator_spec()])
            return sim, self._steps_to(sim, self.section[0])
        from ..config import load_config
        from ..cpvt import CPVTSimulation, VehicleTrackSystem

        veh = self.vehicle if isinstance(self.vehicle, dict) else load_config("vehicle", self.vehicle)
        trk = self.track if isinstance(self.track, dict) else load_config("track", self.track)
        cls = int(self.np_random.choice(self.track_classes))
        seed = int(self.np_random.integers(0, 2**31 - 1))
        cls = (track or {}).get("track_class", cls)  # drawn first in any case: the stream stays the same
        seed = (track or {}).get("track_seed", seed)
        self._episode_track = {"track_class": cls, "seed": seed}
        x0 = self.sim_cfg["start_offset_m"]
        vt = VehicleTrackSystem(veh, trk, self.sim_cfg, x0, self.system.cat.x[-1], cls, None, seed,
                                panto_static_N=self.pan_cfg["static_uplift_N"])
        sim = CPVTSimulation(self.system, vt, speed_kmh, x0, actuators=[self._actuator_spec()])
        return sim, self._steps_to(sim, self.section[0])

    def _cache_runin(self) -> None:
        """After the run-in of a deterministic configuration: keep it for later resets."""
        if (self.vehicle is None and not isinstance(self.speed_spec, (tuple, list)) and not self.perturbation
                and round(self.speed_kmh, 9) not in self._runin_cache):
            if len(self._runin_cache) >= RUNIN_CACHE_SIZE:  # oldest first (reset(options) can ask for many speeds)
                self._runin_cache.pop(next(iter(self._runin_cache)))
            self._runin_cache[round(self.speed_kmh, 9)] = (self.sim, self.sim.snapshot())

    def _target(self, speed_kmh: float) -> float:
        t = self.target_spec
        if isinstance(t, (int, float)):
            return float(t)
        if t == "static_uplift":
            return float(self.pan_cfg["static_uplift_N"])
        if t == "en50367":
            return 0.00047 * speed_kmh**2 + 90.0
        if t == "passive_mean":
            key = round(speed_kmh, 6)
            if key not in self._target_cache:  # a passive CP run of the same line and pantographs
                sysm = get_system(self.cat_cfg, self.pan_cfg, self.sim_cfg, self.pantographs, self.spacing_m)
                run = Simulation(sysm, speed_kmh)
                run.run_all()
                res = run.result(pantograph=self._ctrl)
                self._target_cache[key] = res.metrics["mean_N"]
            return self._target_cache[key]
        raise ValueError(f"target_force_N must be a number, 'passive_mean', 'static_uplift' or 'en50367', got {t!r}")

    # ------------------------------------------------------------------
    def _perturbed_catenary(self) -> dict:
        """The nominal catenary with spans made non-identical (uniform draws within the bounds)."""
        import copy

        cfg = copy.deepcopy(self.cat_cfg)
        p, rng = self.perturbation, self.np_random
        n, L = cfg["spans"]["number"], cfg["spans"]["length_m"]
        n_d = len(cfg["droppers"]["positions_m"])
        irr = {}
        if p.get("span_length_pct"):
            irr["span_lengths_m"] = (L * (1 + rng.uniform(-1, 1, n) * p["span_length_pct"] / 100)).tolist()
        if p.get("dropper_shift_m"):
            irr["dropper_shifts_m"] = (rng.uniform(-1, 1, n * n_d) * p["dropper_shift_m"]).tolist()
        if p.get("steady_arm_pct"):
            irr["steady_arm_scales"] = (1 + rng.uniform(-1, 1, n + 1) * p["steady_arm_pct"] / 100).tolist()
        if p.get("tension_pct"):
            for w in ("contact_wire", "messenger_wire"):
                cfg[w]["tension_N"] *= 1 + rng.uniform(-1, 1) * p["tension_pct"] / 100
        cfg["irregular_spans"] = irr
        from ..config import _check_irregular_spans

        _check_irregular_spans(cfg, cfg.get("_source", "catenary"))
        return cfg

    def reset(self, *, seed=None, options=None):
        run_in = self._reset_begin(seed, options)
        self.sim.advance(run_in)
        return self._reset_finish()

    def _reset_begin(self, seed, options) -> int:
        """First part of :meth:`reset`: draws and the episode's simulation. Returns the
        run-in steps still to integrate (the vector env integrates them batched)."""
        super().reset(seed=seed)
        opts = dict(options or {})
        unknown = set(opts) - RESET_OPTIONS
        if unknown:
            raise ValueError(f"reset options: unknown {sorted(unknown)}; allowed: {sorted(RESET_OPTIONS)}")
        if self.perturbation:  # a new, non-identical catenary every episode (built, not cached)
            self.system = get_system(self._perturbed_catenary(), self.pan_cfg, self.sim_cfg, self.pantographs,
                                     self.spacing_m)
            self.section = default_section(self.system)
        if "speed_kmh" in opts:
            v = opts["speed_kmh"]
            if isinstance(v, bool) or not isinstance(v, (int, float, np.number)) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"reset options: speed_kmh must be a positive number of km/h, got {v!r}")
            speed = float(v)
            if self.system.n_pantographs > 1:  # the run-out at this speed must fit the line too
                try:
                    check_train_fits(self.system, self.section, self._run_out_steps * self.system.dt * speed / 3.6)
                except InputError as exc:
                    raise ValueError(f"reset options: speed_kmh {speed:g}: {exc}") from None
        else:
            speed = self._draw_speed()
        self.speed_kmh = speed
        track = {}
        for k, lo, hi in (("track_class", 1, 6), ("track_seed", 0, 2**63 - 1)):
            if k in opts:
                v = opts[k]
                if self.vehicle is None:
                    raise ValueError(f"reset options: {k} needs the CPVT id (the CP model has no track)")
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                    raise ValueError(f"reset options: {k} must be a whole number in {lo}..{hi}, got {v!r}")
                track[k] = int(v)
        self.sim, run_in = self._new_simulation(speed, track)
        return run_in

    def _reset_finish(self):
        """Last part of :meth:`reset`, once the run-in is integrated: (obs, info)."""
        self._cache_runin()
        self.target = self._target(self.speed_kmh)
        self._noise, self._noise_pos = np.zeros(0), 0
        # error of the measured position along the line: one offset per episode, N(0, position_error_m)
        self._x_err = float(self.np_random.normal(0.0, self.position_error_m)) if self.position_error_m > 0 else 0.0
        self._clipped = 0
        self._done = False
        self._end_step = self._steps_to(self.sim, self.section[1])
        self._start_step = self.sim.steps_done
        self._disp_ref = (self.sim.displacement_means(self._ctrl, self.sim.steps_done // 2)
                          if self.displacement_reference == "run_in"
                          else (0.0, 0.0))
        self._cmd_hist = []  # commanded force per control step (after clipping to the limit), N
        self._forces = []
        F0 = self.sim.measurements(self._ctrl).contact_force_N
        if self._reward_sos is not None:  # filter state at rest on the current force (no start transient)
            self._rf_z = self._reward_zi * F0
            self._rf_y = F0
        return self._obs(), self._info(0.0, {})

    @property
    def f_act(self) -> float:
        """Actuator force now (after delay and lag), N."""
        return self.sim.actuator_force(0) if self.sim is not None else 0.0

    def _measured_force(self, lam: float) -> float:
        noise = self.actuator["sensor_noise_N"]
        if noise <= 0:
            return lam
        if self._noise_pos >= len(self._noise):  # drawn in blocks from np_random (same stream, fewer calls)
            self._noise = self.np_random.normal(0.0, noise, 1024)
            self._noise_pos = 0
        self._noise_pos += 1
        return lam + float(self._noise[self._noise_pos - 1])

    def _obs(self) -> np.ndarray:
        m = self.sim.measurements(self._ctrl)
        x = m.x_m + self._x_err  # measured position
        ph = 2 * math.pi * (x % self._span) / self._span
        sc = self.layout.scales
        o = np.zeros(len(self.layout), np.float32)
        o[0] = (self._measured_force(m.contact_force_N) - self.target) / sc[0]
        o[1] = (m.head_disp_m - self._disp_ref[0]) / sc[1]
        o[2] = m.head_vel_m_s / sc[2]
        o[3] = (m.frame_disp_m - self._disp_ref[1]) / sc[3]
        o[4] = m.frame_vel_m_s / sc[4]
        o[5] = self.f_act / sc[5]
        o[6] = self.speed_kmh / sc[6]
        o[7] = math.sin(ph)
        o[8] = math.cos(ph)
        if self._elasticity is not None:
            xs, e, em, rms = self._elasticity
            for i, d in enumerate(self.preview_m):
                o[9 + i] = (np.interp((x + d) % self._span, xs, e) - em) / em / rms
        if self.section_progress:
            o[9 + len(self.preview_m)] = min(1.0, (self.sim.steps_done - self._start_step)
                                             / max(self._end_step - self._start_step, 1))
        if self._ws_index is not None:
            o[self._ws_index] = self.speed_kmh / 3.6 / self._wave_speed
        if self._span_index is not None:
            o[self._span_index] = self._span / sc[self._span_index]
        return o

    def _info(self, reward: float, terms: dict) -> dict:
        return {"reward_terms": terms, "action_clipped": self._clipped, "actuator_force_N": self.f_act,
                "speed_kmh": self.speed_kmh, "target_force_N": self.target,
                "x_m": self.sim.measurements(self._ctrl).x_m}

    def step(self, action):
        k0 = self._step_begin(action)
        try:
            self.sim.advance(self.n_sub)
        except SimulationError as exc:
            return self._step_failed(exc)
        out = self._step_finish(k0)
        if self._pending_run_out:
            try:
                self.sim.advance(self._pending_run_out)
            except SimulationError as exc:
                self._run_out_failed(out[4], exc)
                return out
            self._complete_metrics(out[4])
        return out

    def _run_out_failed(self, info: dict, exc: Exception) -> None:
        """The passive run-out after the section failed: the episode still ended by truncation
        (its steps and rewards stand); the final metrics are missing and ``info`` says why."""
        self._pending_run_out = 0
        info["failure"] = f"run-out after the controlled section: {exc}"

    def _check_action(self, action) -> float:
        """The action as a float, or the error a bad one (or a step out of turn) raises."""
        if self.sim is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended (terminated or truncated): call reset() before step()")
        a = np.asarray(action)
        if a.dtype.kind not in "fiu" or a.size != 1:
            raise ValueError(f"action must be one real number in [-1, 1], got {action!r}")
        a0 = float(a.reshape(-1)[0])
        if not math.isfinite(a0):
            raise ValueError(f"action must be one finite number in [-1, 1], got {action!r}")
        return a0

    def _step_begin(self, action) -> int:
        """Check the action and set the actuator command; returns the step count before the step."""
        a0 = self._check_action(action)
        if abs(a0) > 1.0:
            self._clipped += 1
        cmd = max(-1.0, min(1.0, a0)) * self.actuator["max_force_N"]
        self._cmd_hist.append(cmd)
        self.sim.set_command(cmd)
        return self.sim.steps_done

    def _step_failed(self, exc: Exception):
        self._done = True
        info = self._info(0.0, {})
        info["failure"] = str(exc)
        return self._obs_safe(), -10.0, True, False, info

    def _step_finish(self, k0: int):
        """After the physics steps: (obs, reward, terminated, truncated, info). At the end of the
        controlled section with ``final_metrics``, ``_pending_run_out`` holds the run-out steps
        still to integrate before :meth:`_complete_metrics`."""
        sim = self.sim
        self._pending_run_out = 0
        fh = sim.contact_force_history(k0, self._ctrl)
        lost = bool(np.any(fh == 0.0))
        F = float(fh[-1])
        self._forces.append(F)
        if self._reward_sos is not None:
            F = self._filtered_force(fh)
        f_act = self.f_act
        terms = {"force": -self.weights["force"] * ((F - self.target) / F_SCALE) ** 2,
                 "loss": -self.weights["loss"] * float(lost),
                 "effort": -self.weights["effort"] * (f_act / self.actuator["max_force_N"]) ** 2}
        reward = float(sum(terms.values()))
        truncated = sim.steps_done >= self._end_step
        info = self._info(reward, terms)
        info["reward_force_N"] = F
        obs = self._obs()
        if truncated:  # a scalar for Monitor(info_keywords=...): raw force sigma at the control steps
            self._done = True
            info["episode_force_std_N"] = float(np.std(self._forces))
        if truncated and self.final_metrics:
            info["actuator_force_N_history"] = sim.actuator_history(self._start_step).copy()
            info["command_N_history"] = np.asarray(self._cmd_hist)
            # passive run-out, only as long as the zero-phase analysis filter needs (see run_out_steps)
            sim.switch_off_actuators()
            self._pending_run_out = min(self._run_out_steps, sim.total_steps - sim.steps_done)
        return obs, reward, False, truncated, info

    def _complete_metrics(self, info: dict) -> None:
        """After the run-out: the final metrics of the controlled section into ``info``."""
        self._pending_run_out = 0
        info["metrics"] = self.sim.result(self.section, pantograph=self._ctrl, others=False).metrics

    def _filtered_force(self, samples: np.ndarray) -> float:
        """Run the reward's low-pass (one biquad, transposed direct form II) over ``samples`` (N)."""
        b0, b1, b2, _, a1, a2 = self._reward_sos
        z0, z1 = self._rf_z
        y = self._rf_y
        for x in samples:
            y = b0 * x + z0
            z0 = b1 * x - a1 * y + z1
            z1 = b2 * x - a2 * y
        self._rf_z[0], self._rf_z[1], self._rf_y = z0, z1, y
        return float(y)

    def _obs_safe(self) -> np.ndarray:
        o = np.nan_to_num(self._obs(), nan=0.0, posinf=OBS_BOUND, neginf=-OBS_BOUND)
        return np.clip(o, -OBS_BOUND, OBS_BOUND).astype(np.float32)

    def render(self):
        """``rgb_array``: the contact force of the last 2000 physics steps as an RGB image
        (drawn on a ``matplotlib.figure.Figure`` with the Agg canvas: the global backend is
        never touched, so ``gymnasium.wrappers.RecordVideo`` works anywhere). ``human``: the
        same plot in a live pyplot window when matplotlib has an interactive backend; with
        a non-interactive one (Agg, no display) a warning, once, and nothing is shown."""
        if self.render_mode is None or self.sim is None:
            return None
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        h = self.sim.histories()
        n = min(len(h["t_s"]), 2000)
        if self.render_mode == "human":
            return self._render_human(h["x_m"][-n:], h["contact_force_N"][-n:])
        fig = Figure(figsize=(6, 3), dpi=80)
        canvas = FigureCanvasAgg(fig)
        ax = fig.subplots()
        ax.plot(h["x_m"][-n:], h["contact_force_N"][-n:], lw=0.8)
        ax.axhline(self.target, color="C3", lw=0.8, ls="--")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("contact force (N)")
        fig.tight_layout()
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def _render_human(self, x, f):
        import matplotlib

        backend = matplotlib.get_backend()
        if not _interactive_backend(backend):
            if not getattr(self, "_warned_human", False):
                import warnings

                warnings.warn(f"render_mode='human': matplotlib backend {backend!r} is not interactive (no display?), "
                              "nothing is shown; use render_mode='rgb_array' or set MPLBACKEND (e.g. TkAgg, QtAgg)",
                              RuntimeWarning, stacklevel=3)
                self._warned_human = True
            return None
        import matplotlib.pyplot as plt

        fig = getattr(self, "_human_fig", None)
        if fig is None or not plt.fignum_exists(fig.number):
            fig, ax = plt.subplots(figsize=(6, 3))
            (self._human_line,) = ax.plot(x, f, lw=0.8)
            self._human_target = ax.axhline(self.target, color="C3", lw=0.8, ls="--")
            ax.set_xlabel("x (m)")
            ax.set_ylabel("contact force (N)")
            self._human_fig = fig
        else:
            self._human_line.set_data(x, f)
            self._human_target.set_ydata([self.target, self.target])
            ax = fig.axes[0]
            ax.relim()
            ax.autoscale_view()
        fig.canvas.draw_idle()
        plt.pause(0.001)
        return None
