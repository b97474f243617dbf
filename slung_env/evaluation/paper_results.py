"""The paper's reported results: the numbers `slung-eval report` sets beside the benchmark's.

Each entry names the result, the paper's value as the paper states it, where it stands in the
paper, and the episode rows and metric (`slung_env.evaluation.metrics`) to compare it with.
The report's tables and figures take the paper's numbers from here only.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

PAPER_CYCLE_MEAN = 0.0965  # [s] optimization cycle, flight test on a Core i7; Sec. 8, Fig. 23a
PAPER_CYCLE_STD = 0.0167  # [s] its standard deviation; Sec. 8, Fig. 23a
PAPER_CYCLE_MS = (1e3 * PAPER_CYCLE_MEAN, 1e3 * PAPER_CYCLE_STD)  # [ms] the same, mean and sd


@dataclass(frozen=True)
class PaperResult:
    """One result of the paper and the benchmark's rows and metric to set beside it."""

    what: str
    paper: str  # the paper's value, as the paper states it
    source: str  # section and figure
    where: Mapping[str, Any]  # row filter: column -> value
    metric: str  # the metric's column in the episode rows
    unit: str


PAPER_RESULTS = (
    PaperResult(
        "unoptimized hover: swing 25-35 s after the 10 ft/s kick",
        "~12 ft",
        "Sec. 7.1, Fig. 9",
        {"controller": "reference", "maneuver": "hover", "navigation_errors": True},
        "kick2_late_ft",
        "ft",
    ),
    PaperResult(
        "VI-DDP hover: steady-state error (max, last 10 s)",
        "< 2.5 ft",
        "Sec. 7.2, Fig. 12",
        {"controller": "vi-ddp", "maneuver": "hover", "navigation_errors": True},
        "steady_max_ft",
        "ft",
    ),
    PaperResult(
        "VI-DDP hover, error-free navigation: steady-state error (max, last 10 s)",
        "negligible",
        "Sec. 7.3, Fig. 18",
        {"controller": "vi-ddp", "maneuver": "hover", "navigation_errors": False},
        "steady_max_ft",
        "ft",
    ),
    PaperResult(
        "VI-DDP hover: load-estimate error (RMS)",
        "biased by navigation errors",
        "Sec. 7.2, Fig. 13",
        {"controller": "vi-ddp", "maneuver": "hover", "navigation_errors": True},
        "estimate_rmse_xy_ft",
        "ft",
    ),
    PaperResult(
        "VI-DDP way-point: tracking error (RMS)",
        "~6 ft in flight",
        "Sec. 8, Figs. 19-20",
        {"controller": "vi-ddp", "maneuver": "waypoint", "navigation_errors": True},
        "rmse_xy_ft",
        "ft",
    ),
    PaperResult(
        "VI-DDP circle: tracking error (RMS)",
        "~6 ft in flight",
        "Sec. 8, Figs. 21-22",
        {"controller": "vi-ddp", "maneuver": "circle", "navigation_errors": True},
        "rmse_xy_ft",
        "ft",
    ),
    PaperResult(
        "VI-DDP optimization cycle (mean ± sd)",
        f"{PAPER_CYCLE_MS[0]:.1f} ± {PAPER_CYCLE_MS[1]:.1f} ms (Core i7, 2013)",
        "Sec. 8, Fig. 23",
        {"controller": "vi-ddp"},
        "compute_mean_ms",
        "ms",
    ),
)
