"""Panel helpers of the figures: trace columns read safely, "no data" panels, axis limits.

Traces are mappings of column name -> array in SI (`slung_env.evaluation.trace`, NED); the
helpers give feet for the paper's x (north) and y (east).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.ticker import FuncFormatter, NullFormatter

from slung_env.evaluation.figures.style import pyplot, save_figure
from slung_env.units import FT

MIN_SPAN_FT = 2.0  # [ft] or [ft/s]: narrowest y range of a trace panel, so a flat line looks flat
REFERENCE_STYLE = {"color": "black", "linewidth": 1.2}  # the maneuver's reference trajectory
_KICK_STYLE = {"color": "0.45", "linewidth": 0.8, "linestyle": "-", "alpha": 0.8}
_NO_DATA = "no data"


def column(trace: Mapping[str, np.ndarray], name: str) -> np.ndarray | None:
    """`trace[name]` as a float array, or None if it is missing or empty."""
    if name not in trace:
        return None
    a = np.asarray(trace[name], dtype=float)
    return a if a.size else None


def has_data(*arrays: np.ndarray | None) -> bool:
    """True if every array is present and at least one holds a finite value."""
    return all(a is not None for a in arrays) and any(np.isfinite(a).any() for a in arrays)


def aligned(time: np.ndarray, *columns: np.ndarray) -> tuple[np.ndarray, ...]:
    """The common leading rows of `time` and `columns` (a shorter column cuts all)."""
    n = min(len(time), *(len(c) for c in columns))
    return (time[:n], *(c[:n] for c in columns))


def xy_ft(a: np.ndarray) -> np.ndarray:
    """The north and east components of (n, 3) positions or velocities [m], in [ft]."""
    return np.atleast_2d(a)[:, :2] / FT


def no_data(ax, text: str = _NO_DATA, clear_ticks: bool = True, y: float = 0.5) -> None:
    """Say `text` at height `y` (axes fraction) of the panel; no ticks if `clear_ticks`."""
    ax.text(
        0.5, y, text, ha="center", va="center", transform=ax.transAxes, color="0.4", fontsize=12
    )
    if clear_ticks:
        ax.set_xticks([])
        ax.set_yticks([])


def min_span(ax, span: float = MIN_SPAN_FT, axis: str = "y") -> None:
    """Widen the `axis` limits about their centre to at least `span` (data units)."""
    get, set_ = (ax.get_ylim, ax.set_ylim) if axis == "y" else (ax.get_xlim, ax.set_xlim)
    lo, hi = get()
    if hi - lo < span:
        mid = 0.5 * (lo + hi)
        set_(mid - 0.5 * span, mid + 0.5 * span)


def min_span_equal(ax, span: float = MIN_SPAN_FT) -> None:
    """Equal aspect (the panel keeps its size) showing at least `span` in x and in y.

    Widens the data limits rather than fixing the view limits, which the aspect would override.
    """
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    cx, cy, h = 0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * span
    ax.update_datalim([(cx - h, cy - h), (cx + h, cy + h)])
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")


def plain_log_ticks(axis) -> None:
    """Major ticks of a log axis as plain numbers (0.1, 1, 10), minor ticks unlabelled."""
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def draw_kicks(ax, kick_times: Sequence[float], label: bool) -> None:
    """Thin vertical lines at the load velocity kicks (one legend entry if `label`)."""
    for i, t in enumerate(kick_times):
        ax.axvline(float(t), **_KICK_STYLE, label="kick" if label and i == 0 else None)


def draw_obstacle_footprints(ax, obstacles) -> None:
    """The obstacles' footprints in a ground-track panel (east right, north up, ft), grey:
    a pole's disc, a wall's stadium (its segment widened by half its thickness)."""
    from matplotlib.patches import Circle, Polygon

    first = True
    for o in obstacles:
        style = {"color": "0.6", "alpha": 0.6, "zorder": 1}
        if first:
            style["label"] = "obstacles (footprint)"
            first = False
        if hasattr(o, "radius"):
            ax.add_patch(Circle(o.center[::-1] / FT, o.radius / FT, **style))
            continue
        a, b, half = o.start[::-1] / FT, o.end[::-1] / FT, 0.5 * o.thickness / FT
        d = b - a
        n = np.array([-d[1], d[0]]) / max(np.hypot(*d), 1e-12) * half
        ax.add_patch(Polygon([a + n, b + n, b - n, a - n], closed=True, **style))
        style.pop("label", None)
        for end in (a, b):
            ax.add_patch(Circle(end, half, **style))


def no_data_figure(path: Path | str, title: str, figsize: tuple[float, float]) -> Path:
    """A figure of `figsize` [in] that says "no data" under `title`, written to `path`."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=figsize)
    no_data(ax)
    ax.set_title(title)
    return save_figure(fig, path)


def g3(value: float) -> str:
    """Three significant digits, trailing zeros kept below 100 (1.50, 0.0269, 96.5, 123)."""
    return f"{value:.3g}" if abs(value) >= 100.0 else f"{value:#.3g}"
