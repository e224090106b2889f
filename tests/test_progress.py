"""The progress of a run: weighted by expected cost, and an ETA that tells the truth.

A stand-in executor runs tasks of known cost on a simulated clock: ``W`` workers take ready tasks in
list order, as :func:`comparison.pipeline.sweep.run_tasks` does, and :class:`Progress` is told what
starts and ends when. The tasks mimic the study's mix: three groups whose seconds per prior unit differ
tenfold, a few tasks of minutes among hundreds of a second, costs within a group spread by +-50 %.
"""

from __future__ import annotations

import heapq

import numpy as np
import pytest
from test_comparison_sweep_standins import RUNNER, LogisticSettings

from comparison.pipeline.progress import CostEstimator, Progress, cost_group, cost_order, format_eta, prior_cost
from comparison.pipeline.tasks import Task
from wagon.parameters import load_preset

PARAMS = load_preset("paper")
#: The ETA must be within this factor of the truth once 10 % of the run's wall time has passed (the target).
ETA_FACTOR = 1.5


#: The study's shape: (engine, model, analysis runs, seconds per prior unit). The groups' seconds per prior unit
#: (engine step cost x coordinates) span 0.1 to 2: the prior is 20x off for the full wagon's Exudyn tasks, as the
#: real one is (Exudyn's full wagon costs 14 half wagons a step, its coordinates 1.7), and each task's cost is
#: spread by +-50 % around its group's; three tasks of minutes among hundreds of a second.
GROUPS = (
    ("exudyn", "full", 3, 2.0),
    ("exudyn", "half", 40, 0.25),
    ("exudyn", "quarter", 120, 0.15),
    ("reference", "half", 120, 0.12),
    ("reference", "quarter", 400, 0.1),
)


def _tasks(rng: np.random.Generator) -> tuple[list[Task], dict[str, float]]:
    """(tasks, true cost [s] per key) of :data:`GROUPS`."""
    tasks: list[Task] = []
    cost: dict[str, float] = {}
    for engine, model, n, per_unit in GROUPS:
        for i in range(n):
            task = Task(engine=engine, model=model, kinematics="exact", params=PARAMS, speed_m_s=10.0 + i * 0.1,
                        analysis=RUNNER, settings=LogisticSettings(iterations=5))
            tasks.append(task)
            cost[task.key] = per_unit * prior_cost(task) * rng.uniform(0.5, 1.5)
    return tasks, cost


def _simulate(tasks: list[Task], cost: dict[str, float], workers: int, checkpoints=()) -> tuple[float, list]:
    """Run ``tasks`` in list order on ``workers`` simulated workers.

    Returns the run's end [s] and, for each checkpoint time, the snapshot a bar would draw then
    (the state after the last event before it).
    """
    progress = Progress(tasks, CostEstimator(), now=0.0)
    queue = list(tasks)
    ends: list[tuple[float, int, Task]] = []
    pending = sorted(checkpoints)
    snapshots = []
    clock = 0.0
    counter = 0
    while True:
        while queue and len(ends) < workers:
            task = queue.pop(0)
            progress.start(task, clock)
            heapq.heappush(ends, (clock + cost[task.key], counter, task))
            counter += 1
        if not ends:
            return clock, snapshots
        next_end = ends[0][0]
        while pending and pending[0] < next_end:
            now = pending.pop(0)
            snapshots.append((now, progress.snapshot(now)))
        clock, _, task = heapq.heappop(ends)
        progress.finish(task, clock, cost[task.key])


#: Where the ETA is checked [fraction of the run's wall time]: from the first tenth on, short of the very end
#: (where a factor of a remainder of seconds says nothing).
CHECKPOINTS = np.linspace(0.10, 0.95, 35)


@pytest.mark.parametrize("workers", [1, 2, 8])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_eta_is_within_a_factor_of_the_truth_after_the_first_tenth(workers, seed):
    tasks, cost = _tasks(np.random.default_rng(seed))
    ordered = cost_order(tasks)
    end, _ = _simulate(ordered, cost, workers)
    _, snapshots = _simulate(ordered, cost, workers, CHECKPOINTS * end)
    assert len(snapshots) == len(CHECKPOINTS)
    for now, snap in snapshots:
        truth = end - now
        assert snap.eta_s is not None, f"no ETA at {now:.0f} s of {end:.0f} s"
        assert 1 / ETA_FACTOR <= snap.eta_s / truth <= ETA_FACTOR, (now, end, snap.eta_s, truth)


def test_a_bar_counting_tasks_would_be_wrong_where_this_one_is_right():
    """The defect itself: with the dear tasks first, a task count's ETA at 10 % is off by far more than 1.5."""
    tasks, cost = _tasks(np.random.default_rng(0))
    ordered = cost_order(tasks)
    end, _ = _simulate(ordered, cost, 2)
    _, [(now, snap)] = _simulate(ordered, cost, 2, [0.1 * end])
    truth = end - now
    by_count = now / snap.n_done * (snap.n_total - snap.n_done)
    assert not 1 / ETA_FACTOR <= by_count / truth <= ETA_FACTOR
    assert 1 / ETA_FACTOR <= snap.eta_s / truth <= ETA_FACTOR


def test_cost_order_probes_each_group_first_cheapest_first_then_dearest_first():
    tasks, _ = _tasks(np.random.default_rng(0))
    ordered = cost_order(tasks)
    groups = {cost_group(t) for t in tasks}
    head = ordered[: len(groups)]
    assert {cost_group(t) for t in head} == groups
    assert [prior_cost(t) for t in head] == sorted(prior_cost(t) for t in head)
    rest = ordered[len(groups):]
    assert [prior_cost(t) for t in rest] == sorted((prior_cost(t) for t in rest), reverse=True)
    assert sorted(t.key for t in ordered) == sorted(t.key for t in tasks)


def test_estimator_learns_per_group_and_borrows_for_unseen_groups():
    tasks, _ = _tasks(np.random.default_rng(0))
    full = next(t for t in tasks if t.model == "full")
    quarter = next(t for t in tasks if t.model == "quarter" and t.engine == "reference")
    est = CostEstimator()
    assert not est.calibrated and est.seconds_per_unit(full) is None
    assert est.expected(full) == prior_cost(full)  # prior units while nothing is timed
    est.observe(full, 170.0)
    assert est.calibrated
    assert est.expected(full) == pytest.approx(170.0)
    assert est.expected(quarter) == pytest.approx(170.0 / prior_cost(full) * prior_cost(quarter))
    est.observe(quarter, 0.3)
    assert est.expected(quarter) == pytest.approx(0.3)
    est.observe(quarter, float("nan"))  # teaches nothing
    assert est.expected(quarter) == pytest.approx(0.3)


def test_running_tasks_advance_the_work_done_up_to_their_expected_cost():
    tasks, _ = _tasks(np.random.default_rng(0))
    a, b = tasks[3], tasks[4]  # two exudyn/half tasks
    est = CostEstimator()
    est.observe(a, 10.0)
    progress = Progress([a, b], est, now=0.0)
    progress.start(a, 0.0)
    progress.start(b, 0.0)
    assert progress.snapshot(5.0).fraction == pytest.approx(0.5)
    assert progress.snapshot(50.0).fraction == pytest.approx(1.0)  # capped: never past what is expected
    progress.finish(a, 12.0, None)  # lost: counted as done after the time it ran, not learned from
    assert est.expected(b) == pytest.approx(10.0)
    snap = progress.snapshot(12.0)
    assert snap.n_done == 1 and snap.running == (b.label(),)


def test_no_eta_before_any_timing_and_formatting():
    tasks, _ = _tasks(np.random.default_rng(0))
    progress = Progress(tasks[:2], CostEstimator(), now=0.0)
    progress.start(tasks[0], 0.0)
    assert progress.snapshot(30.0).eta_s is None
    assert format_eta(None) == "estimating"
    assert format_eta(75.4) == "1:15 left"
    assert format_eta(3 * 3600 + 62) == "3:01:02 left"
