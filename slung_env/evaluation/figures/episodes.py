"""Figures of episodes from their traces: one episode in the paper's layout, or several
controllers on one maneuver overlaid.

Inputs are trace columns in SI (`slung_env.evaluation.trace`: NED, z down); the figures give
feet and ft/s as the paper does. Positions are plotted as the paper's x (north) and y (east);
the phase plot is a map view (east to the right, north up). Missing, empty or all-NaN columns
give a "no data" panel; NaN rows leave gaps in the lines.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from slung_env.evaluation.figures.panels import (
    REFERENCE_STYLE,
    aligned,
    column,
    draw_kicks,
    draw_obstacle_footprints,
    has_data,
    min_span,
    min_span_equal,
    no_data,
    no_data_figure,
    xy_ft,
)
from slung_env.evaluation.figures.style import controller_colour, pyplot, save_figure

_AXIS_COLOURS = ("C0", "C1")  # x (north), y (east) in the single-episode figure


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

    time = column(trace, "time")
    load = column(trace, "load_position")
    ref = column(trace, "load_reference_position")
    vel = column(trace, "load_velocity")
    ref_vel = column(trace, "load_reference_velocity")
    est = column(trace, "load_estimate_position")

    for i, (ax, axis) in enumerate(((ax_x, "x (north)"), (ax_y, "y (east)"))):
        letter = "ab"[i]
        ax.set_title(f"({letter}) load position, {axis}")
        ax.set_ylabel(f"{axis} [ft]")
        if has_data(time, load):
            t, p = aligned(time, load)
            ax.plot(t, xy_ft(p)[:, i], "-", color=_AXIS_COLOURS[i], label="load")
            if has_data(ref):
                t, r = aligned(time, ref)
                ax.plot(t, xy_ft(r)[:, i], ":", **REFERENCE_STYLE, label="reference")
            draw_kicks(ax, kick_times, label=True)
            min_span(ax)
            ax.legend(fontsize=8, loc="best")
        else:
            no_data(ax)

    ax_v.set_title("(c) load velocity")
    ax_v.set_ylabel("velocity [ft/s]")
    if has_data(time, vel):
        t, v = aligned(time, vel)
        for i, name in enumerate(("x", "y")):
            ax_v.plot(t, xy_ft(v)[:, i], "-", color=_AXIS_COLOURS[i], label=f"{name} load")
        if has_data(ref_vel):
            t, rv = aligned(time, ref_vel)
            for i, name in enumerate(("x", "y")):
                ax_v.plot(
                    t,
                    xy_ft(rv)[:, i],
                    ":",
                    color=_AXIS_COLOURS[i],
                    lw=1.4,
                    label=f"{name} reference",
                )
        draw_kicks(ax_v, kick_times, label=True)
        min_span(ax_v)
        ax_v.legend(fontsize=8, ncol=2, loc="best")
    else:
        no_data(ax_v)

    ax_phase.set_title("(d) phase plot (ground track)")
    ax_phase.set_xlabel("y (east) [ft]")
    ax_phase.set_ylabel("x (north) [ft]")
    if has_data(load):
        p = xy_ft(load)
        ax_phase.plot(p[:, 1], p[:, 0], "-", color="C0", lw=1.2, label="load")
        if has_data(ref):
            r = xy_ft(ref)
            ax_phase.plot(r[:, 1], r[:, 0], ":", **REFERENCE_STYLE, label="reference")
        finite = np.flatnonzero(np.isfinite(p).all(axis=1))
        if finite.size:
            start = p[finite[0]]
            ax_phase.plot(start[1], start[0], "o", color="C0", ms=5, label="start")
        min_span_equal(ax_phase)
        ax_phase.legend(fontsize=8, loc="best")
    else:
        no_data(ax_phase)

    panels = (
        (ax_err, "(e) tracking error (load - reference)", load, ref),
        (ax_est, "(f) load estimate error (estimate - truth)", est, load),
    )
    for ax, panel_title, a, b in panels:
        ax.set_title(panel_title)
        ax.set_ylabel("error [ft]")
        if has_data(time, a, b):
            t, a_, b_ = aligned(time, a, b)
            e = xy_ft(a_ - b_)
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
            draw_kicks(ax, kick_times, label=False)
            min_span(ax)
            ax.legend(fontsize=8, loc="best")
        else:
            no_data(ax)

    for ax in (ax_x, ax_y, ax_v, ax_err, ax_est):
        ax.set_xlabel("time [s]")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    return save_figure(fig, path)


# ----------------------------------------------------------------------------- comparisons


def plot_maneuver_comparison(
    traces: Mapping[str, Mapping[str, np.ndarray]],
    maneuver: str,
    path: Path | str,
    kick_times: Sequence[float] = (),
    obstacles=(),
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
    obstacles : iterable of obstacles
        The maneuver's (slung_env.maneuvers.obstacles), drawn in (d).
    """
    title = f"Maneuver: {maneuver}, controllers compared"
    if not traces:
        return no_data_figure(path, title, (8, 4))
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
    draw_obstacle_footprints(ax_phase, obstacles)
    for rank, (label, trace) in enumerate(traces.items()):
        # the first controller on top; all below the reference (zorder 3)
        zorder = 2.9 - rank / (len(traces) + 1)
        line = {"color": controller_colour(label), "lw": 1.2, "label": label, "zorder": zorder}
        time = column(trace, "time")
        load = column(trace, "load_position")
        ref = column(trace, "load_reference_position")
        if not reference_drawn and has_data(time, ref):
            t, r = aligned(time, ref)
            rxy = xy_ft(r)
            style = {**REFERENCE_STYLE, "ls": "--", "label": "reference trajectory", "zorder": 3}
            ax_x.plot(t, rxy[:, 0], **style)
            ax_y.plot(t, rxy[:, 1], **style)
            ax_phase.plot(rxy[:, 1], rxy[:, 0], **style)
            reference_drawn = True
        if has_data(load):
            p = xy_ft(load)
            ax_phase.plot(p[:, 1], p[:, 0], "-", **line)
            drawn[ax_phase] = True
        if not has_data(time, load):
            continue
        t, p = aligned(time, load)
        pxy = xy_ft(p)
        ax_x.plot(t, pxy[:, 0], "-", **line)
        ax_y.plot(t, pxy[:, 1], "-", **line)
        drawn[ax_x] = drawn[ax_y] = True
        if has_data(ref):
            t, p, r = aligned(time, load, ref)
            err = np.hypot(*(xy_ft(p - r).T))
            ax_err.plot(t, err, "-", **line)
            drawn[ax_err] = True

    for ax, has in drawn.items():
        if not has:
            no_data(ax, "no controller data", clear_ticks=not reference_drawn or ax is ax_err)
        elif ax is not ax_phase:
            draw_kicks(ax, kick_times, label=True)
            min_span(ax)
        ax.grid(alpha=0.3)
    if drawn[ax_err]:
        ax_err.set_ylim(bottom=0.0)
    if drawn[ax_phase] or reference_drawn:
        min_span_equal(ax_phase)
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
    return save_figure(fig, path)
