"""slung-compare-learners: the learned baselines against VI-DDP, `damping` and the reference
follower on held-out seeds, with confidence intervals over the learners' training seeds.

Every episode runs through `slung-eval`'s machinery (`slung_env.evaluation.runner.run_study`:
the same episode loop, metrics, run-directory lock and resume): one study for the baselines
(`BASELINES`) and one per learner policy directory (`--learner NAME=DIR ...`, e.g. the five
training seeds of `distilled`), each in its own run directory under `--out` (named after the
policy directory, so that rerunning with more policies resumes the others). Episodes:
synthetic sensing with navigation errors, held-out seeds 1000-1009 (never trained or tuned
on), every maneuver, under three conditions (`CONDITIONS`): nominal; 5 m/s wind with light
Dryden turbulence; the load's mass and the line's length randomized (2.5-6 kg, 12-16 m; the
controllers' Task keeps the nominal 4.4 kg and 14 m).

Spreads (`summarize`): a learner's score per maneuver and condition is the mean over the
held-out seeds of each of its training seeds, then the mean and a 95% t-interval over the
training seeds; a baseline's is the mean and 95% t-interval over the held-out seeds. The
summary goes to `out/summary.json` (and as markdown tables, `markdown_tables`, to
`out/summary.md`), the figure to `out/comparison.png`.

    slung-compare-learners --out runs/compare --learner distilled=runs/distilled-s0 ...
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from slung_env.evaluation.figures import plot_learner_costs, plot_learner_curves
from slung_env.evaluation.runner import run_study
from slung_env.evaluation.store import RunDirectory, atomic_write_text
from slung_env.evaluation.study import Study, parse_study

HELDOUT_SEEDS = tuple(range(1000, 1010))
MANEUVERS = ("hover", "waypoint", "circle")
BASELINES = ("vi-ddp", "damping", "reference", "ppo")
CONDITIONS: dict[str, dict[str, list[Any]]] = {
    "nominal": {"wind_speed": [0.0], "turbulence": ["none"], "randomization": ["off"]},
    "wind 5 m/s": {"wind_speed": [5.0], "turbulence": ["light"], "randomization": ["off"]},
    "mass, length": {"wind_speed": [0.0], "turbulence": ["none"],
                     "randomization": ["mass_length"]},
}  # fmt: skip
METRICS = ("cost", "rmse_xy_ft")


def arm_study(
    name: str,
    controllers: Sequence[str],
    options: Mapping[str, Mapping[str, Any]],
    conditions: Sequence[str],
    seeds: Sequence[int] = HELDOUT_SEEDS,
    maneuvers: Sequence[str] = MANEUVERS,
    duration: float | None = None,
) -> Study:
    """The study of one arm: `controllers` with `options`, a block per condition."""
    blocks = [
        {"name": cond, "controllers": list(controllers), "maneuvers": list(maneuvers),
         "seeds": list(seeds), "observation_mode": ["synthetic"], "navigation_errors": [True],
         **CONDITIONS[cond]}
        for cond in conditions
    ]  # fmt: skip
    study = {"name": name, "block": blocks, "controller_options": dict(options)}
    if duration is not None:
        study["duration"] = duration
    return parse_study(study, source=f"arm {name}")


def _interval(values: np.ndarray) -> tuple[float, float]:
    """Mean and the half width of its 95% t-interval (0 for one value)."""
    from scipy import stats

    mean = float(np.mean(values))
    if values.size < 2:
        return mean, 0.0
    half = stats.t.ppf(0.975, values.size - 1) * np.std(values, ddof=1) / np.sqrt(values.size)
    return mean, float(half)


def summarize(rows_by_arm: Mapping[str, list[dict]], learners: Mapping[str, list[str]]) -> dict:
    """{condition: {maneuver: {controller: {metric: [mean, ci95], "n": ..., "failed": ...}}}}.

    learners: controller name -> its arms (one per training seed); every other controller
    comes from the arms not listed there.
    """
    learner_arms = {arm for arms in learners.values() for arm in arms}
    out: dict[str, Any] = {}
    for cond in CONDITIONS:
        for maneuver in MANEUVERS:
            cell: dict[str, Any] = {}
            for arm, rows in rows_by_arm.items():
                if arm in learner_arms:
                    continue
                for controller in sorted({r["controller"] for r in rows}):
                    chosen = _select(rows, controller, maneuver, cond)
                    if chosen:
                        cell[controller] = _score(chosen, [chosen])
            for name, arms in learners.items():
                per_seed = [_select(rows_by_arm[a], name, maneuver, cond) for a in arms]
                per_seed = [rows for rows in per_seed if rows]
                if per_seed:
                    cell[name] = _score([r for rows in per_seed for r in rows], per_seed)
            if cell:
                out.setdefault(cond, {})[maneuver] = cell
    return out


def _select(rows: list[dict], controller: str, maneuver: str, condition: str) -> list[dict]:
    return [r for r in rows if r["controller"] == controller and r["maneuver"] == maneuver
            and _condition(r) == condition]  # fmt: skip


def _condition(row: dict) -> str:
    """The CONDITIONS name of a row's conditions."""
    for name, values in CONDITIONS.items():
        if all(row.get(k) == v[0] for k, v in values.items()):
            return name
    return "?"


def _score(rows: list[dict], groups: list[list[dict]]) -> dict[str, Any]:
    """Metrics over `groups` (training seeds: each group's mean first) or rows (one group);
    failed episodes (no metrics) are counted in "failed" and left out of the means."""
    out: dict[str, Any] = {"n": len(rows), "failed": sum(bool(r.get("failure")) for r in rows)}
    for metric in METRICS:
        if len(groups) > 1:
            means = [np.mean([r[metric] for r in g if metric in r]) for g in groups
                     if any(metric in r for r in g)]  # fmt: skip
            values = np.array(means)
        else:
            values = np.array([r[metric] for r in rows if metric in r])
        out[metric] = list(_interval(values)) if values.size else [float("nan"), float("nan")]
    out["training_seeds"] = len(groups) if len(groups) > 1 else None
    if len(groups) > 1:  # each training seed's mean cost, in the order of its arms
        out["per_training_seed"] = [
            float(np.mean([r["cost"] for r in g if "cost" in r])) if any("cost" in r for r in g)
            else float("nan") for g in groups
        ]  # fmt: skip
    return out


def compare(
    out: Path,
    learners: Mapping[str, Sequence[Path]],
    conditions: Sequence[str] = tuple(CONDITIONS),
    seeds: Sequence[int] = HELDOUT_SEEDS,
    baselines: Sequence[str] = BASELINES,
    workers: int | None = None,
    duration: float | None = None,
    progress: bool = True,
) -> dict:
    """Run (or resume) every arm into `out` and write summary.json and comparison.png."""
    out.mkdir(parents=True, exist_ok=True)
    arms: dict[str, Study] = {}
    if baselines:
        arms["baselines"] = arm_study("baselines", baselines, {}, conditions, seeds,
                                      duration=duration)  # fmt: skip
    learner_arms: dict[str, list[str]] = {}
    for name, dirs in learners.items():
        for folder in dirs:
            arm = f"{name}-{Path(folder).resolve().name}"  # one run directory per policy
            if arm in arms:
                raise ValueError(f"learner: two {name} policy directories named "
                                 f"{Path(folder).name!r}; give them distinct names")  # fmt: skip
            options = {name: {"policy_dir": str(Path(folder).resolve())}}
            arms[arm] = arm_study(arm, [name], options, conditions, seeds, duration=duration)
            learner_arms.setdefault(name, []).append(arm)
    rows_by_arm = {}
    for arm, study in arms.items():
        run_study(study, out / arm, existing="resume", workers=workers, progress=progress)
        rows_by_arm[arm] = list(RunDirectory(out / arm).rows())
    summary = {
        "seeds": list(seeds),
        "learners": {name: [str(d) for d in dirs] for name, dirs in learners.items()},
        "results": summarize(rows_by_arm, learner_arms),
    }
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    atomic_write_text(out / "summary.md", markdown_tables(summary))
    plot_learner_costs(summary, out / "comparison.png")
    return summary


ORDER = ("vi-ddp", "distilled", "ppo", "damping", "reference")  # the tables' column order


def markdown_tables(summary: dict) -> str:
    """One markdown table per condition: maneuvers x controllers, each cell the eq. 67 cost
    mean +- 95% half width, then the horizontal RMS error [ft]."""
    parts = []
    for cond, cells in summary["results"].items():
        names = sorted({c for cell in cells.values() for c in cell},
                       key=lambda c: (ORDER.index(c) if c in ORDER else len(ORDER), c))  # fmt: skip
        lines = [f"**{cond}**", "", "| maneuver | " + " | ".join(names) + " |",
                 "|---|" + "---:|" * len(names)]  # fmt: skip
        for maneuver, cell in cells.items():
            row = []
            for name in names:
                v = cell.get(name)
                if v is None:
                    row.append("-")
                    continue
                failed = f", {v['failed']} failed" if v["failed"] else ""
                row.append(f"{v['cost'][0]:,.0f} ± {v['cost'][1]:,.0f} "
                           f"({v['rmse_xy_ft'][0]:.2f} ft{failed})")  # fmt: skip
            lines.append(f"| {maneuver} | " + " | ".join(row) + " |")
        parts.append("\n".join(lines))
    return "\n\n".join(parts) + "\n"


def plot_learning_curves(
    distilled: Sequence[Path], ppo_runs: Sequence[Path], summary: dict, path: Path
) -> Path:
    """Learning curves over training seeds (`plot_learner_curves`): DAgger's validation costs
    from each `slung-distill` directory's policy.json, PPO's evaluation costs from each
    `slung-train` run's evaluations.json."""
    from agents.distilled import MLPPolicy

    dagger = [MLPPolicy.load(folder).record.get("iterations", []) for folder in distilled]
    ppo = [json.loads((Path(run) / "evaluations.json").read_text()) for run in ppo_runs]
    return plot_learner_curves(MANEUVERS, dagger, ppo, summary, path)


def _learner_argument(text: str) -> tuple[str, Path]:
    name, sep, folder = text.partition("=")
    if not sep or not name or not folder:
        raise argparse.ArgumentTypeError(f"learner: expected NAME=DIR, got {text!r}")
    return name, Path(folder)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="slung-compare-learners",
                                     description=__doc__.splitlines()[0])  # fmt: skip
    parser.add_argument("--out", type=Path, required=True, help="output directory (resumable)")
    parser.add_argument("--learner", type=_learner_argument, action="append", default=[],
                        metavar="NAME=DIR", help="a learner controller and one policy "
                        "directory (repeat for each training seed)")  # fmt: skip
    parser.add_argument("--conditions", nargs="+", choices=list(CONDITIONS),
                        default=list(CONDITIONS))  # fmt: skip
    parser.add_argument("--baselines", nargs="*", default=list(BASELINES))
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--ppo-runs", type=Path, nargs="*", default=[], metavar="DIR",
                        help="slung-train run directories: with them, learning_curves.png "
                        "draws their evaluations beside the distilled learners' DAgger "
                        "curves")  # fmt: skip
    args = parser.parse_args(argv)
    learners: dict[str, list[Path]] = {}
    for name, folder in args.learner:
        learners.setdefault(name, []).append(folder)
    try:
        summary = compare(args.out, learners, args.conditions, baselines=args.baselines,
                          workers=args.workers)  # fmt: skip
    except ValueError as err:
        parser.error(str(err))
    print(markdown_tables(summary))
    print(f"wrote {args.out / 'summary.json'}, summary.md and comparison.png")
    if args.ppo_runs or learners.get("distilled"):
        path = plot_learning_curves(learners.get("distilled", []), args.ppo_runs, summary,
                                    args.out / "learning_curves.png")  # fmt: skip
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
