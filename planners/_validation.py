"""Input checks shared by the planners: every error names the argument and what is allowed."""

from __future__ import annotations

import numpy as np


def as_vector(name: str, value, size: int) -> np.ndarray:
    """Return `value` as a finite float64 array of shape (size,), or raise ValueError naming it."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (size,):
        raise ValueError(f"{name}: expected shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {arr}")
    return arr


def as_array(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    """Return `value` as a finite float64 array of exactly `shape`, else raise ValueError."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name}: must be finite, first non-finite entry at index {tuple(bad)}")
    return arr


def positive(name: str, value: float) -> float:
    """Return `value` as a float if it is finite and > 0, else raise ValueError naming it."""
    v = float(value)
    if not (np.isfinite(v) and v > 0.0):
        raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
    return v


def in_closed_interval(name: str, value: float, low: float, high: float) -> float:
    """Return `value` as a float if low <= value <= high, else raise ValueError naming it."""
    v = float(value)
    if not (np.isfinite(v) and low <= v <= high):
        raise ValueError(f"{name}: must lie in [{low}, {high}], got {value!r}")
    return v
