"""A line mix on the line env (one line config drawn per episode) and the residual's schedule
set across catenaries (one schedule per catenary, chosen by the episode line's catenary)."""

import gymnasium as gym
import numpy as np
import pytest

import cpvt_env  # noqa: F401  (registers the ids)
from cpvt_agents.line_feedforward import LineFeedforwardController
from cpvt_agents.line_schedule import LineFeedforwardSchedule, LineScheduleSet, load_schedule
from cpvt_agents.residual import ResidualVecEnvWrapper, ResidualWrapper

LINE = "cpvt_env/ActivePantographLine-v0"
SHORT = dict(episode_m=30.0, line_length_m=2000.0, run_in_m=20.0, span_length=True, final_metrics=False,
             speed_kmh=300.0)
MIX = dict(SHORT, line=["realistic", "ideal"])
FF_N = {"re330_like": 20.0, "en50318": -30.0}  # N: each toy schedule's constant command


def _toy(env, catenary: str) -> LineFeedforwardSchedule:
    """A schedule commanding FF_N[catenary] in every span class of that catenary's lines."""
    classes = [60.0] if catenary == "en50318" else [45.0, 50.0, 55.0, 60.0, 65.0]
    c = LineFeedforwardController(iterations=0, classes_m=classes, class_halfwidth_m=2.5).fit(env)
    c.set_tables(np.full(c.tables.shape, FF_N[catenary]))
    return LineFeedforwardSchedule([300.0], [c])


@pytest.fixture(scope="module")
def toy_set():
    env = gym.make(LINE, **MIX)
    return LineScheduleSet({cat: _toy(env, cat) for cat in FF_N})


def _rollout(env, seed, n=10):
    obs, info = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        obs, *_ = env.step(np.zeros(1, np.float32))
        out.append(obs)
    return np.array(out), info


def test_a_list_of_one_config_is_the_plain_config():
    """A one-config list draws nothing more: its episodes are the plain option's, bit for bit."""
    a, ia = _rollout(gym.make(LINE, **dict(SHORT, line="ideal")), 7)
    b, ib = _rollout(gym.make(LINE, **dict(SHORT, line=["ideal"])), 7)
    assert np.array_equal(a, b) and ia["line_seed"] == ib["line_seed"] and "line_index" not in ib


def test_the_mix_draws_configs_per_episode_and_reset_picks_one():
    env = gym.make(LINE, **dict(MIX, line_seed=3, line_weights=[1, 3]))
    u = env.unwrapped
    assert np.allclose(u.line_weights, [0.25, 0.75])
    assert u.catenary_name == "re330_like"  # before a reset: the first config's
    seen = set()
    for s in range(6):
        _, info = env.reset(seed=s)
        assert info["line_index"] == u.line_index and u.line_cfg is u.line_cfgs[u.line_index]
        assert u.catenary_name == ("re330_like", "en50318")[u.line_index]
        seen.add(u.line_index)
    assert seen == {0, 1}
    # the draw is the episode seed's: the same seeds give the same configs
    again = gym.make(LINE, **dict(MIX, line_seed=3, line_weights=[1, 3]))
    assert [again.reset(seed=s)[1]["line_index"] for s in range(6)] == \
        [env.reset(seed=s)[1]["line_index"] for s in range(6)]
    for i in (0, 1):
        env.reset(seed=0, options={"line_index": i})
        assert u.line_index == i
        assert np.all(np.diff(u.line.masts_m) == 60.0) == (i == 1)  # the ideal line: 60 m spans
    with pytest.raises(ValueError, match=r"line_index must be a whole number in 0\.\.1"):
        env.reset(seed=0, options={"line_index": 2})


@pytest.mark.parametrize("kw, match", [
    (dict(line=[]), "list of 1 to 16"),
    (dict(line=["realistic", 5]), r"line option\[1\]: a line config name"),
    (dict(line=["realistic", "nope"]), "nope"),
    (dict(line=["realistic", "ideal"], line_weights=[1.0]), "line_weights must be a list of 2 positive numbers"),
    (dict(line=["realistic", "ideal"], line_weights=[1.0, 0.0]), "line_weights must be a list of 2 positive numbers"),
    (dict(line=["realistic", "ideal"], line_weights=[1.0, float("nan")]), "line_weights"),
    (dict(line=["realistic", "ideal"], line_weights="xy"), "line_weights must be a list of 2"),
    (dict(line=["realistic", "ideal"], line_weights=[True, 1]), "line_weights must be a list of 2"),
    (dict(line="realistic", line_weights=[1.0]), "only with a line option of two or more"),
    (dict(line=["realistic"], line_weights=[1.0]), "only with a line option of two or more"),
    (dict(line=["realistic", "ideal"], line_weights=[10**400, 1]), "line_weights must be a list of 2"),
    (dict(line="ideal", line_length_m=10**400), "line_length_m must be a number"),
])
def test_bad_line_mixes_are_refused_in_one_line(kw, match):
    with pytest.raises(ValueError, match=match) as e:
        gym.make(LINE, **kw)
    assert "\n" not in str(e.value)


def test_weights_take_numpy_numbers_and_huge_ones():
    a = gym.make(LINE, **dict(MIX, line_weights=np.array([3.0, 1.0]))).unwrapped.line_weights
    b = gym.make(LINE, **dict(MIX, line_weights=[np.int64(3), 1])).unwrapped.line_weights
    c = gym.make(LINE, **dict(MIX, line_weights=[1e308, 1e308])).unwrapped.line_weights
    assert np.allclose(a, [0.75, 0.25]) and np.allclose(b, a) and np.allclose(c, [0.5, 0.5])


def test_fixing_the_config_at_reset_keeps_the_seeds_other_draws():
    """reset(seed=s, options={"line_index": i}) is the episode seed s gives when it draws i: the
    mix's draw is made either way, so the start and speed are the seed's."""
    env = gym.make(LINE, **dict(MIX, line_seed=3, speed_kmh=(250.0, 300.0)))
    for s in (0, 1):
        a, info = _rollout(env, s, n=3)
        obs, again = env.unwrapped.reset(seed=s, options={"line_index": info["line_index"]})
        assert np.array_equal(a[0], obs) and again["speed_kmh"] == info["speed_kmh"]
        assert again["line_seed"] == info["line_seed"]


def test_the_catenary_is_named_by_its_config_not_by_how_the_line_names_it(tmp_path):
    """A line config whose catenary is given as a path is the same catenary as by name."""
    import yaml

    from cpvt_env.config import config_root

    data = yaml.safe_load((config_root() / "line" / "ideal.yaml").read_text())
    data["catenary"] = str(config_root() / "catenary" / "en50318.yaml")
    env = gym.make(LINE, **dict(SHORT, line=["ideal", data]))
    assert {env.unwrapped.catenary_name} == {"en50318"}
    env.unwrapped.reset(seed=0, options={"line_index": 1})
    assert env.unwrapped.catenary_name == "en50318"


def test_schedule_set_round_trip_and_refusals(toy_set, tmp_path):
    p = tmp_path / "set.npz"
    toy_set.save(p)
    again = load_schedule(p)
    assert isinstance(again, LineScheduleSet) and again.catenaries == toy_set.catenaries
    for cat in FF_N:
        a, b = again.member(cat).controllers[0], toy_set.member(cat).controllers[0]
        assert np.array_equal(a.tables, b.tables) and np.array_equal(a.class_centres_m, b.class_centres_m)
    with pytest.raises(ValueError, match="none for 're250_like'"):
        toy_set.member("re250_like")
    other = _toy(gym.make(LINE, **MIX), "en50318")
    other.controllers[0].lead_s += 0.01
    other.lead_s += 0.01
    with pytest.raises(ValueError, match="same lead"):
        LineScheduleSet({"re330_like": toy_set.member("re330_like"), "en50318": other})
    with pytest.raises(ValueError, match="line env"):
        ResidualWrapper(gym.make("cpvt_env/ActivePantograph-v0", span_length=True), toy_set)
    only_re = LineScheduleSet({"re330_like": toy_set.member("re330_like")})
    with pytest.raises(ValueError, match="also run on en50318"):
        ResidualWrapper(gym.make(LINE, **MIX), only_re)


def test_residual_wrapper_uses_the_episode_catenarys_schedule(toy_set):
    env = gym.make(LINE, **dict(MIX, line_seed=3))
    w = ResidualWrapper(env, toy_set, scale=0.3)
    for s in range(4):
        obs, _ = w.reset(seed=s)
        want = FF_N[env.unwrapped.catenary_name] / 100.0
        assert obs[-1] == pytest.approx(want)
        obs, *_ = w.step(np.zeros(1, np.float32))
        assert obs[-1] == pytest.approx(want)


def test_vector_residual_wrapper_follows_each_sub_envs_episodes(toy_set):
    """On the batched env each sub-env's feedforward is its own episode's catenary's, through the
    auto-reset (the finished episode's schedule for its terminal observation)."""
    from cpvt_env.envs.sb3_vec import BatchedVecEnv

    venv = BatchedVecEnv(2, env_class=cpvt_env.envs.line_env.ActivePantographLineEnv,
                         **dict(MIX, line_seed=3, episode_m=12.0, run_in_m=5.0))
    venv.seed(11)
    w = ResidualVecEnvWrapper(venv, toy_set, scale=0.3)
    obs = w.reset()
    cats = venv.get_attr("catenary_name")
    for i in range(2):
        assert obs[i, -1] == pytest.approx(FF_N[cats[i]] / 100.0)
    ends, switched = 0, 0
    for _ in range(4000):  # until an auto-reset changed a sub-env's catenary twice
        if ends >= 4 and switched >= 2:
            break
        w.step_async(np.zeros((2, 1), np.float32))
        obs, _, dones, infos = w.step_wait()
        now = venv.get_attr("catenary_name")
        for i in range(2):
            if dones[i]:
                ends += 1
                switched += cats[i] != now[i]
                assert infos[i]["terminal_observation"][-1] == pytest.approx(FF_N[cats[i]] / 100.0)
            assert obs[i, -1] == pytest.approx(FF_N[now[i]] / 100.0)
        cats = now
    assert ends >= 4 and switched >= 2


def test_sb3_controller_takes_the_member_of_its_env(toy_set, tmp_path):
    """On a line env the set's member for the env's catenary; a mixing env is refused; on the
    catenary env the member of its catenary is refitted there."""
    from cpvt_agents.sb3 import SB3Controller

    ctrl = SB3Controller.__new__(SB3Controller)
    ctrl.path, ctrl.schedule, ctrl.scale, ctrl.online_gain, ctrl.base = tmp_path / "m.zip", toy_set, 0.3, None, "schedule"
    ctrl.fit(gym.make(LINE, **dict(SHORT, line="ideal")))
    assert ctrl.schedule is toy_set.member("en50318")
    ctrl.fit(gym.make(LINE, **dict(SHORT, line="realistic")))
    assert ctrl.schedule is toy_set.member("re330_like")
    with pytest.raises(ValueError, match="lines of one catenary"):
        ctrl.fit(gym.make(LINE, **MIX))
    cat = gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, span_length=True)
    ctrl.fit(cat, seed=1000)
    c = ctrl.schedule.controllers[0]
    assert isinstance(ctrl.schedule, LineFeedforwardSchedule) and list(c.class_centres_m) == [60.0]
    assert ctrl.schedule.speeds.tolist() == [300.0]


def test_a_mix_config_fits_one_schedule_per_catenary():
    """cpvt train's schedule fit for a line mix: one grid per catenary, each on the mix's lines of
    that catenary with their weights."""
    from train.train import _fit_schedule_set

    calls = []

    def fit(kwargs, label):
        calls.append((label, kwargs["line"], kwargs.get("line_weights")))
        return _toy(gym.make(LINE, **dict(SHORT, line=kwargs["line"])), label)

    kw = dict(SHORT, line=["realistic", "ideal", "re330_nominal"], line_weights=[2, 1, 1])
    got = _fit_schedule_set(kw, fit)
    assert got.catenaries == ["re330_like", "en50318"]
    assert calls == [("re330_like", ["realistic", "re330_nominal"], [0.5, 0.25]), ("en50318", "ideal", None)]


def test_train_fits_and_saves_a_set_for_a_mix(tmp_path):
    """fit_schedule on a line-mix config writes a line_set file with one grid per catenary."""
    from train.train import fit_schedule

    cfg = {"env_id": LINE, "env_kwargs": dict(MIX, line_weights=[2, 1], speed_kmh=[250.0, 300.0]),
           "residual": {"speeds_kmh": [250.0, 300.0], "fit_seed": 1000, "fit_iterations": 1}}
    p = fit_schedule(cfg, tmp_path / "s.npz", progress=False)
    got = load_schedule(p)
    assert isinstance(got, LineScheduleSet) and got.catenaries == ["re330_like", "en50318"]
    assert got.member("en50318").speeds.tolist() == [250.0, 300.0]
    assert list(got.member("en50318").controllers[0].class_centres_m) == [60.0]
    assert len(got.member("re330_like").controllers[0].class_centres_m) == 5


def test_a_second_training_reads_its_schedule_fits_from_the_cache(tmp_path, monkeypatch):
    """fit_schedule with a cache: the second fit of the same config (another training seed, a
    sweep) reads every speed's tables, the same schedule bit for bit, and fits nothing."""
    from cpvt_agents.line_feedforward import LineFeedforwardController
    from train.train import fit_schedule

    cfg = {"env_id": LINE, "env_kwargs": dict(MIX, line_weights=[2, 1], speed_kmh=[250.0, 300.0]),
           "residual": {"speeds_kmh": [250.0, 300.0], "fit_seed": 1000, "fit_iterations": 1}}
    first = load_schedule(fit_schedule(cfg, tmp_path / "a.npz", progress=False, cache_dir=str(tmp_path / "c")))
    assert len(list((tmp_path / "c" / "fits").glob("line-feedforward-*.npz"))) == 4  # 2 catenaries x 2 speeds

    def refit(self, env, seed):
        raise AssertionError("refitted")

    monkeypatch.setattr(LineFeedforwardController, "_ilc", refit)
    again = load_schedule(fit_schedule(cfg, tmp_path / "b.npz", progress=False, cache_dir=str(tmp_path / "c")))
    for cat in ("re330_like", "en50318"):
        for a, b in zip(first.member(cat).controllers, again.member(cat).controllers):
            assert np.array_equal(a.tables, b.tables) and np.array_equal(a.seen, b.seen) and a.history == b.history


def test_a_benchmark_case_names_one_line(tmp_path):
    from cpvt_env.errors import ConfigError
    from train.benchmark import load_suite

    p = tmp_path / "s.yaml"
    p.write_text("name: s\ncases:\n  - name: c\n    env: cpvt_env/ActivePantographLine-v0\n    speeds_kmh: [300]\n"
                 "    episodes: 1\n    env_kwargs: {line: [realistic, ideal]}\n")
    with pytest.raises(ConfigError, match=r"cases\[0\]\.env_kwargs\.line: one line config per case"):
        load_suite(str(p))
    p.write_text(p.read_text().replace("{line: [realistic, ideal]}", "{line: realistic, line_weights: [1, 1]}"))
    with pytest.raises(ConfigError, match=r"cases\[0\]\.env_kwargs\.line_weights: not a case option"):
        load_suite(str(p))


@pytest.mark.parametrize("env_id", ["cpvt_env/ActivePantograph-v0", "cpvt_env/ActivePantographCPVT-v0"])
def test_catenary_envs_name_an_unknown_option_in_one_line(env_id):
    """An option the catenary or CPVT env does not take (a line env option without line=, a
    typo) is refused in one line that names it and lists the allowed ones."""
    for kw, hint in ((dict(line_weights=[1, 1]), "give line="), (dict(speed_kmhh=300.0), "allowed: actuator")):
        with pytest.raises(ValueError, match=f"unknown option {next(iter(kw))}.*{hint}") as e:
            gym.make(env_id, **kw)
        assert "\n" not in str(e.value)


def test_a_too_short_line_of_a_mix_names_its_config():
    env = gym.make(LINE, **dict(MIX, line_length_m=1000.0, run_in_m=200.0, episode_m=600.0))
    with pytest.raises(ValueError, match="line of config 'ideal' is too short"):
        env.reset(seed=0, options={"line_index": 1})
