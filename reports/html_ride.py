"""The report's "Ride and running safety" section (docs/analyses.md §10): the railway criteria beside the dynamics.

Read from the store only: the criteria of every shot orbit (cosine track, from the orbit's own harmonics) and of
every ride on random track (a record after a stated transient), the random-track spectra against the linear
prediction from the layout, and, per speed, which track is worse for the wagon.
"""

from __future__ import annotations

import html
import math
from collections.abc import Callable

import numpy as np

from comparison.dynamics.criteria import WHEEL_FORCE_MARGIN_N, WHEEL_UNLOADING_LIMIT, RideCriteria
from comparison.dynamics.linear_response import BAND_SIGMAS
from comparison.pipeline.runners import OrbitPoint, RideResult
from comparison.pipeline.store import ResultStore
from comparison.study.config import REF_EXACT
from comparison.study.metrics import Metric, ok_result
from comparison.study.plan import StudyPlan
from reports.figures import Panel, Series

#: The floor point whose index the speed plots show (the others are in the tables and metrics.csv).
PLOT_FLOOR_POINT = "centre"

#: Where the limits come from (docs/model.md §3.6): vertical running safety of EN 14363 as the
#: specification states it; no limit is drawn for Sperling's index or the EN 12299 component, for which the
#: specification gives none (a comfort scale is not a limit for a freight wagon).
LIMITS_SOURCE = (f"Limits drawn: wheel unloading dQ/Q0 = {WHEEL_UNLOADING_LIMIT:g} and the largest wheel force "
                 f"Q0 + {WHEEL_FORCE_MARGIN_N / 1e3:g} kN (EN 14363's vertical running-safety criteria, as "
                 "docs/model.md §3.6 states them). Sperling's Wz and EN 12299's 6 a_ZP95 are shown without a "
                 "limit: the specification sets none for this wagon.")


def _criteria(store: ResultStore, planned, role: str) -> RideCriteria | None:
    if role == "ride":
        r = ok_result(store, planned, RideResult)
        return r.criteria if r is not None else None
    point = ok_result(store, planned, OrbitPoint)
    return point.profile.criteria if point is not None and point.profile is not None else None


def _series(plan: StudyPlan, store: ResultStore, case: str, model: str, variant, role: str,
            value: Callable[[RideCriteria], float], label: str, marker: str | None) -> Series:
    xs, ys = [], []
    for p in plan.select(case=case, model=model, variant=variant, role=role):
        c = _criteria(store, p, role)
        if c is not None:
            xs.append(p.speed_kmh)
            ys.append(value(c))
    order = np.argsort(xs)
    return Series(label, variant.label, np.array(xs)[order], np.array(ys)[order], marker=marker)


def _wz(c: RideCriteria) -> float:
    return c.sperling()[PLOT_FLOOR_POINT]


def _force_ratio(c: RideCriteria) -> float:
    return float(np.max(c.q_max_n / (c.q0_n + WHEEL_FORCE_MARGIN_N)))


def ride_body(plan: StudyPlan, store: ResultStore, metrics: list[Metric], add_figure: Callable[..., str],
              num: Callable[..., str], td: Callable[..., str], table: Callable[..., str]) -> str:
    """The section's HTML (figures through ``add_figure``, numbers through ``num`` with their stored keys)."""
    c = plan.config
    body = ("<p>Ride comfort at the car body's floor points (front s = -l, centre, rear s = +l) and vertical "
            "running safety per wheel, for every engine and model. On the cosine track each shot period-1 orbit "
            "gives them from its own harmonics (no window, no transient); on random track (FRA class 5) each ride "
            "is a record of "
            + ", ".join(sorted({f"{p.task.settings.duration_s - p.task.settings.transient_s:g} s after a "
                                f"{p.task.settings.transient_s:g} s transient" for p in plan.select(role="ride")}))
            + ". Engines are compared on the same stored profile point by point"
            + "".join(sorted({f"; where a ride's motion diverges (the baseline's own rides, perturbed by "
                              f"{p.task.settings.perturbation_rel:g} of each coordinate's range half-way through the "
                              "transient, differ by more than the tolerance), with that spread instead "
                              "(docs/analyses.md §8.3)" for p in plan.select(role="ride_floor")}))
            + ". " + html.escape(LIMITS_SOURCE) + "</p>")
    markers = {"quarter": "v", "half": "^", "full": "D"}
    cosine = [x.name for x in c.cases if not c.is_random(x.name)]
    random = [x.name for x in c.cases if c.is_random(x.name)]
    panels = []
    for case in cosine + random:
        role = "ride" if case in random else "orbit"
        what = "ride record, random track" if case in random else "orbit harmonics, cosine track"
        wz, unl, force = [], [], []
        for model in c.models_of(case):
            for v in c.variants_of(case, model):
                mk = markers.get(model)
                wz.append(_series(plan, store, case, model, v, role, _wz, f"{v.label} {model}", mk))
                unl.append(_series(plan, store, case, model, v, role, lambda r: r.max_unloading,
                                   f"{v.label} {model}", mk))
                force.append(_series(plan, store, case, model, v, role, _force_ratio, f"{v.label} {model}", mk))
        if not any(s.x.size for s in wz):
            continue
        panels += [
            Panel(f"{case}: Sperling Wz ({PLOT_FLOOR_POINT}; {what})", "speed [km/h]", "Wz [-]", tuple(wz)),
            Panel(f"{case}: largest wheel unloading", "speed [km/h]", "max dQ/Q0 [-]", tuple(unl),
                  hlines=(WHEEL_UNLOADING_LIMIT,)),
            Panel(f"{case}: largest wheel force / (Q0 + 90 kN)", "speed [km/h]", "Q_max / (Q0 + 90 kN) [-]",
                  tuple(force), hlines=(1.0,)),
        ]
    if panels:
        body += add_figure("ride-criteria", panels, "Railway criteria vs speed for every engine and model; "
                           "the horizontal lines are the limits named above.", ncols=3)
    body += _worse_table(plan, store, num, td, table)
    body += _spectra(plan, store, metrics, add_figure, num, td, table)
    return body


#: A ride's Sperling index differs from the orbit's by a resolved amount when by more than this many of its
#: standard errors (about 5 % two-sided for a Gaussian error).
UNRESOLVED_SIGMAS = 2.0


def _worse(cosine: float, random: float) -> str:
    """Which track gives the larger value (equal when both are the same, e.g. a contact open on both)."""
    return "equal" if cosine == random else "FRA 5" if random > cosine else "cosine dip"


def _worse_table(plan: StudyPlan, store: ResultStore, num, td, table) -> str:
    """Cosine dip (the paper's case, orbit) against FRA class 5 (ride) at the same speeds, reference/exact."""
    c = plan.config
    pairs = [("paper", "paper-fra-5"), ("empty-wagon", "empty-wagon-fra-5")]
    rows = []
    for cos_case, rnd_case in pairs:
        if cos_case not in [x.name for x in c.cases] or rnd_case not in [x.name for x in c.cases]:
            continue
        for model in c.models_of(rnd_case):
            for p in plan.select(case=rnd_case, model=model, variant=REF_EXACT, role="ride"):
                orbit_planned = plan.find(cos_case, model, REF_EXACT, "orbit", p.speed_kmh)
                a = _criteria(store, orbit_planned, "orbit") if orbit_planned is not None else None
                ride = ok_result(store, p, RideResult)
                b = ride.criteria if ride is not None else None
                if a is None or b is None:
                    continue
                se = ride.sperling_relative_se * _wz(b)
                worse_wz = _worse(_wz(a), _wz(b))
                if abs(_wz(b) - _wz(a)) <= UNRESOLVED_SIGMAS * se:
                    worse_wz += f" (not resolved: within {UNRESOLVED_SIGMAS:g} standard errors)"
                worse_q = _worse(a.max_unloading, b.max_unloading)
                rows.append(td(cos_case) + td(model) + td(f"{p.speed_kmh:g}") + num(_wz(a))
                            + num(_wz(b)) + num(se) + td(worse_wz) + num(a.max_unloading)
                            + num(b.max_unloading) + td(worse_q))
    if not rows:
        return ""
    return ("<h3>Which is worse for the wagon: the cosine dip or FRA class 5 track?</h3>"
            "<p>reference/exact, the same wagon and speed: the period-1 orbit on the paper's cosine dip against a "
            "ride on FRA class 5 random track (seed 0), by Sperling's index at the centre floor point and by the "
            "largest wheel unloading. Where no period-1 orbit exists on the cosine track the speed is left out. "
            "A ride's Sperling index is a sample: its standard error (first order, from the linear prediction's "
            "spectrum and the record's length, docs/analyses.md §10) is large where the car body's narrow modes "
            "carry the weighted power; the cosine orbit's is exact.</p>"
            + table(["wagon", "model", "speed [km/h]", "Wz cosine", "Wz FRA 5", "its standard error", "worse (Wz)",
                     "dQ/Q0 cosine",
                     "dQ/Q0 FRA 5", "worse (dQ/Q0)"], rows, attrs=' id="track-comparison"'))


def _spectra(plan: StudyPlan, store: ResultStore, metrics: list[Metric], add_figure, num, td, table) -> str:
    """Each engine's Welch PSD of the centre floor acceleration against the linear prediction (random track).

    The verdict column is the ``psd`` metric's (comparison.study.metrics: bands past the start from rest), so the table
    and the verdict matrix say the same.
    """
    c = plan.config
    verdicts = {(m.case, m.model, m.test, m.speed_kmh): m for m in metrics if m.analysis == "psd"}
    panels, rows, heads = [], [], []
    for case in [x.name for x in c.cases if c.is_random(x.name)]:
        for model in c.models_of(case):
            speeds = sorted({p.speed_kmh for p in plan.select(case=case, model=model, role="ride")})
            shown = 100.0 if 100.0 in speeds else (speeds[len(speeds) // 2] if speeds else math.nan)
            series = []
            for p in plan.select(case=case, model=model, role="ride"):
                r = ok_result(store, p, RideResult)
                if r is None or r.band_check is None:
                    continue
                check = r.band_check
                heads = heads or [f"{lo:g}-{hi:g} Hz" for lo, hi in check.bands_hz]
                metric = verdicts.get((case, model, p.variant.label, p.speed_kmh))
                rows.append(td(case) + td(model) + td(p.variant.label) + td(f"{p.speed_kmh:g}")
                            + "".join(td(f"{m / q:.3g} ± {se:.2g}" if q > 0 else "n/a") for m, q, se in
                                      zip(check.measured, check.predicted, check.relative_se, strict=True))
                            + num(metric.value if metric else math.nan)
                            + td(metric.verdict.upper() if metric else "missing")
                            + td(metric.detail.partition("untested: ")[2] if metric else ""))
                if p.speed_kmh == shown:
                    series.append(Series(f"{p.variant.label} (Welch)", p.variant.label, r.psd_f_hz, r.psd_centre))
                    if not any(s.style_key == "prediction" for s in series):
                        series.append(Series("linear prediction (layout)", "prediction", r.psd_f_hz,
                                             r.expected_psd))
            if series:
                panels.append(Panel(f"{case}, {model}, {shown:g} km/h: centre floor acceleration", "f [Hz]",
                                    "PSD [(m/s^2)^2/Hz]", tuple(series), logy=True))
    if not rows:
        return ""
    out = ("<h3>Random track: each engine's spectrum against the linear prediction</h3>"
           "<p>The prediction uses neither engine: the layout linearised about static equilibrium (small angle, Hertz "
           "contacts by their tangent stiffness at the static loads, every wheel delayed by its distance behind the "
           "leading one), driven by the FRA class 5 spectrum as the engines read the stored profile (linear "
           "interpolation), and smeared by the Welch window as the engines' estimates are. The table gives the "
           "measured / predicted band power ± its relative standard error, and the largest deviation in "
           "standard errors; "
           f"agreement means every band within {BAND_SIGMAS:g} of them. The standard error of a band follows from "
           "the predicted spectrum's shape and the record's length, not from a count of Welch bins: where the power "
           "sits in a narrow peak (the car body's modes, 0.5-1 Hz) or between the wheelbase filter's notches, a 60 s "
           "record holds few independent samples of it, and the error is large (docs/analyses.md §10). A band in "
           "which a mode started from rest still lacks more power than that error is untested, and named. The "
           "empty wagon is where they should part: "
           "its contacts open (see the criteria above), and a linear model cannot follow a wheel that leaves the "
           "rail.</p>")
    if panels:
        out += add_figure("ride-spectra", panels, "Welch PSD of the centre floor point's vertical acceleration "
                          "(Hann, 10 s segments, 50 % overlap) and the linear prediction.", ncols=2)
    return out + table(["case", "model", "variant", "speed [km/h]", *heads, "max |z| (tested bands)", "verdict",
                        "untested bands"], rows, attrs=' id="psd-check"')
