"""Frames: NED inertial, FRD body; unit quaternions scalar first (docs/layout.md, Conventions)."""

from __future__ import annotations

import numpy as np


def quaternion_to_matrix(q) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion q = (w, x, y, z) : (4,).

    For the attitude quaternion (body -> NED) it maps body-frame vectors to NED:
    v_ned = R @ v_body. The quaternion is normalized first; a zero or non-finite one raises.
    """
    q = np.asarray(q, dtype=np.float64)
    norm = float(np.linalg.norm(q)) if q.shape == (4,) else 0.0
    if not (np.isfinite(norm) and norm > 0.0):
        raise ValueError(f"quaternion: expected a finite nonzero (4,) array, got {q!r}")
    w, x, y, z = q / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
