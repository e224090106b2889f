"""Every ``wagon-study`` command the README shows is run, so a documented command cannot be broken.

The commands are read from the README itself: each ```` ```bash ```` block (a line may chain
commands with ``&&``) and each inline code span that starts with ``wagon-study``. Each must parse
exactly as written; then it runs in a fresh folder (``--out`` values are relative to it), with small
substitutes where the documented command is a long job: the main job ``report`` runs on the tiny
study (``--config tiny``: the same code path on one model and few speeds), ``compare`` on one speed
of the quarter model with ``--quick``. ``.venv/bin/python -m pytest`` itself is not run from here.
"""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest

from reports import cli

README = Path(__file__).resolve().parents[1] / "README.md"

#: subcommand -> option -> value used instead of the documented one, to keep the run to seconds
SUBSTITUTES: dict[str, dict[str, str]] = {
    # --config wins over --quick: both documented report commands become the one tiny run
    "report": {"--config": "tiny", "--quick": "", "--workers": "2"},
    "compare": {"--speeds": "100", "--models": "quarter", "--quick": "", "--workers": "2"},
}
#: Placeholders the README uses for a user's folder.
PLACEHOLDERS = {"DIR": "compare-out"}


def readme_commands(text: str) -> list[tuple[str, ...]]:
    """The argument lists (after ``wagon-study``) of every command in ``text``, in order, without repeats."""
    lines: list[str] = []
    for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
        lines.extend(block.splitlines())
    lines.extend(re.findall(r"`(wagon-study [^`]*)`", text))
    commands: list[tuple[str, ...]] = []
    for line in lines:
        for part in line.split("&&"):
            words = shlex.split(part)
            if words and Path(words[0]).name == "wagon-study":
                argv = tuple(PLACEHOLDERS.get(w, w) for w in words[1:])
                if argv not in commands:
                    commands.append(argv)
    return commands


def substituted(argv: tuple[str, ...]) -> list[str]:
    """``argv`` with the :data:`SUBSTITUTES` of its subcommand (options replaced or added)."""
    subs = SUBSTITUTES.get(argv[0], {})
    out: list[str] = []
    words = list(argv)
    i = 0
    while i < len(words):
        w = words[i]
        if w in subs:
            takes_value = i + 1 < len(words) and not words[i + 1].startswith("--")
            i += 2 if takes_value and subs[w] else 1
            continue
        out.append(w)
        i += 1
    for option, value in subs.items():
        out.extend([option, value] if value else [option])
    if argv[0] in ("report", "compare"):
        out.append("--no-progress")
    return out


COMMANDS = readme_commands(README.read_text(encoding="utf-8"))
#: What runs: each documented command with its substitutes, once. The report reads the tiny study computed
#: once per test run (integration tier); the default run has its fast variant (below).
RUNS = list(dict.fromkeys(tuple(substituted(argv)) for argv in COMMANDS))
REPORT_RUNS = [run for run in RUNS if run[0] == "report"]
OTHER_RUNS = [run for run in RUNS if run[0] != "report"]


def test_readme_shows_the_commands_this_test_runs():
    subcommands = {argv[0] for argv in COMMANDS}
    # the quick start's main job, the engine-vs-reference metrics and the Command line section
    assert {"report", "compare", "params", "static", "modes", "simulate"} <= subcommands, subcommands


@pytest.mark.parametrize("argv", COMMANDS, ids=lambda a: " ".join(a))
def test_readme_command_parses_as_written(argv):
    args = cli.build_parser().parse_args(list(argv))
    assert args.command == argv[0]


@pytest.fixture
def no_study(monkeypatch):
    """The report's study computes nothing (an empty store): parsing, output folder and rendering run."""
    from comparison.pipeline.sweep import run_tasks
    from reports import cli_report

    monkeypatch.setattr(cli_report, "run_study", lambda plan, store, **kw: run_tasks([], store, progress=False))


@pytest.mark.integration
@pytest.mark.parametrize("command", OTHER_RUNS, ids=lambda a: " ".join(a))
def test_readme_command_runs(command, tmp_path, monkeypatch, capsys):
    _run_and_check(list(command), tmp_path, monkeypatch, capsys)


@pytest.mark.integration
@pytest.mark.parametrize("command", REPORT_RUNS, ids=lambda a: " ".join(a))
def test_readme_report_runs(command, tmp_path, monkeypatch, capsys, tiny_report):
    """The documented report command, on the tiny study's folder computed once per run: it reuses every
    stored task and renders the report again (the study's computation is tests/test_report_html.py's)."""
    out = cli.build_parser().parse_args(list(command)).out
    shutil.copytree(tiny_report, tmp_path / out)
    _run_and_check(list(command), tmp_path, monkeypatch, capsys)


@pytest.mark.parametrize("command", REPORT_RUNS, ids=lambda a: " ".join(a))
def test_readme_report_runs_on_an_empty_study(command, tmp_path, monkeypatch, capsys, no_study):
    """The fast variant of :func:`test_readme_report_runs`: every step but the study's computation."""
    _run_and_check(list(command), tmp_path, monkeypatch, capsys)


def _run_and_check(command: list[str], tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    code = cli.main(command)
    captured = capsys.readouterr()
    assert code == 0, (command, captured.err[-2000:])
    assert "Traceback" not in captured.err
    args = cli.build_parser().parse_args(command)
    out = getattr(args, "out", None)
    if out is not None:
        target = tmp_path / out
        assert target.exists(), (command, out)
        if target.is_dir():
            assert (target / "wagon-study.json").exists()
        else:
            assert target.stat().st_size > 0
    else:
        assert captured.out.strip(), command
