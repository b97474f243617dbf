"""The report's figure sections: which episodes are drawn, into which files, with which captions.

Each function draws its figures with `slung_env.evaluation.figures` into the report's figures
folder and returns the document parts (`document.Part`) that show them. Traces are read one at
a time from the run directory, so memory does not grow with the number of episodes.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from slung_env.evaluation import figures
from slung_env.evaluation.document import Image, Part, Table
from slung_env.evaluation.paper_results import PAPER_CYCLE_MS
from slung_env.evaluation.store import RunDirectory
from slung_env.evaluation.study import DEFAULT_DT
from slung_env.evaluation.tables import (
    condition_label,
    fmt,
    fmt_mean_sd,
    mean_sd,
    ordered_controllers,
    select_rows,
)
from slung_env.evaluation.trace import read_trace
from slung_env.maneuvers import MANEUVER_NAMES, make_maneuver

MAX_EPISODE_FIGURES = 24  # paper-layout figures per report; the rest are in the traces
HISTOGRAM_SAMPLES = 100_000  # per controller: compute times kept for the Fig. 23 histogram


def _lowest_seed(rows: Sequence[Mapping]) -> dict[str, Mapping]:
    """Per controller, its finished row with the lowest seed."""
    best: dict[str, Mapping] = {}
    for r in rows:
        c = r["controller"]
        if c not in best or r["seed"] < best[c]["seed"]:
            best[c] = r
    return best


def _kick_times(row: Mapping) -> list[float]:
    """The episode's kick times [s], from its row."""
    n = int(row.get("kicks") or 0)
    return [row[f"kick{i}_time_s"] for i in range(1, n + 1)]


def _obstacles(row: Mapping):
    """The obstacles of the row's maneuver (none for a maneuver no longer registered)."""
    if row["maneuver"] not in MANEUVER_NAMES:
        return ()
    return make_maneuver(row["maneuver"]).obstacles


def _figure_name(*parts: Any) -> str:
    """A PNG file name from `parts`, characters unsafe in a path replaced by "-"."""
    text = "_".join(str(p) for p in parts)
    return "".join(ch if ch.isalnum() or ch in "-_." else "-" for ch in text) + ".png"


def block_figures(
    run: RunDirectory, rows: Sequence[Mapping], block: str, varying, out: Path, budget: list[int]
) -> list[Part]:
    """Comparison and paper-layout figures of one block (lowest seed of each group)."""
    doc: list[Part] = []
    with_trace = [r for r in rows if run.trace_path(r["key"]).is_file()]
    scenes = defaultdict(list)
    for r in with_trace:
        scenes[(r["maneuver"], *(str(r[c]) for c in varying))].append(r)
    for scene, group in sorted(scenes.items()):
        firsts = _lowest_seed(group)
        label = ", ".join(scene)
        traces = {
            c: read_trace(run.trace_path(firsts[c]["key"])) for c in ordered_controllers(firsts)
        }
        name = _figure_name(block, *scene, "all")
        any_row = next(iter(firsts.values()))
        figures.plot_maneuver_comparison(
            traces, label, out / name, _kick_times(any_row), _obstacles(any_row)
        )
        cond = condition_label(any_row)
        doc.append(
            (
                "img",
                Image(
                    f"figures/{name}",
                    f"{label}: all controllers, seed "
                    f"{min(r['seed'] for r in firsts.values())} ({cond})",
                ),
            )
        )
        del traces
        for c in ordered_controllers(firsts):
            r = firsts[c]
            if budget[0] <= 0:
                break
            budget[0] -= 1
            name = _figure_name(block, r["maneuver"], c, *scene[1:])
            title = f"{c}, {r['maneuver']}, seed {r['seed']} ({condition_label(r)})"
            figures.plot_episode(
                read_trace(run.trace_path(r["key"])), title, out / name, _kick_times(r)
            )
            doc.append(
                (
                    "img",
                    Image(
                        f"figures/{name}",
                        title + ": the paper's layout "
                        "(Figs. 9-18): (a), (b) position against the reference, "
                        "(c) velocities, (d) phase plot, (e) tracking error, "
                        "(f) load-estimate error",
                    ),
                )
            )
    return doc


def compute_histogram(run: RunDirectory, rows: Sequence[Mapping], out: Path) -> list[Part]:
    """Fig. 23 (a): per controller, statistics and a histogram of its call wall times."""
    samples: dict[str, list[np.ndarray]] = defaultdict(list)
    kept: dict[str, int] = defaultdict(int)
    for r in rows:
        c = r["controller"]
        if kept[c] >= HISTOGRAM_SAMPLES or not run.trace_path(r["key"]).is_file():
            continue
        with np.load(run.trace_path(r["key"])) as data:
            ct = data["compute_time"][: HISTOGRAM_SAMPLES - kept[c]]
        samples[c].append(ct)
        kept[c] += ct.size
    if not samples:
        return []
    merged = {c: np.concatenate(samples[c]) for c in ordered_controllers(samples)}
    figures.plot_compute_histograms(merged, out / "compute_time.png")
    stats = Table(
        ["controller", "calls", "mean [ms]", "sd [ms]", "median [ms]", "p99 [ms]", "max [ms]"],
        [
            [
                c,
                str(v.size),
                *(fmt(1e3 * f(v)) for f in (np.mean, np.std, np.median)),
                fmt(1e3 * np.percentile(v, 99)),
                fmt(1e3 * np.max(v)),
            ]
            for c, v in merged.items()
        ],
    )
    caption = (
        "Fig. 23 (a): wall time of each controller call, all episodes; the paper's VI-DDP "
        f"cycle was {PAPER_CYCLE_MS[0]:.1f} ± {PAPER_CYCLE_MS[1]:.1f} ms"
    )
    return [("table", stats), ("img", Image("figures/compute_time.png", caption))]


def dt_study(rows: Sequence[Mapping], out: Path) -> list[Part]:
    """The planner-dt sweep: a table and a figure of error and compute time against dt, one
    line per controller and maneuver."""
    swept = [r for r in rows if r["planner_dt"] != DEFAULT_DT]
    if len({r["planner_dt"] for r in swept}) < 2:
        return []
    points = []
    table_rows = []
    maneuvers = list(dict.fromkeys(r["maneuver"] for r in swept))
    for c in ordered_controllers(r["controller"] for r in swept):
        for m in maneuvers:
            for dt in sorted({r["planner_dt"] for r in swept if r["controller"] == c}):
                g = select_rows(swept, controller=c, planner_dt=dt, maneuver=m)
                if not g:
                    continue
                rmse, rmse_sd, _ = mean_sd(g, "rmse_xy_ft")
                ct = mean_sd(g, "compute_mean_ms")[0]
                std = mean_sd(g, "compute_std_ms")[0]
                points.append(
                    {
                        "controller": c,
                        "maneuver": m,
                        "planner_dt": dt,
                        "rmse_ft": rmse,
                        "rmse_ft_sd": rmse_sd,
                        "compute_mean_ms": ct,
                        "compute_std_ms": std,
                    }
                )
                table_rows.append(
                    [
                        c,
                        m,
                        f"{dt:g}",
                        fmt_mean_sd(g, "rmse_xy_ft"),
                        fmt_mean_sd(g, "max_error_xy_ft"),
                        fmt_mean_sd(g, "cost"),
                        fmt(ct),
                        str(len(g)),
                    ]
                )
    figures.plot_dt_study(points, out / "dt_study.png")
    headers = [
        "controller",
        "maneuver",
        "planner dt [s]",
        "RMSE xy [ft]",
        "max error [ft]",
        "eq. 67 cost",
        "compute / call [ms]",
        "episodes",
    ]
    caption = "The dt study: tracking error and compute time against the knot spacing"
    return [("table", Table(headers, table_rows)), ("img", Image("figures/dt_study.png", caption))]


def wind_sweep(rows: Sequence[Mapping], out: Path, name: str) -> list[Part]:
    """The wind sweep: per controller, maneuver, wind speed and direction the tracking error;
    a figure of the error against the wind speed (mean over seeds and directions). Planners
    flown with `planner_wind` false are their own rows, "<name>, still air"."""
    if len({r["wind_speed"] for r in rows}) < 2:
        return []
    points, table_rows = [], []
    for c in ordered_controllers(r["controller"] for r in rows):
        for still_air in (False, True):  # planners in the estimated wind, then in still air
            planner = [r for r in rows if r["controller"] == c
                       and (not r.get("planner_wind", True)) == still_air]  # fmt: skip
            label = f"{c}, still air" if still_air else c
            for maneuver in sorted({r["maneuver"] for r in planner}):
                mine = select_rows(planner, maneuver=maneuver)
                for speed in sorted({r["wind_speed"] for r in mine}):
                    g = select_rows(mine, wind_speed=speed)
                    rmse, sd, _ = mean_sd(g, "rmse_xy_ft")
                    points.append({"controller": label, "colour_of": c, "still_air": still_air,
                                   "maneuver": maneuver, "wind_speed": speed, "rmse_ft": rmse,
                                   "rmse_ft_sd": sd})  # fmt: skip
                    for direction in sorted({r.get("wind_direction", 0.0) for r in g}):
                        d = [r for r in g if r.get("wind_direction", 0.0) == direction]
                        table_rows.append([label, maneuver, f"{speed:g}", f"{direction:g}",
                                           fmt_mean_sd(d, "rmse_xy_ft"),
                                           fmt_mean_sd(d, "steady_max_ft"),
                                           str(len(d))])  # fmt: skip
    file = _figure_name(name, "wind_sweep")
    figures.plot_wind_sweep(points, out / file)
    headers = ["controller", "maneuver", "wind [m/s]", "towards [deg]", "RMSE xy [ft]",
               "steady-state max [ft]", "episodes"]  # fmt: skip
    caption = "Tracking error against the wind speed (mean over seeds and wind directions)"
    return [("table", Table(headers, table_rows)), ("img", Image(f"figures/{file}", caption))]


def learning_curves(run: RunDirectory, out: Path) -> list[Part]:
    """Each learned controller's learning curve, from its controller info."""
    doc: list[Part] = []
    for name, info in run.controller_info().items():
        evaluations = info.get("evaluations")
        if not evaluations:
            continue
        path = figures.plot_learning_curve(
            evaluations, out / f"learning_curve_{name}.png", label=name
        )
        text = info.get("summary", "")
        doc.append(("p", f"{name}: {text}" if text else name))
        doc.append(
            (
                "img",
                Image(
                    f"figures/{path.name}",
                    f"{name}: learning curve (held-out eq. 67 cost per maneuver)",
                ),
            )
        )
    return doc
