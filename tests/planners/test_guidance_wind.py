"""Guidance in wind: the planners plan with the load's drag in the observed air velocity.

On the guidance model as a plant (planners.model_loop) with the lumped load drag in a steady
wind, a planner that knows the wind must settle near where eq. 67 says: the line leans by
tan(theta) = F / (m g), F = c w^2, so load and vehicle cannot both be on their references, and
the static optimum splits the lean delta = L sin(theta) between them in the ratio of their
weights.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from planners.guidance import WIND_BOUND, EulerDDPGuidance, VIDDPGuidance
from planners.model_loop import run_on_model
from planners.systems import SlungLoadPointMass
from slung_env.closed_loop import observation
from slung_env.maneuvers import Task, make_maneuver
from slung_env.observation import WIND_ESTIMATE
from slung_env.sim.lumped_drag import LOAD_DRAG

WIND = 5.0  # [m/s] towards north
STILL_HOVER = make_maneuver("hover", kicks=())
SYSTEM = SlungLoadPointMass(load_drag=LOAD_DRAG, air_velocity=(WIND, 0.0))


def lean(system: SlungLoadPointMass, speed: float) -> float:
    """delta [m]: how far downwind of the hook a load at rest hangs in `speed` [m/s]."""
    theta = np.arctan2(system.load_drag * speed**2, system.load_mass * system.gravity)
    return system.cable_length * np.sin(theta)


def split(weights) -> float:
    """The load's share of the lean at the static optimum of eq. 67's running x terms,
    w_v / (w_v + w_l): the vehicle stands upwind, the load downwind of their references."""
    wv, wl = weights.position[0], weights.position[3]
    return wv / (wv + wl)


@pytest.fixture(scope="module")
def windy_hovers():
    runs = {}
    for name, controller in (
        ("vi", VIDDPGuidance()),
        ("euler", EulerDDPGuidance()),
        ("vi-still-air", VIDDPGuidance(wind_model=False)),
    ):
        runs[name] = run_on_model(controller, STILL_HOVER, system=SYSTEM, duration=60.0)
    return runs


def steady_error(trace) -> np.ndarray:
    """The mean load position error (3,) [m] over the last 15 s."""
    return trace.load_error[trace.window(45.0, 60.0)].mean(axis=0)


@pytest.mark.parametrize("name", ["vi", "euler"])
def test_a_planner_that_knows_the_wind_holds_the_load_near_eq67s_static_optimum(windy_hovers, name):
    controller = VIDDPGuidance()
    delta = lean(SYSTEM, WIND)  # 0.551 m
    optimum = split(controller.weights) * delta  # 0.0786
    error = steady_error(windy_hovers[name])
    # A receding horizon's fixed point is not quite the static optimum: the plan's last
    # seconds ease the upwind pull, whose cost falls beyond the horizon, and that end effect
    # holds the first knots 12-15 % short of it (measured 0.069 m VI, 0.067 m Euler,
    # stationary over the plan's first 6 s). The band: the end effect's side only.
    assert 0.8 * optimum <= error[0] <= optimum, (error, optimum)
    assert abs(error[1]) < 1e-6  # nothing across the wind
    # a steady state: the load stays put
    w = windy_hovers[name].window(45.0, 60.0)
    assert np.ptp(windy_hovers[name].load_error[w, 0]) < 1e-3


def test_both_discretizations_settle_at_the_same_point(windy_hovers):
    vi, euler = steady_error(windy_hovers["vi"]), steady_error(windy_hovers["euler"])
    # the same static physics; the plans' end effects differ (measured 0.0690 against 0.0665 m)
    assert abs(vi[0] - euler[0]) < 5e-3


def test_without_the_wind_model_the_load_hangs_downwind(windy_hovers):
    with_model = steady_error(windy_hovers["vi"])[0]
    without = steady_error(windy_hovers["vi-still-air"])[0]
    # without the model the plan sees a load it believes swings and lets it hang downwind:
    # measured 1.2 m, against 0.069 m with it
    assert without > 10.0 * with_model, (without, with_model)


def obs_with_wind(wind) -> dict:
    """An error-free observation of a load hanging at rest, with `wind` as the estimate."""
    obs = observation(
        SimpleNamespace(
            time=0.0,
            vehicle_position=np.array([0.0, 0.0, -34.0]),
            vehicle_velocity=np.zeros(3),
            vehicle_acceleration=np.zeros(3),
            vehicle_attitude=np.array([1.0, 0.0, 0.0, 0.0]),
            load_position=np.array([0.0, 0.0, -34.0 + 14.021]),
            load_velocity=np.zeros(3),
        )
    )
    if wind is not None:
        obs[WIND_ESTIMATE] = np.asarray(wind, dtype=np.float64)
    return obs


@pytest.mark.parametrize(
    "wind, ok, used, words",
    [
        ((3.0, -2.0, 0.0), True, [3.0, -2.0], ""),
        ((np.nan, 0.0, 0.0), False, [0.0, 0.0], "not a finite"),
        ((WIND_BOUND + 1.0, 0.0, 0.0), False, [0.0, 0.0], "beyond"),
        ((1.0, 2.0), False, [0.0, 0.0], "not a finite (3,)"),
        (None, False, [0.0, 0.0], "not in the observation"),
    ],
)
def test_the_wind_estimate_is_planned_on_only_when_fit(wind, ok, used, words):
    controller = VIDDPGuidance(horizon=2.0)
    task = Task.from_maneuver(make_maneuver("hover"))
    obs = obs_with_wind(wind)
    controller.reset(task, obs, {})
    controller.act(obs, {})
    d = controller.diagnostics
    assert d["wind_ok"] is ok and d["wind_used"] == used
    assert words in d["wind_message"]
    assert controller.system.air_velocity == tuple(used)
    assert controller.system.load_drag == task.load_drag
    assert d["plan_ok"]  # an unfit wind estimate is planned around, not a failed cycle


def test_wind_model_off_plans_without_aerodynamics():
    controller = VIDDPGuidance(horizon=2.0, wind_model=False)
    task = Task.from_maneuver(make_maneuver("hover"))
    obs = obs_with_wind((5.0, 0.0, 0.0))
    controller.reset(task, obs, {})
    controller.act(obs, {})
    assert controller.system.load_drag == 0.0 and controller.system.air_velocity == (0.0, 0.0)
    assert "wind_ok" not in controller.diagnostics
    with pytest.raises(ValueError, match="wind_model"):
        VIDDPGuidance(wind_model="yes")
