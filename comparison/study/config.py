"""The study behind ``wagon-study report`` and ``compare``: which tasks, from a validated :class:`StudyConfig`.

A study is a list of :class:`PlannedTask` -- one :class:`comparison.pipeline.tasks.Task`
per (case, model, variant, speed, role) -- computed through the result store
(:func:`comparison.pipeline.sweep.run_tasks`), so a rerun reuses every stored result.
The report reads the same plan back from the store; it never simulates.

Variants are the engine/kinematics pairs the comparison needs:

* ``reference/paper`` -- the paper's equations (small-angle kinematics);
* ``reference/exact`` -- the same wagon with exact planar kinematics (the baseline);
* ``<engine>/exact`` -- each engine under test: every registered engine but the baseline
  (:func:`tested_variants`, e.g. ``exudyn/exact``).

``<engine>/exact`` vs ``reference/exact`` is that engine's **engine error** (comparison ``engine:<engine>``);
``reference/exact`` vs ``reference/paper`` the **modelling difference**; with two engines under test, each pair
of them is compared too (``cross:<a>:<b>``), so that a departure is attributed by vote.

Roles (the analysis each task runs):

``static``      static equilibrium and linear modes (:func:`run_static_modes`)
``bf_short``    brute-force column after the short, stated transient (the paper's kind of diagram)
``bf_settled``  brute-force column with the transient extended until the settling criterion holds
``orbit``       period-1 orbit by shooting with its Floquet multipliers, continued forward in speed
``lyap_tangent`` / ``lyap_benettin``  largest Lyapunov exponent of the whole system
``rosenstein``  the paper's per-coordinate reading (car body and bogie) (:func:`run_rosenstein`)
``signals``     time history, phase plane, Poincaré section, spectrum after the short transient from
                static equilibrium (the paper's kind of figure; :func:`run_signals`)
``signals_orbit`` the same from the converged shooting orbit's section state (seeded by the ``orbit``
                task at that speed): the settled motion, the attractor
``orbit_fd``    reference/exact period-1 orbit with a central-difference monodromy (the same method
                and step as Exudyn's), so the Floquet engine error excludes the FD method error
``settling``    long run from static equilibrium: distance of the Poincaré points from the
                shot orbit against time (:func:`run_settling`)

The extra analyses are ``"module:function"`` runners of this module (see
:mod:`comparison.pipeline.tasks`), so they enter the task key like the named ones.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

from comparison.dynamics.invariants import MIN_FLOOR_RUNS
from comparison.pipeline.analyses import DERIVED_ROLES, ROLE_ANALYSIS, ROLES, analysis_spec
from comparison.pipeline.registry import BASELINE_ENGINE, ENGINES, engine_spec
from comparison.pipeline.runners import (
    BifurcationSettings,
    FdStepSettings,
    HuntingTaskSettings,
    InvariantsSettings,
    LyapunovSettings,
    OrbitSettings,
    RideSettings,
    RosensteinSettings,
    SettlingSettings,
    SignalsSettings,
    StaticSettings,
)
from comparison.study.regime_map import RegimeMapSpec, VaryAxis
from wagon.model import MODEL_KINDS, SolverSettings
from wagon.parameters import WagonParameters, load_preset

# ---------------------------------------------------------------------------------------------
# Variants, cases, settings
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Variant:
    """An engine with one of its kinematics."""

    engine: str
    kinematics: str

    @property
    def label(self) -> str:
        return f"{self.engine}/{self.kinematics}"


#: Each engine's own default integrator, stated so that every task's key records it:
#: reference_ode's compiled RK4 (wagon.model.SolverSettings default) and Exudyn's RK44
#: (mbs_models.exudyn.solver.DEFAULT_SOLVER), both with fixed steps h <= 1e-4 s dividing T. An engine's default is
#: the first integrator of its registry entry; the step is the study's.
STUDY_MAX_STEP_S = 1.0e-4


def study_solver(engine: str) -> SolverSettings:
    """``engine``'s default integrator at the study's step."""
    return SolverSettings(method=engine_spec(engine).methods[0], max_step_s=STUDY_MAX_STEP_S)


REF_PAPER = Variant(BASELINE_ENGINE, "paper")
REF_EXACT = Variant(BASELINE_ENGINE, "exact")


def tested_variants() -> tuple[Variant, ...]:
    """The engines under test, read from the registry when called: every registered engine but the baseline, in
    exact kinematics (each is compared with the baseline in the same kinematics: the engine error)."""
    return tuple(Variant(name, "exact") for name in ENGINES if name != BASELINE_ENGINE)


ComparisonKind = Literal["engine", "modelling", "cross"]


@dataclass(frozen=True)
class Comparison:
    """One difference the study separates: ``test`` against ``baseline``.

    ``engine``: an engine under test against reference/exact (its engine error); ``modelling``: reference/exact
    against reference/paper (the small-angle kinematics); ``cross``: two engines under test against each other,
    planned when two or more are, so that a disagreement with the reference is attributed by vote
    (:func:`comparison.study.metrics.vote_matrix`).
    """

    kind: ComparisonKind
    test: Variant
    baseline: Variant

    @property
    def name(self) -> str:
        """Its name in metrics and the CSV: ``engine:<engine>``, ``cross:<engine>:<engine>`` or ``modelling``."""
        if self.kind == "engine":
            return engine_comparison(self.test.engine)
        if self.kind == "cross":
            return cross_comparison(self.test.engine, self.baseline.engine)
        return self.kind


def engine_comparison(engine: str) -> str:
    """The comparison name of ``engine``'s engine error."""
    return f"engine:{engine}"


def cross_comparison(test: str, baseline: str) -> str:
    """The comparison name of engine ``test`` against engine ``baseline``, both under test."""
    return f"cross:{test}:{baseline}"


def comparison_kind(name: str) -> str:
    """``engine``, ``cross``, ``modelling`` (or another metric family's name) of a comparison name."""
    return name.partition(":")[0]


def comparison_engines(name: str) -> tuple[str, ...]:
    """The engines a comparison name names: one for ``engine:<e>``, two for ``cross:<a>:<b>``, none otherwise."""
    _, _, engines = name.partition(":")
    return tuple(engines.split(":")) if engines else ()


#: The groups of cases, each with its own roles per variant.
CASE_GROUPS = ("linear", "nonlinear", "random")
CaseGroup = Literal["linear", "nonlinear", "random"]

#: The model kind of the full 3D wagon: a kind with roles of its own (:class:`KindRuns`), whatever the case's group.
FULL_KIND = "full"


#: Roles that need the engine's exact tangent-linear flow.
TANGENT_ROLES = ("lyap_tangent",)

#: Baseline runs of a noise floor, the unperturbed one included: 6 pairwise distances, the fewest that give
#: a largest-of-pairs threshold some spread (comparison.dynamics.invariants.MIN_FLOOR_RUNS is 3).
FLOOR_RUNS = 4

#: Speed the speed-independent ``static`` task carries (any valid value; it is part of its key only).
STATIC_PLACEHOLDER_KMH = 100.0


@dataclass(frozen=True)
class Case:
    """A parameter set the study runs: a name and its resolved parameters."""

    name: str
    params: WagonParameters


def chain_orbit(**settings) -> OrbitSettings:
    """Orbit settings of a study chain: continuation along the grid only, no fallback routes.

    A speed where the continued branch fails is a finding (the branch is lost there, e.g. by grazing);
    :func:`comparison.dynamics.orbits.find_orbit`'s longer seeding runs and anchor continuations are for a speed
    asked for on its own, and on a chain head would cost minutes per failed Exudyn speed (measured: 415 s
    at 170 km/h in the 30 mm case of the quick study).
    """
    return OrbitSettings(long_transient_periods=0, max_anchors=0, **settings)


def _check_speeds(speeds: tuple[float, ...], field: str) -> None:
    for v in speeds:
        if not (math.isfinite(v) and 0.0 < v <= 500.0):
            raise ValueError(f"{field}: expected speeds in (0, 500] km/h, got {v!r}")
    if len(set(speeds)) != len(speeds):
        raise ValueError(f"{field}: repeated speeds in {speeds!r}")


@dataclass(frozen=True)
class RoleRun:
    """One role a variant runs: at which speeds [km/h] and with which settings (a frozen dataclass)."""

    role: str
    speeds_kmh: tuple[float, ...]
    settings: Any

    def __post_init__(self) -> None:
        if self.role not in ROLES or self.role in DERIVED_ROLES:
            raise ValueError(f"role: expected one of {[r for r in ROLES if r not in DERIVED_ROLES]}, got {self.role!r}")
        object.__setattr__(self, "speeds_kmh", tuple(float(v) for v in self.speeds_kmh))
        _check_speeds(self.speeds_kmh, f"{self.role}.speeds_kmh")
        if not (dataclasses.is_dataclass(self.settings) and self.settings.__dataclass_params__.frozen):
            raise ValueError(f"{self.role}.settings: expected a frozen settings dataclass")
        expected = analysis_spec(ROLE_ANALYSIS[self.role]).settings
        if not isinstance(self.settings, expected):
            raise ValueError(f"{self.role}.settings: expected {expected.__name__} (the {ROLE_ANALYSIS[self.role]} "
                             f"analysis), got {type(self.settings).__name__}")


@dataclass(frozen=True)
class KindRuns:
    """The roles a variant runs on a model kind that has roles of its own, whatever the case's group.

    The model kind is an axis of the study: a kind listed in :attr:`StudyConfig.kind_cases` (the full 3D wagon;
    the lateral kinds to come) runs these roles in the cases that list it, where the planar kinds run the roles
    of the case's group.
    """

    kind: str
    roles: tuple[RoleRun, ...]

    def __post_init__(self) -> None:
        if self.kind not in MODEL_KINDS:
            raise ValueError(f"kind: expected one of {MODEL_KINDS}, got {self.kind!r}")
        object.__setattr__(self, "roles", tuple(self.roles))


@dataclass(frozen=True)
class KindCases:
    """The cases that run a model kind with its own roles: ``cases`` run it beside the study's models, ``only``
    (a subset) run it alone (e.g. the unequal-rail presets, which the planar kinds refuse)."""

    kind: str
    cases: tuple[str, ...]
    only: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in MODEL_KINDS:
            raise ValueError(f"kind_cases: kind expected one of {MODEL_KINDS}, got {self.kind!r}")
        if not set(self.only) <= set(self.cases):
            raise ValueError(f"kind_cases[{self.kind}]: only {self.only!r} must be among its cases {self.cases!r}")


@dataclass(frozen=True)
class VariantRuns:
    """What one variant (engine and kinematics) computes: its integrator and its roles.

    Attributes
    ----------
    variant : Variant
    solver : SolverSettings
        Its integrator, recorded in every task's key.
    linear, nonlinear, random : tuple of RoleRun
        The roles on the study's linear (the paper's) cases, on its nonlinear cases and on its random-track cases;
        no roles of a group means the variant does not run the cases of that group.
    kinds : tuple of KindRuns
        The roles on each model kind with roles of its own (the full 3D model, :data:`FULL_KIND`), in the cases
        that run it (:attr:`StudyConfig.kind_cases`).
    cases : tuple of str or None
        The cases it runs (None: all).
    nonlinear_models : tuple of str or None
        The models it runs in the nonlinear cases (None: all of the study's).
    """

    variant: Variant
    solver: SolverSettings
    linear: tuple[RoleRun, ...]
    nonlinear: tuple[RoleRun, ...] = ()
    random: tuple[RoleRun, ...] = ()
    kinds: tuple[KindRuns, ...] = ()
    cases: tuple[str, ...] | None = None
    nonlinear_models: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        v = self.variant
        field = f"variants[{v.label}]"
        try:
            spec = engine_spec(v.engine)
        except ValueError as exc:
            raise ValueError(f"{field}: {exc}") from None
        if v.kinematics not in spec.kinematics:
            raise ValueError(
                f"{field}: engine {v.engine!r} supports kinematics {spec.kinematics}, got {v.kinematics!r}")
        if self.solver.method not in spec.methods:
            raise ValueError(f"{field}.solver: engine {v.engine!r} offers {spec.methods}, got {self.solver.method!r}")
        kinds = [k.kind for k in self.kinds]
        if len(set(kinds)) != len(kinds):
            raise ValueError(f"{field}.kinds: a model kind is listed twice in {kinds}")
        for group in self.selectors:
            runs = self.roles(group)
            roles = [r.role for r in runs]
            if len(set(roles)) != len(roles):
                raise ValueError(f"{field}.{group}: a role is listed twice in {roles}")
            for r in runs:
                if r.role in TANGENT_ROLES and not spec.has_exact_tangent:
                    raise ValueError(f"{field}.{group}: {r.role} needs an exact tangent, which {v.engine!r} has not")
                orbit = r.settings if r.role == "orbit" else None
                if orbit is not None and orbit.monodromy in ("tangent",) and not spec.has_exact_tangent:
                    raise ValueError(f"{field}.{group}: orbit monodromy 'tangent' needs an exact tangent")
            signals_orbit = self.run("signals_orbit", group)
            if signals_orbit is not None:
                if signals_orbit.settings.transient_periods != 0:
                    raise ValueError(f"{field}.{group}.signals_orbit: the attractor signals start on the orbit "
                                     "(transient_periods 0)")
                orbit_speeds = set(self.speeds("orbit", group))
                if not set(signals_orbit.speeds_kmh) <= orbit_speeds:
                    raise ValueError(f"{field}.{group}.signals_orbit: its speeds must be orbit speeds (each starts on "
                                     "the orbit of its speed)")

    @property
    def selectors(self) -> tuple[str, ...]:
        """What its role sets are chosen by: the case groups, then the model kinds with roles of their own."""
        return (*CASE_GROUPS, *(k.kind for k in self.kinds))

    @property
    def all_runs(self) -> tuple[RoleRun, ...]:
        return tuple(r for group in self.selectors for r in self.roles(group))

    def roles(self, group: str) -> tuple[RoleRun, ...]:
        """The roles on the cases of ``group`` (a :data:`CASE_GROUPS` entry), or on the model kind ``group`` where
        it has roles of its own (none where this variant lists none for it)."""
        by_group = {"linear": self.linear, "nonlinear": self.nonlinear, "random": self.random}
        if group in by_group:
            return by_group[group]
        return next((k.roles for k in self.kinds if k.kind == group), ())

    def run(self, role: str, group: str) -> RoleRun | None:
        for r in self.roles(group):
            if r.role == role:
                return r
        return None

    def speeds(self, role: str, group: str) -> tuple[float, ...]:
        r = self.run(role, group)
        return () if r is None else r.speeds_kmh


@dataclass(frozen=True)
class StudyConfig:
    """Everything a study computes, as variants x roles; validated at construction (before any simulation).

    Speeds are km/h here (the CLI's unit); tasks carry m/s.

    Attributes
    ----------
    name : str
        ``"default"``, ``"quick"``, ``"tiny"`` or ``"compare"`` (shown in the report).
    cases : tuple of Case
    models : tuple of str
    variants : tuple of VariantRuns
        What each variant computes; :data:`REF_EXACT` (the baseline) must be among them.
    orbit_fd : OrbitSettings
        The baseline's shooting with the monodromy method of an engine under test that has no exact
        tangent (central differences), planned at that engine's orbit speeds (role ``orbit_fd``), so the
        Floquet engine error excludes the FD method error.
    fd_steps : FdStepSettings
        The FD step study planned at the same speeds (role ``fd_steps``).
    invariants : InvariantsSettings
        The statistical-invariants runs of the nonlinear cases (roles ``invariants``, ``invariants_floor``;
        the settings' perturbation index is set per run).
    floor_runs : int
        Baseline runs of the noise floor, the unperturbed one included (>= 3).
    nonlinear_cases : tuple of str
        Cases run with their variants' ``nonlinear`` roles (contact loss and chaos are questions about the
        wagon, not about the paper's kinematics: reference/paper has none).
    nonlinear_models : tuple of str or None
        Models of the nonlinear cases (None: all of ``models``).
    kind_cases : tuple of KindCases
        The model kinds with roles of their own (the full 3D model, :data:`FULL_KIND`) and the cases that run them
        (:class:`KindCases`).
    random_cases : tuple of str
        Cases on random track (``track.kind = "random"``): they run their variants' ``random`` roles
        (no period: no shooting, Floquet or stroboscopic sampling).
    regime_maps : tuple of RegimeMapSpec
        Regime maps over speed x one parameter (reference/exact; :mod:`comparison.study.regime_map`).
    """

    name: str
    cases: tuple[Case, ...]
    models: tuple[str, ...]
    variants: tuple[VariantRuns, ...]
    orbit_fd: OrbitSettings = chain_orbit(monodromy="fd-central", profile_samples_per_period=64)
    fd_steps: FdStepSettings = FdStepSettings()
    invariants: InvariantsSettings = InvariantsSettings()
    floor_runs: int = FLOOR_RUNS
    nonlinear_cases: tuple[str, ...] = ()
    nonlinear_models: tuple[str, ...] | None = None
    random_cases: tuple[str, ...] = ()
    kind_cases: tuple[KindCases, ...] = ()
    regime_maps: tuple[RegimeMapSpec, ...] = ()

    def __post_init__(self) -> None:
        if not self.cases:
            raise ValueError("cases: expected at least one case")
        names = [c.name for c in self.cases]
        if len(set(names)) != len(names):
            raise ValueError(f"cases: names must be unique, got {names}")
        if not self.models or any(m not in MODEL_KINDS for m in self.models):
            raise ValueError(f"models: expected kinds among {MODEL_KINDS}, got {self.models!r}")
        labels = [r.variant.label for r in self.variants]
        if len(set(labels)) != len(labels):
            raise ValueError(f"variants: each variant once, got {labels}")
        if REF_EXACT not in [r.variant for r in self.variants]:
            raise ValueError(f"variants: the baseline {REF_EXACT.label} must be among them, got {labels}")
        for r in self.variants:
            field = f"variants[{r.variant.label}]"
            if r.cases is not None and not set(r.cases) <= set(names):
                raise ValueError(f"{field}.cases: {r.cases!r} are not all among the cases {names}")
            for run in r.all_runs:
                if run.role == "bf_short" and run.settings.mode != "fixed":
                    raise ValueError(f"{field}: bf_short must be mode 'fixed'")
                if run.role == "bf_settled" and run.settings.mode != "settled":
                    raise ValueError(f"{field}: bf_settled must be mode 'settled'")
                if run.role == "lyap_tangent" and run.settings.method != "tangent":
                    raise ValueError(f"{field}: lyap_tangent must use method 'tangent'")
                if run.role == "lyap_benettin" and run.settings.method != "benettin":
                    raise ValueError(f"{field}: lyap_benettin must use method 'benettin'")
            for group in r.selectors:
                orbit = r.run("orbit", group)
                fd = self.needs_fd_baseline(r.variant)
                if orbit is not None and fd and orbit.settings.monodromy != self.orbit_fd.monodromy:
                    raise ValueError(f"orbit_fd: must use the monodromy method of {r.variant.label}'s orbits "
                                     f"({orbit.settings.monodromy!r}), got {self.orbit_fd.monodromy!r}")
        if self.floor_runs < MIN_FLOOR_RUNS:
            raise ValueError(
                f"floor_runs: expected at least {MIN_FLOOR_RUNS} runs for a noise floor, got {self.floor_runs!r}")
        baseline = self.runs_of(REF_EXACT)
        if any(self.group_of(n) == "linear" for n in names) and not baseline.speeds("bf_short", "linear"):
            raise ValueError(f"variants[{REF_EXACT.label}].linear: bf_short.speeds_kmh: expected at least one speed "
                             "(the baseline's grid)")
        if not set(self.random_cases) <= set(names) or set(self.random_cases) & set(self.nonlinear_cases):
            raise ValueError(f"random_cases: {self.random_cases!r} must be cases of the study and not nonlinear ones")
        for name in self.random_cases:
            if self.case(name).params.track.kind != "random":
                raise ValueError(f"random_cases: case {name!r} is not on random track (track.kind)")
        kinds = [k.kind for k in self.kind_cases]
        if len(set(kinds)) != len(kinds) or set(kinds) & set(self.models):
            raise ValueError(f"kind_cases: expected each kind once and none of the study's models {self.models}, got "
                             f"{kinds}")
        for k in self.kind_cases:
            if not set(k.cases) <= set(names):
                raise ValueError(f"kind_cases[{k.kind}]: {k.cases!r} are not all among the cases {names}")
        if not set(self.nonlinear_cases) <= set(names):
            raise ValueError(f"nonlinear_cases: {self.nonlinear_cases!r} are not all among the cases {names}")
        if self.nonlinear_models is not None and not set(self.nonlinear_models) <= set(self.models):
            raise ValueError(f"nonlinear_models: {self.nonlinear_models!r} are not all among {self.models}")
        map_names = [m.name for m in self.regime_maps]
        if len(set(map_names)) != len(map_names):
            raise ValueError(f"regime_maps: names must be unique, got {map_names}")
        for m in self.regime_maps:
            if m.case not in names:
                raise ValueError(f"regime_maps: map {m.name!r} varies case {m.case!r}, not among the cases {names}")

    # -- lookups ---------------------------------------------------------------------------------

    def case(self, name: str) -> Case:
        for c in self.cases:
            if c.name == name:
                return c
        raise KeyError(name)

    def runs_of(self, v: Variant) -> VariantRuns | None:
        for r in self.variants:
            if r.variant == v:
                return r
        return None

    def is_nonlinear(self, case: str) -> bool:
        return case in self.nonlinear_cases

    def is_random(self, case: str) -> bool:
        return case in self.random_cases

    def group_of(self, case: str, model: str | None = None) -> str:
        """Which roles a case (and model) runs: a model kind with roles of its own (:attr:`kind_cases`) runs its
        own (the selector is the kind), every other its ``random``, ``nonlinear`` or ``linear`` ones by the case."""
        if model is not None and any(k.kind == model for k in self.kind_cases):
            return model
        return "random" if self.is_random(case) else "nonlinear" if self.is_nonlinear(case) else "linear"

    def cases_of_kind(self, kind: str) -> tuple[str, ...]:
        """The cases that run ``kind`` with its own roles (none for a kind without)."""
        return next((k.cases for k in self.kind_cases if k.kind == kind), ())

    def only_kind_cases(self, kind: str) -> tuple[str, ...]:
        """The cases that run ``kind`` alone."""
        return next((k.only for k in self.kind_cases if k.kind == kind), ())

    def models_of(self, case: str) -> tuple[str, ...]:
        only = tuple(k.kind for k in self.kind_cases if case in k.only)
        if only:
            return only
        planar = self.nonlinear_models if self.is_nonlinear(case) and self.nonlinear_models is not None \
            else self.models
        return (*planar, *(k.kind for k in self.kind_cases if case in k.cases))

    def variants_of(self, case: str, model: str | None = None) -> tuple[Variant, ...]:
        """The variants a case (and model) runs, in the study's order."""
        group = self.group_of(case, model)
        out = []
        for r in self.variants:
            if r.cases is not None and case not in r.cases:
                continue
            if not r.roles(group):
                continue
            if group == "nonlinear" and model is not None and r.nonlinear_models is not None \
                    and model not in r.nonlinear_models:
                continue
            out.append(r.variant)
        return tuple(out)

    def runs_model(self, case: str, model: str, v: Variant) -> bool:
        return v in self.variants_of(case, model)

    def speeds(self, case: str, v: Variant, role: str, model: str | None = None) -> tuple[float, ...]:
        """The speeds [km/h] at which ``v`` runs ``role`` in ``case`` (and ``model``; empty when it does not)."""
        r = self.runs_of(v)
        return () if r is None else r.speeds(role, self.group_of(case, model))

    def settings(self, case: str, v: Variant, role: str, model: str | None = None) -> Any:
        r = self.runs_of(v)
        run = None if r is None else r.run(role, self.group_of(case, model))
        return None if run is None else run.settings

    def grid_of(self, case: str, v: Variant, model: str | None = None) -> tuple[float, ...]:
        """Short-transient brute-force speeds of a case and variant."""
        return self.speeds(case, v, "bf_short", model)

    def orbit_speeds(self, case: str, v: Variant, model: str | None = None) -> tuple[float, ...]:
        """Speeds of a variant's orbit chain."""
        return tuple(sorted(self.speeds(case, v, "orbit", model)))

    def figure_speeds(self, v: Variant) -> tuple[float, ...]:
        """The paper's figure set (signals) that ``v`` runs on the linear cases."""
        r = self.runs_of(v)
        return () if r is None else r.speeds("signals", "linear")

    def solver(self, v: Variant) -> SolverSettings:
        r = self.runs_of(v)
        if r is None:
            raise KeyError(v.label)
        return r.solver

    def needs_fd_baseline(self, v: Variant) -> bool:
        """Whether ``v``'s Floquet multipliers need the baseline's FD orbit (``v`` has no exact tangent)."""
        return v != REF_EXACT and not engine_spec(v.engine).has_exact_tangent

    @property
    def tested(self) -> tuple[Variant, ...]:
        """The study's engines under test (its variants not on the baseline engine), in its order."""
        return tuple(r.variant for r in self.variants if r.variant.engine != BASELINE_ENGINE)

    @property
    def comparisons(self) -> tuple[Comparison, ...]:
        """Each engine under test against the baseline, the modelling difference, then every pair of engines
        under test (none with one)."""
        present = {r.variant for r in self.variants}
        tested = self.tested
        out = [Comparison("engine", v, REF_EXACT) for v in tested if REF_EXACT in present]
        if REF_PAPER in present and REF_EXACT in present:
            out.append(Comparison("modelling", REF_EXACT, REF_PAPER))
        out += [Comparison("cross", a, b) for i, a in enumerate(tested) for b in tested[i + 1:]]
        return tuple(out)

    # -- the study-wide figure sets the report describes (from the variants, not stored twice) -----

    @property
    def grid_kmh(self) -> tuple[float, ...]:
        """The baseline's grid on the linear cases."""
        return self.runs_of(REF_EXACT).speeds("bf_short", "linear")

    @property
    def figure_speeds_kmh(self) -> tuple[float, ...]:
        return self.figure_speeds(REF_EXACT)

    def role_settings(self, role: str) -> Any:
        """The settings of ``role`` on the baseline (linear cases first)."""
        r = self.runs_of(REF_EXACT)
        run = r.run(role, "linear") or r.run(role, "nonlinear") or r.run(role, "random")
        if run is None:
            for other in self.variants:
                run = other.run(role, "linear") or other.run(role, "nonlinear") or other.run(role, "random")
                if run is not None:
                    break
        return None if run is None else run.settings


@dataclass(frozen=True)
class KindSizing:
    """How large the study of a model kind with roles of its own is (:class:`KindRuns`), speeds [km/h].

    Attributes
    ----------
    kind : str
    orbit_speeds_kmh, run_speeds_kmh : tuple of float
        The baseline kinematics' orbits (shot with the exact tangent) and records (``run``).
    tested_run_speeds_kmh, tested_orbit_speeds_kmh : tuple of float
        The records and orbits of each engine under test.
    run : SignalsSettings
        The record (from static equilibrium, no transient).
    roles, tested_roles : tuple of RoleRun, optional
        The roles of both reference kinematics and of each engine under test on this kind, where it has roles of
        its own (the lateral kinds' hunting); ``None``: the full wagon's (static state, orbits, records) from the
        speeds above.
    """

    kind: str
    orbit_speeds_kmh: tuple[float, ...] = ()
    run_speeds_kmh: tuple[float, ...] = ()
    tested_run_speeds_kmh: tuple[float, ...] = ()
    tested_orbit_speeds_kmh: tuple[float, ...] = ()
    run: SignalsSettings = SignalsSettings(transient_periods=0, n_periods=51, samples_per_period=32)
    roles: tuple[RoleRun, ...] | None = None
    tested_roles: tuple[RoleRun, ...] | None = None


@dataclass(frozen=True)
class Sizing:
    """How large a study is, for :func:`build_config`: speeds [km/h] per role for the baseline engine
    and for the (dearer) engines under test, and each role's settings.

    Speeds of the engines under test are subsets of the baseline's: every point an engine under test
    computes is compared with the baseline at that point (the baseline's Benettin exponents in the
    nonlinear cases include the tested speeds for that reason).
    """

    grid_kmh: tuple[float, ...]
    tested_grid_kmh: tuple[float, ...]
    lyapunov_grid_kmh: tuple[float, ...]
    figure_speeds_kmh: tuple[float, ...]
    tested_figure_speeds_kmh: tuple[float, ...] | None
    settled_speeds_kmh: tuple[float, ...]
    tested_settled_speeds_kmh: tuple[float, ...]
    settling_speeds_kmh: tuple[float, ...]
    nonlinear_grid_kmh: tuple[float, ...]
    nonlinear_settled_speeds_kmh: tuple[float, ...]
    nonlinear_tested_speeds_kmh: tuple[float, ...]
    nonlinear_lyapunov_speeds_kmh: tuple[float, ...]
    tested_cases: tuple[str, ...] | None
    nonlinear_tested_models: tuple[str, ...] | None
    bf_short: BifurcationSettings
    bf_settled: BifurcationSettings
    orbit_baseline: OrbitSettings
    orbit_tested: OrbitSettings
    orbit_fd: OrbitSettings
    lyap_tangent: LyapunovSettings
    lyap_benettin: LyapunovSettings
    rosenstein: RosensteinSettings
    signals: SignalsSettings
    settling: SettlingSettings
    signals_orbit: SignalsSettings = SignalsSettings(transient_periods=0)
    ride_speeds_kmh: tuple[float, ...] = ()
    tested_ride_speeds_kmh: tuple[float, ...] = ()
    ride: RideSettings = RideSettings()
    kinds: tuple[KindSizing, ...] = ()


def _union(*speeds: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(sorted(set().union(*speeds)))


def build_config(
    name: str, cases: tuple[Case, ...], models: tuple[str, ...], size: Sizing, *,
    nonlinear_cases: tuple[str, ...] = (), nonlinear_models: tuple[str, ...] | None = None,
    random_cases: tuple[str, ...] = (), kind_cases: tuple[KindCases, ...] = (),
    regime_maps: tuple[RegimeMapSpec, ...] = (),
) -> StudyConfig:
    """The study's variants x roles from a :class:`Sizing`.

    * reference/paper and reference/exact (the baseline) run the paper's figure set, shooting over the grid
      and its figure speeds, the tangent exponent on the Lyapunov grid; the Rosenstein reading (the
      paper's method, not a check of an engine) on both kinematics; the settling runs on reference/paper;
      Benettin on every variant but reference/paper.
    * each engine under test runs its (coarser) grids; no tangent roles unless it has an exact tangent.
    * in the nonlinear cases reference/paper runs nothing.
    * on the random-track cases reference/exact and each engine under test ride (railway criteria and the
      floor acceleration's spectrum against the linear prediction); reference/paper runs nothing there.
    * the full 3D model (its cases): both reference kinematics shoot orbits over a coarse grid and run a 20 s
      record; each engine under test runs its static state, modes and the 20 s record (its FD shooting of the
      17-DOF wagon costs minutes per speed: measured 81 s per Newton iteration on 2 cores).
    """
    s = size
    figure = s.figure_speeds_kmh
    tested_figure = figure if s.tested_figure_speeds_kmh is None else tuple(
        v for v in figure if v in s.tested_figure_speeds_kmh)
    nl_grid = s.nonlinear_grid_kmh or s.grid_kmh
    static = RoleRun("static", (STATIC_PLACEHOLDER_KMH,), StaticSettings())

    def reference(v: Variant) -> VariantRuns:
        linear = [
            static, RoleRun("bf_short", s.grid_kmh, s.bf_short),
            RoleRun("bf_settled", s.settled_speeds_kmh, s.bf_settled),
            RoleRun("signals", figure, s.signals), RoleRun("rosenstein", figure, s.rosenstein),
        ]
        linear.append(RoleRun("settling", s.settling_speeds_kmh, s.settling) if v == REF_PAPER
                      else RoleRun("lyap_benettin", figure, s.lyap_benettin))
        linear += [
            RoleRun("lyap_tangent", s.lyapunov_grid_kmh, s.lyap_tangent),
            RoleRun("orbit", _union(s.grid_kmh, figure), s.orbit_baseline),
            RoleRun("signals_orbit", figure, s.signals_orbit),
        ]
        nonlinear = () if v == REF_PAPER else (
            static, RoleRun("bf_short", nl_grid, s.bf_short),
            RoleRun("bf_settled", s.nonlinear_settled_speeds_kmh, s.bf_settled),
            RoleRun("lyap_benettin", _union(s.nonlinear_lyapunov_speeds_kmh, s.nonlinear_tested_speeds_kmh),
                    s.lyap_benettin),
            RoleRun("lyap_tangent", s.nonlinear_lyapunov_speeds_kmh, s.lyap_tangent),
            RoleRun("orbit", nl_grid, s.orbit_baseline),
        )
        random = () if v == REF_PAPER else (static, RoleRun("ride", s.ride_speeds_kmh, s.ride))
        kinds = tuple(KindRuns(k.kind, k.roles if k.roles is not None else (
            static, RoleRun("orbit", k.orbit_speeds_kmh, s.orbit_baseline),
            RoleRun("signals", k.run_speeds_kmh, k.run))) for k in s.kinds)
        return VariantRuns(v, study_solver(v.engine), tuple(linear), nonlinear, random, kinds)

    def tested(v: Variant) -> VariantRuns:
        exact_tangent = engine_spec(v.engine).has_exact_tangent
        orbit = s.orbit_baseline if exact_tangent else s.orbit_tested
        linear = (
            static, RoleRun("bf_short", s.tested_grid_kmh, s.bf_short),
            RoleRun("bf_settled", s.tested_settled_speeds_kmh, s.bf_settled),
            RoleRun("signals", tested_figure, s.signals), RoleRun("lyap_benettin", tested_figure, s.lyap_benettin),
            RoleRun("orbit", _union(s.tested_grid_kmh, tested_figure), orbit),
            RoleRun("signals_orbit", tested_figure, s.signals_orbit),
        )
        nonlinear = (
            static, RoleRun("bf_short", s.nonlinear_tested_speeds_kmh, s.bf_short),
            RoleRun("bf_settled", (), s.bf_settled),
            RoleRun("lyap_benettin", s.nonlinear_tested_speeds_kmh, s.lyap_benettin),
            RoleRun("orbit", s.nonlinear_tested_speeds_kmh, orbit),
        )
        random = (static, RoleRun("ride", s.tested_ride_speeds_kmh, s.ride)) if s.tested_ride_speeds_kmh else ()
        # an engine runs the kinds its registry entry builds (a kind it does not build is not planned for it)
        kinds = tuple(KindRuns(k.kind, k.tested_roles if k.tested_roles is not None else (
            static, RoleRun("signals", k.tested_run_speeds_kmh, k.run),
            RoleRun("orbit", k.tested_orbit_speeds_kmh, orbit))) for k in s.kinds
            if k.kind in engine_spec(v.engine).models)
        return VariantRuns(v, study_solver(v.engine), linear, nonlinear, random, kinds, cases=s.tested_cases,
                           nonlinear_models=s.nonlinear_tested_models)

    return StudyConfig(
        name=name, cases=cases, models=models,
        variants=(reference(REF_PAPER), reference(REF_EXACT), *(tested(v) for v in tested_variants())),
        orbit_fd=s.orbit_fd, nonlinear_cases=nonlinear_cases, nonlinear_models=nonlinear_models,
        random_cases=random_cases, kind_cases=kind_cases, regime_maps=regime_maps,
    )


def _grid(start: float, stop: float, step: float) -> tuple[float, ...]:
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    return tuple(round(start + i * step, 10) for i in range(n))


#: The paper's figure speeds (Figs. 5-10) [km/h].
PAPER_FIGURE_SPEEDS_KMH = (70.0, 75.0, 85.0, 100.0, 110.0, 120.0)

#: Cases of the report: the paper's preset and the two nonlinear cases (the empty wagon at the printed
#: depth, which keeps contact in the quarter model, and on a 30 mm irregularity: contact loss and chaos).
REPORT_PRESETS = ("paper", "empty-wagon", "empty-wagon-large-irregularity", "paper-fra-5", "empty-wagon-fra-5",
                  "paper-antiphase-rails", "paper-right-rail-flat", "cooperrider", "cooperrider-wheelset")
#: The lateral kinds' cases (docs/model.md §7): each preset runs its kind alone, the hunting analysis only.
BOGIE_CASES = KindCases("bogie", ("cooperrider",), ("cooperrider",))
WHEELSET_CASES = KindCases("wheelset", ("cooperrider-wheelset",), ("cooperrider-wheelset",))
LATERAL_CASES = (BOGIE_CASES, WHEELSET_CASES)
#: The full 3D wagon: on identical rails (the paper's case: its reduction to the half model) and on the two
#: unequal-rail presets (roll excited), which only the full model runs.
FULL_PRESETS = ("paper", "paper-antiphase-rails", "paper-right-rail-flat")
FULL_ONLY_PRESETS = ("paper-antiphase-rails", "paper-right-rail-flat")
NONLINEAR_PRESETS = ("empty-wagon", "empty-wagon-large-irregularity")
#: The random-track cases: the paper's wagon (near linear: the linear prediction must hold) and the empty one
#: (light wheel loads: contacts open, where the prediction should fail) on FRA class 5 track.
RANDOM_PRESETS = ("paper-fra-5", "empty-wagon-fra-5")
#: The quick and tiny studies' cases: one nonlinear case (the contact-loss one), one random-track case, one with
#: unequal rails for the full wagon, and the single wheelset (the cheaper lateral kind) for the hunting section.
QUICK_PRESETS = ("paper", "empty-wagon-large-irregularity", "paper-fra-5", "paper-antiphase-rails",
                 "cooperrider-wheelset")


#: The regime maps of the default report (docs/analyses.md §9), sized for 2 cores: the empty wagon's quarter model over
#: 60-160 km/h, irregularity depth 5-40 mm, and car-body mass from the empty (1.5e4 kg) to the loaded wagon
#: (9.03e5 kg, Table 1; the pitch inertia stays the empty wagon's). A finer map runs on a cluster with
#: ``wagon-study regime-map --executor dask`` (README).
DEFAULT_MAP_SPEEDS_KMH = (60.0, 80.0, 100.0, 120.0, 140.0, 160.0)
DEFAULT_REGIME_MAPS = (
    RegimeMapSpec("depth", "empty-wagon", "quarter", DEFAULT_MAP_SPEEDS_KMH,
                  VaryAxis.linspace("track.irregularity_depth_m", 0.005, 0.04, 4)),
    RegimeMapSpec("mass", "empty-wagon", "quarter", DEFAULT_MAP_SPEEDS_KMH,
                  VaryAxis.linspace("carbody.mass_kg", 1.5e4, 9.03e5, 4)),
)


#: The speeds [km/h] at which every engine shoots the stable hunting cycle, so that cycles, periods and multipliers
#: compare point by point: inside every configuration's branch (the bogie's 40-point one reaches 170.4 km/h, the
#: wheelset's 20-point one 534.3 km/h, measured).
BOGIE_CHECK_KMH = (170.0,)
WHEELSET_CHECK_KMH = (534.0,)


def _hunting(settings: HuntingTaskSettings) -> tuple[RoleRun, ...]:
    return (RoleRun("hunting", (STATIC_PLACEHOLDER_KMH,), settings),)


#: The lateral kinds' hunting analysis (docs/analyses.md §11): the bogie over 72-360 km/h, the stiffly held single
#: wheelset (its Hopf point near 530 km/h) over 360-720 km/h. An engine under test without an exact tangent
#: continues the branch with forward-difference monodromies at twice the arclength step and 40 points: its
#: central-difference branch of 100 points took 9.5 min for the bogie (25 copies a monodromy), against the
#: reference's 20 s; the engines are compared on the critical speeds, which the step does not change. Its brute force
#: runs at 3 speeds instead of 5 (each start 42 s of motion: about 20 s of Exudyn's bogie).
LATERAL_SIZING = (
    KindSizing("bogie", roles=_hunting(HuntingTaskSettings(check_speeds_kmh=BOGIE_CHECK_KMH)),
               tested_roles=_hunting(HuntingTaskSettings(n_points=40, ds=1.0, monodromy="fd-forward",
                                                         brute_speeds=3, check_speeds_kmh=BOGIE_CHECK_KMH))),
    KindSizing("wheelset", roles=_hunting(HuntingTaskSettings(speed_min_kmh=360.0, speed_max_kmh=720.0,
                                                              speed_step_kmh=2.0, check_speeds_kmh=WHEELSET_CHECK_KMH)),
               tested_roles=_hunting(HuntingTaskSettings(speed_min_kmh=360.0, speed_max_kmh=720.0,
                                                         speed_step_kmh=2.0, n_points=40, ds=1.0,
                                                         monodromy="fd-forward", brute_speeds=3,
                                                         check_speeds_kmh=WHEELSET_CHECK_KMH))),
)

#: The default study's size (see :func:`default_config`).
DEFAULT_SIZING = Sizing(
    grid_kmh=_grid(40.0, 300.0, 10.0),
    # Exudyn's half-model shooting costs ~25-60 s per speed (41 copies per Newton step)
    tested_grid_kmh=(60.0, 100.0, 120.0, 160.0, 200.0, 250.0),
    lyapunov_grid_kmh=(60.0, 100.0, 160.0, 250.0),
    figure_speeds_kmh=PAPER_FIGURE_SPEEDS_KMH,
    tested_figure_speeds_kmh=(75.0, 100.0, 120.0),
    settled_speeds_kmh=(70.0, 85.0, 100.0, 120.0),
    # an Exudyn settled column needs ~4000 periods (|mu|max ~ 0.999 per period to 1 %): ~3-4 min each
    tested_settled_speeds_kmh=(),
    settling_speeds_kmh=(100.0,),
    nonlinear_grid_kmh=_grid(40.0, 300.0, 20.0),
    nonlinear_settled_speeds_kmh=(60.0, 100.0, 140.0, 160.0, 180.0, 200.0, 260.0),
    # inside (60, 160-200 km/h: contact loss, spread Poincaré sets in the quarter model) and outside
    nonlinear_tested_speeds_kmh=(60.0, 100.0, 160.0, 180.0, 260.0),
    nonlinear_lyapunov_speeds_kmh=(60.0, 100.0, 160.0, 180.0, 260.0),
    # every case, the empty wagon at 11.2 mm included: measured ~120 CPU-s for its quarter-model
    # nonlinear roles, as for the 30 mm case
    tested_cases=None,
    nonlinear_tested_models=("quarter",),
    bf_short=BifurcationSettings(mode="fixed", transient_periods=100, n_samples=30, samples_per_period=32),
    # settled to 1 % of the motion's size: a diagram cannot show finer spread; the cap bounds the cost
    # (|mu|max ~ 0.9988 per period at 100 km/h: 1 % takes ~3800 periods)
    bf_settled=BifurcationSettings(
        mode="settled", transient_periods=100, n_samples=30, samples_per_period=32, settle_tol=1.0e-2,
        max_transient_periods=4000, settle_chunk_periods=100, contact=False,
    ),
    orbit_baseline=chain_orbit(profile_samples_per_period=200),
    # an engine without an exact tangent: central differences (forward ones were measured to differ from the
    # reference's exact tangent by ~6e-4 in |mu|, too coarse to check an engine)
    orbit_tested=chain_orbit(monodromy="fd-central", profile_samples_per_period=200),
    orbit_fd=chain_orbit(monodromy="fd-central", profile_samples_per_period=64),
    lyap_tangent=LyapunovSettings(method="tangent", transient_periods=50, n_periods=150, n_blocks=6),
    lyap_benettin=LyapunovSettings(method="benettin", transient_periods=50, n_periods=150, n_blocks=6),
    rosenstein=RosensteinSettings(transient_periods=50, n_periods=100),
    signals=SignalsSettings(),
    settling=SettlingSettings(duration_s=3000.0),
    # 70, 100 and 120 km/h are the paper's focus; a 60 s record after the profile's 5 s ramp-in
    ride_speeds_kmh=(60.0, 70.0, 100.0, 120.0, 160.0),
    tested_ride_speeds_kmh=(70.0, 100.0, 120.0),
    ride=RideSettings(duration_s=65.0, transient_s=5.0),
    # the full 3D wagon: orbits of the reference over the paper's focus, one 20 s record (51 periods at 100 km/h)
    kinds=(KindSizing(
        FULL_KIND,
        orbit_speeds_kmh=(60.0, 80.0, 100.0, 120.0, 140.0, 160.0),
        run_speeds_kmh=(100.0,),
        tested_run_speeds_kmh=(100.0,),
        # an engine under test shoots the full wagon's orbit at one speed: Exudyn's FD shooting of 17 DOF over
        # 69 copies takes minutes there (benchmarks workload 8; the study's stored wall_s), the reference's 0.4 s
        tested_orbit_speeds_kmh=(100.0,),
    ), *LATERAL_SIZING),
)


def default_config() -> StudyConfig:
    """The embedded defaults of ``wagon-study report``: a few minutes on 2 cores.

    Sized from measured per-task costs (2 workers, 2 cores; README's Quick-start states the wall
    time): the reference costs ~0.3-0.5 us per step, Exudyn ~10-17 us per step and, for shooting,
    2 n + 1 copies per Newton step, so Exudyn runs on coarse grids and on the quarter model only
    in the nonlinear cases.
    """
    return build_config(
        "default", tuple(Case(p, load_preset(p)) for p in REPORT_PRESETS), ("quarter", "half"), DEFAULT_SIZING,
        nonlinear_cases=NONLINEAR_PRESETS, random_cases=RANDOM_PRESETS,
        kind_cases=(KindCases(FULL_KIND, FULL_PRESETS, FULL_ONLY_PRESETS), *LATERAL_CASES),
        regime_maps=DEFAULT_REGIME_MAPS,
    )


#: The quick and tiny studies' full wagon: on identical rails in the paper case, alone on antiphase rails; and the
#: single wheelset's hunting.
QUICK_KIND_CASES = (KindCases(FULL_KIND, ("paper", "paper-antiphase-rails"), ("paper-antiphase-rails",)),
                    WHEELSET_CASES)

#: The quick and tiny studies' wheelset: 20 cycles of the branch and one ramp (measured on 2 cores: 0.6 s on the
#: reference, 16 s on Exudyn with forward-difference monodromies).
_QUICK_WHEELSET = HuntingTaskSettings(speed_min_kmh=360.0, speed_max_kmh=720.0, speed_step_kmh=4.0, n_points=20,
                                      ds=1.0, ramp_decelerations=(0.5,), brute_speeds=2,
                                      check_speeds_kmh=WHEELSET_CHECK_KMH)
QUICK_LATERAL_SIZING = KindSizing("wheelset", roles=_hunting(_QUICK_WHEELSET), tested_roles=_hunting(
    dataclasses.replace(_QUICK_WHEELSET, monodromy="fd-forward")))

#: The quick study's size: the default's on coarser grids and shorter runs.
QUICK_SIZING = dataclasses.replace(
    DEFAULT_SIZING,
    grid_kmh=(60.0, 75.0, 85.0, 100.0, 120.0),
    tested_grid_kmh=(100.0,),
    lyapunov_grid_kmh=(100.0,),
    figure_speeds_kmh=(75.0, 100.0),
    tested_figure_speeds_kmh=(100.0,),
    settled_speeds_kmh=(100.0,),
    tested_settled_speeds_kmh=(),
    settling_speeds_kmh=(100.0,),
    nonlinear_grid_kmh=(60.0, 100.0, 170.0, 200.0),
    nonlinear_settled_speeds_kmh=(170.0,),
    nonlinear_tested_speeds_kmh=(170.0,),
    nonlinear_lyapunov_speeds_kmh=(170.0,),
    bf_short=dataclasses.replace(DEFAULT_SIZING.bf_short, transient_periods=50, n_samples=12),
    bf_settled=dataclasses.replace(DEFAULT_SIZING.bf_settled, transient_periods=50, n_samples=12,
                                   max_transient_periods=800),
    orbit_baseline=chain_orbit(profile_samples_per_period=64),
    orbit_tested=chain_orbit(monodromy="fd-central", profile_samples_per_period=64),
    orbit_fd=chain_orbit(monodromy="fd-central", profile_samples_per_period=64),
    lyap_tangent=dataclasses.replace(DEFAULT_SIZING.lyap_tangent, transient_periods=30, n_periods=60),
    lyap_benettin=dataclasses.replace(DEFAULT_SIZING.lyap_benettin, transient_periods=20, n_periods=40),
    rosenstein=RosensteinSettings(transient_periods=30, n_periods=40),
    signals=SignalsSettings(transient_periods=20, n_periods=16, samples_per_period=32),
    signals_orbit=SignalsSettings(transient_periods=0, n_periods=16, samples_per_period=32),
    settling=SettlingSettings(duration_s=400.0, max_points=300),
    tested_cases=("paper", "empty-wagon-large-irregularity", "paper-fra-5", "cooperrider-wheelset"),
    ride_speeds_kmh=(100.0,),
    tested_ride_speeds_kmh=(100.0,),
    ride=RideSettings(duration_s=35.0, transient_s=5.0),
    # Exudyn's full-wagon orbit alone takes minutes: the default report's, not the quick one's (nor the tests')
    kinds=(KindSizing(FULL_KIND, orbit_speeds_kmh=(100.0,), run_speeds_kmh=(100.0,)), QUICK_LATERAL_SIZING),
)


def quick_config() -> StudyConfig:
    """``report --quick``: the same study on coarser grids and shorter runs (about a minute).

    Only the 30 mm nonlinear case (the contact-loss case); the empty wagon at 11.2 mm is in the default.
    """
    return build_config(
        "quick", tuple(Case(p, load_preset(p)) for p in QUICK_PRESETS), ("quarter", "half"),
        QUICK_SIZING, nonlinear_cases=("empty-wagon-large-irregularity",), nonlinear_models=("quarter",),
        random_cases=("paper-fra-5",),
        kind_cases=QUICK_KIND_CASES,
        # the quick study has no empty-wagon case: the depth map varies the 30 mm case's depth
        regime_maps=(RegimeMapSpec("depth", "empty-wagon-large-irregularity", "quarter", (60.0, 110.0, 160.0),
                                   VaryAxis.linspace("track.irregularity_depth_m", 0.005, 0.04, 2)),),
    )


#: The test suite's study size: the quick one on one model and fewer speeds (same code path).
TINY_SIZING = dataclasses.replace(
    QUICK_SIZING,
    grid_kmh=(75.0, 100.0),
    tested_grid_kmh=(100.0,),
    lyapunov_grid_kmh=(100.0,),
    figure_speeds_kmh=(100.0,),
    tested_cases=("paper", "cooperrider-wheelset"),
    nonlinear_grid_kmh=(170.0,),
    nonlinear_tested_speeds_kmh=(170.0,),
    nonlinear_lyapunov_speeds_kmh=(170.0,),
    bf_short=dataclasses.replace(QUICK_SIZING.bf_short, transient_periods=20, n_samples=8),
    bf_settled=dataclasses.replace(QUICK_SIZING.bf_settled, transient_periods=20, n_samples=8,
                                   max_transient_periods=200),
    lyap_tangent=dataclasses.replace(QUICK_SIZING.lyap_tangent, transient_periods=10, n_periods=30),
    lyap_benettin=dataclasses.replace(QUICK_SIZING.lyap_benettin, transient_periods=10, n_periods=30),
    rosenstein=RosensteinSettings(transient_periods=10, n_periods=30),
    signals=SignalsSettings(transient_periods=10, n_periods=8, samples_per_period=32),
    signals_orbit=SignalsSettings(transient_periods=0, n_periods=8, samples_per_period=32),
    settling=SettlingSettings(duration_s=60.0, max_points=100),
    ride_speeds_kmh=(100.0,),
    tested_ride_speeds_kmh=(),
    ride=RideSettings(duration_s=25.0, transient_s=5.0),
    kinds=(KindSizing(FULL_KIND, orbit_speeds_kmh=(100.0,)), QUICK_LATERAL_SIZING),
)


def tiny_config() -> StudyConfig:
    """The test suite's study: :func:`quick_config` on one model and fewer speeds (same code path)."""
    return build_config(
        "tiny", tuple(Case(p, load_preset(p)) for p in QUICK_PRESETS), ("quarter",),
        TINY_SIZING, nonlinear_cases=("empty-wagon-large-irregularity",), nonlinear_models=("quarter",),
        random_cases=("paper-fra-5",),
        kind_cases=QUICK_KIND_CASES,
        regime_maps=(RegimeMapSpec("depth", "empty-wagon-large-irregularity", "quarter", (100.0,),
                                   VaryAxis.linspace("track.irregularity_depth_m", 0.01, 0.03, 2)),),
    )


CONFIGS = {"default": default_config, "quick": quick_config, "tiny": tiny_config}
