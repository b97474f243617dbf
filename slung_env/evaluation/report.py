"""`slung-eval report DIR`: the comparison tables, the paper's numbers beside ours, figures.

Reads the run directory (`store.RunDirectory`): the rows of the finished episodes (small,
read once) and the traces one at a time for the figures, so the report's memory does not grow
with the number of episodes either. Writes DIR/report/report.md, report.html and figures/*.png.
"""

from __future__ import annotations

import csv
import html
import io
import json
import math
import sys
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from slung_env.evaluation import figures
from slung_env.evaluation.store import REPORT, RunDirectory, atomic_write_text, read_json
from slung_env.evaluation.study import CONDITIONS, DEFAULT_DT, parse_study
from slung_env.evaluation.study import Block as StudyBlock
from slung_env.evaluation.trace import read_trace, trace_problem

PAPER_CYCLE = (1e3 * figures.PAPER_CYCLE_MEAN, 1e3 * figures.PAPER_CYCLE_STD)  # [ms] Fig. 23
MAX_EPISODE_FIGURES = 24  # paper-layout figures per report; the rest are in the traces
HISTOGRAM_SAMPLES = 100_000  # per controller: compute times kept for the Fig. 23 histogram
CONTROLLER_ORDER = ("vi-ddp", "euler-ddp", "ppo", "reference")


# ------------------------------------------------------------------------ document


@dataclass(frozen=True)
class Table:
    headers: Sequence[str]
    rows: Sequence[Sequence[str]]


@dataclass(frozen=True)
class Image:
    path: str  # relative to the report
    caption: str


Part = tuple[str, Any]  # ("h1" | "h2" | "h3" | "p", str) | ("table", Table) | ("img", Image)


def to_markdown(doc: Iterable[Part]) -> str:
    out = []
    for kind, item in doc:
        if kind in ("h1", "h2", "h3"):
            out.append("#" * int(kind[1]) + " " + item)
        elif kind == "p":
            out.append(item)
        elif kind == "table":
            out.append("| " + " | ".join(item.headers) + " |")
            out.append("|" + "|".join("---" for _ in item.headers) + "|")
            out.extend("| " + " | ".join(r) + " |" for r in item.rows)
        elif kind == "img":
            out.append(f"![{item.caption}]({item.path})\n\n*{item.caption}*")
        out.append("")
    return "\n".join(out)


def to_html(doc: Iterable[Part], title: str) -> str:
    e = html.escape
    body = []
    for kind, item in doc:
        if kind in ("h1", "h2", "h3"):
            body.append(f"<{kind}>{e(item)}</{kind}>")
        elif kind == "p":
            body.append(f"<p>{e(item)}</p>")
        elif kind == "table":
            head = "".join(f"<th>{e(h)}</th>" for h in item.headers)
            rows = "".join(
                "<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in item.rows
            )
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif kind == "img":
            body.append(
                f'<figure><img src="{e(item.path)}" alt="{e(item.caption)}">'
                f"<figcaption>{e(item.caption)}</figcaption></figure>"
            )
    style = (
        "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
        "padding:3px 8px;text-align:right}th{background:#eee}td:first-child{text-align:left}"
        "img{max-width:100%}figcaption{font-style:italic;color:#444}"
    )
    return (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title>"
        f"<style>{style}</style></head><body>{''.join(body)}</body></html>"
    )


# ------------------------------------------------------------------------ numbers


def _values(rows: Sequence[Mapping], key: str) -> np.ndarray:
    vals = [r.get(key) for r in rows]
    return np.array([v for v in vals if isinstance(v, int | float) and math.isfinite(v)], float)


def mean_sd(rows: Sequence[Mapping], key: str) -> tuple[float, float, int]:
    v = _values(rows, key)
    if v.size == 0:
        return float("nan"), float("nan"), 0
    return float(np.mean(v)), float(np.std(v, ddof=1)) if v.size > 1 else 0.0, int(v.size)


def fmt(x: float, digits: int = 3) -> str:
    if not math.isfinite(x):
        return "-"
    if x == 0:
        return "0"
    magnitude = math.floor(math.log10(abs(x)))
    decimals = max(0, digits - 1 - magnitude)
    return f"{x:,.{decimals}f}" if abs(x) >= 1e-3 else f"{x:.1e}"


def fmt_mean_sd(rows: Sequence[Mapping], key: str) -> str:
    mean, sd, n = mean_sd(rows, key)
    if n == 0:
        return "-"
    if sd <= 1e-9 * abs(mean):
        sd = 0.0  # identical episodes up to round-off
    return fmt(mean) if n == 1 else f"{fmt(mean)} ± {fmt(sd, 2)}"


def _condition_label(cond: Mapping[str, Any]) -> str:
    parts = [
        f"{cond['observation_mode']} sensing",
        "navigation errors" if cond["navigation_errors"] else "error-free navigation",
    ]
    if cond["wind_speed"] or cond["turbulence"] != "none":
        parts.append(f"wind {cond['wind_speed']:g} m/s, {cond['turbulence']} turbulence")
    if cond["planner_dt"] != DEFAULT_DT:
        parts.append(f"planner dt {cond['planner_dt']:g} s")
    if cond["latency"] != "off":
        parts.append(f"latency {cond['latency']}")
    return ", ".join(parts)


def _ordered(names: Iterable[str]) -> list[str]:
    names = set(names)
    known = [c for c in CONTROLLER_ORDER if c in names]
    return known + sorted(names - set(known))


def _select(rows: Sequence[Mapping], **where: Any) -> list[Mapping]:
    return [r for r in rows if all(r.get(k) == v for k, v in where.items())]


# ------------------------------------------------------------------------ sections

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
    failed = [r for r in rows if r.get("failure")]
    slack = int(sum(_values(rows, "slack_events")))
    return f"{len(failed)} / {slack}"


def comparison_table(rows: Sequence[Mapping], varying: Sequence[str], block: StudyBlock) -> Table:
    """One row per (maneuver, varying conditions, controller): mean ± sd over seeds, in the
    block's order of maneuvers and condition values."""
    headers = ["maneuver", *varying, "controller", "episodes"]
    headers += [h for h, _ in SUMMARY_COLUMNS] + ["failures / slack events"]
    groups: dict[tuple, list[Mapping]] = defaultdict(list)
    for r in rows:
        groups[(r["maneuver"], *(r[c] for c in varying), r["controller"])].append(r)
    order = {c: i for i, c in enumerate(_ordered(r["controller"] for r in rows))}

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
    for c in _ordered(r["controller"] for r in kicked):
        g = _select(kicked, controller=c)
        for i in range(1, n + 1):
            if not _values(g, f"kick{i}_time_s").size:
                continue
            cells = [c, str(i), fmt_mean_sd(g, f"kick{i}_time_s")]
            for suffix in ("peak_ft", "late_ft", "decay", "swing_peak_deg", "settling_s"):
                cells.append(fmt_mean_sd(g, f"kick{i}_{suffix}"))
            out.append(cells)
    return Table(headers, out)


@dataclass(frozen=True)
class PaperResult:
    what: str
    paper: str
    source: str
    where: Mapping[str, Any]  # row filter
    metric: str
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
        f"{PAPER_CYCLE[0]:.1f} ± {PAPER_CYCLE[1]:.1f} ms (Core i7, 2013)",
        "Sec. 8, Fig. 23",
        {"controller": "vi-ddp"},
        "compute_mean_ms",
        "ms",
    ),
)


def paper_table(rows: Sequence[Mapping]) -> Table:
    nominal = {"planner_dt": DEFAULT_DT, "latency": "off", "wind_speed": 0.0}
    out = []
    for p in PAPER_RESULTS:
        g = _select(_select(rows, **nominal), **p.where)
        here = f"{fmt_mean_sd(g, p.metric)} {p.unit}" if g else "not in this study"
        if g:
            modes = sorted({r["observation_mode"] for r in g})
            episodes = "1 episode" if len(g) == 1 else f"{len(g)} episodes"
            here += f" ({episodes}, {'/'.join(modes)} sensing)"
        out.append([p.what, p.paper, here, p.source])
    return Table(["result", "paper", "this benchmark", "source"], out)


# ------------------------------------------------------------------------ figures


def _lowest_seed(rows: Sequence[Mapping]) -> dict[str, Mapping]:
    """Per controller, its finished row with the lowest seed."""
    best: dict[str, Mapping] = {}
    for r in rows:
        c = r["controller"]
        if c not in best or r["seed"] < best[c]["seed"]:
            best[c] = r
    return best


def _kick_times(row: Mapping) -> list[float]:
    n = int(row.get("kicks") or 0)
    return [row[f"kick{i}_time_s"] for i in range(1, n + 1)]


def _figure_name(*parts: Any) -> str:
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
        traces = {c: read_trace(run.trace_path(firsts[c]["key"])) for c in _ordered(firsts)}
        name = _figure_name(block, *scene, "all")
        any_row = next(iter(firsts.values()))
        figures.plot_maneuver_comparison(traces, label, out / name, _kick_times(any_row))
        cond = _condition_label(any_row)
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
        for c in _ordered(firsts):
            r = firsts[c]
            if budget[0] <= 0:
                break
            budget[0] -= 1
            name = _figure_name(block, r["maneuver"], c, *scene[1:])
            title = f"{c}, {r['maneuver']}, seed {r['seed']} ({_condition_label(r)})"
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
    merged = {c: np.concatenate(samples[c]) for c in _ordered(samples)}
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
        f"cycle was {PAPER_CYCLE[0]:.1f} ± {PAPER_CYCLE[1]:.1f} ms"
    )
    return [("table", stats), ("img", Image("figures/compute_time.png", caption))]


def dt_study(rows: Sequence[Mapping], out: Path) -> list[Part]:
    swept = [r for r in rows if r["planner_dt"] != DEFAULT_DT]
    if len({r["planner_dt"] for r in swept}) < 2:
        return []
    points = []
    table_rows = []
    for c in _ordered(r["controller"] for r in swept):
        for dt in sorted({r["planner_dt"] for r in swept if r["controller"] == c}):
            g = _select(swept, controller=c, planner_dt=dt)
            rmse, rmse_sd, _ = mean_sd(g, "rmse_xy_ft")
            ct = mean_sd(g, "compute_mean_ms")[0]
            std = mean_sd(g, "compute_std_ms")[0]
            points.append(
                {
                    "controller": c,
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
        "planner dt [s]",
        "RMSE xy [ft]",
        "max error [ft]",
        "eq. 67 cost",
        "compute / call [ms]",
        "episodes",
    ]
    caption = "The dt study: tracking error and compute time against the knot spacing"
    return [("table", Table(headers, table_rows)), ("img", Image("figures/dt_study.png", caption))]


def learning_curves(run: RunDirectory, out: Path) -> list[Part]:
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


# ------------------------------------------------------------------------ the report


def write_report(directory: str | Path, html: bool = True) -> Path:
    """Write DIR/report/report.md (and .html); returns the markdown's path."""
    run = RunDirectory(directory)
    study_dict = run.study_dict()
    study = parse_study(study_dict, f"{run.path}/study.json")
    planned = {e.key for e in study.episodes()}
    rows = [r for r in run.rows() if r["key"] in planned]
    out = run.path / REPORT
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    versions = _last_versions(run)
    failed = [r for r in rows if r.get("failure")]
    unreadable = _unreadable_traces(run, rows)
    for problem in unreadable.values():
        print(f"slung-eval report: skipped {problem}", file=sys.stderr)
    with_trace = [r for r in rows if r["key"] not in unreadable]
    doc: list[Part] = [
        ("h1", f"Slung-load benchmark: study '{study.name}'"),
        (
            "p",
            f"{len(rows)} of {len(planned)} episodes finished"
            + (f", {len(failed)} failed" if failed else "")
            + ". "
            + versions,
        ),
        (
            "p",
            "Scored on the true state. Errors are the horizontal distance of the load from "
            "its reference; mean ± sd over seeds; eq. 67 cost = minus the return.",
        ),
        ("h2", "The paper's numbers beside ours"),
        ("table", paper_table(rows)),
    ]
    first = study.blocks[0]
    first_rows = [r for r in rows if r["key"] in {e.key for e in study.block_episodes(first)}]
    summary = {
        m: {
            c: mean_sd(_select(first_rows, maneuver=m, controller=c), "cost")[:2]
            for c in _ordered(r["controller"] for r in first_rows)
        }
        for m in first.maneuvers
    }
    if first_rows:
        figures.plot_cost_bars(summary, fig_dir / "cost.png", "eq. 67 cost (lower is better)")
        doc.append(
            (
                "img",
                Image(
                    "figures/cost.png",
                    f"Block '{first.name}': eq. 67 cost per "
                    "maneuver and controller, mean ± sd over seeds",
                ),
            )
        )
    budget = [MAX_EPISODE_FIGURES]
    for block in study.blocks:
        keys = {e.key for e in study.block_episodes(block)}
        block_rows = [r for r in rows if r["key"] in keys]
        varying = [c for c in CONDITIONS if len(block.conditions[c]) > 1]
        doc.append(("h2", f"Block '{block.name}'"))
        fixed = {c: block.conditions[c][0] for c in CONDITIONS if c not in varying}
        doc.append(
            (
                "p",
                f"{len(block_rows)} of {len(keys)} episodes; seeds "
                f"{', '.join(map(str, block.seeds))}; fixed: "
                + ", ".join(f"{k} = {v}" for k, v in fixed.items()),
            )
        )
        if not block_rows:
            continue
        doc.append(("table", comparison_table(block_rows, varying, block)))
        kicks = kick_table(block_rows)
        if kicks is not None:
            doc.append(("h3", "After the kicks"))
            doc.append(("table", kicks))
        errors = [r for r in block_rows if r.get("failure")]
        if errors:
            doc.append(("h3", "Failures"))
            doc.append(
                (
                    "table",
                    Table(
                        ["controller", "maneuver", "seed", "failure"],
                        [
                            [r["controller"], r["maneuver"], str(r["seed"]), r["failure"][:200]]
                            for r in errors
                        ],
                    ),
                )
            )
        if "planner_dt" in varying:
            doc.append(("h3", "VI vs Euler: the dt study"))
            doc.extend(dt_study(block_rows, fig_dir))
        doc.append(("h3", "Figures"))
        figure_rows = [r for r in block_rows if r["key"] not in unreadable]
        doc.extend(block_figures(run, figure_rows, block.name, varying, fig_dir, budget))
    doc.append(("h2", "Compute time per controller call"))
    doc.extend(compute_histogram(run, with_trace, fig_dir))
    if unreadable:
        doc.append(("h2", "Unreadable traces"))
        doc.append(
            (
                "p",
                f"{len(unreadable)} trace(s) could not be read and are left out of the figures "
                "(their rows, and so the tables, are kept); `slung-eval run` on this "
                "directory runs these episodes again:",
            )
        )
        doc.append(
            ("table", Table(["trace", "problem"], [[f"{k}.npz", p] for k, p in unreadable.items()]))
        )
    curves = learning_curves(run, fig_dir)
    if curves:
        doc.append(("h2", "Learning curves"))
        doc.extend(curves)
    atomic_write_text(out / "episodes.csv", episodes_csv(rows))
    doc.append(
        (
            "p",
            "Every episode's row: episodes.csv (one column per metric); per-step "
            "traces: ../traces/KEY.npz.",
        )
    )
    path = out / "report.md"
    atomic_write_text(path, to_markdown(doc))
    if html:
        atomic_write_text(out / "report.html", to_html(doc, f"slung-eval: {study.name}"))
    return path


def _unreadable_traces(run: RunDirectory, rows: Sequence[Mapping]) -> dict[str, str]:
    """key -> what is wrong, for the rows whose trace should be there and cannot be read."""
    out = {}
    for r in rows:
        path = run.trace_path(r["key"])
        if not r.get("trace", path.is_file()):
            continue  # an episode that never started has no trace
        problem = trace_problem(path)
        if problem:
            out[r["key"]] = problem
    return out


def episodes_csv(rows: Sequence[Mapping]) -> str:
    """The rows as CSV, columns in order of first appearance (tracebacks left out)."""
    columns = list(dict.fromkeys(k for r in rows for k in r if k != "error"))
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(columns)
    for r in rows:
        cells = [r.get(c, "") for c in columns]
        writer.writerow([json.dumps(c) if isinstance(c, dict) else c for c in cells])
    return buffer.getvalue()


def _last_versions(run: RunDirectory) -> str:
    """The code versions the results hold (with their episodes), and the last session's
    interpreter and machine."""
    sessions = read_json(run.path / "versions.json")
    sessions = sessions if isinstance(sessions, list) and sessions else [{}]
    v = sessions[-1]
    held = run.code_versions()
    listed = "; ".join(
        f"{label}: {n} episode{'s' if n != 1 else ''}" for label, n in sorted(held.items())
    )
    mixed = " MIXED: these results come from more than one code version. " if len(held) > 1 else ""
    return (
        f"Code: {listed or 'no episodes yet'}.{mixed} Last session: Python {v.get('python')}, "
        f"{v.get('cpus')} CPUs; {len(sessions)} sessions (versions.json)."
    )
