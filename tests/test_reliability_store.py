"""Reliability of the result store, the task key and sweep processes (issue 14, classes 2, 4, 6, 8, 9).

* An entry is trusted only when its nested result rebuilds; anything else that fails to read is a
  corrupt entry (warned, recomputed, overwritten), never a TypeError in a reader.
* Deleting the store folder during a run loses no entry written after it.
* Workers die with the sweep process, whether it is SIGKILLed or SIGTERMed.
* A stored failure still makes the sweep a failure when it is reused.
* The task key is the physics: a renamed copy of a preset is the same task.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from test_comparison_sweep_standins import RUNNER, LogisticResult, LogisticSettings

from comparison.pipeline.runners import BifurcationSettings, BruteForcePoint
from comparison.pipeline.store import CorruptEntryWarning, ResultStore, make_entry, utc_now
from comparison.pipeline.sweep import SweepPoint, execute_task, run_tasks
from comparison.pipeline.tasks import Task, speed_chain
from comparison.study.export import write_poincare_csv
from wagon.model import Status
from wagon.parameters import ParameterError, load_params_file, load_preset, resolve_parameters

PARAMS = load_preset("paper")
HERE = Path(__file__).resolve().parent


def _task(speed_m_s: float = 20.0, **settings) -> Task:
    return Task(
        engine="reference",
        model="quarter",
        kinematics="paper",
        params=PARAMS,
        speed_m_s=speed_m_s,
        analysis=RUNNER,
        settings=LogisticSettings(iterations=5, **settings),
    )


def _rewrite(path: Path, change) -> None:
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


# -- class 2: a stored entry is trusted only when its result rebuilds ----------------------------------


def _set_result(value):
    return lambda d: d.__setitem__("result", value)


def _set_in_result(key, value):
    return lambda d: d["result"].__setitem__(key, value)


def _drop_from_result(key):
    return lambda d: d["result"].pop(key)


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        (_set_result({}), "result does not rebuild: result type"),
        (_drop_from_result("samples"), "samples: missing"),
        (_set_in_result("samples", "abc"), "samples: expected a list"),
        (_set_in_result("samples", [0.5, "x"]), "expected a number"),
        (_set_in_result("samples", {"a": 1}), "samples: expected a list"),
        (_set_in_result("status", "exploded"), "status: expected a status"),
        (_set_in_result("message", 7), "message: expected a string"),
        (_set_in_result("type", "orbit"), "result does not rebuild"),
        # a result that rebuilds but contradicts the entry around it
        (_set_in_result("status", "blowup"), "differs from the result's"),
    ],
)
def test_broken_nested_result_is_corrupt_and_recomputed(tmp_path, change, reason):
    store = ResultStore(tmp_path)
    task = _task()
    execute_task(task, str(tmp_path))
    good = store.get(task.key).result
    _rewrite(store.path(task.key), change)
    with pytest.warns(CorruptEntryWarning, match=reason):
        assert store.get(task.key) is None
    with pytest.warns(CorruptEntryWarning, match=reason):
        report = run_tasks([task], store, workers=1, progress=False)
    assert (report.n_corrupt, report.n_computed, report.n_reused) == (1, 1, 0)
    assert store.get(task.key).result == good
    assert LogisticResult.from_dict(store.get(task.key).result).status is Status.SUCCESS


def _non_utf8(path: Path) -> None:
    path.write_bytes(path.read_bytes().replace(b'"samples"', b'"sam\xffples"', 1))


def _directory(path: Path) -> None:
    path.unlink()
    path.mkdir()
    (path / "kept.txt").write_text("whatever a user put here")


def _fifo(path: Path) -> None:
    # reading a FIFO would block forever
    path.unlink()
    os.mkfifo(path)


def _deep_json(path: Path) -> None:
    path.write_text("[" * 100_000 + "]" * 100_000)


@pytest.mark.parametrize(
    ("damage", "reason"),
    [
        (_non_utf8, r"not UTF-8 text \(byte 0xff"),
        (_directory, "not a regular file"),
        (_fifo, "not a regular file"),
        (_deep_json, "invalid JSON"),
    ],
)
def test_unreadable_entry_file_is_corrupt_and_overwritten(tmp_path, damage, reason):
    store = ResultStore(tmp_path)
    task = _task()
    execute_task(task, str(tmp_path))
    good = store.get(task.key).result
    damage(store.path(task.key))
    with pytest.warns(CorruptEntryWarning, match=reason):
        assert store.get(task.key) is None
    with pytest.warns(CorruptEntryWarning, match=reason):
        report = run_tasks([task], store, workers=1, progress=False)
    assert report.n_computed == 1
    assert store.path(task.key).is_file() and store.get(task.key).result == good
    if damage is _directory:  # renamed aside, not deleted
        (displaced,) = store.results_dir.glob(f".{task.key}.json.displaced-*")
        assert (displaced / "kept.txt").read_text() == "whatever a user put here"


def _brute_force_point(speed_m_s: float) -> BruteForcePoint:
    """A small, valid brute-force result of the quarter model (6 DOF), built by hand: nothing is simulated."""
    from comparison.dynamics.results import BruteForceResult

    n_s, n_dof = 3, 6
    samples = np.arange(n_s * 2 * n_dof, dtype=float).reshape(n_s, 2 * n_dof) * 1e-3
    brute = BruteForceResult(
        speed=speed_m_s, period_s=0.4, mode="fixed", samples=samples, sample_times_s=np.arange(n_s) * 0.4,
        q_static=np.zeros(n_dof), period_max_rel_static=np.zeros((n_s, n_dof)),
        period_min_rel_static=np.zeros((n_s, n_dof)), max_rel_static=np.zeros(n_dof), transient_periods=3,
        samples_per_period=8, settled_criterion="none", settled=False, settled_period=0, residual=1.0,
        end_state=samples[-1], end_time_s=1.2, status=Status.SUCCESS,
    )  # fmt: skip
    return BruteForcePoint(brute, np.zeros(2), 1.0e5, 2.0e5, Status.SUCCESS)


def test_broken_nested_field_of_a_stored_brute_force_point_does_not_reach_the_csv_export(tmp_path):
    # the defect: result.brute.samples missing made write_poincare_csv raise a TypeError on every rerun
    store = ResultStore(tmp_path)
    good, broken = (
        Task("reference", "quarter", "paper", PARAMS, v, "bifurcation", BifurcationSettings()) for v in (25.0, 27.5)
    )
    for task in (good, broken):
        point = _brute_force_point(task.speed_m_s)
        store.put(
            make_entry(
                task, outcome="ok", status="success", message="", result=point.to_dict(),
                end_state=point.brute.end_state, seed_used=False, wall_s=0.0, started_utc=utc_now(),
            )
        )  # fmt: skip
    _rewrite(store.path(broken.key), lambda d: d["result"]["brute"].pop("samples"))
    points = [SweepPoint("none", good), SweepPoint("none", broken)]
    with pytest.warns(CorruptEntryWarning, match=r"brute\.samples: missing"):
        rows = write_poincare_csv(tmp_path / "poincare.csv", points, store)
    assert rows == 6 * 3  # the good point's coordinates x samples; the broken one is missing, not a crash


# -- class 6: the store folder deleted during a run ----------------------------------------------------


def test_put_recreates_a_deleted_store_folder(tmp_path):
    root = tmp_path / "store"
    store = ResultStore(root)
    task = _task()
    execute_task(task, str(root))
    shutil.rmtree(root)
    entry = make_entry(
        task, outcome="ok", status="success", message="", result=LogisticResult((0.5,), Status.SUCCESS).to_dict(),
        end_state=None, seed_used=False, wall_s=0.0, started_utc=utc_now(),
    )  # fmt: skip
    store.put(entry)
    assert store.get(task.key).result["samples"] == [0.5]


def test_a_run_goes_on_when_the_store_folder_is_deleted_between_tasks(tmp_path):
    root = tmp_path / "store"
    store = ResultStore(root)
    tasks = speed_chain(
        [10.0, 20.0, 30.0], engine="reference", model="quarter", kinematics="paper", params=PARAMS,
        analysis=RUNNER, settings=LogisticSettings(iterations=3, raise_at=(30.0,)), seeded=False,
    )  # fmt: skip
    run_tasks(tasks[:1], store, workers=1, progress=False)
    shutil.rmtree(root)
    # the parent process itself writes the error entry of the task that raises (_store_crash-like paths too)
    report = run_tasks(tasks, store, workers=1, progress=False)
    assert report.n_computed == 3 and all(store.get(t.key) is not None for t in tasks)


# -- class 8: a stored failure is a failure of the rerun -----------------------------------------------


def test_reused_failures_are_counted_and_make_the_run_a_failure(tmp_path):
    store = ResultStore(tmp_path)
    tasks = [_task(v, blowup_at=(20.0,)) for v in (10.0, 20.0, 30.0)]
    first = run_tasks(tasks, store, workers=1, progress=False)
    assert first.n_failed == 1 and first.has_failures
    again = run_tasks(tasks, store, workers=1, progress=False)
    assert (again.n_computed, again.n_reused, again.n_reused_failed, again.n_failed) == (0, 3, 1, 0)
    assert again.has_failures
    assert "3 reused (1 failed)" in again.one_line()
    clean = run_tasks([tasks[0]], store, workers=1, progress=False)
    assert not clean.has_failures and "1 reused (0 failed)" in clean.one_line()


def test_sweep_command_exits_1_on_a_rerun_of_a_stored_failure(tmp_path, capsys):
    # a 1 km deep irregularity throws the wagon beyond wagon.model.BLOWUP_BOUND within the 3-period transient
    from reports import cli

    out = tmp_path / "sweep"
    argv = ["sweep", "--speeds", "90", "--transient-periods", "3", "--samples", "2", "--workers", "1"]
    argv += ["--set", "track.irregularity_depth_m=1e3", "--out", str(out), "--no-progress"]
    first = cli.main(argv)
    first_out = capsys.readouterr().out
    assert first == 1 and "of the computed: 1 failed" in first_out
    second = cli.main(argv)
    second_out = capsys.readouterr().out
    assert "0 computed, 1 reused (1 failed)" in second_out
    assert second == 1
    summary = (out / "summary.csv").read_text()
    assert "blowup" in summary


# -- class 4: workers die with the sweep process ------------------------------------------------------

_POOL_SCRIPT = textwrap.dedent(
    """
    import sys
    from comparison.pipeline.store import ResultStore
    from comparison.pipeline.sweep import interrupt_on_sigterm, run_tasks
    from test_reliability_store import _task

    interrupt_on_sigterm()  # as reports.cli.main does
    fast = [_task(10.0 + i, sleep_s=0.1) for i in range(4)]
    slow = [_task(50.0 + i, sleep_s=60.0) for i in range(4)]
    report = run_tasks(fast + slow, ResultStore(sys.argv[1]), workers=2, progress=False)
    print(report.one_line(), flush=True)
    sys.exit(130 if report.interrupted else 0)
    """
)


def _parent_pids() -> dict[int, int]:
    """pid -> parent pid of every process, from /proc."""
    out = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            out[int(entry.name)] = int(stat.rpartition(")")[2].split()[1])
    return out


def _descendants(pid: int) -> set[int]:
    parents = _parent_pids()
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier} - found
        found |= frontier
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state != "Z"  # an orphan's zombie is dead, just not reaped yet


def _start_and_wait_for_workers(store_dir: Path) -> tuple[subprocess.Popen, set[int]]:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen(
        [sys.executable, "-c", _POOL_SCRIPT, str(store_dir)],
        env=env, start_new_session=True, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 60.0
    children: set[int] = set()
    while time.monotonic() < deadline:
        assert proc.poll() is None, "the sweep ended before it could be killed"
        children |= _descendants(proc.pid)
        stored = len(list((store_dir / "results").glob("*.json"))) if (store_dir / "results").is_dir() else 0
        if stored >= 4 and len(children) >= 2:
            time.sleep(0.5)  # the slow tasks are running now
            children |= _descendants(proc.pid)
            return proc, children
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    raise AssertionError("the fast tasks did not finish within 60 s")


def _wait_gone(pids: set[int], timeout_s: float) -> set[int]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        alive = {p for p in pids if _alive(p)}
        if not alive:
            return alive
        time.sleep(0.05)
    return {p for p in pids if _alive(p)}


@pytest.mark.integration
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to find the worker processes")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_workers_and_resource_tracker_die_with_the_sweep_process(tmp_path, sig):
    store_dir = tmp_path / "store"
    proc, children = _start_and_wait_for_workers(store_dir)
    try:
        os.kill(proc.pid, sig)  # the parent only, not its process group
        rc = proc.wait(timeout=15)  # SIGTERM: the running 60 s tasks are stopped, not waited for
        alive = _wait_gone(children, timeout_s=10.0)
    finally:
        os.killpg(proc.pid, signal.SIGKILL) if proc.poll() is None else None
        for pid in children:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
    assert not alive, f"processes of the sweep still alive: {sorted(alive)}"
    assert rc != 0
    if sig == signal.SIGTERM:
        assert rc == 130 and "interrupted" in proc.stdout.read()
    proc.stdout.close()
    # finished entries are kept, the stopped tasks left nothing, and the sweep resumes from the store
    store = ResultStore(store_dir)
    fast = [_task(10.0 + i, sleep_s=0.1) for i in range(4)]
    slow = [_task(50.0 + i, sleep_s=60.0) for i in range(4)]
    assert all(store.get(t.key) is not None for t in fast)
    assert all(store.get(t.key) is None for t in slow)
    resumed = run_tasks(fast, store, workers=1, progress=False)
    assert (resumed.n_reused, resumed.n_computed) == (4, 0)


@pytest.mark.integration
def test_the_command_line_turns_sigterm_into_an_interrupt():
    code = (
        "import signal\n"
        "from reports import cli\n"
        "from comparison.pipeline import sweep\n"
        "cli.main(['params', '--list'])\n"
        "assert signal.getsignal(signal.SIGTERM) is sweep._raise_keyboard_interrupt\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr


# -- class 9: the task identity is physics, not labels --------------------------------------------------


def test_renamed_copy_of_a_preset_is_the_same_task(tmp_path):
    renamed = tmp_path / "my-copy.toml"
    text = PARAMS.to_toml().replace('name = "paper"', 'name = "something else"')
    # the description line as written, whatever characters it holds (json.dumps would escape a non-ASCII one)
    renamed.write_text(re.sub(r"^description = .*$", 'description = "mine"', text, count=1, flags=re.M))
    copy = load_params_file(renamed)
    assert (copy.name, copy.description) == ("something else", "mine")
    base = _task()
    same = Task(base.engine, base.model, base.kinematics, copy, base.speed_m_s, base.analysis, base.settings)
    assert same.key == base.key
    assert "name" not in same.identity()["params"] and "description" not in same.identity()["params"]
    heavier = copy.replace({"carbody.mass_kg": 2.0 * copy.carbody.mass_kg})
    assert Task(base.engine, base.model, base.kinematics, heavier, 20.0, RUNNER, base.settings).key != base.key


def test_empty_preset_name_is_an_error_naming_the_field():
    with pytest.raises(ParameterError, match=r"^preset: expected one of .*paper.*, got ''$"):
        resolve_parameters("", None, ())


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("name = 5", r"^name: expected a string, got int 5$"),
        ('description = ["a"]', r"^description: expected a string, got list \['a'\]$"),
        ("name = true", r"^name: expected a string, got bool True$"),
    ],
)
def test_labels_of_the_wrong_type_are_refused(tmp_path, line, message):
    f = tmp_path / "p.toml"
    f.write_text(f'extends = "paper"\n{line}\n', encoding="utf-8")
    with pytest.raises(ParameterError, match=message):
        load_params_file(f)


def test_params_file_that_is_not_utf8_is_a_parameter_error(tmp_path):
    f = tmp_path / "latin1.toml"
    raw = 'extends = "paper"\ndescription = "Wagen für Güter"\n'.encode("latin-1")
    f.write_bytes(raw)
    offset = raw.index(b"\xfc")
    expected = rf"^params: '.*latin1.toml' is not UTF-8 text \(byte 0xfc at offset {offset}\)$"
    with pytest.raises(ParameterError, match=expected):
        load_params_file(f)


@pytest.mark.integration
def test_params_file_that_is_not_utf8_exits_2_with_one_line(tmp_path):
    f = tmp_path / "latin1.toml"
    raw = 'extends = "paper"\ndescription = "f\xfcr"\n'.encode("latin-1")
    f.write_bytes(raw)
    offset = raw.index(b"\xfc")
    done = subprocess.run(
        [sys.executable, "-m", "reports.cli", "params", "--params", str(f)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"wagon-study params: error: params: {str(f)!r} is not UTF-8 text (byte 0xfc at offset {offset})"
    ]


@pytest.mark.integration
def test_an_interrupted_report_is_marked_incomplete(tmp_path, monkeypatch, capsys):
    """SIGTERM (Ctrl-C) mid-study: the report renders what is stored, but its manifest says incomplete, exit 130."""
    import dataclasses
    import json

    from reports import cli, cli_report
    from reports.outputs import MANIFEST_NAME

    def interrupted(plan, store, **kwargs):
        return dataclasses.replace(run_tasks([], store, progress=False), interrupted=True)

    monkeypatch.setattr(cli_report, "run_study", interrupted)
    out = tmp_path / "rep"
    assert cli.main(["report", "--config", "tiny", "--out", str(out), "--no-progress"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert json.loads((out / MANIFEST_NAME).read_text())["complete"] is False
