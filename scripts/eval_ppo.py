"""Coverage of the PPO explorer against the random walk and value iteration, on unseen worlds.

Each explorer runs on the built-in ``maze`` (22 simulated minutes, the paper's time there) and
``office`` (20 min), and on fresh procedural ``OccGrid-Random-v0`` layouts (1 m: 5 min;
1.5 m, the training size: 10 min; seeds far from any used in training), a few seeds each.
Printed: the mean (and min..max) coverage of the reachable free space at the time budget, and
each explorer's ratio to value iteration.

Usage::

    python scripts/eval_ppo.py                                # shipped policy, 3 seeds
    python scripts/eval_ppo.py --explorers ppo ppo-stochastic random --cache runs/eval.json
    python scripts/eval_ppo.py --policy runs/ppo_random/best_model.zip --seeds 0 1 2 3 4 \\
        --explorers ppo random value_iteration --jobs 2
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import occgrid_env  # noqa: F401  (registers the env ids)
from agents import make_explorer
from occgrid_env.env import MAP_OBSERVATION_FLAGS

# world label -> (env id, extra env kwargs, simulated seconds, seed offset)
WORLDS: dict[str, tuple[str, dict[str, Any], float, int]] = {
    "maze": ("OccGrid-Maze-v0", {}, 22 * 60.0, 0),
    "office": ("OccGrid-Office-v0", {}, 20 * 60.0, 0),
    # Training saw seeds 0.. of its envs' streams and 1_000_000 for evaluation worlds.
    "random": ("OccGrid-Random-v0", {"world": {"size": 1.0, "kind": "mixed"}}, 5 * 60.0, 7_000_000),
    # The shipped policy's training size (1.5 m), new layouts, 10 min.
    "random15": (
        "OccGrid-Random-v0",
        {"world": {"size": 1.5, "kind": "mixed"}},
        10 * 60.0,
        8_000_000,
    ),
    # Other new 1.5 m layouts, for choosing between checkpoints (not for reporting).
    "validation": (
        "OccGrid-Random-v0",
        {"world": {"size": 1.5, "kind": "mixed"}},
        10 * 60.0,
        9_000_000,
    ),
}


@dataclass(frozen=True)
class Run:
    """One explorer on one world with one seed."""

    explorer: str
    world: str
    seed: int
    policy: str | None


def run_one(run: Run) -> tuple[Run, float, float]:
    """(run, coverage at the time budget, wall seconds)."""
    import torch

    torch.set_num_threads(1)
    env_id, kwargs, budget, offset = WORLDS[run.world]
    dt = 0.1
    steps = round(budget / dt)
    env = gym.make(
        env_id,
        # Every explorer gets every map; each reads what it needs.
        **{flag: True for flag in MAP_OBSERVATION_FLAGS.values()},
        max_episode_steps=steps,
        disable_env_checker=True,
        **kwargs,
    )
    name, extra = run.explorer, dict[str, Any]()
    if name == "ppo-stochastic":  # the same policy, sampling its actions
        name, extra = "ppo", {"deterministic": False}
    if name == "ppo-argmax":  # the same policy, deterministic, without the stall recovery
        name, extra = "ppo", {"stall_recovery": False}
    if name == "ppo" and run.policy:
        extra["path"] = run.policy
    explorer = make_explorer(name, env, **extra)
    start = time.perf_counter()
    obs, info = env.reset(seed=offset + run.seed)
    explorer.reset(seed=offset + run.seed)
    terminated = truncated = False
    while not (terminated or truncated):  # truncated at the budget; terminated at 99 %
        obs, _, terminated, truncated, info = env.step(explorer.act(obs))
    env.close()
    return run, float(info["coverage"]), time.perf_counter() - start


def main(argv: Sequence[str] | None = None) -> int:
    """Run the comparison and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--policy", help="PPO model .zip (default: the shipped policy)")
    parser.add_argument("--explorers", nargs="+", default=["ppo", "random", "value_iteration"])
    parser.add_argument(
        "--worlds",
        nargs="+",
        default=[w for w in WORLDS if w != "validation"],
        choices=list(WORLDS),
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (this machine: 2)")
    parser.add_argument(
        "--cache", help="JSON of finished runs: reused, and new runs added (runs are seeded)"
    )
    args = parser.parse_args(argv)

    runs = [
        Run(e, w, s, args.policy) for w in args.worlds for e in args.explorers for s in args.seeds
    ]
    cache: dict[str, list[float]] = {}
    if args.cache and Path(args.cache).exists():
        cache = json.loads(Path(args.cache).read_text())

    def key(run: Run) -> str:
        policy = (run.policy or "shipped") if run.explorer.startswith("ppo") else ""
        return f"{run.explorer}|{policy}|{run.world}|{run.seed}"

    results: dict[tuple[str, str], list[float]] = {}
    wall: dict[str, float] = {}

    def record(run: Run, coverage: float, seconds: float) -> None:
        results.setdefault((run.explorer, run.world), []).append(coverage)
        wall[run.explorer] = wall.get(run.explorer, 0.0) + seconds
        print(f"  {run.explorer:>16} {run.world:>8} seed {run.seed}: {coverage:.3f}", flush=True)

    for run in runs:
        if key(run) in cache:
            record(run, *cache[key(run)])
    todo = [run for run in runs if key(run) not in cache]
    with cf.ProcessPoolExecutor(max_workers=max(args.jobs, 1)) as pool:
        for run, coverage, seconds in pool.map(run_one, todo):
            record(run, coverage, seconds)
            if args.cache:
                cache[key(run)] = [coverage, seconds]
                Path(args.cache).write_text(json.dumps(cache, indent=1, sort_keys=True))

    budgets = {w: f"{WORLDS[w][2] / 60:.0f} min" for w in args.worlds}
    header = "| explorer | " + " | ".join(f"{w} ({budgets[w]})" for w in args.worlds) + " |"
    print()
    print(
        f"Coverage of reachable free space at the time budget, mean (min..max) of seeds "
        f"{args.seeds}; in brackets: ratio to value_iteration"
    )
    print(header)
    print("|" + "---|" * (len(args.worlds) + 1))
    for explorer in args.explorers:
        cells = []
        for world in args.worlds:
            values = np.array(results[(explorer, world)])
            cell = f"{values.mean():.3f} ({values.min():.2f}..{values.max():.2f})"
            reference = results.get(("value_iteration", world))
            if reference is not None and explorer != "value_iteration":
                cell += f" [{values.mean() / np.mean(reference):.2f}]"
            cells.append(cell)
        print(f"| {explorer} | " + " | ".join(cells) + " |")
    print()
    print(
        "wall seconds per explorer (all runs): "
        + ", ".join(f"{e} {s:.0f}" for e, s in wall.items())
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
