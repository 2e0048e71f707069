"""Coupled CPVT model: CP limit, coupling lag, bridge statics, determinism, CLI."""

import json

import numpy as np
import pytest

import cpvt_env
from cpvt_env.config import load_config
from cpvt_env.cpvt import VehicleTrackSystem, bridge_from_config, simulate_cpvt
from cpvt_env.cli import main


@pytest.fixture(scope="module")
def cp300():
    return cpvt_env.simulate("en50318", "en50318", 300)


@pytest.fixture(scope="module")
def class6():
    return simulate_cpvt(speed_kmh=300, track_class=6, seed=4)


def test_perfect_track_reproduces_cp(cp300):
    """On a perfect track the vehicle barely moves: CPVT contact statistics equal CP within 0.2 %."""
    r = simulate_cpvt(speed_kmh=300)
    for k in ("mean_N", "std_N"):
        assert r.metrics[k] == pytest.approx(cp300.metrics[k], rel=2e-3)
    assert r.metrics["roof_disp_range_mm"] < 0.5
    assert r.metrics["wheel_loss_pct"] == 0.0


def test_irregular_track_moves_the_roof(class6, cp300):
    assert class6.metrics["roof_disp_range_mm"] > 5.0
    assert class6.metrics["wheel_force_range_kN"] > 10.0
    assert class6.metrics["std_N"] != cp300.metrics["std_N"]


def test_coupling_lag_is_negligible(class6):
    """Dropping the pantograph's reaction on the car body altogether changes the contact
    statistics by < 0.1 %: the one-step lag of that reaction in the partitioned scheme cannot matter."""
    off = simulate_cpvt(speed_kmh=300, track_class=6, seed=4, feedback=False)
    for k in ("mean_N", "std_N", "max_N", "min_N"):
        assert off.metrics[k] == pytest.approx(class6.metrics[k], rel=1e-3)


def test_same_seed_identical_other_seed_differs(class6):
    again = simulate_cpvt(speed_kmh=300, track_class=6, seed=4)
    assert np.array_equal(again.histories["contact_force_N"], class6.histories["contact_force_N"])
    assert np.array_equal(again.histories["wheel_forces_N"], class6.histories["wheel_forces_N"])
    other = simulate_cpvt(speed_kmh=300, track_class=6, seed=5)
    assert not np.array_equal(other.histories["roof_disp_m"], class6.histories["roof_disp_m"])


@pytest.mark.parametrize("bridge", ["short_10m", "short_20m"])
def test_short_bridge_static_midspan_deflection(bridge, sim_default):
    """Vehicle standing with its leading bogie centred on the deck: midspan deflection
    against simply supported beam theory for the two wheelset loads."""
    veh = load_config("vehicle", "ave_s103")
    trk = load_config("track", "seed_table4")
    bcfg = load_config("bridge", bridge)
    L = bcfg["length_m"]
    xb = 100.0
    x_mid = xb + L / 2
    vt = VehicleTrackSystem(veh, trk, sim_default, x_mid - 1.0, x_mid + 1.0,
                            bridges=[bridge_from_config(bcfg, xb)])
    S = vt.new_state(0.0, x_mid)  # pantograph above the leading bogie: its wheelsets at +-1.25 m
    node = int(np.argmin(np.abs(vt.track.x - x_mid)))
    w_mid = -S.u[4 * node + 2]
    EI = bcfg["youngs_modulus_Pa"] * bcfg["second_moment_m4"]
    P = vt.vehicle.wheel_loads[0]
    lb = veh["wheelbase_m"] / 2
    a = L / 2 - lb
    exact = 2 * P * a * (3 * L**2 - 4 * a**2) / (48 * EI)
    assert w_mid == pytest.approx(exact, rel=0.03)


def test_cli_cpvt_json(tmp_path, capsys):
    code = main(["simulate", "--speed", "250", "--vehicle", "ave_s103", "--track-class", "3", "--seed", "1",
                 "--bridge", "short_20m", "--out", str(tmp_path), "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    for k in ("panto_disp_range_mm", "roof_disp_range_mm", "wheel_force_range_kN", "wheel_loss_pct", "std_N"):
        assert k in out["metrics"]
    assert out["config"]["vehicle"]["name"] == "ave_s103"


@pytest.mark.parametrize("argv, fragment", [
    (["--track-class", "3"], "--track-class needs --vehicle"),
    (["--vehicle", "ave_s103", "--track-class", "3", "--irregularity", "x.csv"], "either --track-class or --irregularity"),
    (["--vehicle", "ave_s103", "--irregularity", "missing.csv"], "file not found"),
    (["--vehicle", "ave_s103", "--bridge", "nope"], "unknown bridge config 'nope'"),
    (["--vehicle", "ave_s103", "--track-class", "7"], "--track-class must be in 1..6"),
])
def test_cli_cpvt_bad_input(argv, fragment, tmp_path, capsys):
    assert main(["simulate", "--speed", "250", *argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and err.count("\n") == 0


def test_moving_window_equals_full_track(class6):
    """The moving track window (default) gives the full track's results."""
    full = simulate_cpvt(speed_kmh=300, track_class=6, seed=4, window=False)
    assert full.info["vt_n_dof"] > 4 * class6.info["vt_n_dof"]
    np.testing.assert_allclose(class6.histories["contact_force_N"], full.histories["contact_force_N"],
                               rtol=0, atol=1e-8)
    np.testing.assert_allclose(class6.histories["wheel_forces_N"], full.histories["wheel_forces_N"],
                               rtol=0, atol=1.0)  # N, against ~150 kN
    np.testing.assert_allclose(class6.histories["roof_disp_m"], full.histories["roof_disp_m"], rtol=0, atol=1e-9)


def test_reproduce_table8_json(tmp_path, capsys):
    code = main(["reproduce", "table8", "--speeds", "250", "--out", str(tmp_path), "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["table"] == "8"
    metrics = {r["metric"] for r in out["rows"]}
    assert {"mean_N", "std_N", "max_N", "min_N", "panto_disp_range_mm"} == metrics
    for r in out["rows"]:
        assert r["speed_kmh"] == 250 and {"paper", "ours", "paper_diff_pct", "ours_diff_pct"} <= set(r)
    assert (tmp_path / "table8.json").exists() and (tmp_path / "table8.csv").exists()


def test_reproduce_bad_speed(capsys, tmp_path):
    assert main(["reproduce", "table7", "--speeds", "275", "--out", str(tmp_path)]) == 2
    assert "200, 250, 300, 325 km/h, not 275" in capsys.readouterr().err
