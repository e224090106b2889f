"""``orbit``, ``lyapunov`` and ``sweep``: bad input exits 2 naming the field before any computation;
real runs on the reference quarter model give physically checkable output."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from cli_helpers import run_cli

from comparison.pipeline.runners import BruteForcePoint
from comparison.pipeline.store import ResultStore
from reports import cli, cli_analyses
from wagon.parameters import load_preset

SWEEP = ["sweep", "--out", "unused-dir"]


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["orbit", "--speed", "0"], "speed: expected a speed in km/h"),
        (["orbit", "--speed", "-5"], "speed: expected a speed in km/h"),
        (["orbit", "--speed", "501"], "speed: expected a speed in km/h"),
        (["orbit", "--speed", "fast"], "speed: expected a speed in km/h"),
        (["orbit", "--speed", "100", "--engine", "adams"], "engine: expected one of"),
        (["orbit", "--speed", "100", "--model", "third"], "model: expected quarter or half"),
        (["orbit", "--speed", "100", "--period-n", "0"], "period-n: expected a positive integer"),
        (["orbit", "--speed", "100", "--transient-periods", "-3"], "transient-periods: expected a positive integer"),
        (["orbit", "--speed", "100", "--samples-per-period", "2.5"], "samples-per-period: expected a positive integer"),
        (["orbit", "--speed", "100", "--preset", "papr"], "preset: unknown preset 'papr'"),
        (["lyapunov", "--speed", "0"], "speed: expected a speed in km/h"),
        (["lyapunov", "--speed", "100", "--method", "wolf"], "method: expected one of benettin, tangent, floquet"),
        (["lyapunov", "--speed", "100", "--periods", "0"], "periods: expected a positive integer"),
        (["lyapunov", "--speed", "100", "--transient-periods", "x"], "transient-periods: expected a positive integer"),
        (["lyapunov", "--speed", "100", "--engine", "adams"], "engine: expected one of"),
        ([*SWEEP, "--speeds", "0:100:10"], "speeds: expected a positive number"),
        ([*SWEEP, "--speeds", "100:50:10"], "speeds: expected STOP >= START"),
        ([*SWEEP, "--speeds", "100:600:100"], "speeds: expected a speed in km/h in [1, 500]"),
        ([*SWEEP, "--speeds", "60:80"], "speeds: expected START:STOP:STEP"),
        ([*SWEEP, "--speeds", "60:80:0"], "speeds: expected a positive number"),
        ([*SWEEP, "--speeds", "60:80:10", "--samples", "0"], "samples: expected a positive integer"),
        (
            [*SWEEP, "--speeds", "60:80:10", "--transient-periods", "0"],
            "transient-periods: expected a positive integer",
        ),
        ([*SWEEP, "--speeds", "60:80:10", "--workers", "0"], "workers: expected a positive integer"),
        ([*SWEEP, "--speeds", "60:80:10", "--lyapunov", "wolf"], "lyapunov: expected one of"),
        ([*SWEEP, "--speeds", "60:80:10", "--lyapunov-periods", "-1", "--lyapunov", "benettin"], "lyapunov-periods"),
        ([*SWEEP, "--speeds", "60:80:10", "--continuation", "sideways"], "continuation: expected one of"),
        ([*SWEEP, "--speeds", "60:80:10", "--engine", "adams"], "engine: expected one of"),
        ([*SWEEP, "--speeds", "60:80:10", "--model", "third"], "model: expected quarter or half or full"),
    ],
)
def test_bad_input_exits_2_naming_the_field(capsys, no_compute, argv, field):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], err
    assert out == ""


def test_sweep_out_must_be_a_folder(capsys, no_compute, tmp_path):
    target = tmp_path / "file.txt"
    target.write_text("x")
    code, _, err = run_cli(capsys, "sweep", "--speeds", "60", "--out", str(target))
    assert code == 2 and "out:" in err


def test_tangent_lyapunov_on_an_engine_without_exact_tangent_exits_2(capsys, monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("computation started")

    monkeypatch.setattr(cli_analyses, "run_lyapunov", forbidden)
    code, _, err = run_cli(capsys, "lyapunov", "--engine", "exudyn", "--speed", "100", "--method", "tangent")
    assert code == 2 and "method: engine 'exudyn' has no exact tangent-linear flow" in err


@pytest.mark.parametrize("command", ["orbit", "lyapunov", "sweep"])
def test_every_option_has_help(command):
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices[command]
    missing = [a.dest for a in sub._actions if not a.help]
    assert not missing


def test_orbit_json_on_the_reference_quarter_model_at_100_kmh(capsys):
    code, out, _ = run_cli(capsys, "orbit", "--speed", "100", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["converged"] and d["residual"] <= 1e-10  # the Newton tolerance of OrbitSettings
    assert set(d["peak_to_peak_mm"]) == {
        "carbody_z",
        "carbody_pitch",
        "bogie_z",
        "bogie_pitch",
        "wheelset1_z",
        "wheelset2_z",
    }
    # The rail is rigid, so a wheelset in contact sits at eta(t) + delta(t), delta = G F^(2/3) (Hertz):
    # its peak-to-peak differs from the irregularity depth a by at most the range of delta over the orbit.
    params = load_preset("paper")
    g = params.hertz_coefficient
    a_mm = params.track.irregularity_depth_m * 1e3
    d_delta_mm = g * (d["max_contact_force_n"] ** (2 / 3) - d["min_contact_force_n"] ** (2 / 3)) * 1e3
    assert d["min_contact_force_n"] > 0.0 and d["contact_loss_fraction"] == [0.0, 0.0]
    for wheel in ("wheelset1_z", "wheelset2_z"):
        assert abs(d["peak_to_peak_mm"][wheel] - a_mm) <= d_delta_mm + 1e-9  # 1e-9 mm: round-off of the sum
        assert d["max_rel_static_mm"][wheel] >= 0.5 * d["peak_to_peak_mm"][wheel]  # max |x| >= half the range
    # the reported exponent is ln|mu_max| / T of the reported multipliers (exact identity, round-off only)
    assert math.isclose(d["mle_per_s"], math.log(max(d["floquet_multipliers_abs"])) / d["period_s"], rel_tol=1e-12)
    assert math.isclose(d["period_s"], params.track.irregularity_wavelength_m / (100 / 3.6), rel_tol=1e-15)



def test_orbit_json_gives_the_railway_criteria_of_the_orbit(capsys):
    code, out, _ = run_cli(capsys, "orbit", "--speed", "100", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["criteria_source"] == "orbit harmonics"
    assert set(d["sperling_wz"]) == {"front", "centre", "rear"}
    assert all(0.0 < w < 5.0 for w in d["sperling_wz"].values())
    assert d["contacts"] == ["contact1", "contact2"] and len(d["wheel_unloading"]) == 2
    assert d["max_wheel_unloading"] == max(d["wheel_unloading"])
    # both wheels carry the same static load Q0, so the largest unloading is (Q0 - the profile's smallest force)/Q0
    q0 = d["wheel_force_limit_n"][0] - 90.0e3
    assert math.isclose(d["max_wheel_unloading"], (q0 - d["min_contact_force_n"]) / q0, rel_tol=1e-9)
    assert max(d["max_wheel_force_n"]) == d["max_contact_force_n"]
    assert d["fraction_out_of_contact"] == d["contact_loss_fraction"]

def test_sweep_writes_the_store_and_tidy_csvs_and_recomputes_a_corrupt_entry(capsys, tmp_path):
    out_dir = tmp_path / "sweep"
    argv = ["sweep", "--speeds", "90:100:10", "--transient-periods", "3", "--samples", "4", "--workers", "1"]
    argv += ["--out", str(out_dir), "--no-progress"]
    code, out, _ = run_cli(capsys, *argv)
    assert code == 0 and "2 tasks, 2 computed" in out and len(out.strip().splitlines()) == 1
    rows = list(csv.DictReader((out_dir / "poincare.csv").open()))
    assert len(rows) == 2 * 6 * 4  # speeds x coordinates x samples
    store = ResultStore(out_dir)
    # independent recomputation of each value from the stored result: (x_n - x_static) in mm / mrad
    by_speed = {}
    for key in store.keys():
        bf = BruteForcePoint.from_dict(store.get(key).result).brute
        by_speed[round(bf.speed * 3.6, 9)] = bf
    for row in rows[::5]:
        bf = by_speed[float(row["speed_kmh"])]
        j = ["carbody_z", "carbody_pitch", "bogie_z", "bogie_pitch", "wheelset1_z", "wheelset2_z"].index(row["state"])
        expected = (bf.samples[int(row["sample"]), j] - bf.q_static[j]) * 1e3
        assert float(row["value_mm"]) == expected
        assert row["unit"] == ("mrad" if row["state"].endswith("pitch") else "mm")
    summary = list(csv.DictReader((out_dir / "summary.csv").open()))
    assert [float(r["speed_kmh"]) for r in summary] == [90.0, 100.0]
    assert all(r["status"] == "success" and r["transient_periods"] for r in summary)

    # a rerun reuses everything; a garbled entry is reported on stderr (file named) and recomputed
    victim = store.path(store.keys()[0])
    good = json.loads(victim.read_text())["result"]
    victim.write_text(victim.read_text()[:100])
    code, out, err = run_cli(capsys, *argv)
    assert code == 0 and "1 computed, 1 reused" in out and "1 corrupt" in out
    assert str(victim) in err and "corrupt result entry" in err
    assert json.loads(victim.read_text())["result"] == good
    np.testing.assert_array_equal(
        [float(r["value_mm"]) for r in csv.DictReader((out_dir / "poincare.csv").open())],
        [float(r["value_mm"]) for r in rows],
    )


def test_sweep_criteria_adds_the_orbits_criteria_to_the_summary(capsys, tmp_path):
    out_dir = tmp_path / "sweep"
    code, _, _ = run_cli(capsys, "sweep", "--speeds", "100", "--criteria", "--transient-periods", "3", "--samples",
                         "4", "--workers", "1", "--out", str(out_dir), "--no-progress")
    assert code == 0
    with open(out_dir / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    code, out, _ = run_cli(capsys, "orbit", "--speed", "100", "--json")
    d = json.loads(out)
    (row,) = rows
    for point in ("front", "centre", "rear"):
        assert float(row[f"sperling_wz_{point}"]) == d["sperling_wz"][point]  # the same orbit, the same numbers
    assert float(row["max_wheel_unloading"]) == d["max_wheel_unloading"]
    assert row["criteria_source"] == "orbit harmonics"
    # without --criteria the summary keeps its columns
    code, _, _ = run_cli(capsys, "sweep", "--speeds", "100", "--transient-periods", "3", "--samples", "4",
                         "--workers", "1", "--out", str(tmp_path / "plain"), "--no-progress")
    with open(tmp_path / "plain" / "summary.csv", newline="") as fh:
        assert "sperling_wz_front" not in next(csv.reader(fh))
