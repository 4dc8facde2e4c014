"""Map accuracy and odometry error of exploration runs, with ideal or default odometry.

Runs one explorer on world specs (as the benchmark names them: ``maze``, ``gen:rooms:12``,
...) for a fixed simulated time and prints, per run, the map accuracy of the env's grid and
of the explorer's own map (occupied precision / recall / F1 at a 2 cm tolerance, free
precision, 95th percentile wall distance; see :func:`occgrid_env.metrics.map_accuracy`) and
the odometry's final position error (m and % of the route) and largest heading error.

Usage:
    python scripts/map_accuracy.py --explorer frontier@localize=false --odometry ideal \\
        --worlds gen:maze:101,gen:rooms:102,gen:mixed:103 --seeds 1 --sim-time 120
    python scripts/map_accuracy.py --explorer value_iteration --worlds maze,office \\
        --seeds 3 --sim-time 300
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import occgrid_env  # noqa: F401  (registers the env ids)
from agents.base import make_explorer
from agents.bench.runs import parse_explorer, parse_world
from occgrid_env.config import OdometryConfig
from occgrid_env.metrics import MapAccuracy, pose_error
from occgrid_env.worlds import save_ros_map


def run(
    explorer_label: str, world_label: str, seed: int, sim_time: float, ideal: bool, folder: Path
) -> dict[str, Any]:
    """One run; returns its scores."""
    spec = parse_explorer(explorer_label)
    world_spec = parse_world(world_label)
    world = world_spec.resolve(seed)
    if world is None:
        world_cfg: dict[str, Any] = {"name": world_spec.name}
    else:
        path = folder / f"world-{seed}-{abs(hash(world_label))}.yaml"
        save_ros_map(path, world.occupied, world.resolution, world.origin)
        world_cfg = {"name": str(path), "start_pose": world.start_pose}
    kwargs: dict[str, Any] = {"world": world_cfg, "disable_env_checker": True}
    if ideal:
        kwargs["odometry"] = OdometryConfig.ideal()
    env = gym.make("OccGrid-v0", **kwargs)
    explorer = make_explorer(spec.name, env, **spec.kwargs)
    obs, info = env.reset(seed=seed)
    explorer.reset(seed=seed)
    unwrapped: Any = env.unwrapped
    steps = int(round(sim_time / unwrapped.config.robot.control_dt))
    route = 0.0
    heading_max = 0.0
    previous = np.asarray(info["true_pose"])
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(explorer.act(obs))
        true = np.asarray(info["true_pose"])
        route += math.hypot(*(true[:2] - previous[:2]))
        previous = true
        heading_max = max(heading_max, pose_error(true, info["estimated_pose"])[1])
        if terminated or truncated:
            break
    position, _ = pose_error(info["true_pose"], info["estimated_pose"])
    own = explorer.own_map
    result = {
        "world": world_label,
        "seed": seed,
        "coverage": float(info["coverage"]),
        "env": unwrapped.map_accuracy(),
        "own": None if own is None else unwrapped.map_accuracy(own),
        "route_m": route,
        "position_error_m": position,
        "position_error_pct": 100.0 * position / route if route > 0 else math.nan,
        "heading_error_max_deg": math.degrees(heading_max),
    }
    env.close()
    return result


def _fmt(acc: MapAccuracy | None) -> str:
    if acc is None:
        return f"{'—':>29}"

    def num(value: float | None, scale: float = 1.0) -> str:
        return "  —  " if value is None else f"{scale * value:5.3f}"

    return (
        f"{num(acc.occ_precision)} {num(acc.occ_recall)} {num(acc.occ_f1)} "
        f"{num(acc.free_precision)} {num(acc.wall_p95_m, 100.0)}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--explorer", default="frontier")
    parser.add_argument("--worlds", default="gen:maze:101,gen:rooms:102,gen:mixed:103")
    parser.add_argument("--seeds", type=int, default=1, help="run seeds 0..N-1 per world")
    parser.add_argument("--sim-time", type=float, default=120.0, help="simulated seconds")
    parser.add_argument("--odometry", choices=("default", "ideal"), default="default")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for world in args.worlds.split(","):
            for seed in range(args.seeds):
                rows.append(
                    run(
                        args.explorer,
                        world,
                        seed,
                        args.sim_time,
                        args.odometry == "ideal",
                        Path(tmp),
                    )
                )
    head = "occP  occR  F1    freeP p95cm"
    print(f"{args.explorer}, {args.odometry} odometry, {args.sim_time:g} s simulated")
    print(
        f"{'world':<18} {'seed':>4} {'cov':>5}  env grid: {head}  own map: {head}  "
        "route m  pos err m  % route  heading max deg"
    )
    for r in rows:
        print(
            f"{r['world']:<18} {r['seed']:>4} {r['coverage']:5.3f}  {'':10}{_fmt(r['env'])}  "
            f"{'':9}{_fmt(r['own'])}  {r['route_m']:7.2f}  {r['position_error_m']:9.3f}  "
            f"{r['position_error_pct']:7.2f}  {r['heading_error_max_deg']:15.1f}"
        )


if __name__ == "__main__":
    main()
