"""Render the study's ``index.html`` from the result store alone (it never simulates).

One self-contained file: figures are inline base64 PNGs, the style sheet is
inline, there is no script and no external URL, so it opens offline. Next to
it, ``data/<figure>.csv`` holds the series of every figure and ``metrics.csv``
every metric.

Numbers in tables are shown rounded to :data:`SIG_DIGITS` significant digits;
every such cell carries the exact value in ``data-value`` (Python ``repr``),
and cells that show a stored number also carry ``data-key`` (the task key) and
``data-path`` (where the number sits in that stored entry, ``/``-separated)
and ``data-scale`` (the unit factor applied), so a reader -- or a test -- can
check each one against the store.
"""

from __future__ import annotations

import base64
import concurrent.futures as cf
import csv
import dataclasses
import html
import importlib.metadata
import math
import multiprocessing
import platform
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path

import numpy as np

from comparison.dynamics.lyapunov import mle_from_orbit
from comparison.dynamics.orbits import FD_REL_STEP
from comparison.dynamics.results import LyapunovResult
from comparison.pipeline.analyses import FAMILY_SECTIONS, METRIC_FAMILIES
from comparison.pipeline.registry import BASELINE_ENGINE, ENGINES, EngineTolerances, engine_spec
from comparison.pipeline.runners import (
    BruteForcePoint,
    FdStepResult,
    RosensteinPair,
    SettlingResult,
    StaticModesResult,
    bogie_coordinate,
)
from comparison.pipeline.store import ResultStore
from comparison.pipeline.tasks import code_version
from comparison.study.claims import AMPLITUDE_REL_TOL, PAPER_AMPLITUDES_MM, Claim, _regime_text, paper_claims
from comparison.study.config import CASE_GROUPS, REF_EXACT, REF_PAPER, Variant, comparison_engines, comparison_kind
from comparison.study.metrics import (
    EXCEEDS,
    METHOD_TOL,
    MLE_FLOOR_PER_S,
    MLE_SIGMAS,
    MODELLING_TOL,
    NOT_APPLICABLE,
    PASS,
    VERDICT_ORDER,
    Metric,
    _fmt_brackets,
    bifurcation_brackets,
    compute_metrics,
    ok_result,
    orbit_of,
    regime_for,
    verdict_matrix,
    vote_matrix,
)
from comparison.study.plan import PlannedTask, StudyPlan, load, signals_of
from reports.figures import Panel, Series, figure_png, panel_figure, write_panels_csv
from reports.html_findings import findings_body, run_findings
from reports.html_full import full_body
from reports.html_hunting import hunting_body
from reports.html_regime import regime_maps_body
from reports.html_ride import ride_body
from wagon.files import atomic_open_text, atomic_write_text
from wagon.layout import kind_layout
from wagon.model import dof_names
from wagon.parameters import WagonParameters
from wagon.units import MM_PER_M, kmh_to_m_s

SIG_DIGITS = 4
#: The report's files in its folder.
INDEX_HTML = "index.html"
METRICS_CSV = "metrics.csv"
DATA_DIR = "data"
MM = MM_PER_M

SECTIONS = (
    ("summary", "The answer"),
    ("verdict", "Verdict matrix"),
    ("provenance", "Provenance"),
    ("claims", "The paper's claims and what this study finds"),
    ("bifurcation", "Bifurcation diagrams"),
    ("lyapunov", "Maximum Lyapunov exponent vs speed"),
    ("figure-set", "The paper's figure set"),
    ("half-quarter", "Half vs quarter model"),
    ("settling", "Transient settling: why short transients look chaotic"),
    ("nonlinear", "Nonlinear case: contact loss and chaos (empty wagon)"),
    ("regime-maps", "Regime maps"),
    ("full", "Full 3D wagon"),
    ("ride", "Ride and running safety"),
    ("hunting", "Hunting and critical speed"),
    ("engine-findings", "Findings about the engines"),
    ("metrics", "All engine-vs-reference metrics"),
    ("failures", "Failed or unconverged tasks"),
    ("data", "Data files"),
)

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0 auto;max-width:1100px;padding:0 12px;
line-height:1.45;color:#1a1a1a}
h1{font-size:1.5em}h2{font-size:1.25em;border-bottom:1px solid #ccc;margin-top:2em}h3{font-size:1.05em}
img{max-width:100%;height:auto;display:block;margin:8px 0}
.scroll{overflow-x:auto;max-width:100%}
table{border-collapse:collapse;font-size:.85em;margin:8px 0}
th,td{border:1px solid #bbb;padding:3px 6px;text-align:left;vertical-align:top}
th{background:#f0f0f0}
.na{background:#f4f4f4}.pass{background:#d7f0d7}.fail{background:#f6cccc}.missing{background:#eeeeee}
.exceeds{background:#fbe9c6}
.reproduced{background:#d7f0d7}.not-reproduced{background:#f6cccc}.not-evaluated{background:#eeeeee}
.note{font-size:.9em;color:#444}
nav ol{columns:2;font-size:.95em}
#summary table{font-size:.9em}#summary h2{margin-top:.6em}
details>summary{cursor:pointer;font-weight:600;margin:6px 0}
@media (max-width:600px){nav ol{columns:1}body{padding:0 6px}table{font-size:.75em}}
"""


# -- small HTML helpers ----------------------------------------------------------------------------


def esc(text: object) -> str:
    return html.escape(str(text), quote=True)


def fmt(x: float, sig: int = SIG_DIGITS) -> str:
    x = float(x)
    if math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{sig}g}"


def num(x: float, *, key: str | None = None, path: str | None = None, scale: float = 1.0, cls: str = "") -> str:
    """A table cell with the rounded value shown and the exact one in ``data-value``."""
    attrs = f' data-value="{esc(repr(float(x)))}"'
    if key is not None:
        attrs += f' data-key="{esc(key)}" data-path="{esc(path)}" data-scale="{esc(repr(float(scale)))}"'
    c = f' class="{cls}"' if cls else ""
    return f"<td{c}{attrs}>{esc(fmt(x))}</td>"


def table(header: Sequence[str], rows: Iterable[str], caption: str = "", attrs: str = "") -> str:
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    cap = f"<caption>{esc(caption)}</caption>" if caption else ""
    body = "".join(f"<tr>{r}</tr>" for r in rows)
    return f'<div class="scroll"><table{attrs}>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></div>'


def td(text: object, cls: str = "") -> str:
    c = f' class="{cls}"' if cls else ""
    return f"<td{c}>{esc(text)}</td>"


def stored_value(entry_json: dict, path: str) -> float:
    """The number at ``path`` (``/``-separated keys and indices) of a stored entry's JSON dict."""
    node: object = entry_json
    for part in path.split("/"):
        node = node[int(part)] if isinstance(node, list) else node[part]  # type: ignore[index]
    if isinstance(node, str):
        return {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}[node]
    return float(node)  # type: ignore[arg-type]


# -- the report -------------------------------------------------------------------------------------


def render_png(panels: Sequence[Panel], ncols: int) -> bytes:
    """PNG bytes of one panel figure (a module-level function, so a worker process can run it)."""
    return figure_png(panel_figure(panels, ncols=ncols))


@dataclass
class Figures:
    """Collects the figures: each is written as CSV at once and embedded as PNG.

    Drawing is most of a rerender's time, so figures are drawn in ``pool``
    (worker processes) while the sections are assembled: :meth:`add` returns
    the HTML with a placeholder, :meth:`embed` puts each PNG in its place.
    Without a pool they are drawn in this process, with the same result.
    """

    out: Path
    pool: cf.Executor | None = None
    pending: dict[str, cf.Future[bytes] | bytes] = field(default_factory=dict)
    #: data files written, relative to ``out`` (what the report lists: never a file it did not write)
    csv_files: list[str] = field(default_factory=list)

    def add(self, name: str, panels: Sequence[Panel], caption: str, ncols: int = 2) -> str:
        data = self.out / DATA_DIR
        data.mkdir(parents=True, exist_ok=True)
        write_panels_csv(data / f"{name}.csv", panels)
        self.csv_files.append(f"{DATA_DIR}/{name}.csv")
        token = f"@@figure-{len(self.pending)}@@"
        self.pending[token] = (
            self.pool.submit(render_png, tuple(panels), ncols) if self.pool else render_png(panels, ncols)
        )
        return (f'<figure id="fig-{esc(name)}"><img alt="{esc(caption)}" src="data:image/png;base64,{token}">'
                f'<figcaption class="note">{esc(caption)} Data: <code>data/{esc(name)}.csv</code>.'
                "</figcaption></figure>")

    def add_drawn(self, name: str, draw: Callable[..., bytes], args: tuple, write_csv: Callable[[Path], object],
                  caption: str) -> str:
        """:meth:`add` for a figure that is not a panel grid: ``draw(*args)`` gives its PNG (module-level, so a
        worker process can run it), ``write_csv(path)`` its data."""
        data = self.out / DATA_DIR
        data.mkdir(parents=True, exist_ok=True)
        write_csv(data / f"{name}.csv")
        self.csv_files.append(f"{DATA_DIR}/{name}.csv")
        token = f"@@figure-{len(self.pending)}@@"
        self.pending[token] = self.pool.submit(draw, *args) if self.pool else draw(*args)
        return (f'<figure id="fig-{esc(name)}"><img alt="{esc(caption)}" src="data:image/png;base64,{token}">'
                f'<figcaption class="note">{esc(caption)} Data: <code>data/{esc(name)}.csv</code>.'
                "</figcaption></figure>")

    def embed(self, html: str) -> str:
        """``html`` with every placeholder replaced by its base64 PNG."""
        for token, png in self.pending.items():
            data = png.result() if isinstance(png, cf.Future) else png
            html = html.replace(token, base64.b64encode(data).decode("ascii"), 1)
        return html


def qlabel(name: str) -> str:
    return f"{name} - static [{'mrad' if name.endswith('pitch') else 'mm'}]"


@dataclass(frozen=True)
class ReportFiles:
    """What :func:`render_report` wrote.

    Attributes
    ----------
    index : Path
        ``out/index.html``.
    files : tuple of str
        Every file written, relative to ``out`` (``index.html``, ``metrics.csv``, ``data/*.csv``).
    """

    index: Path
    files: tuple[str, ...]


def render_report(
    plan: StudyPlan, store: ResultStore, out: Path, study_wall_s: float | None = None, workers: int = 1
) -> ReportFiles:
    """Write ``out/index.html`` (and ``out/data/*.csv``, ``out/metrics.csv``), each atomically.

    ``workers`` > 1 draws the figures in that many worker processes (spawned: the
    report may run after Exudyn or numba were imported).
    """
    out.mkdir(parents=True, exist_ok=True)
    if workers > 1:
        with cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            return _render(plan, store, out, study_wall_s, Figures(out, pool))
    return _render(plan, store, out, study_wall_s, Figures(out))


def _render(
    plan: StudyPlan, store: ResultStore, out: Path, study_wall_s: float | None, figs: Figures
) -> ReportFiles:
    # first, before any figure is drawn: one finding script times Exudyn, so nothing of the report runs beside it
    findings = run_findings()
    metrics = compute_metrics(plan, store)
    write_metrics_csv(out / METRICS_CSV, metrics)
    parts = [
        _summary_section(metrics),
        _verdict_section(metrics, plan.config),
        _provenance_section(plan, store, study_wall_s),
        _claims_section(paper_claims(plan, store)),
        _bifurcation_section(plan, store, figs),
        _lyapunov_section(plan, store, figs),
        _figure_set_section(plan, store, figs),
        _half_quarter_section(plan, store, figs),
        _settling_section(plan, store, figs),
        _nonlinear_section(plan, store, figs, metrics),
        _section("regime-maps", regime_maps_body(plan, store, figs.add_drawn)),
        _section("full", full_body(plan, store, metrics, figs.add, num, td, table)),
        _section("ride", ride_body(plan, store, metrics, figs.add, num, td, table)),
        _section("hunting", hunting_body(plan, store, metrics, figs.add, num, td, table)),
        _section("engine-findings", findings_body(findings, td, table, fmt)),
        _metrics_section(metrics, plan.config.tested, _fd_steps_body(plan, store)),
        _failures_section(plan, store),
        _data_section(figs.csv_files),  # last: every figure section has added its files
    ]
    toc = "".join(f'<li><a href="#{sid}">{esc(title)}</a></li>' for sid, title in SECTIONS)
    doc = (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>wagon-study report ({esc(plan.config.name)})</title><style>{CSS}</style></head><body>"
        f"<h1>wagon-study: {esc(_engines_text(plan.config.tested))} vs reference ODE on the freight wagon of "
        "Yang, Wang &amp; Zhao (2022)</h1>"
        f'<p class="note">Study configuration <b>{esc(plan.config.name)}</b>. Every number and figure below comes '
        "from a stored task result (the findings about the engines' from their scripts, run with this report); "
        f"numbers are rounded to {SIG_DIGITS} significant digits (exact values in each "
        f"cell's <code>data-value</code> and in the CSV files). Displacements in mm and pitch in mrad relative to "
        f"static equilibrium; speeds in km/h; exponents in 1/s.</p>"
        + parts[0]
        + f'<nav id="toc"><h2>Contents</h2><ol>{toc}</ol></nav>'
        + "".join(parts[1:])
        + "</body></html>"
    )
    path = atomic_write_text(out / INDEX_HTML, figs.embed(doc))
    return ReportFiles(path, (INDEX_HTML, METRICS_CSV, *figs.csv_files))


# -- sections ---------------------------------------------------------------------------------------


def _section(sid: str, body: str) -> str:
    title = dict(SECTIONS)[sid]
    return f'<section id="{sid}"><h2>{esc(title)}</h2>{body}</section>'


def listing(words: list[str] | tuple[str, ...]) -> str:
    """Words as an English list: "a", "a and b", "a, b and c"."""
    words = list(words)
    return ", ".join(words[:-1]) + " and " + words[-1] if len(words) > 1 else "".join(words)


def _engines_text(tested: tuple[Variant, ...]) -> str:
    """The engines under test by their registry labels ("Exudyn", "Exudyn and MuJoCo", "A, B and C")."""
    return listing([engine_spec(v.engine).label for v in tested]) or "no engine"


#: Comparison kinds in the order the summary lists them.
COMPARISON_ORDER = ("engine", "cross", "modelling", "method", "prediction", "reduction")

#: Labels of the comparisons that name no engine (comparison_label gives the engines' from the registry).
COMPARISON_LABELS = {
    "modelling": "modelling difference (exact vs paper kinematics)",
    "method": ("method error of reference/exact: central differences vs the exact tangent; stepping across the "
               "flange's kinks vs locating them"),
    "prediction": "linear prediction from the layout vs each variant's spectrum (random track)",
    "reduction": "full 3D model on identical rails vs the half model (same engine and kinematics)",
}


#: Why a cell of the verdict matrix has no metric: analyses planned only in some cases, and those a forcing
#: without a period (random track) does not allow.
PLANNED_ONLY_IN = {
    "statistics": "attractor statistics: engines in the nonlinear cases",
    "psd": "spectra against the linear prediction: random-track cases",
}
PERIODIC_ANALYSES = ("poincare", "orbit", "floquet", "regime", "bifurcation_speeds")


def comparison_label(name: str) -> str:
    """A comparison's name in words: ``engine:<e>`` and ``cross:<a>:<b>`` with the engines' registry labels."""
    kind, labels = comparison_kind(name), [engine_spec(e).label for e in comparison_engines(name)]
    if kind == "engine":
        return f"engine error ({labels[0]} vs reference/exact)"
    if kind == "cross":
        return f"engines under test against each other ({labels[0]} vs {labels[1]})"
    return COMPARISON_LABELS.get(name, name)


def _comparison_order(name: str) -> int:
    kind = comparison_kind(name)
    return COMPARISON_ORDER.index(kind) if kind in COMPARISON_ORDER else len(COMPARISON_ORDER)


def _not_planned(config, case: str, analysis: str) -> str:
    if analysis in PLANNED_ONLY_IN:
        return PLANNED_ONLY_IN[analysis]
    if config.is_random(case) and analysis in PERIODIC_ANALYSES:
        return "no period on random track"
    return "not planned for this case"

#: Rows of the worst metrics shown above a folded full table.
WORST_ROWS = 12


def _ratio(m: Metric) -> float:
    """A metric's value as a multiple of its tolerance (NaN where either is not finite)."""
    if not (math.isfinite(m.value) and math.isfinite(m.tolerance)):
        return math.nan
    return m.value / m.tolerance if m.tolerance > 0 else (0.0 if m.value == 0 else math.inf)


def _summary_section(metrics: list[Metric]) -> str:
    """The study's answer on the first screen: per comparison and model kind, metrics passed, the worst margin,
    and every finding (a cell that is not PASS or N/A), each linked to where it is shown."""
    groups: dict[tuple[str, str], list[Metric]] = {}
    for m in metrics:
        groups.setdefault((m.comparison, m.model), []).append(m)
    cells = verdict_matrix(metrics)
    rows = []
    for (comp, model), ms in sorted(groups.items(), key=lambda g: (_comparison_order(g[0][0]), g[0])):
        tested = [m for m in ms if m.verdict != NOT_APPLICABLE]
        n_pass = sum(m.verdict == PASS for m in tested)
        ratios = [(r, m) for m in tested if math.isfinite(r := _ratio(m))]
        worst = max(ratios, key=lambda rm: rm[0], default=None)
        if worst is None:
            margin = td("-")
        else:
            r, m = worst
            where = f"{m.case}, {m.analysis}" + ("" if math.isnan(m.speed_kmh) else f", {m.speed_kmh:g} km/h")
            margin = td(f"{fmt(r, 2)} x tol ({where})", PASS if r <= 1 else m.verdict)
        findings = sorted({(c.case, c.analysis, c.verdict) for c in cells
                           if (c.comparison, c.model) == (comp, model) and c.verdict not in (PASS, NOT_APPLICABLE)})
        links = ", ".join(
            f'<a href="#{FAMILY_SECTIONS.get(a, "verdict")}">{esc(case)} {esc(a)}: '
            f'{esc(VERDICT_LABELS.get(v, v.upper()))}</a>' for case, a, v in findings
        ) or "none"
        # the group's worst verdict colours it: an EXCEEDS is a finding about the model, not a failure
        verdict = next((v for v in VERDICT_ORDER if any(m.verdict == v for m in tested)), PASS)
        rows.append(td(comparison_label(comp)) + td(model)
                    + td(f"{n_pass}/{len(tested)} pass" + (f" ({len(ms) - len(tested)} N/A)" if len(ms) > len(tested)
                                                             else ""), verdict.replace("/", ""))
                    + margin + f"<td>{links}</td>")
    engine_metrics: dict[str, list[Metric]] = {}
    for m in metrics:
        if comparison_kind(m.comparison) == "engine" and m.verdict != NOT_APPLICABLE:
            engine_metrics.setdefault(m.comparison, []).append(m)
    headline = ("Engine error: " + "; ".join(
        f"{engine_spec(comparison_engines(comp)[0]).label}: {sum(m.verdict == PASS for m in ms)} of {len(ms)} "
        "engine-vs-reference metrics pass" for comp, ms in engine_metrics.items())
        if engine_metrics else "No engine-vs-reference metric in this study")
    body = (f"<p><b>{esc(headline)}.</b> Per comparison and model kind: metrics passed, the worst value as a "
            "multiple of its tolerance, and each finding (a verdict-matrix cell that is not PASS or N/A), linked to "
            'where it is shown; <a href="#verdict-matrix">the verdict matrix</a> has every cell.</p>'
            + table(["comparison", "model", "metrics", "worst margin", "findings"], rows, attrs=' id="summary-table"'))
    return _section("summary", body)


#: How a verdict reads in the report (others: upper case).
VERDICT_LABELS = {EXCEEDS: "EXCEEDS THE SMALL-ANGLE BOUND"}


#: The verdict matrix's row of votes (per case and model, where two or more engines are under test).
VOTE_ROW = "vote"


def _verdict_section(metrics: list[Metric], config) -> str:
    cells = verdict_matrix(metrics)
    by = {(c.case, c.model, c.comparison, c.analysis): c for c in cells}
    votes = {(v.case, v.model, v.analysis): v
             for v in vote_matrix(cells, BASELINE_ENGINE, [t.engine for t in config.tested])}
    groups = sorted({(c.case, c.model, c.comparison) for c in cells}
                    | {(v.case, v.model, VOTE_ROW) for v in votes.values()},
                    key=lambda g: (g[0] != "paper", g[0], g[1], g[2] == VOTE_ROW, _comparison_order(g[2]), g[2]))
    rows = []
    for case, model, comp in groups:
        if comp == VOTE_ROW:
            r = td(case) + td(model) + td("vote: which implementation departs (the others agree)")
            for a in METRIC_FAMILIES:
                v = votes.get((case, model, a))
                r += (td("-", "na") if v is None else
                      f'<td class="vote" data-vote="{esc(v.vote)}" title="{esc(v.detail)}">{esc(v.vote)}</td>')
            rows.append(r)
            continue
        r = td(case) + td(model) + td(comparison_label(comp))
        for a in METRIC_FAMILIES:
            c = by.get((case, model, comp, a))
            if c is None:
                # no metric at all: the study plans no task of this analysis for this case and comparison (a task
                # planned and absent gives a MISSING metric instead)
                r += td(f"N/A ({_not_planned(config, case, a)})", "na")
                continue
            text = f"{VERDICT_LABELS.get(c.verdict, c.verdict.upper())} {c.n_pass}/{c.n_total}"
            if c.verdict == NOT_APPLICABLE:
                text = "N/A (nothing to test: a chaotic motion, or no orbit exists; see the metrics)"
            if math.isfinite(c.worst_ratio):
                text += f" (worst {fmt(c.worst_ratio, 2)} x tol)"
            r += f'<td class="{c.verdict.replace("/", "")}" data-verdict="{c.verdict}">{esc(text)}</td>'
        rows.append(r)
    body = (
        '<p>Each cell: the worst verdict over all speeds of that metric, passes / metrics, and the worst '
        'value as a multiple of its tolerance. PASS = within tolerance, FAIL = outside, MISSING = a task it needs '
        'is absent or failed; EXCEEDS THE SMALL-ANGLE BOUND = the exact and the paper\'s small-angle kinematics '
        'differ by more than the bound: a finding about the paper\'s model, not an error of either engine. '
        'Tolerances are listed in <a href="#metrics">the metrics section</a>.'
        + (" With two or more engines under test each pair of them is compared too, and a row of votes says per "
           "analysis which implementation departs: the one whose every pair differs while every other pair "
           "agrees (with three voters, the one the two others outvote); <i>all agree</i>, <i>all differ</i>, or "
           "<i>undecided</i> (a pair with no verdict, or no single departure)." if len(config.tested) > 1 else "")
        + "</p>"
        + table(["case", "model", "comparison", *METRIC_FAMILIES], rows, attrs=' id="verdict-matrix"')
    )
    return _section("verdict", body)


def _versions() -> list[tuple[str, str]]:
    out = [*((f"wagon-study code ({name}'s tasks)", code_version(name)) for name in ENGINES),
           ("python", platform.python_version()), ("platform", platform.platform())]
    engines = [d for spec in ENGINES.values() for d in spec.distributions]
    for pkg in ("numpy", "scipy", *engines, "matplotlib", "tqdm"):
        try:
            out.append((pkg, importlib.metadata.version(pkg)))
        except importlib.metadata.PackageNotFoundError:
            out.append((pkg, "not installed"))
    return out


#: Symbols of the paper (Table 1, Eqs. (1)-(9)) by (section, field of wagon.parameters); the rows of the
#: parameter table are the fields themselves (read with dataclasses.fields), so a renamed field cannot
#: leave a stale row (tests.test_report_html checks every key here is a field).
PARAMETER_SYMBOLS = {
    ("carbody", "mass_kg"): "m1",
    ("carbody", "pitch_inertia_kg_m2"): "J1",
    ("bogie", "mass_kg"): "m2",
    ("bogie", "pitch_inertia_kg_m2"): "J2",
    ("wheelset", "mass_kg"): "m3, m4",
    ("wheelset", "rolling_radius_m"): "R",
    ("primary", "stiffness_n_per_m"): "k2",
    ("primary", "damping_n_s_per_m"): "c2",
    ("secondary", "stiffness_n_per_m"): "k1",
    ("secondary", "damping_n_s_per_m"): "c1",
    ("geometry", "bogie_centre_distance_m"): "2l",
    ("geometry", "axle_distance_m"): "2L",
    ("track", "irregularity_depth_m"): "a",
    ("track", "irregularity_wavelength_m"): "d",
    ("environment", "gravity_m_per_s2"): "g",
}

#: Unit of a parameter from its name's SI suffix (wagon.parameters: "SI units in every key name"),
#: longest suffix first.
UNIT_SUFFIXES = (
    ("_n_s_per_m", "N s/m"), ("_n_per_m", "N/m"), ("_m_per_s2", "m/s^2"), ("_kg_per_m", "kg/m"),
    ("_kg_m2", "kg m^2"), ("_kg", "kg"), ("_m", "m"),
)


def parameter_unit(name: str) -> str:
    for suffix, unit in UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return "-"


def _resolved(params: WagonParameters, section: str, name: str) -> object:
    value = getattr(getattr(params, section), name)
    return getattr(params, name) if value is None and hasattr(params, name) else value


def parameter_rows(params: Sequence[WagonParameters]) -> list[tuple[str, str, str, str, list[str]]]:
    """(symbol, "section.field", unit, what, one value per case) for every field of every section."""
    rows = []
    for sec in fields(WagonParameters):
        if not (isinstance(sec.type, type) and is_dataclass(sec.type)) and not is_dataclass(
                getattr(params[0], sec.name)):
            continue  # name, description: shown as text
        for f in fields(getattr(params[0], sec.name)):
            # an unset optional (None) shows what it resolves to: the WagonParameters property of that name
            values = [_resolved(pp, sec.name, f.name) for pp in params]
            rows.append((PARAMETER_SYMBOLS.get((sec.name, f.name), "-"), f"{sec.name}.{f.name}",
                         parameter_unit(f.name), f.name.replace("_", " "), [str(v) for v in values]))
    return rows


def _solver_table(plan: StudyPlan, store: ResultStore) -> str:
    """Each engine's integrator settings as stored in its tasks' identities (the key records them)."""
    seen: dict[tuple[str, str], int] = {}
    for p in plan.items:
        e = load(store, p)
        solver = (e.identity.get("solver") if e is not None else None) or {}
        fields_ = solver.get("fields", {}) if isinstance(solver, dict) else {}
        text = ", ".join(f"{k}={v}" for k, v in sorted(fields_.items())) if fields_ else "engine default (not recorded)"
        seen[(p.variant.engine, text)] = seen.get((p.variant.engine, text), 0) + 1
    rows = [td(engine) + td(text) + td(n) for (engine, text), n in sorted(seen.items())]
    defaults = "; ".join(f"{engine_spec(t.engine).label}: {engine_spec(t.engine).methods[0]}"
                         for t in plan.config.tested)
    return ("<h3>Solver settings</h3><p>As stored with each task (part of its key). The reference integrates "
            "with its compiled classical RK4, each engine under test with its own default integrator (the first "
            f"of its registry entry; {esc(defaults or 'no engine under test')}); the fixed-step ones take steps "
            "h = T / ceil(T / max_step_s), which divide the forcing period T = d / V, so stroboscopic samples "
            "fall on steps. Adaptive tolerances (rtol, atol) are unused by fixed-step methods.</p>"
            + table(["engine", "settings", "tasks"], rows, attrs=' id="solver-table"'))


def _provenance_section(plan: StudyPlan, store: ResultStore, study_wall_s: float | None) -> str:
    c = plan.config
    rows = [td(k) + td(v) for k, v in _versions()]
    body = "<h3>Code and packages</h3>" + table(["item", "version"], rows)
    # parameters per case: every field of every section of wagon.parameters, as resolved
    header = ["symbol", "parameter", "unit", *[case.name for case in c.cases]]
    prow = [td(sym) + td(key) + td(unit) + "".join(td(v) for v in values)
            for sym, key, unit, _what, values in parameter_rows([case.params for case in c.cases])]
    body += "<h3>Parameters</h3>" + table(header, prow, attrs=' id="parameter-table"')
    body += "<p class='note'>" + " ".join(
        f"<b>{esc(case.name)}</b>: {esc(case.params.description)}" for case in c.cases) + "</p>"
    body += _solver_table(plan, store)
    # the study as variants x roles: what each variant runs, where, and with which settings
    grows = []
    for runs in c.variants:
        for group, role_runs in ((f"{g} cases" if g in CASE_GROUPS else f"{g} model", runs.roles(g))
                                 for g in runs.selectors):
            for r in role_runs:
                grows.append(td(runs.variant.label) + td(group) + td(r.role)
                             + td(", ".join(f"{v:g}" for v in sorted(r.speeds_kmh)) or "none")
                             + td(", ".join(f"{f.name}={getattr(r.settings, f.name)}" for f in fields(r.settings))))
    grows.append(td(REF_EXACT.label) + td("where an engine has no exact tangent") + td("orbit_fd")
                 + td("that engine's orbit speeds")
                 + td(", ".join(f"{f.name}={getattr(c.orbit_fd, f.name)}" for f in fields(c.orbit_fd))))
    scope = "; ".join(f"{r.variant.label}: cases {', '.join(r.cases) if r.cases else 'all'}"
                      + (f", nonlinear models {', '.join(r.nonlinear_models)}" if r.nonlinear_models else "")
                      for r in c.variants)
    body += ("<h3>Study settings: variants x roles (speeds km/h, transients in forcing periods)</h3>"
             + table(["variant", "cases", "role", "speeds", "settings"], grows, attrs=' id="study-roles"')
             + f"<p class='note'>{esc(scope)}.</p>")
    # wall times
    wall: dict[tuple[str, str], list[float]] = {}
    for p in plan.items:
        e = load(store, p)
        if e is not None:
            wall.setdefault((p.variant.label, p.role), []).append(e.wall_s)
    wrows = [td(v) + td(r) + td(len(w)) + num(sum(w)) for (v, r), w in sorted(wall.items())]
    total = sum(sum(w) for w in wall.values())
    body += ("<h3>Wall times (as stored with each task)</h3>"
             + table(["variant", "role", "tasks", "sum of task wall times [s]"], wrows)
             + f"<p>Sum over all tasks: {esc(fmt(total))} s of worker time"
             + (f"; this run of the study took {esc(fmt(study_wall_s))} s wall (reused results cost nothing)."
                if study_wall_s is not None else ".") + "</p>")
    return _section("provenance", body)


def _claims_section(claims: list[Claim]) -> str:
    rows = [td(c.claim) + td(c.finding) + f'<td class="{c.verdict.replace(" ", "-")}">{esc(c.verdict.upper())}</td>'
            + td(c.evidence) for c in claims]
    body = (
        "<p>The claims are checked on the reference with the paper's equations (reference/paper). Amplitudes are "
        "the maximum |z - z_static| over the settled period-1 orbit found by shooting; quoted values must agree "
        f"within {AMPLITUDE_REL_TOL:.0%}. A regime claim is reproduced only if the settled motion shows it; "
        "the short-transient reading is shown for comparison.</p>"
        + table(["the paper says", "this study finds", "verdict", "evidence"], rows, attrs=' id="claims-table"')
    )
    return _section("claims", body)


def _carbody_poincare(plan, store, case, model, v: Variant, role: str) -> Series:
    xs, ys = [], []
    for p in plan.select(case=case, model=model, variant=v, role=role):
        bf = ok_result(store, p, BruteForcePoint)
        if bf is None:
            continue
        q = (bf.brute.samples[:, 0] - bf.brute.q_static[0]) * MM
        xs += [p.speed_kmh] * q.size
        ys += list(q)
    return Series(f"{v.label}", v.label, np.array(xs), np.array(ys), kind="points")


def _orbit_series(plan, store, case, model, v: Variant, what: str) -> Series:
    xs, ys = [], []
    for p in plan.select(case=case, model=model, variant=v, role="orbit"):
        pt = orbit_of(store, p)
        if pt is None:
            continue
        xs.append(p.speed_kmh)
        if what == "section":
            ys.append((pt.orbit.poincare_state[0] - pt.profile.q_static[0]) * MM if pt.profile else math.nan)
        elif what == "mu":
            ys.append(float(np.abs(pt.orbit.multipliers[0])))
        elif what == "mle":
            ys.append(pt.orbit.mle_per_s)
    order = np.argsort(xs)
    return Series(v.label, v.label, np.array(xs)[order], np.array(ys)[order], kind="line")


def _metric_series(metrics: list[Metric], case, model, comparison, analysis) -> Series:
    ms = sorted((m for m in metrics if (m.case, m.model, m.comparison, m.analysis) == (case, model, comparison,
                                                                                        analysis)),
                key=lambda m: m.speed_kmh)
    test = ms[0].test if ms else ""
    return Series(f"{comparison}: {test} vs {ms[0].baseline if ms else ''}", test,
                  np.array([m.speed_kmh for m in ms]), np.array([m.value for m in ms]), kind="line")


def _bifurcation_section(plan: StudyPlan, store: ResultStore, figs: Figures, case: str = "paper") -> str:
    c = plan.config
    if case not in [x.name for x in c.cases]:
        return _section("bifurcation", "<p>The paper case is not part of this study.</p>")
    metrics = compute_metrics(plan, store)
    bs, bst = c.role_settings("bf_short"), c.role_settings("bf_settled")
    body = (
        f"<p>Car body vertical displacement at the stroboscopic samples t = nT. <b>Short transient</b>: "
        f"{bs.transient_periods} forcing periods discarded, then {bs.n_samples} samples (the paper "
        f"does not state its transient; this is the kind of diagram it draws). <b>Settled</b>: the transient "
        f"extended until the Poincaré points repeat to {bst.settle_tol:g} of the motion's size (at most "
        f"{bst.max_transient_periods} periods). <b>Shooting</b>: the period-1 orbit's section point and "
        "its leading Floquet multiplier (|mu| < 1: stable).</p>"
    )
    for model in c.models_of(case):
        variants = c.variants_of(case, model)
        panels = [
            Panel(f"{model}: short transient (paper's setting)", "speed [km/h]", qlabel("carbody_z"),
                  tuple(_carbody_poincare(plan, store, case, model, v, "bf_short") for v in variants)),
            Panel(f"{model}: settled", "speed [km/h]", qlabel("carbody_z"),
                  tuple(_carbody_poincare(plan, store, case, model, v, "bf_settled") for v in variants)),
            Panel(f"{model}: shooting, period-1 section point", "speed [km/h]", qlabel("carbody_z"),
                  tuple(_orbit_series(plan, store, case, model, v, "section") for v in variants)),
            Panel(f"{model}: shooting, leading Floquet multiplier", "speed [km/h]", "|mu|max [-]",
                  tuple(_orbit_series(plan, store, case, model, v, "mu") for v in variants), hlines=(1.0,)),
            Panel(f"{model}: Poincaré-set distance between variants", "speed [km/h]",
                  "Hausdorff distance / motion size [-]",
                  tuple(_metric_series(metrics, case, model, comp.name, "poincare") for comp in c.comparisons),
                  logy=True),
            Panel(f"{model}: orbit section-point difference", "speed [km/h]", "max |dx*| / range [-]",
                  tuple(_metric_series(metrics, case, model, comp.name, "orbit") for comp in c.comparisons),
                  logy=True),
        ]
        body += f"<h3>{esc(model)} model</h3>" + figs.add(
            f"bifurcation-{case}-{model}", panels,
            f"Bifurcation diagrams, {model} model, preset {case}: short transient, settled and shooting for every "
            "variant, and the differences between them.")
    return _section("bifurcation", body)


def _lyap_series(plan, store, case, model, v: Variant, role: str, label: str, attr: str | None = None) -> Series:
    xs, ys = [], []
    for p in plan.select(case=case, model=model, variant=v, role=role):
        if role == "rosenstein":
            r = ok_result(store, p, RosensteinPair)
            value = getattr(r, attr).mle_per_s if r is not None else math.nan
        elif role == "orbit":
            pt = orbit_of(store, p)
            value = mle_from_orbit(pt.orbit).mle_per_s if pt is not None else math.nan
        else:
            r = ok_result(store, p, LyapunovResult)
            value = r.mle_per_s if r is not None else math.nan
        xs.append(p.speed_kmh)
        ys.append(value)
    order = np.argsort(xs)
    return Series(f"{v.label} {label}", v.label, np.array(xs)[order], np.array(ys)[order], kind="line")


def static_modes(plan: StudyPlan, store: ResultStore, case: str, model: str, v: Variant) -> StaticModesResult | None:
    return ok_result(store, (plan.select(case=case, model=model, variant=v, role="static") or [None])[0],
                     StaticModesResult)


def slowest_decay(modes: StaticModesResult) -> tuple[float, int]:
    """``max Re(lambda)`` of the linear modes [1/s] (= -zeta omega of the slowest mode) and its index."""
    i = int(np.argmax(modes.eigenvalues.real))
    return float(modes.eigenvalues[i].real), i


def _lyapunov_section(plan: StudyPlan, store: ResultStore, figs: Figures) -> str:
    c = plan.config
    body = (
        "<p>Whole-system maximum Lyapunov exponent by every method: tangent-linear QR (reference, exact Jacobian), "
        f"Benettin's two trajectories (reference/exact and {esc(_engines_text(c.tested))}), and ln|mu_max| / T of "
        "the shot period-1 orbit "
        "(Floquet, every variant). The dash-dotted black line is the slowest linear decay rate max Re(lambda) = "
        "-zeta omega of the linear modes at static equilibrium (the <code>static</code> task). Where the motion "
        "is a stable period-1 orbit that stays in contact, the wagon is a linear system forced periodically "
        "(the Hertz springs are stiff and barely curved over the small motion), so its Floquet exponents are "
        "the linear modes' Re(lambda): the MLE is the decay rate of the slowest mode, the car body's, "
        "at every speed (the paper's modes give -0.00351 1/s). A zero or positive MLE needs the contact to "
        "open (the nonlinear case).</p>"
        "<p>The paper's per-coordinate reading (Rosenstein's method on one displacement signal, delay-embedded) "
        "is a <b>scalar-series estimate</b>: the divergence of neighbouring delay vectors of one coordinate "
        "over a finite record, not the system's exponent; it is shown separately.</p>"
    )
    rows = []
    for case in [x.name for x in c.cases]:
        for model in c.models_of(case):
            m = static_modes(plan, store, case, model, REF_EXACT)
            if m is None:
                continue
            lam, i = slowest_decay(m)
            key = plan.select(case=case, model=model, variant=REF_EXACT, role="static")[0].task.key
            rows.append(td(case) + td(model) + num(lam, key=key, path=f"result/eigenvalues/data/{i}/0")
                        + num(abs(m.eigenvalues[i].imag) / (2 * math.pi))
                        + num(-1.0 / lam if lam < 0 else math.inf))
    body += table(["case", "model", "max Re(lambda) [1/s]", "its |Im(lambda)| / 2 pi [Hz]", "decay time [s]"],
                  rows, caption="Slowest linear decay (reference/exact modes)", attrs=' id="decay-table"')
    for case in [x.name for x in c.cases]:
        for model in c.models_of(case):
            variants = c.variants_of(case, model)
            system = []
            for v in variants:
                system.append(_lyap_series(plan, store, case, model, v, "orbit", "Floquet"))
                if engine_spec(v.engine).has_exact_tangent:
                    system.append(_lyap_series(plan, store, case, model, v, "lyap_tangent", "tangent-QR"))
                if v != REF_PAPER:
                    system.append(_lyap_series(plan, store, case, model, v, "lyap_benettin", "Benettin"))
            modes = static_modes(plan, store, case, model, REF_EXACT)
            speeds = [p.speed_kmh for p in plan.select(case=case, model=model, role="orbit")]
            if modes is not None and speeds:
                lam, _ = slowest_decay(modes)
                system.append(Series(f"modes: max Re(lambda) = {lam:.4g} 1/s", "modes",
                                     np.array([min(speeds), max(speeds)]), np.array([lam, lam])))
            panels = [Panel(f"{case}, {model}: system MLE", "speed [km/h]", "MLE [1/s]", tuple(system), hlines=(0.0,))]
            per = []
            for v in (REF_PAPER, REF_EXACT):
                if not plan.select(case=case, model=model, variant=v, role="rosenstein"):
                    continue
                per.append(_lyap_series(plan, store, case, model, v, "rosenstein", "car body (scalar-series est.)",
                                        "carbody"))
                per.append(dataclasses.replace(_lyap_series(plan, store, case, model, v, "rosenstein",
                                                            "bogie (scalar-series est.)", "bogie"), marker="d"))
            if per:
                panels.append(Panel(f"{case}, {model}: per-coordinate Rosenstein (scalar-series estimate)",
                                    "speed [km/h]", "exponent of one signal [1/s]", tuple(per), hlines=(0.0,)))
            body += figs.add(f"lyapunov-{case}-{model}", panels,
                             f"Maximum Lyapunov exponent vs speed, {model} model, preset {case}.")
    return _section("lyapunov", body)


def _signal_panels(plan, store, case, model, speed, variants, role: str) -> list[Panel]:
    bog = bogie_coordinate(model)
    names = dof_names(model)
    jc, jb = names.index(kind_layout(model).observables.floor_bounce), names.index(bog)
    n = len(names)
    phase, poinc, hist, spec = [], [], [], []
    for v in variants:
        s = signals_of(load(store, plan.find(case, model, v, role, speed)))
        if s is None:
            continue
        zc = (s.y[:, jc] - s.q_static[jc]) * MM
        phase.append(Series(v.label, v.label, zc, s.y[:, n + jc] * MM))
        pz = (s.poincare_states[:, jc] - s.q_static[jc]) * MM
        poinc.append(Series(v.label, v.label, pz, s.poincare_states[:, n + jc] * MM, kind="points"))
        hist.append(Series(f"{v.label} car body", v.label, s.t, zc))
        # the bogie in a second line style and marker, so the two bodies differ beyond colour
        hist.append(Series(f"{v.label} {bog}", v.label, s.t, (s.y[:, jb] - s.q_static[jb]) * MM,
                           marker="d", linestyle="-" if v.label != "reference/paper" else "--"))
        if s.frequencies_hz.size:
            spec.append(Series(f"{v.label} car body", v.label, s.frequencies_hz[1:], s.amplitude[1:, jc] * MM))
    what = "attractor" if role == "signals_orbit" else "after the short transient"
    return [
        Panel(f"{speed:g} km/h, {what}: phase plane, car body", "z - z_static [mm]", "dz/dt [mm/s]", tuple(phase)),
        Panel(f"{speed:g} km/h, {what}: Poincaré section (t = nT)", "z - z_static [mm]", "dz/dt [mm/s]",
              tuple(poinc)),
        Panel(f"{speed:g} km/h, {what}: time history", "t [s]", "z - z_static [mm]", tuple(hist)),
        Panel(f"{speed:g} km/h, {what}: amplitude spectrum, car body", "f [Hz]", "amplitude [mm]", tuple(spec),
              logy=True),
    ]


def _seed_note(plan, store, case, model, variants, speed) -> str:
    """Which variants' attractor signals really started on the converged orbit."""
    unseeded = []
    for v in variants:
        e = load(store, plan.find(case, model, v, "signals_orbit", speed))
        if e is not None and not e.seed_used:
            unseeded.append(v.label)
    if not unseeded:
        return ""
    return (f"<p class='note'><b>Not on the orbit</b> for {esc(', '.join(unseeded))}: shooting did not converge "
            "at this speed, so that record started from static equilibrium without a transient.</p>")


def _figure_set_section(plan: StudyPlan, store: ResultStore, figs: Figures, case: str = "paper") -> str:
    c = plan.config
    if case not in [x.name for x in c.cases]:
        return _section("figure-set", "<p>The paper case is not part of this study.</p>")
    s, so = c.role_settings("signals"), c.role_settings("signals_orbit")
    body = (f"<p>The paper's Figs. 5-10 at {', '.join(f'{v:g}' for v in c.figure_speeds_kmh)} km/h, two "
            f"records per speed. <b>Attractor</b>: {so.n_periods} forcing periods started from the section state "
            "of the converged period-1 orbit found by shooting at that speed (the settled motion: the phase plane "
            "is the closed orbit, the Poincaré section one point). <b>Paper-like run</b>: from static equilibrium, "
            f"after a short transient of {s.transient_periods} forcing periods, {s.n_periods} periods sampled "
            f"{s.samples_per_period} times per period; its Poincaré points are the still-decaying car-body "
            "transient, not an attractor (decay time below). Spectrum one-sided, "
            f"{s.window} window over whole periods. Every variant overlaid; "
            + "; ".join(f"{engine_spec(t.engine).label} at {', '.join(f'{v:g}' for v in c.figure_speeds(t)) or 'no'}"
                        " km/h" for t in c.tested)
            + ".</p>")
    for model in c.models_of(case):
        variants = c.variants_of(case, model)
        modes = static_modes(plan, store, case, model, REF_PAPER)
        decay = ""
        if modes is not None:
            lam, _ = slowest_decay(modes)
            decay = (f" The slowest linear mode decays as exp({fmt(lam)} t): decay time 1/(zeta omega) = "
                     f"{fmt(-1.0 / lam, 3)} s, against a transient of")
        for speed in c.figure_speeds_kmh:
            T = _wavelength_m(c, case) / kmh_to_m_s(speed)
            tr = s.transient_periods * T
            body += f"<h3>{esc(model)}, {speed:g} km/h</h3>" + _seed_note(plan, store, case, model, variants, speed)
            body += figs.add(
                f"attractor-{case}-{model}-{speed:g}",
                _signal_panels(plan, store, case, model, speed, variants, "signals_orbit"),
                f"Attractor at {speed:g} km/h, {model} model: started on the shot period-1 orbit.")
            body += figs.add(
                f"signals-{case}-{model}-{speed:g}",
                _signal_panels(plan, store, case, model, speed, variants, "signals"),
                f"Paper-like run at {speed:g} km/h, {model} model: from static equilibrium after "
                f"{s.transient_periods} periods ({tr:.1f} s). The Poincaré points are the decaying car-body "
                f"transient, not chaos.{decay}{' ' + format(tr, '.1f') + ' s.' if decay else ''}")
    return _section("figure-set", body)


def _wavelength_m(c, case: str) -> float:
    """The irregularity wavelength d of a case [m] (T = d / V)."""
    return c.case(case).params.track.irregularity_wavelength_m


def _amplitude_series(plan, store, case, model, which: int) -> Series:
    from comparison.study.claims import _amplitudes_mm

    xs, ys = [], []
    for v in sorted(plan.config.grid_kmh):
        a = _amplitudes_mm(plan, store, case, model, v)
        if a is not None:
            xs.append(v)
            ys.append(a[which])
    style = "reference/paper" if model == "quarter" else "reference/exact"
    return Series(f"{model} (this study)", style, np.array(xs), np.array(ys))


def _half_quarter_section(plan: StudyPlan, store: ResultStore, figs: Figures, case: str = "paper") -> str:
    c = plan.config
    if case not in [x.name for x in c.cases]:
        return _section("half-quarter", "<p>Needs the paper case.</p>")
    panels = []
    for k, body_name in enumerate(("car body", "bogie")):
        series = [_amplitude_series(plan, store, case, m, k) for m in c.models]
        for m in c.models:
            quoted = [(v, a[k]) for (mm, v), a in PAPER_AMPLITUDES_MM.items() if mm == m]
            series.append(Series(f"{m} (paper, quoted)", "prediction", np.array([q[0] for q in quoted]),
                                 np.array([q[1] for q in quoted]), kind="points",
                                 marker="v" if m == "quarter" else "^"))
        panels.append(Panel(f"max vertical displacement, {body_name}", "speed [km/h]", "max |z - z_static| [mm]",
                            tuple(series), logy=True))
    rows = []

    for v in sorted(c.grid_kmh):
        for model in c.models:
            pt = orbit_of(store, plan.find(case, model, REF_PAPER, "orbit", v))
            if pt is None or pt.profile is None:
                rows.append(td(f"{v:g}") + td(model) + td("no orbit") + td("") + td("") + td("") + td(""))
                continue
            names = dof_names(model)
            jc, jb = names.index(kind_layout(model).observables.floor_bounce), names.index(bogie_coordinate(model))
            key = plan.find(case, model, REF_PAPER, "orbit", v).task.key
            path = "result/profile/max_rel_static/data/"
            rows.append(td(f"{v:g}") + td(model)
                        + num(pt.profile.max_rel_static[jc] * MM, key=key, path=path + str(jc), scale=MM)
                        + num(pt.profile.max_rel_static[jb] * MM, key=key, path=path + str(jb), scale=MM)
                        + num(float(np.abs(pt.orbit.multipliers[0])))
                        + num(float(np.degrees(np.angle(pt.orbit.multipliers[0])))))
    note = "" if len(c.models) > 1 else "<p>Only one model in this study: no half-vs-quarter comparison.</p>"
    body = (note + figs.add(f"half-quarter-{case}", panels, "Half vs quarter model: maximum displacement over the "
                                                            "settled period-1 orbit (reference/paper) and the paper's "
                                                            "quoted values.")
            + "<p class='note'>The leading Floquet multiplier of the period-1 orbit is a complex pair mu = "
              "|mu| exp(+-i arg mu): |mu|max &lt; 1 is stable, arg mu / (2 pi) the fraction of a turn per forcing "
              "period of the slowest transient.</p>"
            + table(["speed [km/h]", "model", "car body max [mm]", "bogie max [mm]", "|mu|max [-]",
                     "arg mu (leading) [deg]"], rows, attrs=' id="amplitude-table"'))
    return _section("half-quarter", body)


def _settling_section(plan: StudyPlan, store: ResultStore, figs: Figures, case: str = "paper") -> str:
    c = plan.config
    body = ""
    for model in c.models:
        st = ok_result(store, plan.find(case, model, REF_PAPER, "settling", 100.0), SettlingResult) if \
            100.0 in c.speeds(case, REF_PAPER, "settling") else None
        modes = ok_result(store, (plan.select(case=case, model=model, variant=REF_PAPER, role="static") or [None])[0],
                          StaticModesResult)
        if modes is not None:
            key = plan.select(case=case, model=model, variant=REF_PAPER, role="static")[0].task.key
            rows = [num(f, key=key, path=f"result/frequencies_hz/data/{i}") + num(
                        z, key=key, path=f"result/damping_ratios/data/{i}")
                    + num(1.0 / (z * 2 * math.pi * f) if z > 0 else math.inf)
                    for i, (f, z) in enumerate(zip(modes.frequencies_hz, modes.damping_ratios, strict=True))]
            body += f"<h3>{esc(model)}: linear modes (reference/paper)</h3>" + table(
                ["f [Hz]", "zeta [-]", "decay time 1/(zeta omega) [s]"], rows)
        for speed in c.speeds(case, REF_PAPER, "settling"):
            st = ok_result(store, plan.find(case, model, REF_PAPER, "settling", speed), SettlingResult)
            if st is None:
                body += f"<p>{esc(model)} {speed:g} km/h: settling run missing or failed.</p>"
                continue
            pred = st.distance[0] * np.exp(st.predicted_decay_per_s * (st.times_s - st.times_s[0])) if \
                st.distance.size else np.zeros(0)
            panels = [
                Panel(f"{model}, {speed:g} km/h: distance of the Poincaré point from the orbit", "t [s]",
                      "max_j |z_j - z*_j| / range_j [-]",
                      (Series("reference/paper, from static equilibrium", "reference/paper", st.times_s, st.distance),
                       Series(f"|mu|max^(t/T), |mu|max = {st.leading_abs_multiplier:.6f}", "prediction", st.times_s,
                              pred)), logy=True),
                Panel(f"{model}, {speed:g} km/h: car body at t = nT", "t [s]", qlabel("carbody_z"),
                      (Series("reference/paper", "reference/paper", st.times_s, st.q_rel_static[:, 0] * MM,
                              kind="points"),)),
            ]
            short_t = c.role_settings('bf_short').transient_periods * st.period_s
            body += figs.add(f"settling-{case}-{model}-{speed:g}", panels,
                             f"Settling from static equilibrium at {speed:g} km/h ({model}). The short-transient "
                             f"diagram starts sampling at t = {short_t:.1f} s; there the distance is still "
                             f"{_interp(st.times_s, st.distance, short_t)} of the range.")
    if not body:
        body = "<p>No settling runs in this study.</p>"
    intro = ("<p>The paper's car-body modes are very lightly damped, so a run from static equilibrium approaches "
             "its periodic orbit only as |mu_max|^(t/T): a short transient leaves Poincaré points spread along the "
             "decaying mode, which looks like multi-periodic or chaotic motion but converges to one point.</p>")
    return _section("settling", intro + body)


def _interp(t: np.ndarray, y: np.ndarray, at: float) -> str:
    if t.size == 0 or at < t[0] or at > t[-1]:
        return "n/a"
    return fmt(float(np.interp(at, t, y)), 3)


def _poincare_spread_mm(bf: BruteForcePoint) -> float:
    """Peak-to-peak spread of the car body's Poincaré points [mm] (0 for a period-1 motion)."""
    z = bf.brute.samples[:, 0]
    return float((z.max() - z.min()) * MM) if z.size else math.nan


def _nonlinear_one(plan: StudyPlan, store: ResultStore, figs: Figures, case: str, model: str) -> str:
    c = plan.config
    variants = c.variants_of(case, model)
    tested = [t for t in c.tested if t in variants]
    names = {t: engine_spec(t.engine).label for t in tested}
    loss, spread = [], []
    for v in variants:
        for role, label, mk in (("bf_short", "short transient", None), ("bf_settled", "settled", "d")):
            xs, ys, zs = [], [], []
            for p in plan.select(case=case, model=model, variant=v, role=role):
                bf = ok_result(store, p, BruteForcePoint)
                if bf is not None:
                    xs.append(p.speed_kmh)
                    ys.append(float(np.max(bf.contact_loss_fraction)))
                    zs.append(_poincare_spread_mm(bf))
            if not xs:
                continue
            if role == "bf_short":
                loss.append(Series(f"{v.label}", v.label, np.array(xs), np.array(ys)))
            spread.append(Series(f"{v.label} {label}", v.label, np.array(xs), np.array(zs), marker=mk))
    mle = []
    for v in variants:
        mle.append(_lyap_series(plan, store, case, model, v, "orbit", "Floquet (period-1 orbit)"))
        if engine_spec(v.engine).has_exact_tangent:
            mle.append(dataclasses.replace(
                _lyap_series(plan, store, case, model, v, "lyap_tangent", "tangent-QR"), marker="P"))
        mle.append(dataclasses.replace(_lyap_series(plan, store, case, model, v, "lyap_benettin", "Benettin"),
                                       marker="*", linestyle="-."))
    modes = static_modes(plan, store, case, model, REF_EXACT)
    speeds = [p.speed_kmh for p in plan.select(case=case, model=model, role="orbit")]
    if modes is not None and speeds:
        lam, _ = slowest_decay(modes)
        mle.append(Series(f"modes: max Re(lambda) = {lam:.4g} 1/s", "modes", np.array([min(speeds), max(speeds)]),
                          np.array([lam, lam])))
    panels = [
        Panel(f"{model}: short transient", "speed [km/h]", qlabel("carbody_z"),
              tuple(_carbody_poincare(plan, store, case, model, v, "bf_short") for v in variants)),
        Panel(f"{model}: settled", "speed [km/h]", qlabel("carbody_z"),
              tuple(_carbody_poincare(plan, store, case, model, v, "bf_settled") for v in variants)),
        Panel(f"{model}: contact loss (short-transient window)", "speed [km/h]",
              "max fraction of time out of contact [-]", tuple(loss)),
        Panel(f"{model}: Poincaré spread of the car body", "speed [km/h]", "max - min of z(nT) [mm]",
              tuple(spread), logy=True),
        Panel(f"{model}: leading Floquet multiplier, period-1 orbit", "speed [km/h]", "|mu|max [-]",
              tuple(_orbit_series(plan, store, case, model, v, "mu") for v in variants), hlines=(1.0,)),
        Panel(f"{model}: maximum Lyapunov exponent", "speed [km/h]", "MLE [1/s]", tuple(mle), hlines=(0.0,)),
    ]
    body = f"<h4>{esc(model)} model</h4>" + figs.add(
        f"nonlinear-{case}-{model}", panels,
        f"{case} ({model}): brute-force diagrams, contact loss, Poincaré spread, orbit stability and MLE, "
        f"{listing([v.label for v in variants])}.")
    rows, chaotic, periodic_loss, brackets = [], [], [], {}
    for v in variants:
        series = [(p.speed_kmh, (orbit_of(store, p) or None)) for p in plan.select(case=case, model=model, variant=v,
                                                                                    role="orbit")]
        brackets[v.label] = bifurcation_brackets([(x, o.orbit if o else None) for x, o in sorted(series)])
    for p in plan.select(case=case, model=model, variant=REF_EXACT, role="bf_short"):
        v = p.speed_kmh
        bf = ok_result(store, p, BruteForcePoint)
        st = ok_result(store, plan.find(case, model, REF_EXACT, "bf_settled", v), BruteForcePoint)
        ex = [ok_result(store, plan.find(case, model, t, "bf_short", v), BruteForcePoint) for t in tested]
        tan = ok_result(store, plan.find(case, model, REF_EXACT, "lyap_tangent", v), LyapunovResult)
        ben = ok_result(store, plan.find(case, model, REF_EXACT, "lyap_benettin", v), LyapunovResult)
        bex = [ok_result(store, plan.find(case, model, t, "lyap_benettin", v), LyapunovResult) for t in tested]
        orbit = orbit_of(store, plan.find(case, model, REF_EXACT, "orbit", v))
        r = regime_for(plan, store, case, model, REF_EXACT, v, "bf_settled" if st is not None else "bf_short")
        loss_frac = float(np.max(bf.contact_loss_fraction)) if bf is not None else math.nan
        if r is not None and r.regime == "chaotic":
            chaotic.append(v)
        if loss_frac > 0:
            periodic_loss.append(v)

        def mle_cells(x: LyapunovResult | None) -> str:
            return (num(x.mle_per_s) + num(x.uncertainty_per_s)) if x is not None else td("") + td("")

        rows.append(
            td(f"{v:g}") + num(loss_frac)
            + "".join(num(float(np.max(x.contact_loss_fraction)) if x is not None else math.nan) for x in ex)
            + num(_poincare_spread_mm(bf) if bf is not None else math.nan)
            + num(_poincare_spread_mm(st) if st is not None else math.nan)
            + td(("settled" if st.brute.settled else "cap reached") if st is not None else "")
            + td(f"{_regime_text(r)} ({r.message})" if r is not None and r.message else _regime_text(r))
            + mle_cells(tan) + mle_cells(ben) + "".join(mle_cells(x) for x in bex)
            + num(float(np.abs(orbit.orbit.multipliers[0])) if orbit is not None else math.nan))
    table_html = table(
        ["speed [km/h]", "contact loss (ref)", *(f"contact loss ({names[t]})" for t in tested), "spread short [mm]",
         "spread settled [mm]", "settled column", "regime (ref/exact)", "MLE tangent [1/s]", "+-",
         "MLE Benettin ref [1/s]", "+-", *(x for t in tested for x in (f"MLE Benettin {names[t]} [1/s]", "+-")),
         "|mu|max orbit"], rows, attrs=f' id="nonlinear-table-{esc(case)}-{model}"')
    found = (f"<b>Chaos</b> (settled Poincaré points not periodic and a positive MLE beyond its uncertainty) at "
             f"{', '.join(f'{v:g}' for v in chaotic)} km/h." if chaotic else
             "<b>No chaos found</b>: at no speed of the grid is the settled motion non-periodic with a positive "
             "MLE.")
    found += (f" Wheels lose contact during the sampled window at {', '.join(f'{v:g}' for v in periodic_loss)} km/h."
              if periodic_loss else " Every wheel stays in contact at every speed of the grid.")
    br = "; ".join(f"{k}: {_fmt_brackets(b)}" for k, b in brackets.items())
    found += f" Period-1 orbit stability changes (bracketed by the shooting grid): {esc(br)}."
    return body + f"<p>{found}</p>" + table_html


def _nonlinear_section(plan: StudyPlan, store: ResultStore, figs: Figures, metrics: list[Metric]) -> str:
    c = plan.config
    cases = [x for x in c.cases if c.is_nonlinear(x.name)]
    if not cases:
        return _section("nonlinear", "<p>No nonlinear case is part of this study.</p>")
    bs, bst = c.role_settings("bf_short"), c.role_settings("bf_settled")
    body = ("<p>Cases where the Hertz contact can open: the empty wagon (static wheel loads ~55 kN instead of "
            f"2.2 MN). They run on reference/exact and {esc(_engines_text(c.tested))} (the paper's small-angle "
            "kinematics is a separate "
            "question, answered for the paper case). Per speed: the short-transient brute-force column "
            f"({bs.transient_periods} periods), the settled one (until the points repeat to "
            f"{bst.settle_tol:g} of the motion's size, at most {bst.max_transient_periods} "
            "periods), the shot period-1 orbit, and the MLE by tangent-QR, Benettin (both engines) and Floquet. "
            "The regime uses the settled points and the trajectory MLE (tangent-QR, else Benettin, else the "
            "orbit's Floquet exponent). Spread = max - min of the car body's z at t = nT: 0 for period-1.</p>")
    for case in cases:
        body += f"<h3>{esc(case.name)}</h3><p class='note'>{esc(case.params.description)}</p>"
        for t in c.tested:
            label = esc(engine_spec(t.engine).label)
            runs = [m for m in c.models_of(case.name) if c.runs_model(case.name, m, t)]
            body += (f"<p class='note'>{label} runs the {', '.join(runs)} model at "
                     f"{', '.join(f'{v:g}' for v in c.speeds(case.name, t, 'bf_short'))} km/h.</p>" if runs else
                     f"<p class='note'>{label} does not run this case (cost); reference/exact only.</p>")
        for model in c.models_of(case.name):
            body += _nonlinear_one(plan, store, figs, case.name, model)
        body += _statistics_table(case.name, metrics)
    return _section("nonlinear", body)


def _statistics_table(case: str, metrics: list[Metric]) -> str:
    """The engines at the speeds without a point-by-point comparison: statistical invariants vs a noise floor."""
    rows = [m for m in metrics if m.case == case and m.analysis == "statistics"]
    if not rows:
        return ""
    cells = [td(m.model) + td(f"{m.speed_kmh:g}") + td(m.name.split(" (")[0]) + num(m.value) + num(m.tolerance)
             + f'<td class="{m.verdict}">{esc(VERDICT_LABELS.get(m.verdict, m.verdict.upper()))}</td>' + td(m.detail)
             for m in rows]
    return ("<h4>Statistical comparison of the attractors</h4><p>Where the motion is chaotic the engines cannot agree "
            "point by point, so each engine's attractor is compared by its statistical invariants: the Poincaré "
            "set as a distribution (energy distance, coordinates scaled by the baseline's half-ranges), the "
            "contact-loss fraction, the attractor's extent and the Benettin exponent, against a measured noise "
            "floor: the same invariants between reference/exact runs from perturbed initial states. A speed whose "
            "perturbed runs end on one periodic orbit is N/A here (the orbit and Floquet metrics decide there).</p>"
            + table(["model", "speed [km/h]", "invariant", "value", "threshold", "verdict", "test"], cells))


def _fd_steps_body(plan: StudyPlan, store: ResultStore) -> str:
    """The FD step study: central-difference multiplier error against the exact tangent, per relative step."""
    found = [(p, ok_result(store, p, FdStepResult)) for p in plan.select(role="fd_steps")]
    found = [(p, r) for p, r in found if r is not None and np.isfinite(r.errors).any()]  # speeds with an orbit
    if not found:
        return ""
    steps = found[0][1].steps
    used = FD_REL_STEP["fd-central"]
    rows = []
    for p, r in found:
        cells = "".join(num(e, key=p.task.key, path=f"result/errors/data/{i}") for i, e in enumerate(r.errors))
        rows.append(td(p.case) + td(p.model) + td(f"{p.speed_kmh:g}") + num(r.min_contact_force_n) + cells
                    + td(f"{r.best_step:g}"))
    worst = np.nanmax(np.array([r.errors for _, r in found]), axis=0)
    minimax = float(steps[int(np.nanargmin(worst))])
    rows.append(td("largest over the rows") + td("") + td("") + td("") + "".join(num(e) for e in worst)
                + td(f"{minimax:g}"))
    return ("<h3>Finite-difference step of the Floquet multipliers</h3>"
            "<p>Error max |mu_FD - mu_tangent| of reference/exact's central-difference multipliers against its exact "
            "tangent, at every relative step, on the converged orbit of each speed where an engine without exact "
            "tangent is checked. Where the wheel leaves the rail (smallest wheel force 0) the Hertz force's curvature "
            "is unbounded at lift-off and the truncation error needs a far smaller step than on contact-keeping "
            f"orbits. The study runs its FD orbits (the engine under test and <code>orbit_fd</code>) at relative "
            f"step {used:g}; the step with the smallest largest error over these rows is {minimax:g}.</p>"
            + table(["case", "model", "speed [km/h]", "min wheel force [N]", *[f"{h:g}" for h in steps], "best step"],
                    rows, attrs=' id="fd-steps"'))


def _metrics_section(metrics: list[Metric], tested: tuple[Variant, ...], fd_steps_body: str = "") -> str:
    specs = [engine_spec(t.engine) for t in tested]
    tol_rows = [td(k) + "".join(num(spec.tolerances.of(k)) for spec in specs) + num(MODELLING_TOL[k])
                for k in EngineTolerances.keys()]
    tol_rows.append(td("floquet (FD method: reference FD-central vs tangent)") + num(METHOD_TOL["floquet"])
                    + "".join(td("") for _ in specs[1:]) + td(""))
    mle = f"{MLE_SIGMAS:g} sigma + {MLE_FLOOR_PER_S:g} 1/s"
    tol_rows.append(td("mle") + "".join(td(mle) for _ in specs) + td(mle))
    tol_rows.append(td("regime, bifurcation_speeds") + "".join(td("exact agreement") for _ in specs)
                    + td("exact agreement"))
    def row(m: Metric) -> str:
        return (td(m.case) + td(m.model) + td(m.comparison) + td(m.analysis) + td(m.name)
                + td("" if math.isnan(m.speed_kmh) else f"{m.speed_kmh:g}") + num(m.value) + num(m.tolerance)
                + td(m.unit) + f'<td class="{m.verdict.replace("/", "")}">'
                f'{esc(VERDICT_LABELS.get(m.verdict, m.verdict.upper()))}</td>'
                + td(m.detail))

    header = ["case", "model", "comparison", "analysis", "metric", "speed [km/h]", "value", "tolerance", "unit",
              "verdict", "detail"]
    # the worst first: largest multiple of the tolerance (a NaN ratio, e.g. a MISSING metric, counts as worst)
    ranked = sorted(metrics, key=lambda m: -(_ratio(m) if math.isfinite(_ratio(m)) else math.inf)
                    if m.verdict != NOT_APPLICABLE else 0.0)
    rows = [row(m) for m in metrics]
    body = ("<h3>Tolerances</h3><p>Engine: each engine under test vs reference/exact, with the bounds of its "
            "registry entry (<code>comparison/pipeline/registry.py</code>); two engines under test against each "
            "other: the sum of their bounds. Modelling: reference/exact vs reference/paper "
            "(<code>comparison/study/metrics.py</code>). Each bound's source is stated beside it.</p>"
            + table(["analysis", *(f"engine tolerance ({spec.label})" for spec in specs), "modelling tolerance"],
                    tol_rows)
            + fd_steps_body
            + f"<h3>The {min(WORST_ROWS, len(metrics))} worst metrics</h3>"
            + table(header, [row(m) for m in ranked[:WORST_ROWS]], attrs=' id="worst-metrics"')
            + f"<details><summary>Every metric ({len(metrics)} rows)</summary>"
            + table(header, rows, attrs=' id="metrics-table"')
            + "</details>")
    return _section("metrics", body)


def _failures_section(plan: StudyPlan, store: ResultStore) -> str:
    rows = []
    for p in plan.items:
        e = load(store, p)
        if e is None:
            rows.append(td(p.task.label()) + td("missing") + td("no valid stored result"))
        elif not e.ok:
            rows.append(td(e.label) + td(e.outcome) + td(e.message))
        elif p.role == "orbit" and e.result is not None and not e.result.get("orbit", {}).get("converged", True):
            rows.append(td(e.label) + td("unconverged") + td(e.message or "shooting did not converge"))
        elif p.role == "bf_settled" and e.result is not None and not e.result.get("brute", {}).get("settled", True):
            rows.append(td(e.label) + td("unsettled") + td("settling criterion not met within the cap"))
    body = (f"<p>{len(rows)} of {len(plan.items)} planned tasks.</p>"
            + (table(["task", "outcome", "reason"], rows, attrs=' id="failures-table"') if rows else
               '<p id="failures-table">None: every task succeeded and converged.</p>'))
    return _section("failures", body)


def _data_section(csv_files: Sequence[str]) -> str:
    items = "".join(f"<li><code>{esc(f)}</code></li>" for f in [METRICS_CSV, *sorted(csv_files)])
    return _section("data", f"<p>Next to this file (the tidy data behind every figure):</p><ul>{items}</ul>")


METRIC_COLUMNS = tuple(f.name for f in fields(Metric))


def write_metrics_csv(path: Path, metrics: list[Metric]) -> None:
    """Write every metric as one CSV row (exact ``repr`` floats), atomically."""
    with atomic_open_text(path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(METRIC_COLUMNS)
        for m in metrics:
            w.writerow([repr(v) if isinstance(v, float) else v for v in (getattr(m, c) for c in METRIC_COLUMNS)])


__all__ = ["render_report", "ReportFiles", "write_metrics_csv", "stored_value", "SECTIONS", "PlannedTask"]
