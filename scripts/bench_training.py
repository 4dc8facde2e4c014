"""Training throughput: env steps per second during PPO ``learn`` beside the raw env's.

Measured in one run, on the same config (env id, env kwargs, observation keys, n_envs, vec env
kind, PPO hyperparameters and the CNN policy):

* ``raw env``: one env stepped with random actions (no policy, no vec env);
* ``vec env``: the n_envs vec env (with VecNormalize) stepped with random actions;
* ``learn``: ``PPO.learn`` end to end, split into rollout collection (policy inference + env
  steps) and the gradient phase.

Each path is warmed up first, untimed (a tenth of the vec env's steps, one rollout and its
update of ``learn``), so that first-use work (numba's typed lists, oneDNN's choice of
convolution kernels, the sensor model's sample blocks) lands in no row: the rows are the
rates of a long training run.

The vec env and learn rows are measured for each ``--paths`` entry in turn in the same run
(``dummy``: SB3's DummyVecEnv of wrapped single envs, the path before the vector env;
``vector``: :class:`agents.training.vector.OccGridVecEnv` over one vector env;
``subproc_vector``: :class:`agents.training.vector.SubprocOccGridVecEnv`, vector envs in
worker processes, ``vec_workers`` of the config or one per core), and the ratio of the
end-to-end rates is printed.

With ``action_repeat`` k each decision is k env steps: rates are in env steps (decisions x k).
Rates are per second of this process's CPU time (``time.process_time``; torch runs one
thread), so other load on a shared machine disturbs the comparison less than wall-clock
rates would; a ``subproc`` or ``subproc_vector`` path is timed by the wall clock (its envs
run in children, whose CPU time this process does not see). ``--wall`` times every path by
the wall clock, so in-process and worker paths compare on the same clock.

Usage::

    python scripts/bench_training.py                                  # configs/ppo_random.yaml
    python scripts/bench_training.py configs/ppo_random.yaml --steps 8192 --paths dummy vector
    python scripts/bench_training.py --wall --paths vector subproc_vector   # worker processes
    python scripts/bench_training.py --paths dummy vector vector dummy      # ABBA, averaged
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from agents.training.train import (
    EnvFactory,
    build_model,
    load_train_config,
    make_vec_env,
    normalize_vec_env,
    parse_set,
    validate,
)
from agents.training.vector import SubprocOccGridVecEnv


class PhaseTimer(BaseCallback):
    """Time spent collecting rollouts (the rest of ``learn`` is the gradient phase)."""

    def __init__(self, clock: Callable[[], float] = time.process_time) -> None:
        super().__init__()
        self.clock = clock
        self.rollout_seconds = 0.0
        self._start = 0.0

    def _on_rollout_start(self) -> None:
        self._start = self.clock()

    def _on_rollout_end(self) -> None:
        self.rollout_seconds += self.clock() - self._start

    def _on_step(self) -> bool:
        return True


def raw_env_rate(factory: EnvFactory, steps: int, seed: int) -> float:
    """Env steps per second of one env (no action repeat) with random actions."""
    env = factory()
    env.action_space.seed(seed)
    env.reset(seed=seed)
    for _ in range(steps // 10):  # warm-up: compiled kernels, the sensor model's tables
        env.step(env.action_space.sample())
    env.reset(seed=seed)
    start = time.process_time()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    rate = steps / (time.process_time() - start)
    env.close()
    return rate


def vec_env_rate(venv: Any, steps: int, clock: Callable[[], float]) -> float:
    """Env steps per second of a vec env with random actions (after an untimed tenth)."""
    venv.reset()
    n = venv.num_envs
    venv.action_space.seed(0)
    actions = [np.array([venv.action_space.sample() for _ in range(n)]) for _ in range(64)]
    for i in range(max(steps // n // 10, 1)):  # warm-up: first-use work of this path
        venv.step(actions[i % 64])
    start = clock()
    for i in range(max(steps // n, 1)):
        venv.step(actions[i % 64])
    return (max(steps // n, 1) * n) / (clock() - start)


def main(argv: Sequence[str] | None = None) -> int:
    """Measure and print the three rates."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("config", nargs="?", default="configs/ppo_random.yaml")
    parser.add_argument("--steps", type=int, help="learn steps (default: 4 rollouts)")
    parser.add_argument("--env-steps", type=int, default=5000, help="raw env steps")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument(
        "--paths", nargs="+", default=["dummy", "vector"], help="vec_env kinds to compare"
    )
    parser.add_argument(
        "--wall", action="store_true", help="time every path by the wall clock, not CPU time"
    )
    args = parser.parse_args(argv)

    end_to_end: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        overrides = parse_set(args.set)
        overrides.update(out_dir=tmp, progress_bar=False, verbose=0, eval_freq=0)
        config = load_train_config(args.config, overrides)
        validate(config)
        th.set_num_threads(config.torch_threads)
        rollout = config.ppo.n_steps * config.n_envs
        steps = args.steps or 4 * rollout
        _, env_kwargs, _ = config.stage_env_kwargs(0)
        factory = EnvFactory(  # the raw env: no action repeat
            config.env_id, env_kwargs, config.observation_keys, config.max_episode_steps
        )
        k = config.action_repeat
        raw = raw_env_rate(factory, args.env_steps, config.seed)
        print(
            f"config {args.config}: {config.env_id}, {config.n_envs} envs, "
            f"keys {list(config.observation_keys)}, torch threads {th.get_num_threads()}, "
            f"action repeat {k}, device {config.device}"
        )
        print("| path | measure | env steps/s | clock |")
        print("|---|---|---|---|")
        print(f"| - | raw env (1 env, random actions) | {raw:,.0f} | CPU |")
        for path in args.paths:
            in_children = path in ("subproc", "subproc_vector")
            wall = args.wall or in_children
            clock = time.perf_counter if wall else time.process_time
            venv = normalize_vec_env(make_vec_env(config, env_kwargs, vec_env=path), config)
            vec = vec_env_rate(venv, args.env_steps // k, clock) * k
            model = build_model(config, venv)
            model.learn(total_timesteps=rollout)  # warm-up, untimed: oneDNN's kernel choice
            warm = model.num_timesteps
            timer = PhaseTimer(clock)
            start = clock()
            model.learn(total_timesteps=steps, callback=timer, reset_num_timesteps=False)
            seconds = clock() - start
            venv.close()
            trained = (model.num_timesteps - warm) * k  # env steps
            kind = type(venv.venv).__name__
            if isinstance(venv.venv, SubprocOccGridVecEnv):
                kind += f" of {len(venv.venv.workers)} workers"
            unit = "wall" if wall else "CPU"
            end_to_end.setdefault(path, []).append(trained / seconds)
            gradient = seconds - timer.rollout_seconds
            print(
                f"| {path} | vec env ({config.n_envs} envs in {kind} + VecNormalize, "
                f"random actions) | {vec:,.0f} | {unit} |"
            )
            print(
                f"| {path} | PPO learn, end to end ({trained} env steps in {seconds:.1f} s) | "
                f"{trained / seconds:,.0f} | {unit} |"
            )
            print(
                f"| {path} | - rollout collection ({timer.rollout_seconds:.1f} s) | "
                f"{trained / timer.rollout_seconds:,.0f} | {unit} |"
            )
            print(
                f"| {path} | - gradient phase ({gradient:.1f} s, {config.ppo.n_epochs} epochs) | "
                f"{trained / gradient:,.0f} | {unit} |"
            )
    paths = list(end_to_end)  # a path given twice (ABBA) is averaged
    mean = {path: float(np.mean(rates)) for path, rates in end_to_end.items()}
    for path in paths[1:]:
        print(f"learn end to end, {path} / {paths[0]}: {mean[path] / mean[paths[0]]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
