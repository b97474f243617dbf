"""Every figure of the project: one PNG per call, from plain dicts and arrays.

The one home for figures. It sits in `slung_env.evaluation` because showing results is what
the evaluation does, and below planners and agents: slung_env never imports them, so the
figures take plain arrays, and the commands that compute what to draw (planners' Fig. 1 and
dt study, agents' comparison) import their style and figures from here.

- `style`: the Agg backend, `save_figure`, DPI, `controller_colour` (shared by all figures);
- `panels`: helpers for the panels (trace columns, "no data", axis limits, kick lines);
- `episodes`: one episode in the paper's layout (Figs. 9-18), controllers on one maneuver;
- `summaries`: compute-time histograms (Fig. 23a), the dt study, learning curves, cost bars;
- `mass_spring`: the paper's Fig. 1 (drawn for `planners.fig1_mass_spring`);
- `guidance_model`: `slung-dt-study`'s figure (drawn for `planners.dt_study`);
- `learners`: the learners' comparison and learning curves (drawn for `agents.compare`);
- `wind`: every controller's error against the wind speed (the report's wind sweep).

Every function draws one figure, writes it (Agg backend) and returns the file's path; none
keeps state, so a caller can stream traces from disk one at a time. Missing, empty or all-NaN
inputs give a panel or a figure that says "no data" instead of raising.
"""

from slung_env.evaluation.figures.episodes import plot_episode, plot_maneuver_comparison
from slung_env.evaluation.figures.guidance_model import plot_model_dt_study
from slung_env.evaluation.figures.learners import plot_learner_costs, plot_learner_curves
from slung_env.evaluation.figures.mass_spring import plot_mass_spring
from slung_env.evaluation.figures.style import DPI, controller_colour, pyplot, save_figure
from slung_env.evaluation.figures.summaries import (
    plot_compute_histograms,
    plot_cost_bars,
    plot_dt_study,
    plot_learning_curve,
)
from slung_env.evaluation.figures.wind import plot_wind_sweep

__all__ = [
    "DPI",
    "controller_colour",
    "plot_compute_histograms",
    "plot_cost_bars",
    "plot_dt_study",
    "plot_episode",
    "plot_learner_costs",
    "plot_learner_curves",
    "plot_learning_curve",
    "plot_maneuver_comparison",
    "plot_mass_spring",
    "plot_model_dt_study",
    "plot_wind_sweep",
    "pyplot",
    "save_figure",
]
