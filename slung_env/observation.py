"""Names and layouts of what controllers read and write (docs/design.md#contracts).

The environment's observation is a dict; these are the entries every controller may rely on
(all float64 unless the environment documents otherwise). The truth never appears here.

| key | shape | unit | meaning |
|---|---|---|---|
| `time` | (1,) | s | time since the start of the episode |
| `vehicle_position` | (3,) | m | navigation solution: vehicle centre of mass, NED |
| `vehicle_velocity` | (3,) | m/s | navigation solution, NED |
| `vehicle_acceleration` | (3,) | m/s^2 | navigation solution, NED |
| `vehicle_attitude` | (4,) | - | unit quaternion body (FRD) -> NED, scalar first |
| `load_position` | (3,) | m | load estimate, NED |
| `load_velocity` | (3,) | m/s | load estimate, NED |
| `wind_estimate` | (3,) | m/s | estimated air velocity at the load, NED; horizontal (z = 0) |

`wind_estimate` is the load estimator's (sensing.load_estimator), from the load's drag; in the
"true" observation mode the world's own air velocity.

The action is the vehicle trajectory command that the flight controller tracks (Fig. 7):
`[position (3), velocity (3), acceleration (3)]` of the vehicle's centre of mass, NED, SI,
valid at the observation's time; the flight controller holds it over the guidance period,
extrapolating the position with the commanded velocity and acceleration.
"""

from __future__ import annotations

import numpy as np

TIME = "time"
VEHICLE_POSITION = "vehicle_position"
VEHICLE_VELOCITY = "vehicle_velocity"
VEHICLE_ACCELERATION = "vehicle_acceleration"
VEHICLE_ATTITUDE = "vehicle_attitude"
LOAD_POSITION = "load_position"
LOAD_VELOCITY = "load_velocity"
WIND_ESTIMATE = "wind_estimate"

ACTION_SIZE = 9  # commanded position, velocity, acceleration of the vehicle


def make_action(position, velocity, acceleration) -> np.ndarray:
    """The (9,) command from three (3,) vectors [m, m/s, m/s^2]."""
    return np.concatenate([position, velocity, acceleration]).astype(np.float64)


def split_action(action) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position, velocity, acceleration), each (3,), of a (9,) command.

    Raises ValueError naming the entry when the command has the wrong shape or a
    non-finite entry.
    """
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (ACTION_SIZE,):
        raise ValueError(f"action: expected shape ({ACTION_SIZE},), got {a.shape}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        part = ("position", "velocity", "acceleration")[bad[0] // 3]
        raise ValueError(f"action: commanded {part}[{bad[0] % 3}] is not finite ({a[bad[0]]})")
    return a[:3], a[3:6], a[6:]
