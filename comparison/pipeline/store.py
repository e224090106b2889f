"""A directory of finished tasks, one JSON file per task key: the files are the truth.

Layout: ``<root>/results/<key>.json``. Each file is written at once and
atomically (temporary file in the same folder, ``fsync``, ``os.replace``), so
a crash leaves either the old file, the new file or no file, never half of
one. A failure (a result with a non-success status, or an exception) is
stored too, with its reason, so a rerun does not silently retry a point
that blew up.

Reading validates every entry (UTF-8 text of a regular file, JSON syntax,
schema version, required fields and their types, the key against the file
name and against the SHA-256 of the stored task identity) and rebuilds its
typed result (:func:`comparison.dynamics.results.result_from_dict`, strict about every
nested field), so an entry that :meth:`ResultStore.get` returns has a result
that every reader's ``from_dict`` rebuilds. Whatever makes an entry fail to
read or rebuild, it is corrupt: reported with a :class:`CorruptEntryWarning`
naming the file and what is wrong, and treated as absent, so the sweep
recomputes it and overwrites it atomically; it is never used.

A result type is known once the module defining it is imported: the sweep
imports each task's runner module before reading the store
(:func:`comparison.pipeline.sweep.run_tasks`), and a reader imports the classes it reads.

Writing recreates the store's folders when they are gone (deleted during a
run), so no task finished after that is lost; a directory that stands where
an entry belongs is renamed aside (``.<key>.json.displaced-<random>``), never deleted.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import stat
import uuid
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from comparison.dynamics.results import ResultFormatError, result_from_dict
from comparison.pipeline.tasks import Task, code_version, sha256_key
from wagon.files import atomic_write_text
from wagon.model import Status

#: Version of the entry layout below; an entry with another version is not trusted.
SCHEMA_VERSION = 1

#: ``ok``: the analysis succeeded; ``failed``: it returned a non-success status
#: (a blow-up is a result about the wagon); ``error``: it raised (a result about the code).
Outcome = Literal["ok", "failed", "error"]
OUTCOMES = ("ok", "failed", "error")

RESULTS_DIR = "results"

#: What a broken entry can raise while its result is rebuilt, besides ResultFormatError: a value of
#: the wrong type or shape reaching numpy (TypeError, ValueError, OverflowError, IndexError), a dict
#: where a list belongs (KeyError, AttributeError), nesting too deep (RecursionError).
_REBUILD_ERRORS = (
    ResultFormatError,
    KeyError,
    TypeError,
    ValueError,
    AttributeError,
    IndexError,
    OverflowError,
    RecursionError,
)

#: field -> accepted JSON types (``type(None)`` where the field may be null)
_REQUIRED: dict[str, tuple[type, ...]] = {
    "schema": (int,),
    "key": (str,),
    "identity": (dict,),
    "label": (str,),
    "outcome": (str,),
    "status": (str,),
    "message": (str,),
    "result": (dict, type(None)),
    "end_state": (list, type(None)),
    "seed_used": (bool,),
    "wall_s": (int, float),
    "started_utc": (str,),
    "finished_utc": (str,),
    "versions": (dict,),
}


class CorruptEntryWarning(UserWarning):
    """A stored entry failed validation; it is ignored and will be recomputed."""


class CorruptEntry(ValueError):
    """Raised internally by validation; the message says what is wrong."""


@dataclass(frozen=True)
class StoredEntry:
    """One validated entry of the store.

    Attributes
    ----------
    key : str
        The task key (64 hex digits).
    identity : dict
        The task description that was hashed into ``key``.
    label : str
        Human-readable task name.
    outcome : {"ok", "failed", "error"}
    status : str
        The result's ``wagon.model.Status`` value, or ``"error"``.
    message : str
        Reason for a failure or error ("" on success).
    result : dict or None
        The result's ``to_dict()`` (None after an exception).
    end_state : ndarray, shape (2 n_dof,), or None
        Continuation seed for the next speed [SI].
    seed_used : bool
        Whether a seed from the predecessor was actually used.
    wall_s : float
        Wall time of the computation [s].
    started_utc, finished_utc : str
        ISO-8601 timestamps.
    versions : dict
        Code version and library versions that produced the entry.
    """

    key: str
    identity: dict[str, Any]
    label: str
    outcome: Outcome
    status: str
    message: str
    result: dict[str, Any] | None
    end_state: np.ndarray | None
    seed_used: bool
    wall_s: float
    started_utc: str
    finished_utc: str
    versions: dict[str, Any]

    @property
    def ok(self) -> bool:
        return self.outcome == "ok"

    def to_json_dict(self) -> dict[str, Any]:
        return {
            "schema": SCHEMA_VERSION,
            "key": self.key,
            "identity": self.identity,
            "label": self.label,
            "outcome": self.outcome,
            "status": self.status,
            "message": self.message,
            "result": self.result,
            "end_state": None if self.end_state is None else [float(v) for v in self.end_state],
            "seed_used": self.seed_used,
            "wall_s": float(self.wall_s),
            "started_utc": self.started_utc,
            "finished_utc": self.finished_utc,
            "versions": self.versions,
        }


def utc_now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds")


def environment_versions(engine: str, runner: str | None = None) -> dict[str, str]:
    """Versions recorded with every entry of ``engine`` run by ``runner`` (provenance, not part of the key beyond
    ``code``: :func:`comparison.pipeline.tasks.code_version`)."""
    import scipy  # local: only for its version string

    return {
        "code": code_version(engine, runner),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "platform": platform.platform(),
    }


def make_entry(
    task: Task,
    *,
    outcome: Outcome,
    status: str,
    message: str,
    result: dict[str, Any] | None,
    end_state: np.ndarray | None,
    seed_used: bool,
    wall_s: float,
    started_utc: str,
    finished_utc: str | None = None,
) -> StoredEntry:
    """Assemble the entry of ``task`` (the one place that knows the layout)."""
    if outcome not in OUTCOMES:
        raise ValueError(f"outcome: expected one of {OUTCOMES}, got {outcome!r}")
    state = None if end_state is None else np.asarray(end_state, dtype=float).ravel()
    return StoredEntry(
        key=task.key,
        identity=task.identity(),
        label=task.label(),
        outcome=outcome,
        status=status,
        message=message,
        result=result,
        end_state=state,
        seed_used=seed_used,
        wall_s=float(wall_s),
        started_utc=started_utc,
        finished_utc=finished_utc or utc_now(),
        versions=environment_versions(task.engine, task.runner_path),
    )


def validate_entry(data: Any, expected_key: str) -> StoredEntry:
    """Check a parsed entry; raise :class:`CorruptEntry` saying what is wrong."""
    if not isinstance(data, dict):
        raise CorruptEntry(f"expected a JSON object, got {type(data).__name__}")
    if data.get("schema") != SCHEMA_VERSION:
        raise CorruptEntry(f"schema version {data.get('schema')!r}, expected {SCHEMA_VERSION}")
    for field, types in _REQUIRED.items():
        if field not in data:
            raise CorruptEntry(f"missing field {field!r}")
        value = data[field]
        # bool is an int in Python; a boolean where a number belongs is still corrupt
        if not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
            raise CorruptEntry(f"field {field!r} has type {type(value).__name__}")
    if data["key"] != expected_key:
        raise CorruptEntry(f"key {data['key'][:12]}... does not match the file name")
    if sha256_key(data["identity"]) != expected_key:
        raise CorruptEntry("the stored task description does not hash to the key")
    if data["outcome"] not in OUTCOMES:
        raise CorruptEntry(f"outcome {data['outcome']!r} is not one of {OUTCOMES}")
    if data["outcome"] != "error" and data["result"] is None:
        raise CorruptEntry(f"outcome {data['outcome']!r} without a result")
    if data["result"] is not None:
        try:
            result = result_from_dict(data["result"])
        except _REBUILD_ERRORS as exc:
            raise CorruptEntry(f"result does not rebuild: {exc}") from None
        _check_outcome(data["outcome"], data["status"], getattr(result, "status", None))
    state = data["end_state"]
    if state is not None:
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in state):
            raise CorruptEntry("end_state holds non-numbers")
        state = np.asarray(state, dtype=float)
    return StoredEntry(
        key=data["key"],
        identity=data["identity"],
        label=data["label"],
        outcome=data["outcome"],
        status=data["status"],
        message=data["message"],
        result=data["result"],
        end_state=state,
        seed_used=data["seed_used"],
        wall_s=float(data["wall_s"]),
        started_utc=data["started_utc"],
        finished_utc=data["finished_utc"],
        versions=data["versions"],
    )


def _check_outcome(outcome: str, status: str, result_status: Any) -> None:
    """The entry's outcome and status must say what its rebuilt result says (as sweep.execute_task writes them)."""
    if not isinstance(result_status, Status):
        raise CorruptEntry(f"result status {result_status!r} is not a wagon.model.Status")
    if outcome == "error":
        return
    if status != result_status.value:
        raise CorruptEntry(f"status {status!r} differs from the result's {result_status.value!r}")
    if (outcome == "ok") != result_status.ok:
        raise CorruptEntry(f"outcome {outcome!r} contradicts the result's status {result_status.value!r}")


class ResultStore:
    """The result directory. Safe for several processes writing different keys at once.

    Parameters
    ----------
    root
        Folder of the store (created if missing).
    """

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root)
        self.results_dir = self.root / RESULTS_DIR
        self.results_dir.mkdir(parents=True, exist_ok=True)
        # key -> (file signature, entry): a report reads each entry many times; an entry is parsed and
        # validated once per version of its file (the signature changes when the file is replaced).
        self._read_cache: dict[str, tuple[tuple[int, int, int], StoredEntry]] = {}

    def path(self, key: str) -> Path:
        return self.results_dir / f"{key}.json"

    def keys(self) -> list[str]:
        """Keys with a file in the store (valid or not), sorted."""
        return sorted(p.stem for p in self.results_dir.glob("*.json"))

    def get(self, key: str) -> StoredEntry | None:
        """The valid entry of ``key``, or ``None`` when absent or corrupt (corrupt: warned).

        A returned entry's ``result`` rebuilds (:func:`comparison.dynamics.results.result_from_dict`).
        """
        path = self.path(key)
        try:
            st = path.stat()
        except FileNotFoundError:
            self._read_cache.pop(key, None)
            return None
        except OSError as exc:
            return self._corrupt(key, path, f"cannot read it: {exc.strerror}")
        if not stat.S_ISREG(st.st_mode):
            # a directory or a FIFO in its place: reading it would fail or block
            return self._corrupt(key, path, "not a regular file")
        signature = (st.st_ino, st.st_mtime_ns, st.st_size)
        cached = self._read_cache.get(key)
        if cached is not None and cached[0] == signature:
            return cached[1]
        try:
            raw = path.read_bytes()
        except FileNotFoundError:
            self._read_cache.pop(key, None)
            return None
        except OSError as exc:
            return self._corrupt(key, path, f"cannot read it: {exc.strerror}")
        try:
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise CorruptEntry(f"not UTF-8 text (byte {raw[exc.start]:#04x} at offset {exc.start})") from None
            try:
                data = json.loads(text)
            except json.JSONDecodeError as exc:
                raise CorruptEntry(f"invalid JSON ({exc.msg} at line {exc.lineno} column {exc.colno})") from None
            except RecursionError:
                raise CorruptEntry("invalid JSON (nested too deeply)") from None
            entry = validate_entry(data, key)
        except CorruptEntry as exc:
            return self._corrupt(key, path, str(exc))
        self._read_cache[key] = (signature, entry)
        return entry

    def _corrupt(self, key: str, path: Path, reason: str) -> None:
        self._read_cache.pop(key, None)
        warnings.warn(
            f"{path}: corrupt result entry ({reason}); it is ignored and will be recomputed",
            CorruptEntryWarning,
            stacklevel=3,  # the caller of get
        )
        return None

    def put(self, entry: StoredEntry) -> Path:
        """Write ``entry`` atomically (:func:`wagon.files.atomic_write_text`); returns its path.

        When the store's folder is gone (deleted during a run) it is created
        again, so the entry is not lost. A directory where the entry belongs
        is renamed aside first: ``os.replace`` cannot put a file over it.
        """
        path = self.path(entry.key)
        text = json.dumps(entry.to_json_dict(), indent=1, allow_nan=True, sort_keys=True)
        self.results_dir.mkdir(parents=True, exist_ok=True)
        if path.is_dir() and not path.is_symlink():
            path.rename(path.with_name(f".{path.name}.displaced-{uuid.uuid4().hex[:12]}"))
        # the store's folder is ours: whatever took an entry's place (a FIFO, a link) is replaced, not followed
        return atomic_write_text(path, text, replace_special=True)
