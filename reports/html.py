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
import csv
import html
import importlib.metadata
import math
import platform
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from comparison.lyapunov import mle_from_orbit
from comparison.metrics import (
    AMPLITUDE_REL_TOL,
    ANALYSES,
    ENGINE_TOL,
    MLE_FLOOR_PER_S,
    MLE_SIGMAS,
    MODELLING_TOL,
    PAPER_AMPLITUDES_MM,
    Claim,
    Metric,
    compute_metrics,
    mle_for,
    ok_result,
    orbit_of,
    paper_claims,
    regime_for,
    verdict_matrix,
)
from comparison.results import LyapunovResult
from comparison.store import ResultStore
from comparison.study import (
    EXUDYN,
    REF_EXACT,
    REF_PAPER,
    VARIANTS,
    PlannedTask,
    RosensteinPair,
    SettlingResult,
    StaticModesResult,
    StudyPlan,
    Variant,
    bogie_coordinate,
    load,
    signals_of,
)
from comparison.tasks import BruteForcePoint, code_version
from reports.figures import Panel, Series, figure_png, panel_figure, write_panels_csv
from wagon.model import SolverSettings, dof_names

SIG_DIGITS = 4
MM = 1.0e3  # mm per m (and mrad per rad)

SECTIONS = (
    ("verdict", "Verdict matrix"),
    ("provenance", "Provenance"),
    ("claims", "The paper's claims and what this study finds"),
    ("bifurcation", "Bifurcation diagrams"),
    ("lyapunov", "Maximum Lyapunov exponent vs speed"),
    ("figure-set", "The paper's figure set"),
    ("half-quarter", "Half vs quarter model"),
    ("settling", "Transient settling: why short transients look chaotic"),
    ("nonlinear", "Nonlinear case: empty wagon"),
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
.pass{background:#d7f0d7}.fail{background:#f6cccc}.missing{background:#eeeeee}
.reproduced{background:#d7f0d7}.not-reproduced{background:#f6cccc}.not-evaluated{background:#eeeeee}
.note{font-size:.9em;color:#444}
nav ol{columns:2;font-size:.95em}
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


@dataclass
class Figures:
    """Collects the figures: each is written as CSV and embedded as PNG."""

    out: Path
    count: int = 0

    def add(self, name: str, panels: Sequence[Panel], caption: str, ncols: int = 2) -> str:
        data = self.out / "data"
        data.mkdir(parents=True, exist_ok=True)
        write_panels_csv(data / f"{name}.csv", panels)
        png = figure_png(panel_figure(panels, ncols=ncols))
        self.count += 1
        b64 = base64.b64encode(png).decode("ascii")
        return (f'<figure id="fig-{esc(name)}"><img alt="{esc(caption)}" src="data:image/png;base64,{b64}">'
                f'<figcaption class="note">{esc(caption)} Data: <code>data/{esc(name)}.csv</code>.'
                "</figcaption></figure>")


def qlabel(name: str) -> str:
    return f"{name} - static [{'mrad' if name.endswith('pitch') else 'mm'}]"


def render_report(plan: StudyPlan, store: ResultStore, out: Path, study_wall_s: float | None = None) -> Path:
    """Write ``out/index.html`` (and ``out/data/*.csv``, ``out/metrics.csv``); returns the HTML path."""
    out.mkdir(parents=True, exist_ok=True)
    figs = Figures(out)
    metrics = compute_metrics(plan, store)
    write_metrics_csv(out / "metrics.csv", metrics)
    parts = [
        _verdict_section(metrics),
        _provenance_section(plan, store, study_wall_s),
        _claims_section(paper_claims(plan, store)),
        _bifurcation_section(plan, store, figs),
        _lyapunov_section(plan, store, figs),
        _figure_set_section(plan, store, figs),
        _half_quarter_section(plan, store, figs),
        _settling_section(plan, store, figs),
        _nonlinear_section(plan, store, figs),
        _metrics_section(metrics),
        _failures_section(plan, store),
        _data_section(out),
    ]
    toc = "".join(f'<li><a href="#{sid}">{esc(title)}</a></li>' for sid, title in SECTIONS)
    doc = (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>wagon-study report ({esc(plan.config.name)})</title><style>{CSS}</style></head><body>"
        f"<h1>wagon-study: Exudyn vs reference ODE on the freight wagon of Yang, Wang &amp; Zhao (2022)</h1>"
        f'<p class="note">Study configuration <b>{esc(plan.config.name)}</b>. Every number and figure below comes '
        f"from a stored task result; numbers are rounded to {SIG_DIGITS} significant digits (exact values in each "
        f"cell's <code>data-value</code> and in the CSV files). Displacements in mm and pitch in mrad relative to "
        f"static equilibrium; speeds in km/h; exponents in 1/s.</p>"
        f'<nav id="toc"><h2>Contents</h2><ol>{toc}</ol></nav>'
        + "".join(parts)
        + "</body></html>"
    )
    path = out / "index.html"
    path.write_text(doc, encoding="utf-8")
    return path


# -- sections ---------------------------------------------------------------------------------------


def _section(sid: str, body: str) -> str:
    title = dict(SECTIONS)[sid]
    return f'<section id="{sid}"><h2>{esc(title)}</h2>{body}</section>'


def _verdict_section(metrics: list[Metric]) -> str:
    cells = verdict_matrix(metrics)
    by = {(c.case, c.model, c.comparison, c.analysis): c for c in cells}
    groups = sorted({(c.case, c.model, c.comparison) for c in cells}, key=lambda g: (g[0] != "paper", g))
    rows = []
    for case, model, comp in groups:
        r = td(case) + td(model) + td("engine error (Exudyn vs reference/exact)" if comp == "engine"
                                      else "modelling difference (exact vs paper kinematics)")
        for a in ANALYSES:
            c = by.get((case, model, comp, a))
            if c is None:
                r += td("not run", "missing")
                continue
            text = f"{c.verdict.upper()} {c.n_pass}/{c.n_total}"
            if math.isfinite(c.worst_ratio):
                text += f" (worst {fmt(c.worst_ratio, 2)} x tol)"
            r += f'<td class="{c.verdict}" data-verdict="{c.verdict}">{esc(text)}</td>'
        rows.append(r)
    body = (
        '<p>Each cell: the worst verdict over all speeds of that metric, passes / metrics, and the worst '
        'value as a multiple of its tolerance. PASS = within tolerance, FAIL = outside, MISSING = a task it needs '
        'is absent or failed. Tolerances are listed in <a href="#metrics">the metrics section</a>.</p>'
        + table(["case", "model", "comparison", *ANALYSES], rows, attrs=' id="verdict-matrix"')
    )
    return _section("verdict", body)


def _versions() -> list[tuple[str, str]]:
    out = [("wagon-study code", code_version()), ("python", platform.python_version()),
           ("platform", platform.platform())]
    for pkg in ("numpy", "scipy", "numba", "exudyn", "matplotlib", "tqdm"):
        try:
            out.append((pkg, importlib.metadata.version(pkg)))
        except importlib.metadata.PackageNotFoundError:
            out.append((pkg, "not installed"))
    return out


#: Parameter rows: (section, key, symbol, unit, what).
PARAMETER_ROWS = (
    ("carbody", "mass_kg", "m1", "kg", "car body mass"),
    ("carbody", "pitch_inertia_kg_m2", "J1", "kg m^2", "car body pitch inertia"),
    ("bogie", "mass_kg", "m2", "kg", "bogie frame mass"),
    ("bogie", "pitch_inertia_kg_m2", "J2", "kg m^2", "bogie frame pitch inertia"),
    ("wheelset", "mass_kg", "m3, m4", "kg", "wheelset mass"),
    ("wheelset", "rolling_radius_m", "R", "m", "wheel rolling radius"),
    ("primary", "stiffness_n_m", "k2", "N/m", "primary suspension stiffness"),
    ("primary", "damping_n_s_m", "c2", "N s/m", "primary suspension damping"),
    ("secondary", "stiffness_n_m", "k1", "N/m", "secondary suspension stiffness"),
    ("secondary", "damping_n_s_m", "c1", "N s/m", "secondary suspension damping"),
    ("geometry", "bogie_centre_distance_m", "2l", "m", "bogie centre distance"),
    ("geometry", "axle_distance_m", "2L", "m", "axle distance"),
    ("geometry", "lever_arms", "-", "-", "lever-arm reading (half: l, L are half distances)"),
    ("track", "depth_m", "a", "m", "irregularity depth"),
    ("track", "wavelength_m", "d", "m", "irregularity wavelength"),
    ("environment", "gravity_m_s2", "g", "m/s^2", "gravitational acceleration"),
)


def _param_value(params_dict: dict, section: str, key: str) -> str:
    sec = params_dict.get(section, {})
    if key in sec:
        return str(sec[key])
    # tolerate schema spellings that differ from the table above: show every key of the section
    return "; ".join(f"{k}={v}" for k, v in sec.items()) or "n/a"


def _provenance_section(plan: StudyPlan, store: ResultStore, study_wall_s: float | None) -> str:
    c = plan.config
    rows = [td(k) + td(v) for k, v in _versions()]
    body = "<h3>Code and packages</h3>" + table(["item", "version"], rows)
    # parameters per case
    header = ["symbol", "parameter", "unit", *[case.name for case in c.cases]]
    prow = []
    dicts = [case.params.to_dict() for case in c.cases]
    for section, key, sym, unit, what in PARAMETER_ROWS:
        prow.append(td(sym) + td(f"{what} ({section}.{key})") + td(unit)
                    + "".join(td(_param_value(d, section, key)) for d in dicts))
    body += "<h3>Parameters</h3>" + table(header, prow)
    body += "<p class='note'>" + " ".join(
        f"<b>{esc(case.name)}</b>: {esc(case.params.description)}" for case in c.cases) + "</p>"
    # all parameters exactly
    full = []
    for case, d in zip(c.cases, dicts, strict=True):
        for section, values in d.items():
            if isinstance(values, dict):
                for k, v in values.items():
                    full.append(td(case.name) + td(f"{section}.{k}") + td(v))
    body += "<details><summary>Every parameter of every case (as resolved)</summary>" + table(
        ["case", "key (unit in the name)", "value"], full) + "</details>"
    # solver and study settings
    solver = SolverSettings()
    srows = [td(f.name) + td(getattr(solver, f.name)) for f in fields(solver)]
    body += ("<h3>Solver settings</h3><p>Both engines use their default settings (every task's key records "
             "them): fixed-step RK4 with a step dividing the forcing period T = d / V.</p>"
             + table(["setting", "value"], srows))
    grids = [
        ("reference grid (short-transient brute force, shooting)", c.grid_kmh),
        ("Exudyn grid (short-transient brute force, shooting)", c.exudyn_grid_kmh),
        ("tangent-QR Lyapunov grid (reference)", c.lyapunov_grid_kmh),
        ("figure speeds (signals, Rosenstein; Benettin on reference/exact)", c.figure_speeds_kmh),
        ("Exudyn figure speeds (signals, Benettin)", c.figure_speeds(EXUDYN)),
        ("settled brute force (reference)", c.settled_speeds_kmh),
        ("settled brute force (Exudyn)", c.exudyn_settled_speeds_kmh),
        ("settling runs (reference/paper)", c.settling_speeds_kmh),
    ]
    grows = [td(k) + td(", ".join(f"{v:g}" for v in sorted(s)) or "none") for k, s in grids]
    settings = [("short-transient brute force", c.bf_short), ("settled brute force", c.bf_settled),
                ("orbit (reference)", c.orbit_reference), ("orbit (Exudyn)", c.orbit_exudyn),
                ("tangent Lyapunov", c.lyap_tangent), ("Benettin", c.lyap_benettin),
                ("Rosenstein", c.rosenstein), ("signals", c.signals), ("settling", c.settling)]
    for k, s in settings:
        grows.append(td(k) + td(", ".join(f"{f.name}={getattr(s, f.name)}" for f in fields(s))))
    body += "<h3>Study settings (speeds km/h, transients in forcing periods)</h3>" + table(["item", "value"], grows)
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
    body = (
        f"<p>Car body vertical displacement at the stroboscopic samples t = nT. <b>Short transient</b>: "
        f"{c.bf_short.transient_periods} forcing periods discarded, then {c.bf_short.n_samples} samples (the paper "
        f"does not state its transient; this is the kind of diagram it draws). <b>Settled</b>: the transient "
        f"extended until the Poincaré points repeat to {c.bf_settled.settle_tol:g} of the motion's size (at most "
        f"{c.bf_settled.max_transient_periods} periods). <b>Shooting</b>: the period-1 orbit's section point and "
        "its leading Floquet multiplier (|mu| < 1: stable).</p>"
    )
    for model in c.models:
        variants = [v for v in VARIANTS if v.engine != "exudyn" or c.runs_exudyn(case)]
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
                  tuple(_metric_series(metrics, case, model, comp, "poincare") for comp in ("engine", "modelling")),
                  logy=True),
            Panel(f"{model}: orbit section-point difference", "speed [km/h]", "max |dx*| / range [-]",
                  tuple(_metric_series(metrics, case, model, comp, "orbit") for comp in ("engine", "modelling")),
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


def _lyapunov_section(plan: StudyPlan, store: ResultStore, figs: Figures) -> str:
    c = plan.config
    body = (
        "<p>Whole-system maximum Lyapunov exponent by every method: tangent-linear QR (reference, exact Jacobian), "
        "Benettin's two trajectories (reference/exact and Exudyn), and ln|mu_max| / T of the shot period-1 orbit "
        "(Floquet, every variant). The paper's per-coordinate reading (Rosenstein's method on the car body's and "
        "the bogie's displacement alone) is shown separately: it is not the system's exponent.</p>"
    )
    for case in [x.name for x in c.cases]:
        variants = [v for v in VARIANTS if v.engine != "exudyn" or c.runs_exudyn(case)]
        for model in c.models:
            system = []
            for v in variants:
                system.append(_lyap_series(plan, store, case, model, v, "orbit", "Floquet"))
                if v.engine != "exudyn":
                    system.append(_lyap_series(plan, store, case, model, v, "lyap_tangent", "tangent-QR"))
                if v != REF_PAPER:
                    system.append(_lyap_series(plan, store, case, model, v, "lyap_benettin", "Benettin"))
            per = []
            for v in (REF_PAPER, REF_EXACT):
                per.append(_lyap_series(plan, store, case, model, v, "rosenstein", "car body (Rosenstein)", "carbody"))
                per.append(_lyap_series(plan, store, case, model, v, "rosenstein", "bogie (Rosenstein)", "bogie"))
            panels = [
                Panel(f"{case}, {model}: system MLE", "speed [km/h]", "MLE [1/s]", tuple(system), hlines=(0.0,)),
                Panel(f"{case}, {model}: per-coordinate reading", "speed [km/h]", "exponent [1/s]", tuple(per),
                      hlines=(0.0,)),
            ]
            body += figs.add(f"lyapunov-{case}-{model}", panels,
                             f"Maximum Lyapunov exponent vs speed, {model} model, preset {case}.")
    return _section("lyapunov", body)


def _signal_panels(plan, store, case, model, speed, variants) -> list[Panel]:
    bog = bogie_coordinate(model)
    names = dof_names(model)
    jc, jb = names.index("carbody_z"), names.index(bog)
    n = len(names)
    phase, poinc, hist, spec = [], [], [], []
    for v in variants:
        s = signals_of(load(store, plan.find(case, model, v, "signals", speed)))
        if s is None:
            continue
        zc = (s.y[:, jc] - s.q_static[jc]) * MM
        phase.append(Series(v.label, v.label, zc, s.y[:, n + jc] * MM))
        pz = (s.poincare_states[:, jc] - s.q_static[jc]) * MM
        poinc.append(Series(v.label, v.label, pz, s.poincare_states[:, n + jc] * MM, kind="points"))
        hist.append(Series(f"{v.label} car body", v.label, s.t, zc))
        hist.append(Series(f"{v.label} {bog}", v.label, s.t, (s.y[:, jb] - s.q_static[jb]) * MM))
        if s.frequencies_hz.size:
            spec.append(Series(f"{v.label} car body", v.label, s.frequencies_hz[1:], s.amplitude[1:, jc] * MM))
    return [
        Panel(f"{speed:g} km/h: phase plane, car body", "z - z_static [mm]", "dz/dt [mm/s]", tuple(phase)),
        Panel(f"{speed:g} km/h: Poincaré section (t = nT)", "z - z_static [mm]", "dz/dt [mm/s]", tuple(poinc)),
        Panel(f"{speed:g} km/h: time history", "t [s]", "z - z_static [mm]", tuple(hist)),
        Panel(f"{speed:g} km/h: amplitude spectrum, car body", "f [Hz]", "amplitude [mm]", tuple(spec), logy=True),
    ]


def _figure_set_section(plan: StudyPlan, store: ResultStore, figs: Figures, case: str = "paper") -> str:
    c = plan.config
    if case not in [x.name for x in c.cases]:
        return _section("figure-set", "<p>The paper case is not part of this study.</p>")
    s = c.signals
    body = (f"<p>As the paper's Figs. 5-10: after {s.transient_periods} forcing periods from static equilibrium, "
            f"{s.n_periods} periods sampled {s.samples_per_period} times per period; spectrum one-sided, "
            f"{s.window} window over whole periods (resolution 1/({s.n_periods} T)). Every variant overlaid.</p>")
    variants = [v for v in VARIANTS if v.engine != "exudyn" or c.runs_exudyn(case)]
    for model in c.models:
        for speed in c.figure_speeds_kmh:
            body += f"<h3>{esc(model)}, {speed:g} km/h</h3>" + figs.add(
                f"signals-{case}-{model}-{speed:g}", _signal_panels(plan, store, case, model, speed, variants),
                f"Phase plane, Poincaré section, time history and amplitude spectrum at {speed:g} km/h, {model} model.")
    return _section("figure-set", body)


def _amplitude_series(plan, store, case, model, which: int) -> Series:
    from comparison.metrics import _amplitudes_mm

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
                                 np.array([q[1] for q in quoted]), kind="points"))
        panels.append(Panel(f"max vertical displacement, {body_name}", "speed [km/h]", "max |z - z_static| [mm]",
                            tuple(series), logy=True))
    rows = []

    for v in sorted(c.grid_kmh):
        for model in c.models:
            pt = orbit_of(store, plan.find(case, model, REF_PAPER, "orbit", v))
            if pt is None or pt.profile is None:
                rows.append(td(f"{v:g}") + td(model) + td("no orbit") + td("") + td(""))
                continue
            names = dof_names(model)
            jc, jb = names.index("carbody_z"), names.index(bogie_coordinate(model))
            key = plan.find(case, model, REF_PAPER, "orbit", v).task.key
            path = "result/profile/max_rel_static/data/"
            rows.append(td(f"{v:g}") + td(model)
                        + num(pt.profile.max_rel_static[jc] * MM, key=key, path=path + str(jc), scale=MM)
                        + num(pt.profile.max_rel_static[jb] * MM, key=key, path=path + str(jb), scale=MM)
                        + num(float(pt.orbit.multipliers[0].real), key=key,
                              path="result/orbit/multipliers/data/0/0", scale=1.0))
    note = "" if len(c.models) > 1 else "<p>Only one model in this study: no half-vs-quarter comparison.</p>"
    body = (note + figs.add(f"half-quarter-{case}", panels, "Half vs quarter model: maximum displacement over the "
                                                            "settled period-1 orbit (reference/paper) and the paper's "
                                                            "quoted values.")
            + table(["speed [km/h]", "model", "car body max [mm]", "bogie max [mm]", "Re mu_1 (leading multiplier)"],
                    rows, attrs=' id="amplitude-table"'))
    return _section("half-quarter", body)


def _settling_section(plan: StudyPlan, store: ResultStore, figs: Figures, case: str = "paper") -> str:
    c = plan.config
    body = ""
    for model in c.models:
        st = ok_result(store, plan.find(case, model, REF_PAPER, "settling", 100.0), SettlingResult) if \
            100.0 in c.settling_speeds_kmh else None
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
        for speed in c.settling_speeds_kmh:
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
            short_t = c.bf_short.transient_periods * st.period_s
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


def _nonlinear_section(plan: StudyPlan, store: ResultStore, figs: Figures, case: str = "empty-wagon") -> str:
    c = plan.config
    if case not in [x.name for x in c.cases]:
        return _section("nonlinear", "<p>The empty-wagon case is not part of this study.</p>")
    body = f"<p>{esc(c.case(case).params.description)}</p>"
    variants = [v for v in VARIANTS if v.engine != "exudyn" or c.runs_exudyn(case)]
    for model in c.models:
        loss = []
        for v in variants:
            xs, ys = [], []
            for p in plan.select(case=case, model=model, variant=v, role="bf_short"):
                bf = ok_result(store, p, BruteForcePoint)
                if bf is not None:
                    xs.append(p.speed_kmh)
                    ys.append(float(np.max(bf.contact_loss_fraction)))
            loss.append(Series(v.label, v.label, np.array(xs), np.array(ys)))
        regimes = []
        for v in variants:
            rows_v = []
            for p in plan.select(case=case, model=model, variant=v, role="bf_short"):
                r = regime_for(plan, store, case, model, v, p.speed_kmh)
                rows_v.append((p.speed_kmh, (r.period if r and r.regime == "periodic" else
                                             (-1 if r and r.regime == "chaotic" else 0))))
            regimes.append(Series(v.label, v.label, np.array([a for a, _ in rows_v]), np.array([b for _, b in rows_v]),
                                  kind="points"))
        panels = [
            Panel(f"{case}, {model}: short transient", "speed [km/h]", qlabel("carbody_z"),
                  tuple(_carbody_poincare(plan, store, case, model, v, "bf_short") for v in variants)),
            Panel(f"{case}, {model}: contact loss", "speed [km/h]", "max fraction of time out of contact [-]",
                  tuple(loss)),
            Panel(f"{case}, {model}: regime (period n; 0 unresolved/quasi-periodic; -1 chaotic)", "speed [km/h]",
                  "period [-]", tuple(regimes)),
            Panel(f"{case}, {model}: leading Floquet multiplier", "speed [km/h]", "|mu|max [-]",
                  tuple(_orbit_series(plan, store, case, model, v, "mu") for v in variants), hlines=(1.0,)),
        ]
        body += f"<h3>{esc(model)}</h3>" + figs.add(f"nonlinear-{case}-{model}", panels,
                                                   f"Empty wagon ({model}): diagram, contact loss, regimes, stability.")
        rows = []
        for p in plan.select(case=case, model=model, variant=REF_PAPER, role="bf_short"):
            r = regime_for(plan, store, case, model, REF_PAPER, p.speed_kmh)
            mle = mle_for(plan, store, case, model, REF_PAPER, p.speed_kmh)
            rows.append(td(f"{p.speed_kmh:g}") + td(f"{r.regime} {r.period or ''}" if r else "missing")
                        + (num(mle.mle_per_s) + num(mle.uncertainty_per_s) + td(mle.method) if mle else
                           td("n/a") + td("n/a") + td("")))
        body += table(["speed [km/h]", "regime (short transient)", "MLE [1/s]", "+- [1/s]", "method"], rows)
    return _section("nonlinear", body)


def _metrics_section(metrics: list[Metric]) -> str:
    tol_rows = [td(k) + num(ENGINE_TOL[k]) + num(MODELLING_TOL[k]) for k in ENGINE_TOL]
    tol_rows.append(td("mle") + td(f"{MLE_SIGMAS:g} sigma + {MLE_FLOOR_PER_S:g} 1/s")
                    + td(f"{MLE_SIGMAS:g} sigma + {MLE_FLOOR_PER_S:g} 1/s"))
    tol_rows.append(td("regime, bifurcation_speeds") + td("exact agreement") + td("exact agreement"))
    rows = []
    for m in metrics:
        rows.append(td(m.case) + td(m.model) + td(m.comparison) + td(m.analysis) + td(m.name)
                    + td("" if math.isnan(m.speed_kmh) else f"{m.speed_kmh:g}") + num(m.value) + num(m.tolerance)
                    + td(m.unit) + f'<td class="{m.verdict}">{esc(m.verdict.upper())}</td>' + td(m.detail))
    body = ("<h3>Tolerances</h3><p>Engine: Exudyn vs reference/exact. Modelling: reference/exact vs reference/paper. "
            "Sources are stated in <code>comparison/metrics.py</code>.</p>"
            + table(["analysis", "engine tolerance", "modelling tolerance"], tol_rows)
            + "<h3>Every metric</h3>"
            + table(["case", "model", "comparison", "analysis", "metric", "speed [km/h]", "value", "tolerance", "unit",
                     "verdict", "detail"], rows, attrs=' id="metrics-table"'))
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


def _data_section(out: Path) -> str:
    files = sorted(p.relative_to(out).as_posix() for p in (out / "data").glob("*.csv"))
    items = "".join(f"<li><code>{esc(f)}</code></li>" for f in ["metrics.csv", *files])
    return _section("data", f"<p>Next to this file (the tidy data behind every figure):</p><ul>{items}</ul>")


METRIC_COLUMNS = tuple(f.name for f in fields(Metric))


def write_metrics_csv(path: Path, metrics: list[Metric]) -> None:
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(METRIC_COLUMNS)
        for m in metrics:
            w.writerow([repr(v) if isinstance(v, float) else v for v in (getattr(m, c) for c in METRIC_COLUMNS)])


__all__ = ["render_report", "write_metrics_csv", "stored_value", "SECTIONS", "PlannedTask"]
