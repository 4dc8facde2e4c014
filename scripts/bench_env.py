"""Env steps per second beside the floor measured in the same run.

The floor (REFERENCE.md): one bare pymunk step, 24 ray casts and one scatter update of a
150 x 150 float32 grid with precomputed flat offsets, per control step. The env's step does
that and everything else (wheels, odometry, the inverse sensor model, the true-pose mask,
coverage, observation, info).

Rates are per second of this process's CPU time (time.process_time), so other load on
the machine disturbs them less than wall-clock rates.

Usage: python scripts/bench_env.py [--env OccGrid-Maze-v0] [--steps 20000]
"""

from __future__ import annotations

import argparse
import math
import time

import gymnasium as gym
import numpy as np
import pymunk

import occgrid_env  # noqa: F401  (registers the ids)


def floor_steps_per_second(env_id: str, steps: int) -> float:
    """Bare pymunk step + 24 public-API rays + one np.add.at scatter, per step.

    Uses the env's own world (same walls, same start pose) so the rays hit what the env's
    rays hit, and a scatter of 1,300 precomputed offsets (a 24-beam scan, REFERENCE.md).
    """
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    space, body = env.physics.space, env.physics.body
    ray_filter = pymunk.ShapeFilter(mask=0b10)
    angles = (np.arange(24) * (2 * math.pi / 24)).tolist()
    r0, r1 = 0.0275, 0.0275 + 0.15
    grid = np.zeros(150 * 150, dtype=np.float32)
    rng = np.random.default_rng(0)
    offsets = rng.integers(0, 150 * 150, size=1300)
    values = rng.normal(size=1300).astype(np.float32)
    start = time.process_time()
    for _ in range(steps):
        space.step(0.1)
        x, y = body.position
        for a in angles:
            c, s = math.cos(a), math.sin(a)
            space.segment_query_first(
                (x + r0 * c, y + r0 * s), (x + r1 * c, y + r1 * s), 0.0, ray_filter
            )
        np.add.at(grid, offsets, values)
    return steps / (time.process_time() - start)


def env_steps_per_second(env_id: str, steps: int, **kwargs: object) -> float:
    """Full env steps with random actions (resets included)."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(1000)]
    start = time.process_time()
    for i in range(steps):
        _, _, terminated, truncated, _ = env.step(actions[i % 1000])
        if terminated or truncated:
            env.reset()
    rate = steps / (time.process_time() - start)
    env.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="OccGrid-Maze-v0")
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    # Best of --repeats (as timeit does): the least disturbed run of each.
    floor = max(floor_steps_per_second(args.env, args.steps) for _ in range(args.repeats))
    full = max(env_steps_per_second(args.env, args.steps) for _ in range(args.repeats))
    local = max(
        env_steps_per_second(args.env, args.steps // 4, observe_local_map=True)
        for _ in range(args.repeats)
    )
    both = max(
        env_steps_per_second(
            args.env, args.steps // 4, observe_local_map=True, observe_ego_map=True
        )
        for _ in range(args.repeats)
    )
    print(f"floor (pymunk step + 24 rays + 1 scatter): {floor:8.0f} steps/s")
    print(f"{args.env} (random actions):          {full:8.0f} steps/s")
    print(f"{args.env} + local_map observation:   {local:8.0f} steps/s")
    print(f"{args.env} + local_map + ego_map:     {both:8.0f} steps/s")
    print(f"ratio floor / env:                      {floor / full:8.2f}x (target <= 2)")


if __name__ == "__main__":
    main()
