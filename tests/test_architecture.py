"""docs/architecture.md §2 import rules, checked on the source (not by importing it)."""

import ast
from pathlib import Path

import pytest

from comparison.pipeline.tasks import imported_modules

ROOT = Path(__file__).resolve().parents[1]
PROJECT = ("wagon", "reference_ode", "mbs_models", "comparison", "reports", "benchmarks")

#: package -> project packages (and exudyn) it must never import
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


#: Scripts that measure Exudyn's own cost (its C++ floor, a kinematic-tree marker, a rejected contact candidate):
#: they must build Exudyn objects
#: directly, and they live outside the engine package so that no result key hashes them.
ENGINE_MEASUREMENTS = {"benchmarks/exudyn_step_cost.py", "benchmarks/exudyn_tree_marker.py",
                       "benchmarks/random_track_exudyn.py"}


def test_only_mbs_models_imports_exudyn_among_packages():
    for package in PROJECT:
        if package == "mbs_models" or not (ROOT / package).exists():
            continue
        for path in (ROOT / package).rglob("*.py"):
            if path.relative_to(ROOT).as_posix() in ENGINE_MEASUREMENTS:
                continue
            assert "exudyn" not in _imports(path), path


def test_measurement_scripts_live_outside_the_engine_packages():
    for package in ("mbs_models", "reference_ode"):
        scripts = sorted(p.name for p in (ROOT / package).glob("*.py")
                         if "measure" in p.name or "convergence" in p.name)
        assert not scripts, f"{package} holds measurement scripts {scripts}: they belong in benchmarks/"
    assert all((ROOT / path).is_file() for path in ENGINE_MEASUREMENTS)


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
