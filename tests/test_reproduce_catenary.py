"""``cpvt reproduce --catenary NAME``: the paper's tables with another catenary (the
default stays re250_like); the parallel path passes it on too."""

import json

import pytest

from cpvt_env.cli import main


def _run(capsys, tmp_path, name, *extra):
    argv = ["reproduce", "table7", "--speeds", "250", "--out", str(tmp_path / name), "--json", *extra]
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_reproduce_catenary_option(tmp_path, capsys):
    default = _run(capsys, tmp_path, "default")
    assert default["catenary"] == "re250_like"
    st = _run(capsys, tmp_path, "stitched", "--catenary", "re250_stitched_like")
    assert st["catenary"] == "re250_stitched_like"
    assert [r["metric"] for r in st["rows"]] == [r["metric"] for r in default["rows"]]
    sd = {r["metric"]: r["ours"] for r in default["rows"]}
    ss = {r["metric"]: r["ours"] for r in st["rows"]}
    assert ss["std_N"] != pytest.approx(sd["std_N"], rel=0.05)  # another catenary, other figures
    assert ss["mean_N"] == pytest.approx(sd["mean_N"], rel=0.01)  # the same pantograph preload
    par = _run(capsys, tmp_path, "jobs", "--catenary", "re250_stitched_like", "--jobs", "2")
    assert par["catenary"] == "re250_stitched_like" and par["rows"] == st["rows"]


def test_reproduce_unknown_catenary_exit_2(tmp_path, capsys):
    argv = ["reproduce", "table7", "--speeds", "250", "--catenary", "no_such_cat", "--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "no_such_cat" in err and err.count("\n") == 1 and "Traceback" not in err
