"""cpvt_env/ActivePantographLine-v0: active control along generated lines."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import cpvt_env  # noqa: F401  (registers the ids)
from cpvt_env.analysis import contact_metrics
from cpvt_env.envs.line_env import ActivePantographLineEnv
from cpvt_env.line_sim import LineSimulation

FAST = dict(line="ideal", line_length_m=1200.0, episode_m=120.0, run_in_m=60.0, speed_kmh=(250.0, 300.0))


def test_gymnasium_env_checker():
    env = gym.make("cpvt_env/ActivePantographLine-v0", **FAST)
    check_env(env.unwrapped, skip_render_check=True)


def _episode(env, seed, actions=0.3):
    obs, info = env.reset(seed=seed)
    out = [obs]
    rewards = []
    while True:
        obs, r, te, tr, info = env.step(np.array([actions], np.float32))
        out.append(obs)
        rewards.append(r)
        if te or tr:
            return np.array(out), np.array(rewards), info


def test_same_seed_same_episode_and_reset_options():
    env = ActivePantographLineEnv(**FAST)
    o1, r1, i1 = _episode(env, 5)
    o2, r2, i2 = _episode(env, 5)
    assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and i1["metrics"] == i2["metrics"]
    o3, _, _ = _episode(env, 6)
    assert not np.array_equal(o1[:5], o3[:5])
    env.reset(seed=1, options={"line_seed": 3, "speed_kmh": 280.0})
    assert env.line_seed == 3 and env.speed_kmh == 280.0
    with pytest.raises(ValueError, match="unknown"):
        env.reset(options={"track_class": 3})
    with pytest.raises(ValueError, match="line_seed"):
        env.reset(options={"line_seed": -1})


def test_passive_episode_metrics_are_the_line_run_s():
    """With zero actions the episode's final metrics are those of a passive line run from the
    same start over the same stretch, to the last bit."""
    env = ActivePantographLineEnv(**FAST, actuator="ideal")
    _, _, info = _episode(env, 2, actions=0.0)
    met = info["metrics"]
    start = env.sim.x0
    ref = LineSimulation(env.line, env.pan_cfg, env.sim_cfg, env.speed_kmh, start_m=start)
    ref.advance(env.sim.steps_done)
    m = ref.steps_done
    F = ref.force(0)
    ana, _ = contact_metrics(ref.hist.t[:m], ref.hist.x[:m], F, ref.hist.y[:m, 0], np.zeros(0), np.zeros((m, 0)),
                             tuple(met["section_m"]), env.sim_cfg["filter"])
    for k in ("mean_N", "std_N", "max_N", "min_N", "loss_pct"):
        assert met[k] == ana["metrics"][k]
    assert abs(met["section_m"][1] - met["section_m"][0] - FAST["episode_m"]) < 1.0


def test_phase_comes_from_the_line_database():
    env = ActivePantographLineEnv(**FAST, position_error_m=0.0)
    obs, info = env.reset(seed=4)
    masts = env.line.masts_m
    x = info["x_m"]
    k = np.searchsorted(masts, x, side="right") - 1
    ph = 2 * math.pi * (x - masts[k]) / (masts[k + 1] - masts[k])
    assert obs[7] == pytest.approx(math.sin(ph), abs=1e-6) and obs[8] == pytest.approx(math.cos(ph), abs=1e-6)


def test_control_changes_the_force():
    env = ActivePantographLineEnv(**FAST, actuator="ideal")
    _, _, passive = _episode(env, 7, actions=0.0)
    _, _, pushed = _episode(env, 7, actions=0.2)
    assert pushed["metrics"]["mean_N"] > passive["metrics"]["mean_N"] + 10.0  # 20 N pushed up on the head


def test_trailing_pantograph_on_a_line():
    """Two pantographs 200 m apart, the trailing one controlled: with zero actions the
    episode's metrics are a passive two-pantograph line run's for the trailing pantograph over
    the same stretch, to the last bit; pushing acts on the trailing head (its mean force
    rises), the observation reads the trailing pantograph, and the leading one's force is
    untouched (to 1e-9 N) until the trailing head's waves could reach it."""
    kw = dict(FAST, line_length_m=1500.0, pantographs=2, spacing_m=200.0, controlled_pantograph="trailing",
              actuator="ideal")
    env = ActivePantographLineEnv(**kw)
    obs, info = env.reset(seed=2)
    assert info["x_m"] == pytest.approx(env.sim.measurements(1).x_m) and env.sim.n_p == 2
    _, _, info = _episode(env, 2, actions=0.0)
    met = info["metrics"]
    ref = LineSimulation(env.line, env.pan_cfg, env.sim_cfg, env.speed_kmh, pantographs=2, spacing_m=200.0,
                         start_m=env.sim.x0)
    ref.advance(env.sim.steps_done)
    m = ref.steps_done
    ana, _ = contact_metrics(ref.hist.t[:m], ref.hist.x[:m] - 200.0, ref.force(1), ref.hist.y[:m, ref.p1],
                             np.zeros(0), np.zeros((m, 0)), tuple(met["section_m"]), env.sim_cfg["filter"])
    for k in ("mean_N", "std_N", "max_N", "min_N", "loss_pct"):
        assert met[k] == ana["metrics"][k]
    trace = env.episode_trace()
    assert np.array_equal(trace["contact_force_N"], ref.force(1))
    assert met["section_m"][0] >= env.line.masts_m[0] + 2 * env.line.spans_m.max() + kw["run_in_m"]
    _, _, pushed = _episode(env, 2, actions=0.2)
    assert pushed["metrics"]["mean_N"] > met["mean_N"] + 10.0
    lead_passive = ref.force(0)
    k0 = env._start_step
    lead = env.sim.force(0)
    assert np.abs(lead[:k0 + 100] - lead_passive[:k0 + 100]).max() < 1e-9  # 0.1 s of control: waves 200 m away


def test_final_observation_is_the_stretch_end_s_with_or_without_final_metrics():
    """The last step's observation is read at the end of the controlled stretch, before the
    passive run-out that the final metrics need: the same with ``final_metrics`` off."""
    with_m, _, info = _episode(ActivePantographLineEnv(**FAST), 9)
    without, _, info0 = _episode(ActivePantographLineEnv(**FAST, final_metrics=False), 9)
    assert "metrics" in info and "metrics" not in info0
    assert np.array_equal(with_m, without)


def test_several_pantograph_options_checked():
    for kw, match in [({"pantographs": 0}, "pantographs"), ({"pantographs": 2, "spacing_m": -1.0}, "spacing_m"),
                      ({"controlled_pantograph": "middle"}, "controlled_pantograph")]:
        with pytest.raises(ValueError, match=match):
            ActivePantographLineEnv(**dict(FAST, **kw))
    with pytest.raises(ValueError, match="too short"):
        ActivePantographLineEnv(**dict(FAST, pantographs=2, spacing_m=900.0)).reset(seed=0)


@pytest.mark.parametrize("kw, match", [
    ({"line": "nope"}, "unknown line config"),
    ({"line_seeds": (5, 2)}, "line_seeds"),
    ({"line_seeds": (0, 1_500_000)}, "line_seeds"),
    ({"line_length_m": 100.0}, "line_length_m"),
    ({"speed_kmh": -3.0}, "speed_kmh"),
    ({"actuator": "strong"}, "actuator"),
    ({"control_hz": 333.0}, "control_hz"),
    ({"episode_m": 0.0}, "episode_m"),
    ({"run_in_m": -1.0}, "run_in_m"),
    ({"target_force_N": float("nan")}, "target_force_N"),
    ({"target_force_N": "passive_mean"}, "target_force_N must be a number .* or 'quasi_static'"),
    ({"target_force_N": None}, "target_force_N must be a number .* or 'quasi_static'"),
    ({"target_force_N": -5.0}, "target_force_N must be a number .* or 'quasi_static'"),
    ({"target_force_N": np.array([120.0, 130.0])}, "target_force_N must be a number .* or 'quasi_static'"),
    ({"position_error_m": -0.5}, "position_error_m"),
    ({"displacement_reference": "end"}, "displacement_reference must be one of start, run_in"),
    ({"displacement_reference": None}, "displacement_reference must be one of start, run_in"),
])
def test_bad_options_one_line(kw, match):
    args = dict(FAST)
    args.update(kw)
    with pytest.raises(ValueError, match=match) as e:
        ActivePantographLineEnv(**args)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("train", [{}, {"pantographs": 2, "spacing_m": 100.0, "controlled_pantograph": "trailing"}])
def test_quasi_static_target_is_the_passive_mean_by_the_force_balance(train):
    """Passive along a realistic line the frame stands tens of mm above the reference, so the mean
    force falls below the static uplift. The (default) quasi-static target F0 - k_roof y_frame of
    the controlled pantograph follows it: by the chain's force balance the mean error about it is
    only the end terms of the roof damper and the masses, -(c_roof dy_frame + sum m_i dv_i) / T,
    smaller than the error about 120 N."""
    env = ActivePantographLineEnv(line="realistic", line_length_m=2000.0, episode_m=900.0, speed_kmh=300.0,
                                  actuator="ideal", **train)
    env.reset(seed=3)
    stages = env.pan_cfg["stages"]
    masses = np.array([st["mass_kg"] for st in stages])
    i = env._ctrl  # the controlled pantograph: its body DOFs i p1 .. i p1 + p1 - 1, the frame last
    body = slice(i * env._p1, (i + 1) * env._p1)
    frame = (i + 1) * env._p1 - 1
    y0, v0 = env.sim.S.up[frame], env.sim.S.vp[body].copy()
    errs, forces, targets = [], [], []
    while True:
        obs, r, te, tr, info = env.step(np.zeros(1, np.float32))
        if te or tr:  # the state is now the run-out's end (after the last observation)
            break
        F = env.sim.measurements(i).contact_force_N
        assert info["target_force_N"] == pytest.approx(120.0 - 50.0 * env.sim.S.up[frame], abs=1e-9)
        assert obs[0] * 100.0 == pytest.approx(F - info["target_force_N"], abs=1e-4)  # no sensor noise
        assert info["reward_terms"]["force"] == pytest.approx(-((F - info["target_force_N"]) / 100.0) ** 2)
        errs.append(F - info["target_force_N"])
        forces.append(F)
        targets.append(info["target_force_N"])
        y1, v1 = env.sim.S.up[frame], env.sim.S.vp[body].copy()
    T = len(errs) * env.control_dt
    end_terms = -(stages[-1]["damping_Ns_per_m"] * (y1 - y0) + masses @ (v1 - v0)) / T
    assert np.mean(errs) == pytest.approx(end_terms, abs=0.05)
    assert abs(np.mean(errs)) < abs(np.mean(forces) - 120.0)
    assert np.ptp(targets) > 1.0  # N: it follows the frame
    assert np.mean(forces) == pytest.approx(info["metrics"]["mean_N"], abs=0.1)


def test_fixed_target_stays_available():
    env = ActivePantographLineEnv(**FAST, actuator="ideal", target_force_N=120.0)
    obs, info = env.reset(seed=0)
    obs, r, te, tr, info = env.step(np.zeros(1, np.float32))
    assert info["target_force_N"] == 120.0
    assert obs[0] * 100.0 == pytest.approx(env.sim.measurements(0).contact_force_N - 120.0, abs=1e-4)


def test_bad_actions_and_order():
    env = ActivePantographLineEnv(**FAST)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.0]))
    env.reset(seed=0)
    for bad in (np.array([np.nan]), np.array([0.1, 0.2])):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)


def test_preview_and_progress_from_the_line_database():
    """The preview element is the running wire's static elasticity ahead against its span's
    mean, read from line_elasticity; the progress element goes from 0 to 1 over the episode."""
    from cpvt_env.line import line_elasticity

    env = ActivePantographLineEnv(**FAST, preview_m=(0.0, 5.0), section_progress=True)
    obs, info = env.reset(seed=3)
    assert obs.shape == (12,) and env.observation_space.shape == (12,)
    assert env.layout.index("preview_0") == 9 and env.layout.index("section_progress") == 11
    x = info["x_m"]
    res = line_elasticity(env.line, env.sim_cfg["element_length_m"], step_m=1.0)
    k = max(i for i, (s, _, m) in enumerate([(None, None, -np.inf)] + list(env.line.overlaps)) if x >= m)
    prof = res["profiles"][k]
    px, pe = np.asarray(prof["x_m"]), np.asarray(prof["elasticity_mm_per_N"])
    masts = env.line.masts_m
    j = np.searchsorted(masts, x, side="right") - 1
    in_span = (px >= masts[j]) & (px < masts[j + 1])
    mean = pe[in_span].mean()
    assert obs[9] == pytest.approx((np.interp(x, px, pe) - mean) / mean, abs=1e-5)
    assert -0.5 < obs[10] < 0.5 and obs[11] == 0.0
    while True:
        obs, _, te, tr, _ = env.step(np.zeros(1, np.float32))
        if te or tr:
            break
    assert obs[11] == 1.0
    with pytest.raises(ValueError, match="preview_m"):
        ActivePantographLineEnv(**FAST, preview_m=(1.0, -2.0))
    with pytest.raises(ValueError, match="section_progress"):
        ActivePantographLineEnv(**FAST, section_progress="yes")


def test_span_length_from_the_line_database():
    env = ActivePantographLineEnv(**dict(FAST, line="realistic", line_length_m=2000.0), span_length=True)
    obs, info = env.reset(seed=2)
    assert obs.shape == (10,) and env.layout.index("span_length") == 9
    masts = env.line.masts_m
    seen = set()
    for _ in range(200):
        x = info["x_m"]
        k = np.searchsorted(masts, x, side="right") - 1
        assert env.layout.decode(obs, "span_length") == pytest.approx(masts[k + 1] - masts[k], rel=1e-6)
        seen.add(round(float(masts[k + 1] - masts[k]), 3))
        obs, _, te, tr, info = env.step(np.zeros(1, np.float32))
        if te or tr:
            break
    assert len(seen) >= 2  # the element follows the spans as they change


def test_odometry_error_grows_between_balises_and_resets_there():
    """Measured = true + e_j + s_j (x - b_j) after balise b_j, with e_j, s_j drawn per balise:
    linear in x between balises (slope s_j), a jump at each balise; exact when both are 0."""
    env = ActivePantographLineEnv(**FAST, odometry_error_pct=1.0, position_error_m=0.1, balise_spacing_m=50.0)
    obs, info = env.reset(seed=1)
    b0 = env._balise_x0
    # the observation's phase is the measured position's, not the true one
    xm = env.measured_position(info["x_m"])
    masts = env.line.masts_m
    k = np.searchsorted(masts, xm, side="right") - 1
    ph = 2 * math.pi * (xm - masts[k]) / (masts[k + 1] - masts[k])
    assert obs[7] == pytest.approx(math.sin(ph), abs=1e-6) and abs(xm - info["x_m"]) > 1e-4
    xs = b0 + np.linspace(0.0, 149.0, 300)
    err = np.array([env.measured_position(x) - x for x in xs])
    for j in range(3):
        sel = (xs >= b0 + 50 * j) & (xs < b0 + 50 * (j + 1))
        slope, icpt = np.polyfit(xs[sel] - (b0 + 50 * j), err[sel], 1)
        assert np.allclose(err[sel], icpt + slope * (xs[sel] - (b0 + 50 * j)), atol=1e-9)
        assert 1e-5 < abs(slope) < 0.05 and abs(icpt) < 0.6
    jumps = np.abs(np.diff(err))
    assert np.sum(jumps > 5 * np.median(jumps)) == 2  # one jump at each of the two balises passed
    env.reset(seed=1)
    again = np.array([env.measured_position(x) - x for x in xs])
    assert np.array_equal(err, again)  # the same draws for the same episode seed; reading draws nothing
    # the odometry draws come from a generator of their own: the rest of the episode is unchanged
    plain = ActivePantographLineEnv(**dict(FAST, actuator="harsh"))
    noisy = ActivePantographLineEnv(**dict(FAST, actuator="harsh"), odometry_error_pct=1.0, position_error_m=0.1)
    o1, _ = plain.reset(seed=3)
    o2, _ = noisy.reset(seed=3)
    for _ in range(20):
        o1, *_ = plain.step(np.zeros(1, np.float32))
        o2, *_ = noisy.step(np.zeros(1, np.float32))
    assert np.array_equal(o1[:7], o2[:7])  # force (sensor noise), motion, speed: identical
    one = ActivePantographLineEnv(**FAST, position_error_m=0.2)  # no balise spacing: one offset per episode
    one.reset(seed=2)
    offs = {round(one.measured_position(x) - x, 12) for x in xs}
    assert len(offs) == 1 and next(iter(offs)) != 0.0
    exact = ActivePantographLineEnv(**FAST)
    exact.reset(seed=1)
    assert all(exact.measured_position(x) == x for x in xs)


@pytest.mark.parametrize("kw, match", [
    ({"odometry_error_pct": -1.0}, "odometry_error_pct"),
    ({"odometry_error_pct": 50.0}, "odometry_error_pct"),
    ({"balise_spacing_m": 0.0}, "balise_spacing_m"),
    ({"span_length": "yes"}, "span_length"),
    ({"line_seed": 3, "line_seeds": (0, 10)}, "line_seed and line_seeds"),
    ({"episode_km": 0.5, "episode_m": 1000.0}, "episode_km and episode_m"),
])
def test_bad_position_options_one_line(kw, match):
    with pytest.raises(ValueError, match=match) as e:
        ActivePantographLineEnv(**dict(FAST, **kw))
    assert "\n" not in str(e.value)


def test_actuator_ranges_draw_per_episode():
    env = ActivePantographLineEnv(**FAST, actuator_ranges={"lag_s": [0.005, 0.02], "delay_s": [0.0, 0.01]})
    draws = []
    for seed in (1, 2, 1):
        _, info = env.reset(seed=seed)
        a = info["actuator"]
        assert 0.005 <= a["lag_s"] <= 0.02 and 0.0 <= a["delay_s"] <= 0.01 and a["max_force_N"] == 100.0
        assert a["sensor_noise_N"] == 2.0  # not named: the preset's
        assert env.sim.actuators.nd[0] == round(a["delay_s"] / env.dt)
        draws.append((a["lag_s"], a["delay_s"]))
    assert draws[0] == draws[2] != draws[1]
    with pytest.raises(ValueError, match="actuator_ranges") as e:
        ActivePantographLineEnv(**FAST, actuator_ranges={"max_force_N": [10, 20]})
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match=r"actuator_ranges.lag_s"):
        ActivePantographLineEnv(**FAST, actuator_ranges={"lag_s": [0.02, 0.01]})


def test_catenary_env_id_takes_a_line_option():
    """cpvt_env/ActivePantograph-v0 with ``line`` is the line env (episode_km, line_seed: a
    training line); without it the catenary env as before; the CPVT id refuses ``line`` in one
    line; the native vector env batches line envs."""
    env = gym.make("cpvt_env/ActivePantograph-v0", line="ideal", line_length_m=1200.0, episode_km=0.12,
                   run_in_m=60.0, line_seed=3)
    u = env.unwrapped
    assert isinstance(u, ActivePantographLineEnv) and u.episode_m == 120.0 and u.line_seeds == (3, 3)
    _, info = env.reset(seed=0)
    assert info["line_seed"] == 3
    from cpvt_env.envs import ActivePantographEnv

    assert type(gym.make("cpvt_env/ActivePantograph-v0").unwrapped) is ActivePantographEnv
    for make, kw, match in [
            (gym.make, dict(line="realistic", line_seed=1_000_000), "line_seed must be a whole number in"),
            (gym.make, dict(line="realistic", episode_km=1, episode_m=200.0), "episode_km and episode_m"),
            (gym.make, dict(line={"name": "x"}), "line option"),
    ]:
        with pytest.raises(ValueError, match=match) as e:
            make("cpvt_env/ActivePantograph-v0", **kw)
        assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="CPVT env"):
        gym.make("cpvt_env/ActivePantographCPVT-v0", line="ideal")
    venv = gym.make_vec("cpvt_env/ActivePantograph-v0", 2, vectorization_mode="vector_entry_point", line="ideal",
                        line_length_m=1200.0)
    assert all(isinstance(e, ActivePantographLineEnv) for e in venv.unwrapped.envs)  # the line env's, batched


@pytest.mark.parametrize("env_id, kw", [
    ("cpvt_env/ActivePantographLine-v0", FAST),
    ("cpvt_env/ActivePantograph-v0", {"speed_kmh": 300.0}),
])
def test_displacement_reference_run_in(env_id, kw):
    """``displacement_reference="run_in"`` moves the observed head and frame displacements by
    their mean over the run-in's second half (from the histories), and nothing else: the
    same episode, every other element and the physics unchanged. On the catenary env the
    start reference leaves the head about 1.2 units (59 mm) up at 300 km/h; the run-in
    reference brings its mean over the section within 0.1 units of zero (passive)."""
    runs = {}
    for ref in ("start", "run_in"):
        env = gym.make(env_id, displacement_reference=ref, **kw)
        obs, _ = env.reset(seed=5)
        sim, ctrl = env.unwrapped.sim, env.unwrapped._ctrl
        start = env.unwrapped._start_step
        expect = sim.displacement_means(ctrl, start // 2)
        out = [obs]
        while True:
            obs, _, te, tr, _ = env.step(np.zeros(1, np.float32))
            out.append(obs)
            if te or tr:
                break
        runs[ref] = (np.array(out), expect, env.unwrapped.layout.scales)
    (a, _, sc), (b, ref, _) = runs["start"], runs["run_in"]
    assert a.shape == b.shape
    others = [i for i in range(a.shape[1]) if i not in (1, 3)]
    assert np.array_equal(a[:, others], b[:, others])
    for i, r in ((1, ref[0]), (3, ref[1])):
        assert np.allclose(a[:, i] - b[:, i], np.float32(r / sc[i]), atol=1e-6)
        assert r != 0.0
    if env_id == "cpvt_env/ActivePantograph-v0":
        assert a[:, 1].mean() > 0.8 and abs(b[:, 1].mean()) < 0.1
    # the same seed, the same reference: the catenary env's later resets restore a cached run-in
    env = gym.make(env_id, displacement_reference="run_in", **kw)
    refs = []
    for _ in range(3):
        obs, _ = env.reset(seed=5)
        refs.append((env.unwrapped._disp_ref, obs.tobytes()))
    assert refs[0] == refs[1] == refs[2]
    assert refs[0][0] == ref


def test_displacement_means_refuses_unrun_steps():
    from cpvt_env.errors import InputError

    env = gym.make("cpvt_env/ActivePantographLine-v0", **FAST)
    env.reset(seed=0)
    sim = env.unwrapped.sim
    for bad in (-1, sim.steps_done, 1.5, True):
        with pytest.raises(InputError, match="start must be a step"):
            sim.displacement_means(0, bad)
    with pytest.raises(ValueError, match="needs a run-in of 2 physics steps"):
        gym.make("cpvt_env/ActivePantographLine-v0", **dict(FAST, run_in_m=0.01),
                 displacement_reference="run_in").reset(seed=0)


def test_wave_speed_ratio_element():
    """``wave_speed_ratio=True`` adds, before ``span_length``, the speed over the design
    contact wire's wave speed sqrt(T / m): 300 km/h on EN 50318 (20 kN, 1.35 kg/m) is
    83.3 / 121.7 = 0.685; on the Re330-like line (27 kN, 1.07 kg/m) 83.3 / 158.9 = 0.525.
    A line mix gives each episode its own line's value; the other elements are unchanged."""
    for env_id, kw, cats in (("cpvt_env/ActivePantograph-v0", {}, {None: (20000.0, 1.35)}),
                             ("cpvt_env/ActivePantographLine-v0",
                              dict(FAST, line=["realistic", "ideal"], line_length_m=2000.0),
                              {"re330_like": (27000.0, 1.07), "en50318": (20000.0, 1.35)})):
        kw = dict(kw, speed_kmh=300.0, span_length=True, section_progress=True)
        on = gym.make(env_id, wave_speed_ratio=True, **kw)
        off = gym.make(env_id, **kw)
        names = [e.name for e in on.unwrapped.layout.elements]
        assert names[-2:] == ["wave_speed_ratio", "span_length"]
        assert len(names) == len(off.unwrapped.layout) + 1
        seen = set()
        for seed in range(4):
            o1, _ = on.reset(seed=seed)
            o0, _ = off.reset(seed=seed)
            cat = getattr(on.unwrapped, "catenary_name", None)
            T, m = cats[cat]
            assert o1[-2] == pytest.approx(300.0 / 3.6 / math.sqrt(T / m), rel=1e-6)
            assert np.array_equal(np.delete(o1, -2), o0)
            seen.add(cat)
        assert seen == set(cats)
    with pytest.raises(ValueError, match="wave_speed_ratio"):
        ActivePantographLineEnv(**dict(FAST, wave_speed_ratio="yes"))
    with pytest.raises(ValueError, match="wave_speed_ratio"):
        gym.make("cpvt_env/ActivePantograph-v0", wave_speed_ratio=1)


def test_overlap_position_elements():
    """``overlap_position=True`` appends ``in_overlap`` and ``overlap_progress`` after
    ``span_length``. Reference: the line's sections, independently of the overlap list; a
    point is in an overlap when two sections hold it, and the overlap of sections k and k + 1
    runs from section k + 1's first mast to section k's last. In the episode the elements are
    those at the measured position, and every other element is the env's without the option."""
    kw = dict(FAST, line="realistic", line_length_m=2000.0, speed_kmh=300.0, span_length=True, episode_m=150.0,
              position_error_m=0.3)
    on = ActivePantographLineEnv(overlap_position=True, **kw)
    off = ActivePantographLineEnv(**kw)
    assert [e.name for e in on.layout.elements][-3:] == ["span_length", "in_overlap", "overlap_progress"]
    assert len(on.layout) == len(off.layout) + 2
    for seed in range(40):  # the first episode whose 150 m stretch enters an overlap
        o1, _ = on.reset(seed=seed)
        x0 = on.measured_position(on.sim.measurements(on._ctrl).x_m)
        if any(x0 - 100.0 < a < x0 + 100.0 for a, _, _ in on.line.overlaps):
            break
    o0, _ = off.reset(seed=seed)
    line = on.line
    grid = np.concatenate([np.linspace(line.masts_m[0] + 0.01, line.masts_m[-1] - 0.01, 4001),
                           [a for a, _, _ in line.overlaps]])
    inside = 0
    for x in grid:
        secs = line.section_at(float(x))
        got = on._overlap_place(float(x))
        k = min(secs)
        if len(secs) == 2 and x < line.sections[k].end_m:  # from the first mast, to before the last
            a, b = line.sections[k + 1].start_m, line.sections[k].end_m
            assert got == pytest.approx((1.0, (x - a) / (b - a)), abs=1e-12)
            inside += 1
        else:
            assert got == (0.0, 0.0)
    assert 0 < inside < len(grid)
    seen, done, t = [], False, 0
    while not done:
        assert np.array_equal(o1[:-2], o0)
        x = on.measured_position(on.sim.measurements(on._ctrl).x_m)
        assert tuple(o1[-2:]) == pytest.approx(on._overlap_place(x), abs=1e-6)
        seen.append(tuple(o1[-2:]))
        a = np.array([0.3 * math.sin(t / 5)], np.float32)
        o1, _, done, trunc, _ = on.step(a)
        o0, *_ = off.step(a)
        done, t = done or trunc, t + 1
    prog = [p for i, p in seen if i == 1.0]
    assert len(prog) > 10 and np.all(np.diff(prog) > 0)  # entered an overlap and moved through it
    with pytest.raises(ValueError, match="overlap_position"):
        ActivePantographLineEnv(**dict(FAST, overlap_position="yes"))


def test_overlap_position_on_the_catenary_env_is_zero():
    """The catenary env is one tension section: ``overlap_position=True`` appends two zeros and
    leaves every other element, ``wave_speed_ratio`` and ``span_length`` included, in place."""
    kw = dict(speed_kmh=300.0, span_length=True, wave_speed_ratio=True, section_progress=True)
    on = gym.make("cpvt_env/ActivePantograph-v0", overlap_position=True, **kw)
    off = gym.make("cpvt_env/ActivePantograph-v0", **kw)
    o1, _ = on.reset(seed=1)
    o0, _ = off.reset(seed=1)
    names = [e.name for e in on.unwrapped.layout.elements]
    assert names[-4:] == ["wave_speed_ratio", "span_length", "in_overlap", "overlap_progress"]
    for _ in range(5):
        assert np.array_equal(o1[:-2], o0) and not o1[-2:].any()
        assert o1[names.index("span_length")] * 60.0 == pytest.approx(on.unwrapped._span, rel=1e-6)
        o1, *_ = on.step(np.array([0.2], np.float32))
        o0, *_ = off.step(np.array([0.2], np.float32))
    with pytest.raises(ValueError, match="overlap_position"):
        gym.make("cpvt_env/ActivePantograph-v0", overlap_position=1)


def _preview_run(env_id, kw, seed):
    env = gym.make(env_id, **kw)
    out = [env.reset(seed=seed)[0]]
    while True:
        obs, _, te, tr, _ = env.step(np.zeros(1, np.float32))
        out.append(obs)
        if te or tr:
            return env, np.array(out)


def test_preview_scale_line_rms():
    """``preview_scale="line_rms"`` divides each preview element by the rms of the relative
    elasticity deviation along the line (the catenary env: along its span), and changes
    nothing else. The normalised preview seen over an episode has an rms near 1 on both
    catenaries, where the default's differs between them about threefold (the unstitched
    EN 50318 catenary against the stitched Re330-like one)."""
    rms = {}
    for env_id, kw in (("cpvt_env/ActivePantograph-v0", {"speed_kmh": 300.0}),
                       ("cpvt_env/ActivePantographLine-v0", dict(FAST, speed_kmh=300.0)),
                       ("cpvt_env/ActivePantographLine-v0", dict(FAST, speed_kmh=300.0, line="realistic",
                                                                 line_length_m=2000.0, episode_m=300.0))):
        kw = dict(kw, preview_m=[2.0, 4.0, 6.0], section_progress=True)
        _, a = _preview_run(env_id, kw, 3)
        env, b = _preview_run(env_id, dict(kw, preview_scale="line_rms"), 3)
        assert a.shape == b.shape
        others = [i for i in range(a.shape[1]) if i not in (9, 10, 11)]
        assert np.array_equal(a[:, others], b[:, others])
        r = (env.unwrapped._elasticity if env_id.endswith("Pantograph-v0") else env.unwrapped._preview)[-1]
        assert np.allclose(b[:, 9:12] * np.float32(r), a[:, 9:12], rtol=1e-5, atol=1e-6)
        assert 0.8 < np.sqrt(np.mean(b[:, 9:12] ** 2)) < 1.2  # unit rms along what the episode saw
        rms[(env_id, kw["line"] if "line" in kw else "catenary env")] = r
    # the EN 50318 catenary as a line and as the catenary env: the same wire, nearly the same rms
    ideal = rms[("cpvt_env/ActivePantographLine-v0", "ideal")]
    assert rms[("cpvt_env/ActivePantograph-v0", "catenary env")] == pytest.approx(ideal, rel=0.05)
    assert ideal > 2.5 * rms[("cpvt_env/ActivePantographLine-v0", "realistic")]
    with pytest.raises(ValueError, match="preview_scale must be one of span_mean, line_rms"):
        ActivePantographLineEnv(**dict(FAST, preview_m=[2.0], preview_scale="rms"))
    with pytest.raises(ValueError, match="preview_scale must be one of span_mean, line_rms"):
        gym.make("cpvt_env/ActivePantograph-v0", preview_m=[2.0], preview_scale=None)
    for make in (lambda **k: ActivePantographLineEnv(**dict(FAST, **k)),
                 lambda **k: gym.make("cpvt_env/ActivePantograph-v0", **k)):
        with pytest.raises(ValueError, match="give preview_m"):  # nothing to scale: not silently ignored
            make(preview_scale="line_rms")
