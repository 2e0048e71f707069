"""The line-indexed ILC feedforward at a grid of speeds: the base of a residual policy on lines.

:class:`LineFeedforwardSchedule` holds one :class:`~cpvt_agents.line_feedforward.LineFeedforwardController`
table set per grid speed (shape ``(n_speeds, n_classes, bins)``, N), fitted on training
lines at that speed, and commands the linear interpolation in speed of the two
bracketing speeds' commands (the nearest table outside the grid). It plays on the
line env (``cpvt_env/ActivePantographLine-v0`` with ``span_length=True``) the part
:class:`~cpvt_agents.feedforward.FeedforwardSchedule` plays on the catenary env:
``predict``, ``max_force``, ``save``/``load`` (``.npz``, no pickle), so the residual
wrapper and :class:`~cpvt_agents.sb3.SB3Controller` take either.
"""

from __future__ import annotations

import numpy as np

from cpvt_env.envs.observation import SPEED, decode

from .base import Controller
from .line_feedforward import SPAN_ELEMENT, AdaptiveLineFeedforward, LineFeedforwardController, check_online_gain


class LineFeedforwardSchedule(Controller):
    """``speeds_kmh`` (increasing, km/h) and one fitted :class:`LineFeedforwardController` per speed,
    all with the same classes, bins, lead and observation index of ``span_length``."""

    name = "feedforward-line-schedule"

    def __init__(self, speeds_kmh, controllers: list):
        self.speeds = np.array(speeds_kmh, float)
        if self.speeds.ndim != 1 or self.speeds.size != len(controllers) or not controllers \
                or np.any(np.diff(self.speeds) <= 0) or not np.all(np.isfinite(self.speeds)):
            raise ValueError("line feedforward schedule: speeds must increase and match the controllers")
        c0 = controllers[0]
        for c in controllers[1:]:
            if c.tables.shape != c0.tables.shape or not np.array_equal(c.class_centres_m, c0.class_centres_m) \
                    or c.lead_s != c0.lead_s or c.span_index != c0.span_index or c.max_force != c0.max_force:
                raise ValueError("line feedforward schedule: every speed's tables need the same classes, bins, "
                                 "lead, actuator limit and observation layout")
        self.controllers = list(controllers)
        self.max_force, self.lead_s, self.span_index = c0.max_force, c0.lead_s, c0.span_index
        self._speed, self._j, self._w = None, 0, 0.0

    @classmethod
    def fit_grid(cls, make_env, speeds_kmh, seed: int = 0, progress=None, **ff_kwargs):
        """Fit one :class:`LineFeedforwardController` per speed on ``make_env(speed)`` (seeds ``seed``...)."""
        ctrls = []
        for i, s in enumerate(speeds_kmh):
            env = make_env(float(s))
            ctrls.append(LineFeedforwardController(**ff_kwargs).fit(env, seed=seed))
            env.close()
            if progress:
                progress(i + 1, len(speeds_kmh), float(s), ctrls[-1].history[-1])
        return cls(speeds_kmh, ctrls)

    def refit(self, env, seed: int = 0, iterations: int = 15) -> "LineFeedforwardSchedule":
        """A schedule of one table set fitted on ``env`` (its own training draws ``seed``...; the
        env's fixed speed), with this schedule's classes, bins and lead: the feedforward for a
        catenary other than the one the schedule was fitted on. Its bins never measured command
        the interpolation of the measured ones (``fill_unseen``: on the catenary env every
        episode starts at the same place, so a pass measures the same 60 % of the bins at
        300 km/h; until 2026-12-20 they commanded 0, and the refitted table alone cut σ by 34 %
        at 300 km/h where the catenary env's own ``feedforward`` cuts 62 %). It commands with
        the lead it was fitted with, the env's actuator's (until 2026-12-20 the lead was then
        replaced by the schedule's: with the harsh actuator, 32.5 ms fitted and 17.5 ms played,
        the table ran 1.25 m late at 300 km/h and the refitted table alone cut 10.7 %)."""
        speed = _one_speed(env.unwrapped)
        c0 = self.controllers[0]
        ctrl = LineFeedforwardController(bins=c0.bins, iterations=iterations, classes_m=c0.class_centres_m,
                                         class_halfwidth_m=c0.class_halfwidth_m, max_force_N=c0.max_force,
                                         fill_unseen=True)  # the catenary env's fixed start: the same bins each pass
        ctrl.fit(env, seed=seed)  # its lead is this env's actuator's, the one the ILC fitted the table with
        return LineFeedforwardSchedule([speed], [ctrl])

    def _bracket(self, speed_kmh: float) -> tuple[int, float]:
        if speed_kmh != self._speed:  # constant over an episode: computed once
            n = self.speeds.size
            if n == 1:
                j, w = 0, 0.0
            else:
                j = int(np.clip(np.searchsorted(self.speeds, speed_kmh) - 1, 0, n - 2))
                w = float(np.clip((speed_kmh - self.speeds[j]) / (self.speeds[j + 1] - self.speeds[j]), 0.0, 1.0))
            self._speed, self._j, self._w = speed_kmh, j, w
        return self._j, self._w

    def command_N(self, obs) -> float:
        """Feedforward force (N) for ``obs``: linear in speed between the grid's tables."""
        j, w = self._bracket(decode(obs, SPEED))
        u = self.controllers[j].command_N(obs)
        if w > 0.0:
            u = (1.0 - w) * u + w * self.controllers[j + 1].command_N(obs)
        return u

    def fit(self, env, seed: int = 0):
        """Nothing to fit: checks the env's layout (``span_length`` where the tables read it) and
        records its actuator limit (the command saturates there)."""
        layout = getattr(env.unwrapped, "layout", None)
        try:
            idx = layout.index(SPAN_ELEMENT)
        except (AttributeError, KeyError):
            idx = None
        if idx != self.span_index:
            raise ValueError(f"line feedforward schedule reads {SPAN_ELEMENT!r} at observation index "
                             f"{self.span_index}; this env has it at {idx} (cpvt_env/ActivePantographLine-v0 with "
                             "span_length=True and the same preview and progress options)")
        self._env_max = float(env.unwrapped.actuator["max_force_N"])
        return self

    def predict(self, obs):
        env_max = getattr(self, "_env_max", self.max_force)
        return np.array([min(1.0, max(-1.0, self.command_N(obs) / env_max))], np.float32)

    def env_options(self) -> dict:
        return {"span_length": True}

    # ------------------------------------------------------------------ files
    def _arrays(self) -> dict:
        """The schedule as named arrays (the ``.npz`` content, without ``kind``)."""
        c0 = self.controllers[0]
        return dict(speeds_kmh=self.speeds, tables=np.stack([c.tables for c in self.controllers]),
                    seen=np.stack([c.seen for c in self.controllers]), classes_m=c0.classes_m,
                    class_centres_m=c0.class_centres_m, class_halfwidth_m=c0.class_halfwidth_m, bins=c0.bins,
                    max_force_N=c0.max_force, lead_s=c0.lead_s, span_index=c0.span_index, span_scale=c0._span_scale)

    def save(self, path) -> None:
        np.savez(path, kind="line", **self._arrays())

    @classmethod
    def _from_arrays(cls, d, path, prefix: str = "") -> "LineFeedforwardSchedule":
        """The schedule from the arrays ``d[prefix + name]`` (:meth:`_arrays`); ``InputError`` naming
        ``path`` when they are inconsistent."""
        from cpvt_env.errors import InputError

        speeds, tables, seen = np.array(d[prefix + "speeds_kmh"], float), np.array(d[prefix + "tables"], float), \
            np.array(d[prefix + "seen"], bool)
        classes, centres = np.array(d[prefix + "classes_m"], float), np.array(d[prefix + "class_centres_m"], float)
        hw, bins = float(d[prefix + "class_halfwidth_m"]), int(d[prefix + "bins"])
        fmax, lead = float(d[prefix + "max_force_N"]), float(d[prefix + "lead_s"])
        idx, scale = int(d[prefix + "span_index"]), float(d[prefix + "span_scale"])
        if tables.shape != (speeds.size, classes.size, bins) or seen.shape != tables.shape \
                or centres.shape != classes.shape or not np.all(np.isfinite(tables)):
            raise InputError(f"{path}: not a readable line feedforward schedule (inconsistent shapes)")
        ctrls = []
        for t, sn in zip(tables, seen):
            c = LineFeedforwardController(bins=bins, classes_m=classes, class_halfwidth_m=hw, max_force_N=fmax,
                                          lead_s=lead)
            _place_classes(c, centres, idx, scale)
            c.tables[:], c.seen[:] = t, sn
            c._refresh_rows()
            ctrls.append(c)
        return cls(speeds, ctrls)

    @classmethod
    def load(cls, path) -> "LineFeedforwardSchedule":
        return _load_npz(path, "line", lambda d: cls._from_arrays(d, path))


class AdaptiveLineSchedule(Controller):
    """A :class:`LineFeedforwardSchedule` that keeps learning on-line, as ``feedforward-adaptive``
    does: at an episode's first step, the schedule's tables at the episode's speed (linear between
    the grid's tables, as its command is) start an :class:`AdaptiveLineFeedforward` with the
    settings of the schedule's controllers (bins, classes, lead, smoothing, ``fill_unseen``),
    which then takes an ILC step of ``online_gain`` on each span run. ``reset()`` (a new episode)
    and ``fit`` go back to the schedule's tables. The command saturates at the actuator limit
    of the env the schedule was fitted on, as the schedule's does. As a residual base
    (``SB3Controller(online_gain=...)``) the table keeps learning what the policy's correction
    leaves periodic. Deterministic."""

    name = "feedforward-line-schedule-adaptive"

    def __init__(self, schedule: LineFeedforwardSchedule, online_gain: float = 0.1):
        if not isinstance(schedule, LineFeedforwardSchedule):
            raise ValueError("an adaptive line schedule needs a LineFeedforwardSchedule")
        self.schedule = schedule
        self.online_gain = check_online_gain(online_gain)
        self.max_force, self.lead_s, self.span_index = schedule.max_force, schedule.lead_s, schedule.span_index
        self._ff = None

    def _start(self, speed_kmh: float) -> AdaptiveLineFeedforward:
        j, w = self.schedule._bracket(speed_kmh)
        c0 = self.schedule.controllers[j]
        tables, seen = c0.tables.copy(), c0.seen.copy()
        if w > 0.0:
            c1 = self.schedule.controllers[j + 1]
            tables, seen = (1.0 - w) * tables + w * c1.tables, seen | c1.seen
        ff = AdaptiveLineFeedforward(online_gain=self.online_gain, bins=c0.bins, gain=c0.gain,
                                     iterations=c0.iterations, smooth_bins=c0.smooth, kp=c0.kp,
                                     classes_m=c0.classes_m, class_halfwidth_m=c0.class_halfwidth_m,
                                     max_force_N=c0.max_force, lead_s=c0.lead_s, fill_unseen=c0.fill_unseen)
        _place_classes(ff, c0.class_centres_m, c0.span_index, c0._span_scale)
        ff.set_tables(tables, seen)
        self._env_max = getattr(self.schedule, "_env_max", self.max_force)  # set by the schedule's fit
        return ff

    def reset(self) -> None:
        self._ff = None

    def predict(self, obs):
        if self._ff is None:
            self._ff = self._start(decode(obs, SPEED))
        self._ff.learn(obs)
        return np.array([min(1.0, max(-1.0, self._ff.command_N(obs) / self._env_max))], np.float32)

    def fit(self, env, seed: int = 0):
        """The schedule's :meth:`~LineFeedforwardSchedule.fit` (layout check, actuator limit);
        the next episode starts from its tables."""
        self.schedule.fit(env, seed)
        self._ff = None
        return self

    def env_options(self) -> dict:
        return {"span_length": True}


BASES = ("schedule", "fitted")  # a line residual's base: its shipped schedule, or a table fitted on the env


class FittedLineTable(Controller):
    """A line residual's base fitted on the env it runs on: the line-indexed ILC table of the
    ``feedforward`` baseline (:class:`LineFeedforwardController`, its defaults), fitted on the
    env's own training lines at the env's one speed (``fit(env, seed)``: the baseline's 15
    episodes from ``seed``), in place of the schedule's tables, which were fitted on the training run's
    lines. With ``online_gain`` it keeps learning on-line, as ``feedforward-adaptive``.

    ``predict`` gives the command as a fraction of ``units_N`` (the schedule's actuator limit,
    the unit of the residual arithmetic), saturated at the env's actuator limit as the
    baseline's; where the two limits are equal it is the baseline's command bit for bit."""

    name = "feedforward-line-fitted"

    def __init__(self, units_N: float, online_gain: float | None = None):
        self.units, self.online_gain = float(units_N), online_gain
        self.max_force = self.units  # what SB3Controller.predict scales the residual command by
        self._ff, self._speed_checked = None, False

    def fit(self, env, seed: int = 0):
        u = env.unwrapped
        lo, hi = getattr(u, "speed_range", (None, None))
        if lo is None or lo != hi:
            raise ValueError(f"a residual base fitted on the env needs an env of one speed (speed_kmh a number), "
                             f"got speed_kmh {getattr(u, 'speed_range', None)!r}; or use the base 'schedule' "
                             "(e.g. pretrained-line-v2), which covers a range of speeds")
        self.speed_kmh = float(lo)
        self._ff = (LineFeedforwardController() if self.online_gain is None
                    else AdaptiveLineFeedforward(online_gain=self.online_gain)).fit(env, seed)
        self._speed_checked = False
        self._env_max = float(self._ff.max_force)
        return self

    def reset(self) -> None:
        self._speed_checked = False
        if self._ff is not None:
            self._ff.reset()

    def predict(self, obs):
        if self._ff is None:
            raise RuntimeError("fit(env) first: the table is fitted on the env's training lines")
        if not self._speed_checked:  # once per episode: a reset may set another speed
            v = float(decode(obs, SPEED))
            if abs(v - self.speed_kmh) > 1e-4 * self.speed_kmh:
                raise ValueError(f"the residual base was fitted at {self.speed_kmh:g} km/h and this episode runs at "
                                 f"{v:g} km/h: fit it on an env of the episode's speed")
            self._speed_checked = True
        a = self._ff.predict(obs)
        if self._env_max == self.units:
            return a
        return np.array([float(a[0]) * self._env_max / self.units], np.float32)

    def env_options(self) -> dict:
        return {"span_length": True}


def _one_speed(u) -> float:
    """The one speed (km/h) an env runs at, from its options (not from its last episode: a fit
    read from :mod:`cpvt_agents.fit_cache` runs none): a line env's ``speed_range`` of one value,
    a catenary env's ``speed_kmh`` number; a one-line ``ValueError`` for a speed range."""
    lo, hi = getattr(u, "speed_range", (None, None))
    if lo is not None and lo == hi:
        return float(lo)
    spec = getattr(u, "speed_spec", None)
    if isinstance(spec, (tuple, list)) and len(spec) == 2 and spec[0] == spec[1]:
        spec = spec[0]  # a range of one speed
    if isinstance(spec, (int, float, np.number)) and not isinstance(spec, bool):
        return float(spec)
    raise ValueError(f"a refit of a line schedule fits one speed: build the env with speed_kmh a number, got "
                     f"{getattr(u, 'speed_range', spec)!r}")


def _place_classes(ctrl: LineFeedforwardController, centres, span_index: int, span_scale: float) -> None:
    """Gives ``ctrl`` the class centres (m) and the ``span_length`` element (index, scale) of
    fitted tables."""
    ctrl.class_centres_m, ctrl._centres = np.array(centres, float), [float(c) for c in centres]
    ctrl.span_index, ctrl._span_scale = int(span_index), float(span_scale)


class LineScheduleSet:
    """One :class:`LineFeedforwardSchedule` per catenary of a line mix (the line env's ``line``
    as a list): ``schedules`` maps the catenary config name (``catenary_name`` of the line
    env, the catenary a train's line database records) to the schedule fitted on lines of
    that catenary. All share the observation layout, lead and actuator limit. The set holds
    no episode state: the residual wrappers take each episode's :meth:`member` (one per
    sub-env), and :class:`~cpvt_agents.sb3.SB3Controller` the member of its env's catenary."""

    name = "feedforward-line-schedule-set"

    def __init__(self, schedules: dict):
        if not schedules or not all(isinstance(k, str) and k for k in schedules) \
                or not all(isinstance(v, LineFeedforwardSchedule) for v in schedules.values()):
            raise ValueError("line schedule set: a mapping of catenary names to line feedforward schedules")
        first = next(iter(schedules.values()))
        for v in schedules.values():
            if v.span_index != first.span_index or v.lead_s != first.lead_s or v.max_force != first.max_force:
                raise ValueError("line schedule set: every catenary's schedule needs the same lead, actuator limit "
                                 "and observation layout")
        self.schedules = dict(schedules)
        self.max_force, self.lead_s, self.span_index = first.max_force, first.lead_s, first.span_index

    @property
    def catenaries(self) -> list:
        return list(self.schedules)

    def member(self, catenary: str) -> LineFeedforwardSchedule:
        """The schedule of ``catenary``; ``ValueError`` naming the ones held when it has none."""
        if catenary not in self.schedules:
            raise ValueError(f"line feedforward schedules for catenaries {', '.join(self.schedules)}; none for "
                             f"{catenary!r}")
        return self.schedules[catenary]

    def predict(self, obs):
        raise ValueError("a line schedule set commands through the member of the episode's catenary "
                         "(LineScheduleSet.member; the residual wrappers and SB3Controller.fit choose it)")

    def fit(self, env, seed: int = 0):
        """Checks every member against ``env`` (:meth:`LineFeedforwardSchedule.fit`)."""
        for v in self.schedules.values():
            v.fit(env, seed)
        return self

    def refit(self, env, seed: int = 0, iterations: int = 15) -> LineFeedforwardSchedule:
        """:meth:`LineFeedforwardSchedule.refit` of the catenary env's own catenary's member (its
        classes), or of the first member for a catenary the set does not hold."""
        name = str(getattr(env.unwrapped, "cat_cfg", {}).get("name", ""))
        base = self.schedules.get(name, next(iter(self.schedules.values())))
        return base.refit(env, seed, iterations)

    def env_options(self) -> dict:
        return {"span_length": True}

    def save(self, path) -> None:
        arrays = {f"s{i}_{k}": v for i, sch in enumerate(self.schedules.values()) for k, v in sch._arrays().items()}
        np.savez(path, kind="line_set", catenaries=np.array(self.catenaries), **arrays)

    @classmethod
    def load(cls, path) -> "LineScheduleSet":
        def build(d):
            names = [str(n) for n in np.array(d["catenaries"]).reshape(-1)]
            return cls({n: LineFeedforwardSchedule._from_arrays(d, path, f"s{i}_") for i, n in enumerate(names)})

        return _load_npz(path, "line_set", build)


def _load_npz(path, kind: str, build):
    """``build(arrays)`` of the ``.npz`` at ``path`` whose ``kind`` is ``kind`` (no pickle); a
    truncated, foreign or inconsistent file gives a one-line ``InputError``."""
    from cpvt_env.errors import InputError

    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as d:
            if str(d["kind"]) != kind:
                raise ValueError(f"not a {kind} schedule")
            return build(d)
    except (FileNotFoundError, InputError):
        raise
    except Exception as exc:  # noqa: BLE001 - truncated or foreign file
        raise InputError(f"{path}: not a readable line feedforward schedule ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0][:200] if str(exc) else ''})") from None


def load_schedule(path):
    """The feedforward schedule in ``path``: a line schedule (``kind = "line"``), a set of them
    (``"line_set"``) or the catenary env's :class:`~cpvt_agents.feedforward.FeedforwardSchedule`."""
    from .feedforward import FeedforwardSchedule

    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as d:
            kind = str(d["kind"]) if "kind" in d.files else ""
    except FileNotFoundError:
        raise
    except Exception:  # noqa: BLE001 - the loaders below give the one-line message
        kind = ""
    if kind == "line_set":
        return LineScheduleSet.load(path)
    return LineFeedforwardSchedule.load(path) if kind == "line" else FeedforwardSchedule.load(path)
