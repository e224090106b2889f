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
