"""The registry of analyses is the one list: task names, study roles, metric families and links derive from it."""

from __future__ import annotations

import inspect

import pytest

from comparison.pipeline import analyses, runners
from comparison.pipeline.analyses import ANALYSES, METRIC_FAMILIES, ROLE_ANALYSIS, AnalysisSpec
from comparison.pipeline.tasks import Task
from comparison.study.config import DERIVED_ROLES, ROLES, TINY_SIZING, RoleRun


def test_every_runner_is_registered_once_with_its_types():
    run_functions = {name for name, f in inspect.getmembers(runners, inspect.isfunction)
                     if name.startswith("run_") and f.__module__ == runners.__name__}
    assert {spec.runner.__name__ for spec in ANALYSES.values()} == run_functions
    for spec in ANALYSES.values():
        assert spec.runner_path == f"comparison.pipeline.runners:{spec.runner.__name__}"
        assert getattr(spec.result, "result_type", ""), spec.name  # stored results round-trip by their type


def test_roles_and_metric_families_derive_from_the_registry():
    assert set(ROLE_ANALYSIS) == set(ROLES) and set(DERIVED_ROLES) <= set(ROLES)
    assert len(set(ROLES)) == len(ROLES)  # a role runs one analysis
    assert ROLE_ANALYSIS["bf_short"] == ROLE_ANALYSIS["bf_settled"] == "bifurcation"
    assert ROLE_ANALYSIS["orbit_fd"] == "orbit" and "orbit_fd" in DERIVED_ROLES
    assert METRIC_FAMILIES[:2] == ("static", "modes") and len(set(METRIC_FAMILIES)) == len(METRIC_FAMILIES)
    assert analyses.FAMILY_SECTIONS == {"statistics": "nonlinear", "criteria": "ride", "psd": "ride",
                                        "critical_speeds": "hunting"}


def test_a_role_refuses_the_settings_of_another_analysis():
    with pytest.raises(ValueError, match=r"bf_short\.settings: expected BifurcationSettings \(the bifurcation "
                                         r"analysis\), got LyapunovSettings"):
        RoleRun("bf_short", (100.0,), TINY_SIZING.lyap_benettin)


def test_a_task_names_a_registered_analysis_or_a_runner_path():
    from wagon.parameters import load_preset

    with pytest.raises(ValueError, match="analysis: expected one of static_modes, signals"):
        Task(engine="reference", model="quarter", kinematics="paper", params=load_preset("paper"), speed_m_s=20.0,
             analysis="bifurcations", settings=TINY_SIZING.bf_short)
    with pytest.raises(ValueError, match="settings: expected a frozen dataclass"):
        AnalysisSpec("x", runners.run_orbit, dict, runners.OrbitPoint)
