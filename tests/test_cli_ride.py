"""``wagon-study ride`` (issue 11 item 3) and the periodic commands' refusal of a track without a period."""

import json

import pytest
from cli_helpers import run_cli

from comparison.dynamics.criteria import FLOOR_POINT_NAMES, SPERLING_WELCH_TOLERANCE

RANDOM = ["--set", "track.kind=random", "--set", "track.spectrum=fra-5", "--set", "track.seed=2"]



def _ride(capsys, *argv):
    code, out, err = run_cli(capsys, "ride", "--json", *argv)
    assert code == 0, err
    return json.loads(out)


def test_ride_on_the_random_track_prints_the_criteria_of_the_record(capsys):
    d = _ride(capsys, "--engine", "reference", "--model", "half", *RANDOM, "--duration", "20", "--transient", "5")
    assert d["track_kind"] == "random" and d["status"] == "success" and d["criteria_source"] == "record"
    assert d["record_s"] == 15.0 and d["transient_s"] == 5.0 and d["sampling_hz"] >= 400.0
    assert set(d["sperling_wz"]) == set(FLOOR_POINT_NAMES) == set(d["comfort_nmv_z"])
    assert all(w > 0.0 for w in d["sperling_wz"].values()) and all(c > 0.0 for c in d["comfort_nmv_z"].values())
    assert d["contacts"] == ["contact1", "contact2", "contact3", "contact4"]
    assert len(d["wheel_unloading"]) == 4 and d["max_wheel_unloading"] == max(d["wheel_unloading"])
    assert all(lim > 90e3 for lim in d["wheel_force_limit_n"])


@pytest.mark.integration
def test_both_engines_give_the_same_random_track_ride(capsys):
    args = ["--model", "quarter", *RANDOM, "--duration", "12", "--transient", "2"]
    ref = _ride(capsys, "--engine", "reference", "--kinematics", "exact", *args)
    exu = _ride(capsys, "--engine", "exudyn", *args)
    for point in FLOOR_POINT_NAMES:
        # the same run to ~1e-12 of the motion (tests/test_random_engines.py); the criteria follow it
        assert exu["sperling_wz"][point] == pytest.approx(ref["sperling_wz"][point], rel=1e-8)
        assert exu["comfort_nmv_z"][point] == pytest.approx(ref["comfort_nmv_z"][point], rel=1e-8)
    assert exu["max_wheel_unloading"] == pytest.approx(ref["max_wheel_unloading"], rel=1e-6)


@pytest.mark.integration
def test_a_cosine_ride_after_a_long_transient_has_the_orbits_sperling_index(capsys):
    """After 100 s the lightly damped car body is on its period-1 orbit: the record's Welch Sperling index is
    the orbit's harmonic one within the Welch estimate's tolerance (measured 1e-4 at 100 s, 1e-5 at 1000 s)."""
    code, out, err = run_cli(capsys, "orbit", "--engine", "reference", "--model", "quarter", "--speed", "100", "--json")
    assert code == 0, err
    orbit = json.loads(out)
    ride = _ride(capsys, "--engine", "reference", "--model", "quarter", "--speed", "100", "--transient", "100",
                 "--duration", "220")
    assert ride["track_kind"] == "cosine"
    for point in FLOOR_POINT_NAMES:
        assert ride["sperling_wz"][point] == pytest.approx(orbit["sperling_wz"][point], rel=SPERLING_WELCH_TOLERANCE)


def test_ride_text_output(capsys):
    code, out, err = run_cli(capsys, "ride", "--engine", "reference", "--duration", "11", "--transient", "1")
    assert code == 0, err
    assert "Sperling Wz" in out and "dQ/Q0" in out and "cosine track" in out


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["--fs", "100"], "fs: the Wb filter needs at least 400 Hz"),
        (["--transient", "-1"], "transient: expected a number of seconds >= 0"),
        (["--transient", "soon"], "transient: expected a number of seconds >= 0"),
        (["--duration", "8", "--transient", "5"], "duration: expected at least the transient plus 10 s"),
        (["--duration", "0"], "duration: expected a positive number"),
        (["--speed", "0"], "speed: expected a speed in km/h"),
        ([*RANDOM, "--speed", "500", "--duration", "100"], "duration: the random profile ends at 10000 m"),
    ],
)
def test_ride_bad_input_is_one_line_exit_2(capsys, argv, fragment):
    code, out, err = run_cli(capsys, "ride", *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and fragment in err, err


@pytest.mark.parametrize(
    "argv",
    [
        ["orbit", "--speed", "100"],
        ["lyapunov", "--speed", "100"],
        ["sweep", "--speeds", "90,100", "--out", "unused-dir"],
        ["regime-map", "--speeds", "90,100", "--vary", "carbody.mass_kg=1e5:2e5:2", "--out", "unused-dir"],
        ["compare", "--speeds", "90,100", "--out", "unused-dir"],
    ],
)
def test_periodic_commands_refuse_a_track_without_period(capsys, tmp_path, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(capsys, *argv, *RANDOM)
    assert code == 2, err
    assert err.count("\n") == 1 and "track.kind:" in err and "needs a periodic forcing" in err, err
    assert not (tmp_path / "unused-dir").exists()


def test_simulate_runs_on_the_random_track(capsys, tmp_path):
    out_csv = tmp_path / "r.csv"
    code, out, err = run_cli(capsys, "simulate", *RANDOM, "--duration", "0.5", "--dt-out", "0.01", "--out",
                             str(out_csv))
    assert code == 0, err
    assert out.startswith("success") and len(out_csv.read_text().splitlines()) == 52
