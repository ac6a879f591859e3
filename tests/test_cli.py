"""The inpipe command: exit codes and messages."""
import subprocess
import sys

import pytest

from inpipe.cli import _parse_sets, main
from inpipe.master import read_csv


def test_run_failure_exits_nonzero_with_the_fmu_message(plant_fmu, controller_fmu, tmp_path, capsys):
    # Table 2's pole-placement gain destabilises Eq. 33 (docs/paper-discrepancies.md): alpha reaches 89 deg
    out = tmp_path / "r.csv"
    code = main(["run", "--plant", str(plant_fmu), "--controller", str(controller_fmu), "--t-end", "2",
                 "--set", "controller.law=pole_placement", "--set", "controller.gains=table2", "--out", str(out),
                 "--quiet"])
    err = capsys.readouterr().err
    assert code == 1 and "alpha_max" in err
    res = read_csv(out)  # the partial results are kept
    assert 10 < res.data.shape[0] < 2001


def test_run_ok(plant_fmu, controller_fmu, tmp_path):
    out = tmp_path / "ok.csv"
    assert main(["run", "--plant", str(plant_fmu), "--controller", str(controller_fmu), "--t-end", "0.05",
                 "--out", str(out), "--quiet"]) == 0
    assert read_csv(out).data.shape[0] == 51


def test_set_parsing():
    assert _parse_sets(["plant.mu=0.3", "controller.law=lqr", "plant.n_wheels=4", "controller.observer=true"]) == (
        {"mu": 0.3, "n_wheels": 4}, {"law": "lqr", "observer": True})
    with pytest.raises(SystemExit, match="expected plant.NAME=VALUE"):
        _parse_sets(["mu=0.3"])


def test_unknown_scenario(capsys):
    assert main(["simulate", "nope", "--plant", "x", "--controller", "y"]) == 2
    assert "unknown scenario 'nope'" in capsys.readouterr().err


def test_console_script_help():
    r = subprocess.run([sys.executable, "-m", "inpipe.cli", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "simulate" in r.stdout and "report" in r.stdout
