"""Each engine finding under findings/ still reproduces with the installed engine (findings/README.md).

A script that stops reproducing means the engine changed: the finding, and what the study does about it, must
then be revisited, which is why this test fails rather than skips.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from reports.html_findings import FINDINGS_DIR, finding_scripts, run_finding

FINDINGS = Path(__file__).resolve().parents[1] / "findings"


def _run(script: str, *args: str) -> dict:
    done = subprocess.run([sys.executable, str(FINDINGS / script), *args], capture_output=True, text=True,
                          timeout=300, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.integration
def test_exudyn_holds_a_coordinate_constraint_only_at_the_end_of_a_step():
    plain = _run("exudyn_constraint_at_stages.py")
    assert plain["reproduces"], plain
    assert plain["x_after"] == 0.0  # the constraint holds where the step ends
    held = _run("exudyn_constraint_at_stages.py", "--held-mass", "1e30")
    assert not held["reproduces"] and held["difference"] <= held["round_off"], held  # the study's workaround


@pytest.mark.integration
def test_exudyn_eliminates_a_constraint_as_if_the_mass_matrix_did_not_couple_it():
    found = _run("exudyn_constraint_coupled_mass.py")
    assert found["reproduces"] and found["step_agrees_with"] == "eliminated", found
    assert 1e-4 < found["roll_error"] < 1e-1  # a real error, not round-off, and not a different law


@pytest.mark.integration
def test_a_connector_on_an_exudyn_kinematic_tree_marker_costs_several_times_one_on_a_rigid_body():
    found = _run("exudyn_kinematic_tree_marker_cost.py")
    assert found["state_difference"] < 1e-9, found  # the two builds did the same work
    assert found["reproduces"] and found["ratio"] > 3.0, found
    assert found["tree_us_per_connector_step"] > found["rigid_us_per_connector_step"] > 0.0, found


@pytest.mark.integration
def test_exudyn_solves_ending_off_the_step_grid_move_every_later_step():
    stretched = _run("exudyn_offgrid_sampling.py")
    assert stretched["reproduces"], stretched
    # Exudyn takes a whole number of equal steps: a fractional count is refused, and the steps that reach the
    # samples are shorter than h and off its grid
    assert stretched["fractional_steps_refused"], stretched
    assert stretched["sampled_step_s"] < stretched["step_s"] and stretched["grid_offset"] > 0.01, stretched
    assert 0.0 < stretched["contact_open_fraction"] < 1.0, stretched  # the contact opens and closes
    # the kink where the contact opens, not a sensitive motion, makes the difference large
    assert stretched["difference_one_sided"] > 1e3 * stretched["difference_two_sided"], stretched
    assert stretched["perturbation_growth"] < 100.0, stretched
    partial = _run("exudyn_offgrid_sampling.py", "--partial-steps")  # the study's sampling
    assert not partial["reproduces"] and partial["grid_offset"] < 1e-9, partial
    assert max(partial["difference_one_sided"], partial["difference_two_sided"]) < 1e-12, partial


@pytest.mark.integration
@pytest.mark.parametrize("script", finding_scripts(), ids=lambda p: p.name)
def test_every_finding_answers_as_the_report_reads_it_and_still_reproduces(script: Path):
    """Each script's JSON line carries what the report shows (reports/html_findings.py reads the same folder), so
    a finding about any engine joins the tests and the report by adding its script alone."""
    assert script.parent == FINDINGS_DIR == FINDINGS
    run = run_finding(script)
    assert run.ok, run.error
    answer = run.answer
    assert f"{answer['engine'].lower()}_version" in answer, answer
    assert answer["finding"].strip() and answer["study_action"].strip(), answer
    assert answer["reproduces"] is True, answer  # on the installed engine; a change must be revisited
