"""Stored results of the wrong shape are refused where they are read, not where something indexes them.

A store entry whose ``samples`` lost a dimension (``shape = [60]``, the data's length kept) once passed
validation and crashed every rerun of ``sweep`` and ``regime-map`` with an ``IndexError`` naming no file.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from comparison.dynamics.results import BruteForceResult, OrbitResult, ResultFormatError
from wagon.model import Status

N_DOF, N_S, N_WHEELS = 6, 5, 2


def _brute() -> BruteForceResult:
    rng = np.random.default_rng(0)
    return BruteForceResult(
        speed=27.8, period_s=0.39, mode="fixed", samples=rng.normal(size=(N_S, 2 * N_DOF)),
        sample_times_s=np.arange(N_S) * 0.39, q_static=np.zeros(N_DOF),
        period_max_rel_static=np.ones((N_S, N_DOF)), period_min_rel_static=-np.ones((N_S, N_DOF)),
        max_rel_static=np.ones(N_DOF), transient_periods=20, samples_per_period=64, settled_criterion="-",
        settled=False, settled_period=0, residual=math.nan, end_state=np.zeros(2 * N_DOF), end_time_s=9.0,
        status=Status.SUCCESS, contact_loss_fraction=np.zeros(N_WHEELS),
    )


def test_a_result_of_the_documented_shapes_round_trips():
    r = _brute()
    assert BruteForceResult.from_dict(r.to_dict()) == r


def test_an_array_that_lost_a_dimension_is_refused_naming_the_field():
    d = _brute().to_dict()
    d["samples"]["shape"] = [N_S * 2 * N_DOF]  # the probe's corruption: the data's length kept
    with pytest.raises(ResultFormatError, match=r"^samples: expected 2 dimensions \(n_s, 2n_dof\), got shape \[60\]"):
        BruteForceResult.from_dict(d)


def test_sizes_that_disagree_between_fields_are_refused():
    d = _brute().to_dict()
    d["q_static"] = {"dtype": "<f8", "shape": [N_DOF + 1], "data": [0.0] * (N_DOF + 1)}
    with pytest.raises(ResultFormatError, match="q_static: dimension n_dof: size 7 disagrees with samples"):
        BruteForceResult.from_dict(d)


def test_a_state_of_odd_size_is_refused():
    orbit = OrbitResult(speed=27.8, period_n=1, period_s=0.39, t0_s=0.0, converged=True, residual=0.0, iterations=3,
                        poincare_state=np.zeros(2 * N_DOF), monodromy=np.eye(2 * N_DOF),
                        multipliers=np.zeros(2 * N_DOF, complex), stable=True, mle_per_s=-1.0,
                        monodromy_method="tangent", fd_rel_step=0.0, tol=1e-10, status=Status.SUCCESS)
    d = orbit.to_dict()
    d["poincare_state"] = {"dtype": "<f8", "shape": [2 * N_DOF + 1], "data": [0.0] * (2 * N_DOF + 1)}
    with pytest.raises(ResultFormatError, match="poincare_state: dimension 2n_dof: expected an even size"):
        OrbitResult.from_dict(d)


def test_empty_arrays_of_a_failed_run_are_accepted_whatever_their_rank():
    d = _brute().to_dict()
    d["samples"] = {"dtype": "<f8", "shape": [0], "data": []}
    assert BruteForceResult.from_dict(d).samples.size == 0


def test_the_sweep_warns_and_recomputes_an_entry_of_the_wrong_shape(tmp_path):
    from comparison.pipeline.runners import BifurcationSettings
    from comparison.pipeline.store import CorruptEntryWarning, ResultStore
    from comparison.pipeline.sweep import run_tasks
    from comparison.pipeline.tasks import Task
    from wagon.parameters import load_preset

    task = Task(engine="reference", model="quarter", kinematics="paper", params=load_preset("paper"), speed_m_s=27.8,
                analysis="bifurcation",
                settings=BifurcationSettings(transient_periods=2, n_samples=3, samples_per_period=8, contact=False))
    store = ResultStore(tmp_path)
    assert run_tasks([task], store, workers=1, progress=False).n_computed == 1
    path = store.path(task.key)
    data = json.loads(path.read_text())
    result = data["result"]
    samples = (result["brute"] if "brute" in result else result)["samples"]
    samples["shape"] = [len(samples["data"])]  # one dimension lost, the data's length kept
    path.write_text(json.dumps(data))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CorruptEntryWarning)
        report = run_tasks([task], ResultStore(tmp_path), workers=1, progress=False)
    assert report.n_computed == 1 and report.n_corrupt == 1 and not report.has_failures
    assert any("samples: expected 2 dimensions" in str(w.message) and str(path) in str(w.message) for w in caught)
