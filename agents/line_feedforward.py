"""ILC feedforward along a generated line, indexed by the line database.

On ``cpvt_env/ActivePantographLine-v0`` the spans are not all alike: the line
config draws each span's design length from a mix (``configs/line/realistic.yaml``:
45, 50, 55, 60 and 65 m) and the realised span adds a construction tolerance.
One table over a phase shared by all spans (:class:`~cpvt_agents.feedforward.FeedforwardController`)
averages patterns that differ: the dropper count and the stitch wire are set by
the design length. These controllers keep one table per *span-length class* and
read the class of the span the measured position is in from the observation's
``span_length`` element (env option ``span_length=True``, the line database's
mast positions).

Span-length classes. The classes are the design span lengths of the env's line
config (``spans.values_m``, or the grid of a ``uniform_grid`` distribution), not
bands of a fixed width: the dropper layout (count, stitch wire) changes between
design lengths and not within one, so a finer class only splits the data and a
coarser one mixes spans with different droppers. The position in the span is the
phase (distance past the last mast / span length), so realised spans of one class
that differ by a metre share the table at the same relative position (the first
dropper, 5 m from the mast, moves by about 0.1 m: under half a bin). A measured
span length ``s`` belongs to the class ``d`` whose expected realised length
``d + (t_lo + t_hi) / 2`` (``tolerances.span_length_m``, 0 without tolerances)
is nearest, if it lies within ``class_halfwidth_m`` of it (default: half the
smallest spacing of the classes, 2.5 m for the realistic mix; 10 % of the length
for a single class); a span outside every class (e.g. a 30 m or an 80 m span)
has no class: no feedforward there (the command is the feedback alone) and
nothing is learned from it. ``classes_m`` given explicitly are used as the class
lengths with no tolerance offset. :meth:`LineFeedforwardController.span_class`
is the lookup.

Command. ``u = table[class](phi + lead * speed / span)`` interpolated linearly
between bins, with the lead ``delay + lag + half a control step`` of the env's
actuator (as the span-periodic controller); ``- kp * force_error`` on top. The
advanced phase wraps inside the current span's table: the observation gives the
current span's length only, and the lead (about 1.5 m at 300 km/h) reaches into
the next span only over the mast region, where spans look alike.

Fit (ILC). ``iterations`` episodes on the env's own draws ``env.reset(seed=seed + it)``
(the env's ``line_seeds``, the training range by default; a fixed ``speed_kmh``
fits one speed): after each, every (class, bin) that was measured moves against
the mean measured force error there, ``u <- u - gain * e``; the table is then
smoothed over ``smooth_bins`` (a circular moving average over the measured bins
only) and clipped to the actuator's ``max_force_N``. Bins never measured keep 0.
``history`` records the sigma (N) of the measured force error of each pass.

``fill_unseen=True`` commands, in a class's bins never measured, the periodic linear
interpolation of its measured ones instead of 0 (the tables and ``seen`` stay as
fitted). On lines the starts and span lengths vary, so a fit measures nearly every bin
(the shipped schedules: all of them but up to 4 % of the 45 m class at 310-340 km/h);
on the catenary env every episode starts at the same place, so the same bins are hit
each pass (at 300 km/h a 200 Hz step covers 0.42 m, 1.7 bins of a 60 m span: 60 % of
them), and zeros between them turn the table into a comb. The refit of a line schedule
on a catenary env (:meth:`~cpvt_agents.line_schedule.LineFeedforwardSchedule.refit`)
uses it.

Defaults (not tuned on test line seeds): ``bins=240``, ``gain=0.5``,
``iterations=15``, ``smooth_bins=3``, ``kp=0`` are the span-periodic controller's
(240 bins: 0.27 m at 65 m, finer than the 0.35 to 0.45 m a 200 Hz control step
covers at 250 to 325 km/h, so neighbouring samples are kept apart and the gaps
of one pass are filled by the next spans of the class; gain 0.5: half the
measured error per pass, stable with the lag and delay left; 3-bin smoothing:
0.8 m, below the dropper spacing of about 10 m). A fit of the defaults on 1 km
episodes takes about 100 s at 300 km/h, 115 s at 250 km/h (one core; each new line
is generated, about 2 s). ``online_gain=0.1`` of :class:`AdaptiveLineFeedforward`:
one span pass carries about a tenth of the data a fit pass has for the 65 m class
(a 1 km episode has about 8 of them), so the per-span step is about a fifth of
``gain``. Searched on training lines only: fits of the defaults at 250 and 300 km/h
(seeds 0..14), online gains 0, 0.05, 0.1, 0.2, 0.4 on the env's own 1 km draws with
seeds 500 and 501 (training line seeds 659732 and 899255), sigma of the 20 Hz force:
at 300 km/h the larger gains helped a little (12.44 -> 12.38 N at 0.1, 12.30 at 0.4;
15.87 -> 15.54, 15.28), at 250 km/h 0.2 and 0.4 hurt (11.02 -> 11.50, 12.68) and
0.1 was neutral (9.29 -> 9.17, 11.02 -> 11.13): 0.1, the largest gain whose mean
over the two draws did not rise at either speed. On-line learning can only follow
what repeats from span to span of one line; the span-to-span scatter (tolerances,
wire height) does not repeat, so the gain stays small.

``save``/``load``: a ``.npz`` (no pickle).
"""

from __future__ import annotations

import math

import numpy as np

from cpvt_env.envs.observation import FORCE_ERROR, PHASE_COS, PHASE_SIN, SPEED, decode

from .base import Controller
from .fit_cache import cached_fit

SPAN_ELEMENT = "span_length"
# what LineFeedforwardController._ilc calls on self (its commands are LineFeedforwardController.predict)
_ILC_METHODS = ("command_N", "_phase", "_class_of_obs", "_bin_of_obs", "span_class", "_update", "_smooth",
                "_refresh_rows")


def _design_classes(line_cfg: dict) -> tuple[np.ndarray, float]:
    """(design span lengths of the config's mix, m; mean realised-minus-design tolerance, m)."""
    sp = line_cfg["spans"]
    if sp["distribution"] == "discrete":
        values = np.array(sp["values_m"], float)
    else:  # uniform_grid
        lo, hi = sp["design_range_m"]
        values = lo + sp["grid_m"] * np.arange(int(math.floor((hi - lo) / sp["grid_m"] + 1e-9)) + 1)
    tol = (line_cfg.get("tolerances") or {}).get("span_length_m")
    offset = 0.5 * (float(tol[0]) + float(tol[1])) if tol else 0.0
    return values, offset


class LineFeedforwardController(Controller):
    """ILC feedforward, one table per span-length class of the line (see the module docstring).

    Parameters: ``bins`` per table (over the position in the span), ``gain`` of the ILC
    update, ``iterations`` (fit episodes), ``smooth_bins`` (moving-average width, 1: none),
    ``kp`` (force feedback, N per N), ``classes_m`` (class span lengths, m; None: the
    line config's design mix, read at ``fit``), ``class_halfwidth_m`` (None: half the
    smallest class spacing), ``max_force_N`` and ``lead_s`` (set from the env at ``fit``).
    """

    name = "feedforward-line"

    def __init__(self, bins: int = 240, gain: float = 0.5, iterations: int = 15, smooth_bins: int = 3,
                 kp: float = 0.0, classes_m=None, class_halfwidth_m: float | None = None,
                 max_force_N: float = 100.0, lead_s: float = 0.0175, fill_unseen: bool = False):
        if int(bins) < 2 or int(iterations) < 0 or int(smooth_bins) < 1 or int(smooth_bins) % 2 == 0:
            raise ValueError(f"bins >= 2, iterations >= 0, smooth_bins odd >= 1 (a centred average); got {bins}, "
                             f"{iterations}, {smooth_bins}")
        if not all(math.isfinite(float(v)) for v in (gain, kp, max_force_N, lead_s)) or float(max_force_N) <= 0:
            raise ValueError(f"gain, kp, lead_s must be finite and max_force_N positive; got {gain}, {kp}, {lead_s}, "
                             f"{max_force_N}")
        self.bins, self.gain, self.iterations, self.smooth = int(bins), float(gain), int(iterations), int(smooth_bins)
        self.kp, self.max_force, self.lead_s = float(kp), float(max_force_N), float(lead_s)
        self.fill_unseen = bool(fill_unseen)
        self._given_classes = None if classes_m is None else np.array(classes_m, float)
        self._given_halfwidth = class_halfwidth_m
        self.span_index = -1  # index of span_length in the observation (set from the env's layout by fit/load)
        self._span_scale = 60.0  # its scale, m (read from the env's layout at fit)
        self.history: list[float] = []
        self._set_classes(self._given_classes if classes_m is not None else np.zeros(0), 0.0)

    # ------------------------------------------------------------------ classes
    def _set_classes(self, classes_m: np.ndarray, offset_m: float) -> None:
        classes = np.array(classes_m, float).reshape(-1)
        if classes.size and (not np.all(np.isfinite(classes)) or np.any(classes <= 0)
                             or np.any(np.diff(classes) <= 0)):
            raise ValueError(f"classes_m must be increasing positive span lengths (m), got {classes_m!r}")
        self.classes_m = classes
        self.class_centres_m = classes + float(offset_m)
        if self._given_halfwidth is not None:
            hw = float(self._given_halfwidth)
        elif classes.size > 1:
            hw = 0.5 * float(np.min(np.diff(classes)))
        else:
            hw = 0.1 * float(classes[0]) if classes.size else 0.0
        if not (math.isfinite(hw) and hw >= 0):
            raise ValueError(f"class_halfwidth_m must be a non-negative number, got {self._given_halfwidth!r}")
        self.class_halfwidth_m = hw
        self.tables = np.zeros((classes.size, self.bins))
        self.seen = np.zeros((classes.size, self.bins), bool)
        self._centres = self.class_centres_m.tolist()
        self._rows = [[] for _ in range(classes.size)]  # tables as lists (fast lookup), refreshed per update
        self._last_span, self._last_class = None, -1
        self._refresh_rows()

    def span_class(self, span_m: float) -> int:
        """Index of the class of a span of ``span_m`` metres, or -1 outside every class (no
        feedforward, nothing learned): the nearest class centre within ``class_halfwidth_m``."""
        best, dist = -1, math.inf
        for j, c in enumerate(self._centres):
            d = abs(span_m - c)
            if d < dist:
                best, dist = j, d
        return best if dist <= self.class_halfwidth_m + 1e-9 else -1

    def set_tables(self, tables, seen=None) -> None:
        """Replace the tables (N, shape (classes, bins)), clipped to the actuator limit; ``seen``
        (same shape, bool): the bins that count as measured (default: the nonzero ones)."""
        t = np.array(tables, float)
        if t.shape != self.tables.shape or not np.all(np.isfinite(t)):
            raise ValueError(f"tables must be finite, shape {self.tables.shape}, got shape {t.shape}")
        self.tables[:] = np.clip(t, -self.max_force, self.max_force)
        self.seen[:] = (t != 0) if seen is None else np.array(seen, bool)
        self._refresh_rows()
        self._fitted()

    def _refresh_rows(self, c: int | None = None) -> None:
        for j in (range(len(self._rows)) if c is None else (c,)):
            t = self.tables[j]
            if self.fill_unseen and self.seen[j].any() and not self.seen[j].all():
                k = np.nonzero(self.seen[j])[0]  # measured bins, periodic: interpolate across the wrap
                t = np.interp(np.arange(self.bins), k, t[k], period=self.bins)
            row = t.tolist()
            self._rows[j] = row + row[:1]  # closed for the periodic interpolation

    # ------------------------------------------------------------------ observation
    @staticmethod
    def _phase(obs) -> float:
        return (math.atan2(decode(obs, PHASE_SIN), decode(obs, PHASE_COS)) / (2 * math.pi)) % 1.0

    def _class_of_obs(self, obs) -> tuple[int, float]:
        raw = float(obs[self.span_index])
        if raw != self._last_span:
            self._last_span, self._last_class = raw, self.span_class(raw * self._span_scale)
        return self._last_class, raw * self._span_scale

    def command_N(self, obs) -> float:
        """The commanded actuator force (N) for ``obs``, before the actuator limit."""
        c, span = self._class_of_obs(obs)
        u = 0.0
        if c >= 0 and span > 0:
            phi = (self._phase(obs) + decode(obs, SPEED) / 3.6 * self.lead_s / span) % 1.0
            pos = phi * self.bins
            k = int(pos)
            if k >= self.bins:  # phi rounded up to 1.0
                k, pos = 0, 0.0
            row = self._rows[c]
            u = row[k] + (pos - k) * (row[k + 1] - row[k])
        if self.kp:
            u -= self.kp * decode(obs, FORCE_ERROR)
        return u

    def predict(self, obs):
        return np.array([min(1.0, max(-1.0, self.command_N(obs) / self.max_force))], np.float32)

    def commands_ahead_N(self, obs, n: int, dt_s: float) -> np.ndarray:
        """The commands (N, shape (n,), within the actuator limit) of this step and the next
        ``n - 1`` steps of ``dt_s`` seconds at the present speed: the table at the phases they
        reach, wrapping in the current span's table as :meth:`command_N` does for its lead;
        element 0 is :meth:`command_N` clipped. The force feedback (``kp``) is today's for all."""
        c, span = self._class_of_obs(obs)
        out = np.zeros(int(n))
        if c >= 0 and span > 0:
            v = decode(obs, SPEED) / 3.6
            phi = self._phase(obs) + (v * self.lead_s + v * dt_s * np.arange(int(n))) / span
            out = np.interp((phi % 1.0) * self.bins, np.arange(self.bins + 1), self._rows[c])
        if self.kp:
            out -= self.kp * decode(obs, FORCE_ERROR)
        return np.clip(out, -self.max_force, self.max_force)

    def env_options(self) -> dict:
        return {"span_length": True}

    # ------------------------------------------------------------------ learning
    def _bin_of_obs(self, obs) -> tuple[int, int]:
        """(class, nearest bin) of the measured position in ``obs``; class -1 outside the classes."""
        c, _ = self._class_of_obs(obs)
        return c, int(round(self._phase(obs) * self.bins)) % self.bins

    def _smooth(self, a: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Circular moving average of ``a`` over ``smooth_bins``, weighted by ``w`` (0: not measured)."""
        h = self.smooth
        kern = np.ones(h)
        ext = lambda v: np.concatenate([v[-h:], v, v[:h]])  # noqa: E731
        num = np.convolve(ext(a * w), kern, mode="same")[h:-h]
        den = np.convolve(ext(w), kern, mode="same")[h:-h]
        return num / np.maximum(den, 1e-12)

    def _update(self, c: int, err_sum: np.ndarray, cnt: np.ndarray, gain: float, smooth_table: bool = True) -> None:
        """ILC step on class ``c``'s table: the measured bins move against their mean error;
        ``smooth_table``: then the whole table is smoothed over its measured bins (the fit, as the
        span-periodic controller), else only the step is (the on-line steps: the fitted table is
        not blurred again span after span); then the actuator limit."""
        m = cnt > 0
        if not m.any():
            return
        t = self.tables[c]
        step = np.zeros(self.bins)
        step[m] = -gain * err_sum[m] / cnt[m]
        self.seen[c] |= m
        seen = self.seen[c]
        if self.smooth <= 1:
            t += step
        elif smooth_table:
            t += step
            t[:] = np.where(seen, self._smooth(t, seen.astype(float)), 0.0)
        else:
            t += np.where(seen, self._smooth(step, m.astype(float)), 0.0)
        np.clip(t, -self.max_force, self.max_force, out=t)
        self._refresh_rows(c)

    def _check_env(self, env):
        u = env.unwrapped
        layout = getattr(u, "layout", None)
        try:
            idx = layout.index(SPAN_ELEMENT)
        except (AttributeError, KeyError):
            raise ValueError(f"{self.name} needs the line env's {SPAN_ELEMENT!r} observation element: make "
                             f"cpvt_env/ActivePantographLine-v0 with span_length=True") from None
        if self._given_classes is None and not hasattr(u, "line_cfg"):
            raise ValueError(f"{self.name} reads its span classes from the line env's line config "
                             "(cpvt_env/ActivePantographLine-v0), or give classes_m")
        return u, idx, layout[SPAN_ELEMENT].scale

    def fit(self, env, seed: int = 0):
        """ILC over ``iterations`` episodes ``env.reset(seed=seed + it)`` (see the module docstring)."""
        u, idx, scale = self._check_env(env)
        self.span_index, self._span_scale = idx, float(scale)
        self.max_force = float(u.actuator["max_force_N"])
        control_dt = getattr(u, "control_dt", None) or u.n_sub * u.dt
        act = getattr(u, "actuator_preset", u.actuator)  # the preset, not one episode's draw (actuator_ranges)
        self.lead_s = act["delay_s"] + act["lag_s"] + 0.5 * control_dt
        if self._given_classes is None:
            self._set_classes(*_design_classes(u.line_cfg))
        else:
            self._set_classes(self._given_classes, 0.0)
        fitted = cached_fit("line-feedforward", env, seed, self.fit_params(), lambda: self._ilc(env, seed),
                            {"tables": self.tables.shape, "seen": self.seen.shape, "history": (self.iterations,)})
        self.tables[:], self.seen[:] = fitted["tables"], fitted["seen"]
        self.history = [float(v) for v in fitted["history"]]
        self._refresh_rows()
        self._fitted()
        return self

    def fit_params(self) -> dict:
        """Every setting :meth:`fit`'s ILC reads, those set from the env included (the key of
        :mod:`cpvt_agents.fit_cache`)."""
        return {"bins": self.bins, "gain": self.gain, "iterations": self.iterations, "smooth_bins": self.smooth,
                "kp": self.kp, "fill_unseen": self.fill_unseen, "max_force_N": self.max_force,
                "lead_s": self.lead_s, "classes_m": self.classes_m.tolist(),
                "class_centres_m": self.class_centres_m.tolist(), "class_halfwidth_m": self.class_halfwidth_m,
                "span_index": self.span_index, "span_scale": self._span_scale,
                # the methods the ILC runs, by where they are defined: a subclass that overrides one fits its own
                "methods": {m: getattr(type(self), m).__qualname__ for m in _ILC_METHODS}}

    def _ilc(self, env, seed: int) -> dict:
        """The ILC passes of :meth:`fit` from zero tables: {"tables", "seen", "history"}. The
        commands are this class's (``LineFeedforwardController.predict``), whatever a subclass
        does on-line, so that a subclass fits the same tables."""
        self.tables[:], self.seen[:] = 0.0, False
        self._refresh_rows()
        history = []
        n = len(self.classes_m)
        for it in range(self.iterations):
            obs, _ = env.reset(seed=seed + it)
            err_sum, cnt = np.zeros((n, self.bins)), np.zeros((n, self.bins))
            errs = []
            while True:
                obs, _, term, trunc, _ = env.step(LineFeedforwardController.predict(self, obs))
                e = decode(obs, FORCE_ERROR)
                c, k = self._bin_of_obs(obs)
                if c >= 0:
                    err_sum[c, k] += e
                    cnt[c, k] += 1
                errs.append(e)
                if term or trunc:
                    break
            history.append(float(np.std(errs)))
            for c in range(n):
                self._update(c, err_sum[c], cnt[c], self.gain)
        return {"tables": self.tables.copy(), "seen": self.seen.copy(), "history": np.array(history, float)}

    def _fitted(self) -> None:
        """Hook: the tables are the fitted ones (after ``fit`` and ``load``)."""

    # ------------------------------------------------------------------ files
    def save(self, path) -> None:
        """The fitted controller as a ``.npz`` (numbers only, loadable with ``allow_pickle=False``)."""
        np.savez(path, tables=self.tables, seen=self.seen, classes_m=self.classes_m,
                 class_centres_m=self.class_centres_m, class_halfwidth_m=self.class_halfwidth_m,
                 bins=self.bins, gain=self.gain, iterations=self.iterations, smooth_bins=self.smooth, kp=self.kp,
                 max_force_N=self.max_force, lead_s=self.lead_s, span_index=self.span_index,
                 span_scale=self._span_scale, history=np.array(self.history, float),
                 online_gain=float(getattr(self, "online_gain", 0.0)))

    @classmethod
    def load(cls, path, **kwargs):
        """A controller of this class with the tables of ``path`` (``kwargs``: e.g. ``online_gain``)."""
        from cpvt_env.errors import InputError

        try:
            with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as d:
                tables, seen = np.array(d["tables"], float), np.array(d["seen"], bool)
                classes, centres = np.array(d["classes_m"], float), np.array(d["class_centres_m"], float)
                args = dict(bins=int(d["bins"]), gain=float(d["gain"]), iterations=int(d["iterations"]),
                            smooth_bins=int(d["smooth_bins"]), kp=float(d["kp"]),
                            class_halfwidth_m=float(d["class_halfwidth_m"]), max_force_N=float(d["max_force_N"]),
                            lead_s=float(d["lead_s"]))
                extra = dict(span_index=int(d["span_index"]), span_scale=float(d["span_scale"]),
                             history=[float(v) for v in d["history"]])
                if "online_gain" in d.files and "online_gain" not in kwargs and cls is not LineFeedforwardController:
                    kwargs["online_gain"] = float(d["online_gain"])  # the stored gain unless one is given
        except FileNotFoundError:
            raise
        except Exception as exc:  # noqa: BLE001 - truncated or foreign file
            raise InputError(f"{path}: not a readable line feedforward ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0][:200] if str(exc) else ''})") from None
        if tables.shape != (classes.size, args["bins"]) or seen.shape != tables.shape \
                or centres.shape != classes.shape or not np.all(np.isfinite(tables)):
            raise InputError(f"{path}: not a readable line feedforward (inconsistent table shapes)")
        try:
            ctrl = cls(classes_m=classes, **args, **kwargs)
        except ValueError as exc:
            raise InputError(f"{path}: not a readable line feedforward ({exc})") from None
        ctrl._set_classes(classes, 0.0)
        ctrl.class_centres_m, ctrl._centres = centres, centres.tolist()
        ctrl.tables[:], ctrl.seen[:] = tables, seen
        ctrl._refresh_rows()
        ctrl.span_index, ctrl._span_scale, ctrl.history = extra["span_index"], extra["span_scale"], extra["history"]
        ctrl._fitted()
        return ctrl


def number_or_nan(value) -> float:
    """``value`` as a float, or NaN where it is not a number (a bool, a string, an integer beyond
    a float, anything else): what the gain checks test for finiteness and range."""
    try:
        return float(value) if not isinstance(value, (bool, str)) else math.nan
    except (TypeError, ValueError, OverflowError):
        return math.nan


def check_online_gain(value, name: str = "online_gain") -> float:
    """``value`` as an on-line ILC gain: a finite non-negative number (not a bool); a one-line
    ``ValueError`` naming ``name`` otherwise."""
    gain = number_or_nan(value)
    if not math.isfinite(gain) or gain < 0:
        raise ValueError(f"{name} must be a non-negative number, got {value!r}")
    return gain


class AdaptiveLineFeedforward(LineFeedforwardController):
    """:class:`LineFeedforwardController` that keeps learning on-line, span by span.

    Each episode starts from the fitted tables (``reset()`` restores them). While it
    runs, the measured force error is summed per bin of the span being run; when the
    measured position enters the next span (the phase wraps, or the span length read
    from the line database changes), that span's class table takes the ILC step
    ``u <- u + S(-online_gain * e)`` (mean error per measured bin; ``S``: the moving average
    over ``smooth_bins`` of the step alone, so that the fitted table is not blurred again at
    every span), clipped to the actuator limit; bins (and classes) the fit never measured start
    at 0 and learn from the spans that reach them. A span outside the classes teaches
    nothing; the span the episode ends in is not used. Deterministic: no random numbers.
    ``fit`` is the parent's (no on-line steps during it); ``online_updates`` counts the
    steps of the current episode.
    """

    name = "feedforward-adaptive"

    def __init__(self, online_gain: float = 0.1, **kwargs):
        super().__init__(**kwargs)
        self.online_gain = check_online_gain(online_gain)
        self._fitted()

    def _fitted(self) -> None:
        self._fitted_tables, self._fitted_seen = self.tables.copy(), self.seen.copy()
        self.reset()

    def reset(self) -> None:
        if hasattr(self, "_fitted_tables"):
            self.tables[:], self.seen[:] = self._fitted_tables, self._fitted_seen
            self._refresh_rows()
        self._cur_class, self._cur_span, self._last_phi = -1, None, 0.0
        self._acc_sum, self._acc_cnt = np.zeros(self.bins), np.zeros(self.bins)
        self.online_updates = 0

    def _flush(self) -> None:
        if self._cur_class >= 0 and self._acc_cnt.any():
            self._update(self._cur_class, self._acc_sum, self._acc_cnt, self.online_gain, smooth_table=False)
            self.online_updates += 1
        self._acc_sum[:], self._acc_cnt[:] = 0.0, 0.0

    def learn(self, obs) -> None:
        """The on-line step for one observation: sums its force error into its bin, and takes
        the ILC step of the span just run when ``obs`` is in the next one."""
        raw = float(obs[self.span_index])
        phi = self._phase(obs)
        if self._cur_span is not None and (raw != self._cur_span or phi < self._last_phi - 0.5):
            self._flush()  # entered the next span: learn from the one just run
        c, _ = self._class_of_obs(obs)
        self._cur_class, self._cur_span, self._last_phi = c, raw, phi
        if c >= 0:
            k = int(round(phi * self.bins)) % self.bins
            self._acc_sum[k] += decode(obs, FORCE_ERROR)
            self._acc_cnt[k] += 1

    def predict(self, obs):
        self.learn(obs)
        return super().predict(obs)
