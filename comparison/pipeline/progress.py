"""How much work a run has left: each task's expected cost, learned from timings, and an honest ETA.

A study's tasks differ in cost by four orders of magnitude (a quarter-model static solve against the
full wagon's Exudyn orbit), and the dearest run first, so a bar that counts tasks is wrong by an order
of magnitude for most of a run. Here the unit of progress is a task's expected wall time:

* :func:`prior_cost` -- before anything is measured: the engine's per-step cost relative to the
  compiled reference (``EngineSpec.relative_cost``) times the model's coordinates, in arbitrary units;
  the scheduler starts the dearest tasks first by the same number.
* :class:`CostEstimator` -- seconds per prior unit, learned per (engine, model, analysis) from every
  timing seen: the store's recorded ``wall_s`` of the tasks a run reuses, and each task as it
  finishes. A group with no timing yet borrows the ratio of all groups seen.
* :class:`Progress` -- the work done (finished tasks' measured times, plus the time running tasks
  have spent, up to what they are expected to take) against the work left (the expected time of the
  rest); the ETA is the work left divided by the rate at which work was done so far, which measures
  the parallelism the executor actually gave (1 for a serial run, up to the worker count, less where
  continuation chains serialise). It takes the clock as an argument, so a test can drive it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from comparison.pipeline.registry import engine_spec
from comparison.pipeline.tasks import Task
from wagon.model import dof_names


def prior_cost(task: Task) -> float:
    """A task's cost before any timing [arbitrary units]: engine step cost x model coordinates."""
    return _prior_units(task.engine, task.model)


@functools.cache
def _prior_units(engine: str, model: str) -> float:
    # cached: a layout is built to count the coordinates, and a snapshot asks for every unfinished task
    return engine_spec(engine).relative_cost * len(dof_names(model))


def cost_group(task: Task) -> tuple[str, str, str]:
    """The tasks whose costs are learned together: one engine, model kind and analysis."""
    return task.engine, task.model, task.analysis


def cost_order(tasks: Iterable[Task]) -> list[Task]:
    """``tasks`` in the order a run should start them: one probe per cost group, then dearest first.

    Dearest first bounds the wall time (the long sequential chains must not wait behind hundreds of
    cheap tasks). But the dearest tasks take minutes and occupy every worker at the start: a run
    ordered by cost alone measures nothing for its first tenth, and its first timing (one group's)
    says little about the others, whose seconds per prior unit differ tenfold. So the first ready task
    of each group (no continuation seed: it can start at once) goes first, cheapest group first, so
    that every group but the dearest is timed within seconds; this delays the long chains by the
    probes' cost, seconds of a study's minutes.
    """
    ordered = sorted(tasks, key=lambda task: -prior_cost(task))  # stable: equal priors keep their order
    probes: dict[tuple[str, str, str], Task] = {}
    for task in ordered:
        if task.seed_from is None:
            probes.setdefault(cost_group(task), task)
    first = {t.key for t in probes.values()}
    return [*sorted(probes.values(), key=prior_cost), *(t for t in ordered if t.key not in first)]


class CostEstimator:
    """Expected wall time of tasks [s], from :func:`prior_cost` scaled by the timings observed.

    Parameters
    ----------
    prior
        Cost of a task before any timing (arbitrary units; only ratios within a group matter).
    """

    def __init__(self, prior: Callable[[Task], float] = prior_cost) -> None:
        self._prior = prior
        # group -> [sum of measured seconds, sum of prior units]
        self._sums: dict[tuple[str, str, str], list[float]] = {}

    def observe(self, task: Task, wall_s: float) -> None:
        """Learn from one finished task (its measured wall time [s])."""
        if not wall_s >= 0.0:
            return  # a missing or nonsense timing teaches nothing
        sums = self._sums.setdefault(cost_group(task), [0.0, 0.0])
        sums[0] += float(wall_s)
        sums[1] += self._prior(task)

    @property
    def calibrated(self) -> bool:
        """Whether any timing has been seen (before, :meth:`expected` is in prior units, not seconds)."""
        return any(s[1] > 0.0 for s in self._sums.values())

    def prior(self, task: Task) -> float:
        """The task's cost before any timing [prior units]."""
        return self._prior(task)

    def seconds_per_unit(self, task: Task) -> float | None:
        """The learned ratio for ``task``'s group, else that of all groups, else ``None`` (nothing seen)."""
        sums = self._sums.get(cost_group(task))
        if sums is not None and sums[1] > 0.0:
            return sums[0] / sums[1]
        seconds = sum(s[0] for s in self._sums.values())
        units = sum(s[1] for s in self._sums.values())
        return seconds / units if units > 0.0 else None

    def expected(self, task: Task) -> float:
        """Expected wall time of ``task`` [s] (in prior units while nothing has been timed)."""
        ratio = self.seconds_per_unit(task)
        return self._prior(task) * (1.0 if ratio is None else ratio)


@dataclass(frozen=True)
class Snapshot:
    """Where a run stands at one moment.

    Attributes
    ----------
    fraction : float
        Work done / (work done + work left), in [0, 1].
    eta_s : float or None
        Expected seconds to the end; ``None`` until some work has been measured.
    running : tuple of str
        Labels of the tasks running now, oldest first.
    n_done, n_total : int
        Tasks finished, tasks of the run.
    """

    fraction: float
    eta_s: float | None
    running: tuple[str, ...]
    n_done: int
    n_total: int


class Progress:
    """Cost-weighted progress of the tasks of one run; see the module docstring.

    Parameters
    ----------
    tasks
        The tasks to compute (their keys must be unique).
    estimator
        What each is expected to cost; seeded by the caller with the timings it has.
    now
        The start time [s] on the clock the other calls use.
    """

    def __init__(self, tasks: Iterable[Task], estimator: CostEstimator, now: float) -> None:
        self._tasks = {t.key: t for t in tasks}
        self._estimator = estimator
        self._start = now
        self._started: dict[str, float] = {}
        self._done_s = 0.0
        self._done: set[str] = set()

    def start(self, task: Task, now: float) -> None:
        self._started[task.key] = now

    def finish(self, task: Task, now: float, wall_s: float | None = None) -> None:
        """``task`` ended: after ``wall_s`` seconds of its own work (learned from), or, with ``None``,
        after the time since :meth:`start` (a lost or failed call: counted as done, not learned)."""
        started = self._started.pop(task.key, now)
        if wall_s is None:
            self._done_s += max(now - started, 0.0)
        else:
            self._estimator.observe(task, wall_s)
            self._done_s += wall_s
        self._done.add(task.key)

    def snapshot(self, now: float) -> Snapshot:
        running = tuple(self._tasks[k].label() for k in sorted(self._started, key=self._started.__getitem__))
        n_done, n_total = len(self._done), len(self._tasks)
        if not self._estimator.calibrated:
            # expectations are still in prior units: no fraction of seconds, no ETA, can be given
            return Snapshot(0.0 if n_total else 1.0, None, running, n_done, n_total)
        # a task still running has spent at least this long: its group costs at least that much per unit
        est = self._estimator
        floor: dict[tuple[str, str, str], float] = {}
        for key, started in self._started.items():
            task = self._tasks[key]
            group = cost_group(task)
            floor[group] = max(floor.get(group, 0.0), max(now - started, 0.0) / est.prior(task))
        ratios: dict[tuple[str, str, str], float] = {}  # per group, computed once per snapshot
        done = self._done_s
        left = 0.0
        longest = 0.0  # no run ends before its longest remaining task does
        for key, task in self._tasks.items():
            if key in self._done:
                continue
            group = cost_group(task)
            if group not in ratios:
                ratios[group] = max(est.seconds_per_unit(task) or 0.0, floor.get(group, 0.0))
            expected = est.prior(task) * ratios[group]
            if key in self._started:
                spent = min(max(now - self._started[key], 0.0), expected)
                done += spent
                expected -= spent
            left += expected
            longest = max(longest, expected)
        total = done + left
        fraction = done / total if total > 0.0 else 1.0
        elapsed = now - self._start
        # work done per second of wall time: the parallelism this run actually had
        eta = max(left / (done / elapsed), longest) if elapsed > 0.0 and done > 0.0 else None
        return Snapshot(fraction, eta, running, n_done, n_total)


def format_eta(seconds: float | None) -> str:
    """``"12:34 left"`` (``"h:mm:ss left"`` past an hour), ``"estimating"`` before any measurement."""
    if seconds is None:
        return "estimating"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d} left" if h else f"{m:d}:{sec:02d} left"
