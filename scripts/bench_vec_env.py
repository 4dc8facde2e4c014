"""Vector env steps per CPU second beside the single env, in one process.

For each N, ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``
steps with random actions (resets included, the registration's time limit) beside the single
env (``gymnasium.make(id)``) in the same process. All of them advance in turns (each turn about
``--turn`` robot steps for every variant, the single env first and then each N) until each
has stepped about ``--steps`` robots, and each variant's CPU time (time.process_time) is
summed over its turns: a change of load on the shared machine then hits every variant alike,
which measuring one after another does not (rates on the 2-core machine drift by up to 2x
within a minute). The ratio is robot steps per CPU second of the vector env over the single
env's.

Usage: python scripts/bench_vec_env.py [--env OccGrid-Maze-v0] [--sizes 1 8 64 256]
       [--steps 6000] [--turn 500] [--env-kwargs '{"observe_ego_map": true}']
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import occgrid_env  # noqa: F401  (registers the ids)


def single_stepper(env_id: str, kwargs: dict[str, object]) -> Callable[[int], int]:
    """A function stepping the single env ``k`` times (random actions, resets included)."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def step(k: int) -> int:
        for a in rng.uniform(-1.0, 1.0, (k, 2)).astype(np.float32):
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        return k

    return step


def vector_stepper(env_id: str, n: int, kwargs: dict[str, object]) -> Callable[[int], int]:
    """A function stepping the vector env of ``n`` sub-envs for about ``k`` robot steps."""
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)

    def step(k: int) -> int:
        calls = max(1, round(k / n))
        for a in rng.uniform(-1.0, 1.0, (calls, n, 2)).astype(np.float32):
            venv.step(a)
        return calls * n

    return step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="OccGrid-Maze-v0")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 8, 64, 256])
    parser.add_argument("--steps", type=int, default=6000, help="robot steps per variant")
    parser.add_argument("--turn", type=int, default=500, help="robot steps per variant per turn")
    parser.add_argument("--env-kwargs", default="{}", help="JSON keyword arguments of make")
    args = parser.parse_args()
    kwargs = json.loads(args.env_kwargs)
    variants: dict[str, Callable[[int], int]] = {"single": single_stepper(args.env, kwargs)}
    for n in args.sizes:
        variants[f"N={n}"] = vector_stepper(args.env, n, kwargs)
    for step in variants.values():  # warm-up: compiled kernels, lazily built sample blocks
        step(max(args.turn // 5, 1))
    stepped = dict.fromkeys(variants, 0)
    spent = dict.fromkeys(variants, 0.0)
    while min(stepped.values()) < args.steps:
        for name, step in variants.items():
            start = time.process_time()
            stepped[name] += step(args.turn)
            spent[name] += time.process_time() - start
    rates = {name: stepped[name] / spent[name] for name in variants}
    single = rates.pop("single")
    print(f"{args.env} {kwargs or ''}")
    print(f"single env: {single:,.0f} steps per CPU s ({stepped['single']:,} steps, in turns)")
    print("  N | robot steps per CPU s | x single")
    for name, rate in rates.items():
        print(f"{name[2:]:>3} | {rate:>21,.0f} | {rate / single:>8.2f}")


if __name__ == "__main__":
    main()
