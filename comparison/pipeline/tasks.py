"""Tasks as data: one (engine, model, speed, analysis) unit of work and its stable key.

A :class:`Task` says everything a result depends on, so its key (a SHA-256
of a canonical JSON of that description plus the code version) names the
result in the store: a rerun of the same task finds it, and changing any
parameter, setting, seed or source file gives a new key (the old result is
then simply not used).

Analyses are named, not passed as functions, so tasks pickle cheaply into
worker processes and the key does not depend on object identity. A name is
either a registered analysis (:mod:`comparison.pipeline.analyses`) or a ``"module:function"`` path (used by
tests for cheap stand-ins and by extensions). The runner's signature is
``runner(task, seed) -> TaskOutput``, where ``seed`` is the ``end_state`` of
the task named by ``task.seed_from`` as read back from the store (``None``
when the task is not seeded or its predecessor left no state).
"""

from __future__ import annotations

import ast
import dataclasses
import enum
import functools
import hashlib
import importlib
import importlib.metadata
import json
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np

from comparison.pipeline.registry import ENGINES, build_model, check_engine_options, engine_spec
from wagon.model import Model, SolverSettings, Status, check_speed, m_s_to_kmh
from wagon.parameters import WagonParameters
from wagon.split_flow import check_flow_workers

#: Version of the task identity layout; bump it when :meth:`Task.identity` changes meaning.
#: 2: the parameters enter by their physics only (``WagonParameters.physics_dict``), without name and description.
#: 3: settings enter under their class name without the module (a moved module keeps its keys apart from the
#:    code version), and the study's analyses by name (``static_modes``, ...), not by ``module:function``.
TASK_SCHEMA = 3

#: Distribution name whose version enters the code version.
PACKAGE = "wagon-study"

#: What may compute a stored result, besides each registered engine's package (``EngineSpec.source_package``):
#: the shared vocabulary, the analyses and the runners that adapt a task to them. A task's code version hashes
#: the files of these roots that its runners and its engine actually import (:func:`computing_files`). Left out
#: on purpose: the scheduler, store and executors (where and when a task runs, not what it computes), the study
#: (which tasks; its configuration enters each task's identity), and ``reports`` (readers).
COMPUTING_SOURCES = ("wagon", "comparison/dynamics", "comparison/pipeline/runners.py")

#: The module every named analysis's runner is in (comparison.pipeline.analyses).
RUNNERS_MODULE = "comparison.pipeline.runners"

#: The project root: the folder holding the top-level packages.
ROOT = Path(__file__).resolve().parents[2]


def _analyses() -> dict:
    """The registry of named analyses (:data:`comparison.pipeline.analyses.ANALYSES`), imported when first asked:
    it imports the runners, which import this module."""
    from comparison.pipeline.analyses import ANALYSES

    return ANALYSES

Direction = Literal["forward", "backward"]


class SupportsResult(Protocol):
    """What a runner's result must offer: a JSON-ready ``to_dict()`` and a ``status``."""

    status: Status

    def to_dict(self) -> dict[str, Any]: ...


@dataclass(frozen=True)
class TaskOutput:
    """What a runner returns.

    Attributes
    ----------
    result
        The analysis result (frozen dataclass with ``to_dict()`` and ``status``).
    end_state : ndarray, shape (2 n_dof,), or None
        The state a continuation seeds the next speed with (end of the
        simulation, or a point of the periodic orbit) [SI]; ``None`` when the
        analysis has none to offer.
    """

    result: SupportsResult
    end_state: np.ndarray | None = None


def computing_sources() -> tuple[str, ...]:
    """Paths (relative to the project root) whose ``*.py`` files may enter a :func:`code_version`."""
    engines = tuple(sorted({spec.source_package for spec in ENGINES.values()}))
    return COMPUTING_SOURCES + engines


def imported_modules(source: str) -> set[str]:
    """Fully dotted names of the modules ``source`` imports, wherever the import stands (a function body's too).

    ``from a.b import c`` gives ``a.b`` and ``a.b.c`` (``c`` may be a module); relative imports are not used in
    this project and are not followed.
    """
    names: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def _module_file(dotted: str) -> Path | None:
    base = ROOT.joinpath(*dotted.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _within(path: Path, sources: Sequence[str]) -> bool:
    rel = path.relative_to(ROOT).as_posix()
    return any(rel == s or rel.startswith(f"{s}/") for s in sources)


@functools.lru_cache(maxsize=64)
def runner_slice(source: str, function: str) -> tuple[str, frozenset[str]]:
    """What of a runners module ``source`` its runner ``function`` runs: a fingerprint and the modules it needs.

    The slice is ``function``'s top-level definition and, transitively, every top-level function, class and
    assignment it names, with the imports that bind the names it uses; module-level statements of any other kind
    are kept in every slice (they run on import). Returns the slice's :func:`code_fingerprint`-style dump (no
    docstrings, no line numbers) and the dotted modules it imports (its bound imports and the imports inside its
    definitions), so that an edit of one runner re-keys that analysis's tasks only. ``KeyError`` when
    ``function`` is not defined at the top of ``source``.
    """
    tree = ast.parse(source)
    defined: dict[str, ast.stmt] = {}
    bound: dict[str, ast.stmt] = {}
    always: list[ast.stmt] = []
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            defined[node.name] = node
        elif isinstance(node, ast.Assign | ast.AnnAssign | ast.AugAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for name in (n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)):
                defined[name] = node
        elif isinstance(node, ast.Import | ast.ImportFrom):
            for alias in node.names:
                bound[alias.asname or alias.name.split(".")[0]] = node
        elif not (isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)):  # the module docstring
            always.append(node)
    if function not in defined:
        raise KeyError(f"runner {function!r}: not defined at the top of its module")
    needed: list[ast.stmt] = []
    seen: set[str] = set()
    todo = [function, *(n.id for node in always for n in ast.walk(node) if isinstance(n, ast.Name))]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        node = defined.get(name) or bound.get(name)
        if node is None or any(node is other for other in needed):
            continue
        needed.append(node)
        todo.extend(n.id for n in ast.walk(node) if isinstance(n, ast.Name))
    order = {id(node): i for i, node in enumerate(tree.body)}
    body = sorted({id(node): node for node in (*needed, *always)}.values(), key=lambda node: order[id(node)])
    module = ast.Module(body=body, type_ignores=[])
    text = ast.unparse(module)
    return code_fingerprint(text), frozenset(imported_modules(text))


def _own_runner(runner: str | None) -> tuple[str, Path, str, frozenset[str]] | None:
    """A runner ``"module:function"`` whose module is among the computing sources, as ``(module, file, slice
    fingerprint, slice imports)`` (:func:`runner_slice`); None for ``runner=None`` or a runner elsewhere (a test's
    stand-in), whose key then covers the whole of :data:`RUNNERS_MODULE`."""
    module, _, function = (runner or "").partition(":")
    path = _module_file(module) if function else None
    if path is None or not _within(path, computing_sources()):
        return None
    fingerprint, modules = runner_slice(path.read_text(encoding="utf-8"), function)
    return module, path, fingerprint, modules


def computing_files(engine: str, runner: str | None = None) -> tuple[Path, ...]:
    """The files that compute a task of ``engine``: what its runner and its engine's factory import.

    The closure of imports from the runner (``"module:function"``: the modules its slice of its module needs,
    :func:`runner_slice`; None: the whole of :data:`RUNNERS_MODULE`, every analysis) and from the factory's
    module, each module's parent packages included (importing ``a.b.c`` runs ``a/__init__.py`` and
    ``a/b/__init__.py``), kept to the files under :func:`computing_sources` and followed only through them. So
    an engine's measurement scripts, another engine's package, the report and the other analyses' runners never
    enter its key. A runner's own module is not listed: its slice is hashed instead (:func:`code_version`).
    """
    sources = computing_sources()
    factory_module = engine_spec(engine).factory.split(":")[0]
    todo = [factory_module]
    own = _own_runner(runner)
    own_path = None
    if own is None:
        todo.append(RUNNERS_MODULE)
    else:
        module, own_path, _, modules = own
        todo.extend(modules)
        todo.extend(".".join(module.split(".")[:i]) for i in range(1, module.count(".") + 1))
    seen: set[str] = set()
    files: set[Path] = set()
    while todo:
        dotted = todo.pop()
        if dotted in seen:
            continue
        seen.add(dotted)
        parts = dotted.split(".")
        todo.extend(".".join(parts[:i]) for i in range(1, len(parts)))
        path = _module_file(dotted)
        if path is None or not _within(path, sources) or path == own_path:
            continue
        files.add(path)
        todo.extend(imported_modules(path.read_text(encoding="utf-8")))
    return tuple(sorted(files))


@functools.cache
def code_version(engine: str, runner: str | None = None) -> str:
    """``"<package version>+<sha256 prefix of the code that computes engine's results>"``, once per engine and
    runner.

    The hash covers the relative path and the code of every file of :func:`computing_files` (through
    :func:`code_fingerprint`: its syntax tree without docstrings; comments and layout never reach the
    tree), and, for a runner ``"module:function"`` in the computing sources, its slice of its module
    (:func:`runner_slice`) in place of the whole module. So a change to code that computes an analysis on an
    engine invalidates those results only, while a fixed comment or docstring, another engine, another
    analysis's runner, the study's configuration, its readers or the scheduler does not. ``runner=None``: every
    analysis's code (the report's provenance line).
    """
    try:
        version = importlib.metadata.version(PACKAGE)
    except importlib.metadata.PackageNotFoundError:
        version = "unknown"
    digest = hashlib.sha256()
    own = _own_runner(runner)
    if own is not None:
        digest.update(f"{own[1].relative_to(ROOT).as_posix()}:{runner.partition(':')[2]}".encode())
        digest.update(b"\0")
        digest.update(own[2].encode())
        digest.update(b"\0")
    for path in computing_files(engine, runner):
        digest.update(path.relative_to(ROOT).as_posix().encode())
        digest.update(b"\0")
        digest.update(code_fingerprint(path.read_text(encoding="utf-8")).encode())
        digest.update(b"\0")
    return f"{version}+{digest.hexdigest()[:16]}"


def code_fingerprint(source: str) -> str:
    """What of a module's ``source`` can change a result: its syntax tree, docstrings removed.

    ``ast`` drops comments and layout; a docstring is an expression statement of a string constant at
    the head of a module, class or function body, and is removed (a body left empty gets ``pass``, so the
    tree stays one of valid code). Line numbers are not dumped.
    """
    tree = ast.parse(source)
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree, include_attributes=False)


def canonical(value: Any) -> Any:
    """A JSON-ready copy of ``value`` with one spelling per value.

    Dataclasses become ``{"type": class name, "fields": {...}}``, enums
    their value, tuples and arrays lists, numpy scalars Python numbers.
    Non-finite floats are refused: they have no canonical JSON form and
    never belong in a task description.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        cls = type(value)
        fields = {f.name: canonical(getattr(value, f.name)) for f in dataclasses.fields(value)}
        return {"type": cls.__qualname__, "fields": fields}
    if isinstance(value, enum.Enum):
        return canonical(value.value)
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    if isinstance(value, np.ndarray):
        return [canonical(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        if not math.isfinite(f):
            raise ValueError(f"task description: non-finite number {f!r} has no canonical form")
        return f
    if value is None or isinstance(value, str):
        return value
    raise TypeError(f"task description: cannot canonicalise a {type(value).__name__}")


def canonical_json(value: Any) -> str:
    """Sorted-key, compact JSON of :func:`canonical` (floats in round-trip ``repr``)."""
    return json.dumps(canonical(value), sort_keys=True, separators=(",", ":"), allow_nan=False)


def sha256_key(identity: dict[str, Any]) -> str:
    """The store key of a task identity: hex SHA-256 of its canonical JSON."""
    return hashlib.sha256(canonical_json(identity).encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Task:
    """One unit of work: run ``analysis`` with ``settings`` on one model at one speed.

    Parameters
    ----------
    engine, model, kinematics
        As accepted by :func:`comparison.pipeline.registry.build_model` (checked here).
    params
        The wagon.
    speed_m_s
        Train speed [m/s], positive and finite.
    analysis
        A registered analysis (:data:`comparison.pipeline.analyses.ANALYSES`) or a ``"module:function"`` runner
        path.
    settings
        A frozen dataclass of the analysis' settings (part of the key).
    solver
        Integrator settings, or ``None`` for the engine's default.
    seed_from
        Key of the task whose stored ``end_state`` seeds this one
        (continuation along speed), or ``None``.
    flow_workers
        Processes a flow's rows may be split over, on an engine and kind that split them
        (:attr:`comparison.pipeline.registry.EngineSpec.split_flow_models`; else 1). An execution resource, not
        part of :meth:`identity`: a split flow gives the same bits (:mod:`wagon.split_flow`). A study runs one task
        per core and leaves it 1; a command that runs one task (``wagon-study orbit``) gives it the cores.
    """

    engine: str
    model: str
    kinematics: str
    params: WagonParameters
    speed_m_s: float
    analysis: str
    settings: Any
    solver: SolverSettings | None = None
    seed_from: str | None = None
    flow_workers: int = 1

    def __post_init__(self) -> None:
        check_engine_options(self.engine, self.model, self.kinematics)
        check_flow_workers(self.flow_workers)
        object.__setattr__(self, "speed_m_s", check_speed(self.speed_m_s))
        if not (dataclasses.is_dataclass(self.settings) and not isinstance(self.settings, type)):
            raise ValueError(f"settings: expected a frozen dataclass instance, got {type(self.settings).__name__}")
        if not self.settings.__dataclass_params__.frozen:
            raise ValueError(f"settings: {type(self.settings).__name__} must be a frozen dataclass")
        if self.analysis not in _analyses() and ":" not in self.analysis:
            names = ", ".join(_analyses())
            raise ValueError(f"analysis: expected one of {names} or 'module:function', got {self.analysis!r}")
        if self.seed_from is not None and not (len(self.seed_from) == 64 and _is_hex(self.seed_from)):
            raise ValueError(f"seed_from: expected a 64-hex-digit task key, got {self.seed_from!r}")

    @property
    def speed_kmh(self) -> float:
        return m_s_to_kmh(self.speed_m_s)

    def identity(self) -> dict[str, Any]:
        """Everything the result depends on, as canonical JSON-ready data (hashed into :attr:`key`).

        Labels are left out: the same wagon under another preset name or description is the same task.
        """
        return canonical(
            {
                "task_schema": TASK_SCHEMA,
                "code_version": code_version(self.engine, self.runner_path),
                "engine": self.engine,
                "model": self.model,
                "kinematics": self.kinematics,
                "params": self.params.physics_dict(),
                "solver": self.solver,
                "speed_m_s": self.speed_m_s,
                "analysis": self.analysis,
                "settings": self.settings,
                "seed_from": self.seed_from,
            }
        )

    @functools.cached_property
    def key(self) -> str:
        """Stable 64-hex-digit key: SHA-256 of the canonical JSON of :meth:`identity`."""
        return sha256_key(self.identity())

    def label(self) -> str:
        """Short human-readable name for progress and messages."""
        seeded = " (seeded)" if self.seed_from else ""
        return f"{self.analysis} {self.engine}/{self.model}/{self.kinematics} {self.speed_kmh:g} km/h{seeded}"

    def build_model(self) -> Model:
        """The model this task runs on, built through the registry (with :attr:`flow_workers` where it applies)."""
        split = self.flow_workers > 1 and self.model in engine_spec(self.engine).split_flow_models
        options = {"flow_workers": self.flow_workers} if split else {}
        return build_model(self.engine, self.params, self.model, kinematics=self.kinematics, solver=self.solver,
                           **options)

    @property
    def runner_path(self) -> str:
        """``"module:function"`` of the runner: the registered analysis's, or :attr:`analysis` itself."""
        spec = _analyses().get(self.analysis)
        return spec.runner_path if spec is not None else self.analysis

    def runner(self) -> Callable[[Task, np.ndarray | None], TaskOutput]:
        """Import and return the analysis runner."""
        module_name, _, func_name = self.runner_path.partition(":")
        return getattr(importlib.import_module(module_name), func_name)


def _is_hex(text: str) -> bool:
    try:
        int(text, 16)
    except ValueError:
        return False
    return True


def speed_chain(
    speeds_m_s: Sequence[float],
    *,
    engine: str,
    model: str,
    kinematics: str,
    params: WagonParameters,
    analysis: str,
    settings: Any,
    solver: SolverSettings | None = None,
    direction: Direction = "forward",
    seeded: bool = True,
) -> list[Task]:
    """Tasks over ``speeds_m_s`` in sweep order, each seeded by the previous one when ``seeded``.

    ``direction="forward"`` runs the speeds in ascending order,
    ``"backward"`` in descending order. With ``seeded=False`` every task
    starts from the analysis' own initial state and the two directions give
    the same tasks (same keys), so the store computes them once.
    """
    if direction not in ("forward", "backward"):
        raise ValueError(f"direction: expected forward or backward, got {direction!r}")
    ordered = sorted(float(v) for v in speeds_m_s)
    if direction == "backward":
        ordered.reverse()
    tasks: list[Task] = []
    previous: str | None = None
    for speed in ordered:
        task = Task(
            engine=engine,
            model=model,
            kinematics=kinematics,
            params=params,
            speed_m_s=speed,
            analysis=analysis,
            settings=settings,
            solver=solver,
            seed_from=previous if seeded else None,
        )
        tasks.append(task)
        previous = task.key
    return tasks


def unique_tasks(tasks: Iterable[Task]) -> list[Task]:
    """``tasks`` without repeated keys, first occurrence kept, order otherwise unchanged."""
    seen: set[str] = set()
    out: list[Task] = []
    for task in tasks:
        if task.key not in seen:
            seen.add(task.key)
            out.append(task)
    return out
