"""The single engine: batched runs equal runs alone, several pantographs on one catenary
(against the independent reference integrator), index checks at the kernel boundary,
the compiled actuator law, and the kernel as plain Python (NUMBA_DISABLE_JIT=1)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cpvt_env
from cpvt_env.cli import main
from cpvt_env.cpvt import CPVTSimulation, VehicleTrackSystem
from cpvt_env.config import load_config
from cpvt_env.simulation import ActuatorSpec, Batch, Simulation, get_system, resolve_configs

from conftest import modified
from reference_stepper import reference_run_all

ROOT = Path(__file__).resolve().parents[1]


def _hist_equal(a: dict, b: dict) -> bool:
    return all(np.array_equal(a[k], b[k]) for k in a)


def test_batch_runs_equal_runs_alone_bitwise():
    """Four CP runs at different speeds, with actuators driven by different commands, in one
    batched (parallel) call give the histories of the same runs advanced one by one."""
    system = get_system(*resolve_configs())
    speeds = (250.0, 280.0, 300.0, 320.0)
    spec = [ActuatorSpec(dof=0, delay_steps=5, lag_s=0.01)]
    with pytest.warns(UserWarning):
        alone = [Simulation(system, v, actuators=spec) for v in speeds]
        batched = [Simulation(system, v, actuators=spec) for v in speeds]
    batch = Batch(batched)
    for k in range(40):
        for i, (a, b) in enumerate(zip(alone, batched)):
            cmd = 60.0 * np.sin(0.2 * k + i)
            a.set_command(cmd)
            b.set_command(cmd)
            a.advance(7)
        batch.advance(7)
    assert not batch.errors
    for a, b in zip(alone, batched):
        assert a.steps_done == b.steps_done == 280
        assert _hist_equal(a.raw_histories(), b.raw_histories())
        assert np.array_equal(a.actuator_history(0), b.actuator_history(0))
        assert np.abs(a.actuator_history(0)).max() > 10.0  # the actuators really acted


def test_batch_cpvt_runs_with_window_shifts_equal_runs_alone():
    cat, pan, sim = resolve_configs()
    cp = get_system(cat, pan, sim)
    veh, trk = load_config("vehicle", "ave_s103"), load_config("track", "seed_table4")

    def run(seed):
        vt = VehicleTrackSystem(veh, trk, sim, 0.0, cp.cat.x[-1], 3, None, seed, panto_static_N=pan["static_uplift_N"])
        return CPVTSimulation(cp, vt, 300.0, 0.0)

    alone = [run(1), run(2)]
    batched = [run(1), run(2)]
    for a in alone:
        a.advance(900)  # several 20 m window shifts at 300 km/h
    batch = Batch(batched)
    batch.advance(900)
    for a, b in zip(alone, batched):
        assert _hist_equal(a.raw_histories(), b.raw_histories())
        assert _hist_equal(a.raw_histories(0), b.raw_histories(0))
    assert not _hist_equal(alone[0].raw_histories(0), alone[1].raw_histories(0))


def test_kernel_indices_are_checked_before_the_compiled_driver():
    system = get_system(*resolve_configs())
    for dof in (2, 100_000_000, -1):
        with pytest.raises(ValueError, match="body DOF"):
            Simulation(system, 250.0, actuators=[ActuatorSpec(dof=dof)])
    with pytest.raises(ValueError, match="actuator subsystem"):
        Simulation(system, 250.0, actuators=[ActuatorSpec(dof=0, subsystem=3)])
    with pytest.raises(cpvt_env.InputError, match="stage must be in 0..1"):
        system.stage_dof(0, 2)
    with pytest.raises(cpvt_env.InputError, match="pantograph must be in 0..0"):
        system.stage_dof(1, 0)


def test_actuator_law_delay_then_exact_lag():
    """The compiled actuator: command -> delay of nd physics steps -> f += a (u_delayed - f),
    a = 1 - exp(-dt / lag); compared with the same law written out here."""
    system = get_system(*resolve_configs())
    nd, lag = 7, 0.013
    sim = Simulation(system, 250.0, actuators=[ActuatorSpec(dof=1, delay_steps=nd, lag_s=lag)])
    cmds = np.repeat(np.linspace(-80, 90, 30), 5)
    for c in cmds:
        sim.set_command(float(c))
        sim.advance(1)
    a = 1.0 - np.exp(-system.dt / lag)
    delayed = np.concatenate([np.zeros(nd), cmds])[: len(cmds)]
    f, ref = 0.0, []
    for u in delayed:
        f += a * (u - f)
        ref.append(f)
    assert np.array_equal(sim.actuator_history(0), np.array(ref))
    # and it acted on the frame (stage 1): the frame moved away from the passive run
    passive = Simulation(system, 250.0)
    passive.advance(len(cmds))
    assert np.abs(sim.raw_histories()["body_disp_m"][:, 1] - passive.raw_histories()["body_disp_m"][:, 1]).max() > 1e-5


def test_two_pantographs_match_the_reference_integrator(en_cat, en_pan, sim_default):
    """Two pantographs 45 m apart on a short catenary, both in contact: the engine's contact
    forces and head motions against the independent semi-smooth Newton integrator."""
    cat = modified(en_cat, **{"spans.number": 3})
    sim = modified(sim_default, element_length_m=1.0)
    system = get_system(cat, en_pan, sim, 2, 45.0)
    n_steps = 900
    run = Simulation(system, 250.0, start_m=55.0)
    run.advance(n_steps)
    h = run.raw_histories()
    lam_ref, heads_ref = reference_run_all(system, 250.0 / 3.6, 55.0, n_steps)
    scale = np.abs(lam_ref).max()
    assert np.abs(h["contact_forces_N"] - lam_ref).max() < 1e-7 * scale
    heads = h["body_disp_m"][:, [system.stage_dof(0, 0), system.stage_dof(1, 0)]]
    assert np.abs(heads - heads_ref).max() < 1e-9
    assert np.all(lam_ref > 0) and np.ptp(lam_ref[:, 1]) > 20.0  # both pantographs really interact


def test_second_pantograph_far_behind_leaves_the_first_unchanged(en_cat, en_pan, sim_default):
    """A second pantograph 420 m behind never gets near the analysis section while the first
    is in it, and waves from it (contact-wire wave speed 438 km/h, train 250 km/h) reach
    the first only after it has left: the first's metrics change by < 1e-9 relative."""
    cat = modified(en_cat, **{"spans.number": 24})
    one = cpvt_env.simulate(cat, en_pan, 250.0, simulation=sim_default, start_m=430.0)
    two = cpvt_env.simulate(cat, en_pan, 250.0, simulation=sim_default, start_m=430.0, pantographs=2, spacing_m=420.0)
    assert one.indicators["section_m"] == [660.0, 780.0]
    for k, v in one.metrics.items():
        assert two.metrics[k] == pytest.approx(v, rel=1e-9, abs=1e-12), k
    trailing = two.info["pantographs"][1]
    assert trailing["offset_m"] == 420.0 and trailing["metrics"]["std_N"] > 0


def test_cli_two_pantographs_json_and_too_short_line(tmp_path, capsys):
    code = main(["simulate", "--speed", "300", "--pantographs", "2", "--spacing-m", "200", "--json",
                 "--out", str(tmp_path / "a")])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    pans = out["pantographs"]
    assert [p["position"] for p in pans] == ["leading", "trailing"] and [p["offset_m"] for p in pans] == [0.0, 200.0]
    assert pans[0]["metrics"] == out["metrics"]
    assert pans[1]["metrics"]["std_N"] != out["metrics"]["std_N"]
    code = main(["simulate", "--speed", "300", "--pantographs", "2", "--spacing-m", "250", "--out", str(tmp_path / "b")])
    err = capsys.readouterr().err
    assert code == 2 and "need a line of at least 621 m" in err and err.count("\n") == 1


def test_kernel_runs_as_plain_python_with_jit_disabled(tmp_path):
    """NUMBA_DISABLE_JIT=1 (stepping through the kernel, coverage): the flush-to-zero intrinsics
    are replaced by no-ops and the run agrees with the compiled one (the interpreter does
    not contract to FMA, so not bit for bit)."""
    script = tmp_path / "run.py"
    script.write_text(
        "import sys, numpy as np\n"
        "from cpvt_env.simulation import Simulation, get_system, resolve_configs\n"
        "from cpvt_env.config import load_config\n"
        "cat, pan, sim = resolve_configs()\n"
        "cat['spans']['number'] = 2\n"
        "sim['element_length_m'] = 3.0\n"
        "s = Simulation(get_system(cat, pan, sim), 250.0, start_m=20.0)\n"
        "s.advance(15)\n"
        "np.save(sys.argv[1], s.raw_histories()['contact_forces_N'][:, 0])\n")
    out = {}
    for flag in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=flag, PYTHONPATH=str(ROOT))
        path = tmp_path / f"lam{flag}.npy"
        subprocess.run([sys.executable, str(script), str(path)], check=True, env=env, cwd=str(tmp_path), timeout=600)
        out[flag] = np.load(path)
    assert np.all(out["0"] > 0)
    np.testing.assert_allclose(out["1"], out["0"], rtol=1e-9)


def test_batch_reports_a_failed_run_and_stops_it_alone():
    """A run that blows up (a non-finite actuator command) is reported once, stops at its
    blown-up row and is not stepped again; the other runs of the batch are unaffected."""
    system = get_system(*resolve_configs())
    spec = [ActuatorSpec(dof=0)]
    bad, good, alone = (Simulation(system, 250.0, actuators=spec) for _ in range(3))
    batch = Batch([bad, good])
    bad.set_command(float("nan"))
    done = batch.advance(12)
    alone.advance(12)
    assert [i for i, _ in batch.errors] == [0] and "blow-up" in str(batch.errors[0][1])
    assert done[0] == 1 and done[1] == 12 and bad.failed and not good.failed
    assert _hist_equal(good.raw_histories(), alone.raw_histories())
    done = batch.advance(5)
    assert done[0] == 0 and bad.steps_done == 1 and good.steps_done == 17
    with pytest.raises(cpvt_env.SimulationError, match="blow-up"):
        bad.advance(3)
    with pytest.raises(cpvt_env.InputError, match="each run once"):
        Batch([good, good])


def test_env_with_two_pantographs_controls_either_and_reports_its_metrics():
    """Zero-action episodes controlling the leading or the trailing pantograph end with that
    pantograph's metrics, equal (within the run-out tolerance) to cpvt simulate's."""
    import gymnasium as gym

    ref = cpvt_env.simulate(speed_kmh=300.0, pantographs=2, spacing_m=200.0).info["pantographs"]
    for which, i in (("leading", 0), ("trailing", 1)):
        env = gym.make("cpvt_env/ActivePantograph-v0", speed_kmh=300.0, pantographs=2, spacing_m=200.0,
                       controlled_pantograph=which)
        env.reset(seed=0)
        while True:
            _, _, term, trunc, info = env.step(np.zeros(1, np.float32))
            if term or trunc:
                break
        assert trunc and not term
        for k, v in ref[i]["metrics"].items():
            assert info["metrics"][k] == pytest.approx(v, rel=1e-7, abs=1e-7), (which, k)
    assert ref[1]["metrics"]["std_N"] > 1.2 * ref[0]["metrics"]["std_N"]  # the trailing one is worse here
    with pytest.raises(ValueError, match="need a line of at least"):
        gym.make("cpvt_env/ActivePantograph-v0", pantographs=2, spacing_m=250.0)


def test_uplift_is_attributed_to_the_pantograph_passing_the_support():
    """Two pantographs 120 m apart (the section's length): each one's support uplift counts only
    while it is near the support, so the two need not share one sample."""
    res = cpvt_env.simulate(speed_kmh=300.0, pantographs=2, spacing_m=120.0)
    lead, trail = (p["metrics"]["uplift_max_mm"] for p in res.info["pantographs"])
    assert lead != trail and lead > 0 and trail > 0
