"""The horizontal drag of the bucket and its line lumped at the load: one coefficient.

The guidance model (two point masses) and the wind estimator (a pendulum) have no line of
their own, so they carry its drag at the load as a force with the same swing moment about the
hook. In a uniform cross-flow the line's drag per unit length f is uniform, its moment about
the hook is f L^2 / 2, the moment of f L / 2 at the load: half the line's drag. So

    F = c |r| r,   r = (wind - load velocity) horizontal (2,) [m/s],
    c = 1/2 rho (C_c D H)_bucket + 1/2 (1/2 rho C_D D L)_line   [kg/m]

(horizontal only: the line and the bucket's axis hang near vertical, so this is their
cross-flow; their vertical drag is small at the climb rates flown). With the defaults
c = 0.0257 + 0.0330 = 0.0587 kg/m: 1.5 N at 5 m/s, a 2.2 degree lean of the 3.8 kg load.
The vehicle's own drag needs no model here: its flight controller's disturbance observer
cancels it (slung_env.sim.flight_controller).
"""

from __future__ import annotations

from slung_env.sim.cable import CableParams
from slung_env.sim.load import AIR_DENSITY, LoadParams


def lumped_load_drag(load: LoadParams | None = None, cable: CableParams | None = None) -> float:
    """c [kg/m] of the module docstring for `load` and `cable` (the defaults if None)."""
    load = LoadParams() if load is None else load
    cable = CableParams() if cable is None else cable
    bucket = 0.5 * AIR_DENSITY * load.cross_drag_coefficient * load.diameter * load.height
    line = 0.5 * AIR_DENSITY * cable.drag_coefficient * cable.diameter * cable.length
    return float(bucket + 0.5 * line)


LOAD_DRAG = lumped_load_drag()  # [kg/m] with the default bucket and line
