"""Coverage, time to 95 % coverage and decision cost of the classic explorers.

Runs each explorer on each world for each seed with the env's default (noisy) settings, for
the paper's time on that world (open 8, maze 22, office 20 minutes simulated), and prints one
line per episode and a summary per world and explorer. Not a test: it prints numbers.

Examples::

    python scripts/bench_explorers.py
    python scripts/bench_explorers.py --worlds maze --explorers value_iteration,preset=paper
    python scripts/bench_explorers.py --explorers frontier random --seeds 0 1 2 3 4

An explorer is ``NAME`` or ``NAME,key=value,...`` (values parsed as Python literals where
possible), e.g. ``value_iteration,preset=paper,update_interval=20``.
"""

from __future__ import annotations

import argparse
import ast
import math
import time
from typing import Any

import gymnasium as gym
import numpy as np

import occgrid_env  # noqa: F401  (registers the env ids)
from agents import make_explorer

# The paper's average exploration times (section 7), in seconds of simulated time.
PAPER_SECONDS = {"open": 8 * 60, "maze": 22 * 60, "office": 20 * 60}
DEFAULT_SECONDS = 10 * 60


def parse_explorer(spec: str) -> tuple[str, dict[str, Any]]:
    """``"name,key=value,..."`` -> (name, kwargs)."""
    name, *items = spec.split(",")
    kwargs: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep:
            raise SystemExit(f"explorer option {item!r} in {spec!r} must be key=value")
        try:
            kwargs[key] = ast.literal_eval(raw)
        except (ValueError, SyntaxError):
            kwargs[key] = raw
    return name, kwargs


def run_episode(
    world: str, spec: str, seed: int, seconds: float, env_kwargs: dict[str, Any]
) -> dict[str, Any]:
    """One episode: coverage, time to 95 %, mean act wall and CPU time, collisions, grid."""
    name, kwargs = parse_explorer(spec)
    env = gym.make("OccGrid-v0", world=world, max_episode_steps=None, **env_kwargs)
    explorer = make_explorer(name, env, **kwargs)
    obs, info = env.reset(seed=seed)
    explorer.reset(seed)
    dt = explorer.control_dt
    n_steps = int(round(seconds / dt))
    t95 = math.nan
    act_time = 0.0
    act_cpu = 0.0
    steps = 0
    for _ in range(n_steps):
        start, start_cpu = time.perf_counter(), time.process_time()
        action = explorer.act(obs)
        act_time += time.perf_counter() - start
        act_cpu += time.process_time() - start_cpu
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        if math.isnan(t95) and info["coverage"] >= 0.95:
            t95 = info["sim_time"]
        if terminated or truncated:
            break
    env.close()
    return {
        "coverage": float(info["coverage"]),
        "t95": t95,
        "act_ms": 1e3 * act_time / max(steps, 1),
        "act_cpu_ms": 1e3 * act_cpu / max(steps, 1),
        "collisions": float(info["collisions"]),
        "grid": f"{explorer.grid.shape[0]}x{explorer.grid.shape[1]}",
    }


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--worlds", nargs="+", default=["open", "maze", "office"])
    parser.add_argument(
        "--explorers",
        nargs="+",
        default=["value_iteration", "value_iteration,preset=paper", "frontier", "random"],
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument(
        "--seconds", type=float, default=None, help="simulated time (default: the paper's)"
    )
    parser.add_argument(
        "--env", nargs="*", default=[], help="env overrides as section.key=value (JSON-ish)"
    )
    args = parser.parse_args(argv)
    env_kwargs: dict[str, Any] = {}
    for item in args.env:
        key, _, raw = item.partition("=")
        section, _, field = key.partition(".")
        value = ast.literal_eval(raw)
        if field:
            env_kwargs.setdefault(section, {})[field] = value
        else:
            env_kwargs[section] = value

    # The env settings the numbers hold for (defaults unless --env overrides them).
    config = gym.make("OccGrid-v0", world="open", **env_kwargs).unwrapped.config
    print(f"odometry: {config.odometry}\nsonar: {config.sonar}\n")
    print(
        f"{'world':8} {'explorer':40} {'seed':>4} {'cov':>6} {'t95 s':>7} {'act ms':>7} "
        f"{'cpu ms':>7} {'coll':>5}"
    )
    summary: list[tuple[str, str, list[dict[str, Any]]]] = []
    grid_shape: dict[str, str] = {}
    for world in args.worlds:
        seconds = args.seconds or PAPER_SECONDS.get(world, DEFAULT_SECONDS)
        for spec in args.explorers:
            results = []
            for seed in args.seeds:
                r = run_episode(world, spec, seed, seconds, env_kwargs)
                results.append(r)
                grid_shape[world] = r["grid"]
                print(
                    f"{world:8} {spec:40} {seed:4d} {r['coverage']:6.3f} {r['t95']:7.1f} "
                    f"{r['act_ms']:7.3f} {r['act_cpu_ms']:7.3f} {int(r['collisions']):5d}",
                    flush=True,
                )
            summary.append((world, spec, results))
    print("\nsummary (paper's times: open 480 s, maze 1320 s, office 1200 s)")
    print(
        f"{'world':8} {'explorer':40} {'min cov':>7} {'>=95% in':>8} {'mean t95':>8} "
        f"{'max t95':>8} {'act ms':>7} {'cpu ms':>7} {'grid':>9}"
    )
    for world, spec, results in summary:
        cov = [r["coverage"] for r in results]
        t95 = [r["t95"] for r in results]
        ok = sum(not math.isnan(t) for t in t95)
        done = [t for t in t95 if not math.isnan(t)]
        mean_t = float(np.mean(done)) if done else math.nan
        max_t = float(np.max(done)) if done else math.nan
        ms = float(np.mean([r["act_ms"] for r in results]))
        cpu = float(np.mean([r["act_cpu_ms"] for r in results]))
        print(
            f"{world:8} {spec:40} {min(cov):7.3f} {ok:4d}/{len(results):<3d} {mean_t:8.1f} "
            f"{max_t:8.1f} {ms:7.3f} {cpu:7.3f} {grid_shape[world]:>9}"
        )


if __name__ == "__main__":
    main()
