"""Output files that a reader never sees half-written, and checks of output paths before any computation.

Every file the project writes (CSV, HTML, JSON, result-store entries) goes
through :func:`atomic_open` and its two shorthands: the data is written to a
temporary file in the target's own folder (``os.replace`` is atomic only
within one file system), flushed to disk, then renamed over the target. An
interrupted or failed write therefore leaves the previous file untouched and
no temporary file behind (a SIGKILL can leave one, hidden, named
``.<name>.<pid>.<hex>.tmp``; it is never mistaken for the target).

:class:`FolderLock` is an exclusive, non-blocking ``flock`` on a lock file in
an output folder, so two runs cannot write one folder at once.
:func:`check_output_file` and :func:`check_output_folder` say, before any
computation, why a path cannot be written (:class:`OutputPathError`, one
line without the field name; the command line adds it).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import secrets
import stat
import weakref
from collections.abc import Iterator
from pathlib import Path
from typing import IO, TextIO

#: Lock file of an output folder (hidden, so a folder holding only it still reads as empty).
LOCK_NAME = ".wagon-study.lock"


class OutputPathError(ValueError):
    """An output path that cannot be written; the message is one line saying why (no field name)."""


class FolderInUseError(OutputPathError):
    """Another process holds the lock of the output folder."""


def _temp_path(path: Path) -> Path:
    # pid and a random part: two processes (or two writes in one) never share a temporary file
    return path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"


def _refuse_foreign(path: Path) -> None:
    """Refuse a ``path`` that exists and is not a regular file of its own (a link, device, FIFO, socket).

    Replacing such an entry would destroy what it is (as root, a device node for the whole machine),
    and writing through a link would reach a file outside the output folder; neither is ours to touch.
    """
    try:
        mode = os.lstat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return  # nothing there, or no folder to hold it: check_writable_folder says which
    except OSError as exc:
        raise OutputPathError(f"{str(path)!r} cannot be examined ({exc.strerror})") from None
    if stat.S_ISLNK(mode):
        raise OutputPathError(f"{str(path)!r} is a symbolic link; give the path of a regular file")
    if not stat.S_ISREG(mode):
        raise OutputPathError(f"{str(path)!r} exists and is not a regular file (a device, FIFO or socket)")


def fsync_dir(folder: str | os.PathLike[str]) -> None:
    """Flush a folder's entries to disk, which makes a rename in it durable (a no-op where unsupported)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot fsync a directory; the rename is still atomic
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_open(
    path: str | os.PathLike[str], mode: str = "w", *, encoding: str | None = "utf-8", newline: str | None = None,
    replace_special: bool = False,
) -> Iterator[IO]:
    """Open ``path`` for writing such that it is replaced only when the ``with`` block completes.

    Parameters
    ----------
    path
        The target file; its folder must exist.
    mode : {"w", "wb"}
        Text or binary.
    encoding, newline
        As for :func:`open` (text mode only; pass ``newline=""`` for :mod:`csv` writers).
    replace_special
        Replace the target even when it is a link, device, FIFO or socket. Only for a folder that is
        wholly this program's (the result store's entries); a user's output path is refused instead
        (:class:`OutputPathError`), since replacing what it is would destroy it.

    Yields
    ------
    file object
        A handle on the temporary file. If the block raises (``KeyboardInterrupt`` included), the
        temporary file is removed, the target is left as it was and the exception propagates.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode: expected 'w' or 'wb', got {mode!r}")
    path = Path(path)
    tmp = _temp_path(path)
    # os.open with 0o666 lets the umask decide the permissions, as open() does (mkstemp would force 0o600)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        if mode == "wb":
            fh = os.fdopen(fd, "wb")
        else:
            fh = os.fdopen(fd, "w", encoding=encoding, newline=newline)
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        if not replace_special:
            # checked again here, not only before computing: the entry may have been replaced since
            _refuse_foreign(path)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fsync_dir(path.parent)


def atomic_open_text(
    path: str | os.PathLike[str], *, newline: str | None = None
) -> contextlib.AbstractContextManager[TextIO]:
    """:func:`atomic_open` in UTF-8 text mode (``newline=""`` for :mod:`csv` writers)."""
    return atomic_open(path, "w", encoding="utf-8", newline=newline)


def atomic_write_text(path: str | os.PathLike[str], text: str, *, replace_special: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_open`); returns the path."""
    with atomic_open(path, "w", encoding="utf-8", replace_special=replace_special) as fh:
        fh.write(text)
    return Path(path)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


# -- output paths -----------------------------------------------------------------------------------


def check_writable_folder(folder: str | os.PathLike[str]) -> Path:
    """``folder`` exists, is a folder, and a file can be created in it; returns it as a Path.

    ``os.access`` answers for the permission bits; the trial create also catches what it cannot see
    (a read-only mount, root's bypass of the bits not applying on a network file system).
    """
    folder = Path(folder)
    if not folder.exists():
        raise OutputPathError(f"folder {str(folder)!r} does not exist")
    if not folder.is_dir():
        raise OutputPathError(f"{str(folder)!r} is not a folder")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputPathError(f"folder {str(folder)!r} is not writable")
    trial = _temp_path(folder / "write-check")
    try:
        os.close(os.open(trial, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
    except OSError as exc:
        raise OutputPathError(f"folder {str(folder)!r} is not writable ({exc.strerror})") from None
    trial.unlink(missing_ok=True)
    return folder


def check_output_file(path: str | os.PathLike[str]) -> Path:
    """``path`` can be written as a file; returns it as a Path.

    It is not ``-``, a folder, a link, a device, FIFO or socket (replacing one would destroy it), its
    name fits the file system, its folder is writable and, in a sticky folder, it is not another user's.
    """
    path = Path(path)
    if str(path) == "-":
        raise OutputPathError("'-' (standard output) is not supported; give a file name")
    _check_name(path)  # first: a name the file system refuses fails every other look at the path
    if path.is_dir() and not path.is_symlink():
        raise OutputPathError(f"{str(path)!r} is a folder, expected a file name")
    _refuse_foreign(path)
    check_writable_folder(path.parent)
    _check_replaceable(path)
    return path


def check_output_folder(path: str | os.PathLike[str]) -> Path:
    """``path`` is a writable folder, or does not exist yet in a writable folder; returns it as a Path."""
    path = Path(path)
    if path.is_symlink() and not path.exists():
        raise OutputPathError(f"{str(path)!r} is a symbolic link to nothing")
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"{str(path)!r} exists and is not a folder")
    if not path.exists():
        _check_name(path)
    check_writable_folder(path if path.exists() else path.parent)
    return path


def _check_name(path: Path) -> None:
    """The file system accepts ``path``'s name and length (asked of the folder, not assumed)."""
    try:
        name_max = os.pathconf(path.parent if str(path.parent) else ".", "PC_NAME_MAX")
        path_max = os.pathconf(path.parent if str(path.parent) else ".", "PC_PATH_MAX")
    except (OSError, ValueError):
        return
    # the temporary sibling's name (a dot, ".<pid>.<8 hex>.tmp") must fit as well as the target's
    longest = len(os.fsencode(_temp_path(path).name))
    if longest > name_max:
        raise OutputPathError(
            f"file name {path.name[:40]!r}... is too long ({len(os.fsencode(path.name))} bytes; "
            f"the file system allows {name_max} with the temporary name's {longest - len(os.fsencode(path.name))} more)"
        )
    length = len(os.fsencode(os.path.abspath(path)))
    if length >= path_max:
        raise OutputPathError(f"path is too long ({length} bytes; at most {path_max - 1})")


def _check_replaceable(path: Path) -> None:
    """An existing ``path`` can be replaced by this user (a sticky folder protects other users' files)."""
    try:
        st = os.lstat(path)
    except OSError:
        return
    folder = os.stat(path.parent if str(path.parent) else ".")
    sticky = bool(folder.st_mode & stat.S_ISVTX)
    uid = os.geteuid()
    if sticky and uid != 0 and uid not in (st.st_uid, folder.st_uid):
        raise OutputPathError(
            f"{str(path)!r} belongs to another user in a sticky folder (uid {st.st_uid}); it cannot be replaced"
        )


class FolderLock:
    """An exclusive, non-blocking lock on ``folder`` (``flock`` on its :data:`LOCK_NAME`).

    Held until :meth:`release`, the end of a ``with`` block, or the end of the process (the
    kernel drops a ``flock`` with its file descriptor, so a killed run never leaves the folder
    locked). The lock file holds the owner's pid, for the message of the run that is refused.

    Raises
    ------
    FolderInUseError
        Another process (or another lock in this one) holds the folder.
    OutputPathError
        The lock file cannot be ours: a symbolic link, not a regular file, or not openable by this user.
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)
        path = self.folder / LOCK_NAME
        try:
            # O_NOFOLLOW: a link planted as the lock file would make us truncate its target (as root,
            # any file); O_NONBLOCK: a FIFO planted there would block the open
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise OutputPathError(f"lock file {str(path)!r} is a symbolic link; remove it") from None
            raise OutputPathError(f"lock file {str(path)!r} cannot be opened ({exc.strerror})") from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise OutputPathError(f"lock file {str(path)!r} is not a regular file; remove it")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "unknown"
            os.close(fd)
            raise FolderInUseError(
                f"folder {str(self.folder)!r} is in use by another wagon-study run (pid {holder})"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        # closing the descriptor releases the lock: explicitly, or when this object is collected
        self._release = weakref.finalize(self, os.close, fd)

    @property
    def held(self) -> bool:
        return self._release.alive

    def release(self) -> None:
        """Release the lock (idempotent)."""
        self._release()

    def __enter__(self) -> FolderLock:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.release()
