"""The study plan: validated configs, stable keys, every role planned (comparison.study)."""

from __future__ import annotations

import dataclasses

import pytest

from comparison.study import EXUDYN, REF_PAPER, ROLES, default_config, plan_study, quick_config, tiny_config


def test_plans_are_pure_and_keys_stable():
    a, b = plan_study(quick_config()), plan_study(quick_config())
    assert [p.task.key for p in a.items] == [p.task.key for p in b.items]


@pytest.mark.parametrize("make", [default_config, quick_config, tiny_config])
def test_every_role_is_planned(make):
    plan = plan_study(make())
    assert {p.role for p in plan.items} >= set(ROLES) - ({"bf_settled"} if not make().settled_speeds_kmh else set())
    # Exudyn never runs the reference-only analyses
    assert not plan.select(variant=EXUDYN, role="lyap_tangent")
    assert not plan.select(variant=EXUDYN, role="rosenstein")
    # the orbit chain is seeded along increasing speed
    chain = plan.select(case="paper", model=make().models[0], variant=REF_PAPER, role="orbit")
    assert chain[0].task.seed_from is None
    assert all(q.task.seed_from == p.task.key for p, q in zip(chain, chain[1:], strict=False))


def test_default_report_covers_both_cases_models_engines():
    c = default_config()
    assert [x.name for x in c.cases] == ["paper", "empty-wagon"] and c.models == ("quarter", "half")
    assert set(c.figure_speeds_kmh) == {70.0, 75.0, 85.0, 100.0, 110.0, 120.0}
    assert min(c.grid_kmh) == 40.0 and max(c.grid_kmh) == 300.0


@pytest.mark.parametrize(
    "change, field",
    [({"models": ("third",)}, "models"), ({"grid_kmh": (0.0,)}, "grid_kmh"), ({"grid_kmh": ()}, "grid_kmh"),
     ({"figure_speeds_kmh": (70.0, 70.0)}, "figure_speeds_kmh"), ({"exudyn_cases": ("nope",)}, "exudyn_cases")],
)
def test_bad_config_is_refused_naming_the_field(change, field):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(tiny_config(), **change)
