"""Figures as pure functions: data in, a matplotlib ``Figure`` out (Agg backend, no pyplot state).

The report describes every figure as :class:`Panel` objects holding
:class:`Series`; the same series are written to the figure's CSV file, so the
data behind each figure is exactly what is drawn. Engines and kinematics are
told apart by marker *and* line style as well as colour (:data:`STYLES`), so a
figure reads in greyscale too.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless; must precede the figure imports below
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from comparison.pipeline.registry import BASELINE_ENGINE, ENGINES  # noqa: E402
from wagon.files import atomic_open_text  # noqa: E402


@dataclass(frozen=True)
class Style:
    color: str
    marker: str
    linestyle: str


#: One style per variant label (comparison.study.config.Variant.label) and for auxiliary series.
STYLES: dict[str, Style] = {
    "reference/paper": Style("#1b5e9e", "o", "-"),
    "reference/exact": Style("#2e7d32", "s", "--"),
    "prediction": Style("#555555", "", "-."),
    "bound": Style("#777777", "", (0, (1, 1))),  # type: ignore[arg-type]
    "modes": Style("#000000", "", "-."),
}
DEFAULT_STYLE = Style("#6a1b9a", "^", "-.")

#: The engines under test, in registry order (the first is Exudyn today): each its own colour, marker and line.
TESTED_STYLES = (
    Style("#c62828", "x", ":"),
    Style("#ef6c00", "d", (0, (3, 1, 1, 1))),  # type: ignore[arg-type]
    Style("#00838f", "v", (0, (5, 2))),  # type: ignore[arg-type]
    DEFAULT_STYLE,
)


def style_of(key: str) -> Style:
    """The style of a series key: :data:`STYLES`, else an engine under test's (``<engine>/<kinematics>``) by its
    place in the registry, else :data:`DEFAULT_STYLE`."""
    if key in STYLES:
        return STYLES[key]
    tested = [name for name in ENGINES if name != BASELINE_ENGINE]
    engine = key.split("/")[0]
    return TESTED_STYLES[tested.index(engine) % len(TESTED_STYLES)] if engine in tested else DEFAULT_STYLE


@dataclass(frozen=True)
class Series:
    """One drawn series.

    Attributes
    ----------
    label : str
        Legend entry.
    style_key : str
        A key of :data:`STYLES` (the variant label), so the same engine looks the same everywhere.
    x, y : ndarray, shape (n,)
    kind : {"line", "points"}
    marker, linestyle : str or None
        Override the style's marker or line style, to tell apart two series of one variant
        (car body and bogie, quarter and half); None keeps the variant's.
    """

    label: str
    style_key: str
    x: np.ndarray
    y: np.ndarray
    kind: str = "line"
    marker: str | None = None
    linestyle: str | None = None


@dataclass(frozen=True)
class Panel:
    """One axes: title, axis labels with units, series, optional log scale."""

    title: str
    xlabel: str
    ylabel: str
    series: tuple[Series, ...]
    logy: bool = False
    logx: bool = False
    hlines: tuple[float, ...] = field(default_factory=tuple)


#: Figure margins [in] and gaps between panels, sized for 8 pt titles/labels and 7 pt tick labels.
MARGIN_LEFT_IN = 0.75
MARGIN_RIGHT_IN = 0.15
MARGIN_BOTTOM_IN = 0.5
MARGIN_TOP_IN = 0.35
#: horizontal gap as a fraction of the mean panel width (room for the right panel's y label)
PANEL_WSPACE = 0.28
#: vertical gap per row [in] (x label of the upper panel plus the title of the lower one)
PANEL_HSPACE_IN = 0.85


def _gap_fraction(usable_in: float, n: int, gap_in: float) -> float:
    """Matplotlib's ``hspace`` (gap / axes height) for ``n`` rows with ``gap_in`` inches between them."""
    axes_in = (usable_in - (n - 1) * gap_in) / n
    return gap_in / axes_in


def panel_figure(panels: Sequence[Panel], ncols: int = 2, width_in: float = 9.0, row_height_in: float = 3.2) -> Figure:
    """A grid of panels (``ncols`` wide) with legends, labels and consistent styles."""
    n = max(1, len(panels))
    ncols = min(ncols, n)
    nrows = (n + ncols - 1) // ncols
    height_in = row_height_in * nrows
    fig = Figure(figsize=(width_in, height_in))
    FigureCanvasAgg(fig)
    # Fixed margins in inches instead of constrained layout: the panels all carry the same 7-8 pt
    # labels, and constrained layout's repeated text measurement was half of a report's rerender time.
    fig.subplots_adjust(
        left=MARGIN_LEFT_IN / width_in,
        right=1.0 - MARGIN_RIGHT_IN / width_in,
        bottom=MARGIN_BOTTOM_IN / height_in,
        top=1.0 - MARGIN_TOP_IN / height_in,
        wspace=PANEL_WSPACE,
        hspace=_gap_fraction(height_in - MARGIN_TOP_IN - MARGIN_BOTTOM_IN, nrows, PANEL_HSPACE_IN),
    )
    for k, panel in enumerate(panels):
        ax = fig.add_subplot(nrows, ncols, k + 1)
        drawn = False
        for s in panel.series:
            st = style_of(s.style_key)
            st = Style(st.color, st.marker if s.marker is None else s.marker,
                       st.linestyle if s.linestyle is None else s.linestyle)
            x, y = np.asarray(s.x, dtype=float), np.asarray(s.y, dtype=float)
            if panel.logy:
                y = np.where(y > 0, y, np.nan)
            if not np.any(np.isfinite(y)):
                continue
            drawn = True
            if s.kind == "points":
                ax.plot(x, y, linestyle="none", marker=st.marker or ".", markersize=4, color=st.color,
                        markerfacecolor="none" if st.marker in ("o", "s") else st.color, label=s.label, alpha=0.85)
            else:
                ax.plot(x, y, linestyle=st.linestyle, marker=st.marker if x.size <= 40 else None, markersize=4,
                        color=st.color, markerfacecolor="none", label=s.label, linewidth=1.2)
        for h in panel.hlines:
            ax.axhline(h, color="#999999", linewidth=0.8, linestyle="-")
        if panel.logy and drawn:
            ax.set_yscale("log")
        if panel.logx:
            ax.set_xscale("log")
        if drawn:
            _at_least_visible_range(ax)
        ax.set_title(panel.title, fontsize=8, wrap=True)
        ax.set_xlabel(panel.xlabel, fontsize=8)
        ax.set_ylabel(panel.ylabel, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, linewidth=0.3, alpha=0.6)
        if drawn:
            ax.legend(fontsize=7, loc="best")
        else:
            ax.text(0.5, 0.5, "no data (task missing or failed)", transform=ax.transAxes, ha="center", va="center",
                    fontsize=8)
    return fig


#: A displayed axis range at least this fraction of the data's magnitude: a single Poincaré point (or a
#: set that repeats to round-off) is drawn as a point, not as an axis zoomed to 1e-12 with an offset.
MIN_RELATIVE_RANGE = 1.0e-3


def _at_least_visible_range(ax) -> None:
    for name, get, setter, scale in (("x", ax.get_xlim, ax.set_xlim, ax.get_xscale),
                                     ("y", ax.get_ylim, ax.set_ylim, ax.get_yscale)):
        if scale() != "linear":
            continue
        ax.ticklabel_format(axis=name, useOffset=False, style="sci", scilimits=(-3, 4))
        lo, hi = get()
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        need = 0.5 * MIN_RELATIVE_RANGE * max(abs(lo), abs(hi))
        if half < need:
            setter(mid - need, mid + need)


def figure_png(fig: Figure, dpi: int = 90) -> bytes:
    """PNG bytes of ``fig``."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


CSV_COLUMNS = ("panel", "series", "style", "x_label", "y_label", "x", "y")


def write_panels_csv(path: str | Path, panels: Sequence[Panel]) -> int:
    """The data of every series of ``panels`` as a tidy CSV (exact ``repr`` floats); returns the rows."""
    rows = 0
    with atomic_open_text(path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for p in panels:
            for s in p.series:
                for x, y in zip(np.asarray(s.x, dtype=float), np.asarray(s.y, dtype=float), strict=True):
                    w.writerow([p.title, s.label, s.style_key, p.xlabel, p.ylabel, repr(float(x)), repr(float(y))])
                    rows += 1
    return rows
