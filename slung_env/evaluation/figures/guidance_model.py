"""`slung-dt-study`'s figure: VI-DDP against Euler-DDP on the guidance model as dt grows, from
the rows `planners.dt_study` computes (as dicts)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from slung_env.evaluation.figures.style import pyplot, save_figure

PANELS = (
    ("prediction_error", "open-loop prediction error over 12 s [m]", True),
    ("closed_loop_cost", "closed-loop eq. 67 cost (hover, 10 ft/s kick)", False),
    ("cycle_ms_median", "guidance cycle, median [ms]", False),
)
STYLES = {"vi": ("C0", "o-", "VI-DDP"), "euler": ("C3", "s--", "Euler-DDP")}


def plot_model_dt_study(rows: Sequence[Mapping], path: Path | str) -> Path:
    """Three panels against the knot spacing dt [s]: the 12 s prediction error [m] (log), the
    closed-loop cost and the median cycle [ms]; rows carry "discretization" ("vi", "euler"),
    "dt" and the panels' keys."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for ax, (key, title, log) in zip(axes, PANELS, strict=True):
        for name, (color, style, label) in STYLES.items():
            pts = [(r["dt"], r[key]) for r in rows if r["discretization"] == name]
            if pts:
                x, y = zip(*pts, strict=True)
                ax.plot(x, y, style, color=color, label=label)
        ax.set_xlabel("knot spacing dt [s]")
        ax.set_title(title, fontsize=10)
        if log:
            ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend()
    fig.suptitle("VI-DDP vs Euler-DDP on the guidance model (plant: VI at 1 ms, true state)")
    save_figure(fig, path, dpi=110)
    return Path(path)
