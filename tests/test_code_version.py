"""Result keys follow the code that computes results, not its comments and docstrings.

An edit of a comment in ``wagon/files.py`` re-keyed every stored result: a 24-minute recompute of the main job
for a typo. The code version now hashes each computing module's syntax tree without docstrings.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from comparison.pipeline.tasks import code_fingerprint, computing_sources

ROOT = Path(__file__).resolve().parents[1]


def _edited(path: str, old: str, new: str) -> tuple[str, str]:
    text = (ROOT / path).read_text(encoding="utf-8")
    assert old in text, (path, old)
    return text, text.replace(old, new, 1)


def test_a_docstring_or_comment_edit_in_wagon_files_keeps_the_fingerprint():
    text, doc = _edited("wagon/files.py", "Output files that a reader never sees half-written",
                        "Output files a reader never sees half written (reworded)")
    assert code_fingerprint(doc) == code_fingerprint(text)
    _, comment = _edited("wagon/files.py", "# the temporary sibling's name", "# the temporary file's name, reworded,")
    assert code_fingerprint(comment) == code_fingerprint(text)
    _, function_doc = _edited("wagon/files.py", "Flush a folder's entries to disk", "Flush the entries of a folder")
    assert code_fingerprint(function_doc) == code_fingerprint(text)


def test_a_code_edit_changes_the_fingerprint():
    text, code = _edited("wagon/files.py", 'LOCK_NAME = ".wagon-study.lock"',
                         'LOCK_NAME = ".wagon-study.lck"')
    assert code_fingerprint(code) != code_fingerprint(text)
    # a string that is not a docstring is code
    text, message = _edited("wagon/files.py", "is a symbolic link; give the path", "is a link; give the path")
    assert code_fingerprint(message) != code_fingerprint(text)


def test_a_body_that_is_only_a_docstring_stays_valid_code():
    assert code_fingerprint('def f():\n    """only this"""\n') == code_fingerprint("def f():\n    pass\n")


def test_the_report_is_not_part_of_any_key():
    sources = computing_sources()
    assert "wagon" in sources and not any(s.startswith("reports") for s in sources)


def _rel(files) -> set[str]:
    return {p.relative_to(ROOT).as_posix() for p in files}


def test_an_engines_key_covers_what_its_tasks_import_and_nothing_else():
    """A task's key hashes its runners, the analyses and vocabulary they import, and its own engine."""
    from comparison.pipeline.tasks import computing_files

    ref, exu = _rel(computing_files("reference")), _rel(computing_files("exudyn"))
    for files in (ref, exu):
        assert {"comparison/pipeline/runners.py", "comparison/dynamics/orbits.py", "wagon/model.py"} <= files
        assert not any(f.startswith(("reports/", "comparison/study/", "benchmarks/", "tests/")) for f in files)
        assert "comparison/pipeline/store.py" not in files  # where a result is kept is not how it is computed
    assert "reference_ode/model.py" in ref and not any(f.startswith("mbs_models/") for f in ref)
    assert "mbs_models/exudyn/engine.py" in exu and not any(f.startswith("reference_ode/") for f in exu)
    # Exudyn's source package is a sub-folder: nothing of mbs_models beside it (another engine) enters its key
    assert not any(f.startswith("mbs_models/") and not f.startswith("mbs_models/exudyn/") for f in exu)


def _copied_root(tmp_path, monkeypatch):
    """The tasks module pointed at a copy of the computing packages, which a test may then edit."""
    import shutil

    from comparison.pipeline import tasks

    root = tmp_path / "root"
    for source in ("wagon", "comparison", "reference_ode", "mbs_models"):
        shutil.copytree(ROOT / source, root / source, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(tasks, "ROOT", root)
    tasks.code_version.cache_clear()
    return tasks, root


def _append_code(path: Path, code: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    text = path.read_text(encoding="utf-8") if path.exists() else ""
    path.write_text(text + f"\n{code}\n", encoding="utf-8")


def test_an_edit_of_one_engine_leaves_the_others_keys(tmp_path, monkeypatch):
    """Editing reference_ode's code re-keys the reference's tasks only."""
    tasks, root = _copied_root(tmp_path, monkeypatch)
    try:
        before = {e: tasks.code_version(e) for e in ("reference", "exudyn")}
        newton = root / "reference_ode" / "newton.py"
        newton.write_text(newton.read_text(encoding="utf-8") + "\nEDITED = 1\n", encoding="utf-8")
        tasks.code_version.cache_clear()
        after = {e: tasks.code_version(e) for e in ("reference", "exudyn")}
    finally:
        tasks.code_version.cache_clear()
    assert after["exudyn"] == before["exudyn"]
    assert after["reference"] != before["reference"]


def test_an_edit_of_a_sibling_engine_in_mbs_models_leaves_exudyns_key(tmp_path, monkeypatch):
    """Exudyn's source package is mbs_models/exudyn, beside mbs_models/mujoco: code added to the sibling (a
    package of its own, with its folder among the computing sources as a registered engine's is) re-keys
    none of Exudyn's tasks, while an edit in mbs_models/exudyn does."""
    tasks, root = _copied_root(tmp_path, monkeypatch)
    monkeypatch.setattr(tasks, "COMPUTING_SOURCES", (*tasks.COMPUTING_SOURCES, "mbs_models/mujoco"))
    try:
        before = {e: tasks.code_version(e) for e in ("reference", "exudyn")}
        _append_code(root / "mbs_models" / "mujoco" / "__init__.py", "EDITED = 1")
        _append_code(root / "mbs_models" / "mujoco" / "edited.py", "EDITED = 2")
        tasks.code_version.cache_clear()
        sibling = {e: tasks.code_version(e) for e in ("reference", "exudyn")}
        exudyn_files = {p.relative_to(root).as_posix() for p in tasks.computing_files("exudyn")}
        _append_code(root / "mbs_models" / "exudyn" / "copies.py", "EDITED = 3")
        tasks.code_version.cache_clear()
        own = tasks.code_version("exudyn")
    finally:
        tasks.code_version.cache_clear()
    assert sibling == before
    assert not any(f.startswith("mbs_models/mujoco/") for f in exudyn_files)
    assert "mbs_models/exudyn/copies.py" in exudyn_files and own != before["exudyn"]


def test_a_runner_slice_is_its_definition_and_what_it_names():
    from comparison.pipeline.tasks import runner_slice

    source = '''"""doc"""
import math
from comparison.dynamics import orbits as o
from comparison.dynamics.hunting import critical_speeds

LIMIT = 3


def helper(x):
    return o.match_multipliers(x, x) + LIMIT


def run_a(task, seed):
    """runner a"""
    return helper(task)


def run_b(task, seed):
    from comparison.dynamics.lyapunov import mle_from_orbit
    return critical_speeds(math.pi, mle_from_orbit)
'''
    fa, ma = runner_slice(source, "run_a")
    fb, mb = runner_slice(source, "run_b")
    assert {"comparison.dynamics", "comparison.dynamics.orbits"} <= ma and "comparison.dynamics.hunting" not in ma
    assert {"math", "comparison.dynamics.hunting", "comparison.dynamics.lyapunov"} <= mb
    assert "comparison.dynamics.orbits" not in mb
    # another runner's edit, a constant it does not use, a docstring: not in the slice; its helper's constant is
    assert runner_slice(source.replace("math.pi", "math.e"), "run_a")[0] == fa
    assert runner_slice(source.replace('"""runner a"""', '"""reworded"""'), "run_a")[0] == fa
    assert runner_slice(source.replace("LIMIT = 3", "LIMIT = 4"), "run_a")[0] != fa
    assert runner_slice(source.replace("LIMIT = 3", "LIMIT = 4"), "run_b")[0] == fb
    with pytest.raises(KeyError, match="run_c"):
        runner_slice(source, "run_c")


def test_an_edit_of_one_analysis_rekeys_its_tasks_only(tmp_path, monkeypatch):
    """Editing the hunting runner, or the hunting algorithm, re-keys the hunting tasks and leaves the ride's and the
    static state's; a runner added beside them re-keys nothing."""
    from comparison.pipeline.analyses import ANALYSES

    tasks, root = _copied_root(tmp_path, monkeypatch)
    runners = root / "comparison" / "pipeline" / "runners.py"
    paths = {name: ANALYSES[name].runner_path for name in ("hunting", "ride", "static_modes")}

    def versions():
        tasks.code_version.cache_clear()
        return {name: tasks.code_version("reference", path) for name, path in paths.items()}

    try:
        before = versions()
        _append_code(runners, "def run_new(task, seed):\n    return None")
        added = versions()
        text = runners.read_text(encoding="utf-8")
        runners.write_text(text.replace("model = task.build_model()\n    return TaskOutput(critical_speeds(",
                                        "model = task.build_model()\n    model = model\n    return TaskOutput("
                                        "critical_speeds(", 1), encoding="utf-8")
        runner_edit = versions()
        _append_code(root / "comparison" / "dynamics" / "hunting.py", "EDITED = 1")
        algorithm_edit = versions()
    finally:
        tasks.code_version.cache_clear()
    assert added == before
    assert runner_edit["hunting"] != before["hunting"]
    assert algorithm_edit["hunting"] != runner_edit["hunting"]
    for name in ("ride", "static_modes"):
        assert before[name] == runner_edit[name] == algorithm_edit[name]
