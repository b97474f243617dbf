"""Compiled rigid-body helpers: unit quaternions (w, x, y, z), body -> NED."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def quat_to_matrix(q, R):
    """Write R (3, 3) = rotation of the quaternion q (4,), normalized first (v_ned = R v_body)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    n = np.sqrt(w * w + x * x + y * y + z * z)
    if n > 0.0:
        w, x, y, z = w / n, x / n, y / n, z / n
    R[0, 0] = 1 - 2 * (y * y + z * z)
    R[0, 1] = 2 * (x * y - w * z)
    R[0, 2] = 2 * (x * z + w * y)
    R[1, 0] = 2 * (x * y + w * z)
    R[1, 1] = 1 - 2 * (x * x + z * z)
    R[1, 2] = 2 * (y * z - w * x)
    R[2, 0] = 2 * (x * z - w * y)
    R[2, 1] = 2 * (y * z + w * x)
    R[2, 2] = 1 - 2 * (x * x + y * y)


@njit(cache=True)
def rotate_quaternion(q, w0, w1, w2, dt):
    """q <- q (x) exp(omega dt / 2) for body rates omega [rad/s], exactly, then normalized."""
    rate = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    angle = rate * dt
    if angle > 1e-12:
        s = np.sin(0.5 * angle) / rate
        c = np.cos(0.5 * angle)
    else:
        s = 0.5 * dt
        c = 1.0
    r0, r1, r2, r3 = c, s * w0, s * w1, s * w2
    a, b, cc, d = q[0], q[1], q[2], q[3]
    q[0] = a * r0 - b * r1 - cc * r2 - d * r3
    q[1] = a * r1 + b * r0 + cc * r3 - d * r2
    q[2] = a * r2 - b * r3 + cc * r0 + d * r1
    q[3] = a * r3 + b * r2 - cc * r1 + d * r0
    norm = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] /= norm
