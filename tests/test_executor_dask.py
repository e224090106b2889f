"""The Dask executor on a LocalCluster bound to 127.0.0.1 (issue 12.2).

* results bit-identical to the local spawn pool (stand-in chains and two seeded speeds of the reference model);
* a task that raises is recorded as an error, the rest go on;
* a worker process killed mid-sweep: the sweep finishes, every point present once and valid;
* the client killed mid-sweep: its cluster's workers die with it, and a rerun resumes from the store.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

#: Dask clusters of real worker processes, killed mid-run.
pytestmark = pytest.mark.integration

pytest.importorskip("distributed")

from test_comparison_sweep import SPEEDS, _chain  # noqa: E402
from test_comparison_sweep_standins import LogisticSettings, logistic_samples  # noqa: E402
from test_reliability_store import _alive, _descendants  # noqa: E402

from comparison.pipeline.executor import DaskExecutor, open_executor  # noqa: E402
from comparison.pipeline.runners import BifurcationSettings  # noqa: E402
from comparison.pipeline.store import ResultStore  # noqa: E402
from comparison.pipeline.sweep import run_tasks  # noqa: E402
from comparison.pipeline.tasks import speed_chain, unique_tasks  # noqa: E402
from wagon.parameters import load_preset  # noqa: E402

HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def dask2():
    """One 2-worker LocalCluster for the tests that leave it intact."""
    with DaskExecutor(workers=2) as executor:
        yield executor


def _entries(store: ResultStore, tasks) -> dict[str, tuple]:
    out = {}
    for t in tasks:
        e = store.get(t.key)
        out[t.key] = (e.outcome, e.result, None if e.end_state is None else e.end_state.tolist(), e.seed_used)
    return out


def test_dask_gives_bit_identical_results_to_the_local_pool(tmp_path, dask2):
    settings = LogisticSettings(iterations=20)
    tasks = unique_tasks(_chain(settings) + _chain(settings, "backward") + _chain(settings, seeded=False))
    # two seeded speeds of the reference quarter model, a few periods each: real numerics, not a stand-in
    tasks += speed_chain(
        [25.0, 30.0], engine="reference", model="quarter", kinematics="paper", params=load_preset("empty-wagon"),
        analysis="bifurcation",
        settings=BifurcationSettings(transient_periods=5, n_samples=4, samples_per_period=8, contact=False),
    )  # fmt: skip
    local, dask = ResultStore(tmp_path / "local"), ResultStore(tmp_path / "dask")
    r_local = run_tasks(tasks, local, workers=2, progress=False)
    r_dask = run_tasks(tasks, dask, executor=dask2, progress=False)
    assert r_local.n_computed == r_dask.n_computed == len(tasks)
    assert not r_local.has_failures and not r_dask.has_failures
    assert _entries(dask, tasks) == _entries(local, tasks)
    assert store_files(dask) == len(tasks)


def store_files(store: ResultStore) -> int:
    return len(list(store.results_dir.glob("*.json")))


def test_a_task_that_raises_is_recorded_and_the_rest_go_on(tmp_path, dask2):
    settings = LogisticSettings(iterations=5, raise_at=(20.0,), blowup_at=(40.0,))
    tasks = _chain(settings, seeded=False)
    store = ResultStore(tmp_path)
    report = run_tasks(tasks, store, executor=dask2, progress=False)
    assert (report.n_computed, report.n_failed, report.n_errors) == (6, 1, 1)
    by_speed = {t.speed_m_s: store.get(t.key) for t in tasks}
    assert by_speed[20.0].outcome == "error" and "stand-in failure at 20.0 m/s" in by_speed[20.0].message
    assert by_speed[40.0].outcome == "failed" and by_speed[40.0].status == "blowup"
    assert all(by_speed[v].ok for v in (10.0, 30.0, 50.0, 60.0))


def test_the_executor_choice_is_not_part_of_the_task_key(tmp_path, dask2):
    tasks = _chain(LogisticSettings(iterations=5))
    store = ResultStore(tmp_path)
    run_tasks(tasks, store, workers=1, progress=False)
    again = run_tasks(tasks, store, executor=dask2, progress=False)
    assert (again.n_reused, again.n_computed) == (len(tasks), 0)


def test_workers_and_executor_are_not_given_together(tmp_path, dask2):
    with pytest.raises(ValueError, match="^workers: "):
        run_tasks(_chain(LogisticSettings()), ResultStore(tmp_path), workers=2, executor=dask2, progress=False)
    with pytest.raises(ValueError, match="^workers: "):
        DaskExecutor("tcp://127.0.0.1:8786", workers=2)
    with pytest.raises(ValueError, match="^scheduler: expected tcp://HOST:PORT"):
        DaskExecutor("127.0.0.1")
    with pytest.raises(ValueError, match="^executor: expected one of local, dask"):
        open_executor("ray")


def test_a_worker_killed_mid_sweep_costs_only_its_task(tmp_path):
    # 0.3 s per point, 2 workers: a seeded chain beside unseeded points, a worker killed while busy
    chain_settings = LogisticSettings(iterations=10, sleep_s=0.3)
    tasks = unique_tasks(_chain(chain_settings) + _chain(LogisticSettings(iterations=11, sleep_s=0.3), seeded=False))
    store = ResultStore(tmp_path)
    killed: list[int] = []
    with DaskExecutor(workers=2) as executor:
        victim = sorted(executor.worker_pids().values())[0]

        def kill_when_two_are_stored() -> None:
            deadline = time.monotonic() + 60.0
            while store_files(store) < 2 and time.monotonic() < deadline:
                time.sleep(0.02)
            time.sleep(0.1)  # both workers are inside a task now
            os.kill(victim, signal.SIGKILL)  # that worker process only
            killed.append(victim)

        killer = threading.Thread(target=kill_when_two_are_stored, daemon=True)
        killer.start()
        report = run_tasks(tasks, store, executor=executor, progress=False)
        killer.join(timeout=60)
        assert killed == [victim] and victim not in executor.worker_pids().values()
    assert (report.n_computed, report.n_errors, report.n_failed) == (len(tasks), 0, 0)
    assert store_files(store) == len(tasks)  # every point once: no duplicate, no stray file
    x = chain_settings.x0
    for task in tasks[: len(SPEEDS)]:  # the chain, in its order, each seeded by the stored previous point
        expected = logistic_samples(3.0 + task.speed_m_s / 100.0, x, chain_settings.iterations)
        assert store.get(task.key).result["samples"] == expected
        x = expected[-1]
    assert all(store.get(t.key).ok for t in tasks)


_CLIENT_SCRIPT = textwrap.dedent(
    """
    import sys
    from comparison.pipeline.executor import DaskExecutor
    from comparison.pipeline.store import ResultStore
    from comparison.pipeline.sweep import run_tasks
    from test_executor_dask import _resume_tasks

    if __name__ == "__main__":
        with DaskExecutor(workers=2) as executor:
            run_tasks(_resume_tasks(0.4), ResultStore(sys.argv[1]), executor=executor, progress=False)
    """
)


def _resume_tasks(sleep_s: float):
    return _chain(LogisticSettings(iterations=30, sleep_s=sleep_s))


def test_a_killed_client_takes_its_cluster_with_it_and_a_rerun_resumes(tmp_path, dask2):
    store_dir = tmp_path / "store"
    script = tmp_path / "client.py"
    script.write_text(_CLIENT_SCRIPT)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen([sys.executable, str(script), str(store_dir)], env=env, start_new_session=True)
    children: set[int] = set()
    try:
        deadline = time.monotonic() + 90.0
        while time.monotonic() < deadline:
            assert proc.poll() is None, "the sweep ended before it could be killed"
            children |= _descendants(proc.pid)
            if (store_dir / "results").is_dir() and store_files(ResultStore(store_dir)) >= 2:
                break
            time.sleep(0.02)
        children |= _descendants(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)  # the client only, not its process group
        proc.wait(timeout=30)
        deadline = time.monotonic() + 20.0
        while any(_alive(p) for p in children) and time.monotonic() < deadline:
            time.sleep(0.05)
        alive = {p for p in children if _alive(p)}
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        for pid in children:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
    assert len(children) >= 2, "the LocalCluster's worker processes were not seen"
    assert not alive, f"worker processes outlived the client: {sorted(alive)}"
    store = ResultStore(store_dir)
    stored = store_files(store)
    assert 2 <= stored < len(SPEEDS), "the kill should land halfway"
    tasks = _resume_tasks(0.4)
    resumed = run_tasks(tasks, store, executor=dask2, progress=False)
    assert (resumed.n_reused, resumed.n_computed, resumed.n_errors) == (stored, len(SPEEDS) - stored, 0)
    fresh_tasks = _resume_tasks(0.0)
    fresh = ResultStore(tmp_path / "fresh")
    run_tasks(fresh_tasks, fresh, workers=1, progress=False)
    resumed_samples = [store.get(t.key).result["samples"] for t in tasks]
    assert resumed_samples == [fresh.get(t.key).result["samples"] for t in fresh_tasks]


def test_a_port_that_speaks_another_protocol_is_one_line_within_the_timeout(monkeypatch):
    """An HTTP server accepts the connection and never answers as Dask would: once, the client waited forever."""
    import socket

    from comparison.pipeline import executor as executor_module
    from comparison.pipeline.executor import ExecutorLost

    monkeypatch.setattr(executor_module, "DASK_CONNECT_TIMEOUT_S", 2.0)
    monkeypatch.setattr(executor_module, "DASK_HANDSHAKE_GRACE_S", 1.0)
    with socket.socket() as silent:  # listens (the kernel completes the TCP handshake) and never says a word
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)
        port = silent.getsockname()[1]
        start = time.monotonic()
        with pytest.raises(ExecutorLost, match=f"scheduler: tcp://127.0.0.1:{port}"):
            DaskExecutor(scheduler=f"tcp://127.0.0.1:{port}")
        assert time.monotonic() - start < 30.0
