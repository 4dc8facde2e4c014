"""rl-zoo3's own env stack, with and without skipping the observations an action repeat holds.

Builds the env stack that rl-zoo3's ``dummy`` path makes from an entry of
``configs/rl_zoo3_ppo.yml`` (:func:`agents.training.zoo.conf_vec_env`: the registered env,
SB3's Monitor, then the entry's ``env_wrapper`` list, here with ``ActionRepeat``), twice:
as shipped, where ``ActionRepeat`` tells the env not to build the observations of its held
steps, and with that switched off (every step's observation computed). Both step with the
same random discrete actions in turns of ``--turn`` decisions; CPU time
(time.process_time) is summed per variant, the first turn of each being a warm-up.

Usage: python scripts/bench_zoo_stack.py [--env-id OccGrid-Random-v0] [--n-envs 2]
       [--turns 10] [--turn 50]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import yaml
from stable_baselines3.common.vec_env import DummyVecEnv

import occgrid_env  # noqa: F401  (registers the ids)
from agents.ppo import ActionRepeat
from agents.training.zoo import conf_vec_env

CONF = Path(__file__).resolve().parents[1] / "configs" / "rl_zoo3_ppo.yml"


def build(env_id: str, n_envs: int, skip: bool) -> DummyVecEnv:
    """rl-zoo3's stack of ``env_id``'s entry; ``skip=False`` computes every observation."""
    venv = conf_vec_env(env_id, yaml.safe_load(CONF.read_text())[env_id], n_envs)
    for env in venv.envs:
        while not isinstance(env, ActionRepeat):
            env = env.env  # type: ignore[attr-defined]
        if not skip:
            env._filters = None  # the fallback: every held step's observation is built
    venv.seed(0)
    venv.reset()
    return venv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env-id", default="OccGrid-Random-v0")
    parser.add_argument("--n-envs", type=int, default=2)
    parser.add_argument("--turns", type=int, default=10, help="timed turns per variant")
    parser.add_argument("--turn", type=int, default=50, help="decisions per turn")
    args = parser.parse_args()
    variants = {
        name: build(args.env_id, args.n_envs, name == "skipped") for name in ("skipped", "computed")
    }
    n_actions = variants["skipped"].action_space.n  # type: ignore[attr-defined]
    rng = np.random.default_rng(0)
    spent = dict.fromkeys(variants, 0.0)
    for turn in range(args.turns + 1):
        for name in list(variants) if turn % 2 else list(variants)[::-1]:
            actions = rng.integers(0, n_actions, (args.turn, args.n_envs))
            start = time.process_time()
            for a in actions:
                variants[name].step(a)
            if turn:
                spent[name] += time.process_time() - start
    decisions = args.turns * args.turn
    print(f"{args.env_id}, rl-zoo3 stack, {args.n_envs} envs: CPU ms per decision (all envs)")
    for name, seconds in spent.items():
        print(f"  held observations {name}: {1e3 * seconds / decisions:.2f}")
    print(f"  computed / skipped: {spent['computed'] / spent['skipped']:.2f}")


if __name__ == "__main__":
    main()
