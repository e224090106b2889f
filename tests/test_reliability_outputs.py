"""Outputs: written atomically, output folders locked and marked, output paths checked before computing.

Each test reproduces a defect an adversarial user found (issue 14): an interrupted write that left a
shorter valid-looking file, two runs into one folder interleaving rows, a report that overwrote and
listed a foreign folder's files, and output paths rejected only after the whole computation.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cli_helpers import one_error_line, run_cli

from reports import cli

REPO = Path(__file__).resolve().parents[1]
PREVIOUS = "a,b\n1,2\n"




def temp_files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def _raising(items, after: int):
    """Yield ``after`` items, then fail as a writer's data source can (a bug, a KeyboardInterrupt)."""
    for i, item in enumerate(items):
        if i == after:
            raise RuntimeError("row source failed midway")
        yield item


# -- class 3: every output written atomically ------------------------------------------------------


def _panels(n: int):
    import numpy as np

    from reports.figures import Panel, Series

    series = Series("s", "reference/paper", np.arange(3.0), np.arange(3.0))
    return [Panel(f"p{i}", "x", "y", (series,)) for i in range(n)]


def _write_panels(path: Path, monkeypatch) -> None:
    from reports.figures import write_panels_csv

    write_panels_csv(path, _raising(_panels(3), 2))  # type: ignore[arg-type]


def _write_metrics(path: Path, monkeypatch) -> None:
    from reports.html import write_metrics_csv

    write_metrics_csv(path, _raising([None], 0))  # type: ignore[arg-type]


def _write_poincare(path: Path, monkeypatch) -> None:
    from comparison.study.export import write_poincare_csv

    write_poincare_csv(path, _raising([None], 0), store=None)  # type: ignore[arg-type]


def _write_summary(path: Path, monkeypatch) -> None:
    from comparison.study.export import write_summary_csv

    write_summary_csv(path, _raising([None], 0), store=None)  # type: ignore[arg-type]


def _write_bifurcations(path: Path, monkeypatch) -> None:
    from reports import cli_analyses

    row = {c: "" for c in cli_analyses.BIFURCATION_COLUMNS}
    monkeypatch.setattr(cli_analyses, "bifurcation_rows", lambda plans, store: _raising([row] * 3, 2))
    cli_analyses.write_bifurcations_csv(path, [], store=None)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "writer", [_write_panels, _write_metrics, _write_poincare, _write_summary, _write_bifurcations],
    ids=lambda f: f.__name__[len("_write_"):],
)
def test_interrupted_csv_writer_leaves_the_previous_file(tmp_path, monkeypatch, writer):
    path = tmp_path / "out.csv"
    path.write_text(PREVIOUS, encoding="utf-8")
    with pytest.raises(RuntimeError, match="midway"):
        writer(path, monkeypatch)
    assert path.read_text(encoding="utf-8") == PREVIOUS
    assert temp_files(tmp_path) == []


def test_atomic_helpers_replace_whole_files_and_clean_up(tmp_path):
    from wagon.files import atomic_open_text, atomic_write_bytes, atomic_write_text

    path = tmp_path / "f.txt"
    atomic_write_text(path, "one\n")
    assert path.read_text() == "one\n"
    atomic_write_bytes(path, b"\x00two")
    assert path.read_bytes() == b"\x00two"
    with pytest.raises(KeyboardInterrupt):
        with atomic_open_text(path, newline="") as fh:
            fh.write("half")
            raise KeyboardInterrupt
    assert path.read_bytes() == b"\x00two"
    assert temp_files(tmp_path) == []
    # the umask decides the permissions, as for open(): not mkstemp's 0o600
    assert path.stat().st_mode & 0o044


@pytest.mark.integration
def test_simulate_killed_during_its_write_leaves_the_previous_csv(tmp_path):
    """SIGKILL while ``simulate`` writes a large CSV: the complete previous file survives."""
    out = tmp_path / "run.csv"
    out.write_text(PREVIOUS, encoding="utf-8")
    proc = subprocess.Popen(
        [sys.executable, "-m", "reports.cli", "simulate", "--duration", "300", "--out", str(out)],
        cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120.0
        # the write has started when the temporary file (or, without atomic writes, the target) grows
        while time.monotonic() < deadline and proc.poll() is None:
            if temp_files(tmp_path) or out.stat().st_size != len(PREVIOUS):
                break
            time.sleep(0.005)
        time.sleep(0.2)  # well into a write of ~90 MB
        assert proc.poll() is None, "simulate finished before it could be interrupted"
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=30)
    assert out.read_text(encoding="utf-8") == PREVIOUS


def test_simulate_writes_the_complete_csv(tmp_path, capsys):
    out = tmp_path / "run.csv"
    code, stdout, _ = run_cli(capsys, "simulate", "--duration", "1", "--dt-out", "0.01", "--out", str(out))
    assert code == 0, stdout
    rows = list(csv.reader(out.open(encoding="utf-8")))
    assert rows[0][0] == "t" and len(rows) == 1 + 101
    assert temp_files(tmp_path) == []


# -- class 3: two runs into one folder --------------------------------------------------------------


def _sweep(out: Path, speeds: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "reports.cli", "sweep", "--speeds", speeds, "--out", str(out), "--workers", "1",
         "--no-progress"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )


@pytest.mark.integration
def test_second_sweep_into_a_busy_folder_is_refused_and_the_first_completes(tmp_path):
    out = tmp_path / "sweep"
    first = _sweep(out, "60:140:10")
    try:
        deadline = time.monotonic() + 60.0
        # the first run has claimed the folder once it holds the result store
        while time.monotonic() < deadline and first.poll() is None and not (out / "results").exists():
            time.sleep(0.02)
        assert first.poll() is None, "the first sweep ended before the second started"
        second = _sweep(out, "65:145:10")
        _, err2 = second.communicate(timeout=120)
    finally:
        _, err1 = first.communicate(timeout=300)
    assert first.returncode == 0, err1
    assert second.returncode == 2, err2
    line = one_error_line(err2)
    assert line.startswith("wagon-study sweep: error: out: folder ")
    assert f"is in use by another wagon-study run (pid {first.pid})" in line
    with (out / "poincare.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and {r["speed_kmh"] for r in rows} == {f"{v:.1f}" for v in range(60, 141, 10)}
    assert len({(r["speed_kmh"], r["direction"], r["state"], r["sample"]) for r in rows}) == len(rows)


def test_report_into_a_locked_folder_exits_2_before_computing(tmp_path, capsys, monkeypatch):
    from reports import cli_report
    from wagon.files import FolderLock

    monkeypatch.setattr(cli_report, "_run", _no_computation)
    out = tmp_path / "rep"
    out.mkdir()
    with FolderLock(out):
        code, _, err = run_cli(capsys, "report", "--config", "tiny", "--out", str(out), "--no-progress")
    assert code == 2
    assert f"out: folder {str(out)!r} is in use by another wagon-study run (pid {os.getpid()})" in one_error_line(err)


def _no_computation(*args, **kwargs):
    raise AssertionError("the study ran although the output folder was refused")


# -- class 10: report folders marked, foreign folders refused -----------------------------------------


@pytest.fixture
def foreign(tmp_path) -> Path:
    folder = tmp_path / "mine"
    (folder / "data").mkdir(parents=True)
    (folder / "index.html").write_text("my notes", encoding="utf-8")
    (folder / "data" / "foreign.csv").write_text("x\n1\n", encoding="utf-8")
    return folder


@pytest.mark.parametrize(
    "argv",
    [
        ["report", "--config", "tiny", "--no-progress"],
        ["compare", "--speeds", "100", "--models", "quarter", "--quick", "--no-progress"],
        ["sweep", "--speeds", "100", "--no-progress"],
    ],
    ids=lambda a: a[0],
)
def test_non_empty_foreign_folder_is_refused(foreign, capsys, monkeypatch, argv):
    from comparison.pipeline import sweep
    from reports import cli_analyses, cli_report

    monkeypatch.setattr(cli_report, "_run", _no_computation)
    monkeypatch.setattr(cli_analyses, "run_tasks", _no_computation)
    monkeypatch.setattr(sweep, "run_tasks", _no_computation)
    code, _, err = run_cli(capsys, *argv, "--out", str(foreign))
    assert code == 2
    line = one_error_line(err)
    assert f"error: out: folder {str(foreign)!r} is not empty and is not a wagon-study {argv[0]} folder" in line
    assert "--force" in line
    assert (foreign / "index.html").read_text(encoding="utf-8") == "my notes"
    assert not (foreign / "wagon-study.json").exists()


@pytest.fixture
def no_study(monkeypatch):
    """The study computes nothing (an empty store): the report's files are what is tested, fast."""
    from comparison.pipeline.sweep import run_tasks
    from reports import cli_report

    monkeypatch.setattr(cli_report, "run_study", lambda plan, store, **kw: run_tasks([], store, progress=False))


@pytest.mark.integration
def test_forced_report_lists_and_records_only_its_own_files(foreign, capsys, no_study):
    code, _, err = run_cli(
        capsys, "report", "--config", "tiny", "--out", str(foreign), "--force", "--workers", "1", "--no-progress"
    )
    assert code == 0, err
    html = (foreign / "index.html").read_text(encoding="utf-8")
    data_section = html[html.index('<section id="data">'):]
    assert "foreign.csv" not in data_section
    manifest = json.loads((foreign / "wagon-study.json").read_text(encoding="utf-8"))
    assert manifest["tool"] == "wagon-study" and manifest["kind"] == "report" and manifest["complete"]
    assert "data/foreign.csv" not in manifest["files"]
    assert {"index.html", "metrics.csv", "store"} <= set(manifest["files"])
    figures = {f for f in manifest["files"] if f.startswith("data/")}
    assert figures and all(f"<code>{f}</code>" in data_section for f in figures)
    # a marked report folder is rerendered without --force; a sweep into it is refused
    code, _, err = run_cli(capsys, "report", "--config", "tiny", "--out", str(foreign), "--workers", "1",
                           "--no-progress")
    assert code == 0, err
    code, _, err = run_cli(capsys, "sweep", "--speeds", "100", "--out", str(foreign), "--no-progress")
    assert code == 2 and "holds a wagon-study report output, not a sweep" in one_error_line(err)


# -- class 6 (output part): output paths checked before computing -------------------------------------


@pytest.fixture
def no_model(monkeypatch):
    def forbidden(*args, **kwargs):
        raise AssertionError("a model was built although the output path was invalid")

    monkeypatch.setattr(cli, "build_model", forbidden)


@pytest.fixture
def a_file(tmp_path) -> Path:
    path = tmp_path / "plain-file"
    path.write_text("x", encoding="utf-8")
    return path


def test_simulate_out_checked_before_computing(tmp_path, a_file, capsys, no_model):
    for out, why in [
        (tmp_path, "is a folder, expected a file name"),
        (a_file / "run.csv", "is not a folder"),
        (tmp_path / "missing" / "run.csv", "does not exist"),
    ]:
        code, _, err = run_cli(capsys, "simulate", "--duration", "1", "--out", str(out))
        assert code == 2
        line = one_error_line(err)
        assert line.startswith("wagon-study simulate: error: out: ") and why in line, line


@pytest.mark.parametrize("command", [["report", "--config", "tiny"], ["sweep", "--speeds", "100"],
                                     ["compare", "--speeds", "100", "--models", "quarter"]], ids=lambda c: c[0])
def test_folder_outputs_checked_before_computing(tmp_path, a_file, capsys, monkeypatch, command):
    from comparison.pipeline import sweep
    from reports import cli_analyses, cli_report

    monkeypatch.setattr(cli_report, "_run", _no_computation)
    monkeypatch.setattr(cli_analyses, "run_tasks", _no_computation)
    monkeypatch.setattr(sweep, "run_tasks", _no_computation)
    for out, why in [(a_file, "exists and is not a folder"), (a_file / "out", "is not a folder"),
                     (tmp_path / "missing" / "out", "does not exist")]:
        code, _, err = run_cli(capsys, *command, "--no-progress", "--out", str(out))
        assert code == 2
        line = one_error_line(err)
        assert line.startswith(f"wagon-study {command[0]}: error: out: ") and why in line, line
    assert not (tmp_path / "missing").exists()


def test_bench_out_checked_before_any_workload(tmp_path, a_file, capsys, monkeypatch):
    from benchmarks import run as bench_run

    def forbidden(*args, **kwargs):
        raise AssertionError("a workload ran although the output path was invalid")

    monkeypatch.setattr(bench_run, "run_isolated", forbidden)
    monkeypatch.setattr(bench_run, "run_workload", forbidden)
    for out, why in [(tmp_path, "is a folder, expected a file name"), (a_file / "b.json", "is not a folder"),
                     (tmp_path / "missing" / "b.json", "does not exist")]:
        code, _, err = run_cli(capsys, "bench", "--smoke", "--only", "3", "--out", str(out))
        assert code == 2
        line = one_error_line(err)
        assert line.startswith("wagon-study bench: error: out: ") and why in line, line
        code = bench_run.main(["--smoke", "--out", str(out)])
        assert code == 2 and why in one_error_line(capsys.readouterr().err)
    assert not (tmp_path / "missing").exists()
