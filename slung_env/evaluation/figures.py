"""The figures of `slung-eval report`: one PNG per call, from plain dicts and arrays.

Every function draws one figure, writes it with `slung_env.plotting.save_figure` (Agg backend)
and returns the file's path; none keeps state, so a caller can stream traces from disk one at
a time. Inputs are in SI units (the trace columns of `slung_env.evaluation.trace`: NED, z down);
the figures give feet and ft/s as the paper does, seconds for time and milliseconds for
compute time. Positions are plotted as the paper's x (north) and y (east); the phase plot is a
map view (east to the right, north up).

Missing, empty or all-NaN inputs give a panel or a figure that says "no data" instead of
raising; NaN rows (an episode that ended early is just shorter) leave gaps in the lines.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter, NullLocator

from slung_env import GUIDANCE_PERIOD
from slung_env.plotting import pyplot, save_figure
from slung_env.units import FT

__all__ = [
    "PAPER_CYCLE_MEAN",
    "PAPER_CYCLE_STD",
    "controller_colour",
    "plot_compute_histograms",
    "plot_cost_bars",
    "plot_dt_study",
    "plot_episode",
    "plot_learning_curve",
    "plot_maneuver_comparison",
]

PAPER_CYCLE_MEAN = 0.0965  # [s] optimization cycle, flight test on a Core i7; Sec. 8, Fig. 23a
PAPER_CYCLE_STD = 0.0167  # [s] its standard deviation; Sec. 8, Fig. 23a
DPI = 120  # [dots per inch] readable on screen and in the report
MS = 1e3  # [ms] per s
MIN_SPAN_FT = 2.0  # [ft] or [ft/s]: narrowest y range of a trace panel, so a flat line looks flat
HISTOGRAM_BINS = 70  # log-spaced bins of the compute-time histogram
LOG_DT_RATIO = 8.0  # the dt axis is logarithmic when max dt / min dt reaches this
MAX_DT_TICKS = 8  # on a log dt axis, tick each studied dt up to this many, else a log locator

# Fixed colours of the controllers that slung-eval registers (tab10); other labels get one
# of the remaining colours from a hash of the label, so a label keeps its colour everywhere.
_CONTROLLER_COLOURS = {
    "vi-ddp": "#1f77b4",  # blue
    "euler-ddp": "#d62728",  # red
    "ppo": "#2ca02c",  # green
    "reference": "#ff7f0e",  # orange: the reference follower (unoptimized, Sec. 7.1)
}
_OTHER_COLOURS = ("#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")
_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
_REFERENCE_STYLE = {"color": "black", "linewidth": 1.2}  # the maneuver's reference trajectory
_KICK_STYLE = {"color": "0.45", "linewidth": 0.8, "linestyle": "-", "alpha": 0.8}
_AXIS_COLOURS = ("C0", "C1")  # x (north), y (east) in the single-episode figure
_NO_DATA = "no data"
_MARGIN = 1.25  # factor of empty log axis beyond the extreme samples
_HEADROOM = 1.35  # factor of y range above the tallest bar, for the legend
_LOG_ERR_FLOOR = 0.9  # a lower error bar on a log axis stops at this fraction below the mean


def controller_colour(label: str) -> str:
    """A fixed colour for a controller label: the same in every figure and every call.

    "vi-ddp", "euler-ddp", "ppo" and "reference" (the reference follower) have their own
    colours; any other label gets one of the remaining colours, chosen from a CRC of the label
    (deterministic, so it does not depend on which other labels are plotted).
    """
    key = str(label).strip().lower()
    if key in _CONTROLLER_COLOURS:
        return _CONTROLLER_COLOURS[key]
    return _OTHER_COLOURS[zlib.crc32(key.encode()) % len(_OTHER_COLOURS)]


# ----------------------------------------------------------------------------- helpers


def _column(trace: Mapping[str, np.ndarray], name: str) -> np.ndarray | None:
    """`trace[name]` as a float array, or None if it is missing or empty."""
    if name not in trace:
        return None
    a = np.asarray(trace[name], dtype=float)
    return a if a.size else None


def _has_data(*arrays: np.ndarray | None) -> bool:
    """True if every array is present and at least one holds a finite value."""
    return all(a is not None for a in arrays) and any(np.isfinite(a).any() for a in arrays)


def _aligned(time: np.ndarray, *columns: np.ndarray) -> tuple[np.ndarray, ...]:
    """The common leading rows of `time` and `columns` (a shorter column cuts all)."""
    n = min(len(time), *(len(c) for c in columns))
    return (time[:n], *(c[:n] for c in columns))


def _xy_ft(a: np.ndarray) -> np.ndarray:
    """The north and east components of (n, 3) positions or velocities [m], in [ft]."""
    return np.atleast_2d(a)[:, :2] / FT


def _no_data(ax, text: str = _NO_DATA, clear_ticks: bool = True, y: float = 0.5) -> None:
    """Say `text` at height `y` (axes fraction) of the panel; no ticks if `clear_ticks`."""
    ax.text(
        0.5, y, text, ha="center", va="center", transform=ax.transAxes, color="0.4", fontsize=12
    )
    if clear_ticks:
        ax.set_xticks([])
        ax.set_yticks([])


def _min_span(ax, span: float = MIN_SPAN_FT, axis: str = "y") -> None:
    """Widen the `axis` limits about their centre to at least `span` (data units)."""
    get, set_ = (ax.get_ylim, ax.set_ylim) if axis == "y" else (ax.get_xlim, ax.set_xlim)
    lo, hi = get()
    if hi - lo < span:
        mid = 0.5 * (lo + hi)
        set_(mid - 0.5 * span, mid + 0.5 * span)


def _min_span_equal(ax, span: float = MIN_SPAN_FT) -> None:
    """Equal aspect (the panel keeps its size) showing at least `span` in x and in y.

    Widens the data limits rather than fixing the view limits, which the aspect would override.
    """
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    cx, cy, h = 0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * span
    ax.update_datalim([(cx - h, cy - h), (cx + h, cy + h)])
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")


def _plain_log_ticks(axis) -> None:
    """Major ticks of a log axis as plain numbers (0.1, 1, 10), minor ticks unlabelled."""
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def _kicks(ax, kick_times: Sequence[float], label: bool) -> None:
    """Thin vertical lines at the load velocity kicks (one legend entry if `label`)."""
    for i, t in enumerate(kick_times):
        ax.axvline(float(t), **_KICK_STYLE, label="kick" if label and i == 0 else None)


def _no_data_figure(path: Path | str, title: str, figsize: tuple[float, float]) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=figsize)
    _no_data(ax)
    ax.set_title(title)
    return save_figure(fig, path, dpi=DPI)


def _g3(value: float) -> str:
    """Three significant digits, trailing zeros kept below 100 (1.50, 0.0269, 96.5, 123)."""
    return f"{value:.3g}" if abs(value) >= 100.0 else f"{value:#.3g}"


def _finite_float(value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return math.nan
    return v if math.isfinite(v) else math.nan


# ----------------------------------------------------------------------------- one episode


def plot_episode(
    trace: Mapping[str, np.ndarray],
    title: str,
    path: Path | str,
    kick_times: Sequence[float] = (),
) -> Path:
    """The paper's layout for one episode (Figs. 9-18), 2 rows x 3 columns, written to `path`.

    (a), (b): load x and y vs time, solid, with the reference dotted; (c): load velocity x and
    y (solid) with the reference velocities dotted; (d): phase plot (map view, y east to the
    right, x north up), reference dotted, equal aspect; (e): tracking error x and y (load -
    reference); (f): load-estimate error x and y (estimate - truth, Fig. 13). Kicks are thin
    vertical lines on the time panels.

    Parameters
    ----------
    trace : mapping of str to ndarray
        Trace columns (`slung_env.evaluation.trace`): `time` (K+1,) [s] and the (K+1, 3) NED
        columns `load_position`, `load_velocity`, `load_reference_position`,
        `load_reference_velocity`, `load_estimate_position` [m, m/s]. Missing columns give
        "no data" panels.
    title : str
        The figure title (controller, maneuver, seed).
    path : path
        Where to write the PNG.
    kick_times : sequence of float
        Times of the load velocity kicks [s].
    """
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.2))
    (ax_x, ax_y, ax_v), (ax_phase, ax_err, ax_est) = axes
    fig.suptitle(title)
    kick_times = [float(t) for t in kick_times]

    time = _column(trace, "time")
    load = _column(trace, "load_position")
    ref = _column(trace, "load_reference_position")
    vel = _column(trace, "load_velocity")
    ref_vel = _column(trace, "load_reference_velocity")
    est = _column(trace, "load_estimate_position")

    for i, (ax, axis) in enumerate(((ax_x, "x (north)"), (ax_y, "y (east)"))):
        letter = "ab"[i]
        ax.set_title(f"({letter}) load position, {axis}")
        ax.set_ylabel(f"{axis} [ft]")
        if _has_data(time, load):
            t, p = _aligned(time, load)
            ax.plot(t, _xy_ft(p)[:, i], "-", color=_AXIS_COLOURS[i], label="load")
            if _has_data(ref):
                t, r = _aligned(time, ref)
                ax.plot(t, _xy_ft(r)[:, i], ":", **_REFERENCE_STYLE, label="reference")
            _kicks(ax, kick_times, label=True)
            _min_span(ax)
            ax.legend(fontsize=8, loc="best")
        else:
            _no_data(ax)

    ax_v.set_title("(c) load velocity")
    ax_v.set_ylabel("velocity [ft/s]")
    if _has_data(time, vel):
        t, v = _aligned(time, vel)
        for i, name in enumerate(("x", "y")):
            ax_v.plot(t, _xy_ft(v)[:, i], "-", color=_AXIS_COLOURS[i], label=f"{name} load")
        if _has_data(ref_vel):
            t, rv = _aligned(time, ref_vel)
            for i, name in enumerate(("x", "y")):
                ax_v.plot(
                    t,
                    _xy_ft(rv)[:, i],
                    ":",
                    color=_AXIS_COLOURS[i],
                    lw=1.4,
                    label=f"{name} reference",
                )
        _kicks(ax_v, kick_times, label=True)
        _min_span(ax_v)
        ax_v.legend(fontsize=8, ncol=2, loc="best")
    else:
        _no_data(ax_v)

    ax_phase.set_title("(d) phase plot (ground track)")
    ax_phase.set_xlabel("y (east) [ft]")
    ax_phase.set_ylabel("x (north) [ft]")
    if _has_data(load):
        p = _xy_ft(load)
        ax_phase.plot(p[:, 1], p[:, 0], "-", color="C0", lw=1.2, label="load")
        if _has_data(ref):
            r = _xy_ft(ref)
            ax_phase.plot(r[:, 1], r[:, 0], ":", **_REFERENCE_STYLE, label="reference")
        finite = np.flatnonzero(np.isfinite(p).all(axis=1))
        if finite.size:
            start = p[finite[0]]
            ax_phase.plot(start[1], start[0], "o", color="C0", ms=5, label="start")
        _min_span_equal(ax_phase)
        ax_phase.legend(fontsize=8, loc="best")
    else:
        _no_data(ax_phase)

    panels = (
        (ax_err, "(e) tracking error (load - reference)", load, ref),
        (ax_est, "(f) load estimate error (estimate - truth)", est, load),
    )
    for ax, panel_title, a, b in panels:
        ax.set_title(panel_title)
        ax.set_ylabel("error [ft]")
        if _has_data(time, a, b):
            t, a_, b_ = _aligned(time, a, b)
            e = _xy_ft(a_ - b_)
            for i, name in enumerate(("x", "y")):
                ax.plot(
                    t,
                    e[:, i],
                    "-" if i == 0 else ":",
                    color=_AXIS_COLOURS[i],
                    lw=1.2 if i == 0 else 1.5,
                    label=name,
                )
            ax.axhline(0.0, color="0.6", lw=0.6)
            _kicks(ax, kick_times, label=False)
            _min_span(ax)
            ax.legend(fontsize=8, loc="best")
        else:
            _no_data(ax)

    for ax in (ax_x, ax_y, ax_v, ax_err, ax_est):
        ax.set_xlabel("time [s]")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    return save_figure(fig, path, dpi=DPI)


# ----------------------------------------------------------------------------- comparisons


def plot_maneuver_comparison(
    traces: Mapping[str, Mapping[str, np.ndarray]],
    maneuver: str,
    path: Path | str,
    kick_times: Sequence[float] = (),
) -> Path:
    """Several controllers on one maneuver (label -> trace), overlaid, 2 x 2 panels.

    (a), (b): load x and y vs time with the reference dashed black; (c): horizontal tracking
    error |load - reference| in the x-y plane vs time (linear axis); (d): phase plot (map
    view). Colours come from `controller_colour`; the first controller in `traces` is drawn
    on top (pass the one to read first). The reference is drawn from the first trace that
    has one (all controllers fly the same maneuver).

    Parameters
    ----------
    traces : mapping of str to trace
        Controller label -> trace columns (`time`, `load_position`,
        `load_reference_position`; SI, NED).
    maneuver : str
        The maneuver's name, for the title.
    path : path
        Where to write the PNG.
    kick_times : sequence of float
        Times of the load velocity kicks [s].
    """
    title = f"Maneuver: {maneuver}, controllers compared"
    if not traces:
        return _no_data_figure(path, title, (8, 4))
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(13, 8.6))
    (ax_x, ax_y), (ax_err, ax_phase) = axes
    fig.suptitle(title)
    kick_times = [float(t) for t in kick_times]

    ax_x.set_title("(a) load position, x (north)")
    ax_x.set_ylabel("x (north) [ft]")
    ax_y.set_title("(b) load position, y (east)")
    ax_y.set_ylabel("y (east) [ft]")
    ax_err.set_title("(c) horizontal tracking error |load - reference|")
    ax_err.set_ylabel("error [ft]")
    ax_phase.set_title("(d) phase plot (ground track)")
    ax_phase.set_xlabel("y (east) [ft]")
    ax_phase.set_ylabel("x (north) [ft]")
    for ax in (ax_x, ax_y, ax_err):
        ax.set_xlabel("time [s]")

    reference_drawn = False
    drawn = {ax_x: False, ax_y: False, ax_err: False, ax_phase: False}
    for rank, (label, trace) in enumerate(traces.items()):
        # the first controller on top; all below the reference (zorder 3)
        zorder = 2.9 - rank / (len(traces) + 1)
        line = {"color": controller_colour(label), "lw": 1.2, "label": label, "zorder": zorder}
        time = _column(trace, "time")
        load = _column(trace, "load_position")
        ref = _column(trace, "load_reference_position")
        if not reference_drawn and _has_data(time, ref):
            t, r = _aligned(time, ref)
            rxy = _xy_ft(r)
            style = {**_REFERENCE_STYLE, "ls": "--", "label": "reference trajectory", "zorder": 3}
            ax_x.plot(t, rxy[:, 0], **style)
            ax_y.plot(t, rxy[:, 1], **style)
            ax_phase.plot(rxy[:, 1], rxy[:, 0], **style)
            reference_drawn = True
        if _has_data(load):
            p = _xy_ft(load)
            ax_phase.plot(p[:, 1], p[:, 0], "-", **line)
            drawn[ax_phase] = True
        if not _has_data(time, load):
            continue
        t, p = _aligned(time, load)
        pxy = _xy_ft(p)
        ax_x.plot(t, pxy[:, 0], "-", **line)
        ax_y.plot(t, pxy[:, 1], "-", **line)
        drawn[ax_x] = drawn[ax_y] = True
        if _has_data(ref):
            t, p, r = _aligned(time, load, ref)
            err = np.hypot(*(_xy_ft(p - r).T))
            ax_err.plot(t, err, "-", **line)
            drawn[ax_err] = True

    for ax, has in drawn.items():
        if not has:
            _no_data(ax, "no controller data", clear_ticks=not reference_drawn or ax is ax_err)
        elif ax is not ax_phase:
            _kicks(ax, kick_times, label=True)
            _min_span(ax)
        ax.grid(alpha=0.3)
    if drawn[ax_err]:
        ax_err.set_ylim(bottom=0.0)
    if drawn[ax_phase] or reference_drawn:
        _min_span_equal(ax_phase)
    # One legend for the four panels (the colours are the same), right of panel (b).
    entries: dict[str, object] = {}
    for ax in drawn:
        for handle, text in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(text, handle)
    if entries:
        ax_y.legend(
            entries.values(),
            entries.keys(),
            fontsize=9,
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            borderaxespad=0.0,
        )
    return save_figure(fig, path, dpi=DPI)


def plot_compute_histograms(
    samples: Mapping[str, np.ndarray],
    path: Path | str,
    paper_mean_s: float = PAPER_CYCLE_MEAN,
    paper_std_s: float = PAPER_CYCLE_STD,
) -> Path:
    """Fig. 23(a) for every controller: histograms of the `act` wall times, in ms.

    Log-spaced bins on a log time axis (the controllers span 0.01 ms to 100 ms); each
    histogram is normalized to the fraction of its cycles, so runs of different length
    compare. The legend gives each controller's mean and sd; the paper's optimization cycle
    (mean +- sd) is a shaded band with a line at the mean, and the guidance period a vertical
    line. Non-positive and non-finite times are left out.

    Parameters
    ----------
    samples : mapping of str to ndarray
        Controller label -> wall times of its `act` calls [s] (any shape).
    path : path
        Where to write the PNG.
    paper_mean_s, paper_std_s : float
        The paper's optimization cycle time and its sd [s] (Sec. 8).
    """
    title = "(a) guidance compute time per cycle (Fig. 23a)"
    data = {}
    for label, values in samples.items():
        v = np.asarray(values, dtype=float).ravel() * MS
        v = v[np.isfinite(v) & (v > 0.0)]
        if v.size:
            data[label] = v
    if not data:
        return _no_data_figure(path, title, (9, 5))

    paper_mean, paper_std = paper_mean_s * MS, paper_std_s * MS
    period = GUIDANCE_PERIOD * MS
    lo = min(float(v.min()) for v in data.values())
    hi = max(max(float(v.max()) for v in data.values()), period, paper_mean + paper_std)
    bins = np.geomspace(lo / _MARGIN, hi * _MARGIN, HISTOGRAM_BINS + 1)

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 5))
    band_lo = max(paper_mean - paper_std, bins[0])
    ax.axvspan(
        band_lo,
        paper_mean + paper_std,
        color="0.5",
        alpha=0.2,
        lw=0,
        label=f"paper VI-DDP (Core i7): {paper_mean:.1f} ± {paper_std:.1f} ms",
    )
    ax.axvline(paper_mean, color="0.35", lw=1.2)
    for label, v in data.items():
        legend = f"{label}: mean {_g3(v.mean())} ms, sd {_g3(v.std())} ms (n={v.size})"
        for style in ({"histtype": "stepfilled", "alpha": 0.3}, {"histtype": "step", "lw": 1.5,
                                                                  "label": legend}):  # fmt: skip
            weights = np.full(v.size, 1.0 / v.size)
            ax.hist(v, bins=bins, weights=weights, color=controller_colour(label), **style)
    ax.axvline(period, color="black", ls="--", lw=1.2, label=f"guidance period {period:g} ms")
    ax.set_xscale("log")
    _plain_log_ticks(ax.xaxis)
    ax.set_xlim(bins[0], bins[-1])
    ax.set_xlabel("wall time of one act() call [ms]")
    ax.set_ylabel("fraction of cycles")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_ylim(top=ax.get_ylim()[1] * _HEADROOM)  # room for the legend above the bars
    return save_figure(fig, path, dpi=DPI)


def plot_dt_study(points: Sequence[Mapping], path: Path | str) -> Path:
    """The VI-vs-Euler planner time-step study: (a) tracking RMSE, (b) compute time, vs dt.

    One line with markers and error bars (sd) per controller; the compute axis is
    logarithmic and shows the guidance period (the real-time bound). The dt axis is
    logarithmic when the values span a factor of `LOG_DT_RATIO` or more.

    Parameters
    ----------
    points : sequence of mapping
        Each with `controller` (label), `planner_dt` [s], `rmse_ft` [ft], `rmse_ft_sd` [ft]
        (0 or NaN when unknown), `compute_mean_ms`, `compute_std_ms` [ms].
    path : path
        Where to write the PNG.
    """
    title = "Planner time step: variational vs Euler discretization"
    groups: dict[str, list[tuple[float, ...]]] = {}
    for p in points:
        dt = _finite_float(p.get("planner_dt"))
        if math.isnan(dt):
            continue
        row = tuple(
            _finite_float(p.get(k))
            for k in ("rmse_ft", "rmse_ft_sd", "compute_mean_ms", "compute_std_ms")
        )
        groups.setdefault(str(p.get("controller")), []).append((dt, *row))
    if not groups:
        return _no_data_figure(path, title, (12, 4.6))

    plt = pyplot()
    fig, (ax_rmse, ax_cpu) = plt.subplots(1, 2, figsize=(12, 4.6))
    fig.suptitle(title)
    has_rmse = has_cpu = False
    for i, (label, rows) in enumerate(groups.items()):
        a = np.array(sorted(rows), dtype=float)
        dt, rmse, rmse_sd, cpu, cpu_sd = a.T
        style = {
            "color": controller_colour(label),
            "marker": _MARKERS[i % len(_MARKERS)],
            "capsize": 3,
            "lw": 1.4,
            "ms": 6,
            "label": label,
        }
        ok = np.isfinite(rmse)
        if ok.any():
            ax_rmse.errorbar(dt[ok], rmse[ok], yerr=np.nan_to_num(rmse_sd[ok]), **style)
            has_rmse = True
        ok = np.isfinite(cpu) & (cpu > 0.0)
        if ok.any():
            sd = np.nan_to_num(cpu_sd[ok])
            lower = np.minimum(sd, _LOG_ERR_FLOOR * cpu[ok])  # a log axis cannot show <= 0
            ax_cpu.errorbar(dt[ok], cpu[ok], yerr=[lower, sd], **style)
            has_cpu = True

    period = GUIDANCE_PERIOD * MS
    ax_rmse.set_title("(a) load tracking RMSE")
    ax_rmse.set_ylabel("RMSE [ft]")
    ax_cpu.set_title("(b) compute time per guidance cycle (mean ± sd)")
    ax_cpu.set_ylabel("compute time [ms]")
    if has_cpu:
        ax_cpu.axhline(
            period, color="black", ls="--", lw=1.0, label=f"guidance period {period:g} ms"
        )
        ax_cpu.set_yscale("log")
        _plain_log_ticks(ax_cpu.yaxis)
    dts = np.array([r[0] for rows in groups.values() for r in rows])
    for ax, has in ((ax_rmse, has_rmse), (ax_cpu, has_cpu)):
        ax.set_xlabel("planner knot spacing dt [s]")
        if has:
            if dts.min() > 0.0 and dts.max() / dts.min() >= LOG_DT_RATIO:
                ax.set_xscale("log")
                _plain_log_ticks(ax.xaxis)
                if len(np.unique(dts)) <= MAX_DT_TICKS:  # tick the studied dts themselves
                    ax.xaxis.set_major_locator(FixedLocator(np.unique(dts)))
                    ax.xaxis.set_minor_locator(NullLocator())
            ax.legend(fontsize=8, loc="best")
        else:
            _no_data(ax)
        ax.grid(alpha=0.3, which="both")
    if has_rmse:
        ax_rmse.set_ylim(bottom=0.0)
    return save_figure(fig, path, dpi=DPI)


def plot_learning_curve(
    evaluations: Sequence[Mapping],
    path: Path | str,
    baselines: Mapping[str, float] | None = None,
    label: str = "learner",
) -> Path:
    """Held-out eq. 67 cost vs environment steps (log scale), with baseline costs as lines.

    Parameters
    ----------
    evaluations : sequence of mapping
        Each with `timesteps` and `cost`, a mapping maneuver -> mean cost (one line per
        maneuver), or the older `mean_return` (its negative is the cost; one line).
    path : path
        Where to write the PNG.
    baselines : mapping of str to float, optional
        Label -> the cost of a fixed controller (e.g. "reference"), horizontal lines.
    label : str
        The learner's name in the title and the legend.
    """
    title = f"{label}: learning curve on held-out seeds"
    curves: dict[str, list[tuple[float, float]]] = {}
    for e in evaluations:
        step = _finite_float(e.get("timesteps"))
        costs = e.get("cost")
        if not isinstance(costs, Mapping):
            costs = {label: -_finite_float(e.get("mean_return"))}
        for name, value in costs.items():
            cost = _finite_float(value)
            if not (math.isnan(step) or math.isnan(cost)) and cost > 0:
                curves.setdefault(str(name), []).append((step, cost))
    lines = {k: _finite_float(v) for k, v in (baselines or {}).items()}
    lines = {k: v for k, v in lines.items() if not math.isnan(v) and v > 0}
    if not curves and not lines:
        return _no_data_figure(path, title, (8, 4.8))

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.8))
    for name, points in curves.items():
        steps, cost = np.array(sorted(points)).T
        ax.plot(steps, cost, "o-", ms=4, label=f"{label}, {name}" if name != label else label)
    if curves:
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
    else:
        _no_data(ax, "no evaluations", clear_ticks=False, y=0.85)  # baselines keep the y ticks
        ax.set_xticks([])
    for name, value in lines.items():
        ax.axhline(
            value, color=controller_colour(name), ls="--", lw=1.3, label=f"{name}: {value:.4g}"
        )
    ax.set_yscale("log")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("eq. 67 cost")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="best")
    return save_figure(fig, path, dpi=DPI)


def plot_cost_bars(
    summary: Mapping[str, Mapping[str, tuple[float, float]]],
    path: Path | str,
    ylabel: str,
) -> Path:
    """Grouped bars: one group per maneuver, one bar per controller, mean with sd error bars.

    The y axis is logarithmic (costs span 1e2 to 1e5); NaN and non-positive means are left
    out (a gap in the group). Controllers keep the order in which they first appear.

    Parameters
    ----------
    summary : mapping
        Maneuver -> controller label -> (mean, sd).
    path : path
        Where to write the PNG.
    ylabel : str
        The quantity and its unit, e.g. "episode cost (eq. 67)".
    """
    title = f"{ylabel} by maneuver and controller (mean ± sd)"
    maneuvers = list(summary)
    controllers: list[str] = []
    for per in summary.values():
        controllers += [c for c in per if c not in controllers]
    values = {
        (m, c): (_finite_float(v[0]), _finite_float(v[1]))
        for m, per in summary.items()
        for c, v in per.items()
    }
    if not any(mean > 0.0 for mean, _ in values.values()):
        return _no_data_figure(path, title, (9, 5))

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(max(7.0, 1.0 + 0.55 * len(maneuvers) * len(controllers)), 5))
    width = 0.8 / len(controllers)
    missing = []  # x positions of the (maneuver, controller) pairs without a value
    for j, c in enumerate(controllers):
        xs, means, sds = [], [], []
        for i, m in enumerate(maneuvers):
            mean, sd = values.get((m, c), (math.nan, math.nan))
            x = i + (j - (len(controllers) - 1) / 2) * width
            if mean > 0.0:  # False for NaN
                xs.append(x)
                means.append(mean)
                sds.append(0.0 if math.isnan(sd) else sd)
            else:
                missing.append(x)
        if not xs:
            continue
        means_a, sds_a = np.array(means), np.array(sds)
        lower = np.minimum(sds_a, _LOG_ERR_FLOOR * means_a)  # a log axis cannot show <= 0
        ax.bar(
            xs,
            means_a,
            width=width * 0.92,
            color=controller_colour(c),
            label=c,
            yerr=[lower, sds_a],
            capsize=3,
            error_kw={"lw": 1.0},
        )
    ax.set_yscale("log")
    for x in missing:
        ax.text(
            x,
            0.02,
            "n/a",
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="bottom",
            fontsize=8,
            color="0.4",
        )
    ax.set_xticks(range(len(maneuvers)), maneuvers)
    ax.set_xlim(-0.6, len(maneuvers) - 0.4)
    ax.set_xlabel("maneuver")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3, axis="y", which="both")
    ax.legend(fontsize=8, loc="best")
    return save_figure(fig, path, dpi=DPI)
