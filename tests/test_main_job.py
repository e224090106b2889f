"""The main job itself: ``wagon-study report`` on its embedded defaults, from an empty store (tens of minutes).

The tiny study (tests/test_report_html.py) runs the same code path on a small plan; this runs the plan the
README promises, so a default study that no longer computes, or a report that no longer renders from it,
is found before a user finds it.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from reports.cli import main


@pytest.mark.slow
def test_default_report_runs(tmp_path: Path):
    rc = main(["report", "--out", str(tmp_path), "--no-progress"])
    assert rc == 0
    assert (tmp_path / "index.html").stat().st_size > 0
