"""Env steps per CPU second beside the floor, all measured interleaved in the same run.

The floor: one bare pymunk step, 24 ray casts and one scatter update of a 150 x 150 float32
grid with 1,300 precomputed flat offsets, per control step. The env's step does that and
everything else (wheels, odometry, the inverse sensor model, the true-pose mask, coverage,
observation, info).

Rates are per second of this process's CPU time (``time.process_time``), so other load on the
machine disturbs them less than wall-clock rates. The floor and every env variant run in
turns, ``--chunk`` steps each, until each has run ``--steps``; a change of load during the
run then hits all of them alike instead of whichever ran at the time, which keeps the ratio
steady on a shared machine. Each variant keeps its own env (resets included).

Variants: the env without map observations; with ``local_map``; with ``local_map`` and
``ego_map`` (the shipped PPO policy's observation); the same with the observation computed
on every 4th step only, as ``agents.ppo.ActionRepeat(env, 4)`` asks for it (rates in env
steps).

``--baseline DIR`` also runs the same variants on another checkout of the project (e.g. a
``git worktree`` of an older commit) in a child process, in the same turns, and prints its
rates beside this checkout's: a before/after comparison under the same load.

Usage: python scripts/bench_env.py [--env OccGrid-Maze-v0] [--steps 20000] [--chunk 500]
       [--baseline DIR]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pymunk
from baseline_worker import start_worker

import occgrid_env  # noqa: F401  (registers the ids)
from occgrid_env.khepera import ROBOT_RADIUS


def floor_runner(env_id: str) -> Callable[[int], None]:
    """Bare pymunk step + 24 public-API rays + one np.add.at scatter, per step.

    Uses the env's own world (same walls, same start pose) so the rays hit what the env's
    rays hit, and a scatter of 1,300 precomputed offsets (a 24-beam scan).
    """
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    space, body = env.physics.space, env.physics.body
    ray_filter = pymunk.ShapeFilter(mask=0b10)
    angles = (np.arange(24) * (2 * math.pi / 24)).tolist()
    r0, r1 = ROBOT_RADIUS, ROBOT_RADIUS + 0.15
    grid = np.zeros(150 * 150, dtype=np.float32)
    rng = np.random.default_rng(0)
    offsets = rng.integers(0, 150 * 150, size=1300)
    values = rng.normal(size=1300).astype(np.float32)

    def run(steps: int) -> None:
        for _ in range(steps):
            space.step(0.1)
            x, y = body.position
            for a in angles:
                c, s = math.cos(a), math.sin(a)
                space.segment_query_first(
                    (x + r0 * c, y + r0 * s), (x + r1 * c, y + r1 * s), 0.0, ray_filter
                )
            np.add.at(grid, offsets, values)

    return run


def env_runner(env_id: str, observe_every: int = 1, **kwargs: object) -> Callable[[int], None]:
    """Full env steps with random actions (resets included).

    Args:
        env_id: The env.
        observe_every: Compute the observation on every n-th step only (the others are told
            to skip it, as ActionRepeat does for the held steps of an action).
        **kwargs: For ``gymnasium.make``.
    """
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(1000)]
    unwrapped = env.unwrapped
    assert isinstance(unwrapped, occgrid_env.OccGridEnv)
    count = [0]

    def run(steps: int) -> None:
        i = count[0]
        for _ in range(steps):
            if (i + 1) % observe_every:
                unwrapped.skip_next_observation()
            _, _, terminated, truncated, _ = env.step(actions[i % 1000])
            i += 1
            if terminated or truncated:
                env.reset()
        count[0] = i

    return run


def make_runners(env_id: str) -> dict[str, Callable[[int], None]]:
    """Every variant by name (the skipping one only where the env can skip observations)."""
    maps = {"observe_local_map": True, "observe_ego_map": True}
    runners = {
        "floor (pymunk step + 24 rays + 1 scatter)": floor_runner(env_id),
        f"{env_id} (random actions)": env_runner(env_id),
        "+ local_map observation": env_runner(env_id, observe_local_map=True),
        "+ local_map + ego_map": env_runner(env_id, **maps),  # type: ignore[arg-type]
    }
    if hasattr(occgrid_env.OccGridEnv, "skip_next_observation"):
        runners["+ both, observed every 4th step"] = env_runner(env_id, 4, **maps)  # type: ignore[arg-type]
    for run in runners.values():  # warm up: compiled kernels, sample blocks, caches
        run(200)
    return runners


def timed(run: Callable[[int], None], steps: int) -> float:
    """CPU seconds of ``run(steps)``."""
    start = time.process_time()
    run(steps)
    return time.process_time() - start


def worker(env_id: str) -> None:
    """Serve ``NAME\tSTEPS`` lines from stdin with the CPU seconds taken, for --baseline."""
    runners = make_runners(env_id)
    print("\t".join(runners), flush=True)
    for line in sys.stdin:
        name, steps = line.rstrip("\n").split("\t")
        print(timed(runners[name], int(steps)), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="OccGrid-Maze-v0")
    parser.add_argument("--steps", type=int, default=20000, help="steps per variant")
    parser.add_argument("--chunk", type=int, default=500, help="steps per turn")
    parser.add_argument("--baseline", help="another checkout to measure in the same turns")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.env)
        return
    child = None
    names_there: list[str] = []
    if args.baseline:
        child = start_worker(__file__, args.baseline, ["--env", args.env])
        assert child.stdout is not None
        names_there = child.stdout.readline().rstrip("\n").split("\t")
    runners = make_runners(args.env)
    seconds = dict.fromkeys(runners, 0.0)
    seconds_there = dict.fromkeys(names_there, 0.0)
    done = 0
    while done < args.steps:
        n = min(args.chunk, args.steps - done)
        for name, run in runners.items():
            seconds[name] += timed(run, n)
            if child is not None and name in seconds_there:
                assert child.stdin is not None and child.stdout is not None
                child.stdin.write(f"{name}\t{n}\n")
                child.stdin.flush()
                seconds_there[name] += float(child.stdout.readline())
        done += n
    if child is not None:
        assert child.stdin is not None
        child.stdin.close()
        child.wait()
    rates = {name: args.steps / s for name, s in seconds.items()}
    rates_there = {name: args.steps / s for name, s in seconds_there.items()}
    header = f"{'steps per CPU second':44s} {'this':>8s}"
    if child is not None:
        header += f" {'baseline':>9s}"
    print(header)
    for name, rate in rates.items():
        line = f"{name:44s} {rate:8.0f}"
        if child is not None:
            line += f" {rates_there[name]:9.0f}" if name in rates_there else f" {'-':>9s}"
        print(line)
    floor, full = list(rates.values())[:2]
    line = f"{'ratio floor / env':44s} {floor / full:7.2f}x"
    if child is not None:
        there = list(rates_there.values())
        line += f" {there[0] / there[1]:8.2f}x"
    print(line + "  (target <= 2)")


if __name__ == "__main__":
    main()
