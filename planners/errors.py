"""Errors raised by the discretizations."""

from __future__ import annotations


class IntegrationError(RuntimeError):
    """A discrete step could not be taken. `knot` is the index of the failing step."""

    def __init__(self, message: str, knot: int = 0) -> None:
        super().__init__(f"step {knot}: {message}")
        self.reason = message
        self.knot = knot


class NewtonConvergenceError(IntegrationError):
    """Algorithm 1 (Newton's method on the DEL equation) missed its tolerance within the cap."""
