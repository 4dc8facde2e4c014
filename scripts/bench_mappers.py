"""Milliseconds per step of each own mapper, on the same value-iteration drives.

For each world the value-iteration explorer plans on its own map (``localize=True``) for
``--steps`` env steps, once per mapper kind (``agents.localization.MAPPER_KINDS``); the
time of the mapper's ``update`` (prediction, scan match, drawing) is summed apart from the
rest of the step. Times are CPU seconds of this process (``time.process_time``). Each kind
drives its own trajectory (the map it plans on differs), so the worlds' totals, not single
steps, are what compare. The first kind timed also pays numba's compile or cache load:
``--warmup`` steps of each kind run untimed first.

Usage: python scripts/bench_mappers.py [--worlds maze office] [--steps 1500]
       [--kinds correlative scan_matching] [--warmup 50]
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym

import occgrid_env  # noqa: F401  (registers the ids)
from agents import make_explorer
from agents.localization import MAPPER_KINDS


def timed_run(world: str, kind: str, steps: int, warmup: int) -> tuple[float, float, int]:
    """CPU seconds in the mapper's update and in the whole step, and the steps timed."""
    env = gym.make("OccGrid-v0", world=world, coverage_target=1.0, max_episode_steps=steps)
    explorer: Any = make_explorer("value_iteration", env, localize=True)
    explorer.mapper_kind = kind
    obs, _ = env.reset(seed=0)
    explorer.reset(seed=0)
    assert explorer.mapper is not None
    update = explorer.mapper.update
    spent = [0.0]

    def timed_update(*args: Any, **kwargs: Any) -> Any:
        start = time.process_time()
        try:
            return update(*args, **kwargs)
        finally:
            spent[0] += time.process_time() - start

    explorer.mapper.update = timed_update
    whole, n = 0.0, 0
    for k in range(steps):
        if k == warmup:
            spent[0], whole = 0.0, 0.0
        start = time.process_time()
        obs, _, terminated, truncated, _ = env.step(explorer.act(obs))
        whole += time.process_time() - start
        n += k >= warmup
        if terminated or truncated:
            break
    env.close()
    return spent[0], whole, n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--worlds", nargs="+", default=["maze", "office"])
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--warmup", type=int, default=50)
    parser.add_argument(
        "--kinds", nargs="+", default=["correlative", "scan_matching"], choices=MAPPER_KINDS
    )
    args = parser.parse_args()
    print("| mapper | world | steps | mapper ms/step | whole step ms |")
    print("|---|---|---:|---:|---:|")
    for kind in args.kinds:
        total_mapper, total_step, total_n = 0.0, 0.0, 0
        for world in args.worlds:
            mapper_s, step_s, n = timed_run(world, kind, args.steps, args.warmup)
            total_mapper += mapper_s
            total_step += step_s
            total_n += n
            print(f"| {kind} | {world} | {n} | {1e3 * mapper_s / n:.2f} | {1e3 * step_s / n:.2f} |")
        print(
            f"| {kind} | all | {total_n} | {1e3 * total_mapper / total_n:.2f} | "
            f"{1e3 * total_step / total_n:.2f} |"
        )


if __name__ == "__main__":
    main()
