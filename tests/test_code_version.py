"""Result keys follow the code that computes results, not its comments and docstrings.

An edit of a comment in ``wagon/files.py`` re-keyed every stored result: a 24-minute recompute of the main job
for a typo. The code version now hashes each computing module's syntax tree without docstrings.
"""

from __future__ import annotations

from pathlib import Path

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
    assert "mbs_models/engine.py" in exu and not any(f.startswith("reference_ode/") for f in exu)


def test_an_edit_of_one_engine_leaves_the_others_keys(tmp_path, monkeypatch):
    """Editing reference_ode's code re-keys the reference's tasks only."""
    import shutil

    from comparison.pipeline import tasks

    root = tmp_path / "root"
    for source in ("wagon", "comparison", "reference_ode", "mbs_models"):
        shutil.copytree(ROOT / source, root / source, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(tasks, "ROOT", root)
    tasks.code_version.cache_clear()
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
