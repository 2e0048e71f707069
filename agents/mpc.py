"""Model-predictive feedback on a model identified from the simulator.

**The reduced model.** An FIR model from the commanded actuator force ``a`` (N) to the
measured contact-force error ``y`` (N, the observation's ``force_error``), one sample per
env step (``control_dt``):

    y[k+1] = d[k+1] + sum_{j=0}^{M-1} h[j] a[k-j]

``h`` (N/N, ``taps`` = M of them) is the response of the whole loop the command goes
through: the actuator's delay and lag, the pantograph and the catenary at the contact,
at the row's speed. It is **identified from the simulator** (:func:`identify`): the env
is run twice from the same reset seed, once passive (over a base: under the base's fitted
table, not learning) and once with a random telegraph
command (levels ``+-id_amplitude_N``, held 1 to ``id_hold_steps`` steps, from an explicit
generator). The simulator is deterministic, so the difference of the two force errors is
the response to the command alone (the line, the noise and the target cancel), and ``h``
is its least-squares fit. The catenary is not time-invariant (the stiffness changes along
the span, waves travel), so ``h`` is the best time-invariant fit; its share of the
response's variance on a held-out pair (``vaf_pct``, the last of ``id_episodes`` pairs) is
kept with it.

**The controller.** At each step it picks the next ``horizon`` commands ``U`` that minimise

    sum_i y_hat[k+1+i]^2 + rho * sum_i U[i]^2 + rho_delta * sum_i (U[i] - U[i-1])^2

(``U[-1]``: this controller's last command, over a base its own share) with the model, the disturbance estimate
``d_hat[k] = y[k] - sum_j h[j] a[k-1-j]`` forecast over the horizon, and the box
``-max_force_N <= b[k+i] + U[i] <= max_force_N``. The forecast: an AR model of order
``ar_order`` of the error, identified on the same episodes (the reference runs' errors), or
with ``ar_order`` 0 the estimate held constant (offset-free MPC: a constant disturbance is then
removed in the steady state; an AR forecast of a constant decays or grows by its
coefficients' sum, so an offset is only partly removed);
the first command is applied (receding horizon). Where the unconstrained optimum lies in
the box it is the solution (a precomputed gain); otherwise the bounded least-squares
problem is solved exactly (``scipy.optimize.lsq_linear``, BVLS).

**Over a base** (``base``, the ``feedforward-adaptive+mpc`` controller): ``b`` is the
base's command, here the line-indexed ILC table learning on-line
(:class:`~cpvt_agents.line_feedforward.AdaptiveLineFeedforward`). The MPC is the feedback
around the plant with its base: ``d`` is the error the base alone leaves, the base's
commands ahead (its table at the phases the next steps reach, in the current span) set the
box, and the command is ``b + U[0]``. Without a base (``mpc``), ``b = 0``.

Settings, units: ``horizon`` (steps), ``taps`` (steps), ``rho`` and ``rho_delta``
(dimensionless: N^2 of command per N^2 of force error), ``id_episodes`` (pairs),
``id_amplitude_N`` (N), ``id_hold_steps`` (steps), ``filter_hz`` (Hz: the measured error
is low-passed before the MPC sees it, :class:`LowPass`; the model is identified through the
same filter; 0: none), ``ar_order`` (steps of history). Identification defaults, assumptions:
20 N telegraph levels (a fifth of the default actuator's limit, inside the passive force's
own swing of about 25 N rms, so contact holds), holds of 1-4 steps (5-20 ms: broadband
beyond the 20 Hz band), 3 pairs (2 to fit, 1 held out); ``taps`` 60 (300 ms: the identified
response has decayed to about 1 % of its peak), ``horizon`` 20 (100 ms, well past the 15 ms of
actuator delay and lag). ``max_force_N`` is set from the env at ``fit``. The defaults of
``rho``, ``rho_delta`` and ``ar_order`` come from the documented search on training lines
(``studies/mpc_search.py``, ``docs/control.md``): stage 3's pick alone, 1, 10 and 20 (no time
at the command limit at 250-325 km/h); over the base (the registry's
``feedforward-adaptive+mpc``) stage 1's, ``rho`` 1, ``rho_delta`` 0, ``ar_order`` 20: stage 3 has no
pick there (the base alone loses contact on one of its training episodes, and so does every
candidate), and its lowest sigma is that setting.
"""

from __future__ import annotations

import numpy as np

from cpvt_env.envs.observation import FORCE_ERROR, decode
from cpvt_env.envs.options import _int, _real  # the env options' number checks

from .base import Controller
from .fit_cache import cached_fit
from .line_feedforward import LineFeedforwardController


def telegraph(rng: np.random.Generator, n: int, amplitude: float, hold_max: int) -> np.ndarray:
    """A random telegraph signal of ``n`` samples: levels +-``amplitude``, each held for a
    uniformly drawn 1..``hold_max`` samples (broadband up to the sampling rate)."""
    out = np.empty(n)
    k = 0
    while k < n:
        hold = int(rng.integers(1, hold_max + 1))
        out[k:k + hold] = amplitude * (1.0 if rng.random() < 0.5 else -1.0)
        k += hold
    return out


def toeplitz_past(a: np.ndarray, taps: int) -> np.ndarray:
    """The regressors of an FIR fit: row k holds a[k], a[k-1], ..., a[k-taps+1] (0 before the start)."""
    x = np.zeros((a.size, taps))
    for j in range(taps):
        x[j:, j] = a[:a.size - j]
    return x


def _run(env, seed: int, reference, extra: np.ndarray | None, max_force: float) -> tuple[np.ndarray, np.ndarray]:
    """One episode from ``env.reset(seed=seed)`` under ``reference`` (obs -> command, N; None:
    passive) plus the commands ``extra`` (N, per step; None: none), clipped to the actuator
    limit. Returns (the measured force errors after each step, N; the extra command actually
    applied, N), until the episode ends."""
    obs, _ = env.reset(seed=seed)
    ys, applied = [], []
    k = 0
    while True:
        ref = 0.0 if reference is None else reference(obs)
        total = ref + (0.0 if extra is None else float(extra[min(k, extra.size - 1)]))
        total = min(max_force, max(-max_force, total))
        obs, _, term, trunc, info = env.step(np.array([total / max_force], np.float32))
        if term:
            raise RuntimeError(f"MPC identification: the episode from seed {seed} failed "
                               f"({info.get('failure', 'terminated')})")
        ys.append(decode(obs, FORCE_ERROR))
        applied.append(total - min(max_force, max(-max_force, ref)))
        k += 1
        if trunc:
            return np.array(ys), np.array(applied)


def fit_ar(series: list, order: int) -> np.ndarray:
    """Least-squares AR coefficients ``phi`` (shape (order,)) of ``d[k] = sum_i phi[i] d[k-1-i] + w[k]``
    over the signals in ``series`` (each fitted from its ``order``-th sample on)."""
    xs, ys = [], []
    for d in series:
        x = toeplitz_past(d, order + 1)[order:]
        xs.append(x[:, 1:])
        ys.append(x[:, 0])
    phi, *_ = np.linalg.lstsq(np.vstack(xs), np.concatenate(ys), rcond=None)
    return phi


def ar_forecast_matrix(phi: np.ndarray, horizon: int) -> np.ndarray:
    """``F`` (shape (horizon, order)) with ``F @ [d[k], d[k-1], ...]`` the AR forecast of
    ``d[k+1], ..., d[k+horizon]`` (noise-free iteration of the model); order 0: persistence."""
    p = phi.size
    if p == 0:
        return np.ones((horizon, 1))
    state = np.eye(p)  # rows: d[k], d[k-1], ... as combinations of the history
    out = np.zeros((horizon, p))
    for i in range(horizon):
        nxt = phi @ state
        out[i] = nxt
        state = np.vstack([nxt, state[:-1]])
    return out


def identify(env, seed: int, taps: int, episodes: int, amplitude_N: float, hold_steps: int,
             max_force_N: float, filter_hz: float = 0.0, ar_order: int = 0, reference=None,
             max_steps: int = 100_000) -> dict:
    """The reduced model (module docstring): pairs of episodes from ``env.reset(seed=seed + i)``,
    ``i < episodes``, under ``reference`` (obs -> command, N; None: passive), alone and with a
    random telegraph command added. The first ``episodes - 1`` pairs fit the FIR ``h`` of the
    command's response and the AR model of the reference's error (``ar_order`` > 0); the last
    one scores them. ``filter_hz`` > 0: both through the controller's measurement filter.
    Returns ``{"h": (taps,), "phi": (ar_order,), "vaf_pct": share of the held-out response's
    variance the FIR explains (%), "response_rms_N", "forecast_skill_pct": share of the
    held-out error's variance the AR forecast 4 steps (20 ms at 200 Hz) ahead removes, over the
    samples it forecasts (%; 0 without an AR model), "disturbance_rms_N"}``. A one-line
    ``ValueError`` where an episode is too short for ``taps`` and ``ar_order``."""
    rng = np.random.default_rng([int(seed), 0x6D7063])  # the excitation's own stream
    dt = env.unwrapped.control_dt
    filt = (lambda v: LowPass(filter_hz, dt).filter(v)) if filter_hz > 0 else (lambda v: v)  # noqa: E731
    xs, ys, ds = [], [], []
    for i in range(episodes):
        u = telegraph(rng, max_steps, amplitude_N, hold_steps)
        ref_err, _ = _run(env, seed + i, reference, None, max_force_N)
        excited, applied = _run(env, seed + i, reference, u, max_force_N)
        n = min(ref_err.size, excited.size)
        if n < taps + ar_order + 5:
            raise ValueError(f"MPC identification: an episode of {n} steps is too short for taps {taps} and "
                             f"ar_order {ar_order} (at least taps + ar_order + 5 steps)")
        xs.append(toeplitz_past(applied[:n], taps))
        ys.append(filt(excited[:n] - ref_err[:n]))
        ds.append(filt(ref_err))
    h, *_ = np.linalg.lstsq(np.vstack(xs[:-1]), np.concatenate(ys[:-1]), rcond=None)
    resid = ys[-1] - xs[-1] @ h
    vaf = 100.0 * (1.0 - float(np.var(resid)) / max(float(np.var(ys[-1])), 1e-300))
    phi = fit_ar(ds[:-1], ar_order) if ar_order > 0 else np.zeros(0)
    ahead = 4
    d = ds[-1]
    if ar_order > 0:
        hist = toeplitz_past(d, ar_order)[ar_order:d.size - ahead]
        pred = hist @ ar_forecast_matrix(phi, ahead)[-1]
        target = d[ar_order + ahead:]
        skill = 100.0 * (1.0 - float(np.var(target - pred)) / max(float(np.var(target)), 1e-300))
    else:
        skill = 0.0
    return {"h": h, "phi": phi, "vaf_pct": np.array(vaf), "response_rms_N": np.array(float(np.std(ys[-1]))),
            "forecast_skill_pct": np.array(skill), "disturbance_rms_N": np.array(float(np.std(d)))}


class LowPass:
    """The controller's measurement filter: a second-order Butterworth low-pass at ``cutoff_hz``
    for samples ``dt_s`` apart, run one sample at a time (``step``) or on a whole signal
    (``filter``, from rest). The scored force is the 0-20 Hz band (EN 50317), so the MPC
    regulates that band and leaves the aliased contact-force content above it alone."""

    def __init__(self, cutoff_hz: float, dt_s: float):
        from scipy.signal import butter

        if not 0.0 < cutoff_hz < 0.5 / dt_s:
            raise ValueError(f"filter_hz must be in (0, {0.5 / dt_s:g}) Hz (below the Nyquist frequency of the "
                             f"{dt_s * 1000:g} ms control step), got {cutoff_hz!r}")
        b, a = butter(2, cutoff_hz, fs=1.0 / dt_s)
        self.b, self.a = [float(v) for v in b], [float(v) for v in a]
        self.reset()

    def reset(self) -> None:
        self._z1 = self._z2 = 0.0

    def step(self, x: float) -> float:
        b, a = self.b, self.a  # transposed direct form II
        y = b[0] * x + self._z1
        self._z1 = b[1] * x - a[1] * y + self._z2
        self._z2 = b[2] * x - a[2] * y
        return y

    def filter(self, x: np.ndarray) -> np.ndarray:
        from scipy.signal import lfilter

        return lfilter(self.b, self.a, np.asarray(x, float))


class MPCLaw:
    """The receding-horizon solution for an FIR model ``h`` and a disturbance forecast (see the
    module docstring), with the matrices that do not change from step to step computed once.

    ``solve(dhist, past, lo, hi)``: ``dhist`` the disturbance estimates, newest first (N, shape
    (max(1, ar order),)), ``past`` the last ``taps`` commands of this controller, newest first
    (N), ``lo``/``hi`` the bounds on the next ``horizon`` commands (N, shape (horizon,)).
    Returns the optimal ``U`` (N, shape (horizon,)). ``phi``: the AR coefficients of the
    disturbance (empty: it is held constant)."""

    def __init__(self, h, horizon: int, rho: float, rho_delta: float, phi=()):
        h = np.asarray(h, float)
        m, n = h.size, int(horizon)
        self.h, self.horizon = h, n
        g = np.zeros((n, n))  # y_hat[k+1+i] from the future commands U[0..i]
        for i in range(n):
            for j in range(min(i + 1, m)):
                g[i, i - j] = h[j]
        c_past = np.zeros((n, m))  # y_hat[k+1+i] from the past commands past[l] = a[k-1-l]
        for i in range(n):
            for l in range(m):
                if l + i + 1 < m:
                    c_past[i, l] = h[l + i + 1]
        self.forecast = ar_forecast_matrix(np.asarray(phi, float), n)  # d_hat[k+1+i] from dhist
        diff = np.eye(n) - np.eye(n, k=-1)  # first differences, U[-1] the last command
        hess = g.T @ g + rho * np.eye(n) + rho_delta * diff.T @ diff
        self._c_past, self._gt = c_past, g.T
        self._lin_last = rho_delta * diff.T[:, 0]  # minus the linear term's coefficient of past[0]
        self._r = np.linalg.cholesky(hess).T  # hess = R^T R: the cost is 1/2 ||R U - b||^2, R^T b = -gradient at 0
        hinv = np.linalg.inv(hess)
        self._k_d = -hinv @ self._gt @ self.forecast
        self._k_past = -hinv @ self._gt @ c_past
        self._k_past[:, 0] += hinv @ self._lin_last
        self.constrained_solves = 0

    def unconstrained(self, dhist: np.ndarray, past: np.ndarray) -> np.ndarray:
        return self._k_d @ dhist + self._k_past @ past

    def solve(self, dhist: np.ndarray, past: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        u = self.unconstrained(dhist, past)
        if np.all(u >= lo) and np.all(u <= hi):
            return u  # the unconstrained optimum is feasible: it is the solution
        from scipy.optimize import lsq_linear

        self.constrained_solves += 1
        grad0 = self._gt @ (self.forecast @ dhist + self._c_past @ past) - self._lin_last * past[0]
        b = -np.linalg.solve(self._r.T, grad0)
        return lsq_linear(self._r, b, bounds=(lo, hi), method="bvls").x


class MPCController(Controller):
    """MPC on the identified FIR model and disturbance forecast, alone (``mpc``) or over a base controller
    (``feedforward-adaptive+mpc``); see the module docstring for the model, the cost and the
    parameters."""

    name = "mpc"

    def __init__(self, horizon: int = 20, taps: int = 60, rho: float = 1.0, rho_delta: float = 10.0,
                 id_episodes: int = 3, id_amplitude_N: float = 20.0, id_hold_steps: int = 4,
                 filter_hz: float = 20.0, ar_order: int = 20, base=None, max_force_N: float = 100.0):
        self.horizon = _int("horizon", horizon, 1)
        self.taps = _int("taps", taps, 2)
        self.rho = _real("rho", rho, nonneg=True)
        self.rho_delta = _real("rho_delta", rho_delta, nonneg=True)
        if self.rho == 0.0 and self.rho_delta == 0.0:
            raise ValueError("rho and rho_delta: at least one must be > 0 (the cost needs a price on the command)")
        self.id_episodes = _int("id_episodes", id_episodes, 2)
        self.id_amplitude = _real("id_amplitude_N", id_amplitude_N, positive=True)
        self.id_hold = _int("id_hold_steps", id_hold_steps, 1)
        self.filter_hz = _real("filter_hz", filter_hz, nonneg=True)
        self.ar_order = _int("ar_order", ar_order, 0)
        self._filter = None
        self.max_force = _real("max_force_N", max_force_N, positive=True)
        if base is not None and not isinstance(base, LineFeedforwardController):
            raise ValueError(f"base must be a line feedforward (LineFeedforwardController or "
                             f"AdaptiveLineFeedforward), got {type(base).__name__}")
        self.base = base
        self.control_dt = 0.005  # s; set from the env at fit
        if base is not None:
            self.name = f"{base.name}+mpc"
        self.h, self.phi = None, np.zeros(0)
        self.identification: dict = {}
        self._law = None
        self.reset()

    def env_options(self) -> dict:
        return self.base.env_options() if self.base is not None else {}

    def reset(self) -> None:
        if self.base is not None:
            self.base.reset()
        self._past = np.zeros(self.taps)  # this controller's own commands, newest first (N)
        self._dhist = np.zeros(max(1, self.ar_order))  # disturbance estimates, newest first (N)
        if self._filter is not None:
            self._filter.reset()

    def fit_params(self) -> dict:
        return {"taps": self.taps, "id_episodes": self.id_episodes, "id_amplitude_N": self.id_amplitude,
                "id_hold_steps": self.id_hold, "filter_hz": self.filter_hz, "ar_order": self.ar_order,
                "max_force_N": self.max_force,
                "base": None if self.base is None else [f"{type(self.base).__module__}.{type(self.base).__qualname__}",
                                                        self.base.fit_params()]}

    def fit(self, env, seed: int = 0):
        """Fits the base (if any), then identifies the model (:func:`identify`) on the env's own
        draws ``env.reset(seed=seed + i)`` (the training lines on the line env), under the base's
        fitted table (not learning), cached as the ILC fits are (:mod:`cpvt_agents.fit_cache`)."""
        u = env.unwrapped
        self.max_force = float(u.actuator["max_force_N"])
        if self.id_amplitude > self.max_force:
            raise ValueError(f"id_amplitude_N must be at most the actuator's max_force_N ({self.max_force:g}), "
                             f"got {self.id_amplitude:g}")
        self.control_dt = float(u.control_dt)
        self._filter = LowPass(self.filter_hz, self.control_dt) if self.filter_hz > 0 else None
        if self.base is not None:
            self.base = self.base.fit(env, seed=seed)
        reference = None
        if self.base is not None:
            base = self.base
            reference = lambda obs: LineFeedforwardController.command_N(base, obs)  # noqa: E731
        scalars = ("vaf_pct", "response_rms_N", "forecast_skill_pct", "disturbance_rms_N")
        fitted = cached_fit("mpc-model", env, seed, self.fit_params(),
                            lambda: identify(env, seed, self.taps, self.id_episodes, self.id_amplitude, self.id_hold,
                                             self.max_force, self.filter_hz, self.ar_order, reference),
                            dict({"h": (self.taps,), "phi": (self.ar_order,)}, **{k: () for k in scalars}))
        self.set_model(fitted["h"], fitted["phi"])
        self.identification = {k: float(fitted[k]) for k in scalars}
        return self

    def set_model(self, h, phi=()) -> None:
        """Use the FIR model ``h`` (N/N, shape (taps,)) and the disturbance's AR coefficients ``phi``
        (shape (ar_order,)), and build the control law."""
        h, phi = np.asarray(h, float), np.asarray(phi, float).reshape(-1)
        if h.shape != (self.taps,) or phi.shape != (self.ar_order,) or not np.all(np.isfinite(h)) \
                or not np.all(np.isfinite(phi)):
            raise ValueError(f"h must be {self.taps} and phi {self.ar_order} finite numbers, got shapes "
                             f"{h.shape}, {phi.shape}")
        self.h, self.phi = h, phi
        self._law = MPCLaw(h, self.horizon, self.rho, self.rho_delta, phi)
        self.reset()

    def _base_ahead(self, obs) -> np.ndarray:
        """The base's commands now and over the horizon (N, shape (horizon,)); zeros without one.
        A base that learns on-line (``learn``) takes its step on ``obs`` first, as its own
        ``predict`` does."""
        if self.base is None:
            return np.zeros(self.horizon)
        if hasattr(self.base, "learn"):
            self.base.learn(obs)
        return self.base.commands_ahead_N(obs, self.horizon, self.control_dt)

    def predict(self, obs):
        if self._law is None:
            raise RuntimeError(f"{self.name}: fit(env) first (the model is identified on the env)")
        ahead = self._base_ahead(obs)  # within the actuator limit
        y = decode(obs, FORCE_ERROR)
        if self._filter is not None:
            y = self._filter.step(y)
        self._dhist[1:] = self._dhist[:-1]
        self._dhist[0] = y - self.h @ self._past  # what the error would be without this controller's commands
        u = self._law.solve(self._dhist, self._past, -self.max_force - ahead, self.max_force - ahead)
        total = min(self.max_force, max(-self.max_force, ahead[0] + float(u[0])))
        self._past[1:] = self._past[:-1]
        self._past[0] = total - ahead[0]  # this controller's share of the command
        return np.array([total / self.max_force], np.float32)
