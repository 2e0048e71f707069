"""The native vector env (vector entry point, batched physics) and its SB3 adapter."""

import numpy as np
import pytest
import gymnasium as gym
from gymnasium.vector import AutoresetMode

import cpvt_env  # noqa: F401
from cpvt_env.envs.sb3_vec import BatchedVecEnv

SHORT = dict(first_span=5, last_span=5)  # one 60 m controlled span: 144 control steps at 300 km/h


def _single_episode(env_id, seed, actions, **kw):
    env = gym.make(env_id, **kw)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for k, a in enumerate(actions):
        obs, r, te, tr, info = env.step(a)
        out.append(obs)
        if te or tr:
            return np.array(out), info, k + 1
    raise AssertionError("episode did not end")


@pytest.mark.parametrize("env_id, kw", [
    ("cpvt_env/ActivePantograph-v0", dict(speed_kmh=(260.0, 320.0), actuator="harsh")),
    ("cpvt_env/ActivePantographCPVT-v0", dict(speed_kmh=300.0, track_class=(2, 5))),
])
def test_sub_env_equals_single_env_over_an_episode(env_id, kw):
    """Sub-env i of a vector env (random speeds and tracks drawn per sub-env) gives, bit for bit,
    the episode of a single env seeded with seed + i: observations, final observation and
    final metrics; the next observation is the autoreset's."""
    n = 3
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **SHORT, **kw)
    assert isinstance(venv.unwrapped, cpvt_env.envs.ActivePantographVectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    rng = np.random.default_rng(4)
    acts = rng.uniform(-1.2, 1.2, (200, n, 1)).astype(np.float32)
    obs, info = venv.reset(seed=20)
    assert len(set(info["speed_kmh"])) == n or "CPVT" in env_id  # speeds drawn per sub-env
    seq, finals, end = [obs], {}, {}
    for k in range(200):
        obs, rew, term, trunc, info = venv.step(acts[k])
        seq.append(obs)
        for i in np.nonzero(term | trunc)[0]:
            if i not in finals:
                finals[i] = (info["final_obs"][i], {kk: v[i] for kk, v in info["final_info"]["metrics"].items()
                                                    if not kk.startswith("_")})
                end[i] = k + 1
        if len(finals) == n:
            break
    assert len(finals) == n
    seq = np.array(seq)
    for i in range(n):
        ref, ref_info, steps = _single_episode(env_id, 20 + i, acts[:, i], **SHORT, **kw)
        assert steps == end[i]
        assert np.array_equal(seq[:steps, i], ref[:steps])
        assert np.array_equal(finals[i][0], ref[steps])
        assert finals[i][1] == ref_info["metrics"]
        assert not np.array_equal(seq[steps, i], ref[steps])  # the autoreset started a new episode


def test_vector_env_reset_seeds_and_options():
    venv = gym.make_vec("cpvt_env/ActivePantograph-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        speed_kmh=(250.0, 320.0), **SHORT)
    _, a = venv.reset(seed=5)
    _, b = venv.reset(seed=[5, 6])
    assert np.array_equal(a["speed_kmh"], b["speed_kmh"])
    _, c = venv.reset(seed=5, options={"speed_kmh": 280.0})
    assert np.all(c["speed_kmh"] == 280.0)
    with pytest.raises(ValueError, match="reset options: unknown"):
        venv.reset(options={"sped_kmh": 280.0})
    with pytest.raises(ValueError, match="a list of 2 whole numbers"):
        venv.reset(seed=[1, 2, 3])


def test_sb3_adapter_matches_dummy_vec_env_and_learns():
    """BatchedVecEnv steps like SB3's DummyVecEnv over the same envs and seeds (terminal
    observations and truncation flags included), and an SB3 algorithm learns through it."""
    from stable_baselines3 import TD3
    from stable_baselines3.common.env_util import make_vec_env

    kw = dict(speed_kmh=(260.0, 320.0), **SHORT)
    batched = BatchedVecEnv(2, **kw)
    dummy = make_vec_env("cpvt_env/ActivePantograph-v0", n_envs=2, env_kwargs=kw)
    batched.seed(3)
    dummy.seed(3)
    ob, od = batched.reset(), dummy.reset()
    assert np.array_equal(ob, od)
    rng = np.random.default_rng(0)
    dones_seen = 0
    for _ in range(360):
        a = rng.uniform(-1, 1, (2, 1)).astype(np.float32)
        ob, rb, db, ib = batched.step(a)
        od, rd, dd, id_ = dummy.step(a)
        assert np.array_equal(ob, od) and np.array_equal(rb, rd) and np.array_equal(db, dd)
        for i in np.nonzero(db)[0]:
            dones_seen += 1
            assert np.array_equal(ib[i]["terminal_observation"], id_[i]["terminal_observation"])
            assert ib[i]["TimeLimit.truncated"] == id_[i]["TimeLimit.truncated"]
            assert ib[i]["metrics"] == id_[i]["metrics"]
    assert dones_seen >= 2
    model = TD3("MlpPolicy", batched, learning_starts=50, train_freq=8, gradient_steps=2, seed=0, device="cpu",
                policy_kwargs={"net_arch": [16, 16]})
    model.learn(200)
    assert model.num_timesteps >= 200 and model.replay_buffer.size() > 0


def test_vector_env_matches_gymnasiums_sync_vector_env():
    """Gymnasium has no vector-env checker; its own SyncVectorEnv in SAME_STEP mode over the same
    envs is the reference: observations, rewards, flags and the vector-form infos agree."""
    from gymnasium.utils.env_checker import data_equivalence

    kw = dict(speed_kmh=(260.0, 320.0), **SHORT)
    native = gym.make_vec("cpvt_env/ActivePantograph-v0", num_envs=2, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec("cpvt_env/ActivePantograph-v0", num_envs=2, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP}, **kw)
    a, b = native.reset(seed=8), sync.reset(seed=8)
    assert data_equivalence(a, b, exact=True)
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(330):
        act = rng.uniform(-1, 1, (2, 1)).astype(np.float32)
        a, b = native.step(act), sync.step(act)
        assert data_equivalence(a[:4], b[:4], exact=True)
        ia, ib = a[4], b[4]
        assert set(ia) == set(ib)
        if "final_info" in ia:
            ends += int(ia["_final_info"].sum())
            assert data_equivalence(ia["final_info"]["metrics"], ib["final_info"]["metrics"], exact=True)
            assert data_equivalence(ia["final_obs"], ib["final_obs"], exact=True)
        assert data_equivalence(ia.get("speed_kmh"), ib.get("speed_kmh"), exact=True)
    assert ends >= 2


def test_ragged_end_of_episode_histories_and_pickling():
    """Episode-end histories of different lengths (sub-envs at different speeds ending on one
    step) go into object arrays; the vector env pickles and steps on identically."""
    import pickle

    venv = gym.make_vec("cpvt_env/ActivePantograph-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        speed_kmh=300.0, **SHORT).unwrapped
    infos = {}
    for i, n in enumerate((720, 675)):
        infos = venv._add_info(infos, {"final_info": {"actuator_force_N_history": np.zeros(n), "speed_kmh": 300.0}}, i)
    h = infos["final_info"]["actuator_force_N_history"]
    assert h.dtype == object and [len(x) for x in h] == [720, 675] and infos["final_info"]["_speed_kmh"].all()
    venv.reset(seed=1)
    rng = np.random.default_rng(2)
    for _ in range(20):
        venv.step(rng.uniform(-1, 1, (2, 1)).astype(np.float32))
    copy = pickle.loads(pickle.dumps(venv))
    for _ in range(30):
        a = rng.uniform(-1, 1, (2, 1)).astype(np.float32)
        o1, r1 = venv.step(a)[:2]
        o2, r2 = copy.step(a)[:2]
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2)


def test_sb3_adapter_seed_and_set_options():
    venv = BatchedVecEnv(2, speed_kmh=(250.0, 320.0), **SHORT)
    venv.seed(7)
    venv.set_options({"speed_kmh": 280.0})
    venv.reset()
    assert [i["speed_kmh"] for i in venv.reset_infos] == [280.0, 280.0]
    venv.reset()  # options and seeds are used once, as SB3 does
    assert all(i["speed_kmh"] != 280.0 for i in venv.reset_infos)
