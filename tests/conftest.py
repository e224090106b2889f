"""Fixtures shared by the test modules, and the test tiers.

Every test is in exactly one tier (pyproject.toml registers the markers; README "Run the tests"):

* ``unit`` -- the default run (``pytest``), within 3 minutes on 2 cores: every test not marked otherwise
  gets this marker here, so no test is left outside a tier;
* ``integration`` -- real engines and studies end to end, subprocesses, clusters (``pytest -m integration``);
* ``slow`` -- the long cross-validation runs and the main job itself (``pytest -m slow``).

``.ci/run`` runs the three in turn.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from comparison.pipeline.tasks import Task
from reports import cli, cli_analyses

#: The tiers a test may be marked with; unmarked tests are ``unit``.
TIERS = ("integration", "slow")


@pytest.fixture
def no_compute(monkeypatch):
    """Fail loudly if a command builds a model or starts an analysis: bad input must be refused first."""

    def forbidden(*args, **kwargs):
        raise AssertionError("a computation started although the input was invalid")

    monkeypatch.setattr(cli, "build_model", forbidden)
    for name in ("run_orbit", "run_lyapunov", "run_tasks"):
        monkeypatch.setattr(cli_analyses, name, forbidden)
    monkeypatch.setattr(Task, "build_model", forbidden)


@pytest.fixture(scope="session")
def tiny_report(tmp_path_factory) -> Path:
    """``wagon-study report --config tiny``, computed once per test run: the report, README and browser tests
    read its folder (do not write into it; copy it first)."""
    out = tmp_path_factory.mktemp("tiny-report")
    assert cli.main(["report", "--config", "tiny", "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    return out


def pytest_collection_modifyitems(config, items):
    for item in items:
        tiers = [t for t in TIERS if item.get_closest_marker(t) is not None]
        if len(tiers) > 1:
            raise pytest.UsageError(f"{item.nodeid}: marked {' and '.join(tiers)}; a test is in one tier")
        if not tiers:
            item.add_marker(pytest.mark.unit)
