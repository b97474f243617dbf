"""Traces with the columns of `slung_env.evaluation.trace` and a known answer."""

from __future__ import annotations

import numpy as np

from slung_env.evaluation.trace import STATE_COLUMNS, STEP_COLUMNS

PERIOD = 0.1  # [s]
LINE = 14.0  # [m] hook -> load
WEIGHT = 665.0  # [N] the trim force of these traces


def synthetic_trace(error_x, duration: float = 60.0, reference=None) -> dict[str, np.ndarray]:
    """A hover at the origin (20 m up) whose load is off its reference by error_x(t) in x.

    error_x : callable t (K+1,) -> (K+1,) [m]; reference : callable t -> (K+1, 3) or None.
    Everything else is exact: estimate = truth, thrust = trim, no slack, zero cost terms, no
    obstacles (clearance inf).
    """
    t = np.arange(round(duration / PERIOD) + 1) * PERIOD
    k = t.size
    cols = {name: np.zeros((k, *shape)) for name, shape in STATE_COLUMNS.items()}
    cols.update({name: np.zeros((k - 1, *shape)) for name, shape in STEP_COLUMNS.items()})
    ref = np.tile([0.0, 0.0, -20.0], (k, 1)) if reference is None else reference(t)
    load = ref.copy()
    load[:, 0] += error_x(t)
    cols["time"] = t
    cols["load_reference_position"] = ref
    cols["load_reference_velocity"] = np.gradient(ref, PERIOD, axis=0)
    cols["load_position"] = load
    cols["load_velocity"] = np.gradient(load, PERIOD, axis=0)
    cols["load_estimate_position"] = load.copy()
    cols["load_estimate_velocity"] = cols["load_velocity"].copy()
    cols["hook_position"] = ref - [0.0, 0.0, LINE]
    cols["vehicle_position"] = cols["hook_position"] - [0.0, 0.0, 0.2]
    cols["vehicle_reference_position"] = cols["vehicle_position"].copy()
    cols["vehicle_force"] = np.tile([0.0, 0.0, -WEIGHT], (k, 1))
    cols["hook_tension"] = np.full(k, 40.0)
    cols["slack"] = np.zeros(k, bool)
    cols["compute_time"] = np.full(k - 1, 1e-3)
    cols["saturated"] = np.zeros(k - 1, np.int64)
    cols["clearance"] = np.full(k - 1, np.inf)
    return cols
