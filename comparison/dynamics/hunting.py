"""The critical speeds of a wheelset model: the hunting analysis of docs/analyses.md §11 in one call.

:func:`critical_speeds` runs, on any :class:`wagon.model.AutonomousModel` whose layout has flanges (the lateral
kinds, docs/model.md §7), the sequence a railway dynamicist runs by hand:

1. the root locus over the given speeds and the first Hopf point in them, ``V_L`` (§11.1);
2. the branch of cycles born there, continued in speed through its folds (§11.3): ``V_NL`` is its lowest fold
   below ``V_L``, or ``V_L`` when the branch leaves to higher speeds (a supercritical Hopf point);
3. the ramp method from a hunting cycle at ``V_L + ramp_start_above`` for each deceleration (§11.5), with the
   watched coordinate the leading wheelset's lateral displacement and the threshold its flange clearance;
4. brute force around the critical speeds (§11.6): from a small and a large disturbance of that coordinate at a
   few speeds, which attractor each start reaches (bistability between ``V_NL`` and ``V_L``), with Benettin's
   largest exponent where the motion is irregular;
5. one period of a stable hunting cycle, sampled (its phase portrait): the first check cycle of item 6 where there
   is one, so that every engine's is at the same speed, else the branch's nearest ``V_L + ramp_start_above``;
6. the cycles at the settings' check speeds, shot from the branch's nearest stable cycle with central-difference
   or tangent monodromies: fixed speeds at which two engines' cycles, periods and Floquet multipliers compare
   point by point (their branches' points lie at speeds of their own); on a model that locates its kinks
   (:class:`wagon.model.KinkLocatingModel`), the same cycles again by its integrator stepping across them, with
   central-difference monodromies: the cycles an engine without event location computes (docs/analyses.md §11.4).

Everything is SI (speeds in m/s); the command line (``wagon-study hunting``) converts at its edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from comparison.dynamics.autonomous import (
    AttractorResult,
    AutonomousLyapunov,
    CycleBranch,
    CycleResult,
    HopfPoint,
    RampResult,
    RootLocus,
    attractor_from,
    continue_cycles,
    cycle_from_hopf,
    hopf_point,
    largest_lyapunov,
    nonlinear_critical_speed,
    ramp_critical_speed,
    root_locus,
    shoot_cycle,
)
from comparison.dynamics.results import AnalysisResult
from wagon.layout import Layout
from wagon.model import AutonomousModel, KinkLocatingModel, Status


@dataclass(frozen=True)
class HuntingSettings:
    """How :func:`critical_speeds` runs; the defaults are what ``wagon-study hunting`` uses.

    Attributes
    ----------
    hopf_amplitude : float
        Largest state component of the branch's first cycle along the Hopf eigenvector [SI]: 1e-4 m, small enough
        that the cycle is the Hopf point's own (its speed within 1.2e-4 m/s of ``V_L`` on the cooperrider bogie) and
        large enough that Newton tells it from the equilibrium.
    ds : float
        First arclength step in the scaled unknowns (``state_scale`` and ``speed_scale`` below); the step adapts
        between ``1e-4 ds`` and ``10 ds``. 0.5 takes the cooperrider bogie's branch from the Hopf point through its
        fold to 83 m/s in 100 points (measured); 0.05 stays short of the flange.
    n_points : int
        Most points of the branch.
    state_scale : float
        The state's scale in the arclength [m, rad, m/s, rad/s]: 1 mm, the flange clearance's order.
    speed_scale : float
        The speed's scale in the arclength [m/s].
    ramp_decelerations : tuple of float
        Decelerations of the ramp method [m/s^2] (docs/model.md §7 names 0.5 and 0.1).
    ramp_start_above : float
        The ramp starts at ``V_L`` plus this [m/s] (10 m/s, the design's), on the hunting cycle reached there.
    ramp_disturbance : float
        Lateral displacement of the leading wheelset [m] from which the hunting cycle at the ramp's start is reached.
    ramp_transient_s : float
        Time simulated from that disturbance before the ramp starts [s].
    brute_speeds : int
        Speeds of the brute force, evenly over ``[min(V_NL, V_L) - brute_margin, V_L + brute_margin]``.
    brute_margin : float
        [m/s].
    brute_small, brute_large : float
        The small disturbance of the watched coordinate [m], 0.1 mm (inside the linear range); the large start is
        the section state of the branch's stable hunting cycle nearest the speed (railway practice: does hunting,
        once started, persist here?), or ``brute_large`` [m] of the coordinate where the branch has no stable
        cycle. A large displacement of one coordinate alone is no hunting start: 12 mm of the leading wheelset
        at 45.24 m/s on the cooperrider bogie, between V_NL and V_L, decays (measured), the basin's boundary
        being the unstable cycle's stable manifold in all 12 dimensions.
    brute_transient_s, brute_record_s : float
        Time before classifying, and the record classified [s]. Near the Hopf point the centred motion decays
        at ``|Re lambda| -> 0`` (0.06 1/s at 43.7 m/s on the cooperrider bogie): a start there is still decaying
        after any fixed transient and is classified ``irregular``, which the report says.
    portrait_samples : int
        Samples of the phase portrait's period.
    check_speeds : tuple of float
        Speeds [m/s] of the check cycles (item 6); each must lie on the branch's stable part.
    check_monodromy : {"auto", "tangent", "fd-central", "fd-forward"}
        Their monodromy: ``"auto"`` (the exact tangent where the model has one, else central differences), the
        accuracy a multiplier comparison needs whatever the branch used.
    monodromy : {"auto", "tangent", "fd-central", "fd-forward"}
        How the branch's monodromies are computed (:func:`comparison.dynamics.orbits.period_map_jacobian`):
        ``"auto"`` is the exact tangent where the model has one, else central differences.
    """

    hopf_amplitude: float = 1.0e-4
    ds: float = 0.5
    n_points: int = 100
    state_scale: float = 1.0e-3
    speed_scale: float = 1.0
    ramp_decelerations: tuple[float, ...] = (0.5, 0.1)
    ramp_start_above: float = 10.0
    ramp_disturbance: float = 5.0e-3
    ramp_transient_s: float = 10.0
    brute_speeds: int = 5
    brute_margin: float = 2.0
    brute_small: float = 1.0e-4
    brute_large: float = 1.2e-2
    brute_transient_s: float = 40.0
    brute_record_s: float = 2.0
    portrait_samples: int = 200
    check_speeds: tuple[float, ...] = ()
    check_monodromy: str = "auto"
    monodromy: str = "auto"

    def __post_init__(self) -> None:
        for name in ("hopf_amplitude", "ds", "state_scale", "speed_scale", "ramp_start_above", "ramp_disturbance",
                     "ramp_transient_s", "brute_margin", "brute_small", "brute_large", "brute_transient_s",
                     "brute_record_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"hunting.{name}: expected a positive finite number, got {value!r}")
        for name, least in (("n_points", 2), ("brute_speeds", 0), ("portrait_samples", 8)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < least:
                raise ValueError(f"hunting.{name}: expected an integer >= {least}, got {value!r}")
        rates = tuple(self.ramp_decelerations)
        if not all(isinstance(r, (int, float)) and math.isfinite(r) and r > 0.0 for r in rates):
            raise ValueError(f"hunting.ramp_decelerations: expected positive finite rates [m/s^2], got {rates!r}")
        object.__setattr__(self, "ramp_decelerations", tuple(float(r) for r in rates))
        checks = tuple(self.check_speeds)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0 for v in checks):
            raise ValueError(f"hunting.check_speeds: expected positive finite speeds [m/s], got {checks!r}")
        object.__setattr__(self, "check_speeds", tuple(float(v) for v in checks))


@dataclass(frozen=True, eq=False)
class CriticalSpeeds(AnalysisResult):
    """The linear and nonlinear critical speeds of a model and what they were read from.

    Attributes
    ----------
    root_locus : RootLocus
        Over the requested speeds.
    hopf : HopfPoint or None
        The first Hopf point in the speeds (``None`` when the centred motion neither loses nor gains stability in
        them: ``status`` says so).
    branch : CycleBranch or None
        The cycles born at the Hopf point.
    linear_critical_speed : float
        ``V_L`` [m/s] (NaN without a Hopf point).
    nonlinear_critical_speed : float
        ``V_NL`` [m/s]: the branch's lowest fold below ``V_L``, or ``V_L`` for a supercritical Hopf point (NaN when
        no branch was computed).
    subcritical : bool
        The branch leaves the Hopf point to lower speeds with unstable cycles.
    fold_speed_error : float
        The located fold's own speed error [m/s] (0 when ``V_NL = V_L``; NaN without a branch).
    ramps : tuple of RampResult
        One per deceleration of the settings.
    attractors : tuple of AttractorResult
        The brute force: at each of its speeds, the small start's then the large start's.
    lyapunov : tuple of AutonomousLyapunov
        Benettin's largest exponent of each irregular attractor (none where every motion is periodic or at rest).
    portrait_speed : float
        Speed of the phase portrait's cycle [m/s] (NaN without a stable cycle).
    portrait_t, portrait_y : ndarray, shapes (n,), (n, 2 n_dof)
        One period of it from its section state (empty without one).
    check_cycles : tuple of CycleResult
        The cycle at each check speed of the settings (a failed shooting keeps its status; none without a stable
        branch).
    status : Status
    message : str
    kinks_located : bool
        Whether the model's integrator located the flange's kinks (:class:`wagon.model.KinkLocatingModel`).
    unlocated_check_cycles : tuple of CycleResult
        Where it did: each check cycle again by the same integrator stepping across the kinks, shot from the
        located cycle with :data:`UNLOCATED_MONODROMY` (empty otherwise).
    """

    result_type: ClassVar[str] = "critical_speeds"
    array_shapes: ClassVar[dict[str, tuple[str, ...]]] = {"portrait_t": ("n",), "portrait_y": ("n", "2n_dof")}

    root_locus: RootLocus
    hopf: HopfPoint | None
    branch: CycleBranch | None
    linear_critical_speed: float
    nonlinear_critical_speed: float
    subcritical: bool
    fold_speed_error: float
    ramps: tuple[RampResult, ...]
    attractors: tuple[AttractorResult, ...]
    lyapunov: tuple[AutonomousLyapunov, ...]
    portrait_speed: float
    portrait_t: np.ndarray
    portrait_y: np.ndarray
    check_cycles: tuple[CycleResult, ...]
    status: Status
    message: str = ""
    kinks_located: bool = False
    unlocated_check_cycles: tuple[CycleResult, ...] = ()

    def check_cycles_by(self, kinks_located: bool) -> tuple[CycleResult, ...] | None:
        """The check cycles by an integrator that locates the kinks (True) or steps across them (False); None
        where this result has none by that integrator."""
        if kinks_located == self.kinks_located:
            return self.check_cycles
        # the other integrator: only a result that located its kinks also shot its cycles stepping across them
        return self.unlocated_check_cycles if self.kinks_located else None


def flange_watch(layout: Layout) -> tuple[int, float]:
    """The state index of the leading flanged wheelset's lateral displacement and its flange clearance [m]: what
    the ramp method watches (docs/analyses.md §11.5)."""
    if not layout.flanges:
        raise ValueError(f"model: the {layout.kind} layout has no flange, so no hunting to watch")
    flange = layout.flanges[0]
    return layout.dof_index(flange.wheelset, "y"), float(flange.clearance_m)


def _first_crossing(locus: RootLocus) -> int | None:
    """Index ``i`` of the first speed interval ``[v_i, v_i+1]`` where the largest real part turns positive."""
    real = np.asarray(locus.max_real, dtype=float)
    for i in range(real.size - 1):
        if real[i] < 0.0 <= real[i + 1]:
            return i
    return None


def critical_speeds(model: AutonomousModel, speeds_m_s: np.ndarray, layout: Layout,
                    settings: HuntingSettings | None = None) -> CriticalSpeeds:
    """The hunting analysis of the module docstring over ``speeds_m_s`` (sorted, at least two) [m/s].

    A failure of a later step (no Hopf point in the speeds, a branch that stops early, a ramp that never reaches
    the clearance) is recorded in the result's ``status`` and ``message`` with everything computed before it.
    """
    cfg = settings if settings is not None else HuntingSettings()
    speeds = np.asarray(speeds_m_s, dtype=float)
    if speeds.ndim != 1 or speeds.size < 2 or np.any(np.diff(speeds) <= 0.0):
        raise ValueError("speeds: expected at least two increasing speeds [m/s]")
    watch, clearance = flange_watch(layout)
    located = isinstance(model, KinkLocatingModel) and model.locates_kinks
    locus = root_locus(model, speeds)
    nan = math.nan
    i = _first_crossing(locus)
    if i is None:
        return CriticalSpeeds(locus, None, None, nan, nan, False, nan, (), (), (), nan, *_no_portrait(model), (),
                              Status.SOLVER_FAILURE,
                              f"no Hopf point in {speeds[0]:.6g}-{speeds[-1]:.6g} m/s: the largest real part of the "
                              "centred motion's eigenvalues does not turn positive there", located)
    hopf = hopf_point(model, float(speeds[i]), float(speeds[i + 1]))
    if not hopf.status.ok:
        return CriticalSpeeds(locus, hopf, None, nan, nan, False, nan, (), (), (), nan, *_no_portrait(model), (),
                              hopf.status, hopf.message, located)
    start = cycle_from_hopf(model, hopf, cfg.hopf_amplitude, monodromy=cfg.monodromy)
    if not start.status.ok:
        return CriticalSpeeds(locus, hopf, None, hopf.speed, nan, False, nan, (), (), (), nan, *_no_portrait(model), (),
                              start.status, f"first cycle of the Hopf branch: {start.message}", located)
    branch = continue_cycles(model, start, ds=cfg.ds, n_points=cfg.n_points, v_min=float(speeds[0]),
                             v_max=float(speeds[-1]), hopf=hopf, state_scale=cfg.state_scale,
                             speed_scale=cfg.speed_scale, monodromy=cfg.monodromy)
    v_nl = nonlinear_critical_speed(branch)
    folds = [f for f in branch.folds if f.speed < hopf.speed]
    fold_error = float(min(folds, key=lambda f: f.speed).speed_error) if folds and v_nl < hopf.speed else 0.0
    subcritical = branch.direction < 0
    status, message = branch.status, branch.message
    ramps: list[RampResult] = []
    v0 = min(hopf.speed + cfg.ramp_start_above, float(speeds[-1]))
    y = model.equilibrium(v0)
    y[watch] += cfg.ramp_disturbance
    reached = model.simulate(y, np.array([0.0, cfg.ramp_transient_s]), v0)
    if not reached.status.ok:
        status, message = reached.status, f"ramp start at {v0:.6g} m/s: {reached.message}"
    else:
        # the ramp ends well below the fold (or the Hopf point), where the centred motion is stable again
        v_end = max(float(speeds[0]), min(v_nl, hopf.speed) - cfg.ramp_start_above)
        for rate in cfg.ramp_decelerations:
            ramp = ramp_critical_speed(model, reached.y[-1], v0, rate, watch, clearance, speed_end=v_end)
            ramps.append(ramp)
            if not ramp.status.ok and status.ok:
                status, message = ramp.status, f"ramp at {rate:g} m/s^2: {ramp.message}"
    attractors, exponents = _brute_force(model, speeds, hopf.speed, v_nl, watch, clearance, branch, cfg)
    checks = _check_cycles(model, branch, cfg, watch)
    # the portrait is the first check cycle where there is one (the same speed on every engine), else the stable
    # cycle nearest V_L + ramp_start_above
    shown = next((c for c in checks if c.converged and c.stable), None)
    portrait = _portrait(model, branch if shown is None else None, shown, hopf.speed + cfg.ramp_start_above,
                         cfg.portrait_samples)
    if not portrait[3].ok and status.ok:
        status, message = portrait[3], f"phase portrait: {portrait[4]}"
    unlocated = _unlocated_cycles(model, checks, watch) if located else ()
    return CriticalSpeeds(locus, hopf, branch, float(hopf.speed), float(v_nl), subcritical, fold_error, tuple(ramps),
                          attractors, exponents, portrait[0], portrait[1], portrait[2], checks, status, message,
                          located, unlocated)


def _check_cycles(model: AutonomousModel, branch: CycleBranch, cfg: HuntingSettings,
                  watch: int) -> tuple[CycleResult, ...]:
    """Item 6 of the module docstring: each check speed's cycle from the nearest stable cycle of the branch,
    starting at the peak of state ``watch`` (the leading wheelset's lateral displacement: the extremum phase
    condition of :func:`comparison.dynamics.autonomous.shoot_cycle`), so that every engine's cycle starts at the
    same point of it. The multipliers of a map stepped across kinks depend on where on the cycle its steps start
    (docs/analyses.md §11.4; measured on the bogie at 170 km/h: 6.6e-3 between two starts a third of a period
    apart, 1e-8 with both at the peak); a located map's do not."""
    stable = [c for c in branch.cycles if c.stable]
    if not stable:
        return ()
    out = []
    for v in cfg.check_speeds:
        guess = min(stable, key=lambda c: abs(c.speed - v))
        out.append(shoot_cycle(model, v, guess.state, guess.period_s, monodromy=cfg.check_monodromy,
                               phase_index=watch))
    return tuple(out)


#: The monodromy of the check cycles stepped across the kinks: central differences, the method of the engines without
#: an exact tangent, so that such an engine and the stepped reference differ by engine error alone.
UNLOCATED_MONODROMY = "fd-central"


def _unlocated_cycles(model: KinkLocatingModel, checks: tuple[CycleResult, ...],
                      watch: int) -> tuple[CycleResult, ...]:
    """Each check cycle again by ``model`` stepping across its kinks, from the located cycle's state and period and
    at the same phase (:func:`_check_cycles`); a failed located one is kept as it is: there is nothing to start
    from."""
    stepped = model.stepping_across_kinks()
    return tuple(shoot_cycle(stepped, c.speed, c.state, c.period_s, monodromy=UNLOCATED_MONODROMY,
                             phase_index=watch) if c.converged else c for c in checks)


def _no_portrait(model: AutonomousModel) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros(0), np.zeros((0, 2 * model.n_dof))


#: Benettin's run on an irregular attractor: 20 s after its brute-force record, renormalised every 0.05 s (a
#: hunting period is 0.1-0.4 s), from a separation of 1e-8 (SI).
LYAPUNOV_DURATION_S = 20.0
LYAPUNOV_RENORM_S = 0.05


def _brute_force(model: AutonomousModel, speeds: np.ndarray, v_l: float, v_nl: float, watch: int, clearance: float,
                 branch: CycleBranch, cfg: HuntingSettings
                 ) -> tuple[tuple[AttractorResult, ...], tuple[AutonomousLyapunov, ...]]:
    """The brute force of the module docstring. The centred motion counts as reached when every component stays
    within the small disturbance (SI) over the record; Benettin's exponent is computed for an irregular motion
    that strikes the flange (peak-to-peak beyond twice the clearance), where chaos is possible, not for a start
    still decaying towards the centre."""
    if cfg.brute_speeds == 0:
        return (), ()
    low = max(float(speeds[0]), min(v_nl, v_l) - cfg.brute_margin)
    high = min(float(speeds[-1]), v_l + cfg.brute_margin)
    attractors: list[AttractorResult] = []
    exponents: list[AutonomousLyapunov] = []
    stable = [c for c in branch.cycles if c.stable]
    for v in np.linspace(low, high, cfg.brute_speeds):
        small = model.equilibrium(float(v))
        small[watch] += cfg.brute_small
        if stable:
            large = min(stable, key=lambda c: abs(c.speed - v)).state.copy()
        else:
            large = model.equilibrium(float(v))
            large[watch] += cfg.brute_large
        for y0 in (small, large):
            found = attractor_from(model, float(v), y0, transient_s=cfg.brute_transient_s, record_s=cfg.brute_record_s,
                                   coordinate_index=watch, equilibrium_tol=cfg.brute_small)
            attractors.append(found)
            if found.status.ok and found.kind == "irregular" and found.peak_to_peak[watch] > 2.0 * clearance:
                exponents.append(largest_lyapunov(model, float(v), found.end_state, transient_s=0.0,
                                                  duration_s=LYAPUNOV_DURATION_S, renorm_s=LYAPUNOV_RENORM_S))
    return tuple(attractors), tuple(exponents)


def _portrait(model: AutonomousModel, branch: CycleBranch | None, cycle: CycleResult | None, speed: float,
              n_samples: int) -> tuple[float, np.ndarray, np.ndarray, Status, str]:
    """One period of ``cycle``, or of the branch's stable cycle nearest ``speed``, sampled from its section state."""
    if cycle is None:
        stable = [c for c in branch.cycles if c.stable] if branch is not None else []
        if not stable:
            t, y = _no_portrait(model)
            return math.nan, t, y, Status.SUCCESS, ""
        cycle = min(stable, key=lambda c: abs(c.speed - speed))
    t = np.linspace(0.0, cycle.period_s, n_samples)
    run = model.simulate(cycle.state, t, cycle.speed)
    return float(cycle.speed), run.t, run.y, run.status, run.message
