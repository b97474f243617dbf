"""The trajectory command's limits: what the flight controller can fly, in one place.

The environment saturates every command to these limits and counts each one hit
(`info["saturated"]`, 0-3); the planners know them from the `Task` and plan inside them.

- speed [m/s]: |v_cmd| <= `FlightControllerParams.max_speed` (the whole velocity, scaled);
- horizontal acceleration [m/s^2]: |a_cmd,NE| <= g tan(max_tilt), the acceleration the tilt
  limit leaves in level flight (scaled along its direction);
- vertical acceleration [m/s^2]: |a_cmd,D| <= the thrust margin over the vehicle, the bucket
  and the line, max_thrust / (M + m + m_line) - g = 3.72 m/s^2 with the defaults (clipped).
  Both ways: downward the rotor could do more, but the same limit keeps the collective far from
  flat pitch (the thrust stays >= 0.62 of the weight) and the planners' box symmetric.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from slung_env._validation import positive
from slung_env.sim.cable import CableParams
from slung_env.sim.flight_controller import FlightControllerParams
from slung_env.sim.load import LoadParams
from slung_env.sim.vehicle import GRAVITY, VehicleParams

__all__ = ["DEFAULT_COMMAND_LIMITS", "CommandLimits", "command_limits", "saturate_command"]


@dataclass(frozen=True)
class CommandLimits:
    """Limits on the command's velocity and acceleration (module docstring); each > 0."""

    speed: float  # [m/s]
    horizontal_acceleration: float  # [m/s^2]
    vertical_acceleration: float  # [m/s^2]

    def __post_init__(self) -> None:
        for name, unit in (
            ("speed", "[m/s]"),
            ("horizontal_acceleration", "[m/s^2]"),
            ("vertical_acceleration", "[m/s^2]"),
        ):
            object.__setattr__(self, name, positive(name, getattr(self, name), unit))

    def saturate(self, action: np.ndarray, position_bound: float) -> tuple[np.ndarray, int]:
        """The command (9,) saturated as the module docstring says, and how many limits hit."""
        command = np.empty(9)
        hit = saturate_command(
            np.ascontiguousarray(action, dtype=np.float64),
            command,
            self.speed,
            self.horizontal_acceleration,
            self.vertical_acceleration,
            float(position_bound),
        )
        return command, hit


def command_limits(
    vehicle: VehicleParams | None = None,
    controller: FlightControllerParams | None = None,
    load: LoadParams | None = None,
    cable: CableParams | None = None,
    gravity: float = GRAVITY,
) -> CommandLimits:
    """The limits (module docstring) of these parts, the defaults where None; gravity [m/s^2]."""
    vehicle = VehicleParams() if vehicle is None else vehicle
    fc = FlightControllerParams() if controller is None else controller
    load = LoadParams() if load is None else load
    cable = CableParams() if cable is None else cable
    carried = vehicle.mass + load.mass + cable.mass
    return CommandLimits(
        speed=fc.max_speed,
        horizontal_acceleration=gravity * math.tan(fc.max_tilt),
        vertical_acceleration=vehicle.max_thrust / carried - gravity,
    )


@njit(cache=True)
def saturate_command(action, command, speed, horizontal, vertical, position_bound):
    """Write the saturated command (9,) of action (9,) [p, v, a]; return the limits hit (0-3).

    The position is clipped to +-position_bound [m] (not counted: a bound far beyond any
    maneuver that keeps the arithmetic finite).
    """
    hit = 0
    for j in range(9):
        command[j] = action[j]
    v_norm = math.sqrt(action[3] * action[3] + action[4] * action[4] + action[5] * action[5])
    if v_norm > speed:
        for j in range(3, 6):
            command[j] = action[j] * (speed / v_norm)
        hit += 1
    a_norm = math.sqrt(action[6] * action[6] + action[7] * action[7])
    if a_norm > horizontal:
        for j in range(6, 8):
            command[j] = action[j] * (horizontal / a_norm)
        hit += 1
    if abs(action[8]) > vertical:
        command[8] = math.copysign(vertical, action[8])
        hit += 1
    for j in range(3):
        command[j] = min(max(action[j], -position_bound), position_bound)
    return hit


DEFAULT_COMMAND_LIMITS = command_limits()  # with the default vehicle, controller, bucket, line
