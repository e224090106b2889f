"""``wagon-study compare`` at a chaotic speed: two exact engines' records part after the predictability horizon.

On the large irregularity at 170 km/h the motion is chaotic (MLE about 5.5 1/s): a point-by-point comparison of
the engines' records once FAILED there, whatever their accuracy. The time-history row is now compared up to the
horizon ln(tol / initial difference) / MLE, or N/A with that reason where the record starts after it; every
engine row of the contact-loss case is then PASS or N/A (measured: 3 min on 2 cores, hence the slow tier).
"""

from __future__ import annotations

import csv

import pytest

from reports import cli


@pytest.mark.slow
def test_compare_at_a_chaotic_speed_has_no_failing_engine_row(tmp_path, capsys):
    out = tmp_path / "cmp"
    code = cli.main(["compare", "--preset", "empty-wagon-large-irregularity", "--models", "quarter",
                     "--speeds", "60,170", "--out", str(out), "--no-progress"])
    capsys.readouterr()
    with (out / "metrics.csv").open(encoding="utf-8") as fh:
        rows = [r for r in csv.DictReader(fh) if r["comparison"] == "engine:exudyn"]
    assert code == 0
    assert [r for r in rows if r["verdict"] not in ("pass", "n/a")] == []
    [chaotic] = [r for r in rows if r["analysis"] == "time_history" and float(r["speed_kmh"]) == 170.0]
    assert chaotic["verdict"] == "n/a" and "predictability horizon" in chaotic["detail"]
    [periodic] = [r for r in rows if r["analysis"] == "time_history" and float(r["speed_kmh"]) == 60.0]
    assert periodic["verdict"] == "pass"
