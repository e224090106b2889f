"""The verdict logic on a real study: ``compute_metrics``, ``paper_claims`` and ``wagon-study compare``.

The study's headline claim is that the engine error is at the level of the integrators: every
engine-vs-reference metric passes. Here a tiny study (the test suite's sizing,
:data:`comparison.study.config.TINY_SIZING`, on the paper's preset and the quarter model, every
engines, every role) runs into a temporary store and the claim is asserted; then stored results are
edited or removed to check that each metric reads the result it claims to (a perturbed result fails
its metric and no other; a missing or failed task makes its metrics MISSING), and that the paper's
claims report the stored values and turn with them. ``wagon-study compare`` runs end to end on one
speed, and its exit code follows an engine metric that fails.

Measured on a shared 2-core machine: 18 s in all (the study 6 s, ``compare`` and its rerun 10 s).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from comparison.dynamics.results import AnalysisResult, LyapunovResult, SignalsResult
from comparison.pipeline.runners import BruteForcePoint, OrbitPoint, RosensteinPair, StaticModesResult, bogie_coordinate
from comparison.pipeline.store import ResultStore
from comparison.study.claims import AMPLITUDE_REL_TOL, PAPER_AMPLITUDES_MM, paper_claims
from comparison.study.config import (
    REF_EXACT,
    REF_PAPER,
    STATIC_PLACEHOLDER_KMH,
    TINY_SIZING,
    Case,
    Variant,
    build_config,
)
from comparison.study.config import tested_variants as engines_under_test  # not test_*: pytest would collect it
from comparison.study.metrics import (
    FAIL,
    MISSING,
    NOT_APPLICABLE,
    PASS,
    Metric,
    compute_metrics,
    motion_scale,
)
from comparison.study.plan import PlannedTask, StudyPlan, plan_study, run_study
from reports.cli import build_parser, main
from reports.cli_report import STORE_DIR, compare_config
from wagon.model import dof_names
from wagon.parameters import load_preset

#: A real study of every engine and wagon-study compare, end to end.
pytestmark = pytest.mark.integration

CASE, MODEL = "paper", "quarter"
#: The speed every engine runs [km/h] (the tiny sizing's grid of the engine under test).
SPEED = 100.0
#: The tiny sizing with one speed below 75 km/h on the baseline grid (the paper's "period-1 up to 75 km/h"
#: claim needs one), no settled columns or settling runs (no metric reads them), the engine on this case.
SIZING = dataclasses.replace(TINY_SIZING, grid_kmh=(60.0, SPEED), settled_speeds_kmh=(), settling_speeds_kmh=(),
                             tested_cases=None)

#: Every metric family the engine comparison reports (comparison.pipeline.analyses.METRIC_FAMILIES); each has rows.
ENGINE_ANALYSES = ("static", "modes", "time_history", "poincare", "regime", "orbit", "floquet", "mle",
                   "bifurcation_speeds", "criteria")

#: The engine under test in these studies.
EXUDYN = Variant("exudyn", "exact")
#: Its engine-error comparison.
ENG = "engine:exudyn"
#: Every engine under test (the registry's): a stored result of one reaches its engine group and its cross pairs.
TESTED = tuple(v.engine for v in engines_under_test())


def _reached(variant: Variant, groups: set[tuple[str, str, str]]) -> set[tuple[str, str, str]]:
    """The metric groups a change of ``variant``'s stored result reaches, given its ``ENG`` groups.

    A tested engine's result is read by its engine-error group and by every cross comparison with another engine
    under test (``cross:<a>:<b>``, the vote's pairs); the baseline's by every engine's group.
    """
    out: set[tuple[str, str, str]] = set()
    for comparison, analysis, detail in groups:
        if comparison != ENG:
            out.add((comparison, analysis, detail))
        elif variant == REF_EXACT:
            out |= {(f"engine:{e}", analysis, detail) for e in TESTED}
        else:
            out.add((comparison, analysis, detail))
            out |= {(f"cross:{a}:{b}", analysis, detail) for i, a in enumerate(TESTED) for b in TESTED[i + 1:]
                    if variant.engine in (a, b)}
    return out


@dataclass(frozen=True)
class Study:
    plan: StudyPlan
    root: Path  # the store's folder (tests copy it before editing)


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Study:
    config = build_config("verdicts", (Case(CASE, load_preset(CASE)),), (MODEL,), SIZING)
    plan = plan_study(config)
    root = tmp_path_factory.mktemp("verdicts") / "store"
    report = run_study(plan, ResultStore(root), workers=2, progress=False)
    assert not report.has_failures and report.n_computed == len(plan.tasks()), report.one_line()
    return Study(plan, root)


@pytest.fixture(scope="module")
def baseline(study) -> list[Metric]:
    return compute_metrics(study.plan, ResultStore(study.root))


def _copy(study: Study, tmp_path: Path) -> ResultStore:
    target = tmp_path / "store"
    shutil.copytree(study.root, target)
    return ResultStore(target)


def _planned(plan: StudyPlan, variant: Variant, role: str, speed: float = SPEED) -> PlannedTask:
    p = plan.find(CASE, MODEL, variant, role, STATIC_PLACEHOLDER_KMH if role == "static" else speed)
    assert p is not None, (variant.label, role, speed)
    return p


def _edit(store: ResultStore, planned: PlannedTask, cls: type[AnalysisResult], change: Callable) -> None:
    """Replace the stored result of ``planned`` with ``change(result)`` (the entry stays valid: same key)."""
    entry = store.get(planned.task.key)
    assert entry is not None and entry.ok
    store.put(dataclasses.replace(entry, result=change(cls.from_dict(entry.result)).to_dict()))


def _group(m: Metric) -> tuple[str, str, str]:
    """A metric's group: comparison, analysis and, for exponents, the method (``|d MLE| (benettin)``)."""
    method = re.match(r"\|d MLE\| \((\w+)\)", m.name)
    return m.comparison, m.analysis, method.group(1) if method else ""


def _rows(metrics: list[Metric], group: tuple[str, str, str]) -> list[Metric]:
    return [m for m in metrics if _group(m) == group]


def _same(a: Metric, b: Metric) -> bool:
    return dataclasses.astuple(a)[:6] == dataclasses.astuple(b)[:6] and a.verdict == b.verdict and (
        repr(a.value) == repr(b.value))


def _changed_groups(before: list[Metric], after: list[Metric]) -> set[tuple[str, str, str]]:
    groups = {_group(m) for m in before} | {_group(m) for m in after}
    return {g for g in groups if len(_rows(before, g)) != len(_rows(after, g))
            or not all(_same(a, b) for a, b in zip(_rows(before, g), _rows(after, g), strict=True))}


def _table(metrics: list[Metric]) -> str:
    return "\n".join(f"  {m.comparison} {m.analysis} {m.name} @ {m.speed_kmh:g}: {m.value:.3g} <= {m.tolerance:.3g}"
                     f" {m.verdict} {m.detail}" for m in metrics)


# -- the headline claim ----------------------------------------------------------------------------


def test_every_engine_metric_passes_on_the_tiny_study(baseline):
    engine = [m for m in baseline if m.comparison == ENG]
    assert {m.analysis for m in engine} == set(ENGINE_ANALYSES), _table(engine)
    assert all(m.test == EXUDYN.label and m.baseline == REF_EXACT.label for m in engine)
    bad = [m for m in engine if not (m.verdict == PASS or (m.verdict == NOT_APPLICABLE and m.detail))]
    assert not bad, "engine metrics that do not pass:\n" + _table(bad)
    # a PASS is a finite value within a finite tolerance, not an empty comparison
    assert all(math.isfinite(m.value) and m.value <= m.tolerance for m in engine if m.verdict == PASS)
    # the FD method error is bounded too, and nothing the study needs is missing
    method = [m for m in baseline if m.comparison == "method"]
    assert method and all(m.verdict == PASS for m in method), _table(method)
    assert not [m for m in baseline if m.verdict in (MISSING, FAIL)], _table(baseline)


# -- each metric reads its own stored result ------------------------------------------------------


def _shift(a: np.ndarray, index: tuple, by: float) -> np.ndarray:
    a = a.copy()
    a[index] += by
    return a


def _static_q(r: StaticModesResult) -> StaticModesResult:
    return dataclasses.replace(r, q=r.q * (1.0 + 1e-6))  # 100x the engine tolerance


def _frequencies(r: StaticModesResult) -> StaticModesResult:
    return dataclasses.replace(r, frequencies_hz=r.frequencies_hz * (1.0 + 1e-4))


def _signals(r: SignalsResult) -> SignalsResult:
    # the car body's displacement at the last sample, by 1e-4 of its range
    return dataclasses.replace(r, y=_shift(r.y, (-1, 0), 1e-4 * np.ptp(r.y[:, 0])))


def _poincare(r: BruteForcePoint) -> BruteForcePoint:
    size = float(np.linalg.norm(motion_scale(r.brute)))
    brute = dataclasses.replace(r.brute, samples=_shift(r.brute.samples, (slice(None), 0), 1e-3 * size))
    return dataclasses.replace(r, brute=brute)


def _section_point(r: OrbitPoint) -> OrbitPoint:
    x = _shift(r.orbit.poincare_state, (0,), 1e-4 * r.profile.peak_to_peak[0])
    return dataclasses.replace(r, orbit=dataclasses.replace(r.orbit, poincare_state=x))


def _smallest_multiplier(r: OrbitPoint) -> OrbitPoint:
    # the smallest one: the orbit's exponent (ln |mu_max| / T, stored apart) stays the same
    mu = _shift(r.orbit.multipliers, (-1,), 1e-3)
    return dataclasses.replace(r, orbit=dataclasses.replace(r.orbit, multipliers=mu))


def _exponent(r: LyapunovResult) -> LyapunovResult:
    return dataclasses.replace(r, mle_per_s=r.mle_per_s + 10.0 * (1.0 + r.uncertainty_per_s))


@pytest.mark.parametrize(
    ("variant", "role", "cls", "change", "fails"),
    [
        (EXUDYN, "static", StaticModesResult, _static_q, {(ENG, "static", "")}),
        (EXUDYN, "static", StaticModesResult, _frequencies, {(ENG, "modes", "")}),
        (EXUDYN, "signals", SignalsResult, _signals, {(ENG, "time_history", "")}),
        (EXUDYN, "bf_short", BruteForcePoint, _poincare, {(ENG, "poincare", "")}),
        (EXUDYN, "orbit", OrbitPoint, _section_point, {(ENG, "orbit", "")}),
        (EXUDYN, "orbit", OrbitPoint, _smallest_multiplier, {(ENG, "floquet", "")}),
        (EXUDYN, "lyap_benettin", LyapunovResult, _exponent, {(ENG, "mle", "benettin")}),
        # the baseline's FD orbit is both the engine's Floquet reference and the FD method row's subject
        (REF_EXACT, "orbit_fd", OrbitPoint, _smallest_multiplier,
         {(ENG, "floquet", ""), ("method", "floquet", "")}),
    ],
    ids=["static-q", "modes", "time-history", "poincare", "section-point", "multipliers", "benettin", "fd-orbit"],
)
def test_a_perturbed_stored_result_fails_the_metric_that_reads_it(study, baseline, tmp_path, variant, role, cls,
                                                                  change, fails):
    store = _copy(study, tmp_path)
    _edit(store, _planned(study.plan, variant, role), cls, change)
    after = compute_metrics(study.plan, store)
    fails = _reached(variant, fails)
    assert _changed_groups(baseline, after) == fails, _table(after)
    for g in fails:
        rows = _rows(after, g)
        # the static group has two rows (displacements, wheel loads): the perturbed quantity's fails
        assert FAIL in [m.verdict for m in rows] and all(m.verdict in (PASS, FAIL) for m in rows), _table(rows)


def _absent(store: ResultStore, planned: PlannedTask) -> None:
    store.path(planned.task.key).unlink()


def _raised(store: ResultStore, planned: PlannedTask) -> None:
    """The task's entry as the sweep writes an exception: outcome ``error``, no result."""
    entry = store.get(planned.task.key)
    store.put(dataclasses.replace(entry, outcome="error", status="error", message="RuntimeError: boom", result=None,
                                  end_state=None))


@pytest.mark.parametrize("remove", [_absent, _raised], ids=["absent", "error"])
@pytest.mark.parametrize(
    ("variant", "role", "missing"),
    [
        (EXUDYN, "static", {(ENG, "static", ""), (ENG, "modes", "")}),
        (EXUDYN, "signals", {(ENG, "time_history", "")}),
        (EXUDYN, "bf_short", {(ENG, "poincare", ""), (ENG, "regime", "")}),
        (EXUDYN, "lyap_benettin", {(ENG, "mle", "benettin")}),
        # the orbit's profile carries its railway criteria
        (EXUDYN, "orbit", {(ENG, "orbit", ""), (ENG, "floquet", ""), (ENG, "mle", "floquet"),
                           (ENG, "criteria", "")}),
        (REF_EXACT, "orbit_fd", {(ENG, "floquet", ""), (ENG, "mle", "floquet"), ("method", "floquet", "")}),
    ],
    ids=["static", "signals", "bf_short", "benettin", "orbit", "fd-orbit"],
)
def test_a_missing_task_makes_its_metrics_missing(study, baseline, tmp_path, variant, role, missing, remove):
    store = _copy(study, tmp_path)
    remove(store, _planned(study.plan, variant, role))
    after = compute_metrics(study.plan, store)
    changed = _changed_groups(baseline, after)
    missing = _reached(variant, missing)
    # bifurcation_speeds reads the orbits too; its missing-orbit verdict is the test below
    assert {g for g in changed if g[1] != "bifurcation_speeds"} == missing, _table(after)
    for g in missing:
        rows = _rows(after, g)
        assert rows and all(m.verdict == MISSING and math.isnan(m.value) for m in rows), _table(rows)


def test_a_missing_orbit_makes_the_bifurcation_comparison_missing(study, tmp_path):
    store = _copy(study, tmp_path)
    _absent(store, _planned(study.plan, EXUDYN, "orbit"))
    (row,) = _rows(compute_metrics(study.plan, store), (ENG, "bifurcation_speeds", ""))
    assert row.verdict == MISSING, _table([row])


# -- the paper's claims ---------------------------------------------------------------------------


#: The paper's quoted amplitudes at :data:`SPEED` (comparison.study.claims.PAPER_AMPLITUDES_MM), as claimed.
AMPLITUDE_CLAIM = f"{MODEL}: 100 km/h max vertical displacement 0.14 / 0.055 mm (car body / bogie)"


def _orbit_amplitudes_mm(store: ResultStore, plan: StudyPlan, speed: float) -> tuple[float, float]:
    """Max |z - z_static| of car body and bogie over the stored reference/paper orbit [mm]."""
    entry = store.get(_planned(plan, REF_PAPER, "orbit", speed).task.key)
    prof = OrbitPoint.from_dict(entry.result).profile.max_rel_static
    names = dof_names(MODEL)
    return 1e3 * float(prof[names.index("carbody_z")]), 1e3 * float(prof[names.index(bogie_coordinate(MODEL))])


def _claims(plan: StudyPlan, store: ResultStore) -> dict[str, object]:
    claims = paper_claims(plan, store)
    by_text = {c.claim: c for c in claims}
    assert len(by_text) == len(claims), [c.claim for c in claims]
    return by_text


def test_paper_claims_report_the_stored_values(study):
    store = ResultStore(study.root)
    claims = _claims(study.plan, store)
    quoted = [(v, a) for (m, v), a in PAPER_AMPLITUDES_MM.items() if m == MODEL]
    assert len(claims) == 1 + 3 + 1 + len(quoted) + 1, list(claims)  # period-1, 3 regimes, bound, amplitudes, MLE
    assert all(c.verdict in ("reproduced", "not reproduced", "not evaluated") for c in claims.values())

    # period-1 up to 75 km/h: the baseline grid's 60 km/h orbit, its |mu|max as stored
    period1 = claims[f"{MODEL}: period-1 motion up to 75 km/h"]
    mu = abs(OrbitPoint.from_dict(store.get(_planned(study.plan, REF_PAPER, "orbit", 60.0).task.key).result)
             .orbit.multipliers[0])
    assert period1.evidence == f"60: |mu|max={mu:.6f}"
    assert period1.verdict == ("reproduced" if mu < 1.0 else "not reproduced")

    # the bound below 75 km/h and the quoted amplitude at 100 km/h: the stored orbit profiles' numbers
    car, bog = _orbit_amplitudes_mm(store, study.plan, 60.0)
    below = next(c for t, c in claims.items() if "below 75 km/h" in t)
    assert below.finding == f"{car:.3g} / {bog:.3g} mm (max over 60 km/h, settled orbit)"
    car, bog = _orbit_amplitudes_mm(store, study.plan, SPEED)
    at_speed = claims[AMPLITUDE_CLAIM]
    assert at_speed.finding == f"{car:.3g} / {bog:.3g} mm"
    within = abs(car - 0.14) <= AMPLITUDE_REL_TOL * 0.14 and abs(bog - 0.055) <= AMPLITUDE_REL_TOL * 0.055
    assert at_speed.verdict == ("reproduced" if within else "not reproduced")

    # speeds the study does not run are not evaluated (never reproduced by default)
    for text in (f"{MODEL}: period-6 (car body) / period-4 (bogie) at 75 km/h",
                 f"{MODEL}: multi-periodic motion at 85 km/h"):
        assert (claims[text].verdict, claims[text].finding) == ("not evaluated", "speed not in the study's grid")
    for v, (pc, pb) in quoted:
        if v != SPEED:
            c = claims[f"{MODEL}: {v:g} km/h amplitudes {pc:g} / {pb:g} mm"]
            assert (c.verdict, c.finding) == ("not evaluated", "no orbit at this speed")

    # the per-coordinate exponents at 100 km/h, as stored
    pair = RosensteinPair.from_dict(store.get(_planned(study.plan, REF_PAPER, "rosenstein").task.key).result)
    lyap = next(c for t, c in claims.items() if "Lyapunov exponent at 100 km/h" in t)
    assert f"car body {pair.carbody.mle_per_s:.4g} +- {pair.carbody.uncertainty_per_s:.2g} 1/s" in lyap.finding
    assert f"bogie {pair.bogie.mle_per_s:.4g} +- {pair.bogie.uncertainty_per_s:.2g} 1/s" in lyap.finding
    assert lyap.verdict == ("reproduced" if pair.carbody.mle_per_s > 0 > pair.bogie.mle_per_s else "not reproduced")


@pytest.mark.parametrize("factor, verdict", [(1.0, "reproduced"), (1.0 + 2 * AMPLITUDE_REL_TOL, "not reproduced")])
def test_an_amplitude_claim_follows_the_stored_orbit(study, tmp_path, factor, verdict):
    store = _copy(study, tmp_path)
    names = dof_names(MODEL)
    target = {names.index("carbody_z"): 0.14e-3 * factor, names.index(bogie_coordinate(MODEL)): 0.055e-3 * factor}

    def quoted(r: OrbitPoint) -> OrbitPoint:
        prof = r.profile.max_rel_static.copy()
        for j, value in target.items():
            prof[j] = value
        return dataclasses.replace(r, profile=dataclasses.replace(r.profile, max_rel_static=prof))

    _edit(store, _planned(study.plan, REF_PAPER, "orbit"), OrbitPoint, quoted)
    claim = _claims(study.plan, store)[AMPLITUDE_CLAIM]
    assert claim.verdict == verdict, claim
    assert claim.finding == f"{0.14 * factor:.3g} / {0.055 * factor:.3g} mm"


def test_the_lyapunov_claim_follows_the_stored_exponents(study, tmp_path):
    store = _copy(study, tmp_path)

    def signs(r: RosensteinPair) -> RosensteinPair:
        return dataclasses.replace(r, carbody=dataclasses.replace(r.carbody, mle_per_s=0.5),
                                   bogie=dataclasses.replace(r.bogie, mle_per_s=-0.5))

    _edit(store, _planned(study.plan, REF_PAPER, "rosenstein"), RosensteinPair, signs)
    claim = next(c for t, c in _claims(study.plan, store).items() if "Lyapunov exponent at 100 km/h" in t)
    assert claim.verdict == "reproduced" and "car body 0.5 " in claim.finding and "bogie -0.5 " in claim.finding


# -- wagon-study compare, end to end --------------------------------------------------------------


COMPARE = ["compare", "--speeds", "100", "--models", MODEL, "--quick", "--workers", "2", "--no-progress"]


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_compare_writes_the_metrics_of_its_store_and_exits_by_the_engine_verdicts(tmp_path, capsys):
    out = tmp_path / "compare"
    argv = [*COMPARE, "--out", str(out)]
    assert main(argv) == 0, capsys.readouterr().err[-2000:]
    printed = capsys.readouterr().out
    rows = _csv_rows(out / "metrics.csv")
    assert rows and "verdict" in rows[0]
    engine = [r for r in rows if r["comparison"] == ENG]
    assert {r["analysis"] for r in engine} == set(ENGINE_ANALYSES)
    assert all(r["verdict"] in (PASS, NOT_APPLICABLE) for r in engine), [r for r in engine if r["verdict"] != PASS]
    assert f"metrics: {(out / 'metrics.csv').resolve()} ({len(rows)} rows)" in printed

    # the CSV is the metrics of the store it wrote, under the plan the command's options give
    plan = plan_study(compare_config(build_parser().parse_args(argv)))
    metrics = compute_metrics(plan, ResultStore(out / STORE_DIR))
    assert [(r["analysis"], r["name"], r["verdict"], r["value"]) for r in rows] == [
        (m.analysis, m.name, m.verdict, repr(m.value)) for m in metrics]

    # an engine result beyond tolerance: the rerun reuses the (edited) store, reports FAIL and exits 1
    static = next(p for p in plan.select(case=plan.config.cases[0].name, model=MODEL, variant=EXUDYN, role="static"))
    _edit(ResultStore(out / STORE_DIR), static, StaticModesResult, _static_q)
    assert main(argv) == 1
    printed = capsys.readouterr().out
    assert re.search(r"\b0 computed\b", printed), printed
    assert re.search(r"engine:exudyn\s+static\s+FAIL\s+1/2", printed), printed
    failed = [r for r in _csv_rows(out / "metrics.csv") if r["verdict"] == FAIL]
    assert {(r["comparison"], r["analysis"], r["name"]) for r in failed} == {
        (comparison, "static", "max |dq| / |q| (static displacements)")
        for comparison, _, _ in _reached(EXUDYN, {(ENG, "static", "")})}
