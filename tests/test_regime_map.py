"""Regime maps (issue 12.3): the plan, reading a map back from the store, and ``wagon-study regime-map``.

Two speeds x two values of the empty wagon's quarter model, with short transients: seconds, not minutes.
"""

from __future__ import annotations

import csv
import dataclasses

import pytest

from comparison.pipeline.store import ResultStore
from comparison.pipeline.sweep import run_tasks
from comparison.study.regime_map import (
    DEFAULT_BIFURCATION,
    DEFAULT_LYAPUNOV,
    MISSING,
    RegimeMapSettings,
    VaryAxis,
    collect_regime_map,
    plan_regime_map,
    regime_label,
    write_regime_map_csv,
)
from reports import cli
from reports.cli_regime import CSV_NAME, PNG_NAME
from wagon.model import kmh_to_m_s
from wagon.parameters import ParameterError, load_preset

PARAMS = load_preset("empty-wagon")
SPEEDS_M_S = (100.0 / 3.6, 60.0 / 3.6)
TINY = RegimeMapSettings(
    dataclasses.replace(DEFAULT_BIFURCATION, transient_periods=20, n_samples=8, samples_per_period=8,
                        max_transient_periods=100, settle_chunk_periods=20),
    dataclasses.replace(DEFAULT_LYAPUNOV, transient_periods=2, n_periods=20),
)  # fmt: skip
TINY_ARGS = ["--max-transient-periods", "100", "--samples", "8", "--lyapunov-periods", "20"]
AXIS = VaryAxis.linspace("track.irregularity_depth_m", 0.005, 0.040, 2)


def _plan(settings=TINY):
    return plan_regime_map(
        SPEEDS_M_S, AXIS, engine="reference", model="quarter", kinematics="paper", params=PARAMS, settings=settings
    )


def test_the_plan_is_a_grid_of_cells_each_a_brute_force_and_its_seeded_exponent_and_shooting():
    plan = _plan()
    assert plan.shape == (2, 2) and plan.speeds_m_s == tuple(sorted(SPEEDS_M_S))
    assert AXIS.values == (0.005, 0.04)
    tasks = plan.tasks()
    assert len(tasks) == 12 and len({t.key for t in tasks}) == 12
    for cell in plan.cells:
        assert cell.bifurcation.params.track.irregularity_depth_m == cell.value
        assert cell.bifurcation.settings.mode == "settled"
        assert cell.lyapunov.seed_from == cell.bifurcation.key  # the exponent starts from the settled state
        assert cell.orbit.seed_from == cell.bifurcation.key  # and the shooting from where the capped run stopped
        assert (cell.value, cell.speed_m_s) == (AXIS.values[cell.i_value], plan.speeds_m_s[cell.j_speed])
    # the same plan again (as a report would make it) names the same tasks
    assert [t.key for t in _plan().tasks()] == [t.key for t in tasks]


def test_an_axis_value_that_makes_an_invalid_wagon_is_a_parameter_error():
    with pytest.raises(ParameterError, match="carbody.mass_kg"):
        plan_regime_map(SPEEDS_M_S, VaryAxis("carbody.mass_kg", (-1.0,)), engine="reference", model="quarter",
                        kinematics="paper", params=PARAMS)  # fmt: skip


@pytest.mark.integration
def test_a_map_is_read_back_from_the_store_missing_cells_first(tmp_path):
    plan = _plan()
    store = ResultStore(tmp_path)
    empty = collect_regime_map(store, plan)
    assert set(empty.grid("regime").ravel()) == {MISSING}
    report = run_tasks(plan.tasks(), store, workers=1, progress=False)
    assert report.n_computed == 12 and not report.has_failures
    rmap = collect_regime_map(store, plan)
    assert rmap.grid("regime").shape == (2, 2)
    assert MISSING not in rmap.grid("regime")
    for p in rmap.points:
        assert p.regime.startswith("period-") or p.regime in ("quasi-periodic", "chaotic", "unresolved")
        assert p.status == "success" and 20 <= p.transient_periods <= 100
        assert p.mle_per_s == p.mle_per_s  # measured (not NaN)
    rows = write_regime_map_csv(tmp_path / "map.csv", rmap)
    with open(tmp_path / "map.csv", newline="") as f:
        read = list(csv.DictReader(f))
    assert rows == len(read) == 4
    assert [float(r["track.irregularity_depth_m"]) for r in read] == [0.005, 0.005, 0.04, 0.04]
    assert [r["regime"] for r in read] == [p.regime for p in rmap.points]
    # resumable: a rerun computes nothing
    again = run_tasks(plan.tasks(), store, workers=1, progress=False)
    assert (again.n_reused, again.n_computed) == (12, 0)


def test_regime_labels():
    assert regime_label("periodic", 2) == "period-2"
    assert regime_label("quasi_periodic", 0) == "quasi-periodic"
    assert regime_label("chaotic", 0) == "chaotic"
    assert regime_label("unresolved", 0) == "unresolved"


def _argv(out, *extra):
    return ["regime-map", "--preset", "empty-wagon", "--speeds", "60,100", "--vary",
            "track.irregularity_depth_m=0.005:0.04:2", *TINY_ARGS, "--no-progress", "--out", str(out),
            *extra]  # fmt: skip


@pytest.mark.integration
def test_the_command_writes_the_map_and_resumes(tmp_path, capsys):
    out = tmp_path / "map"
    assert cli.main(_argv(out, "--workers", "1")) == 0
    first = capsys.readouterr().out
    assert "12 computed" in first
    assert (out / PNG_NAME).read_bytes().startswith(b"\x89PNG")
    with open(out / CSV_NAME, newline="") as f:
        assert len(list(csv.DictReader(f))) == 4
    assert cli.main(_argv(out, "--workers", "1")) == 0
    assert "0 computed, 12 reused" in capsys.readouterr().out


@pytest.mark.integration
def test_the_command_runs_on_a_dask_local_cluster(tmp_path, capsys):
    pytest.importorskip("distributed")
    local, dask = tmp_path / "local", tmp_path / "dask"
    assert cli.main(_argv(local, "--workers", "1")) == 0
    assert cli.main(_argv(dask, "--executor", "dask", "--workers", "2")) == 0
    assert "on dask: done: 12 tasks, 12 computed" in capsys.readouterr().out
    assert (dask / CSV_NAME).read_text() == (local / CSV_NAME).read_text()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--vary", "track.irregularity_depth_m=0.005:0.04"], "vary: expected SECTION.KEY=START:STOP:N"),
        (["--vary", "track.irregularity_dept_m=0.005:0.04:2"], "vary: track.irregularity_dept_m"),
        (["--vary", "carbody.mass_kg=-1:1e4:2"], "vary: carbody.mass_kg: expected a positive number"),
        (["--vary", "carbody.mass_kg=1e4:2e4:0"], "vary: expected a positive integer, got '0'"),
        (["--executor", "ray"], "executor: expected one of local, dask, got 'ray'"),
        (["--scheduler", "tcp://127.0.0.1:8786"], "scheduler: expected only with --executor dask"),
        (["--executor", "dask", "--scheduler", "127.0.0.1"], "scheduler: expected tcp://HOST:PORT"),
        (["--max-transient-periods", "10"], "max-transient-periods: expected at least the minimum transient"),
    ],
)
def test_bad_input_is_one_line_and_exit_2_before_computing(tmp_path, capsys, extra, message):
    out = tmp_path / "map"
    argv = _argv(out)
    if extra[0] == "--vary":
        argv[argv.index("--vary") + 1] = extra[1]
        extra = []
    if extra and extra[0] == "--executor" and "dask" in extra:
        pytest.importorskip("distributed")
    assert cli.main(argv + extra) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"wagon-study regime-map: error: {message}"), err
    assert not (out / "results").exists()


def test_an_unreachable_scheduler_is_exit_1_with_one_line(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr("comparison.pipeline.executor.DASK_CONNECT_TIMEOUT_S", 2.0)
    # port 9 (discard) on this host: nothing listens there
    assert cli.main(_argv(tmp_path / "map", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9")) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("wagon-study regime-map: error: scheduler: cannot reach tcp://127.0.0.1:9"), err


@pytest.mark.integration
def test_a_map_whose_store_lost_cells_is_incomplete_and_exits_1(tmp_path, capsys, monkeypatch):
    """Entries deleted while the map runs: the map says so, its manifest is not complete, the exit code is 1."""
    import json

    from reports import cli_regime
    from reports.outputs import MANIFEST_NAME

    real_collect = cli_regime.collect_regime_map

    def collect_after_a_loss(store: ResultStore, plan):
        store.path(plan.cells[0].bifurcation.key).unlink()  # as a user's rm during the run would
        return real_collect(store, plan)

    monkeypatch.setattr(cli_regime, "collect_regime_map", collect_after_a_loss)
    out = tmp_path / "map"
    assert cli.main(_argv(out, "--workers", "1")) == 1
    err = capsys.readouterr().err
    assert "incomplete: 1 cells have no valid stored result" in err
    assert json.loads((out / MANIFEST_NAME).read_text())["complete"] is False


def test_a_blown_up_cell_is_labelled_blowup_not_unresolved(tmp_path):
    import math

    import numpy as np
    from test_result_shapes import _brute

    from comparison.pipeline.runners import BruteForcePoint
    from comparison.pipeline.store import make_entry
    from comparison.study.regime_map import BLOWUP
    from wagon.model import Status

    plan = plan_regime_map([kmh_to_m_s(100.0)], VaryAxis("track.irregularity_depth_m", (0.01,)), engine="reference",
                           model="quarter", kinematics="paper", params=load_preset("empty-wagon"))
    store = ResultStore(tmp_path)
    message = "state magnitude 1e3 exceeds the blow-up bound 100"
    brute = dataclasses.replace(_brute(), status=Status.BLOWUP, message=message)
    point = BruteForcePoint(brute=brute, contact_loss_fraction=np.zeros(2), min_contact_force_n=math.nan,
                            max_contact_force_n=math.nan, status=Status.BLOWUP, message=message)
    store.put(make_entry(plan.cells[0].bifurcation, outcome="failed", status=Status.BLOWUP.value, message=message,
                         result=point.to_dict(), end_state=None, seed_used=False, wall_s=0.1,
                         started_utc="2026-01-01T00:00:00Z"))
    assert [p.regime for p in collect_regime_map(store, plan).points] == [BLOWUP]


@pytest.mark.integration
def test_a_slow_settling_cell_is_concluded_by_shooting_and_a_chaotic_one_is_not(tmp_path):
    """The empty wagon with the paper's car-body pitch inertia decays onto its period-1 orbit at |mu| = 0.9991:
    capped at 40 periods, the brute force has not settled and read 'unresolved'; shooting from where it stopped
    finds the stable orbit and the capped run in its linear neighbourhood. At 170 km/h on the large irregularity
    (chaotic) no route concludes a period."""
    from comparison.study.regime_map import ROUTE_BRUTE_FORCE, ROUTE_SHOOTING

    capped = RegimeMapSettings(dataclasses.replace(DEFAULT_BIFURCATION, transient_periods=20, max_transient_periods=40,
                                                   n_samples=16),
                               dataclasses.replace(DEFAULT_LYAPUNOV, n_periods=100))
    slow = load_preset("empty-wagon").replace({"carbody.pitch_inertia_kg_m2": 9.84e7})
    plan = plan_regime_map([kmh_to_m_s(160.0), kmh_to_m_s(190.0)], VaryAxis("track.irregularity_depth_m", (0.0112,)),
                           engine="reference", model="quarter", kinematics="paper", params=slow, settings=capped)
    store = ResultStore(tmp_path / "slow")
    assert not run_tasks(plan.tasks(), store, workers=1, progress=False).has_failures
    rmap = collect_regime_map(store, plan)
    assert [(p.regime, p.route, p.settled) for p in rmap.points] == [("period-1", ROUTE_SHOOTING, False)] * 2
    assert rmap.route_counts()[ROUTE_SHOOTING] == 2
    chaotic = plan_regime_map([kmh_to_m_s(170.0)], VaryAxis("track.irregularity_depth_m", (0.03,)),
                              engine="reference", model="quarter", kinematics="paper",
                              params=load_preset("empty-wagon-large-irregularity"), settings=capped)
    store = ResultStore(tmp_path / "chaotic")
    assert not run_tasks(chaotic.tasks(), store, workers=1, progress=False).has_failures  # "no orbit" is no failure
    [point] = collect_regime_map(store, chaotic).points
    assert point.route != ROUTE_SHOOTING and not point.regime.startswith("period-")
    assert point.route == (ROUTE_BRUTE_FORCE if point.regime == "chaotic" else "none")
