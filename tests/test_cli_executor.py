"""``--executor`` on the commands that run tasks: sweep (and report, compare, regime-map) point at Dask (issue 12)."""

from __future__ import annotations

import pytest

from comparison.pipeline.executor import dask_available
from reports.cli import main

SWEEP = ["sweep", "--speeds", "200,250", "--transient-periods", "5", "--samples", "3", "--no-progress"]


@pytest.mark.integration
@pytest.mark.skipif(not dask_available(), reason="the dask extra is part of dev; CI installs it")
def test_sweep_on_dask_writes_the_same_files_as_the_local_pool(tmp_path):
    assert main([*SWEEP, "--workers", "2", "--out", str(tmp_path / "local")]) == 0
    assert main([*SWEEP, "--workers", "2", "--executor", "dask", "--out", str(tmp_path / "dask")]) == 0
    for name in ("poincare.csv", "summary.csv"):
        assert (tmp_path / "local" / name).read_bytes() == (tmp_path / "dask" / name).read_bytes()


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        (["--executor", "ray"], "executor"),
        (["--scheduler", "tcp://127.0.0.1:8786"], "scheduler"),  # a scheduler needs --executor dask
    ],
)
@pytest.mark.parametrize("command", [SWEEP, ["report", "--config", "tiny", "--no-progress"],
                                     ["compare", "--speeds", "100", "--models", "quarter", "--no-progress"]])
def test_bad_executor_options_exit_2_before_computing(command, extra, field, tmp_path, capsys):
    out = tmp_path / "out"
    assert main([*command, *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"error: {field}:" in err[0]
    assert not out.exists()
