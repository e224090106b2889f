"""Known-answer tests of the railway criteria (comparison/dynamics/criteria.py, issue 11 design §1.8)."""

import math

import numpy as np
import pytest
import scipy.signal

from comparison.dynamics import criteria
from wagon.layout import Observables
from wagon.parameters import load_preset

FS_HZ = 1000.0  # the engines' output rate (simulate --dt-out 0.001)

#: ISO 8041-1:2017 Annex B, Table B.1: design-goal Wb weighting factors (4 significant figures) at the true
#: one-third-octave band centres f = 10^(n/10) Hz, as (n, factor). Transcribed from the table as printed in the
#: phonometry project's reference data (github.com/jmrplens/phonometry, tests/reference_data/vibration.py,
#: ISO8041_1_ANNEX_B_FACTORS["Wb"]); every band n = -10 (0.1 Hz) to 26 (398 Hz).
ISO8041_WB_TABLE_B1 = (
    (-10, 0.02494), (-9, 0.03941), (-8, 0.06198), (-7, 0.09645), (-6, 0.1464), (-5, 0.2113), (-4, 0.2800),
    (-3, 0.3347), (-2, 0.3666), (-1, 0.3808), (0, 0.3853), (1, 0.3864), (2, 0.3916), (3, 0.4168), (4, 0.4960),
    (5, 0.6653), (6, 0.8850), (7, 1.026), (8, 1.054), (9, 1.026), (10, 0.9745), (11, 0.9042), (12, 0.8144),
    (13, 0.7088), (14, 0.5973), (15, 0.4906), (16, 0.3950), (17, 0.3118), (18, 0.2389), (19, 0.1734),
    (20, 0.1154), (21, 0.06929), (22, 0.03818), (23, 0.01999), (24, 0.01020), (25, 0.005154), (26, 0.002591),
)  # fmt: skip

#: ISO 8041-1 Table 1: Wb at its reference frequency 100 rad/s (15.915 Hz) is 0.8126 (also listed by ZETLAB's
#: "Frequency weighting functions" page, zetlab.com/en/shop/virtual-devices/frequency-weighting-functions).
ISO8041_WB_REFERENCE = (100.0 / (2.0 * math.pi), 0.8126)


def _half_unit_of_4th_figure(value: float) -> float:
    return 0.5 * 10.0 ** (math.floor(math.log10(value)) - 3)


# -- Sperling -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("f_hz", [0.6, 1.0, 3.33, 4.0, 8.0, 16.0, 25.0])
def test_sperling_sinusoid_gives_a_b_to_the_0_3(f_hz):
    """A pure sinusoid of peak a: Wz = (a B(f))^0.3 with a in cm/s², by both paths."""
    peak = 0.3  # m/s² = 30 cm/s²
    expected = (peak * criteria.CM_PER_M * float(criteria.sperling_weighting(f_hz))) ** 0.3
    assert criteria.sperling_wz_harmonics([f_hz], [peak]) == pytest.approx(expected, rel=1e-12)
    t = np.arange(0.0, 120.0, 1.0 / FS_HZ)
    record = peak * np.sin(2.0 * np.pi * f_hz * t + 0.3)
    wz = criteria.sperling_wz(record, FS_HZ)
    assert wz == pytest.approx(expected, rel=criteria.SPERLING_WELCH_TOLERANCE)


def test_sperling_harmonics_add_mean_squares_and_drop_out_of_band():
    b1, b2 = criteria.sperling_weighting([2.0, 5.0])
    wz = criteria.sperling_wz_harmonics([2.0, 5.0, 0.2, 40.0], [0.1, 0.2, 5.0, 5.0])
    assert wz == pytest.approx(((10.0 * b1) ** 2 + (20.0 * b2) ** 2) ** 0.15, rel=1e-12)
    # the record path agrees on the same two-harmonic motion (0.2 Hz and 40 Hz lie outside 0.5-30 Hz)
    t = np.arange(0.0, 120.0, 1.0 / FS_HZ)
    record = 0.1 * np.cos(2 * np.pi * 2.0 * t) + 0.2 * np.sin(2 * np.pi * 5.0 * t) + 5.0 * np.sin(2 * np.pi * 40.0 * t)
    assert criteria.sperling_wz(record, FS_HZ) == pytest.approx(wz, rel=criteria.SPERLING_WELCH_TOLERANCE)


def test_sperling_weighting_known_values():
    # B(f) -> 0.588 sqrt(1.911) f at low frequency; B(0) = 0
    assert float(criteria.sperling_weighting(0.0)) == 0.0
    f = 1e-3
    assert float(criteria.sperling_weighting(f)) == pytest.approx(0.588 * math.sqrt(1.911) * f, rel=1e-5)


def test_sperling_rejects_bad_input():
    with pytest.raises(ValueError, match="fs_hz"):
        criteria.sperling_wz(np.zeros(100), 50.0)
    with pytest.raises(ValueError, match="accel_m_s2"):
        criteria.sperling_wz(np.array([0.0, np.nan]), FS_HZ)
    with pytest.raises(ValueError, match="distinct"):
        criteria.sperling_wz_harmonics([2.0, 2.0], [0.1, 0.1])


# -- Wb ----------------------------------------------------------------------------------------------


def test_wb_reproduces_iso_8041_table_b1():
    """|Wb| equals every tabulated factor of ISO 8041-1 Table B.1 within its printed rounding."""
    for n, factor in ISO8041_WB_TABLE_B1:
        f = 10.0 ** (n / 10.0)
        got = float(criteria.wb_magnitude(f))
        assert abs(got - factor) <= _half_unit_of_4th_figure(factor) * (1 + 1e-9), (n, f, got, factor)
    f_ref, w_ref = ISO8041_WB_REFERENCE
    assert abs(float(criteria.wb_magnitude(f_ref)) - w_ref) <= _half_unit_of_4th_figure(w_ref)


@pytest.mark.parametrize("fs_hz", [400.0, 500.0, 800.0, 1000.0, 2000.0])
def test_wb_digital_filter_matches_analog_below_fs_over_10(fs_hz):
    top = min(fs_hz / 10.0, criteria.WB_DIGITAL_MAX_HZ)
    f = np.geomspace(0.1, top, 300)
    _, h = scipy.signal.sosfreqz(criteria.wb_digital_sos(fs_hz), worN=f, fs=fs_hz)
    error = np.max(np.abs(np.abs(h) / criteria.wb_magnitude(f) - 1.0))
    assert error < criteria.WB_DIGITAL_TOLERANCE


def test_wb_digital_filter_refuses_low_sampling_rate():
    with pytest.raises(ValueError, match="fs_hz: expected a sampling rate >= 400"):
        criteria.wb_digital_sos(200.0)


@pytest.mark.parametrize("f_hz", [1.0, 4.0, 8.0, 16.0])
def test_en12299_comfort_of_a_sinusoid(f_hz):
    """6 a_ZP95 of a steady sinusoid of peak a: every 5 s window has rms |Wb(f)| a/√2."""
    peak = 0.3
    t = np.arange(0.0, 65.0, 1.0 / FS_HZ)
    record = peak * np.sin(2.0 * np.pi * f_hz * t)
    expected = 6.0 * float(criteria.wb_magnitude(f_hz)) * peak / math.sqrt(2.0)
    # below 30 Hz at 1000 Hz the digital filter is within 0.14 % of |Wb|; the settled start-up adds < 1e-4
    assert criteria.en12299_comfort_z(record, FS_HZ) == pytest.approx(expected, rel=2e-3)


def test_en12299_takes_the_95th_percentile_of_5s_windows():
    # 20 windows after settling, rms doubling in the last one: P95 interpolates between the two largest
    t = np.arange(0.0, 105.0, 1.0 / FS_HZ)
    amplitude = np.where(t >= 100.0, 0.2, 0.1)
    record = amplitude * np.sin(2.0 * np.pi * 8.0 * t)
    w = float(criteria.wb_magnitude(8.0))
    low, high = w * 0.1 / math.sqrt(2.0), w * 0.2 / math.sqrt(2.0)
    expected = 6.0 * (low + 0.05 * (high - low))  # numpy's linear rank 0.95 * (20 - 1) = 18.05: 0.05 of the way
    assert criteria.en12299_comfort_z(record, FS_HZ) == pytest.approx(expected, rel=3e-3)


def test_en12299_needs_one_window_after_settling():
    with pytest.raises(ValueError, match="longer than 10 s"):
        criteria.en12299_comfort_z(np.zeros(int(9.0 * FS_HZ)), FS_HZ)


# -- wheel unloading ----------------------------------------------------------------------------------


def test_wheel_unloading_of_a_hand_made_force_history():
    q0 = 55.3e3
    forces = np.array([q0, 40.0e3, 22.12e3, 60.0e3, 150.0e3, q0, q0, q0])
    r = criteria.wheel_unloading(forces, q0)
    assert r.q_min_n == 22.12e3 and r.q_max_n == 150.0e3
    assert r.unloading == pytest.approx(0.6, rel=1e-12)  # (55.3 - 22.12) / 55.3
    assert not r.unloading_exceeds_limit
    assert r.max_force_limit_n == pytest.approx(145.3e3) and r.max_force_exceeds_limit
    assert r.fraction_out_of_contact == 0.0


def test_wheel_unloading_is_one_when_the_contact_opens():
    q0 = 1.0e5
    forces = np.array([q0, 0.5 * q0, 0.0, 0.0, 0.0, 0.8 * q0, q0, 1.2 * q0, q0, q0])
    r = criteria.wheel_unloading(forces, q0)
    assert r.unloading == 1.0 and r.q_min_n == 0.0
    assert r.unloading_exceeds_limit
    assert r.fraction_out_of_contact == pytest.approx(0.3)
    assert not r.max_force_exceeds_limit
    both = criteria.wheels_unloading(np.column_stack([forces, np.full(10, q0)]), q0)
    assert [w.unloading for w in both] == [1.0, 0.0]


def test_wheel_unloading_rejects_bad_input():
    with pytest.raises(ValueError, match="q0_n"):
        criteria.wheel_unloading(np.ones(3), 0.0)
    with pytest.raises(ValueError, match="forces_n"):
        criteria.wheel_unloading(np.array([]), 1.0)


# -- floor points -------------------------------------------------------------------------------------


def test_floor_points_use_the_secondary_lever_arm():
    for preset in ("paper", "paper-full-lever-arms"):
        params = load_preset(preset)
        points = criteria.floor_points(params)
        assert [p.name for p in points] == list(criteria.FLOOR_POINT_NAMES)
        l = params.secondary_lever_arm_m
        assert [p.s_m for p in points] == [-l, 0.0, l]
    assert criteria.floor_points(load_preset("paper"))[2].s_m == pytest.approx(4.10)


def test_floor_displacement_and_acceleration():
    t = np.linspace(0.0, 2.0, 20001)
    z = 0.01 * np.sin(3.0 * t)
    theta = 0.3 * np.sin(2.0 * t)  # large, so paper and exact differ
    s = -4.1
    paper = criteria.floor_displacement(z, theta, s, "paper")
    exact = criteria.floor_displacement(z, theta, s, "exact")
    assert np.allclose(paper, z + s * theta) and np.allclose(exact, z + s * np.sin(theta))
    dt = t[1] - t[0]
    for kin, disp in (("paper", paper), ("exact", exact)):
        acc = criteria.floor_acceleration(
            -0.09 * np.sin(3.0 * t), theta, 0.6 * np.cos(2.0 * t), -1.2 * np.sin(2.0 * t), s, kin
        )
        fd = (disp[2:] - 2 * disp[1:-1] + disp[:-2]) / dt**2
        assert np.max(np.abs(acc[1:-1] - fd)) < 1e-5
    with pytest.raises(ValueError, match="kinematics"):
        criteria.floor_displacement(z, theta, s, "small")


NAMES_Q = ("carbody_z", "carbody_pitch", "bogie_z", "bogie_pitch", "wheelset1_z", "wheelset2_z")
#: The quarter wagon's readings (its layout's): the floor is the car body's bounce and pitch.
READINGS = Observables("carbody_z", "carbody_pitch", "bogie_z")


def _periodic_motion(period_s: float, n: int, amp_z: float, amp_pitch: float, f_mult: int):
    """One period of a car body bouncing at harmonic ``f_mult`` and pitching at 2 * f_mult, other DOFs still."""
    t = period_s * np.arange(n) / n
    w = 2.0 * math.pi * f_mult / period_s
    q = np.zeros((n, len(NAMES_Q)))
    q[:, 0] = amp_z * np.cos(w * t)
    q[:, 1] = amp_pitch * np.sin(2.0 * w * t)
    return t, q, w


def test_orbit_criteria_from_harmonics_are_the_sinusoid_formula_at_each_floor_point():
    params = load_preset("paper")
    T, A, P = 0.5, 2.0e-3, 1.0e-4
    t, q, w = _periodic_motion(T, 400, A, P, 3)
    forces = np.column_stack([1e5 + 5e4 * np.cos(w * t), np.full(t.size, 2e5)])
    got = criteria.orbit_criteria(params, "paper", NAMES_Q, q, forces, np.array([1e5, 2e5]), T, readings=READINGS)
    for point, wz, comfort in zip(criteria.floor_points(params), got.sperling_wz, got.comfort_z_m_s2, strict=True):
        # paper kinematics: floor = z + s theta, two harmonics (f and 2f) of peak w^2 A and (2w)^2 s P
        f = np.array([w, 2.0 * w]) / (2.0 * math.pi)
        a = np.array([w**2 * A, (2.0 * w) ** 2 * abs(point.s_m) * P])
        expected = float(np.sum((criteria.sperling_weighting(f) * a * 100.0) ** 2)) ** 0.15
        assert wz == pytest.approx(expected, rel=1e-9)
        rms = math.sqrt(float(np.sum((criteria.wb_magnitude(f) * a) ** 2)) / 2.0)
        assert comfort == pytest.approx(6.0 * rms, rel=1e-9)
    assert got.unloading == pytest.approx([0.5, 0.0])
    assert got.max_unloading == pytest.approx(0.5)
    assert got.q_max_n == pytest.approx([1.5e5, 2e5])
    assert got.source == criteria.FROM_ORBIT and got.transient_s == 0.0 and got.record_s == T


def test_orbit_and_record_criteria_agree_on_a_long_periodic_record():
    params = load_preset("paper")
    T, A, P = 0.4, 1.0e-3, 2.0e-4
    _, q1, w = _periodic_motion(T, 400, A, P, 2)
    orbit = criteria.orbit_criteria(params, "exact", NAMES_Q, q1, np.full((400, 2), 1e5), np.full(2, 1e5), T,
                                    readings=READINGS)
    fs = FS_HZ
    t = np.arange(round(120.0 * fs)) / fs
    q = np.zeros((t.size, len(NAMES_Q)))
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    q[:, 0], qd[:, 0], qdd[:, 0] = A * np.cos(w * t), -A * w * np.sin(w * t), -A * w**2 * np.cos(w * t)
    q[:, 1], qd[:, 1], qdd[:, 1] = (P * np.sin(2 * w * t), 2 * w * P * np.cos(2 * w * t),
                                    -4 * w**2 * P * np.sin(2 * w * t))
    rec = criteria.record_criteria(params, "exact", NAMES_Q, q, qd, qdd, np.full((t.size, 2), 1e5), np.full(2, 1e5),
                                   fs, 10.0, readings=READINGS)
    # the exact floor motion (sin theta) has tiny extra harmonics; the Welch path its stated tolerance
    assert rec.sperling_wz == pytest.approx(orbit.sperling_wz, rel=2 * criteria.SPERLING_WELCH_TOLERANCE)
    assert rec.comfort_z_m_s2 == pytest.approx(orbit.comfort_z_m_s2, rel=0.03)
    assert rec.transient_s == 10.0 and rec.record_s == pytest.approx(120.0)


def test_criteria_round_trip_and_refuse_a_model_without_a_car_body():
    from comparison.dynamics.results import result_from_dict

    params = load_preset("paper")
    _, q, _ = _periodic_motion(0.5, 64, 1e-3, 0.0, 1)
    got = criteria.orbit_criteria(params, "paper", NAMES_Q, q, np.full((64, 2), 1e5), np.full(2, 1e5), 0.5,
                                  readings=READINGS)
    assert result_from_dict(got.to_dict()) == got
    with pytest.raises(ValueError, match="carbody_z"):
        criteria.orbit_criteria(params, "paper", ("x", "y"), q[:, :2], np.full((64, 2), 1e5), np.full(2, 1e5), 0.5,
                                readings=READINGS)
