"""Input checks shared by slung_env: every error names the field and what is allowed."""

from __future__ import annotations

from typing import Any

import numpy as np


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


def require_fields(
    obj: Any, *, positive: tuple[str, ...] = (), nonnegative: tuple[str, ...] = ()
) -> None:
    """Raise ValueError naming the first field of `obj` that is not finite and > 0 (positive)
    or >= 0 (nonnegative)."""
    for names, ok, rule in (
        (positive, lambda v: v > 0, "> 0"),
        (nonnegative, lambda v: v >= 0, ">= 0"),
    ):
        for name in names:
            value = getattr(obj, name)
            try:
                good = bool(np.isfinite(value) and ok(value))
            except TypeError:
                good = False
            if not good:
                raise ValueError(f"{name}: must be a finite number {rule}, got {value!r}")
