"""The report's "Hunting and critical speed" section (docs/analyses.md §11): the lateral kinds on every engine.

Read from the store only: each variant's stored hunting analysis (root locus, Hopf point, branch of cycles through
its fold, ramp estimates), the critical-speed metrics of every comparison, and Klingel's wavelength from the
parameters (a formula, docs/model.md §7.6).
"""

from __future__ import annotations

import html
import math
from collections.abc import Callable

import numpy as np

from comparison.dynamics.autonomous import klingel_wavelength
from comparison.dynamics.hunting import CriticalSpeeds, flange_watch
from comparison.pipeline.store import ResultStore
from comparison.study.config import Variant
from comparison.study.metrics import Metric, ok_result
from comparison.study.plan import StudyPlan
from reports.figures import Panel, Series
from wagon.layout import LATERAL_KINDS, layout
from wagon.model import m_s_to_kmh
from wagon.units import KMH_PER_M_S, MM_PER_M


def _result(plan: StudyPlan, store: ResultStore, case: str, model: str, v: Variant) -> CriticalSpeeds | None:
    planned = plan.select(case=case, model=model, variant=v, role="hunting")
    return ok_result(store, planned[0], CriticalSpeeds) if planned else None


def _kmh(v: float) -> float:
    return m_s_to_kmh(v) if math.isfinite(v) else math.nan


def _locus_series(result: CriticalSpeeds, v: Variant) -> Series:
    locus = result.root_locus
    return Series(v.label, v.label, KMH_PER_M_S * np.asarray(locus.speeds, dtype=float), np.asarray(locus.max_real))


def _branch_series(result: CriticalSpeeds, v: Variant, watch: int) -> list[Series]:
    """The branch as runs of equal stability: stable solid, unstable dashed (one legend entry per kind)."""
    cycles = result.branch.cycles if result.branch is not None else ()
    out: list[Series] = []
    start = 0
    labelled: set[bool] = set()
    for i in range(1, len(cycles) + 1):
        if i == len(cycles) or cycles[i].stable != cycles[start].stable:
            run = cycles[start:i + 1] if i < len(cycles) else cycles[start:i]  # join the runs at their meeting point
            stable = cycles[start].stable
            label = "" if stable in labelled else f"{v.label} ({'stable' if stable else 'unstable'})"
            labelled.add(stable)
            out.append(Series(label, v.label, np.array([m_s_to_kmh(c.speed) for c in run]),
                              np.array([0.5 * MM_PER_M * c.peak_to_peak[watch] for c in run]),
                              linestyle="-" if stable else "--"))
            start = i
    return out


def _brute_series(result: CriticalSpeeds, v: Variant, watch: int) -> list[Series]:
    """Where each brute-force start went: half the peak-to-peak of its record (the centred motion's 0 for a start
    that came to rest), the small starts and the hunting starts apart."""
    out = []
    for start, (marker, what) in enumerate((("o", "small start"), ("x", "hunting start"))):
        runs = [a for a in result.attractors[start::2] if a.status.ok]
        if runs:
            out.append(Series(f"{v.label} brute force ({what})", v.label,
                              np.array([m_s_to_kmh(a.speed) for a in runs]),
                              np.array([0.5 * MM_PER_M * a.peak_to_peak[watch] for a in runs]), kind="points",
                              marker=marker))
    return out


def _row(v: Variant, r: CriticalSpeeds | None, td, num) -> str:
    if r is None:
        return td(v.label) + td("task missing or failed") + "".join(td("") for _ in range(7))
    ramps = {x.deceleration: x for x in r.ramps}
    ramp_cells = "".join(num(_kmh(ramps[a].critical_speed)) if a in ramps else td("-") for a in (0.5, 0.1))
    hopf_f = r.hopf.frequency_hz if r.hopf is not None else math.nan
    kind = ("subcritical" if r.subcritical else "supercritical") if r.hopf is not None else "-"
    n = len(r.branch.cycles) if r.branch is not None else 0
    status = "ok" if r.status.ok else f"{r.status.value}: {r.message}"
    return (td(v.label) + num(_kmh(r.linear_critical_speed)) + num(hopf_f) + td(kind)
            + num(_kmh(r.nonlinear_critical_speed)) + ramp_cells + td(f"{n}") + td(html.escape(status)))


def hunting_body(plan: StudyPlan, store: ResultStore, metrics: list[Metric], add_figure: Callable[..., str],
                 num: Callable[..., str], td: Callable[..., str], table: Callable[..., str]) -> str:
    """The section's HTML (figures through ``add_figure``, numbers through ``num``)."""
    c = plan.config
    pairs = [(case.name, model) for case in c.cases for model in c.models_of(case.name) if model in LATERAL_KINDS]
    if not pairs:
        return "<p>This study runs no lateral kind.</p>"
    body = ("<p>The wheelset and the Cooperrider-type bogie on straight, perfect track (docs/model.md §7): conical "
            "wheels, Kalker's creep with Vermeulen-Johnson saturation, a dead-band flange. Nothing forces them, so "
            "each variant computes the root locus of centred running, its Hopf point (the linear critical speed "
            "V<sub>L</sub>), the branch of hunting cycles born there, continued in speed through its fold (the "
            "nonlinear critical speed V<sub>NL</sub>, the lowest speed with a hunting cycle; V<sub>L</sub> when the "
            "Hopf point is supercritical), and the ramp method's estimate: decelerating from the hunting cycle at "
            "V<sub>L</sub> + 10 m/s, the speed where the leading wheelset's lateral motion stops striking the "
            "flange (docs/analyses.md §11). A slow passage through a fold is delayed, so the ramp reads below "
            "V<sub>NL</sub>, less so the slower it decelerates.</p>")
    for case, model in pairs:
        params = next(x.params for x in c.cases if x.name == case)
        lay = layout(params, model)
        watch, clearance = flange_watch(lay)
        lat = params.lateral
        variants = c.variants_of(case, model)
        results = {v: _result(plan, store, case, model, v) for v in variants}
        body += f"<h3>{html.escape(case)} ({html.escape(model)}, {lay.n_dof} DOF)</h3>"
        header = ["variant", "V_L [km/h]", "f at V_L [Hz]", "Hopf point", "V_NL [km/h]", "ramp 0.5 m/s² [km/h]",
                  "ramp 0.1 m/s² [km/h]", "cycles", "status"]
        body += table(header, [_row(v, r, td, num) for v, r in results.items()],
                      caption="Critical speeds per variant, from the stored hunting analysis.")
        klingel = klingel_wavelength(lat.rolling_radius_m, lat.contact_half_gauge_m, lat.conicity)
        locus_panels, branch_series = [], []
        for v, r in results.items():
            if r is None:
                continue
            locus_panels.append(_locus_series(r, v))
            branch_series += _branch_series(r, v, watch) + _brute_series(r, v, watch)
        base = next((r for r in results.values() if r is not None), None)
        if base is not None and np.asarray(base.root_locus.frequency_hz).size:
            v0 = float(base.root_locus.speeds[0])
            f0 = float(base.root_locus.frequency_hz[0])
            wavelength = v0 / f0 if f0 > 0.0 else math.nan
            body += (f"<p>Wavelength of the least-damped mode at {m_s_to_kmh(v0):.4g} km/h, the locus's lowest "
                     f"speed: {wavelength:.4g} m; Klingel's free wheelset, 2&pi;&radic;(l r<sub>0</sub>/&lambda;): "
                     f"{klingel:.4g} m (the suspension shifts the presets' own; tests/test_lateral_reference.py "
                     "reproduces Klingel's with the suspension removed).</p>")
        body += add_figure(
            f"hunting-{case}",
            [Panel("root locus: largest real part of centred running's eigenvalues", "speed [km/h]",
                   "max Re(lambda) [1/s]", tuple(locus_panels), hlines=(0.0,)),
             Panel("bifurcation diagram: the hunting cycles", "speed [km/h]",
                   f"{lay.dof_names[watch]}: half peak-to-peak [mm]", tuple(branch_series),
                   hlines=(MM_PER_M * clearance,))],
            f"{case}: root locus and the branch of cycles from the Hopf point (stable solid, unstable dashed); the "
            f"horizontal line on the right is the flange clearance ({MM_PER_M * clearance:g} mm).")
        portraits = [Series(f"{v.label} at {m_s_to_kmh(r.portrait_speed):.4g} km/h", v.label,
                            MM_PER_M * np.asarray(r.portrait_y)[:, watch],
                            MM_PER_M * np.asarray(r.portrait_y)[:, lay.n_dof + watch])
                     for v, r in results.items() if r is not None and np.asarray(r.portrait_y).size]
        if portraits:
            top = max(float(np.max(np.abs(s.y))) for s in portraits)
            band = [Series("flange clearance" if i == 0 else "", "", np.array([x, x]), np.array([-top, top]),
                           linestyle=":") for i, x in enumerate((-MM_PER_M * clearance, MM_PER_M * clearance))]
            body += add_figure(
                f"hunting-portrait-{case}",
                [Panel("phase portrait of the stable hunting cycle", f"{lay.dof_names[watch]} [mm]",
                       f"{lay.dof_names[watch]}_dot [mm/s]", tuple(portraits + band))],
                f"{case}: one period of the stable hunting cycle at the check speed (where the study sets one; else "
                "the stable cycle nearest V_L + 10 m/s), each variant's own; the dotted lines are the flange "
                "clearance: beyond them the flange is struck.", ncols=1)
        brute = [(v, a) for v, r in results.items() if r is not None for a in r.attractors]
        if brute:
            body += table(["variant", "speed [km/h]", "start", "reached", "half peak-to-peak [mm]"],
                          [td(v.label) + num(m_s_to_kmh(a.speed)) + td("small" if i % 2 == 0 else "hunting")
                           + td(a.kind) + num(0.5 * MM_PER_M * a.peak_to_peak[watch])
                           for i, (v, a) in enumerate(brute)],
                          caption=f"Brute force: from a {MM_PER_M * 1e-4:g} mm disturbance and from the stable "
                                  "hunting cycle nearest each speed, after a 40 s transient, what each start reaches "
                                  "(irregular: neither at rest nor periodic in the 2 s record, e.g. still decaying "
                                  "near the Hopf point, where the centred motion's damping tends to 0).")
        exponents = [(v, e) for v, r in results.items() if r is not None for e in r.lyapunov]
        if exponents:
            body += "<p>Largest Lyapunov exponents of the irregular motions that strike the flange: " + ", ".join(
                f"{html.escape(v.label)} {m_s_to_kmh(e.speed):.4g} km/h: {e.mle_per_s:.3g} 1/s" for v, e in exponents
            ) + ".</p>"
        rows = [td(m.comparison) + td(m.name) + num(m.value) + num(m.tolerance) + td(m.verdict.upper())
                + td(html.escape(m.detail)) for m in metrics if m.case == case and m.model == model]
        if rows:
            body += table(["comparison", "metric", "value", "tolerance", "verdict", "detail"], rows,
                          caption="Critical-speed metrics: each engine against reference/exact (its check cycles "
                                  "against the reference's by the engines' integrator, stepping across the "
                                  "flange's kinks), the engines against each other (cross), the small-angle "
                                  "kinematics against the exact one (modelling), and reference/exact stepping "
                                  "across the kinks against locating them (method: what an integrator without "
                                  "event location costs these cycles, docs/analyses.md §11.4).")
    return body
