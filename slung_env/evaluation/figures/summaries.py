"""Figures of summary numbers: compute-time histograms (Fig. 23a), the planner-dt study,
learning curves and cost bars.

Inputs are plain dicts and arrays; times come in seconds and are shown in milliseconds.
Missing, empty or non-finite inputs are left out, and a figure with nothing left says "no data".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.ticker import FixedLocator, NullLocator

from slung_env import GUIDANCE_PERIOD
from slung_env.evaluation._validation import finite_or_nan
from slung_env.evaluation.figures.panels import g3, no_data, no_data_figure, plain_log_ticks
from slung_env.evaluation.figures.style import controller_colour, pyplot, save_figure
from slung_env.evaluation.paper_results import PAPER_CYCLE_MEAN, PAPER_CYCLE_STD

MS = 1e3  # [ms] per s
HISTOGRAM_BINS = 70  # log-spaced bins of the compute-time histogram
LOG_DT_RATIO = 8.0  # the dt axis is logarithmic when max dt / min dt reaches this
MAX_DT_TICKS = 8  # on a log dt axis, tick each studied dt up to this many, else a log locator
_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
_LINESTYLES = ("-", "--", ":", "-.")  # one per maneuver
_MARGIN = 1.25  # factor of empty log axis beyond the extreme samples
_HEADROOM = 1.35  # factor of y range above the tallest bar, for the legend
_LOG_ERR_FLOOR = 0.9  # a lower error bar on a log axis stops at this fraction below the mean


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
        return no_data_figure(path, title, (9, 5))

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
        legend = f"{label}: mean {g3(v.mean())} ms, sd {g3(v.std())} ms (n={v.size})"
        for style in ({"histtype": "stepfilled", "alpha": 0.3}, {"histtype": "step", "lw": 1.5,
                                                                  "label": legend}):  # fmt: skip
            weights = np.full(v.size, 1.0 / v.size)
            ax.hist(v, bins=bins, weights=weights, color=controller_colour(label), **style)
    ax.axvline(period, color="black", ls="--", lw=1.2, label=f"guidance period {period:g} ms")
    ax.set_xscale("log")
    plain_log_ticks(ax.xaxis)
    ax.set_xlim(bins[0], bins[-1])
    ax.set_xlabel("wall time of one act() call [ms]")
    ax.set_ylabel("fraction of cycles")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_ylim(top=ax.get_ylim()[1] * _HEADROOM)  # room for the legend above the bars
    return save_figure(fig, path)


def plot_dt_study(points: Sequence[Mapping], path: Path | str) -> Path:
    """The VI-vs-Euler planner time-step study: (a) tracking RMSE, (b) compute time, vs dt.

    One line with markers and error bars (sd) per controller, and per maneuver when the points
    have more than one (solid, dashed, dotted in the order met); the compute axis is
    logarithmic and shows the guidance period (the real-time bound). The dt axis is
    logarithmic when the values span a factor of `LOG_DT_RATIO` or more.

    Parameters
    ----------
    points : sequence of mapping
        Each with `controller` (label), `planner_dt` [s], `rmse_ft` [ft], `rmse_ft_sd` [ft]
        (0 or NaN when unknown), `compute_mean_ms`, `compute_std_ms` [ms], and optionally
        `maneuver`.
    path : path
        Where to write the PNG.
    """
    title = "Planner time step: variational vs Euler discretization"
    groups: dict[tuple[str, str], list[tuple[float, ...]]] = {}
    maneuvers = list(dict.fromkeys(str(p.get("maneuver", "")) for p in points))
    for p in points:
        dt = finite_or_nan(p.get("planner_dt"))
        if math.isnan(dt):
            continue
        row = tuple(
            finite_or_nan(p.get(k))
            for k in ("rmse_ft", "rmse_ft_sd", "compute_mean_ms", "compute_std_ms")
        )
        key = (str(p.get("controller")), str(p.get("maneuver", "")))
        groups.setdefault(key, []).append((dt, *row))
    if not groups:
        return no_data_figure(path, title, (12, 4.6))

    plt = pyplot()
    fig, (ax_rmse, ax_cpu) = plt.subplots(1, 2, figsize=(12, 4.6))
    fig.suptitle(title)
    has_rmse = has_cpu = False
    for i, ((controller, maneuver), rows) in enumerate(groups.items()):
        a = np.array(sorted(rows), dtype=float)
        dt, rmse, rmse_sd, cpu, cpu_sd = a.T
        label = controller if len(maneuvers) < 2 else f"{controller}, {maneuver}"
        style = {
            "color": controller_colour(controller),
            "ls": _LINESTYLES[maneuvers.index(maneuver) % len(_LINESTYLES)],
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
        plain_log_ticks(ax_cpu.yaxis)
    dts = np.array([r[0] for rows in groups.values() for r in rows])
    for ax, has in ((ax_rmse, has_rmse), (ax_cpu, has_cpu)):
        ax.set_xlabel("planner knot spacing dt [s]")
        if has:
            if dts.min() > 0.0 and dts.max() / dts.min() >= LOG_DT_RATIO:
                ax.set_xscale("log")
                plain_log_ticks(ax.xaxis)
                if len(np.unique(dts)) <= MAX_DT_TICKS:  # tick the studied dts themselves
                    ax.xaxis.set_major_locator(FixedLocator(np.unique(dts)))
                    ax.xaxis.set_minor_locator(NullLocator())
            ax.legend(fontsize=8, loc="best")
        else:
            no_data(ax)
        ax.grid(alpha=0.3, which="both")
    if has_rmse:
        ax_rmse.set_ylim(bottom=0.0)
    return save_figure(fig, path)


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
        step = finite_or_nan(e.get("timesteps"))
        costs = e.get("cost")
        if not isinstance(costs, Mapping):
            costs = {label: -finite_or_nan(e.get("mean_return"))}
        for name, value in costs.items():
            cost = finite_or_nan(value)
            if not (math.isnan(step) or math.isnan(cost)) and cost > 0:
                curves.setdefault(str(name), []).append((step, cost))
    lines = {k: finite_or_nan(v) for k, v in (baselines or {}).items()}
    lines = {k: v for k, v in lines.items() if not math.isnan(v) and v > 0}
    if not curves and not lines:
        return no_data_figure(path, title, (8, 4.8))

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.8))
    for name, points in curves.items():
        steps, cost = np.array(sorted(points)).T
        ax.plot(steps, cost, "o-", ms=4, label=f"{label}, {name}" if name != label else label)
    if curves:
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
    else:
        no_data(ax, "no evaluations", clear_ticks=False, y=0.85)  # baselines keep the y ticks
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
    return save_figure(fig, path)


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
        (m, c): (finite_or_nan(v[0]), finite_or_nan(v[1]))
        for m, per in summary.items()
        for c, v in per.items()
    }
    if not any(mean > 0.0 for mean, _ in values.values()):
        return no_data_figure(path, title, (9, 5))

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
    return save_figure(fig, path)
