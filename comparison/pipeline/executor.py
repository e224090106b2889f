"""Where a sweep's tasks run: this process, a local spawn process pool (the default), or a Dask cluster.

:func:`comparison.pipeline.sweep.run_tasks` owns the scheduling (which task is ready,
what its seed is, writing the store); an executor only runs a function call
somewhere and hands back a :class:`concurrent.futures.Future`. The executor is
not part of any task's identity: it cannot change a result, only where and
when it is computed.

Who writes the store. The worker computes the task's entry
(:func:`comparison.pipeline.sweep.compute_entry`) and *returns* it; the process that
runs :func:`~comparison.pipeline.sweep.run_tasks` (the client) writes it atomically as
it arrives, and reads each chained task's seed from its own store before it
submits the task, so the seed travels with the task. This was chosen over
workers writing to a shared store folder because

* a remote cluster needs no shared filesystem: only the client's disk holds the store;
* a lost worker costs only its in-flight task, and a lost scheduler or client
  loses nothing that has arrived: every finished entry is on the client's disk;
* the client checks every entry it receives (its identity must hash to the task's
  key), so a worker that runs other code cannot write entries that would be
  rejected on every later read.

The three executors:

* :class:`SerialExecutor` -- in this process, one task at a time (``workers=1``; what a debugger wants).
* :class:`LocalPoolExecutor` -- a ``spawn`` process pool on this machine. Exudyn holds the GIL (threads would
  not help) and forking a process that has imported numba or Exudyn is unsafe. A worker dies with the
  process that started it, however that one ends (SIGKILL included): on Linux the kernel kills it
  (``prctl(PR_SET_PDEATHSIG)``), elsewhere a thread of the worker watches its parent's pid. When a worker
  dies mid-task the pool is broken: every task then running is recorded as an error (which one caused it
  is unknown) and a new pool takes the rest.
* :class:`DaskExecutor` -- ``dask.distributed`` (the optional ``dask`` extra): an existing cluster by its
  scheduler address, or a ``LocalCluster`` on 127.0.0.1 with one thread per worker process (the GIL
  again). Tasks go through ``Client.get_executor`` with ``retries``. A worker that dies is Dask's to
  handle: the scheduler re-runs its task on another worker (up to ``distributed.scheduler.allowed-failures``
  deaths of the same task, then ``KilledWorker``, recorded as that task's error). A lost scheduler
  cancels every in-flight future: the run stops with :class:`ExecutorLost` and a rerun resumes from the
  store. The workers of a remote cluster must run the same code as the client (``pip install`` the same
  checkout on every machine); the store stays on the client.
"""

from __future__ import annotations

import abc
import concurrent.futures as cf
import ctypes
import importlib.util
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any, ClassVar
from urllib.parse import urlsplit

from wagon.model import ComputationError

#: Multiprocessing start method of the local pool (see the module docstring for why not ``fork``).
START_METHOD = "spawn"

#: ``prctl`` option that asks the kernel for a signal when the parent dies (Linux, <linux/prctl.h>).
PR_SET_PDEATHSIG = 1

#: Seconds between a worker's checks that its parent is alive, where the kernel cannot tell it.
PARENT_POLL_S = 0.5

#: Seconds to wait for a terminated worker to exit before leaving it to the kernel.
WORKER_STOP_S = 5.0

#: Executor names accepted by :func:`open_executor` and ``--executor``.
EXECUTORS = ("local", "dask")

#: Dask re-runs a call that raised this many more times. The task's own exceptions never reach Dask
#: (compute_entry records them as the entry); what does is a failure around the call, e.g. a transfer
#: that broke. A dead worker is counted by the scheduler's allowed-failures instead.
DASK_RETRIES = 1

#: Seconds the client waits to reach an existing Dask scheduler before giving up.
DASK_CONNECT_TIMEOUT_S = 30.0

#: Seconds beyond the connect timeout that the handshake may take before the address is given up.
DASK_HANDSHAKE_GRACE_S = 5.0

#: Host a LocalCluster binds to: this machine only, never an open port on the network.
LOCAL_CLUSTER_HOST = "127.0.0.1"

#: Scheduler address schemes Dask's TCP comms accept.
SCHEDULER_SCHEMES = ("tcp", "tls")


class ExecutorLost(ComputationError):
    """The executor itself is gone (a lost Dask scheduler): the run stops; finished entries are stored."""


def dask_available() -> bool:
    """Whether ``dask.distributed`` is installed (the optional ``dask`` extra)."""
    return importlib.util.find_spec("distributed") is not None


def check_scheduler_address(address: str) -> str:
    """``address`` if it reads ``tcp://HOST:PORT`` (or ``tls://``); ``ValueError`` naming ``scheduler`` otherwise."""
    text = str(address).strip()
    try:
        parts = urlsplit(text)
        port = parts.port
    except ValueError:
        port = None
        parts = None
    if parts is None or parts.scheme not in SCHEDULER_SCHEMES or not parts.hostname or port is None:
        raise ValueError(f"scheduler: expected tcp://HOST:PORT, got {address!r}")
    return text


class Executor(abc.ABC):
    """Runs ``fn(*args)`` somewhere; :func:`comparison.pipeline.sweep.run_tasks` schedules and stores.

    Attributes
    ----------
    name : str
        What the progress line and the report call it.
    capacity : int or None
        Most calls in flight at once; ``None``: every ready task is handed over (the pool or the
        Dask scheduler queues them).
    """

    name: ClassVar[str]
    capacity: int | None = None

    @abc.abstractmethod
    def submit(self, fn: Callable[..., Any], /, *args: Any) -> cf.Future:
        """Start ``fn(*args)``; its future holds the return value, or the exception of the call."""

    def lost_task_message(self, exc: BaseException) -> str | None:
        """What to record when a call's future raised ``exc`` (the call's own errors are entries, not this).

        Returns a one-line message when only that task was lost (it is stored as an error entry and
        the run goes on), or ``None`` when the executor itself is gone (the run stops).
        """
        if isinstance(exc, cf.CancelledError):
            return None
        return f"{type(exc).__name__}: {exc}"

    @abc.abstractmethod
    def stop(self) -> None:
        """Stop now, running calls included (Ctrl-C, SIGTERM, a lost executor); the executor is then unusable."""

    @abc.abstractmethod
    def close(self) -> None:
        """Release the workers after the last call has finished."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *rest: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.stop()


class SerialExecutor(Executor):
    """In this process, one call at a time: ``submit`` runs it and returns its finished future."""

    name = "serial"
    capacity = 1

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> cf.Future:
        future: cf.Future = cf.Future()
        future.set_running_or_notify_cancel()
        try:
            future.set_result(fn(*args))
        except Exception as exc:  # noqa: BLE001 - handed to the caller through the future, as a pool would
            future.set_exception(exc)
        return future

    def stop(self) -> None:
        pass

    def close(self) -> None:
        pass


# -- local spawn pool --------------------------------------------------------------------------------


def _die_with_parent(parent_pid: int) -> None:
    """Pool initializer: end this worker when the process that started it (``parent_pid``) ends."""
    if not _kernel_kills_on_parent_death():
        threading.Thread(target=_watch_parent, args=(parent_pid,), name="watch-parent", daemon=True).start()
    if os.getppid() != parent_pid:
        # the parent died before the request took effect
        os._exit(1)


def _kernel_kills_on_parent_death() -> bool:
    """Ask Linux to SIGKILL this process when its parent dies; False where that is not available."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int) -> None:
    # the portable fallback: an orphan is adopted by another process, so its parent pid changes
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_S)
    os._exit(1)


class LocalPoolExecutor(Executor):
    """A ``spawn`` process pool of ``workers`` processes on this machine (module docstring).

    Parameters
    ----------
    workers : int
        Worker processes (>= 1).
    """

    name = "local pool"

    def __init__(self, workers: int) -> None:
        if int(workers) < 1:
            raise ValueError(f"workers: expected a positive integer, got {workers!r}")
        self.workers = int(workers)
        self._pool = self._new_pool()
        self._broken = False

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context(START_METHOD),
            initializer=_die_with_parent,
            initargs=(os.getpid(),),
        )

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> cf.Future:
        if self._broken:
            # a worker died: the pool refuses new work, so the rest goes to a new one
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._new_pool()
            self._broken = False
        return self._pool.submit(fn, *args)

    def lost_task_message(self, exc: BaseException) -> str | None:
        if isinstance(exc, cf.process.BrokenProcessPool):
            # Which task killed the worker (killed, out of memory) is unknown, so every task that was
            # running is recorded as an error; a rerun retries them.
            self._broken = True
            return f"worker process died (this task or one beside it): {exc}"
        return super().lost_task_message(exc)

    def stop(self) -> None:
        """Stop the pool now, running tasks included (they are not stored, so a rerun computes them).

        Otherwise a running task would go on to its end, and the interpreter's exit waits for it:
        after SIGTERM (which, unlike Ctrl-C in a terminal, reaches only this process) that can be hours.
        """
        # ProcessPoolExecutor has no public way to stop busy workers before Python 3.14 (terminate_workers)
        processes = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        for process in processes:
            process.join(WORKER_STOP_S)

    def close(self) -> None:
        self._pool.shutdown(wait=True)


# -- Dask ---------------------------------------------------------------------------------------------


class DaskExecutor(Executor):
    """Calls on ``dask.distributed``: an existing cluster (``scheduler``) or a new ``LocalCluster``.

    Parameters
    ----------
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running scheduler. ``None``: start a ``LocalCluster`` on
        :data:`LOCAL_CLUSTER_HOST` with ``workers`` processes of one thread each, closed with this executor.
    workers : int, optional
        Worker processes of the LocalCluster (default ``os.cpu_count()``); only without ``scheduler``.
    retries : int
        Dask ``retries`` of every call (:data:`DASK_RETRIES`).

    Raises
    ------
    ExecutorLost
        The scheduler cannot be reached, or dask is not installed.
    """

    name = "dask"

    def __init__(self, scheduler: str | None = None, workers: int | None = None, *, retries: int = DASK_RETRIES):
        if scheduler is not None and workers is not None:
            raise ValueError("workers: an existing Dask cluster has its own workers; give scheduler or workers")
        if workers is not None and int(workers) < 1:
            raise ValueError(f"workers: expected a positive integer, got {workers!r}")
        try:
            import distributed
        except ImportError as exc:
            raise ExecutorLost(f"executor: dask is not installed ({exc}); pip install -e '.[dask]'") from None
        self._cluster = None
        if scheduler is None:
            self._cluster = distributed.LocalCluster(
                n_workers=int(workers) if workers is not None else default_workers(),
                threads_per_worker=1,  # Exudyn and numba hold the GIL: one task per process
                processes=True,
                host=LOCAL_CLUSTER_HOST,
                # no dashboard; the scheduler's HTTP server (health, metrics) on a free port of this host
                # only: its default 8787 may be taken, and Dask would then warn and pick another
                dashboard_address=None,
                scheduler_kwargs={"dashboard_address": f"{LOCAL_CLUSTER_HOST}:0"},
            )
            self.address = self._cluster.scheduler_address
            self._client = distributed.Client(self._cluster)
        else:
            self.address = check_scheduler_address(scheduler)
            self._client = _connect(distributed, self.address)
        # pure=False: a call is a computation to run, not a value Dask may share between equal arguments
        self._executor = self._client.get_executor(pure=False, retries=int(retries))
        self._killed_worker: type[BaseException] = distributed.KilledWorker

    def worker_pids(self) -> dict[str, int]:
        """Worker address -> process id (tests kill one of them)."""
        return self._client.run(os.getpid)

    def run_on_every_worker(self, fn: Callable[[], Any]) -> dict[str, Any]:
        """Call ``fn()`` once in every worker process and wait (e.g. to load numba caches before timing)."""
        return self._client.run(fn)

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> cf.Future:
        return self._executor.submit(fn, *args)

    def lost_task_message(self, exc: BaseException) -> str | None:
        if isinstance(exc, self._killed_worker):
            return f"worker processes died running this task, each time it was rerun: {exc}"
        return super().lost_task_message(exc)

    def stop(self) -> None:
        self._executor.shutdown(wait=False)  # cancels every call not yet finished, on the cluster too
        self._shut_down()

    def close(self) -> None:
        self._executor.shutdown(wait=True)
        self._shut_down()

    def _shut_down(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def _connect(distributed: Any, address: str) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``, or :class:`ExecutorLost` within the connect timeout.

    ``Client``'s own timeout covers reaching the port, not the handshake after it: a server of another
    protocol (an HTTP server) accepts the connection and never answers, and the client waits forever; a proxy's
    reply read as a Dask frame asked for exabytes. So the connection is made in a thread given
    :data:`DASK_CONNECT_TIMEOUT_S` (plus :data:`DASK_HANDSHAKE_GRACE_S`) in all, and any failure is one line.
    """
    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = distributed.Client(address, timeout=DASK_CONNECT_TIMEOUT_S)
        except BaseException as exc:  # noqa: BLE001 - reported below as the one line it is
            box["error"] = exc

    thread = threading.Thread(target=connect, name="dask-connect", daemon=True)
    thread.start()
    thread.join(DASK_CONNECT_TIMEOUT_S + DASK_HANDSHAKE_GRACE_S)
    if thread.is_alive():
        raise ExecutorLost(
            f"scheduler: {address} accepted the connection but no Dask scheduler answered within "
            f"{DASK_CONNECT_TIMEOUT_S + DASK_HANDSHAKE_GRACE_S:g} s (a server of another protocol?)"
        )
    if "error" in box:
        exc = box["error"]
        if isinstance(exc, (OSError, TimeoutError)):
            raise ExecutorLost(f"scheduler: cannot reach {address}: {type(exc).__name__}: {exc}") from None
        raise ExecutorLost(
            f"scheduler: {address} did not answer as a Dask scheduler ({type(exc).__name__}: {exc})"
        ) from None
    return box["client"]


def default_workers() -> int:
    """Worker processes when none are asked for: one per CPU."""
    return os.cpu_count() or 1


def open_executor(name: str, *, workers: int | None = None, scheduler: str | None = None) -> Executor:
    """The executor called ``name`` (:data:`EXECUTORS`); close it (or use it as a context manager).

    ``"local"``: :class:`SerialExecutor` for one worker, else :class:`LocalPoolExecutor` of ``workers``
    (default ``os.cpu_count()``). ``"dask"``: :class:`DaskExecutor`.
    """
    if name not in EXECUTORS:
        raise ValueError(f"executor: expected one of {', '.join(EXECUTORS)}, got {name!r}")
    if name == "dask":
        return DaskExecutor(scheduler, workers)
    if scheduler is not None:
        raise ValueError("scheduler: only with the dask executor")
    n = default_workers() if workers is None else int(workers)
    return SerialExecutor() if n == 1 else LocalPoolExecutor(n)
