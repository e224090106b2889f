"""The critical speeds of the lateral presets (docs/analyses.md §11) and ``wagon-study hunting``.

The known-answer tests of the machinery are tests/test_autonomous.py (normal forms) and
tests/test_lateral_reference.py (Klingel, Hurwitz); here the composite analysis on the presets must tell a
consistent story: a subcritical Hopf point with its fold below it, stability changing there, stable hunting cycles
that strike the flange, trivial multipliers at 1 (the kinks are located), and ramp estimates below the fold that
approach it as the deceleration falls.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from cli_helpers import one_error_line, run_cli

from comparison.dynamics.hunting import HuntingSettings, critical_speeds
from reference_ode import build_model
from wagon.model import kmh_to_m_s
from wagon.parameters import load_preset


@pytest.mark.integration
def test_the_cooperrider_bogie_hunts_below_its_linear_critical_speed():
    params = load_preset("cooperrider")
    model = build_model(params, "bogie", kinematics="exact")
    check = kmh_to_m_s(170.0)
    result = critical_speeds(model, np.linspace(20.0, 100.0, 81), model.layout, HuntingSettings(check_speeds=(check,)))
    assert result.status.ok, result.message
    v_l, v_nl = result.linear_critical_speed, result.nonlinear_critical_speed
    # the Hopf point lies in the bracket the root locus found, the locus changes sign there
    locus = result.root_locus
    assert np.interp(v_l, locus.speeds, locus.max_real) == pytest.approx(0.0, abs=0.02)
    assert result.subcritical and v_nl < v_l
    fold = min(result.branch.folds, key=lambda f: f.speed)
    assert fold.stability_changed and fold.speed_error < 1e-5
    cycles = result.branch.cycles
    # every multiplier's matrix is good to the trivial one's accuracy (the flange's kinks are located)
    assert max(c.trivial_error for c in cycles) < 1e-7
    stable = [c for c in cycles if c.stable]
    assert stable and min(c.speed for c in stable) >= v_nl - 1e-6
    clearance = params.lateral.flange_clearance_m
    assert all(0.5 * c.peak_to_peak[0] > clearance for c in stable)  # the stable hunting cycles strike the flange
    ramps = sorted(result.ramps, key=lambda r: r.deceleration)
    assert [r.deceleration for r in ramps] == [0.1, 0.5]
    errors = [v_nl - r.critical_speed for r in ramps]
    assert all(r.status.ok and r.died for r in ramps)
    assert 0.0 < errors[0] < errors[1]  # a slow passage through the fold is delayed, less so the slower it is
    # bistability between the fold and the Hopf point: a small disturbance does not start hunting, a hunting start
    # keeps hunting; below the fold both come to rest
    small, hunting = result.attractors[0::2], result.attractors[1::2]
    inside = [i for i, a in enumerate(small) if v_nl < a.speed < v_l]
    assert inside
    for i in inside:
        assert 0.5 * small[i].peak_to_peak[0] < 0.1 * clearance
        assert hunting[i].kind == "periodic" and 0.5 * hunting[i].peak_to_peak[0] > clearance
    below = [i for i, a in enumerate(small) if a.speed < v_nl - 1.0]
    assert below and all(small[i].kind == hunting[i].kind == "equilibrium" for i in below)
    # the phase portrait is one period of a stable cycle that strikes the flange, closed on itself
    portrait = np.asarray(result.portrait_y)
    assert portrait.shape == (200, 12) and np.max(np.abs(portrait[:, 0])) > clearance
    np.testing.assert_allclose(portrait[-1], portrait[0], rtol=0, atol=1e-8)
    # the check cycle, located and stepped across the kinks (an engine's integrator): the same cycle to the period's
    # 1e-8, the stepped one's trivial multiplier off 1 by the kinks' first order (measured 7.6e-4 against 7e-11)
    (located,), (stepped,) = result.check_cycles, result.unlocated_check_cycles
    assert located.converged and stepped.converged and located.speed == stepped.speed == check
    assert located.monodromy_method == "tangent" and stepped.monodromy_method == "fd-central"
    # both start at the leading wheelset's peak: a stepped map's multipliers depend on where its steps start
    assert located.phase_condition == stepped.phase_condition == f"extremum:{model.state_names[0]}"
    assert abs(stepped.period_s - located.period_s) <= 1e-7 * located.period_s
    assert located.trivial_error < 1e-8 < 1e-5 < stepped.trivial_error


def test_a_speed_range_without_a_hopf_point_is_a_status():
    model = build_model(load_preset("cooperrider"), "bogie")
    result = critical_speeds(model, np.linspace(10.0, 30.0, 5), model.layout,
                             HuntingSettings(n_points=2, ramp_decelerations=(0.5,)))
    assert not result.status.ok and result.message.startswith("no Hopf point in 10-30 m/s")
    assert result.hopf is None and np.isnan(result.linear_critical_speed)
    assert np.all(np.asarray(result.root_locus.max_real) < 0.0)


def test_check_cycles_compare_by_the_same_integrator():
    """An engine without event location meets the reference's check cycles stepped across the kinks; two results
    by the same integrator meet their own; a located test against an unlocated baseline uses the test's stepped
    ones (docs/analyses.md §11.4)."""
    import dataclasses

    from comparison.study.metrics import _same_integrator_checks

    model = build_model(load_preset("cooperrider"), "bogie")
    none = critical_speeds(model, np.linspace(10.0, 30.0, 5), model.layout,
                           HuntingSettings(n_points=2, ramp_decelerations=(0.5,)))
    assert none.kinks_located  # the reference locates its kinks
    reference = dataclasses.replace(none, check_cycles=("located",), unlocated_check_cycles=("stepped",))
    engine = dataclasses.replace(none, kinks_located=False, check_cycles=("engine",), unlocated_check_cycles=())
    assert reference.check_cycles_by(True) == ("located",) and reference.check_cycles_by(False) == ("stepped",)
    assert engine.check_cycles_by(False) == ("engine",) and engine.check_cycles_by(True) is None
    assert _same_integrator_checks(engine, reference) == (("engine",), ("stepped",), False)
    assert _same_integrator_checks(reference, engine) == (("stepped",), ("engine",), False)
    assert _same_integrator_checks(reference, reference) == (("located",), ("located",), True)
    assert _same_integrator_checks(engine, engine) == (("engine",), ("engine",), False)


def test_the_supercritical_wheelset_has_v_nl_at_v_l(tmp_path, capsys):
    """The stiffly held single wheelset's Hopf point is supercritical: the branch leaves to higher speeds, V_NL = V_L;
    the command writes its locus and branch."""
    out = tmp_path / "w"
    code, stdout, _ = run_cli(capsys, "hunting", "--preset", "cooperrider-wheelset", "--model", "wheelset",
                              "--speeds", "500:560:5", "--points", "12", "--ramp", "0.5", "--json",
                              "--out", str(out))
    payload = json.loads(stdout)
    assert payload["subcritical"] is False
    assert payload["nonlinear_critical_speed_kmh"] == payload["linear_critical_speed_kmh"]
    assert 500.0 < payload["linear_critical_speed_kmh"] < 560.0
    with open(out / "branch.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == payload["branch_points"] >= 2
    speeds = [float(r["speed_kmh"]) for r in rows]
    assert speeds[0] == pytest.approx(payload["linear_critical_speed_kmh"], abs=0.01) and max(speeds) > speeds[0]
    with open(out / "root_locus.csv", newline="") as fh:
        assert len(list(csv.reader(fh))) == 1 + 13  # a header and the 13 speeds
    assert code in (0, 1)  # a ramp from a cycle of the short branch may not reach the clearance: a status


@pytest.mark.parametrize(("argv", "field"), [
    (["--model", "half"], "model: hunting is an analysis of the lateral kinds"),
    (["--speeds", "100:800:10"], "speeds: expected a speed in km/h in [1, 720]"),
    (["--speeds", "150"], "speeds: expected at least two speeds"),
    (["--ramp", "-0.5"], "ramp: expected a positive number"),
    (["--points", "1"], "points: expected an integer >= 2"),
    (["--preset", "paper"], "lateral: the bogie model needs a [lateral] section"),
])
def test_bad_input_is_refused_before_computing(argv, field, tmp_path, capsys, monkeypatch):
    import comparison.dynamics.hunting as hunting
    import reports.cli_hunting as cli_hunting

    def forbidden(*args, **kwargs):
        raise AssertionError("the analysis ran although the input was invalid")

    monkeypatch.setattr(hunting, "critical_speeds", forbidden)
    monkeypatch.setattr(cli_hunting, "critical_speeds", forbidden)
    base = ["hunting", "--preset", "cooperrider", "--out", str(tmp_path / "x")]
    code, _, err = run_cli(capsys, *[a for a in base if not (argv[0] == "--preset" and a in ("--preset",
                                                                                               "cooperrider"))],
                           *argv)
    assert code == 2
    assert field in one_error_line(err)


def test_orbit_shoots_a_lateral_cycle_with_the_period_as_an_unknown(capsys):
    """``orbit`` on the bogie above its critical speeds: the hunting cycle a 5 mm start settles on, its period an
    unknown, its trivial multiplier 1 and its others inside the unit circle; below V_NL the start comes to rest and
    there is no cycle to shoot (exit 1, one line)."""
    code, out, _ = run_cli(capsys, "orbit", "--preset", "cooperrider", "--model", "bogie", "--speed", "170",
                           "--json")
    payload = json.loads(out)
    assert code == 0 and payload["converged"] and payload["stable"]
    assert 0.3 < payload["period_s"] < 0.45 and payload["trivial_multiplier_error"] < 1e-8
    assert max(payload["floquet_multipliers_abs"]) < 1.0
    assert 0.5 * payload["peak_to_peak_mm"]["wheelset1_y"] > payload["flange_clearance_mm"]
    code, _, err = run_cli(capsys, "orbit", "--preset", "cooperrider", "--model", "bogie", "--speed", "120")
    assert code == 1 and one_error_line(err).startswith("wagon-study orbit: error: no cycle at 120 km/h")


@pytest.mark.parametrize("command", [["lyapunov", "--speed", "170"], ["sweep", "--speeds", "160:170:10", "--out", "s"]])
def test_forced_analyses_refuse_the_lateral_kinds_by_name(command, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(capsys, *command, "--preset", "cooperrider", "--model", "bogie")
    assert code == 2
    assert one_error_line(err).endswith("its cycles have the period as an unknown (wagon-study hunting, or orbit)")


def test_hunting_refuses_an_unknown_monodromy_before_computing(tmp_path, capsys):
    code, _, err = run_cli(capsys, "hunting", "--preset", "cooperrider", "--monodromy", "exact",
                           "--out", str(tmp_path / "x"))
    assert code == 2 and "monodromy: expected one of auto, tangent, fd-central, fd-forward" in one_error_line(err)
