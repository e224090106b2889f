"""Command line: bad input ends with exit code 2 and one line naming the field, before any computation."""

import json
import subprocess
import sys

import pytest
from cli_helpers import run_cli

from reports import cli


@pytest.fixture
def no_engine(monkeypatch):
    """Fail loudly if a command builds a model: bad input must be rejected first."""

    def forbidden(*args, **kwargs):
        raise AssertionError("a model was built although the input was invalid")

    monkeypatch.setattr(cli, "build_model", forbidden)


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["static", "--preset", "papr"], "preset: unknown preset 'papr'"),
        (["static", "--set", "carbody.mas_kg=3"], "carbody.mas_kg: unknown key"),
        (["modes", "--set", "carbody.mass_kg=-1"], "carbody.mass_kg: expected a positive number"),
        (["modes", "--set", "carbody.mass_kg=nan"], "carbody.mass_kg: expected a finite number"),
        (["static", "--set", "track.irregularity_wavelength_m=0"], "track.irregularity_wavelength_m"),
        (["static", "--engine", "adams"], "engine: expected one of"),
        (["static", "--model", "third"], "model: expected quarter or half"),
        (["static", "--engine", "exudyn", "--kinematics", "paper"], "kinematics: engine 'exudyn' supports exact"),
        (["simulate", "--speed", "0", "--duration", "1", "--out", "x.csv"], "speed: expected a speed in km/h"),
        (["simulate", "--speed", "-10", "--duration", "1", "--out", "x.csv"], "speed: expected a speed in km/h"),
        (["simulate", "--speed", "fast", "--duration", "1", "--out", "x.csv"], "speed: expected a speed in km/h"),
        (["simulate", "--speed", "100", "--duration", "0", "--out", "x.csv"], "duration: expected a positive number"),
        (["simulate", "--speed", "100", "--duration", "1", "--out", "/no/such/dir/x.csv"], "out: folder"),
        (["params", "--set", "geometry.lever_arms=quarter"], "geometry.lever_arms"),
    ],
)
def test_bad_input_exits_2_naming_the_field(capsys, no_engine, argv, field):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert field in lines[0]


def test_params_json_and_toml(capsys):
    code, out, _ = run_cli(capsys, "params", "--preset", "empty-wagon", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["carbody"]["mass_kg"] == 1.5e4 and data["name"] == "empty-wagon"
    code, out, _ = run_cli(capsys, "params", "--set", "carbody.mass_kg=2e4", "--toml")
    assert code == 0 and "mass_kg = 20000.0" in out


@pytest.mark.integration
def test_console_script_exit_code_and_help():
    exe = [sys.executable, "-m", "reports.cli"]
    bad = subprocess.run([*exe, "static", "--preset", "nope"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "preset: unknown preset 'nope'" in bad.stderr
    for sub in ("params", "static", "modes", "simulate"):
        res = subprocess.run([*exe, sub, "--help"], capture_output=True, text=True, timeout=120)
        assert res.returncode == 0 and "--preset" in res.stdout and "--set" in res.stdout
