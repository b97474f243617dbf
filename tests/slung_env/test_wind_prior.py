"""The first wind estimate from the flight controller's disturbance observer."""

from __future__ import annotations

import numpy as np
import pytest

from slung_env.env import SlungLoadEnv
from slung_env.sensing.wind_prior import line_pull_drag, wind_from_disturbance
from slung_env.sim.vehicle import VehicleParams
from slung_env.sim.wind import WindParams
from slung_env.sim.world import World, WorldParams


@pytest.mark.parametrize("speed, direction", [(5.0, 0.0), (8.0, np.pi / 2), (3.0, 2.5)])
def test_the_observer_at_a_windy_reset_gives_back_the_steady_wind(speed, direction):
    world = World(WorldParams(wind=WindParams(speed=speed, direction=direction)))
    world.reset(np.array([0.0, 0.0, -20.0]))
    p = world.params
    w = wind_from_disturbance(
        world.disturbance_estimate(), p.vehicle, line_pull_drag(p.load, p.cable)
    )
    # the reset's observer holds the tilted vehicle's drag, the inversion takes it level:
    # measured within 0.1 % of the wind (the prior's sigma is 1 m/s)
    expected = speed * np.array([np.cos(direction), np.sin(direction)])
    np.testing.assert_allclose(w, expected, rtol=0, atol=5e-3 * speed)


def test_calm_air_and_bad_input_give_no_wind():
    world = World(WorldParams())
    world.reset(np.array([0.0, 0.0, -20.0]))
    c = line_pull_drag()
    np.testing.assert_array_equal(
        wind_from_disturbance(world.disturbance_estimate(), VehicleParams(), c), 0.0
    )
    np.testing.assert_array_equal(
        wind_from_disturbance([np.nan, 0.0, 0.0], VehicleParams(), c), 0.0
    )


def test_the_first_observation_carries_the_prior_not_the_truth():
    env = SlungLoadEnv("hover", observation_mode="synthetic", wind_speed=5.0, turbulence="light")
    obs, _ = env.reset(seed=3)
    # the prior comes from the observer's steady state (the steady wind), not the gust
    assert obs["wind_estimate"][0] == pytest.approx(5.0, abs=0.05)
    assert abs(obs["wind_estimate"][1]) < 0.05 and obs["wind_estimate"][2] == 0.0
