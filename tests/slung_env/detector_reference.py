"""The tests' reference for the detector: eq. 61's log S by brute force."""

from __future__ import annotations

import numpy as np
from scipy.special import log_ndtr

from slung_env._validation import gray_image
from slung_env.sensing.detector import diamond_offsets


def brute_force_log_score(image, r: int, mu: float, sigma: float) -> np.ndarray:
    """Reference log S of eq. 61 at every pixel, (rows, cols) float64, -inf where the diamond
    leaves the image. Plain numpy, one shifted add per diamond offset (small images)."""
    img = gray_image("image", image)
    offsets = diamond_offsets(r)
    logs = log_ndtr((img.astype(np.float64) - mu) / sigma)
    rows, cols = img.shape
    out = np.full((rows, cols), -np.inf)
    if rows < 2 * r + 1 or cols < 2 * r + 1:
        return out
    acc = np.zeros((rows - 2 * r, cols - 2 * r))
    for i, j in offsets:
        acc += logs[r + i : rows - r + i, r + j : cols - r + j]
    out[r : rows - r, r : cols - r] = acc
    return out
