"""Line runs batched: LineSimulations in one Batch, and the native vector env of the line env."""

import gymnasium as gym
import numpy as np
import pytest

import cpvt_env  # noqa: F401  (registers the ids)
from cpvt_env.envs.line_env import ActivePantographLineEnv
from cpvt_env.envs.vector import ActivePantographVectorEnv
from cpvt_env.errors import InputError
from cpvt_env.line import generate_line, load_line
from cpvt_env.line_sim import LineSimulation
from cpvt_env.simulation import ActuatorSpec, Batch, Simulation, get_system, resolve_configs

FAST = dict(line="ideal", line_length_m=1200.0, episode_m=120.0, run_in_m=60.0, speed_kmh=(250.0, 300.0))
SHORT = dict(FAST, episode_m=50.0, run_in_m=30.0)  # episodes of about 140 control steps


@pytest.fixture(scope="module")
def configs():
    _, pan, sim = resolve_configs("en50318", "en50318", "default")
    return pan, sim


def _line_runs(configs):
    pan, sim = configs
    line_a = generate_line(load_line("ideal"), seed=0, length_m=1200.0)
    line_b = generate_line(load_line("ideal"), seed=1, length_m=1200.0)
    spec = [ActuatorSpec(dof=0, delay_steps=2, lag_s=0.01)]
    return (LineSimulation(line_a, pan, sim, 300.0, start_m=300.0, actuators=spec),
            LineSimulation(line_b, pan, sim, 260.0, start_m=340.0, actuators=spec))


def test_batched_line_runs_equal_runs_alone_through_stack_changes(configs):
    """Two line runs (other lines, speeds and starts) advanced in one Batch, by uneven step
    counts and with commands in between, equal the same runs advanced alone, bit for bit,
    while both change their stack of sections (an overlap each)."""
    alone, batched = _line_runs(configs), _line_runs(configs)
    batch = Batch(list(batched))
    counts = [(700, 450), (1, 900), (2500, 2500), (0, 3000), (1200, 7)]
    for j, n in enumerate(counts):
        for r in (*alone, *batched):
            r.set_command(25.0 * (-1) ** j)
        for r, k in zip(alone, n):
            r.advance(k)
        batch.advance(np.array(n))
        assert not batch.errors
    for a, b in zip(alone, batched):
        assert len(b.stack_log) > 1  # the batch followed a stack change of each run
        assert [s[:2] for s in a.stack_log] == [s[:2] for s in b.stack_log]
        assert a.steps_done == b.steps_done
        assert np.array_equal(a.hist.lam[:a.steps_done], b.hist.lam[:b.steps_done])
        assert np.array_equal(a.actuators.hist[:a.steps_done], b.actuators.hist[:b.steps_done])
        assert np.array_equal(a.S.u, b.S.u)


def test_a_batch_refuses_line_and_catenary_runs_together(configs):
    line_run = _line_runs(configs)[0]
    system = get_system(*resolve_configs())
    with pytest.raises(InputError, match="one kind"):
        Batch([line_run, Simulation(system, 300.0)])


def _rollout_single(env, seed, actions):
    """Per-step observation, reward and end of a single env driven by ``actions``, with the
    autoreset a vector env does (reset without a seed after an episode's end)."""
    obs, _ = env.reset(seed=seed)
    rows = [obs]
    rewards, finals = [], []
    for a in actions:
        o, r, te, tr, info = env.step(a)
        rewards.append(r)
        if te or tr:
            finals.append((o, info.get("metrics")))
            o, _ = env.reset()
        rows.append(o)
    return np.array(rows), np.array(rewards), finals


def test_line_vector_env_equals_single_envs_bit_for_bit():
    """Sub-env ``i`` of the native vector env of the line env gives, step by step, the
    observations, rewards, final observations and final metrics of a single env seeded
    ``seed + i``, through an episode end and its same-step autoreset."""
    n, steps = 2, 300
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1.0, 1.0, (steps, n, 1)).astype(np.float32)
    venv = gym.make_vec("cpvt_env/ActivePantographLine-v0", num_envs=n, vectorization_mode="vector_entry_point",
                        span_length=True, actuator_ranges={"lag_s": [0.005, 0.02]}, **SHORT)
    assert isinstance(venv.unwrapped, ActivePantographVectorEnv)
    obs, infos = venv.reset(seed=20)
    rows, rewards, finals = [obs], [], [[] for _ in range(n)]
    for t in range(steps):
        o, r, te, tr, info = venv.step(actions[t])
        rewards.append(r)
        for i in np.nonzero(te | tr)[0]:
            finals[i].append((info["final_obs"][i], {k: v[i] for k, v in info["final_info"]["metrics"].items()
                                                    if not k.startswith("_")}))
        rows.append(o)
    rows, rewards = np.array(rows), np.array(rewards)
    for i in range(n):
        env = ActivePantographLineEnv(span_length=True, actuator_ranges={"lag_s": [0.005, 0.02]}, **SHORT)
        r_obs, r_rew, r_fin = _rollout_single(env, 20 + i, actions[:, i])
        assert len(r_fin) >= 1 and len(r_fin) == len(finals[i])  # an episode ended (and was reset)
        assert np.array_equal(rows[:, i], r_obs)
        assert np.array_equal(rewards[:, i], r_rew)
        for (fo, fm), (ro, rm) in zip(finals[i], r_fin):
            assert np.array_equal(fo, ro)
            assert set(fm) == set(rm) and all(np.array_equal(np.asarray(fm[k]), np.asarray(rm[k])) for k in rm)
    venv.close()


def test_line_vector_entry_points_and_sb3_adapter():
    from cpvt_env.envs.sb3_vec import BatchedVecEnv

    venv = gym.make_vec("cpvt_env/ActivePantograph-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        line="ideal", line_length_m=1200.0, episode_m=60.0, run_in_m=30.0)
    assert all(isinstance(e, ActivePantographLineEnv) for e in venv.unwrapped.envs)
    venv.close()
    with pytest.raises(ValueError, match="track_class is not one of them"):
        gym.make_vec("cpvt_env/ActivePantograph-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     line="ideal", track_class=3)
    with pytest.raises(ValueError, match="unexpected keyword|not one of them"):
        gym.make_vec("cpvt_env/ActivePantographLine-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     bogus=1)
    venv = gym.make_vec("cpvt_env/ActivePantographLine-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        **SHORT)
    for seed, options, match in [(1.5, None, "seed must be"), (np.array([1, 2, 3]), None, "seed must be"),
                                 (0, ["a", "b"], "options must be"), (0, [{}], "options must be")]:
        with pytest.raises(ValueError, match=match):
            venv.reset(seed=seed, options=options)
    obs, _ = venv.reset(seed=np.array([5, 6]))  # numpy integers are whole numbers
    assert obs.shape[0] == 2
    venv.close()
    sb3 = BatchedVecEnv(2, env_class=ActivePantographLineEnv, **dict(SHORT, episode_m=30.0))
    sb3.seed(4)
    obs = sb3.reset()
    assert obs.shape == (2, len(sb3.venv.envs[0].layout))
    ended = False
    for _ in range(150):
        obs, rew, dones, infos = sb3.step(np.zeros((2, 1), np.float32))
        if dones.any():
            i = int(np.nonzero(dones)[0][0])
            assert infos[i]["TimeLimit.truncated"] and "metrics" in infos[i]
            assert infos[i]["terminal_observation"].shape == obs[i].shape
            ended = True
            break
    assert ended
    sb3.close()
