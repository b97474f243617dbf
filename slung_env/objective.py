"""The objective every controller is scored on: the running cost of the paper's eq. 67.

    l = e_q' W_q e_q + e_v' W_v e_v + e_u' W_u e_u,  e_q = q - q_ref, e_v = qdot - qdot_ref,
    e_u = u - u_trim,

with diagonal weights on q = [vehicle, load] positions, their velocities and the force on
the vehicle. The planners minimize it (planners.cost.tracking_problem) and the environment's
reward is minus it on the true state, so learners and planners share one objective.

Units of the weights. The paper states its weights (Sec. 6.1) without units and works in feet
and pounds. `TrackingWeights.paper("feet_pounds")`, the default, reads them in those units and
converts to SI (positions and velocities in ft, forces in lbf), so that costs equal the
paper's numbers; `TrackingWeights.paper("si_literal")` takes the numbers as SI (docs/guidance.md
has the closed-loop comparison that chose the default).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from slung_env.units import FT, LBF

WeightUnits = Literal["feet_pounds", "si_literal"]
_PAPER = {  # Sec. 6.1
    "position": (0.5, 0.5, 0.5, 3.0, 3.0, 3.0),  # w_q: vehicle x, y, z, then load x, y, z
    "velocity": (0.5, 0.5, 0.5, 3.0, 3.0, 3.0),  # w_v
    "control": (1.0, 1.0, 1.0),  # w_u
    "terminal": (0.5, 0.5, 0.5, 2.0, 2.0, 2.0),  # w_f
}


@dataclass(frozen=True)
class TrackingWeights:
    """Diagonal weights of eq. 67 in SI.

    position, terminal : (nq,) [1/m^2]; velocity : (nq,) [s^2/m^2]; control : (nu,) [1/N^2]
    (for the slung model nq = 6, vehicle then load, and nu = 3).
    """

    position: tuple[float, ...]
    velocity: tuple[float, ...]
    control: tuple[float, ...]
    terminal: tuple[float, ...]

    def __post_init__(self) -> None:
        for name in ("position", "velocity", "control", "terminal"):
            w = np.asarray(getattr(self, name), dtype=np.float64)
            if w.ndim != 1 or w.size == 0 or not np.all(np.isfinite(w)) or np.any(w < 0):
                raise ValueError(f"{name}: weights must be a 1-D sequence of finite values >= 0")
        if np.any(np.asarray(self.control) <= 0):
            raise ValueError("control: weights must be > 0 (w_u > 0 in eq. 67)")

    @classmethod
    def paper(cls, units: WeightUnits = "feet_pounds") -> TrackingWeights:
        """The weights of Sec. 6.1, read in the given units and converted to SI."""
        if units == "feet_pounds":
            length, force = 1.0 / FT**2, 1.0 / LBF**2
        elif units == "si_literal":
            length, force = 1.0, 1.0
        else:
            raise ValueError(f"units: must be 'feet_pounds' or 'si_literal', got {units!r}")
        return cls(
            position=tuple(w * length for w in _PAPER["position"]),
            velocity=tuple(w * length for w in _PAPER["velocity"]),
            control=tuple(w * force for w in _PAPER["control"]),
            terminal=tuple(w * length for w in _PAPER["terminal"]),
        )


def running_cost_terms(
    weights: TrackingWeights, position_error, velocity_error, control_error
) -> dict[str, np.ndarray]:
    """The three running terms of eq. 67 per sample, before the factor dt.

    position_error, velocity_error : (K, nq) [m], [m/s]; control_error : (K, nu) [N].
    Returns {"position", "velocity", "control"}: arrays (K,), e' W e each.
    """
    return {
        "position": np.sum(np.square(position_error) * np.asarray(weights.position), axis=-1),
        "velocity": np.sum(np.square(velocity_error) * np.asarray(weights.velocity), axis=-1),
        "control": np.sum(np.square(control_error) * np.asarray(weights.control), axis=-1),
    }
