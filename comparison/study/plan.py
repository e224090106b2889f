"""The study's plan: one :class:`PlannedTask` per (case, model, variant, role, speed), from a
validated :class:`~comparison.study.config.StudyConfig`; and running it through the store.

The report reads the same plan back from the store; it never simulates.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

from comparison.dynamics.results import SignalsResult
from comparison.pipeline.analyses import ROLE_ANALYSIS
from comparison.pipeline.executor import Executor
from comparison.pipeline.progress import cost_order
from comparison.pipeline.registry import trajectory_solver
from comparison.pipeline.store import ResultStore, StoredEntry
from comparison.pipeline.sweep import SweepReport, run_tasks
from comparison.pipeline.tasks import Task, speed_chain, unique_tasks
from comparison.study.config import REF_EXACT, Case, StudyConfig, Variant
from comparison.study.regime_map import RegimeMapPlan, RegimeMapSpec, plan_regime_map
from wagon.model import SolverSettings, kmh_to_m_s, m_s_to_kmh

# ---------------------------------------------------------------------------------------------
# The plan
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PlannedTask:
    """One task of the study and where it belongs."""

    case: str
    model: str
    variant: Variant
    role: str
    speed_kmh: float
    task: Task


@dataclass(frozen=True)
class StudyPlan:
    """All tasks of a study, addressable by (case, model, variant, role, speed)."""

    config: StudyConfig
    items: tuple[PlannedTask, ...]

    def tasks(self) -> list[Task]:
        return unique_tasks(p.task for p in self.items)

    def select(
        self, *, case: str | None = None, model: str | None = None, variant: Variant | None = None,
        role: str | None = None,
    ) -> list[PlannedTask]:
        return [
            p for p in self.items
            if (case is None or p.case == case) and (model is None or p.model == model)
            and (variant is None or p.variant == variant) and (role is None or p.role == role)
        ]

    def find(self, case: str, model: str, variant: Variant, role: str, speed_kmh: float) -> PlannedTask | None:
        for p in self.items:
            if (p.case, p.model, p.variant, p.role) == (case, model, variant, role) and math.isclose(
                p.speed_kmh, speed_kmh, rel_tol=0.0, abs_tol=1e-9
            ):
                return p
        return None


def _task(
    case: Case, model: str, v: Variant, role: str, speed_kmh: float, settings, solver: SolverSettings,
    seed_from: str | None = None,
) -> Task:
    return Task(
        engine=v.engine, model=model, kinematics=v.kinematics, params=case.params, speed_m_s=kmh_to_m_s(speed_kmh),
        analysis=ROLE_ANALYSIS[role], settings=settings, solver=solver, seed_from=seed_from,
    )


def plan_study(config: StudyConfig) -> StudyPlan:
    """Every task of ``config`` (pure: same config, same tasks and keys).

    Each variant's roles become tasks at their speeds; ``orbit`` is a chain continued forward along speed,
    each task seeded by the previous stored orbit; ``signals_orbit`` starts on the orbit of its speed; and
    for every engine under test without an exact tangent the baseline shoots its orbits once more with
    that engine's monodromy method (``orbit_fd``, :attr:`StudyConfig.orbit_fd`) at that engine's orbit
    speeds, so the Floquet engine error excludes the finite-difference method error.
    """
    items: list[PlannedTask] = []
    c = config

    def add(case: Case, model: str, v: Variant, role: str, speeds: Sequence[float], settings) -> None:
        for s in speeds:
            items.append(PlannedTask(case.name, model, v, role, float(s),
                                     _task(case, model, v, role, s, settings, c.solver(v))))

    def chain(case: Case, model: str, v: Variant, role: str, speeds: Sequence[float], settings) -> dict[float, Task]:
        speeds = sorted(set(float(s) for s in speeds))
        tasks = speed_chain(
            [kmh_to_m_s(s) for s in speeds], engine=v.engine, model=model, kinematics=v.kinematics,
            params=case.params, analysis=ROLE_ANALYSIS[role], settings=settings, solver=c.solver(v),
            direction="forward", seeded=True,
        )
        for s, t in zip(speeds, tasks, strict=True):
            items.append(PlannedTask(case.name, model, v, role, s, t))
        return dict(zip(speeds, tasks, strict=True))

    def add_invariants(case: Case, model: str, variants: tuple[Variant, ...]) -> None:
        # at every speed an engine under test runs in a nonlinear case: its invariants, the baseline's, and the
        # baseline's perturbed runs of the noise floor (all from static equilibrium, the same window)
        tested = [v for v in variants if v != REF_EXACT and v.kinematics == REF_EXACT.kinematics]
        speeds = sorted({sp for v in tested for sp in c.grid_of(case.name, v, model)})
        unperturbed = dataclasses.replace(c.invariants, perturbation_index=0)
        for v in tested:
            add(case, model, v, "invariants", c.grid_of(case.name, v, model), unperturbed)
        add(case, model, REF_EXACT, "invariants", speeds, unperturbed)
        for k in range(1, c.floor_runs):
            add(case, model, REF_EXACT, "invariants_floor", speeds,
                dataclasses.replace(c.invariants, perturbation_index=k))

    def add_ride_floor(case: Case, model: str, group: str, variants: tuple[Variant, ...]) -> None:
        # at every speed an engine under test rides: the baseline's rides perturbed along directions 1 .. K-1
        base = c.runs_of(REF_EXACT).run("ride", group)
        if base is None:
            return
        speeds = sorted({s for v in variants if v != REF_EXACT for s in c.runs_of(v).speeds("ride", group)})
        for k in range(1, c.floor_runs):
            add(case, model, REF_EXACT, "ride_floor", speeds, dataclasses.replace(base.settings, perturbation_index=k))

    for case in c.cases:
        for model in c.models_of(case.name):
            group = c.group_of(case.name, model)
            nonlinear = group == "nonlinear"
            variants = c.variants_of(case.name, model)
            exact_orbits: dict[float, Task] = {}
            for v in variants:
                runs = c.runs_of(v)
                for run in runs.roles(group):
                    if run.role not in ("orbit", "signals_orbit"):
                        add(case, model, v, run.role, run.speeds_kmh, run.settings)
                orbit = runs.run("orbit", group)
                orbits = {} if orbit is None else chain(case, model, v, "orbit", orbit.speeds_kmh, orbit.settings)
                if v == REF_EXACT:
                    exact_orbits = orbits
                attractor = runs.run("signals_orbit", group)
                for s in () if attractor is None else attractor.speeds_kmh:
                    items.append(PlannedTask(case.name, model, v, "signals_orbit", float(s), _task(
                        case, model, v, "signals_orbit", s, attractor.settings, c.solver(v), orbits[float(s)].key)))
            if REF_EXACT in variants:
                fd_speeds = sorted({s for v in variants if c.needs_fd_baseline(v)
                                    for s in c.orbit_speeds(case.name, v, model)})
                if fd_speeds:
                    chain(case, model, REF_EXACT, "orbit_fd", fd_speeds, c.orbit_fd)
                if nonlinear:
                    add_invariants(case, model, variants)
                add_ride_floor(case, model, group, variants)
                for s in fd_speeds:
                    seed = exact_orbits.get(float(s))
                    items.append(PlannedTask(case.name, model, REF_EXACT, "fd_steps", float(s), _task(
                        case, model, REF_EXACT, "fd_steps", s, c.fd_steps, c.solver(REF_EXACT),
                        seed.key if seed is not None else None)))
    for spec in c.regime_maps:
        rmap = regime_map_plan(c, spec)
        for cell in rmap.cells:
            for role, task in (("regime_map_bf", cell.bifurcation), ("regime_map_lyap", cell.lyapunov),
                               ("regime_map_orbit", cell.orbit)):
                items.append(PlannedTask(spec.case, spec.model, REF_EXACT, role, m_s_to_kmh(cell.speed_m_s), task))
    return StudyPlan(c, tuple(items))


def regime_map_plan(config: StudyConfig, spec: RegimeMapSpec) -> RegimeMapPlan:
    """The tasks of one of the study's regime maps (reference/exact, the study's reference integrator).

    The brute force integrates with the engine's trajectory integrator, as ``wagon-study sweep`` and
    ``regime-map`` do by default (:func:`comparison.pipeline.registry.trajectory_solver`).
    """
    solver = config.solver(REF_EXACT)
    return plan_regime_map(
        [kmh_to_m_s(v) for v in spec.speeds_kmh], spec.axis, engine=REF_EXACT.engine, model=spec.model,
        kinematics=REF_EXACT.kinematics, params=config.case(spec.case).params, settings=spec.settings,
        solver=solver, bifurcation_solver=trajectory_solver(REF_EXACT.engine) or solver,
    )


def run_study(
    plan: StudyPlan, store: ResultStore, *, workers: int | None = None, progress: bool = True,
    executor: Executor | None = None,
) -> SweepReport:
    """Compute every task of ``plan`` not yet in ``store`` (a rerun reuses all of them), on ``executor``
    (``None``: the local pool of ``workers``)."""
    # the scheduler starts ready tasks in list order: probes of each cost group, then dearest first
    return run_tasks(cost_order(plan.tasks()), store, workers=workers, progress=progress, desc="study",
                     executor=executor)


def load(store: ResultStore, planned: PlannedTask | None) -> StoredEntry | None:
    """The stored entry of a planned task (``None`` when absent, corrupt, or ``planned`` is None)."""
    return None if planned is None else store.get(planned.task.key)


def signals_of(entry: StoredEntry | None) -> SignalsResult | None:
    if entry is None or not entry.ok:
        return None
    return SignalsResult.from_dict(entry.result)
