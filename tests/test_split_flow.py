"""A flow's rows split over worker processes give the same bits as one process (wagon/split_flow.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from comparison.pipeline.registry import ENGINES, build_model
from comparison.pipeline.runners import OrbitSettings
from comparison.pipeline.tasks import Task
from wagon.parameters import load_preset
from wagon.split_flow import MIN_ROWS_PER_WORKER, check_flow_workers, splits

SPEED = 100 / 3.6  # m/s
PARAMS = load_preset("paper")


def test_rows_are_split_only_when_each_worker_gets_enough():
    assert not splits(1, 100)
    assert not splits(2, 2 * MIN_ROWS_PER_WORKER - 1)
    assert splits(2, 2 * MIN_ROWS_PER_WORKER)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2", None])
def test_a_worker_count_is_an_integer_of_at_least_one(bad):
    with pytest.raises(ValueError, match=r"^flow_workers: expected an integer >= 1, got "):
        check_flow_workers(bad)
    with pytest.raises(ValueError, match=r"^flow_workers: "):
        Task(engine="exudyn", model="quarter", kinematics="exact", params=PARAMS, speed_m_s=SPEED, analysis="orbit",
             settings=OrbitSettings(), flow_workers=bad)


@pytest.mark.parametrize("engine", ["exudyn", "mujoco"])
def test_a_lateral_kind_refuses_split_flows(engine):
    with pytest.raises(ValueError, match=r"^flow_workers: the lateral kinds flow in one process"):
        build_model(engine, load_preset("cooperrider"), "bogie", flow_workers=2)


def test_the_worker_count_is_not_part_of_a_tasks_identity():
    tasks = [Task(engine="exudyn", model="full", kinematics="exact", params=PARAMS, speed_m_s=SPEED, analysis="orbit",
                  settings=OrbitSettings(), flow_workers=w) for w in (1, 3)]
    assert tasks[0].key == tasks[1].key
    assert tasks[0].build_model().flow_workers == 1
    assert tasks[1].build_model().flow_workers == 3
    # an engine that splits nothing (the reference: its monodromy is the tangent flow) is built as always
    ref = Task(engine="reference", model="full", kinematics="exact", params=PARAMS, speed_m_s=SPEED,
               analysis="orbit", settings=OrbitSettings(), flow_workers=3)
    assert "full" not in ENGINES["reference"].split_flow_models
    assert not hasattr(ref.build_model(), "flow_workers")


@pytest.mark.integration
@pytest.mark.parametrize("engine", ["exudyn", "mujoco"])
@pytest.mark.parametrize("kind", ["quarter", "full"])
def test_split_flow_is_the_one_process_flow_bit_for_bit(engine, kind):
    """9 rows over 2 processes (chunks of 5 and 4) against the same rows in one call: every bit equal."""
    one = build_model(engine, PARAMS, kind)
    split = build_model(engine, PARAMS, kind, flow_workers=2)
    y0 = one.static_equilibrium().state()
    rows = y0[None, :] + 1e-5 * np.random.default_rng(7).standard_normal((9, y0.size))
    a = one.flow(rows, 0.05, 0.1, SPEED)
    b = split.flow(rows, 0.05, 0.1, SPEED)
    assert a.status.ok and b.status.ok
    assert np.array_equal(a.y, b.y)


@pytest.mark.integration
def test_orbit_command_gives_the_same_result_on_any_number_of_workers(capsys):
    """``wagon-study orbit`` on Exudyn's quarter wagon: the JSON with one worker and with two is the same."""
    from reports.cli import main

    out = []
    for workers in ("1", "2"):
        assert main(["orbit", "--engine", "exudyn", "--model", "quarter", "--speed", "100", "--workers", workers,
                     "--json"]) == 0
        out.append(json.loads(capsys.readouterr().out))
    assert out[0] == out[1]
    assert out[0]["converged"]
