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
