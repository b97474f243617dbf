"""`slung-eval report DIR`: the comparison tables, the paper's numbers beside ours, figures.

Reads the run directory (`store.RunDirectory`): the rows of the finished episodes (small,
read once) and the traces one at a time for the figures, so the report's memory does not grow
with the number of episodes either. Writes DIR/report/report.md, report.html, episodes.csv
and figures/*.png.

This module assembles the document; its parts come from `tables` (the numbers),
`report_figures` (the figure sections), `csv_export` (episodes.csv) and `paper_results` (the
paper's numbers), and `document` renders it.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

from slung_env.evaluation import figures
from slung_env.evaluation.csv_export import episodes_csv
from slung_env.evaluation.document import Image, Part, Table, to_html, to_markdown
from slung_env.evaluation.report_figures import (
    MAX_EPISODE_FIGURES,
    block_figures,
    compute_histogram,
    dt_study,
    learning_curves,
    wind_sweep,
)
from slung_env.evaluation.store import (
    REPORT,
    RunDirectory,
    atomic_write_text,
    ended_by_environment,
    read_json,
)
from slung_env.evaluation.store import failed as failed_row
from slung_env.evaluation.study import CONDITIONS, parse_study
from slung_env.evaluation.tables import (
    comparison_table,
    kick_table,
    mean_sd,
    ordered_controllers,
    paper_table,
    select_rows,
)
from slung_env.evaluation.trace import trace_problem

__all__ = ["episodes_csv", "write_report"]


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
    failed = [r for r in rows if failed_row(r)]
    ended = [r for r in rows if ended_by_environment(r)]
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
            + (f", {len(ended)} ended by a collision or ground contact" if ended else "")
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
            c: mean_sd(select_rows(first_rows, maneuver=m, controller=c), "cost")[:2]
            for c in ordered_controllers(r["controller"] for r in first_rows)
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
        if "wind_speed" in varying:
            doc.append(("h3", "The wind sweep"))
            doc.extend(wind_sweep(block_rows, fig_dir, block.name))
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
