"""Input checks shared by slung_env.evaluation: every error names the field and what is allowed."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any


def choice(allowed: Sequence[Any]) -> Callable[[str, Any], Any]:
    """A check `(field_name, value) -> value` that `value` is one of `allowed`."""

    def check(field_name: str, value: Any) -> Any:
        if value not in allowed:
            raise ValueError(
                f"{field_name}: unknown value {value!r}; allowed: {', '.join(map(str, allowed))}"
            )
        return value

    return check


def boolean(field_name: str, value: Any) -> bool:
    """`value` as a bool: true/false, or the strings on/off, true/false, yes/no."""
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.lower() in ("on", "true", "yes", "off", "false", "no"):
        return value.lower() in ("on", "true", "yes")
    raise ValueError(f"{field_name}: expected true/false (or on/off), got {value!r}")


def number_in(
    field_name: str, value: Any, low: float, high: float, *, open_low: bool = False
) -> float:
    """`value` as a float in [low, high] ((low, high] if `open_low`); a bool is no number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field_name}: expected a number, got {value!r}") from None
    if isinstance(value, bool) or not (low < x <= high if open_low else low <= x <= high):
        bracket = "(" if open_low else "["
        raise ValueError(f"{field_name}: must lie in {bracket}{low}, {high}], got {value!r}")
    return x


def finite_or_nan(value: Any) -> float:
    """`value` as a finite float, or NaN when it is not a number or not finite (never raises)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return math.nan
    return v if math.isfinite(v) else math.nan
