"""The registry of analyses: one :class:`AnalysisSpec` per analysis a task can run.

An entry joins what the rest of the code once listed in parallel: the analysis's name in task keys, its runner
(:mod:`comparison.pipeline.runners`, which adapts a task to the algorithm in :mod:`comparison.dynamics`), its
frozen settings type and stored result type, the study's roles that run it (and those the plan derives), the metric
families its results feed (the verdict matrix's columns, :mod:`comparison.study.metrics`) and the report section a
finding of those families links to. :data:`ANALYSES`, the study's roles (:data:`ROLES`, :data:`ROLE_ANALYSIS`) and
the metric families (:data:`METRIC_FAMILIES`) are derived from it, so adding an analysis is its algorithm, its
runner and one entry here (then its metrics and its report section, which are code of their own).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from comparison.dynamics.hunting import CriticalSpeeds
from comparison.dynamics.invariants import AttractorInvariants
from comparison.dynamics.results import BifurcationPoint, LyapunovResult, SignalsResult
from comparison.pipeline import runners as r


@dataclass(frozen=True)
class AnalysisSpec:
    """One analysis (module docstring).

    Attributes
    ----------
    name : str
        The analysis's name in a task (:attr:`comparison.pipeline.tasks.Task.analysis`) and its key.
    runner : callable
        ``runner(task, seed) -> TaskOutput`` (:mod:`comparison.pipeline.tasks`).
    settings : type
        Its frozen settings dataclass: a study role's settings must be one.
    result : type
        The result type it stores (an ``AnalysisResult`` with a ``result_type``).
    roles : tuple of str
        The study's roles that run it, listed by a variant (:class:`comparison.study.config.RoleRun`).
    derived_roles : tuple of str
        The roles that run it which the plan derives (:data:`comparison.study.config.DERIVED_ROLES`).
    metric_families : tuple of str
        The metric families its results feed; the first analysis to list a family places its column.
    section : str or None
        The report section (an id of ``reports.html.SECTIONS``) that shows those metrics in full; ``None``: the
        verdict matrix and the metrics section only.
    """

    name: str
    runner: Callable[..., Any]
    settings: type
    result: type
    roles: tuple[str, ...] = ()
    derived_roles: tuple[str, ...] = ()
    metric_families: tuple[str, ...] = ()
    section: str | None = None

    def __post_init__(self) -> None:
        if not self.name or ":" in self.name:
            raise ValueError(f"analysis name: expected a plain name (no ':'), got {self.name!r}")
        if not getattr(self.settings, "__dataclass_params__", None) or not self.settings.__dataclass_params__.frozen:
            raise ValueError(f"analysis {self.name}: settings: expected a frozen dataclass, got {self.settings!r}")

    @property
    def runner_path(self) -> str:
        """``"module:function"`` of the runner (what a worker imports)."""
        return f"{self.runner.__module__}:{self.runner.__name__}"


#: Every analysis, in the order the verdict matrix shows their metric families.
ANALYSIS_SPECS: tuple[AnalysisSpec, ...] = (
    AnalysisSpec("static_modes", r.run_static_modes, r.StaticSettings, r.StaticModesResult, roles=("static",),
                 metric_families=("static", "modes")),
    AnalysisSpec("signals", r.run_signals, r.SignalsSettings, SignalsResult, roles=("signals", "signals_orbit"),
                 metric_families=("time_history",)),
    AnalysisSpec("bifurcation", r.run_bifurcation, r.BifurcationSettings, r.BruteForcePoint,
                 roles=("bf_short", "bf_settled"), metric_families=("poincare", "regime")),
    AnalysisSpec("orbit", r.run_orbit, r.OrbitSettings, r.OrbitPoint, roles=("orbit",), derived_roles=("orbit_fd",),
                 metric_families=("orbit", "floquet", "bifurcation_speeds")),
    AnalysisSpec("lyapunov", r.run_lyapunov, r.LyapunovSettings, LyapunovResult,
                 roles=("lyap_tangent", "lyap_benettin"), metric_families=("mle",)),
    AnalysisSpec("invariants", r.run_invariants, r.InvariantsSettings, AttractorInvariants,
                 derived_roles=("invariants", "invariants_floor"), metric_families=("statistics",),
                 section="nonlinear"),
    AnalysisSpec("ride", r.run_ride, r.RideSettings, r.RideResult, roles=("ride",), derived_roles=("ride_floor",),
                 metric_families=("criteria", "psd"), section="ride"),
    AnalysisSpec("hunting", r.run_hunting, r.HuntingTaskSettings, CriticalSpeeds, roles=("hunting",),
                 metric_families=("critical_speeds",), section="hunting"),
    AnalysisSpec("rosenstein", r.run_rosenstein, r.RosensteinSettings, r.RosensteinPair, roles=("rosenstein",)),
    AnalysisSpec("settling", r.run_settling, r.SettlingSettings, r.SettlingResult, roles=("settling",)),
    AnalysisSpec("fd_steps", r.run_fd_steps, r.FdStepSettings, r.FdStepResult, derived_roles=("fd_steps",)),
    AnalysisSpec("locate", r.run_locate, r.LocateSettings, BifurcationPoint),
    # the regime map's shooting route (comparison/study/regime_map.py): its tasks are planned by the map
    AnalysisSpec("orbit_probe", r.run_orbit_probe, r.OrbitSettings, r.OrbitPoint),
)

#: Analysis name -> its entry.
ANALYSES: dict[str, AnalysisSpec] = {spec.name: spec for spec in ANALYSIS_SPECS}

#: Study role -> the analysis it runs (listed and derived roles alike).
ROLE_ANALYSIS: dict[str, str] = {role: spec.name for spec in ANALYSIS_SPECS
                                 for role in (*spec.roles, *spec.derived_roles)}

#: The study's roles that a variant lists, those the plan derives, and all of them. The derived ones: ``orbit_fd``
#: is the baseline's orbit with the monodromy method of an engine under test that has no exact tangent, at that
#: engine's orbit speeds; ``fd_steps`` the FD step study of the baseline's multipliers at the same speeds (the
#: method error against the exact tangent at every relative step, from which the study's FD step is chosen);
#: ``invariants`` / ``invariants_floor``: in the nonlinear cases, at every speed an engine under test runs, the
#: attractor's statistical invariants of that engine and of the baseline, and ``floor_runs - 1`` more baseline
#: runs from perturbed initial states (the noise floor), so that a chaotic speed is compared by what exists
#: there rather than point by point; ``ride_floor``: at every speed an engine under test rides, ``floor_runs - 1``
#: more baseline rides perturbed half-way through the transient, so that railway criteria of a motion that
#: diverges (wheels leaving the rail) are compared with the spread of the baseline's own runs.
LISTED_ROLES: tuple[str, ...] = tuple(role for spec in ANALYSIS_SPECS for role in spec.roles)
DERIVED_ROLES: tuple[str, ...] = tuple(role for spec in ANALYSIS_SPECS for role in spec.derived_roles)
ROLES: tuple[str, ...] = LISTED_ROLES + DERIVED_ROLES

#: The metric families (the verdict matrix's columns), in order of first appearance.
METRIC_FAMILIES: tuple[str, ...] = tuple(dict.fromkeys(f for spec in ANALYSIS_SPECS for f in spec.metric_families))

#: Metric family -> the report section that shows it in full (where a spec names one).
FAMILY_SECTIONS: dict[str, str] = {f: spec.section for spec in ANALYSIS_SPECS if spec.section
                                   for f in spec.metric_families}


def analysis_spec(name: str) -> AnalysisSpec:
    """The entry of ``name``; ``ValueError`` naming the known analyses otherwise."""
    try:
        return ANALYSES[name]
    except KeyError:
        raise ValueError(f"analysis: expected one of {', '.join(ANALYSES)}, got {name!r}") from None
