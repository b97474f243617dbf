"""An optimal control problem on N knots: running models, a terminal model, the reference.

After crocoddyl's shooting problem (Mastalli et al. 2020): the problem owns the initial state,
the horizon and the reference, and the solver (planners.ddp.DDP) sees only the problem.

- Knot k < N has a running model: its dynamics x_k+1 = f_k(x_k, u_k), its running cost
  l_k(x_k, u_k; r_k) and its constraints g_k <= 0.
- Knot N has the terminal model: a cost l_N(x_N; r_N) and constraints g_N(x_N) <= 0.
- The reference r is the problem's: named arrays with one row per knot (N+1 rows) or per
  interval (N rows); a model sees the rows of its knots.

Models are objects shared between knots (`[model] * N`). For the compiled speed the problem
evaluates each part over the longest runs of consecutive knots that share it: one rollout, one
cost call and one constraint call for a horizon whose knots are alike, as a trajectory-wide
solver would make.

The protocols below are what `ShootingProblem` checks when it is built (`check_protocol`: the
members, named in the error):

- `Dynamics`: `nx`, `nu`, `rollout(x0, us) -> xs` and `linearize_trajectory(xs, us) -> (As,
  Bs)` over a run of knots (planners.discretization.Discretization is one); the closed-loop line
  search also needs `rollout_feedback(x0, xs_ref, us_ref, k, K) -> (xs, us)`.
- `RunningCost`: `value(xs, us, reference) -> float` and `derivatives(xs, us, reference) ->
  CostDerivatives`, for xs : (K, nx), us : (K, nu) of K knots and their reference rows.
- `TerminalCost`: `value(x, reference) -> float` and `derivatives(x, reference) -> (lx : (nx,),
  lxx : (nx, nx))`.
- `Constraints`: `names` (m of them, unique), `units` (one per name), `evaluate(xs, us) -> g :
  (K+1, m)` on the window xs : (K+1, nx), us : (K, nu) (the run's knots and the next state, or
  K = 0 at the terminal knot; an entry that needs a next knot it has not got is -1), and
  `jacobians(xs, us, As, Bs, knots, which) -> (dg/dx_k : (P, nx), dg/du_k : (P, nu))` for the
  window's entries (knots[i], which[i]), with the window's linearization As, Bs : (K, ...) (a
  constraint coupling knots k and k+1 differentiates through the dynamics).
  planners.augmented_lagrangian enforces them around the DDP.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from planners._validation import as_array, as_vector
from planners.errors import IntegrationError


@dataclass(frozen=True)
class CostDerivatives:
    """Second-order expansion of a cost on K knots (a problem's: N+1 rows of lx and lxx, the
    terminal knot's last, and N of lu, luu, lux).

    lx : (K, nx);  lu : (K, nu);  lxx : (K, nx, nx);  luu : (K, nu, nu);  lux : (K, nu, nx).
    """

    lx: np.ndarray
    lu: np.ndarray
    lxx: np.ndarray
    luu: np.ndarray
    lux: np.ndarray


class Dynamics(Protocol):
    nx: int
    nu: int

    def rollout(self, x0: np.ndarray, us: np.ndarray) -> np.ndarray: ...

    def linearize_trajectory(
        self, xs: np.ndarray, us: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]: ...


class RunningCost(Protocol):
    def value(self, xs: np.ndarray, us: np.ndarray, reference: Mapping) -> float: ...

    def derivatives(
        self, xs: np.ndarray, us: np.ndarray, reference: Mapping
    ) -> CostDerivatives: ...


class TerminalCost(Protocol):
    def value(self, x: np.ndarray, reference: Mapping) -> float: ...

    def derivatives(self, x: np.ndarray, reference: Mapping) -> tuple[np.ndarray, np.ndarray]: ...


class Constraints(Protocol):
    names: tuple[str, ...]
    units: tuple[str, ...]

    def evaluate(self, xs: np.ndarray, us: np.ndarray) -> np.ndarray: ...

    def jacobians(self, xs, us, As, Bs, knots, which) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class RunningModel:
    """What happens on one interval: dynamics, running cost, constraints (None: none)."""

    dynamics: Dynamics
    cost: RunningCost
    constraints: Constraints | None = None


@dataclass(frozen=True)
class TerminalModel:
    """What is asked of the last knot: a cost and constraints (None: none)."""

    cost: TerminalCost
    constraints: Constraints | None = None


_MEMBERS: dict[type, tuple[str, ...]] = {}


def check_protocol(name: str, value, protocol) -> None:
    """ValueError naming `name` and the members of `protocol` that `value` lacks (what
    `isinstance` checks of a runtime protocol, without its cost on every problem built)."""
    members = _MEMBERS.get(protocol)
    if members is None:
        methods = {n for n in vars(protocol) if not n.startswith("_")}
        data = set(getattr(protocol, "__annotations__", {}))
        members = _MEMBERS[protocol] = tuple(sorted(methods | data))
    missing = [m for m in members if not hasattr(value, m)]
    if missing:
        raise ValueError(
            f"{name}: a {type(value).__name__} is not a {protocol.__name__} "
            f"({protocol.__module__}); it lacks {', '.join(missing)}"
        )


def _runs(items: Sequence) -> list[tuple[int, int, object]]:
    """[(start, stop, item)]: the maximal runs of consecutive identical (`is`) items."""
    runs, start = [], 0
    for k in range(1, len(items) + 1):
        if k == len(items) or items[k] is not items[start]:
            runs.append((start, k, items[start]))
            start = k
    return runs


def _part_runs(model_runs, part: str) -> list[tuple[int, int, object]]:
    """The runs of one part (dynamics, cost, constraints) of the models' runs, merged where
    consecutive models share it."""
    runs: list[tuple[int, int, object]] = []
    for a, b, model in model_runs:
        item = getattr(model, part)
        if runs and runs[-1][2] is item:
            runs[-1] = (runs[-1][0], b, item)
        else:
            runs.append((a, b, item))
    return runs


class ShootingProblem:
    """The problem of the module docstring.

    Parameters
    ----------
    x0 : (nx,)
        The initial state.
    running_models : sequence of N RunningModel (the same object repeated where knots agree)
    terminal_model : TerminalModel
    reference : mapping of name -> array with N+1 or N rows, optional
        Handed to the costs: rows a:b to a run of knots a .. b-1, row N of the (N+1)-row arrays
        to the terminal cost.
    """

    def __init__(
        self,
        x0,
        running_models: Sequence[RunningModel],
        terminal_model: TerminalModel,
        reference: Mapping[str, np.ndarray] | None = None,
    ) -> None:
        models = list(running_models)
        if not models:
            raise ValueError("running_models: expected at least one (N >= 1), got none")
        model_runs = _runs(models)
        for k, _, m in model_runs:
            if not isinstance(m, RunningModel):
                raise ValueError(
                    f"running_models[{k}]: expected a RunningModel, got {type(m).__name__}"
                )
        if not isinstance(terminal_model, TerminalModel):
            raise ValueError(
                f"terminal_model: expected a TerminalModel, got {type(terminal_model).__name__}"
            )
        self.running_models, self.terminal_model = tuple(models), terminal_model
        self.horizon = n = len(models)
        self._dynamics = _part_runs(model_runs, "dynamics")
        self._costs = _part_runs(model_runs, "cost")
        for start, _, dynamics in self._dynamics:
            check_protocol(f"running_models[{start}].dynamics", dynamics, Dynamics)
        for start, _, cost in self._costs:
            check_protocol(f"running_models[{start}].cost", cost, RunningCost)
        check_protocol("terminal_model.cost", terminal_model.cost, TerminalCost)
        self.nx, self.nu = models[0].dynamics.nx, models[0].dynamics.nu
        for start, _, d in self._dynamics:
            if (d.nx, d.nu) != (self.nx, self.nu):
                raise ValueError(
                    f"running_models[{start}].dynamics: (nx, nu) = ({d.nx}, {d.nu}), the "
                    f"first model's are ({self.nx}, {self.nu})"
                )
        self.can_rollout_feedback = all(hasattr(d, "rollout_feedback") for *_, d in self._dynamics)
        self.x0 = as_vector("x0", x0, self.nx)
        self.reference = {}
        for name, values in (reference or {}).items():
            values = np.asarray(values, dtype=np.float64)
            if values.ndim < 1 or values.shape[0] not in (n, n + 1):
                raise ValueError(
                    f"reference[{name!r}]: expected {n + 1} (knots) or {n} (intervals) rows, "
                    f"got shape {values.shape}"
                )
            self.reference[name] = as_array(f"reference[{name!r}]", values, values.shape)
        self._terminal_reference = {
            k: v[n] for k, v in self.reference.items() if v.shape[0] == n + 1
        }
        self._setup_constraints(model_runs, terminal_model)

    # -- dynamics ---------------------------------------------------------------------------

    def rollout(self, us) -> np.ndarray:
        """xs : (N+1, nx) from x0 under us : (N, nu); IntegrationError names the knot."""
        if len(self._dynamics) == 1:
            return self._dynamics[0][2].rollout(self.x0, us)
        xs = np.empty((self.horizon + 1, self.nx))
        xs[0] = self.x0
        for a, b, dynamics in self._dynamics:
            try:
                xs[a + 1 : b + 1] = dynamics.rollout(xs[a], us[a:b])[1:]
            except IntegrationError as err:
                raise IntegrationError(err.reason, knot=a + err.knot) from err
        return xs

    def rollout_feedback(self, xs_ref, us_ref, k, K) -> tuple[np.ndarray, np.ndarray]:
        """The closed-loop rollout u_t = us_ref[t] + k[t] + K[t] (x_t - xs_ref[t]) from x0."""
        if len(self._dynamics) == 1:
            return self._dynamics[0][2].rollout_feedback(self.x0, xs_ref, us_ref, k, K)
        xs = np.empty((self.horizon + 1, self.nx))
        us = np.empty((self.horizon, self.nu))
        xs[0] = self.x0
        for a, b, dynamics in self._dynamics:
            try:
                run_xs, us[a:b] = dynamics.rollout_feedback(
                    xs[a], xs_ref[a : b + 1], us_ref[a:b], k[a:b], K[a:b]
                )
            except IntegrationError as err:
                raise IntegrationError(err.reason, knot=a + err.knot) from err
            xs[a + 1 : b + 1] = run_xs[1:]
        return xs, us

    def linearize(self, xs, us) -> tuple[np.ndarray, np.ndarray]:
        """(As : (N, nx, nx), Bs : (N, nx, nu)), the dynamics' Jacobians at every knot k < N."""
        if len(self._dynamics) == 1:
            return self._dynamics[0][2].linearize_trajectory(xs, us)
        parts = [d.linearize_trajectory(xs[a : b + 1], us[a:b]) for a, b, d in self._dynamics]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    # -- cost -------------------------------------------------------------------------------

    def _running_reference(self, a: int, b: int) -> dict[str, np.ndarray]:
        return {k: v[a:b] for k, v in self.reference.items()}

    def cost(self, xs, us) -> float:
        """The total cost of xs : (N+1, nx), us : (N, nu)."""
        total = 0.0
        for a, b, cost in self._costs:
            total += cost.value(xs[a:b], us[a:b], self._running_reference(a, b))
        return total + self.terminal_model.cost.value(xs[-1], self._terminal_reference)

    def cost_derivatives(self, xs, us, As=None, Bs=None) -> CostDerivatives:
        """The cost's expansion (N+1 rows of lx, lxx; N of lu, luu, lux). As, Bs (the
        linearization at (xs, us)) are for problems whose cost couples knots through the
        dynamics (planners.augmented_lagrangian); this one does not use them."""
        n = self.horizon
        lxN, lxxN = self.terminal_model.cost.derivatives(xs[n], self._terminal_reference)
        parts = [c.derivatives(xs[a:b], us[a:b], self._running_reference(a, b))
                 for a, b, c in self._costs]  # fmt: skip
        lx = np.concatenate([p.lx for p in parts] + [lxN[None]])
        lxx = np.concatenate([p.lxx for p in parts] + [lxxN[None]])
        if len(parts) == 1:
            return CostDerivatives(lx, parts[0].lu, lxx, parts[0].luu, parts[0].lux)
        return CostDerivatives(
            lx,
            np.concatenate([p.lu for p in parts]),
            lxx,
            np.concatenate([p.luu for p in parts]),
            np.concatenate([p.lux for p in parts]),
        )

    # -- constraints ------------------------------------------------------------------------

    def _setup_constraints(self, model_runs, terminal_model) -> None:
        """The columns (the names of the set with the most entries first, then any other
        set's new names, in knot order) and, per run of a set, its columns in them. A
        terminal set that is the last running models' is evaluated with them, in one window."""
        n = self.horizon
        runs = [r for r in _part_runs(model_runs, "constraints") if r[2] is not None]
        if terminal_model.constraints is not None:
            if runs and runs[-1][1] == n and runs[-1][2] is terminal_model.constraints:
                runs[-1] = (runs[-1][0], n + 1, terminal_model.constraints)  # one window
            else:
                runs.append((n, n + 1, terminal_model.constraints))
        sets = []
        for a, _, s in runs:
            owner = f"running_models[{a}]" if a < n else "terminal_model"
            check_protocol(f"{owner}.constraints", s, Constraints)
            if len(set(s.names)) != len(s.names):
                raise ValueError(f"constraints: the names of a set must be unique, {s.names}")
            if all(s is not t for t in sets):
                sets.append(s)
        names, units = [], []
        for s in sorted(sets, key=lambda s: -len(s.names)):
            if len(s.units) != len(s.names):
                raise ValueError(f"constraints: {len(s.names)} names but {len(s.units)} units")
            for name, unit in zip(s.names, s.units, strict=True):
                if name not in names:
                    names.append(name)
                    units.append(unit)
                elif units[names.index(name)] != unit:
                    raise ValueError(f"constraints: {name!r} comes in two units")
        self.constraint_names, self.constraint_units = tuple(names), tuple(units)
        self.constraint_size = len(names)
        self._constraint_runs = []  # (start, stop, set, its columns in g, g's in its or -1)
        for a, b, s in runs:
            columns = np.array([names.index(name) for name in s.names], dtype=np.int64)
            local = np.full(len(names), -1, dtype=np.int64)
            local[columns] = np.arange(columns.size)
            self._constraint_runs.append((a, b, s, columns, local))

    def constraints(self, xs, us) -> np.ndarray:
        """g : (N+1, m) in `constraint_names`' columns, -1 where a knot's model has none."""
        g = np.full((self.horizon + 1, self.constraint_size), -1.0)
        for a, b, s, columns, _ in self._constraint_runs:
            values = s.evaluate(xs[a : b + 1], us[a:b])
            g[a:b, columns] = values[: b - a]
        return g

    def constraint_jacobians(self, xs, us, As, Bs, knots, which):
        """(dg/dx_k : (P, nx), dg/du_k : (P, nu)) of the entries (knots[i], which[i]) of g;
        zero at the knot N's dg/du."""
        gx = np.zeros((len(knots), self.nx))
        gu = np.zeros((len(knots), self.nu))
        for a, b, s, _, local in self._constraint_runs:
            mine = (knots >= a) & (knots < b) & (local[which] >= 0)
            if mine.any():
                gx[mine], gu[mine] = s.jacobians(
                    xs[a : b + 1], us[a:b], As[a:b], Bs[a:b], knots[mine] - a, local[which[mine]]
                )
        return gx, gu
