"""Numerical-differentiation twins: check any analytic derivative against central differences.

`central_jacobian(f, x)` differentiates a vector function; `NumDiffDiscretization` wraps a
discretization and answers `linearize` by central differences of its `step`, so a new system's
linearization can be checked exactly the way this package's tests check the VI and Euler ones.

A leaf module: it imports nothing of planners, so `planners.discretization` can use it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np


class SteppedModel(Protocol):
    """What `NumDiffDiscretization` differentiates: a one-step map (q, s, u) -> (q', s')."""

    def step(self, q, s, u) -> tuple[np.ndarray, np.ndarray]: ...


def central_jacobian(
    f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, rel_step: float = 1e-6
) -> np.ndarray:
    """J[i, j] = d f_i / d x_j by central differences.

    The step is rel_step * max(1, max|x|) for every component: a block of like quantities
    shares one scale, so a small entry beside a large one is not differenced with a step
    so small that round-off swamps it. x : (n,); returns (m, n), m = f(x).size.
    """
    x = np.asarray(x, dtype=np.float64)
    h = rel_step * max(1.0, float(np.max(np.abs(x)))) if x.size else rel_step
    cols = []
    for j in range(x.size):
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        cols.append((np.asarray(f(xp)) - np.asarray(f(xm))) / (2.0 * h))
    return np.stack(cols, axis=-1)


class NumDiffDiscretization:
    """Same `step` as the wrapped model (a `planners.discretization.Discretization`, say);
    `linearize` by central differences.

    q, s and u are differenced separately, each with its own step scale.
    """

    def __init__(self, model: SteppedModel, rel_step: float = 1e-6) -> None:
        self.model = model
        self.rel_step = rel_step

    def step(self, q, s, u) -> tuple[np.ndarray, np.ndarray]:
        return self.model.step(q, s, u)

    def linearize(self, q, s, u) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) : ((nx, nx), (nx, nu)) by central differences of `step`."""
        q, s, u = (np.asarray(a, dtype=np.float64) for a in (q, s, u))

        def from_q(w):
            return np.concatenate(self.model.step(w, s, u))

        def from_s(w):
            return np.concatenate(self.model.step(q, w, u))

        def from_u(w):
            return np.concatenate(self.model.step(q, s, w))

        A = np.hstack(
            [central_jacobian(from_q, q, self.rel_step), central_jacobian(from_s, s, self.rel_step)]
        )
        B = central_jacobian(from_u, u, self.rel_step)
        return A, B
