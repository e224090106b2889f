"""The benchmark script runs and writes the documented table/JSON (structure only, never times)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from benchmarks.baseline import PlainRhs
from benchmarks.core import Row, Target, Verdict
from benchmarks.run import parse_only
from benchmarks.workloads import WORKLOADS
from comparison.pipeline.registry import build_model
from wagon.parameters import load_preset

ROW_KEYS = {"workload", "unit", "baseline", "baseline_label", "ours", "ours_label", "ratio", "ratio_meaning",
            "target", "notes", "condition_met", "verdict"}
VERDICTS = {v.value for v in Verdict}


def _row(ours, ratio, target, condition_met=True):
    return Row("w", "s", None, "", ours, "", ratio, "", target, condition_met=condition_met)


def test_verdicts_follow_the_target():
    at_most = Target("ours", "<=", 10.0, "<= 10 s")
    at_least = Target("ratio", ">=", 100.0, ">= 100x")
    assert _row(10.0, None, at_most).verdict is Verdict.MET
    assert _row(10.5, None, at_most).verdict is Verdict.NOT_MET
    assert _row(1.0, 99.0, at_least).verdict is Verdict.NOT_MET
    assert _row(1.0, 100.0, at_least).verdict is Verdict.MET
    # a failed side condition (accuracy) turns a met ratio into not met
    assert _row(1.0, 150.0, at_least, condition_met=False).verdict is Verdict.NOT_MET
    assert _row(None, None, at_most).verdict is Verdict.NOT_AVAILABLE
    assert _row(1.0, None, None).verdict is Verdict.RECORD


def test_only_option_is_checked():
    assert parse_only("3,1,3") == [1, 3]
    for bad in ("99", "x", ""):
        with pytest.raises(Exception):  # noqa: B017 - argparse.ArgumentTypeError, re-raised by argparse as usage
            parse_only(bad)


@pytest.mark.integration
def test_plain_python_baseline_rhs_equals_the_compiled_reference():
    """The baseline's RHS is an independent transcription of Eq. (1); it must give the reference's f(t, y)."""
    params = load_preset("paper")
    model = build_model("reference", params, "quarter", kinematics="paper")
    speed = 150.0 / 3.6
    rng = np.random.default_rng(6)
    y_static = model.static_equilibrium().state()
    rhs = PlainRhs(params, "quarter", speed)
    # t past the rear wheel's entry, states around equilibrium with wheel compressions both open and closed
    for t in (0.05, 0.4, 1.3):
        y = y_static + rng.normal(scale=[1e-3] * 6 + [1e-2] * 6)
        expected = model.rhs(t, y, speed)
        # 1e-9 relative: the two differ only in summation order (dense vs sparse products)
        np.testing.assert_allclose(rhs(t, y), expected, rtol=1e-9, atol=1e-9 * np.max(np.abs(expected)))


#: Seconds after which the smoke run is taken to hang [s].
SMOKE_HANG_BOUND_S = 1200


@pytest.mark.slow
def test_smoke_run_writes_table_and_json(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks", "--smoke", "--out", str(out)],
        # a bound on a hang, not a timed assertion: the slow tier runs it beside the main job, where the smoke
        # run took over the earlier 240 s (its workload 1 alone 108 s on cores shared with other work)
        capture_output=True, text=True, timeout=SMOKE_HANG_BOUND_S, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    header = proc.stdout.splitlines()[0].split()
    assert header[:6] == ["workload", "baseline", "ours", "ratio", "target", "met"]
    doc = json.loads(out.read_text())
    assert doc["scale"] == "smoke"
    assert [w["number"] for w in doc["workloads"]] == sorted(WORKLOADS)
    for w in doc["workloads"]:
        assert set(w["peak_memory"]) == {"self_mib", "children_mib"}
        assert w["rows"], w["name"]
        for row in w["rows"]:
            assert set(row) == ROW_KEYS
            assert row["verdict"] in VERDICTS
            # a workload that raised shows up as an 'error:' row; the smoke run must have none
            assert not row["notes"].startswith("error"), row["notes"]
            assert row["workload"] in proc.stdout


def test_bench_is_a_wagon_study_subcommand():
    from reports.cli import build_parser

    args = build_parser().parse_args(["bench", "--smoke", "--only", "3", "--out", "x.json"])
    assert args.smoke and args.only == [3] and args.out == "x.json"


@pytest.mark.integration
def test_kink_stepping_separates_the_integrator_from_the_engines():
    """``python -m benchmarks.kink_stepping`` at the study's step: stepping across the flange's kinks moves the
    bogie cycle's multipliers by far more than an engine's tolerance, while every engine meets the reference that
    steps as it does to within it (measured 6.6e-3 against 4e-9 and 2e-8)."""
    from benchmarks.kink_stepping import kink_rows
    from comparison.pipeline.registry import BASELINE_ENGINE, engine_names, engine_spec

    (row,) = kink_rows((1.0e-4,))
    assert row.located_vs_first.multipliers == 0.0
    assert row.stepped_vs_located.multipliers > 1e-4 and row.stepped_trivial_error > 1e-4
    assert set(row.engines) == {e for e in engine_names() if e != BASELINE_ENGINE}
    for engine, apart in row.engines.items():
        assert apart.multipliers <= engine_spec(engine).tolerances.floquet, engine
        assert apart.period_rel <= engine_spec(engine).tolerances.orbit, engine
