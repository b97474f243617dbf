"""The report figures: each writes a readable PNG of the expected size, and survives no data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.image import imread

from slung_env.evaluation import figures
from slung_env.evaluation.trace import STATE_COLUMNS, STEP_COLUMNS
from slung_env.maneuvers import make_maneuver
from slung_env.units import FT
from tests.slung_env.evaluation.synthetic_trace import PERIOD
from tests.slung_env.evaluation.synthetic_trace import synthetic_trace as base_trace

RADIUS = 50 * FT  # [m] Maneuver 3
LAP = 75.0  # [s] Maneuver 3


def synthetic_trace(steps: int = 300, swing: float = 3.0, seed: int = 0) -> dict[str, np.ndarray]:
    """Every column of trace.py: a load swinging (decaying sinusoid, `swing` m) about a circle,
    a noisy, biased estimate and lognormal compute times."""
    rng = np.random.default_rng(seed)
    w = 2 * math.pi / LAP

    def circle(t):
        return np.stack([RADIUS * np.cos(w * t), RADIUS * np.sin(w * t), np.full_like(t, -20.0)], 1)

    trace = base_trace(
        lambda t: swing * np.exp(-t / 20.0) * np.sin(0.8 * t), steps * PERIOD, circle
    )
    trace["load_estimate_position"] += rng.normal(0.0, 0.3, (steps + 1, 3)) + 0.2
    trace["load_estimate_velocity"] += rng.normal(0.0, 0.1, (steps + 1, 3))
    trace["compute_time"] = rng.lognormal(math.log(0.01), 0.3, steps)
    return trace


def nan_trace(steps: int = 50) -> dict[str, np.ndarray]:
    """Every column present, all NaN (an episode that recorded nothing usable)."""
    trace = {k: np.full((steps + 1, *s), np.nan) for k, s in STATE_COLUMNS.items()}
    return trace | {k: np.full((steps, *s), np.nan) for k, s in STEP_COLUMNS.items()}


@pytest.fixture(autouse=True)
def no_matplotlib_warnings(caplog):
    """matplotlib logs (does not warn) at WARNING (30) when it overrides limits (equal aspect)."""
    yield
    records = caplog.get_records("call")
    logged = [
        r.getMessage() for r in records if r.name.startswith("matplotlib") and r.levelno >= 30
    ]
    assert not logged, logged


def assert_png(path, size_in: tuple[float, float] | None = None) -> None:
    """`path` is a non-empty PNG that matplotlib reads back, `size_in` inches at figures.DPI."""
    assert path.suffix == ".png" and path.stat().st_size > 1000
    image = imread(path)
    assert image.ndim == 3 and image.shape[2] in (3, 4)
    if size_in is not None:
        width, height = (round(s * figures.DPI) for s in size_in)
        assert abs(image.shape[1] - width) <= 2 and abs(image.shape[0] - height) <= 2


def test_controller_colour_is_fixed_and_distinct():
    names = ("vi-ddp", "euler-ddp", "ppo", "reference", "damping", "distilled", "acados-nmpc")
    named = [figures.controller_colour(k) for k in names]
    assert len(set(named)) == len(names)
    assert figures.controller_colour("VI-DDP") == named[0]
    assert figures.controller_colour("sac") == figures.controller_colour("sac")
    assert figures.controller_colour("sac") not in named


def test_plot_episode(tmp_path):
    trace = synthetic_trace()
    trace["load_position"][100:110] = np.nan  # a gap
    path = figures.plot_episode(trace, "vi-ddp / circle / seed 0", tmp_path / "a" / "ep.png", [5.0])
    assert path == tmp_path / "a" / "ep.png"
    assert_png(path, (15, 8.2))


def test_plot_episode_flat_hover(tmp_path):
    """Perfect tracking at a fixed point: every panel flat, the phase plot a single point."""
    trace = synthetic_trace(steps=50, swing=0.0)
    n = len(trace["time"])
    for k in ("load_position", "load_reference_position", "load_estimate_position"):
        trace[k] = np.tile([1.0, 2.0, -20.0], (n, 1))
    for k in ("load_velocity", "load_reference_velocity"):
        trace[k] = np.zeros((n, 3))
    assert_png(figures.plot_episode(trace, "flat", tmp_path / "flat.png", [2.0]), (15, 8.2))


def test_plot_episode_short_missing_and_nan(tmp_path):
    short = {k: v[:3] for k, v in synthetic_trace().items()}  # ended after 2 steps
    del short["load_estimate_position"]
    assert_png(figures.plot_episode(short, "short", tmp_path / "short.png"))
    assert_png(figures.plot_episode(nan_trace(), "nan", tmp_path / "nan.png", (1.0,)))
    assert_png(figures.plot_episode({}, "empty", tmp_path / "empty.png"))
    one_row = {k: v[:1] for k, v in synthetic_trace().items()}
    assert_png(figures.plot_episode(one_row, "one", tmp_path / "one.png"))


def test_plot_maneuver_comparison(tmp_path):
    traces = {
        "vi-ddp": synthetic_trace(swing=1.0),
        "reference": synthetic_trace(swing=4.0, seed=1),
        "short": {k: v[:40] for k, v in synthetic_trace(seed=2).items()},
        "nan": nan_trace(),
    }
    path = figures.plot_maneuver_comparison(traces, "circle", tmp_path / "cmp.png", [10.0])
    assert_png(path, (13, 8.6))
    assert_png(figures.plot_maneuver_comparison({}, "circle", tmp_path / "none.png"))
    assert_png(figures.plot_maneuver_comparison({"nan": nan_trace()}, "hover", tmp_path / "n.png"))
    # the obstacle maneuvers' footprints in the ground track (a wall and poles)
    for name in ("waypoint_ridge", "slalom"):
        obstacles = make_maneuver(name).obstacles
        path = figures.plot_maneuver_comparison(
            traces, name, tmp_path / f"{name}.png", (), obstacles
        )
        assert_png(path, (13, 8.6))


def test_plot_compute_histograms(tmp_path):
    rng = np.random.default_rng(0)
    samples = {
        "vi-ddp": rng.lognormal(math.log(0.03), 0.3, 500),
        "reference": rng.lognormal(math.log(2e-5), 0.2, 500),
        "bad": np.array([np.nan, 0.0, -1.0]),
    }
    assert_png(figures.plot_compute_histograms(samples, tmp_path / "h.png"), (9, 5))
    assert_png(figures.plot_compute_histograms({}, tmp_path / "h0.png"))
    assert_png(figures.plot_compute_histograms({"x": np.array([])}, tmp_path / "h1.png"))


def test_plot_dt_study(tmp_path):
    points = [
        {
            "controller": c,
            "planner_dt": dt,
            "rmse_ft": r * dt * 10,
            "rmse_ft_sd": sd,
            "compute_mean_ms": 3.0 / dt,
            "compute_std_ms": 0.5 / dt,
        }
        for c, r in (("vi-ddp", 1.0), ("euler-ddp", 3.0))
        for dt, sd in ((0.05, 0.1), (0.1, math.nan), (0.2, 0.0))
    ]
    points.append(
        {
            "controller": "euler-ddp",
            "planner_dt": 0.4,
            "rmse_ft": math.nan,
            "rmse_ft_sd": math.nan,
            "compute_mean_ms": math.nan,
            "compute_std_ms": math.nan,
        }
    )
    assert_png(figures.plot_dt_study(points, tmp_path / "dt.png"), (12, 4.6))
    assert_png(figures.plot_dt_study([], tmp_path / "dt0.png"))
    assert_png(figures.plot_dt_study(points[-1:], tmp_path / "dt1.png"))
    many = [{**points[0], "planner_dt": dt} for dt in np.geomspace(0.01, 0.5, 12)]
    assert_png(figures.plot_dt_study(many, tmp_path / "dt12.png"))


def test_plot_learning_curve(tmp_path):
    steps = np.linspace(0.0, 6e5, 7)
    per_maneuver = [{"timesteps": s, "cost": {"hover": 5000 / (1 + s / 1e5), "circle": 900.0}}
                    for s in steps]  # fmt: skip
    path = figures.plot_learning_curve(per_maneuver, tmp_path / "lc.png", {"reference": 3000.0})
    assert_png(path, (8, 4.8))
    older = [{"timesteps": s, "mean_return": -5000 / (1 + s / 1e5)} for s in steps]  # one line
    assert_png(figures.plot_learning_curve(older, tmp_path / "lc2.png"))
    assert_png(figures.plot_learning_curve([], tmp_path / "lc0.png"))
    assert_png(figures.plot_learning_curve([], tmp_path / "lc1.png", {"reference": 1.0}))


@pytest.mark.parametrize(
    "summary",
    [
        {
            "hover": {"vi-ddp": (300.0, 50.0), "reference": (4e4, 5e4)},
            "circle": {"vi-ddp": (math.nan, math.nan), "ppo": (2e3, math.nan)},
        },
        {},
        {"hover": {"vi-ddp": (math.nan, 1.0)}},
    ],
)
def test_plot_cost_bars(tmp_path, summary):
    assert_png(figures.plot_cost_bars(summary, tmp_path / "bars.png", "episode cost (eq. 67)"))
