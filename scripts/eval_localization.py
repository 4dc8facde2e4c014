"""Own-map accuracy and pose error of the value-iteration explorer's scan-matched map.

Runs the value-iteration explorer (default preset, planning on its own map) for a fixed
simulated time on each world and seed, with the env's default odometry, and prints for the
env's grid (drawn at raw odometry) and for the explorer's own map: occupied precision
(belief-occupied explored cells within 2 cm of a true obstacle), occupied recall (true
boundary cells the sonar hit, seen from the true pose, with a belief-occupied cell within
2 cm) and their F1; and the position error of raw odometry and of the matched pose (at the
end and the largest along the run).

``--mapper correlative`` (the default here) gives the explorer
:class:`agents.scan_matching.CorrelativeMapper` as its own mapper, ``--mapper
scan_matching`` the explorers' default :class:`agents.localization.ScanMatchingMapper`;
the explorer plans on that map.

Usage:
    python scripts/eval_localization.py --worlds maze,office,gen:maze:11:size=1.5 \\
        --seeds 0 --seconds 300 --mapper correlative
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from agents import make_explorer
from agents.bench.runs import _make_env, parse_world
from agents.localization import MAPPER_KINDS
from occgrid_env.mapping import OccupancyGrid

TOLERANCE = 0.02


def accuracy(grid: OccupancyGrid, occupied: np.ndarray, sensed: np.ndarray) -> dict[str, float]:
    """Occupied precision, recall and F1 within :data:`TOLERANCE` of the truth."""
    res = grid.resolution
    belief = grid.explored & (grid.probabilities >= 0.65)
    to_truth = ndimage.distance_transform_edt(~occupied) * res
    to_belief = ndimage.distance_transform_edt(~belief) * res
    precision = float(np.mean(to_truth[belief] <= TOLERANCE + 1e-9)) if belief.any() else 0.0
    recall = float(np.mean(to_belief[sensed] <= TOLERANCE + 1e-9)) if sensed.any() else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    return {"precision": precision, "recall": recall, "f1": f1}


def run(world: str, seed: int, seconds: float, mapper: str, folder: Path) -> dict[str, Any]:
    """One episode; returns the figures."""
    env = _make_env(parse_world(world), seed, folder, 1.0, int(round(seconds / 0.1)), {})
    explorer: Any = make_explorer("value_iteration", env)
    explorer.mapper_kind = mapper
    obs, info = env.reset(seed=seed)
    explorer.reset(seed=seed)
    u: Any = env.unwrapped
    angles = np.asarray(explorer.sonar_angles)
    hit = np.zeros(u.grid.shape, dtype=bool)
    err_odo, err_own = [], []
    start = time.process_time()
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(explorer.act(obs))
        done = terminated or truncated
        true = info["true_pose"]
        err_odo.append(math.hypot(*(info["estimated_pose"][:2] - true[:2])))
        err_own.append(math.hypot(*(explorer.mapper.pose[:2] - true[:2])))
        ranges = obs["sonar"].astype(np.float64)
        echo = ranges < u.config.sonar.max_range
        d = ranges[echo] + explorer.robot_radius
        a = angles[echo] + true[2]
        flat, inside = u.grid.flat_cells(true[0] + d * np.cos(a), true[1] + d * np.sin(a))
        hit.reshape(-1)[flat[inside]] = True
    cpu = time.process_time() - start
    sensed = u.truth.visible_occupied & ndimage.binary_dilation(hit, np.ones((3, 3), bool))
    env.close()
    return {
        "env": accuracy(u.grid, u.truth.occupied, sensed),
        "own": accuracy(explorer.mapper.grid, u.truth.occupied, sensed),
        "odo_end": err_odo[-1],
        "odo_max": max(err_odo),
        "own_end": err_own[-1],
        "own_max": max(err_own),
        "coverage": float(info["coverage"]),
        "cpu_s": cpu,
    }


def main() -> None:
    """Parse arguments, run, print one line per run."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--worlds", default="maze,office,gen:maze:11:size=1.5,gen:rooms:12:size=1.5"
    )
    parser.add_argument("--seeds", default="0", help="comma-separated run seeds")
    parser.add_argument("--seconds", type=float, default=300.0, help="simulated time per run")
    parser.add_argument("--mapper", choices=MAPPER_KINDS, default="correlative")
    args = parser.parse_args()
    print("world seed | env P R F1 | own P R F1 | odo end/max cm | own end/max cm | cov | cpu s")
    with tempfile.TemporaryDirectory(prefix="eval-loc-") as tmp:
        for world in args.worlds.split(","):
            for seed in (int(s) for s in args.seeds.split(",")):
                r = run(world, seed, args.seconds, args.mapper, Path(tmp))
                e, o = r["env"], r["own"]
                print(
                    f"{world} {seed} | {e['precision']:.2f} {e['recall']:.2f} {e['f1']:.2f} | "
                    f"{o['precision']:.2f} {o['recall']:.2f} {o['f1']:.2f} | "
                    f"{100 * r['odo_end']:.1f}/{100 * r['odo_max']:.1f} | "
                    f"{100 * r['own_end']:.1f}/{100 * r['own_max']:.1f} | "
                    f"{r['coverage']:.2f} | {r['cpu_s']:.1f}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
