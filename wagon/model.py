"""The ``Model`` protocol both engines implement, and the typed results they return.

Everything that crosses the boundary between an engine (``reference_ode``,
``mbs_models``, later 3D wagons) and the analyses (``comparison``) is defined
here: state names, :class:`Status`, :class:`Trajectory`, :class:`FlowResult`,
:class:`StaticEquilibrium`, :class:`LinearModes`, :class:`SolverSettings`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

import numpy as np

from wagon.parameters import WagonParameters

ModelKind = Literal["quarter", "half"]
Kinematics = Literal["paper", "exact"]

#: Degree-of-freedom names in state-vector order (DESIGN.md 1.1).
DOF_NAMES: dict[str, tuple[str, ...]] = {
    "quarter": ("carbody_z", "carbody_pitch", "bogie_z", "bogie_pitch", "wheelset1_z", "wheelset2_z"),
    "half": (
        "carbody_z",
        "carbody_pitch",
        "bogie1_z",
        "bogie1_pitch",
        "bogie2_z",
        "bogie2_pitch",
        "wheelset1_z",
        "wheelset2_z",
        "wheelset3_z",
        "wheelset4_z",
    ),
}

#: Number of wheel-rail contacts per model.
N_WHEELS: dict[str, int] = {"quarter": 2, "half": 4}

#: A state beyond this magnitude [m or rad] is a blow-up, not a motion: the
#: whole wagon is a few metres tall and its static deflection is below 1 m.
BLOWUP_BOUND = 100.0


def dof_names(model: str) -> tuple[str, ...]:
    """Names of the generalized coordinates of ``model`` in state order."""
    try:
        return DOF_NAMES[model]
    except KeyError:
        raise ValueError(f"model: expected one of {tuple(DOF_NAMES)}, got {model!r}") from None


def state_names(model: str) -> tuple[str, ...]:
    """Full state names ``q`` then ``q_dot`` (``_dot`` appended), length ``2 n_dof``."""
    q = dof_names(model)
    return q + tuple(f"{n}_dot" for n in q)


def contact_names(model: str) -> tuple[str, ...]:
    """``contact1 .. contactN`` (N, >= 0), leading wheelset first."""
    return tuple(f"contact{i + 1}" for i in range(N_WHEELS[model]))


class Status(enum.Enum):
    """Outcome of an integration; batch work records it instead of raising."""

    SUCCESS = "success"
    #: the state became non-finite or left ``BLOWUP_BOUND``
    BLOWUP = "blowup"
    #: the integrator itself reported failure (step size underflow, Newton failure, ...)
    SOLVER_FAILURE = "solver_failure"

    @property
    def ok(self) -> bool:
        return self is Status.SUCCESS


@dataclass(frozen=True)
class SolverSettings:
    """Integrator settings shared by the engines (each documents what it supports).

    Parameters
    ----------
    method
        Reference: ``"rk4"`` (compiled fixed step), ``"dop853-numba"``
        (compiled, adaptive) or ``"dop853"`` (scipy, adaptive). Exudyn: ``"rk44"``, ``"dopri5"`` or ``"genalpha"``.
    max_step_s
        Upper bound on the fixed step [s]. The step actually used is
        ``T / ceil(T / max_step_s)`` so that it divides the forcing period
        ``T`` exactly and stroboscopic samples fall on steps.
    rtol, atol
        Tolerances of adaptive methods (ignored by fixed-step ones).
    """

    method: str = "rk4"
    max_step_s: float = 1.0e-4
    rtol: float = 1.0e-10
    atol: float = 1.0e-12

    def __post_init__(self) -> None:
        if not (self.max_step_s > 0.0 and np.isfinite(self.max_step_s)):
            raise ValueError(f"solver.max_step_s: expected a positive finite step [s], got {self.max_step_s!r}")
        for name in ("rtol", "atol"):
            value = getattr(self, name)
            if not (value > 0.0 and np.isfinite(value)):
                raise ValueError(f"solver.{name}: expected a positive finite tolerance, got {value!r}")


def steps_per_period(period_s: float, max_step_s: float) -> int:
    """Smallest number of equal steps per forcing period with step <= ``max_step_s``."""
    return max(1, int(np.ceil(period_s / max_step_s - 1e-9)))


@dataclass(frozen=True)
class Trajectory:
    """Samples of one integration.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times [s] (a prefix of the requested ``t_eval`` when ``status`` is not SUCCESS).
    y : ndarray, shape (n, 2 n_dof)
        States ``[q, q_dot]`` in SI (m, rad, m/s, rad/s), positive downward.
    contact_forces : ndarray, shape (n, n_wheels)
        Wheel-rail forces [N], >= 0.
    status : Status
    message : str
        Human-readable detail for a non-SUCCESS status.
    state_names : tuple of str
        Column names of ``y``.
    """

    t: np.ndarray
    y: np.ndarray
    contact_forces: np.ndarray
    status: Status
    state_names: tuple[str, ...]
    message: str = ""

    @property
    def n_dof(self) -> int:
        return self.y.shape[1] // 2

    @property
    def q(self) -> np.ndarray:
        """Displacements, shape (n, n_dof)."""
        return self.y[:, : self.n_dof]

    @property
    def qdot(self) -> np.ndarray:
        """Velocities, shape (n, n_dof)."""
        return self.y[:, self.n_dof :]


@dataclass(frozen=True)
class FlowResult:
    """States after a flow over ``[t0, t0 + duration]``.

    Attributes
    ----------
    y : ndarray, shape (k, 2 n_dof)
        Final states, one row per input state.
    status : Status
        SUCCESS only when every row succeeded.
    message : str
    """

    y: np.ndarray
    status: Status
    message: str = ""


@dataclass(frozen=True)
class StaticEquilibrium:
    """Static equilibrium on flat track, zero velocity.

    Attributes
    ----------
    q : ndarray, shape (n_dof,)
        Displacements from the unloaded reference [m, rad], positive downward.
    contact_forces : ndarray, shape (n_wheels,)
        Wheel-rail forces [N].
    residual : float
        Max-norm of the force residual divided by the largest weight [-].
    """

    q: np.ndarray
    contact_forces: np.ndarray
    residual: float

    def state(self) -> np.ndarray:
        """``[q, 0]``, shape (2 n_dof,): the start of every simulation."""
        return np.concatenate([self.q, np.zeros_like(self.q)])


@dataclass(frozen=True)
class LinearModes:
    """Linear modes about static equilibrium on flat track, sorted by frequency.

    Attributes
    ----------
    eigenvalues : ndarray, shape (n_dof,), complex
        One eigenvalue of each conjugate pair (Im >= 0), or the real ones of overdamped modes.
    frequencies_hz : ndarray, shape (n_dof,)
        Undamped natural frequency ``|lambda| / 2 pi`` [Hz].
    damping_ratios : ndarray, shape (n_dof,)
        ``zeta = -Re(lambda) / |lambda|`` [-].
    shapes : ndarray, shape (n_dof, n_dof), complex
        Column ``j`` is the displacement part of mode ``j``, scaled to unit max-abs.
    """

    eigenvalues: np.ndarray
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray

    @classmethod
    def from_state_eigen(cls, eigenvalues: np.ndarray, eigenvectors: np.ndarray, n_dof: int) -> LinearModes:
        """Build from the ``2 n_dof`` eigenpairs of the first-order system matrix.

        Keeps one eigenvalue per complex pair (Im > 0); for an overdamped
        (real) pair, keeps the slower one. The selection is the same for every
        engine, so their modes compare entry by entry.
        """
        lam = np.asarray(eigenvalues, dtype=complex)
        vec = np.asarray(eigenvectors, dtype=complex)
        tol = 1e-9 * max(1.0, float(np.max(np.abs(lam))))
        complex_idx = [i for i in range(lam.size) if lam[i].imag > tol]
        real_idx = sorted((i for i in range(lam.size) if abs(lam[i].imag) <= tol), key=lambda i: abs(lam[i]))
        # An overdamped pair gives two real eigenvalues; keep the slower half of the real ones.
        keep = complex_idx + real_idx[: max(0, n_dof - len(complex_idx))]
        keep = sorted(keep, key=lambda i: abs(lam[i]))[:n_dof]
        lam_k = lam[keep]
        shapes = vec[:n_dof, keep]
        scale = np.max(np.abs(shapes), axis=0)
        scale[scale == 0.0] = 1.0
        # Phase-normalise so the largest entry is real positive: shapes compare across engines.
        peak = shapes[np.argmax(np.abs(shapes), axis=0), np.arange(shapes.shape[1])]
        shapes = shapes / (peak / np.abs(peak)) / scale
        mag = np.abs(lam_k)
        return cls(
            eigenvalues=lam_k,
            frequencies_hz=mag / (2.0 * np.pi),
            damping_ratios=-lam_k.real / np.where(mag > 0.0, mag, 1.0),
            shapes=shapes,
        )


class WagonShape:
    """``state_names``, ``n_dof`` and ``n_wheels`` of a model, derived from its ``model`` attribute.

    The DESIGN.md 1.1 names every engine shares; an engine class inherits this
    rather than spelling the three properties out again.
    """

    model: str

    @property
    def state_names(self) -> tuple[str, ...]:
        return state_names(self.model)

    @property
    def n_dof(self) -> int:
        return len(dof_names(self.model))

    @property
    def n_wheels(self) -> int:
        return N_WHEELS[self.model]


@runtime_checkable
class Model(Protocol):
    """A planar (later 3D) wagon that an analysis can run, whatever engine is behind it.

    Rules every implementation follows (the conformance test checks each one):

    1. ``state_names`` are the DESIGN.md 1.1 names: the ``n_dof`` coordinates,
       then their ``_dot`` velocities. A state ``y`` is a float array of shape
       ``(2 n_dof,)`` in that order, SI units, displacements positive downward
       from the unloaded reference (springs unstressed, wheels touching flat rail).
    2. ``static_equilibrium()`` solves the equilibrium on flat track with zero
       velocity (never a guess) and reports its residual.
    3. ``linear_modes()`` linearises about that equilibrium on flat track
       (contacts closed) and returns modes sorted by frequency.
    4. ``simulate(y0, t_eval, speed_m_s, t0=0.0)`` integrates from ``y0`` at
       ``t0`` and returns states at exactly the times ``t_eval`` (sorted,
       ``t_eval[0] >= t0``). Time ``t = 0`` is when the leading wheelset enters
       the irregularity. It is pure: no state survives between calls.
    5. A numerical failure (non-finite state, a state beyond ``BLOWUP_BOUND``,
       the integrator's own failure) is reported in ``Trajectory.status`` with
       the samples computed before it; it never raises.
    6. ``flow(y0s, t0, duration, speed_m_s)`` maps each row of ``y0s`` (shape
       ``(k, 2 n_dof)``) independently from ``t0`` to ``t0 + duration``: the
       Poincaré map when ``duration`` is the forcing period and ``t0`` a
       multiple of it. Rows must not interact, so perturbed copies can be
       flowed together for finite-difference monodromy or Benettin's method.
    7. ``speed_m_s`` must be positive and finite; invalid input raises
       ``ValueError`` before any integration starts.
    8. Results depend only on ``(params, model, options)`` fixed at
       construction and the call's arguments.
    """

    engine: str
    model: ModelKind
    params: WagonParameters
    kinematics: Kinematics
    solver: SolverSettings

    @property
    def state_names(self) -> tuple[str, ...]: ...

    @property
    def n_dof(self) -> int: ...

    @property
    def n_wheels(self) -> int: ...

    def static_equilibrium(self) -> StaticEquilibrium: ...

    def linear_modes(self) -> LinearModes: ...

    def simulate(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float, t0: float = 0.0) -> Trajectory: ...

    def flow(self, y0s: np.ndarray, t0: float, duration: float, speed_m_s: float) -> FlowResult: ...


@runtime_checkable
class TangentModel(Model, Protocol):
    """A model that also integrates its tangent-linear (variational) equations exactly.

    ``flow_tangent(y0, t0, duration, speed_m_s, Q0)`` returns ``(y1, Q1, status)``
    where ``Q1 = dPhi/dy0 @ Q0`` (shape ``(2 n_dof, m)``) is propagated by the
    exact Jacobian of the right-hand side along the trajectory.
    """

    def flow_tangent(
        self, y0: np.ndarray, t0: float, duration: float, speed_m_s: float, Q0: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, Status]: ...


def check_speed(speed_m_s: float) -> float:
    """Validate a train speed [m/s]; raise ``ValueError`` naming the field."""
    speed = float(speed_m_s)
    if not (np.isfinite(speed) and speed > 0.0):
        raise ValueError(f"speed: expected a positive finite speed, got {speed_m_s!r} m/s")
    return speed


def check_finite_state(y: np.ndarray) -> tuple[Status, str]:
    """Classify a state (or array of states) as SUCCESS or BLOWUP."""
    y = np.asarray(y)
    if not np.all(np.isfinite(y)):
        return Status.BLOWUP, "state became non-finite"
    peak = float(np.max(np.abs(y))) if y.size else 0.0
    if peak > BLOWUP_BOUND:
        return Status.BLOWUP, f"state magnitude {peak:.3g} exceeds the blow-up bound {BLOWUP_BOUND:g}"
    return Status.SUCCESS, ""


KMH_PER_M_S = 3.6


def kmh_to_m_s(speed_kmh: float) -> float:
    return float(speed_kmh) / KMH_PER_M_S


def m_s_to_kmh(speed_m_s: float) -> float:
    return float(speed_m_s) * KMH_PER_M_S
