"""An SB3 ``VecEnv`` over the occgrid vector env: training rollouts without a process per env.

SB3 collects rollouts from a ``VecEnv``; the usual one, a ``DummyVecEnv`` or ``SubprocVecEnv``
of single envs each wrapped in ``FilterObservation``, ``DiscreteWheels``,
``ActionRepeat`` and ``Monitor`` (:class:`agents.training.envs.EnvFactory`), steps the robots
one by one. :class:`OccGridVecEnv` drives one :class:`occgrid_env.OccGridVectorEnv` instead
(all robots per call, their rays in one kernel) and does what those wrappers do, on arrays:

* observation keys filtered (``FilterObservation``);
* discrete wheel commands looked up in the table (``DiscreteWheels``);
* each action held for ``action_repeat`` env steps, rewards summed, ``new_cells`` summed,
  ``env_steps`` counted; a sub-env whose episode ends inside the repeat sits out its remaining
  steps (``ActionRepeat``), and observations of the discarded steps are never built;
* ``info["episode"]`` with the return, length (decisions) and time of each finished episode
  (``Monitor``), ``terminal_observation`` and ``TimeLimit.truncated`` as SB3's own VecEnvs
  give them.

Sub-env ``k`` is seeded ``seed + k``, as ``DummyVecEnv`` seeds its envs, so with the same
seed and actions both paths give the same rollouts (tested).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from occgrid_env import ConfigError, OccGridVectorEnv
from occgrid_env.env import MAP_OBSERVATION_FLAGS

__all__ = ["OccGridVecEnv", "check_observation_keys"]


def check_observation_keys(env_id: str, space: spaces.Dict, keys: Sequence[str]) -> None:
    """Raise a ConfigError naming the ``keys`` missing from ``space`` and the flag for each.

    Args:
        env_id: The env the space is of (named in the message).
        space: Its observation space.
        keys: The observation keys the policy is to see.
    """
    missing = [k for k in keys if k not in space.spaces]
    if missing:
        how = "; ".join(
            f"set env_kwargs {MAP_OBSERVATION_FLAGS[k]}: true for {k}"
            for k in missing
            if k in MAP_OBSERVATION_FLAGS
        )
        raise ConfigError(
            f"observation_keys {missing} are not in {env_id}'s observation "
            f"(keys: {', '.join(space.spaces)}){'; ' + how if how else ''}"
        )


#: Info keys copied into each sub-env's SB3 info dict.
_INFO_KEYS = ("coverage", "coverage_belief", "collisions", "in_contact", "sim_time")


class OccGridVecEnv(VecEnv):
    """``n_envs`` occgrid robots as one SB3 VecEnv (one process, one vector env).

    Args:
        env_id: Registered env id.
        n_envs: Number of robots.
        env_kwargs: Keyword arguments of the env (``gymnasium.make_vec`` passes them on).
        observation_keys: The observation keys the policy sees.
        max_episode_steps: Episode length in env steps, or None for the registered one.
        action_repeat: Env steps per action.
        wheel_actions: Discrete wheel commands, or None for continuous wheel speeds.
    """

    def __init__(
        self,
        env_id: str,
        n_envs: int,
        env_kwargs: Mapping[str, Any],
        observation_keys: Sequence[str],
        max_episode_steps: int | None = None,
        action_repeat: int = 1,
        wheel_actions: Iterable[tuple[float, float]] | None = None,
    ) -> None:
        if not (isinstance(action_repeat, int) and action_repeat >= 1):
            raise ValueError(f"action repeat must be an integer >= 1, got {action_repeat!r}")
        kwargs = dict(env_kwargs)
        if max_episode_steps is not None:
            kwargs["max_episode_steps"] = max_episode_steps
        venv = gym.make_vec(
            env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **kwargs
        )
        if not isinstance(venv, OccGridVectorEnv):
            raise TypeError(f"{env_id} is not an occgrid env (its vector env is {type(venv)})")
        self.venv = venv
        single = venv.single_observation_space
        assert isinstance(single, spaces.Dict)
        check_observation_keys(env_id, single, observation_keys)
        self.keys = tuple(observation_keys)
        observation_space = spaces.Dict({k: single.spaces[k] for k in self.keys})
        self.table: np.ndarray | None = None
        action_space: spaces.Space[Any] = venv.single_action_space
        if wheel_actions is not None:
            self.table = np.array([tuple(pair) for pair in wheel_actions], dtype=np.float64)
            action_space = spaces.Discrete(len(self.table))
        super().__init__(n_envs, observation_space, action_space)
        self.action_repeat = action_repeat
        self._returns = np.zeros(n_envs)
        self._lengths = np.zeros(n_envs, dtype=np.int64)
        self._start = time.time()
        self._actions: np.ndarray | None = None

    # ------------------------------------------------------------------ reset

    def reset(self) -> VecEnvObs:
        """Reset every robot (seeds from :meth:`seed`, used once, as SB3's VecEnvs do)."""
        seeds = list(self._seeds)
        options = self._options[0] if self._options and self._options[0] else None
        obs, info = self.venv.reset(
            seed=seeds if any(s is not None for s in seeds) else None, options=options
        )
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self._start = time.time()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return {k: obs[k] for k in self.keys}

    # ------------------------------------------------------------------- step

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions for :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def _wheels(self, actions: np.ndarray) -> np.ndarray:
        if self.table is None:
            return np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 2)
        index = np.asarray(actions).reshape(self.num_envs).astype(np.int64)
        bad = (index < 0) | (index >= len(self.table))
        if bad.any():
            raise ValueError(
                f"discrete action must be in [0, {len(self.table)}), got {actions[bad.argmax()]!r}"
            )
        return self.table[index]

    def step_wait(self) -> VecEnvStepReturn:
        """Hold each robot's action for ``action_repeat`` env steps; SB3's step return."""
        assert self._actions is not None, "step_async first"
        n = self.num_envs
        wheels = self._wheels(self._actions)
        active = np.ones(n, dtype=bool)
        rewards = np.zeros(n)
        new_cells = np.zeros(n, dtype=np.int64)
        env_steps = np.zeros(n, dtype=np.int64)
        dones = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        last: list[dict[str, Any] | None] = [None] * n  # info of each robot's last step
        terminal: list[dict[str, np.ndarray] | None] = [None] * n
        obs: dict[str, np.ndarray] = {}
        for j in range(self.action_repeat):
            obs, step_rewards, term, trunc, info = self.venv.step_some(
                wheels, active, observe=j == self.action_repeat - 1
            )
            ended = (term | trunc) & active
            final = info.get("final_info", {})
            # Robots that ended report their step in final_info (info holds the reset's).
            step_cells = (
                np.where(ended, final["new_cells"], info["new_cells"])
                if ended.any()
                else info["new_cells"]
            )
            rewards += np.where(active, step_rewards, 0.0)
            new_cells += np.where(active, step_cells, 0)
            env_steps += active
            for k in np.flatnonzero(active).tolist():
                if ended[k]:
                    last[k] = _row(final, k)
                    terminal[k] = {key: info["final_obs"][k][key] for key in self.keys}
                    truncated[k] = bool(trunc[k]) and not bool(term[k])
                    dones[k] = True
                elif j == self.action_repeat - 1:
                    last[k] = _row(info, k)
            active &= ~ended
            if not active.any():
                break
        self._returns += rewards
        self._lengths += 1
        infos: list[dict[str, Any]] = []
        for k in range(n):
            row = last[k]
            assert row is not None
            row["new_cells"] = int(new_cells[k])
            row["env_steps"] = int(env_steps[k])
            if dones[k]:
                row["terminal_observation"] = terminal[k]
                row["TimeLimit.truncated"] = bool(truncated[k])
                row["episode"] = {
                    "r": round(float(self._returns[k]), 6),
                    "l": int(self._lengths[k]),
                    "t": round(time.time() - self._start, 6),
                }
                self._returns[k] = 0.0
                self._lengths[k] = 0
            infos.append(row)
        return {k: obs[k] for k in self.keys}, rewards.astype(np.float32), dones, infos

    # --------------------------------------------------------------- plumbing

    def close(self) -> None:
        """Close the vector env."""
        self.venv.close()

    def _targets(self, indices: VecEnvIndices) -> list[Any]:
        return [self.venv.envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """An attribute of each sub-env (an :class:`occgrid_env.OccGridEnv`)."""
        return [getattr(env, attr_name) for env in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of each sub-env."""
        for env in self._targets(indices):
            setattr(env, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a method of each sub-env."""
        return [
            getattr(env, method_name)(*method_args, **method_kwargs)
            for env in self._targets(indices)
        ]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]], indices: VecEnvIndices = None
    ) -> list[bool]:
        """True for Monitor (its episode statistics are reported), False for other wrappers."""
        return [wrapper_class is Monitor] * len(list(self._get_indices(indices)))

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One RGB frame per sub-env (with ``render_mode="rgb_array"`` in the env kwargs)."""
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs


def _row(info: Mapping[str, Any], k: int) -> dict[str, Any]:
    """Sub-env ``k``'s entries of a vector info, as the single env's info dict."""
    row: dict[str, Any] = {key: info[key][k].item() for key in _INFO_KEYS}
    row["true_pose"] = info["true_pose"][k].copy()
    row["estimated_pose"] = info["estimated_pose"][k].copy()
    row["rewards"] = {key: float(v[k]) for key, v in info["rewards"].items() if key[0] != "_"}
    return row
