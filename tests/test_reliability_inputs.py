"""Issue 14, classes 5-7: inputs that would run forever are refused, failures end without a traceback,
and no impossible static equilibrium is reported as a success.

5. Input that would run forever or exhaust memory exits 2 with one line naming the field, before any
   computation (a too-low speed, too many speeds, repeated speeds, too many output rows, a
   renormalisation interval longer than the averaging).
6. A computation a user can make fail (Exudyn's static solver) exits 1 with one line; gravity 0 is bad input
   (no weight, no equilibrium on the rail): exit 2 naming the key.
7. A static "equilibrium" that does not carry the weight (or lies kilometres down) fails for both
   engines, and so does everything that starts from it.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from cli_helpers import one_error_line as one_line
from cli_helpers import run_cli

from comparison.pipeline.registry import build_model
from reference_ode.newton import newton
from reports import cli, cli_analyses
from reports.cli_common import MAX_SPEEDS, UsageError, parse_speed_range
from wagon import model as wagon_model
from wagon.model import (
    ComputationError,
    StaticEquilibrium,
    Status,
    check_static_equilibrium,
    static_wheel_load_n,
)
from wagon.parameters import load_preset, resolve_parameters

#: A Hertz coefficient this soft (rolling radius 1e-300 m) gave a "converged" equilibrium 1.8e15 m down
#: with 5e-18 N contact forces against meganewtons of weight (the adversarial report).
SOFT_CONTACT = ("--set", "wheelset.rolling_radius_m=1e-300")
#: Exudyn's static solver does not converge with this rolling radius.
EXUDYN_NO_CONVERGENCE = ("--engine", "exudyn", "--set", "wheelset.rolling_radius_m=1e300")
NO_GRAVITY = ("--set", "environment.gravity_m_per_s2=0")






# -- class 5: inputs that would run forever or exhaust memory ------------------------------------------

SWEEP = ["sweep", "--out", "unused-dir"]


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        # towards 0 km/h the forcing period d / V, and with it every run, grows without bound
        (["orbit", "--speed", "1e-9"], "speed: expected a speed in km/h in [1, 500]"),
        (["orbit", "--speed", "0.01"], "speed: expected a speed in km/h in [1, 500]"),
        (["lyapunov", "--speed", "0.01"], "speed: expected a speed in km/h in [1, 500]"),
        (["simulate", "--speed", "0.5", "--duration", "1"], "speed: expected a speed in km/h in [1, 500]"),
        ([*SWEEP, "--speeds", "0.01,100"], "speeds: expected a speed in km/h in [1, 500]"),
        ([*SWEEP, "--speeds", "0.01:100:10"], "speeds: expected a speed in km/h in [1, 500]"),
        # the number of speeds is checked before the list is built (the reported 40:300:1e-9 is the same
        # check; left out here because without it the test would exhaust the machine's memory)
        ([*SWEEP, "--speeds", "40:300:0.001"], f"speeds: expected at most {MAX_SPEEDS} speeds"),
        ([*SWEEP, "--speeds", "40:300:1e-320"], f"speeds: expected at most {MAX_SPEEDS} speeds"),
        # a repeated speed would be computed twice and duplicate every CSV row
        ([*SWEEP, "--speeds", "100,100"], "speeds: expected distinct speeds, got 100 repeated"),
        ([*SWEEP, "--speeds", "90,100,100.0"], "speeds: expected distinct speeds, got 100 repeated"),
        # simulate: the simulated time and the rows kept in memory are bounded
        (["simulate", "--duration", "1e9"], "duration: expected at most 100000 s"),
        (["simulate", "--duration", "1e4", "--dt-out", "1e-6"], "dt-out: expected at most 10000000 output rows"),
        (["simulate", "--duration", "1", "--dt-out", "1e-320"], "dt-out: expected at most 10000000 output rows"),
        # the average runs over whole renormalisation intervals: 50 periods would run instead of 10
        (
            ["lyapunov", "--speed", "100", "--periods", "10", "--renorm-periods", "50"],
            "renorm-periods: expected at most --periods (10)",
        ),
    ],
)
def test_endless_or_huge_input_exits_2_before_computing(capsys, no_compute, argv, field):
    code, out, err = run_cli(capsys, *argv)
    assert code == 2
    assert field in one_line(err)
    assert out == ""


def test_speed_parser_limits_are_shared_by_every_command():
    """``parse_speed_range`` (sweep, compare) enforces the same speed range, count and distinctness."""
    assert parse_speed_range("1:3:1") == [1.0, 2.0, 3.0]
    assert parse_speed_range("500") == [500.0]
    n = MAX_SPEEDS - 1
    assert len(parse_speed_range(f"1:{1 + n * 0.01:.2f}:0.01")) == MAX_SPEEDS  # the cap itself is accepted
    for text in ("0.99", f"1:{1 + MAX_SPEEDS * 0.01:.2f}:0.01", "60,60", ",".join(["100"] * 2)):
        with pytest.raises(UsageError):
            parse_speed_range(text)


# -- class 6: a failed computation exits 1 with one line, never a traceback -------------------------------


@pytest.mark.parametrize(
    ("argv", "reason"),
    [
        (["static", *EXUDYN_NO_CONVERGENCE], "Exudyn's static solver did not converge"),
        (["modes", *EXUDYN_NO_CONVERGENCE], "Exudyn's static solver did not converge"),
    ],
)
def test_failed_static_solution_exits_1_with_one_line(capsys, argv, reason):
    code, out, err = run_cli(capsys, *argv)
    assert code == 1
    line = one_line(err)
    assert line.startswith(f"wagon-study {argv[0]}: error: static equilibrium: ") and reason in line
    assert out == ""


@pytest.mark.integration
def test_computation_error_is_exit_1_without_traceback_in_a_real_process():
    res = subprocess.run(
        [sys.executable, "-m", "reports.cli", "static", *EXUDYN_NO_CONVERGENCE], capture_output=True, text=True,
        timeout=300,
    )
    assert res.returncode == 1
    assert "Traceback" not in res.stderr
    assert "static equilibrium: Exudyn's static solver did not converge" in one_line(res.stderr)


@pytest.mark.parametrize("command", ["static", "modes", "simulate"])
@pytest.mark.parametrize("engine", ["reference", "exudyn"])
def test_zero_gravity_is_bad_input(capsys, command, engine):
    code, out, err = run_cli(capsys, command, "--engine", engine, *NO_GRAVITY)
    assert code == 2 and out == ""
    assert one_line(err) == (f"wagon-study {command}: error: environment.gravity_m_per_s2: expected a positive "
                             "number (m/s^2), got 0.0")


def test_any_computation_error_becomes_exit_1(capsys, monkeypatch):
    """The safety net of ``main``: a ``ComputationError`` from anywhere in a command is one line, exit 1."""

    def failing_build(*args, **kwargs):
        raise ComputationError("stand-in failure")

    monkeypatch.setattr(cli, "build_model", failing_build)
    code, _, err = run_cli(capsys, "modes")
    assert code == 1 and one_line(err) == "wagon-study modes: error: stand-in failure"


def test_newton_refuses_a_zero_residual_scale():
    with pytest.raises(ValueError, match="scale"):
        newton(lambda x: x, lambda x: np.eye(1), np.ones(1), scale=0.0)


# -- class 7: no impossible equilibrium reported as a success ------------------------------------------


def _equilibrium(q, forces) -> StaticEquilibrium:
    return StaticEquilibrium(q=np.asarray(q, dtype=float), contact_forces=np.asarray(forces, dtype=float), residual=0.0)


PAPER = load_preset("paper")
W = static_wheel_load_n(PAPER)
Q_OK = [0.8, -0.011, 0.09, 0.0, 7e-4, 7e-4]  # the paper quarter equilibrium, rounded


@pytest.mark.parametrize(
    ("q", "forces", "reason"),
    [
        (Q_OK, [W, W], None),
        (Q_OK, [W * (1 + 1e-7), W], None),  # within STATIC_BALANCE_TOL
        (Q_OK, [5e-18, 5e-18], "contact forces sum to"),  # the adversarial report's forces
        (Q_OK, [1.5 * W, 0.7 * W], "contact forces sum to"),  # all wheels loaded, weight not balanced
        (Q_OK, [2 * W, 0.0], "wheel(s) [2] carry no load"),  # the sum balances, a wheel is lifted
        ([3.6e15, -0.011, 0.09, 0.0, 7e-4, 7e-4], [W, W], "carbody_z = 3.6e+15 m is beyond the bound"),
        ([0.8, 0.6, 0.09, 0.0, 7e-4, 7e-4], [W, W], "carbody_pitch = 0.6 rad is beyond the bound"),
        ([np.nan, -0.011, 0.09, 0.0, 7e-4, 7e-4], [W, W], "not finite"),
    ],
)
def test_plausibility_check_of_a_static_equilibrium(q, forces, reason):
    eq = check_static_equilibrium(_equilibrium(q, forces), PAPER, "quarter")
    if reason is None:
        assert eq.status is Status.SUCCESS and eq.message == ""
        np.testing.assert_array_equal(eq.state(), np.concatenate([q, np.zeros(6)]))
    else:
        assert eq.status is Status.SOLVER_FAILURE and reason in eq.message
        with pytest.raises(ComputationError, match="static equilibrium: the solver's answer is not an equilibrium"):
            eq.state()


def test_static_wheel_load_is_what_both_engines_find():
    """The statics split the check relies on (docs/model.md §3.4): every wheel carries g (m1/4 + m2/2 + m_w)."""
    params = load_preset("empty-wagon")
    w = static_wheel_load_n(params)
    for engine, model in (("reference", "quarter"), ("reference", "half"), ("exudyn", "quarter")):
        eq = build_model(engine, params, model).static_equilibrium()
        assert eq.status is Status.SUCCESS
        np.testing.assert_allclose(eq.contact_forces, w, rtol=1e-9)


@pytest.mark.parametrize("engine", ["reference", "exudyn"])
def test_both_engines_apply_the_shared_check(monkeypatch, engine):
    """With a bound every real equilibrium exceeds, both engines report failure: one check, not two copies."""
    monkeypatch.setattr(wagon_model, "STATIC_DISPLACEMENT_BOUND_M", 1e-6)
    eq = build_model(engine, load_preset("paper"), "quarter").static_equilibrium()
    assert eq.status is Status.SOLVER_FAILURE and "carbody_z" in eq.message and "1e-06 m" in eq.message


def test_soft_contact_equilibrium_is_a_failure_not_a_result():
    params = resolve_parameters("paper", None, ("wheelset.rolling_radius_m=1e-300",))
    eq = build_model("reference", params, "quarter").static_equilibrium()
    # the contact stiffness ~ sqrt(R) is nothing beside the suspension's: the start stiffness is singular to
    # round-off, refused by its condition number (LAPACK's zero pivot, or a huge step, depends on the BLAS kernel)
    assert eq.status is Status.SOLVER_FAILURE
    assert eq.message.startswith("the stiffness that holds the wagon is singular to round-off"), eq.message
    with pytest.raises(ComputationError):
        eq.state()
    with pytest.raises(ComputationError):
        build_model("reference", params, "quarter").linear_modes()  # was f = 0 Hz, zeta = -1
    exu_eq = build_model("exudyn", params, "quarter").static_equilibrium()
    assert exu_eq.status is Status.SOLVER_FAILURE and exu_eq.message


@pytest.mark.parametrize(
    "argv",
    [
        ["static"],
        ["modes"],
        ["simulate", "--speed", "100", "--duration", "0.01"],
        ["orbit", "--speed", "100", "--transient-periods", "1"],
        ["lyapunov", "--speed", "100", "--transient-periods", "1", "--periods", "2"],
    ],
)
def test_commands_from_an_impossible_equilibrium_exit_1(capsys, tmp_path, argv):
    if argv[0] == "simulate":
        argv = [*argv, "--out", str(tmp_path / "run.csv")]
    code, out, err = run_cli(capsys, *argv, *SOFT_CONTACT)
    assert code == 1
    line = one_line(err)
    assert line.startswith(f"wagon-study {argv[0]}: error: static equilibrium: the stiffness that holds the wagon is "
                           "singular to round-off")
    assert out == "" and not (tmp_path / "run.csv").exists()


def test_sweep_from_an_impossible_equilibrium_exits_1_before_any_task(capsys, monkeypatch, tmp_path):
    def forbidden(*args, **kwargs):
        raise AssertionError("the sweep ran its tasks from a failed equilibrium")

    monkeypatch.setattr(cli_analyses, "run_tasks", forbidden)
    out_dir = tmp_path / "sweep"
    argv = ["sweep", "--speeds", "90,100", "--samples", "2", "--transient-periods", "1", "--workers", "1"]
    code, out, err = run_cli(capsys, *argv, "--out", str(out_dir), "--no-progress", *SOFT_CONTACT)
    assert code == 1 and "static equilibrium: " in one_line(err)
    assert out == "" and not (out_dir / "poincare.csv").exists()


@pytest.mark.parametrize("command", [["orbit", "--speed", "100"],
                                     ["sweep", "--speeds", "100", "--out", "unused-dir"],
                                     ["compare", "--speeds", "100", "--out", "unused-dir"]])
def test_a_track_the_engines_cannot_run_is_bad_input(capsys, no_compute, command, tmp_path, monkeypatch):
    # both engines read the random track now (static, simulate and ride run on it), but it has no period: the
    # periodic analyses (shooting, Floquet, stroboscopic sampling) refuse it, exit 2 before computing
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(capsys, *command, "--set", "track.kind=random")
    assert code == 2 and "track.kind:" in one_line(err)
    assert not (tmp_path / "unused-dir").exists()
