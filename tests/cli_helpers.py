"""Running ``wagon-study`` in-process in a test: the one copy of the helpers every command-line test uses."""

from __future__ import annotations

from reports import cli


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    """``wagon-study ARGV`` in this process: (exit code, stdout, stderr)."""
    code = cli.main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def one_error_line(err: str) -> str:
    """The one line a refused or failed command prints (asserted to be one)."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]
