"""Known-answer tests of the nonlinear-dynamics analyses on toy models (tests/toy_models.py)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.linalg
from toy_models import (
    ForcedOscillator,
    PeriodMapModel,
    logistic_jac,
    logistic_map,
    pitchfork_jac,
    pitchfork_map,
    rotation_jac,
    rotation_map,
)

from comparison.dynamics.bifurcation import brute_force
from comparison.dynamics.lyapunov import lyapunov_spectrum_tangent, mle_benettin, mle_from_orbit, mle_rosenstein
from comparison.dynamics.orbits import continue_orbits, shoot_orbit
from comparison.dynamics.regimes import classify_brute_force, classify_regime
from comparison.dynamics.results import result_from_dict
from comparison.dynamics.signals import amplitude_spectrum, compute_signals, contact_loss_fraction
from wagon.model import Model, TangentModel

# Damped linear oscillator m x'' + c x' + k x = F cos(Omega t): zeta*omega = c / (2 m) = 0.05.
LINEAR = ForcedOscillator(mass=1.0, damping=0.1, stiffness=1.0, force_amplitude=1.0)
#: Forcing angular frequency Omega = 2 pi V / d with d = 2 pi: Omega = V.
LINEAR_SPEED = 1.3
# Ueda's oscillator x'' + 0.05 x' + x^3 = 7.5 cos t: chaotic (Ueda, J. Stat. Phys. 20, 1979).
UEDA = ForcedOscillator(mass=1.0, damping=0.05, stiffness=0.0, cubic_stiffness=1.0, force_amplitude=7.5)
UEDA_START = np.array([3.0, 0.0])
#: RK4 with 256 steps per period at omega h <= 0.03: global relative error O((omega h)^4) ~ 3e-6 at worst.
RK4_TOL = 1e-5


def _system_matrix(m: ForcedOscillator) -> np.ndarray:
    return np.array([[0.0, 1.0], [-m.stiffness / m.mass, -m.damping / m.mass]])


def test_toys_implement_the_protocol():
    assert isinstance(LINEAR, Model) and isinstance(LINEAR, TangentModel)
    assert isinstance(PeriodMapModel(logistic_map, logistic_jac), TangentModel)


# --------------------------------------------------------------------------- orbits


@pytest.mark.parametrize("method", ["tangent", "fd-central", "fd-forward"])
def test_linear_floquet_multipliers_are_exp_lambda_T(method):
    orbit = shoot_orbit(LINEAR, LINEAR_SPEED, np.zeros(2), monodromy=method)
    T = 2.0 * math.pi / LINEAR_SPEED
    exact = np.linalg.eigvals(scipy.linalg.expm(_system_matrix(LINEAR) * T))
    assert orbit.converged and orbit.stable
    # Linear map: Newton with an exact Jacobian lands in one step; FD: forward-difference steps (one more to reach
    # round-off) and the polishing step with the last of them (comparison.dynamics.orbits._polish).
    assert orbit.iterations <= (1 if method == "tangent" else 3)
    # forward FD: round-off eps |P| / h with h = 1e-8 * 1e-3 (FD_MIN_SCALE) ~ 2e-5; others: RK4 error.
    tol = 1e-4 if method == "fd-forward" else RK4_TOL
    assert np.sort_complex(orbit.multipliers) == pytest.approx(np.sort_complex(exact), abs=tol)
    # Both multipliers have modulus exp(-zeta omega T): the orbit's exponent is -c/(2m).
    assert orbit.mle_per_s == pytest.approx(-0.05, rel=tol)
    # The periodic response amplitude is F / |k - m Omega^2 + i c Omega|.
    amp = 1.0 / abs(1.0 - LINEAR_SPEED**2 + 1j * 0.1 * LINEAR_SPEED)
    assert math.hypot(orbit.poincare_state[0], orbit.poincare_state[1] / LINEAR_SPEED) == pytest.approx(amp, rel=tol)


def test_logistic_period_doubling_located_at_r_3():
    model = PeriodMapModel(logistic_map, logistic_jac, rest_state=(0.3, 0.0))
    speed_tol = 1e-4
    branch = continue_orbits(model, np.linspace(2.5, 3.3, 9), speed_tol=speed_tol)
    assert all(o.converged for o in branch.orbits)
    (bif,) = branch.bifurcations
    assert bif.kind == "period_doubling"
    # Textbook: the fixed point 1 - 1/r has multiplier 2 - r, through -1 at r = 3.
    assert bif.speed_low <= 3.0 <= bif.speed_high
    assert bif.speed_high - bif.speed_low <= speed_tol
    # d mu / d r = -1, so the multiplier at the bracket end is within the bracket width of -1.
    assert bif.multiplier.real == pytest.approx(-1.0, abs=speed_tol)
    for o in branch.orbits:
        assert o.multipliers[0].real == pytest.approx(2.0 - o.speed, abs=1e-12)  # exact Jacobian, round-off


def test_logistic_period_two_branch_doubles_at_1_plus_sqrt6():
    model = PeriodMapModel(logistic_map, logistic_jac, rest_state=(0.3, 0.0))
    branch = continue_orbits(model, np.linspace(3.2, 3.5, 7), period_n=2, seed_transient_periods=200, speed_tol=1e-4)
    # Textbook 2-cycle multiplier 4 + 2r - r^2 (through -1 at r = 1 + sqrt 6).
    r = branch.orbits[0].speed
    # The second multiplier is the decoupled contraction MAP_DAMPING**2 = 0.25.
    expected = np.sort([4 + 2 * r - r * r, 0.25])
    assert np.sort(branch.orbits[0].multipliers.real) == pytest.approx(expected, abs=1e-10)
    (bif,) = branch.bifurcations
    assert bif.kind == "period_doubling" and bif.speed_low <= 1 + math.sqrt(6) <= bif.speed_high


def test_fold_and_neimark_sacker_are_classified():
    fold = continue_orbits(PeriodMapModel(pitchfork_map, pitchfork_jac, rest_state=(0.0, 0.0)), [0.8, 0.9, 1.1])
    (b,) = fold.bifurcations
    # x -> r x - x^3: multiplier r at x = 0, through +1 at r = 1.
    assert b.kind == "fold" and b.speed_low <= 1.0 <= b.speed_high
    ns = continue_orbits(PeriodMapModel(rotation_map, rotation_jac, rest_state=(0.0, 0.0)), [0.9, 1.05])
    (b,) = ns.bifurcations
    assert b.kind == "neimark_sacker" and b.speed_low <= 1.0 <= b.speed_high
    assert (b.n_outside_low, b.n_outside_high) == (0, 2)


def test_fd_and_tangent_monodromy_agree_on_duffing():
    duffing = ForcedOscillator(mass=1.0, damping=0.2, stiffness=1.0, cubic_stiffness=0.5, force_amplitude=0.3)
    a = shoot_orbit(duffing, 1.2, np.zeros(2), monodromy="tangent")
    b = shoot_orbit(duffing, 1.2, np.zeros(2), monodromy="fd-central")
    assert a.converged and b.converged
    assert b.poincare_state == pytest.approx(a.poincare_state, abs=1e-9)  # both converged to DEFAULT_TOL 1e-10
    # central FD truncation O(h^2) with h = 1e-6 * 1e-3, plus round-off eps / h ~ 2e-7
    assert b.monodromy == pytest.approx(a.monodromy, abs=1e-6)


# --------------------------------------------------------------------------- Lyapunov


def _linear_bound(total_time: float) -> float:
    """Finite-time exponent error of a linear system <= ln cond(V) / t (V: eigenvectors of A)."""
    _, V = np.linalg.eig(_system_matrix(LINEAR))
    return math.log(np.linalg.cond(V)) / total_time


def test_linear_mle_benettin_and_tangent_equal_minus_zeta_omega():
    T = 2.0 * math.pi / LINEAR_SPEED
    ben = mle_benettin(LINEAR, LINEAR_SPEED, transient_periods=10, n_periods=200)
    tan = lyapunov_spectrum_tangent(LINEAR, LINEAR_SPEED, transient_periods=10, n_periods=200)
    bound = _linear_bound(200 * T) + RK4_TOL * 0.05
    assert ben.mle_per_s == pytest.approx(-0.05, abs=bound)
    assert tan.mle_per_s == pytest.approx(-0.05, abs=bound)
    # Liouville: sum of the spectrum = mean trace of the Jacobian = -c/m (RK4 determinant error ~RK4_TOL).
    assert float(np.sum(tan.spectrum_per_s)) == pytest.approx(-0.1, rel=RK4_TOL)
    assert tan.spectrum_per_s == pytest.approx([-0.05, -0.05], abs=bound)
    # Each of the 8 blocks of 25 periods obeys the same bound over its own length, so does their spread.
    assert ben.uncertainty_per_s <= _linear_bound(25 * T)
    assert ben.running_per_s[-1] == pytest.approx(ben.mle_per_s)


def test_floquet_exponent_of_the_orbit():
    orbit = shoot_orbit(LINEAR, LINEAR_SPEED, np.zeros(2))
    res = mle_from_orbit(orbit)
    assert res.method == "floquet" and res.mle_per_s == pytest.approx(-0.05, rel=RK4_TOL)


def test_ueda_is_chaotic_by_both_methods_and_spectrum_sums_to_trace():
    ben = mle_benettin(UEDA, 1.0, UEDA_START, t0=0.0, transient_periods=50, n_periods=400)
    tan = lyapunov_spectrum_tangent(UEDA, 1.0, UEDA_START, t0=0.0, transient_periods=50, n_periods=400)
    assert ben.mle_per_s > 5 * ben.uncertainty_per_s > 0
    # Same trajectory, same direction seed: the two estimates share the limit (within 3 joint standard errors).
    joint = math.hypot(ben.uncertainty_per_s, tan.uncertainty_per_s)
    assert ben.mle_per_s == pytest.approx(tan.mle_per_s, abs=3 * joint)
    assert float(np.sum(tan.spectrum_per_s)) == pytest.approx(-0.05, rel=1e-3)  # trace = -c/m; RK4 + finite time
    bf = brute_force(UEDA, 1.0, UEDA_START, t0=0.0, transient_periods=50, n_samples=200, samples_per_period=8)
    regime = classify_brute_force(bf, ben)
    assert regime.regime == "chaotic" and regime.period == 0


def test_rosenstein_recovers_ln2_of_the_logistic_map():
    model = PeriodMapModel(logistic_map, logistic_jac, rest_state=(0.3, 0.0))
    res = mle_rosenstein(model, 4.0, "x", transient_periods=10, n_periods=1000, samples_per_period=1, dim=2)
    # r = 4: exponent ln 2 per iteration (Ulam-von Neumann conjugacy); T = 1 / 4 s. Rosenstein et al. (1993)
    # report errors of a few percent on this map at N = 1000: 5 %.
    assert res.mle_per_s * res.period_s == pytest.approx(math.log(2.0), rel=0.05)
    assert res.method == "rosenstein:x"


# --------------------------------------------------------------------------- brute force and regimes


@pytest.mark.parametrize(("r", "period"), [(2.8, 1), (3.2, 2), (3.5, 4), (3.83, 3)])
def test_logistic_brute_force_periods(r, period):
    model = PeriodMapModel(logistic_map, logistic_jac, rest_state=(0.3, 0.0))
    bf = brute_force(model, r, transient_periods=500, n_samples=60, samples_per_period=1)
    # Textbook windows: stable 1-, 2-, 4-cycles at 2.8, 3.2, 3.5 and the period-3 window at 3.83.
    assert classify_brute_force(bf).period == period
    assert bf.settled and bf.settled_period == period


def test_settled_mode_extends_the_transient_until_the_criterion_holds():
    model = PeriodMapModel(logistic_map, logistic_jac, rest_state=(0.3, 0.0))
    fixed = brute_force(model, 3.5, transient_periods=10, n_samples=40, samples_per_period=1, settle_tol=1e-10)
    settled = brute_force(
        model, 3.5, transient_periods=10, n_samples=40, samples_per_period=1, mode="settled",
        settle_tol=1e-10, settle_chunk_periods=20,
    )
    assert not fixed.settled and fixed.residual > 1e-10
    assert settled.settled and settled.residual < 1e-10 and settled.settled_period == 4
    assert settled.transient_periods > fixed.transient_periods
    # Forward sweep: the end state seeds the next speed as a section state.
    nxt = brute_force(model, 3.52, settled.end_state, transient_periods=200, n_samples=40, samples_per_period=1)
    assert nxt.settled_period == 4


def test_linear_brute_force_per_period_maximum():
    bf = brute_force(LINEAR, LINEAR_SPEED, transient_periods=200, n_samples=4, samples_per_period=64)
    amp = 1.0 / abs(1.0 - LINEAR_SPEED**2 + 1j * 0.1 * LINEAR_SPEED)
    # 64 samples of a cosine catch its peak within a factor cos(pi / 64); decay e^{-0.05 * 966 s} is gone.
    assert np.all(bf.period_max_rel_static[:, 0] <= amp * (1 + RK4_TOL))
    assert np.all(bf.period_max_rel_static[:, 0] >= amp * math.cos(math.pi / 64))
    assert bf.settled and bf.settled_period == 1


def _noisy(points: np.ndarray, rel: float, seed: int = 1) -> np.ndarray:
    return points + rel * np.random.default_rng(seed).standard_normal(points.shape)


@pytest.mark.parametrize("period", [1, 2, 3])
def test_clustering_finds_period_n(period):
    cycle = np.array([[0.0, 0.0], [1.0, 0.5], [0.3, -0.8]])[:period]
    pts = _noisy(np.tile(cycle, (30, 1)), 1e-5)
    # The motion's size is ~1 (the cycle's spread; for period 1, the orbit seen between sections):
    # noise 1e-5 << cluster radius 1e-2 * size.
    res = classify_regime(pts, ranges=np.ones(2))
    assert (res.regime, res.period) == ("periodic", period)


def test_quasi_periodic_and_unresolved():
    rho = (math.sqrt(5.0) - 1.0) / 2.0  # golden-mean rotation: never repeats
    n = np.arange(300)
    torus = np.column_stack([np.cos(2 * math.pi * rho * n), np.sin(2 * math.pi * rho * n)])
    assert classify_regime(torus, mle_per_s=0.0).regime == "quasi_periodic"
    assert classify_regime(torus).regime == "unresolved"  # no exponent: not decided
    assert classify_regime(torus, mle_per_s=0.5, mle_uncertainty_per_s=0.01).regime == "chaotic"
    assert classify_regime(torus, mle_per_s=-0.5).regime == "unresolved"


# --------------------------------------------------------------------------- signals


def test_spectrum_of_a_sine():
    dt, n = 0.01, 1000  # resolution 0.1 Hz
    t = dt * np.arange(n)
    f, a = amplitude_spectrum(0.2 + 0.7 * np.sin(2 * math.pi * 3.0 * t), dt)
    # on a bin with a rectangular window: exact to round-off
    assert a[np.argmin(abs(f - 3.0))] == pytest.approx(0.7, rel=1e-12)
    assert a[0] == pytest.approx(0.2, rel=1e-12)
    f, a = amplitude_spectrum(0.7 * np.sin(2 * math.pi * 3.04 * t), dt, window="hann")
    k = int(np.argmax(a))
    assert abs(f[k] - 3.04) <= 0.05  # half the resolution
    assert 0.7 * (1 - 0.151) <= a[k] <= 0.7  # Hann scalloping loss <= 1.42 dB (Harris 1978)


def test_contact_loss_fraction_of_a_clipped_sine():
    spp, periods = 1000, 5
    t = np.arange(spp * periods) / spp
    forces = np.maximum(0.0, 0.5 + np.sin(2 * math.pi * t))[:, None]
    # F0 + A sin < 0 for a fraction 1/2 - arcsin(F0/A)/pi = 1/3; +-1 sample per crossing, 2 per period.
    assert contact_loss_fraction(forces)[0] == pytest.approx(1.0 / 3.0, abs=2.0 / spp)


def test_signals_of_the_linear_oscillator():
    amp = 1.0 / abs(1.0 - LINEAR_SPEED**2 + 1j * 0.1 * LINEAR_SPEED)
    model = ForcedOscillator(mass=1.0, damping=0.1, stiffness=1.0, force_amplitude=1.0, contact_preload=amp / 2)
    sig = compute_signals(model, LINEAR_SPEED, transient_periods=200, n_periods=16, samples_per_period=64)
    k = int(np.argmin(abs(sig.frequencies_hz - LINEAR_SPEED / (2 * math.pi))))
    assert sig.resolution_hz == pytest.approx(1.0 / (16 * sig.period_s))
    assert sig.amplitude[k, 0] == pytest.approx(amp, rel=RK4_TOL)  # forcing frequency is on a bin
    assert sig.poincare_states.shape == (16, 2)
    assert np.ptp(sig.poincare_states[:, 0]) < 1e-8 * amp  # period-1: one Poincaré point
    # contact lost while x < -amp/2: a third of the time (+-2 samples per period of 64)
    assert sig.contact_loss_fraction[0] == pytest.approx(1.0 / 3.0, abs=2.0 / 64)


# --------------------------------------------------------------------------- results


def test_every_result_round_trips_through_json():
    model = PeriodMapModel(logistic_map, logistic_jac, rest_state=(0.3, 0.0))
    results = [
        continue_orbits(model, [2.9, 3.1]),
        shoot_orbit(model, 3.2, np.array([np.nan, 0.0])),  # failed: NaN/inf fields
        mle_benettin(LINEAR, LINEAR_SPEED, transient_periods=2, n_periods=16),
        lyapunov_spectrum_tangent(LINEAR, LINEAR_SPEED, transient_periods=2, n_periods=16),
        brute_force(model, 3.2, n_samples=8, samples_per_period=2),
        classify_regime(np.zeros((3, 2))),
        compute_signals(LINEAR, LINEAR_SPEED, transient_periods=2, n_periods=2, samples_per_period=8),
    ]
    for r in results:
        text = json.dumps(r.to_dict(), allow_nan=False)
        back = result_from_dict(json.loads(text))
        assert back == r and type(back) is type(r)
