"""Statistical invariants and their noise floor (comparison.dynamics.invariants, issue 15.3): known answers.

* the energy distance: 0 for a sample with itself, scipy's value in 1-D (an independent implementation,
  through the distribution functions), and for two normals of unit variance with mean shift ``d`` the
  closed form ``D^2 = 2 E|X - Y| - E|X - X'| - E|Y - Y'| = 4/sqrt(pi) (exp(-d^2/4) - 1) + 2 d erf(d/2)``
  (``X - Y ~ N(d, 2)``, ``E|N(m, s^2)| = s sqrt(2/pi) exp(-m^2/(2 s^2)) + m erf(m / (s sqrt 2))``);
* the floor logic on synthetic runs: a run of the same distribution is indistinguishable, a shifted one
  is not, invariant by invariant;
* a stable periodic orbit of the forced linear oscillator has a one-point Poincaré set, the contact-loss
  fraction of its known amplitude, and perturbed runs that do not decorrelate;
* the reference quarter model at a chaotic speed: perturbed runs are indistinguishable, a run at another
  speed is not.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import scipy.stats
from standin_plan import Planned, StandInPlan, read_from_dict

from comparison.dynamics.invariants import (
    DECORRELATED_MIN_SEPARATION,
    FLOOR_FACTOR,
    INVARIANTS,
    VERDICT_DISTINGUISHABLE,
    VERDICT_INDISTINGUISHABLE,
    AttractorInvariants,
    attractor_invariants,
    compare_invariants,
    energy_distance,
    noise_floor,
    perturbation_direction,
)
from comparison.dynamics.regimes import coordinate_scales, half_ranges
from comparison.dynamics.results import LyapunovResult, result_from_dict
from comparison.pipeline.registry import build_model
from comparison.pipeline.runners import InvariantsSettings
from comparison.pipeline.tasks import Task
from tests.toy_models import ForcedOscillator
from wagon.model import Status, kmh_to_m_s
from wagon.parameters import load_preset
from wagon.track import AperiodicForcingError

# --------------------------------------------------------------------------- energy distance


def _closed_form_normal_shift(d: float) -> float:
    """Energy distance of N(0, 1) and N(d, 1) (module docstring)."""
    e2 = 4.0 / math.sqrt(math.pi) * (math.exp(-d * d / 4.0) - 1.0) + 2.0 * d * math.erf(d / 2.0)
    return math.sqrt(e2)


def test_energy_distance_of_a_sample_with_itself_is_zero():
    a = np.random.default_rng(1).standard_normal((300, 5)) * [1.0, 1e-3, 5.0, 1e-6, 2.0]
    assert energy_distance(a, a) == 0.0
    assert energy_distance(a, a[::-1].copy()) == pytest.approx(0.0, abs=1e-7)  # order does not matter


def test_energy_distance_is_scipys_in_one_dimension():
    rng = np.random.default_rng(2)
    u, v = rng.standard_normal(400), 0.3 + 1.5 * rng.standard_normal(250)
    ours = energy_distance(u[:, None], v[:, None], scales=np.ones(1))
    assert ours == pytest.approx(scipy.stats.energy_distance(u, v), rel=1e-9)


def test_energy_distance_is_in_units_of_the_scales():
    rng = np.random.default_rng(3)
    a, b = rng.standard_normal((200, 3)), rng.standard_normal((150, 3)) + 0.2
    s = np.array([1e-6, 3.0, 0.02])  # SI coordinates of very different sizes read alike once scaled
    assert energy_distance(a * s, b * s, scales=s) == pytest.approx(energy_distance(a, b, scales=np.ones(3)))


@pytest.mark.parametrize("shift", [0.5, 1.0, 2.0, 4.0])
def test_energy_distance_of_shifted_normals_follows_the_closed_form(shift):
    rng = np.random.default_rng(4)
    n, replicates = 2000, 8
    values = np.array([
        energy_distance(rng.standard_normal((n, 1)), shift + rng.standard_normal((n, 1)), scales=np.ones(1))
        for _ in range(replicates)
    ])
    # the mean of the replicates within 4 of its standard errors (5-7 % of D for one pair at d = 0.5, 0.4 % at
    # d = 4) plus the V-statistic's bias, E|X - X'| (1/n + 1/m) = 2/sqrt(pi) * 2/n in D^2
    expected = _closed_form_normal_shift(shift)
    bias = 4.0 / (math.sqrt(math.pi) * n) / (2.0 * expected)
    se = values.std(ddof=1) / math.sqrt(replicates)
    assert abs(values.mean() - expected) <= 4.0 * se + bias


def test_energy_distance_of_one_distribution_is_small_and_grows_with_the_shift():
    rng = np.random.default_rng(5)
    n = 3000
    x = rng.standard_normal((n, 1))
    same = energy_distance(x, rng.standard_normal((n, 1)), scales=np.ones(1))
    # E[D^2] of two samples of one distribution is the bias 2/sqrt(pi) (2/n): D ~ 0.027 for n = 3000
    assert same < 3.0 * math.sqrt(4.0 / (math.sqrt(math.pi) * n))
    shifted = [energy_distance(x, d + rng.standard_normal((n, 1)), scales=np.ones(1)) for d in (0.25, 0.5, 1.0)]
    assert same < shifted[0] < shifted[1] < shifted[2]


def test_perturbation_directions_are_unit_deterministic_and_distinct():
    u1, u2 = perturbation_direction(12, 1), perturbation_direction(12, 2)
    assert np.linalg.norm(u1) == pytest.approx(1.0) and np.array_equal(u1, perturbation_direction(12, 1))
    assert abs(u1 @ u2) < 0.9 and np.all(u1 != 0.0)
    with pytest.raises(ValueError, match="perturbation index"):
        perturbation_direction(12, 0)


# --------------------------------------------------------------------------- floor logic, synthetic


def _synthetic(points: np.ndarray, contact: float, index: int = 0) -> AttractorInvariants:
    """A run's invariants made from given Poincaré points and one wheel's contact-loss fraction."""
    n, k = points.shape
    return AttractorInvariants(
        speed=10.0, period_s=1.0, state_names=tuple(f"c{j}" for j in range(k)), transient_periods=10,
        n_periods=n, samples_per_period=8, perturbation_index=index, perturbation_rel=1e-6 if index else 0.0,
        perturbation_time_s=5.0, perturbation=np.zeros(k), poincare_times_s=np.arange(n, dtype=float),
        poincare_states=points, contact_loss_fraction=np.array([contact]), extent=half_ranges(points),
        end_state=points[-1], end_time_s=float(n), status=Status.SUCCESS,
    )


def _mle(value: float, se: float) -> LyapunovResult:
    return LyapunovResult(speed=10.0, method="benettin", mle_per_s=value, uncertainty_per_s=se, n_periods=100,
                          transient_periods=10, renorm_periods=1, period_s=1.0, status=Status.SUCCESS)


@pytest.fixture(scope="module")
def synthetic_floor():
    """Five runs of one 4-D distribution (Poincaré points ~ N(0, diag(1, 4, 1e-4, 1)), bounded to +-3 sigma so
    that the extent is a stable statistic), contact-loss fractions 0.30 +- 0.005, exponents 2.0 +- 0.05."""
    rng = np.random.default_rng(6)
    sigma = np.array([1.0, 2.0, 1e-2, 1.0])

    def points(n=500):
        return np.clip(rng.standard_normal((n, 4)), -3.0, 3.0) * sigma

    runs = [_synthetic(points(), 0.30 + 0.005 * rng.standard_normal(), k) for k in range(5)]
    mles = [_mle(2.0 + 0.05 * rng.standard_normal(), 0.05) for _ in runs]
    return runs, mles, noise_floor(runs, mles), points, rng


def test_a_run_of_the_same_distribution_is_indistinguishable(synthetic_floor):
    runs, mles, floor, points, rng = synthetic_floor
    assert floor.status.ok and floor.n_runs == 5 and floor.poincare_energy_distance.size == 10
    assert floor.decorrelated  # independent samples: first points far apart
    same = _synthetic(points(), 0.30 + 0.005 * rng.standard_normal(), 7)
    cmp = compare_invariants(same, runs[0], floor, test_mle=_mle(2.03, 0.05), baseline_mle=mles[0])
    assert [v.invariant for v in cmp.verdicts] == list(INVARIANTS)
    assert cmp.indistinguishable and cmp.verdict == VERDICT_INDISTINGUISHABLE, [v.test for v in cmp.verdicts]
    assert cmp.status.ok and all(v.status.ok for v in cmp.verdicts)
    energy = cmp.verdicts[0]
    assert energy.threshold == pytest.approx(FLOOR_FACTOR * np.max(floor.poincare_energy_distance))
    assert "2 x the largest of the 10 pairwise values among 5 baseline runs" in energy.test


@pytest.mark.parametrize(
    ("invariant", "change"),
    [
        ("poincare_energy_distance", "shift"),  # the distribution moves by half a sigma of one coordinate
        ("contact_loss_fraction", "contact"),  # 0.30 -> 0.36
        ("extent", "wider"),  # one coordinate's range grows by a half
        ("mle", "mle"),  # 2.0 -> 2.5 1/s at se 0.05
    ],
)
def test_a_shifted_run_is_distinguishable_by_that_invariant(synthetic_floor, invariant, change):
    runs, mles, floor, points, rng = synthetic_floor
    p = points()
    contact, mle = 0.30, _mle(2.0, 0.05)
    if change == "shift":
        p[:, 1] += 1.0
    elif change == "wider":
        p[:, 3] *= 1.5
    elif change == "contact":
        contact = 0.36
    else:
        mle = _mle(2.5, 0.05)
    cmp = compare_invariants(_synthetic(p, contact, 9), runs[0], floor, test_mle=mle, baseline_mle=mles[0])
    verdicts = {v.invariant: v for v in cmp.verdicts}
    assert verdicts[invariant].verdict == VERDICT_DISTINGUISHABLE, verdicts[invariant].test
    assert not cmp.indistinguishable and cmp.verdict == VERDICT_DISTINGUISHABLE
    others = [v for name, v in verdicts.items() if name != invariant and name != "extent"]
    assert all(v.indistinguishable for v in others), [v.test for v in others]


def test_floor_refuses_too_few_runs_and_mismatched_inputs(synthetic_floor):
    runs, mles, *_ = synthetic_floor
    with pytest.raises(ValueError, match="at least 3 runs"):
        noise_floor(runs[:2])
    with pytest.raises(ValueError, match="one exponent per run"):
        noise_floor(runs, mles[:3])
    with pytest.raises(ValueError, match="run 0"):
        compare_invariants(runs[1], runs[2], noise_floor(runs))


def test_two_runs_beside_the_floor_are_measured_as_its_own_pairs_are(synthetic_floor):
    """Two engines under test meet in the reference's floor: runs 1 and 2, compared in the floor's scales, differ by
    exactly the floor's own (1, 2) pair (energy distance, contact-loss fraction, extent)."""
    runs, *_ = synthetic_floor
    floor = noise_floor(runs)
    pair = int(np.flatnonzero((floor.pair_first == 1) & (floor.pair_second == 2))[0])
    cmp = compare_invariants(runs[1], runs[2], floor, baseline_is_floor_run=False)
    values = {v.invariant: v.value for v in cmp.verdicts}
    assert values["poincare_energy_distance"] == pytest.approx(floor.poincare_energy_distance[pair], rel=1e-12)
    assert values["contact_loss_fraction"] == pytest.approx(floor.contact_loss_fraction[pair], rel=1e-12, abs=0.0)
    assert values["extent"] == pytest.approx(floor.extent[pair], rel=1e-12)


def test_a_failed_run_makes_the_floor_and_the_comparison_fail_with_its_message(synthetic_floor):
    runs, *_ = synthetic_floor
    failed = dataclasses.replace(
        runs[2], status=Status.BLOWUP, message="state became non-finite", poincare_states=np.zeros((0, 4)),
        extent=np.full(4, np.nan),
    )
    floor = noise_floor([runs[0], runs[1], failed])
    assert floor.status is Status.BLOWUP and "run 2" in floor.message and not floor.decorrelated
    cmp = compare_invariants(runs[3], runs[0], floor)
    assert cmp.status is Status.BLOWUP and not cmp.indistinguishable
    assert math.isnan(cmp.verdicts[0].threshold) and cmp.verdicts[0].status is Status.BLOWUP


def test_results_round_trip_through_json(synthetic_floor):
    runs, mles, floor, *_ = synthetic_floor
    cmp = compare_invariants(runs[1], runs[0], floor, test_mle=mles[1], baseline_mle=mles[0])
    for r in (runs[0], floor, cmp):
        back = result_from_dict(json.loads(json.dumps(r.to_dict(), allow_nan=False)))
        assert back == r and type(back) is type(r)


# --------------------------------------------------------------------------- a stable periodic orbit (toy)

#: Speed of the forced linear oscillator [m/s]: forcing frequency 1.3 against the undamped 1 (toy units).
LINEAR_SPEED = 1.3


def test_periodic_orbit_has_a_one_point_poincare_set_and_its_contact_loss():
    amp = 1.0 / abs(1.0 - LINEAR_SPEED**2 + 1j * 0.1 * LINEAR_SPEED)
    model = ForcedOscillator(mass=1.0, damping=0.1, stiffness=1.0, force_amplitude=1.0, contact_preload=amp / 2)
    kw = dict(transient_periods=300, n_periods=40, samples_per_period=64)
    runs = [attractor_invariants(model, LINEAR_SPEED, perturbation_index=k, **kw) for k in range(3)]
    base = runs[0]
    assert base.status.ok and base.poincare_states.shape == (40, 2) and base.transient_periods == 300
    # the transient decays as exp(-c t / 2m) = exp(-0.05 * 300 T), T = 2 pi / 1.3: e^-72, so one point
    assert np.all(base.extent < 1e-9 * amp)
    # contact lost while x < -amp/2: a third of the time (+-2 samples per period of 64)
    assert base.contact_loss_fraction[0] == pytest.approx(1.0 / 3.0, abs=2.0 / 64)
    # run 1 was perturbed by at most 1e-6 of each coordinate's half-range after half the transient
    p = runs[1]
    assert p.perturbation_time_s == pytest.approx(150 * base.period_s) and np.any(p.perturbation != 0.0)
    # (the transient from rest moves x by at most ~2 amp, x_dot by ~2 amp * omega, omega = 1.3)
    assert np.all(np.abs(p.perturbation) <= 1e-6 * 3.0 * amp * LINEAR_SPEED)
    # ... and converges to the same point: the floor measures no chaotic scatter and says so
    floor = noise_floor(runs)
    assert floor.status.ok and not floor.decorrelated and "did not decorrelate" in floor.message
    assert np.all(floor.start_separation < DECORRELATED_MIN_SEPARATION)
    cmp = compare_invariants(runs[2], base, floor)
    assert not cmp.floor_decorrelated and "did not decorrelate" in cmp.message


def test_invariants_refuse_a_perturbation_without_a_transient():
    model = ForcedOscillator(force_amplitude=1.0)
    with pytest.raises(ValueError, match="transient_periods"):
        attractor_invariants(model, LINEAR_SPEED, transient_periods=1, n_periods=2, perturbation_index=1)
    with pytest.raises(ValueError, match="perturbation_rel"):
        attractor_invariants(model, LINEAR_SPEED, transient_periods=4, n_periods=2, perturbation_index=1,
                             perturbation_rel=0.0)


def test_invariants_refuse_a_forcing_without_a_period():
    with pytest.raises(AperiodicForcingError, match="no period"):
        attractor_invariants(ForcedOscillator(force_amplitude=1.0, periodic=False), LINEAR_SPEED, n_periods=2)


# --------------------------------------------------------------------------- the reference at a chaotic speed

PRESET = "empty-wagon-large-irregularity"


@pytest.mark.integration
def test_reference_at_a_chaotic_speed_perturbed_runs_agree_and_another_speed_does_not():
    """160 km/h is chaotic (Benettin lambda T ~ 2 per period, measured); 140 km/h is a stable orbit."""
    model = build_model("reference", load_preset(PRESET), "quarter", kinematics="exact")
    kw = dict(transient_periods=40, n_periods=150, samples_per_period=32)
    v = kmh_to_m_s(160.0)
    runs = [attractor_invariants(model, v, perturbation_index=k, **kw) for k in range(5)]
    floor = noise_floor(runs)
    assert floor.status.ok and floor.decorrelated, floor.message
    same = compare_invariants(attractor_invariants(model, v, perturbation_index=5, **kw), runs[0], floor)
    assert same.indistinguishable, [x.test for x in same.verdicts]
    other = compare_invariants(attractor_invariants(model, kmh_to_m_s(140.0), **kw), runs[0], floor)
    verdicts = {x.invariant: x for x in other.verdicts}
    assert verdicts["poincare_energy_distance"].verdict == VERDICT_DISTINGUISHABLE
    assert verdicts["contact_loss_fraction"].verdict == VERDICT_DISTINGUISHABLE
    assert not other.indistinguishable


# --------------------------------------------------------------------------- the runner


def test_invariants_runner_through_a_task():
    params = load_preset(PRESET)
    settings = InvariantsSettings(transient_periods=4, n_periods=3, samples_per_period=8, perturbation_index=2)
    task = Task(engine="reference", model="quarter", kinematics="exact", params=params,
                speed_m_s=kmh_to_m_s(160.0), analysis="invariants", settings=settings)
    out = task.runner()(task, None)
    inv = out.result
    assert isinstance(inv, AttractorInvariants) and inv.status.ok
    assert inv.poincare_states.shape == (3, 12) and inv.perturbation_index == 2
    assert inv.perturbation_rel == settings.perturbation_rel
    np.testing.assert_array_equal(out.end_state, inv.end_state)
    assert np.array_equal(coordinate_scales(inv.extent), coordinate_scales(half_ranges(inv.poincare_states)))
    with pytest.raises(ValueError, match="perturbation_rel"):
        InvariantsSettings(perturbation_rel=-1.0)



def test_the_study_compares_two_engines_statistics_in_the_references_floor(synthetic_floor, monkeypatch):
    """The metrics of the study, over a stand-in plan and store: an engine against the reference, and two engines
    under test against each other, each in the reference's 5-run floor; runs of one distribution pass both ways (the
    main job's report once stopped on the cross comparison, whose baseline is not the floor's run 0)."""
    import comparison.study.metrics as mt
    from comparison.study.config import REF_EXACT, Variant

    runs, _, floor, points, rng = synthetic_floor
    exudyn, mujoco = Variant("exudyn", "exact"), Variant("mujoco", "exact")
    store = {Planned(REF_EXACT, "invariants", 100.0): runs[0]}
    store.update({Planned(REF_EXACT, "invariants_floor", 100.0, k): runs[k] for k in range(1, 5)})
    store[Planned(exudyn, "invariants", 100.0)] = _synthetic(points(), 0.30 + 0.005 * rng.standard_normal(), 8)
    store[Planned(mujoco, "invariants", 100.0)] = _synthetic(points(), 0.30 + 0.005 * rng.standard_normal(), 9)
    plan = StandInPlan(store)
    read_from_dict(monkeypatch)
    engine = mt._statistics_metrics(plan, store, "c", "quarter", "engine:exudyn", exudyn, REF_EXACT)
    cross = mt._statistics_metrics(plan, store, "c", "quarter", "cross:exudyn:mujoco", exudyn, mujoco)
    for rows in (engine, cross):
        assert [r.verdict for r in rows] == [mt.PASS] * 3, [(r.name, r.detail) for r in rows]
        assert all("5-run noise floor" in r.name for r in rows)
    a, b = (store[Planned(v, "invariants", 100.0)] for v in (exudyn, mujoco))
    direct = compare_invariants(a, b, floor, baseline_is_floor_run=False)
    assert [r.value for r in cross] == [v.value for v in direct.verdicts]
