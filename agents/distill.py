"""slung-distill: the VI-DDP planner distilled into a network by DAgger (Ross et al. 2011).

Iteration 0 flies the expert (`vi-ddp`) and records, at every step, the learner's features
(`agents.distilled.LearnerFeatures`) and the expert's command as an offset from the vehicle
reference. Each later iteration k flies the student fitted to all data so far, the expert
taking over each step with probability beta_k = 0.5^k, while the expert, run alongside on the
same observations (its receding horizon replans from wherever the student brought the load),
labels every visited state. The student is refitted on the aggregate after each iteration
(mean squared error on standardized offsets, Adam, torch). This is what makes the network
fly its own state distribution, which plain behaviour cloning does not see.

Episodes use training seeds only: with training seed s (0-9), iteration k's episode j (j < 10)
has seed k * 100 + s * 10 + j, so runs with other training seeds fly other episodes and the
held-out seeds of the evaluation (1000-1009) are never flown; the validation episodes
(seeds VALIDATION_SEEDS) score each iteration's student alone, the record's learning curve.

Crash safety: each iteration's data goes to `out/data/iteration_k.npz` (atomic) and the
student after it to `out/`; a run started again with the same `--out` reuses the iterations
on disk (their config must match) and continues.

    slung-distill --out runs/distilled --iterations 6 --episodes 4
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from agents.distilled import (
    COMMAND_SIZE,
    LearnerFeatures,
    MLPPolicy,
    command_from_offset,
    offset_from_command,
)
from slung_env.controllers import make_controller
from slung_env.env import SlungLoadEnv
from slung_env.evaluation.store import atomic_write_text
from slung_env.maneuvers import MANEUVER_NAMES

VALIDATION_SEEDS = (900, 901)  # training-side seeds kept out of the DAgger data
SEEDS_PER_ITERATION = 100  # iteration k's episode seeds: k * 100 + 10 * seed + j (below 1000)
MAX_EPISODES, MAX_SEED = 10, 9  # per maneuver per iteration; the training seed


@dataclass(frozen=True)
class DistillConfig:
    """Everything a distillation depends on (written to out/config.json)."""

    maneuvers: tuple[str, ...] = ("hover", "waypoint", "circle")
    observation_mode: str = "synthetic"
    expert: str = "vi-ddp"
    iterations: int = 6
    episodes: int = 4  # per maneuver per iteration
    hidden: tuple[int, ...] = (256, 256)
    epochs: int = 30  # per refit, over the aggregate
    batch_size: int = 256
    learning_rate: float = 1e-3
    seed: int = 0  # the network's initialization and minibatch order, the beta draws
    duration: float | None = None  # [s] shorten every episode (tests); None: the maneuver's

    def __post_init__(self) -> None:
        for name in self.maneuvers:
            if name not in MANEUVER_NAMES:
                raise ValueError(f"maneuvers: unknown {name!r}; known: {MANEUVER_NAMES}")
        for name in ("iterations", "episodes", "epochs", "batch_size"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}: must be an integer >= 1, got {value!r}")
        if self.iterations > 10 or self.episodes > MAX_EPISODES or not 0 <= self.seed <= MAX_SEED:
            raise ValueError(
                f"iterations, episodes, seed: at most 10, {MAX_EPISODES} and in [0, {MAX_SEED}] "
                f"(episode seeds stay below the held-out 1000), got {self.iterations}, "
                f"{self.episodes}, {self.seed}"
            )
        if not (np.isfinite(self.learning_rate) and 0 < self.learning_rate <= 1):
            raise ValueError(f"learning_rate: must be in (0, 1], got {self.learning_rate!r}")
        if not self.hidden or any(not isinstance(w, int) or w < 1 for w in self.hidden):
            raise ValueError(f"hidden: must be layer widths >= 1, got {self.hidden!r}")


def fly(
    maneuver: str,
    seed: int,
    config: DistillConfig,
    student: MLPPolicy | None,
    beta: float,
    rng: np.random.Generator,
    label: bool = True,
) -> dict[str, Any]:
    """One episode: the student acts (the expert with probability beta per step; always
    without a student), the expert labels each state if `label`.

    Returns "features" (T, D), "labels" (T, 9) (empty without `label`), "cost" (eq. 67),
    "failed" (bool).
    """
    env = SlungLoadEnv(maneuver, observation_mode=config.observation_mode, duration=config.duration)
    features = LearnerFeatures(env.observation_space)
    obs, info = env.reset(seed=seed)
    task = info["task"]
    expert = make_controller(config.expert) if label or student is None else None
    if expert is not None:
        expert.reset(task, obs, info)
    xs, ys, cost = [], [], 0.0
    previous = np.zeros(COMMAND_SIZE)
    while True:
        x = features(obs, task, previous)
        target = offset_from_command(obs, task, expert.act(obs, info)) if expert else None
        if label:
            xs.append(x)
            ys.append(target)
        if student is None or (target is not None and rng.random() < beta):
            offset = target
        else:
            offset = student(x)
        previous = offset
        obs, reward, terminated, truncated, info = env.step(command_from_offset(obs, task, offset))
        cost -= reward
        if terminated or truncated:
            break
    empty = np.zeros((0, features.size)), np.zeros((0, COMMAND_SIZE))
    return {
        "features": np.array(xs) if xs else empty[0],
        "labels": np.array(ys) if ys else empty[1],
        "cost": cost,
        "failed": bool(terminated),
    }


def fit(x: np.ndarray, y: np.ndarray, config: DistillConfig, record: dict) -> MLPPolicy:
    """A fresh MLPPolicy fitted to features x (N, D) -> offsets y (N, 9) by MSE on the
    standardized offsets (Adam, `config.epochs` passes, seeded)."""
    import torch

    torch.manual_seed(config.seed)
    x_mean, x_std = x.mean(axis=0), x.std(axis=0)
    x_std = np.where(x_std > 1e-8, x_std, 1.0)  # constant features (a hover's preview) as is
    y_mean, y_std = y.mean(axis=0), y.std(axis=0)
    y_std = np.where(y_std > 1e-8, y_std, 1.0)
    xt = torch.tensor((x - x_mean) / x_std, dtype=torch.float32)
    yt = torch.tensor((y - y_mean) / y_std, dtype=torch.float32)
    layers: list[torch.nn.Module] = []
    width = x.shape[1]
    for h in config.hidden:
        layers += [torch.nn.Linear(width, h), torch.nn.Tanh()]
        width = h
    layers.append(torch.nn.Linear(width, COMMAND_SIZE))
    net = torch.nn.Sequential(*layers)
    optimizer = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=config.epochs)
    generator = torch.Generator().manual_seed(config.seed)
    for _ in range(config.epochs):
        order = torch.randperm(len(xt), generator=generator)
        for start in range(0, len(xt), config.batch_size):
            batch = order[start : start + config.batch_size]
            loss = torch.mean((net(xt[batch]) - yt[batch]) ** 2)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        schedule.step()
    with torch.no_grad():
        mse = float(torch.mean((net(xt) - yt) ** 2))
    linear = [m for m in net if isinstance(m, torch.nn.Linear)]
    return MLPPolicy(
        weights=[m.weight.detach().double().numpy().T.copy() for m in linear],
        biases=[m.bias.detach().double().numpy().copy() for m in linear],
        x_mean=x_mean, x_std=x_std, y_mean=y_mean, y_std=y_std,
        record={**record, "training_mse_standardized": mse},
    )  # fmt: skip


def distill(config: DistillConfig, out: Path, progress: bool = True) -> MLPPolicy:
    """Run (or continue) the DAgger iterations into `out`; returns the final student."""
    out.mkdir(parents=True, exist_ok=True)
    saved = out / "config.json"
    now = json.loads(json.dumps(asdict(config)))
    if saved.exists() and json.loads(saved.read_text()) != now:
        raise ValueError(
            f"config: {saved} holds another configuration; use the same settings or another --out"
        )
    atomic_write_text(saved, json.dumps(now, indent=1) + "\n")
    data = out / "data"
    data.mkdir(exist_ok=True)
    rng = np.random.default_rng(config.seed)
    xs, ys, curve = [], [], []
    student: MLPPolicy | None = None
    t0 = time.perf_counter()
    bar = tqdm(total=config.iterations, desc="DAgger iterations", disable=not progress)
    for k in range(config.iterations):
        path = data / f"iteration_{k}.npz"
        if path.is_file():
            with np.load(path, allow_pickle=False) as stored:
                x, y = stored["features"], stored["labels"]
        else:
            beta = 0.5**k
            episodes = [
                fly(m, k * SEEDS_PER_ITERATION + 10 * config.seed + j, config, student, beta, rng)
                for m in config.maneuvers
                for j in range(config.episodes)
            ]
            x = np.concatenate([e["features"] for e in episodes])
            y = np.concatenate([e["labels"] for e in episodes])
            tmp = data / f"iteration_{k}.tmp.npz"
            np.savez(tmp, features=x, labels=y)
            tmp.replace(path)
        xs.append(x)
        ys.append(y)
        summary = (f"DAgger from {config.expert}: {k + 1} iterations, "
                   f"{sum(len(a) for a in xs):,} labelled states")  # fmt: skip
        student = fit(np.concatenate(xs), np.concatenate(ys), config,
                      {"summary": summary, "config": now})  # fmt: skip
        validation = {
            m: float(np.mean([fly(m, s, config, student, 0.0, rng, label=False)["cost"]
                              for s in VALIDATION_SEEDS]))
            for m in config.maneuvers
        }  # fmt: skip
        curve.append({"iteration": k, "states": int(sum(len(a) for a in xs)),
                      "validation_cost": validation,
                      "wall_seconds": time.perf_counter() - t0})  # fmt: skip
        student.record["iterations"] = curve
        student.save(out)
        bar.update(1)
        bar.set_postfix({m[:4]: f"{c:.0f}" for m, c in validation.items()})
    bar.close()
    return student


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="slung-distill", description=__doc__.splitlines()[0])
    defaults = DistillConfig()
    parser.add_argument("--out", type=Path, required=True, help="output directory (resumable)")
    parser.add_argument("--iterations", type=int, default=defaults.iterations)
    parser.add_argument("--episodes", type=int, default=defaults.episodes,
                        help="episodes per maneuver per iteration")  # fmt: skip
    parser.add_argument("--maneuvers", nargs="+", default=list(defaults.maneuvers))
    parser.add_argument("--hidden", type=int, nargs="+", default=list(defaults.hidden))
    parser.add_argument("--epochs", type=int, default=defaults.epochs)
    parser.add_argument("--seed", type=int, default=defaults.seed)
    args = parser.parse_args(argv)
    try:
        config = DistillConfig(
            maneuvers=tuple(args.maneuvers), iterations=args.iterations, episodes=args.episodes,
            hidden=tuple(args.hidden), epochs=args.epochs, seed=args.seed,
        )  # fmt: skip
    except ValueError as err:
        parser.error(str(err))
    t0 = time.perf_counter()
    distill(config, args.out)
    print(f"wrote {args.out / 'policy.npz'} ({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
