"""ILC feedforward along generated lines: tables per span-length class (agents/line_feedforward.py)."""

import gymnasium as gym
import numpy as np
import pytest

import cpvt_env  # noqa: F401  (registers the ids)
from cpvt_agents import PassiveController
from cpvt_agents.evaluate_episode import run_episode
from cpvt_agents.line_feedforward import AdaptiveLineFeedforward, LineFeedforwardController

# short episodes: a fit of 4 x 300 m and a test episode take a few seconds each
SHORT = dict(episode_m=300.0, line_length_m=2000.0, run_in_m=100.0, speed_kmh=300.0)
TEST_LINE = 1_000_000  # the test range 1_000_000..1_999_999, never drawn by the env


@pytest.fixture(scope="module")
def fitted():
    env = gym.make("cpvt_env/ActivePantographLine-v0", span_length=True, **SHORT)
    ff = LineFeedforwardController(iterations=4).fit(env, seed=0)
    yield env, ff
    env.close()


def test_fit_reduces_sigma_on_an_unseen_test_line(fitted):
    env, ff = fitted
    assert ff.env_options() == {"span_length": True} and ff.name == "feedforward-line"
    assert len(ff.history) == 4 and ff.history[-1] < ff.history[0]
    assert np.array_equal(ff.classes_m, [45.0, 50.0, 55.0, 60.0, 65.0])  # the realistic mix
    assert np.all(np.abs(ff.tables) <= env.unwrapped.actuator["max_force_N"])
    assert np.all(ff.tables[~ff.seen] == 0.0) and ff.seen[-1].mean() > 0.9  # 65 m: most spans
    opts = {"line_seed": TEST_LINE, "speed_kmh": 300.0}
    passive = run_episode(env, PassiveController(), TEST_LINE, opts)["metrics"]
    active = run_episode(env, ff, TEST_LINE, opts)["metrics"]
    assert active["std_N"] < 0.9 * passive["std_N"], (active["std_N"], passive["std_N"])
    assert active["min_N"] > 0.0


def test_env_without_span_length_is_refused():
    env = gym.make("cpvt_env/ActivePantographLine-v0", **SHORT)
    with pytest.raises(ValueError, match="span_length") as exc:
        LineFeedforwardController(iterations=1).fit(env)
    assert "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="span_length"):
        AdaptiveLineFeedforward(iterations=1).fit(env)


def _actions(env, ctrl, seed, opts):
    ctrl.reset()
    obs, _ = env.reset(seed=seed, options=opts)
    out = []
    while True:
        a = ctrl.predict(obs)
        out.append(a[0])
        obs, _, term, trunc, _ = env.step(a)
        if term or trunc:
            return np.array(out, np.float32)


def test_adaptive_restores_fitted_tables_and_is_deterministic(fitted, tmp_path):
    env, ff = fitted
    path = tmp_path / "ff.npz"
    ff.save(path)
    loaded = LineFeedforwardController.load(path)
    assert np.array_equal(loaded.tables, ff.tables) and np.array_equal(loaded.class_centres_m, ff.class_centres_m)
    assert loaded.lead_s == ff.lead_s and loaded.span_index == ff.span_index
    assert AdaptiveLineFeedforward.load(path).online_gain == 0.0  # the stored gain (a plain controller's)
    ad = AdaptiveLineFeedforward.load(path, online_gain=0.1)
    ad.save(tmp_path / "ad.npz")
    assert AdaptiveLineFeedforward.load(tmp_path / "ad.npz").online_gain == 0.1
    assert ad.name == "feedforward-adaptive" and np.array_equal(ad.tables, ff.tables)
    opts = {"line_seed": TEST_LINE + 1, "speed_kmh": 300.0}
    a1 = _actions(env, ad, 7, opts)
    assert ad.online_updates >= 3  # a 300 m episode crosses four or five masts
    assert not np.array_equal(ad.tables, ff.tables)  # it learned on-line
    ad.reset()
    assert np.array_equal(ad.tables, ff.tables) and np.array_equal(ad.seen, ff.seen)
    a2 = _actions(env, ad, 7, opts)
    assert a1.shape == a2.shape and np.array_equal(a1, a2)
    # with no on-line gain it is the fitted controller, action for action
    assert np.array_equal(_actions(env, AdaptiveLineFeedforward.load(path, online_gain=0.0), 7, opts),
                          _actions(env, loaded, 7, opts))


def _obs(span_m, phase=0.25, speed_kmh=300.0, force_error_N=10.0):
    o = np.zeros(10, np.float32)  # the nine fixed elements, then span_length (scale 60 m)
    o[0], o[6] = force_error_N / 100.0, speed_kmh / 400.0
    o[7], o[8] = np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)
    o[9] = span_m / 60.0
    return o


def test_span_class_lookup():
    ctrl = LineFeedforwardController(classes_m=(45.0, 50.0, 55.0, 60.0, 65.0))
    assert ctrl.class_halfwidth_m == 2.5  # half the class spacing
    # nearest class within the half-width; outside every class: -1
    assert [ctrl.span_class(s) for s in (45.0, 47.4, 47.6, 63.0, 67.5)] == [0, 0, 1, 4, 4]
    assert [ctrl.span_class(s) for s in (42.4, 67.6, 30.0, 80.0)] == [-1, -1, -1, -1]
    tables = np.zeros((5, ctrl.bins))
    tables[4] = 30.0
    tables[0] = -20.0
    ctrl.set_tables(tables)
    assert ctrl.predict(_obs(64.0))[0] == pytest.approx(0.3)
    assert ctrl.predict(_obs(44.0))[0] == pytest.approx(-0.2)
    assert ctrl.predict(_obs(80.0))[0] == 0.0  # no class: no feedforward
    assert ctrl.predict(_obs(60.0))[0] == 0.0  # a class never learned commands nothing
    fb = LineFeedforwardController(classes_m=(65.0,), kp=0.5)
    assert fb.class_halfwidth_m == pytest.approx(6.5)  # one class: 10 % of its length
    assert fb.command_N(_obs(80.0, force_error_N=10.0)) == pytest.approx(-5.0)  # the feedback alone


def test_classes_from_the_line_config_allow_for_the_tolerance(fitted):
    _, ff = fitted
    # realistic.yaml: realised span = design + U(-2, +1) m, so the centres lie 0.5 m below the design
    assert np.allclose(ff.class_centres_m, [44.5, 49.5, 54.5, 59.5, 64.5])
    assert [ff.span_class(s) for s in (43.0, 46.0, 48.0, 51.0, 63.0, 66.0)] == [0, 0, 1, 1, 4, 4]
    assert ff.span_class(41.9) == -1 and ff.span_class(67.1) == -1


def test_on_the_catenary_env_unseen_bins_are_interpolated():
    """The catenary env starts every episode at the same place, so a fit measures the same bins
    each pass (60 % of them at 300 km/h). With fill_unseen the command there interpolates the
    measured ones: the line table fitted on that env then comes near the span-periodic
    feedforward fitted on the same draws, which the zeros between measured bins keep it far from."""
    from cpvt_agents.base import PassiveController
    from cpvt_agents.evaluate_episode import run_episode
    from cpvt_agents.feedforward import FeedforwardController

    env = gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, span_length=True)
    cut = {}
    passive = run_episode(env, PassiveController(), 1_000_000)["metrics"]["std_N"]
    for name, ctrl in (("periodic", FeedforwardController()),
                       ("comb", LineFeedforwardController(classes_m=[60.0])),
                       ("filled", LineFeedforwardController(classes_m=[60.0], fill_unseen=True))):
        ctrl.fit(env, seed=1000)
        cut[name] = 1.0 - run_episode(env, ctrl, 1_000_000)["metrics"]["std_N"] / passive
        if name != "periodic":
            seen = ctrl.seen[0]
            assert 0.4 < seen.mean() < 0.8  # the fixed start: the same bins every pass
            row = np.array(ctrl._rows[0][:-1])
            assert np.all(row[seen] == ctrl.tables[0][seen])
            assert np.all(row[~seen] == 0.0) != ctrl.fill_unseen
    assert cut["filled"] > cut["periodic"] - 0.05 and cut["comb"] < cut["periodic"] - 0.15


def test_a_refit_plays_with_the_lead_it_was_fitted_with():
    """A line schedule refitted on a catenary env with another actuator commands with that
    actuator's lead (delay + lag + half a control step), the one its ILC fitted the table
    with, not the lead of the actuator the schedule came from."""
    from cpvt_agents.line_schedule import LineFeedforwardSchedule

    env = gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, span_length=True, actuator="harsh")
    u = env.unwrapped
    base = LineFeedforwardController(classes_m=[60.0], lead_s=0.0175)
    base.span_index = u.layout.index("span_length")
    refit = LineFeedforwardSchedule([300.0], [base]).refit(env, seed=1000, iterations=1)
    want = u.actuator["delay_s"] + u.actuator["lag_s"] + 0.5 * u.control_dt
    assert want > 0.03 and refit.lead_s == pytest.approx(want) and refit.controllers[0].lead_s == refit.lead_s
