"""The wind sweep: each controller's load tracking error against the wind speed, a panel per
maneuver, from plain dicts (`slung_env.evaluation.report_figures.wind_sweep` makes them)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from slung_env.evaluation._validation import finite_or_nan
from slung_env.evaluation.figures.panels import no_data_figure, plain_log_ticks
from slung_env.evaluation.figures.style import controller_colour, pyplot, save_figure

MARKERS = ("o", "s", "^", "D", "v", "P", "X")


def plot_wind_sweep(points: Sequence[Mapping], path: Path | str) -> Path:
    """RMSE [ft] against wind speed [m/s], one line per controller, one panel per maneuver.

    points : each with `controller` (the label), `maneuver`, `wind_speed` [m/s], `rmse_ft` and
    `rmse_ft_sd` [ft] (the mean and sd over seeds and wind directions), optionally
    `colour_of` (the controller whose colour the line takes) and `still_air` (a planner flown
    without its wind model: dashed). The error axis is logarithmic: the controllers differ by
    orders of magnitude.
    """
    title = "Tracking error against the wind speed (mean ± sd over seeds and directions)"
    points = [p for p in points if np.isfinite(finite_or_nan(p.get("rmse_ft")))]
    maneuvers = list(dict.fromkeys(p["maneuver"] for p in points))
    if not maneuvers:
        return no_data_figure(path, title, (12, 4.6))
    plt = pyplot()
    fig, axes = plt.subplots(1, len(maneuvers), figsize=(max(5.5 * len(maneuvers), 8.0), 4.4),
                             squeeze=False, sharey=True)  # fmt: skip
    fig.suptitle(title)
    for ax, maneuver in zip(axes[0], maneuvers, strict=True):
        mine = [p for p in points if p["maneuver"] == maneuver]
        for i, controller in enumerate(dict.fromkeys(p["controller"] for p in mine)):
            line = sorted((p["wind_speed"], p["rmse_ft"], finite_or_nan(p.get("rmse_ft_sd")))
                          for p in mine if p["controller"] == controller)  # fmt: skip
            speed, rmse, sd = np.array(line, dtype=float).T
            first = next(p for p in mine if p["controller"] == controller)
            lower = np.minimum(np.nan_to_num(sd), 0.9 * rmse)  # a log axis cannot show <= 0
            ax.errorbar(speed, rmse, yerr=[lower, np.nan_to_num(sd)], capsize=3, lw=1.4, ms=6,
                        marker=MARKERS[i % len(MARKERS)], label=controller,
                        color=controller_colour(first.get("colour_of", controller)),
                        ls="--" if first.get("still_air") else "-",
                        mfc="none" if first.get("still_air") else None)  # fmt: skip
        ax.set_title(maneuver)
        ax.set_xlabel("wind speed [m/s]")
        ax.set_yscale("log")
        plain_log_ticks(ax.yaxis)
        ax.grid(alpha=0.3, which="both")
    axes[0][0].set_ylabel("load tracking RMSE xy [ft]")
    for ax in axes[0]:  # each panel names its own lines (a maneuver may lack a controller)
        ax.legend(fontsize=8, loc="best")
    return save_figure(fig, path)
