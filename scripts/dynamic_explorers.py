"""Do the explorers keep working when the world changes? Static office against the dynamic one.

Runs explorers on ``OccGrid-Office-v0`` and ``OccGrid-Dynamic-v0`` (the same office with 3
boxes moving along paths and 3 doors opening and closing) for each gamma and seed, and
prints per explorer, world and gamma: runs that reached the coverage target, the mean time
to it, the mean final coverage, collisions (new contacts; with movers, and how many of them
with a mover), steps in contact, and how often a mover waited for the robot. Coverage on
the dynamic world counts the static reachable free space without the movers' swept areas
(see ``occgrid_env.movers``).

Usage: python scripts/dynamic_explorers.py [--explorers value_iteration frontier]
    [--seeds 3] [--first-seed 0] [--gammas 1 0.999] [--max-sim-time 600] [--jobs 2]
"""

from __future__ import annotations

import argparse
import itertools
import multiprocessing
import sys
from typing import Any

import gymnasium as gym
import numpy as np

import occgrid_env  # noqa: F401  (registers the env ids)
from agents.base import make_explorer

WORLDS = {"static": "OccGrid-Office-v0", "dynamic": "OccGrid-Dynamic-v0"}


def run(job: tuple[str, str, float, int, float]) -> dict[str, Any]:
    """One episode; returns its figures."""
    explorer_name, world, gamma, seed, max_sim_time = job
    if "torch" in sys.modules:  # a learned explorer: one thread per parallel run
        sys.modules["torch"].set_num_threads(1)
    env = gym.make(WORLDS[world], grid={"gamma": gamma}, disable_env_checker=True)
    inner: Any = env.unwrapped
    dt = inner.config.robot.control_dt
    steps = int(round(max_sim_time / dt))
    explorer = make_explorer(explorer_name, env)
    obs, info = env.reset(seed=seed)
    explorer.reset(seed=seed)
    contact_steps = 0
    reached = None
    for step in range(1, steps + 1):
        obs, _, terminated, _, info = env.step(explorer.act(obs))
        contact_steps += bool(info["in_contact"])
        if terminated:
            reached = step * dt
            break
    movers = inner.movers
    return {
        "explorer": explorer_name,
        "world": world,
        "gamma": gamma,
        "seed": seed,
        "coverage": float(info["coverage"]),
        "reached_s": reached,
        "collisions": int(info["collisions"]),
        "mover_collisions": int(inner.physics.mover_contact_begins),
        "contact_steps": contact_steps,
        "waits": 0 if movers is None else int(movers.waits.sum()),
        "target": inner.config.coverage_target,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--explorers", nargs="+", default=["value_iteration", "frontier"])
    parser.add_argument("--seeds", type=int, default=3, help="how many seeds")
    parser.add_argument("--first-seed", type=int, default=0, help="the first seed")
    parser.add_argument("--gammas", type=float, nargs="+", default=[1.0, 0.999])
    parser.add_argument("--max-sim-time", type=float, default=600.0)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    jobs = [
        (e, w, g, s, args.max_sim_time)
        for e, w, g, s in itertools.product(
            args.explorers,
            WORLDS,
            args.gammas,
            range(args.first_seed, args.first_seed + args.seeds),
        )
    ]
    with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
        results = pool.map(run, jobs, chunksize=1)
    print(
        f"{args.seeds} seeds from {args.first_seed}, {args.max_sim_time:g} simulated s at "
        f"most, coverage target {results[0]['target']:g}"
    )
    print(
        "explorer | world | gamma | reached | time to target (min) | final coverage | "
        "collisions (with movers) | contact steps | mover waits"
    )
    print("---|---|---|---|---|---|---|---|---")
    for (e, w, g), group in itertools.groupby(
        results, key=lambda r: (r["explorer"], r["world"], r["gamma"])
    ):
        rs = list(group)
        times = [r["reached_s"] for r in rs if r["reached_s"] is not None]
        mean_time = f"{np.mean(times) / 60:.1f}" if times else "-"
        print(
            f"{e} | {w} | {g:g} | {len(times)}/{len(rs)} | {mean_time} | "
            f"{np.mean([r['coverage'] for r in rs]):.3f} | "
            f"{sum(r['collisions'] for r in rs)} ({sum(r['mover_collisions'] for r in rs)}) | "
            f"{sum(r['contact_steps'] for r in rs)} | {sum(r['waits'] for r in rs)}"
        )
    for r in results:
        print(r)


if __name__ == "__main__":
    main()
