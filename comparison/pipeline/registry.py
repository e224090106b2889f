"""The registry of engines: the only way ``comparison`` and the CLI reach an engine, and what each one can do.

An engine is one :class:`EngineSpec` entry of :data:`ENGINES`: its factory as a ``"module:function"``
string (imported on first use, so importing ``comparison`` never imports Exudyn), the model kinds,
kinematics and integrators it offers, whether it has an exact tangent-linear flow, the integrator of
trajectory-only analyses, its relative cost, and its source package (which enters the code version of
every stored result, :func:`comparison.pipeline.tasks.code_version`). Adding an engine is its package
plus one entry here; nothing else in ``comparison`` or ``reports`` names an engine.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

from wagon.layout import LATERAL_KINDS
from wagon.model import MODEL_KINDS, Model, SolverSettings
from wagon.parameters import WagonParameters


@dataclass(frozen=True)
class EngineTolerances:
    """How far an engine under test may be from the baseline in the same kinematics (``value <= tolerance``).

    Each field bounds one family of engine-error metrics (``comparison.study.metrics``); all are relative or
    dimensionless as those metrics state: the static state and wheel loads (of their size), natural frequencies
    (relative), damping ratios (absolute), a time history, a Poincaré set and an orbit's section point (of the
    motion's range), Floquet multipliers (absolute, matched), railway criteria (relative Sperling, absolute
    dQ/Q0). The defaults are those of an engine that integrates the same equations with RK4 at the study's step
    (h <= 1e-4 s dividing T): the cross-validation of the Exudyn wagon agreed with the reference to ~5e-12 of the
    range over 20 s, and 1e-6 allows round-off amplified over the longer runs (up to ~100 s) while still failing
    any modelling error (the smallest known, paper vs exact kinematics, is ~1e-3).
    """

    static: float = 1.0e-8  # Newton residuals ~1e-12 of the weight in both engines
    modes_frequency: float = 1.0e-5  # an engine's modes by numerical differentiation of its residual (~1e-7 rel)
    modes_damping: float = 1.0e-5
    time_history: float = 1.0e-6
    poincare: float = 1.0e-6
    orbit: float = 1.0e-6
    # central-difference multipliers against the reference's central-difference ones with the same relative step
    # (comparison.dynamics.orbits.FD_REL_STEP): the FD truncation error is the same for both and cancels; what does
    # not cancel is each engine's own round-off divided by the step: ~sqrt(N) eps |x| / h with h = 1e-6 *
    # FD_MIN_SCALE = 1e-7 on the near-zero velocity coordinates, N ~ 4000 steps, |x| ~ 0.05 m: ~1e-6 per engine,
    # raised by the close, lightly damped multiplier pairs. Measured (report --quick, 100 km/h): 4e-6 between
    # Exudyn and the reference, 2-3e-6 for the reference's FD against its exact tangent: two independent
    # round-off errors of that size, 1e-5.
    floquet: float = 1.0e-5
    # Sperling's index and dQ/Q0 are smooth functionals of the motion (a 0.3 power of a mean square, a minimum
    # force), so they inherit the motion's engine error (time_history, orbit)
    criteria: float = 1.0e-6
    # the lateral kinds' critical speeds (relative): V_L from a finite-difference Jacobian with one Richardson step
    # (comparison.dynamics.autonomous.state_jacobian) agrees with the exact one's to ~1e-9; V_NL and the ramp come
    # from cycles that strike the flange, whose kinks the reference locates and an engine without event location
    # steps across, off by O(h^2) per crossing (measured ~1e-6 of the motion at h = 1e-4 s,
    # tests/test_lateral_exudyn.py)
    critical_speed: float = 1.0e-5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0.0 < value < math.inf:
                raise ValueError(f"tolerances.{f.name}: expected a positive number, got {value!r}")

    def of(self, key: str) -> float:
        """The tolerance of metric family ``key`` (a field name); ``KeyError`` naming the families otherwise."""
        if key not in self.keys():
            raise KeyError(f"tolerance: expected one of {', '.join(self.keys())}, got {key!r}")
        return float(getattr(self, key))

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


@dataclass(frozen=True)
class EngineSpec:
    """What one engine offers.

    Attributes
    ----------
    name : str
        The engine's name on the command line and in task keys.
    label : str
        Its name in the report's prose ("Exudyn").
    factory : str
        ``"module:function"`` with the signature
        ``factory(params, model, *, kinematics, solver, **options) -> Model``
        (``solver=None`` means the engine's default).
    source_package : str
        The folder holding the engine's code, relative to the project root with ``/`` (a top-level package,
        ``"reference_ode"``, or a subpackage, ``"mbs_models/exudyn"``): of its files, those its factory imports
        are hashed into the code version, and no other engine's are.
    models : tuple of str
        Model kinds (:data:`wagon.model.MODEL_KINDS`) it builds.
    kinematics : tuple of str
        Kinematics it supports; the first is its default.
    methods : tuple of str
        Integrators (``SolverSettings.method``); the first is its default. The engines validate their
        own settings; tests/test_conformance.py checks these lists against them.
    tangent_methods : tuple of str
        Integrators with which the engine offers the exact tangent-linear flow (``TangentModel``);
        empty when it has none (its Floquet multipliers then come from finite differences).
    trajectory_solver : SolverSettings or None
        The integrator of analyses that only integrate trajectories (brute-force columns); ``None``
        means the engine's default.
    relative_cost : float
        Cost of one integration step relative to the compiled reference's [-]; the scheduler starts
        the dearest chains first.
    distributions : tuple of str
        The third-party distributions the engine runs on (their versions are recorded in the report).
    split_flow_models : tuple of str
        The kinds whose factory takes ``flow_workers``: their flows' rows may be split over that many processes
        with the same bits (:mod:`wagon.split_flow`).
    tolerances : EngineTolerances
        Its engine error's bounds against the baseline (the baseline's own entry bounds round-off between two
        runs of the baseline, e.g. the full wagon against the half one).
    """

    name: str
    label: str
    factory: str
    source_package: str
    models: tuple[str, ...]
    kinematics: tuple[str, ...]
    methods: tuple[str, ...]
    tangent_methods: tuple[str, ...] = ()
    trajectory_solver: SolverSettings | None = None
    relative_cost: float = 1.0
    distributions: tuple[str, ...] = ()
    split_flow_models: tuple[str, ...] = ()
    tolerances: EngineTolerances = EngineTolerances()

    def __post_init__(self) -> None:
        if ":" not in self.factory:
            raise ValueError(f"engine {self.name!r}: factory: expected 'module:function', got {self.factory!r}")
        for field, values in (("models", self.models), ("kinematics", self.kinematics), ("methods", self.methods)):
            if not values:
                raise ValueError(f"engine {self.name!r}: {field}: expected at least one entry")
        unknown = set(self.models) - set(MODEL_KINDS)
        if unknown:
            raise ValueError(f"engine {self.name!r}: models: expected kinds of {MODEL_KINDS}, got {sorted(unknown)}")
        if not set(self.tangent_methods) <= set(self.methods):
            raise ValueError(f"engine {self.name!r}: tangent_methods must be among its methods {self.methods}")
        if not self.relative_cost > 0.0:
            raise ValueError(f"engine {self.name!r}: relative_cost: expected a positive number")
        if not set(self.split_flow_models) <= set(self.models):
            raise ValueError(f"engine {self.name!r}: split_flow_models must be among its models {self.models}")

    @property
    def has_exact_tangent(self) -> bool:
        return bool(self.tangent_methods)


#: Reference: the compiled adaptive DOP853 at rtol 5e-9 is both cheaper and more accurate than the default
#: RK4 at h <= 1e-4 s on the CLI's brute-force columns (64 dense samples per period): measured on the paper
#: quarter model at 40 km/h, 0.53 s vs 1.10 s per column, Poincare-sample error vs scipy DOP853 rtol 1e-12 of
#: 9.1e-12 vs 2.5e-10 of the motion; and at the benchmark's 1 sample per period 5.7e-10 vs 1.8e-7, the
#: baseline (scipy DOP853 rtol 1e-8) 9.4e-10 (benchmarks, workload 1a). rtol 5e-9, not 1e-8: Hairer's step
#: controller was measured 3 % less accurate than scipy's at equal rtol. The shooting and tangent analyses
#: keep the engine default: the exact tangent integrates with RK4.
REFERENCE_TRAJECTORY_SOLVER = SolverSettings(method="dop853-numba", rtol=5.0e-9, atol=1.0e-10)

#: Exudyn's per-step cost relative to the compiled reference: ~5.5 us per copy and step against ~1 us
#: (benchmarks, workloads 3c/3d).
EXUDYN_RELATIVE_COST = 5.0

#: MuJoCo's per-step cost relative to the compiled reference, with its compiled force callback: ~11 us per step of
#: the quarter wagon and ~17 us of the full one against ~1 us (python -m benchmarks.mujoco_step_cost).
MUJOCO_RELATIVE_COST = 10.0

#: The vertical kinds: the ones whose multibody models split a flow's rows over processes (wagon.split_flow).
VERTICAL_KINDS = tuple(k for k in MODEL_KINDS if k not in LATERAL_KINDS)

#: engine name -> what it offers (see :class:`EngineSpec`). The first entry is the default engine.
ENGINES: dict[str, EngineSpec] = {
    spec.name: spec
    for spec in (
        EngineSpec(
            name="reference", label="the reference ODE", factory="reference_ode:build_model",
            source_package="reference_ode",
            models=("quarter", "half", "full", "wheelset", "bogie"), kinematics=("paper", "exact"),
            methods=("rk4", "dop853-numba", "dop853"),
            tangent_methods=("rk4",), trajectory_solver=REFERENCE_TRAJECTORY_SOLVER, distributions=("numba",),
        ),
        EngineSpec(
            name="exudyn", label="Exudyn", factory="mbs_models.exudyn:build_model", source_package="mbs_models/exudyn",
            models=("quarter", "half", "full", "wheelset", "bogie"), kinematics=("exact",),
            methods=("rk44", "dopri5", "genalpha"),
            relative_cost=EXUDYN_RELATIVE_COST, distributions=("exudyn",), split_flow_models=VERTICAL_KINDS,
        ),
        EngineSpec(
            name="mujoco", label="MuJoCo", factory="mbs_models.mujoco:build_model", source_package="mbs_models/mujoco",
            models=("quarter", "half", "full", "wheelset", "bogie"), kinematics=("exact",), methods=("rk4",),
            relative_cost=MUJOCO_RELATIVE_COST, distributions=("mujoco-core",), split_flow_models=VERTICAL_KINDS,
        ),
    )
}

#: The engine every comparison measures against (the one with the exact tangent), and the default engine.
BASELINE_ENGINE = "reference"


def engine_names() -> tuple[str, ...]:
    return tuple(ENGINES)


def engine_spec(engine: str) -> EngineSpec:
    """The entry of ``engine``; ``ValueError`` naming the known engines otherwise."""
    try:
        return ENGINES[engine]
    except KeyError:
        raise ValueError(f"engine: expected one of {', '.join(ENGINES)}, got {engine!r}") from None


def trajectory_solver(engine: str) -> SolverSettings | None:
    """The integrator of ``engine``'s trajectory-only analyses (``None``: its default)."""
    return engine_spec(engine).trajectory_solver


def _factory(engine: str) -> Callable[..., Model]:
    module_name, func_name = engine_spec(engine).factory.split(":")
    return getattr(importlib.import_module(module_name), func_name)


def check_engine_options(engine: str, model: str, kinematics: str | None) -> str:
    """Validate engine/model/kinematics before anything is built; return the kinematics to use."""
    spec = engine_spec(engine)
    if model not in MODEL_KINDS:
        raise ValueError(f"model: expected {' or '.join(MODEL_KINDS)}, got {model!r}")
    if model not in spec.models:
        raise ValueError(f"model: engine {engine!r} builds {' or '.join(spec.models)}, got {model!r}")
    if kinematics is None:
        return spec.kinematics[0]
    if kinematics not in spec.kinematics:
        raise ValueError(f"kinematics: engine {engine!r} supports {' or '.join(spec.kinematics)}, got {kinematics!r}")
    return kinematics


def build_model(
    engine: str,
    params: WagonParameters,
    model: str = "quarter",
    *,
    kinematics: str | None = None,
    solver: SolverSettings | None = None,
    **options: Any,
) -> Model:
    """Build ``model`` (a kind of :data:`wagon.model.MODEL_KINDS`) on ``engine`` (a key of :data:`ENGINES`)."""
    kin = check_engine_options(engine, model, kinematics)
    return _factory(engine)(params, model, kinematics=kin, solver=solver, **options)
