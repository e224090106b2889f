"""The report's "Findings about the engines" section on stand-in scripts: one row per script, and a script that
fails, hangs or answers badly gives a row saying so, never an exception (reports/html_findings.py).

The real scripts' rows in a rendered report are tests/test_report_html.py's; their answers, tests/test_findings.py's.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

import pytest

from reports.html import fmt, table, td
from reports.html_findings import finding_scripts, findings_body, run_finding, run_findings

#: Stand-ins run in subprocesses.
pytestmark = pytest.mark.integration

ANSWER = {"engine": "Stand-in", "stand-in_version": "0.1", "gap_m": 1.25e-3, "steps": 7, "flag": None,
          "finding": "A stand-in finding.", "study_action": "Nothing.", "reproduces": True}

STANDINS = {
    "a_holds.py": f"import json\nprint('chatter before the answer')\nprint(json.dumps({ANSWER!r}))\n",
    "b_changed.py": f"import json\nprint(json.dumps({ {**ANSWER, 'reproduces': False}!r}))\n",
    "c_raises.py": "raise RuntimeError('the engine is not installed')\n",
    "d_not_json.py": "print('no JSON here')\n",
    "e_lacks_keys.py": "import json\nprint(json.dumps({'engine': 'Stand-in', 'reproduces': True}))\n",
    "f_hangs.py": "import time\ntime.sleep(60)\n",
    "_helper.py": "raise AssertionError('a helper module is not a finding and must not run')\n",
}
FAILING = {"c_raises.py": "exit status 1: RuntimeError: the engine is not installed",
           "d_not_json.py": "its last line of output is not a JSON object: no JSON here",
           "e_lacks_keys.py": "its JSON line lacks finding, study_action",
           "f_hangs.py": "timed out after 2 s"}


@pytest.fixture(scope="module")
def standins(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("findings")
    for name, text in STANDINS.items():
        (folder / name).write_text(text, encoding="utf-8")
    return folder


def _rows(body: str) -> list[str]:
    table_html = re.search(r'<table id="findings-table">(.*?)</table>', body, re.S).group(1)
    return re.findall(r"<tr>(.*?)</tr>", table_html.split("<tbody>")[1], re.S)


def test_one_row_per_script_and_a_failing_script_gives_a_failure_row(standins: Path):
    runs = run_findings(standins, timeout_s=2.0)
    assert [r.script for r in runs] == [f"{standins.name}/{n}" for n in sorted(STANDINS) if not n.startswith("_")]
    body = findings_body(runs, td, table, fmt, folder=standins)
    rows = _rows(body)
    assert len(rows) == len(finding_scripts(standins)) == len(STANDINS) - 1
    by_script = {re.search(r"<code>[^<]*/([^<]+)</code>", r).group(1): r for r in rows}
    for name, why in FAILING.items():
        assert 'data-finding="failed"' in by_script[name], name
        assert html.escape(why) in by_script[name], (name, by_script[name])
    assert 'data-finding="reproduces"' in by_script["a_holds.py"]
    assert 'data-finding="changed"' in by_script["b_changed.py"]
    assert f"{len(FAILING)} gave no answer" in body


def test_a_row_shows_the_engine_its_version_and_every_number_measured(standins: Path):
    run = run_finding(standins / "a_holds.py")
    row = _rows(findings_body([run], td, table, fmt, folder=standins))[0]
    assert "<td>Stand-in 0.1</td>" in row and "A stand-in finding." in row and "Nothing." in row
    # the number rounded, with its exact value beside it; an integer and a null as the script wrote them
    assert f'<code>gap_m</code> = <span data-value="{float(ANSWER["gap_m"])!r}">{fmt(ANSWER["gap_m"])}</span>' in row
    assert "<code>steps</code> = 7" in row and "<code>flag</code> = null" in row
    assert "stand-in_version" not in row and "<code>reproduces</code>" not in row  # shown in their own columns


def test_no_findings_folder_says_so(tmp_path: Path):
    missing = tmp_path / "findings"
    assert "No findings folder" in findings_body(run_findings(missing), td, table, fmt, folder=missing)
