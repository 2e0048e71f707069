"""MPC on an identified reduced model (agents/mpc.py): the law against a brute-force solution,
the identification against a known linear plant, the closed loop on that plant, and the
controllers on the line env."""

import gymnasium as gym
import numpy as np
import pytest
from scipy.optimize import lsq_linear

import cpvt_env  # noqa: F401  (registers the ids)
from cpvt_agents import make_controller
from cpvt_agents.evaluate_episode import run_episode
from cpvt_agents.line_feedforward import AdaptiveLineFeedforward, LineFeedforwardController
from cpvt_agents.mpc import MPCController, MPCLaw, ar_forecast_matrix, fit_ar, identify, telegraph
from cpvt_env import LINE_ENV_ID

H_TRUE = np.array([0.0, 0.02, 0.1, 0.2, 0.25, 0.2, 0.12, 0.06, 0.03, 0.01, 0.0, 0.0])  # N/N, a lagged response


def _predictions(h, forecast_d, past, future):
    """The predicted errors y[k+1..k+n] by explicit convolution over the whole command sequence
    (oldest first), independent of MPCLaw's matrices."""
    seq = np.concatenate([past[::-1], future])  # a[k-m] .. a[k-1], a[k] .. a[k+n-1]
    m = past.size
    out = []
    for i in range(future.size):
        t = m + i  # index of a[k+i] in seq; y[k+1+i] = d + sum_j h[j] a[k+i-j]
        out.append(forecast_d[i] + sum(h[j] * seq[t - j] for j in range(h.size) if t - j >= 0))
    return np.array(out)


def _brute_force(h, phi, dhist, past, n, rho, rho_delta, lo=None, hi=None):
    fd = ar_forecast_matrix(np.asarray(phi), n) @ dhist
    base = _predictions(h, fd, past, np.zeros(n))
    g = np.column_stack([_predictions(h, fd, past, np.eye(n)[i]) - base for i in range(n)])
    diff = np.eye(n) - np.eye(n, k=-1)
    a = np.vstack([g, np.sqrt(rho) * np.eye(n), np.sqrt(rho_delta) * diff])
    b = np.concatenate([-base, np.zeros(n), np.sqrt(rho_delta) * np.eye(n)[0] * past[0]])
    if lo is None:
        return np.linalg.lstsq(a, b, rcond=None)[0]
    return lsq_linear(a, b, bounds=(lo, hi), method="bvls", tol=1e-12).x


@pytest.mark.parametrize("phi", [(), (1.5, -0.7)])
def test_law_is_the_least_squares_optimum_with_and_without_bounds(phi):
    rng = np.random.default_rng(3)
    h = H_TRUE + 0.01 * rng.normal(size=H_TRUE.size)
    n, rho, rho_d = 8, 0.3, 0.5
    law = MPCLaw(h, n, rho, rho_d, phi)
    dhist, past = rng.normal(0, 20, max(1, len(phi))), rng.normal(0, 10, h.size)
    free = law.solve(dhist, past, np.full(n, -1e9), np.full(n, 1e9))
    assert law.constrained_solves == 0
    np.testing.assert_allclose(free, _brute_force(h, phi, dhist, past, n, rho, rho_d), rtol=1e-9, atol=1e-9)
    lim = 0.5 * np.max(np.abs(free))  # a box that binds
    lo, hi = np.full(n, -lim), np.full(n, lim)
    boxed = law.solve(dhist, past, lo, hi)
    assert law.constrained_solves == 1 and np.all(boxed >= lo - 1e-12) and np.all(boxed <= hi + 1e-12)
    np.testing.assert_allclose(boxed, _brute_force(h, phi, dhist, past, n, rho, rho_d, lo, hi), atol=1e-7)


def test_ar_forecast_iterates_the_model():
    phi = np.array([1.2, -0.5, 0.1])
    hist = np.array([3.0, -1.0, 2.0])  # d[k], d[k-1], d[k-2]
    d = list(hist[::-1])
    for _ in range(6):
        d.append(phi @ np.array(d[-1:-4:-1]))
    np.testing.assert_allclose(ar_forecast_matrix(phi, 6) @ hist, d[3:], rtol=1e-12)
    np.testing.assert_array_equal(ar_forecast_matrix(np.zeros(0), 4), np.ones((4, 1)))  # held constant


class LinearPlantEnv(gym.Env):
    """A linear stand-in for the line env: the force error (observation element 0, / 100 N)
    is y[k+1] = d[k+1] + sum_j h[j] a[k-j], with d an AR(2) resonance (``f_hz`` at 200 Hz
    sampling) drawn from the reset seed, plus ``offset_N``; ``n`` steps per episode."""

    control_dt = 0.005

    def __init__(self, h=H_TRUE, n=3000, f_hz=8.0, offset_N=0.0):
        self.h, self.n, self.offset = np.asarray(h), n, offset_N
        r, w = 0.97, 2 * np.pi * f_hz * self.control_dt
        self.phi = np.array([2 * r * np.cos(w), -r * r])
        self.actuator = {"max_force_N": 100.0}
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (9,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        rng = np.random.default_rng(seed)
        w = rng.normal(0.0, 1.0, self.n + 2)
        self.d = np.zeros(self.n + 2)
        for k in range(2, self.n + 2):
            self.d[k] = self.phi @ self.d[k - 2:k][::-1] + w[k]
        self.a, self.k = np.zeros(self.n), 0
        return self._obs(0.0), {}

    def _obs(self, y):
        o = np.zeros(9)
        o[0] = y / 100.0
        return o

    def step(self, action):
        self.a[self.k] = float(action[0]) * 100.0
        k = self.k
        y = self.d[k + 2] + self.offset + sum(self.h[j] * self.a[k - j] for j in range(self.h.size) if k - j >= 0)
        self.k += 1
        return self._obs(y), 0.0, False, self.k >= self.n, {}


def test_identification_recovers_a_known_linear_plant():
    env = LinearPlantEnv()
    r = identify(env, 7, H_TRUE.size, 3, 20.0, 4, 100.0, ar_order=2)
    # the paired runs cancel the disturbance exactly: the FIR is the plant's, to rounding
    np.testing.assert_allclose(r["h"], H_TRUE, atol=1e-6)
    assert r["vaf_pct"] > 99.999
    # the AR model of the (reference) error: the resonance's coefficients, from 2 x 3000 samples
    np.testing.assert_allclose(r["phi"], env.phi, atol=0.03)
    assert 0.0 < r["forecast_skill_pct"] < 100.0


def test_closed_loop_on_the_linear_plant_cuts_sigma_and_holding_d_removes_an_offset():
    env = LinearPlantEnv(offset_N=15.0)  # the settings pinned here, not the line defaults (searched on lines)
    ctrl = MPCController(horizon=15, taps=H_TRUE.size, rho=0.01, rho_delta=1.0, ar_order=4, filter_hz=0.0).fit(env, seed=0)

    def errors(c):
        if c is not None:
            c.reset()
        obs, _ = env.reset(seed=99)
        ys = []
        for _ in range(env.n):
            obs, *_ = env.step(c.predict(obs) if c is not None else np.zeros(1, np.float32))
            ys.append(obs[0] * 100.0)
        return np.array(ys[500:])

    passive, active = errors(None), errors(ctrl)
    assert active.std() < 0.75 * passive.std(), (active.std(), passive.std())
    # the disturbance held constant (ar_order 0): offset-free, the 15 N offset is removed
    held = MPCController(horizon=15, taps=H_TRUE.size, rho=0.01, rho_delta=1.0, ar_order=0, filter_hz=0.0).fit(env, seed=0)
    assert abs(errors(held).mean()) < 0.5 < abs(passive.mean())


def test_telegraph_levels_and_holds():
    u = telegraph(np.random.default_rng(0), 5000, 20.0, 4)
    assert set(np.unique(u)) == {-20.0, 20.0} and abs(np.mean(u)) < 1.0
    runs = np.diff(np.flatnonzero(np.diff(u) != 0))
    # holds of 1..4 steps with a fair sign: a run of one level lasts 2.5 / (1/2) = 5 steps on average
    assert 4.0 < runs.mean() < 6.0
    assert np.array_equal(u, telegraph(np.random.default_rng(0), 5000, 20.0, 4))  # from the generator alone


SHORT = dict(episode_m=200.0, line_length_m=2000.0, run_in_m=100.0, speed_kmh=300.0)


def test_mpc_on_the_line_env_is_deterministic_and_within_the_limit():
    env = gym.make(LINE_ENV_ID, final_metrics=True, **SHORT)
    ctrl = MPCController(horizon=10, taps=30, ar_order=8, id_episodes=2).fit(env, seed=0)
    assert set(ctrl.identification) == {"vaf_pct", "response_rms_N", "forecast_skill_pct", "disturbance_rms_N"}
    assert 0.0 < ctrl.identification["vaf_pct"] <= 100.0
    a = run_episode(env, ctrl, 5)
    b = run_episode(env, ctrl, 5)
    assert np.array_equal(a["command_N"], b["command_N"]) and a["metrics"] == b["metrics"]
    assert a["metrics"]["min_N"] > 0.0 and np.isfinite(a["metrics"]["std_N"])
    again = MPCController(horizon=10, taps=30, ar_order=8, id_episodes=2).fit(env, seed=0)
    assert np.array_equal(again.h, ctrl.h) and np.array_equal(again.phi, ctrl.phi)  # identification: deterministic
    env.close()


def test_mpc_over_the_adaptive_base_and_its_names():
    env = gym.make(LINE_ENV_ID, span_length=True, final_metrics=True, **SHORT)
    ctrl = MPCController(horizon=10, taps=30, ar_order=8, id_episodes=2,
                         base=AdaptiveLineFeedforward(iterations=2)).fit(env, seed=0)
    assert ctrl.name == "feedforward-adaptive+mpc" and ctrl.env_options() == {"span_length": True}
    ep = run_episode(env, ctrl, 5)
    assert np.all(np.abs(ep["command_N"]) <= env.unwrapped.actuator["max_force_N"]) and ep["metrics"]["min_N"] > 0
    assert ctrl.base.online_updates > 0  # the base keeps learning under the MPC
    named = make_controller("feedforward-adaptive+mpc", env_id=LINE_ENV_ID)
    assert isinstance(named, MPCController) and isinstance(named.base, AdaptiveLineFeedforward)
    assert isinstance(make_controller("mpc"), MPCController) and make_controller("mpc").base is None
    with pytest.raises(ValueError, match="line env only"):
        make_controller("feedforward-adaptive+mpc", env_id="cpvt_env/ActivePantograph-v0")
    env.close()


def test_commands_ahead_follow_the_table():
    env = gym.make(LINE_ENV_ID, span_length=True, **SHORT)
    ff = LineFeedforwardController(iterations=0).fit(env, seed=0)
    ramp = np.tile(np.linspace(-150.0, 150.0, ff.bins), (len(ff.classes_m), 1))
    ff.set_tables(ramp)
    obs, _ = env.reset(seed=3)
    ahead = ff.commands_ahead_N(obs, 6, 0.005)
    assert ahead[0] == pytest.approx(np.clip(ff.command_N(obs), -100.0, 100.0), abs=1e-9)
    assert np.all(np.abs(ahead) <= 100.0)
    # the next step's observation (same span, the speed held): its command is the table there
    nxt, *_ = env.step(np.zeros(1, np.float32))
    assert nxt[ff.span_index] == obs[ff.span_index]  # seed 3 starts mid-span
    assert ahead[1] == pytest.approx(np.clip(ff.command_N(nxt), -100.0, 100.0), abs=1.0)
    env.close()


@pytest.mark.parametrize("kw, name", [
    (dict(horizon=0), "horizon"), (dict(taps=1.5), "taps"), (dict(rho=-1.0), "rho"), (dict(rho="x"), "rho"),
    (dict(rho=0.0, rho_delta=0.0), "rho and rho_delta"), (dict(id_episodes=1), "id_episodes"),
    (dict(id_amplitude_N=0.0), "id_amplitude_N"), (dict(filter_hz=float("nan")), "filter_hz"),
    (dict(ar_order=True), "ar_order"), (dict(ar_order=-1), "ar_order"), (dict(id_hold_steps=0), "id_hold_steps"),
    (dict(rho_delta=-0.5), "rho_delta"), (dict(taps=1), "taps"), (dict(horizon=True), "horizon"),
])
def test_bad_settings_are_refused_in_one_line(kw, name):
    with pytest.raises(ValueError, match=name) as exc:
        MPCController(**kw)
    assert "\n" not in str(exc.value)


def test_bad_base_and_bad_filter_are_refused():
    from cpvt_agents import PassiveController

    with pytest.raises(ValueError, match="base must"):
        MPCController(base=PassiveController())
    with pytest.raises(ValueError, match="too short for taps"):
        MPCController(taps=40, ar_order=20, id_episodes=2, filter_hz=0.0).fit(LinearPlantEnv(n=50), seed=0)
    with pytest.raises(ValueError, match="filter_hz must be in"):
        MPCController(filter_hz=150.0, taps=4, id_episodes=2).fit(LinearPlantEnv(n=50), seed=0)
    with pytest.raises(RuntimeError, match="fit"):
        MPCController().predict(np.zeros(9))
