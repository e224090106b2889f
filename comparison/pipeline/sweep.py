"""Run a list of tasks on an executor, writing each finished task to the store at once.

Scheduling. A task whose ``seed_from`` names another task of the same run
waits until that one is stored; everything else is independent. So a
continuation chain (forward or backward along speed) runs sequentially, in
its order, on whichever workers, while different chains (engines, models,
directions) and unseeded tasks run side by side. The seed is always read
back from the store (by this process, which hands it to the worker with the
task), never passed on in memory from the predecessor's computation, so an
interrupted and resumed sweep computes every point from exactly the same
inputs as an uninterrupted one, and 1 or N workers, or a Dask cluster, give
the same results.

Executors (:mod:`comparison.pipeline.executor`). The default is a local ``spawn``
process pool of ``workers`` processes, or this process for ``workers=1``
(same code path, no pool; what a debugger wants). ``executor=`` takes any
other :class:`~comparison.pipeline.executor.Executor`, e.g. a Dask cluster. The
worker computes the entry (:func:`compute_entry`) and returns it; this
process checks it and writes it atomically as it arrives (see the executor
module for why the client, not the worker, writes). Workers of the local
pool die with the process that started it, however that one ends.

Failures. A runner that raises or returns a non-success status is stored
(outcome ``error`` or ``failed``, with its reason) and the sweep goes on; so
is a task lost with its worker (outcome ``error``). On Ctrl-C (and on
SIGTERM once the program called :func:`interrupt_on_sigterm`) the executor
is stopped, running tasks included; every finished point is already on
disk, and a rerun resumes. A lost executor (a Dask scheduler gone) stops the
run the same way and raises :class:`~comparison.pipeline.executor.ExecutorLost`.
Entries with outcome ``error`` are recomputed on a rerun by default (an
exception says something about the code or the machine, not the wagon);
``ok`` and ``failed`` entries are reused, and a reused failure is still a
failure of the sweep (:attr:`SweepReport.has_failures`).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import signal
import sys
import threading
import time
import traceback
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from comparison.dynamics.orbits import BifurcationBracket, bracket_bifurcations
from comparison.dynamics.results import OrbitResult
from comparison.pipeline.executor import Executor, ExecutorLost, LocalPoolExecutor, SerialExecutor, default_workers
from comparison.pipeline.progress import CostEstimator, Progress, format_eta
from comparison.pipeline.runners import (
    LOCATE_SPEED_TOL_M_S,
    BifurcationSettings,
    LocateSettings,
    LyapunovSettings,
    OrbitPoint,
    OrbitSettings,
)
from comparison.pipeline.store import CorruptEntryWarning, ResultStore, StoredEntry, make_entry, utc_now
from comparison.pipeline.tasks import Task, TaskOutput, sha256_key, speed_chain, unique_tasks
from wagon.model import SolverSettings, Status
from wagon.parameters import WagonParameters


@dataclass(frozen=True)
class TaskReport:
    """What the scheduler learns from one finished task (the entry itself is on disk)."""

    key: str
    label: str
    outcome: str
    message: str
    wall_s: float

    @classmethod
    def of(cls, entry: StoredEntry) -> TaskReport:
        return cls(entry.key, entry.label, entry.outcome, entry.message, entry.wall_s)

@dataclass(frozen=True)
class SweepReport:
    """Summary of one :func:`run_tasks` call.

    Attributes
    ----------
    keys : tuple of str
        Keys of the (deduplicated) tasks, in the order given.
    n_reused : int
        Tasks found valid in the store and not recomputed.
    n_reused_failed : int
        Of the reused ones: entries whose outcome is not ``ok`` (a stored failure, or a
        stored error when ``retry_errors`` is off).
    n_computed : int
        Tasks computed by this call (any outcome).
    n_failed, n_errors : int
        Of the computed ones: non-success status, exception.
    n_corrupt : int
        Store entries found corrupt (reported, then recomputed).
    interrupted : bool
        True when Ctrl-C stopped the run; finished points are stored.
    wall_s : float
        Wall time of the call [s].
    failures : tuple of TaskReport
        The failed and errored tasks of this call, with their reasons.
    """

    keys: tuple[str, ...]
    n_reused: int
    n_reused_failed: int
    n_computed: int
    n_failed: int
    n_errors: int
    n_corrupt: int
    interrupted: bool
    wall_s: float
    failures: tuple[TaskReport, ...]

    @property
    def has_failures(self) -> bool:
        """Some task of the run is not ``ok``: computed now (failed or error) or reused from the store."""
        return self.n_failed + self.n_errors + self.n_reused_failed > 0

    def one_line(self) -> str:
        state = "interrupted" if self.interrupted else "done"
        return (
            f"{state}: {len(self.keys)} tasks, {self.n_computed} computed, {self.n_reused} reused "
            f"({self.n_reused_failed} failed); of the computed: {self.n_failed} failed, {self.n_errors} errors; "
            f"{self.n_corrupt} corrupt entries recomputed; {self.wall_s:.1f} s wall"
        )


def _raise_keyboard_interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def interrupt_on_sigterm() -> None:
    """Make SIGTERM stop this process the way Ctrl-C does (``KeyboardInterrupt``).

    A sweep then stops its workers, keeps every finished entry and reports
    itself interrupted, instead of dying on the spot. This is a choice of the
    program, not of the library: its entry point (``reports.cli.main``) calls
    it once. Only the main thread can set a handler; elsewhere this does nothing.
    """
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)


def _import_runner(task: Task) -> None:
    """Import the module of ``task``'s runner, which registers the result types its entries hold.

    Without it the store could not rebuild (and so would not trust) those entries. A runner that
    does not import is left to :func:`compute_entry`, which records why as the task's error.
    """
    try:
        task.runner()
    except (ImportError, AttributeError):
        pass


def stored_seed(task: Task, store: ResultStore) -> np.ndarray | None:
    """The seed of ``task``: the ``end_state`` of the stored entry of ``task.seed_from``.

    ``None`` when the task is not seeded, or that entry is absent, not ``ok`` or has no end state
    (the task then runs unseeded; its entry's ``seed_used`` says which). The runner module of
    ``task`` must be imported first (:func:`_import_runner`): the entry's result type must be known.
    """
    if task.seed_from is None:
        return None
    previous = store.get(task.seed_from)
    if previous is not None and previous.ok and previous.end_state is not None:
        return previous.end_state
    return None


def compute_entry(task: Task, seed: np.ndarray | None) -> StoredEntry:
    """Run one task from ``seed`` and return its entry, not stored (top level: workers import it).

    Every exception of the runner becomes an entry with outcome ``error``: the call itself only
    fails when the worker does.
    """
    started = utc_now()
    t0 = time.perf_counter()
    try:
        output = task.runner()(task, seed)
        if not isinstance(output, TaskOutput):
            raise TypeError(f"runner of {task.analysis!r} returned {type(output).__name__}, expected TaskOutput")
        result = output.result
        status = result.status
        if not isinstance(status, Status):
            raise TypeError(f"result of {task.analysis!r} has status {status!r}, expected a wagon.model.Status")
        result_dict = result.to_dict()
        message = str(getattr(result, "message", "") or "")
        return make_entry(
            task,
            outcome="ok" if status.ok else "failed",
            status=status.value,
            message=message,
            result=result_dict,
            end_state=output.end_state,
            seed_used=seed is not None,
            wall_s=time.perf_counter() - t0,
            started_utc=started,
        )
    except Exception as exc:  # noqa: BLE001 - batch work records every failure and goes on
        last = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
        where = f" at {last[0].filename}:{last[0].lineno}" if last else ""
        return _error_entry(
            task, f"{type(exc).__name__}: {exc}{where}", seed_used=seed is not None, wall_s=time.perf_counter() - t0,
            started_utc=started,
        )


def _error_entry(
    task: Task, message: str, *, seed_used: bool = False, wall_s: float = 0.0, started_utc: str | None = None
) -> StoredEntry:
    return make_entry(
        task,
        outcome="error",
        status="error",
        message=message,
        result=None,
        end_state=None,
        seed_used=seed_used,
        wall_s=wall_s,
        started_utc=started_utc or utc_now(),
    )


def execute_task(task: Task, store_root: str) -> TaskReport:
    """Run one task here, its seed read from and its entry written to the store at ``store_root``."""
    store = ResultStore(store_root)
    _import_runner(task)  # before reading the seed: its result type must be known
    entry = compute_entry(task, stored_seed(task, store))
    store.put(entry)
    return TaskReport.of(entry)


def run_tasks(
    tasks: Sequence[Task],
    store: ResultStore,
    *,
    workers: int | None = None,
    progress: bool = True,
    retry_errors: bool = True,
    desc: str = "sweep",
    executor: Executor | None = None,
) -> SweepReport:
    """Compute every task not already in ``store``; see the module docstring.

    Parameters
    ----------
    tasks
        Tasks in any order; repeated keys are run once. A ``seed_from`` key
        outside this list is read from the store if there (else unseeded).
    store
        Where results are read and written (by this process only).
    workers
        Worker processes of the default local pool (default ``os.cpu_count()``); 1 runs in this
        process. Not with ``executor``.
    progress
        Show a bar on stderr, when it is a terminal: the work done weighted by each task's expected
        cost (:mod:`comparison.pipeline.progress`, learned from the store's timings and the tasks as
        they finish), the ETA and what runs now.
    retry_errors
        Recompute stored entries whose outcome is ``error``.
    executor
        Where to run the tasks instead of the local pool (e.g. a
        :class:`comparison.pipeline.executor.DaskExecutor`); the caller opened it and
        closes it. It is stopped when the run is interrupted.

    Raises
    ------
    comparison.pipeline.executor.ExecutorLost
        The executor itself was lost (a Dask scheduler); every task finished before is stored.
    """
    start = time.perf_counter()
    if executor is not None and workers is not None:
        raise ValueError("workers: the executor has its own workers; give workers or executor, not both")
    n_workers = default_workers() if workers is None else int(workers)
    if n_workers < 1:
        raise ValueError(f"workers: expected a positive integer, got {workers!r}")
    ordered = unique_tasks(tasks)
    for task in {t.analysis: t for t in ordered}.values():  # one task per runner
        _import_runner(task)
    todo: dict[str, Task] = {}
    n_corrupt = 0
    n_reused_failed = 0
    estimator = CostEstimator()
    for task in ordered:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", CorruptEntryWarning)
            entry = store.get(task.key)
        for w in caught:
            n_corrupt += 1
            # re-issue to the caller's filters: the report must reach the user
            warnings.warn(str(w.message), CorruptEntryWarning, stacklevel=2)
        if entry is None or (retry_errors and entry.outcome == "error"):
            todo[task.key] = task
        elif not entry.ok:
            n_reused_failed += 1
        if entry is not None and entry.ok:
            estimator.observe(task, entry.wall_s)  # a reused task's timing calibrates the rest
    n_reused = len(ordered) - len(todo)
    reports: list[TaskReport] = []
    interrupted = False
    # a bar only on a terminal: redirected to a file, its redraws would fill the log
    show = progress and bool(todo) and sys.stderr.isatty()
    bar = tqdm(total=BAR_STEPS, desc=desc, disable=not show, dynamic_ncols=True, bar_format=BAR_FORMAT)
    active = executor
    try:
        if todo:
            if active is None:
                single = n_workers == 1 or len(todo) == 1
                active = SerialExecutor() if single else LocalPoolExecutor(min(n_workers, len(todo)))
            _run(todo, store, active, _Bar(bar, Progress(todo.values(), estimator, time.monotonic())), reports)
            if executor is None:
                active.close()  # ours; the caller closes its own
    except KeyboardInterrupt:
        interrupted = True
        if active is not None:
            active.stop()
    except BaseException:
        if active is not None:
            active.stop()
        raise
    finally:
        bar.close()
    failures = tuple(r for r in reports if r.outcome != "ok")
    return SweepReport(
        keys=tuple(t.key for t in ordered),
        n_reused=n_reused,
        n_reused_failed=n_reused_failed,
        n_computed=len(reports),
        n_failed=sum(r.outcome == "failed" for r in reports),
        n_errors=sum(r.outcome == "error" for r in reports),
        n_corrupt=n_corrupt,
        interrupted=interrupted,
        wall_s=time.perf_counter() - start,
        failures=failures,
    )


def _ready(todo: dict[str, Task], done: set[str], running: set[str]) -> list[Task]:
    """Tasks not yet started whose predecessor (if it is part of this run) is done."""

    def waits(t: Task) -> bool:
        return t.seed_from is not None and t.seed_from in todo and t.seed_from not in done

    return [t for key, t in todo.items() if key not in done and key not in running and not waits(t)]


#: The bar's resolution (it shows a fraction of the expected work, not a count of tasks).
BAR_STEPS = 1000
BAR_FORMAT = "{desc}: {percentage:3.0f}%|{bar}| {postfix}"
#: Seconds between redraws while no task finishes (running tasks advance the work done).
REFRESH_S = 1.0


@dataclass
class _Bar:
    """The tqdm bar of a run and the cost-weighted :class:`~comparison.pipeline.progress.Progress` it shows."""

    bar: tqdm
    progress: Progress

    def draw(self) -> None:
        if self.bar.disable:
            return
        snap = self.progress.snapshot(time.monotonic())
        self.bar.n = round(snap.fraction * BAR_STEPS)
        now = f", now: {snap.running[0]}" + (f" (+{len(snap.running) - 1})" if len(snap.running) > 1 else "") \
            if snap.running else ""
        self.bar.set_postfix_str(f"{snap.n_done}/{snap.n_total} tasks, {format_eta(snap.eta_s)}{now}", refresh=False)
        self.bar.refresh()


def _record(report: TaskReport, bar: _Bar, reports: list[TaskReport]) -> None:
    reports.append(report)
    if report.outcome != "ok":
        bar.bar.write(f"{report.outcome}: {report.label}: {report.message}", file=sys.stderr)


def _checked(entry: object, task: Task) -> StoredEntry:
    """``entry`` as a worker returned it for ``task``, or an error entry saying why it cannot be stored.

    The identity is hashed again here: a worker that runs other code (another code version on a
    remote machine) computes another identity, and its entry would be corrupt on every read.
    """
    if not isinstance(entry, StoredEntry):
        return _error_entry(task, f"worker returned a {type(entry).__name__}, expected a StoredEntry")
    if entry.key != task.key or sha256_key(entry.identity) != task.key:
        theirs = entry.identity.get("code_version") if isinstance(entry.identity, dict) else None
        return _error_entry(
            task,
            f"worker computed another task (code version {theirs!r}, here {task.identity()['code_version']!r}): "
            "every worker must run the same code as this process",
        )
    return entry


def _run(todo: dict[str, Task], store: ResultStore, executor: Executor, bar: _Bar, reports: list[TaskReport]) -> None:
    """Submit each task once its predecessor is stored; store each entry as it arrives."""
    done: set[str] = set()
    running: dict[cf.Future, Task] = {}
    started: set[str] = set()
    while len(done) < len(todo):
        for task in _ready(todo, done, {t.key for t in running.values()}):
            if executor.capacity is not None and len(running) >= executor.capacity:
                break
            running[executor.submit(compute_entry, task, stored_seed(task, store))] = task
        if not running:
            raise RuntimeError("sweep: seed_from links form a cycle")
        finished, _ = cf.wait(running, timeout=REFRESH_S, return_when=cf.FIRST_COMPLETED)
        now = time.monotonic()
        for future, task in running.items():
            # a pool queues what it cannot start yet: a task counts as running once its future says so
            if task.key not in started and (future.running() or future.done()):
                started.add(task.key)
                bar.progress.start(task, now)
        for future in finished:
            task = running.pop(future)
            try:
                entry = _checked(future.result(), task)
            except Exception as exc:  # noqa: BLE001 - the executor says whether only this task was lost
                message = executor.lost_task_message(exc)
                if message is None:
                    raise ExecutorLost(
                        f"executor: {executor.name} lost ({type(exc).__name__}: {exc}); "
                        f"{len(done)} tasks of this run are stored, rerun to resume"
                    ) from exc
                entry = _error_entry(task, message)
            store.put(entry)
            done.add(task.key)
            # an error says nothing about what the task costs when it runs: it is not learned from
            bar.progress.finish(task, now, entry.wall_s if entry.outcome != "error" else None)
            _record(TaskReport.of(entry), bar, reports)
        bar.draw()


# -- speed sweeps -----------------------------------------------------------------------------------

#: Continuation choices: which chains run, each seeded by the previous speed's stored state.
CONTINUATIONS = ("off", "forward", "backward", "both")


@dataclass(frozen=True)
class SweepPoint:
    """The tasks of one speed of one chain of a speed sweep.

    Attributes
    ----------
    direction : {"forward", "backward", "none"}
        The chain (``"none"``: unseeded, every speed from static equilibrium).
    bifurcation : Task
        The brute-force task (Poincare samples, per-period maxima, contact).
    lyapunov, orbit : Task or None
        Companion tasks at the same speed (Lyapunov tasks are never seeded:
        each starts from static equilibrium after its own transient).
    """

    direction: str
    bifurcation: Task
    lyapunov: Task | None = None
    orbit: Task | None = None


def plan_speed_sweep(
    speeds_m_s: Sequence[float],
    *,
    engine: str,
    model: str,
    kinematics: str,
    params: WagonParameters,
    bifurcation: BifurcationSettings,
    lyapunov: LyapunovSettings | None = None,
    orbit: OrbitSettings | None = None,
    continuation: str = "off",
    solver: SolverSettings | None = None,
    bifurcation_solver: SolverSettings | None = None,
) -> tuple[list[SweepPoint], list[Task]]:
    """The points of a speed sweep and the (deduplicated) tasks that compute them.

    ``continuation`` selects the chains: ``"off"`` (each speed unseeded),
    ``"forward"`` (ascending, seeded), ``"backward"`` (descending, seeded)
    or ``"both"`` (the two chains, run side by side). Orbit tasks follow the
    same chains, seeded by the previous speed's orbit. ``solver`` is every
    task's integrator (``None``: the engine's default); ``bifurcation_solver``,
    when given, replaces it for the brute-force tasks.
    """
    if continuation not in CONTINUATIONS:
        raise ValueError(f"continuation: expected one of {', '.join(CONTINUATIONS)}, got {continuation!r}")
    directions = {"off": ["none"], "forward": ["forward"], "backward": ["backward"], "both": ["forward", "backward"]}
    common = dict(engine=engine, model=model, kinematics=kinematics, params=params, solver=solver)
    bif_common = {**common, "solver": bifurcation_solver or solver}
    lyap_tasks = {}
    if lyapunov is not None:
        for v in speeds_m_s:
            lyap_tasks[float(v)] = Task(speed_m_s=float(v), analysis="lyapunov", settings=lyapunov, **common)
    points: list[SweepPoint] = []
    tasks: list[Task] = []
    for direction in directions[continuation]:
        seeded = direction != "none"
        chain_dir = "forward" if direction == "none" else direction
        bif = speed_chain(
            speeds_m_s, analysis="bifurcation", settings=bifurcation, direction=chain_dir, seeded=seeded, **bif_common
        )
        orb = (
            speed_chain(speeds_m_s, analysis="orbit", settings=orbit, direction=chain_dir, seeded=seeded, **common)
            if orbit is not None
            else [None] * len(bif)
        )
        for b, o in zip(bif, orb, strict=True):
            points.append(SweepPoint(direction, b, lyap_tasks.get(b.speed_m_s), o))
        tasks += bif + [o for o in orb if o is not None]
    tasks += list(lyap_tasks.values())
    return points, unique_tasks(tasks)


@dataclass(frozen=True)
class LocatePlan:
    """One bifurcation bracketed along a stored orbit chain and the ``locate`` task that narrows it.

    Attributes
    ----------
    direction : str
        The chain (as :attr:`SweepPoint.direction`).
    bracket : BifurcationBracket
        From the stored orbits (:func:`comparison.dynamics.orbits.bracket_bifurcations`).
    task : Task
        The ``locate`` task at ``bracket.speed_low``, seeded by the stored orbit there.
    """

    direction: str
    bracket: BifurcationBracket
    task: Task


def plan_locate_tasks(
    points: Sequence[SweepPoint], store: ResultStore, *, speed_tol_m_s: float = LOCATE_SPEED_TOL_M_S
) -> list[LocatePlan]:
    """Bracket bifurcations along each chain's stored orbits and plan one ``locate`` task per bracket.

    This is the second phase of ``sweep --orbits``: it reads the orbits the
    first phase stored (absent or unreadable entries count as not converged),
    so it is run after them. Each task is seeded by the stored orbit at the
    bracket's low end and bisects to ``speed_tol_m_s`` [m/s].
    """
    plans: list[LocatePlan] = []
    directions = list(dict.fromkeys(p.direction for p in points))
    for direction in directions:
        chain = [p.orbit for p in points if p.direction == direction and p.orbit is not None]
        found: list[tuple[Task, OrbitResult]] = []
        for task in chain:
            entry = store.get(task.key)
            if entry is None or entry.result is None:
                continue
            found.append((task, OrbitPoint.from_dict(entry.result).orbit))
        if not found:
            continue
        for bracket in bracket_bifurcations([orbit for _, orbit in found]):
            low_task = found[bracket.index_low][0]
            settings = LocateSettings(
                other_speed_m_s=bracket.speed_high, speed_tol_m_s=speed_tol_m_s, orbit=low_task.settings
            )
            locate = dataclasses.replace(low_task, analysis="locate", settings=settings, seed_from=low_task.key)
            plans.append(LocatePlan(direction, bracket, locate))
    return plans
