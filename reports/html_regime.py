"""The report's "Regime maps" section: the study's stored maps over speed x one parameter (docs/analyses.md §9).

Reads the maps of ``StudyConfig.regime_maps`` back from the store
(:func:`comparison.study.plan.regime_map_plan`, :func:`comparison.study.regime_map.collect_regime_map`); it never
simulates. Each map is one figure, drawn as maps over speed x the parameter (the regime of every cell as a
colour, the cells not settled within the cap hatched; the largest Lyapunov exponent on a colour scale), the
same figure ``wagon-study regime-map`` writes, with the cells as CSV, and a table of how many cells fall in
each regime.
"""

from __future__ import annotations

import html
from collections.abc import Callable

import numpy as np

from comparison.pipeline.store import ResultStore
from comparison.study.plan import StudyPlan, regime_map_plan
from comparison.study.regime_map import (
    BLOWUP,
    CHAOTIC,
    MISSING,
    QUASI_PERIODIC,
    UNRESOLVED,
    RegimeMap,
    collect_regime_map,
    write_regime_map_csv,
)
from wagon.model import m_s_to_kmh

# -- the figure --------------------------------------------------------------------------------------------

#: Colours of the regimes (period-N share one scale, darker with N).
REGIME_COLOURS = {QUASI_PERIODIC: "#e6a817", CHAOTIC: "#c0392b", UNRESOLVED: "#9e9e9e", BLOWUP: "#000000",
                  MISSING: "#ffffff"}
PERIOD_COLOURS = ("#2c7fb8", "#41b6c4", "#7fcdbb", "#253494", "#081d58")
#: Half-width of the exponent colour scale's linear band [1/s]: the classifier's zero band is 1e-3 1/s
#: (comparison.dynamics.regimes.DEFAULT_MLE_ZERO_TOL) and the measured uncertainties are 0.01-0.06 1/s.
MLE_LINEAR_BAND_PER_S = 0.01
SHORT_LABELS = {QUASI_PERIODIC: "QP", CHAOTIC: "C", UNRESOLVED: "?", BLOWUP: "B", MISSING: ""}


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around sorted centres (a single centre gets a unit-relative width)."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        half = 0.5 * (abs(c[0]) or 1.0) * 0.1
        return np.array([c[0] - half, c[0] + half])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def regime_map_figure(rmap: RegimeMap):
    """The map as a matplotlib Figure: regimes as colours (period N written in each cell, cells not settled
    within the cap hatched) and the exponent [1/s] as a colour scale."""
    from matplotlib.colors import ListedColormap, SymLogNorm
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch, Rectangle

    plan = rmap.plan
    labels = rmap.grid("regime")
    order = sorted({str(v) for v in labels.ravel()}, key=_label_order)
    colours = [_colour(label) for label in order]
    codes = np.vectorize(order.index)(labels)
    speeds_kmh = np.array([m_s_to_kmh(v) for v in plan.speeds_m_s])
    values = np.array(plan.axis.values)
    x, y = _edges(speeds_kmh), _edges(values)
    fig = Figure(figsize=(11.0, 4.2), layout="constrained")
    ax_r, ax_m = fig.subplots(1, 2)
    ax_r.pcolormesh(x, y, codes, cmap=ListedColormap(colours), vmin=-0.5, vmax=len(order) - 0.5,
                    edgecolors="0.85", linewidth=0.5)  # fmt: skip
    settled = rmap.grid("settled").astype(bool)
    for (i, j), label in np.ndenumerate(labels):
        text = label.removeprefix("period-") if label.startswith("period-") else SHORT_LABELS.get(label, "?")
        ax_r.text(speeds_kmh[j], values[i], text, ha="center", va="center", fontsize=8)
        if not settled[i, j] and label != MISSING:
            # not settled within the cap: classified as it stands, so marked as less certain
            ax_r.add_patch(Rectangle((x[j], y[i]), x[j + 1] - x[j], y[i + 1] - y[i], fill=False, hatch="///",
                                     edgecolor="0.35", linewidth=0.0))
    handles = [_patch(c, lab) for c, lab in zip(colours, order, strict=True)]
    if np.any(~settled & (labels != MISSING)):
        handles.append(Patch(facecolor="white", edgecolor="0.35", hatch="///", label="not settled within the cap"))
    ax_r.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    ax_r.set_title(f"regime ({plan.engine}, {plan.model}, {plan.kinematics})")
    mle = np.ma.masked_invalid(rmap.grid("mle_per_s").astype(float))
    bound = float(np.max(np.abs(mle))) if mle.count() else 1.0
    # symmetric-log: a chaotic +10 1/s beside periodic -0.2 1/s leaves both readable
    norm = SymLogNorm(linthresh=MLE_LINEAR_BAND_PER_S, vmin=-(bound or 1.0), vmax=bound or 1.0)
    mesh = ax_m.pcolormesh(x, y, mle, cmap="RdBu_r", norm=norm, edgecolors="0.85", linewidth=0.5)
    fig.colorbar(mesh, ax=ax_m, label="largest Lyapunov exponent [1/s]")
    ax_m.set_title("largest Lyapunov exponent (Benettin, from the settled state)")
    for ax in (ax_r, ax_m):
        ax.set_xlabel("speed [km/h]")
        ax.set_ylabel(f"{plan.axis.key} [SI]")
    return fig


def _label_order(label: str) -> tuple[int, int]:
    if label.startswith("period-"):
        return 0, int(label.removeprefix("period-"))
    return 1, [QUASI_PERIODIC, CHAOTIC, UNRESOLVED, BLOWUP, MISSING].index(label) if label in REGIME_COLOURS else 9


def _colour(label: str) -> str:
    if label.startswith("period-"):
        n = int(label.removeprefix("period-"))
        return PERIOD_COLOURS[min(n, len(PERIOD_COLOURS)) - 1]
    return REGIME_COLOURS.get(label, REGIME_COLOURS[UNRESOLVED])


def _patch(colour: str, label: str):
    from matplotlib.patches import Patch

    return Patch(facecolor=colour, edgecolor="0.5", label=label)


def regime_map_png(rmap: RegimeMap) -> bytes:
    """PNG bytes of :func:`regime_map_figure` (module level, so a worker process can draw it)."""
    from reports.figures import figure_png

    return figure_png(regime_map_figure(rmap))


def regime_maps_body(plan: StudyPlan, store: ResultStore, add_drawn: Callable[..., str]) -> str:
    """The section's HTML body; ``add_drawn(name, draw, args, write_csv, caption)`` embeds a figure that
    ``draw(*args)`` renders to PNG, its data written by ``write_csv(path)`` (``reports.html.Figures.add_drawn``)."""
    specs = plan.config.regime_maps
    if not specs:
        return "<p>This study configuration computes no regime map.</p>"
    esc = html.escape
    body = (
        "<p>Each cell is a settled brute force (every coordinate's Poincaré points repeating to the settling "
        "tolerance of its own range, at most the stated number of periods; a cell that has not settled by then is "
        "classified as it is) and Benettin's largest Lyapunov exponent started from its settled state; the regime "
        "is the clustering of the Poincaré points (period-N) or else the exponent's sign. Reference engine, exact "
        "kinematics. A finer map runs on a cluster: <code>wagon-study regime-map --executor dask</code> (README).</p>"
    )
    for spec in specs:
        rmap = collect_regime_map(store, regime_map_plan(plan.config, spec))
        settings = spec.settings
        unsettled = sum(1 for p in rmap.points if p.regime != MISSING and not p.settled)
        caption = (
            f"Regime map '{spec.name}' of case {spec.case} ({spec.model} model): {spec.axis.key} over "
            f"{len(spec.axis.values)} values x {len(spec.speeds_kmh)} speeds; settled brute force (at most "
            f"{settings.bifurcation.max_transient_periods} periods, {settings.bifurcation.n_samples} Poincaré points), "
            f"Benettin over {settings.lyapunov.n_periods} periods."
        )
        body += f"<h3>{esc(spec.name)}: {esc(spec.axis.key)}</h3>"
        body += add_drawn(f"regime_map_{spec.name}", regime_map_png, (rmap,),
                          lambda path, rmap=rmap: write_regime_map_csv(path, rmap), caption)
        rows = "".join(f"<tr><td>{esc(label)}</td><td>{n}</td></tr>" for label, n in rmap.counts().items())
        body += (f'<table class="regime-counts"><thead><tr><th>regime</th><th>cells</th></tr></thead>'
                 f"<tbody>{rows}</tbody></table>")
        rows = "".join(f"<tr><td>{esc(route)}</td><td>{n}</td></tr>" for route, n in rmap.route_counts().items())
        body += ('<table class="regime-routes"><thead><tr><th>concluded by</th><th>cells</th></tr></thead>'
                 f"<tbody>{rows}</tbody></table>")
        mle = rmap.grid("mle_per_s")
        finite = mle[np.isfinite(mle)]
        body += (
            f'<p class="note">{unsettled} of {len(rmap.points)} cells did not settle within the cap and are '
            "classified as they stand"
            + (f"; exponents from {finite.min():.3g} to {finite.max():.3g} 1/s" if finite.size else "")
            + (f"; {int(np.sum(~np.isfinite(mle)))} cells without an exponent" if finite.size < mle.size else "")
            + ".</p>"
        )
    return body
