"""Training throughput: env steps per second during PPO ``learn`` beside the raw env's.

Measured in one run, on the same config (env id, env kwargs, observation keys, n_envs, vec env
kind, PPO hyperparameters and the CNN policy):

* ``raw env``: one env stepped with random actions (no policy, no vec env);
* ``vec env``: the n_envs vec env (with VecNormalize) stepped with random actions;
* ``learn``: ``PPO.learn`` end to end, split into rollout collection (policy inference + env
  steps) and the gradient phase.

With ``action_repeat`` k each decision is k env steps: rates are in env steps (decisions x k).

Usage::

    python scripts/bench_training.py                                  # configs/ppo_random.yaml
    python scripts/bench_training.py configs/ppo_random.yaml --steps 8192 --set vec_env=subproc
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Sequence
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


class PhaseTimer(BaseCallback):
    """Wall time spent collecting rollouts (the rest of ``learn`` is the gradient phase)."""

    def __init__(self) -> None:
        super().__init__()
        self.rollout_seconds = 0.0
        self._start = 0.0

    def _on_rollout_start(self) -> None:
        self._start = time.perf_counter()

    def _on_rollout_end(self) -> None:
        self.rollout_seconds += time.perf_counter() - self._start

    def _on_step(self) -> bool:
        return True


def raw_env_rate(factory: EnvFactory, steps: int, seed: int) -> float:
    """Env steps per second of one env (no action repeat) with random actions."""
    env = factory()
    env.action_space.seed(seed)
    env.reset(seed=seed)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def vec_env_rate(venv: Any, steps: int) -> float:
    """Env steps per second of a vec env with random actions."""
    venv.reset()
    n = venv.num_envs
    venv.action_space.seed(0)
    actions = [np.array([venv.action_space.sample() for _ in range(n)]) for _ in range(64)]
    start = time.perf_counter()
    for i in range(max(steps // n, 1)):
        venv.step(actions[i % 64])
    return (max(steps // n, 1) * n) / (time.perf_counter() - start)


def main(argv: Sequence[str] | None = None) -> int:
    """Measure and print the three rates."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("config", nargs="?", default="configs/ppo_random.yaml")
    parser.add_argument("--steps", type=int, help="learn steps (default: 4 rollouts)")
    parser.add_argument("--env-steps", type=int, default=5000, help="raw env steps")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args(argv)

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

        raw = raw_env_rate(factory, args.env_steps, config.seed)
        venv = normalize_vec_env(make_vec_env(config, env_kwargs), config)
        k = config.action_repeat
        vec = vec_env_rate(venv, args.env_steps // k) * k
        model = build_model(config, venv)
        timer = PhaseTimer()
        start = time.perf_counter()
        model.learn(total_timesteps=steps, callback=timer)
        seconds = time.perf_counter() - start
        venv.close()

    trained = model.num_timesteps * k  # env steps
    kind = type(venv.venv).__name__
    n_params = sum(p.numel() for p in model.policy.parameters())
    print(
        f"config {args.config}: {config.env_id}, {config.n_envs} envs in {kind}, "
        f"keys {list(config.observation_keys)}, policy {n_params:,} parameters, "
        f"torch threads {th.get_num_threads()}, action repeat {k}"
    )
    print("| measure | env steps/s |")
    print("|---|---|")
    print(f"| raw env (1 env, random actions) | {raw:,.0f} |")
    print(f"| vec env ({config.n_envs} envs + VecNormalize, random actions) | {vec:,.0f} |")
    print(
        f"| PPO learn, end to end ({trained} env steps in {seconds:.1f} s) | "
        f"{trained / seconds:,.0f} |"
    )
    gradient = seconds - timer.rollout_seconds
    print(
        f"| - rollout collection ({timer.rollout_seconds:.1f} s) | "
        f"{trained / timer.rollout_seconds:,.0f} |"
    )
    print(
        f"| - gradient phase ({gradient:.1f} s, {config.ppo.n_epochs} epochs) | "
        f"{trained / gradient:,.0f} |"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
