"""Vector env steps per CPU second beside the single env, in one process.

For each N, ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``
steps with random actions (resets included, the registration's time limit) for about the
same number of robot steps as the single env (``gymnasium.make(id)``) measured in the same
run; the ratio is robot steps per CPU second of the vector env over the single env's. Rates
are per second of this process's CPU time (time.process_time), so other load on the machine
disturbs them less than wall-clock rates; the single env is measured again after the vector
envs and the mean of its two rates is the reference.

Usage: python scripts/bench_vec_env.py [--env OccGrid-Maze-v0] [--sizes 1 8 64 256]
       [--steps 6000] [--env-kwargs '{"observe_ego_map": true}']
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import occgrid_env  # noqa: F401  (registers the ids)


def single_rate(env_id: str, steps: int, kwargs: dict[str, object]) -> float:
    """Single-env steps per CPU second (random actions, resets included)."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, (steps, 2)).astype(np.float32)
    for a in actions[: steps // 10]:  # warm-up: compiled kernels, lazily built tables
        env.step(a)
    start = time.process_time()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return steps / (time.process_time() - start)


def vector_rate(env_id: str, n: int, steps: int, kwargs: dict[str, object]) -> float:
    """Robot steps per CPU second of the vector env with ``n`` sub-envs."""
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    venv.reset(seed=0)
    calls = max(steps // n, 20)
    rng = np.random.default_rng(0)
    for _ in range(max(calls // 10, 2)):
        venv.step(rng.uniform(-1.0, 1.0, (n, 2)).astype(np.float32))
    actions = rng.uniform(-1.0, 1.0, (calls, n, 2)).astype(np.float32)
    start = time.process_time()
    for a in actions:
        venv.step(a)
    rate = calls * n / (time.process_time() - start)
    venv.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="OccGrid-Maze-v0")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 8, 64, 256])
    parser.add_argument("--steps", type=int, default=6000, help="robot steps per measurement")
    parser.add_argument("--env-kwargs", default="{}", help="JSON keyword arguments of make")
    args = parser.parse_args()
    kwargs = json.loads(args.env_kwargs)
    before = single_rate(args.env, args.steps, kwargs)
    rates = {n: vector_rate(args.env, n, args.steps, kwargs) for n in args.sizes}
    after = single_rate(args.env, args.steps, kwargs)
    single = 0.5 * (before + after)
    print(f"{args.env} {kwargs or ''}")
    print(f"single env: {single:,.0f} steps per CPU s (before {before:,.0f}, after {after:,.0f})")
    print("  N | robot steps per CPU s | x single")
    for n, rate in rates.items():
        print(f"{n:>3} | {rate:>21,.0f} | {rate / single:>8.2f}")


if __name__ == "__main__":
    main()
