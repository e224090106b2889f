"""Exudyn solver settings and the chunked time integration that hits every sample time exactly.

Integrators (``SolverSettings.method``):

* ``"rk44"`` (default): Exudyn's explicit classical Runge-Kutta, fixed step
  ``h = T / N`` with ``N = steps_per_period(T, max_step_s)``, so the step
  divides the forcing period ``T = d / V`` and stroboscopic samples at
  ``t = n T`` fall on steps. Fourth order; the same scheme and grid as the
  reference's compiled RK4, so engine differences at equal steps are round-off
  plus the O(h^4) difference of where each scheme evaluates the (identical)
  forces. Chosen as default because it is the cheapest accurate choice for a
  small, non-stiff system and a Hertz force with a kink at contact loss
  (adaptive control gains nothing there).
* ``"dopri5"``: Exudyn's adaptive Dormand-Prince 5(4) with ``rtol``/``atol``;
  ``max_step_s`` caps the step. Every sample time is an integration end
  point, so samples are exact. In one system of several copies the step
  size is shared by all copies.
* ``"genalpha"``: Exudyn's implicit generalized-alpha (second order) with a
  fixed step ``T / N`` and spectral radius :data:`GENALPHA_SPECTRAL_RADIUS`.

The accuracy of each at its default step is measured and bounded in
``tests/test_mbs_engine.py`` (``test_accuracy_of_each_method``).

Exudyn's explicit solvers finish "successfully" on states of 1e290, so the
caller checks every sample with :func:`wagon.model.check_finite_state`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import exudyn as exu
import numpy as np

from wagon.model import SolverSettings

#: Exudyn default chosen for this engine: RK44 (the cheapest accurate one, module docstring), steps <= 0.1 ms.
DEFAULT_SOLVER = SolverSettings(method="rk44", max_step_s=1.0e-4)

METHODS: dict[str, exu.DynamicSolverType] = {
    "rk44": exu.DynamicSolverType.RK44,
    "dopri5": exu.DynamicSolverType.DOPRI5,
    "genalpha": exu.DynamicSolverType.GeneralizedAlpha,
}

#: Generalized-alpha numerical damping: Exudyn requires < 1 with position-level
#: constraints (our horizontal-coordinate constraints); 0.99 keeps the
#: high-frequency damping negligible over the wagon's 1-100 Hz modes.
GENALPHA_SPECTRAL_RADIUS = 0.99

#: Newton tolerances of generalized-alpha and the static solver: far below
#: the 1e-9 relative agreement the cross-validation asks for.
NEWTON_RELATIVE_TOLERANCE = 1.0e-12
NEWTON_ABSOLUTE_TOLERANCE = 1.0e-10

#: A chunk length within this relative distance of a whole number of grid steps
#: is that number of steps (sample times are sums of periods and float round-off).
GRID_TOLERANCE = 1.0e-7

#: Exudyn differentiates user-function forces numerically (forward differences,
#: step ``relativeEpsilon * max(minimumCoordinateSize, |q|)``). The default
#: minimum size 1e-2 m is ten times the 0.7 mm Hertz compression and gives a
#: 3e-7 error in the contact stiffness; 1e-4 m brings it to 2.5e-8 (truncation,
#: ``h / 4 delta``) with round-off still two orders below.
DIFFERENTIATION_MINIMUM_COORDINATE_M = 1.0e-4
DIFFERENTIATION_RELATIVE_EPSILON = 1.0e-7

#: Explicit methods (the ones that never need a system Jacobian).
EXPLICIT_METHODS = ("rk44", "dopri5")

#: Inertia [kg or kg m^2] an ``ObjectGenericODE2`` adds to a coordinate that a ground constraint holds, where the
#: mass matrix couples it to the free ones. The explicit solvers eliminate a held coordinate by zeroing its
#: component of the unconstrained ``M^-1 f`` (``findings/exudyn_constraint_coupled_mass.py``); with this inertia on
#: it that component is ``~f / 1e30``, nothing against the round-off of any force of the presets (< 1e7 N, N m), so
#: zeroing it changes nothing and the free components are the constrained system's ``M_ff^-1 f_f``: the Schur
#: complement ``M_ff - M_fh M_hh^-1 M_hf`` is ``M_ff`` to 1e-30 relative.
HELD_COORDINATE_INERTIA = 1.0e30


def check_method(solver: SolverSettings) -> SolverSettings:
    if solver.method not in METHODS:
        raise ValueError(f"solver.method: Exudyn engine supports {', '.join(METHODS)}, got {solver.method!r}")
    return solver


def silent_settings() -> exu.SimulationSettings:
    """Settings that write nothing to disk and print nothing to the console."""
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.solution.sensors.active = False
    ss.show.computationTime = False
    ss.show.statistics = False
    ss.show.globalTimers = False
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.verboseModeFile = 0
    ss.staticSolver.verboseMode = 0
    ss.staticSolver.verboseModeFile = 0
    return ss


def static_settings() -> exu.SimulationSettings:
    ss = silent_settings()
    ss.staticSolver.newton.relativeTolerance = NEWTON_RELATIVE_TOLERANCE
    ss.staticSolver.newton.absoluteTolerance = NEWTON_ABSOLUTE_TOLERANCE
    ss.staticSolver.newton.maxIterations = 50
    # Gravity is applied at once: Newton starts from closed contacts (see static_equilibrium).
    ss.staticSolver.numberOfLoadSteps = 1
    ss.staticSolver.useLoadFactor = False
    for newton in (ss.staticSolver.newton, ss.timeIntegration.newton):
        newton.numericalDifferentiation.minimumCoordinateSize = DIFFERENTIATION_MINIMUM_COORDINATE_M
        newton.numericalDifferentiation.relativeEpsilon = DIFFERENTIATION_RELATIVE_EPSILON
    return ss


def dynamic_settings(solver: SolverSettings, *, mass_inverse_per_body: bool = True) -> exu.SimulationSettings:
    """Settings of a time integration with ``solver``.

    ``mass_inverse_per_body``: whether the explicit solvers may invert the mass matrix body by body. A system
    with an ``ObjectGenericODE2`` carrying mass (:data:`HELD_COORDINATE_INERTIA`) needs ``False``:
    ``CObjectGenericODE2::ComputeMassMatrix`` refuses a per-body inverse, and the sparse system matrix is
    factorised instead.
    """
    ss = silent_settings()
    ti = ss.timeIntegration
    ti.explicit.computeEndOfStepAccelerations = False  # would double the cost of each step
    if solver.method in EXPLICIT_METHODS:
        # Each stage solves M a = f. Every body has its own node, and the only constraints fix
        # coordinates to ground, which the explicit solvers eliminate: so the inverse per body
        # (Exudyn's documented condition) is the exact inverse, and the sparse container makes the
        # product O(n) instead of the dense O(n^2) that cost 40-50 % of a step with 25-41 copies
        # (benchmarks.exudyn_step_cost). Results agree to round-off.
        ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse
        ti.explicit.computeMassMatrixInversePerBody = mass_inverse_per_body
    if solver.method == "dopri5":
        ti.automaticStepSize = True
        ti.adaptiveStep = True
        ti.relativeTolerance = solver.rtol
        ti.absoluteTolerance = solver.atol
        ti.minimumStepSize = 1.0e-12
    else:
        # Fixed steps: Exudyn then computes t = t_start + i h (no accumulated round-off).
        ti.automaticStepSize = False
        ti.adaptiveStep = False
    if solver.method == "genalpha":
        ti.generalizedAlpha.spectralRadius = GENALPHA_SPECTRAL_RADIUS
        ti.newton.relativeTolerance = NEWTON_RELATIVE_TOLERANCE
        ti.newton.absoluteTolerance = NEWTON_ABSOLUTE_TOLERANCE
        ti.newton.useModifiedNewton = True
    return ss


@dataclass(frozen=True)
class StepGrid:
    """Fixed step ``h = T / N`` on which fixed-step methods run [s]."""

    step_s: float

    def steps(self, duration_s: float) -> int:
        """Steps for a chunk: a whole number of grid steps when the chunk is one, else the next integer."""
        m = duration_s / self.step_s
        n = round(m)
        if n >= 1 and abs(m - n) <= GRID_TOLERANCE * max(1.0, m):
            return int(n)
        return max(1, int(math.ceil(m)))


def solve_chunk(engine: exu.MainSolverExplicit | exu.MainSolverImplicitSecondOrder, settings: exu.SimulationSettings,
                mbs: exu.MainSystem, t_a: float, t_b: float, n_steps: int) -> tuple[bool, str]:
    """One solve of the system's initial state from ``t_a`` to ``t_b`` in ``n_steps`` steps; ``(ok, message)``.

    Exudyn's solver object is called directly (not ``mbs.SolveDynamic``), so a failure comes back as ``False``
    or an exception here instead of a printed report; ``settings`` is the caller's own.
    """
    ti = settings.timeIntegration
    ti.startTime = t_a
    ti.endTime = t_b
    ti.numberOfSteps = n_steps
    try:
        ok = bool(engine.SolveSystem(mbs, settings))
    except (exu.ExudynError, RuntimeError, ValueError) as exc:  # Exudyn's own solver errors
        return False, f"Exudyn solver failed between t={t_a:.6g} s and {t_b:.6g} s: {exc}"
    if not ok:
        return False, f"Exudyn solver reported failure between t={t_a:.6g} s and {t_b:.6g} s"
    return True, ""


class ChunkSolver:
    """Runs one Exudyn solve per chunk ``[t_a, t_b]``, ending exactly at ``t_b``.

    Calls Exudyn's solver object directly (not ``mbs.SolveDynamic``), so a
    failure comes back as ``False``/an exception here instead of a printed
    report, and the settings object is owned by this instance alone. One
    solver object serves every chunk: ``SolveSystem`` re-initialises it from
    the settings and the system's initial state each time (Exudyn resets its
    data "such that multiple calls to SolveSystem give same results"), and
    reusing it saves about 15 us per chunk, the cost of a fresh object's first
    solve.
    """

    def __init__(self, solver: SolverSettings, grid: StepGrid, *, mass_inverse_per_body: bool = True) -> None:
        self.solver = solver
        self.grid = grid
        self.settings = dynamic_settings(solver, mass_inverse_per_body=mass_inverse_per_body)
        self.settings.timeIntegration.solverType = METHODS[solver.method]
        if solver.method == "genalpha":
            self._engine: exu.MainSolverImplicitSecondOrder | exu.MainSolverExplicit = (
                exu.MainSolverImplicitSecondOrder()
            )
        else:
            self._engine = exu.MainSolverExplicit()

    def run(self, mbs: exu.MainSystem, t_a: float, t_b: float) -> tuple[bool, str]:
        """Integrate the system's initial state from ``t_a`` to ``t_b``; returns ``(ok, message)``."""
        duration = t_b - t_a
        if self.solver.method == "dopri5":
            n = max(1, int(math.ceil(duration / self.solver.max_step_s - GRID_TOLERANCE)))
        else:
            n = self.grid.steps(duration)
        return solve_chunk(self._engine, self.settings, mbs, t_a, t_b, n)


class ODE2Accelerations:
    """Exudyn's own ODE2 accelerations ``M^-1 f(t, q, q')`` of a system's current state (output samples).

    A second explicit solver object, initialised once on the system, evaluates the ODE2 right-hand side
    (``ComputeODE2RHS``: springs, dampers, gravity, the contact user functions at the system's current
    time) and the mass matrix (``ComputeMassMatrix``) of the current configuration. It never steps, so
    the integration (its own :class:`ChunkSolver` and settings) is untouched; ``GetODE2Coordinates_tt``
    cannot serve instead, because the explicit solvers do not compute end-of-step accelerations
    (``computeEndOfStepAccelerations`` is off in :func:`dynamic_settings`: it would double each step's
    cost) and leave a stage's there.

    The planar wagon's only constraints fix the car body's and bogies' horizontal coordinate to ground
    (:mod:`mbs_models.exudyn.planar`) and no force acts along it, so the unconstrained ``M^-1 f`` is the
    constrained system's acceleration (zero along the fixed coordinates).

    Parameters
    ----------
    mbs : exudyn.MainSystem
        Assembled, with its initial and current configuration equal (initialising the solver reads the
        initial one and resets the system time to 0: set the time after).
    mass_inverse_per_body : bool
        As :func:`dynamic_settings`.
    """

    def __init__(self, mbs: exu.MainSystem, *, mass_inverse_per_body: bool = True) -> None:
        self._engine = exu.MainSolverExplicit()
        settings = dynamic_settings(DEFAULT_SOLVER, mass_inverse_per_body=mass_inverse_per_body)
        settings.timeIntegration.solverType = METHODS[DEFAULT_SOLVER.method]
        self._engine.InitializeSolver(mbs, settings)
        self._n_ode2 = int(mbs.systemData.ODE2Size())

    def __call__(self, mbs: exu.MainSystem) -> np.ndarray:
        """The accelerations of the current state (n_ode2,), Exudyn's coordinates and signs [m/s^2, rad/s^2]."""
        self._engine.ComputeODE2RHS(mbs)
        rhs = np.asarray(self._engine.GetSystemResidual())[: self._n_ode2]
        self._engine.ComputeMassMatrix(mbs)
        return np.linalg.solve(np.asarray(self._engine.GetSystemMassMatrix()), rhs)
