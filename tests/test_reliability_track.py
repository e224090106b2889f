"""A model kind and a track that cannot go together are refused before any task; ``track`` writes both rails.

A planar model reads one rail, the centre line: on unequal rails it once failed with a ``ValueError``
traceback while building the model (``static``), or after storing every task as an error (``compare``).
A random band the engines' stored profile cannot hold failed the same way. And ``track`` wrote the left
rail twice, so the right rail of ``paper-right-rail-flat`` read 11 mm deep where the engines see it flat.
"""

from __future__ import annotations

import csv

import pytest
from cli_helpers import one_error_line, run_cli

from wagon.parameters import load_preset
from wagon.track import checked_track


@pytest.mark.parametrize(
    "argv",
    [
        ["static", "--model", "quarter", "--preset", "paper-antiphase-rails", "--json"],
        ["simulate", "--model", "half", "--preset", "paper-right-rail-flat", "--duration", "0.1"],
        ["orbit", "--model", "half", "--set", "track.right_rail_shift_m=5.4", "--speed", "100"],
        ["ride", "--model", "quarter", "--preset", "paper-antiphase-rails", "--duration", "20"],
        ["compare", "--speeds", "100", "--models", "quarter", "--quick", "--preset", "paper-antiphase-rails",
         "--out", "x22"],
        ["sweep", "--speeds", "100", "--preset", "paper-antiphase-rails", "--out", "sw"],
    ],
    ids=lambda a: a[0],
)
def test_a_planar_model_on_unequal_rails_is_exit_2_before_any_task(argv, capsys, tmp_path, monkeypatch, no_compute):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(capsys, *argv)
    assert code == 2
    line = one_error_line(err)
    assert "error: model: the" in line and "rails differ" in line and "full" in line
    assert not list(tmp_path.rglob("results/*.json"))  # no task ran


def test_the_full_model_takes_unequal_rails():
    track = checked_track(load_preset("paper-antiphase-rails"), "full")
    assert not track.rails_identical


@pytest.mark.parametrize("band", [("0.4", "120"), ("1", "1e9")], ids=["too-short-for-the-step", "too-long"])
def test_a_random_band_the_stored_profile_cannot_hold_is_exit_2(band, capsys, no_compute):
    code, _, err = run_cli(capsys, "static", "--set", "track.kind=random", "--set",
                           f"track.band_min_wavelength_m={band[0]}", "--set", f"track.band_max_wavelength_m={band[1]}")
    assert code == 2
    assert one_error_line(err).startswith("wagon-study static: error: track.band_min_wavelength_m, "
                                          "track.band_max_wavelength_m: the band")


def test_track_writes_the_right_rail_the_engines_read(tmp_path, capsys):
    out = tmp_path / "f.csv"
    assert run_cli(capsys, "track", "--preset", "paper-right-rail-flat", "--length", "50", "--dx", "0.5",
                   "--out", str(out))[0] == 0
    with out.open() as fh:
        rows = list(csv.DictReader(fh))
    params = load_preset("paper-right-rail-flat")
    track = checked_track(params, "full")
    assert max(float(r["left_m"]) for r in rows) == pytest.approx(params.track.irregularity_depth_m, rel=1e-3)
    assert all(float(r["right_m"]) == 0.0 for r in rows)  # the flat rail
    for r in rows:  # every row is the rails the engines read, to the digit
        x = float(r["x_m"])
        assert float(r["left_m"]) == float(track.eta(x, "left"))
        assert float(r["right_m"]) == float(track.eta(x, "right"))


def test_a_length_beyond_the_row_cap_names_length(capsys, no_compute):
    code, _, err = run_cli(capsys, "track", "--length", "1e12")
    assert code == 2 and one_error_line(err).startswith("wagon-study track: error: length, dx:")
