"""The paper's Fig. 1: a mass-spring propagated by the variational integrator and by Euler.

Draws what `planners.fig1_mass_spring` computes (slung_env never imports planners, so the runs
come in as plain arrays): one panel per time step, VI solid, Euler dotted, the analytic
solution dashed (the paper's line styles).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import numpy as np

from slung_env.evaluation.figures.style import pyplot, save_figure


class MassSpringRun(Protocol):
    """One panel: the time step dt [s]; t, q_vi, q_euler, q_exact : (N+1,) [s], [m]."""

    dt: float
    t: np.ndarray
    q_vi: np.ndarray
    q_euler: np.ndarray
    q_exact: np.ndarray

    @property
    def max_error_vi(self) -> float: ...

    @property
    def max_error_euler(self) -> float: ...


def plot_mass_spring(runs: Sequence[MassSpringRun], path: Path | str) -> Path:
    """Write Fig. 1 to `path`: one panel per run (time step), titled with both max errors."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(runs), figsize=(6 * len(runs), 4), sharey=True)
    for ax, run, label in zip(np.atleast_1d(axes), runs, "abcdefgh", strict=False):
        ax.plot(run.t, run.q_vi, "-", color="C0", lw=1.6, label="variational integrator")
        ax.plot(run.t, run.q_euler, ":", color="C3", lw=1.8, label="Euler")
        ax.plot(run.t, run.q_exact, "--", color="k", lw=1.0, label="analytic")
        ax.set_title(
            f"({label}) dt = {run.dt:g} s   max error: VI {run.max_error_vi:.2e} m, "
            f"Euler {run.max_error_euler:.2e} m",
            fontsize=9,
        )
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("q [m]")
    np.atleast_1d(axes)[0].legend(loc="upper left", fontsize=8)
    fig.suptitle("Fig. 1: mass-spring (m = 1 kg, k = 5 N/m), q(0) = 0, qdot(0) = 1 m/s")
    return save_figure(fig, path)
