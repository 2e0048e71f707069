"""Issue 12, numerical sanity limits (cpvt_env/sanity.py): runs too large for the memory
limit refused before anything is built, with the estimate in the message; a time step at
which the analysis low-pass cannot be applied refused; an element length or time step
beyond the converged range warned about; negative reward weights refused."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
import yaml

import cpvt_env  # noqa: F401
import cpvt_env.simulation as simulation
from cpvt_env.catenary import build_mesh
from cpvt_env.cli import main
from cpvt_env.config import load_config
from cpvt_env.errors import ConfigError, InputError
from cpvt_env.sanity import MEMORY_LIMIT_ENV, ResolutionWarning, estimate_run, mesh_counts


def _one_line_err(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err, err
    return err


def _cat(**spans):
    cat = {k: v for k, v in load_config("catenary", "en50318").items() if k != "_source"}
    if spans:
        cat["spans"] = dict(cat["spans"], **spans)
    return cat


@pytest.fixture
def nothing_built(monkeypatch):
    """Fails the test if a System gets built (the refusal must come first)."""
    def refuse(*a, **k):
        pytest.fail("a System was built before the size check")
    monkeypatch.setattr(simulation, "System", refuse)


# ----------------------------------------------------------------------------- estimate
@pytest.mark.parametrize("element_length", [0.5, 0.37, 10.0])
def test_mesh_counts_are_those_of_build_mesh(element_length):
    irregular = _cat()
    irregular["irregular_spans"] = {"span_lengths_m": [60.0 + i for i in range(10)], "dropper_shifts_m": None,
                                    "steady_arm_scales": None}
    for cfg in (_cat(), _cat(number=7, length_m=47.0), irregular):
        x, sup, drops = build_mesh(cfg, element_length)
        m = mesh_counts(cfg, element_length)
        assert (m["nodes"], m["supports"], m["droppers"]) == (len(x), len(sup), len(drops))
        assert m["element_max_m"] == pytest.approx(np.diff(x).max(), rel=1e-12)
        assert m["length_m"] == pytest.approx(x[-1] - x[0])


def test_estimate_bounds_what_a_run_allocates():
    """The estimate's structure terms cover the built system's arrays, and its histories
    term is the run's preallocated histories (within 2 %)."""
    from cpvt_env import Simulation, get_system, resolve_configs

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ResolutionWarning)
        cat, pan, sim = resolve_configs(element_length=1.0)
    system = get_system(cat, pan, sim)
    run = Simulation(system, 300.0)
    est = estimate_run(cat, pan, sim, 300.0)
    assert est.n_dof == system.n_dof
    kept = sum(a.nbytes for a in system.data)
    assert kept <= est.parts["catenary banded"] + est.parts["catenary inverse columns"]
    hist = sum(a.nbytes for a in run.hists[-1])
    assert est.parts["catenary histories"] == pytest.approx(hist, rel=0.02)


# ----------------------------------------------------------------------------- memory refusals
@pytest.mark.parametrize("argv, fragment", [
    (["--dt", "1e-10"], "steps"),
    (["--speed", "0.001"], "a higher speed (--speed"),
])
def test_cli_refuses_runs_too_large_before_building(argv, fragment, monkeypatch, nothing_built, capsys, tmp_path):
    monkeypatch.setenv(MEMORY_LIMIT_ENV, "8")
    args = ["simulate", "--speed", "300", "--out", str(tmp_path / "o"), *argv]
    assert main(args) == 2
    err = _one_line_err(capsys)
    assert err.startswith("error: run too large: about") and f"but 8 GiB the limit {MEMORY_LIMIT_ENV}=8" in err
    assert fragment in err and "histories" in err


def test_too_many_droppers_or_spans_refused_with_the_estimate(monkeypatch, nothing_built, capsys, tmp_path):
    monkeypatch.setenv(MEMORY_LIMIT_ENV, "8")
    cat = _cat()
    cat["droppers"] = dict(cat["droppers"], positions_m=[float(v) for v in np.linspace(0.02, 59.98, 2000)])
    p = tmp_path / "drop2000.yaml"
    p.write_text(yaml.safe_dump(cat))
    assert main(["simulate", "--catenary", str(p), "--speed", "300", "--out", str(tmp_path / "o")]) == 2
    err = _one_line_err(capsys)
    # 20 010 nodes: (2 x 20 010 + 20 000) columns of 80 040 doubles = 35.8 GiB
    assert "about 35.8 GiB needed (8.005e+04 DOFs" in err and "droppers.positions_m" in err
    with pytest.raises(InputError, match=r"run too large: about 8\.9\de\+14 GiB"):
        cpvt_env.simulate(_cat(number=10**9))  # refused by arithmetic, nothing of that size allocated
    with pytest.raises(InputError, match="run too large"):
        from cpvt_env.cpvt import simulate_cpvt

        simulate_cpvt(catenary=str(p), speed_kmh=300)


def test_env_system_goes_through_the_size_check(monkeypatch, nothing_built):
    monkeypatch.setattr(simulation, "_SYSTEM_CACHE", {})
    monkeypatch.setenv(MEMORY_LIMIT_ENV, "0.01")  # 10 MiB: the default structure needs about 97 MB
    with pytest.raises(InputError, match=r"run too large: about 0\.0\d+ GiB needed \(4806 DOFs; GiB"):
        gym.make("cpvt_env/ActivePantograph-v0")


def test_memory_limit_setting_checked(monkeypatch):
    monkeypatch.setenv(MEMORY_LIMIT_ENV, "lots")
    with pytest.raises(InputError, match=f"{MEMORY_LIMIT_ENV} must be a positive number of GiB, got 'lots'"):
        cpvt_env.simulate(speed_kmh=300)


# ----------------------------------------------------------------------------- filter and resolution
def test_time_step_at_the_filter_nyquist_is_refused(capsys, tmp_path, nothing_built):
    assert main(["simulate", "--speed", "300", "--dt", "0.025", "--out", str(tmp_path / "o")]) == 2
    err = _one_line_err(capsys)
    assert "--dt: time step = 0.025 s is too coarse for the 20 Hz analysis low-pass" in err and "below" in err
    sim = dict(load_config("simulation", "default"), time_step_s=0.03)
    sim.pop("_source")
    p = tmp_path / "coarse.yaml"
    p.write_text(yaml.safe_dump(sim))
    with pytest.raises(ConfigError, match=r"coarse.yaml: time_step_s = 0.03 s is too coarse"):
        load_config("simulation", str(p))
    # and the analysis itself refuses rather than returning the raw force
    from cpvt_env.analysis import lowpass

    with pytest.raises(InputError, match=r"needs a time step below 1 / \(2 x 20 Hz\) = 0.025 s, got 0.025 s"):
        lowpass(np.ones(100), 0.025, 20.0, 4, True)
    # just below the limit the filter applies
    from cpvt_env.simulation import resolve_configs

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ResolutionWarning)
        assert resolve_configs(dt=0.024)[2]["time_step_s"] == 0.024
    assert np.std(lowpass(np.random.default_rng(0).normal(size=400), 0.024, 20.0, 4, True)) < 1.0


@pytest.mark.parametrize("kw, fragment", [
    ({"element_length": 10.0}, "element length 10 m (element_length_m, --element-length) gives elements up to 6.5 m"),
    ({"element_length": 1.5}, "elements up to 1.38 m"),
    ({"dt": 0.002}, "time step 0.002 s (time_step_s, --dt) is beyond the converged range"),
])
def test_beyond_the_converged_range_warns(kw, fragment):
    from cpvt_env.simulation import resolve_configs

    with pytest.warns(ResolutionWarning) as rec:
        resolve_configs(**kw)
    assert len(rec) == 1 and fragment in str(rec[0].message) and "docs/validation.md" in str(rec[0].message)


def test_converged_settings_do_not_warn():
    from cpvt_env.simulation import resolve_configs

    with warnings.catch_warnings():
        warnings.simplefilter("error", ResolutionWarning)
        resolve_configs()
        resolve_configs(dt=0.0005, element_length=1.0)


def test_cli_prints_the_resolution_warning_once(capsys, tmp_path):
    """Two speeds of cpvt validate resolve the configs three times; the warning is one line."""
    code = main(["validate", "en50318", "--element-length", "10", "--out", str(tmp_path / "v")])
    assert code in (0, 1)
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("warning:")]
    assert len(lines) == 1 and "19.5 % contact loss" in lines[0]


# ----------------------------------------------------------------------------- reward weights
@pytest.mark.parametrize("w", [{"force": -1.0}, {"effort": -0.01}])
def test_negative_reward_weights_refused(w):
    with pytest.raises(ValueError, match=rf"reward_weights\.{next(iter(w))} must be >= 0"):
        gym.make("cpvt_env/ActivePantograph-v0", reward_weights=w)
    ok = {k: 0.0 for k in w}
    gym.make("cpvt_env/ActivePantograph-v0", reward_weights=ok)  # zero switches a term off


def test_history_check_for_runs_on_a_built_system(monkeypatch):
    """check_history_size (for Stepper, which knows its step count once the system exists)
    gives the preallocated histories' size and refuses above the limit."""
    from cpvt_env import Simulation, get_system, resolve_configs
    from cpvt_env.sanity import check_history_size

    system = get_system(*resolve_configs())
    run = Simulation(system, 300.0)
    got = check_history_size([system], run.total_steps)
    assert got == pytest.approx(sum(a.nbytes for a in run.hists[-1]), rel=0.01)
    monkeypatch.setenv(MEMORY_LIMIT_ENV, "8")
    steps = int(600.0 / (0.001 / 3.6 * 0.001))  # 0.001 km/h
    with pytest.raises(InputError, match=r"run too large: its histories need about 3\d\d GiB \(2\.16e\+09 steps\)"):
        check_history_size([system], steps)


# ----------------------------------------------------------------------------- stitched catenaries
@pytest.mark.parametrize("name", ["re330_like", "re250_stitched_like"])
@pytest.mark.parametrize("element_length", [0.5, 0.37])
def test_estimate_counts_stitch_wires(name, element_length):
    """Stitch wires add DOFs (2 per stitch element) and stitch droppers (bars): the estimate
    counts them, so the memory check stays conservative for stitched catenaries."""
    from cpvt_env.catenary import build_catenary

    cfg = load_config("catenary", name)
    cat = build_catenary(cfg, element_length)
    m = mesh_counts(cfg, element_length)
    assert m["n_dof"] >= cat.n_dof and m["droppers"] >= cat.info["n_dropper"]
    # exact, in fact (0.5 m: re330_like has 5532 DOFs, 4884 without its stitch wires)
    assert (m["nodes"], m["n_dof"], m["droppers"]) == (len(cat.x), cat.n_dof, cat.info["n_dropper"])
    assert m["element_max_m"] == pytest.approx(np.diff(cat.x).max(), rel=1e-12)
    pan, sim = load_config("pantograph", "en50318"), dict(load_config("simulation", "default"),
                                                         element_length_m=element_length)
    est = estimate_run(cfg, pan, sim, 300.0)
    assert est.n_dof >= cat.n_dof + len(pan["stages"])
    # irregular spans: counted from the layout
    irr = {k: v for k, v in cfg.items() if k != "_source"}
    irr["irregular_spans"] = {"span_lengths_m": [55.0 + i for i in range(10)], "dropper_shifts_m": None,
                              "steady_arm_scales": None}
    cat = build_catenary(irr, element_length)
    m = mesh_counts(irr, element_length)
    assert (m["nodes"], m["n_dof"], m["droppers"]) == (len(cat.x), cat.n_dof, cat.info["n_dropper"])
