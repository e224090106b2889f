"""Output folders and files of the ``wagon-study`` commands, checked and claimed before any computation.

A folder a command writes (``report``, ``compare``, ``sweep``) is marked as
that command's by a manifest, :data:`MANIFEST_NAME`: the tool's name and
version, the kind of output, and the files the last run wrote. A command
refuses a non-empty folder without a manifest, or one of another kind, unless
``--force`` is given, so it never overwrites or lists files it did not write.
While it runs it holds the folder's :class:`wagon.files.FolderLock`; a second
run into the same folder is refused at once.

Every refusal is a :class:`reports.cli_common.UsageError` naming ``out``
(exit code 2, one line).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib.metadata
import json
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from comparison.pipeline.store import RESULTS_DIR, ResultStore
from reports.cli_common import UsageError
from wagon.files import (
    LOCK_NAME,
    FolderLock,
    OutputPathError,
    atomic_write_text,
    check_output_file,
    check_output_folder,
)

#: The manifest that marks a folder as a wagon-study output.
MANIFEST_NAME = "wagon-study.json"
TOOL = "wagon-study"
#: Version of the manifest's layout.
MANIFEST_SCHEMA = 1

OutputKind = Literal["report", "compare", "sweep", "regime-map", "hunting"]
OUTPUT_KINDS = ("report", "compare", "sweep", "regime-map", "hunting")


def tool_version() -> str:
    try:
        return importlib.metadata.version(TOOL)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"  # run from a source tree that is not installed


def add_force_argument(parser: argparse.ArgumentParser) -> None:
    """``--force``: the one definition of the flag every folder-writing command takes."""
    parser.add_argument(
        "--force", action="store_true",
        help=f"write into a non-empty folder that is not this command's output (no {MANIFEST_NAME} of its kind)",
    )


def output_file(path: str | os.PathLike[str], field_name: str = "out") -> Path:
    """``path`` as an output file, checked before computing (not a folder, in a writable folder)."""
    try:
        return check_output_file(path)
    except OutputPathError as exc:
        raise UsageError(f"{field_name}: {exc}") from None


@dataclass(frozen=True)
class Manifest:
    """The content of :data:`MANIFEST_NAME`.

    Attributes
    ----------
    kind : {"report", "compare", "sweep"}
    version : str
        Version of wagon-study that wrote it.
    files : tuple of str
        Files the last run wrote, ``/``-separated and relative to the folder (the result
        store's folder included as one entry).
    complete : bool
        False from the moment a run claims the folder until it has written its outputs.
    """

    kind: str
    version: str
    files: tuple[str, ...]
    complete: bool

    def to_json(self) -> str:
        return json.dumps(
            {"tool": TOOL, "schema": MANIFEST_SCHEMA, "kind": self.kind, "version": self.version,
             "complete": self.complete, "files": list(self.files),
             "written_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")},
            indent=1,
        ) + "\n"


def read_manifest(folder: Path) -> Manifest | None:
    """The folder's manifest, or None when it has none or one that is not wagon-study's."""
    try:
        data = json.loads((folder / MANIFEST_NAME).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(data, dict) or data.get("tool") != TOOL or data.get("kind") not in OUTPUT_KINDS:
        return None
    files = data.get("files")
    return Manifest(
        kind=data["kind"], version=str(data.get("version", "")),
        files=tuple(str(f) for f in files) if isinstance(files, list) else (), complete=data.get("complete") is True,
    )


@dataclass
class OutputDir:
    """A claimed output folder: locked, marked with its manifest; :meth:`finish` records what was written."""

    path: Path
    kind: str
    lock: FolderLock
    written: list[str] = field(default_factory=list)

    def record(self, files: Iterable[str | os.PathLike[str]]) -> None:
        """Note files as written by this run (paths inside the folder, as ``path / name``)."""
        for f in files:
            rel = Path(os.path.relpath(f, self.path)).as_posix()
            if rel.startswith("../"):
                raise ValueError(f"files: {str(f)!r} is not inside {str(self.path)!r}")
            if rel not in self.written:
                self.written.append(rel)

    def finish(self, files: Iterable[str | os.PathLike[str]] = (), *, complete: bool = True) -> Path:
        """Record ``files``, write the manifest and release the lock; returns the manifest's path.

        ``complete=False`` for a run that wrote its outputs from a partial store (interrupted, or cells
        missing): the manifest then says so, and a reader knows to rerun.
        """
        self.record(files)
        manifest = Manifest(self.kind, tool_version(), tuple(sorted(self.written)), complete)
        path = atomic_write_text(self.path / MANIFEST_NAME, manifest.to_json())
        self.lock.release()
        return path

    def open_store(self, subfolder: str = "") -> ResultStore:
        """The result store at ``subfolder`` of this folder, checked before any computation.

        Raises
        ------
        UsageError
            ``out: ...``: the store's folder or its results folder exists and is not a folder (a file,
            a link); the lock is released.
        """
        root = self.path / subfolder if subfolder else self.path
        for folder in (root, root / RESULTS_DIR):
            if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
                self.release()
                raise UsageError(f"out: {str(folder)!r} exists and is not a folder (the result store's); remove it")
        return ResultStore(root)

    def release(self) -> None:
        """Release the lock without completing the manifest (a run that stopped early)."""
        self.lock.release()

    def __enter__(self) -> OutputDir:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.release()


def prepare_output_dir(path: str | os.PathLike[str], kind: OutputKind, force: bool = False) -> OutputDir:
    """Check, create, lock and mark the output folder of a ``kind`` run, before any computation.

    Parameters
    ----------
    path
        The ``--out`` folder (created when missing; its parent must exist).
    kind : {"report", "compare", "sweep"}
        What the command writes there.
    force : bool
        Accept a non-empty folder that holds no manifest of this kind.

    Returns
    -------
    OutputDir
        Holds the folder's lock until :meth:`OutputDir.finish` or :meth:`OutputDir.release` (or
        the end of the process).

    Raises
    ------
    UsageError
        ``out: ...``: the path is not a writable folder, another run holds it, or it holds
        something else and ``force`` is False.
    """
    if kind not in OUTPUT_KINDS:
        raise ValueError(f"kind: expected one of {OUTPUT_KINDS}, got {kind!r}")
    try:
        folder = check_output_folder(path)
        folder.mkdir(exist_ok=True)
        lock = FolderLock(folder)
    except OutputPathError as exc:
        raise UsageError(f"out: {exc}") from None
    # read the folder only under the lock: a concurrent run may be claiming it
    manifest = read_manifest(folder)
    if not force:
        refusal = None
        if manifest is None and any(p.name != LOCK_NAME for p in folder.iterdir()):
            refusal = (f"folder {str(folder)!r} is not empty and is not a wagon-study {kind} folder "
                       f"(no {MANIFEST_NAME}); choose a new folder or pass --force")
        elif manifest is not None and manifest.kind != kind:
            refusal = (f"folder {str(folder)!r} holds a wagon-study {manifest.kind} output, not a {kind}; "
                       "choose another folder or pass --force")
        if refusal is not None:
            lock.release()
            raise UsageError(f"out: {refusal}")
    previous = manifest.files if manifest is not None and manifest.kind == kind else ()
    try:
        atomic_write_text(folder / MANIFEST_NAME, Manifest(kind, tool_version(), previous, False).to_json())
    except OutputPathError as exc:  # a link or a device planted as the manifest
        lock.release()
        raise UsageError(f"out: {exc}") from None
    return OutputDir(folder, kind, lock)
