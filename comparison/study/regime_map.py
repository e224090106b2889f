"""Regime maps: the regime and the largest Lyapunov exponent over speed x a second parameter (docs/analyses.md §9).

A map is planned, run and read back in three separate steps, so that a
report can plan the same tasks and read a stored map without running
anything: :func:`plan_regime_map` gives the grid and its tasks,
:func:`comparison.pipeline.sweep.run_tasks` computes whatever the store lacks (on any
executor), and :func:`collect_regime_map` reads the store into a typed
:class:`RegimeMap` (cells whose entries are absent are ``"missing"``).

Each cell (speed ``v``, value ``p`` of one parameter ``section.key``) is two tasks on the wagon with
``section.key = p``:

1. a **settled brute force** (``BifurcationSettings(mode="settled")``): the transient is extended until
   every coordinate's Poincaré points repeat to the settling tolerance, at most
   ``max_transient_periods`` periods (:data:`DEFAULT_MAX_TRANSIENT_PERIODS`); a point that has not
   settled by then is classified as it is, and the map says ``settled = False``;
2. the **largest Lyapunov exponent** by Benettin's method, seeded by the brute force's stored end
   state: the exponent is measured on the motion whose Poincaré points were sampled, not on a fresh
   transient from static equilibrium (which the sweep's unseeded exponent is).

3. a **period-1 orbit by shooting**, seeded by the same end state (Newton from where the capped run stopped).

A cell is classified by the cheapest route that concludes, and the route is recorded (:data:`ROUTES`):
:func:`comparison.dynamics.regimes.classify_brute_force` of the first two (period-n from the clustered points;
otherwise the exponent's sign: chaotic or quasi-periodic); where that leaves it unresolved (a slow-settling
transient: the leading multiplier near 1), the shooting concludes when Newton converged to a stable orbit and
the sampled Poincaré points lie in its linear neighbourhood (its monodromy predicts each from the one before).
``unresolved`` only where no route concludes. Every cell starts from static equilibrium: the cells are
independent, and a map runs as wide as the executor allows.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from comparison.dynamics.results import LyapunovResult
from comparison.pipeline.runners import (
    BifurcationSettings,
    BruteForcePoint,
    LyapunovSettings,
    OrbitPoint,
    OrbitSettings,
)
from comparison.pipeline.store import ResultStore, StoredEntry
from comparison.pipeline.tasks import Task
from wagon.files import atomic_open_text
from wagon.model import SolverSettings, Status, m_s_to_kmh
from wagon.parameters import WagonParameters

#: Cap of the settled transient [forcing periods]. The empty wagon's quarter model settles within
#: 150-300 periods where its motion is periodic (measured at 60 and 160 km/h, 5 and 40 mm), so 2000
#: leaves a wide margin there and keeps a chaotic cell (which never settles) to ~1-15 s of the reference
#: engine (160 down to 40 km/h). The paper preset's car-body pitch decays at 0.0035 1/s and can need
#: ~30 000 periods: raise the cap for it (``--max-transient-periods``), or read its unsettled cells as such.
DEFAULT_MAX_TRANSIENT_PERIODS = 2000

#: The brute force of a cell: 32 Poincaré points resolve periods up to 16 twice over (the classifier
#: needs each label to repeat); 16 samples per period give the motion's per-coordinate ranges; no
#: contact re-run (the map shows the regime, not the wheel forces).
DEFAULT_BIFURCATION = BifurcationSettings(
    mode="settled",
    transient_periods=100,
    n_samples=32,
    samples_per_period=16,
    max_transient_periods=DEFAULT_MAX_TRANSIENT_PERIODS,
    contact=False,
)

#: The exponent of a cell, from the settled state: a short transient (the brute force did the long one)
#: and 300 periods, which resolve the sign to ~0.01-0.06 1/s on the empty wagon (measured), against
#: exponents of -0.2 to -0.5 1/s (periodic) and +9 1/s (chaotic) there.
DEFAULT_LYAPUNOV = LyapunovSettings(method="benettin", transient_periods=10, n_periods=300)

#: Regime labels of a map cell (``period-N`` for every N >= 1).
QUASI_PERIODIC = "quasi-periodic"
CHAOTIC = "chaotic"
UNRESOLVED = "unresolved"
#: the motion left the blow-up bound (wagon.model.BLOWUP_BOUND): no regime, and not for want of settling
BLOWUP = "blowup"
MISSING = "missing"


#: The shooting of a cell: seeded by the capped run's end state, so no seeding transient, long run or anchors of
#: its own (a failed Newton leaves the cell to the other routes).
DEFAULT_ORBIT = OrbitSettings(period_n=1, seed_transient_periods=1, long_transient_periods=0, max_anchors=0)

#: Largest relative residual of the orbit's linearisation on the sampled points for the shooting route to conclude
#: [-]. Measured on the empty wagon's quarter model (reference, 40-period cap): 1.3e-3 to 1.7e-2 where the capped
#: run decays onto a stable orbit (100-190 km/h, the paper's car-body pitch inertia included), 12 and 82 where it
#: is elsewhere (an unstable orbit at 170 km/h; a stable one beside the chaotic motion of the large irregularity at
#: 190 km/h).
LINEAR_NEIGHBOURHOOD_TOL = 0.1

#: How a cell's regime was concluded (the ``route`` column): the brute force's clustering or the exponent's sign,
#: the shooting from the capped run's end state, or nothing (unresolved, blow-up, missing).
ROUTE_BRUTE_FORCE = "brute force and exponent"
ROUTE_SHOOTING = "shooting from the capped run's end state"
ROUTE_NONE = "none"
ROUTES = (ROUTE_BRUTE_FORCE, ROUTE_SHOOTING, ROUTE_NONE)


@dataclass(frozen=True)
class RegimeMapSettings:
    """The analyses of every cell (module docstring)."""

    bifurcation: BifurcationSettings = DEFAULT_BIFURCATION
    lyapunov: LyapunovSettings = DEFAULT_LYAPUNOV
    orbit: OrbitSettings = DEFAULT_ORBIT


@dataclass(frozen=True)
class VaryAxis:
    """The second axis: one parameter ``section.key`` and its values (SI, as in ``--set``)."""

    key: str
    values: tuple[float, ...]

    @classmethod
    def linspace(cls, key: str, start: float, stop: float, n: int) -> VaryAxis:
        """``n`` evenly spaced values from ``start`` to ``stop``, both included (``n = 1``: ``start``)."""
        return cls(key, tuple(float(v) for v in np.linspace(float(start), float(stop), int(n))))


@dataclass(frozen=True)
class RegimeMapCell:
    """One grid cell and its two tasks.

    Attributes
    ----------
    i_value, j_speed : int
        Row (value) and column (speed) of the cell.
    value : float
        The varied parameter [SI].
    speed_m_s : float
    bifurcation, lyapunov, orbit : Task
        The settled brute force, and the exponent and the period-1 shooting seeded by its end state.
    """

    i_value: int
    j_speed: int
    value: float
    speed_m_s: float
    bifurcation: Task
    lyapunov: Task
    orbit: Task


@dataclass(frozen=True)
class RegimeMapPlan:
    """The grid of a map and its tasks (:func:`plan_regime_map`); cells row-major (values x speeds)."""

    engine: str
    model: str
    kinematics: str
    speeds_m_s: tuple[float, ...]
    axis: VaryAxis
    settings: RegimeMapSettings
    cells: tuple[RegimeMapCell, ...]

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.axis.values), len(self.speeds_m_s)

    def tasks(self) -> list[Task]:
        """Every task of the map, each brute force before the exponent and the shooting it seeds."""
        return [t for c in self.cells for t in (c.bifurcation, c.lyapunov, c.orbit)]


@dataclass(frozen=True)
class RegimeMapSpec:
    """A map a study computes and its report shows (``comparison.study.config.StudyConfig.regime_maps``).

    Attributes
    ----------
    name : str
        Short label (``"depth"``, ``"mass"``), unique in a study; names the figure and CSV.
    case : str
        The study case whose wagon the map varies (its parameters, one key changed per row).
    model : str
    speeds_kmh : tuple of float
    axis : VaryAxis
        The varied parameter and its values (SI).
    settings : RegimeMapSettings
    """

    name: str
    case: str
    model: str
    speeds_kmh: tuple[float, ...]
    axis: VaryAxis
    settings: RegimeMapSettings = RegimeMapSettings()


def plan_regime_map(
    speeds_m_s: Sequence[float],
    axis: VaryAxis,
    *,
    engine: str,
    model: str,
    kinematics: str,
    params: WagonParameters,
    settings: RegimeMapSettings = RegimeMapSettings(),  # noqa: B008 - frozen, so a shared default is safe
    solver: SolverSettings | None = None,
    bifurcation_solver: SolverSettings | None = None,
) -> RegimeMapPlan:
    """The cells of a map over ``speeds_m_s`` [m/s] x ``axis`` on the wagon ``params`` and their tasks.

    ``solver`` is every task's integrator (``None``: the engine's default); ``bifurcation_solver``, when
    given, the brute force's instead (as :func:`comparison.pipeline.sweep.plan_speed_sweep`).

    Raises ``wagon.parameters.ParameterError`` when a value of the axis makes an invalid wagon.
    """
    speeds = tuple(sorted(float(v) for v in speeds_m_s))
    cells: list[RegimeMapCell] = []
    for i, value in enumerate(axis.values):
        wagon = params.replace({axis.key: value})
        for j, speed in enumerate(speeds):
            common = dict(engine=engine, model=model, kinematics=kinematics, params=wagon, speed_m_s=speed)
            bif = Task(
                analysis="bifurcation", settings=settings.bifurcation, solver=bifurcation_solver or solver, **common
            )
            lyap = Task(analysis="lyapunov", settings=settings.lyapunov, solver=solver, seed_from=bif.key, **common)
            orbit = Task(analysis="orbit_probe", settings=settings.orbit, solver=solver, seed_from=bif.key, **common)
            cells.append(RegimeMapCell(i, j, float(value), speed, bif, lyap, orbit))
    return RegimeMapPlan(engine, model, kinematics, speeds, axis, settings, tuple(cells))


@dataclass(frozen=True)
class RegimeMapPoint:
    """What the store says about one cell.

    Attributes
    ----------
    regime : str
        ``period-N``, :data:`QUASI_PERIODIC`, :data:`CHAOTIC`, :data:`UNRESOLVED` or :data:`MISSING`.
    period : int
        N of ``period-N`` (0 otherwise).
    mle_per_s, mle_uncertainty_per_s : float
        Largest Lyapunov exponent and its uncertainty [1/s] (NaN when not available).
    settled : bool
        The brute force met the settling criterion within its cap.
    transient_periods : int
        Periods the brute force discarded (0 when it is not stored).
    status, message : str
        Of the brute-force entry (``"missing"`` when absent), else of the exponent's when that failed.
    route : str
        How the regime was concluded, one of :data:`ROUTES`.
    """

    value: float
    speed_m_s: float
    regime: str
    period: int
    mle_per_s: float
    mle_uncertainty_per_s: float
    settled: bool
    transient_periods: int
    status: str
    message: str
    route: str = ROUTE_NONE


@dataclass(frozen=True)
class RegimeMap:
    """A map read from the store (:func:`collect_regime_map`); ``points`` row-major like the plan's cells."""

    plan: RegimeMapPlan
    points: tuple[RegimeMapPoint, ...]

    def grid(self, field: str) -> np.ndarray:
        """One field of every point as an array of shape ``plan.shape`` (values x speeds)."""
        return np.array([getattr(p, field) for p in self.points]).reshape(self.plan.shape)

    def counts(self) -> dict[str, int]:
        """Cells per regime label, in order of first appearance."""
        out: dict[str, int] = {}
        for p in self.points:
            out[p.regime] = out.get(p.regime, 0) + 1
        return out

    def route_counts(self) -> dict[str, int]:
        """Cells per route that concluded them (:data:`ROUTES`, every route listed)."""
        out = dict.fromkeys(ROUTES, 0)
        for p in self.points:
            out[p.route] += 1
        return out


def regime_label(regime: str, period: int) -> str:
    """The map's label of a :class:`comparison.dynamics.results.RegimeResult` regime."""
    if regime == "periodic":
        return f"period-{period}"
    return {"quasi_periodic": QUASI_PERIODIC, "chaotic": CHAOTIC}.get(regime, UNRESOLVED)


def collect_regime_map(store: ResultStore, plan: RegimeMapPlan) -> RegimeMap:
    """Read every cell of ``plan`` from ``store`` and classify it; absent cells are :data:`MISSING`."""
    from comparison.dynamics.regimes import classify_brute_force

    points = []
    for cell in plan.cells:
        bif = store.get(cell.bifurcation.key)
        lyap_entry = store.get(cell.lyapunov.key)
        lyap = _lyapunov(lyap_entry)
        mle = lyap.mle_per_s if lyap is not None else math.nan
        unc = lyap.uncertainty_per_s if lyap is not None else math.nan
        common = dict(value=cell.value, speed_m_s=cell.speed_m_s, mle_per_s=mle, mle_uncertainty_per_s=unc)
        if bif is None:
            points.append(RegimeMapPoint(regime=MISSING, period=0, settled=False, transient_periods=0,
                                         status="missing", message="no valid stored brute force", **common))
            continue
        if bif.result is None:
            label = BLOWUP if bif.status == Status.BLOWUP.value else UNRESOLVED
            points.append(RegimeMapPoint(regime=label, period=0, settled=False, transient_periods=0,
                                         status=bif.status, message=bif.message, **common))
            continue
        brute = BruteForcePoint.from_dict(bif.result).brute
        regime = classify_brute_force(brute, lyap)
        status, message = bif.status, bif.message or regime.message
        if bif.ok and lyap_entry is not None and not lyap_entry.ok:
            status, message = lyap_entry.status, f"exponent: {lyap_entry.message}"
        label, period = regime_label(regime.regime, regime.period), int(regime.period)
        route = ROUTE_NONE if label == UNRESOLVED else ROUTE_BRUTE_FORCE
        if brute.status is Status.BLOWUP:
            label, period, route = BLOWUP, 0, ROUTE_NONE
        elif label == UNRESOLVED:
            shot = _approached_orbit(store.get(cell.orbit.key), brute)
            if shot is not None:
                label, period, route = f"period-{shot[0]}", shot[0], ROUTE_SHOOTING
                message = shot[1]
        points.append(
            RegimeMapPoint(regime=label, period=period,
                           settled=bool(brute.settled), transient_periods=int(brute.transient_periods),
                           status=status, message=message, route=route, **common)
        )  # fmt: skip
    return RegimeMap(plan, tuple(points))


def _approached_orbit(entry: StoredEntry | None, brute) -> tuple[int, str] | None:
    """``(n, how)`` when the shooting found a stable period-n orbit and the capped run is in its linear neighbourhood.

    The sampled Poincaré points' deviations from the orbit's section state, ``d_k``, must follow the orbit's
    monodromy ``M``: ``max_k ||d_(k+n) - M d_k|| / ||d_k|| <= LINEAR_NEIGHBOURHOOD_TOL``. Then, every multiplier
    being inside the unit circle, the distance shrinks by ``|mu|max`` per orbit, however slowly (a spiral of
    ``|mu| = 0.9991`` does not visibly shrink over a few dozen samples, and is why the run did not settle). A
    trajectory on another attractor (a torus, a chaotic set, a second orbit) does not follow ``M``.
    """
    if entry is None or not entry.ok or entry.result is None:
        return None
    orbit = OrbitPoint.from_dict(entry.result).orbit
    n = int(orbit.period_n)
    if not (orbit.converged and orbit.stable) or brute.samples.shape[0] <= n:
        return None
    d = brute.samples - orbit.poincare_state
    size = np.maximum(np.linalg.norm(d[:-n], axis=1), np.finfo(float).tiny)
    residual = float(np.max(np.linalg.norm(d[n:] - d[:-n] @ orbit.monodromy.T, axis=1) / size))
    if not residual <= LINEAR_NEIGHBOURHOOD_TOL:
        return None
    mu = float(np.max(np.abs(orbit.multipliers)))
    return n, (f"shooting from the capped run's end state: a stable period-{n} orbit (|mu|max {mu:.6f}) whose "
               f"monodromy predicts the sampled points to {residual:.2g} of their distance from it "
               f"(<= {LINEAR_NEIGHBOURHOOD_TOL:g}): the run decays onto it")


def _lyapunov(entry: StoredEntry | None) -> LyapunovResult | None:
    if entry is None or not entry.ok or entry.result is None:
        return None
    return LyapunovResult.from_dict(entry.result)


def csv_columns(axis_key: str) -> tuple[str, ...]:
    """Columns of the map's CSV: the varied parameter is named by its key (SI)."""
    return (
        "speed_kmh", axis_key, "regime", "period", "route", "mle_per_s", "mle_uncertainty_per_s", "settled",
        "transient_periods", "status", "message",
    )  # fmt: skip


def _num(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else ""


def write_regime_map_csv(path: str | Path, rmap: RegimeMap) -> int:
    """Write one row per cell (speeds in km/h, the parameter in SI), atomically; returns the rows."""
    key = rmap.plan.axis.key
    with atomic_open_text(path, newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=csv_columns(key))
        writer.writeheader()
        for p in rmap.points:
            writer.writerow(
                {
                    "speed_kmh": repr(round(m_s_to_kmh(p.speed_m_s), 9)),
                    key: repr(p.value),
                    "regime": p.regime,
                    "period": str(p.period) if p.period else "",
                    "route": p.route,
                    "mle_per_s": _num(p.mle_per_s),
                    "mle_uncertainty_per_s": _num(p.mle_uncertainty_per_s),
                    "settled": "true" if p.settled else "false",
                    "transient_periods": str(p.transient_periods),
                    "status": p.status,
                    "message": p.message,
                }
            )
    return len(rmap.points)
