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
``line``                      ``"realistic"``     line config NAME, PATH (``configs/line``) or dict, or a
                                                  list of 1 to 16 of them: a line mix, one drawn per episode
``line_weights``              ``None``            a mix's relative weights (``None``: equal; only with a mix)
``line_seeds``                ``None``            inclusive range the episode's line seed is drawn from
                                                  (``None``: the training range 0..999_999)
``line_seed``                 ``None``            one training line for every episode (instead of ``line_seeds``)
``line_length_m``             3000.0              length of each generated line, m
``speed_kmh``                 ``(250.0, 325.0)``  km/h, a number or a (low, high) range drawn per episode
``pantograph``                ``"en50318"``       pantograph config
``simulation``                ``"default"``       numerical settings config
``actuator``                  ``"default"``       preset of the catenary env (``ACTUATOR_PRESETS``)
``control_hz``                200.0               control rate; must divide the physics rate
``episode_m``                 ``None``            controlled stretch per episode, m (``None``: 1000 m)
``episode_km``                ``None``            the same in km (give one of the two)
``run_in_m``                  200.0               passive run-in before it, m
``target_force_N``            ``"quasi_static"``  the pantograph's quasi-static force at its frame height
                                                  now (below), or a fixed number of N (until 2026-12-19
                                                  the default was 120 N, the EN 50318 static uplift)
``position_error_m``          0.0                 m, std of the position error left at each balise
``odometry_error_pct``        0.0                 %, std of the odometry's scale error, drawn at each balise
``balise_spacing_m``          ``None``            m between balises (position fixes); ``None``: one at the start
``preview_m``                 ``()``              m ahead: static elasticity there minus its span's mean, / mean
``preview_scale``             ``"span_mean"``     or ``"line_rms"``: each preview element also / its rms along the
                                                  line (the line database), so unit rms on every catenary
``section_progress``          ``False``           append the share of the controlled stretch done
``span_length``               ``False``           append the length of the span the measured position is in
``wave_speed_ratio``          ``False``           append the speed over the design contact wire's wave speed
                                                  sqrt(T / m) (the line config's catenary: the line database)
``overlap_position``          ``False``           append ``in_overlap`` (1 from an overlap's first to its last mast,
                                                  else 0) and ``overlap_progress`` (the share of it passed), at
                                                  the measured position (the line database's overlaps)
``displacement_reference``    ``"start"``         observed head/frame displacement from the static state at the
                                                  start, or ``"run_in"``: from their mean over the run-in's
                                                  second half (the catenary env's option of the same name)
``final_metrics``             ``True``            passive run-out and EN 50317 metrics at the episode end
``actuator_ranges``           ``None``            per-episode uniform draws of ``lag_s``, ``delay_s``,
                                                  ``sensor_noise_N``: ``{name: [low, high]}``
``pantographs``               1                   identical pantographs on the train (1..4)
``spacing_m``                 200.0               m between neighbouring pantographs
``controlled_pantograph``     ``"leading"``       or ``"trailing"`` (the last): actuator and sensors
============================  ==================  ==============================================

Several pantographs: the controlled one carries the actuator and the sensors and
its stretch is the episode's (the run-in, controlled stretch and run-out are its
own, the whole train on the line throughout); the others run passive, one
``spacing_m`` apart ahead (or behind) on the same wires, so a trailing pantograph
meets the waves the leading one left, overlaps included.

``actuator_ranges`` randomises the actuator per episode (domain randomisation for
training): each named setting is drawn uniformly from its ``[low, high]`` (s, s, N),
the others keep the preset's values; ``max_force_N`` stays the preset's (the
observation and action scale). The reset's ``info["actuator"]`` gives the episode's
draw (the delay rounded to whole physics steps, as applied).

Measured position (odometry between balises). The train knows its position from an
odometer that is reset at balises every ``balise_spacing_m``: at the balise at
``b_j`` the error is ``e_j ~ N(0, position_error_m)``, and it grows from there as
``e_j + s_j (x - b_j)`` with a scale error ``s_j ~ N(0, odometry_error_pct / 100)``
(wheel slip and wear). The balises lie at ``x0 + j * balise_spacing_m`` from the
start of the run-in ``x0`` (assumption: real balise groups are placed by the
signalling design, a few hundred metres to a few kilometres apart;
realistic-lines.md); with ``balise_spacing_m=None`` there is one, at ``x0``, so
``position_error_m`` is one offset per episode and the scale error grows over the
whole episode. All ``e_j`` and ``s_j`` of an episode are drawn at reset from a
generator of their own, spawned from the episode's seed: turning the odometry on
changes no other draw (sensor noise, starts), and reading the measured position
(:meth:`measured_position`) draws nothing. With both at 0 the position is exact.

The span length and the phase come from the mast positions of the line database
(surveyed positions: the realised masts, which a survey records), not from the
design span lengths.

The preview reads the line database too: the static elasticity along each
section's own contact wire (:func:`cpvt_env.line.line_elasticity`, 1 m apart),
of the section whose wire is the running one at the previewed position (between
its overlaps' crossing points), against the mean over the span there. It is
computed once per line (a few seconds for 3 km).

Target force. A number is the same target everywhere. ``"quasi_static"`` is the
force the pantograph would press with if it stood still at its present height:
``F_qs = F0 + F_aero(v) - k_roof y_frame`` (N), with the static uplift ``F0``, the
aerodynamic force at the episode's speed, the stiffness ``k_roof`` of the lowest
stage's spring (to the roof; 50 N/m for EN 50318) and the controlled pantograph's
frame displacement ``y_frame`` (m) from the reference state (the head at the design
wire height; not the observation's ``frame_disp_m``, which is from the episode's
start; on a train the pantograph's extension, which its height sensor reads). Over
a stretch of length ``T`` the chain's force balance gives
``mean F = mean F_qs - (c_roof dy_frame + sum_i m_i dv_i) / T`` (the roof damper's and
the masses' end terms, about 0.5 N over 1 km at 300 km/h), so the passive run's mean
error about ``F_qs`` is near zero, and a controller is not rewarded for shifting the
mean force: its mean shift is its mean actuator force, up to ``k_roof`` times the
frame's mean rise (0.05 N per mm).
Along a line the wire height puts the frame tens of mm above the reference, so the
passive mean is below 120 N, and a fixed 120 N target asks for that shift
(measured on three passive 1 km episodes of training lines at 250, 300 and
325 km/h: the frame 34-37 mm up on average, EN 50317 means 118.06 to 118.85 N, the
mean of ``F_qs`` at the control steps within 0.07 to 0.65 N of them; the passive
means of the benchmark's test rows range over 116.1 to 119.0 N).

A line mix (``line`` a list, for training across catenaries): each episode draws one of
its configs with probability ``line_weights[i] / sum(line_weights)`` (from ``np_random``,
after the line seed and before the speed, also when the ``line_index`` reset option
fixes it, so that the other draws stay the seed's; a single config draws nothing, so its
episodes are those of the same env without a mix), then its line of the episode's
seed. ``line_cfg``, ``line_index`` and ``catenary_name`` are the episode's (before the
first reset: the first config's), ``line_cfgs`` all of them.

``reset(options={"line_seed": S, "speed_kmh": V, "line_index": I})`` fixes the episode's
line, speed and (in a mix) config.

The last step's observation is the state at the end of the controlled stretch (as
on the catenary env), taken before the passive run-out of the final metrics (until
the native vector env, it was taken after it).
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
from ..line import generate_line, load_line, validate_line
from ..line_sim import LineSimulation
from ..pantograph import build_pantograph
from ..simulation import ActuatorSpec, contact_wire_wave_speed, resolve_configs
from .active_pantograph import ACTUATOR_PRESETS, F_SCALE, OBS_BOUND, ActivePantographEnv, run_out_steps
from .observation import SPAN_SCALE_M, ObservationLayout
from .options import check_displacement_reference, check_preview_scale, preview_rms

RESET_OPTIONS = frozenset({"line_seed", "speed_kmh", "line_index"})


def _finite(v) -> bool:
    """``math.isfinite`` that reads an int too large for a float as not finite (no OverflowError)."""
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def _range(name, value, lo, hi, integer=False):
    """(low, high) of a number or a 2-sequence inside [lo, hi]; ValueError naming ``name``."""
    vals = tuple(value) if isinstance(value, (tuple, list)) else (value, value)
    ok = len(vals) == 2 and all(not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating))
                                and _finite(v) and lo <= v <= hi for v in vals) and vals[0] <= vals[1]
    if integer:
        ok = ok and all(float(v).is_integer() for v in vals)
    if not ok:
        raise ValueError(f"{name} must be a number or a (low, high) pair in [{lo:g}, {hi:g}], got {value!r}")
    return (int(vals[0]), int(vals[1])) if integer else (float(vals[0]), float(vals[1]))


def catenary_name(line_cfg: dict) -> str:
    """The catenary config name of a validated line config (its ``_catenary``'s name, so a
    path and a name of the same catenary agree)."""
    return str(line_cfg["_catenary"].get("name") or line_cfg["catenary"])


def line_mix(line, weights) -> tuple[list, np.ndarray | None]:
    """The line option's configs (validated; one, or a mix) and the mix's probabilities
    (``None`` for one config); one-line ``ValueError`` naming the option."""
    many = isinstance(line, (list, tuple))
    items = list(line) if many else [line]
    if not items or len(items) > 16:
        raise ValueError(f"line must be a line config name, path or mapping, or a list of 1 to 16 of them, got "
                         f"{line!r}")
    cfgs = []
    for i, item in enumerate(items):
        where = f"line option[{i}]" if many else "line option"
        if not isinstance(item, (str, dict)) and not hasattr(item, "__fspath__"):
            raise ValueError(f"{where}: a line config name, path or mapping, got {item!r}")
        try:
            cfgs.append(validate_line(item, where) if isinstance(item, dict) else load_line(item))
        except CpvtError as exc:
            raise ValueError(str(exc)) from None
    if weights is None:
        return cfgs, (np.full(len(cfgs), 1.0 / len(cfgs)) if len(cfgs) > 1 else None)
    if len(cfgs) < 2:
        raise ValueError(f"line_weights: only with a line option of two or more configs (a line mix), got "
                         f"line={line!r}")
    w = list(weights) if isinstance(weights, (list, tuple, np.ndarray)) else None
    if w is None or len(w) != len(cfgs) or not all(
            not isinstance(v, (bool, np.bool_)) and isinstance(v, (int, float, np.integer, np.floating))
            and _finite(v) and v > 0 for v in w):
        raise ValueError(f"line_weights must be a list of {len(cfgs)} positive numbers, one per config of the line "
                         f"option, got {weights!r}")
    w = np.array(w, float)
    w /= w.max()  # no overflow in the sum
    return cfgs, w / w.sum()


def _positive(name, value, lo=0.0, hi=math.inf):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not (_finite(value) and lo < value <= hi):
        raise ValueError(f"{name} must be a number in ({lo:g}, {hi:g}], got {value!r}")
    return float(value)


class ActivePantographLineEnv(gym.Env):
    """Active pantograph control along a generated line (see the module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, line="realistic", line_seeds=None, line_length_m=3000.0, speed_kmh=(250.0, 325.0),
                 pantograph="en50318", simulation="default", actuator="default", control_hz=200.0,
                 episode_m=None, run_in_m=200.0, target_force_N="quasi_static", position_error_m=0.0,
                 odometry_error_pct=0.0, balise_spacing_m=None, preview_m=(), section_progress=False,
                 span_length=False, actuator_ranges=None, final_metrics=True, line_seed=None, episode_km=None,
                 pantographs=1, spacing_m=200.0, controlled_pantograph="leading", line_weights=None,
                 displacement_reference="start", wave_speed_ratio=False, preview_scale="span_mean",
                 overlap_position=False):
        super().__init__()
        self.line_cfgs, self.line_weights = line_mix(line, line_weights)
        self.line_index = 0
        self.line_cfg = self.line_cfgs[0]  # the episode's config (the first until a reset draws one)
        try:
            _, self.pan_cfg, self.sim_cfg = resolve_configs("en50318", pantograph, simulation)
        except CpvtError as exc:
            raise ValueError(str(exc)) from None
        if line_seed is not None and line_seeds is not None:
            raise ValueError("line_seed and line_seeds: give one of the two (one training line, or a range)")
        self.line_seeds = _range("line_seeds", (0, 999_999) if line_seeds is None else line_seeds, 0, 999_999,
                                 integer=True)
        if line_seed is not None:  # a training line; test lines only through reset(options={"line_seed": ...})
            if isinstance(line_seed, bool) or not isinstance(line_seed, (int, np.integer)) \
                    or not 0 <= line_seed <= 999_999:
                raise ValueError(f"line_seed must be a whole number in [0, 999999] (a training line; test lines "
                                 f"1000000.. only through reset(options={{'line_seed': ...}})), got {line_seed!r}")
            self.line_seeds = (int(line_seed), int(line_seed))
        if episode_km is not None:
            if episode_m is not None:
                raise ValueError("episode_km and episode_m: give one of the two")
            episode_m = _positive("episode_km", episode_km, 0.01) * 1000.0
        episode_m = 1000.0 if episode_m is None else episode_m
        self.line_length_m = _positive("line_length_m", line_length_m, 600.0, 60_000.0)
        self.speed_range = _range("speed_kmh", speed_kmh, 1.0, 600.0)
        if actuator not in ACTUATOR_PRESETS:
            raise ValueError(f"actuator must be one of {', '.join(ACTUATOR_PRESETS)}, got {actuator!r}")
        self.actuator = dict(ACTUATOR_PRESETS[actuator])
        self.actuator_preset = dict(self.actuator)  # the preset (actuator_ranges draw around it per episode)
        self.actuator_ranges = self._check_actuator_ranges(actuator_ranges)
        dt = self.sim_cfg["time_step_s"]
        cz = _positive("control_hz", control_hz)
        n_sub = round(1.0 / (cz * dt))
        if n_sub < 1 or abs(n_sub * dt * cz - 1.0) > 1e-6:
            raise ValueError(f"control_hz = {control_hz} must divide the physics rate {1 / dt:g} Hz")
        self.n_sub, self.dt = int(n_sub), dt
        self.control_dt = self.n_sub * dt  # s per env step
        self.episode_m = _positive("episode_m", episode_m, 10.0)
        self.run_in_m = _positive("run_in_m", run_in_m, 0.0)
        if isinstance(target_force_N, str) and target_force_N == "quasi_static":
            self.target_spec, self._target_N = "quasi_static", None
        else:
            try:
                self.target_spec = self._target_N = _positive("target_force_N", target_force_N, 0.0, 1000.0)
            except ValueError:
                raise ValueError(f"target_force_N must be a number in (0, 1000] N or 'quasi_static', "
                                 f"got {target_force_N!r}") from None
        if isinstance(position_error_m, bool) or not (isinstance(position_error_m, (int, float, np.integer, np.floating))
                                                      and _finite(position_error_m) and position_error_m >= 0):
            raise ValueError(f"position_error_m must be a non-negative number, got {position_error_m!r}")
        self.position_error_m = float(position_error_m)
        if isinstance(odometry_error_pct, bool) or not (isinstance(odometry_error_pct, (int, float, np.integer,
                                                                                         np.floating))
                                                        and _finite(odometry_error_pct)
                                                        and 0 <= odometry_error_pct <= 10):
            raise ValueError(f"odometry_error_pct must be a number in [0, 10] %, got {odometry_error_pct!r}")
        self.odometry_error_pct = float(odometry_error_pct)
        self.balise_spacing_m = None if balise_spacing_m is None else \
            _positive("balise_spacing_m", balise_spacing_m, 10.0, 100_000.0)
        if not isinstance(preview_m, (tuple, list)) or not all(
                not isinstance(d, bool) and isinstance(d, (int, float)) and _finite(d) and 0 <= d <= 100
                for d in preview_m):
            raise ValueError(f"preview_m must be a list of distances in [0, 100] m, got {preview_m!r}")
        self.preview_m = tuple(float(d) for d in preview_m)
        if not isinstance(section_progress, (bool, np.bool_)):
            raise ValueError(f"section_progress must be true or false, got {section_progress!r}")
        self.section_progress = bool(section_progress)
        self.displacement_reference = check_displacement_reference(displacement_reference)  # a ValueError
        self.preview_scale = check_preview_scale(preview_scale, self.preview_m)
        self._disp_ref = (0.0, 0.0)
        if not isinstance(span_length, (bool, np.bool_)):
            raise ValueError(f"span_length must be true or false, got {span_length!r}")
        self.span_length = bool(span_length)
        if not isinstance(final_metrics, (bool, np.bool_)):
            raise ValueError(f"final_metrics must be true or false, got {final_metrics!r}")
        self.final_metrics = bool(final_metrics)
        if isinstance(pantographs, bool) or not isinstance(pantographs, (int, np.integer)) or not 1 <= pantographs <= 4:
            raise ValueError(f"pantographs must be a whole number in 1..4, got {pantographs!r}")
        self.pantographs = int(pantographs)
        self.spacing_m = _positive("spacing_m", spacing_m, 0.0, 1000.0) if self.pantographs > 1 else 0.0
        if controlled_pantograph not in ("leading", "trailing"):
            raise ValueError(f"controlled_pantograph must be 'leading' or 'trailing', got {controlled_pantograph!r}")
        self.controlled_pantograph = controlled_pantograph
        self._ctrl = 0 if controlled_pantograph == "leading" else self.pantographs - 1
        self._ctrl_off = -self._ctrl * self.spacing_m  # m: the controlled pantograph behind the leading one
        self._p1 = build_pantograph(self.pan_cfg).n_dof  # body DOFs per pantograph (its head first)
        self._frame_dof = self._ctrl * self._p1 + self._p1 - 1  # the controlled pantograph's lowest stage
        self._k_roof = float(self.pan_cfg["stages"][-1]["stiffness_N_per_m"])  # N/m, its spring to the roof
        if not isinstance(wave_speed_ratio, (bool, np.bool_)):
            raise ValueError(f"wave_speed_ratio must be true or false, got {wave_speed_ratio!r}")
        self.wave_speed_ratio = bool(wave_speed_ratio)
        if not isinstance(overlap_position, (bool, np.bool_)):
            raise ValueError(f"overlap_position must be true or false, got {overlap_position!r}")
        self.overlap_position = bool(overlap_position)
        self.layout = ObservationLayout(self.actuator["max_force_N"], len(self.preview_m), self.section_progress,
                                        self.span_length, self.wave_speed_ratio, self.overlap_position)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (len(self.layout),), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._run_out = run_out_steps(self.sim_cfg["filter"], dt)
        self._lines: dict = {}  # (config index, line seed) -> Line (a few kept)
        self._previews: dict = {}  # (config index, line seed) -> (running-wire positions, elasticity, span
        # means) for the preview
        self.sim = None

    RANDOMISABLE = {"lag_s": (0.0, 0.1), "delay_s": (0.0, 0.05), "sensor_noise_N": (0.0, 50.0)}  # s, s, N

    def _check_actuator_ranges(self, ranges) -> dict:
        if ranges is None:
            return {}
        allowed = ", ".join(f"{k} within [{lo:g}, {hi:g}]" for k, (lo, hi) in self.RANDOMISABLE.items())
        if not isinstance(ranges, dict) or not ranges or set(ranges) - set(self.RANDOMISABLE):
            raise ValueError(f"actuator_ranges must map some of {allowed} to [low, high], got {ranges!r}")
        out = {}
        for k, v in ranges.items():
            out[k] = _range(f"actuator_ranges.{k}", v, *self.RANDOMISABLE[k])
        return out

    # ------------------------------------------------------------------
    @property
    def catenary_name(self) -> str:
        """The name of the episode line's catenary config (what the line database records)."""
        return catenary_name(self.line_cfg)

    @property
    def catenaries(self) -> list:
        """The distinct catenary names of the line option's configs, in their order."""
        return list(dict.fromkeys(catenary_name(c) for c in self.line_cfgs))

    def _line(self, seed: int, index: int = 0):
        key = (index, seed)
        if key not in self._lines:
            if len(self._lines) >= 8:
                self._lines.pop(next(iter(self._lines)))
            self._lines[key] = generate_line(self.line_cfgs[index], seed, self.line_length_m)
        return self._lines[key]

    def reset(self, *, seed=None, options=None):
        run_in = self._reset_begin(seed, options)
        self.sim.advance(run_in)
        return self._reset_finish()

    def _reset_begin(self, seed, options) -> int:
        """First part of :meth:`reset`: draws, the line and the episode's simulation. Returns the
        run-in steps still to integrate (the vector env integrates them batched)."""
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
        n_mix = len(self.line_cfgs)
        drawn = int(rng.choice(n_mix, p=self.line_weights)) if n_mix > 1 else 0  # drawn even when fixed
        index = opts.get("line_index", drawn)
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < n_mix:
            raise ValueError(f"reset options: line_index must be a whole number in 0..{n_mix - 1} (the line "
                             f"option's configs), got {index!r}")
        speed = opts.get("speed_kmh", float(rng.uniform(*self.speed_range)))
        if isinstance(speed, bool) or not (isinstance(speed, (int, float)) and _finite(speed) and speed > 0):
            raise ValueError(f"reset options: speed_kmh must be a positive number of km/h, got {speed!r}")
        try:
            line = self._line(int(line_seed), int(index))
        except CpvtError as exc:
            raise ValueError(f"line seed {line_seed}: {exc}") from None
        smax = float(line.spans_m.max())
        first, last = line.masts_m[0], line.masts_m[-1]
        run_out_m = self._run_out * self.dt * speed / 3.6
        train_m = (self.pantographs - 1) * self.spacing_m
        # the controlled pantograph's stretch, the whole train on the line from the run-in to the run-out
        a = first + 2 * smax + self.run_in_m + train_m + self._ctrl_off
        b = last - 2 * smax - run_out_m - self.episode_m + self._ctrl_off
        if b <= a:
            raise ValueError(f"line_length_m: a {line.length_m:.0f} m line"
                             + (f" of config {self.line_cfgs[int(index)].get('name', int(index))!r}" if n_mix > 1 else "")
                             + f" is too short for a run-in of {self.run_in_m:g} m and an episode of "
                             f"{self.episode_m:g} m"
                             + (f" with {self.pantographs} pantographs {self.spacing_m:g} m apart" if train_m else ""))
        x_ctrl = float(rng.uniform(a, b))
        if self.actuator_ranges:
            self.actuator = dict(self.actuator_preset)
            for k, (lo, hi) in self.actuator_ranges.items():
                self.actuator[k] = float(rng.uniform(lo, hi))
            # the delay the run applies: a whole number of physics steps
            self.actuator["delay_s"] = round(self.actuator["delay_s"] / self.dt) * self.dt
        spec = ActuatorSpec(dof=self._ctrl * self._p1, delay_steps=int(round(self.actuator["delay_s"] / self.dt)),
                            lag_s=self.actuator["lag_s"])  # on the controlled pantograph's head
        self.sim = LineSimulation(line, self.pan_cfg, self.sim_cfg, float(speed), pantographs=self.pantographs,
                                  spacing_m=self.spacing_m, start_m=x_ctrl - self.run_in_m - self._ctrl_off,
                                  actuators=[spec])
        self.line, self.speed_kmh, self.line_seed = line, float(speed), int(line_seed)
        self.line_index, self.line_cfg = int(index), self.line_cfgs[int(index)]
        self._f_const = float(build_pantograph(self.pan_cfg).constant_force(self.sim.speed_ms).sum())  # N
        self._x_start = x_ctrl - self.run_in_m
        self._done = True  # until _reset_finish
        return int(round(self.run_in_m / (self.sim.speed_ms * self.dt)))

    def _reset_finish(self):
        """Last part of :meth:`reset`, after the run-in: the line database, the odometry, the
        episode's bookkeeping; returns ``(obs, info)``."""
        if self.preview_m:
            self._preview = self._preview_table((self.line_index, self.line_seed), self.line)
        self._odometry_start(self._x_start)
        self._start_step = self.sim.steps_done
        # the episode line's design contact wire (line database)
        self._ws_ratio = self.speed_kmh / 3.6 / contact_wire_wave_speed(self.line_cfg["_catenary"])
        if self.displacement_reference == "run_in" and self.sim.steps_done < 2:
            raise ValueError(f"displacement_reference='run_in' needs a run-in of 2 physics steps or more; "
                             f"run_in_m = {self.run_in_m:g} m gives {self.sim.steps_done} at {self.speed_kmh:g} km/h")
        self._disp_ref = (self.sim.displacement_means(self._ctrl, self.sim.steps_done // 2)
                          if self.displacement_reference == "run_in"
                          else (0.0, 0.0))
        self._end_step = self._start_step + int(self.episode_m / (self.sim.speed_ms * self.dt))
        self._done = False
        self._noise, self._noise_pos = np.zeros(0), 0
        self._clipped, self._cmd_hist, self._forces = 0, [], []
        self.section = None
        self._pending_run_out = 0
        return self._obs(), dict(self._info({}), actuator=dict(self.actuator))  # the episode's actuator draw

    def _odometry_start(self, x0: float) -> None:
        """Balises from ``x0`` to the end of the line, and every balise's errors, drawn now from a
        generator spawned from the episode's seed (see the module doc)."""
        self._balise_x0 = x0
        self._odometry = self.position_error_m > 0 or self.odometry_error_pct > 0
        if not self._odometry:
            return
        g = np.random.default_rng(self.np_random.bit_generator.seed_seq.spawn(1)[0])
        n = 1 if self.balise_spacing_m is None else \
            int((self.line.masts_m[-1] - x0) // self.balise_spacing_m) + 2
        self._balise_e = g.normal(0.0, self.position_error_m, n) if self.position_error_m > 0 else np.zeros(n)
        self._balise_s = g.normal(0.0, self.odometry_error_pct / 100.0, n) if self.odometry_error_pct > 0 \
            else np.zeros(n)

    def measured_position(self, x: float) -> float:
        """The odometer's reading (m) at the true position ``x`` (m); draws nothing."""
        if not self._odometry:
            return x
        d = x - self._balise_x0
        j = 0 if self.balise_spacing_m is None else min(max(int(d // self.balise_spacing_m), 0),
                                                        len(self._balise_e) - 1)
        b = self._balise_x0 + (0.0 if self.balise_spacing_m is None else j * self.balise_spacing_m)
        return x + float(self._balise_e[j]) + float(self._balise_s[j]) * (x - b)

    def _preview_table(self, key, line):
        """(x (m), elasticity (mm/N), its mean over the span at x) along the running wire of the line
        (cached by ``key``: (config index, line seed))."""
        if key not in self._previews:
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
            m = means[span]
            # preview_scale "line_rms": along the running wire of the whole line
            self._previews[key] = (x, e, m, preview_rms(e, m, self.preview_scale))
        return self._previews[key]

    @property
    def target(self) -> float:
        """The target force now, N (``target_force_N``; see the module doc)."""
        if self._target_N is not None:
            return self._target_N
        return self._f_const - self._k_roof * float(self.sim.S.up[self._frame_dof])

    def _finite_target(self):
        """The target (N) for ``info``; None after a blow-up (the state is not finite then)."""
        t = self.target
        return t if math.isfinite(t) else None

    _measured_force = ActivePantographEnv._measured_force  # the same sensor noise, drawn in blocks from np_random

    def _obs(self) -> np.ndarray:
        m = self.sim.measurements(self._ctrl)
        x = self.measured_position(m.x_m)  # located in the line database
        masts = self.line.masts_m
        k = min(max(int(np.searchsorted(masts, x, side="right")) - 1, 0), len(masts) - 2)
        span = masts[k + 1] - masts[k]
        ph = 2 * math.pi * (x - masts[k]) / span
        sc = self.layout.scales
        o = [(self._measured_force(m.contact_force_N) - self.target) / sc[0], (m.head_disp_m - self._disp_ref[0]) / sc[1],
             m.head_vel_m_s / sc[2], (m.frame_disp_m - self._disp_ref[1]) / sc[3], m.frame_vel_m_s / sc[4],
             self.sim.actuator_force(0) / sc[5], self.speed_kmh / sc[6], math.sin(ph), math.cos(ph)]
        if self.preview_m:
            px, pe, pm, rms = self._preview
            for d in self.preview_m:
                o.append((np.interp(x + d, px, pe) - np.interp(x + d, px, pm)) / np.interp(x + d, px, pm) / rms)
        if self.section_progress:
            o.append(min(1.0, (self.sim.steps_done - self._start_step) / max(self._end_step - self._start_step, 1)))
        if self.wave_speed_ratio:
            o.append(self._ws_ratio)
        if self.span_length:
            o.append(span / SPAN_SCALE_M)
        if self.overlap_position:
            o.extend(self._overlap_place(x))
        o = np.array(o)
        return np.clip(np.nan_to_num(o), -OBS_BOUND, OBS_BOUND).astype(np.float32)

    def _overlap_place(self, x: float) -> tuple[float, float]:
        """``(in_overlap, overlap_progress)`` at position ``x`` (m), from the line database
        (:meth:`~cpvt_env.line.Line.overlap_place`)."""
        inside, progress = self.line.overlap_place(x)
        return float(inside), float(progress)

    def _info(self, terms: dict) -> dict:
        return {"reward_terms": terms, "line_seed": self.line_seed, "speed_kmh": self.speed_kmh,
                **({"line_index": self.line_index} if len(self.line_cfgs) > 1 else {}),
                "target_force_N": self._finite_target(),
                "x_m": self.sim.measurements(self._ctrl).x_m, "actuator_force_N": self.sim.actuator_force(0),
                "action_clipped": self._clipped}

    step = ActivePantographEnv.step  # the same parts in the same order (the vector env runs them batched)
    _check_action = ActivePantographEnv._check_action
    _step_begin = ActivePantographEnv._step_begin

    def _step_failed(self, exc: Exception):
        self._done = True
        info = self._info({})
        info["failure"] = str(exc)
        return self._obs(), -10.0, True, False, info

    def _step_finish(self, k0: int):
        """After the physics of a step: observation, reward, and at the episode's end the
        histories; with ``final_metrics`` the actuators go off and ``_pending_run_out`` steps of
        passive run-out are due before :meth:`_complete_metrics`."""
        fh = self.force_history(k0)
        F = float(fh[-1])
        self._forces.append(F)
        f_act = self.sim.actuator_force(0)
        terms = {"force": -((F - self.target) / F_SCALE) ** 2, "loss": -float(np.any(fh <= 0.0)),
                 "effort": -0.01 * (f_act / self.actuator["max_force_N"]) ** 2}
        truncated = self.sim.steps_done >= self._end_step
        info = self._info(terms)
        obs = self._obs()
        if truncated:
            self._done = True
            info["actuator_force_N_history"] = self.sim.actuators.hist[self._start_step:self.sim.steps_done, 0].copy()
            info["command_N_history"] = np.asarray(self._cmd_hist)
            info["episode_force_std_N"] = float(np.std(self._forces))  # raw, per control step (training logs)
            if self.final_metrics:
                self.sim.switch_off_actuators()
                self._pending_run_out = min(self._run_out, self.sim.total_steps - self.sim.steps_done)
                if not self._pending_run_out:
                    self._complete_metrics(info)
        return obs, float(sum(terms.values())), False, truncated, info

    _run_out_failed = ActivePantographEnv._run_out_failed

    def _complete_metrics(self, info: dict) -> None:
        """``info["metrics"]``: EN 50317 metrics of the controlled stretch, after the run-out."""
        self._pending_run_out = 0
        info["metrics"] = self._final_metrics()

    def force_history(self, start: int) -> np.ndarray:
        """Total contact force (N) on the controlled head (every wire) for steps ``start .. steps_done - 1``."""
        sim = self.sim
        return sim.hist.lam[start:sim.steps_done, self._ctrl::sim.n_p].sum(axis=1)  # slot s: column s * n_p + i

    def _final_metrics(self) -> dict:
        """EN 50317 metrics of the controlled stretch (the passive run-out for the filter done)."""
        sim = self.sim
        m = sim.steps_done
        h = sim.hist
        F = self.force_history(0)
        x = h.x[:m] + self._ctrl_off  # the controlled pantograph's position (the history's is the leading one's)
        x0 = x[self._start_step]
        x1 = x[min(self._end_step, m) - 1]
        ana, _ = contact_metrics(h.t[:m], x, F, h.y[:m, self._ctrl * self._p1], np.zeros(0), np.zeros((m, 0)),
                                 (x0, x1), self.sim_cfg["filter"])
        met = {k: v for k, v in ana["metrics"].items() if k != "uplift_max_mm"}
        met["raw_std_N"] = ana["indicators"]["raw_std_N"]
        met["section_m"] = [float(x0), float(x1)]
        self.section = (float(x0), float(x1))
        return met

    def episode_trace(self) -> dict:
        """What an evaluation reads after an episode: the controlled pantograph's raw total contact
        force (N) and position (m) per physics step since the line run started, the physics step
        (s) and the controlled stretch (m, m)."""
        m = self.sim.steps_done
        return {"contact_force_N": self.force_history(0), "x_m": self.sim.hist.x[:m] + self._ctrl_off,
                "dt": self.dt, "section": self.section}
