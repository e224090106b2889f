"""Known-answer tests of the metric building blocks and verdicts (comparison.study.metrics)."""

from __future__ import annotations

import math

import numpy as np
from standin_plan import Planned, StandInPlan, read_from_dict

from comparison.dynamics.orbits import match_multipliers
from comparison.dynamics.results import OrbitResult
from comparison.study.metrics import (
    Metric,
    bifurcation_brackets,
    hausdorff,
    relative_max_difference,
    verdict_matrix,
    verdict_of,
)
from wagon.model import Status

#: The engine-error comparison of Exudyn.
ENG = "engine:exudyn"


def test_hausdorff_of_shifted_sets_is_the_shift():
    a = np.array([[0.0, 0.0], [1.0, 0.0]])
    # b = a shifted by (0, 0.5) plus one extra point at distance 2 from every point of a
    b = np.array([[0.0, 0.5], [1.0, 0.5], [0.5, 2.0 + 0.0]])
    # farthest b-point from a: (0.5, 2) at distance sqrt(0.25 + 4)
    assert math.isclose(hausdorff(a, b), math.sqrt(4.25), rel_tol=1e-15)
    assert hausdorff(a, a) == 0.0


def test_multipliers_are_matched_not_compared_by_position():
    a = np.array([0.9 + 0.1j, 0.9 - 0.1j, 0.2])
    b = np.array([0.2 + 1e-6, 0.9 - 0.1j, 0.9 + 0.1j])  # same set, other order, one moved by 1e-6
    assert math.isclose(match_multipliers(a, b), 1e-6, rel_tol=1e-6)


def test_relative_max_difference_per_column_range():
    a = np.array([[1.0, 10.0], [2.0, 30.0]])
    b = np.array([[1.1, 10.0], [2.0, 31.0]])
    # column 0: 0.1 / 1, column 1: 1 / 20
    assert math.isclose(relative_max_difference(a, b, np.array([1.0, 20.0])), 0.1, rel_tol=1e-12)
    # a zero-range column is skipped (its difference has no scale)
    assert math.isclose(relative_max_difference(a, b, np.array([0.0, 20.0])), 0.05, rel_tol=1e-12)
    # a column that barely moves is measured against RANGE_REL_FLOOR of the largest range, not its own
    from comparison.study.metrics import RANGE_REL_FLOOR

    big = 1.0e3
    assert math.isclose(relative_max_difference(np.array([[0.0]]), np.array([[1e-12]]), np.array([1e-8])), 1e-4,
                        rel_tol=1e-9)  # alone, its own range
    assert math.isclose(relative_max_difference(np.array([[0.0, 0.0]]), np.array([[1e-12, 0.0]]),
                                                np.array([1e-8, big])), 1e-12 / (RANGE_REL_FLOOR * big),
                        rel_tol=1e-9)


def _orbit(mults) -> OrbitResult:
    n = len(mults)
    return OrbitResult(speed=1.0, period_n=1, period_s=1.0, t0_s=0.0, converged=True, residual=0.0, iterations=1,
                       poincare_state=np.zeros(n), monodromy=np.eye(n), multipliers=np.asarray(mults, dtype=complex),
                       stable=all(abs(m) < 1 for m in mults), mle_per_s=0.0, monodromy_method="tangent",
                       fd_rel_step=0.0, tol=1e-10, status=Status.SUCCESS)


def test_bifurcation_brackets_find_where_a_multiplier_leaves_the_circle():
    series = [(60.0, _orbit([0.5, 0.1])), (70.0, _orbit([0.9, 0.1])), (80.0, None), (90.0, _orbit([-1.2, 0.1])),
              (100.0, _orbit([-1.3, 0.1]))]
    # the failed shooting at 80 merges its neighbours' interval
    assert bifurcation_brackets(series) == [(70.0, 90.0, "0->1 outside")]
    assert bifurcation_brackets(series[:2]) == []


def test_verdicts_and_matrix():
    assert verdict_of(1.0, 1.0) == "pass" and verdict_of(1.5, 1.0) == "fail" and verdict_of(math.nan, 1) == "missing"

    def m(value, tol, speed):
        return Metric("paper", "quarter", ENG, "orbit", "x", speed, value, tol, "-", verdict_of(value, tol), "",
                      "a", "b")

    cells = verdict_matrix([m(0.5, 1.0, 60.0), m(2.0, 1.0, 70.0), m(math.nan, 1.0, 80.0)])
    (cell,) = cells
    assert (cell.verdict, cell.n_pass, cell.n_total, cell.worst_ratio) == ("fail", 1, 3, 2.0)


def test_information_only_metrics_do_not_decide_a_verdict():
    from comparison.study.metrics import NOT_APPLICABLE

    info = Metric("c", "quarter", ENG, "poincare", "x", 170.0, 0.5, math.inf, "-", NOT_APPLICABLE, "", "a", "b")
    ok = Metric("c", "quarter", ENG, "poincare", "x", 100.0, 0.5, 1.0, "-", "pass", "", "a", "b")
    (cell,) = verdict_matrix([info, ok])
    # the chaotic speed's trajectory distance (no tolerance can test it) is left out of the cell
    assert (cell.verdict, cell.n_pass, cell.n_total) == ("pass", 1, 1)
    (only_info,) = verdict_matrix([info])
    assert (only_info.verdict, only_info.n_total) == ("n/a", 0)


def test_a_modelling_difference_beyond_its_bound_is_a_finding_not_a_failure():
    from comparison.study.metrics import EXCEEDS, FAIL, MISSING, PASS

    # the same numbers: an engine difference beyond tolerance fails; a modelling one "exceeds the bound"
    assert verdict_of(1.5, 1.0, ENG) == FAIL and verdict_of(1.5, 1.0, "method") == FAIL
    assert verdict_of(1.5, 1.0, "modelling") == EXCEEDS
    assert verdict_of(0.5, 1.0, "modelling") == PASS and verdict_of(math.nan, 1.0, "modelling") == MISSING

    def m(value, tol, speed):
        return Metric("paper", "quarter", "modelling", "orbit", "x", speed, value, tol, "-",
                      verdict_of(value, tol, "modelling"), "", "a", "b")

    (cell,) = verdict_matrix([m(0.5, 1.0, 60.0), m(27.0, 1.0, 70.0)])
    assert (cell.verdict, cell.n_pass, cell.n_total, cell.worst_ratio) == (EXCEEDS, 1, 2, 27.0)
    # a missing task still outranks the finding: the cell could not be computed in full
    (cell,) = verdict_matrix([m(27.0, 1.0, 70.0), m(math.nan, 1.0, 80.0)])
    assert cell.verdict == MISSING


def test_exudyn_floquet_exponent_is_compared_with_the_same_monodromy_method():
    from comparison.study.config import REF_EXACT, Variant
    from comparison.study.metrics import same_method_baseline

    exact, fd = object(), object()
    exudyn = Variant("exudyn", "exact")
    assert same_method_baseline(exudyn, REF_EXACT, exact, fd) is fd  # FD-central vs FD-central: the FD error cancels
    assert same_method_baseline(REF_EXACT, REF_EXACT, exact, fd) is exact
    # two engines without an exact tangent meet directly: both are central differences
    assert same_method_baseline(exudyn, Variant("exudyn", "exact"), exact, fd) is exact


def _criteria(wz: float, unloading: float):
    from comparison.dynamics.criteria import FROM_RECORD, RideCriteria

    return RideCriteria(source=FROM_RECORD, floor_points=("front", "centre", "rear"),
                        sperling_wz=np.array([wz, wz, 1.1 * wz]), comfort_z_m_s2=np.ones(3),
                        q0_n=np.full(2, 1e5), unloading=np.array([unloading, 0.5 * unloading]),
                        q_max_n=np.full(2, 1.2e5), fraction_out_of_contact=np.zeros(2), record_s=60.0,
                        transient_s=5.0, status=Status.SUCCESS)


def test_criteria_difference_and_spread_are_the_largest_over_points_wheels_and_pairs():
    from comparison.study.metrics import SPERLING_JUST_NOTICEABLE, criteria_difference, criteria_spread

    d = criteria_difference(_criteria(2.02, 0.30), _criteria(2.0, 0.20))
    assert math.isclose(d.sperling_rel, 0.01, rel_tol=1e-12) and math.isclose(d.unloading, 0.10, rel_tol=1e-12)
    s = criteria_spread([_criteria(2.0, 0.20), _criteria(2.04, 0.21), _criteria(1.99, 0.25)])
    assert math.isclose(s.sperling_rel, 0.05 / 2.04, rel_tol=1e-12)  # 1.99 against 2.04 (listed first), widest
    assert math.isclose(s.unloading, 0.05, rel_tol=1e-9)
    # an imperceptible index (Wz < 1, "just noticeable") is compared absolutely: 1e-7 apart at Wz 0.03
    tiny = criteria_difference(_criteria(0.03 + 1e-7, 0.0), _criteria(0.03, 0.0))
    assert math.isclose(tiny.sperling_rel, 1e-7 * 1.1 / SPERLING_JUST_NOTICEABLE, rel_tol=1e-6)


def test_ride_criteria_are_compared_with_the_noise_floor_only_where_the_motion_diverges():
    from comparison.pipeline.registry import engine_spec
    from comparison.study.config import REF_EXACT, Variant
    from comparison.study.metrics import FAIL, MISSING, PASS, _ride_criteria_vs_floor

    tol = engine_spec("exudyn").tolerances.criteria
    base = _criteria(2.0, 0.2)

    def verdicts(test, runs):
        rows = _ride_criteria_vs_floor("c", "quarter", ENG, Variant("exudyn", "exact"),
                                      REF_EXACT, 100.0, test, base, runs)
        return [r.verdict for r in rows]

    same = _criteria(2.0 * (1 + 0.1 * tol), 0.2)
    assert verdicts(same, None) == [PASS, PASS]  # point by point, no floor needed
    off = _criteria(2.0 * (1 + 1e-3), 0.2)
    diverging = [base, _criteria(2.0 * (1 + 8e-4), 0.2), _criteria(2.0 * (1 - 2e-4), 0.2)]  # spread 1e-3 of Wz
    assert verdicts(off, diverging) == [PASS, PASS]  # within 2x the baseline's own spread
    assert verdicts(_criteria(2.0 * (1 + 3e-3), 0.2), diverging) == [FAIL, PASS]  # beyond it
    steady = [base, _criteria(2.0 * (1 + 0.1 * tol), 0.2), _criteria(2.0, 0.2)]
    assert verdicts(off, steady) == [FAIL, PASS]  # the runs agree: the motion does not diverge
    assert verdicts(off, None) == [MISSING, PASS]


def _cell(comparison: str, verdict: str, analysis: str = "orbit"):
    from comparison.study.metrics import MatrixCell

    return MatrixCell("paper", "quarter", comparison, analysis, verdict, 1, 1, 0.5)


def test_the_vote_names_the_implementation_the_others_outvote():
    from comparison.study.metrics import (
        ALL_AGREE,
        ALL_DIFFER,
        FAIL,
        MISSING,
        NOT_APPLICABLE,
        PASS,
        UNDECIDED,
        vote_matrix,
    )

    def vote(ref_a: str, ref_b: str, a_b: str) -> str:
        cells = [_cell("engine:a", ref_a), _cell("engine:b", ref_b), _cell("cross:a:b", a_b)]
        (v,) = vote_matrix(cells, "reference", ["a", "b"])
        return v.vote

    assert vote(PASS, PASS, PASS) == ALL_AGREE
    assert vote(PASS, FAIL, FAIL) == "b departs"
    assert vote(FAIL, PASS, FAIL) == "a departs"
    # the two engines under test agree with each other and not with the reference
    assert vote(FAIL, FAIL, PASS) == "reference departs"
    assert vote(FAIL, FAIL, FAIL) == ALL_DIFFER
    # each within its tolerance of the reference but not of each other: no single departure
    assert vote(PASS, PASS, FAIL) == UNDECIDED
    assert vote(PASS, MISSING, FAIL) == UNDECIDED
    assert vote(NOT_APPLICABLE, NOT_APPLICABLE, NOT_APPLICABLE) == NOT_APPLICABLE


def test_no_vote_with_one_engine_under_test_and_votes_per_group():
    from comparison.study.metrics import FAIL, PASS, vote_matrix

    assert vote_matrix([_cell("engine:a", FAIL)], "reference", ["a"]) == []
    cells = [_cell(c, v, a) for a, verdicts in (("orbit", (PASS, FAIL, FAIL)), ("static", (PASS, PASS, PASS)))
             for c, v in zip(("engine:a", "engine:b", "cross:a:b"), verdicts, strict=True)]
    cells.append(_cell("modelling", FAIL))  # another comparison never votes
    votes = {v.analysis: v for v in vote_matrix(cells, "reference", ["a", "b"])}
    assert votes["orbit"].vote == "b departs" and votes["static"].vote == "all agree"
    assert "engine:b fail" in votes["orbit"].detail


def test_tolerances_are_each_engines_and_their_sum_between_two_engines(monkeypatch):
    import dataclasses

    import pytest

    from comparison.pipeline import registry
    from comparison.pipeline.registry import EngineTolerances
    from comparison.study.metrics import MODELLING_TOL, tolerance_of

    exudyn = registry.ENGINES["exudyn"]
    monkeypatch.setitem(registry.ENGINES, "other", dataclasses.replace(
        exudyn, name="other", tolerances=EngineTolerances(orbit=3.0e-6)))
    assert tolerance_of("engine:exudyn", "orbit") == exudyn.tolerances.orbit == 1.0e-6
    assert tolerance_of("engine:other", "orbit") == 3.0e-6
    assert tolerance_of("cross:exudyn:other", "orbit") == 4.0e-6
    assert tolerance_of("modelling", "orbit") == MODELLING_TOL["orbit"]
    with pytest.raises(KeyError, match="expected one of static"):
        tolerance_of("engine:exudyn", "orbits")
    with pytest.raises(ValueError, match=r"tolerances\.floquet: expected a positive number"):
        EngineTolerances(floquet=-1.0)


def test_two_engines_under_test_share_the_references_noise_floor(monkeypatch):
    """The spread of runs from perturbed states is the motion's: an engine is compared with the baseline's, and two
    engines under test (``cross:a:b``, where the baseline is an engine that runs no floor) with the same
    reference/exact runs; where nothing runs a floor there is none."""
    import comparison.study.metrics as mt
    from comparison.study.config import REF_EXACT, Variant

    exudyn, mujoco = Variant("exudyn", "exact"), Variant("mujoco", "exact")
    tasks = [Planned(REF_EXACT, "ride", 100.0), Planned(REF_EXACT, "ride_floor", 100.0, 1),
             Planned(REF_EXACT, "ride_floor", 100.0, 2), Planned(REF_EXACT, "ride_floor", 120.0, 1),
             Planned(exudyn, "ride", 100.0), Planned(mujoco, "ride", 100.0)]
    store = {t: f"{t.variant.engine} {t.role} #{i}" for i, t in enumerate(tasks)}
    read_from_dict(monkeypatch)
    plan = StandInPlan(tasks)
    expected = (REF_EXACT, ["reference ride #0", "reference ride_floor #1", "reference ride_floor #2"])
    assert mt._floor_runs(plan, store, "c", "quarter", REF_EXACT, "ride", 100.0, object) == expected
    assert mt._floor_runs(plan, store, "c", "quarter", mujoco, "ride", 100.0, object) == expected  # cross
    assert mt._floor_runs(plan, store, "c", "quarter", mujoco, "invariants", 100.0, object) is None
    # a floor run missing from the store is None in its place: the caller reports the comparison MISSING
    del store[tasks[2]]
    assert mt._floor_runs(plan, store, "c", "quarter", exudyn, "ride", 100.0, object)[1][2] is None
