"""The report's "Full 3D wagon" section (docs/model.md §2.5): the reduction to the half model and roll on unequal rails.

Read from the store only: the full model's reduction metrics on identical rails (per engine), its orbits over
the speed grid on the unequal-rail presets (roll amplitude, leading Floquet multiplier, Floquet exponent), the
engine and modelling metrics of the full model, and the deflected shape at one orbit's extreme.
"""

from __future__ import annotations

import html
import math
from collections.abc import Callable

import numpy as np

from comparison.pipeline.registry import engine_spec
from comparison.pipeline.runners import OrbitPoint
from comparison.pipeline.store import ResultStore
from comparison.study.config import FULL_KIND, REF_EXACT, Variant, comparison_kind
from comparison.study.metrics import Metric, ok_result
from comparison.study.plan import StudyPlan, load
from reports.figures import Panel, Series
from wagon.layout import layout as wagon_layout
from wagon.model import dof_names
from wagon.units import MM_PER_M, MRAD_PER_RAD

#: Magnification of the drawn deflections: the wagon's motion (mm) on its size (m).
SHAPE_SCALE = 1.0

#: The case and speed whose orbit extreme the deflected-shape figure draws.
SHAPE_CASE, SHAPE_SPEED_KMH = "paper-antiphase-rails", 100.0


def _orbit(store: ResultStore, planned) -> OrbitPoint | None:
    return ok_result(store, planned, OrbitPoint)


def _orbit_series(plan: StudyPlan, store: ResultStore, case: str, v, value: Callable[[OrbitPoint], float],
                  label: str) -> Series:
    xs, ys = [], []
    for p in plan.select(case=case, model=FULL_KIND, variant=v, role="orbit"):
        point = _orbit(store, p)
        if point is not None and point.orbit.converged and point.profile is not None:
            xs.append(p.speed_kmh)
            ys.append(value(point))
    return Series(label, v.label, np.array(xs), np.array(ys))


def _roll_ptp(point: OrbitPoint, body: str) -> float:
    return float(point.profile.peak_to_peak[dof_names(FULL_KIND).index(f"{body}_roll")]) * MRAD_PER_RAD


def _metric_rows(metrics: list[Metric], td, num, kinds: tuple[str, ...]) -> list[str]:
    """Table rows of the full model's metrics of the comparison ``kinds`` (``engine`` is every engine's)."""
    rows = []
    for m in metrics:
        if m.model != FULL_KIND or comparison_kind(m.comparison) not in kinds:
            continue
        rows.append(td(m.case) + td(m.comparison) + td(m.analysis) + td(m.name)
                    + td("" if math.isnan(m.speed_kmh) else f"{m.speed_kmh:g}") + num(m.value) + num(m.tolerance)
                    + f'<td class="{m.verdict.replace("/", "")}">{html.escape(m.verdict.upper())}</td>'
                    + td(m.detail))
    return rows


def _tested_orbits_text(plan: StudyPlan, store: ResultStore, v: Variant) -> str:
    """What an engine under test computes of the full model, with the wall time its stored orbits took."""
    orbits = sorted(plan.select(model=FULL_KIND, variant=v, role="orbit"), key=lambda p: p.speed_kmh)
    text = f"{v.label} computes the static state, the modes and a 20 s record"
    if not orbits:
        return text + ", and no orbit of the full model in this study. "
    walls = [e.wall_s for e in (load(store, p) for p in orbits) if e is not None and e.ok]
    method = ("exact tangent" if engine_spec(v.engine).has_exact_tangent else
              "central-difference monodromy: 2 n + 1 copies of the 17-DOF wagon per Newton iteration")
    took = (f"; the stored shooting took {', '.join(f'{w:.0f}' for w in walls)} s of wall time "
            "(benchmarks workload 8 breaks the step down)" if walls else "")
    return (f"{text}, and shoots the orbit at {', '.join(f'{p.speed_kmh:g}' for p in orbits)} km/h only "
            f"({method}{took}). ")


def _shape_panels(plan: StudyPlan, store: ResultStore) -> list[Panel]:
    """Side and end views of the wagon at the orbit's extreme (SHAPE_CASE, SHAPE_SPEED_KMH, reference/exact)."""
    c = plan.config
    if SHAPE_CASE not in [x.name for x in c.cases]:
        return []
    point = _orbit(store, plan.find(SHAPE_CASE, FULL_KIND, REF_EXACT, "orbit", SHAPE_SPEED_KMH))
    if point is None or point.profile is None or point.profile.extreme_q is None:
        return []
    lay = wagon_layout(c.case(SHAPE_CASE).params, FULL_KIND)
    q = point.profile.extreme_q - point.profile.q_static
    names = dof_names(FULL_KIND)

    def down(body: str, s: float, y: float) -> float:
        z = q[names.index(f"{body}_z")]
        th = q[names.index(f"{body}_pitch")] if f"{body}_pitch" in names else 0.0
        ph = q[names.index(f"{body}_roll")] if f"{body}_roll" in names else 0.0
        return (z + s * th + y * ph) * MM_PER_M * SHAPE_SCALE

    side, end = [], []
    for body in lay.bodies:
        points = [sp.upper for sp in lay.suspensions if sp.upper.body == body.name] + \
                 [sp.lower for sp in lay.suspensions if sp.lower.body == body.name] + \
                 [ct.point for ct in lay.contacts if ct.wheelset == body.name]
        s_pts = sorted({pt.s_m for pt in points} | {0.0})
        y_pts = sorted({pt.y_m for pt in points} | {0.0})
        # absolute position along the wagon: the body's reference point plus its lever arms
        side.append(Series(body.name if body.role == "carbody" else "", REF_EXACT.label,
                           np.array([body.s_m + sp for sp in s_pts]),
                           -np.array([down(body.name, sp, max(y_pts)) for sp in s_pts]), marker="o"))
        end.append(Series(body.name if body.role != "wheelset" else "", REF_EXACT.label, np.array(y_pts),
                          -np.array([down(body.name, 0.0, yy) for yy in y_pts]), marker="o"))
    return [
        Panel(f"side view (left side), {SHAPE_CASE} {SHAPE_SPEED_KMH:g} km/h, at the orbit's extreme",
              "s along the wagon [m]", "upward displacement from static [mm]", tuple(side)),
        Panel("end view (each body's centre section)", "y, to the left [m]", "upward displacement from static [mm]",
              tuple(end)),
    ]


def full_body(plan: StudyPlan, store: ResultStore, metrics: list[Metric], add_figure: Callable[..., str],
              num: Callable[..., str], td: Callable[..., str], table: Callable[..., str]) -> str:
    c = plan.config
    if not c.cases_of_kind(FULL_KIND):
        return "<p>The full 3D model is not part of this study.</p>"
    body = ("<p>The half model's wagon with a left and a right side (docs/model.md §2.5): car body and two bogies in "
            "bounce, pitch and roll, four wheelsets in bounce and roll, eight Hertz contacts, left and right rails. "
            "The 3D data (roll and yaw inertias, lateral spacings) are assumptions: the paper has none. On identical "
            "rails it must reproduce the half model exactly, roll staying zero; on the unequal-rail presets the rails "
            "excite roll. The reference shoots its orbits (exact tangent) over the grid. "
            + "".join(_tested_orbits_text(plan, store, v) for v in c.tested)
            + "</p>")
    rows = _metric_rows(metrics, td, num, ("reduction",))
    if rows:
        body += ("<h3>Reduction to the half model (identical rails)</h3>"
                 + table(["case", "comparison", "analysis", "metric", "speed [km/h]", "value", "tolerance", "verdict",
                          "detail"], rows, attrs=' id="full-reduction"'))
    panels = []
    for case in c.only_kind_cases(FULL_KIND):
        variants = c.variants_of(case, FULL_KIND)
        with_orbits = [v for v in variants if plan.select(case=case, model=FULL_KIND, variant=v, role="orbit")]
        panels += [
            Panel(f"{case}: car-body and bogie1 roll over the orbit", "speed [km/h]", "peak-to-peak roll [mrad]",
                  tuple(_orbit_series(plan, store, case, v, lambda pt, b=b: _roll_ptp(pt, b), f"{v.label} {b}")
                        for v in with_orbits for b in ("carbody", "bogie1"))),
            Panel(f"{case}: leading Floquet multiplier", "speed [km/h]", "|mu|max [-]",
                  tuple(_orbit_series(plan, store, case, v, lambda pt: float(abs(pt.orbit.multipliers[0])), v.label)
                        for v in with_orbits), hlines=(1.0,)),
        ]
    if panels:
        body += "<h3>Roll on unequal rails</h3>" + add_figure(
            "full-roll", panels, "The full model's period-1 orbits on the unequal-rail presets: roll amplitude and "
            "stability vs speed, both reference kinematics.")
    shape = _shape_panels(plan, store)
    if shape:
        body += add_figure("full-shape", shape, f"Deflected shape at the orbit's extreme (the sample farthest from "
                           f"static equilibrium, coordinates scaled by their ranges), {SHAPE_CASE}, "
                           f"{SHAPE_SPEED_KMH:g} km/h, reference/exact; displacements in mm (x{SHAPE_SCALE:g}).")
    rows = _metric_rows(metrics, td, num, ("engine", "modelling"))
    if rows:
        body += ("<h3>Engine error and modelling difference of the full model</h3>"
                 + table(["case", "comparison", "analysis", "metric", "speed [km/h]", "value", "tolerance", "verdict",
                          "detail"], rows, attrs=' id="full-metrics"'))
    return body
