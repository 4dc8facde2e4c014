"""PPO's gradient phase on the CPU: milliseconds per minibatch, by torch threads and precision.

What would make the gradient phase of ``occgrid-train`` cheaper, measured on the config's own
policy (built by ``agents.training.train.build_model``) and on observations the config's vec
env produced (random actions, a minibatch's worth). Each variant repeats what
stable-baselines3's ``PPO.train`` does per minibatch: ``evaluate_actions``, the clipped
policy loss, the value and entropy terms, backward, gradient clipping and the Adam step.

Variants, each timed by the wall clock and by this process's CPU time, in turns:

* ``fp32 x T``: float32, ``torch.set_num_threads(T)`` for T in ``--threads``;
* ``bf16 x T``: the forward pass under ``torch.autocast("cpu", dtype=torch.bfloat16)``
  (oneDNN's bfloat16 convolutions; the weights, gradients and Adam state stay float32).

The last column turns a minibatch's time into the gradient phase's rate in env steps per
second: ``batch_size x action_repeat`` env steps are trained ``n_epochs`` times, so the rate is
``batch_size x action_repeat / (n_epochs x seconds per minibatch)``, the figure that
``scripts/bench_training.py`` prints for the whole phase. Other network or image sizes are
measured with ``--set`` (``--set ppo.cnn_output_dim=32``, ``--set ppo.n_epochs=2``), run by
run. Timing only: nothing here changes what ``occgrid-train`` does.

Usage: python scripts/bench_gradient.py [CONFIG] [--minibatches 20] [--rounds 3]
       [--threads 1 2] [--set KEY=VALUE ...]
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
from stable_baselines3.common.utils import obs_as_tensor

from agents.training.train import (
    build_model,
    load_train_config,
    make_vec_env,
    normalize_vec_env,
    parse_set,
    validate,
)


def collect_batch(venv: Any, size: int, seed: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """``size`` observations of the vec env under random actions, and those actions."""
    venv.seed(seed)
    obs = venv.reset()
    venv.action_space.seed(seed)
    observations: list[dict[str, np.ndarray]] = []
    actions: list[np.ndarray] = []
    while len(actions) < size:
        act = np.array([venv.action_space.sample() for _ in range(venv.num_envs)])
        for k in range(venv.num_envs):
            observations.append({key: value[k] for key, value in obs.items()})
            actions.append(act[k])
        obs, _, _, _ = venv.step(act)
    stacked = {key: np.stack([o[key] for o in observations[:size]]) for key in observations[0]}
    return stacked, np.stack(actions[:size])


def minibatch_step(model: Any, obs: dict[str, th.Tensor], actions: th.Tensor, bf16: bool) -> None:
    """One of ``PPO.train``'s minibatch updates (losses as SB3 forms them)."""
    policy = model.policy
    with th.autocast("cpu", dtype=th.bfloat16, enabled=bf16):
        values, log_prob, entropy = policy.evaluate_actions(obs, actions)
    values, log_prob, entropy = values.float().flatten(), log_prob.float(), entropy.float()
    advantages = th.linspace(-1.0, 1.0, len(actions))
    ratio = th.exp(log_prob - log_prob.detach())
    clip = 0.2
    policy_loss = -th.min(advantages * ratio, advantages * th.clamp(ratio, 1 - clip, 1 + clip))
    value_loss = th.nn.functional.mse_loss(values, th.zeros_like(values))
    loss = policy_loss.mean() + 0.5 * value_loss - 0.01 * entropy.mean()
    policy.optimizer.zero_grad()
    loss.backward()
    th.nn.utils.clip_grad_norm_(policy.parameters(), 0.5)
    policy.optimizer.step()


def main(argv: Sequence[str] | None = None) -> int:
    """Time every variant and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("config", nargs="?", default="configs/ppo_random.yaml")
    parser.add_argument("--minibatches", type=int, default=20, help="timed per variant a round")
    parser.add_argument("--rounds", type=int, default=3, help="turns over the variants")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        overrides = parse_set(args.set)
        overrides.update(out_dir=tmp, progress_bar=False, verbose=0, eval_freq=0)
        config = load_train_config(args.config, overrides)
        validate(config)
        _, env_kwargs, _ = config.stage_env_kwargs(0)
        venv = normalize_vec_env(make_vec_env(config, env_kwargs), config)
        batch_size = config.ppo.batch_size
        obs_np, actions_np = collect_batch(venv, batch_size, config.seed)
        model = build_model(config, venv)
        venv.close()
    obs = obs_as_tensor(obs_np, model.device)
    actions = th.as_tensor(actions_np, device=model.device)
    variants = [(bf16, threads) for bf16 in (False, True) for threads in args.threads]
    wall = {v: 0.0 for v in variants}
    cpu = {v: 0.0 for v in variants}
    for bf16, threads in variants:  # warm-up: oneDNN picks and caches its kernels
        th.set_num_threads(threads)
        for _ in range(3):
            minibatch_step(model, obs, actions, bf16)
    for _ in range(args.rounds):
        for variant in variants:
            bf16, threads = variant
            th.set_num_threads(threads)
            w0, c0 = time.perf_counter(), time.process_time()
            for _ in range(args.minibatches):
                minibatch_step(model, obs, actions, bf16)
            wall[variant] += time.perf_counter() - w0
            cpu[variant] += time.process_time() - c0
    n = args.rounds * args.minibatches
    k = config.action_repeat
    print(
        f"config {args.config}: batch {batch_size} decisions ({batch_size * k} env steps), "
        f"{config.ppo.n_epochs} epochs, keys {list(config.observation_keys)}, "
        f"{n} minibatches per variant"
    )
    print("| variant | wall ms / minibatch | CPU ms / minibatch | gradient phase, env steps/s |")
    print("|---|---:|---:|---:|")
    for variant in variants:
        bf16, threads = variant
        ms_wall, ms_cpu = 1e3 * wall[variant] / n, 1e3 * cpu[variant] / n
        rate = batch_size * k / (config.ppo.n_epochs * ms_wall / 1e3)
        name = f"{'bf16' if bf16 else 'fp32'} x {threads}"
        print(f"| {name} | {ms_wall:.1f} | {ms_cpu:.1f} | {rate:,.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
