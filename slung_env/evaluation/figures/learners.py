"""The learners' held-out comparison (`slung-compare-learners`): cost bars per condition and
the learning curves of DAgger and PPO, from plain dicts (`agents.compare` computes them)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from slung_env.evaluation.figures.style import pyplot, save_figure

# the held-out baselines drawn as dashed lines on the learning curves
CURVE_BASELINES = (("vi-ddp", "C2"), ("damping", "C3"), ("reference", "C7"))


def plot_learner_costs(summary: Mapping, path: Path | str) -> Path:
    """Eq. 67 cost per maneuver and controller, a panel per condition, 95% intervals.

    summary["results"][condition][maneuver][controller] = {"cost": (mean, half width), ...}.
    """
    plt = pyplot()
    results = summary["results"]
    conditions = list(results)
    fig, axes = plt.subplots(1, len(conditions), figsize=(4.2 * len(conditions), 3.8),
                             squeeze=False, sharey=True)  # fmt: skip
    controllers = sorted({c for cond in results.values() for cell in cond.values() for c in cell})
    width = 0.8 / max(len(controllers), 1)
    for ax, cond in zip(axes[0], conditions, strict=True):
        maneuvers = list(results[cond])
        for k, controller in enumerate(controllers):
            x = np.arange(len(maneuvers)) + (k - (len(controllers) - 1) / 2) * width
            cells = [results[cond][m].get(controller) for m in maneuvers]
            mean = [c["cost"][0] if c else np.nan for c in cells]
            ci = [c["cost"][1] if c else 0.0 for c in cells]
            ax.bar(x, mean, width, yerr=ci, capsize=2, label=controller)
        ax.set_xticks(np.arange(len(maneuvers)), maneuvers)
        ax.set_yscale("log")
        ax.set_title(cond)
        ax.grid(alpha=0.3, axis="y", which="both")
    axes[0][0].set_ylabel("eq. 67 cost (held-out seeds)")
    axes[0][-1].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return Path(path)


def plot_learner_curves(
    maneuvers: Sequence[str],
    dagger: Sequence[Sequence[Mapping]],
    ppo: Sequence[Sequence[Mapping]],
    summary: Mapping,
    path: Path | str,
) -> Path:
    """Learning curves per maneuver: DAgger's validation cost against the labelled states (top)
    and PPO's evaluation cost against the environment steps (bottom), one line per training
    seed; the held-out nominal costs of vi-ddp, damping and reference as dashed lines.

    dagger : per seed, its iterations {"states", "validation_cost": {maneuver: cost}};
    ppo : per run, its evaluations {"timesteps", "cost": {maneuver: cost}};
    summary : as `plot_learner_costs` (its "nominal" condition gives the lines).
    """
    plt = pyplot()
    fig, axes = plt.subplots(2, len(maneuvers), figsize=(4.0 * len(maneuvers), 6.4),
                             squeeze=False)  # fmt: skip
    nominal = summary["results"].get("nominal", {})
    for j, maneuver in enumerate(maneuvers):
        top, bottom = axes[0][j], axes[1][j]
        for k, curve in enumerate(dagger):
            x = [it["states"] for it in curve]
            top.plot(x, [it["validation_cost"][maneuver] for it in curve], "o-", ms=3, lw=1,
                     color="C0", alpha=0.7, label="distilled, per training seed" if k == 0
                     else None)  # fmt: skip
        for k, evaluations in enumerate(ppo):
            points = sorted((e["timesteps"], e["cost"][maneuver]) for e in evaluations)
            if points:
                bottom.plot(*zip(*points, strict=True), "o-", ms=3, lw=1, color="C1",
                            label="ppo" if k == 0 else None)  # fmt: skip
        for ax in (top, bottom):
            for name, colour in CURVE_BASELINES:
                cell = nominal.get(maneuver, {}).get(name)
                if cell:
                    ax.axhline(cell["cost"][0], color=colour, ls="--", lw=1.2,
                               label=f"{name} (held-out)")  # fmt: skip
            ax.set_yscale("log")
            ax.grid(alpha=0.3, which="both")
            ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
        top.set_title(maneuver)
        top.set_xlabel("labelled states (DAgger)")
        bottom.set_xlabel("environment steps (PPO)")
    axes[0][0].set_ylabel("eq. 67 cost, validation seeds")
    axes[1][0].set_ylabel("eq. 67 cost, validation seeds")
    axes[0][-1].legend(fontsize=7)
    axes[1][-1].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return Path(path)
