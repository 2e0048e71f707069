"""The fit cache (agents/fit_cache.py): a fit read back is the fit done, bit for bit; every
option, setting and config content that could change a fit changes the key."""

import gymnasium as gym
import numpy as np
import pytest
import yaml

import cpvt_env  # noqa: F401  (registers the ids)
from cpvt_agents.feedforward import FeedforwardController
from cpvt_agents.fit_cache import fit_cache, fit_key
from cpvt_agents.line_feedforward import AdaptiveLineFeedforward, LineFeedforwardController
from cpvt_env.config import config_root

LINE = "cpvt_env/ActivePantographLine-v0"
SHORT = dict(episode_m=150.0, line_length_m=2000.0, run_in_m=50.0, speed_kmh=300.0, span_length=True)
CAT_SHORT = dict(first_span=5, last_span=5, speed_kmh=300.0)


def _state(ff):
    return ff.tables.copy(), ff.seen.copy(), list(ff.history)


def _refuse_to_fit(self, env, seed):
    raise AssertionError("refitted: the cache entry was not read")


def test_a_cached_line_fit_is_the_fit_bit_for_bit(tmp_path, monkeypatch):
    env = gym.make(LINE, **SHORT)
    plain = _state(LineFeedforwardController(iterations=2).fit(env, seed=1000))
    with fit_cache(tmp_path):
        stored = _state(LineFeedforwardController(iterations=2).fit(env, seed=1000))
    entries = list(tmp_path.glob("line-feedforward-*.npz"))
    assert len(entries) == 1
    mtime = entries[0].stat().st_mtime_ns
    monkeypatch.setattr(LineFeedforwardController, "_ilc", _refuse_to_fit)
    with fit_cache(tmp_path):
        read = LineFeedforwardController(iterations=2).fit(env, seed=1000)
        # the adaptive baseline fits the same tables (its on-line steps start after the fit): it shares the entry
        adaptive = AdaptiveLineFeedforward(iterations=2).fit(env, seed=1000)
    assert entries[0].stat().st_mtime_ns == mtime
    for a, b, c, d in zip(plain, stored, _state(read), _state(adaptive)):
        assert np.array_equal(a, b) and np.array_equal(a, c) and np.array_equal(a, d)
    assert np.array_equal(adaptive._fitted_tables, plain[0])  # what its episodes restart from
    monkeypatch.undo()
    # the sharing rests on the adaptive fit being the plain one: checked without the cache
    assert all(np.array_equal(a, b) for a, b in zip(plain, _state(AdaptiveLineFeedforward(iterations=2).fit(env, 1000))))
    # outside a fit_cache block nothing is read or written
    LineFeedforwardController(iterations=1).fit(env, seed=1000)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    env.close()


def test_a_damaged_entry_is_refitted(tmp_path):
    env = gym.make(LINE, **SHORT)
    with fit_cache(tmp_path):
        first = _state(LineFeedforwardController(iterations=1).fit(env, seed=1000))
    (entry,) = tmp_path.glob("*.npz")
    entry.write_bytes(entry.read_bytes()[:100])
    with fit_cache(tmp_path):
        again = _state(LineFeedforwardController(iterations=1).fit(env, seed=1000))
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    np.load(entry, allow_pickle=False).close()  # rewritten whole
    env.close()


def _fit_keys(monkeypatch, tmp_path):
    """``fit(env)`` -> the key the fit took, with the ILC stubbed (no simulation): the key of
    what ``fit`` really sets from the env (classes, lead, limit), not of a copy of its logic."""
    import cpvt_agents.fit_cache as fc

    keys = []
    original = fc.fit_key

    def record(*a, **k):
        keys.append(original(*a, **k))
        return keys[-1]

    def stub(self, env, seed):
        return {"tables": np.zeros(self.tables.shape), "seen": np.zeros(self.seen.shape, bool),
                "history": np.zeros(self.iterations)}

    monkeypatch.setattr(fc, "fit_key", record)
    monkeypatch.setattr(LineFeedforwardController, "_ilc", stub)

    def key(ctrl_kwargs=None, seed=1000, env_id=LINE, wrap=None, make_kwargs=None, **env_kwargs):
        env = gym.make(env_id, **dict(SHORT, **env_kwargs), **(make_kwargs or {}))
        if wrap is not None:
            env = wrap(env)
        with fit_cache(tmp_path):
            LineFeedforwardController(**(ctrl_kwargs or {})).fit(env, seed=seed)
        env.close()
        return keys[-1]

    return key


def test_the_key_sees_every_option_setting_and_config_content(monkeypatch, tmp_path):
    key = _fit_keys(monkeypatch, tmp_path)
    cfg = yaml.safe_load((config_root() / "line" / "realistic.yaml").read_text())
    base = key()
    assert base == key() and base is not None
    assert key(line=cfg) != base  # a dict, not the name: another keyword (a miss, not a wrong table)
    assert key(line=cfg) == key(line=yaml.safe_load((config_root() / "line" / "realistic.yaml").read_text()))
    changed = dict(cfg, tolerances=dict(cfg["tolerances"], span_length_m=[-1.0, 1.0]))
    keys = [
        key(seed=1001),
        key({"gain": 0.4}),
        key({"kp": 0.1}),
        key({"fill_unseen": True}),
        key({"classes_m": [50.0, 60.0]}),
        key(actuator="harsh"),
        key(target_force_N=120.0),
        key(speed_kmh=275.0),
        key(position_error_m=0.5),
        key(line="re330_nominal"),
        key(line=changed),
        key(make_kwargs={"max_episode_steps": 5}),  # shorter episodes: another fit
        key(final_metrics=False),  # cannot change a fit: a miss, never another fit's table
    ]
    assert len({base, *keys}) == len(keys) + 1
    # a wrapper added after gym.make, or an option that is not plain data: not keyed, not cached
    assert key(wrap=gym.wrappers.ClipAction) is None

    class Override(LineFeedforwardController):  # an ILC method of its own: its own entry
        def _smooth(self, a, w):
            return super()._smooth(a, w)

    env = gym.make(LINE, **SHORT)
    with fit_cache(tmp_path):
        Override().fit(env, seed=1000)
    assert keys[-1] not in (base, None)
    env.close()


def test_a_cache_that_cannot_be_written_costs_a_warning_not_the_fit(tmp_path):
    blocked = tmp_path / "file"
    blocked.write_text("not a directory")
    env = gym.make(LINE, **SHORT)
    with fit_cache(blocked / "fits"), pytest.warns(RuntimeWarning, match="fit cache: could not store"):
        ff = LineFeedforwardController(iterations=1).fit(env, seed=1000)
    assert len(ff.history) == 1
    env.close()


def test_an_env_not_made_by_gym_make_is_not_cached(tmp_path):
    from cpvt_env.envs.line_env import ActivePantographLineEnv

    env = ActivePantographLineEnv(**SHORT)
    with fit_cache(tmp_path):
        LineFeedforwardController(iterations=1).fit(env, seed=1000)
    assert not list(tmp_path.iterdir())


def test_the_catenary_feedforward_is_cached_too(tmp_path, monkeypatch):
    env = gym.make("cpvt_env/ActivePantograph-v0", **CAT_SHORT)
    plain = FeedforwardController(iterations=2).fit(env, seed=1000)
    with fit_cache(tmp_path):
        FeedforwardController(iterations=2).fit(env, seed=1000)
    monkeypatch.setattr(FeedforwardController, "_ilc", _refuse_to_fit)
    with fit_cache(tmp_path):
        read = FeedforwardController(iterations=2).fit(env, seed=1000)
        with pytest.raises(AssertionError, match="refitted"):  # another actuator limit: another key
            FeedforwardController(iterations=2).fit(gym.make("cpvt_env/ActivePantograph-v0", max_force_N=50.0,
                                                             **CAT_SHORT), seed=1000)
    assert np.array_equal(plain.table, read.table) and plain.history == read.history
    env.close()


def test_a_refit_needs_an_env_of_one_speed():
    """A refit labels its table with the env's speed from its options (a fit read from the
    cache runs no episode to read it from): a speed range is refused before any fit."""
    from cpvt_agents.line_schedule import LineFeedforwardSchedule

    base = LineFeedforwardController(classes_m=[60.0], iterations=0)
    env = gym.make("cpvt_env/ActivePantograph-v0", **dict(CAT_SHORT, speed_kmh=(250.0, 300.0)))
    with pytest.raises(ValueError, match="fits one speed") as exc:
        LineFeedforwardSchedule([300.0], [base]).refit(env, seed=1000, iterations=1)
    assert "\n" not in str(exc.value)
    env.close()
