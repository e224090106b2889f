"""docs/architecture.md §2 import rules, checked on the source (not by importing it)."""

import ast
from pathlib import Path

import pytest

from comparison.pipeline.tasks import imported_modules

ROOT = Path(__file__).resolve().parents[1]
PROJECT = ("wagon", "reference_ode", "mbs_models", "comparison", "reports", "benchmarks")

#: package -> project packages (and exudyn) it must never import; the engine libraries' own rules are below
FORBIDDEN = {
    "wagon": {"reference_ode", "mbs_models", "comparison", "reports", "benchmarks", "exudyn"},
    "reference_ode": {"mbs_models", "comparison", "reports", "benchmarks", "exudyn"},
    "mbs_models": {"reference_ode", "comparison", "reports", "benchmarks"},
    # comparison reaches engines only through the registry's module:function strings
    "comparison": {"reference_ode", "mbs_models", "reports", "benchmarks", "exudyn"},
    "reports": {"reference_ode", "mbs_models", "exudyn"},
}


#: comparison's layers (docs/architecture.md §2): subpackage -> comparison subpackages it must never import
LAYERS = {
    "dynamics": {"pipeline", "study"},  # analyses over any Model: no tasks, store or study
    "pipeline": {"study"},  # tasks, store, registry, executor: no study configuration
    "study": set(),
}


def _modules(path: Path) -> set[str]:
    """Fully dotted names of the modules ``path`` imports (``from a.b import c`` gives a.b and a.b.c)."""
    return imported_modules(path.read_text(encoding="utf-8"))


def _imports(path: Path) -> set[str]:
    return {name.split(".")[0] for name in _modules(path)}


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_import_rules(package):
    folder = ROOT / package
    offenders = []
    for path in sorted(folder.rglob("*.py")):
        bad = _imports(path) & FORBIDDEN[package]
        if bad:
            offenders.append(f"{path.relative_to(ROOT)} imports {sorted(bad)}")
    assert not offenders, "\n".join(offenders)


#: The multibody engines: subpackage of mbs_models -> the engine library that only it imports. A subpackage
#: imports no other engine's subpackage or library (nor reference_ode: FORBIDDEN["mbs_models"]). An engine's
#: folder that does not exist yet, or holds no module yet, passes every rule.
ENGINE_LIBRARIES = {"exudyn": "exudyn", "mujoco": "mujoco"}

#: Scripts that measure an engine's own cost (Exudyn's C++ floor, a kinematic-tree marker, a rejected contact
#: candidate), by engine library: they must build the engine's objects directly, and they live outside the engine
#: package so that no result key hashes them.
ENGINE_MEASUREMENTS = {
    "exudyn": {"benchmarks/exudyn_step_cost.py", "benchmarks/exudyn_tree_marker.py",
               "benchmarks/random_track_exudyn.py"},
    "mujoco": {"benchmarks/mujoco_step_cost.py"},
}


def _library_offenders(root: Path, library: str) -> list[str]:
    """The project's modules under ``root`` that import ``library`` but are neither its engine's subpackage nor
    one of its measurement scripts."""
    (engine,) = (e for e, lib in ENGINE_LIBRARIES.items() if lib == library)
    offenders = []
    for package in PROJECT:
        for path in sorted((root / package).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            if rel.startswith(f"mbs_models/{engine}/") or rel in ENGINE_MEASUREMENTS.get(library, set()):
                continue
            if library in _imports(path):
                offenders.append(f"{rel} imports {library}")
    return offenders


def _engine_offenders(root: Path, engine: str) -> list[str]:
    """What the modules of ``mbs_models/<engine>`` under ``root`` import of another engine: its subpackage of
    mbs_models or its library."""
    others = set(ENGINE_LIBRARIES.values()) - {ENGINE_LIBRARIES[engine]}
    offenders = []
    for path in sorted((root / "mbs_models" / engine).rglob("*.py")):
        for name in sorted(_modules(path)):
            parts = name.split(".")
            if (parts[0] == "mbs_models" and len(parts) > 1 and parts[1] != engine) or parts[0] in others:
                offenders.append(f"{path.relative_to(root).as_posix()} imports {name}")
    return offenders


@pytest.mark.parametrize("library", sorted(ENGINE_LIBRARIES.values()))
def test_only_its_engine_subpackage_imports_an_engine_library(library):
    offenders = _library_offenders(ROOT, library)
    assert not offenders, "\n".join(offenders)


@pytest.mark.parametrize("engine", sorted(ENGINE_LIBRARIES))
def test_an_engine_subpackage_imports_no_other_engine(engine):
    offenders = _engine_offenders(ROOT, engine)
    assert not offenders, "\n".join(offenders)


def test_mbs_models_is_its_engine_subpackages_and_nothing_else():
    """mbs_models/__init__.py is outside every engine's source package, so no code version hashes it: it holds
    only its docstring, and every other module of mbs_models is in a registered engine subpackage."""
    folder = ROOT / "mbs_models"
    body = ast.parse((folder / "__init__.py").read_text(encoding="utf-8")).body
    docstring_only = len(body) == 1 and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
        and isinstance(body[0].value.value, str)
    assert docstring_only, "mbs_models/__init__.py holds only its docstring"
    loose = sorted(p.name for p in folder.glob("*.py") if p.name != "__init__.py")
    assert not loose, f"mbs_models/ holds only engine subpackages; loose modules: {loose}"
    engines = {p.parent.relative_to(folder).parts[0] for p in folder.glob("*/**/*.py")}
    unruled = engines - set(ENGINE_LIBRARIES)
    assert not unruled, f"engine subpackages without import rules (ENGINE_LIBRARIES): {sorted(unruled)}"


def test_engine_rules_catch_an_offender_and_pass_a_missing_engine(tmp_path):
    (tmp_path / "mbs_models" / "exudyn").mkdir(parents=True)
    (tmp_path / "mbs_models" / "exudyn" / "bad.py").write_text(
        "import mujoco\nfrom mbs_models import mujoco as other\n", encoding="utf-8")
    (tmp_path / "wagon").mkdir()
    (tmp_path / "wagon" / "bad.py").write_text("def f():\n    import mujoco.viewer\n", encoding="utf-8")
    assert _engine_offenders(tmp_path, "exudyn") == ["mbs_models/exudyn/bad.py imports mbs_models.mujoco",
                                                     "mbs_models/exudyn/bad.py imports mujoco"]
    assert sorted(_library_offenders(tmp_path, "mujoco")) == ["mbs_models/exudyn/bad.py imports mujoco",
                                                              "wagon/bad.py imports mujoco"]
    assert _engine_offenders(tmp_path, "mujoco") == [] and _library_offenders(tmp_path, "exudyn") == []


def test_measurement_scripts_live_outside_the_engine_packages():
    for package in ("mbs_models", "reference_ode"):
        scripts = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / package).rglob("*.py")
                         if "measure" in p.name or "convergence" in p.name)
        assert not scripts, f"{package} holds measurement scripts {scripts}: they belong in benchmarks/"
    assert all((ROOT / path).is_file() for paths in ENGINE_MEASUREMENTS.values() for path in paths)


def test_comparison_is_three_layers_and_nothing_else():
    folder = ROOT / "comparison"
    loose = sorted(p.name for p in folder.glob("*.py") if p.name != "__init__.py")
    assert not loose, f"comparison/ holds only its layers {sorted(LAYERS)}; loose modules: {loose}"
    assert {p.name for p in folder.iterdir() if p.is_dir() and p.name != "__pycache__"} == set(LAYERS)


@pytest.mark.parametrize("layer", sorted(LAYERS))
def test_comparison_layer_rules(layer):
    offenders = []
    for path in sorted((ROOT / "comparison" / layer).rglob("*.py")):
        for name in _modules(path):
            parts = name.split(".")
            if parts[0] == "comparison" and len(parts) > 1 and parts[1] in LAYERS[layer]:
                offenders.append(f"{path.relative_to(ROOT)} imports {name}")
    assert not offenders, "\n".join(offenders)


def test_layer_rule_catches_an_offender(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from comparison import study\nimport comparison.pipeline.store\n", encoding="utf-8")
    assert {"comparison.study", "comparison.pipeline.store"} <= _modules(bad)


def test_code_version_covers_what_computes_and_not_the_study():
    from comparison.pipeline.registry import ENGINES
    from comparison.pipeline.tasks import computing_sources

    sources = computing_sources()
    assert {spec.source_package for spec in ENGINES.values()} <= set(sources)
    assert "comparison/dynamics" in sources and "wagon" in sources
    assert not any(s.startswith(("comparison/study", "reports")) for s in sources)
    assert "comparison/pipeline/runners.py" in sources
    for source in sources:
        assert (ROOT / source).exists(), source


def test_no_engine_is_named_outside_its_package_and_the_registry():
    """Adding an engine is its package plus one registry entry: nothing else branches on an engine's name."""
    from comparison.pipeline.registry import BASELINE_ENGINE, ENGINES

    names = set(ENGINES)
    # a field named after an engine under test is engine-specific configuration; "reference" is also a plain word
    field_names = names - {BASELINE_ENGINE}
    offenders = []
    for package in ("wagon", "comparison", "reports"):
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.relative_to(ROOT).as_posix() == "comparison/pipeline/registry.py":
                continue
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.Constant) and node.value in names:
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno} names engine {node.value!r}")
                if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and any(
                        n in node.target.id for n in field_names):
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno} field {node.target.id}")
    assert not offenders, "\n".join(offenders)
