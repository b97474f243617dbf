"""Input checks shared by slung_env: every error names the field and what is allowed.

A number is a real scalar: int, float or a numpy integer or floating scalar, never a bool or a
string. Scalar checks return it as a float; array checks return a new float64 array.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from slung_env.frames import quaternion_to_matrix

_ROTATION_TOL = 1e-6  # orthonormality tolerance of a rotation matrix given as input


def _as_float(value: Any) -> float:
    """float(value) for a real scalar (not a bool), NaN otherwise (fails every check)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        return math.nan
    return float(value)


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


# ------------------------------------------------------------------------------- scalars


def finite(name: str, value: Any, unit: str = "") -> float:
    """`value` as a finite float, else ValueError naming `name` (and the unit, e.g. "[m]")."""
    v = _as_float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be a finite number{_unit(unit)}, got {value!r}")
    return v


def positive(name: str, value: Any, unit: str = "") -> float:
    """`value` as a finite float > 0, else ValueError naming `name`."""
    v = _as_float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name}: must be a finite number > 0{_unit(unit)}, got {value!r}")
    return v


def nonnegative(name: str, value: Any, unit: str = "") -> float:
    """`value` as a finite float >= 0, else ValueError naming `name`."""
    v = _as_float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"{name}: must be a finite number >= 0{_unit(unit)}, got {value!r}")
    return v


def in_interval(
    name: str, value: Any, low: float, high: float = math.inf, *, open_low: bool = False
) -> float:
    """`value` as a finite float in [low, high] ((low, high] when open_low), else ValueError."""
    v = _as_float(value)
    if not (math.isfinite(v) and (v > low if open_low else v >= low) and v <= high):
        bracket = "(" if open_low else "["
        raise ValueError(f"{name}: must lie in {bracket}{low}, {high}], got {value!r}")
    return v


def gray_level(name: str, value: Any) -> float:
    """`value` as a float in [0, 255] (an 8-bit gray level), else ValueError."""
    v = _as_float(value)
    if not 0.0 <= v <= 255.0:
        raise ValueError(f"{name}: must be a gray level in [0, 255], got {value!r}")
    return v


def integer(name: str, value: Any, minimum: int = 1) -> int:
    """`value` as an int >= minimum (a Python or numpy integer, not a bool), else ValueError."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"{name}: must be an integer >= {minimum}, got {value!r}")
    return int(value)


_positive, _nonnegative = positive, nonnegative  # require_fields' keywords shadow the names


def require_fields(
    obj: Any, *, positive: tuple[str, ...] = (), nonnegative: tuple[str, ...] = ()
) -> None:
    """Raise ValueError naming the first field of `obj` that is not finite and > 0 (positive)
    or >= 0 (nonnegative)."""
    for name in positive:
        _positive(name, getattr(obj, name))
    for name in nonnegative:
        _nonnegative(name, getattr(obj, name))


# ------------------------------------------------------------------------------- arrays


def finite_array(name: str, value: Any, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """`value` as a new finite float64 array (of `shape` if given), else ValueError."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        what = "numbers" if shape is None else f"numbers of shape {shape}"
        raise ValueError(f"{name}: must be finite {what}, got {value!r}") from None
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {arr}")
    return arr


def vector3(name: str, value: Any, *, read_only: bool = True) -> np.ndarray:
    """`value` as a finite float64 (3,) array (read-only by default), else ValueError."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be 3 finite numbers, got {value!r}") from None
    if arr.shape != (3,):
        raise ValueError(f"{name}: expected shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {arr}")
    if read_only:
        arr.setflags(write=False)
    return arr


def triple(
    name: str, value: Any, low: float = -math.inf, *, open_low: bool = False
) -> tuple[float, float, float]:
    """`value` as a tuple of 3 floats, each >= low (> low when open_low), else ValueError."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be 3 finite numbers, got {value!r}") from None
    if arr.shape != (3,):
        raise ValueError(f"{name}: expected 3 numbers, got shape {arr.shape}")
    x, y, z = (in_interval(f"{name}[{i}]", v, low, open_low=open_low) for i, v in enumerate(arr))
    return x, y, z


def vectors(name: str, value: Any) -> np.ndarray:
    """`value` as finite float64 3-vectors, shape (..., 3), else ValueError."""
    arr = finite_array(name, value)
    if arr.ndim < 1 or arr.shape[-1] != 3:
        raise ValueError(f"{name}: expected shape (..., 3), got {arr.shape}")
    return arr


def rotation(name: str, value: Any) -> np.ndarray:
    """A proper rotation (3, 3) from a (3, 3) matrix or a (4,) quaternion (w, x, y, z)."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a (3, 3) rotation or a (4,) quaternion") from None
    if arr.shape == (4,):
        try:
            return quaternion_to_matrix(arr)
        except ValueError:
            raise ValueError(f"{name}: quaternion must be finite and nonzero, got {arr}") from None
    if arr.shape != (3, 3):
        raise ValueError(f"{name}: expected a (3, 3) matrix or (4,) quaternion, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite")
    if np.max(np.abs(arr.T @ arr - np.eye(3))) > _ROTATION_TOL or np.linalg.det(arr) < 0:
        raise ValueError(f"{name}: must be a proper rotation (R^T R = I, det R = +1)")
    return arr


def gray_image(name: str, image: Any, shape: tuple[int, int] | None = None) -> np.ndarray:
    """`image` itself if it is a 2-D uint8 array (of `shape` if given), else ValueError."""
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim != 2:
        got = type(image).__name__
        if isinstance(image, np.ndarray):
            got = f"{image.dtype} array of shape {image.shape}"
        raise ValueError(f"{name}: must be a 2-D uint8 array, got {got}")
    if shape is not None and image.shape != shape:
        raise ValueError(f"{name}: expected shape {shape} (the camera's image), got {image.shape}")
    return image
