"""A second engine under test is one registry entry: the tiny study then shows it everywhere an engine is shown.

The stand-in (tests/standin_engine.py: the reference's equations under scipy's DOP853) is registered beside
Exudyn; nothing else is edited. The study plans its tasks, the metrics compare it with reference/exact and with
Exudyn, the verdict matrix gives it its own rows and a row of votes, and every engine section names it. The
other engines' stored results stay valid (their keys do not hash the new engine), so only its tasks run.
"""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest

from comparison.pipeline import registry
from comparison.study.config import tiny_config
from comparison.study.metrics import FAIL, PASS
from reports import cli
from tests import standin_engine

pytestmark = pytest.mark.integration

NAME = standin_engine.NAME


def _metrics(folder: Path) -> list[dict[str, str]]:
    with (folder / "metrics.csv").open(encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def two_engines(tiny_report, tmp_path_factory) -> Path:
    """The tiny report recomputed with the stand-in registered, from a copy of the tiny report's store."""
    out = tmp_path_factory.mktemp("two-engines") / "report"
    shutil.copytree(tiny_report, out)
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(registry.ENGINES, NAME, standin_engine.SPEC)
        # one worker: the tasks run in this process, where the stand-in is registered
        code = cli.main(["report", "--config", "tiny", "--out", str(out), "--workers", "1", "--no-progress"])
    assert code in (0, 1)  # 1: an engine metric fails, which this test reads rather than forbids
    return out


def test_the_study_plans_the_second_engine_from_its_registry_entry_alone(monkeypatch):
    from comparison.study.plan import plan_study

    monkeypatch.setitem(registry.ENGINES, NAME, standin_engine.SPEC)
    config = tiny_config()
    assert [v.engine for v in config.tested] == ["exudyn", "mujoco", NAME]
    assert [c.name for c in config.comparisons] == [
        "engine:exudyn", "engine:mujoco", f"engine:{NAME}", "modelling", "cross:exudyn:mujoco", f"cross:exudyn:{NAME}",
        f"cross:mujoco:{NAME}"]
    plan = plan_study(config)
    ours = {p.role for p in plan.items if p.variant.engine == NAME}
    assert {"static", "bf_short", "signals", "orbit", "lyap_benettin"} <= ours
    # no exact tangent: central-difference shooting against the baseline's FD orbits, no tangent exponent
    assert "lyap_tangent" not in ours


def test_the_second_engine_has_its_own_metrics_and_the_others_are_unchanged(two_engines, tiny_report):
    before, after = _metrics(tiny_report), _metrics(two_engines)
    ours = [r for r in after if r["comparison"] == f"engine:{NAME}"]
    analyses = {r["analysis"] for r in ours}
    assert {"static", "modes", "time_history", "poincare", "orbit", "floquet", "mle", "regime"} <= analyses
    assert all(r["test"] == f"{NAME}/exact" and r["baseline"] == "reference/exact" for r in ours)
    # the same equations: Newton finds the same static state, and the linear modes are the same
    for r in ours:
        if r["analysis"] in ("static", "modes"):
            assert r["verdict"] == PASS, r
    # an adaptive DOP853 at rtol 1e-10 and the fixed-step RK4 at 1e-4 s agree far inside the engine tolerance
    # on the paper's (contact-keeping) case
    paper = [r for r in ours if r["case"] == "paper" and r["analysis"] in ("time_history", "orbit")]
    assert paper and all(r["verdict"] == PASS for r in paper), paper
    cross = [r for r in after if r["comparison"] == f"cross:exudyn:{NAME}"]
    assert cross and all(r["test"] == "exudyn/exact" and r["baseline"] == f"{NAME}/exact" for r in cross)
    assert all(r["verdict"] in (PASS, FAIL, "missing", "n/a") for r in cross)
    # registering an engine changes no other engine's metric, value, tolerance or verdict

    def others(rows):
        return [r for r in rows if NAME not in r["comparison"]]

    assert others(after) == others(before)


def test_the_report_shows_the_second_engine_in_every_engine_section(two_engines):
    html = (two_engines / "index.html").read_text(encoding="utf-8")
    label = standin_engine.SPEC.label
    assert f"engine error ({label} vs reference/exact)" in html
    assert f"engines under test against each other (Exudyn vs {label})" in html
    # three implementations of the same equations on the contact-keeping paper case: nothing departs
    assert "vote: which implementation departs" in html and 'data-vote="all agree"' in html
    assert "departs</td>" not in html
    assert f"engine tolerance ({label})" in html  # the tolerance table
    assert f"{label} at 100 km/h" in html  # the figure set
    # the tiny study runs its engines under test on the paper case only (TINY_SIZING.tested_cases)
    assert f"{label} does not run this case (cost)" in html
    assert f"{label}: " in html  # the summary's headline per engine
    assert "Exudyn, MuJoCo and scipy DOP853 (stand-in) vs reference ODE" in html
