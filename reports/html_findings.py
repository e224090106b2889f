"""The report's "Findings about the engines" section: every script in ``findings/`` run once, its answer shown.

The scripts are the one list of the findings (``findings/README.md``): each prints, as its last line of output,
one JSON object that carries its ``engine``, the engine's version (``<engine>_version``, e.g. ``exudyn_version``),
its measured numbers, the finding and what the study does about it in words (``finding``, ``study_action``), and
whether it ``reproduces`` on the installed engine. The report only finds the scripts, so a finding about another
engine joins by adding its script; ``tests/test_findings.py`` reads the same folder and checks each answer.

Unlike the rest of the report, this section is not read from the result store: the scripts run when the report
is rendered, each in its own process with this Python (``sys.executable``) and a timeout, so their numbers are
this machine's and this engine version's. A script that fails, times out or prints no such line gives a row that
says so; it never stops the report. They run one after the other, before anything else of the report is
computed, because one of them times Exudyn: nothing else of the render runs beside it. Together they take a few
seconds (the section states it).
"""

from __future__ import annotations

import html
import json
import math
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

#: The repository's findings folder (next to the packages: the report runs from a checkout).
FINDINGS_DIR = Path(__file__).resolve().parents[1] / "findings"
#: Wall-clock limit of one script [s]: each takes a few seconds at most (findings/README.md), so a script that
#: runs this long is stuck, and its row says so.
TIMEOUT_S = 60.0
#: Keys every script's JSON line has besides its version and its numbers (the version's key is the engine's).
REQUIRED_KEYS = ("engine", "finding", "study_action", "reproduces")


@dataclass(frozen=True)
class FindingRun:
    """One script's run: its JSON answer, or why there is none.

    Attributes
    ----------
    script : str
        The script's path as the report shows it (``findings/<name>.py``).
    answer : dict
        Its JSON line (empty when it failed).
    error : str
        Why it failed ("" when it ran and answered).
    wall_s : float
        Wall time of its run [s].
    """

    script: str
    answer: dict = field(default_factory=dict)
    error: str = ""
    wall_s: float = math.nan

    @property
    def ok(self) -> bool:
        return not self.error

    @property
    def version(self) -> str:
        return str(self.answer.get(f"{str(self.answer.get('engine', '')).lower()}_version", "version not stated"))


def finding_scripts(folder: Path = FINDINGS_DIR) -> list[Path]:
    """The finding scripts in ``folder``, by name (``_``-prefixed modules are helpers, not findings)."""
    return sorted(p for p in folder.glob("*.py") if not p.name.startswith("_"))


def _shown(script: Path) -> str:
    return f"{script.parent.name}/{script.name}"


def _last_line_error(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[-1][:300] if lines else "no output"


def run_finding(script: Path, timeout_s: float = TIMEOUT_S) -> FindingRun:
    """Run one script and read its last line of output as the finding's JSON answer; never raises."""
    shown = _shown(script)
    start = time.perf_counter()
    try:
        done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=timeout_s,
                              check=False)
    except subprocess.TimeoutExpired:
        return FindingRun(shown, error=f"timed out after {timeout_s:g} s", wall_s=time.perf_counter() - start)
    except OSError as exc:
        return FindingRun(shown, error=f"could not be started: {exc}", wall_s=time.perf_counter() - start)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        return FindingRun(shown, error=f"exit status {done.returncode}: {_last_line_error(done.stderr)}", wall_s=wall)
    lines = done.stdout.strip().splitlines()
    try:
        answer = json.loads(lines[-1]) if lines else None
    except json.JSONDecodeError:
        answer = None
    if not isinstance(answer, dict):
        return FindingRun(shown, error=f"its last line of output is not a JSON object: {_last_line_error(done.stdout)}",
                          wall_s=wall)
    missing = [k for k in REQUIRED_KEYS if k not in answer]
    if missing:
        return FindingRun(shown, error=f"its JSON line lacks {', '.join(missing)}", wall_s=wall)
    if not isinstance(answer["reproduces"], bool):
        return FindingRun(shown, error=f"its reproduces is not true or false: {answer['reproduces']!r}", wall_s=wall)
    return FindingRun(shown, answer=answer, wall_s=wall)


def run_findings(folder: Path = FINDINGS_DIR, timeout_s: float = TIMEOUT_S) -> list[FindingRun]:
    """Every finding script of ``folder``, run one after the other (module docstring)."""
    return [run_finding(script, timeout_s) for script in finding_scripts(folder)]


def _measured(answer: dict, fmt: Callable[[float], str]) -> str:
    """The answer's numbers and other values, each number rounded with its exact value in ``data-value``."""
    skip = {*REQUIRED_KEYS, f"{str(answer['engine']).lower()}_version"}
    items = []
    for key, value in answer.items():
        if key in skip:
            continue
        if isinstance(value, bool) or value is None:  # as JSON writes them
            shown = json.dumps(value)
        elif isinstance(value, int | float):
            shown = (f'<span data-value="{html.escape(repr(float(value)))}">{html.escape(fmt(value))}</span>'
                     if isinstance(value, float) else html.escape(str(value)))
        else:
            shown = html.escape(str(value))
        items.append(f"<code>{html.escape(key)}</code> = {shown}")
    return "<td>" + "<br>".join(items) + "</td>"


def _row(run: FindingRun, td: Callable[..., str], fmt: Callable[[float], str]) -> str:
    script = f"<td><code>{html.escape(run.script)}</code> ({run.wall_s:.1f} s)</td>"
    if not run.ok:
        return (td("-") + td(f"The script gave no answer: {run.error}.") + td("-")
                + '<td class="not-evaluated" data-finding="failed">not evaluated: the script failed</td>'
                + td("-") + script)
    a = run.answer
    reproduces = a["reproduces"]
    verdict = (f'<td class="reproduced" data-finding="reproduces">yes: it still holds on {html.escape(run.version)}'
               "</td>" if reproduces else
               f'<td class="not-reproduced" data-finding="changed">no: it no longer holds on {html.escape(run.version)}'
               " (the engine changed: revisit the finding and what the study does)</td>")
    return (td(f"{a['engine']} {run.version}") + td(a["finding"]) + _measured(a, fmt) + verdict
            + td(a["study_action"]) + script)


def findings_body(runs: Sequence[FindingRun], td: Callable[..., str], table: Callable[..., str],
                  fmt: Callable[[float], str], folder: Path = FINDINGS_DIR) -> str:
    """The section's HTML from the scripts' runs (``td``, ``table`` and ``fmt`` are the report's helpers)."""
    if not folder.is_dir():
        return (f"<p>No findings folder next to the code ({html.escape(str(folder))}): this copy of the project "
                "has no finding scripts to run.</p>")
    if not runs:
        return "<p>The findings folder holds no finding script.</p>"
    n_failed = sum(not r.ok for r in runs)
    total = sum(r.wall_s for r in runs if math.isfinite(r.wall_s))
    body = ("<p>What this study found about the engines themselves, each as a script in <code>findings/</code> "
            "that reproduces it with only that engine and numpy (<code>findings/README.md</code>). Unlike the rest "
            "of the report, these rows are not read from the result store: each script ran when this report was "
            f"rendered, in its own process with this Python and a timeout of {TIMEOUT_S:g} s, and its row shows "
            "the numbers it measured and whether the finding still holds on the installed engine version. A "
            "finding that no longer holds means the engine changed, and what the study does about it must be "
            "revisited (<code>tests/test_findings.py</code> fails too). "
            f"{len(runs)} scripts, {total:.1f} s in all"
            + (f"; {n_failed} gave no answer" if n_failed else "") + ".</p>")
    header = ["engine", "finding", "measured", "reproduces on the installed version", "what the study does",
              "script (run time)"]
    return body + table(header, [_row(r, td, fmt) for r in runs], attrs=' id="findings-table"')
