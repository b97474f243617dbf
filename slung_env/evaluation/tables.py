"""The report's tables: the episode rows grouped, as mean ± sd over seeds, and formatted.

Rows are the mappings of `store.RunDirectory.rows` (one per finished episode, the metrics of
`slung_env.evaluation.metrics` and the episode's conditions); a value that is missing or not
finite is left out of a mean, and a cell without any value reads "-".
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from slung_env.evaluation.document import Table
from slung_env.evaluation.paper_results import PAPER_RESULTS
from slung_env.evaluation.study import CONDITIONS, DEFAULT_DT
from slung_env.evaluation.study import Block as StudyBlock

CONTROLLER_ORDER = ("vi-ddp", "euler-ddp", "ppo", "reference")  # then the others, sorted


def _values(rows: Sequence[Mapping], key: str) -> np.ndarray:
    """The finite numbers in column `key` of `rows`, (n,)."""
    vals = [r.get(key) for r in rows]
    return np.array([v for v in vals if isinstance(v, int | float) and math.isfinite(v)], float)


def mean_sd(rows: Sequence[Mapping], key: str) -> tuple[float, float, int]:
    """(mean, sample sd, count) of column `key`; NaNs and 0 when it holds no number."""
    v = _values(rows, key)
    if v.size == 0:
        return float("nan"), float("nan"), 0
    return float(np.mean(v)), float(np.std(v, ddof=1)) if v.size > 1 else 0.0, int(v.size)


def fmt(x: float, digits: int = 3) -> str:
    """`x` to `digits` significant digits (thousands separated), "-" if not finite."""
    if not math.isfinite(x):
        return "-"
    if x == 0:
        return "0"
    magnitude = math.floor(math.log10(abs(x)))
    decimals = max(0, digits - 1 - magnitude)
    return f"{x:,.{decimals}f}" if abs(x) >= 1e-3 else f"{x:.1e}"


def fmt_mean_sd(rows: Sequence[Mapping], key: str) -> str:
    """ "mean ± sd" of column `key` ("mean" for one value, "-" for none)."""
    mean, sd, n = mean_sd(rows, key)
    if n == 0:
        return "-"
    if sd <= 1e-9 * abs(mean):
        sd = 0.0  # identical episodes up to round-off
    return fmt(mean) if n == 1 else f"{fmt(mean)} ± {fmt(sd, 2)}"


def condition_label(cond: Mapping[str, Any]) -> str:
    """The episode's conditions in words, leaving out those at their default."""
    parts = [
        f"{cond['observation_mode']} sensing",
        "navigation errors" if cond["navigation_errors"] else "error-free navigation",
    ]
    if cond["wind_speed"] or cond["turbulence"] != "none":
        direction = cond.get("wind_direction", 0.0)  # rows from before the condition: 0
        towards = f" towards {direction:g} deg" if cond["wind_speed"] else ""
        parts.append(f"wind {cond['wind_speed']:g} m/s{towards}, {cond['turbulence']} turbulence")
    if cond["planner_dt"] != DEFAULT_DT:
        parts.append(f"planner dt {cond['planner_dt']:g} s")
    if not cond.get("planner_wind", True):  # rows from before the condition: True
        parts.append("planner in still air")
    if cond["latency"] != "off":
        parts.append(f"latency {cond['latency']}")
    return ", ".join(parts)


def ordered_controllers(names: Iterable[str]) -> list[str]:
    """The distinct names, `CONTROLLER_ORDER` first, then the others sorted."""
    names = set(names)
    known = [c for c in CONTROLLER_ORDER if c in names]
    return known + sorted(names - set(known))


def select_rows(rows: Sequence[Mapping], **where: Any) -> list[Mapping]:
    """The rows whose columns equal every `where` value."""
    return [r for r in rows if all(r.get(k) == v for k, v in where.items())]


# ------------------------------------------------------------------------ tables

SUMMARY_COLUMNS: tuple[tuple[str, str], ...] = (
    ("RMSE xy [ft]", "rmse_xy_ft"),
    ("max error [ft]", "max_error_xy_ft"),
    ("steady state (last 10 s) RMS [ft]", "steady_rms_ft"),
    ("settling [s]", "settling_time_s"),
    ("eq. 67 cost", "cost"),
    ("effort RMS [lbf]", "effort_rms_lbf"),
    ("estimate error RMS [ft]", "estimate_rmse_xy_ft"),
    ("compute / call [ms]", "compute_mean_ms"),
    ("real-time factor", "real_time_factor"),
)


def _failures(rows: Sequence[Mapping]) -> str:
    """ "failed episodes / slack events" over `rows`."""
    failed = [r for r in rows if r.get("failure")]
    slack = int(sum(_values(rows, "slack_events")))
    return f"{len(failed)} / {slack}"


def _collisions(rows: Sequence[Mapping]) -> str:
    """ "episodes with a collision / episodes" over `rows`."""
    return f"{int(sum(_values(rows, 'collisions')))} / {len(rows)}"


def comparison_table(rows: Sequence[Mapping], varying: Sequence[str], block: StudyBlock) -> Table:
    """One row per (maneuver, varying conditions, controller): mean ± sd over seeds, in the
    block's order of maneuvers and condition values; with obstacle maneuvers, the collisions
    and the smallest clearance too."""
    obstacles = _values(rows, "min_clearance_m").size > 0
    headers = ["maneuver", *varying, "controller", "episodes"]
    headers += [h for h, _ in SUMMARY_COLUMNS]
    if obstacles:
        headers += ["collisions", "min clearance [m]"]
    headers += ["failures / slack events"]
    groups: dict[tuple, list[Mapping]] = defaultdict(list)
    for r in rows:
        # rows stored before a condition existed hold its default
        values = (r.get(c, CONDITIONS[c][0]) for c in varying)
        groups[(r["maneuver"], *values, r["controller"])].append(r)
    order = {c: i for i, c in enumerate(ordered_controllers(r["controller"] for r in rows))}

    def sort_key(k):
        # a collapsed axis ("default" planner dt of a controller without one) sorts first
        values = (
            block.conditions[c].index(v) if v in block.conditions[c] else -1
            for c, v in zip(varying, k[1:-1], strict=True)
        )
        return (block.maneuvers.index(k[0]), *values, order[k[-1]])

    table_rows = []
    for key in sorted(groups, key=sort_key):
        g = groups[key]
        cells = [str(key[0]), *(f"{v:g}" if isinstance(v, float) else str(v) for v in key[1:])]
        cells.append(str(len(g)))
        cells += [fmt_mean_sd(g, col) for _, col in SUMMARY_COLUMNS]
        if obstacles:
            cells += [_collisions(g), fmt_mean_sd(g, "min_clearance_m")]
        cells.append(_failures(g))
        table_rows.append(cells)
    return Table(headers, table_rows)


def kick_table(rows: Sequence[Mapping]) -> Table | None:
    """Per controller and kick: peak, the amplitude 25-35 s after, decay, settling."""
    kicked = [r for r in rows if r.get("kicks")]
    if not kicked:
        return None
    n = int(max(_values(kicked, "kicks")))
    headers = [
        "controller",
        "kick",
        "at [s]",
        "peak error [ft]",
        "25-35 s after [ft]",
        "late / peak",
        "swing peak [deg]",
        "settling [s]",
    ]
    out = []
    for c in ordered_controllers(r["controller"] for r in kicked):
        g = select_rows(kicked, controller=c)
        for i in range(1, n + 1):
            if not _values(g, f"kick{i}_time_s").size:
                continue
            cells = [c, str(i), fmt_mean_sd(g, f"kick{i}_time_s")]
            for suffix in ("peak_ft", "late_ft", "decay", "swing_peak_deg", "settling_s"):
                cells.append(fmt_mean_sd(g, f"kick{i}_{suffix}"))
            out.append(cells)
    return Table(headers, out)


def paper_table(rows: Sequence[Mapping]) -> Table:
    """`PAPER_RESULTS` beside this study's values, from its nominal-condition rows."""
    nominal = {"planner_dt": DEFAULT_DT, "latency": "off", "wind_speed": 0.0}
    out = []
    for p in PAPER_RESULTS:
        g = select_rows(select_rows(rows, **nominal), **p.where)
        here = f"{fmt_mean_sd(g, p.metric)} {p.unit}" if g else "not in this study"
        if g:
            modes = sorted({r["observation_mode"] for r in g})
            episodes = "1 episode" if len(g) == 1 else f"{len(g)} episodes"
            here += f" ({episodes}, {'/'.join(modes)} sensing)"
        out.append([p.what, p.paper, here, p.source])
    return Table(["result", "paper", "this benchmark", "source"], out)
