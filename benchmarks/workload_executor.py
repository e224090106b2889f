"""Workload 7: the same sweep on the local spawn pool and on a Dask LocalCluster (docs/architecture.md §6).

One workload of ``n_tasks`` brute-force columns of the reference quarter model (paper preset, fixed
transient, no contact re-run), each simulating the same :data:`FULL_SIMULATED_S` seconds whatever its speed
so that every task costs about the same (>= 1 s, the size the overhead target is stated for). It runs into an
empty store three times: the local pool with 2 workers, a 2-worker LocalCluster and a 1-worker LocalCluster.
The numba cache is warmed first. A LocalCluster is started once and serves many sweeps, so its start-up and
its workers' first load of the compiled kernels are timed apart; the local pool starts its processes in
every ``run_tasks`` call, so that start is part of its wall (as it is of every sweep a user runs).
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from benchmarks.core import Row, Target, ratio_or_none
from wagon.units import kmh_to_m_s

if TYPE_CHECKING:
    from benchmarks.workloads import Scale

#: Overhead target: the Dask sweep's wall at most 10 % above the local pool's, for tasks of >= 1 s.
TARGET_OVERHEAD_RATIO = 1.10

#: Workers of the compared executors.
WORKERS = 2


@dataclass(frozen=True)
class ExecutorSize:
    """Tasks of the workload and the simulated time of each [s]."""

    n_tasks: int
    simulated_s: float


#: Full: 40 tasks of 400 s simulated each (~1-1.5 s of the reference RK4 at 1e-4 s per task, measured
#: ~2.6 ms per simulated second on the quarter model). Smoke: 4 short tasks, to check that it runs.
SIZES = {"full": ExecutorSize(40, 400.0), "smoke": ExecutorSize(4, 5.0)}

#: Speeds of the tasks [km/h]: the paper's range.
SPEED_RANGE_KMH = (40.0, 300.0)


def _tasks(size: ExecutorSize):
    from comparison.pipeline.runners import BifurcationSettings
    from comparison.pipeline.tasks import Task
    from wagon.parameters import load_preset
    from wagon.track import forcing_period_s

    params = load_preset("paper")
    tasks = []
    for v_kmh in np.linspace(*SPEED_RANGE_KMH, size.n_tasks):
        speed = kmh_to_m_s(v_kmh)
        periods = max(1, math.ceil(size.simulated_s / forcing_period_s(params, speed)))
        settings = BifurcationSettings(
            mode="fixed", transient_periods=periods, n_samples=4, samples_per_period=4, contact=False
        )
        tasks.append(Task("reference", "quarter", "paper", params, speed, "bifurcation", settings))
    return tasks


def _sweep(tasks, **how) -> tuple[float, float, int]:
    """(wall [s], mean task wall [s], tasks ok) of ``run_tasks`` into an empty store."""
    from comparison.pipeline.store import ResultStore
    from comparison.pipeline.sweep import run_tasks

    with tempfile.TemporaryDirectory(prefix="wagon-bench-executor-") as tmp:
        store = ResultStore(tmp)
        t0 = time.perf_counter()
        report = run_tasks(tasks, store, progress=False, **how)
        wall = time.perf_counter() - t0
        task_walls = [store.get(t.key).wall_s for t in tasks]
    return wall, float(np.mean(task_walls)), report.n_computed - report.n_failed - report.n_errors


def workload_executor(scale: Scale) -> list[Row]:
    """Local pool vs Dask LocalCluster on the same tasks: overhead and 1- vs 2-worker speed-up."""
    from benchmarks.workloads import _warm_reference
    from comparison.pipeline.executor import DaskExecutor, dask_available

    size = SIZES[scale.name]
    tasks = _tasks(size)
    n = len(tasks)
    label = f"7 executors, {n} tasks"
    if not dask_available():
        return [
            Row(workload=f"{label}: Dask / local pool wall", unit="s", baseline=None, baseline_label="", ours=None,
                ours_label="", ratio=None, ratio_meaning="", target=None,
                notes="not available: dask is not installed (pip install -e '.[dask]')")
        ]  # fmt: skip
    _warm_reference()
    local, local_task, ok_local = _sweep(tasks, workers=WORKERS)
    t0 = time.perf_counter()
    with DaskExecutor(workers=WORKERS) as executor:
        executor.run_on_every_worker(_warm_reference)
        startup2 = time.perf_counter() - t0
        dask2, dask_task, ok_dask2 = _sweep(tasks, executor=executor)
    t0 = time.perf_counter()
    with DaskExecutor(workers=1) as executor:
        executor.run_on_every_worker(_warm_reference)
        startup1 = time.perf_counter() - t0
        dask1, _, ok_dask1 = _sweep(tasks, executor=executor)
    overhead_per_task = (dask2 - local) * WORKERS / n
    common = (
        f"{n} brute-force columns of the reference quarter model (paper preset), {size.simulated_s:g} s simulated "
        f"each, {SPEED_RANGE_KMH[0]:g}-{SPEED_RANGE_KMH[1]:g} km/h, empty store each time; mean task wall "
        f"{local_task:.2f} s (local pool), {dask_task:.2f} s (Dask); ok {ok_local}, {ok_dask2}, {ok_dask1} of {n}. "
        f"LocalCluster start-up with its workers' kernel load (not in the walls): {startup2:.1f} s with 2 "
        f"workers, {startup1:.1f} s with 1; the local pool's process start is in its wall."
    )
    return [
        Row(
            workload=f"{label}: Dask / local pool wall, {WORKERS} workers",
            unit="s",
            baseline=local,
            baseline_label=f"local spawn pool, {WORKERS} workers",
            ours=dask2,
            ours_label=f"Dask LocalCluster, {WORKERS} workers",
            ratio=ratio_or_none(dask2, local),
            ratio_meaning="Dask wall / local pool wall (1.0: no overhead)",
            target=Target("ratio", "<=", TARGET_OVERHEAD_RATIO, f"<= {TARGET_OVERHEAD_RATIO:g}x (tasks >= 1 s)"),
            notes=f"Overhead per task {overhead_per_task * 1e3:+.0f} ms of worker time. {common} "
            "On a machine shared with other jobs the second core is not fully ours.",
        ),
        Row(
            workload=f"{label}: Dask 1 vs {WORKERS} workers",
            unit="s",
            baseline=dask1,
            baseline_label="Dask LocalCluster, 1 worker",
            ours=dask2,
            ours_label=f"Dask LocalCluster, {WORKERS} workers",
            ratio=ratio_or_none(dask1, dask2),
            ratio_meaning=f"1-worker / {WORKERS}-worker wall (speed-up)",
            target=None,
            notes=common,
        ),
    ]
