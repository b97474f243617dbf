"""The command limits: the saturation kernel against a reference, the vertical limit flown, and
the env, its batch and the Task agreeing on them."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slung_env.env import SlungLoadEnv
from slung_env.sim.command_limits import DEFAULT_COMMAND_LIMITS, CommandLimits, command_limits
from slung_env.sim.vehicle import GRAVITY, VehicleParams
from slung_env.vector_env import SlungLoadVectorEnv

LIMITS = DEFAULT_COMMAND_LIMITS
BOUND = 1e4  # [m] the env's position box


def _reference(action):
    """The module docstring's rule, written out with numpy: command (9,), limits hit."""
    p, v, a = action[:3].copy(), action[3:6].copy(), action[6:].copy()
    hit = 0
    if np.linalg.norm(v) > LIMITS.speed:
        v *= LIMITS.speed / np.linalg.norm(v)
        hit += 1
    if np.linalg.norm(a[:2]) > LIMITS.horizontal_acceleration:
        a[:2] *= LIMITS.horizontal_acceleration / np.linalg.norm(a[:2])
        hit += 1
    if abs(a[2]) > LIMITS.vertical_acceleration:
        a[2] = np.sign(a[2]) * LIMITS.vertical_acceleration
        hit += 1
    return np.concatenate([np.clip(p, -BOUND, BOUND), v, a]), hit


@settings(max_examples=300, deadline=None, derandomize=True)
@given(
    st.lists(
        st.floats(-1e6, 1e6, allow_subnormal=False) | st.floats(-10.0, 10.0, allow_subnormal=False),
        min_size=9,
        max_size=9,
    )
)
def test_saturation_equals_the_written_out_rule(entries):
    action = np.array(entries)
    command, hit = LIMITS.saturate(action, BOUND)
    expected, expected_hit = _reference(action)
    assert hit == expected_hit
    np.testing.assert_allclose(command, expected, rtol=1e-14, atol=1e-300)
    # inside the limits (to round-off of the scaling), the direction kept
    assert np.linalg.norm(command[3:6]) <= LIMITS.speed * (1 + 1e-15)
    assert np.linalg.norm(command[6:8]) <= LIMITS.horizontal_acceleration * (1 + 1e-15)
    assert abs(command[8]) <= LIMITS.vertical_acceleration
    assert np.all(np.sign(command[3:]) == np.sign(action[3:]))
    if hit == 0:
        np.testing.assert_array_equal(command[3:], action[3:])


def test_the_limits_are_the_flight_controllers_and_the_thrust_margin():
    vehicle = VehicleParams()
    limits = command_limits()
    assert limits.speed == 5.0
    assert limits.horizontal_acceleration == pytest.approx(GRAVITY * math.tan(math.radians(25)))
    # 94 kg of thrust over 64 kg + 3.81 kg + the line (0.40 kg)
    carried = 64.0 + 3.810 + 0.40
    assert limits.vertical_acceleration == pytest.approx(
        vehicle.max_thrust / carried - GRAVITY, abs=0.01
    )
    heavier = command_limits(vehicle=VehicleParams(mass=80.0))
    assert heavier.vertical_acceleration < limits.vertical_acceleration
    with pytest.raises(ValueError, match=r"vertical_acceleration: must be a finite number > 0"):
        CommandLimits(5.0, 4.0, -1.0)


def test_a_huge_vertical_command_is_cut_and_counted():
    # Before the vertical limit a -1e6 m/s^2 command climbed at 22 m/s, saturated = 0.
    env = SlungLoadEnv("hover", observation_mode="true")
    obs, info = env.reset(seed=0)
    assert info["task"].command_limits == env.command_limits == LIMITS
    hold = np.concatenate([obs["vehicle_position"], np.zeros(5), [-1e6]])
    climb = []
    for _ in range(30):
        obs, _, terminated, _, info = env.step(hold)
        assert info["saturated"] == 1 and not terminated
        climb.append(-obs["vehicle_velocity"][2])
    # 3 s at 3.72 m/s^2 against the position hold: well under the 22 m/s of the unlimited case
    assert 0.0 < max(climb) < 3 * LIMITS.vertical_acceleration
    _, _, _, _, info = env.step(np.array([0, 0, -34.0, 50, 0, 0, 30, 0, -30]))
    assert info["saturated"] == 3


def test_the_batch_saturates_and_counts_like_the_single_env():
    n, steps = 3, 12
    batch = SlungLoadVectorEnv(n, maneuver="hover", observation_mode="true")
    singles = [SlungLoadEnv("hover", observation_mode="true") for _ in range(n)]
    obs_b, _ = batch.reset(seed=5)
    obs_s = [e.reset(seed=5 + i)[0] for i, e in enumerate(singles)]
    rng = np.random.default_rng(0)
    for _ in range(steps):
        actions = np.concatenate(
            [obs_b["vehicle_position"], rng.normal(0, 4, (n, 3)), rng.normal(0, 4, (n, 3))], 1
        )
        obs_b, _, _, _, info_b = batch.step(actions)
        for i, env in enumerate(singles):
            obs_s[i], _, _, _, info = env.step(actions[i])
            assert info_b["saturated"][i] == info["saturated"]
            np.testing.assert_allclose(
                obs_b["vehicle_position"][i], obs_s[i]["vehicle_position"], rtol=1e-12
            )
    assert set(np.unique(info_b["saturated"])) <= {0, 1, 2, 3}
