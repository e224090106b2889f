"""Sweep executor: failures recorded, chains seeded from the store, resume after SIGKILL, 1 vs 2 workers."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from test_comparison_sweep_standins import RUNNER, LogisticSettings, logistic_samples

from comparison.pipeline.store import ResultStore
from comparison.pipeline.sweep import run_tasks
from comparison.pipeline.tasks import Task, speed_chain, unique_tasks
from wagon.parameters import load_preset

PARAMS = load_preset("paper")
SPEEDS = [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]
HERE = Path(__file__).resolve().parent


def _chain(settings: LogisticSettings, direction="forward", seeded=True, speeds=SPEEDS) -> list[Task]:
    return speed_chain(
        speeds,
        engine="reference",
        model="quarter",
        kinematics="paper",
        params=PARAMS,
        analysis=RUNNER,
        settings=settings,
        direction=direction,
        seeded=seeded,
    )


def _results(store: ResultStore, tasks) -> dict[str, dict]:
    return {t.key: store.get(t.key).result for t in tasks}


def test_chain_seeds_each_speed_from_the_stored_previous_end_state(tmp_path):
    settings = LogisticSettings(iterations=7)
    tasks = _chain(settings)
    store = ResultStore(tmp_path)
    report = run_tasks(tasks, store, workers=1, progress=False)
    assert report.n_computed == len(SPEEDS) and not report.failures
    # independent computation: the same recursion carried by hand from speed to speed
    x = settings.x0
    for task in tasks:
        expected = logistic_samples(3.0 + task.speed_m_s / 100.0, x, settings.iterations)
        entry = store.get(task.key)
        assert entry.result["samples"] == expected  # bit-identical: same operations in the same order
        assert entry.seed_used == (task.seed_from is not None)
        x = expected[-1]


def test_failing_tasks_are_recorded_and_the_sweep_goes_on(tmp_path):
    settings = LogisticSettings(iterations=5, raise_at=(20.0,), blowup_at=(40.0,))
    tasks = _chain(settings, seeded=False)
    store = ResultStore(tmp_path)
    report = run_tasks(tasks, store, workers=1, progress=False)
    assert (report.n_computed, report.n_failed, report.n_errors) == (6, 1, 1)
    by_speed = {t.speed_m_s: store.get(t.key) for t in tasks}
    assert by_speed[20.0].outcome == "error" and "stand-in failure at 20.0 m/s" in by_speed[20.0].message
    assert by_speed[40.0].outcome == "failed" and by_speed[40.0].status == "blowup"
    assert by_speed[40.0].message == "stand-in blow-up"
    assert all(by_speed[v].ok for v in (10.0, 30.0, 50.0, 60.0))
    # a rerun reuses the blow-up (a result) and retries the exception (it says nothing about the wagon)
    again = run_tasks(tasks, store, workers=1, progress=False)
    assert (again.n_reused, again.n_computed, again.n_errors) == (5, 1, 1)


def test_a_seed_from_a_failed_task_falls_back_to_the_unseeded_start(tmp_path):
    settings = LogisticSettings(iterations=4, blowup_at=(20.0,))
    tasks = _chain(settings, speeds=[10.0, 20.0, 30.0])
    store = ResultStore(tmp_path)
    run_tasks(tasks, store, workers=1, progress=False)
    third = store.get(tasks[2].key)
    assert not third.seed_used
    assert third.result["samples"] == logistic_samples(3.3, settings.x0, 4)


@pytest.mark.integration
def test_one_and_two_workers_give_identical_results(tmp_path):
    settings = LogisticSettings(iterations=20)
    # a forward and a backward chain run side by side, with the unseeded points beside them
    tasks = unique_tasks(_chain(settings) + _chain(settings, "backward") + _chain(settings, seeded=False))
    # the head of each chain is unseeded, so it is the same task as the unseeded point at its speed
    assert len(tasks) == 3 * len(SPEEDS) - 2
    serial, parallel = ResultStore(tmp_path / "one"), ResultStore(tmp_path / "two")
    r1 = run_tasks(tasks, serial, workers=1, progress=False)
    r2 = run_tasks(tasks, parallel, workers=2, progress=False)
    assert r1.n_computed == r2.n_computed == len(tasks)
    assert _results(serial, tasks) == _results(parallel, tasks)


_SWEEP_SCRIPT = textwrap.dedent(
    """
    import sys
    from comparison.pipeline.store import ResultStore
    from comparison.pipeline.sweep import run_tasks
    from test_comparison_sweep import _chain
    from test_comparison_sweep_standins import LogisticSettings

    tasks = _chain(LogisticSettings(iterations=30, sleep_s=float(sys.argv[2])))
    run_tasks(tasks, ResultStore(sys.argv[1]), workers=1, progress=False)
    """
)


@pytest.mark.integration
def test_sigkilled_sweep_resumes_to_the_same_points_as_an_uninterrupted_one(tmp_path):
    # sleep 0.4 s per point: long enough to kill between points, short enough for the default suite
    sleep_s = 0.4
    killed = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen(
        [sys.executable, "-c", _SWEEP_SCRIPT, str(killed), str(sleep_s)], env=env, start_new_session=True
    )
    results_dir = killed / "results"
    deadline = time.monotonic() + 60.0
    try:
        while time.monotonic() < deadline:
            if results_dir.is_dir() and len(list(results_dir.glob("*.json"))) >= 2:
                break
            assert proc.poll() is None, "the sweep ended before it could be interrupted"
            time.sleep(0.02)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    stored = len(list(results_dir.glob("*.json")))
    assert 2 <= stored < len(SPEEDS), "the kill should land halfway"

    settings = LogisticSettings(iterations=30, sleep_s=sleep_s)
    tasks = _chain(settings)
    resumed = run_tasks(tasks, ResultStore(killed), workers=1, progress=False)
    assert resumed.n_reused == stored and resumed.n_computed == len(SPEEDS) - stored

    fresh_settings = LogisticSettings(iterations=30, sleep_s=0.0)
    fresh_tasks = _chain(fresh_settings)
    fresh = ResultStore(tmp_path / "fresh")
    run_tasks(fresh_tasks, fresh, workers=1, progress=False)
    assert [r["samples"] for r in _results(ResultStore(killed), tasks).values()] == [
        r["samples"] for r in _results(fresh, fresh_tasks).values()
    ]


@pytest.mark.parametrize("workers", [0, -1])
def test_workers_must_be_positive(tmp_path, workers):
    with pytest.raises(ValueError, match="workers"):
        run_tasks(_chain(LogisticSettings()), ResultStore(tmp_path), workers=workers, progress=False)


def test_plan_speed_sweep_builds_chains_and_shares_unseeded_tasks():
    from comparison.pipeline.runners import BifurcationSettings, LyapunovSettings, OrbitSettings
    from comparison.pipeline.sweep import plan_speed_sweep

    speeds = [20.0, 25.0, 30.0]
    kw = dict(engine="reference", model="quarter", kinematics="paper", params=PARAMS, bifurcation=BifurcationSettings())
    points, tasks = plan_speed_sweep(
        speeds, lyapunov=LyapunovSettings(), orbit=OrbitSettings(), continuation="both", **kw
    )
    assert [(p.direction, p.bifurcation.speed_m_s) for p in points] == [
        ("forward", 20.0), ("forward", 25.0), ("forward", 30.0),
        ("backward", 30.0), ("backward", 25.0), ("backward", 20.0),
    ]  # fmt: skip
    fwd, back = points[:3], points[3:]
    assert fwd[1].bifurcation.seed_from == fwd[0].bifurcation.key and fwd[1].orbit.seed_from == fwd[0].orbit.key
    assert back[1].bifurcation.seed_from == back[0].bifurcation.key
    # Lyapunov tasks are unseeded and shared by both chains; chain heads are unseeded tasks too
    assert fwd[0].lyapunov is back[2].lyapunov and fwd[0].lyapunov.seed_from is None
    # 2 chains x 3 speeds x (bifurcation + orbit) + 3 Lyapunov tasks, all keys distinct
    assert len(tasks) == len({t.key for t in tasks}) == 2 * 3 * 2 + 3
    off_points, off_tasks = plan_speed_sweep(speeds, continuation="off", **kw)
    assert all(p.direction == "none" and p.bifurcation.seed_from is None for p in off_points)
    assert len(off_tasks) == 3
    with pytest.raises(ValueError, match="continuation"):
        plan_speed_sweep(speeds, continuation="sideways", **kw)
