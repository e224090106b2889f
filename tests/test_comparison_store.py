"""Result store: atomic writes, validation of corrupt entries, and the task key."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from test_comparison_sweep_standins import RUNNER, LogisticResult, LogisticSettings

from comparison.pipeline.store import CorruptEntryWarning, ResultStore, make_entry, utc_now
from comparison.pipeline.sweep import execute_task, run_tasks
from comparison.pipeline.tasks import Task, canonical_json, code_version, speed_chain
from wagon.model import SolverSettings, Status
from wagon.parameters import load_preset

PARAMS = load_preset("paper")
RESULT = LogisticResult((0.1, 0.2), Status.SUCCESS).to_dict()


def _task(**changes) -> Task:
    base = dict(
        engine="reference",
        model="quarter",
        kinematics="paper",
        params=PARAMS,
        speed_m_s=20.0,
        analysis=RUNNER,
        settings=LogisticSettings(),
    )
    base.update(changes)
    return Task(**base)


def _entry(task: Task):
    return make_entry(
        task,
        outcome="ok",
        status="success",
        message="",
        result=RESULT,
        end_state=np.array([0.2]),
        seed_used=False,
        wall_s=0.01,
        started_utc=utc_now(),
    )


# -- key -----------------------------------------------------------------------------------------


def test_key_is_stable_for_equal_tasks():
    a, b = _task(), _task()
    assert a is not b and a.key == b.key
    assert len(a.key) == 64


@pytest.mark.parametrize(
    "change",
    [
        {"engine": "exudyn", "kinematics": "exact"},
        {"model": "half"},
        {"kinematics": "exact"},
        {"params": PARAMS.replace({"carbody.mass_kg": 9.0e4})},
        {"params": PARAMS.replace({"track.irregularity_depth_m": np.nextafter(0.0112, 1.0)})},  # one ulp counts
        {"speed_m_s": 20.000000001},
        {"analysis": "test_comparison_sweep_standins:other"},
        {"settings": LogisticSettings(iterations=51)},
        {"solver": SolverSettings(max_step_s=5e-5)},
        {"seed_from": "0" * 64},
    ],
)
def test_key_changes_with_every_input(change):
    assert _task(**change).key != _task().key


def test_key_does_not_change_with_an_equal_value_spelled_differently():
    # an int speed and the same float speed, and a params copy through to_dict, are the same task
    assert _task(speed_m_s=20).key == _task(speed_m_s=20.0).key
    assert _task(params=PARAMS.replace({})).key == _task().key


def test_key_includes_the_code_version():
    task = _task()
    ident = task.identity()
    assert ident["code_version"] == code_version(task.engine, task.runner_path)
    assert code_version(task.engine, task.runner_path).startswith("0.1.0+")


def test_canonical_json_sorts_keys_and_refuses_nan():
    assert canonical_json({"b": 1, "a": (1.5, 2)}) == '{"a":[1.5,2],"b":1}'
    with pytest.raises(ValueError, match="non-finite"):
        canonical_json({"a": float("nan")})


def test_task_checks_its_fields():
    with pytest.raises(ValueError, match="speed"):
        _task(speed_m_s=0.0)
    with pytest.raises(ValueError, match="engine"):
        _task(engine="nope")
    with pytest.raises(ValueError, match="settings"):
        _task(settings={"iterations": 3})
    with pytest.raises(ValueError, match="seed_from"):
        _task(seed_from="abc")


def test_speed_chain_links_each_task_to_the_previous_one():
    fwd = speed_chain(
        [30.0, 10.0, 20.0],
        engine="reference",
        model="quarter",
        kinematics="paper",
        params=PARAMS,
        analysis=RUNNER,
        settings=LogisticSettings(),
    )
    assert [t.speed_m_s for t in fwd] == [10.0, 20.0, 30.0]
    assert fwd[0].seed_from is None and fwd[1].seed_from == fwd[0].key and fwd[2].seed_from == fwd[1].key
    back = speed_chain(
        [10.0, 20.0, 30.0],
        engine="reference",
        model="quarter",
        kinematics="paper",
        params=PARAMS,
        analysis=RUNNER,
        settings=LogisticSettings(),
        direction="backward",
    )
    assert [t.speed_m_s for t in back] == [30.0, 20.0, 10.0]
    # unseeded, both directions are the same tasks
    kw = dict(
        engine="reference",
        model="quarter",
        kinematics="paper",
        params=PARAMS,
        analysis=RUNNER,
        settings=LogisticSettings(),
        seeded=False,
    )
    assert {t.key for t in speed_chain([10.0, 20.0], **kw)} == {
        t.key for t in speed_chain([10.0, 20.0], direction="backward", **kw)
    }


# -- atomic write ----------------------------------------------------------------------------------


def test_put_then_get_round_trips(tmp_path):
    store = ResultStore(tmp_path)
    task = _task()
    store.put(_entry(task))
    got = store.get(task.key)
    assert got is not None and got.ok
    assert got.result == RESULT and LogisticResult.from_dict(got.result).samples == (0.1, 0.2)
    np.testing.assert_array_equal(got.end_state, [0.2])
    assert got.versions["code"] == code_version(task.engine, task.runner_path)


def test_crash_during_write_leaves_no_file(tmp_path, monkeypatch):
    store = ResultStore(tmp_path)
    task = _task()

    def crash(src, dst):
        raise OSError("simulated crash before the rename")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError, match="simulated crash"):
        store.put(_entry(task))
    monkeypatch.undo()
    assert list(store.results_dir.iterdir()) == []  # neither the entry nor its temporary file
    assert store.get(task.key) is None


def test_crash_during_overwrite_keeps_the_old_entry(tmp_path, monkeypatch):
    store = ResultStore(tmp_path)
    task = _task()
    store.put(_entry(task))
    before = store.path(task.key).read_bytes()
    monkeypatch.setattr(os, "replace", lambda src, dst: (_ for _ in ()).throw(OSError("crash")))
    with pytest.raises(OSError):
        store.put(_entry(task))
    monkeypatch.undo()
    assert store.path(task.key).read_bytes() == before
    assert [p.name for p in store.results_dir.iterdir()] == [f"{task.key}.json"]


# -- corrupt entries -------------------------------------------------------------------------------


def _truncate(path):
    text = path.read_text()
    path.write_text(text[: len(text) // 2])


def _garble(path):
    path.write_text(path.read_text().replace('"', "'", 3))


def _wrong_key(path):
    data = json.loads(path.read_text())
    data["key"] = "f" * 64
    path.write_text(json.dumps(data))


def _tampered_identity(path):
    data = json.loads(path.read_text())
    data["identity"]["speed_m_s"] = 99.0
    path.write_text(json.dumps(data))


def _missing_field(path):
    data = json.loads(path.read_text())
    del data["wall_s"]
    path.write_text(json.dumps(data))


def _old_schema(path):
    data = json.loads(path.read_text())
    data["schema"] = 0
    path.write_text(json.dumps(data))


@pytest.mark.parametrize(
    ("damage", "reason"),
    [
        (_truncate, "invalid JSON"),
        (_garble, "invalid JSON"),
        (_wrong_key, "does not match the file name"),
        (_tampered_identity, "does not hash to the key"),
        (_missing_field, "missing field 'wall_s'"),
        (_old_schema, "schema version"),
    ],
)
def test_corrupt_entry_is_reported_and_recomputed(tmp_path, damage, reason):
    store = ResultStore(tmp_path)
    task = _task(settings=LogisticSettings(iterations=5))
    execute_task(task, str(tmp_path))
    good = store.get(task.key).result
    damage(store.path(task.key))
    with pytest.warns(CorruptEntryWarning, match=reason) as record:
        assert store.get(task.key) is None
    assert str(store.path(task.key)) in str(record[0].message)
    with pytest.warns(CorruptEntryWarning, match=reason):
        report = run_tasks([task], store, workers=1, progress=False)
    assert (report.n_corrupt, report.n_computed, report.n_reused) == (1, 1, 0)
    assert store.get(task.key).result == good


def test_reused_entry_is_not_recomputed(tmp_path):
    store = ResultStore(tmp_path)
    task = _task()
    first = run_tasks([task], store, workers=1, progress=False)
    stamp = store.get(task.key).finished_utc
    second = run_tasks([task], store, workers=1, progress=False)
    assert (first.n_computed, second.n_computed, second.n_reused) == (1, 0, 1)
    assert store.get(task.key).finished_utc == stamp


def test_entry_requires_a_result_unless_it_is_an_error(tmp_path):
    store = ResultStore(tmp_path)
    task = _task()
    data = _entry(task).to_json_dict()
    data["result"] = None
    store.path(task.key).write_text(json.dumps(data))
    with pytest.warns(CorruptEntryWarning, match="without a result"):
        assert store.get(task.key) is None
