"""Milliseconds per decision (``act``) of the planning explorers, beside another checkout.

Each explorer runs one benchmark-like episode per world and seed (``OccGrid-v0`` with the
world's name, coverage target 0.99, ``--sim-time`` simulated seconds at most), the env's own
step timed apart from the explorer's ``act``. Times are CPU seconds of this process
(``time.process_time``), so other load on the machine disturbs them less than wall clock.

All episodes advance in turns of ``--chunk`` steps; with ``--baseline DIR`` a child process
runs the same episodes on another checkout of the project (e.g. a ``git worktree`` of an older
commit) in the same turns, so a change of load hits both sides alike. Beside the times the
script prints each episode's length, final coverage and a digest of its actions: equal
digests mean the two checkouts took the same decisions at every step.

An explorer may carry the benchmark's ``@KEY=VALUE`` options
(``frontier@mapper_kind=scan_matching``); a ``--baseline`` checkout must know them too. The
env gets the observations the explorer reads (``ppo``: its policy's map images), and torch
runs one thread, as in the benchmark's workers.

Usage: python scripts/bench_explorers_speed.py [--explorers value_iteration frontier]
       [--worlds maze office] [--seeds 0] [--sim-time 300] [--chunk 100] [--baseline DIR]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from baseline_worker import start_worker

import occgrid_env  # noqa: F401  (registers the ids)
from agents import make_explorer
from agents.bench.runs import explorer_env_kwargs, parse_explorer


@dataclass
class Episode:
    """One explorer's episode in one world, advanced a chunk at a time."""

    explorer: str
    world: str
    seed: int
    max_steps: int
    act_s: float = 0.0
    env_s: float = 0.0
    steps: int = 0
    coverage: float = 0.0
    done: bool = False
    digest: Any = field(default_factory=hashlib.sha1)
    _state: dict[str, Any] = field(default_factory=dict)

    def start(self) -> None:
        """Build the env and the explorer and reset both (not timed)."""
        spec = parse_explorer(self.explorer)
        env = gym.make(
            "OccGrid-v0",
            world=self.world,
            coverage_target=0.99,
            max_episode_steps=self.max_steps,
            disable_env_checker=True,
            **explorer_env_kwargs(spec),  # what the explorer reads (a policy's map images)
        )
        explorer = make_explorer(spec.name, env, **spec.kwargs)
        if "torch" in sys.modules:  # as the benchmark's workers: one thread per process
            sys.modules["torch"].set_num_threads(1)
        obs, info = env.reset(seed=self.seed)
        env.action_space.seed(self.seed)
        explorer.reset(seed=self.seed)
        self._state = {"env": env, "explorer": explorer, "obs": obs}
        self.coverage = float(info["coverage"])

    def advance(self, n: int) -> None:
        """Up to ``n`` more steps (none once the episode has ended)."""
        env, explorer, obs = self._state["env"], self._state["explorer"], self._state["obs"]
        clock = time.process_time
        for _ in range(n):
            if self.done:
                break
            t0 = clock()
            action = explorer.act(obs)
            t1 = clock()
            obs, _, terminated, truncated, info = env.step(action)
            t2 = clock()
            self.act_s += t1 - t0
            self.env_s += t2 - t1
            self.steps += 1
            self.digest.update(np.asarray(action, dtype=np.float32).tobytes())
            self.coverage = float(info["coverage"])
            self.done = bool(terminated or truncated)
        self._state["obs"] = obs

    def row(self) -> str:
        """Tab-separated figures: act ms, env ms, steps, coverage, digest."""
        n = max(1, self.steps)
        return "\t".join(
            [
                f"{1e3 * self.act_s / n:.4f}",
                f"{1e3 * self.env_s / n:.4f}",
                str(self.steps),
                f"{self.coverage:.6f}",
                self.digest.hexdigest()[:12],
            ]
        )


def make_episodes(args: argparse.Namespace) -> list[Episode]:
    """Every explorer x world x seed, started, after an untimed warm-up of each explorer.

    The warm-up (100 steps in the tiny world) loads or compiles the numba kernels, which
    would otherwise land in the first timed episode.
    """
    for explorer in args.explorers:
        warm = Episode(explorer, "tiny", 0, 100)
        warm.start()
        warm.advance(100)
    episodes = []
    for explorer in args.explorers:
        for world in args.worlds:
            for seed in args.seeds:
                steps = max(1, int(round(args.sim_time / 0.1)))
                episode = Episode(explorer, world, seed, steps)
                episode.start()
                episodes.append(episode)
    return episodes


def worker(args: argparse.Namespace) -> None:
    """Serve ``INDEX\tSTEPS`` lines from stdin; ``END`` prints every episode's row."""
    episodes = make_episodes(args)
    print(len(episodes), flush=True)
    for line in sys.stdin:
        if line.strip() == "END":
            for episode in episodes:
                print(episode.row(), flush=True)
            return
        index, steps = line.rstrip("\n").split("\t")
        episodes[int(index)].advance(int(steps))
        print(int(episodes[int(index)].done), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--explorers", nargs="+", default=["value_iteration", "frontier"])
    parser.add_argument("--worlds", nargs="+", default=["maze", "office"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--sim-time", type=float, default=300.0, help="simulated s at most")
    parser.add_argument("--chunk", type=int, default=100, help="steps per turn")
    parser.add_argument("--baseline", help="another checkout to run in the same turns")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args)
        return
    child = None
    if args.baseline:
        forwarded = [
            "--explorers",
            *args.explorers,
            "--worlds",
            *args.worlds,
            "--seeds",
            *map(str, args.seeds),
            "--sim-time",
            str(args.sim_time),
        ]
        child = start_worker(__file__, args.baseline, forwarded)
        assert child.stdout is not None
        child.stdout.readline()
    episodes = make_episodes(args)
    there_done = [child is None] * len(episodes)

    def ask(line: str) -> str:
        assert child is not None and child.stdin is not None and child.stdout is not None
        child.stdin.write(line + "\n")
        child.stdin.flush()
        return child.stdout.readline().rstrip("\n")

    while not all(e.done for e in episodes) or not all(there_done):
        for k, episode in enumerate(episodes):
            episode.advance(args.chunk)
            if not there_done[k]:
                there_done[k] = ask(f"{k}\t{args.chunk}") == "1"
    rows_there: list[str] = []
    if child is not None:
        assert child.stdout is not None
        rows_there.append(ask("END"))
        rows_there += [child.stdout.readline().rstrip("\n") for _ in range(len(episodes) - 1)]
        child.wait()
    print(f"CPU ms per step; load average {os.getloadavg()[0]:.2f} at the end")
    header = f"{'explorer':16s} {'world':8s} {'seed':>4s} {'act ms':>8s} {'env ms':>7s}"
    header += f" {'steps':>6s} {'coverage':>8s} {'actions':>12s}"
    if child is not None:
        header += f" | {'base act':>8s} {'env ms':>7s} {'steps':>6s} {'coverage':>8s}"
        header += f" {'actions':>12s} {'speed-up':>8s}"
    print(header)
    totals: dict[str, list[float]] = {}
    for k, episode in enumerate(episodes):
        act, env_ms, steps, coverage, digest = episode.row().split("\t")
        line = f"{episode.explorer:16s} {episode.world:8s} {episode.seed:4d} {float(act):8.3f}"
        line += f" {float(env_ms):7.3f} {steps:>6s} {float(coverage):8.4f} {digest:>12s}"
        sums = totals.setdefault(episode.explorer, [0.0, 0.0, 0.0, 0.0])
        sums[0] += episode.act_s
        sums[1] += episode.steps
        if child is not None:
            b_act, b_env, b_steps, b_cov, b_digest = rows_there[k].split("\t")
            line += f" | {float(b_act):8.3f} {float(b_env):7.3f} {b_steps:>6s}"
            line += f" {float(b_cov):8.4f} {b_digest:>12s} {float(b_act) / float(act):7.2f}x"
            sums[2] += float(b_act) * int(b_steps) / 1e3
            sums[3] += int(b_steps)
        print(line)
    for explorer, (act_s, n_steps, base_s, base_steps) in totals.items():
        mean = 1e3 * act_s / n_steps
        summary = f"{explorer}: {mean:.3f} ms per act over {int(n_steps)} steps"
        if child is not None:
            base = 1e3 * base_s / base_steps
            summary += f"; baseline {base:.3f} ms over {int(base_steps)} steps"
            summary += f" ({base / mean:.2f}x)"
        print(summary)


if __name__ == "__main__":
    main()
