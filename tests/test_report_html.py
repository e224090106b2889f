"""The HTML report: rendered through the real ``wagon-study report`` code path on a tiny study.

The tiny study (``comparison.study.config.tiny_config``) is ``--quick`` on one model and fewer speeds; it
runs every role and every variant, so every section of the report has data.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pytest

from comparison.pipeline.store import ResultStore
from reports.html import SECTIONS, stored_value

#: The real tiny study and its report, rendered and read in a browser.
pytestmark = pytest.mark.integration

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]


@pytest.fixture(scope="module")
def report(tiny_report) -> Path:
    return tiny_report  # computed once per test run (tests/conftest.py)


class _Cells(HTMLParser):
    """Collects every tag's attributes (for the self-containment and the numbers checks)."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str | None]]] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


def _tags(path: Path) -> list[tuple[str, dict[str, str | None]]]:
    p = _Cells()
    p.feed(path.read_text(encoding="utf-8"))
    return p.tags


def test_report_writes_html_and_csv_for_every_figure(report: Path):
    html = (report / "index.html").read_text(encoding="utf-8")
    n_img = html.count("<img ")
    csvs = list((report / "data").glob("*.csv"))
    # one CSV per figure (reports.html.Figures writes both together)
    assert n_img == len(csvs) > 0
    for sid, _ in SECTIONS:
        assert f'<section id="{sid}">' in html
        assert f'href="#{sid}"' in html  # table of contents
    assert 'id="verdict-matrix"' in html and (report / "metrics.csv").exists()


def test_report_is_self_contained(report: Path):
    html = (report / "index.html").read_text(encoding="utf-8")
    for tag, attrs in _tags(report / "index.html"):
        for name in ("src", "href"):
            value = attrs.get(name) or ""
            assert not re.match(r"\s*(https?:)?//", value, re.I), (tag, name, value[:80])
            if name == "src" and name in attrs:
                assert value.startswith("data:"), (tag, value[:80])
        assert not (tag == "script" and attrs.get("src")), "external script"
        assert not (tag == "link" and attrs.get("href")), "linked resource"
    assert not re.search(r"url\(\s*['\"]?\s*(https?:)?//", html, re.I)
    assert "@import" not in html


def test_report_numbers_equal_the_stored_results(report: Path):
    store = ResultStore(report / "store")
    checked = 0
    for tag, attrs in _tags(report / "index.html"):
        if tag != "td" or attrs.get("data-key") is None:
            continue
        entry = json.loads(store.path(attrs["data-key"]).read_text(encoding="utf-8"))
        expected = stored_value(entry, attrs["data-path"]) * float(attrs["data-scale"])
        # exact: the report must embed the stored number itself (times its stated unit factor), never a rounding
        assert float(attrs["data-value"]) == expected, attrs
        checked += 1
    assert checked > 0
    # and every shown rounding says how many significant digits it keeps
    assert "significant digits" in (report / "index.html").read_text(encoding="utf-8")


def test_parameter_table_cells_are_single_values(report: Path):
    """Every cell of the parameter table is one number or word, never a whole section."""
    from reports.html import PARAMETER_SYMBOLS
    from wagon.parameters import load_preset

    params = load_preset("paper")
    html = (report / "index.html").read_text(encoding="utf-8")
    table = re.search(r'<table id="parameter-table">(.*?)</table>', html, re.S).group(1)
    rows = re.findall(r"<tr>(.*?)</tr>", table, re.S)[1:]
    assert rows
    for row in rows:
        cells = re.findall(r"<td>(.*?)</td>", row, re.S)
        key, values = cells[1], cells[3:]
        section, name = key.split(".")
        assert hasattr(getattr(params, section), name), key  # a real field of wagon.parameters
        for v in values:
            assert "=" not in v and ";" not in v, (key, v)
            # numbers, booleans, or one of an enumerated field's names (lever arms, track kind, spectrum)
            assert re.fullmatch(r"-?[0-9.e+-]+|True|False|half|full|cosine|random|fra-[1-6]|german-(low|high)", v), (
                key, v)
    # every symbol names a real field (a renamed field cannot leave a stale row)
    for section, name in PARAMETER_SYMBOLS:
        assert hasattr(getattr(params, section), name), (section, name)


def test_solver_table_shows_each_engines_stored_settings(report: Path):
    html = (report / "index.html").read_text(encoding="utf-8")
    table = re.search(r'<table id="solver-table">(.*?)</table>', html, re.S).group(1)
    assert "method=rk44" in table and "method=rk4," in table
    assert "engine default (not recorded)" not in table


def _browser_available() -> bool:
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return False
    return Path(CHROMIUM).exists() or shutil.which("chromium") is not None


@pytest.mark.skipif(not _browser_available() and not os.environ.get("CI"),
                    reason="chromium or playwright absent (CI installs them and must run this test)")
def test_report_renders_in_a_headless_browser(report: Path):
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 390, "height": 844})  # a narrow (phone) screen
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto((report / "index.html").resolve().as_uri())
            page.wait_for_load_state("load")
            # the study's answer is on the first screen, even a phone's: the summary table starts within it
            top = page.eval_on_selector("#summary-table", "t => t.getBoundingClientRect().top")
            assert 0 <= top < 844, top
            widths = page.eval_on_selector_all("img", "imgs => imgs.map(i => i.complete ? i.naturalWidth : 0)")
            assert widths and all(w > 0 for w in widths), widths
            for sid, title in SECTIONS:
                assert page.locator(f"section#{sid} h2").inner_text().strip() == title
            assert page.locator("#verdict-matrix td[data-verdict]").count() > 0
            # the page fits a narrow screen: nothing wider than the viewport except inside scroll boxes
            overflow = page.evaluate("document.documentElement.scrollWidth - window.innerWidth")
            assert overflow <= 1, overflow
        finally:
            browser.close()
    assert errors == []


def test_tiny_study_engine_metrics_pass_and_no_cell_is_missing(report: Path):
    """The study's headline claim on the tiny study: every engine-error metric passes, or is N/A with its
    reason (a chaotic speed, where no orbit exists and trajectories diverge from round-off), and the main
    job's plan computes every metric it shows (issue 13.3: no MISSING cell it could have computed)."""
    import csv

    with (report / "metrics.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    engine = [r for r in rows if r["comparison"].startswith("engine:")]
    assert engine
    assert [r for r in engine if r["verdict"] not in ("pass", "n/a")] == []
    assert all(r["detail"] for r in engine if r["verdict"] == "n/a")  # N/A always says why
    assert [(r["case"], r["analysis"], r["speed_kmh"]) for r in rows if r["verdict"] == "missing"] == []


def test_report_shows_the_stored_regime_map(report: Path):
    html = (report / "index.html").read_text(encoding="utf-8")
    section = html[html.index('<section id="regime-maps">'):]
    section = section[: section.index("</section>")]
    # the tiny study's map: 2 depths x 1 speed, every cell computed (none missing), figure and data embedded
    assert 'id="fig-regime_map_depth"' in section and "missing" not in section
    assert 'class="regime-routes"' in section  # how many cells each route concluded
    rows = (report / "data" / "regime_map_depth.csv").read_text(encoding="utf-8").splitlines()
    assert len(rows) > 1


def test_the_answer_comes_first_and_the_long_table_is_folded(report: Path):
    html = (report / "index.html").read_text(encoding="utf-8")
    # the summary before the contents and every other section
    assert html.index('<section id="summary">') < html.index('<nav id="toc">') < html.index('<section id="verdict">')
    summary = html[html.index('<section id="summary">'):html.index('<nav id="toc">')]
    assert "engine-vs-reference metrics pass" in summary and 'id="summary-table"' in summary
    # every metric in a folded table, the worst above it
    folded = r'<details><summary>Every metric \(\d+ rows\)</summary><div class="scroll"><table id="metrics-table">'
    assert re.search(folded, html)
    assert html.index('id="worst-metrics"') < html.index('id="metrics-table"')


def test_the_regime_map_is_a_coloured_map_with_its_cells_as_data(report: Path):
    import csv

    rows = list(csv.DictReader((report / "data" / "regime_map_depth.csv").open(encoding="utf-8")))
    assert rows and {"speed_kmh", "regime", "settled", "mle_per_s"} <= set(rows[0])


def test_the_findings_section_has_one_answered_row_per_finding_script(report: Path):
    """Each script in findings/ ran when the report was rendered (reports/html_findings.py) and answered."""
    from reports.html_findings import finding_scripts

    html = (report / "index.html").read_text(encoding="utf-8")
    section = html[html.index('<section id="engine-findings">'):]
    section = section[: section.index("</section>")]
    body = re.search(r'<table id="findings-table">.*?<tbody>(.*?)</tbody>', section, re.S).group(1)
    rows = re.findall(r"<tr>(.*?)</tr>", body, re.S)
    scripts = finding_scripts()
    assert len(rows) == len(scripts) > 0
    for row, script in zip(rows, scripts, strict=True):
        assert f"<code>findings/{script.name}</code>" in row
        assert 'data-finding="failed"' not in row, row  # every real script answered
