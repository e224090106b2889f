"""A flow's rows split over worker processes: one finite-difference monodromy on more than one core.

A model's ``flow`` maps each row independently (:class:`wagon.model.Model`, rule 6), and an engine's result for a
row does not depend on which rows share its call: Exudyn's quarter, half and full wagons (independent copies in one
system, one sparse mass matrix factorised per stage) and MuJoCo's (rows one after another in one ``MjData``) give
the same bits for a row flowed with 8 others or with 3 (measured). So the ``2 n + 1`` rows of a central-difference
monodromy, the cost of shooting an orbit on an engine without a tangent flow, can be flowed by several processes at
once with the same result. That serves a command that runs one task on an otherwise idle machine
(``wagon-study orbit``); a study already runs one task per core and splits nothing.

The workers are ``spawn``ed (no inherited threads or locks of the engines) once per worker count and serve every
flow of the process; each chunk carries the model by pickling, which the engines' models support (they hold their
parameters and build their engine objects per call).
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from wagon.model import FlowResult, Status

#: Fewest rows a worker gets: a chunk's round trip (pickling the model and the rows, a fresh engine system) costs
#: milliseconds, a row of a period's flow at least tens of them.
MIN_ROWS_PER_WORKER = 4

#: worker count -> its pool, started on first use and kept for the process's life (a resource, like a cache:
#: nothing computed depends on it).
_POOLS: dict[int, ProcessPoolExecutor] = {}

SerialFlow = Callable[[np.ndarray, float, float, float], FlowResult]


def check_flow_workers(value: object) -> int:
    """``value`` as a worker count (an integer >= 1); ``ValueError`` naming the field otherwise."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"flow_workers: expected an integer >= 1, got {value!r}")
    return value


def refuse_split(flow_workers: int | None, what: str) -> None:
    """``ValueError`` unless ``flow_workers`` asks for one process (``None`` or 1): ``what`` flows in one."""
    if flow_workers not in (None, 1):
        raise ValueError(f"flow_workers: {what} flow in one process, got {flow_workers!r}")


def splits(workers: int, n_rows: int) -> bool:
    """Whether ``n_rows`` rows are worth splitting over ``workers`` processes (:data:`MIN_ROWS_PER_WORKER`)."""
    return workers > 1 and n_rows >= 2 * MIN_ROWS_PER_WORKER


def split_flow(serial: SerialFlow, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float,
               workers: int) -> FlowResult:
    """``serial(y0s, t0, duration, speed_m_s)`` with the rows split into contiguous chunks over ``workers`` processes.

    ``serial`` is a model's own one-process flow (a bound method: it travels with its model). The rows come back in
    their order; the status is SUCCESS only when every chunk succeeded, else the first failed chunk's, with its
    message.
    """
    n_chunks = min(workers, y0s.shape[0] // MIN_ROWS_PER_WORKER)
    pool = _pool(workers)
    chunks = np.array_split(np.arange(y0s.shape[0]), n_chunks)
    futures = [pool.submit(serial, y0s[rows], t0, duration, speed_m_s) for rows in chunks]
    results = [f.result() for f in futures]
    failed = next((r for r in results if not r.status.ok), None)
    y = np.vstack([r.y for r in results])
    if failed is None:
        return FlowResult(y=y, status=Status.SUCCESS)
    return FlowResult(y=y, status=failed.status, message=failed.message)


class SplitsFlows:
    """A model whose ``flow`` splits its rows over :attr:`flow_workers` processes when there are enough of them
    (:func:`splits`), the same bits as its own one-process flow, :meth:`_flow_here`, which the model implements."""

    flow_workers: int

    def flow(self, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float) -> FlowResult:
        """Map each row of ``y0s`` (k, 2 n_dof) from ``t0`` to ``t0 + duration`` (protocol rule 6)."""
        if splits(self.flow_workers, np.shape(y0s)[0]):
            return split_flow(self._flow_here, np.asarray(y0s, dtype=float), t0, duration, speed_m_s,
                              self.flow_workers)
        return self._flow_here(y0s, t0, duration, speed_m_s)

    def _flow_here(self, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float) -> FlowResult:
        raise NotImplementedError


def _pool(workers: int) -> ProcessPoolExecutor:
    pool = _POOLS.get(workers)
    if pool is None:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))
        _POOLS[workers] = pool
    return pool
