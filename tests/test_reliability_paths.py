"""Files that are not ours: links, device nodes, FIFOs and other users' files are never written through.

As root, a run that follows a planted link or replaces a device node destroys what is outside its output
folder. Every case here uses a copy made in a temporary folder (``mknod`` of the null device's numbers,
``mkfifo``), never a real device. The store-shape, track and bound defects have their own modules; here
also the command-line conventions (``--version``, a closed pipe).
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from cli_helpers import one_error_line, run_cli

from reports import cli
from wagon.files import LOCK_NAME, FolderLock, OutputPathError, atomic_write_text, check_output_file

REPO = Path(__file__).resolve().parents[1]
VICTIM = "a file outside the output folder\n"
IS_ROOT = os.geteuid() == 0




@pytest.fixture
def victim(tmp_path) -> Path:
    path = tmp_path / "victim"
    path.write_text(VICTIM)
    return path


@pytest.fixture
def device_copy(tmp_path) -> Path:
    """A character device with the null device's numbers (1, 3), made here: needs root."""
    if not IS_ROOT:
        pytest.skip("mknod needs root")
    path = tmp_path / "fake_devnull"
    os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    return path


@pytest.fixture
def fifo(tmp_path) -> Path:
    path = tmp_path / "fifo_out"
    os.mkfifo(path)
    return path


# -- the folder lock -------------------------------------------------------------------------------


def test_a_lock_file_planted_as_a_link_is_refused_and_its_target_untouched(tmp_path, victim):
    folder = tmp_path / "out"
    folder.mkdir()
    (folder / LOCK_NAME).symlink_to(victim)
    with pytest.raises(OutputPathError, match="symbolic link"):
        FolderLock(folder)
    assert victim.read_text() == VICTIM


@pytest.mark.parametrize("plant", ["fifo", "device"])
def test_a_lock_file_that_is_not_a_regular_file_is_refused(tmp_path, plant):
    folder = tmp_path / "out"
    folder.mkdir()
    lock = folder / LOCK_NAME
    if plant == "fifo":
        os.mkfifo(lock)
    else:
        if not IS_ROOT:
            pytest.skip("mknod needs root")
        os.mknod(lock, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    with pytest.raises(OutputPathError, match="not a regular file"):
        FolderLock(folder)
    assert not stat.S_ISREG(os.lstat(lock).st_mode)  # left as it was


def test_sweep_into_a_folder_with_a_planted_lock_link_exits_2_and_truncates_nothing(
    tmp_path, victim, capsys, no_compute
):
    folder = tmp_path / "st2"
    folder.mkdir()
    (folder / LOCK_NAME).symlink_to(victim)
    code, _, err = run_cli(capsys, "sweep", "--speeds", "100", "--workers", "1", "--no-progress",
                           "--out", str(folder))
    assert code == 2
    assert one_error_line(err).startswith("wagon-study sweep: error: out: lock file")
    assert victim.read_text() == VICTIM


def test_lock_file_without_permission_is_one_line(tmp_path, monkeypatch):
    folder = tmp_path / "out"
    folder.mkdir()
    real_open = os.open

    def denied(path, flags, *args, **kwargs):
        if str(path).endswith(LOCK_NAME):
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", denied)
    with pytest.raises(OutputPathError, match=r"cannot be opened \(Permission denied\)"):
        FolderLock(folder)


# -- output files ----------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["device", "fifo", "link"])
def test_an_output_file_that_is_not_a_regular_file_is_refused(request, tmp_path, victim, kind):
    if kind == "link":
        target = tmp_path / "link.csv"
        target.symlink_to(victim)
    else:
        target = request.getfixturevalue("device_copy" if kind == "device" else "fifo")
    before = os.lstat(target)
    with pytest.raises(OutputPathError, match="symbolic link|not a regular file"):
        check_output_file(target)
    after = os.lstat(target)
    assert (after.st_mode, after.st_ino, after.st_rdev) == (before.st_mode, before.st_ino, before.st_rdev)
    assert victim.read_text() == VICTIM


def test_the_atomic_write_refuses_a_device_that_appeared_after_the_check(device_copy):
    with pytest.raises(OutputPathError, match="not a regular file"):
        atomic_write_text(device_copy, "data\n")
    assert stat.S_ISCHR(os.lstat(device_copy).st_mode)
    assert not [p for p in device_copy.parent.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.parametrize("command", [["track", "--length", "200"], ["simulate", "--duration", "0.5"]])
def test_track_and_simulate_refuse_a_device_node_before_computing(device_copy, capsys, no_compute, command):
    code, _, err = run_cli(capsys, *command, "--out", str(device_copy))
    assert code == 2
    assert "not a regular file" in one_error_line(err)
    assert stat.S_ISCHR(os.lstat(device_copy).st_mode)


def test_simulate_refuses_a_fifo_before_computing(fifo, capsys, no_compute):
    code, _, err = run_cli(capsys, "simulate", "--duration", "0.5", "--out", str(fifo))
    assert code == 2 and "not a regular file" in one_error_line(err)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_dash_is_refused_not_written_as_a_file(tmp_path, capsys, monkeypatch, no_compute):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(capsys, "track", "--length", "200", "--out", "-")
    assert code == 2 and "standard output" in one_error_line(err)
    assert not (tmp_path / "-").exists()


def test_a_name_too_long_for_the_file_system_is_one_line_before_computing(tmp_path, capsys, no_compute):
    code, _, err = run_cli(capsys, "track", "--length", "200", "--out", str(tmp_path / ("x" * 300 + ".csv")))
    assert code == 2 and "too long" in one_error_line(err)


def test_a_store_folder_replaced_by_a_file_is_one_line(tmp_path, capsys, no_compute):
    folder = tmp_path / "st3"
    folder.mkdir()
    (folder / "results").write_text("hi\n")
    code, _, err = run_cli(capsys, "sweep", "--speeds", "100", "--workers", "1", "--no-progress", "--force",
                           "--out", str(folder))
    assert code == 2 and "is not a folder" in one_error_line(err)


@pytest.mark.skipif(not IS_ROOT, reason="needs root to give a file to another user")
def test_another_users_file_in_a_sticky_folder_is_refused_before_computing(tmp_path, monkeypatch):
    """As a user who owns neither the file nor the sticky folder, the final rename would fail (EPERM)."""
    sticky = tmp_path / "sticky"
    sticky.mkdir()
    sticky.chmod(0o1777)
    theirs = sticky / "t.csv"
    theirs.write_text("root\n")
    os.chown(theirs, 65534, 65534)
    monkeypatch.setattr(os, "geteuid", lambda: 1000)  # neither the file's (65534) nor the folder's owner (0)
    with pytest.raises(OutputPathError, match="belongs to another user in a sticky folder"):
        check_output_file(theirs)
    monkeypatch.setattr(os, "geteuid", lambda: 65534)  # the file's owner may replace it
    assert check_output_file(theirs) == theirs


# -- command-line conventions ----------------------------------------------------------------------


def test_version_is_printed(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.startswith("wagon-study ")


def test_a_closed_pipe_ends_quietly():
    """``params --list | head -1``: the reader leaves early; no traceback, the SIGPIPE status."""
    proc = subprocess.Popen([sys.executable, "-m", "reports.cli", "params", "--json"], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader goes away before reading: every write of the command meets a closed pipe
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == cli.EXIT_BROKEN_PIPE
    assert "Traceback" not in err and "BrokenPipe" not in err


def test_an_output_replaced_by_a_link_while_the_command_runs_is_one_line(tmp_path, victim, capsys, monkeypatch):
    """Checked before computing, the output is a plain new file; a link planted before the write is refused then."""
    from reports import cli as cli_module

    out = tmp_path / "t.csv"
    real = cli_module.atomic_open_text

    def plant_then_open(path, **kwargs):
        Path(path).symlink_to(victim)  # as an attacker would, between the check and the write
        return real(path, **kwargs)

    monkeypatch.setattr(cli_module, "atomic_open_text", plant_then_open)
    code, _, err = run_cli(capsys, "simulate", "--duration", "0.1", "--out", str(out))
    assert code == 2 and "is a symbolic link" in one_error_line(err)
    assert victim.read_text() == VICTIM
