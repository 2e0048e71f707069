"""Every bad-input rule: message names the file and key; CLI exits 2 without traceback."""

import warnings

import pytest
import yaml

from cpvt_env import ConfigError, InputError
from cpvt_env.cli import main
from cpvt_env.config import load_config
from cpvt_env.simulation import SpeedWarning, check_speed


def write(tmp_path, kind, data, name="bad.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return str(p)


def base(kind):
    import copy
    cfg = copy.deepcopy(load_config(kind, "en50318"))
    cfg.pop("_source")
    return cfg


@pytest.mark.parametrize(
    "kind, mutate, fragment",
    [
        ("catenary", lambda c: c.update(colour="red"), "colour: unknown key"),
        ("catenary", lambda c: c["contact_wire"].update(tensoin_N=1), "contact_wire.tensoin_N: unknown key"),
        ("catenary", lambda c: c["contact_wire"].pop("tension_N"), "contact_wire.tension_N: missing key"),
        ("catenary", lambda c: c["contact_wire"].update(tension_N=-20000), "contact_wire.tension_N: must be > 0"),
        ("catenary", lambda c: c["messenger_wire"].update(mass_per_length_kg_per_m=0), "messenger_wire.mass_per_length_kg_per_m: must be > 0"),
        ("catenary", lambda c: c["spans"].update(length_m=0), "spans.length_m: must be > 0"),
        ("catenary", lambda c: c["droppers"].update(stiffness_tension_N_per_m=-1), "droppers.stiffness_tension_N_per_m: must be > 0"),
        ("catenary", lambda c: c["steady_arm"].update(stiffness_N_per_m=0), "steady_arm.stiffness_N_per_m: must be > 0"),
        ("catenary", lambda c: c["droppers"].update(positions_m=[5.0, 61.0]), "droppers.positions_m[1] = 61 m lies outside the span"),
        ("catenary", lambda c: c["droppers"].update(positions_m=[5.0, "x"]), "droppers.positions_m[1]: expected a number"),
        ("catenary", lambda c: c.update(encumbrance_m="high"), "encumbrance_m: expected a number"),
        ("pantograph", lambda c: c["stages"][0].update(mass_kg=-7.2), "stages[0].mass_kg: must be > 0"),
        ("pantograph", lambda c: c["stages"][1].update(stiffness_N_per_m=0), "stages[1].stiffness_N_per_m: must be > 0"),
        ("pantograph", lambda c: c.update(static_uplift_N=0), "static_uplift_N: must be > 0"),
        ("pantograph", lambda c: c.update(aerodynamic={"coefficients_N": [0, 0, 1e-3], "stage": 5}), "aerodynamic.stage = 5"),
    ],
)
def test_bad_config_messages(tmp_path, kind, mutate, fragment):
    cfg = base(kind)
    mutate(cfg)
    path = write(tmp_path, kind, cfg)
    with pytest.raises(ConfigError) as exc:
        load_config(kind, path)
    msg = str(exc.value)
    assert "bad.yaml" in msg and fragment in msg
    assert "\n" not in msg


def test_bad_config_cli_exit_2(tmp_path, capsys):
    cfg = base("catenary")
    cfg["contact_wire"]["tension_N"] = -1
    path = write(tmp_path, "catenary", cfg)
    assert main(["simulate", "--catenary", path, "--speed", "250", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "contact_wire.tension_N" in err and "Traceback" not in err


def test_invalid_yaml(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("spans: [1, 2\n")
    with pytest.raises(ConfigError, match="broken.yaml.*invalid YAML"):
        load_config("catenary", str(p))


def test_speed_at_wave_speed_refused_and_above_70pct_warned():
    cat = load_config("catenary", "en50318")  # c = 121.7 m/s = 438.2 km/h
    with pytest.raises(InputError, match="at or above the contact-wire wave speed 438.2 km/h"):
        check_speed(cat, 438.2)
    with pytest.warns(SpeedWarning, match="above the EN 50119 limit of 70 %"):
        check_speed(cat, 320.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_speed(cat, 300.0)  # 68 %: no warning


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["simulate", "--speed", "-5"], "--speed must be a positive number"),
        (["simulate", "--speed", "abc"], "--speed must be a number"),
        (["simulate", "--speed", "300", "--catenary", "nope"], "unknown catenary config 'nope'"),
        (["simulate", "--speed", "300", "--pantograph", "missing/file.yaml"], "pantograph config file not found"),
        (["simulate", "--speed", "450"], "at or above the contact-wire wave speed"),
        (["simulate", "--speed", "300", "--dt", "0"], "--dt must be a positive number"),
        (["validate", "en50318", "--speeds", "250,x"], "--speeds entry must be a number"),
        (["validate", "en50318", "--speeds", "275"], "defines ranges at 250, 300 km/h"),
        (["validate", "en50999"], "invalid choice"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_cli_bad_input_exit_2(argv, fragment, capsys, tmp_path):
    assert main(argv + ["--out", str(tmp_path / "out")] if argv[0] in ("simulate", "validate") and "en50999" not in argv
                else argv) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err
    assert err.count("\n") == 0 and "Traceback" not in err


def test_cli_speed_warning_is_one_line(capsys, tmp_path):
    # inside the converged range (element <= 1 m, dt <= 1 ms): the speed warning is the only line
    code = main(["simulate", "--catenary", "en50318", "--speed", "320", "--element-length", "1", "--dt", "0.001",
                 "--out", str(tmp_path), "--json"])
    assert code == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("warning: speed 320 km/h is 73 %")
