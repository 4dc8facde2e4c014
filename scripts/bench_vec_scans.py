"""The vector env's batched grid pass against its per-robot grid updates, in one process.

Steps one ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``
with random actions and switches, between rounds, how it updates its robots' grids: in one
compiled pass (``BeamModel.scan_into_batch``) or robot by robot (``scan_into``, the single
env's path), by setting ``occgrid_env.vector._LEAST_BATCHED_SCANS``. Both paths give the
same grids bit for bit (tests/test_vector.py), so the env's state is shared and only the
CPU time (time.process_time) per round differs; the rounds alternate which path goes
first, and the first round of each is a warm-up. Prints CPU us per robot step of each path
and their ratio.

Usage: python scripts/bench_vec_scans.py [--env OccGrid-Maze-v0] [--sizes 1 2 4 8 64 256]
       [--rounds 30] [--round-steps 640] [--env-kwargs '{"observe_ego_map": true}']
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import occgrid_env.vector as vector

#: ``_LEAST_BATCHED_SCANS`` for each path.
PATHS = {"batched": 1, "per-robot": 2**62}


def measure(
    env_id: str, n: int, rounds: int, round_steps: int, kwargs: dict[str, object]
) -> dict[str, float]:
    """CPU us per robot step of each path, for a vector env of ``n`` sub-envs."""
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    calls = max(2, round_steps // n)
    spent = dict.fromkeys(PATHS, 0.0)
    before = vector._LEAST_BATCHED_SCANS
    try:
        for r in range(rounds + 1):
            order = list(PATHS) if r % 2 else list(PATHS)[::-1]
            for name in order:
                vector._LEAST_BATCHED_SCANS = PATHS[name]
                actions = rng.uniform(-1.0, 1.0, (calls, n, 2)).astype(np.float32)
                start = time.process_time()
                for a in actions:
                    venv.step(a)
                if r:  # round 0 warms both paths up
                    spent[name] += time.process_time() - start
    finally:
        vector._LEAST_BATCHED_SCANS = before
        venv.close()
    return {name: 1e6 * t / (rounds * calls * n) for name, t in spent.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="OccGrid-Maze-v0")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 4, 8, 64, 256])
    parser.add_argument("--rounds", type=int, default=30, help="timed rounds per path")
    parser.add_argument("--round-steps", type=int, default=640, help="robot steps per round")
    parser.add_argument("--env-kwargs", default="{}", help="JSON keyword arguments of make")
    args = parser.parse_args()
    kwargs = json.loads(args.env_kwargs)
    print(f"{args.env}{' ' + json.dumps(kwargs) if kwargs else ''}: CPU us per robot step")
    print("  N | batched | per-robot | per-robot / batched")
    for n in args.sizes:
        us = measure(args.env, n, args.rounds, args.round_steps, kwargs)
        ratio = us["per-robot"] / us["batched"]
        print(f"{n:>3} | {us['batched']:>7.1f} | {us['per-robot']:>9.1f} | {ratio:>19.2f}")


if __name__ == "__main__":
    main()
