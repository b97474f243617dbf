"""Field-wise value equality for frozen dataclasses that hold numpy arrays."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np


def _values_equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(a, b))
    return bool(a == b)


def _hashable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return (v.shape, tuple(v.ravel().tolist()))
    return v


class ValueEquality:
    """Field-wise ==/hash for frozen dataclasses that hold read-only (3,) arrays."""

    __slots__ = ()

    def _compare_key(self) -> tuple[Any, ...]:
        return tuple(getattr(self, f.name) for f in fields(self) if f.compare)  # type: ignore[arg-type]

    def __eq__(self, other: object) -> bool:
        if other.__class__ is not self.__class__:
            return NotImplemented
        mine, theirs = self._compare_key(), other._compare_key()  # type: ignore[attr-defined]
        return all(_values_equal(a, b) for a, b in zip(mine, theirs, strict=True))

    def __hash__(self) -> int:
        return hash((type(self).__qualname__, *(_hashable(v) for v in self._compare_key())))
