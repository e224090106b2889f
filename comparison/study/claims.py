"""The paper's claims checked against the study: each quoted amplitude, regime and bifurcation,
with what the computation shows (docs/analyses.md).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from comparison.dynamics.results import RegimeResult
from comparison.pipeline.runners import RosensteinPair
from comparison.pipeline.store import ResultStore
from comparison.study.config import REF_PAPER
from comparison.study.metrics import mle_for, ok_result, orbit_of, regime_for
from comparison.study.plan import StudyPlan
from wagon.layout import kind_layout
from wagon.model import dof_names
from wagon.units import MM_PER_M

# -- the paper's claims ---------------------------------------------------------------------------

#: Relative agreement asked of a quoted amplitude: the paper quotes two significant digits read
#: off its diagrams, so +-20 % covers the reading; "<" claims are checked as bounds.
AMPLITUDE_REL_TOL = 0.2

#: The paper's quoted maximum vertical displacements [mm] (car body, bogie frame) per model and speed
#: (Section 3.1, and Section 3.2 for 85 and 100 km/h, which it gives for the quarter model).
PAPER_AMPLITUDES_MM = {
    ("half", 90.0): (0.12, 0.05),
    ("quarter", 90.0): (0.14, 0.055),
    ("half", 120.0): (0.65, 0.45),
    ("quarter", 120.0): (0.6, 0.4),
    ("quarter", 85.0): (0.05, 0.022),
    ("quarter", 100.0): (0.14, 0.055),
}
#: Upper bounds below 75 km/h [mm] (car body, bogie): half 0.03 / 0.02, quarter 0.04 / 0.02.
PAPER_BOUNDS_BELOW_75_MM = {"half": (0.03, 0.02), "quarter": (0.04, 0.02)}


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims, what the study finds, and the verdict."""

    claim: str
    finding: str
    verdict: str  # "reproduced" | "not reproduced" | "not evaluated"
    evidence: str


def _amplitudes_mm(
    plan: StudyPlan, store: ResultStore, case: str, model: str, speed: float
) -> tuple[float, float] | None:
    """Max |z - z_static| of car body and bogie over the settled period-1 orbit [mm] (reference/paper)."""
    point = orbit_of(store, plan.find(case, model, REF_PAPER, "orbit", speed))
    if point is None or point.profile is None:
        return None
    names = dof_names(model)
    prof = point.profile.max_rel_static
    from comparison.pipeline.runners import bogie_coordinate

    return (MM_PER_M * float(prof[names.index(kind_layout(model).observables.floor_bounce)]),
            MM_PER_M * float(prof[names.index(bogie_coordinate(model))]))


def _regime_text(r: RegimeResult | None) -> str:
    if r is None:
        return "missing"
    return f"period-{r.period}" if r.regime == "periodic" else r.regime


def paper_claims(plan: StudyPlan, store: ResultStore, case: str = "paper") -> list[Claim]:
    """The paper's claims (Sections 3.1-3.2 and the conclusions) against the study's stored results."""
    c = plan.config
    if case not in [x.name for x in c.cases]:
        return []
    claims: list[Claim] = []
    # the shooting chain also runs the figure speeds (75, 85 km/h are not on the 10 km/h grid)
    grid = sorted(set(c.grid_kmh) | set(c.figure_speeds_kmh))

    def orbit_evidence(model: str, speeds: Iterable[float]) -> tuple[bool, str]:
        parts, all_stable = [], True
        for v in speeds:
            pt = orbit_of(store, plan.find(case, model, REF_PAPER, "orbit", v))
            if pt is None:
                parts.append(f"{v:g}: no orbit")
                all_stable = False
                continue
            mu = float(np.abs(pt.orbit.multipliers[0]))
            all_stable &= bool(pt.orbit.stable)
            parts.append(f"{v:g}: |mu|max={mu:.6f}")
        return all_stable, "; ".join(parts)

    def regimes_at(model: str, v: float) -> str:
        short = regime_for(plan, store, case, model, REF_PAPER, v, "bf_short")
        settled = regime_for(plan, store, case, model, REF_PAPER, v, "bf_settled")
        mle = mle_for(plan, store, case, model, REF_PAPER, v)
        mle_text = f"MLE {mle.mle_per_s:.4g} +- {mle.uncertainty_per_s:.2g} 1/s ({mle.method})" if mle else "no MLE"
        return (f"short transient: {_regime_text(short)}; settled: {_regime_text(settled)}; {mle_text}")

    for model in c.models:
        low = [v for v in grid if v <= 75.0]
        stable, ev = orbit_evidence(model, low)
        claims.append(Claim(
            f"{model}: period-1 motion up to 75 km/h",
            "stable period-1 orbits (all Floquet multipliers inside the unit circle)" if stable and low
            else "not all speeds up to 75 km/h have a stable period-1 orbit",
            "reproduced" if stable and low else ("not evaluated" if not low else "not reproduced"),
            ev,
        ))
        for v, text, expect in ((75.0, "period-6 (car body) / period-4 (bogie) at 75 km/h", "periodic>1"),
                                (85.0, "multi-periodic motion at 85 km/h", "periodic>1"),
                                (100.0, "chaos at 100 km/h", "chaotic")):
            if v not in grid:
                claims.append(Claim(f"{model}: {text}", "speed not in the study's grid", "not evaluated", ""))
                continue
            stable, ev = orbit_evidence(model, [v])
            r = regime_for(plan, store, case, model, REF_PAPER, v, "bf_settled") or regime_for(
                plan, store, case, model, REF_PAPER, v, "bf_short")
            mle = mle_for(plan, store, case, model, REF_PAPER, v)
            if expect == "chaotic":
                found = r is not None and r.regime == "chaotic" and mle is not None and mle.mle_per_s > 0
            else:
                found = r is not None and r.regime == "periodic" and r.period > 1
            claims.append(Claim(
                f"{model}: {text}",
                ("stable period-1 orbit" if stable else "no stable period-1 orbit") + f"; {regimes_at(model, v)}",
                "reproduced" if found else "not reproduced",
                ev,
            ))
        # amplitudes
        bound = PAPER_BOUNDS_BELOW_75_MM[model]
        below = [v for v in grid if v < 75.0]
        amps = [(v, _amplitudes_mm(plan, store, case, model, v)) for v in below]
        known = [(v, a) for v, a in amps if a is not None]
        if known:
            car = max(a[0] for _, a in known)
            bog = max(a[1] for _, a in known)
            ok = car < bound[0] and bog < bound[1]
            claims.append(Claim(
                f"{model}: max vertical displacement below 75 km/h < {bound[0]:g} / {bound[1]:g} mm (car body / bogie)",
                f"{car:.3g} / {bog:.3g} mm (max over {', '.join(f'{v:g}' for v, _ in known)} km/h, settled orbit)",
                "reproduced" if ok else "not reproduced",
                "max |z - z_static| over the shot period-1 orbit (reference, paper kinematics)",
            ))
        for (m, v), (pc, pb) in PAPER_AMPLITUDES_MM.items():
            if m != model:
                continue
            a = _amplitudes_mm(plan, store, case, model, v) if v in grid else None
            if a is None:
                claims.append(Claim(f"{model}: {v:g} km/h amplitudes {pc:g} / {pb:g} mm", "no orbit at this speed",
                                    "not evaluated", ""))
                continue
            ok = all(abs(x - p) <= AMPLITUDE_REL_TOL * p for x, p in zip(a, (pc, pb), strict=True))
            claims.append(Claim(
                f"{model}: {v:g} km/h max vertical displacement {pc:g} / {pb:g} mm (car body / bogie)",
                f"{a[0]:.3g} / {a[1]:.3g} mm",
                "reproduced" if ok else "not reproduced",
                f"settled period-1 orbit; tolerance +-{AMPLITUDE_REL_TOL:.0%} of the quoted value",
            ))
    # half vs quarter agreement
    if "half" in c.models and "quarter" in c.models:
        worst, where = 0.0, ""
        for v in grid:
            aq = _amplitudes_mm(plan, store, case, "quarter", v)
            ah = _amplitudes_mm(plan, store, case, "half", v)
            if aq is None or ah is None:
                continue
            for k, body in enumerate(("car body", "bogie")):
                rel = abs(aq[k] - ah[k]) / max(ah[k], 1e-12)
                if rel > worst:
                    worst, where = rel, f"{body} at {v:g} km/h: quarter {aq[k]:.3g} mm, half {ah[k]:.3g} mm"
        claims.append(Claim(
            "half and quarter models agree (differences 'very small and can be ignored')",
            f"largest relative difference of max displacements {worst:.3g} ({where})",
            "reproduced" if worst <= AMPLITUDE_REL_TOL else "not reproduced",
            f"tolerance {AMPLITUDE_REL_TOL:.0%} (the paper's own quoted half/quarter values differ by up to 17 %)",
        ))
    # per-coordinate Lyapunov at 100 km/h
    for model in c.models:
        pair = ok_result(store, plan.find(case, model, REF_PAPER, "rosenstein", 100.0), RosensteinPair)
        if pair is None:
            claims.append(Claim(
                f"{model}: Lyapunov exponent at 100 km/h positive for the car body, negative for the bogie",
                "not computed", "not evaluated", ""))
            continue
        car, bog = pair.carbody.mle_per_s, pair.bogie.mle_per_s
        system = mle_for(plan, store, case, model, REF_PAPER, 100.0)
        ok = car > 0 > bog
        claims.append(Claim(
            f"{model}: Lyapunov exponent at 100 km/h positive for the car body, negative for the bogie",
            f"per-coordinate (Rosenstein) car body {car:.4g} +- {pair.carbody.uncertainty_per_s:.2g} 1/s, "
            f"bogie {bog:.4g} +- {pair.bogie.uncertainty_per_s:.2g} 1/s; whole system "
            + (f"{system.mle_per_s:.4g} +- {system.uncertainty_per_s:.2g} 1/s ({system.method})" if system else "n/a"),
            "reproduced" if ok else "not reproduced",
            "a per-coordinate exponent is not the system's; the system exponent decides chaos",
        ))
    return claims
