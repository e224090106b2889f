"""Periodic orbits by shooting, Floquet multipliers, continuation along speed, bifurcations.

The forcing is ``T``-periodic, ``T = model.track.period(V)`` (``d / V`` for the
cosine track), once every wheel is on the irregular section
(``t >= t_on = model.track.periodic_from_s(V)``). A track without a period
(a random profile) has no Poincaré map: the periodic analyses raise
:class:`wagon.track.AperiodicForcingError` (a ``ValueError``) naming it.
From then on the stroboscopic (Poincaré) map

    P(x) = Phi(t0 + T; t0, x),   t0 = n0 T,   n0 = ceil(t_on / T),

does not depend on which section ``n >= n0`` it starts from. A period-n orbit
is a fixed point of ``P^n``; it is found by Newton's method on
``F(x) = P^n(x) - x``:

    (M - I) dx = -(P^n(x) - x),   x <- x + dx,   M = dP^n/dx (the monodromy matrix).

``M`` comes from the exact tangent-linear flow when the model is a
:class:`wagon.model.TangentModel`, else from finite differences of perturbed
copies flowed together in ONE ``model.flow`` call (central differences,
column ``j``: ``(P(x + h_j e_j) - P(x - h_j e_j)) / (2 h_j)``, or forward
differences), with ``h_j = rel_step * max(|x_j|, min_scale)``.

The Floquet multipliers are the eigenvalues ``mu`` of ``M``; the orbit is
stable when every ``|mu| < 1``, and its largest Lyapunov exponent is
``ln|mu_max| / (n T)`` (e.g. Seydel, *Practical Bifurcation and Stability
Analysis*, 3rd ed., Springer 2010, Ch. 7; Parker & Chua, *Practical Numerical
Algorithms for Chaotic Systems*, Springer 1989, Ch. 3-5).

Newton on the period map converges quadratically however lightly damped the
orbit is (the wagon's car-body modes decay over thousands of seconds), which
is why shooting is the way to the periodic response here rather than waiting
for the transient to die.

Bifurcations along a branch: between consecutive speeds the number of
multipliers outside the unit circle changes; the crossing is located by
bisection in speed and classified by the multiplier that crossed: real
through -1 (period doubling), real through +1 (fold/pitchfork), complex pair
(Neimark-Sacker).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from comparison.dynamics.results import BifurcationPoint, OrbitContinuation, OrbitResult
from wagon.model import Model, Status, TangentModel, check_speed, m_s_to_kmh
from wagon.track import require_period

#: Default Newton tolerance on ``||P^n(x) - x||_inf`` in the state's SI units
#: (m, rad, m/s, rad/s): 1e-10 m is far below any displacement of interest
#: (the paper reads 0.01 mm) and well above the round-off of a period's
#: integration of states of order 1 m.
DEFAULT_TOL = 1.0e-10

#: Newton iterations before shooting gives up (the damped Newton's cap; OrbitSettings takes it from here).
DEFAULT_MAX_ITER = 20

#: Forcing periods of the transient from static equilibrium that seeds a shooting without a seed.
DEFAULT_SEED_TRANSIENT_PERIODS = 20

#: Relative finite-difference steps. Central differences balance truncation O(h^2) against round-off
#: O(eps / h): on a smooth flow the optimum is h ~ eps^(1/3) ~ 6e-6 (Nocedal & Wright, Numerical Optimization,
#: 2nd ed., Sec. 8.1); forward differences: h ~ eps^(1/2) ~ 1.5e-8. Where the wheel leaves the rail the Hertz
#: force's curvature is unbounded and the truncation constant is huge. Measured (the study's fd_steps
#: role, reference/exact quarter, error max|mu_FD - mu_tangent| against the exact tangent): contact-keeping
#: orbits (paper 100/200, empty-wagon 60/100/160, 30 mm at 100/260 km/h) are best at 3e-6..1e-5 (<= 5e-7) and
#: have <= 7e-8 at 1e-6; the lift-off orbit (30 mm, 60 km/h) has 7.4e-3 at 1e-6, 6.2e-5 at 1e-7, 8.6e-6 at 3e-8
#: and 9.8e-5 at 1e-8 (round-off). The central step is 1e-6, the step of the engine comparison: there both engines
#: difference the same equations, so the truncation error cancels between them and what is left is their round-off,
#: which a smaller step raises (measured, 30 mm at 60 km/h: Exudyn vs reference FD multipliers 1.6e-5 apart at 3e-8,
#: within 1e-5 at 1e-6). A multiplier's absolute accuracy across lift-off wants 3e-8 (fd_rel_step of shoot_orbit);
#: the report's FD step table states it per speed.
FD_REL_STEP = {"fd-central": 1.0e-6, "fd-forward": 1.0e-8}

#: Floor of the finite-difference scale ``max(|x_j|, min_scale)`` in SI units
#: (0.1 m, 0.1 m/s, 0.1 rad). The flow's round-off is absolute, set by the largest
#: state (the car body's ~0.8 m static deflection: ~1e-14 after a period), not by
#: each coordinate, so a near-zero velocity must not get a step far below ~1e-7.
#: Measured against the exact tangent (reference/exact, paper quarter at 100 and
#: 200 km/h, half at 100, empty-wagon-large-irregularity at 100; central, rel 1e-6):
#: floor 1e-3 (h = 1e-9) gave max|dM| ~1e-5 and multiplier errors ~3e-6; floor 0.1
#: (h >= 1e-7) gives max|dM| 1.5e-7..1e-6 and multiplier errors 1e-8..7e-8; floor 1
#: (h >= 1e-6) lets truncation grow again (max|dM| up to 1e-4).
FD_MIN_SCALE = 1.0e-1

#: A multiplier with ``|Im mu| <= COMPLEX_TOL * |mu|`` is taken as real when classifying a crossing.
COMPLEX_TOL = 1.0e-6

MONODROMY_METHODS = ("auto", "tangent", "fd-central", "fd-forward")

#: Relative round-off floor of a period's flow: the residual ``||P(x) - x||_inf`` of a
#: converged orbit is ~1e-14 for the reference engine (states ~0.8 m, ~4000 RK4 steps,
#: measured) and Exudyn's; 1e-12 of the state's size leaves two decades of margin, and only
#: matters when ``tol`` is asked below it (then Newton would stagnate at the floor).
ROUNDING_FLOOR = 1.0e-12

#: Sufficient-decrease constant of the Armijo test (Nocedal & Wright, Sec. 3.1: "c1 = 1e-4").
ARMIJO_C = 1.0e-4

#: Step halvings per Newton iteration before the line search gives up: 2^-30 ~ 1e-9 of the
#: Newton step, far below any step that still changes the residual.
MAX_BACKTRACKS = 20

#: The monodromy methods whose Jacobian Newton computes only where it is needed (``_newton``): each costs
#: ``n + 1`` or ``2 n + 1`` flows of the period, against one flow for a trial point.
LAZY_METHODS = ("fd-central", "fd-forward")

#: The Jacobian of a Newton step with a lazy method: forward differences, ``n + 1`` flows. Its error
#: (~FD_REL_STEP["fd-forward"] relative, more across lift-off) only slows Newton where it is not far below the
#: iterate's distance to the orbit; the seeds of a 20-period transient are 1e-2 away (measured, ||F||_2 on the
#: paper preset's half and full wagons at 100 km/h).
STEP_METHOD = "fd-forward"

#: Orbit periods simulated before the second Newton run when the first fails: the seed
#: transient's default (tasks.OrbitSettings); 10 sufficed for the failure it was added for
#: (empty-wagon half model, 60 -> 75 km/h, |mu_max| = 0.90 at 75 km/h).
RELAX_PERIODS = 20

#: Newton iterations from the given guess before relaxing by simulation: from a nearby guess
#: Newton converges quadratically in 2-3 iterations (measured along 40-300 km/h on the paper
#: preset, continued every 5 km/h); more than 8 means the guess is outside Newton's basin.
FIRST_TRY_ITER = 8


def first_periodic_section(model: Model, speed_m_s: float) -> tuple[float, int]:
    """Forcing period and the first section index after which the forcing is periodic, from ``model.track``.

    Returns
    -------
    period_s : float
        ``T = model.track.period(V)`` [s] (``d / V`` for the cosine track).
    n0 : int
        ``ceil(t_on / T)``: ``n0 T`` is the first section time with every wheel on the irregularity.

    Raises
    ------
    wagon.track.AperiodicForcingError
        A ``ValueError`` naming the track, when its forcing has no period (shooting, Floquet
        multipliers and stroboscopic sampling do not apply).
    """
    speed = check_speed(speed_m_s)
    T = require_period(model.track, speed)
    t_on = model.track.periodic_from_s(speed)
    # 1e-9 guards a t_on that is an exact multiple of T up to round-off.
    return T, max(0, int(math.ceil(t_on / T - 1e-9)))


def start_state(
    model: Model, speed_m_s: float, y0: np.ndarray | None, t0: float | None
) -> tuple[np.ndarray, float]:
    """The convention shared by every analysis for where a run starts.

    * ``y0 is None``: the static equilibrium at ``t = 0`` (the leading wheelset
      enters the irregularity), unless ``t0`` is given.
    * ``y0`` given, ``t0 is None``: ``y0`` is a *section state* (e.g. the
      ``end_state`` of a neighbouring speed in a sweep); it is placed at the
      first periodic section ``n0 T`` of this speed. The irregularity phase of
      every wheel at ``n T`` is the same at every speed, so a section state of
      one speed is a section state of any speed.
    * both given: ``y0`` holds at time ``t0`` [s].

    Returns
    -------
    y0 : ndarray, shape (2 n_dof,)
    t0 : float
    """
    if y0 is None:
        y = model.static_equilibrium().state()
        return y, 0.0 if t0 is None else float(t0)
    y = np.array(y0, dtype=float).reshape(-1)
    if y.size != 2 * model.n_dof:
        raise ValueError(f"y0: expected {2 * model.n_dof} state components, got {y.size}")
    if t0 is None:
        T, n0 = first_periodic_section(model, speed_m_s)
        return y, n0 * T
    return y, float(t0)


def period_map_jacobian(
    model: Model,
    x: np.ndarray,
    t0: float,
    duration: float,
    speed_m_s: float,
    method: str = "auto",
    fd_rel_step: float | None = None,
) -> tuple[np.ndarray, np.ndarray, Status, str, str, float]:
    """The flow image ``Phi(t0 + duration; t0, x)`` and its Jacobian ``dPhi/dx``.

    Parameters
    ----------
    x : ndarray, shape (2 n_dof,)
    method : {"auto", "tangent", "fd-central", "fd-forward"}
        ``"auto"``: tangent when ``isinstance(model, TangentModel)``, else central differences.
    fd_rel_step : float, optional
        Relative step (default :data:`FD_REL_STEP` of the method).

    Returns
    -------
    image : ndarray, shape (2 n_dof,)
    jacobian : ndarray, shape (2 n_dof, 2 n_dof)
    status : Status
    message : str
    method : str
        The method used.
    rel_step : float
        The relative step used (0 for the tangent method).
    """
    method = resolve_monodromy(model, method)
    x = np.asarray(x, dtype=float)
    n = x.size
    if method == "tangent":
        if not isinstance(model, TangentModel):
            raise TypeError(f"monodromy method 'tangent': engine {model.engine!r} has no flow_tangent")
        flow = model.flow_tangent(x, t0, duration, speed_m_s, np.eye(n))
        return np.asarray(flow.y, dtype=float), np.asarray(flow.Q, dtype=float), flow.status, flow.message, method, 0.0
    rel = FD_REL_STEP[method] if fd_rel_step is None else float(fd_rel_step)
    h = rel * np.maximum(np.abs(x), FD_MIN_SCALE)
    eye = np.diag(h)
    rows = [x[None, :], x + eye] + ([x - eye] if method == "fd-central" else [])
    res = model.flow(np.vstack(rows), t0, duration, speed_m_s)
    y = np.asarray(res.y, dtype=float)
    image = y[0]
    if method == "fd-central":
        jac = (y[1 : n + 1] - y[n + 1 :]).T / (2.0 * h)
    else:
        jac = (y[1 : n + 1] - image).T / h
    return image, jac, res.status, res.message, method, rel


def resolve_monodromy(model: Model, method: str) -> str:
    """The monodromy method ``method`` names for ``model``: ``"auto"`` is tangent on a
    :class:`wagon.model.TangentModel`, else central differences; ``ValueError`` for an unknown name."""
    if method not in MONODROMY_METHODS:
        raise ValueError(f"monodromy method: expected one of {MONODROMY_METHODS}, got {method!r}")
    if method == "auto":
        return "tangent" if isinstance(model, TangentModel) else "fd-central"
    return method


def _sorted_multipliers(monodromy: np.ndarray) -> np.ndarray:
    mu = np.linalg.eigvals(monodromy).astype(complex)
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def newton_threshold(tol: float, x: np.ndarray) -> float:
    """The residual Newton stops at: ``max(tol, ROUNDING_FLOOR * max(||x||_inf, 1))`` (SI units).

    ``tol`` is the requested absolute tolerance; the second term keeps the
    test above what the flow's round-off can resolve for a state of size
    ``||x||_inf`` (see :data:`ROUNDING_FLOOR`), so a tolerance asked below it
    still stops instead of stagnating.
    """
    scale = max(float(np.max(np.abs(x))) if x.size else 0.0, 1.0)
    return max(float(tol), ROUNDING_FLOOR * scale)


def _flow_message(status: Status, message: str) -> str:
    """A non-empty failure text (a model may report a failed status with an empty message)."""
    return message if message else f"flow over the period failed ({status.value})"


def shoot_orbit(
    model: Model,
    speed_m_s: float,
    x0: np.ndarray,
    *,
    period_n: int = 1,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    monodromy: str = "auto",
    fd_rel_step: float | None = None,
    max_backtracks: int = MAX_BACKTRACKS,
    relax_periods: int = RELAX_PERIODS,
) -> OrbitResult:
    """Find a period-``period_n`` orbit by damped Newton on ``F(x) = P^n(x) - x = 0``.

    Each iteration solves ``(M - I) dx = -F(x)`` and tries ``x + lam dx`` for
    ``lam = 1, 1/2, 1/4, ...`` (at most ``max_backtracks`` halvings) until the
    flow succeeds and the Armijo test ``||F(x + lam dx)||_2 <= (1 - ARMIJO_C lam) ||F(x)||_2``
    holds. The Newton direction is a descent direction of ``||F||_2^2``
    wherever ``P`` is differentiable, so a small enough ``lam`` always
    reduces the residual; the full step is taken (quadratic convergence)
    once the iterate is close. If Newton still fails (a local minimum of
    ``||F||`` of the non-smooth map), the state is relaxed by simulation and
    shot again (``relax_periods``). Without the line search a guess far from the
    orbit, e.g. the previous speed's orbit when contact is lost at the new
    speed, gets a Jacobian of the wrong piece of the non-smooth flow, a step
    of metres and a blow-up. The full step is evaluated with the Jacobian
    (the usual case costs one flow per iteration, as undamped Newton);
    shorter steps with a plain flow, and the Jacobian at the accepted point.

    Parameters
    ----------
    model : Model
    speed_m_s : float
        [m/s].
    x0 : ndarray, shape (2 n_dof,)
        Initial guess: a section state (at the first periodic section ``n0 T``).
    period_n : int
        Number of forcing periods of the orbit.
    tol : float
        Convergence when ``||P^n(x) - x||_inf <= max(tol, ROUNDING_FLOOR max(||x||_inf, 1))``
        (SI units of the state; :func:`newton_threshold`).
    max_iter : int
        Newton iterations (accepted steps).
    monodromy : {"auto", "tangent", "fd-central", "fd-forward"}
        See :func:`period_map_jacobian`.
    fd_rel_step : float, optional
    max_backtracks : int
        Step halvings per iteration before the line search gives up.
    relax_periods : int
        When Newton from ``x0`` fails, simulate ``relax_periods`` orbit periods
        from the best iterate (an attracting orbit pulls the state into
        Newton's basin, by ``|mu_max|`` per period) and run Newton once more;
        0 disables this.

    Returns
    -------
    OrbitResult
        ``multipliers``, ``monodromy``, ``stable`` and ``mle_per_s`` are those
        at the returned state (the last accepted iterate when not converged).
        ``message`` is non-empty whenever ``converged`` is false, and names
        the iteration and the reason.
    """
    speed = check_speed(speed_m_s)
    if period_n < 1:
        raise ValueError(f"period_n: expected an integer >= 1, got {period_n!r}")
    if relax_periods < 0:
        raise ValueError(f"relax_periods: expected an integer >= 0, got {relax_periods!r}")
    T, n0 = first_periodic_section(model, speed)
    t0 = n0 * T
    duration = period_n * T
    x_start = np.array(x0, dtype=float).reshape(-1)
    args = (model, t0, duration, speed, tol, max_iter, monodromy, fd_rel_step, max_backtracks)
    # From a far guess damped Newton creeps; give up early and relax instead (see FIRST_TRY_ITER).
    first_iter = min(max_iter, FIRST_TRY_ITER) if relax_periods > 0 else max_iter
    run = _newton(x_start, model, t0, duration, speed, tol, first_iter, monodromy, fd_rel_step, max_backtracks)
    iterations = run.iterations
    message = run.message
    if not run.converged and relax_periods > 0:
        # Relax towards an attracting orbit by simulation, from the best point Newton reached
        # (the start when it could not even flow that), then shoot again once.
        x_relax = run.x if run.status.ok else x_start
        relaxed, st, msg = _image(model, x_relax, t0, relax_periods * duration, speed)
        if st.ok:
            first = run.message
            run = _newton(relaxed, *args)
            iterations += run.iterations
            note = f"Newton from the guess failed ({first}); shot again after {relax_periods} periods of simulation"
            message = note if run.converged else f"{note}: {run.message}"
        else:
            message = f"{run.message}; relaxation by simulation failed: {_flow_message(st, msg)}"
    x, M, status, used, rel = run.x, run.jacobian, run.status, run.method, run.rel_step
    residual, converged = run.residual, run.converged
    n = x.size
    if status.ok and np.all(np.isfinite(M)):
        mu = _sorted_multipliers(M)
        mu_max = float(np.abs(mu[0]))
        mle = math.log(mu_max) / (period_n * T) if mu_max > 0.0 else -math.inf
    else:
        mu = np.full(n, np.nan, dtype=complex)
        mle = math.nan
    return OrbitResult(
        speed=speed,
        period_n=int(period_n),
        period_s=T,
        t0_s=t0,
        converged=converged,
        residual=residual,
        iterations=int(iterations),
        poincare_state=x,
        monodromy=M,
        multipliers=mu,
        stable=bool(converged and np.all(np.abs(mu) < 1.0)),
        mle_per_s=mle,
        monodromy_method=used,
        fd_rel_step=rel,
        tol=float(tol),
        status=status,
        message=message,
    )


@dataclass(frozen=True)
class _NewtonRun:
    """Outcome of one damped-Newton run (see :func:`shoot_orbit`)."""

    x: np.ndarray
    jacobian: np.ndarray
    status: Status
    method: str
    rel_step: float
    residual: float
    converged: bool
    iterations: int
    message: str


def _newton(
    x0: np.ndarray,
    model: Model,
    t0: float,
    duration: float,
    speed: float,
    tol: float,
    max_iter: int,
    monodromy: str,
    fd_rel_step: float | None,
    max_backtracks: int,
) -> _NewtonRun:
    """Damped Newton on ``P^n(x) - x`` from ``x0`` (the loop of :func:`shoot_orbit`).

    With the tangent method the Jacobian comes with each flow, and every accepted point has its own. A
    finite-difference monodromy costs ``2 n + 1`` (central) or ``n + 1`` (forward) flows of the period, so there
    the Jacobian is computed only where it is needed (:data:`LAZY_METHODS`): a trial point costs one flow; a
    step's Jacobian is forward differences (:data:`STEP_METHOD`: it only sets the step, and Newton from it
    converges as fast where its error is far below the distance to the orbit, Kelley, *Solving Nonlinear
    Equations with Newton's Method*, SIAM 2003, §5.4); the returned state's Jacobian is the requested method's,
    so its multipliers are that method's, of the orbit found.
    """
    x = np.array(x0, dtype=float)
    n = x.size
    method = resolve_monodromy(model, monodromy)
    lazy = method in LAZY_METHODS
    M: np.ndarray | None = None
    M_step: np.ndarray | None = None  # the last step's Jacobian (lazy methods)
    if lazy:
        image, status, flow_msg = _image(model, x, t0, duration, speed)
        used, rel = method, 0.0
    else:
        image, M, status, flow_msg, used, rel = period_map_jacobian(
            model, x, t0, duration, speed, method, fd_rel_step
        )
    if not status.ok:
        return _NewtonRun(x, np.full((n, n), np.nan), status, used, rel, math.inf, False, 0,
                          f"Newton iteration 0: {_flow_message(status, flow_msg)}")
    r = image - x
    residual = float(np.max(np.abs(r)))
    norm2 = float(np.linalg.norm(r))
    message = ""
    converged = False
    iterations = 0
    for iterations in range(max_iter + 1):  # noqa: B007  (the count is reported)
        if residual <= newton_threshold(tol, x):
            converged = True
            break
        if iterations == max_iter:
            message = f"no convergence in {max_iter} Newton iterations (residual {residual:.3g})"
            break
        if M is None:
            _, M, st, msg, _, _ = period_map_jacobian(model, x, t0, duration, speed, STEP_METHOD, None)
            if not st.ok:  # the returned state's Jacobian is computed below, as for every lazy run
                message = f"Newton iteration {iterations}: step Jacobian: {_flow_message(st, msg)}"
                break
        dx, why = _newton_direction(M, r)
        if dx is None:
            message = f"Newton iteration {iterations}: {why}"
            break
        step = _line_search(model, x, dx, norm2, t0, duration, speed, method, fd_rel_step, max_backtracks,
                            with_jacobian=not lazy)
        if step.failure:
            message = f"Newton iteration {iterations + 1}: {step.failure} (residual {residual:.3g})"
            break
        x, image = step.x, step.image
        M_step, M = M, step.jacobian
        if not lazy:
            used, rel = step.method, step.rel_step
        r = image - x
        residual = float(np.max(np.abs(r)))
        norm2 = float(np.linalg.norm(r))
    if lazy:
        if converged and M_step is not None:
            x, residual, polished = _polish(model, x, r, M_step, residual, t0, duration, speed)
            iterations += polished
        # the returned state's multipliers: its Jacobian by the requested method
        _, M, st, msg, used, rel = period_map_jacobian(model, x, t0, duration, speed, method, fd_rel_step)
        if not st.ok:
            M = np.full((n, n), np.nan)
            if converged:
                converged = False
                message = f"Jacobian at the converged state: {_flow_message(st, msg)}"
    assert M is not None
    return _NewtonRun(x, M, status, used, rel, residual, converged, iterations, message)


def _polish(
    model: Model, x: np.ndarray, r: np.ndarray, M: np.ndarray, residual: float, t0: float, duration: float,
    speed: float,
) -> tuple[np.ndarray, float, int]:
    """One more step from the converged ``x`` (residual ``r``) with the last step's Jacobian ``M``, kept if it lowers
    the residual: ``(x, residual, 1)``, else the input and 0.

    Steps with forward-difference Jacobians stop just inside the tolerance (the forward Jacobian's error sets
    their contraction, ~1e-3 a step), where Newton with the exact or central Jacobian lands far inside it by its
    quadratic convergence; a residual ``r`` leaves the state ``~(M - I)^-1 r`` off the orbit, which the wagon's
    multipliers near 1 (|1 - mu| ~ 1e-3) amplify to ~1e-8. One more such step takes it to the flow's round-off
    (measured on the paper preset's half wagon at 100 km/h: 1.4e-11 to 1.9e-14, as the central method's Newton).
    """
    dx, _ = _newton_direction(M, r)
    if dx is None:
        return x, residual, 0
    trial = x + dx
    image, st, _ = _image(model, trial, t0, duration, speed)
    if not st.ok:
        return x, residual, 0
    new = float(np.max(np.abs(image - trial)))
    return (trial, new, 1) if new < residual else (x, residual, 0)


def _newton_direction(M: np.ndarray, r: np.ndarray) -> tuple[np.ndarray | None, str]:
    """The Newton step ``dx`` of ``(M - I) dx = -r``, or ``None`` and why there is none."""
    try:
        dx = np.linalg.solve(M - np.eye(r.size), -r)
    except np.linalg.LinAlgError:
        return None, "singular M - I (a multiplier at +1): step undefined"
    if not np.all(np.isfinite(dx)):
        return None, "non-finite step (M - I numerically singular)"
    return dx, ""


def _image(model: Model, x: np.ndarray, t0: float, duration: float, speed: float) -> tuple[np.ndarray, Status, str]:
    """``Phi(t0 + duration; t0, x)`` by one flow, with its status and message."""
    res = model.flow(x[None, :], t0, duration, speed)
    return np.asarray(res.y, dtype=float)[0], res.status, res.message


@dataclass(frozen=True)
class _Step:
    """An accepted damped-Newton step (``failure`` empty) or why none was found.

    ``jacobian`` is the Jacobian at ``x``, or ``None`` when the line search computed none (``with_jacobian``).
    """

    x: np.ndarray
    image: np.ndarray
    jacobian: np.ndarray | None
    method: str
    rel_step: float
    failure: str = ""


def _line_search(
    model: Model,
    x: np.ndarray,
    dx: np.ndarray,
    norm2: float,
    t0: float,
    duration: float,
    speed: float,
    monodromy: str,
    fd_rel_step: float | None,
    max_backtracks: int,
    *,
    with_jacobian: bool,
) -> _Step:
    """Backtracking on ``||F||_2`` along the Newton direction (see :func:`shoot_orbit`).

    ``with_jacobian``: the accepted point's Jacobian is computed too (with the full step's flow when that is
    accepted at once); else every trial is one flow (:func:`_newton`).
    """
    lam = 1.0
    last = ""
    for k in range(max_backtracks + 1):
        trial = x + lam * dx
        jac: np.ndarray | None = None
        used, rel = "", 0.0
        if k == 0 and with_jacobian:
            image, jac, st, msg, used, rel = period_map_jacobian(
                model, trial, t0, duration, speed, monodromy, fd_rel_step
            )
        else:
            image, st, msg = _image(model, trial, t0, duration, speed)
        if st.ok:
            new_norm2 = float(np.linalg.norm(image - trial))
            if new_norm2 <= (1.0 - ARMIJO_C * lam) * norm2:
                if k > 0 and with_jacobian:
                    image, jac, st, msg, used, rel = period_map_jacobian(
                        model, trial, t0, duration, speed, monodromy, fd_rel_step
                    )
                    if not st.ok:
                        return _Step(x, x, None, "", 0.0, f"Jacobian at the accepted point: {_flow_message(st, msg)}")
                return _Step(trial, image, jac, used, rel)
            last = f"residual not reduced ({new_norm2:.3g} >= {norm2:.3g})"
        else:
            last = _flow_message(st, msg)
        lam *= 0.5
    return _Step(
        x, x, None, "", 0.0,
        f"line search failed: no step down to 2^-{max_backtracks} of the Newton step reduced the residual "
        f"(last try: {last})",
    )


def _failed_orbit(model: Model, speed: float, period_n: int, status: Status, message: str, tol: float) -> OrbitResult:
    T, n0 = first_periodic_section(model, speed)
    n = 2 * model.n_dof
    return OrbitResult(
        speed=speed, period_n=int(period_n), period_s=T, t0_s=n0 * T, converged=False, residual=math.inf,
        iterations=0, poincare_state=np.full(n, np.nan), monodromy=np.full((n, n), np.nan),
        multipliers=np.full(n, np.nan, dtype=complex), stable=False, mle_per_s=math.nan,
        monodromy_method="", fd_rel_step=0.0, tol=float(tol), status=status, message=message,
    )


def seed_from_static(model: Model, speed_m_s: float, transient_periods: int) -> tuple[np.ndarray, Status, str]:
    """Section state after ``transient_periods`` forcing periods from the static state at ``t = 0``.

    The run covers ``[0, (n0 + transient_periods) T]``; the returned state is a
    section state (placed at ``n0 T`` by :func:`shoot_orbit`, same phase).
    """
    T, n0 = first_periodic_section(model, speed_m_s)
    y0 = model.static_equilibrium().state()
    res = model.flow(y0[None, :], 0.0, (n0 + int(transient_periods)) * T, speed_m_s)
    return np.asarray(res.y, dtype=float)[0], res.status, res.message


@dataclass(frozen=True)
class OrbitSearch:
    """The outcome of :func:`find_orbit`: the orbit, the route that found it, and every route tried.

    Attributes
    ----------
    orbit : OrbitResult
        The converged orbit, or the last route's failed attempt.
    route : str
        Which route found it (``""`` when none did), e.g. ``"seed transient of 20 periods"``.
    tried : tuple of str
        One line per route tried, in order, with its outcome.
    """

    orbit: OrbitResult
    route: str
    tried: tuple[str, ...]


def find_orbit(
    model: Model,
    speed_m_s: float,
    *,
    period_n: int,
    tol: float,
    max_iter: int,
    monodromy: str,
    seed_transient_periods: int,
    long_transient_periods: int,
    anchor_step_m_s: float,
    max_anchors: int,
) -> OrbitSearch:
    """A period-n orbit at one speed with no seed given: three routes, cheapest first.

    1. Shoot from the state after ``seed_transient_periods`` forcing periods from
       static equilibrium (:func:`seed_from_static`), as continuation starts.
    2. Shoot from the state after ``long_transient_periods``: an attracting orbit
       pulls the state into Newton's basin by ``|mu_max|`` per period. On the
       contact-loss cases a short guess can sit on the wrong piece of the
       non-smooth flow (empty wagon, quarter, 170 km/h: residual 5e-4 after 20
       periods, converged after 100; measured).
    3. Natural continuation (:func:`continue_orbits`) from an anchor speed
       ``V -/+ k anchor_step_m_s``, ``k = 1 .. max_anchors`` (nearest first, lower
       side first), in steps of half the anchor step: an orbit that exists at
       ``V`` but whose basin no simulated guess reaches (an unstable orbit, or a
       very slowly attracting one) is followed from a speed where shooting
       converges.

    Parameters
    ----------
    model : Model
    speed_m_s : float
        [m/s].
    period_n, tol, max_iter, monodromy
        As :func:`shoot_orbit`.
    seed_transient_periods, long_transient_periods : int
        Budgets of routes 1 and 2 [forcing periods]; 0 skips route 2.
    anchor_step_m_s : float
        Spacing of the anchor speeds of route 3 [m/s].
    max_anchors : int
        Anchors per side; 0 skips route 3.

    Returns
    -------
    OrbitSearch
    """
    speed = check_speed(speed_m_s)
    tried: list[str] = []
    last: OrbitResult | None = None

    def shoot_from(transient: int) -> OrbitResult:
        guess, st, msg = seed_from_static(model, speed, transient)
        if not st.ok:
            return _failed_orbit(model, speed, period_n, st, f"seed transient: {msg}", tol)
        return shoot_orbit(model, speed, guess, period_n=period_n, tol=tol, max_iter=max_iter, monodromy=monodromy)

    def outcome(orbit: OrbitResult) -> str:
        return "converged" if orbit.converged else f"failed ({orbit.message or orbit.status.value})"

    budgets = [seed_transient_periods] + ([long_transient_periods] if long_transient_periods > 0 else [])
    for transient in budgets:
        route = f"seed transient of {transient} periods"
        last = shoot_from(transient)
        tried.append(f"{route}: {outcome(last)}")
        if last.converged:
            return OrbitSearch(last, route, tuple(tried))
    anchors = [speed + sign * k * anchor_step_m_s for k in range(1, max_anchors + 1) for sign in (-1.0, 1.0)]
    for anchor in anchors:
        if anchor <= 0.5 * anchor_step_m_s:
            continue  # no speed to start from below ~0: the forcing period grows without bound
        n_steps = int(round(abs(speed - anchor) / (0.5 * anchor_step_m_s)))
        path = np.linspace(anchor, speed, n_steps + 1)
        branch = continue_orbits(
            model, path, period_n=period_n, seed_transient_periods=seed_transient_periods, tol=tol,
            max_iter=max_iter, monodromy=monodromy, locate=False,
        )
        route = f"continuation from {anchor:.6g} m/s ({m_s_to_kmh(anchor):.6g} km/h) in {n_steps} steps"
        if not branch.orbits[0].converged:
            tried.append(f"{route}: no orbit at the anchor")
            continue
        last = branch.orbits[-1]
        tried.append(f"{route}: {outcome(last)}")
        if last.converged:
            return OrbitSearch(last, route, tuple(tried))
    assert last is not None  # route 1 always runs
    return OrbitSearch(last, "", tuple(tried))


def n_outside(multipliers: np.ndarray) -> int:
    """Number of multipliers with ``|mu| > 1``."""
    return int(np.sum(np.abs(multipliers) > 1.0))


def _classify_crossing(outside_side: OrbitResult) -> tuple[str, complex]:
    """Kind of crossing from the multipliers just outside the circle (smallest ``|mu| > 1``)."""
    mu = outside_side.multipliers
    out = mu[np.abs(mu) > 1.0]
    if out.size == 0:
        return "unknown", complex(math.nan, math.nan)
    m = complex(out[np.argmin(np.abs(out))])
    if abs(m.imag) > COMPLEX_TOL * abs(m):
        return "neimark_sacker", m
    return ("period_doubling" if m.real < 0.0 else "fold"), m


def locate_bifurcation(
    model: Model,
    low: OrbitResult,
    high: OrbitResult,
    *,
    speed_tol: float,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    monodromy: str = "auto",
    fd_rel_step: float | None = None,
) -> BifurcationPoint:
    """Bisect in speed between two converged orbits whose count of ``|mu| > 1`` differs.

    Each midpoint is shot from the state of the bracket end it is bisected
    from (``low``'s side is kept as the seed side). A midpoint where Newton
    fails is treated as being on ``high``'s side (the branch may end at a
    fold); this is said in ``message``.

    Returns
    -------
    BifurcationPoint
        ``speed`` = midpoint of the final bracket, of width <= ``speed_tol``.
    """
    a, b = low, high
    na, nb = n_outside(a.multipliers), n_outside(b.multipliers)
    notes = []
    status = Status.SUCCESS
    all_converged = True
    while abs(b.speed - a.speed) > speed_tol:
        mid = 0.5 * (a.speed + b.speed)
        orbit = shoot_orbit(
            model, mid, a.poincare_state, period_n=a.period_n, tol=tol, max_iter=max_iter,
            monodromy=monodromy, fd_rel_step=fd_rel_step,
        )
        if not orbit.converged:
            all_converged = False
            notes.append(f"shooting failed at {mid:.6g} m/s ({orbit.message})")
            if not orbit.status.ok:
                status = orbit.status
            b = orbit
            continue
        if n_outside(orbit.multipliers) == na:
            a = orbit
        else:
            b = orbit
    nb = n_outside(b.multipliers) if b.converged else nb
    outside_side = b if nb > na else a
    kind, m = _classify_crossing(outside_side)
    return BifurcationPoint(
        kind=kind,
        speed=0.5 * (a.speed + b.speed),
        speed_low=min(a.speed, b.speed),
        speed_high=max(a.speed, b.speed),
        speed_tol=float(speed_tol),
        multiplier_re=m.real,
        multiplier_im=m.imag,
        n_outside_low=na if a.speed <= b.speed else nb,
        n_outside_high=nb if a.speed <= b.speed else na,
        period_n=a.period_n,
        converged=all_converged,
        status=status,
        message="; ".join(notes),
    )


#: Message prefix of a continuation step whose seeding transient failed (no orbit was shot).
SEED_TRANSIENT_FAILED = "seed transient"


def continuation_step(
    model: Model,
    speed_m_s: float,
    seed: np.ndarray | None,
    *,
    period_n: int,
    seed_transient_periods: int,
    tol: float,
    max_iter: int,
    monodromy: str,
    fd_rel_step: float | None = None,
) -> OrbitResult:
    """One step of natural continuation along speed: the one path every continuation takes.

    Shoot from ``seed`` (the previous speed's section state), or, without one, from the static state after
    ``seed_transient_periods`` forcing periods (:func:`seed_from_static`); a failed seeding transient gives a
    failed orbit whose message starts with :data:`SEED_TRANSIENT_FAILED`. Used by :func:`continue_orbits`
    (in memory) and by the pipeline's seeded orbit tasks (one task per speed, the seed read from the store).
    """
    if seed is None:
        seed, status, message = seed_from_static(model, speed_m_s, seed_transient_periods)
        if not status.ok:
            return _failed_orbit(model, speed_m_s, period_n, status, f"{SEED_TRANSIENT_FAILED}: {message}", tol)
    return shoot_orbit(model, speed_m_s, seed, period_n=period_n, tol=tol, max_iter=max_iter, monodromy=monodromy,
                       fd_rel_step=fd_rel_step)


def continue_orbits(
    model: Model,
    speeds_m_s: np.ndarray,
    *,
    period_n: int = 1,
    seed_state: np.ndarray | None = None,
    seed_transient_periods: int = DEFAULT_SEED_TRANSIENT_PERIODS,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    monodromy: str = "auto",
    fd_rel_step: float | None = None,
    locate: bool = True,
    speed_tol: float = 1.0e-3,
) -> OrbitContinuation:
    """Natural continuation of a period-n orbit along speed, with bifurcation detection.

    Each speed is seeded by the previous converged orbit's section state (the
    section phase is the same at every speed, see :func:`start_state`). The
    first speed is seeded by ``seed_state`` or, by default, by the static state
    after ``seed_transient_periods`` forcing periods (:func:`seed_from_static`).
    Between consecutive converged speeds whose number of multipliers outside the
    unit circle differs, the crossing is located by :func:`locate_bifurcation`
    to ``speed_tol`` [m/s] when ``locate`` (else the bracket is the two speeds).

    Parameters
    ----------
    speeds_m_s : array_like, shape (n_speeds,)
        In the order to continue (ascending or descending) [m/s].

    Returns
    -------
    OrbitContinuation
    """
    speeds = np.asarray(speeds_m_s, dtype=float).reshape(-1)
    for v in speeds:
        check_speed(v)
    orbits: list[OrbitResult] = []
    bifurcations: list[BifurcationPoint] = []
    notes: list[str] = []
    seed = None if seed_state is None else np.array(seed_state, dtype=float)
    previous: OrbitResult | None = None
    for v in speeds:
        orbit = continuation_step(model, v, seed, period_n=period_n, seed_transient_periods=seed_transient_periods,
                                  tol=tol, max_iter=max_iter, monodromy=monodromy, fd_rel_step=fd_rel_step)
        orbits.append(orbit)
        if not orbit.converged:
            notes.append(f"no orbit at {v:.6g} m/s: {orbit.message}")
            seed = None if orbit.message.startswith(SEED_TRANSIENT_FAILED) else seed
            continue
        if previous is not None and n_outside(previous.multipliers) != n_outside(orbit.multipliers):
            if locate:
                bifurcations.append(
                    locate_bifurcation(
                        model, previous, orbit, speed_tol=speed_tol, tol=tol, max_iter=max_iter,
                        monodromy=monodromy, fd_rel_step=fd_rel_step,
                    )
                )
            else:
                bifurcations.append(
                    locate_bifurcation(model, previous, orbit, speed_tol=math.inf, monodromy=monodromy)
                )
        previous = orbit
        seed = orbit.poincare_state
    failed = [o.status for o in orbits if not o.status.ok]
    return OrbitContinuation(
        speeds=speeds,
        orbits=tuple(orbits),
        bifurcations=tuple(bifurcations),
        seed_transient_periods=int(seed_transient_periods),
        status=failed[0] if failed else Status.SUCCESS,
        message="; ".join(notes),
    )


#: Labels of the crossing kinds by the multiplier that crossed (docs/analyses.md §3.3: "+1 / -1 / complex pair").
CROSSING_LABELS = {"fold": "+1", "period_doubling": "-1", "neimark_sacker": "complex pair", "unknown": "unknown"}


@dataclass(frozen=True)
class BifurcationBracket:
    """Two neighbouring converged orbits of a branch whose count of ``|mu| > 1`` differs.

    Attributes
    ----------
    speed_low, speed_high : float
        The bracketing speeds [m/s], ``speed_low < speed_high``.
    index_low, index_high : int
        Positions of the two orbits in the sequence given to :func:`bracket_bifurcations`.
    kind : str
        ``"fold"`` (real multiplier through +1), ``"period_doubling"`` (through -1),
        ``"neimark_sacker"`` (complex pair) or ``"unknown"``; see :data:`CROSSING_LABELS`.
    multiplier_re, multiplier_im : float
        The crossing multiplier: the smallest ``|mu| > 1`` at the end with more of them.
    n_outside_low, n_outside_high : int
        Number of ``|mu| > 1`` at each end.
    period_n : int
    skipped : int
        Speeds between the two whose shooting did not converge (0 for true neighbours).
    """

    speed_low: float
    speed_high: float
    index_low: int
    index_high: int
    kind: str
    multiplier_re: float
    multiplier_im: float
    n_outside_low: int
    n_outside_high: int
    period_n: int
    skipped: int

    @property
    def label(self) -> str:
        return CROSSING_LABELS[self.kind]


def bracket_bifurcations(orbits: Sequence[OrbitResult]) -> tuple[BifurcationBracket, ...]:
    """Bracket bifurcations along a branch of stored orbits (pure: no integration).

    The orbits are ordered by speed; those that did not converge (or have
    non-finite multipliers) are passed over, and a bracket spanning them says
    how many in ``skipped``. Between neighbouring converged orbits whose
    number of multipliers outside the unit circle differs, the crossing is
    classified from the multipliers at the end with more of them outside
    (:func:`_classify_crossing`). :func:`locate_bifurcation` then narrows a
    bracket by bisection.

    Parameters
    ----------
    orbits : sequence of OrbitResult
        One branch (one period ``n``), at distinct speeds, in any order.

    Returns
    -------
    tuple of BifurcationBracket
        In increasing speed.
    """
    periods = {o.period_n for o in orbits}
    if len(periods) > 1:
        raise ValueError(f"orbits: expected one branch (one period_n), got periods {sorted(periods)}")
    order = sorted(range(len(orbits)), key=lambda i: orbits[i].speed)
    brackets: list[BifurcationBracket] = []
    previous: int | None = None
    skipped = 0
    for i in order:
        o = orbits[i]
        if not (o.converged and o.status.ok and np.all(np.isfinite(o.multipliers))):
            skipped += previous is not None
            continue
        if previous is not None:
            p = orbits[previous]
            n_low, n_high = n_outside(p.multipliers), n_outside(o.multipliers)
            if n_low != n_high:
                kind, m = _classify_crossing(o if n_high > n_low else p)
                brackets.append(
                    BifurcationBracket(
                        speed_low=p.speed, speed_high=o.speed, index_low=previous, index_high=i, kind=kind,
                        multiplier_re=m.real, multiplier_im=m.imag, n_outside_low=n_low, n_outside_high=n_high,
                        period_n=o.period_n, skipped=skipped,
                    )
                )
        previous, skipped = i, 0
    return tuple(brackets)


def match_multipliers(a: np.ndarray, b: np.ndarray) -> float:
    """Largest ``|mu_a - mu_b|`` after greedy nearest matching of two multiplier sets (largest ``|mu_a|`` first).

    Multipliers are compared as sets, not by position: a small difference can reorder two of nearly
    equal modulus.
    """
    left = list(np.asarray(b, dtype=complex))
    worst = 0.0
    for mu in sorted(np.asarray(a, dtype=complex), key=lambda z: -abs(z)):
        j = int(np.argmin([abs(mu - x) for x in left]))
        worst = max(worst, abs(mu - left.pop(j)))
    return worst


def fd_multiplier_errors(model: Model, orbit: OrbitResult, steps: np.ndarray) -> np.ndarray:
    """The central-difference Floquet multipliers' error against ``orbit``'s at each relative FD step.

    ``orbit`` is a converged orbit whose multipliers come from the exact tangent; at each step ``h`` of ``steps``
    the monodromy is recomputed by central differences (:func:`period_map_jacobian`, ``fd_rel_step=h``) at the
    same section state, and its eigenvalues are matched to the exact ones (:func:`match_multipliers`):
    truncation O(h^2) against round-off O(eps / h) (docs/analyses.md §8.5). A step whose flow fails gives NaN.

    Returns
    -------
    ndarray, shape (len(steps),)
        ``max |mu_FD - mu_tangent|`` after matching [-].
    """
    duration = orbit.period_n * orbit.period_s
    errors = []
    for h in np.asarray(steps, dtype=float):
        _, jac, status, _, *_ = period_map_jacobian(model, orbit.poincare_state, orbit.t0_s, duration, orbit.speed,
                                                    method="fd-central", fd_rel_step=float(h))
        errors.append(match_multipliers(np.linalg.eigvals(jac), orbit.multipliers) if status.ok else math.nan)
    return np.array(errors)
