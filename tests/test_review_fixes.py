"""Regressions found in review: stale evaluation rows, test seeds reached through a run's
derived seeds, the residual command under another actuator limit, reused pids in locks."""

import json
import os

import gymnasium as gym
import numpy as np
import pytest

from cpvt_env.cli import main

SHORT = '{"first_span": 5, "last_span": 5}'


def test_evaluate_overwrite_recomputes_instead_of_reusing_partial_rows(tmp_path, capsys):
    out = tmp_path / "ev"
    argv = ["evaluate", "--controller", "pid", "--speeds", "300", "--env-kwargs", SHORT, "--out", str(out), "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)["rows"][0]["std_reduction_pct"]
    part = out / "evaluation.partial.json"
    d = json.loads(part.read_text())
    for v in d["rows"].values():
        v[0]["std_reduction_pct"] = 999.0
    part.write_text(json.dumps(d))
    assert main(argv + ["--overwrite"]) == 0
    assert json.loads(capsys.readouterr().out)["rows"][0]["std_reduction_pct"] == first


def test_training_seeds_near_the_test_range_are_refused(tmp_path, capsys):
    for seed in ("999999", "990500"):  # its envs, then its evaluation episodes (seed + 10000 ..)
        code = main(["train", "--config", "td3_activepantograph", "--seed", seed, "--timesteps", "10",
                     "--out", str(tmp_path / seed)])
        err = capsys.readouterr().err
        assert code == 2 and "reach the test seeds" in err and err.count("\n") == 1


def test_residual_command_saturates_at_a_smaller_actuator_limit():
    from cpvt_agents import make_controller

    ctrl = make_controller("pretrained")
    kw = dict(ctrl.env_options(), first_span=5, last_span=5, final_metrics=False)
    env = gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, actuator="harsh", **kw)
    ctrl.fit(env)
    obs, _ = env.reset(seed=3)
    ref = make_controller("pretrained")  # the same policy on the nominal 100 N limit
    ref.fit(gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, **kw))
    for _ in range(40):
        a, a100 = ctrl.predict(obs), ref.predict(obs)
        assert a[0] == pytest.approx(np.clip(a100[0] * 2.0, -1, 1), abs=1e-6)  # N preserved, clipped at 50 N
        obs, *_ = env.step(a)


def test_lock_of_a_reused_pid_is_taken_over(tmp_path):
    from cpvt_env.io import LOCK_NAME, prepare_out_dir

    out = tmp_path / "o"
    out.mkdir()
    (out / LOCK_NAME).write_text(json.dumps({"pid": os.getpid(), "start": -1, "command": "simulate"}))
    lock = prepare_out_dir(out, "simulate")  # our pid, but another start time: a lock from before a restart
    assert lock.held
    lock.release()


def test_csv_fields_with_commas_stay_one_field():
    import csv
    import io

    from cpvt_env.io import csv_text

    text = csv_text(["case", "value"], [["a, b", 1.5], [None, 2]])
    assert list(csv.reader(io.StringIO(text))) == [["case", "value"], ["a, b", "1.5"], ["None", "2"]]


def test_memory_limit_is_shared_between_local_workers(monkeypatch):
    from cpvt_env.sanity import memory_limit

    monkeypatch.delenv("CPVT_MEMORY_LIMIT_GB", raising=False)
    monkeypatch.delenv("CPVT_MEMORY_SHARE", raising=False)
    whole, _ = memory_limit()
    monkeypatch.setenv("CPVT_MEMORY_SHARE", "4")
    quarter, where = memory_limit()
    assert whole is not None and quarter == pytest.approx(whole / 4, rel=0.2) and "4 workers" in where
