"""The study plan: validated configs, stable keys, every role planned (comparison.study)."""

from __future__ import annotations

import dataclasses

import pytest

from comparison.study.config import (
    REF_EXACT,
    REF_PAPER,
    ROLES,
    TINY_SIZING,
    RoleRun,
    Variant,
    VariantRuns,
    build_config,
    default_config,
    quick_config,
    study_solver,
    tiny_config,
)
from comparison.study.plan import plan_study

EXUDYN = Variant("exudyn", "exact")


def test_plans_are_pure_and_keys_stable():
    a, b = plan_study(quick_config()), plan_study(quick_config())
    assert [p.task.key for p in a.items] == [p.task.key for p in b.items]


@pytest.mark.parametrize("make", [default_config, quick_config, tiny_config])
def test_every_role_is_planned(make):
    plan = plan_study(make())
    # the tiny study runs no engine under test in its nonlinear case and on random track, so it plans no attractor
    # statistics and no noise-floor rides
    not_in_tiny = {"invariants", "invariants_floor", "ride_floor"} if make is tiny_config else set()
    assert {p.role for p in plan.items} >= set(ROLES) - not_in_tiny
    # Exudyn never runs the reference-only analyses
    assert not plan.select(variant=EXUDYN, role="lyap_tangent")
    assert not plan.select(variant=EXUDYN, role="rosenstein")
    # the orbit chain is seeded along increasing speed
    chain = plan.select(case="paper", model=make().models[0], variant=REF_PAPER, role="orbit")
    assert chain[0].task.seed_from is None
    assert all(q.task.seed_from == p.task.key for p, q in zip(chain, chain[1:], strict=False))


def test_default_report_covers_every_case_model_engine():
    c = default_config()
    assert [x.name for x in c.cases][:3] == ["paper", "empty-wagon", "empty-wagon-large-irregularity"]
    # the random-track cases (issue 11) and the full model's unequal-rail cases (issue 10) follow
    assert set(c.random_cases) == {"paper-fra-5", "empty-wagon-fra-5"}
    assert set(c.only_kind_cases("full")) == {"paper-antiphase-rails", "paper-right-rail-flat"}
    assert c.models == ("quarter", "half")
    assert c.models_of("paper") == ("quarter", "half", "full")
    # Exudyn runs every case, the empty wagon included (issue 15)
    plan_ = plan_study(c)
    assert {p.case for p in plan_.select(variant=EXUDYN)} == {x.name for x in c.cases}
    assert set(c.figure_speeds_kmh) == {70.0, 75.0, 85.0, 100.0, 110.0, 120.0}
    assert min(c.grid_kmh) == 40.0 and max(c.grid_kmh) == 300.0
    plan = plan_study(c)
    # the contact-loss case runs both engines, never the paper kinematics
    assert plan.select(case="empty-wagon-large-irregularity", variant=EXUDYN, role="lyap_benettin")
    assert not plan.select(case="empty-wagon-large-irregularity", variant=REF_PAPER)


def test_attractor_signals_start_on_the_orbit_of_their_speed():
    plan = plan_study(quick_config())
    items = plan.select(role="signals_orbit")
    assert items
    for p in items:
        orbit = plan.find(p.case, p.model, p.variant, "orbit", p.speed_kmh)
        assert orbit is not None and p.task.seed_from == orbit.task.key


def test_every_task_records_its_engines_own_solver():
    import dataclasses

    from mbs_models.exudyn.solver import DEFAULT_SOLVER
    from reference_ode.model import ReferenceModel

    # the engines' own defaults, read from the engines (the study states them, never changes them)
    reference_default = next(f for f in dataclasses.fields(ReferenceModel) if f.name == "solver").default_factory()
    from comparison.pipeline.registry import trajectory_solver

    for p in plan_study(quick_config()).items:
        expected = DEFAULT_SOLVER if p.variant.engine == "exudyn" else reference_default
        if p.role == "regime_map_bf":
            # the regime maps' brute force integrates as `wagon-study regime-map` does by default
            expected = trajectory_solver("reference")
        assert p.task.solver == expected, p.task.label()


@pytest.mark.parametrize("make", [default_config, quick_config, tiny_config])
def test_exudyn_floquet_has_a_reference_with_the_same_monodromy_method(make):
    # every Exudyn orbit, figure speeds included (the default's 75 km/h lacked one: a MISSING Floquet cell)
    plan = plan_study(make())
    for p in plan.select(variant=EXUDYN, role="orbit"):
        fd = plan.find(p.case, p.model, REF_EXACT, "orbit_fd", p.speed_kmh)
        assert fd is not None and fd.task.settings.monodromy == p.task.settings.monodromy == "fd-central"


@pytest.mark.parametrize(
    "change, field",
    [({"models": ("third",)}, "models"), ({"grid_kmh": (0.0,)}, r"bf_short\.speeds_kmh"),
     ({"grid_kmh": ()}, r"bf_short\.speeds_kmh"), ({"figure_speeds_kmh": (70.0, 70.0)}, r"signals\.speeds_kmh"),
     ({"tested_cases": ("nope",)}, r"variants\[exudyn/exact\]\.cases")],
)
def test_bad_config_is_refused_naming_the_field(change, field):
    models = change.pop("models", ("quarter",))
    with pytest.raises(ValueError, match=field):
        build_config("bad", tiny_config().cases, models, dataclasses.replace(TINY_SIZING, **change),
                     nonlinear_cases=("empty-wagon-large-irregularity",), nonlinear_models=("quarter",))


def test_a_variant_cannot_run_a_role_its_engine_cannot():
    runs = VariantRuns(EXUDYN, study_solver(EXUDYN.engine), ())
    with pytest.raises(ValueError, match="lyap_tangent needs an exact tangent"):
        dataclasses.replace(runs, linear=(RoleRun("lyap_tangent", (100.0,), TINY_SIZING.lyap_tangent),))


def test_the_study_is_variants_times_roles_with_no_engine_specific_field():
    c = tiny_config()
    fields = {f.name for f in dataclasses.fields(c)}
    assert not any("exudyn" in f for f in fields), fields
    mujoco = Variant("mujoco", "exact")
    assert {r.variant for r in c.variants} == {REF_PAPER, REF_EXACT, EXUDYN, mujoco}
    # an engine without exact tangent gets the baseline's FD orbit at its own orbit speeds
    plan = plan_study(c)
    fd = {(p.case, p.model, p.speed_kmh) for p in plan.select(variant=REF_EXACT, role="orbit_fd")}
    exu = {(p.case, p.model, p.speed_kmh) for p in plan.select(variant=EXUDYN, role="orbit")}
    mj = {(p.case, p.model, p.speed_kmh) for p in plan.select(variant=mujoco, role="orbit")}
    assert fd == exu | mj and mj and mj <= exu


@pytest.mark.parametrize("make", [default_config, quick_config, tiny_config])
def test_regime_maps_are_planned_in_full(make):
    from comparison.study.plan import regime_map_plan

    config = make()
    plan = plan_study(config)
    keys = {p.task.key for p in plan.items}
    assert config.regime_maps
    for spec in config.regime_maps:
        rplan = regime_map_plan(config, spec)
        # the report reads back exactly the tasks the study computes: every cell's two tasks are planned
        assert {t.key for t in rplan.tasks()} <= keys
        assert rplan.shape == (len(spec.axis.values), len(spec.speeds_kmh))


def test_a_regime_map_must_vary_a_case_of_the_study():
    from comparison.study.regime_map import RegimeMapSpec, VaryAxis

    bad = RegimeMapSpec("x", "no-such-case", "quarter", (100.0,), VaryAxis.linspace("carbody.mass_kg", 1e4, 2e4, 2))
    with pytest.raises(ValueError, match="regime_maps"):
        dataclasses.replace(tiny_config(), regime_maps=(bad,))


def test_noise_floor_rides_are_the_baselines_at_every_speed_an_engine_under_test_rides():
    c = default_config()
    plan_ = plan_study(c)
    for case in c.random_cases:
        for model in c.models_of(case):
            tested = {p.speed_kmh for p in plan_.select(case=case, model=model, variant=EXUDYN, role="ride")}
            floor = plan_.select(case=case, model=model, role="ride_floor")
            assert tested and {p.speed_kmh for p in floor} == tested
            assert {p.variant for p in floor} == {REF_EXACT}
            assert sorted({p.task.settings.perturbation_index for p in floor}) == list(range(1, c.floor_runs))


@pytest.mark.parametrize("make", [quick_config, tiny_config])
def test_the_quick_and_test_studies_leave_out_exudyns_200_s_full_wagon_orbit(make):
    assert not plan_study(make()).select(model="full", variant=EXUDYN, role="orbit")
    assert plan_study(default_config()).select(model="full", variant=EXUDYN, role="orbit")


def test_a_model_kind_with_roles_of_its_own_is_an_axis_of_the_study():
    """The full wagon is a kind with its own roles in the cases that list it, not a group of cases."""
    from comparison.study.config import CASE_GROUPS, KindCases, KindRuns

    c = tiny_config()
    assert "full" not in CASE_GROUPS
    assert c.models_of("paper") == ("quarter", "full") and c.models_of("paper-antiphase-rails") == ("full",)
    assert c.group_of("paper", "full") == "full" and c.group_of("paper", "quarter") == "linear"
    plan = plan_study(c)
    full = {(p.variant.label, p.role) for p in plan.items if p.model == "full"}
    # the full model's own roles, not the linear cases' (no brute force, no Lyapunov exponent)
    assert {r for _, r in full} <= {"static", "orbit", "signals", "orbit_fd"} and ("reference/exact", "orbit") in full
    with pytest.raises(ValueError, match=r"kind_cases\[full\]: only .* must be among its cases"):
        KindCases("full", ("paper",), ("paper-antiphase-rails",))
    with pytest.raises(ValueError, match="kind: expected one of"):
        KindRuns("third", ())
    with pytest.raises(ValueError, match=r"kind_cases\[full\]: .* are not all among the cases"):
        dataclasses.replace(c, kind_cases=(KindCases("full", ("nowhere",)),))
    with pytest.raises(ValueError, match="a model kind is listed twice"):
        runs = c.runs_of(REF_EXACT)
        dataclasses.replace(runs, kinds=(*runs.kinds, *runs.kinds))
