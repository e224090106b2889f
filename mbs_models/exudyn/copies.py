"""What every Exudyn wagon system shares: ``n_copies`` independent wagons in one system, and their state I/O.

The vertical wagons (:class:`mbs_models.exudyn.builder.WagonSystem`: planar and spatial) and the lateral ones
(:class:`mbs_models.exudyn.lateral.LateralSystem`) build their bodies their own way; once built, each holds its
``MainSystem`` (``mbs``), the global ODE2 index of every copy's coordinates (``_index``, shape ``(k, n_dof)``)
and the sign of each of our coordinates against Exudyn's (``coordinate_signs``). The state I/O below is the one
place where our convention meets Exudyn's.
"""

from __future__ import annotations

from typing import Any

import exudyn as exu
import numpy as np


class ExudynCopies:
    """The state I/O of a system of wagon copies (module docstring).

    A subclass sets ``mbs``, ``n_dof``, ``n_ode2``, ``_index``, ``_handles`` (one entry per copy), ``_segments``
    (the random track's profile segments, or ``None``) and ``coordinate_signs`` (shape ``(n_dof,)``).
    """

    mbs: Any
    n_dof: int
    n_ode2: int
    _index: np.ndarray
    _handles: tuple
    _segments: Any
    coordinate_signs: np.ndarray

    @property
    def n_copies(self) -> int:
        return len(self._handles)

    @property
    def dof_index(self) -> np.ndarray:
        """Global ODE2 indices of each copy's DOFs, shape (k, n_dof) (for Exudyn matrices)."""
        return self._index.copy()

    def prime_track(self, t: float) -> None:
        """Set the random track's profile segments for a solve starting at ``t`` [s] (no-op on the cosine).

        The pre-step function sets them at every step; this covers whatever the solver evaluates before its
        first step, and output evaluations (:meth:`set_time`).
        """
        if self._segments is not None:
            self._segments.update(t)

    def set_state(self, ys: np.ndarray) -> None:
        """Set initial and current state of every copy from ``ys`` (k, 2 n_dof), our convention."""
        ys = np.asarray(ys, dtype=float).reshape(self.n_copies, 2 * self.n_dof)
        q = np.zeros(self.n_ode2)
        v = np.zeros(self.n_ode2)
        s = self.coordinate_signs
        q[self._index] = s * ys[:, : self.n_dof]
        v[self._index] = s * ys[:, self.n_dof :]
        for config in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
            self.mbs.systemData.SetODE2Coordinates(q, configuration=config)
            self.mbs.systemData.SetODE2Coordinates_t(v, configuration=config)

    def carry_over(self) -> np.ndarray:
        """Make the current state the initial state of the next solve and return it, (k, 2 n_dof).

        Exudyn's solvers start from the initial configuration. This is ``set_state(get_state())`` with one read
        of Exudyn's vectors instead of two and no second sign change (about 10 us less per chunk of ``simulate``).
        """
        data = self.mbs.systemData
        q = data.GetODE2Coordinates()
        v = data.GetODE2Coordinates_t()
        data.SetODE2Coordinates(q, configuration=exu.ConfigurationType.Initial)
        data.SetODE2Coordinates_t(v, configuration=exu.ConfigurationType.Initial)
        return self._ours(np.asarray(q), np.asarray(v))

    def get_state(self) -> np.ndarray:
        """Current state of every copy, shape (k, 2 n_dof), our convention."""
        return self._ours(
            np.asarray(self.mbs.systemData.GetODE2Coordinates()), np.asarray(self.mbs.systemData.GetODE2Coordinates_t())
        )

    def _ours(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Exudyn's ODE2 coordinates and velocities (n_ode2,) as our states (k, 2 n_dof)."""
        s = self.coordinate_signs
        return np.concatenate([s * q[self._index], s * v[self._index]], axis=1)

    def accelerations_ours(self, a: np.ndarray) -> np.ndarray:
        """Exudyn's ODE2 accelerations (n_ode2,) as ours, shape (k, n_dof) [m/s^2, rad/s^2] (signs as ``_ours``)."""
        return self.coordinate_signs * np.asarray(a)[self._index]

    def set_time(self, t: float) -> None:
        """Set the system time (user functions read it) for output evaluations."""
        self.mbs.systemData.SetTime(t, configurationType=exu.ConfigurationType.Current)
        self.prime_track(t)
