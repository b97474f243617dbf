"""A first wind estimate from the flight controller's disturbance observer.

A helicopter hovering in a steady wind holds its own drag and the line's pull with its
thrust; its flight controller's disturbance observer (slung_env.sim.flight_controller, the
stand-in for the paper's adaptive element) then holds that force per unit mass, d_hat. At the
start of an episode, before the camera has shown the load's lean for long enough to tell it
from a swing, d_hat gives the wind:

    M d_hat_xy = D_vehicle(w) + F_line(w),   D_vehicle,i = 1/2 rho (C_D S)_i |w_i| w_i
    (per body axis, level), F_line = c_pull |w| w,

c_pull the bucket's and the whole line's horizontal drag (the line's pull at the hook carries
all of it). Solved by Newton in the two horizontal components. It is a prior for the load
filter's wind states, with its own sigma (`WIND_PRIOR_SIGMA`), not a measurement: the level
attitude and the lumped line make it approximate.
"""

from __future__ import annotations

import numpy as np

from slung_env.sim.cable import CableParams
from slung_env.sim.load import AIR_DENSITY, LoadParams
from slung_env.sim.vehicle import VehicleParams

# [m/s] 1 sigma of the prior per axis; E: the level-attitude, lumped-line inversion errs by
# a few percent of the wind, and the vehicle's drag areas are estimates (docs/parameters.md)
WIND_PRIOR_SIGMA = 1.0


def line_pull_drag(load: LoadParams | None = None, cable: CableParams | None = None) -> float:
    """c_pull [kg/m]: the bucket's and the whole line's cross-flow drag, F = c |w| w."""
    load = LoadParams() if load is None else load
    cable = CableParams() if cable is None else cable
    bucket = 0.5 * AIR_DENSITY * load.cross_drag_coefficient * load.diameter * load.height
    return float(
        bucket + 0.5 * AIR_DENSITY * cable.drag_coefficient * cable.diameter * cable.length
    )


def wind_from_disturbance(
    d_hat, vehicle: VehicleParams, c_pull: float, iterations: int = 30
) -> np.ndarray:
    """w (2,) [m/s] NED horizontal from the observer's d_hat (3,) [m/s^2] NED (module
    docstring); zeros if d_hat is not finite."""
    d = np.asarray(d_hat, dtype=np.float64)
    if d.shape != (3,) or not np.all(np.isfinite(d)):
        return np.zeros(2)
    target = vehicle.mass * d[:2]
    areas = 0.5 * vehicle.air_density * np.asarray(vehicle.drag_area, dtype=np.float64)[:2]
    # start from the vehicle's drag alone, axis by axis
    w = np.sign(target) * np.sqrt(np.abs(target) / (areas + c_pull))
    for _ in range(iterations):
        speed = np.hypot(w[0], w[1])
        force = areas * np.abs(w) * w + c_pull * speed * w
        jac = np.diag(2.0 * areas * np.abs(w)) + c_pull * (
            speed * np.eye(2) + (np.outer(w, w) / speed if speed > 0 else 0.0)
        )
        try:
            step = np.linalg.solve(jac, force - target)
        except np.linalg.LinAlgError:
            break
        w = w - step
        if np.max(np.abs(step)) < 1e-12 * (1.0 + np.max(np.abs(w))):
            break
    return w
