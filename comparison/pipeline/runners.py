"""The runners: adapters from a :class:`~comparison.pipeline.tasks.Task` to the analyses of
:mod:`comparison.dynamics`, with their settings and the result types they store.

A runner's signature is ``runner(task, seed) -> TaskOutput`` (see :mod:`comparison.pipeline.tasks`).
Everything that computes a stored result is here or in what it calls (the engines, :mod:`wagon`,
:mod:`comparison.dynamics`); so this file, not the scheduler or the study around it, enters the
code version (:func:`comparison.pipeline.tasks.code_version`). Analysis imports are local so that
importing this module (in every worker) stays cheap.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from comparison.dynamics import bifurcation as bf_defaults

# at module level, unlike most analyses: its result type registers itself for the JSON round trip on import, so
# that a store read in a fresh worker rebuilds an "attractor_invariants" entry; and the rides' noise floor uses it
from comparison.dynamics import invariants as _invariants
from comparison.dynamics import lyapunov as lyap_defaults
from comparison.dynamics import orbits as orbits_defaults
from comparison.dynamics.criteria import SPERLING_WELCH_SEGMENT_S, RideCriteria
from comparison.dynamics.linear_response import BandComparison
from comparison.dynamics.profiles import OrbitProfile, orbit_profile
from comparison.dynamics.results import AnalysisResult, BifurcationPoint, BruteForceResult, LyapunovResult, OrbitResult
from comparison.pipeline.tasks import Task, TaskOutput
from wagon.layout import coordinate_of, is_rotation, kind_layout
from wagon.model import Status, check_speed, dof_names, kmh_to_m_s

#: Default samples per forcing period of the dense profile of an orbit: 400 resolves the
#: contact-loss fraction to 0.25 % of a period and the wheel force peaks of the ~10 Hz
#: wheelset-bounce content at V = 100 km/h (T = 0.39 s: ~100 samples per bounce cycle).
PROFILE_SAMPLES_PER_PERIOD = 400


@dataclass(frozen=True)
class OrbitSettings:
    """Settings of the ``orbit`` analysis (shooting plus the orbit's dense profile).

    Attributes
    ----------
    period_n : int
        Forcing periods of the orbit sought.
    seed_transient_periods : int
        Forcing periods simulated from static equilibrium to make the first
        guess when the task is not seeded (or its seed failed).
    long_transient_periods : int
        Budget of the second route of a task asked for on its own (no ``seed_from``;
        :func:`comparison.dynamics.orbits.find_orbit`): a longer seeding run; 0 skips it.
    anchor_step_m_s, max_anchors
        Third route of such a task: continuation from anchor speeds ``V -/+ k anchor_step_m_s``,
        ``k <= max_anchors`` [m/s], in steps of half that; ``max_anchors = 0`` skips it. The
        three routes together run at most 2 shootings and ``2 max_anchors`` continuations.
    tol : float
        Newton tolerance on ``||P^n(x) - x||_inf`` (SI); see ``comparison.dynamics.orbits.DEFAULT_TOL``.
    max_iter : int
        Newton iterations.
    monodromy : str
        ``"auto"``, ``"tangent"``, ``"fd-central"`` or ``"fd-forward"`` (``comparison.dynamics.orbits``).
    profile_samples_per_period : int
        Samples per forcing period of the simulated orbit used for amplitudes and contact forces.
    """

    period_n: int = 1
    seed_transient_periods: int = orbits_defaults.DEFAULT_SEED_TRANSIENT_PERIODS
    # |mu_max| <= 0.97 on the contact-loss cases' stable orbits (measured): 500 periods shrink a
    # transient by 0.97^500 ~ 2e-7, inside Newton's basin; ~0.5 s on the reference, ~15 s on Exudyn
    long_transient_periods: int = 500
    # 10 km/h: the study's grid spacing, over which continuation converges on every contact-loss branch
    anchor_step_m_s: float = kmh_to_m_s(10.0)
    max_anchors: int = 2
    tol: float = orbits_defaults.DEFAULT_TOL
    max_iter: int = orbits_defaults.DEFAULT_MAX_ITER
    monodromy: str = "auto"
    profile_samples_per_period: int = PROFILE_SAMPLES_PER_PERIOD


@dataclass(frozen=True, eq=False)
class OrbitPoint(AnalysisResult):
    """The ``orbit`` task's result: the shooting result and, when it converged, the orbit's profile.

    Attributes
    ----------
    orbit : OrbitResult
    profile : OrbitProfile or None
        ``None`` when shooting did not converge.
    seeded : bool
        The first guess came from the previous speed's orbit (else from a transient from static).
    status : Status
        The shooting's status, or the profile's when that failed.
    message : str
    route : str
        How the orbit was found: ``"seeded by the previous speed"`` or the route of
        :func:`comparison.dynamics.orbits.find_orbit` (``""`` when no route converged).
    routes_tried : tuple of str
        The routes :func:`comparison.dynamics.orbits.find_orbit` tried, with their outcomes (empty when seeded).
    """

    result_type: ClassVar[str] = "orbit_point"

    orbit: OrbitResult
    profile: OrbitProfile | None
    seeded: bool
    status: Status
    message: str = ""
    route: str = ""
    routes_tried: tuple[str, ...] = ()


def run_orbit(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """Shoot a period-n orbit at the task's speed; the seed is the previous speed's Poincare state.

    The continued quantity is the orbit's section state (``end_state`` =
    ``poincare_state`` of a converged orbit), which is what natural
    continuation along speed carries.
    """
    from comparison.dynamics import orbits

    s: OrbitSettings = task.settings
    model = task.build_model()
    if seed is None:
        # A task of a chain whose predecessor failed restarts from a short transient only, as
        # continue_orbits does: the fallback routes are for a speed asked for on its own (their
        # cost, up to 2 + 2 max_anchors shooting runs, would repeat at every failed speed of a chain).
        alone = task.seed_from is None
        search = orbits.find_orbit(
            model, task.speed_m_s, period_n=s.period_n, tol=s.tol, max_iter=s.max_iter, monodromy=s.monodromy,
            seed_transient_periods=s.seed_transient_periods,
            long_transient_periods=s.long_transient_periods if alone else 0,
            anchor_step_m_s=s.anchor_step_m_s, max_anchors=s.max_anchors if alone else 0,
        )
        orbit, route, tried = search.orbit, search.route, search.tried
    else:
        orbit = orbits.continuation_step(
            model, task.speed_m_s, seed, period_n=s.period_n, seed_transient_periods=s.seed_transient_periods,
            tol=s.tol, max_iter=s.max_iter, monodromy=s.monodromy,
        )
        route, tried = "seeded by the previous speed", ()
    if not (orbit.status.ok and orbit.converged):
        message = orbit.message if seed is not None else "no route found the orbit: " + "; ".join(tried)
        return TaskOutput(OrbitPoint(orbit, None, seed is not None, orbit.status, message, "", tried), None)
    profile = orbit_profile(model, orbit, s.profile_samples_per_period)
    point = OrbitPoint(orbit, profile, seed is not None, profile.status, profile.message, route, tried)
    return TaskOutput(point, orbit.poincare_state if profile.status.ok else None)


def run_orbit_probe(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """:func:`run_orbit` for a question whose "no" is an answer: is there an orbit near the seed?

    The regime map's shooting route (comparison/study/regime_map.py) shoots from where a capped run stopped;
    at a chaotic or quasi-periodic cell Newton finds nothing, which concludes nothing and is no failure of the
    map. So a shooting that finds no orbit is stored as a success whose orbit is not converged, with the reason.
    """
    out = run_orbit(task, seed)
    point = out.result
    if point.status.ok:
        return out
    return TaskOutput(dataclasses.replace(point, status=Status.SUCCESS, message=f"no orbit: {point.message}"), None)


#: Lyapunov methods a task can ask for -> the ``LyapunovResult.method`` label they produce.
LYAPUNOV_METHODS = {"benettin": "benettin", "tangent": "tangent-qr", "floquet": "floquet"}


@dataclass(frozen=True)
class LyapunovSettings:
    """Settings of the ``lyapunov`` analysis.

    Attributes
    ----------
    method : {"benettin", "tangent", "floquet"}
        Two trajectories (any engine), tangent-linear QR (engines with an exact
        tangent), or ``ln|mu_max| / (n T)`` of the orbit found by shooting.
    transient_periods, n_periods, renorm_periods, n_blocks : int
        As :func:`comparison.dynamics.lyapunov.mle_benettin` (ignored by ``floquet``).
    d0 : float
        Benettin separation (Euclidean norm of the SI state).
    orbit : OrbitSettings
        Shooting settings of ``floquet``.
    """

    method: str = "benettin"
    transient_periods: int = lyap_defaults.DEFAULT_TRANSIENT_PERIODS
    n_periods: int = lyap_defaults.DEFAULT_N_PERIODS
    renorm_periods: int = lyap_defaults.DEFAULT_RENORM_PERIODS
    n_blocks: int = lyap_defaults.DEFAULT_N_BLOCKS
    d0: float = lyap_defaults.DEFAULT_D0
    orbit: OrbitSettings = OrbitSettings()

    def __post_init__(self) -> None:
        if self.method not in LYAPUNOV_METHODS:
            raise ValueError(f"method: expected one of {', '.join(LYAPUNOV_METHODS)}, got {self.method!r}")


def run_lyapunov(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """Largest Lyapunov exponent at the task's speed (``seed``: a section state to start from)."""
    from comparison.dynamics import lyapunov

    s: LyapunovSettings = task.settings
    if s.method == "floquet":
        orbit_task = dataclasses.replace(task, analysis="orbit", settings=s.orbit, seed_from=None)
        point: OrbitPoint = run_orbit(orbit_task, seed).result
        return TaskOutput(lyapunov.mle_from_orbit(point.orbit), None)
    model = task.build_model()
    common = dict(
        transient_periods=s.transient_periods,
        n_periods=s.n_periods,
        renorm_periods=s.renorm_periods,
        n_blocks=s.n_blocks,
    )
    if s.method == "tangent":
        result = lyapunov.lyapunov_spectrum_tangent(model, task.speed_m_s, seed, **common)
    else:
        result = lyapunov.mle_benettin(model, task.speed_m_s, seed, d0=s.d0, **common)
    return TaskOutput(result, None)


@dataclass(frozen=True)
class BifurcationSettings:
    """Settings of the ``bifurcation`` analysis (one column of a brute-force diagram).

    Attributes
    ----------
    mode : {"fixed", "settled"}
        The stated transient (the paper's setting) or a transient extended until
        the settling criterion of :mod:`comparison.dynamics.bifurcation` holds.
    transient_periods, n_samples, samples_per_period : int
        As :func:`comparison.dynamics.bifurcation.brute_force`.
    settle_tol, max_transient_periods, settle_chunk_periods, max_check_period
        Settling criterion (``comparison.dynamics.bifurcation`` module docstring).
    contact : bool
        Report the wheel-rail forces over the sampled window (taken from the
        sampling run itself, at no extra cost; before, the window was simulated
        a second time, a third of a short-transient column's cost).
    """

    mode: str = "fixed"
    transient_periods: int = bf_defaults.DEFAULT_TRANSIENT_PERIODS
    n_samples: int = bf_defaults.DEFAULT_N_SAMPLES
    samples_per_period: int = bf_defaults.DEFAULT_SAMPLES_PER_PERIOD
    settle_tol: float = bf_defaults.DEFAULT_SETTLE_TOL
    max_transient_periods: int = bf_defaults.DEFAULT_MAX_TRANSIENT_PERIODS
    settle_chunk_periods: int = bf_defaults.DEFAULT_SETTLE_CHUNK_PERIODS
    max_check_period: int = bf_defaults.DEFAULT_MAX_CHECK_PERIOD
    contact: bool = True


@dataclass(frozen=True, eq=False)
class BruteForcePoint(AnalysisResult):
    """The ``bifurcation`` task's result: the brute-force column and the contact over its sampled window.

    Attributes
    ----------
    brute : BruteForceResult
    contact_loss_fraction : ndarray, shape (n_wheels,)
        Fraction of the dense samples of the sampled window with zero wheel-rail
        force, per wheel (NaN when not measured).
    min_contact_force_n, max_contact_force_n : float
        Extremes over all wheels and the sampled window [N] (NaN when not measured).
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "brute_force_point"

    brute: BruteForceResult
    contact_loss_fraction: np.ndarray
    min_contact_force_n: float
    max_contact_force_n: float
    status: Status
    message: str = ""


def run_bifurcation(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """Brute-force column at the task's speed, started from ``seed`` (a section state) or static equilibrium."""
    from comparison.dynamics.bifurcation import brute_force

    s: BifurcationSettings = task.settings
    model = task.build_model()
    brute = brute_force(
        model,
        task.speed_m_s,
        seed,
        transient_periods=s.transient_periods,
        n_samples=s.n_samples,
        samples_per_period=s.samples_per_period,
        mode=s.mode,
        settle_tol=s.settle_tol,
        max_transient_periods=s.max_transient_periods,
        settle_chunk_periods=s.settle_chunk_periods,
        max_check_period=s.max_check_period,
    )
    nan_wheels = np.full(model.n_wheels, np.nan)
    if not brute.status.ok:
        return TaskOutput(BruteForcePoint(brute, nan_wheels, math.nan, math.nan, brute.status, brute.message), None)
    loss, f_min, f_max = nan_wheels, math.nan, math.nan
    if s.contact:
        loss, f_min, f_max = brute.contact_loss_fraction, brute.min_contact_force_n, brute.max_contact_force_n
    point = BruteForcePoint(brute, loss, f_min, f_max, brute.status, brute.message)
    return TaskOutput(point, brute.end_state)


#: Default bisection tolerance of ``locate`` [m/s]: 0.01 km/h, finer than any speed the study reports.
LOCATE_SPEED_TOL_M_S = kmh_to_m_s(0.01)


@dataclass(frozen=True)
class LocateSettings:
    """Settings of the ``locate`` analysis: bisect a bifurcation bracket ``[task speed, other_speed_m_s]``.

    Attributes
    ----------
    other_speed_m_s : float
        The bracket's other end [m/s] (the task's own speed is the end whose stored orbit seeds it).
    speed_tol_m_s : float
        Width of the final bracket [m/s].
    orbit : OrbitSettings
        Shooting settings (those of the orbit tasks that found the bracket).
    """

    other_speed_m_s: float
    speed_tol_m_s: float = LOCATE_SPEED_TOL_M_S
    orbit: OrbitSettings = OrbitSettings()

    def __post_init__(self) -> None:
        check_speed(self.other_speed_m_s)
        if not (self.speed_tol_m_s > 0.0 and math.isfinite(self.speed_tol_m_s)):
            raise ValueError(f"speed_tol_m_s: expected a positive finite speed [m/s], got {self.speed_tol_m_s!r}")


def run_locate(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """Locate the bifurcation between the task's speed and ``settings.other_speed_m_s`` by bisection.

    Both ends are shot again from ``seed`` (the stored orbit at the task's
    speed; without one, a transient from static equilibrium), then
    :func:`comparison.dynamics.orbits.locate_bifurcation` bisects. When an end does
    not converge, or the two ends have the same count of ``|mu| > 1`` (the
    bracket was not one with these settings), the result says so with a
    non-success status and ``kind = "unknown"``.
    """
    from comparison.dynamics import orbits

    s: LocateSettings = task.settings
    o = s.orbit
    model = task.build_model()
    if seed is None:
        seed, status, message = orbits.seed_from_static(model, task.speed_m_s, o.seed_transient_periods)
        if not status.ok:
            return TaskOutput(_unlocated(task, status, f"seed transient: {message}"))
    shoot = dict(period_n=o.period_n, tol=o.tol, max_iter=o.max_iter, monodromy=o.monodromy)
    start = orbits.shoot_orbit(model, task.speed_m_s, seed, **shoot)
    other = orbits.shoot_orbit(model, s.other_speed_m_s, start.poincare_state if start.converged else seed, **shoot)
    for end in (start, other):
        if not end.converged:
            status = end.status if not end.status.ok else Status.SOLVER_FAILURE
            return TaskOutput(_unlocated(task, status, f"bracket end {end.speed:.6g} m/s: {end.message}"))
    if orbits.n_outside(start.multipliers) == orbits.n_outside(other.multipliers):
        return TaskOutput(
            _unlocated(task, Status.SOLVER_FAILURE, "no bracket: both ends have the same number of |mu| > 1")
        )
    point = orbits.locate_bifurcation(
        model, start, other, speed_tol=s.speed_tol_m_s, tol=o.tol, max_iter=o.max_iter, monodromy=o.monodromy
    )
    return TaskOutput(point)


def _unlocated(task: Task, status: Status, message: str) -> BifurcationPoint:
    s: LocateSettings = task.settings
    lo, hi = sorted((task.speed_m_s, s.other_speed_m_s))
    return BifurcationPoint(
        kind="unknown", speed=math.nan, speed_low=lo, speed_high=hi, speed_tol=s.speed_tol_m_s,
        multiplier_re=math.nan, multiplier_im=math.nan, n_outside_low=-1, n_outside_high=-1,
        period_n=s.orbit.period_n, converged=False, status=status, message=message,
    )


# -- the study's extra analyses -------------------------------------------------------------------


@dataclass(frozen=True)
class StaticSettings:
    """Settings of the ``static`` role (none are needed; the class keeps the task key explicit)."""

    with_modes: bool = True


@dataclass(frozen=True)
class SignalsSettings:
    """Settings of the ``signals`` role (:func:`comparison.dynamics.signals.compute_signals`)."""

    transient_periods: int = 100
    n_periods: int = 32
    samples_per_period: int = 32
    window: str = "rectangular"


@dataclass(frozen=True)
class RosensteinSettings:
    """Settings of the ``rosenstein`` role (:func:`comparison.dynamics.lyapunov.mle_rosenstein`), per coordinate."""

    transient_periods: int = 100
    n_periods: int = 100
    samples_per_period: int = 16


@dataclass(frozen=True)
class SettlingSettings:
    """Settings of the ``settling`` role.

    Attributes
    ----------
    duration_s : float
        Simulated time from static equilibrium [s]; long against the car-body
        decay time ``1 / (zeta omega)`` (hundreds of seconds with the paper's parameters).
    max_points : int
        Poincaré points kept (evenly thinned) in the stored result.
    orbit : OrbitSettings
        Shooting of the orbit the distances refer to.
    """

    duration_s: float = 3000.0
    max_points: int = 600
    orbit: OrbitSettings = OrbitSettings()



@dataclass(frozen=True, eq=False)
class StaticModesResult(AnalysisResult):
    """Static equilibrium and linear modes of one model.

    Attributes
    ----------
    q : ndarray, shape (n_dof,)
        Static displacements from the unloaded reference [m, rad], positive down.
    contact_forces : ndarray, shape (n_wheels,)
        Static wheel loads [N].
    residual : float
        Relative force residual of the equilibrium [-].
    frequencies_hz, damping_ratios : ndarray, shape (n_dof,)
        Modes sorted by frequency [Hz], [-].
    eigenvalues : ndarray, shape (n_dof,), complex [1/s]
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "static_modes"

    q: np.ndarray
    contact_forces: np.ndarray
    residual: float
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    eigenvalues: np.ndarray
    status: Status
    message: str = ""


def run_static_modes(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """Static equilibrium and modes (speed-independent; the task's speed is a placeholder)."""
    model = task.build_model()
    eq = model.static_equilibrium()
    modes = model.linear_modes()
    result = StaticModesResult(
        q=eq.q, contact_forces=eq.contact_forces, residual=float(eq.residual), frequencies_hz=modes.frequencies_hz,
        damping_ratios=modes.damping_ratios, eigenvalues=modes.eigenvalues, status=Status.SUCCESS,
    )
    return TaskOutput(result, None)


def run_signals(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """Signals at the task's speed from ``seed`` (a section state: the shot orbit's) or static equilibrium.

    Unseeded, every variant starts from its own static equilibrium (the paper's figures). Seeded by an
    ``orbit`` task, the record starts on the converged orbit: the settled motion. A seeded task whose
    orbit did not converge gets no seed and starts from static equilibrium; the stored entry's
    ``seed_used`` says which happened.
    """
    from comparison.dynamics.signals import compute_signals

    s: SignalsSettings = task.settings
    result = compute_signals(
        task.build_model(), task.speed_m_s, seed, transient_periods=s.transient_periods, n_periods=s.n_periods,
        samples_per_period=s.samples_per_period, window=s.window,
    )
    return TaskOutput(result, None)


@dataclass(frozen=True, eq=False)
class RosensteinPair(AnalysisResult):
    """The paper's per-coordinate exponents of the car body and the (leading) bogie."""

    result_type: ClassVar[str] = "rosenstein_pair"

    carbody: LyapunovResult
    bogie: LyapunovResult
    status: Status
    message: str = ""


def bogie_coordinate(model: str) -> str:
    """The leading bogie's vertical coordinate name (the layout's :class:`wagon.layout.Observables`)."""
    return kind_layout(model).observables.bogie_bounce


def run_rosenstein(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """Rosenstein estimates from the car body's and the bogie's vertical displacement."""
    from comparison.dynamics.lyapunov import mle_rosenstein

    s: RosensteinSettings = task.settings
    model = task.build_model()
    kw = dict(transient_periods=s.transient_periods, n_periods=s.n_periods, samples_per_period=s.samples_per_period)
    car = mle_rosenstein(model, task.speed_m_s, model.layout.observables.floor_bounce, **kw)
    bog = mle_rosenstein(model, task.speed_m_s, bogie_coordinate(task.model), **kw)
    status = car.status if not car.status.ok else bog.status
    return TaskOutput(RosensteinPair(car, bog, status, car.message if not car.status.ok else bog.message), None)


@dataclass(frozen=True, eq=False)
class SettlingResult(AnalysisResult):
    """How the stroboscopic samples of a run from static equilibrium approach the shot orbit.

    Attributes
    ----------
    speed : float [m/s]
    period_s : float
        Forcing period ``T`` [s].
    times_s : ndarray, shape (n,)
        Section times ``t = n T`` kept (evenly thinned) [s].
    q_rel_static : ndarray, shape (n, n_dof)
        Displacements at those times relative to static equilibrium [m, rad].
    orbit_q_rel_static : ndarray, shape (n_dof,)
        The orbit's section point relative to static equilibrium [m, rad] (NaN if shooting failed).
    distance : ndarray, shape (n,)
        ``max_j |q_j - q*_j| / ptp_j`` over the displacement coordinates ``j``, ``ptp`` the
        orbit's peak-to-peak range [-].
    orbit_peak_to_peak : ndarray, shape (n_dof,) [m, rad]
    leading_abs_multiplier : float
        ``|mu_max|`` of the orbit: the predicted decay per period of the slowest transient.
    predicted_decay_per_s : float
        ``ln|mu_max| / T`` [1/s].
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "settling"

    speed: float
    period_s: float
    times_s: np.ndarray
    q_rel_static: np.ndarray
    orbit_q_rel_static: np.ndarray
    distance: np.ndarray
    orbit_peak_to_peak: np.ndarray
    leading_abs_multiplier: float
    predicted_decay_per_s: float
    status: Status
    message: str = ""


def run_settling(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """Shoot the period-1 orbit, then run from static equilibrium and measure the approach to it."""
    from comparison.dynamics import orbits

    s: SettlingSettings = task.settings
    model = task.build_model()
    speed = task.speed_m_s
    eq = model.static_equilibrium()
    n_dof = model.n_dof
    guess, status, message = orbits.seed_from_static(model, speed, s.orbit.seed_transient_periods)
    orbit = None
    if status.ok:
        orbit = orbits.shoot_orbit(model, speed, guess, period_n=1, tol=s.orbit.tol, max_iter=s.orbit.max_iter,
                                   monodromy=s.orbit.monodromy)
    T = float(orbits.first_periodic_section(model, speed)[0])
    n_sections = int(math.floor(s.duration_s / T))
    every = max(1, int(math.ceil(n_sections / s.max_points)))
    t_eval = T * np.arange(0, n_sections + 1, every, dtype=float)
    traj = model.simulate(eq.state(), t_eval, speed)
    q_rel = traj.q - eq.q
    nan_dof = np.full(n_dof, np.nan)
    if orbit is not None and orbit.converged and orbit.status.ok:
        profile = orbit_profile(model, orbit, s.orbit.profile_samples_per_period)
        q_star = orbit.poincare_state[:n_dof] - eq.q
        ptp = profile.peak_to_peak
        mu = float(np.abs(orbit.multipliers[0]))
        # only translational coordinates: their range is in metres and comparable
        cols = [j for j, n in enumerate(dof_names(task.model)) if not is_rotation(coordinate_of(n))]
        distance = np.max(np.abs(q_rel[:, cols] - q_star[cols]) / ptp[cols], axis=1)
        decay = math.log(mu) / T
    else:
        q_star, ptp, mu, decay = nan_dof, nan_dof, math.nan, math.nan
        distance = np.full(traj.t.size, np.nan)
        status = orbit.status if orbit is not None and not orbit.status.ok else Status.SOLVER_FAILURE
        message = "orbit for the settling reference did not converge"
    if not traj.status.ok:
        status, message = traj.status, traj.message
    result = SettlingResult(
        speed=speed, period_s=T, times_s=traj.t, q_rel_static=q_rel, orbit_q_rel_static=q_star, distance=distance,
        orbit_peak_to_peak=ptp, leading_abs_multiplier=mu, predicted_decay_per_s=decay,
        status=status if not status.ok else Status.SUCCESS, message=message if not status.ok else "",
    )
    return TaskOutput(result, None)


# -- a ride on the case's track: railway criteria and the floor acceleration's spectrum (docs/analyses.md §10) ---

#: Sampling rate of a ride record [Hz]: the EN 12299 Wb filter needs >= 400 Hz (criteria.WB_MIN_SAMPLING_HZ).
RIDE_SAMPLING_HZ = 400.0

#: Highest frequency of the stored floor-acceleration spectrum [Hz]: Sperling's band edge.
RIDE_PSD_MAX_HZ = 30.0


@dataclass(frozen=True)
class RideSettings:
    """Settings of the ``ride`` analysis: one run from static equilibrium on the case's track.

    Attributes
    ----------
    duration_s : float
        Simulated time [s], the transient included.
    transient_s : float
        Motion discarded before the record [s] (the random profile ramps in over its longest wavelength).
    fs_hz : float
        Sampling rate of the record [Hz].
    segment_s : float
        Welch segment of the stored spectrum [s] (Sperling's, criteria.SPERLING_WELCH_SEGMENT_S).
    perturbation_index : int
        0: the ride itself; ``k >= 1``: a noise-floor ride, perturbed half-way through the transient along
        direction ``k`` (comparison.dynamics.invariants.perturbation), so that a motion which diverges is
        compared with the spread of the baseline's own runs rather than point by point.
    perturbation_rel : float
        Size of that perturbation relative to each coordinate's half-range so far [-].
    """

    duration_s: float = 65.0
    transient_s: float = 5.0
    fs_hz: float = RIDE_SAMPLING_HZ
    segment_s: float = SPERLING_WELCH_SEGMENT_S
    perturbation_index: int = 0
    perturbation_rel: float = _invariants.DEFAULT_PERTURBATION_REL

    def __post_init__(self) -> None:
        for name in ("duration_s", "fs_hz", "segment_s", "perturbation_rel"):
            if not (getattr(self, name) > 0.0 and math.isfinite(getattr(self, name))):
                raise ValueError(f"{name}: expected a positive finite number, got {getattr(self, name)!r}")
        if not 0.0 <= self.transient_s < self.duration_s - self.segment_s:
            raise ValueError(f"transient_s: expected >= 0 and one Welch segment before duration_s, got "
                             f"{self.transient_s!r}")
        index = self.perturbation_index
        if not (isinstance(index, int) and not isinstance(index, bool) and index >= 0):
            raise ValueError(f"perturbation_index: expected an integer >= 0, got {index!r}")
        if index > 0 and self.transient_s * self.fs_hz < 2.0:
            raise ValueError("transient_s: a perturbed ride is perturbed half-way through the transient, which "
                             f"needs at least two samples at fs_hz; got {self.transient_s!r} s")


@dataclass(frozen=True, eq=False)
class RideResult(AnalysisResult):
    """A ride's railway criteria and the Welch PSD of the centre floor point's vertical acceleration.

    Attributes
    ----------
    speed : float
        [m/s].
    track_kind : str
        ``"cosine"`` or ``"random"``.
    criteria : RideCriteria or None
        From the record (:func:`comparison.dynamics.criteria.record_criteria`).
    psd_f_hz : ndarray, shape (k,)
        Welch bins up to RIDE_PSD_MAX_HZ [Hz].
    psd_centre : ndarray, shape (k,)
        One-sided PSD of the centre floor point's acceleration [(m/s^2)^2/Hz] (Hann, 50 % overlap).
    n_segments : int
        Welch segments averaged.
    expected_psd : ndarray, shape (k,)
        On random track: the linear prediction from the layout (comparison.dynamics.linear_response), smeared
        by the same window; empty on the cosine track (no stationary spectrum).
    band_check : BandComparison or None
        The measured against the expected PSD, band by band (random track only).
    status : Status
    message : str
    sperling_relative_se : float
        On random track: the relative standard error of the centre point's Sperling index from a record of this
        length, ``0.15 x`` that of the B²-weighted power of the linear prediction over Sperling's band
        (comparison.dynamics.linear_response.band_relative_se; first order in the error); NaN on the cosine
        track (a deterministic motion) [-].
    """

    result_type: ClassVar[str] = "ride"

    speed: float
    track_kind: str
    criteria: RideCriteria | None
    psd_f_hz: np.ndarray
    psd_centre: np.ndarray
    n_segments: int
    expected_psd: np.ndarray
    band_check: BandComparison | None
    status: Status
    message: str = ""
    sperling_relative_se: float = math.nan


def run_ride(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """Simulate from static equilibrium on the case's track and record the criteria and the spectrum."""
    from comparison.dynamics.criteria import record_criteria
    from comparison.dynamics.linear_response import floor_spectrum

    s: RideSettings = task.settings
    model = task.build_model()
    eq = model.static_equilibrium()
    t_eval = s.transient_s + np.arange(round((s.duration_s - s.transient_s) * s.fs_hz)) / s.fs_hz
    kind = model.track.kind
    empty = np.zeros(0)
    y0, t0 = eq.state(), 0.0
    if s.perturbation_index > 0:
        t0 = round(0.5 * s.transient_s * s.fs_hz) / s.fs_hz
        first = model.simulate(y0, np.arange(round(t0 * s.fs_hz) + 1) / s.fs_hz, task.speed_m_s)
        if not first.status.ok:
            return TaskOutput(RideResult(task.speed_m_s, kind, None, empty, empty, 0, empty, None, first.status,
                                         f"transient: {first.message}"), None)
        y0 = first.y[-1] + _invariants.perturbation(first.y, s.perturbation_index, s.perturbation_rel)
    traj = model.simulate(y0, t_eval, task.speed_m_s, t0=t0)
    if not traj.status.ok or traj.t.size != t_eval.size:
        return TaskOutput(RideResult(task.speed_m_s, kind, None, empty, empty, 0, empty, None,
                                     traj.status if not traj.status.ok else Status.SOLVER_FAILURE,
                                     traj.message or "ride: fewer samples than requested"), None)
    n = model.n_dof
    names = model.state_names[:n]
    criteria = record_criteria(model.params, model.kinematics, names, traj.q, traj.qdot, traj.accelerations,
                               traj.contact_forces, eq.contact_forces, s.fs_hz, s.transient_s,
                               readings=model.layout.observables)
    spectrum = floor_spectrum(model, traj, eq.contact_forces, task.speed_m_s, s.fs_hz, s.segment_s, RIDE_PSD_MAX_HZ)
    return TaskOutput(RideResult(task.speed_m_s, kind, criteria, spectrum.f_hz, spectrum.psd, spectrum.n_segments,
                                 spectrum.expected, spectrum.check, Status.SUCCESS,
                                 sperling_relative_se=spectrum.sperling_relative_se), None)


# -- the finite-difference step study of the Floquet multipliers (docs/analyses.md §8.5) ----------

#: Relative steps of the FD step study: half-decades from 1e-4 down to 1e-9, past the round-off minimum.
FD_STUDY_STEPS = (1.0e-4, 3.0e-5, 1.0e-5, 3.0e-6, 1.0e-6, 3.0e-7, 1.0e-7, 3.0e-8, 1.0e-8, 3.0e-9, 1.0e-9)


@dataclass(frozen=True)
class FdStepSettings:
    """Settings of the ``fd_steps`` analysis: the central-difference multipliers of the orbit at each step.

    Attributes
    ----------
    steps : tuple of float
        Relative FD steps (``h_j = step * max(|x_j|, FD_MIN_SCALE)``).
    orbit : OrbitSettings
        Shooting of the orbit with the exact tangent (from the seed, the exact orbit at this speed).
    """

    steps: tuple[float, ...] = FD_STUDY_STEPS
    orbit: OrbitSettings = OrbitSettings(monodromy="tangent", long_transient_periods=0, max_anchors=0)

    def __post_init__(self) -> None:
        if not self.steps or any(not (0.0 < h < 1.0 and math.isfinite(h)) for h in self.steps):
            raise ValueError(f"steps: expected relative steps in (0, 1), got {self.steps!r}")
        if self.orbit.monodromy != "tangent":
            raise ValueError("orbit: the FD step study measures against the exact tangent (monodromy 'tangent')")


@dataclass(frozen=True, eq=False)
class FdStepResult(AnalysisResult):
    """Error of the central-difference Floquet multipliers against the exact tangent's, per relative step.

    Attributes
    ----------
    speed : float
        Train speed [m/s].
    steps : ndarray, shape (k,)
        Relative steps [-].
    errors : ndarray, shape (k,)
        ``max |mu_FD - mu_tangent|`` after matching, per step [-].
    multipliers : ndarray, shape (2 n_dof,), complex
        The exact tangent's multipliers [-].
    min_contact_force_n : float
        Smallest wheel force over the orbit [N] (0: the contact opens, the Hertz force's curvature is unbounded).
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "fd_steps"

    speed: float
    steps: np.ndarray
    errors: np.ndarray
    multipliers: np.ndarray
    min_contact_force_n: float
    status: Status
    message: str = ""

    @property
    def best_step(self) -> float:
        return float(self.steps[int(np.nanargmin(self.errors))]) if np.isfinite(self.errors).any() else math.nan


def run_fd_steps(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """Shoot the orbit with the exact tangent, then compare the central-difference multipliers at each step."""
    from comparison.dynamics import orbits

    s: FdStepSettings = task.settings
    o = s.orbit
    model = task.build_model()
    if seed is None:
        orbit = orbits.find_orbit(
            model, task.speed_m_s, period_n=o.period_n, tol=o.tol, max_iter=o.max_iter, monodromy="tangent",
            seed_transient_periods=o.seed_transient_periods, long_transient_periods=0,
            anchor_step_m_s=o.anchor_step_m_s, max_anchors=0,
        ).orbit
    else:
        orbit = orbits.shoot_orbit(model, task.speed_m_s, seed, period_n=o.period_n, tol=o.tol, max_iter=o.max_iter,
                                   monodromy="tangent")
    steps = np.asarray(s.steps, dtype=float)
    if not orbit.converged:
        # no period-n orbit here (a chaotic speed): nothing to measure, as for the orbit task, not a failure
        result = FdStepResult(task.speed_m_s, steps, np.full(steps.size, np.nan), orbit.multipliers, math.nan,
                              orbit.status, f"no period-{o.period_n} orbit at this speed: {orbit.message}")
        return TaskOutput(result, None)
    errors = orbits.fd_multiplier_errors(model, orbit, steps)
    profile = orbit_profile(model, orbit, PROFILE_SAMPLES_PER_PERIOD)
    result = FdStepResult(task.speed_m_s, steps, errors, orbit.multipliers, profile.min_contact_force_n,
                          Status.SUCCESS)
    return TaskOutput(result, orbit.poincare_state)


# -- statistical invariants at chaotic speeds (docs/analyses.md §8.4) -----------------------------


@dataclass(frozen=True)
class InvariantsSettings:
    """Settings of the ``invariants`` analysis (:func:`comparison.dynamics.invariants.attractor_invariants`).

    Attributes
    ----------
    transient_periods : int
        Forcing periods before the window; a perturbed run is perturbed after the first half.
    n_periods : int
        Poincaré points (one per forcing period) of the window.
    samples_per_period : int
        Dense samples per period of the contact-loss fraction.
    perturbation_index : int
        0: the unperturbed baseline; ``k >= 1``: the noise floor's run along direction ``k``.
    perturbation_rel : float
        Size of the perturbation relative to each coordinate's half-range [-].
    """

    transient_periods: int = _invariants.DEFAULT_TRANSIENT_PERIODS
    n_periods: int = _invariants.DEFAULT_N_PERIODS
    samples_per_period: int = _invariants.DEFAULT_SAMPLES_PER_PERIOD
    perturbation_index: int = 0
    perturbation_rel: float = _invariants.DEFAULT_PERTURBATION_REL

    def __post_init__(self) -> None:
        for name, low in (("transient_periods", 0), ("n_periods", 1), ("samples_per_period", 1),
                          ("perturbation_index", 0)):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
                raise ValueError(f"{name}: expected an integer >= {low}, got {value!r}")
        if not (self.perturbation_rel > 0.0 and math.isfinite(self.perturbation_rel)):
            raise ValueError(f"perturbation_rel: expected a positive finite number, got {self.perturbation_rel!r}")
        if self.perturbation_index > 0 and self.transient_periods < 2:
            raise ValueError("transient_periods: a perturbed run needs >= 2 (half before the perturbation, half after)")


def run_invariants(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """One run's invariants at the task's speed from ``seed`` (a section state) or static equilibrium.

    The end state (a section after the window) seeds a following task, e.g. Benettin's exponent along
    the same run for the noise floor's MLE.
    """
    s: InvariantsSettings = task.settings
    result = _invariants.attractor_invariants(
        task.build_model(), task.speed_m_s, seed, transient_periods=s.transient_periods, n_periods=s.n_periods,
        samples_per_period=s.samples_per_period, perturbation_index=s.perturbation_index,
        perturbation_rel=s.perturbation_rel,
    )
    return TaskOutput(result, result.end_state if result.status.ok else None)


@dataclass(frozen=True)
class HuntingTaskSettings:
    """The hunting analysis of a lateral kind (:func:`comparison.dynamics.hunting.critical_speeds`) as a task.

    The task's own speed is a placeholder: the analysis runs over ``speed_min_kmh .. speed_max_kmh`` every
    ``speed_step_kmh`` (the root locus; the branch stays inside); the other fields are
    :class:`comparison.dynamics.hunting.HuntingSettings`'.
    """

    speed_min_kmh: float = 72.0
    speed_max_kmh: float = 360.0
    speed_step_kmh: float = 1.0
    n_points: int = 100
    ds: float = 0.5
    ramp_decelerations: tuple[float, ...] = (0.5, 0.1)
    monodromy: str = "auto"
    brute_speeds: int = 5
    check_speeds_kmh: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not (0.0 < self.speed_min_kmh < self.speed_max_kmh and self.speed_step_kmh > 0.0):
            raise ValueError(f"hunting speeds: expected 0 < speed_min_kmh < speed_max_kmh and a positive step, got "
                             f"{self.speed_min_kmh!r}, {self.speed_max_kmh!r}, {self.speed_step_kmh!r}")
        self.analysis_settings()  # the rest is checked where it is defined

    def speeds_m_s(self) -> np.ndarray:
        n = int(math.floor((self.speed_max_kmh - self.speed_min_kmh) / self.speed_step_kmh + 1e-9)) + 1
        return np.array([kmh_to_m_s(self.speed_min_kmh + self.speed_step_kmh * i) for i in range(n)])

    def analysis_settings(self):
        from comparison.dynamics.hunting import HuntingSettings

        return HuntingSettings(n_points=self.n_points, ds=self.ds, ramp_decelerations=self.ramp_decelerations,
                               monodromy=self.monodromy, brute_speeds=self.brute_speeds,
                               check_speeds=tuple(kmh_to_m_s(v) for v in self.check_speeds_kmh))


def run_hunting(task: Task, seed: np.ndarray | None) -> TaskOutput:
    """The critical speeds of a lateral kind over the settings' speeds (docs/analyses.md §11)."""
    from comparison.dynamics.hunting import critical_speeds

    s: HuntingTaskSettings = task.settings
    model = task.build_model()
    return TaskOutput(critical_speeds(model, s.speeds_m_s(), model.layout, s.analysis_settings()), None)
