"""Analyses of an autonomous system along one parameter, the speed ``V``: the hunting problem of railway wheelsets.

A :class:`wagon.model.AutonomousModel` has no forcing, so its periodic motions have an unknown period and a free
phase, and the speed is the bifurcation parameter. The lateral motion of a wheelset on straight track loses
stability at the linear critical speed ``V_L`` in a Hopf bifurcation (a complex pair of eigenvalues of the
linearisation about centred running crosses the imaginary axis), in practice subcritical: the branch of limit
cycles born there bends back to lower speeds, turns at a fold ``V_NL`` (the nonlinear critical speed) and comes
back as the large, stable, flange-contact hunting cycle. Between ``V_NL`` and ``V_L`` centred running and hunting
coexist. What is here, for any model implementing the protocol:

1. **Linear stability.** ``J(V) = d f / d y`` at ``model.equilibrium(V)`` (exact for a
   :class:`wagon.model.JacobianModel`, else central differences of ``model.vector_field``), its eigenvalues
   (:func:`root_locus`), the Hopf point ``Re lambda(V_L) = 0`` by Brent's method on the largest real part of the
   complex eigenvalues (:func:`hopf_point`; Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed. 2004,
   Ch. 3: a simple pair ``+- i omega``, crossing with ``d Re lambda / dV != 0``), and the hunting mode's wavelength
   ``V / f`` (:func:`kinematic_wavelength`) beside Klingel's ``2 pi sqrt(l r0 / lambda)`` (:func:`klingel_wavelength`).
2. **Limit cycles by shooting** (:func:`shoot_cycle`). Unknowns ``(x0, T)``, Newton on

       R(x0, T) = [ Phi_T(x0) - x0 ;  s(x0) ] = 0,

   ``Phi_T`` the flow over ``T`` at fixed ``V`` and ``s`` a phase condition (Seydel, *Practical Bifurcation and
   Stability Analysis*, 3rd ed. 2010, Ch. 7). The Jacobian is the bordered matrix

       [ M - I   f(Phi_T(x0)) ]
       [ g^T     0            ],   M = d Phi_T / d x0 (the monodromy), g = ds/dx0,

   ``M`` from :func:`comparison.dynamics.orbits.period_map_jacobian` (the exact tangent flow of a
   :class:`wagon.model.TangentModel`, else perturbed copies flowed as rows of one ``model.flow`` call) and the
   period column ``dPhi_T/dT = f(Phi_T(x0))`` from ``model.vector_field``. It is nonsingular at a hyperbolic cycle
   (the trivial multiplier 1 is simple) when the section is transversal, ``g . f(x0) != 0``.
3. **Continuation of cycles in speed** (:func:`continue_cycles`): pseudo-arclength (Keller 1977; Seydel Ch. 4;
   Doedel et al., *AUTO-07P manual*) on ``(x0, T, V)``, the system above plus
   ``<(z - z_k) / sigma, t_k> = ds`` with ``t_k`` the unit tangent in the scaled unknowns ``z / sigma``; tangent
   predictor, Newton corrector, adaptive step. Folds are where ``dV/ds`` changes sign, period doublings where a
   multiplier crosses -1, Neimark-Sacker points where a complex pair crosses the unit circle; each is located on
   the branch by Illinois' regula falsi in the arclength. :func:`nonlinear_critical_speed` reads ``V_NL`` off a
   branch; :func:`cycle_from_hopf` starts one at a Hopf point, :func:`cycle_from_simulation` at an attractor.
4. **Time integration**: the ramp method of railway practice (:func:`ramp_critical_speed`), which attractor a start
   reaches (:func:`attractor_from`), and Benettin's largest Lyapunov exponent with the renormalisation interval
   in seconds (:func:`largest_lyapunov`).

Floquet multipliers of an autonomous cycle. ``M f(x0) = f(x0)`` (the flow carries its own velocity round the
cycle), so one multiplier is exactly 1: the *trivial* multiplier of the phase shift along the cycle. The other
``2 n_dof - 1`` decide stability (stable when all ``|mu| < 1``; Seydel Ch. 7, Kuznetsov Ch. 1). They are the
eigenvalues of the Jacobian of the Poincaré map on the hyperplane through ``x0`` orthogonal to ``u = f(x0)/|f(x0)|``,

    D P = Q^T (I - u u^T) M Q = Q^T M Q,      Q: an orthonormal basis of u-perp,

(the return time's derivative removes the component along ``u``), so they never depend on recognising which
eigenvalue of ``M`` is the trivial one, which near a fold (two multipliers near 1) is ambiguous. The trivial
multiplier is still reported: the eigenvalue of ``M`` left after matching the nontrivial ones, and
``|mu_trivial - 1|`` measures how well ``M`` is computed (finite differences, integration error).

Units: SI throughout, speeds in m/s (the study's command line speaks km/h), periods in s, frequencies in Hz.
A failure of one analysis in a batch is its ``status`` and ``message``, never an exception; invalid input (a
state of the wrong size, a non-positive period or step) is a ``ValueError`` before anything is integrated.
The speed range is the model's business: nothing here calls :func:`wagon.model.check_speed`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from scipy.optimize import brentq

from comparison.dynamics.lyapunov import DEFAULT_D0, DEFAULT_N_BLOCKS, _block_stats, _generic_directions
from comparison.dynamics.orbits import (
    ARMIJO_C,
    DEFAULT_TOL,
    FD_MIN_SCALE,
    MAX_BACKTRACKS,
    MONODROMY_METHODS,
    newton_threshold,
    period_map_jacobian,
)
from comparison.dynamics.results import AnalysisResult
from wagon.model import AutonomousModel, JacobianModel, Status

# ---------------------------------------------------------------------------
# Constants
# ---------------------------------------------------------------------------

#: Ways to get ``J = d f / d y``: ``"auto"`` (exact for a JacobianModel, else differences), ``"exact"`` and
#: ``"fd-central"``.
JACOBIAN_METHODS = ("auto", "exact", "fd-central")

#: Relative step of the central differences of the vector field, ``h_j = step * max(|y_j|, FD_MIN_SCALE)``. The
#: field is evaluated directly (no integration), so its round-off is ``eps |f|``; central differences balance
#: truncation O(h^2) against round-off O(eps / h), optimum ``h ~ eps^(1/3) ~ 6e-6`` of the scale over which ``f``
#: curves (Nocedal & Wright, *Numerical Optimization*, 2nd ed., §8.1). 1e-6 of the floor 0.1 (m, rad, m/s, rad/s;
#: orbits.FD_MIN_SCALE) is 1e-7: far inside the creep law's linear range of a wheelset (mm) and the flange
#: clearance, and ``eps |f| / h ~ 1e-9 |f|`` of round-off.
JACOBIAN_FD_REL_STEP = 1.0e-6

#: Relative step of the forward difference of the flow in speed, ``dPhi/dV ~ (Phi(V + h) - Phi(V)) / h`` with
#: ``h = step * max(|V|, SPEED_FD_FLOOR_M_S)``: forward differences balance truncation O(h) against round-off
#: O(eps / h), optimum ``h ~ eps^(1/2) ~ 1.5e-8`` of the scale (Nocedal & Wright §8.1); 1e-7 keeps the flow's
#: round-off (~1e-14 of the state after a period, orbits.ROUNDING_FLOOR) at ~1e-7 of the column, 5e-6 m/s at 50 m/s.
#: The column only steers Newton and the tangent: the converged cycle solves the exact residual, and a fold is
#: where the tangent's speed component vanishes, V being stationary there, so an error of 1e-7 in it moves the
#: located fold's speed by O(1e-14). Forward, not central: it reuses the image, one flow of one row instead of two.
SPEED_FD_REL_STEP = 1.0e-7
#: Floor of the speed scale of the speed differences [m/s]: the speed is never the small quantity of the problem.
SPEED_FD_FLOOR_M_S = 1.0

#: Relative step of ``d Re lambda / dV`` at the Hopf point, ``h = step * max(|V_L|, SPEED_FD_FLOOR_M_S)``: the
#: eigenvalues of ``J(V)`` are smooth in ``V`` (a simple pair), their round-off ~eps ||J||, so 1e-4 of the speed
#: keeps round-off (~1e-12 ||J|| / h) and truncation (~h^2 Re lambda''') both far below the derivative.
CROSSING_REL_STEP = 1.0e-4

#: An eigenvalue with ``|Im lambda| > COMPLEX_REL_TOL * max(1, max|lambda|)`` is oscillatory (as LinearModes does).
COMPLEX_REL_TOL = 1.0e-9

#: Default tolerance of the Hopf speed [m/s]: Brent's method converges superlinearly, so asking 1e-10 m/s costs a
#: few eigenvalue problems more than 1e-6 would; the eigenvalues' round-off limits it near 1e-13 ||J|| / |dRe/dV|.
HOPF_SPEED_TOL = 1.0e-10

#: Newton iterations of :func:`shoot_cycle` (orbits.DEFAULT_MAX_ITER's cap for the same damped Newton).
DEFAULT_MAX_ITER = 20

#: Newton iterations of a continuation step before its step is halved: from the tangent predictor Newton converges
#: in 2-4 iterations (measured on tests/hopf_model.py along its whole branch); more means the step is too long.
CORRECTOR_MAX_ITER = 8

#: A continuation step that converged within this many iterations grows by DS_GROW (up to ds_max); one that
#: failed shrinks by DS_SHRINK (down to ds_min). Seydel Ch. 4's step control by the corrector's iteration count.
FAST_CORRECTOR_ITER = 3
DS_GROW = 1.5
DS_SHRINK = 0.5

#: Smallest cosine between consecutive unit tangents of an accepted step (25.8 degrees): a larger turn means the
#: step jumped across a sharp turn or onto another branch, and the step is retried at half the length.
MIN_TANGENT_COS = 0.9

#: Largest distance of an accepted corrector solution from its predictor, in steps (scaled units): the corrector
#: moves the point within the hyperplane normal to the tangent, so a solution farther than the step itself (seen
#: from the last point, more than 45 degrees off the tangent) is another part of the branch reached across a fold,
#: or another branch, and the step is retried at half the length, the distance test of predictor-corrector step
#: control (Seydel Ch. 4; Allgower & Georg, Numerical Continuation Methods, 1990, §6.1).
MAX_CORRECTION_STEPS = 1.0

#: Samples of one period used for a cycle's peak-to-peak (each extremum refined by a parabola through its
#: neighbours: error ~ (2 pi / n)^4 / 24 of the amplitude for a near-harmonic motion, 1e-7 at 256).
DEFAULT_CYCLE_SAMPLES = 256

#: A converged "cycle" whose largest peak-to-peak is below this many times the Newton threshold is the
#: equilibrium (``Phi_T(x_e) = x_e`` for every ``T``), not a cycle.
DEGENERATE_FACTOR = 100.0

#: Illinois iterations locating a bifurcation on the branch, and the stopping width of the arclength bracket
#: relative to the step that bracketed it (regula falsi with Illinois' halving converges superlinearly: 5-8
#: evaluations reach 1e-10 from a bracket of one step on the toy's fold).
LOCATE_MAX_EVAL = 16
LOCATE_REL_TOL = 1.0e-10
#: ... or until the test function is within its noise. A fold's (the scaled tangent's speed component) is ~3e-8 with
#: a differenced monodromy (measured at tests/hopf_model.py's fold); 1e-6 of it leaves the arclength within
#: ~1e-6 / (d t_V / d sigma) of the fold, where V is stationary: a speed error ~ V'' 1e-12, far below Newton's.
LOCATE_FOLD_TOL = 1.0e-6
#: Floor of a crossing's tolerance on ``|mu| - 1`` (the exact tangent's multipliers are round-off accurate).
LOCATE_MULTIPLIER_FLOOR = 1.0e-12

#: Samples of the record of :func:`cycle_from_simulation` and :func:`attractor_from`, and of a ramp, when no
#: sampling step is given (the record's length divided by this).
DEFAULT_RECORD_SAMPLES = 4096
DEFAULT_RAMP_SAMPLES = 65536

#: Maxima of the simulated record used for the period guess of :func:`cycle_from_simulation` (the last ones: the
#: motion is nearest its attractor there) and the fewest for a period at all.
PERIOD_MAXIMA = 8
MIN_MAXIMA = 3

#: :func:`attractor_from`: an equilibrium when the record's largest deviation from ``model.equilibrium(V)`` is
#: below DEFAULT_EQUILIBRIUM_TOL (SI: 1 um, far below a wheelset's mm-scale hunting and far above round-off);
#: periodic when the maxima of the coordinate agree within DEFAULT_REPEAT_TOL of its peak-to-peak.
DEFAULT_EQUILIBRIUM_TOL = 1.0e-6
DEFAULT_REPEAT_TOL = 1.0e-3

#: :func:`ramp_critical_speed`: the oscillation has died when its last extremum is below this fraction of the
#: clearance (a decay by a factor 10 after the crossing: a transient, not a cycle below the clearance).
DEFAULT_DEATH_FRACTION = 0.1
#: Speeds at which the ramp's equilibrium is evaluated (and interpolated in between).
RAMP_EQUILIBRIUM_SPEEDS = 17


# ---------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------


def _empty() -> np.ndarray:
    return np.zeros(0)


@dataclass(frozen=True, eq=False)
class RootLocus(AnalysisResult):
    """Eigenvalues of the linearisation about the equilibrium, one row per speed.

    Attributes
    ----------
    speeds : ndarray, shape (n_speeds,)
        [m/s], as given.
    eigenvalues : ndarray, shape (n_speeds, 2 n_dof), complex
        Of ``J(V)`` at ``model.equilibrium(V)`` [1/s], each row sorted by decreasing real part (then decreasing
        imaginary part); NaN where the Jacobian was not finite.
    max_real : ndarray, shape (n_speeds,)
        Largest real part [1/s]: the equilibrium is stable where it is negative.
    frequency_hz : ndarray, shape (n_speeds,)
        ``|Im lambda| / 2 pi`` of the eigenvalue with the largest real part [Hz] (0 for a real one).
    jacobian_method : str
        ``"exact"`` or ``"fd-central"``.
    fd_rel_step : float
        Relative difference step (0 for ``"exact"``).
    status : Status
        SOLVER_FAILURE when some row is not finite (``message`` names the speeds).
    message : str
    """

    result_type: ClassVar[str] = "root_locus"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {
        "speeds": ("n_speeds",),
        "eigenvalues": ("n_speeds", "2n_dof"),
        "max_real": ("n_speeds",),
        "frequency_hz": ("n_speeds",),
    }

    speeds: np.ndarray
    eigenvalues: np.ndarray
    max_real: np.ndarray
    frequency_hz: np.ndarray
    jacobian_method: str
    fd_rel_step: float
    status: Status
    message: str = ""


@dataclass(frozen=True, eq=False)
class HopfPoint(AnalysisResult):
    """Where a complex pair of eigenvalues of the equilibrium crosses the imaginary axis: the linear critical speed.

    Attributes
    ----------
    speed : float
        ``V_L`` [m/s] (NaN on failure).
    frequency_hz : float
        ``omega / 2 pi`` of the crossing pair [Hz].
    angular_frequency : float
        ``omega = Im lambda`` [rad/s].
    eigenvalue_re, eigenvalue_im : float
        The crossing eigenvalue at ``speed`` [1/s] (``Im > 0``; ``Re`` ~ 0 to the speed tolerance).
    eigenvector : ndarray, shape (2 n_dof,), complex
        Its right eigenvector, scaled so that its largest component is real, positive and 1: ``Re(v) cos(omega t) -
        Im(v) sin(omega t)`` is the linear oscillation, with the largest coordinate at its maximum at ``t = 0``.
    equilibrium : ndarray, shape (2 n_dof,)
        ``model.equilibrium(speed)``.
    crossing_rate : float
        ``d Re lambda / dV`` at ``speed`` [1/m]: positive when the pair crosses into the right half-plane as the
        speed grows (the transversality condition of the Hopf theorem, Kuznetsov Ch. 3).
    speed_low, speed_high : float
        The bracket searched [m/s].
    max_real_low, max_real_high : float
        Largest real part of the complex eigenvalues at the bracket's ends [1/s] (of opposite signs on success).
    speed_tol : float
        Brent's tolerance on ``speed`` [m/s].
    jacobian_method : str
    status : Status
        SOLVER_FAILURE when the bracket has no sign change or no complex pair.
    message : str
    """

    result_type: ClassVar[str] = "hopf_point"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {"eigenvector": ("2n_dof",), "equilibrium": ("2n_dof",)}

    speed: float
    frequency_hz: float
    angular_frequency: float
    eigenvalue_re: float
    eigenvalue_im: float
    eigenvector: np.ndarray
    equilibrium: np.ndarray
    crossing_rate: float
    speed_low: float
    speed_high: float
    max_real_low: float
    max_real_high: float
    speed_tol: float
    jacobian_method: str
    status: Status
    message: str = ""

    @property
    def period_s(self) -> float:
        """``2 pi / omega`` [s]: the period of the cycles born at the Hopf point."""
        return 2.0 * math.pi / self.angular_frequency


@dataclass(frozen=True, eq=False)
class CycleResult(AnalysisResult):
    """A limit cycle of unknown period found by shooting at one speed.

    Attributes
    ----------
    speed : float
        [m/s].
    period_s : float
        ``T`` [s].
    state : ndarray, shape (2 n_dof,)
        ``x0``: the cycle's state on the phase section (the last iterate when not converged).
    phase_condition : str
        ``"poincare"`` (the hyperplane through the guess orthogonal to the flow) or ``"extremum:<state name>"``.
    residual : float
        ``max(||Phi_T(x0) - x0||_inf, distance from the section)``, SI units of the state.
    iterations : int
        Newton iterations taken.
    monodromy : ndarray, shape (2 n_dof, 2 n_dof)
        ``M = d Phi_T / d x0`` at ``state``.
    multipliers : ndarray, shape (2 n_dof,), complex
        All eigenvalues of ``M``, sorted by decreasing modulus (the trivial one among them).
    nontrivial_multipliers : ndarray, shape (n_nontrivial,), complex
        The ``2 n_dof - 1`` multipliers of the Poincaré map (module docstring), sorted by decreasing modulus.
    trivial_multiplier_re, trivial_multiplier_im : float
        The eigenvalue of ``M`` left after matching the nontrivial ones: 1 in exact arithmetic.
    trivial_error : float
        ``|mu_trivial - 1|``: how well ``M`` is computed.
    stable : bool
        Every nontrivial multiplier strictly inside the unit circle (False when not converged).
    peak_to_peak : ndarray, shape (2 n_dof,)
        ``max - min`` of each state component over one period (SI).
    monodromy_method : str
        ``"tangent"``, ``"fd-central"`` or ``"fd-forward"``.
    fd_rel_step : float
        Relative step of the monodromy's differences (0 for the tangent).
    tol : float
        Newton tolerance on ``residual``.
    status : Status
        SUCCESS for a converged cycle; SOLVER_FAILURE when Newton did not converge or converged on the
        equilibrium; BLOWUP when a flow left the blow-up bound; ``message`` says which.
    message : str
    """

    result_type: ClassVar[str] = "autonomous_cycle"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {
        "state": ("2n_dof",),
        "monodromy": ("2n_dof", "2n_dof"),
        "multipliers": ("2n_dof",),
        "nontrivial_multipliers": ("n_nontrivial",),
        "peak_to_peak": ("2n_dof",),
    }

    speed: float
    period_s: float
    state: np.ndarray
    phase_condition: str
    residual: float
    iterations: int
    monodromy: np.ndarray
    multipliers: np.ndarray
    nontrivial_multipliers: np.ndarray
    trivial_multiplier_re: float
    trivial_multiplier_im: float
    trivial_error: float
    stable: bool
    peak_to_peak: np.ndarray
    monodromy_method: str
    fd_rel_step: float
    tol: float
    status: Status
    message: str = ""

    @property
    def converged(self) -> bool:
        return self.status.ok

    @property
    def trivial_multiplier(self) -> complex:
        return complex(self.trivial_multiplier_re, self.trivial_multiplier_im)

    @property
    def n_unstable(self) -> int:
        """Number of nontrivial multipliers with ``|mu| > 1``."""
        return int(np.sum(np.abs(self.nontrivial_multipliers) > 1.0))


@dataclass(frozen=True, eq=False)
class CycleBifurcation(AnalysisResult):
    """A bifurcation of cycles on a continued branch, located by regula falsi in the arclength.

    Attributes
    ----------
    kind : str
        ``"fold"`` (``dV/ds`` changes sign: a real multiplier through +1, stability changes), ``"period_doubling"``
        (a real multiplier through -1), ``"neimark_sacker"`` (a complex pair through the unit circle) or
        ``"branch_point"`` (a real multiplier through +1 without a turn: pitchfork or transcritical).
    speed : float
        Located speed [m/s].
    speed_error : float
        Its estimated error [m/s]: the change of the located speed over the last regula-falsi iteration; for a
        multiplier crossing at least ``delta_mu / |d|mu|/dV|``, the multiplier's accuracy (differenced again at ten
        times the step, or the exact tangent's trivial multiplier) over the crossing rate; half the bracket's speed
        span when not refined. Not in it: the integrator's own error and the Newton tolerance's (about ``tol`` over
        the bordered Jacobian's smallest singular value; 1.5e-10 m/s at tests/hopf_model.py's fold).
    arclength : float
        Pseudo-arclength of the point from the branch's start (scaled units, :class:`CycleBranch`).
    index_before, index_after : int
        The branch's cycles that bracket it.
    period_s : float
        [s] at the located point.
    state : ndarray, shape (2 n_dof,)
        The cycle's section state at the located point.
    multiplier_re, multiplier_im : float
        The crossing nontrivial multiplier at the located point (for a fold, the one nearest +1).
    stable_before, stable_after : bool
        Stability of the bracketing cycles.
    stability_changed : bool
        ``stable_before != stable_after``: required at a fold (a multiplier crosses +1); False there means a
        crossing was missed or mis-computed, and ``message`` says so.
    evaluations : int
        Corrector solves spent locating it.
    converged : bool
        The bracket shrank to LOCATE_REL_TOL of its step with every corrector converged.
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "cycle_bifurcation"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {"state": ("2n_dof",)}

    kind: str
    speed: float
    speed_error: float
    arclength: float
    index_before: int
    index_after: int
    period_s: float
    state: np.ndarray
    multiplier_re: float
    multiplier_im: float
    stable_before: bool
    stable_after: bool
    stability_changed: bool
    evaluations: int
    converged: bool
    status: Status
    message: str = ""

    @property
    def multiplier(self) -> complex:
        return complex(self.multiplier_re, self.multiplier_im)


@dataclass(frozen=True, eq=False)
class CycleBranch(AnalysisResult):
    """A branch of limit cycles continued in speed by pseudo-arclength.

    Attributes
    ----------
    cycles : tuple of CycleResult
        The converged points in the order continued (the start first).
    arclength : ndarray, shape (n_points,)
        Pseudo-arclength of each point from the start, in the scaled unknowns ``(x0 / state_scale,
        T / period_scale, V / speed_scale)`` (dimensionless).
    dv_ds : ndarray, shape (n_points,)
        ``dV/ds`` of the unit tangent at each point [m/s per unit arclength]: it changes sign at a fold.
    step_sizes : ndarray, shape (n_points,)
        The step that reached each point (0 for the start).
    bifurcations : tuple of CycleBifurcation
        In the order met along the branch.
    hopf_speed : float
        ``V_L`` of the Hopf point the branch was started from [m/s] (NaN when not given).
    state_scale : ndarray, shape (2 n_dof,)
        Scale of each state component in the arclength (SI).
    period_scale, speed_scale : float
        Scales of ``T`` [s] and ``V`` [m/s] in the arclength.
    direction : int
        Sign of ``dV/ds`` at the start (+1: the speed grew first).
    stop_reason : str
        ``"n_points"``, ``"v_min"``, ``"v_max"`` or ``"failure"``.
    status : Status
        SUCCESS unless the branch stopped on a failure (then the failure's status; ``message`` says why); the
        finished points are kept either way.
    message : str
    """

    result_type: ClassVar[str] = "cycle_branch"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {
        "arclength": ("n_points",),
        "dv_ds": ("n_points",),
        "step_sizes": ("n_points",),
        "state_scale": ("2n_dof",),
    }

    cycles: tuple[CycleResult, ...]
    arclength: np.ndarray
    dv_ds: np.ndarray
    step_sizes: np.ndarray
    bifurcations: tuple[CycleBifurcation, ...]
    hopf_speed: float
    state_scale: np.ndarray
    period_scale: float
    speed_scale: float
    direction: int
    stop_reason: str
    status: Status
    message: str = ""

    @property
    def speeds(self) -> np.ndarray:
        return np.array([c.speed for c in self.cycles])

    @property
    def periods(self) -> np.ndarray:
        return np.array([c.period_s for c in self.cycles])

    @property
    def stable(self) -> np.ndarray:
        return np.array([c.stable for c in self.cycles], dtype=bool)

    @property
    def folds(self) -> tuple[CycleBifurcation, ...]:
        return tuple(b for b in self.bifurcations if b.kind == "fold")


@dataclass(frozen=True, eq=False)
class RampResult(AnalysisResult):
    """The critical speed by the ramp method: decelerate from a cycle and read the speed where hunting dies.

    Attributes
    ----------
    speed0 : float
        Speed at the start [m/s].
    speed_end : float
        Speed at the end of the ramp [m/s].
    deceleration : float
        [m/s^2].
    coordinate_index : int
        State component watched.
    coordinate : str
        Its name.
    clearance : float
        Threshold on ``|y_c - y_c,eq(V)|`` (SI; the flange clearance for a wheelset's lateral displacement).
    critical_speed : float
        ``V`` at the first extremum of the final run of extrema below ``clearance`` [m/s] (NaN on failure).
    critical_time_s : float
        Its time [s] from the start of the ramp.
    index_critical : int
        Its index in the extremum arrays (-1 on failure).
    extremum_times_s, extremum_speeds, extremum_values : ndarray, shape (n_ext,)
        Every extremum (maxima and minima) of the coordinate, parabola-refined: time [s], speed [m/s] and
        deviation from the equilibrium (SI, signed).
    final_amplitude : float
        ``|deviation|`` of the last extremum (SI).
    died : bool
        ``final_amplitude < death_fraction * clearance``: the oscillation decayed after the crossing.
    death_fraction : float
    sample_dt_s : float
        Sampling step of the record [s].
    status : Status
        SOLVER_FAILURE when the oscillation never crossed below the clearance, or was below it from the start.
    message : str
    """

    result_type: ClassVar[str] = "ramp_critical_speed"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {
        "extremum_times_s": ("n_ext",),
        "extremum_speeds": ("n_ext",),
        "extremum_values": ("n_ext",),
    }

    speed0: float
    speed_end: float
    deceleration: float
    coordinate_index: int
    coordinate: str
    clearance: float
    critical_speed: float
    critical_time_s: float
    index_critical: int
    extremum_times_s: np.ndarray
    extremum_speeds: np.ndarray
    extremum_values: np.ndarray
    final_amplitude: float
    died: bool
    death_fraction: float
    sample_dt_s: float
    status: Status
    message: str = ""


@dataclass(frozen=True, eq=False)
class AttractorResult(AnalysisResult):
    """Which attractor one start reaches at one speed (brute force).

    Attributes
    ----------
    speed : float
        [m/s].
    kind : str
        ``"equilibrium"`` (the record's largest deviation from ``model.equilibrium(V)`` is below
        ``equilibrium_tol``), ``"periodic"`` (the coordinate's successive maxima agree within ``repeat_tol`` of its
        peak-to-peak) or ``"irregular"`` (neither: quasi-periodic, chaotic, or a transient not yet settled).
    coordinate_index : int
    peak_to_peak : ndarray, shape (2 n_dof,)
        Over the record (SI).
    max_deviation : float
        Largest ``|y - y_eq|`` over the record and the components (SI).
    maxima_times_s, maxima : ndarray, shape (n_max,)
        The coordinate's local maxima in the record (parabola-refined) [s, SI].
    period_s : float
        Mean spacing of the maxima for a periodic record [s] (NaN otherwise).
    end_state : ndarray, shape (2 n_dof,)
        State at the end of the record (seeds a neighbouring speed).
    transient_s, record_s, sample_dt_s : float
        [s].
    equilibrium_tol, repeat_tol : float
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "autonomous_attractor"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {
        "peak_to_peak": ("2n_dof",),
        "maxima_times_s": ("n_max",),
        "maxima": ("n_max",),
        "end_state": ("2n_dof",),
    }

    speed: float
    kind: str
    coordinate_index: int
    peak_to_peak: np.ndarray
    max_deviation: float
    maxima_times_s: np.ndarray
    maxima: np.ndarray
    period_s: float
    end_state: np.ndarray
    transient_s: float
    record_s: float
    sample_dt_s: float
    equilibrium_tol: float
    repeat_tol: float
    status: Status
    message: str = ""


@dataclass(frozen=True, eq=False)
class AutonomousLyapunov(AnalysisResult):
    """Benettin's largest Lyapunov exponent of an autonomous motion (renormalisation interval in seconds).

    Attributes
    ----------
    speed : float
        [m/s].
    method : str
        ``"benettin"``.
    mle_per_s : float
        Estimate [1/s].
    uncertainty_per_s : float
        Standard error of the mean of ``n_blocks`` block estimates [1/s] (comparison.dynamics.lyapunov).
    transient_s, duration_s, renorm_s : float
        Reference transient, averaging time actually covered, interval between renormalisations [s].
    d0 : float
        Separation after each renormalisation (Euclidean norm of the SI state).
    n_blocks : int
    running_time_s, running_per_s : ndarray, shape (m,)
        Averaging time at each renormalisation [s] and the running estimate there [1/s].
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "autonomous_lyapunov"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {"running_time_s": ("m",), "running_per_s": ("m",)}

    speed: float
    method: str
    mle_per_s: float
    uncertainty_per_s: float
    transient_s: float
    duration_s: float
    renorm_s: float
    d0: float
    n_blocks: int
    status: Status
    running_time_s: np.ndarray = field(default_factory=_empty)
    running_per_s: np.ndarray = field(default_factory=_empty)
    message: str = ""


# ---------------------------------------------------------------------------
# Input checks and small helpers
# ---------------------------------------------------------------------------


def _state(model: AutonomousModel, y: np.ndarray, name: str) -> np.ndarray:
    out = np.array(y, dtype=float).reshape(-1)
    n = 2 * model.n_dof
    if out.size != n:
        raise ValueError(f"{name}: expected {n} state components, got {out.size}")
    if not np.all(np.isfinite(out)):
        raise ValueError(f"{name}: expected a finite state, got {out!r}")
    return out


def _positive(value: float, name: str, unit: str) -> float:
    x = float(value)
    if not (math.isfinite(x) and x > 0.0):
        raise ValueError(f"{name}: expected a positive finite value [{unit}], got {value!r}")
    return x


def _index(model: AutonomousModel, index: int, name: str) -> int:
    n = 2 * model.n_dof
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= int(index) < n:
        raise ValueError(f"{name}: expected a state index in [0, {n}), got {index!r}")
    return int(index)


def _flow_message(status: Status, message: str) -> str:
    """A non-empty failure text (a model may report a failed status with an empty message)."""
    return message if message else f"flow failed ({status.value})"


def _sorted_by_real(lam: np.ndarray) -> np.ndarray:
    lam = np.asarray(lam, dtype=complex)
    return lam[np.lexsort((-lam.imag, -lam.real))]


def _oscillatory(lam: np.ndarray) -> np.ndarray:
    """The eigenvalues with ``|Im| > COMPLEX_REL_TOL * max(1, max|lambda|)``."""
    scale = max(1.0, float(np.max(np.abs(lam)))) if lam.size else 1.0
    return lam[np.abs(lam.imag) > COMPLEX_REL_TOL * scale]


# ---------------------------------------------------------------------------
# 1. Linear stability: Jacobian, root locus, Hopf point, wavelengths
# ---------------------------------------------------------------------------


def _jacobian_method(model: AutonomousModel, method: str) -> str:
    """The method ``method`` resolves to (``"auto"``: exact for a JacobianModel, else central differences)."""
    if method not in JACOBIAN_METHODS:
        raise ValueError(f"jacobian method: expected one of {JACOBIAN_METHODS}, got {method!r}")
    if method == "auto":
        return "exact" if isinstance(model, JacobianModel) else "fd-central"
    if method == "exact" and not isinstance(model, JacobianModel):
        raise TypeError(f"jacobian method 'exact': engine {model.engine!r} has no vector_field_jacobian")
    return method


def state_jacobian(
    model: AutonomousModel, y: np.ndarray, speed_m_s: float, *, method: str = "auto", fd_rel_step: float | None = None
) -> tuple[np.ndarray, str, float]:
    """``J = d vector_field / d y`` at one state.

    Parameters
    ----------
    model : AutonomousModel
    y : ndarray, shape (2 n_dof,)
    speed_m_s : float
        [m/s].
    method : {"auto", "exact", "fd-central"}
        ``"auto"``: exact for a :class:`wagon.model.JacobianModel`, else central differences
        ``D_j(h) = (f(y + h_j e_j) - f(y - h_j e_j)) / (2 h_j)``, ``h_j = step max(|y_j|, FD_MIN_SCALE)``, combined
        as ``J[:, j] = 2 D_j(h / 2) - D_j(h)`` (one Richardson step; see the code's comment for why).
    fd_rel_step : float, optional
        Default :data:`JACOBIAN_FD_REL_STEP`.

    Returns
    -------
    jacobian : ndarray, shape (2 n_dof, 2 n_dof)
        [1/s].
    method : str
        ``"exact"`` or ``"fd-central"``.
    rel_step : float
        0 for ``"exact"``.
    """
    method = _jacobian_method(model, method)
    y = np.asarray(y, dtype=float).reshape(-1)
    if method == "exact":
        return np.asarray(model.vector_field_jacobian(y, speed_m_s), dtype=float), method, 0.0  # type: ignore[attr-defined]
    rel = JACOBIAN_FD_REL_STEP if fd_rel_step is None else _positive(fd_rel_step, "fd_rel_step", "-")
    h = rel * np.maximum(np.abs(y), FD_MIN_SCALE)
    n = y.size
    # central differences at h and h/2, all 4n states in one vector_fields call, combined as 2 D(h/2) - D(h)
    # (one Richardson step): a field with a |.| kink at the state (the creep law's saturation at zero creepage,
    # i.e. at the centred motion) has a central difference off by O(h), 2e-5 of J at this step, which the
    # combination cancels; for a smooth field it keeps O(h^2)
    rows = np.vstack([y + np.diag(scale * h) for scale in (1.0, -1.0, 0.5, -0.5)])
    rates = np.asarray(model.vector_fields(rows, speed_m_s), dtype=float)
    coarse = (rates[:n] - rates[n:2 * n]).T / (2.0 * h)
    fine = (rates[2 * n:3 * n] - rates[3 * n:]).T / h
    return 2.0 * fine - coarse, method, rel


def equilibrium_jacobian(
    model: AutonomousModel, speed_m_s: float, *, method: str = "auto", fd_rel_step: float | None = None
) -> np.ndarray:
    """``J(V)`` at ``model.equilibrium(V)``, shape (2 n_dof, 2 n_dof) [1/s] (:func:`state_jacobian`)."""
    jac, _, _ = state_jacobian(model, model.equilibrium(speed_m_s), speed_m_s, method=method, fd_rel_step=fd_rel_step)
    return jac


def root_locus(
    model: AutonomousModel, speeds_m_s: Sequence[float] | np.ndarray, *, method: str = "auto",
    fd_rel_step: float | None = None,
) -> RootLocus:
    """Eigenvalues of the equilibrium's linearisation at each speed (the root locus of the hunting mode).

    Parameters
    ----------
    speeds_m_s : array_like, shape (n_speeds,)
        [m/s].
    method, fd_rel_step
        As :func:`state_jacobian`.

    Returns
    -------
    RootLocus
    """
    speeds = np.asarray(speeds_m_s, dtype=float).reshape(-1)
    n = 2 * model.n_dof
    eig = np.full((speeds.size, n), complex(math.nan, math.nan))
    used = _jacobian_method(model, method)
    rel = 0.0 if used == "exact" else (JACOBIAN_FD_REL_STEP if fd_rel_step is None else float(fd_rel_step))
    bad = []
    for i, v in enumerate(speeds):
        jac, _, _ = state_jacobian(model, model.equilibrium(v), v, method=used, fd_rel_step=fd_rel_step)
        if not np.all(np.isfinite(jac)):
            bad.append(f"{v:.6g}")
            continue
        eig[i] = _sorted_by_real(np.linalg.eigvals(jac))
    max_real = eig[:, 0].real.copy()
    freq = np.abs(eig[:, 0].imag) / (2.0 * math.pi)
    status = Status.SOLVER_FAILURE if bad else Status.SUCCESS
    message = f"non-finite Jacobian at {', '.join(bad)} m/s" if bad else ""
    return RootLocus(speeds=speeds, eigenvalues=eig, max_real=max_real, frequency_hz=freq,
                     jacobian_method=used, fd_rel_step=float(rel), status=status, message=message)


class _NoComplexPair(Exception):
    """No oscillatory eigenvalue at a speed of the Hopf search (turned into a status)."""


def _max_complex_real(model: AutonomousModel, speed: float, method: str, fd_rel_step: float | None) -> float:
    lam = _oscillatory(np.linalg.eigvals(equilibrium_jacobian(model, speed, method=method, fd_rel_step=fd_rel_step)))
    if lam.size == 0:
        raise _NoComplexPair(f"no complex eigenvalue at {speed:.6g} m/s")
    return float(np.max(lam.real))


def _unit_max_component(v: np.ndarray) -> np.ndarray:
    """``v`` scaled so that its largest-modulus component is exactly 1."""
    k = int(np.argmax(np.abs(v)))
    out = v / v[k]
    out[k] = 1.0
    return out


def hopf_point(
    model: AutonomousModel, v_low: float, v_high: float, *, speed_tol: float = HOPF_SPEED_TOL, method: str = "auto",
    fd_rel_step: float | None = None,
) -> HopfPoint:
    """The linear critical speed ``V_L``: a complex pair of ``J(V)`` crossing the imaginary axis in ``[v_low, v_high]``.

    Brent's method (``scipy.optimize.brentq``) on ``g(V) = max Re lambda`` over the complex eigenvalues of ``J(V)``
    (a real eigenvalue crossing zero is a fold of equilibria, not a Hopf point, and is ignored). At ``V_L`` the pair
    is ``+- i omega``, the frequency ``omega / 2 pi``, and the crossing rate ``d Re lambda / dV`` is the central
    difference of ``g`` with step :data:`CROSSING_REL_STEP` (Kuznetsov Ch. 3: a simple pair crossing with nonzero
    speed; whether the bifurcation is sub- or supercritical is read off the cycles, :func:`cycle_from_hopf`).

    Parameters
    ----------
    v_low, v_high : float
        The bracket [m/s], ``v_low < v_high``.
    speed_tol : float
        Brent's absolute tolerance [m/s].
    method, fd_rel_step
        As :func:`state_jacobian`.

    Returns
    -------
    HopfPoint
        SOLVER_FAILURE (speed NaN) when ``g`` has the same sign at both ends, or a speed has no complex pair.
    """
    lo, hi = float(v_low), float(v_high)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"hopf bracket: expected finite v_low < v_high, got {v_low!r}, {v_high!r}")
    tol = _positive(speed_tol, "speed_tol", "m/s")
    n = 2 * model.n_dof
    used = _jacobian_method(model, method)

    def failed(message: str, g_lo: float = math.nan, g_hi: float = math.nan) -> HopfPoint:
        return HopfPoint(
            speed=math.nan, frequency_hz=math.nan, angular_frequency=math.nan, eigenvalue_re=math.nan,
            eigenvalue_im=math.nan, eigenvector=np.full(n, complex(math.nan, math.nan)),
            equilibrium=np.full(n, math.nan), crossing_rate=math.nan, speed_low=lo, speed_high=hi,
            max_real_low=g_lo, max_real_high=g_hi, speed_tol=tol, jacobian_method=used,
            status=Status.SOLVER_FAILURE, message=message,
        )

    def g(v: float) -> float:
        return _max_complex_real(model, v, method, fd_rel_step)

    try:
        g_lo, g_hi = g(lo), g(hi)
    except _NoComplexPair as exc:
        return failed(f"Hopf point: {exc}")
    if not (math.isfinite(g_lo) and math.isfinite(g_hi)):
        return failed("Hopf point: non-finite eigenvalues at the bracket's ends", g_lo, g_hi)
    if g_lo * g_hi > 0.0:
        return failed(
            f"Hopf point: no complex pair crosses the imaginary axis in [{lo:.6g}, {hi:.6g}] m/s (largest real part "
            f"{g_lo:.3g} and {g_hi:.3g} 1/s)", g_lo, g_hi)
    try:
        if g_lo == 0.0 or g_hi == 0.0:
            speed = lo if g_lo == 0.0 else hi
        else:
            speed = float(brentq(g, lo, hi, xtol=tol, rtol=4.0 * np.finfo(float).eps))
        h = CROSSING_REL_STEP * max(abs(speed), SPEED_FD_FLOOR_M_S)
        rate = (g(speed + h) - g(speed - h)) / (2.0 * h)
    except _NoComplexPair as exc:
        return failed(f"Hopf point: {exc} inside the bracket (a pair became real)", g_lo, g_hi)
    y_eq = np.asarray(model.equilibrium(speed), dtype=float)
    lam, vec = np.linalg.eig(equilibrium_jacobian(model, speed, method=method, fd_rel_step=fd_rel_step))
    osc = [i for i in range(lam.size) if lam[i].imag > COMPLEX_REL_TOL * max(1.0, float(np.max(np.abs(lam))))]
    k = max(osc, key=lambda i: lam[i].real)
    omega = float(lam[k].imag)
    return HopfPoint(
        speed=speed, frequency_hz=omega / (2.0 * math.pi), angular_frequency=omega, eigenvalue_re=float(lam[k].real),
        eigenvalue_im=omega, eigenvector=_unit_max_component(vec[:, k].astype(complex)), equilibrium=y_eq,
        crossing_rate=float(rate), speed_low=lo, speed_high=hi, max_real_low=g_lo, max_real_high=g_hi,
        speed_tol=tol, jacobian_method=used, status=Status.SUCCESS,
    )


def kinematic_wavelength(
    model: AutonomousModel, speed_m_s: float, *, method: str = "auto", fd_rel_step: float | None = None
) -> float:
    """Wavelength ``V / f`` [m] of the least-damped oscillatory eigenvalue of ``J(V)`` (the hunting mode's).

    ``f = |Im lambda| / 2 pi`` of the complex eigenvalue with the largest real part: the distance the vehicle runs
    during one period of the mode. NaN when ``J(V)`` has no complex eigenvalue.
    """
    speed = float(speed_m_s)
    lam = _oscillatory(np.linalg.eigvals(equilibrium_jacobian(model, speed, method=method, fd_rel_step=fd_rel_step)))
    if lam.size == 0:
        return math.nan
    top = lam[int(np.argmax(lam.real))]
    return speed / (abs(top.imag) / (2.0 * math.pi))


def klingel_wavelength(r0: float, half_gauge_l: float, conicity: float) -> float:
    """Klingel's kinematic wavelength ``2 pi sqrt(l r0 / lambda)`` [m] (Klingel 1883).

    A free wheelset with coned wheels rolling without slip: ``y'' = -(lambda / (l r0)) y`` along the track, a
    sinusoid of that wavelength (e.g. Wickens, *Fundamentals of Rail Vehicle Dynamics*, 2003, Ch. 2).

    Parameters
    ----------
    r0 : float
        Rolling radius in centred running [m].
    half_gauge_l : float
        Half the lateral distance between the contact points [m].
    conicity : float
        Equivalent conicity ``lambda`` [-].
    """
    r = _positive(r0, "r0", "m")
    ell = _positive(half_gauge_l, "half_gauge_l", "m")
    lam = _positive(conicity, "conicity", "-")
    return 2.0 * math.pi * math.sqrt(ell * r / lam)


# ---------------------------------------------------------------------------
# 2. Limit cycles by shooting: the evaluation, the phase condition, damped Newton
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Eval:
    """The flow at ``z = (x, T, V)`` and, for a full evaluation, the columns of the bordered Jacobian."""

    z: np.ndarray
    image: np.ndarray
    monodromy: np.ndarray | None
    f_end: np.ndarray | None
    phi_speed: np.ndarray | None
    status: Status
    message: str
    method: str = ""
    rel_step: float = 0.0


def _evaluate(
    model: AutonomousModel, z: np.ndarray, *, full: bool, speed_column: bool, monodromy: str,
    fd_rel_step: float | None,
) -> _Eval:
    """``Phi_T(x; V)``; with ``full``, also ``M``, ``f(Phi_T(x))`` and (``speed_column``) ``dPhi_T/dV``.

    A full evaluation costs one ``model.flow`` of ``2 n + 1`` rows (or one tangent flow) and, for the speed column,
    one of one row at ``V + h``; a plain one a flow of one row. A period ``T <= 0``, or a speed the model refuses
    (``ValueError``, its own range), is a failed evaluation, so that Newton backtracks from it.
    """
    n = z.size - 2
    x, T, V = z[:n], float(z[n]), float(z[n + 1])
    nan = np.full(n, math.nan)
    if not (math.isfinite(T) and T > 0.0):
        return _Eval(z, nan, None, None, None, Status.SOLVER_FAILURE, f"period T = {T:.6g} s is not positive")
    try:
        if not full:
            res = model.flow(x[None, :], 0.0, T, V)
            return _Eval(z, np.asarray(res.y, dtype=float)[0], None, None, None, res.status, res.message)
        image, jac, status, message, used, rel = period_map_jacobian(model, x, 0.0, T, V, monodromy, fd_rel_step)
        if not status.ok:
            return _Eval(z, image, jac, None, None, status, message, used, rel)
        f_end = np.asarray(model.vector_field(image, V), dtype=float)
        phi_v = None
        if speed_column:
            h = SPEED_FD_REL_STEP * max(abs(V), SPEED_FD_FLOOR_M_S)
            up = model.flow(x[None, :], 0.0, T, V + h)
            if not up.status.ok:
                return _Eval(z, image, jac, f_end, None, up.status, f"speed difference: {up.message}", used, rel)
            phi_v = (np.asarray(up.y, dtype=float)[0] - image) / h
        return _Eval(z, image, jac, f_end, phi_v, Status.SUCCESS, "", used, rel)
    except ValueError as exc:
        return _Eval(z, nan, None, None, None, Status.SOLVER_FAILURE, f"the model refused V = {V:.6g} m/s: {exc}")


@dataclass(frozen=True)
class _Phase:
    """A phase condition ``s(x, V) = 0`` scaled to a distance in state space.

    ``index < 0``: the hyperplane ``<u, x - x_ref> = 0``, ``u = f(x_ref)/|f(x_ref)|`` (linear, exact gradient ``u``).
    ``index = k``: ``f_k(x, V) = 0`` (``x`` is an extremum of coordinate ``k``), divided by ``|grad_x f_k|``.
    """

    index: int
    x_ref: np.ndarray
    normal: np.ndarray

    def evaluate(self, model: AutonomousModel, x: np.ndarray, V: float, with_speed: bool
                 ) -> tuple[float, np.ndarray, float]:
        """``(s, ds/dx, ds/dV)`` at ``(x, V)`` (``ds/dV`` only ``with_speed``, else 0)."""
        if self.index < 0:
            return float(self.normal @ (x - self.x_ref)), self.normal, 0.0
        k = self.index
        jac, _, _ = state_jacobian(model, x, V)
        grad = jac[k]
        scale = float(np.linalg.norm(grad))
        if not (scale > 0.0 and math.isfinite(scale)):
            return math.nan, np.full(x.size, math.nan), math.nan
        value = float(np.asarray(model.vector_field(x, V), dtype=float)[k]) / scale
        dv = 0.0
        if with_speed:
            # central: the field is evaluated directly, so the eps^(1/3) step of the state's differences applies
            h = JACOBIAN_FD_REL_STEP * max(abs(V), SPEED_FD_FLOOR_M_S)
            up = float(np.asarray(model.vector_field(x, V + h), dtype=float)[k])
            down = float(np.asarray(model.vector_field(x, V - h), dtype=float)[k])
            dv = (up - down) / (2.0 * h) / scale
        return value, grad / scale, dv


def _make_phase(model: AutonomousModel, x_ref: np.ndarray, V: float, phase_index: int | None) -> _Phase | None:
    """The phase condition anchored at ``x_ref`` (None: the Poincaré normal ``f(x_ref)`` vanishes)."""
    if phase_index is not None:
        return _Phase(int(phase_index), x_ref.copy(), np.zeros(0))
    f = np.asarray(model.vector_field(x_ref, V), dtype=float)
    norm = float(np.linalg.norm(f))
    if not (norm > 0.0 and math.isfinite(norm)):
        return None
    return _Phase(-1, x_ref.copy(), f / norm)


def _phase_label(model: AutonomousModel, phase_index: int | None) -> str:
    return "poincare" if phase_index is None else f"extremum:{model.state_names[int(phase_index)]}"


@dataclass(frozen=True)
class _Newton:
    """Outcome of a damped Newton run on the bordered system."""

    z: np.ndarray
    ev: _Eval
    residual: float
    converged: bool
    iterations: int
    message: str


def _residual(model: AutonomousModel, ev: _Eval, phase: _Phase, constraint: tuple[np.ndarray, float] | None,
              free_speed: bool) -> tuple[np.ndarray, np.ndarray, float]:
    """Residual ``[Phi - x; s; (c.z - d)/|c|]`` and the phase row's gradients at ``ev.z``."""
    z = ev.z
    n = z.size - 2
    s, gx, gv = phase.evaluate(model, z[:n], float(z[n + 1]), free_speed)
    parts = [ev.image - z[:n], [s]]
    if constraint is not None:
        c, d = constraint
        parts.append([(float(c @ z) - d) / float(np.linalg.norm(c))])
    return np.concatenate(parts), gx, gv


def _bordered(ev: _Eval, gx: np.ndarray, gv: float, constraint: tuple[np.ndarray, float] | None,
              free_speed: bool) -> np.ndarray:
    """The Jacobian of :func:`_residual` in the free unknowns (``(x, T)``, or ``(x, T, V)`` with ``free_speed``)."""
    n = ev.z.size - 2
    assert ev.monodromy is not None and ev.f_end is not None
    cols = [ev.monodromy - np.eye(n), ev.f_end[:, None]]
    if free_speed:
        assert ev.phi_speed is not None
        cols.append(ev.phi_speed[:, None])
    top = np.hstack(cols)
    phase_row = np.concatenate([gx, [0.0], [gv] if free_speed else []])
    rows = [top, phase_row[None, :]]
    if constraint is not None:
        c = constraint[0]
        rows.append((c / np.linalg.norm(c))[None, :])
    return np.vstack(rows)


def _newton(
    model: AutonomousModel, z0: np.ndarray, *, free_speed: bool, phase: _Phase,
    constraint: tuple[np.ndarray, float] | None, tol: float, max_iter: int, monodromy: str,
    fd_rel_step: float | None, max_backtracks: int,
) -> _Newton:
    """Damped Newton on the bordered system (the scheme of comparison.dynamics.orbits' ``_newton``).

    Each iteration solves the bordered system for the step and tries ``z + lam dz``, ``lam = 1, 1/2, ...`` until
    the flow succeeds and Armijo's test ``|R(z + lam dz)|_2 <= (1 - ARMIJO_C lam) |R(z)|_2`` holds. The full step is
    evaluated with its Jacobian (the usual case: one full evaluation per iteration, reused for the next step and,
    at convergence, for the multipliers); shorter ones with a plain flow, then the Jacobian at the accepted point.
    Converged when ``max|R| <= newton_threshold(tol, x)``.
    """
    n = z0.size - 2
    z = np.array(z0, dtype=float)
    free = n + (2 if free_speed else 1)

    def full(zz: np.ndarray) -> _Eval:
        return _evaluate(model, zz, full=True, speed_column=free_speed, monodromy=monodromy, fd_rel_step=fd_rel_step)

    ev = full(z)
    if not ev.status.ok:
        return _Newton(z, ev, math.inf, False, 0, f"Newton iteration 0: {_flow_message(ev.status, ev.message)}")
    r, gx, gv = _residual(model, ev, phase, constraint, free_speed)
    message = ""
    converged = False
    iterations = 0
    for iterations in range(max_iter + 1):  # noqa: B007  (the count is reported)
        residual = float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else math.inf
        if residual <= newton_threshold(tol, z[:n]):
            converged = True
            break
        if iterations == max_iter:
            message = f"no convergence in {max_iter} Newton iterations (residual {residual:.3g})"
            break
        A = _bordered(ev, gx, gv, constraint, free_speed)
        try:
            dz_free = np.linalg.solve(A, -r)
        except np.linalg.LinAlgError:
            message = f"Newton iteration {iterations}: singular bordered Jacobian (a nontrivial multiplier at +1, " \
                      "or a section tangent to the flow)"
            break
        if not np.all(np.isfinite(dz_free)):
            message = f"Newton iteration {iterations}: non-finite step (bordered Jacobian numerically singular)"
            break
        dz = np.zeros_like(z)
        dz[:free] = dz_free
        norm2 = float(np.linalg.norm(r))
        lam, accepted, last = 1.0, None, ""
        for k in range(max_backtracks + 1):
            trial = z + lam * dz
            ev_t = full(trial) if k == 0 else _evaluate(model, trial, full=False, speed_column=False,
                                                        monodromy=monodromy, fd_rel_step=fd_rel_step)
            if ev_t.status.ok:
                r_t, gx_t, gv_t = _residual(model, ev_t, phase, constraint, free_speed)
                new2 = float(np.linalg.norm(r_t)) if np.all(np.isfinite(r_t)) else math.inf
                if new2 <= (1.0 - ARMIJO_C * lam) * norm2:
                    if k > 0:
                        ev_t = full(trial)
                        if not ev_t.status.ok:
                            last = f"Jacobian at the accepted point: {_flow_message(ev_t.status, ev_t.message)}"
                            break
                    accepted = (trial, ev_t, r_t, gx_t, gv_t)
                    break
                last = f"residual not reduced ({new2:.3g} >= {norm2:.3g})"
            else:
                last = _flow_message(ev_t.status, ev_t.message)
            lam *= 0.5
        if accepted is None:
            message = (f"Newton iteration {iterations + 1}: line search failed: no step down to 2^-{max_backtracks} "
                       f"of the Newton step reduced the residual (last try: {last}; residual {residual:.3g})")
            break
        z, ev, r, gx, gv = accepted
    residual = float(np.max(np.abs(r))) if np.all(np.isfinite(r)) else math.inf
    return _Newton(z, ev, residual, converged, iterations, message)


def _floquet(monodromy: np.ndarray, f0: np.ndarray) -> tuple[np.ndarray, np.ndarray, complex]:
    """All multipliers, the nontrivial ones (Poincaré map on ``f0``-perp) and the trivial one (module docstring)."""
    n = monodromy.shape[0]
    nan = complex(math.nan, math.nan)
    norm = float(np.linalg.norm(f0))
    if not (np.all(np.isfinite(monodromy)) and norm > 0.0 and math.isfinite(norm)):
        return np.full(n, nan), np.full(n - 1, nan), nan
    mu = np.linalg.eigvals(monodromy).astype(complex)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    # Householder QR of u gives an orthonormal basis whose first column is +-u; the others span u-perp.
    q_full, _ = np.linalg.qr((f0 / norm)[:, None], mode="complete")
    q = q_full[:, 1:]
    nontrivial = np.linalg.eigvals(q.T @ monodromy @ q).astype(complex)
    nontrivial = nontrivial[np.argsort(-np.abs(nontrivial), kind="stable")]
    left = list(mu)
    for m in nontrivial:
        left.pop(int(np.argmin([abs(m - x) for x in left])))
    return mu, nontrivial, complex(left[0])


def _parabola_peak(y: np.ndarray, i: np.ndarray, periodic: bool) -> tuple[np.ndarray, np.ndarray]:
    """Vertex offsets (in samples, within +-1/2) and values of the parabolas through ``y[i-1], y[i], y[i+1]``."""
    m = y.size
    left = y[(i - 1) % m] if periodic else y[i - 1]
    right = y[(i + 1) % m] if periodic else y[i + 1]
    mid = y[i]
    curv = left - 2.0 * mid + right
    safe = np.where(curv != 0.0, curv, 1.0)
    delta = np.where(curv != 0.0, 0.5 * (left - right) / safe, 0.0)
    delta = np.clip(delta, -0.5, 0.5)
    return delta, mid - 0.25 * (left - right) * delta


def _periodic_extent(samples: np.ndarray) -> np.ndarray:
    """``max - min`` of each column of samples of one period, each extremum parabola-refined (periodic wrap)."""
    out = np.empty(samples.shape[1])
    for j in range(samples.shape[1]):
        col = samples[:, j]
        _, top = _parabola_peak(col, np.array([int(np.argmax(col))]), True)
        _, bottom = _parabola_peak(-col, np.array([int(np.argmin(col))]), True)
        out[j] = float(top[0] + bottom[0])
    return out


def _cycle_extent(model: AutonomousModel, x: np.ndarray, T: float, V: float, n_samples: int
                  ) -> tuple[np.ndarray, Status, str]:
    traj = model.simulate(x, np.linspace(0.0, T, n_samples, endpoint=False), V)
    if not traj.status.ok or traj.y.shape[0] < n_samples:
        return np.full(x.size, math.nan), traj.status, f"sampling the cycle: {_flow_message(traj.status, traj.message)}"
    return _periodic_extent(np.asarray(traj.y, dtype=float)), Status.SUCCESS, ""


def _failed_cycle(model: AutonomousModel, speed: float, period: float, state: np.ndarray, phase: str,
                  status: Status, message: str, tol: float, iterations: int = 0, residual: float = math.inf
                  ) -> CycleResult:
    n = 2 * model.n_dof
    nan = complex(math.nan, math.nan)
    return CycleResult(
        speed=float(speed), period_s=float(period), state=np.array(state, dtype=float), phase_condition=phase,
        residual=float(residual), iterations=int(iterations), monodromy=np.full((n, n), math.nan),
        multipliers=np.full(n, nan), nontrivial_multipliers=np.full(n - 1, nan), trivial_multiplier_re=math.nan,
        trivial_multiplier_im=math.nan, trivial_error=math.nan, stable=False, peak_to_peak=np.full(n, math.nan),
        monodromy_method="", fd_rel_step=0.0, tol=float(tol),
        status=status if not status.ok else Status.SOLVER_FAILURE, message=message,
    )


def _cycle_from_newton(model: AutonomousModel, run: _Newton, phase_label: str, tol: float, n_samples: int
                       ) -> CycleResult:
    """The :class:`CycleResult` of a Newton run: multipliers from its last Jacobian, peak-to-peak by simulation."""
    n = run.z.size - 2
    x, T, V = run.z[:n], float(run.z[n]), float(run.z[n + 1])
    ev = run.ev
    if not run.converged:
        status = ev.status if not ev.status.ok else Status.SOLVER_FAILURE
        return _failed_cycle(model, V, T, x, phase_label, status, run.message or "Newton did not converge", tol,
                             run.iterations, run.residual)
    assert ev.monodromy is not None
    mu, nontrivial, trivial = _floquet(ev.monodromy, np.asarray(model.vector_field(x, V), dtype=float))
    ptp, st, msg = _cycle_extent(model, x, T, V, n_samples)
    status, message = Status.SUCCESS, ""
    if not st.ok:
        status, message = st, msg
    elif _degenerate_extent(ptp, tol, x):
        status = Status.SOLVER_FAILURE
        message = (f"Newton converged on the equilibrium, not a cycle (largest peak-to-peak {np.max(ptp):.3g}): "
                   "start from a state on the oscillation")
    return CycleResult(
        speed=V, period_s=T, state=x.copy(), phase_condition=phase_label, residual=run.residual,
        iterations=run.iterations, monodromy=ev.monodromy, multipliers=mu, nontrivial_multipliers=nontrivial,
        trivial_multiplier_re=trivial.real, trivial_multiplier_im=trivial.imag, trivial_error=abs(trivial - 1.0),
        stable=bool(status.ok and np.all(np.abs(nontrivial) < 1.0)), peak_to_peak=ptp, monodromy_method=ev.method,
        fd_rel_step=ev.rel_step, tol=float(tol), status=status, message=message,
    )


def _degenerate_extent(ptp: np.ndarray, tol: float, x: np.ndarray) -> bool:
    """Whether a converged "cycle" of peak-to-peak ``ptp`` is the equilibrium (no motion beyond Newton's noise)."""
    return float(np.max(ptp)) <= DEGENERATE_FACTOR * newton_threshold(tol, x)


def _degenerate(cycle: CycleResult, tol: float) -> bool:
    """Whether ``cycle`` failed because Newton converged on the equilibrium (:func:`_degenerate_extent`)."""
    return cycle.peak_to_peak.size > 0 and _degenerate_extent(cycle.peak_to_peak, tol, cycle.state)


def _check_common(model: AutonomousModel, tol: float, max_iter: int, monodromy: str, phase_index: int | None,
                  n_samples: int) -> None:
    _positive(tol, "tol", "SI")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter: expected an integer >= 1, got {max_iter!r}")
    if monodromy not in MONODROMY_METHODS:
        raise ValueError(f"monodromy method: expected one of {MONODROMY_METHODS}, got {monodromy!r}")
    if phase_index is not None:
        _index(model, phase_index, "phase_index")
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 4:
        raise ValueError(f"n_samples: expected an integer >= 4, got {n_samples!r}")


def shoot_cycle(
    model: AutonomousModel,
    speed_m_s: float,
    x0: np.ndarray,
    period_guess: float,
    *,
    phase_index: int | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    monodromy: str = "auto",
    fd_rel_step: float | None = None,
    max_backtracks: int = MAX_BACKTRACKS,
    n_samples: int = DEFAULT_CYCLE_SAMPLES,
) -> CycleResult:
    """A limit cycle of unknown period at one speed by damped Newton on ``(x0, T)`` (module docstring, item 2).

    Phase condition. ``phase_index=None`` (default): the Poincaré hyperplane through the guess orthogonal to the
    flow there, ``<f(x_g), x0 - x_g> = 0``. It is linear (its row ``f(x_g)^T`` is exact, no derivative of ``f``),
    transversal by construction (``f(x_g) . f(x0) > 0`` near the guess), and needs nothing of the model's
    coordinates; it is the section of BifurcationKit's standard shooting (a hyperplane through a reference point
    with the flow there as normal, re-centred on the current orbit during continuation) and the one-point form of
    AUTO's integral phase condition ``int <u(t), u_old'(t)> dt = 0`` (Doedel, AUTO-07P manual; Seydel Ch. 7). It
    picks the point of the cycle nearest the guess's hyperplane, so the cycle's section state is wherever the guess
    put it. ``phase_index=k``: ``f_k(x0) = 0``, the start is an extremum of state component ``k`` (Seydel Ch. 7's
    "``y_k'(0) = 0``"); for a mechanical ``(q, q_dot)`` model and ``k < n_dof`` it is ``q_dot_k = 0``, the cycle
    starts at the peak of ``q_k`` (e.g. the largest lateral displacement of a wheelset), which makes section states
    of different speeds comparable. Its row is ``grad f_k`` (the model's exact Jacobian, or differences of
    ``vector_field``); it fails where ``q_k`` has no transversal extremum.

    Parameters
    ----------
    model : AutonomousModel
    speed_m_s : float
        [m/s].
    x0 : ndarray, shape (2 n_dof,)
        Initial guess of a state on the cycle (SI); it must not be the equilibrium (``f(x0) != 0``).
    period_guess : float
        Initial guess of the period [s].
    phase_index : int, optional
        See above.
    tol : float
        Newton tolerance (SI; :func:`comparison.dynamics.orbits.newton_threshold`).
    max_iter : int
    monodromy : {"auto", "tangent", "fd-central", "fd-forward"}
        :func:`comparison.dynamics.orbits.period_map_jacobian`.
    fd_rel_step : float, optional
    max_backtracks : int
        Step halvings of the line search.
    n_samples : int
        Samples of one period for the peak-to-peak.

    Returns
    -------
    CycleResult
        SOLVER_FAILURE (or BLOWUP) with a message when Newton fails or lands on the equilibrium.
    """
    speed = float(speed_m_s)
    x = _state(model, x0, "x0")
    T = _positive(period_guess, "period_guess", "s")
    _check_common(model, tol, max_iter, monodromy, phase_index, n_samples)
    label = _phase_label(model, phase_index)
    phase = _make_phase(model, x, speed, phase_index)
    if phase is None:
        return _failed_cycle(model, speed, T, x, label, Status.SOLVER_FAILURE,
                             "the guess is an equilibrium (f(x0) = 0): no section through it", tol)
    run = _newton(model, np.concatenate([x, [T, speed]]), free_speed=False, phase=phase, constraint=None, tol=tol,
                  max_iter=max_iter, monodromy=monodromy, fd_rel_step=fd_rel_step, max_backtracks=max_backtracks)
    return _cycle_from_newton(model, run, label, tol, n_samples)


def cycle_guess_from_hopf(hopf: HopfPoint, amplitude: float) -> tuple[np.ndarray, float]:
    """A first guess of the small cycles born at a Hopf point: the linear oscillation of the crossing mode.

    ``x0 = x_eq + a Re(v)``, ``T = 2 pi / omega``: with ``v`` scaled to a largest component of 1
    (:class:`HopfPoint`), ``a`` is the amplitude of that component and ``x0`` the state at its maximum. The cycles
    of amplitude ``a`` lie at ``V_L + O(a^2)`` (below ``V_L`` when the Hopf point is subcritical): start there with
    :func:`cycle_from_hopf`, which solves for that speed.

    Returns
    -------
    x0 : ndarray, shape (2 n_dof,)
    period_s : float
    """
    if not hopf.status.ok:
        raise ValueError(f"hopf: the Hopf point failed ({hopf.message})")
    a = _positive(amplitude, "amplitude", "SI")
    return np.asarray(hopf.equilibrium, dtype=float) + a * np.asarray(hopf.eigenvector).real, hopf.period_s


def cycle_from_hopf(
    model: AutonomousModel,
    hopf: HopfPoint,
    amplitude: float,
    *,
    phase_index: int | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    monodromy: str = "auto",
    fd_rel_step: float | None = None,
    max_backtracks: int = MAX_BACKTRACKS,
    n_samples: int = DEFAULT_CYCLE_SAMPLES,
) -> CycleResult:
    """The cycle of the Hopf branch with amplitude ``amplitude`` along the crossing mode, its speed unknown.

    At fixed speed near ``V_L`` the shooting equations also hold at the equilibrium (for every ``T``), so Newton
    from the linear guess can land there, and which side of ``V_L`` the cycles are on is not known beforehand.
    Instead the speed is an unknown and the amplitude is fixed: Newton on ``(x0, T, V)`` with the phase condition
    and ``<w, x0 - x_eq> = a``, ``w = Re v / |Re v|^2`` (AUTO's branch switching at a Hopf point: the first step
    along the eigenvector with the parameter free; Doedel, AUTO-07P manual; Kuznetsov Ch. 10). The predictor is
    :func:`cycle_guess_from_hopf`; the cycle comes out at ``V_L + O(a^2)``, below ``V_L`` for a subcritical Hopf
    point and above for a supercritical one.

    Parameters
    ----------
    amplitude : float
        ``a`` (SI units of the eigenvector's largest component): small against the branch's scale, large
        against round-off (the bordered system's condition grows like ``1 / a^2``).
    Other parameters as :func:`shoot_cycle`.

    Returns
    -------
    CycleResult
    """
    x_guess, T = cycle_guess_from_hopf(hopf, amplitude)
    _check_common(model, tol, max_iter, monodromy, phase_index, n_samples)
    label = _phase_label(model, phase_index)
    re_v = np.asarray(hopf.eigenvector).real
    phase = _make_phase(model, x_guess, hopf.speed, phase_index)
    if phase is None:
        return _failed_cycle(model, hopf.speed, T, x_guess, label, Status.SOLVER_FAILURE,
                             "the Hopf guess is an equilibrium (f = 0): amplitude too small", tol)
    n = x_guess.size
    c = np.concatenate([re_v / float(re_v @ re_v), [0.0, 0.0]])
    d = float(c[:n] @ np.asarray(hopf.equilibrium, dtype=float)) + float(amplitude)
    run = _newton(model, np.concatenate([x_guess, [T, hopf.speed]]), free_speed=True, phase=phase, constraint=(c, d),
                  tol=tol, max_iter=max_iter, monodromy=monodromy, fd_rel_step=fd_rel_step,
                  max_backtracks=max_backtracks)
    return _cycle_from_newton(model, run, label, tol, n_samples)


def _extrema(t: np.ndarray, y: np.ndarray, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Local maxima (``kind="max"``), minima (``"min"``) or both (``"both"``) of samples, parabola-refined.

    An interior sample is an extremum where the slope changes sign strictly; equal neighbours (a flat record) are
    none. Times assume equal spacing (the records here are sampled so).
    """
    if y.size < 3:
        return np.zeros(0), np.zeros(0)
    d = np.diff(y)
    is_max = (d[:-1] > 0.0) & (d[1:] < 0.0)
    is_min = (d[:-1] < 0.0) & (d[1:] > 0.0)
    pick = {"max": is_max, "min": is_min, "both": is_max | is_min}[kind]
    i = np.flatnonzero(pick) + 1
    if i.size == 0:
        return np.zeros(0), np.zeros(0)
    # the vertex formula is the same for a maximum and a minimum (a parabola's vertex, whatever its curvature)
    delta, value = _parabola_peak(y, i, False)
    return t[i] + delta * (t[1] - t[0]), value


def cycle_from_simulation(
    model: AutonomousModel,
    speed_m_s: float,
    y0: np.ndarray,
    transient_s: float,
    *,
    record_s: float | None = None,
    coordinate_index: int = 0,
    sample_dt_s: float | None = None,
    phase_index: int | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    monodromy: str = "auto",
    fd_rel_step: float | None = None,
    n_samples: int = DEFAULT_CYCLE_SAMPLES,
) -> CycleResult:
    """Shoot the cycle a simulation settles on: simulate, read the period off the maxima, then :func:`shoot_cycle`.

    The start ``y0`` is flowed for ``transient_s``, then sampled for ``record_s`` (default: ``transient_s``) every
    ``sample_dt_s`` (default ``record_s / DEFAULT_RECORD_SAMPLES``). The period guess is the mean spacing of the last
    :data:`PERIOD_MAXIMA` local maxima of coordinate ``coordinate_index`` (parabola-refined), the state guess the state
    at the last maximum (flowed from the sample before it to the refined time): a point where that coordinate is at
    an extremum, so ``phase_index=coordinate_index`` fits it as well as the default section. Only stable cycles (and
    slow transients near an unstable one) are reached this way.

    Returns
    -------
    CycleResult
        SOLVER_FAILURE with a message when the record has fewer than :data:`MIN_MAXIMA` maxima (the motion died) or
        a flow failed.
    """
    speed = float(speed_m_s)
    y = _state(model, y0, "y0")
    transient = float(transient_s)
    if not (math.isfinite(transient) and transient >= 0.0):
        raise ValueError(f"transient_s: expected a finite time >= 0 [s], got {transient_s!r}")
    record = _positive(transient if record_s is None else record_s, "record_s", "s")
    dt = record / DEFAULT_RECORD_SAMPLES if sample_dt_s is None else _positive(sample_dt_s, "sample_dt_s", "s")
    c = _index(model, coordinate_index, "coordinate_index")
    _check_common(model, tol, max_iter, monodromy, phase_index, n_samples)
    label = _phase_label(model, phase_index)

    def failed(status: Status, message: str) -> CycleResult:
        return _failed_cycle(model, speed, math.nan, y, label, status, message, tol)

    res = model.flow(y[None, :], 0.0, transient, speed)
    if not res.status.ok:
        return failed(res.status, f"transient: {_flow_message(res.status, res.message)}")
    start = np.asarray(res.y, dtype=float)[0]
    t_eval = transient + dt * np.arange(int(math.floor(record / dt)) + 1)
    traj = model.simulate(start, t_eval, speed, transient)
    if not traj.status.ok:
        return failed(traj.status, f"record: {_flow_message(traj.status, traj.message)}")
    times, values = _extrema(t_eval, np.asarray(traj.y, dtype=float)[:, c], "max")
    if times.size < MIN_MAXIMA:
        return failed(Status.SOLVER_FAILURE,
                      f"the record has {times.size} maxima of {model.state_names[c]} (< {MIN_MAXIMA}): no oscillation "
                      "to shoot (the motion decayed, or the record is too short)")
    last = times[-PERIOD_MAXIMA:]
    period = float(np.mean(np.diff(last)))
    i = int(np.searchsorted(t_eval, times[-1]) - 1)
    at_max = model.flow(np.asarray(traj.y, dtype=float)[i][None, :], t_eval[i], times[-1] - t_eval[i], speed)
    if not at_max.status.ok:
        return failed(at_max.status, f"state at the last maximum: {_flow_message(at_max.status, at_max.message)}")
    return shoot_cycle(model, speed, np.asarray(at_max.y, dtype=float)[0], period, phase_index=phase_index, tol=tol,
                       max_iter=max_iter, monodromy=monodromy, fd_rel_step=fd_rel_step, n_samples=n_samples)


# ---------------------------------------------------------------------------
# 3. Continuation of cycles in speed
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Point:
    """A converged continuation point: unknowns, unit tangent in scaled unknowns, its cycle, its full evaluation."""

    z: np.ndarray
    tangent: np.ndarray
    cycle: CycleResult
    arclength: float
    step: float
    ev: _Eval


def _tangent(model: AutonomousModel, ev: _Eval, phase: _Phase, sigma: np.ndarray, previous: np.ndarray | None
             ) -> np.ndarray:
    """Unit null vector of the ``(n + 1) x (n + 2)`` bordered Jacobian in the scaled unknowns ``z / sigma``.

    With a previous tangent, ``[A; t_prev^T] tau = e_last`` (Allgower & Georg, *Introduction to Numerical
    Continuation Methods*, 1990, Ch. 2), which also orients it (``t_prev . tau = 1 > 0``); without, the last right
    singular vector.
    """
    n = ev.z.size - 2
    _, gx, gv = phase.evaluate(model, ev.z[:n], float(ev.z[n + 1]), True)
    A = _bordered(ev, gx, gv, None, True) * sigma[None, :]
    if previous is not None:
        try:
            tau = np.linalg.solve(np.vstack([A, previous[None, :]]), np.eye(n + 2)[-1])
            if np.all(np.isfinite(tau)):
                return tau / np.linalg.norm(tau)
        except np.linalg.LinAlgError:
            pass  # a singular bordered matrix: fall through to the SVD, oriented below
    t = np.linalg.svd(A)[2][-1]
    if previous is not None and float(t @ previous) < 0.0:
        t = -t
    return t


def _correct(
    model: AutonomousModel, z_from: np.ndarray, t_from: np.ndarray, sigma: np.ndarray, step: float,
    predictor: np.ndarray, phase: _Phase, *, tol: float, max_iter: int, monodromy: str, fd_rel_step: float | None,
    max_backtracks: int,
) -> _Newton:
    """Corrector: Newton on ``(x, T, V)`` with ``<(z - z_from) / sigma, t_from> = step``."""
    c = t_from / sigma
    return _newton(model, predictor, free_speed=True, phase=phase, constraint=(c, float(c @ z_from) + step),
                   tol=tol, max_iter=max_iter, monodromy=monodromy, fd_rel_step=fd_rel_step,
                   max_backtracks=max_backtracks)


def _failed_branch(sigma: np.ndarray, direction: int, hopf_speed: float, status: Status,
                   message: str) -> CycleBranch:
    return CycleBranch(
        cycles=(), arclength=np.zeros(0), dv_ds=np.zeros(0), step_sizes=np.zeros(0), bifurcations=(),
        hopf_speed=hopf_speed, state_scale=sigma[:-2].copy(), period_scale=float(sigma[-2]),
        speed_scale=float(sigma[-1]), direction=int(direction), stop_reason="failure",
        status=status if not status.ok else Status.SOLVER_FAILURE, message=message,
    )


def continue_cycles(
    model: AutonomousModel,
    start: CycleResult,
    *,
    ds: float,
    n_points: int,
    v_min: float,
    v_max: float,
    direction: int | None = None,
    hopf: HopfPoint | None = None,
    phase_index: int | None = None,
    state_scale: float | Sequence[float] | np.ndarray = 1.0,
    speed_scale: float = 1.0,
    period_scale: float | None = None,
    ds_min: float | None = None,
    ds_max: float | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = CORRECTOR_MAX_ITER,
    monodromy: str = "auto",
    fd_rel_step: float | None = None,
    max_backtracks: int = MAX_BACKTRACKS,
    locate: bool = True,
    n_samples: int = DEFAULT_CYCLE_SAMPLES,
) -> CycleBranch:
    """Pseudo-arclength continuation of a branch of cycles in speed, with its folds and other bifurcations.

    Unknowns ``z = (x0, T, V)``, scaled as ``z / sigma`` with ``sigma = (state_scale, period_scale, speed_scale)``
    so that the arclength weighs millimetres of motion against metres per second as the caller chooses (AUTO's and
    BifurcationKit's weighted arclength norms serve the same purpose). From a point ``z_k`` with unit tangent
    ``t_k`` (the null vector of the bordered Jacobian, :func:`_tangent`) the predictor is ``z_k + ds sigma t_k``,
    and the corrector solves by damped Newton

        Phi_T(x0; V) - x0 = 0,   s_k(x0, V) = 0,   <(z - z_k) / sigma, t_k> = ds,

    where ``s_k`` is the phase condition anchored at ``x_k`` (the Poincaré hyperplane through ``x_k`` orthogonal
    to ``f(x_k)``, re-centred every step, or the extremum condition of ``phase_index``), and ``dPhi/dV`` is a
    forward difference in speed (:data:`SPEED_FD_REL_STEP`). A corrector iteration costs one full evaluation
    (:func:`_evaluate`: the monodromy's flow and one more of one row); the converged point's is reused for its
    multipliers and its tangent. Step control (Seydel Ch. 4): a step whose corrector fails, or whose new tangent
    turns by more than ``acos(MIN_TANGENT_COS)``, is retried at ``DS_SHRINK`` times its length; one that converged
    within :data:`FAST_CORRECTOR_ITER` iterations lets the next grow by ``DS_GROW``; ``ds_min <= |ds| <= ds_max``.

    Bifurcations between consecutive points ``a, b`` (:func:`_locate`):

    * a **fold** where ``dV/ds`` changes sign (the tangent's speed component), located where ``dV/ds = 0``;
      stability must change there (a real nontrivial multiplier passes +1), checked and reported in
      ``stability_changed``;
    * a **period doubling** where a real nontrivial multiplier leaves the unit circle through -1, a
      **Neimark-Sacker** point where a complex pair does, a **branch point** where a real one passes +1 without a
      turn; each located where ``|mu| = 1``.

    Each is located by Illinois' regula falsi on the arclength ``sigma in (0, ds_ab)`` from ``a``, every evaluation
    a corrector solve with the constraint ``<(z - z_a)/sigma, t_a> = sigma``; the fold's speed error is the change
    of the located speed over the last iteration.

    Parameters
    ----------
    model : AutonomousModel
    start : CycleResult
        A converged cycle (:func:`shoot_cycle`, :func:`cycle_from_hopf`, :func:`cycle_from_simulation`).
    ds : float
        First step, > 0 (scaled units).
    n_points : int
        Most points of the branch, the start included.
    v_min, v_max : float
        The branch stops when a point leaves ``[v_min, v_max]`` [m/s] (that point is not kept).
    direction : {+1, -1}, optional
        Sign of ``dV/ds`` at the start. Default: away from ``hopf`` (the state moves away from its equilibrium, the
        amplitude grows); one of the two must be given.
    hopf : HopfPoint, optional
        The Hopf point the branch was born at: recorded as ``hopf_speed`` (:func:`nonlinear_critical_speed`).
    phase_index : int, optional
        As :func:`shoot_cycle`.
    state_scale : float or array_like, shape (2 n_dof,)
        Scale of the state in the arclength (SI); e.g. 1e-3 for a wheelset in metres.
    speed_scale : float
        [m/s].
    period_scale : float, optional
        [s]; default ``start.period_s``.
    ds_min, ds_max : float, optional
        Default ``1e-4 ds`` and ``10 ds``.
    tol, max_iter, monodromy, fd_rel_step, max_backtracks, n_samples
        As :func:`shoot_cycle` (``max_iter`` per corrector).
    locate : bool
        Refine the bifurcations (else each is reported at its bracket, ``converged`` False).

    Returns
    -------
    CycleBranch
        Every finished point is kept; a failure (the step shrank below ``ds_min``, a flow failed) ends the branch
        with its status and message.
    """
    n = 2 * model.n_dof
    step = _positive(ds, "ds", "-")
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or n_points < 1:
        raise ValueError(f"n_points: expected an integer >= 1, got {n_points!r}")
    lo, hi = float(v_min), float(v_max)
    if not lo < hi:
        raise ValueError(f"speed range: expected v_min < v_max, got {v_min!r}, {v_max!r}")
    if direction is not None and direction not in (1, -1):
        raise ValueError(f"direction: expected +1 or -1, got {direction!r}")
    if direction is None and hopf is None:
        raise ValueError("direction: give +1 or -1, or the hopf point to continue away from")
    _check_common(model, tol, max_iter, monodromy, phase_index, n_samples)
    scale_x = np.broadcast_to(np.asarray(state_scale, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(scale_x) & (scale_x > 0.0)):
        raise ValueError(f"state_scale: expected positive finite scales, got {state_scale!r}")
    t_scale = _positive(start.period_s if period_scale is None else period_scale, "period_scale", "s")
    sigma = np.concatenate([scale_x, [t_scale, _positive(speed_scale, "speed_scale", "m/s")]])
    step_min = step * 1.0e-4 if ds_min is None else _positive(ds_min, "ds_min", "-")
    step_max = step * 10.0 if ds_max is None else _positive(ds_max, "ds_max", "-")
    hopf_speed = math.nan if hopf is None else float(hopf.speed)
    label = _phase_label(model, phase_index)
    sign0 = 0 if direction is None else int(direction)
    if not start.status.ok:
        return _failed_branch(sigma, sign0, hopf_speed, start.status,
                              f"the start is not a cycle: {start.message}")
    kw = dict(tol=tol, max_iter=max_iter, monodromy=monodromy, fd_rel_step=fd_rel_step, max_backtracks=max_backtracks)

    z0 = np.concatenate([np.asarray(start.state, dtype=float), [start.period_s, start.speed]])
    phase0 = _make_phase(model, z0[:n], start.speed, phase_index)
    ev0 = _evaluate(model, z0, full=True, speed_column=True, monodromy=monodromy, fd_rel_step=fd_rel_step)
    if phase0 is None or not ev0.status.ok:
        why = "f(x0) = 0" if phase0 is None else _flow_message(ev0.status, ev0.message)
        return _failed_branch(sigma, sign0, hopf_speed, ev0.status, f"tangent at the start: {why}")
    t0 = _tangent(model, ev0, phase0, sigma, None)
    if direction is not None:
        flip = t0[-1] * direction < 0.0
    else:
        away = (z0[:n] - np.asarray(hopf.equilibrium, dtype=float)) / scale_x  # type: ignore[union-attr]
        flip = float(t0[:n] @ away) < 0.0
    t0 = -t0 if flip else t0
    sign0 = 1 if t0[-1] >= 0.0 else -1
    points = [_Point(z0, t0, start, 0.0, 0.0, ev0)]
    notes: list[str] = []
    stop, status = "n_points", Status.SUCCESS
    h = step
    while len(points) < n_points:
        p = points[-1]
        phase = _make_phase(model, p.z[:n], float(p.z[-1]), phase_index)
        assert phase is not None  # a converged cycle moves: f(x_k) != 0
        predictor = p.z + h * sigma * p.tangent
        run = _correct(model, p.z, p.tangent, sigma, h, predictor, phase, **kw)
        reject = "" if run.converged else (run.message or "no convergence")
        if not reject:
            moved = float(np.linalg.norm((run.z - predictor) / sigma))
            if moved > MAX_CORRECTION_STEPS * h:
                reject = f"the corrector moved {moved / h:.3g} steps off the predictor"
        t_new = None
        if not reject:
            t_new = _tangent(model, run.ev, _make_phase(model, run.z[:n], float(run.z[-1]), phase_index) or phase,
                             sigma, p.tangent)
            cos = float(t_new @ p.tangent)
            if cos < MIN_TANGENT_COS:
                reject = f"the tangent turned by {math.degrees(math.acos(max(-1.0, min(1.0, cos)))):.3g} degrees"
        if reject:
            h *= DS_SHRINK
            if h < step_min:
                stop = "failure"
                status = run.ev.status if not run.ev.status.ok else Status.SOLVER_FAILURE
                notes.append(f"step below ds_min = {step_min:.3g} after point {len(points) - 1} "
                             f"(V = {p.z[-1]:.6g} m/s): {reject}")
                break
            continue
        V = float(run.z[-1])
        if V < lo or V > hi:
            stop = "v_min" if V < lo else "v_max"
            break
        cycle = _cycle_from_newton(model, run, label, tol, n_samples)
        if not cycle.status.ok and _degenerate(cycle, tol) and h * DS_SHRINK >= step_min:
            # the corrector fell onto the equilibrium, which solves the periodic problem for any period: a step too
            # long for the predictor (beyond a fold, typically), rejected like one whose corrector failed
            h *= DS_SHRINK
            continue
        if not cycle.status.ok:
            stop, status = "failure", cycle.status
            notes.append(f"point {len(points)} (V = {V:.6g} m/s): {cycle.message}")
            break
        assert t_new is not None
        points.append(_Point(run.z, t_new, cycle, p.arclength + h, h, run.ev))
        if run.iterations <= FAST_CORRECTOR_ITER:
            h = min(h * DS_GROW, step_max)
    bifurcations = _detect(model, points, sigma, phase_index, locate, kw)
    for b in bifurcations:
        if b.message:
            notes.append(f"{b.kind} near {b.speed:.6g} m/s: {b.message}")
    return CycleBranch(
        cycles=tuple(p.cycle for p in points), arclength=np.array([p.arclength for p in points]),
        dv_ds=np.array([p.tangent[-1] * sigma[-1] for p in points]), step_sizes=np.array([p.step for p in points]),
        bifurcations=tuple(bifurcations), hopf_speed=hopf_speed, state_scale=scale_x, period_scale=t_scale,
        speed_scale=float(sigma[-1]), direction=sign0, stop_reason=stop, status=status, message="; ".join(notes),
    )


def _crossing(a: CycleResult, b: CycleResult) -> tuple[str, complex] | None:
    """The kind of multiplier crossing between two cycles whose count of ``|mu| > 1`` differs (None if equal)."""
    if a.n_unstable == b.n_unstable:
        return None
    outer = b if b.n_unstable > a.n_unstable else a
    mu = outer.nontrivial_multipliers
    out = mu[np.abs(mu) > 1.0]
    m = complex(out[np.argmin(np.abs(out))])
    if abs(m.imag) > 1.0e-6 * abs(m):  # orbits.COMPLEX_TOL: a pair, not a real multiplier
        return "neimark_sacker", m
    return ("period_doubling" if m.real < 0.0 else "branch_point"), m


def _detect(model: AutonomousModel, points: list[_Point], sigma: np.ndarray, phase_index: int | None, locate: bool,
            kw: dict) -> list[CycleBifurcation]:
    """Folds (``dV/ds`` changes sign) and multiplier crossings between consecutive points, each located."""
    found = []
    for i in range(len(points) - 1):
        a, b = points[i], points[i + 1]
        is_fold = a.tangent[-1] * b.tangent[-1] < 0.0
        crossing = _crossing(a.cycle, b.cycle)
        if is_fold:
            found.append(_locate(model, points, i, "fold", 1.0 + 0j, sigma, phase_index, locate, kw))
        if crossing is not None and not (is_fold and crossing[0] == "branch_point"):
            found.append(_locate(model, points, i, crossing[0], crossing[1], sigma, phase_index, locate, kw))
    return found


def _nearest(mu: np.ndarray, target: complex) -> complex:
    return complex(mu[int(np.argmin(np.abs(mu - target)))])


def _multiplier_accuracy(model: AutonomousModel, ev: _Eval, mu: complex) -> float:
    """How well the nontrivial multiplier ``mu`` of ``ev``'s monodromy is known.

    Differences: ``|mu(h) - mu(10 h)|``, the monodromy differenced again at ten times the step (one more full
    evaluation; an upper estimate of the error at ``h`` whether truncation, growing like ``h^2``, or round-off,
    shrinking like ``1/h``, dominates). The exact tangent: the trivial multiplier's distance from 1.
    """
    n = ev.z.size - 2
    x, T, V = ev.z[:n], float(ev.z[n]), float(ev.z[n + 1])
    f0 = np.asarray(model.vector_field(x, V), dtype=float)
    assert ev.monodromy is not None
    if ev.method == "tangent":
        return abs(_floquet(ev.monodromy, f0)[2] - 1.0)
    _, jac, status, _, _, _ = period_map_jacobian(model, x, 0.0, T, V, ev.method, 10.0 * ev.rel_step)
    if not status.ok:
        return math.nan
    return abs(_nearest(_floquet(jac, f0)[1], mu) - mu)


def _locate(model: AutonomousModel, points: list[_Point], i: int, kind: str, m_ref: complex, sigma: np.ndarray,
            phase_index: int | None, locate: bool, kw: dict) -> CycleBifurcation:
    """Locate a bifurcation between points ``i`` and ``i + 1`` by Illinois' regula falsi in the arclength.

    The test function is the tangent's speed component for a fold, ``|mu| - 1`` of the nontrivial multiplier
    followed from ``m_ref`` (nearest to its previous value) otherwise. Each evaluation is one corrector solve from
    point ``i`` (section of point ``i``, predictor on the chord to ``i + 1``); its multipliers come from the
    corrector's last monodromy. The iteration stops when the bracket is LOCATE_REL_TOL of the step, or the test
    function is within its noise: LOCATE_FOLD_TOL for a fold, the multiplier's accuracy
    (:func:`_multiplier_accuracy`, at point ``i``) for a crossing.
    """
    a, b = points[i], points[i + 1]
    n = a.z.size - 2
    span = float(a.tangent @ ((b.z - a.z) / sigma))
    phase = _make_phase(model, a.z[:n], float(a.z[-1]), phase_index)
    assert phase is not None  # a converged cycle moves: f(x_a) != 0

    def test(t: np.ndarray, nontrivial: np.ndarray, ref: complex) -> tuple[float, complex]:
        if kind == "fold":
            return float(t[-1]), _nearest(nontrivial, 1.0)
        m = _nearest(nontrivial, ref)
        return abs(m) - 1.0, m

    f_lo, m_lo = test(a.tangent, a.cycle.nontrivial_multipliers, m_ref)
    f_hi, m_hi = test(b.tangent, b.cycle.nontrivial_multipliers, m_ref)
    dv = float(b.z[-1]) - float(a.z[-1])
    slope = abs((f_hi - f_lo) / dv) if dv != 0.0 else math.inf  # d|mu|/dV across the bracket
    accuracy = _multiplier_accuracy(model, a.ev, m_lo) if kind != "fold" else 0.0
    f_tol = LOCATE_FOLD_TOL if kind == "fold" else max(accuracy, LOCATE_MULTIPLIER_FLOOR)
    z, m, x = (b.z, m_hi, span) if abs(f_hi) < abs(f_lo) else (a.z, m_lo, 0.0)
    evaluations, converged, note = 0, False, ""
    speeds = [float(a.z[-1]), float(b.z[-1])]
    lo, hi = 0.0, span
    side = 0
    for _ in range(LOCATE_MAX_EVAL if locate else 0):
        trial = (lo * f_hi - hi * f_lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
        if not lo < trial < hi:
            trial = 0.5 * (lo + hi)
        run = _correct(model, a.z, a.tangent, sigma, trial, a.z + (trial / span) * (b.z - a.z), phase, **kw)
        evaluations += 1
        if not run.converged:
            note = f"a corrector failed inside the bracket ({run.message})"
            break
        assert run.ev.monodromy is not None
        f0 = np.asarray(model.vector_field(run.z[:n], run.z[-1]), dtype=float)
        f, m = test(_tangent(model, run.ev, phase, sigma, a.tangent), _floquet(run.ev.monodromy, f0)[1], m)
        z, x = run.z, trial
        speeds.append(float(run.z[-1]))
        if hi - lo <= LOCATE_REL_TOL * span or abs(f) <= f_tol:
            converged = True
            break
        # Illinois: when the same end is kept twice running, halve its value so the next secant moves it
        if (f > 0.0) == (f_lo > 0.0):
            lo, f_lo = trial, f
            f_hi *= 0.5 if side == -1 else 1.0
            side = -1
        else:
            hi, f_hi = trial, f
            f_lo *= 0.5 if side == 1 else 1.0
            side = 1
    else:
        if locate:
            note = f"the bracket did not shrink to {LOCATE_REL_TOL:g} of the step in {LOCATE_MAX_EVAL} evaluations"
    if evaluations:
        speed = float(z[-1])
        error = abs(speeds[-1] - speeds[-2])
        if kind != "fold":
            error = max(error, accuracy / slope if slope > 0.0 else math.inf)
    else:
        # unrefined: a fold at the bracket's end of extreme speed (a maximum of V when V grew before the turn)
        ends = (float(a.z[-1]), float(b.z[-1]))
        if kind == "fold":
            speed = max(ends) if a.tangent[-1] > 0.0 else min(ends)
        else:
            speed = 0.5 * (ends[0] + ends[1])
        error = 0.5 * abs(ends[1] - ends[0])
    changed = a.cycle.stable != b.cycle.stable
    if kind == "fold" and not changed:
        note = "; ".join(filter(None, [note, "stability did not change across the fold (a multiplier crossing +1 "
                                             "was missed or is mis-computed)"]))
    return CycleBifurcation(
        kind=kind, speed=speed, speed_error=float(error), arclength=a.arclength + x, index_before=i,
        index_after=i + 1, period_s=float(z[n]), state=np.array(z[:n]), multiplier_re=m.real, multiplier_im=m.imag,
        stable_before=a.cycle.stable, stable_after=b.cycle.stable, stability_changed=changed,
        evaluations=evaluations, converged=converged, status=Status.SUCCESS, message=note,
    )


def nonlinear_critical_speed(branch: CycleBranch) -> float:
    """The nonlinear critical speed ``V_NL`` [m/s]: the lowest speed at which the branch's cycles exist.

    ``min(fold speeds, V_L)``: for a subcritical Hopf point the lowest fold of the branch continued from it (the
    large hunting cycle's turn); for a supercritical one (no fold below ``V_L``) the Hopf speed itself. ``V_L`` is
    ``branch.hopf_speed`` (continue_cycles' ``hopf``); without it, the lowest fold, or NaN when there is none. The
    branch must have been continued past its turn (away from the Hopf point, far enough): a fold it did not reach
    is not in it.
    """
    speeds = [b.speed for b in branch.folds if math.isfinite(b.speed)]
    if math.isfinite(branch.hopf_speed):
        speeds.append(branch.hopf_speed)
    return min(speeds) if speeds else math.nan


# ---------------------------------------------------------------------------
# 4. Time integration: ramp, attractors, Lyapunov exponent
# ---------------------------------------------------------------------------


def ramp_critical_speed(
    model: AutonomousModel,
    y0: np.ndarray,
    speed0: float,
    deceleration: float,
    coordinate_index: int,
    clearance: float,
    *,
    speed_end: float,
    sample_dt_s: float | None = None,
    death_fraction: float = DEFAULT_DEATH_FRACTION,
) -> RampResult:
    """The critical speed by the ramp method: start on hunting, decelerate, read the speed where hunting dies.

    ``model.simulate_ramp`` integrates from ``y0`` (a state on the cycle at ``speed0``) with
    ``V(t) = speed0 - deceleration t`` down to ``speed_end``, sampled every ``sample_dt_s`` (default
    ``duration / DEFAULT_RAMP_SAMPLES``). Every local extremum ``e_k`` (maxima and minima) of the coordinate's
    deviation from the equilibrium, ``y_c(t) - y_c,eq(V(t))``, is parabola-refined. The estimator: the speed
    ``V(t_k*)`` at the first extremum of the *final* run of extrema with ``|e_k| < clearance``, i.e. the first one
    below the clearance after which none comes back above it. For a wheelset the clearance is the flange clearance
    (the hunting cycle runs in flange contact; Polach, "On non-linear methods of bifurcation analysis in railway
    vehicle dynamics", *Vehicle System Dynamics* 44 suppl., 2006); for other models
    an amplitude between the large cycle's and zero. Because the motion lags the quasi-static branch (a slow passage
    through the fold takes a time that grows as the rate falls, so the speed lag falls like
    ``deceleration^(2/3)``), the estimate lies below the fold and approaches it as the rate decreases.

    Parameters
    ----------
    y0 : ndarray, shape (2 n_dof,)
        Start (on the cycle at ``speed0``).
    speed0 : float
        [m/s].
    deceleration : float
        > 0 [m/s^2].
    coordinate_index : int
        The state component watched.
    clearance : float
        > 0 (SI of that component).
    speed_end : float
        < speed0 [m/s]: the ramp ends there (the model raises ``ValueError`` if it is below its range).
    sample_dt_s : float, optional
        [s].
    death_fraction : float
        ``died`` when the last extremum is below ``death_fraction * clearance``.

    Returns
    -------
    RampResult
        SOLVER_FAILURE (critical speed NaN) when the extrema never fall below the clearance, start below it, or
        the simulation failed before a crossing.
    """
    y = _state(model, y0, "y0")
    v0 = float(speed0)
    rate = _positive(deceleration, "deceleration", "m/s^2")
    c = _index(model, coordinate_index, "coordinate_index")
    limit = _positive(clearance, "clearance", "SI")
    v_end = float(speed_end)
    if not (math.isfinite(v_end) and v_end < v0):
        raise ValueError(f"speed_end: expected a finite speed below speed0 = {v0!r}, got {speed_end!r}")
    frac = _positive(death_fraction, "death_fraction", "-")
    duration = (v0 - v_end) / rate
    dt = duration / DEFAULT_RAMP_SAMPLES if sample_dt_s is None else _positive(sample_dt_s, "sample_dt_s", "s")
    t_eval = dt * np.arange(int(math.floor(duration / dt + 1e-9)) + 1)
    traj = model.simulate_ramp(y, t_eval, v0, rate)
    t = np.asarray(traj.t, dtype=float)
    # The equilibrium moves smoothly with speed (a wheelset's centred running does not move at all), so it is
    # evaluated at RAMP_EQUILIBRIUM_SPEEDS speeds of the ramp and interpolated, not solved at every sample.
    v_grid = np.linspace(v_end, v0, RAMP_EQUILIBRIUM_SPEEDS)
    eq_grid = np.array([float(np.asarray(model.equilibrium(v), dtype=float)[c]) for v in v_grid])
    dev = np.asarray(traj.y, dtype=float)[:, c] - np.interp(v0 - rate * t, v_grid, eq_grid)
    times, values = _extrema(t, dev, "both")
    ext_speeds = v0 - rate * times
    below = np.abs(values) < limit
    notes = [] if traj.status.ok else [f"the ramp stopped at {t[-1] if t.size else 0.0:.6g} s: "
                                       f"{_flow_message(traj.status, traj.message)}"]
    idx, crit_v, crit_t = -1, math.nan, math.nan
    status = Status.SUCCESS
    if values.size == 0:
        status = Status.SOLVER_FAILURE
        notes.append(f"no extremum of {model.state_names[c]} in the record")
    elif below[-1] and np.all(below):
        status = Status.SOLVER_FAILURE
        notes.append(f"every extremum is below the clearance {limit:g}: the start is not on a cycle above it")
    elif not below[-1]:
        status = Status.SOLVER_FAILURE
        notes.append(f"the oscillation never fell below the clearance {limit:g} before {v_end:.6g} m/s")
    else:
        idx = int(np.flatnonzero(~below)[-1] + 1)
        crit_v, crit_t = float(ext_speeds[idx]), float(times[idx])
    if not traj.status.ok and status.ok:
        status = traj.status
    final = float(abs(values[-1])) if values.size else math.nan
    return RampResult(
        speed0=v0, speed_end=v_end, deceleration=rate, coordinate_index=c, coordinate=model.state_names[c],
        clearance=limit, critical_speed=crit_v, critical_time_s=crit_t, index_critical=idx, extremum_times_s=times,
        extremum_speeds=ext_speeds, extremum_values=values, final_amplitude=final,
        died=bool(values.size and final < frac * limit), death_fraction=frac, sample_dt_s=dt, status=status,
        message="; ".join(notes),
    )


def attractor_from(
    model: AutonomousModel,
    speed_m_s: float,
    y0: np.ndarray,
    *,
    transient_s: float,
    record_s: float,
    coordinate_index: int,
    sample_dt_s: float | None = None,
    equilibrium_tol: float = DEFAULT_EQUILIBRIUM_TOL,
    repeat_tol: float = DEFAULT_REPEAT_TOL,
) -> AttractorResult:
    """Which attractor the start ``y0`` reaches at one speed, by simulation (the brute-force view of bistability).

    Flow ``transient_s``, sample ``record_s`` every ``sample_dt_s`` (default ``record_s / DEFAULT_RECORD_SAMPLES``),
    then classify (thresholds stored in the result):

    * ``"equilibrium"``: ``max |y(t) - y_eq(V)| <= equilibrium_tol`` over the record (SI, every component);
    * ``"periodic"``: at least :data:`MIN_MAXIMA` local maxima of the coordinate and ``max - min`` of those maxima
      ``<= repeat_tol`` times its peak-to-peak (successive maxima repeat: a period-1 cycle);
    * ``"irregular"``: neither (period-n, quasi-periodic, chaotic, or a transient still decaying: lengthen it).

    Returns
    -------
    AttractorResult
    """
    speed = float(speed_m_s)
    y = _state(model, y0, "y0")
    transient = float(transient_s)
    if not (math.isfinite(transient) and transient >= 0.0):
        raise ValueError(f"transient_s: expected a finite time >= 0 [s], got {transient_s!r}")
    record = _positive(record_s, "record_s", "s")
    dt = record / DEFAULT_RECORD_SAMPLES if sample_dt_s is None else _positive(sample_dt_s, "sample_dt_s", "s")
    c = _index(model, coordinate_index, "coordinate_index")
    eq_tol = _positive(equilibrium_tol, "equilibrium_tol", "SI")
    rep_tol = _positive(repeat_tol, "repeat_tol", "-")
    n = y.size

    def result(kind: str, status: Status, message: str, ptp: np.ndarray, dev: float, tm: np.ndarray,
               mx: np.ndarray, period: float, end: np.ndarray) -> AttractorResult:
        return AttractorResult(
            speed=speed, kind=kind, coordinate_index=c, peak_to_peak=ptp, max_deviation=dev, maxima_times_s=tm,
            maxima=mx, period_s=period, end_state=end, transient_s=transient, record_s=record, sample_dt_s=dt,
            equilibrium_tol=eq_tol, repeat_tol=rep_tol, status=status, message=message,
        )

    nan_state = np.full(n, math.nan)
    res = model.flow(y[None, :], 0.0, transient, speed)
    if not res.status.ok:
        return result("irregular", res.status, f"transient: {_flow_message(res.status, res.message)}", nan_state,
                      math.nan, np.zeros(0), np.zeros(0), math.nan, nan_state)
    t_eval = transient + dt * np.arange(int(math.floor(record / dt + 1e-9)) + 1)
    traj = model.simulate(np.asarray(res.y, dtype=float)[0], t_eval, speed, transient)
    ys = np.asarray(traj.y, dtype=float)
    if not traj.status.ok or ys.shape[0] < 3:
        end = ys[-1] if ys.shape[0] else nan_state
        return result("irregular", traj.status if not traj.status.ok else Status.SOLVER_FAILURE,
                      f"record: {_flow_message(traj.status, traj.message)}", nan_state, math.nan, np.zeros(0),
                      np.zeros(0), math.nan, end)
    ptp = ys.max(axis=0) - ys.min(axis=0)
    dev = float(np.max(np.abs(ys - np.asarray(model.equilibrium(speed), dtype=float)[None, :])))
    times, maxima = _extrema(t_eval, ys[:, c], "max")
    period = math.nan
    if dev <= eq_tol:
        kind = "equilibrium"
    elif times.size >= MIN_MAXIMA and float(np.ptp(maxima)) <= rep_tol * float(ptp[c]):
        kind = "periodic"
        period = float(np.mean(np.diff(times)))
    else:
        kind = "irregular"
    return result(kind, Status.SUCCESS, "", ptp, dev, times, maxima, period, ys[-1].copy())


def largest_lyapunov(
    model: AutonomousModel,
    speed_m_s: float,
    y0: np.ndarray,
    *,
    transient_s: float,
    duration_s: float,
    renorm_s: float,
    d0: float = DEFAULT_D0,
    n_blocks: int = DEFAULT_N_BLOCKS,
) -> AutonomousLyapunov:
    """Largest Lyapunov exponent by Benettin's two-trajectory method (comparison.dynamics.lyapunov's scheme).

    A reference ``x`` and a neighbour ``x + d0 u`` (``u`` a fixed generic direction) are flowed together, one
    ``model.flow`` call of two rows per interval ``tau = renorm_s``; after each, the separation ``d_k`` is measured
    and the neighbour put back at ``d0`` along it: ``lambda_1 = (1 / (K tau)) sum_k ln(d_k / d0)``, ``K =
    floor(duration_s / renorm_s)``. Autonomous: no forcing period, so the interval is in seconds. On a periodic
    attractor ``lambda_1 = 0`` (the direction along the flow neither grows nor decays), approached like
    ``O(1) / duration``; at a stable focus it is ``max Re lambda`` of ``J``.

    Returns
    -------
    AutonomousLyapunov
    """
    speed = float(speed_m_s)
    y = _state(model, y0, "y0")
    transient = float(transient_s)
    if not (math.isfinite(transient) and transient >= 0.0):
        raise ValueError(f"transient_s: expected a finite time >= 0 [s], got {transient_s!r}")
    tau = _positive(renorm_s, "renorm_s", "s")
    K = max(1, int(math.floor(_positive(duration_s, "duration_s", "s") / tau + 1e-9)))
    sep0 = _positive(d0, "d0", "SI")
    status, message = Status.SUCCESS, ""
    x = y
    if transient > 0.0:
        res = model.flow(y[None, :], 0.0, transient, speed)
        x, status, message = np.asarray(res.y, dtype=float)[0], res.status, res.message
    u = _generic_directions(x.size, 1)[:, 0]
    logs = np.zeros(K)
    done = 0
    t = transient
    for k in range(K):
        if not status.ok:
            break
        res = model.flow(np.vstack([x, x + sep0 * u]), t, tau, speed)
        status, message = res.status, res.message
        if not status.ok:
            break
        ys = np.asarray(res.y, dtype=float)
        sep = ys[1] - ys[0]
        d = float(np.linalg.norm(sep))
        if not (d > 0.0 and math.isfinite(d)):
            status, message = Status.SOLVER_FAILURE, f"separation became {d!r} at interval {k}"
            break
        logs[k] = math.log(d / sep0)
        u, x, t = sep / d, ys[0], t + tau
        done = k + 1
    logs = logs[:done]
    if done:
        mle, se = _block_stats(logs, tau, n_blocks)
        running_t = tau * np.arange(1, done + 1)
        running = np.cumsum(logs) / running_t
    else:
        mle, se, running_t, running = math.nan, math.nan, np.zeros(0), np.zeros(0)
    return AutonomousLyapunov(
        speed=speed, method="benettin", mle_per_s=mle, uncertainty_per_s=se, transient_s=transient,
        duration_s=done * tau, renorm_s=tau, d0=sep0, n_blocks=int(n_blocks), status=status,
        running_time_s=running_t, running_per_s=running, message=message,
    )

