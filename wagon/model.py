"""The ``Model`` protocol both engines implement, and the typed results they return.

Everything that crosses the boundary between an engine (``reference_ode``,
``mbs_models.exudyn``, each for the quarter, half and full wagon) and the analyses (``comparison``) is defined
here: state names, :class:`Status`, :class:`Trajectory`, :class:`FlowResult`,
:class:`TangentFlow`, :class:`StaticEquilibrium`, :class:`LinearModes`, :class:`SolverSettings`, and
:func:`check_static_equilibrium`, the one plausibility check of a static
equilibrium that every engine applies.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

import numpy as np

from wagon.contact import hertz_compression
from wagon.layout import LATERAL_KINDS, Layout, coordinate_of, is_rotation, kind_layout
from wagon.layout import MODEL_KINDS as MODEL_KINDS  # re-exported: the registered kinds (wagon/layout.py)
from wagon.parameters import WagonParameters
from wagon.track import Track
from wagon.units import KMH_PER_M_S, kmh_to_m_s, m_s_to_kmh  # noqa: F401 (re-exported)

ModelKind = Literal["quarter", "half", "full"]
Kinematics = Literal["paper", "exact"]

# State names, n_dof, contact names and n_wheels derive from each kind's layout (wagon/layout.py), the
# one description of a model kind.

#: A state beyond this magnitude [m or rad] is a blow-up, not a motion: the
#: whole wagon is a few metres tall and its static deflection is below 1 m.
BLOWUP_BOUND = 100.0

#: A static displacement beyond this [m] is not an equilibrium of a wagon on its suspension: the
#: wagon is a few metres tall; the largest in the presets is 0.84 m (car body, paper preset, half model).
STATIC_DISPLACEMENT_BOUND_M = 10.0
#: A static pitch beyond this [rad] (29 degrees) is not a wagon standing on its wheels, and far outside
#: the small-angle (paper) equations; the largest in the presets is 0.011 rad (paper preset, quarter model).
STATIC_PITCH_BOUND_RAD = 0.5

#: Force scale [N] of the static residual of a model without weight (no wheel, and no gravity in its plane, e.g.
#: a body in the horizontal plane): its equilibrium is the unloaded reference, and the residual is read in newtons.
NO_WEIGHT_SCALE_N = 1.0

#: Largest accepted ``|sum of contact forces - static wheel load| / static wheel load`` [-]. Equilibria
#: accepted at the engines' residual limit (1e-9 of the largest weight, over at most 10 coordinates) are
#: off by < 2e-8 (measured: < 4e-13 for every preset, model and engine); a spurious root is off by O(1).
STATIC_BALANCE_TOL = 1.0e-6
#: Largest static wheel-rail compression [m]. Hertz's law is a small-strain law: the compression is a small
#: fraction of the contact patch (a few mm across); the presets' is 0.11-0.12 mm. A rolling radius of 1e-30 m
#: once gave 1.86 m, accepted.
STATIC_COMPRESSION_BOUND_M = 5.0e-3


class ComputationError(RuntimeError):
    """A computation a user asked for failed (no equilibrium, a solver failure); the message is one line.

    Raised where going on would produce garbage, e.g. starting a simulation
    from a failed static equilibrium; the command line reports it as exit 1.
    """


def dof_names(model: str) -> tuple[str, ...]:
    """Names of the generalized coordinates of ``model`` in state order (its layout's, docs/model.md §1.3)."""
    return kind_layout(model).dof_names


def state_names(model: str) -> tuple[str, ...]:
    """Full state names ``q`` then ``q_dot`` (``_dot`` appended), length ``2 n_dof``."""
    q = dof_names(model)
    return q + tuple(f"{n}_dot" for n in q)


def contact_names(model: str) -> tuple[str, ...]:
    """The contacts of ``model``'s layout, leading wheelset first: ``contact1 .. contactN`` (N >= 0) planar."""
    return kind_layout(model).contact_names


def n_wheels(model: str) -> int:
    """Number of wheel-rail contacts of ``model`` (its layout's)."""
    return kind_layout(model).n_wheels


class Status(enum.Enum):
    """Outcome of an integration; batch work records it instead of raising."""

    SUCCESS = "success"
    #: the state became non-finite or left ``BLOWUP_BOUND``
    BLOWUP = "blowup"
    #: the integrator itself reported failure (step size underflow, Newton failure, ...), or a
    #: static solver's answer is not an equilibrium (:func:`check_static_equilibrium`)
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
        Wheel-rail forces [N]: a vertical kind's normal forces (>= 0); a lateral kind's lateral creep forces
        ``F_y`` (track axes, to the left; docs/model.md §7.3).
    accelerations : ndarray, shape (n, n_dof)
        ``q''`` at each sample [m/s^2, rad/s^2]: the engine's own equations of motion evaluated at the
        sampled state and time (not a difference of samples), as ride criteria need them.
    status : Status
    message : str
        Human-readable detail for a non-SUCCESS status.
    state_names : tuple of str
        Column names of ``y``.
    """

    t: np.ndarray
    y: np.ndarray
    contact_forces: np.ndarray
    accelerations: np.ndarray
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
    status : Status
        SUCCESS, or SOLVER_FAILURE when the static solver failed or its answer
        is not a plausible equilibrium (:func:`check_static_equilibrium`);
        ``q`` and ``contact_forces`` are then the solver's last iterate.
    message : str
        Why, for a non-SUCCESS status (one line).
    """

    q: np.ndarray
    contact_forces: np.ndarray
    residual: float
    status: Status = Status.SUCCESS
    message: str = ""

    def checked(self) -> StaticEquilibrium:
        """This equilibrium if its status is SUCCESS; raise :class:`ComputationError` otherwise."""
        if not self.status.ok:
            raise ComputationError(f"static equilibrium: {self.message}")
        return self

    def state(self) -> np.ndarray:
        """``[q, 0]``, shape (2 n_dof,): the start of every simulation.

        Raises
        ------
        ComputationError
            If the equilibrium failed: nothing may start from a state that is not one.
        """
        q = self.checked().q
        return np.concatenate([q, np.zeros_like(q)])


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
    def of_state_matrix(cls, a: np.ndarray, n_dof: int) -> LinearModes:
        """The modes of the first-order system ``y' = A y``, ``A`` of shape ``(2 n_dof, 2 n_dof)`` (its eigenpairs
        by LAPACK's ``geev``, then :meth:`from_state_eigen`): every engine's linearisation ends here."""
        eigenvalues, eigenvectors = np.linalg.eig(np.asarray(a, dtype=float))
        return cls.from_state_eigen(eigenvalues, eigenvectors, n_dof)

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
    """``state_names``, ``n_dof`` and ``n_wheels`` of a wagon model, derived from its ``layout``.

    The docs/model.md §1.3 names every engine shares; an engine class inherits this
    rather than spelling the three properties out again. The class sets ``layout``
    (:func:`wagon.layout.layout` of its parameters and kind) and ``track``.
    """

    model: str
    layout: Layout
    track: Track

    @property
    def state_names(self) -> tuple[str, ...]:
        q = self.layout.dof_names
        return q + tuple(f"{n}_dot" for n in q)

    @property
    def n_dof(self) -> int:
        return self.layout.n_dof

    @property
    def n_wheels(self) -> int:
        return self.layout.n_wheels


@runtime_checkable
class Model(Protocol):
    """A wagon (planar or the full 3D one) that an analysis can run, whatever engine is behind it.

    Rules every implementation follows (the conformance test checks each one):

    1. ``state_names`` are the docs/model.md §1.3 names: the ``n_dof`` coordinates,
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
    9. ``track`` (:class:`wagon.track.Track`) is the forcing: its period at a
       speed (``None`` when it has none), the time from which it is periodic and
       each wheel's input. Analyses ask it, never wagon parameters, so any
       forced system with a ``track`` can be analysed (tests/toy_models.py).

    A wagon built by an engine is also a :class:`WagonModel` (its ``params`` and
    ``model`` kind); the analyses need only this protocol.
    """

    engine: str
    kinematics: Kinematics
    solver: SolverSettings
    track: Track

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
class WagonModel(Model, Protocol):
    """A :class:`Model` that is a wagon of docs/model.md: its parameters, its kind and the kind's layout.

    Every engine's ``build_model`` returns one; ``layout`` (wagon/layout.py) is the
    physical description the engine built from, and ``state_names``, ``n_dof`` and
    ``n_wheels`` are the layout's.
    """

    model: ModelKind
    params: WagonParameters
    layout: Layout


@dataclass(frozen=True)
class TangentFlow:
    """A state and its tangent vectors after a flow over ``[t0, t0 + duration]``.

    Attributes
    ----------
    y : ndarray, shape (2 n_dof,)
        Final state [m, rad, m/s, rad/s].
    Q : ndarray, shape (2 n_dof, p)
        ``dPhi/dy0 @ Q0``: the initial tangent vectors ``Q0`` carried by the flow's derivative (SI per unit
        of ``Q0``).
    status : Status
    message : str
        Why, for a non-SUCCESS status (one line).
    """

    y: np.ndarray
    Q: np.ndarray
    status: Status
    message: str = ""


@runtime_checkable
class TangentModel(Model, Protocol):
    """A model that also integrates its tangent-linear (variational) equations exactly.

    ``flow_tangent(y0, t0, duration, speed_m_s, Q0)`` returns a :class:`TangentFlow`
    whose ``Q = dPhi/dy0 @ Q0`` (shape ``(2 n_dof, p)``) is propagated by the
    exact Jacobian of the right-hand side along the trajectory. A numerical
    failure is its status and message, as for ``simulate`` (rule 5); it never raises.
    """

    def flow_tangent(
        self, y0: np.ndarray, t0: float, duration: float, speed_m_s: float, Q0: np.ndarray
    ) -> TangentFlow: ...


@runtime_checkable
class AutonomousModel(Model, Protocol):
    """A model without forcing at constant speed (the lateral kinds on straight, perfect track, docs/model.md §7).

    Its state derivative depends on the state and the speed only, so a time origin means nothing and a periodic
    motion's period is an unknown (docs/analyses.md §11). Rules beyond :class:`Model`'s (the conformance test
    checks each one):

    A1. ``equilibrium(speed_m_s)`` is the steady state, shape ``(2 n_dof,)``, whose vector field vanishes at that
        speed (for a wheelset on straight track: centred running, ``y = psi = 0``).
    A2. ``vector_field(y, speed_m_s)`` is ``dy/dt`` at one state, shape ``(2 n_dof,)``, SI units: the right-hand
        side that ``flow`` integrates; ``vector_fields(ys, speed_m_s)`` is the same for every row of ``ys``,
        shape ``(k, 2 n_dof)`` (an engine that builds a system per call evaluates them in one: a finite-difference
        Jacobian needs ``4 n_dof`` of them).
    A3. ``flow`` and ``simulate`` give the same states whatever ``t0`` (autonomy), and ``flow`` is smooth in its
        ``duration`` (a duration off the step grid ends with a partial step, never rounded to the grid): shooting
        for a cycle of unknown period differentiates the flow in it.
    A4. ``simulate_ramp(y0, t_eval, speed_m_s, deceleration_m_s2)`` integrates from ``y0`` at ``t_eval[0]`` (there
        is no separate ``t0``) with the speed ``V(t) = speed_m_s - deceleration_m_s2 (t - t_eval[0])`` in the force
        laws (the bodies' own motion is in the moving frame; the speed enters the contact law only); a positive
        deceleration slows down. A speed that would leave the model's accepted range before ``t_eval[-1]`` is a
        ``ValueError`` before anything is integrated.
    """

    def equilibrium(self, speed_m_s: float) -> np.ndarray: ...

    def vector_field(self, y: np.ndarray, speed_m_s: float) -> np.ndarray: ...

    def vector_fields(self, ys: np.ndarray, speed_m_s: float) -> np.ndarray: ...

    def simulate_ramp(self, y0: np.ndarray, t_eval: np.ndarray, speed_m_s: float,
                      deceleration_m_s2: float) -> Trajectory: ...


@runtime_checkable
class JacobianModel(AutonomousModel, Protocol):
    """An autonomous model that also gives the exact Jacobian of its vector field.

    ``vector_field_jacobian(y, speed_m_s)`` is ``d vector_field / d y``, shape ``(2 n_dof, 2 n_dof)``; an analysis
    uses it instead of finite differences (the equilibrium's eigenvalues, the root locus and the Hopf point).
    """

    def vector_field_jacobian(self, y: np.ndarray, speed_m_s: float) -> np.ndarray: ...


@runtime_checkable
class KinkLocatingModel(AutonomousModel, Protocol):
    """An autonomous model whose integrator locates the kinks of its vector field (docs/analyses.md §11.4) and can
    also step across them.

    ``locates_kinks`` says which this instance does; ``stepping_across_kinks()`` is the same model integrated by the
    same fixed-step method with every stage evaluated on its own state's side of each kink and no step split: what
    an engine without event location integrates, so that the two compare by the same integrator.
    """

    @property
    def locates_kinks(self) -> bool: ...

    def stepping_across_kinks(self) -> AutonomousModel: ...


#: Speeds the study accepts [km/h], in the command line and the Python API alike. The cost of every analysis
#: grows as the forcing period T = d / V (its steps per period at the fixed 1e-4 s step): at 1 km/h, T = 38.9 s
#: for the paper's d = 10.8 m, 389 000 steps per period, so the default Lyapunov run (1200 periods) takes minutes,
#: and towards 0 km/h a run never ends. Below walking pace there is no vibration to study. 500 km/h is beyond any
#: freight wagon and beyond where the irregularity model means anything (and a period of 1e-8 s, at 1e9 m/s, is
#: below the integrators' step: an "orbit" found there is no motion).
MIN_SPEED_KMH = 1.0
MAX_SPEED_KMH = 500.0
#: The lateral kinds' upper bound [km/h] (200 m/s, docs/model.md §7): a single wheelset held as stiffly as the
#: cooperrider preset's hunts only far above any running speed, and its critical speed must be inside the range.
MAX_LATERAL_SPEED_KMH = 720.0


def check_lateral_speed(speed_m_s: float) -> float:
    """A lateral kind's speed [m/s], in [MIN_SPEED_KMH, MAX_LATERAL_SPEED_KMH]; ``ValueError`` naming ``speed``."""
    return check_speed(speed_m_s, MAX_LATERAL_SPEED_KMH)


def speedless_modes_error(model_kind: str) -> ComputationError:
    """What a lateral kind's ``linear_modes()`` raises: its linearisation depends on the speed (creep damping
    ``~ 1/V``), so its modes are ``linear_modes_at(speed)``'s (every engine's, one message)."""
    return ComputationError(f"modes: the {model_kind} model's linearisation depends on the speed (creep damping "
                            "~ 1/V); give a speed (linear_modes_at, or wagon-study modes --speed)")


def max_speed_kmh(model_kind: str) -> float:
    """The highest speed [km/h] a model kind accepts: :data:`MAX_LATERAL_SPEED_KMH` for the lateral kinds,
    :data:`MAX_SPEED_KMH` for the wagon's."""
    return MAX_LATERAL_SPEED_KMH if model_kind in LATERAL_KINDS else MAX_SPEED_KMH


def check_speed(speed_m_s: float, max_kmh: float = MAX_SPEED_KMH) -> float:
    """Validate a train speed [m/s], in [MIN_SPEED_KMH, ``max_kmh``]; raise ``ValueError`` naming the field."""
    try:
        speed = float(speed_m_s)
    except (TypeError, ValueError):
        raise ValueError(f"speed: expected a speed in m/s, got {speed_m_s!r}") from None
    if not (np.isfinite(speed) and speed > 0.0):
        raise ValueError(f"speed: expected a positive finite speed, got {speed_m_s!r} m/s")
    low, high = kmh_to_m_s(MIN_SPEED_KMH), kmh_to_m_s(max_kmh)
    if not low <= speed <= high:
        raise ValueError(
            f"speed: expected a speed in [{low:.4g}, {high:.4g}] m/s ({MIN_SPEED_KMH:g}-{max_kmh:g} km/h), "
            f"got {speed_m_s!r} m/s"
        )
    return speed


def static_wheel_load_n(params: WagonParameters) -> float:
    """Force every wheel carries in static equilibrium on flat track [N], the same in both models.

    Every support in docs/model.md §2 is symmetric about the centre of mass of
    the body it carries (secondaries at ``-l, +l`` on the car body, primaries
    at ``-L, +L`` on a bogie), so statics alone splits the weight: a bogie
    carries half the car body (the other half rests on the second bogie, or
    on fixed ground in the quarter model), a wheel half its bogie's load plus
    its own weight: ``g (m1 / 4 + m2 / 2 + m_wheelset)``.
    """
    mass = params.carbody.mass_kg / 4.0 + params.bogie.mass_kg / 2.0 + params.wheelset.mass_kg
    return mass * params.environment.gravity_m_per_s2


def check_static_equilibrium(eq: StaticEquilibrium, params: WagonParameters, model: str) -> StaticEquilibrium:
    """``eq`` with its status set to SOLVER_FAILURE unless it is a plausible equilibrium on flat track.

    A solver can converge, to a tiny relative residual, on a state that is
    not the wagon standing on its wheels (e.g. a Hertz law so soft that the
    springs reach a spurious balance kilometres down). So, independently of
    the solver's residual, the equilibrium must

    - be finite, every displacement within :data:`STATIC_DISPLACEMENT_BOUND_M`
      and every pitch within :data:`STATIC_PITCH_BOUND_RAD`;
    - have every wheel in contact (force > 0 N);
    - carry the weight: the contact forces sum to ``n_wheels`` times
      :func:`static_wheel_load_n` within :data:`STATIC_BALANCE_TOL` of it.

    An ``eq`` that already failed is returned unchanged.

    Parameters
    ----------
    eq : StaticEquilibrium
        The solver's answer (``q`` [m, rad], ``contact_forces`` [N]).
    params : WagonParameters
    model : {"quarter", "half"}
    """
    if not eq.status.ok:
        return eq
    names = dof_names(model)
    q = np.asarray(eq.q, dtype=float)
    forces = np.asarray(eq.contact_forces, dtype=float)
    # a full wagon's two wheels of a wheelset share the planar wheel's load (hertz_scale 1/2 each)
    contacts = kind_layout(model).contacts
    expected = sum(c.hertz_scale for c in contacts) * static_wheel_load_n(params)
    message = ""
    if contacts and not expected > 0.0:
        message = f"the wheels carry no weight ({expected:.3g} N): gravity must be positive"
    elif not (np.all(np.isfinite(q)) and np.all(np.isfinite(forces))):
        message = "the solver's state or contact forces are not finite"
    else:
        for name, value in zip(names, q, strict=True):
            angle = is_rotation(coordinate_of(name))
            bound = STATIC_PITCH_BOUND_RAD if angle else STATIC_DISPLACEMENT_BOUND_M
            if abs(value) > bound:
                unit = "rad" if angle else "m"
                message = f"{name} = {value:.3g} {unit} is beyond the bound of {bound:g} {unit}"
                break
    if not message and not np.all(forces > 0.0):
        lifted = [int(i) + 1 for i in np.flatnonzero(~(forces > 0.0))]
        message = f"wheel(s) {lifted} carry no load (every wheel is in contact at rest on flat track)"
    if not message:
        for i, (contact, force) in enumerate(zip(contacts, forces, strict=True)):
            compression = hertz_compression(float(force) / contact.hertz_scale, params.hertz_coefficient)
            if compression > STATIC_COMPRESSION_BOUND_M:
                message = (f"wheel {i + 1}'s Hertz compression {compression:.3g} m is beyond the bound of "
                           f"{STATIC_COMPRESSION_BOUND_M:g} m (a small-strain law; check wheelset.rolling_radius_m)")
                break
    if not message and contacts:
        imbalance = abs(float(np.sum(forces)) - expected) / expected
        if not imbalance <= STATIC_BALANCE_TOL:
            message = (
                f"contact forces sum to {np.sum(forces):.4g} N against a static wheel load of {expected:.4g} N "
                f"(relative imbalance {imbalance:.3g} > {STATIC_BALANCE_TOL:g})"
            )
    if not message:
        return eq
    return dataclasses.replace(
        eq, status=Status.SOLVER_FAILURE, message=f"the solver's answer is not an equilibrium: {message}"
    )


def check_exact_kinematics(engine_label: str, kinematics: str | None) -> None:
    """``ValueError`` naming ``kinematics`` unless it is ``"exact"`` or ``None`` (the default): a multibody engine
    has exact rigid-body kinematics only; the paper's small-angle equations are the reference's (docs/model.md §5)."""
    if kinematics not in (None, "exact"):
        raise ValueError(
            f'kinematics: the {engine_label} engine has exact rigid-body kinematics only ("exact"); got '
            f"{kinematics!r}. Use the reference engine for the paper's small-angle equations."
        )


def state_rows(ys: np.ndarray, n_dof: int, name: str = "ys") -> np.ndarray:
    """``ys`` as a C-contiguous float array of shape (k, 2 n_dof); ``ValueError`` naming ``name`` otherwise."""
    ys = np.ascontiguousarray(np.atleast_2d(ys), dtype=float)
    if ys.ndim != 2 or ys.shape[1] != 2 * n_dof:
        raise ValueError(f"{name}: expected shape (k, {2 * n_dof}), got {ys.shape}")
    return ys


def flow_inputs(y0s: np.ndarray, t0: float, duration: float, n_dof: int) -> np.ndarray:
    """``y0s`` as a C-contiguous float array of shape (k, 2 n_dof), ``k >= 1``; ``ValueError`` naming ``y0s``, ``t0``
    (a finite time [s]) or ``duration`` (a finite time >= 0 [s]) otherwise: the input check of every engine's
    ``flow`` (an engine that builds a system of ``k`` copies has none to build for no row)."""
    y0s = state_rows(y0s, n_dof, "y0s")
    if y0s.shape[0] < 1:
        raise ValueError(f"y0s: expected shape (k, {2 * n_dof}) with k >= 1, got {y0s.shape}")
    if not np.isfinite(t0):
        raise ValueError(f"t0: expected a finite time [s], got {t0!r}")
    if not (duration >= 0.0 and np.isfinite(duration)):
        raise ValueError(f"duration: expected a finite time >= 0 [s], got {duration!r}")
    return y0s


def simulation_times(t_eval: np.ndarray, t0: float) -> np.ndarray:
    """``t_eval`` as a float array of sorted, finite times >= ``t0`` [s]; ``ValueError`` naming ``t_eval``
    otherwise: the input check of every engine's ``simulate`` (protocol rules 4 and 7). C-contiguous, as the
    compiled integrators read it."""
    t_eval = np.ascontiguousarray(t_eval, dtype=float)
    if t_eval.ndim != 1 or t_eval.size == 0 or not np.all(np.isfinite(t_eval)):
        raise ValueError("t_eval: expected a non-empty 1D array of finite times [s]")
    if np.any(np.diff(t_eval) < 0.0) or t_eval[0] < t0:
        raise ValueError(f"t_eval: expected sorted times >= t0 = {t0}, got t_eval[0] = {t_eval[0]}")
    return t_eval


def ramp_inputs(t_eval: np.ndarray, speed_m_s: float, deceleration_m_s2: float) -> tuple[np.ndarray, float, float]:
    """``(t_eval, speed, deceleration)`` of an ``AutonomousModel.simulate_ramp`` call (rule A4), checked: sorted
    finite times (the ramp starts at ``t_eval[0]``), a finite deceleration [m/s^2], and a speed within the lateral
    kinds' range at both ends of the ramp; ``ValueError`` naming the input otherwise."""
    speed = check_lateral_speed(speed_m_s)
    t_eval = np.ascontiguousarray(t_eval, dtype=float)
    t_eval = simulation_times(t_eval, float(t_eval.ravel()[0]) if t_eval.size else 0.0)
    rate = float(deceleration_m_s2)
    if not math.isfinite(rate):
        raise ValueError(f"deceleration: expected a finite rate [m/s^2], got {deceleration_m_s2!r}")
    check_lateral_speed(speed - rate * float(t_eval[-1] - t_eval[0]))
    return t_eval, speed, rate


def screened_flow(y: np.ndarray) -> FlowResult:
    """A flow's end states with every row that left :data:`BLOWUP_BOUND` or became non-finite set to NaN and the
    result BLOWUP, naming the rows (the other rows are kept: protocol rule 6, rows do not interact)."""
    failed = np.flatnonzero(~np.all(np.isfinite(y) & (np.abs(y) <= BLOWUP_BOUND), axis=1))
    if failed.size:
        y = y.copy()
        y[failed] = np.nan
        return FlowResult(y=y, status=Status.BLOWUP, message=f"rows {failed.tolist()} left |y| <= {BLOWUP_BOUND:g} "
                          "or became non-finite (set to NaN)")
    return FlowResult(y=y, status=Status.SUCCESS)


#: Step [m, rad, m/s, rad/s] of a multibody engine's central-difference Jacobian of a lateral kind's vector field
#: (:func:`richardson_jacobian`). The creep saturation's term ``F_lin |F_lin| / (3 mu N0)`` (docs/model.md §7.3) is
#: C1 but not C2 at zero creepage: it leaves one central difference ``D(h)`` an error ``f22 h / (3 mu N0)``
#: relative (2e-5 at this ``h``, cooperrider), linear in ``h``, which the combination cancels; what stays is the
#: law's ``beta^2`` term (1e-10) and the round-off of a point's position, a difference of O(1 m) global
#: coordinates, ``eps / h`` (2e-9). Measured against the reference's exact Jacobian: tests/test_lateral_exudyn.py,
#: tests/test_mujoco_lateral.py.
LATERAL_JACOBIAN_STEP = 1.0e-7


def richardson_jacobian(rates: Callable[[np.ndarray], np.ndarray], y: np.ndarray, step: float) -> np.ndarray:
    """``d rates / d y`` at ``y`` (shape (n,)) by central differences at ``step`` and ``step / 2``, combined as
    ``2 D(h/2) - D(h)`` (Richardson: the error linear in ``h`` of a C1, not C2, law cancels), shape (n, n).

    ``rates`` maps states of shape (k, n) to their rates (k, n); it is called once, with all ``4 n`` perturbed
    states, so that an engine can evaluate them together.
    """
    y = np.asarray(y, dtype=float)
    n = y.size
    steps = (step, 0.5 * step)
    rows = np.concatenate([np.vstack([y + h * np.eye(n), y - h * np.eye(n)]) for h in steps])
    out = np.asarray(rates(rows), dtype=float)
    diffs = [(out[2 * n * i: 2 * n * i + n] - out[2 * n * i + n: 2 * n * (i + 1)]).T / (2.0 * h)
             for i, h in enumerate(steps)]
    return 2.0 * diffs[1] - diffs[0]


def check_finite_state(y: np.ndarray) -> tuple[Status, str]:
    """Classify a state (or array of states) as SUCCESS or BLOWUP."""
    y = np.asarray(y)
    if not np.all(np.isfinite(y)):
        return Status.BLOWUP, "state became non-finite"
    peak = float(np.max(np.abs(y))) if y.size else 0.0
    if peak > BLOWUP_BOUND:
        return Status.BLOWUP, f"state magnitude {peak:.3g} exceeds the blow-up bound {BLOWUP_BOUND:g}"
    return Status.SUCCESS, ""
