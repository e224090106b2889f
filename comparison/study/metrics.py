"""Engine-vs-reference metrics with stated tolerances and verdicts, and the paper's claims against the study.

Every metric compares a variant under test with a baseline (see
:attr:`comparison.study.config.StudyConfig.comparisons`):

* **engine** (``engine:<engine>``) -- each engine under test (``exudyn/exact``, ...)
  against ``reference/exact``: the same wagon, the same equations, two
  implementations. Differences should be at the level of the integrators (both
  run RK4 with the same step dividing ``T``); the tolerances are the engine's
  (its registry entry).
* **cross** (``cross:<a>:<b>``) -- two engines under test against each other, where
  the study has two or more: with the engine rows, a vote on which one departs
  (:func:`vote_matrix`).
* **modelling** -- ``reference/exact`` against ``reference/paper``: the effect of
  the paper's small-angle kinematics (docs/model.md §5), O(theta^2) with a static
  car-body pitch of about -0.011 rad (quarter model; 0 in the half model).
* **method** -- ``reference/exact`` Floquet multipliers by central differences
  (Exudyn's method, same relative step) against the exact tangent: the
  finite-difference error, kept out of the engine error.

Each :class:`Metric` states its value, its tolerance, its unit and a verdict
(``pass`` when ``value <= tolerance``, ``fail`` otherwise, ``missing`` when a
task it needs is absent or failed). A **modelling** difference beyond its bound
is not a failure of either engine but a finding about the paper's small-angle
kinematics: its verdict is ``exceeds`` ("exceeds the small-angle bound").
Nothing here simulates: metrics are computed from stored results only.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from comparison.dynamics.autonomous import CycleResult
from comparison.dynamics.criteria import RideCriteria
from comparison.dynamics.hunting import CriticalSpeeds
from comparison.dynamics.invariants import (
    FLOOR_FACTOR,
    MIN_FLOOR_RUNS,
    MLE_SIGMAS,
    VERDICT_INDISTINGUISHABLE,
    AttractorInvariants,
    compare_invariants,
    noise_floor,
)
from comparison.dynamics.linear_response import BAND_SIGMAS, BandComparison, startup_deficit
from comparison.dynamics.lyapunov import mle_from_orbit
from comparison.dynamics.orbits import match_multipliers
from comparison.dynamics.regimes import brute_force_ranges, classify_brute_force, peak_to_peak
from comparison.dynamics.results import BruteForceResult, LyapunovResult, OrbitResult, RegimeResult
from comparison.pipeline.registry import EngineTolerances, engine_spec
from comparison.pipeline.runners import BruteForcePoint, FdStepResult, OrbitPoint, RideResult, StaticModesResult
from comparison.pipeline.store import ResultStore
from comparison.study.config import (
    FULL_KIND,
    REF_EXACT,
    Variant,
    comparison_engines,
    comparison_kind,
    cross_comparison,
    engine_comparison,
)
from comparison.study.plan import PlannedTask, StudyPlan, load, signals_of
from wagon.layout import LATERAL_KINDS
from wagon.model import dof_names, m_s_to_kmh

# -- tolerances (value <= tolerance passes) -------------------------------------------------------

#: Relative difference of two engines' states at the start of a run [of range]: they agree to 1e-13-1e-12 of the
#: range on periodic runs (the full wagon's 5 s runs to 3e-13); a chaotic motion amplifies it at its MLE, so two
#: such runs are comparable point by point up to ln(tol / this) / MLE.
CHAOTIC_INITIAL_DIFFERENCE = 1.0e-12

# Engine tolerances are each engine's, in its registry entry (comparison.pipeline.registry.EngineTolerances).

#: FD method error: central differences vs the exact tangent on the same (reference/exact) orbit.
#: Truncation O(h^2) and round-off O(eps / h) with h = 1e-6 of the state's scale (comparison.dynamics.orbits:
#: FD_REL_STEP, FD_MIN_SCALE) put the monodromy entries within ~1e-8..1e-6 of the exact ones on these
#: smooth orbits; the Hertz contact's curvature (F ~ delta^1.5) raises truncation, so 1e-5 bounds the
#: method's error on the multipliers without hiding an error of the tangent itself (~1e-3 or more).
METHOD_TOL = {"floquet": 1.0e-5}

#: Modelling tolerances: "the small-angle simplification changes the result by less than 1 %"
#: (of the range, or absolutely for multipliers and damping ratios) -- the question a user asks.
MODELLING_TOL = {
    "static": 1.0e-2,
    "modes_frequency": 1.0e-2,
    "modes_damping": 1.0e-2,
    "time_history": 1.0e-2,
    "poincare": 1.0e-2,
    "orbit": 1.0e-2,
    "floquet": 1.0e-2,
    "criteria": 1.0e-2,
    # the lateral kinds' yaw angles are ~10 mrad on the hunting cycles, so the small-angle kinematics is off by
    # ~theta^2 ~ 1e-4 in their forces; the critical speeds, a smooth functional of the cycles, by no more
    "critical_speed": 1.0e-4,
}

#: MLE differences pass when within MLE_SIGMAS (comparison.dynamics.invariants) combined standard errors
#: plus this floor [1/s]: regimes.DEFAULT_MLE_ZERO_TOL, the study's resolution of a zero exponent.
MLE_FLOOR_PER_S = 1.0e-3

#: Relative sizes below this are treated as zero motion (SI): 1 nm, regimes.DEFAULT_ABS_SIZE_FLOOR.
SIZE_FLOOR = 1.0e-9

#: A coordinate's scale in :func:`relative_max_difference` is at least this fraction of the largest one compared:
#: the integrators' round-off couples every coordinate to the largest motions, so a coordinate that barely moves
#: is resolved only to ~eps sqrt(steps) of those. Measured on the full wagon's antiphase-rail orbit at 100 km/h:
#: the car body's bounce rate moves 5.2e-9 m/s while the wheelsets roll at 0.24 rad/s, and the engines differ
#: there by 5.8e-15 m/s (round-off), 1.1e-6 of its own range and 2.4e-14 of the largest; every other coordinate
#: agrees to 5e-9 of its own range or better. 1e-6 is far above that round-off and far below any motion studied.
RANGE_REL_FLOOR = 1.0e-6


@dataclass(frozen=True)
class Metric:
    """One engine-vs-reference (or modelling) number with its tolerance and verdict.

    Attributes
    ----------
    case, model : str
    comparison : str
        ``engine:<engine>``, ``cross:<a>:<b>``, ``modelling``, ``method``, ``reduction`` or ``prediction``.
    analysis : str
        One of the metric families (:data:`comparison.pipeline.analyses.METRIC_FAMILIES`).
    name : str
        What is measured, in words.
    speed_kmh : float
        NaN for speed-independent metrics.
    value, tolerance : float
        ``value <= tolerance`` passes (NaN value: missing).
    unit : str
    verdict : {"pass", "fail", "missing", "exceeds", "n/a"}
    detail : str
        The numbers behind the value (e.g. both engines' bracket of a bifurcation).
    test, baseline : str
        Variant labels.
    """

    case: str
    model: str
    comparison: str
    analysis: str
    name: str
    speed_kmh: float
    value: float
    tolerance: float
    unit: str
    verdict: str
    detail: str
    test: str
    baseline: str


#: Verdicts. PASS: within tolerance; FAIL: an engine (or method) difference beyond it; MISSING: a task the
#: metric needs is absent or failed; EXCEEDS: a modelling difference (exact vs small-angle kinematics) beyond
#: its bound -- a property of the paper's model, not an error of either engine.
PASS, FAIL, MISSING, EXCEEDS = "pass", "fail", "missing", "exceeds"

#: Verdict of a metric shown for information only: a trajectory-wise distance between two runs of a chaotic
#: motion (positive MLE) grows like exp(MLE t) from round-off, so no tolerance on it can test an engine;
#: the regime and the MLE are compared instead.
NOT_APPLICABLE = "n/a"

#: Worst first: the verdict matrix shows a group's worst verdict.
VERDICT_ORDER = (FAIL, MISSING, EXCEEDS, PASS)


def verdict_of(value: float, tolerance: float, comparison: str = "engine") -> str:
    """PASS, FAIL or MISSING; a modelling difference beyond its bound is EXCEEDS instead of FAIL."""
    if value is None or not math.isfinite(value):
        return MISSING
    if value <= tolerance:
        return PASS
    return EXCEEDS if comparison == "modelling" else FAIL


def tolerance_of(comparison: str, key: str) -> float:
    """The tolerance of metric family ``key`` in ``comparison`` (a :attr:`Comparison.name`, or ``method``).

    An engine's error is bounded by its registry entry (:class:`comparison.pipeline.registry.EngineTolerances`);
    two engines under test, each within its bound of the baseline, are within the sum of their bounds of each
    other.
    """
    kind = comparison_kind(comparison)
    if kind in ("engine", "cross"):
        return sum(engine_spec(e).tolerances.of(key) for e in comparison_engines(comparison))
    return {"modelling": MODELLING_TOL, "method": METHOD_TOL}[kind][key]



# -- reading results ------------------------------------------------------------------------------


def ok_result(store: ResultStore, planned: PlannedTask | None, cls):
    """``cls.from_dict`` of a planned task's stored result, or None when absent or not ok."""
    entry = load(store, planned)
    if entry is None or not entry.ok:
        return None
    return cls.from_dict(entry.result)


def orbit_of(store: ResultStore, planned: PlannedTask | None) -> OrbitPoint | None:
    point = ok_result(store, planned, OrbitPoint)
    return point if point is not None and point.orbit.converged else None


def shot_without_orbit(store: ResultStore, planned: PlannedTask | None) -> bool:
    """The orbit task ran to the end and its shooting found no orbit (not: the task is absent or failed)."""
    point = ok_result(store, planned, OrbitPoint)
    return point is not None and not point.orbit.converged


#: Why an orbit metric is N/A where neither engine's shooting found a period-1 orbit.
NO_ORBIT_REASON = ("no period-1 orbit: the shooting of both ({test}, {base}) ran and found none at this speed "
                   "(the branch is lost, e.g. where the motion is chaotic); regime and MLE are compared instead")


def mle_for(
    plan: StudyPlan, store: ResultStore, case: str, model: str, v: Variant, speed: float,
    roles: tuple[str, ...] = ("lyap_tangent", "lyap_benettin"),
) -> LyapunovResult | None:
    """The system exponent at a speed: tangent-QR, else Benettin (of ``roles``), else Floquet of the shot orbit."""
    for role in roles:
        res = ok_result(store, plan.find(case, model, v, role, speed), LyapunovResult)
        if res is not None:
            return res
    point = orbit_of(store, plan.find(case, model, v, "orbit", speed))
    return mle_from_orbit(point.orbit) if point is not None else None


def regime_for(
    plan: StudyPlan, store: ResultStore, case: str, model: str, v: Variant, speed: float, role: str = "bf_short",
    mle_roles: tuple[str, ...] = ("lyap_tangent", "lyap_benettin"),
) -> RegimeResult | None:
    bf = ok_result(store, plan.find(case, model, v, role, speed), BruteForcePoint)
    if bf is None:
        return None
    return classify_brute_force(bf.brute, mle_for(plan, store, case, model, v, speed, mle_roles))


# -- difference measures --------------------------------------------------------------------------


def relative_max_difference(a: np.ndarray, b: np.ndarray, scale: np.ndarray) -> float:
    """``max_j max_t |a_tj - b_tj| / s_j`` over columns with ``scale_j > SIZE_FLOOR`` (NaN if none), with
    ``s_j = max(scale_j, RANGE_REL_FLOOR max_k scale_k)``."""
    a, b, scale = np.atleast_2d(a), np.atleast_2d(b), np.asarray(scale, dtype=float)
    if a.shape != b.shape or a.size == 0:
        return math.nan
    cols = scale > SIZE_FLOOR
    if not np.any(cols):
        return float(np.max(np.abs(a - b)))
    s = np.maximum(scale[cols], RANGE_REL_FLOOR * np.max(scale[cols]))
    return float(np.max(np.abs(a[:, cols] - b[:, cols]) / s))


def hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    """Hausdorff distance between two point sets (rows), Euclidean."""
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    return float(max(d.min(axis=1).max(), d.min(axis=0).max()))


def motion_scale(brute: BruteForceResult) -> np.ndarray:
    """Per-coordinate range of the sampled window (max - min of q - q_static) [m, rad]."""
    return 2.0 * brute_force_ranges(brute)


def bifurcation_brackets(orbits: list[tuple[float, OrbitResult | None]]) -> list[tuple[float, float, str]]:
    """Grid intervals where the number of multipliers outside the unit circle changes.

    ``orbits``: (speed km/h, orbit or None) in increasing speed. Returns
    ``(low, high, what)`` with ``what`` e.g. ``"0->2 outside"``; a failed
    shooting between two converged ones is skipped (its interval merges).
    The bracketing itself is :func:`comparison.dynamics.orbits.bracket_bifurcations`.
    """
    from comparison.dynamics.orbits import bracket_bifurcations, n_outside

    given = [(v, o) for v, o in orbits if o is not None]
    found = bracket_bifurcations([o for _, o in given])
    out: list[tuple[float, float, str]] = []
    for b in found:
        (low, o_low), (high, o_high) = given[b.index_low], given[b.index_high]
        out.append((low, high, f"{n_outside(o_low.multipliers)}->{n_outside(o_high.multipliers)} outside"))
    return out


# -- the metrics ----------------------------------------------------------------------------------


def compute_metrics(plan: StudyPlan, store: ResultStore) -> list[Metric]:
    """All metrics of a study, from the store alone (module docstring)."""
    out: list[Metric] = []
    c = plan.config
    for case in c.cases:
        for model in c.models_of(case.name):
            variants = c.variants_of(case.name, model)
            for comp in c.comparisons:
                if comp.test not in variants or comp.baseline not in variants:
                    continue
                one = _hunting_metrics if model in LATERAL_KINDS else _metrics_one
                out += one(plan, store, case.name, model, comp.name, comp.test, comp.baseline)
            if plan.select(case=case.name, model=model, variant=REF_EXACT, role="orbit_fd"):
                out += _fd_method_metrics(plan, store, case.name, model)
            if model in LATERAL_KINDS:
                out += _kink_method_metrics(plan, store, case.name, model)
            out += _prediction_metrics(plan, store, case.name, model)
        if case.name in c.cases_of_kind(FULL_KIND):
            out += _reduction_metrics(plan, store, case.name)
    return out


def _hunting_metrics(
    plan: StudyPlan, store: ResultStore, case: str, model: str, comparison: str, test: Variant, base: Variant
) -> list[Metric]:
    """A lateral kind's critical speeds (docs/analyses.md §11) of ``test`` against ``base``, relative: ``V_L``
    and its frequency, ``V_NL``, each ramp estimate; and whether both find the Hopf point sub- or supercritical."""
    rows: list[Metric] = []
    tol = tolerance_of(comparison, "critical_speed")

    def get(v: Variant) -> CriticalSpeeds | None:
        return ok_result(store, (plan.select(case=case, model=model, variant=v, role="hunting") or [None])[0],
                         CriticalSpeeds)

    a, b = get(test), get(base)

    def add(name: str, value: float, detail: str, tolerance: float = tol, unit: str = "-") -> None:
        rows.append(Metric(case, model, comparison, "critical_speeds", name, math.nan, float(value), tolerance, unit,
                           verdict_of(value, tolerance, comparison), detail, test.label, base.label))

    def relative(x: float, y: float) -> float:
        return abs(x - y) / abs(y) if math.isfinite(x) and math.isfinite(y) and y != 0.0 else math.nan

    def kmh(v: float) -> str:
        return f"{m_s_to_kmh(v):.6g} km/h" if math.isfinite(v) else "none"

    if a is None or b is None:
        for name in ("|dV_L| / V_L", "|dV_NL| / V_NL"):
            add(name, math.nan, "task missing or failed")
        return rows
    add("|dV_L| / V_L (linear critical speed)", relative(a.linear_critical_speed, b.linear_critical_speed),
        f"{kmh(a.linear_critical_speed)} against {kmh(b.linear_critical_speed)}")
    if a.hopf is not None and b.hopf is not None:
        add("|df| / f (frequency at V_L)", relative(a.hopf.frequency_hz, b.hopf.frequency_hz),
            f"{a.hopf.frequency_hz:.6g} Hz against {b.hopf.frequency_hz:.6g} Hz")
    add("|dV_NL| / V_NL (nonlinear critical speed)", relative(a.nonlinear_critical_speed, b.nonlinear_critical_speed),
        f"{kmh(a.nonlinear_critical_speed)} against {kmh(b.nonlinear_critical_speed)}")
    add("criticality of the Hopf point (0: the same)", float(a.subcritical != b.subcritical),
        f"{'sub' if a.subcritical else 'super'}critical against {'sub' if b.subcritical else 'super'}critical",
        tolerance=0.5)
    # each check cycle against the baseline's by the same integrator: an engine without event location against the
    # reference stepping across the kinks as it does, so that the difference is engine error (docs/analyses.md §11.4)
    checks_a, checks_b, located = _same_integrator_checks(a, b)
    checks_b = {round(c.speed, 9): c for c in checks_b}
    for ca in checks_a:
        cb = checks_b.get(round(ca.speed, 9))
        at = f" at {kmh(ca.speed)}"
        if cb is None or not (ca.converged and cb.converged):
            add(f"cycle{at} (period, shape, multipliers)", math.nan, "a check cycle missing or not converged")
            continue
        add(f"|dT| / T (hunting cycle{at})", relative(ca.period_s, cb.period_s),
            f"{ca.period_s:.8g} s against {cb.period_s:.8g} s", tolerance_of(comparison, "orbit"), "-")
        ptp_b = np.maximum(np.abs(cb.peak_to_peak), SIZE_FLOOR)
        add(f"max |d ptp| / ptp (hunting cycle{at}, every coordinate)",
            float(np.max(np.abs(ca.peak_to_peak - cb.peak_to_peak) / ptp_b)), "peak-to-peak of each state",
            tolerance_of(comparison, "orbit"), "of range")
        add(f"max |d mu| (hunting cycle{at}, nontrivial, matched)",
            match_multipliers(ca.nontrivial_multipliers, cb.nontrivial_multipliers),
            f"{ca.monodromy_method} against {cb.monodromy_method}, both {'locating' if located else 'stepping across'}"
            f" the kinks; "
            f"trivial multipliers off 1 by {ca.trivial_error:.2g} and {cb.trivial_error:.2g} (a monodromy's own "
            "accuracy: an integrator that steps across the flange's kinks is first-order there, docs/analyses.md "
            "§11.4)",
            tolerance_of(comparison, "floquet"), "-")
    ramps_b = {r.deceleration: r for r in b.ramps}
    for ra in a.ramps:
        rb = ramps_b.get(ra.deceleration)
        value = relative(ra.critical_speed, rb.critical_speed) if rb is not None else math.nan
        add(f"|dV_ramp| / V_ramp (ramp at {ra.deceleration:g} m/s^2)", value,
            f"{kmh(ra.critical_speed)} against {kmh(rb.critical_speed) if rb is not None else 'none'}")
    return rows


def _same_integrator_checks(a: CriticalSpeeds, b: CriticalSpeeds
                            ) -> tuple[tuple[CycleResult, ...], tuple[CycleResult, ...], bool]:
    """Two hunting results' check cycles by the same integrator, and whether it locates the kinks: the test's own
    against the baseline's by the test's integrator where the baseline has them, else the baseline's own against
    the test's by the baseline's (none where neither has the other's)."""
    checks_b = b.check_cycles_by(a.kinks_located)
    if checks_b is not None:
        return a.check_cycles, checks_b, a.kinks_located
    return a.check_cycles_by(b.kinks_located) or (), b.check_cycles, b.kinks_located


def _kink_method_metrics(plan: StudyPlan, store: ResultStore, case: str, model: str) -> list[Metric]:
    """What stepping across the flange's kinks costs the check cycles: reference/exact's RK4 without event location
    (an engine's integrator) against the same RK4 locating them, at the same step (docs/analyses.md §11.4).

    The bound is what the study asks of an engine (:class:`comparison.pipeline.registry.EngineTolerances`'
    defaults): a FAIL says that an integrator without event location does not resolve these cycles to an engine's
    accuracy at the study's step, whatever the engine.
    """
    r = ok_result(store, (plan.select(case=case, model=model, variant=REF_EXACT, role="hunting") or [None])[0],
                  CriticalSpeeds)
    if r is None or not r.kinks_located:
        return []
    limits = EngineTolerances()
    rows = []
    located = {round(c.speed, 9): c for c in r.check_cycles}
    for cs in r.unlocated_check_cycles:
        cl = located.get(round(cs.speed, 9))
        ok = cl is not None and cl.converged and cs.converged
        at = f"{m_s_to_kmh(cs.speed):.6g} km/h"
        for family, name, value, tol in (
            ("orbit", f"|dT| / T (hunting cycle at {at}, stepped vs located kinks)",
             abs(cs.period_s - cl.period_s) / cl.period_s if ok else math.nan, limits.orbit),
            ("floquet", f"max |d mu| (hunting cycle at {at}, nontrivial, stepped vs located kinks)",
             match_multipliers(cs.nontrivial_multipliers, cl.nontrivial_multipliers) if ok else math.nan,
             limits.floquet),
        ):
            detail = (f"reference/exact RK4 at the same step, {cs.monodromy_method} stepping across against "
                      f"{cl.monodromy_method} locating; trivial multipliers off 1 by {cs.trivial_error:.2g} and "
                      f"{cl.trivial_error:.2g}") if ok else "a check cycle missing or not converged"
            rows.append(Metric(case, model, "method", family, name, math.nan, float(value), tol, "-",
                               verdict_of(value, tol, "method"), detail, "reference/exact (kinks stepped across)",
                               "reference/exact (kinks located)"))
    return rows


def _fd_method_metrics(plan: StudyPlan, store: ResultStore, case: str, model: str) -> list[Metric]:
    """Reference/exact multipliers by central differences against the exact tangent, per speed."""
    rows = []
    for p in plan.select(case=case, model=model, variant=REF_EXACT, role="orbit_fd"):
        a = orbit_of(store, p)
        exact = plan.find(case, model, REF_EXACT, "orbit", p.speed_kmh)
        b = orbit_of(store, exact)
        if shot_without_orbit(store, p) and shot_without_orbit(store, exact):
            rows.append(Metric(case, model, "method", "floquet", "max |d mu| (FD-central vs exact tangent)",
                               p.speed_kmh, math.nan, math.inf, "-", NOT_APPLICABLE,
                               NO_ORBIT_REASON.format(test="fd-central", base="tangent"),
                               "reference/exact (fd-central)", "reference/exact (tangent)"))
            continue
        value = match_multipliers(a.orbit.multipliers, b.orbit.multipliers) if a and b else math.nan
        tol = METHOD_TOL["floquet"]
        detail = f"reference/exact, FD relative step {a.orbit.fd_rel_step:g}" if a else "task missing"
        steps = ok_result(store, plan.find(case, model, REF_EXACT, "fd_steps", p.speed_kmh), FdStepResult)
        if steps is not None and np.isfinite(steps.errors).any():
            # the measured accuracy of the method at this speed, step by step (the report's FD step table)
            detail += (f"; FD step study here: smallest error {np.nanmin(steps.errors):.2g} at step "
                       f"{steps.best_step:g}" + ("; the Hertz force's curvature is unbounded at lift-off"
                                                 if steps.min_contact_force_n <= 0.0 else ""))
        rows.append(Metric(case, model, "method", "floquet", "max |d mu| (FD-central vs exact tangent, matched)",
                           p.speed_kmh, float(value), tol, "-", verdict_of(value, tol), detail,
                           "reference/exact (fd-central)", "reference/exact (tangent)"))
    return rows


def _metrics_one(
    plan: StudyPlan, store: ResultStore, case: str, model: str, comparison: str, test: Variant, base: Variant
) -> list[Metric]:
    rows: list[Metric] = []
    nan = math.nan
    names = dof_names(model)

    def add(analysis: str, name: str, speed: float, value: float, tol: float, unit: str, detail: str = "") -> None:
        rows.append(Metric(case, model, comparison, analysis, name, speed, float(value), float(tol), unit,
                           verdict_of(value, tol, comparison), detail, test.label, base.label))

    def pair(role: str, speed: float, cls):
        return (ok_result(store, plan.find(case, model, test, role, speed), cls),
                ok_result(store, plan.find(case, model, base, role, speed), cls))

    # static and modes (speed-independent; one task each)
    sa, sb = (ok_result(store, (plan.select(case=case, model=model, variant=v, role="static") or [None])[0],
                        StaticModesResult) for v in (test, base))
    if sa is not None and sb is not None:
        scale = np.maximum(np.abs(sb.q), SIZE_FLOOR)
        add("static", "max |dq| / |q| (static displacements)", nan,
            relative_max_difference(sa.q[None], sb.q[None], scale), tolerance_of(comparison, "static"), "-")
        add("static", "max |dF| / F (static wheel loads)", nan,
            float(np.max(np.abs(sa.contact_forces - sb.contact_forces) / np.abs(sb.contact_forces))),
            tolerance_of(comparison, "static"), "-")
        add("modes", "max |df| / f (natural frequencies)", nan,
            float(np.max(np.abs(sa.frequencies_hz - sb.frequencies_hz) / sb.frequencies_hz)),
            tolerance_of(comparison, "modes_frequency"), "-")
        add("modes", "max |d zeta| (damping ratios)", nan, float(np.max(np.abs(sa.damping_ratios - sb.damping_ratios))),
            tolerance_of(comparison, "modes_damping"), "-")
    else:
        missing = "task missing or failed"
        add("static", "static equilibrium", nan, nan, tolerance_of(comparison, "static"), "-", missing)
        add("modes", "linear modes", nan, nan, tolerance_of(comparison, "modes_frequency"), "-", missing)

    # time histories: max over the recorded run, relative to each coordinate's range
    for p in plan.select(case=case, model=model, variant=base, role="signals"):
        if plan.find(case, model, test, "signals", p.speed_kmh) is None:
            continue  # the variant under test does not run this speed
        a = signals_of(load(store, plan.find(case, model, test, "signals", p.speed_kmh)))
        b = signals_of(load(store, p))
        value = nan
        tol = tolerance_of(comparison, "time_history")
        # two engines of the same equations start a round-off apart; other comparisons differ by their model
        chaotic = (regime_for(plan, store, case, model, base, p.speed_kmh)
                   if comparison_kind(comparison) in ("engine", "cross") else None)
        if chaotic is not None and chaotic.regime == "chaotic" and chaotic.mle_per_s > 0.0:
            # two runs that agree to round-off part at the MLE: point by point they are comparable only up to the
            # predictability horizon, after which the attractor statistics compare them
            horizon = math.log(tol / CHAOTIC_INITIAL_DIFFERENCE) / chaotic.mle_per_s
            if a is not None and b is not None and a.y.shape == b.y.shape and a.t.size and a.t[0] < horizon:
                keep = a.t < horizon
                qa, qb = a.y[keep, : len(names)], b.y[keep, : len(names)]
                value = relative_max_difference(qa, qb, peak_to_peak(b.y[:, : len(names)]))
                add("time_history", f"max_t |dq| / range(q), all coordinates, t < {horizon:.3g} s (the "
                    "predictability horizon)", p.speed_kmh, value, tol, "of range",
                    f"{base.label} is chaotic (MLE {chaotic.mle_per_s:.3g} 1/s): compared up to ln(tol / "
                    f"{CHAOTIC_INITIAL_DIFFERENCE:g}) / MLE = {horizon:.3g} s")
                continue
            start = f"starts at {a.t[0]:.3g} s" if a is not None and a.t.size else "is absent"
            rows.append(Metric(case, model, comparison, "time_history", "max_t |dq| / range(q) (chaotic: not "
                               "comparable point by point)", p.speed_kmh, nan, math.inf, "of range", NOT_APPLICABLE,
                               f"{base.label} is chaotic (MLE {chaotic.mle_per_s:.3g} 1/s): its predictability "
                               f"horizon ln(tol / {CHAOTIC_INITIAL_DIFFERENCE:g}) / MLE is {horizon:.3g} s and the "
                               f"record {start}; the attractor statistics compare the motion instead",
                               test.label, base.label))
            continue
        if a is not None and b is not None and a.y.shape == b.y.shape:
            qa, qb = a.y[:, : len(names)], b.y[:, : len(names)]
            value = relative_max_difference(qa, qb, peak_to_peak(qb))
        add("time_history", "max_t |dq| / range(q), all coordinates", p.speed_kmh, value, tol, "of range")

    # Poincare sets (short-transient brute force) and regimes
    for p in plan.select(case=case, model=model, variant=test, role="bf_short"):
        v = p.speed_kmh
        a, b = pair("bf_short", v, BruteForcePoint)
        value = nan
        if a is not None and b is not None:
            scale = float(np.linalg.norm(motion_scale(b.brute)))
            qa = a.brute.samples[:, : len(names)] - a.brute.q_static
            qb = b.brute.samples[:, : len(names)] - b.brute.q_static
            value = hausdorff(qa, qb) / max(scale, SIZE_FLOOR)
        chaotic = regime_for(plan, store, case, model, base, v)
        if chaotic is not None and chaotic.regime == "chaotic":
            rows.append(Metric(case, model, comparison, "poincare", "Hausdorff distance / motion size (chaotic: "
                               "information only)", v, float(value), math.inf, "of size", NOT_APPLICABLE,
                               f"{base.label} is chaotic (MLE {chaotic.mle_per_s:.3g} 1/s): trajectories diverge "
                               "from round-off; regime and MLE are compared instead", test.label, base.label))
        else:
            add("poincare", "Hausdorff distance / motion size", v, value, tolerance_of(comparison, "poincare"),
                "of size")
        # the same evidence for both (the Floquet exponent of each one's orbit): the engines run
        # different trajectory methods (Exudyn has no tangent), which must not decide the comparison
        ra = regime_for(plan, store, case, model, test, v, mle_roles=())
        rb = regime_for(plan, store, case, model, base, v, mle_roles=())
        if ra is not None and rb is not None:
            agree = ra.regime == rb.regime and ra.period == rb.period
            detail = f"{test.label}: {ra.regime} {ra.period or ''}; {base.label}: {rb.regime} {rb.period or ''}"
            add("regime", "regime and period agree (0 = yes)", v, 0.0 if agree else 1.0, 0.0, "-", detail)
        else:
            add("regime", "regime and period agree", v, nan, 0.0, "-", "task missing or failed")

    # orbits and Floquet multipliers
    series: dict[str, list[tuple[float, OrbitResult | None]]] = {test.label: [], base.label: []}
    absent: list[float] = []
    for p in plan.select(case=case, model=model, variant=test, role="orbit"):
        v = p.speed_kmh
        base_planned = plan.find(case, model, base, "orbit", v)
        # the engine's central-difference multipliers meet the reference's by the same method
        fd_planned = plan.find(case, model, base, "orbit_fd", v) if not same_monodromy(test, base) else None
        a = orbit_of(store, p)
        b = orbit_of(store, base_planned)
        series[test.label].append((v, a.orbit if a else None))
        series[base.label].append((v, b.orbit if b else None))
        # an orbit task absent or errored (not one that ran and found no orbit) leaves the brackets unknown
        absent += [v for planned, found in ((p, a), (base_planned, b))
                   if found is None and not shot_without_orbit(store, planned)]
        if shot_without_orbit(store, p) and shot_without_orbit(store, base_planned) and (
                fd_planned is None or shot_without_orbit(store, fd_planned)):
            reason = NO_ORBIT_REASON.format(test=test.label, base=base.label)
            for analysis, name in (("orbit", "max |dx*| / range (section point of the period-1 orbit)"),
                                   ("floquet", "max |d mu| (Floquet multipliers)"), ("mle", "|d MLE| (floquet)")):
                rows.append(Metric(case, model, comparison, analysis, name, v, math.nan, math.inf, "-",
                                   NOT_APPLICABLE, reason, test.label, base.label))
            continue
        value, fl = nan, nan
        fd_base = same_method_baseline(test, base, b, orbit_of(store, fd_planned))
        if a is not None and b is not None and b.profile is not None:
            n = len(names)
            value = relative_max_difference(
                a.orbit.poincare_state[None, :n], b.orbit.poincare_state[None, :n], b.profile.peak_to_peak
            )
        if a is not None and fd_base is not None:
            fl = match_multipliers(a.orbit.multipliers, fd_base.orbit.multipliers)
        add("orbit", "max |dx*| / range (section point of the period-1 orbit)", v, value,
            tolerance_of(comparison, "orbit"), "of range")
        add("floquet", "max |d mu| (Floquet multipliers, matched" + (", both FD-central)" if not has_exact_tangent(test)
                                                                     else ", both exact tangent)"),
            v, fl, tolerance_of(comparison, "floquet"), "-")
        la = mle_from_orbit(a.orbit) if a is not None else None
        lb = mle_from_orbit(fd_base.orbit) if fd_base is not None else None
        _add_mle(add, "floquet", v, la, lb)
        _add_criteria(add, v, "orbit", a.profile.criteria if a and a.profile else None,
                      b.profile.criteria if b and b.profile else None, comparison)

    # railway criteria of the rides on random track (the same stored profile under both)
    for p in plan.select(case=case, model=model, variant=test, role="ride"):
        ra, rb = pair("ride", p.speed_kmh, RideResult)
        a, b = (r.criteria if r else None for r in (ra, rb))
        floor = _floor_runs(plan, store, case, model, base, "ride", p.speed_kmh, RideResult)
        if floor is None or a is None or b is None:
            _add_criteria(add, p.speed_kmh, "ride", a, b, comparison)
            continue
        runs = [getattr(r, "criteria", None) for r in floor[1]]
        rows += _ride_criteria_vs_floor(case, model, comparison, test, base, p.speed_kmh, a, b,
                                        None if any(r is None for r in runs) else runs)

    # MLE by the trajectory methods, against their uncertainties
    for role in ("lyap_tangent", "lyap_benettin"):
        for p in plan.select(case=case, model=model, variant=test, role=role):
            if plan.find(case, model, base, role, p.speed_kmh) is None:
                continue  # the baseline does not run this method (e.g. Benettin on reference/paper)
            a, b = pair(role, p.speed_kmh, LyapunovResult)
            _add_mle(add, role.removeprefix("lyap_"), p.speed_kmh, a, b)

    rows += _statistics_metrics(plan, store, case, model, comparison, test, base)

    # bifurcation speeds (multiplier leaves the unit circle between grid speeds), both engines' brackets;
    # a case without orbits (random track: no period) has none to compare
    if not series[test.label]:
        return rows
    speeds_test = {v for v, _ in series[test.label]}
    base_series = [(v, o) for v, o in series[base.label] if v in speeds_test]
    br_a, br_b = bifurcation_brackets(series[test.label]), bifurcation_brackets(base_series)
    same = [(lo, hi) for lo, hi, _ in br_a] == [(lo, hi) for lo, hi, _ in br_b]
    detail = (f"{test.label}: {_fmt_brackets(br_a)}; {base.label}: {_fmt_brackets(br_b)} "
              f"(grid {', '.join(f'{v:g}' for v in sorted(speeds_test))} km/h)")
    if absent:
        detail = f"orbit task missing or failed at {', '.join(f'{v:g}' for v in sorted(set(absent)))} km/h; " + detail
    add("bifurcation_speeds", "same bracketing grid intervals (0 = yes)", nan,
        nan if absent else 0.0 if same else 1.0 if series[test.label] else nan, 0.0, "-", detail)
    return rows


def _floor_runs(plan: StudyPlan, store: ResultStore, case: str, model: str, base: Variant, role: str, speed: float,
                cls) -> tuple[Variant, list] | None:
    """The variant whose runs are the motion's noise floor at ``speed``, and those runs: its run of ``role`` and its
    runs from perturbed states (``<role>_floor``), each ``cls`` or None where missing or failed; None where no floor
    is planned.

    They are ``base``'s where it runs the floor (an engine against the reference), else reference/exact's: the
    floor is a property of the motion (how far runs from perturbed states part), which the baseline measures once
    for every comparison, so two engines under test are compared with the same spread as each is with the
    reference.
    """
    floor_role = f"{role}_floor"
    for variant in (base, REF_EXACT):
        floor = [q for q in plan.select(case=case, model=model, variant=variant, role=floor_role)
                 if math.isclose(q.speed_kmh, speed, abs_tol=1e-9)]
        if floor:
            return variant, [ok_result(store, q, cls) for q in (plan.find(case, model, variant, role, speed), *floor)]
    return None


PERIODIC_ATTRACTOR_REASON = ("the baseline's perturbed runs did not decorrelate: the attractor is periodic at this "
                             "speed, so the engines are compared point by point (orbit, Floquet) instead")


def _statistics_metrics(
    plan: StudyPlan, store: ResultStore, case: str, model: str, comparison: str, test: Variant, base: Variant
) -> list[Metric]:
    """At each speed of the test's ``invariants`` runs: its attractor's statistical invariants against the
    baseline's and the baseline's noise floor (:func:`comparison.dynamics.invariants.compare_invariants`).

    Where the floor's runs do not decorrelate (a periodic attractor: every run ends on one orbit) the cell is
    N/A with that reason; the point-by-point metrics decide there. Otherwise each invariant passes when it is
    "statistically indistinguishable" by the test the comparison states.
    """
    rows: list[Metric] = []
    for p in plan.select(case=case, model=model, variant=test, role="invariants"):
        v = p.speed_kmh
        a = ok_result(store, p, AttractorInvariants)
        b = ok_result(store, plan.find(case, model, base, "invariants", v), AttractorInvariants)
        floor_variant, runs = _floor_runs(plan, store, case, model, base, "invariants", v, AttractorInvariants) \
            or (None, [])
        if a is None or b is None or any(r is None for r in runs) or len(runs) < MIN_FLOOR_RUNS:
            rows.append(Metric(case, model, comparison, "statistics", "attractor invariants vs the noise floor", v,
                               math.nan, math.nan, "-", MISSING, "task missing or failed", test.label, base.label))
            continue
        floor = noise_floor(runs)
        la, lb = (mle_for(plan, store, case, model, x, v, roles=("lyap_benettin",)) for x in (test, base))
        both_mle = la is not None and lb is not None and la.method == lb.method == "benettin"
        # two engines under test meet in the reference's floor, measured in its scales (_floor_runs)
        cmp = compare_invariants(a, b, floor, test_mle=la if both_mle else None, baseline_mle=lb if both_mle else None,
                                 baseline_is_floor_run=floor_variant == base)
        for verdict in cmp.verdicts:
            name = f"{verdict.invariant} (statistical invariant, {floor.n_runs}-run noise floor)"
            if not floor.decorrelated:
                rows.append(Metric(case, model, comparison, "statistics", name, v, verdict.value, verdict.threshold,
                                   verdict.unit, NOT_APPLICABLE, PERIODIC_ATTRACTOR_REASON, test.label, base.label))
                continue
            ok = verdict.status.ok and verdict.indistinguishable
            rows.append(Metric(case, model, comparison, "statistics", name, v, verdict.value, verdict.threshold,
                               verdict.unit, PASS if ok else (FAIL if verdict.status.ok else MISSING),
                               f"{verdict.verdict}: {verdict.test}" + (f"; {verdict.message}" if verdict.message
                                                                      else ""), test.label, base.label))
    return rows


def _add_criteria(add, speed: float, source: str, a: RideCriteria | None, b: RideCriteria | None,
                  comparison: str) -> None:
    """Railway criteria of the same motion on two variants: Sperling at every floor point (relative) and dQ/Q0."""
    label = "orbit harmonics" if source == "orbit" else "ride record"
    if a is None or b is None:
        add("criteria", f"railway criteria ({label})", speed, math.nan, tolerance_of(comparison, "criteria"), "-",
            "task missing or failed")
        return
    d = criteria_difference(a, b)
    tol = tolerance_of(comparison, "criteria")
    add("criteria", f"max |d Wz| / Wz over the floor points ({label})", speed, d.sperling_rel,
        tol, "-", f"Wz {', '.join(f'{k} {w:.4g}' for k, w in b.sperling().items())} "
        f"({label}, baseline; relative to Wz or {SPERLING_JUST_NOTICEABLE:g}, whichever is larger)")
    add("criteria", f"max |d (dQ/Q0)| over the wheels ({label})", speed, d.unloading, tol,
        "-", f"max dQ/Q0 {b.max_unloading:.4g} (baseline)")


#: Sperling's comfort scale: Wz = 1 is "just noticeable" (2 clearly noticeable, ... 4 extremely unpleasant; Sperling
#: & Betzhold 1956, as tabulated in Garg & Dukkipati, Dynamics of Railway Vehicle Systems, 1984). A Wz difference is
#: taken relative to the baseline's Wz, or to this where that is smaller: relative accuracy of an imperceptible
#: index measures round-off, not the ride. Measured: on antiphase rails the full wagon's car body barely moves
#: vertically (Wz 0.03 at 100 km/h, floor accelerations ~1e-7 m/s^2 beside wheelset accelerations of m/s^2) and the
#: engines' orbit harmonics give Wz 4.9e-6 apart relative to it, 1.4e-7 absolute.
SPERLING_JUST_NOTICEABLE = 1.0


@dataclass(frozen=True)
class CriteriaDifference:
    """How far apart two motions' railway criteria are.

    Attributes
    ----------
    sperling_rel : float
        ``max |Wz_a - Wz_b| / max(|Wz_b|, SPERLING_JUST_NOTICEABLE)`` over the floor points [-].
    unloading : float
        ``max |(ΔQ/Q0)_a - (ΔQ/Q0)_b|`` over the wheels [-].
    """

    sperling_rel: float
    unloading: float


def criteria_difference(a: RideCriteria, b: RideCriteria) -> CriteriaDifference:
    """The difference of ``a``'s criteria from ``b``'s (``b`` the baseline: Wz relative to it, or to
    :data:`SPERLING_JUST_NOTICEABLE` where it is smaller)."""
    if a.sperling_wz.shape != b.sperling_wz.shape or a.unloading.shape != b.unloading.shape:
        raise ValueError("criteria: expected the same floor points and wheels in both motions")
    wz = np.abs(a.sperling_wz - b.sperling_wz) / np.maximum(np.abs(b.sperling_wz), SPERLING_JUST_NOTICEABLE)
    return CriteriaDifference(float(np.max(wz)), float(np.max(np.abs(a.unloading - b.unloading))))


def criteria_spread(runs: Sequence[RideCriteria]) -> CriteriaDifference:
    """The largest pairwise :func:`criteria_difference` among ``runs`` (>= 2), each criterion on its own: the
    noise floor of motions that differ by a perturbation only (FLOOR_FACTOR)."""
    if len(runs) < 2:
        raise ValueError(f"runs: expected at least 2 motions for a spread, got {len(runs)}")
    pairs = [criteria_difference(a, b) for i, b in enumerate(runs) for a in runs[i + 1:]]
    return CriteriaDifference(max(d.sperling_rel for d in pairs), max(d.unloading for d in pairs))


def _ride_criteria_vs_floor(case: str, model: str, comparison: str, test: Variant, base: Variant, speed: float,
                            a: RideCriteria, b: RideCriteria, runs: list[RideCriteria] | None) -> list[Metric]:
    """A ride's criteria against the baseline's, where the baseline also rode from perturbed states (``ride_floor``).

    Point by point first (the same profile, the same equations: the tolerance of ``_add_criteria``). Where that
    fails and the baseline's own runs differ by more than the tolerance, the motion diverges (wheels leaving the
    rail) and no two runs give the same record: the difference then passes when it is at most FLOOR_FACTOR times
    the largest pairwise difference among the baseline's runs, the test of the attractors' invariants
    (comparison.dynamics.invariants). Where the runs do not diverge, the point-by-point verdict stands.
    """
    tol = tolerance_of(comparison, "criteria")
    diff = criteria_difference(a, b)
    spread = criteria_spread(runs) if runs is not None else None
    rows = []
    for name, value, floor in (
        ("max |d Wz| / Wz over the floor points (ride record)", diff.sperling_rel,
         spread.sperling_rel if spread else math.nan),
        ("max |d (dQ/Q0)| over the wheels (ride record)", diff.unloading, spread.unloading if spread else math.nan),
    ):
        threshold, verdict = tol, verdict_of(value, tol, comparison)
        seen = (f"the baseline's {len(runs)} runs from perturbed states differ by up to {floor:.3g}"
                if runs is not None else "")
        if value <= tol:
            detail = f"point by point; {seen}" if seen else "point by point"
        elif runs is None:
            verdict, detail = MISSING, "beyond the point-by-point tolerance; noise-floor ride missing or failed"
        elif floor > tol:
            threshold = FLOOR_FACTOR * floor
            verdict = PASS if value <= threshold else FAIL
            detail = (f"{seen}: the motion diverges, so it is compared with that spread, {VERDICT_INDISTINGUISHABLE}"
                      f" when <= {FLOOR_FACTOR:g} x it" if verdict == PASS else
                      f"{seen}: the motion diverges, but the difference is over {FLOOR_FACTOR:g} x that spread")
        else:
            detail = f"point by point; {seen}, within the tolerance: the motion does not diverge"
        rows.append(Metric(case, model, comparison, "criteria", name, speed, float(value), float(threshold), "-",
                           verdict, detail + f" (Wz {', '.join(f'{k} {w:.4g}' for k, w in b.sperling().items())}, "
                           f"max dQ/Q0 {b.max_unloading:.4g}, baseline)", test.label, base.label))
    return rows


#: The planar model the full 3D wagon reduces to on identical rails.
REDUCED_KIND = "half"


def _reduction_metrics(plan: StudyPlan, store: ResultStore, case: str) -> list[Metric]:
    """The full 3D wagon on identical rails against the half model, per variant (docs/model.md §2.5).

    Same engine, same kinematics, so the differences are round-off: static state and wheel loads, the half
    model's natural frequencies among the full model's (the roll modes are extra), and at every speed both shoot
    an orbit the section point's planar coordinates, the largest roll, and the half model's Floquet multipliers
    among the full model's. Tolerances are the engine tolerances (they bound round-off and the engines' own
    numerical differentiation).
    """
    rows: list[Metric] = []
    c = plan.config
    if REDUCED_KIND not in c.models_of(case):
        return rows  # the study runs no half model to reduce to
    half_names, full_names = dof_names(REDUCED_KIND), dof_names(FULL_KIND)
    idx = [full_names.index(n) for n in half_names]
    roll = [i for i, n in enumerate(full_names) if n.endswith("_roll")]
    for v in c.variants_of(case, FULL_KIND):
        if v not in c.variants_of(case, REDUCED_KIND):
            continue

        def add(analysis: str, name: str, speed: float, value: float, key: str, unit: str, detail: str = "",
                v: Variant = v) -> None:
            tol = engine_spec(v.engine).tolerances.of(key)
            rows.append(Metric(case, FULL_KIND, "reduction", analysis, name, speed, float(value), tol, unit,
                               verdict_of(value, tol), detail, f"{v.label} {FULL_KIND}", f"{v.label} {REDUCED_KIND}"))

        sf, sh = (ok_result(store, (plan.select(case=case, model=m, variant=v, role="static") or [None])[0],
                            StaticModesResult) for m in (FULL_KIND, REDUCED_KIND))
        if sf is not None and sh is not None:
            scale = np.maximum(np.abs(sh.q), SIZE_FLOOR)
            add("static", "max |dq| / |q| (planar coordinates of the full model vs the half model)", math.nan,
                relative_max_difference(sf.q[None, idx], sh.q[None], scale), "static", "-",
                f"max |roll| {float(np.max(np.abs(sf.q[roll]))):.3g} rad")
            nearest = [float(np.min(np.abs(sf.frequencies_hz - f)) / f) for f in sh.frequencies_hz]
            add("modes", "max |df| / f (each half-model frequency to the nearest full-model one)", math.nan,
                max(nearest), "modes_frequency", "-",
                f"{sf.frequencies_hz.size - sh.frequencies_hz.size} extra (roll) modes in the full model")
        else:
            add("static", "static equilibrium", math.nan, math.nan, "static", "-", "task missing or failed")
        for p in plan.select(case=case, model=FULL_KIND, variant=v, role="orbit"):
            half = plan.find(case, REDUCED_KIND, v, "orbit", p.speed_kmh)
            if half is None:
                continue
            a, b = orbit_of(store, p), orbit_of(store, half)
            value, fl, detail = math.nan, math.nan, "task missing or failed"
            if a is not None and b is not None and b.profile is not None:
                n = len(full_names)
                value = relative_max_difference(a.orbit.poincare_state[None, :n][:, idx],
                                                b.orbit.poincare_state[None, : len(half_names)], b.profile.peak_to_peak)
                fl = max(float(np.min(np.abs(a.orbit.multipliers - mu))) for mu in b.orbit.multipliers)
                detail = f"max |roll| at the section {float(np.max(np.abs(a.orbit.poincare_state[roll]))):.3g} rad"
            add("orbit", "max |dx*| / range (planar section point, full vs half)", p.speed_kmh, value, "orbit",
                "of range", detail)
            add("floquet", "max |d mu| (each half-model multiplier to the nearest full-model one)", p.speed_kmh, fl,
                "floquet", "-")
    return rows


def _startup_limited_bands(check: BandComparison, modes: StaticModesResult | None, transient_s: float,
                           record_s: float) -> dict[int, str]:
    """Bands in which a linear mode started from rest still lacks more power, averaged over the record
    (linear_response.startup_deficit), than the band's standard error: there a deficit of the start could not
    be told from a disagreement, so the band is stated, not tested."""
    out: dict[int, str] = {}
    if modes is None:
        return out
    for i, (lo, hi) in enumerate(check.bands_hz):
        for f, zeta in zip(modes.frequencies_hz, modes.damping_ratios, strict=True):
            deficit = startup_deficit(zeta * 2.0 * math.pi * f, transient_s, record_s)
            if lo <= f < hi and deficit > check.relative_se[i]:
                out[i] = (f"{lo:g}-{hi:g} Hz not stationary (mode {f:.3g} Hz started from rest lacks "
                          f"{deficit:.2g} of its power over the record, more than the standard error "
                          f"{check.relative_se[i]:.2g})")
                break
    return out


def _prediction_metrics(plan: StudyPlan, store: ResultStore, case: str, model: str) -> list[Metric]:
    """Each variant's Welch PSD on random track against the linear prediction from the layout
    (comparison.dynamics.linear_response): band powers within BAND_SIGMAS standard errors, in every band where
    the start from rest is over (:func:`_startup_limited_bands`; the others are stated, not tested).

    Beyond it the verdict is EXCEEDS, not FAIL: the prediction is linear, and where the contacts open (the
    empty wagon) the wagon is not; the study measures by how much, a finding like a modelling difference.
    """
    rows = []
    for p in plan.select(case=case, model=model, role="ride"):
        r = ok_result(store, p, RideResult)
        check = r.band_check if r is not None else None
        if check is None or r.criteria is None:
            rows.append(Metric(case, model, "prediction", "psd", "band powers vs the linear prediction",
                               p.speed_kmh, math.nan, BAND_SIGMAS, "sigma", MISSING, "task missing or failed",
                               p.variant.label, "linear prediction (layout)"))
            continue
        modes = ok_result(store, (plan.select(case=case, model=model, variant=p.variant, role="static") or [None])[0],
                          StaticModesResult)
        skipped = _startup_limited_bands(check, modes, r.criteria.transient_s, r.criteria.record_s)
        tested = [i for i in range(check.z.size) if i not in skipped and check.predicted[i] > 0]
        worst = max((abs(float(check.z[i])) for i in tested), default=math.nan)
        bands = "; ".join(f"{lo:g}-{hi:g} Hz {m / q:.3g}x +- {se:.2g} (z {z:+.2g})" for (lo, hi), m, q, se, z in
                          zip(check.bands_hz, check.measured, check.predicted, check.relative_se, check.z,
                              strict=True) if q > 0)
        detail = f"measured / predicted: {bands}" + (f"; untested: {'; '.join(skipped.values())}" if skipped else "")
        rows.append(Metric(case, model, "prediction", "psd",
                           "max |z| of the band powers vs the linear prediction (stationary bands)", p.speed_kmh,
                           worst, BAND_SIGMAS, "sigma", PASS if worst <= BAND_SIGMAS else EXCEEDS, detail,
                           p.variant.label, "linear prediction (layout)"))
    return rows


def has_exact_tangent(v: Variant) -> bool:
    return engine_spec(v.engine).has_exact_tangent


def same_monodromy(test: Variant, base: Variant) -> bool:
    """Whether two variants' Floquet multipliers come from the same monodromy method (both exact tangents, or
    both central differences)."""
    return has_exact_tangent(test) == has_exact_tangent(base)


def same_method_baseline(test: Variant, base: Variant, exact: OrbitPoint | None,
                         fd: OrbitPoint | None) -> OrbitPoint | None:
    """The baseline orbit an engine's multipliers and Floquet exponent are compared with: the same monodromy method.

    ``exact`` is ``base``'s own orbit, ``fd`` its central-difference one. An engine without an exact tangent
    (Exudyn) has central-difference multipliers; against a baseline with one they meet the baseline's
    central-difference ones (``orbit_fd``): the FD method error cancels and is reported on its own (the
    ``method`` rows). Two engines of the same method meet directly. Across lift-off the FD method error is large
    (measured, 60 km/h, 30 mm, quarter: 7.4e-3 in mu at relative step 1e-6), and compared with the exact tangent
    it made the Floquet MLE cell fail by 4.9e-3 1/s.
    """
    return exact if same_monodromy(test, base) else fd


def _fmt_brackets(brackets: list[tuple[float, float, str]]) -> str:
    return "none" if not brackets else ", ".join(f"[{lo:g}, {hi:g}] km/h ({w})" for lo, hi, w in brackets)


def _add_mle(add, method: str, speed: float, a: LyapunovResult | None, b: LyapunovResult | None) -> None:
    if a is None or b is None or not (a.status.ok and b.status.ok):
        add("mle", f"|d MLE| ({method})", speed, math.nan, math.nan, "1/s", "task missing or failed")
        return
    sigma = math.hypot(_finite0(a.uncertainty_per_s), _finite0(b.uncertainty_per_s))
    tol = MLE_SIGMAS * sigma + MLE_FLOOR_PER_S
    add("mle", f"|d MLE| ({method}) vs 3 sigma + {MLE_FLOOR_PER_S:g}", speed, abs(a.mle_per_s - b.mle_per_s), tol,
        "1/s", f"{a.mle_per_s:.6g} +- {a.uncertainty_per_s:.2g} vs {b.mle_per_s:.6g} +- {b.uncertainty_per_s:.2g}")


def _finite0(x: float) -> float:
    return float(x) if math.isfinite(x) else 0.0


@dataclass(frozen=True)
class MatrixCell:
    """One cell of the verdict matrix: the worst verdict of a (case, model, comparison, analysis) group."""

    case: str
    model: str
    comparison: str
    analysis: str
    verdict: str
    n_pass: int
    n_total: int
    worst_ratio: float


def verdict_matrix(metrics: Iterable[Metric]) -> list[MatrixCell]:
    """Group metrics by (case, model, comparison, analysis); worst verdict first fail, then missing."""
    groups: dict[tuple[str, str, str, str], list[Metric]] = {}
    for m in metrics:
        groups.setdefault((m.case, m.model, m.comparison, m.analysis), []).append(m)
    cells = []
    for key, ms in groups.items():
        ms = [m for m in ms if m.verdict != NOT_APPLICABLE]
        if not ms:
            cells.append(MatrixCell(*key, NOT_APPLICABLE, 0, 0, math.nan))  # information only
            continue
        verdicts = [m.verdict for m in ms]
        worst = next(v for v in VERDICT_ORDER if v in verdicts)
        ratios = [m.value / m.tolerance if m.tolerance > 0 else (0.0 if m.value == 0 else math.inf)
                  for m in ms if math.isfinite(m.value) and math.isfinite(m.tolerance)]
        cells.append(MatrixCell(*key, worst, verdicts.count(PASS), len(ms), max(ratios) if ratios else math.nan))
    return cells


#: Votes of :func:`vote_matrix`.
ALL_AGREE, ALL_DIFFER, UNDECIDED = "all agree", "all differ", "undecided"


@dataclass(frozen=True)
class VoteCell:
    """Which implementation departs in one (case, model, analysis) group, by the votes of all of them.

    Attributes
    ----------
    case, model, analysis : str
    vote : str
        ``"<name> departs"`` (the baseline's engine name included), :data:`ALL_AGREE`, :data:`ALL_DIFFER`,
        :data:`NOT_APPLICABLE` (no pair has anything to test) or :data:`UNDECIDED` (a pair with no verdict, or
        no single departure).
    detail : str
        Each pair's verdict.
    """

    case: str
    model: str
    analysis: str
    vote: str
    detail: str


def vote_matrix(cells: Iterable[MatrixCell], baseline: str, engines: Sequence[str]) -> list[VoteCell]:
    """Attribute each group's disagreement by vote, where two or more engines are under test.

    The voters are the ``baseline`` engine and ``engines``; a pair agrees where its verdict-matrix cell
    (``engine:<e>`` against the baseline, ``cross:<a>:<b>`` between two engines under test) is PASS and
    differs where it is FAIL. One voter departs when every pair without it agrees and every pair with it
    differs: with three voters, the one that the two others outvote. A pair with another verdict (MISSING,
    N/A) leaves the group :data:`UNDECIDED`, as does a pattern with no single departure.
    """
    if len(engines) < 2:
        return []
    voters = (baseline, *engines)
    pair_names = {frozenset((baseline, e)): engine_comparison(e) for e in engines}
    pair_names |= {frozenset((a, b)): cross_comparison(a, b) for i, a in enumerate(engines) for b in engines[i + 1:]}
    by: dict[tuple[str, str, str], dict[str, str]] = {}
    for c in cells:
        if c.comparison in pair_names.values():
            by.setdefault((c.case, c.model, c.analysis), {})[c.comparison] = c.verdict
    out = []
    for (case, model, analysis), verdicts in by.items():
        agree = {pair: {PASS: True, FAIL: False}.get(verdicts.get(name, MISSING))
                 for pair, name in pair_names.items()}
        detail = "; ".join(f"{name} {verdicts.get(name, 'absent')}" for name in pair_names.values())
        if all(verdicts.get(name) == NOT_APPLICABLE for name in pair_names.values()):
            vote = NOT_APPLICABLE  # nothing to test in any pair (a chaotic motion, or no orbit exists)
        elif any(a is None for a in agree.values()):
            vote = UNDECIDED
        elif all(agree.values()):
            vote = ALL_AGREE
        elif not any(agree.values()):
            vote = ALL_DIFFER
        else:
            departs = [v for v in voters
                       if all(agree[p] is (v not in p) for p in agree)]
            vote = f"{departs[0]} departs" if len(departs) == 1 else UNDECIDED
        out.append(VoteCell(case, model, analysis, vote, detail))
    return out
