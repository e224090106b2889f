"""Statistical invariants of a motion, and their comparison against a measured noise floor (docs/analyses.md §8.4).

At a chaotic speed there is no period-1 orbit, and two engines (or two runs of one engine from states
1e-6 apart) cannot agree point by point: a difference of 1e-14 grows by ``e`` every ``1 / lambda``
seconds (``lambda T ~ 2`` per forcing period at 160 km/h, ``empty-wagon-large-irregularity``, quarter
model, measured). What two correct integrations of one attractor share is its statistics, so the engines
are compared by **invariants** of one long run each (:func:`attractor_invariants`):

* the **Poincaré set**: the stroboscopic samples ``x(t_first + n T)``, ``n = 0 .. n_periods - 1``, of every
  state coordinate after a stated transient (``docs/analyses.md §2``, §4), compared as distributions by the
  energy distance (:func:`energy_distance`);
* the **contact-loss fraction** of each wheel: the fraction of ``samples_per_period`` equally spaced dense
  samples per period over the window with zero wheel-rail force (``docs/analyses.md §7``);
* the **extent**: the per-coordinate half-range of the Poincaré set
  (:func:`comparison.dynamics.regimes.half_ranges`, the study's one measure of a motion's size);
* optionally the **Benettin MLE** with its standard error (``docs/analyses.md §5``), from a
  :class:`~comparison.dynamics.results.LyapunovResult` computed along the same run.

**The noise floor** (:func:`noise_floor`) is what the invariants of one engine scatter by when only the
initial state changes: ``K >= 3`` runs of the baseline engine, run ``k`` perturbed by
``perturbation_rel`` of the motion's per-coordinate half-range along its own deterministic generic
direction (run 0 unperturbed: the baseline). The pairwise differences of their invariants are the
distribution a correct second engine's differences from the baseline must come from.

**The test** (:func:`compare_invariants`), per invariant, of a test run (e.g. Exudyn) against the
baseline: its difference must not exceed :data:`FLOOR_FACTOR` times the largest pairwise difference of
the floor; for the MLE, ``|difference| <= MLE_SIGMAS x`` the combined standard error. Why not a
permutation test's p-value: the samples along one chaotic trajectory are correlated (consecutive
Poincaré points are one map iteration apart), so permuting them as if independent understates the
null's spread and rejects correct engines (anti-conservative). The floor measures the null spread
directly, correlation included, from independent whole runs; only the number of runs ``K`` is small,
which the factor accounts for (:data:`FLOOR_FACTOR`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy.spatial.distance import cdist

from comparison.dynamics.orbits import first_periodic_section, start_state
from comparison.dynamics.regimes import DEFAULT_CLUSTER_TOL_REL, coordinate_scales, half_ranges, scaled_distance
from comparison.dynamics.results import AnalysisResult, LyapunovResult
from comparison.dynamics.signals import contact_loss_fraction
from wagon.model import Model, Status, check_speed

#: Default transient [forcing periods] before the first Poincaré sample. The perturbation is applied
#: after its first half, so the second half must let a perturbation of DEFAULT_PERTURBATION_REL grow to
#: the attractor's size: ln(1e6) = 14 e-folds take 7 periods at 160 km/h and 15-17 at 180 km/h
#: (Benettin lambda T = 2.0-2.1 and 0.8-0.9, empty-wagon-large-irregularity, quarter, measured); 100 periods
#: after the perturbation leave a margin of 6 and more.
DEFAULT_TRANSIENT_PERIODS = 200

#: Default Poincaré points per run. With 400, the floor's energy distances are 0.075-0.10 at 160 km/h and
#: 0.055-0.086 at 180 km/h, and they shrink about as 1/sqrt(n) (0.054-0.070 with 800 points at 160 km/h)
#: (empty-wagon-large-irregularity, quarter, reference/exact, K = 5, measured). A run of 200 + 400 periods
#: takes ~1 s on the reference and ~11 s on Exudyn (2430 RK4 steps per period at h = 1e-4 s).
DEFAULT_N_PERIODS = 400

#: Default dense samples per forcing period for the contact-loss fraction (as the brute-force columns,
#: comparison.dynamics.bifurcation): one sample resolves 1/64 of a period; over 400 periods the fraction's
#: sampling error is far below its chaotic scatter.
DEFAULT_SAMPLES_PER_PERIOD = 64

#: Default relative size of the perturbation of a noise-floor run: 1e-6 of each coordinate's half-range,
#: far above the integrators' round-off (~1e-14 of the state) so that the runs differ by the perturbation,
#: not by rounding, and far below anything that moves the attractor itself.
DEFAULT_PERTURBATION_REL = 1.0e-6

#: Seed of the deterministic perturbation directions: direction ``k`` is a normalised standard normal
#: vector of ``numpy.random.default_rng((PERTURBATION_SEED, k))``, generic (not along a coordinate or a
#: mode) and the same on every run and machine.
PERTURBATION_SEED = 20_260_015

#: Runs of a noise floor (at least 3, so that there are three pairs to take a largest of).
MIN_FLOOR_RUNS = 3

#: A test difference is "within the floor" when it is at most this factor times the floor's largest pairwise
#: difference. The floor's largest difference is the maximum of only K (K - 1) / 2 pairs, so a run of the
#: same distribution exceeds it by chance: for a scalar Gaussian invariant the probability that
#: ``|x_test - x_baseline| > c max_{i<j} |x_i - x_j|`` is 29 % at c = 1 with K = 3, and at c = 2 it is
#: 8.9 % (K = 3), 3.4 % (K = 4), 1.5 % (K = 5), 0.7 % (K = 6) (Monte Carlo, 2e5 draws). The energy
#: distance, a square root of a V-statistic with many positive terms, scatters less than a half-normal
#: difference, so these rates bound it. Hence c = 2 with K >= 5 runs: a false "distinguishable" below
#: 2 %, while a difference twice the largest seen between correct runs is a finding.
FLOOR_FACTOR = 2.0

#: The MLE test: ``|lambda_test - lambda_baseline| <= MLE_SIGMAS sqrt(se_test^2 + se_baseline^2)``, the
#: standard errors being those of the block means (comparison.dynamics.lyapunov), ~0.3 % two-sided for a
#: Gaussian difference.
MLE_SIGMAS = 3.0

#: Two runs have decorrelated when their first Poincaré points are at least the regime classifier's
#: cluster radius apart in the normalised measure (comparison.dynamics.regimes.DEFAULT_CLUSTER_TOL_REL):
#: they are then "distinct points" in the study's one sense. Runs that have not (a periodic attractor
#: every run converges to, or too short a transient after the perturbation) measure no chaotic scatter,
#: and the floor says so.
DECORRELATED_MIN_SEPARATION = DEFAULT_CLUSTER_TOL_REL

VERDICT_INDISTINGUISHABLE = "statistically indistinguishable"
VERDICT_DISTINGUISHABLE = "distinguishable"

#: The invariants a comparison gives a verdict for, in order.
INVARIANTS = ("poincare_energy_distance", "contact_loss_fraction", "extent", "mle")


# ---------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class AttractorInvariants(AnalysisResult):
    """The invariants of one long run at one speed (module docstring).

    Attributes
    ----------
    speed : float
        [m/s].
    period_s : float
        Forcing period ``T`` [s].
    state_names : tuple of str
    transient_periods : int
        Forcing periods from the start to the first Poincaré sample (the first section with every wheel on
        the irregularity after the stated transient).
    n_periods : int
        Poincaré points (one per forcing period) of the window.
    samples_per_period : int
        Dense samples per period of the contact-loss fraction.
    perturbation_index : int
        0: unperturbed; ``k >= 1``: perturbed along direction ``k`` (:func:`perturbation_direction`).
    perturbation_rel : float
        Size of the perturbation relative to each coordinate's half-range [-] (0 when unperturbed).
    perturbation_time_s : float
        Section time of the perturbation [s]: after the first half of the transient.
    perturbation : ndarray, shape (2 n_dof,)
        The state change applied [SI] (zeros when unperturbed).
    poincare_times_s : ndarray, shape (n_periods,)
        ``t_first + n T`` [s].
    poincare_states : ndarray, shape (n_periods, 2 n_dof)
        The Poincaré set: states at those times [SI].
    contact_loss_fraction : ndarray, shape (n_wheels,)
        Fraction of the window's dense samples with zero wheel-rail force, per wheel [-].
    extent : ndarray, shape (2 n_dof,)
        Per-coordinate half-range of the Poincaré set [SI].
    end_state : ndarray, shape (2 n_dof,)
        State at ``end_time_s``, a section: seeds a following analysis (e.g. Benettin along this run).
    end_time_s : float
        [s].
    status : Status
    message : str
    """

    result_type: ClassVar[str] = "attractor_invariants"

    speed: float
    period_s: float
    state_names: tuple[str, ...]
    transient_periods: int
    n_periods: int
    samples_per_period: int
    perturbation_index: int
    perturbation_rel: float
    perturbation_time_s: float
    perturbation: np.ndarray
    poincare_times_s: np.ndarray
    poincare_states: np.ndarray
    contact_loss_fraction: np.ndarray
    extent: np.ndarray
    end_state: np.ndarray
    end_time_s: float
    status: Status
    message: str = ""


@dataclass(frozen=True, eq=False)
class NoiseFloor(AnalysisResult):
    """Pairwise differences of the invariants of ``n_runs`` baseline runs from perturbed initial states.

    Pair ``p`` compares runs ``pair_first[p] < pair_second[p]``; run 0 is the baseline whose Poincaré set's
    half-ranges scale every coordinate (``scales``).

    Attributes
    ----------
    speed : float
        [m/s].
    n_runs : int
        ``K``.
    perturbation_rel : ndarray, shape (K,)
        Each run's relative perturbation [-].
    scales : ndarray, shape (2 n_dof,)
        ``coordinate_scales(baseline.extent)`` [SI].
    pair_first, pair_second : ndarray of int, shape (K (K - 1) / 2,)
    poincare_energy_distance : ndarray, shape (n_pairs,)
        :func:`energy_distance` of the two Poincaré sets in scaled coordinates [-].
    contact_loss_fraction : ndarray, shape (n_pairs,)
        Largest over the wheels of ``|f_a - f_b|`` [-].
    extent : ndarray, shape (n_pairs,)
        Largest over the coordinates of ``|e_a,j - e_b,j| / scales_j`` [-].
    mle_difference_per_s : ndarray, shape (n_pairs,)
        ``|lambda_a - lambda_b|`` [1/s] (empty when no exponents were given).
    mle_combined_se_per_s : ndarray, shape (n_pairs,)
        ``sqrt(se_a^2 + se_b^2)`` [1/s] (empty when no exponents were given).
    start_separation : ndarray, shape (n_pairs,)
        :func:`comparison.dynamics.regimes.scaled_distance` of the two runs' first Poincaré points [-].
    decorrelated : bool
        Every ``start_separation >= DECORRELATED_MIN_SEPARATION``: the runs sample the attractor
        independently, so the floor measures its chaotic scatter.
    status : Status
        The first failure among the runs (or exponents), else SUCCESS.
    message : str
    """

    result_type: ClassVar[str] = "invariants_noise_floor"

    speed: float
    n_runs: int
    perturbation_rel: np.ndarray
    scales: np.ndarray
    pair_first: np.ndarray
    pair_second: np.ndarray
    poincare_energy_distance: np.ndarray
    contact_loss_fraction: np.ndarray
    extent: np.ndarray
    mle_difference_per_s: np.ndarray
    mle_combined_se_per_s: np.ndarray
    start_separation: np.ndarray
    decorrelated: bool
    status: Status
    message: str = ""


@dataclass(frozen=True, eq=False)
class InvariantVerdict(AnalysisResult):
    """One invariant of a test run against the baseline and the noise floor.

    Attributes
    ----------
    invariant : str
        One of :data:`INVARIANTS`.
    value : float
        The test run's difference from the baseline, in ``unit`` (NaN when not computable).
    floor_max, floor_median : float
        Largest and median pairwise difference of the noise floor, in ``unit`` (for the MLE: of
        ``|lambda_a - lambda_b|``).
    threshold : float
        ``value`` must not exceed this, in ``unit``.
    unit : str
    test : str
        The test in words, with its numbers.
    indistinguishable : bool
        ``value <= threshold`` (False when either is NaN).
    status : Status
        SUCCESS when ``value`` and ``threshold`` are numbers; else the first failure among the inputs
        (SOLVER_FAILURE when they did not fail but gave no number).
    message : str
    """

    result_type: ClassVar[str] = "invariant_verdict"

    invariant: str
    value: float
    floor_max: float
    floor_median: float
    threshold: float
    unit: str
    test: str
    indistinguishable: bool
    status: Status
    message: str = ""

    @property
    def verdict(self) -> str:
        """``"statistically indistinguishable"`` or ``"distinguishable"``."""
        return VERDICT_INDISTINGUISHABLE if self.indistinguishable else VERDICT_DISTINGUISHABLE


@dataclass(frozen=True, eq=False)
class InvariantComparison(AnalysisResult):
    """A test run's invariants against a baseline run and the baseline engine's noise floor.

    Attributes
    ----------
    speed : float
        [m/s].
    verdicts : tuple of InvariantVerdict
        In the order of :data:`INVARIANTS` (the MLE only when exponents were given).
    indistinguishable : bool
        Every verdict is "statistically indistinguishable".
    floor_factor : float
        :data:`FLOOR_FACTOR` used.
    mle_sigmas : float
        :data:`MLE_SIGMAS` used.
    floor_decorrelated : bool
        The floor's runs decorrelated (:attr:`NoiseFloor.decorrelated`); when False the floor measured no
        chaotic scatter (a periodic attractor, or too short a transient) and ``message`` says so.
    status : Status
        The first failure among the test run, the baseline and the floor, else SUCCESS.
    message : str
    """

    result_type: ClassVar[str] = "invariant_comparison"

    speed: float
    verdicts: tuple[InvariantVerdict, ...]
    indistinguishable: bool
    floor_factor: float
    mle_sigmas: float
    floor_decorrelated: bool
    status: Status
    message: str = ""

    @property
    def verdict(self) -> str:
        """``"statistically indistinguishable"`` when every invariant is, else ``"distinguishable"``."""
        return VERDICT_INDISTINGUISHABLE if self.indistinguishable else VERDICT_DISTINGUISHABLE


# ---------------------------------------------------------------------------
# Distances
# ---------------------------------------------------------------------------


def energy_distance(a: np.ndarray, b: np.ndarray, scales: np.ndarray | None = None) -> float:
    """Energy distance of two point sets as samples of distributions, each coordinate scaled.

    With ``X`` the rows of ``a / scales`` (n of them) and ``Y`` those of ``b / scales`` (m),

        D(X, Y) = sqrt( 2/(n m) sum_ij |x_i - y_j| - 1/n^2 sum_ij |x_i - x_j| - 1/m^2 sum_ij |y_i - y_j| ),

    ``|.|`` the Euclidean norm (the V-statistic of the energy distance ``2 E|X - Y| - E|X - X'| - E|Y - Y'|``
    of Székely & Rizzo, "Energy statistics: A class of statistics based on distances", J. Stat. Plan.
    Inference 143 (2013) 1249-1272, eqs. 2.1 and 4.1; the square root as in ``scipy.stats.energy_distance``,
    which computes the same in 1-D). The population value is zero if and only if the two distributions
    are equal (ibid., Prop. 1), and the V-statistic of a set with itself is exactly 0.

    Why the energy distance: it compares distributions of any dimension directly from pairwise
    distances (``scipy.spatial.distance.cdist``), without binning or a choice of bandwidth, so the whole
    Poincaré set of all ``2 n_dof`` coordinates is compared at once. The Wasserstein distance in scipy
    (``scipy.stats.wasserstein_distance``) is one-dimensional only: per coordinate it would miss
    differences in how the coordinates move together. The Euclidean norm, not the study's max-norm
    (:func:`comparison.dynamics.regimes.scaled_distance`), because the energy distance characterises
    equality of distributions for metrics of strong negative type, which the Euclidean norm is and the
    max-norm in three or more dimensions is not (Lyons, "Distance covariance in metric spaces", Ann.
    Probab. 41 (2013) 3284-3305).

    Parameters
    ----------
    a : ndarray, shape (n, k)
    b : ndarray, shape (m, k)
        Points [SI], e.g. Poincaré sets.
    scales : ndarray, shape (k,), optional
        Per-coordinate scales [SI]; default ``coordinate_scales(half_ranges(vstack(a, b)))``, the pooled
        half-ranges floored at ``comparison.dynamics.regimes.DEFAULT_ABS_SIZE_FLOOR``. Compare several
        pairs with one common ``scales`` (the floor's).

    Returns
    -------
    float
        Dimensionless, in units of the scales (0.01: one percent of the half-range); NaN for an empty set.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"a, b: expected point sets (n, k) and (m, k), got shapes {a.shape} and {b.shape}")
    if a.shape[0] == 0 or b.shape[0] == 0:
        return math.nan
    if scales is None:
        scales = coordinate_scales(half_ranges(np.vstack([a, b])))
    scales = np.asarray(scales, dtype=float)
    xa, xb = a / scales, b / scales
    e2 = 2.0 * cdist(xa, xb).mean() - cdist(xa, xa).mean() - cdist(xb, xb).mean()
    # the V-statistic is >= 0 (negative type of the Euclidean norm); round-off can take 0 just below
    return math.sqrt(max(e2, 0.0))


def perturbation_direction(n: int, index: int) -> np.ndarray:
    """Unit direction ``index >= 1`` of the noise-floor perturbations, shape (n,); deterministic and generic.

    A standard normal vector of ``numpy.random.default_rng((PERTURBATION_SEED, index))``, normalised to
    Euclidean norm 1: directions of different indices differ, none lies along a coordinate, and each is the
    same on every run.
    """
    if index < 1:
        raise ValueError(f"perturbation index: expected an integer >= 1, got {index!r}")
    u = np.random.default_rng((PERTURBATION_SEED, int(index))).standard_normal(n)
    return u / np.linalg.norm(u)


def perturbation(samples: np.ndarray, index: int, rel: float) -> np.ndarray:
    """The noise floor's perturbation ``rel * s * u_index`` of a state, shape (k,) [SI].

    ``s`` = :func:`comparison.dynamics.regimes.coordinate_scales` of the half-ranges of ``samples`` (n, k), the
    motion so far; ``u_index`` = :func:`perturbation_direction`. Each coordinate moves by at most ``rel`` of its
    half-range, so runs perturbed along different directions start equally close to the unperturbed one.
    """
    return rel * coordinate_scales(half_ranges(samples)) * perturbation_direction(samples.shape[1], index)


# ---------------------------------------------------------------------------
# One run's invariants
# ---------------------------------------------------------------------------


def attractor_invariants(
    model: Model,
    speed_m_s: float,
    y0: np.ndarray | None = None,
    *,
    t0: float | None = None,
    transient_periods: int = DEFAULT_TRANSIENT_PERIODS,
    n_periods: int = DEFAULT_N_PERIODS,
    samples_per_period: int = DEFAULT_SAMPLES_PER_PERIOD,
    perturbation_index: int = 0,
    perturbation_rel: float = DEFAULT_PERTURBATION_REL,
) -> AttractorInvariants:
    """Invariants of one long run: Poincaré set, contact-loss fraction per wheel, extent.

    The run, from ``y0`` at ``t0`` (:func:`comparison.dynamics.orbits.start_state`: static equilibrium at
    ``t = 0`` by default, a section state when only ``y0`` is given):

    1. the first half of the transient, to the section ``t_p`` after ``transient_periods // 2`` periods,
       densely sampled (``samples_per_period`` per period): its per-coordinate half-ranges ``r`` are the
       motion's scale;
    2. at ``t_p``, run ``k = perturbation_index >= 1`` is perturbed: ``x += perturbation_rel * s * u_k``,
       ``s = coordinate_scales(r)``, ``u_k`` = :func:`perturbation_direction` (each coordinate moves by at
       most ``perturbation_rel`` of its half-range); run 0 is not. Every run integrates step 1 alike, so
       runs of one model differ by the perturbation only;
    3. the rest of the transient, to the first section ``t_first >= t + transient_periods T`` with every
       wheel on the irregularity;
    4. the window: ``n_periods`` periods from ``t_first`` with ``samples_per_period`` dense samples per
       period; the Poincaré set is every ``samples_per_period``-th sample (``t_first + n T``), the contact-loss
       fraction that of the dense samples (:func:`comparison.dynamics.signals.contact_loss_fraction`), the
       extent the half-ranges of the Poincaré set (:func:`comparison.dynamics.regimes.half_ranges`).

    Parameters
    ----------
    model : Model
    speed_m_s : float
        [m/s].
    y0 : ndarray, shape (2 n_dof,), optional
    t0 : float, optional
        [s].
    transient_periods : int
        Forcing periods before the window (>= 2 when perturbed: half before the perturbation, half after).
    n_periods : int
        Poincaré points (>= 1).
    samples_per_period : int
        Dense samples per period (>= 1).
    perturbation_index : int
        0 (unperturbed) or the direction ``k >= 1``.
    perturbation_rel : float
        Relative size of the perturbation (> 0; ignored when unperturbed).

    Returns
    -------
    AttractorInvariants
        On an integration failure: its status and message, empty sets and NaN fractions.

    Raises
    ------
    wagon.track.AperiodicForcingError
        A ``ValueError``: the model's track has no period (``model.track.period(V)`` is ``None``), so there
        is no Poincaré set (:func:`comparison.dynamics.orbits.first_periodic_section`).
    """
    speed = check_speed(speed_m_s)
    if n_periods < 1 or samples_per_period < 1 or transient_periods < 0:
        raise ValueError(
            "n_periods, samples_per_period: expected integers >= 1; transient_periods: expected an integer >= 0"
        )
    if perturbation_index < 0:
        raise ValueError(f"perturbation_index: expected 0 (unperturbed) or >= 1, got {perturbation_index!r}")
    perturbed = perturbation_index > 0
    if perturbed and not (perturbation_rel > 0.0 and math.isfinite(perturbation_rel)):
        raise ValueError(f"perturbation_rel: expected a positive finite number, got {perturbation_rel!r}")
    if perturbed and transient_periods < 2:
        raise ValueError("transient_periods: a perturbed run needs >= 2 (half before the perturbation, half after)")
    # the forcing's period from the model's own track (model.track.period), and its first periodic section
    T, n0 = first_periodic_section(model, speed)
    y, t = start_state(model, speed, y0, t0)
    n_state = 2 * model.n_dof
    spp = int(samples_per_period)
    # sections: the perturbation after half the transient, the window's start after all of it
    k_pert = int(math.ceil((t + (transient_periods // 2) * T) / T - 1e-9))
    k_first = max(n0, int(math.ceil((t + transient_periods * T) / T - 1e-9)), k_pert)
    t_pert, t_first = k_pert * T, k_first * T
    rel = float(perturbation_rel) if perturbed else 0.0
    dy = np.zeros(n_state)

    def result(status: Status, message: str, **window) -> AttractorInvariants:
        empty = dict(
            poincare_times_s=np.zeros(0), poincare_states=np.zeros((0, n_state)),
            contact_loss_fraction=np.full(model.n_wheels, np.nan), extent=np.full(n_state, np.nan),
            end_state=np.full(n_state, np.nan), end_time_s=math.nan,
        )
        empty.update(window)
        return AttractorInvariants(
            speed=speed, period_s=T, state_names=tuple(model.state_names),
            transient_periods=int(round((t_first - t) / T)), n_periods=int(n_periods), samples_per_period=spp,
            perturbation_index=int(perturbation_index), perturbation_rel=rel, perturbation_time_s=t_pert,
            perturbation=dy, status=status, message=message, **empty,
        )

    # 1. first half of the transient, densely sampled: the motion's scale (and the same path for every run)
    x = y
    if t_pert > t:  # always so when perturbed (transient_periods >= 2)
        n_dense = max(1, int(round((t_pert - t) / T * spp)))
        traj = model.simulate(y, np.linspace(t, t_pert, n_dense + 1), speed, t0=t)
        if not traj.status.ok:
            return result(traj.status, f"transient: {traj.message}")
        x = traj.y[-1]
        # 2. the perturbation, relative to the motion's scale over the first half of the transient
        if perturbed:
            dy = perturbation(traj.y, perturbation_index, rel)
        x = x + dy
    # 3. the rest of the transient
    if t_first > t_pert:
        res = model.flow(x[None, :], t_pert, t_first - t_pert, speed)
        if not res.status.ok:
            return result(res.status, f"transient: {res.message}")
        x = np.asarray(res.y, dtype=float)[0]
    # 4. the window
    n_dense = int(n_periods) * spp
    traj = model.simulate(x, t_first + T * np.arange(n_dense + 1) / spp, speed, t0=t_first)
    if not traj.status.ok:
        return result(traj.status, f"window: {traj.message}")
    poincare = traj.y[:n_dense:spp]
    return result(
        Status.SUCCESS, "",
        poincare_times_s=traj.t[:n_dense:spp], poincare_states=poincare,
        contact_loss_fraction=contact_loss_fraction(traj.contact_forces[:n_dense]),
        extent=half_ranges(poincare), end_state=traj.y[-1].copy(), end_time_s=float(traj.t[-1]),
    )


# ---------------------------------------------------------------------------
# Noise floor and comparison
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _Differences:
    """The differences of one pair of runs (the floor's pairs, or test against baseline)."""

    energy: float
    contact: float
    extent: float
    start_separation: float


def _differences(a: AttractorInvariants, b: AttractorInvariants, scales: np.ndarray) -> _Differences:
    if a.poincare_states.shape[0] == 0 or b.poincare_states.shape[0] == 0:
        return _Differences(math.nan, math.nan, math.nan, math.nan)
    return _Differences(
        energy=energy_distance(a.poincare_states, b.poincare_states, scales),
        contact=float(np.max(np.abs(a.contact_loss_fraction - b.contact_loss_fraction), initial=0.0)),
        extent=float(np.max(np.abs(a.extent - b.extent) / scales)),
        start_separation=float(scaled_distance(a.poincare_states[0], b.poincare_states[0], scales)),
    )


def _mle_pair(a: LyapunovResult, b: LyapunovResult) -> tuple[float, float]:
    """``|lambda_a - lambda_b|`` and ``sqrt(se_a^2 + se_b^2)`` [1/s] (NaN when either failed)."""
    if not (a.status.ok and b.status.ok):
        return math.nan, math.nan
    return abs(a.mle_per_s - b.mle_per_s), math.hypot(a.uncertainty_per_s, b.uncertainty_per_s)


def _first_failure(items: Sequence[AttractorInvariants | LyapunovResult | NoiseFloor], what: str) -> tuple[Status, str]:
    for i, item in enumerate(items):
        if not item.status.ok:
            return item.status, f"{what} {i}: {item.message}"
    return Status.SUCCESS, ""


def noise_floor(
    runs: Sequence[AttractorInvariants], mles: Sequence[LyapunovResult] | None = None
) -> NoiseFloor:
    """Pairwise differences of the invariants of ``K >= 3`` baseline runs from perturbed initial states.

    ``runs[0]`` is the baseline (normally unperturbed): its Poincaré set's half-ranges,
    ``s = coordinate_scales(runs[0].extent)``, scale every coordinate. For each pair ``a < b``:

    * Poincaré sets: ``energy_distance(P_a, P_b, s)`` (:func:`energy_distance`);
    * contact loss: ``max_w |f_a,w - f_b,w|`` over the wheels;
    * extent: ``max_j |e_a,j - e_b,j| / s_j``;
    * MLE (when ``mles`` holds one exponent per run, e.g. Benettin seeded by each run's ``end_state``):
      ``|lambda_a - lambda_b|`` and ``sqrt(se_a^2 + se_b^2)``.

    Parameters
    ----------
    runs : sequence of AttractorInvariants, length K >= 3
        One speed, same window (``n_periods``, ``samples_per_period``), different perturbations.
    mles : sequence of LyapunovResult, optional
        One per run, same order.

    Returns
    -------
    NoiseFloor
        ``status`` is the first failure among the runs and exponents (its pairs then hold NaN).

    Raises
    ------
    ValueError
        Fewer than :data:`MIN_FLOOR_RUNS` runs, runs of different speeds or windows, or a ``mles`` of
        another length: a caller's mistake, not a result.
    """
    runs = list(runs)
    if len(runs) < MIN_FLOOR_RUNS:
        raise ValueError(f"runs: a noise floor needs at least {MIN_FLOOR_RUNS} runs, got {len(runs)}")
    base = runs[0]
    for i, r in enumerate(runs[1:], start=1):
        if (r.speed, r.n_periods, r.samples_per_period) != (base.speed, base.n_periods, base.samples_per_period):
            raise ValueError(f"runs[{i}]: expected the baseline's speed and window, got another")
    if mles is not None and len(mles) != len(runs):
        raise ValueError(f"mles: expected one exponent per run ({len(runs)}), got {len(mles)}")
    status, message = _first_failure(runs, "run")
    if status.ok and mles is not None:
        status, message = _first_failure(mles, "exponent")
    scales = coordinate_scales(base.extent)
    first, second = np.triu_indices(len(runs), 1)
    pairs = [_differences(runs[i], runs[j], scales) for i, j in zip(first, second, strict=True)]
    mle_pairs = [] if mles is None else [_mle_pair(mles[i], mles[j]) for i, j in zip(first, second, strict=True)]
    separation = np.array([p.start_separation for p in pairs])
    decorrelated = bool(status.ok and np.all(separation >= DECORRELATED_MIN_SEPARATION))
    if status.ok and not decorrelated:
        message = (
            f"the runs did not decorrelate: first Poincaré points {np.min(separation):.3g} apart "
            f"(< {DECORRELATED_MIN_SEPARATION:g} of the half-range); the floor measures no chaotic scatter"
        )
    return NoiseFloor(
        speed=base.speed, n_runs=len(runs), perturbation_rel=np.array([r.perturbation_rel for r in runs]),
        scales=scales, pair_first=first.astype(np.int64), pair_second=second.astype(np.int64),
        poincare_energy_distance=np.array([p.energy for p in pairs]),
        contact_loss_fraction=np.array([p.contact for p in pairs]), extent=np.array([p.extent for p in pairs]),
        mle_difference_per_s=np.array([d for d, _ in mle_pairs]),
        mle_combined_se_per_s=np.array([s for _, s in mle_pairs]),
        start_separation=separation, decorrelated=decorrelated, status=status, message=message,
    )


def _verdict_status(value: float, threshold: float, status: Status, message: str) -> tuple[Status, str]:
    """The status of a verdict: the inputs' failure, else SOLVER_FAILURE when no number came out."""
    if not status.ok:
        return status, message
    if math.isnan(value) or math.isnan(threshold):
        return Status.SOLVER_FAILURE, "the difference or its threshold is not a number"
    return Status.SUCCESS, ""


def _floor_verdict(invariant: str, value: float, floor: np.ndarray, *, factor: float, unit: str, what: str,
                   n_runs: int, status: Status, message: str) -> InvariantVerdict:
    finite = floor[np.isfinite(floor)]
    floor_max = float(np.max(finite)) if finite.size == floor.size and floor.size else math.nan
    floor_median = float(np.median(finite)) if finite.size == floor.size and floor.size else math.nan
    threshold = factor * floor_max
    test = (
        f"{what} of the test run from the baseline <= {factor:g} x the largest of the {floor.size} pairwise "
        f"values among {n_runs} baseline runs from perturbed initial states ({value:.3g} <= {threshold:.3g})"
    )
    status, message = _verdict_status(value, threshold, status, message)
    return InvariantVerdict(
        invariant=invariant, value=float(value), floor_max=floor_max, floor_median=floor_median,
        threshold=threshold, unit=unit, test=test, indistinguishable=bool(value <= threshold), status=status,
        message=message,
    )


def compare_invariants(
    test: AttractorInvariants,
    baseline: AttractorInvariants,
    floor: NoiseFloor,
    *,
    test_mle: LyapunovResult | None = None,
    baseline_mle: LyapunovResult | None = None,
    floor_factor: float = FLOOR_FACTOR,
    mle_sigmas: float = MLE_SIGMAS,
    baseline_is_floor_run: bool = True,
) -> InvariantComparison:
    """A test run's invariants (e.g. Exudyn's) against the baseline run and the noise floor.

    Per invariant of :data:`INVARIANTS`, the test run's difference from the baseline, measured as the
    floor's pairs are (:func:`noise_floor`, the floor's ``scales``), and the test:

    * Poincaré energy distance, contact-loss fraction, extent: ``value <= floor_factor * max(floor)``
      (module docstring: why a floor of whole runs, not a permutation p-value; :data:`FLOOR_FACTOR`: why
      the factor);
    * MLE (when both exponents are given): ``|lambda_test - lambda_baseline| <= mle_sigmas *
      sqrt(se_test^2 + se_baseline^2)``, the floor's ``|lambda_a - lambda_b|`` shown beside it.

    Parameters
    ----------
    test, baseline : AttractorInvariants
        Same window; ``baseline`` is the floor's run 0 (its scales are the floor's). The test run is normally
        of the same speed (another engine); one of another speed measures the test's power.
    floor : NoiseFloor
    test_mle, baseline_mle : LyapunovResult, optional
    floor_factor, mle_sigmas : float
    baseline_is_floor_run : bool
        False: ``baseline`` is not the floor's run 0 but another run of the same motion (a second engine under
        test, the floor the reference's), and both runs are measured in the floor's scales, as the floor's own
        pairs are.

    Returns
    -------
    InvariantComparison
        A failed input gives its status, NaN values and "distinguishable" verdicts.

    Raises
    ------
    ValueError
        ``baseline`` is not the floor's run 0 (other scales) where it should be, or a run has another window.
    """
    if baseline_is_floor_run and not np.array_equal(coordinate_scales(baseline.extent), floor.scales, equal_nan=True):
        raise ValueError("baseline: expected the noise floor's run 0 (its scales differ from the floor's)")
    if (test.n_periods, test.samples_per_period) != (baseline.n_periods, baseline.samples_per_period):
        raise ValueError("test: expected the baseline's window (n_periods, samples_per_period), got another")
    if (test_mle is None) != (baseline_mle is None):
        raise ValueError("test_mle, baseline_mle: give both exponents or neither")
    status, message = _first_failure([test, baseline], "run (0: test, 1: baseline)")
    if status.ok and not floor.status.ok:
        status, message = floor.status, f"noise floor: {floor.message}"
    d = _differences(test, baseline, floor.scales)
    common = dict(factor=floor_factor, unit="-", n_runs=floor.n_runs, status=status, message=message)
    verdicts = [
        _floor_verdict("poincare_energy_distance", d.energy, floor.poincare_energy_distance,
                       what="energy distance of the Poincaré sets (coordinates / the baseline's half-ranges)",
                       **common),
        _floor_verdict("contact_loss_fraction", d.contact, floor.contact_loss_fraction,
                       what="largest difference over the wheels of the contact-loss fraction", **common),
        _floor_verdict("extent", d.extent, floor.extent,
                       what="largest difference of the Poincaré set's half-ranges / the baseline's", **common),
    ]
    if test_mle is not None and baseline_mle is not None:
        if status.ok and not (test_mle.status.ok and baseline_mle.status.ok):
            bad = test_mle if not test_mle.status.ok else baseline_mle
            status, message = bad.status, f"exponent: {bad.message}"
        diff, se = _mle_pair(test_mle, baseline_mle)
        fl = floor.mle_difference_per_s
        full = bool(fl.size) and bool(np.all(np.isfinite(fl)))
        threshold = mle_sigmas * se
        mle_status, mle_message = _verdict_status(diff, threshold, status, message)
        verdicts.append(InvariantVerdict(
            invariant="mle", value=diff, floor_max=float(np.max(fl)) if full else math.nan,
            floor_median=float(np.median(fl)) if full else math.nan, threshold=threshold, unit="1/s",
            test=(f"|MLE_test - MLE_baseline| <= {mle_sigmas:g} x sqrt(se_test^2 + se_baseline^2) "
                  f"({diff:.3g} <= {threshold:.3g} 1/s)"),
            indistinguishable=bool(diff <= threshold), status=mle_status, message=mle_message,
        ))
    if status.ok and not floor.decorrelated:
        message = f"noise floor: {floor.message}"
    return InvariantComparison(
        speed=baseline.speed, verdicts=tuple(verdicts), indistinguishable=all(v.indistinguishable for v in verdicts),
        floor_factor=float(floor_factor), mle_sigmas=float(mle_sigmas), floor_decorrelated=floor.decorrelated,
        status=status, message=message,
    )
