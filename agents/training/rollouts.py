"""Rollout stepping of many robots on arrays, as SB3 wants it, without torch or SB3.

:class:`BatchedRollouts` drives one :class:`occgrid_env.OccGridVectorEnv` and does what the
wrapper stack of each single training env does (``FilterObservation``, ``DiscreteWheels``,
``ActionRepeat``, ``Monitor``), returning SB3's ``(obs, rewards, dones, infos)``. The SB3
``VecEnv`` classes in :mod:`agents.training.vector` hold one in their own process
(``vec_env: vector``) or one in each worker process (``vec_env: subproc_vector``, the workers
of :mod:`agents.training.worker`); this module imports neither torch nor SB3, so a worker
does not pay for them.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from occgrid_env import ConfigError, OccGridVectorEnv
from occgrid_env.env import MAP_OBSERVATION_FLAGS

__all__ = ["BatchedRollouts", "check_observation_keys", "split_envs"]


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


def split_envs(n_envs: int, n_workers: int) -> list[range]:
    """The sub-env indices of each of ``n_workers`` workers: contiguous, sizes differing by 1.

    The first ``n_envs % n_workers`` workers hold one robot more, so ``split_envs(5, 2)`` is
    ``[range(0, 3), range(3, 5)]``; sub-env ``k`` of the whole is always robot ``k``.

    Raises:
        ValueError: unless ``1 <= n_workers <= n_envs``.
    """
    if not (isinstance(n_workers, int) and 1 <= n_workers <= n_envs):
        raise ValueError(f"n_workers must be an integer in [1, n_envs={n_envs}], got {n_workers!r}")
    size, extra = divmod(n_envs, n_workers)
    bounds = [0]
    for w in range(n_workers):
        bounds.append(bounds[-1] + size + (w < extra))
    return [range(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


#: Info keys copied into each sub-env's SB3 info dict.
_INFO_KEYS = ("coverage", "coverage_belief", "collisions", "in_contact", "sim_time")


class BatchedRollouts:
    """``n_envs`` robots in one vector env, stepped the way SB3's VecEnvs step wrapped envs.

    * observation keys filtered (``FilterObservation``);
    * discrete wheel commands looked up in the table (``DiscreteWheels``);
    * each action held for ``action_repeat`` env steps, rewards summed, ``new_cells`` summed,
      ``env_steps`` counted; a sub-env whose episode ends inside the repeat sits out its
      remaining steps (``ActionRepeat``), and observations of the discarded steps are never
      built;
    * ``info["episode"]`` with the return, length and time of each finished episode
      (``Monitor``), ``terminal_observation`` and ``TimeLimit.truncated`` as SB3's own
      VecEnvs give them. The length counts decisions, as a Monitor over the ``ActionRepeat``
      does (``occgrid-train``'s stack), or env steps with ``episode_lengths="env_steps"``,
      as a Monitor under it does (rl-zoo3's stack: its Monitor is innermost).

    Args:
        env_id: Registered env id.
        n_envs: Number of robots.
        env_kwargs: Keyword arguments of the env (``gymnasium.make_vec`` passes them on).
        observation_keys: The observation keys the policy sees.
        max_episode_steps: Episode length in env steps, or None for the registered one.
        action_repeat: Env steps per action.
        wheel_actions: Discrete wheel commands, or None for continuous wheel speeds.
        episode_lengths: ``"decisions"`` or ``"env_steps"``: what ``info["episode"]["l"]``
            counts.

    Attributes:
        venv: The vector env (its ``envs`` are the sub-envs).
        observation_space: One robot's observation space (the kept keys).
        action_space: One robot's action space.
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
        episode_lengths: str = "decisions",
    ) -> None:
        if not (isinstance(action_repeat, int) and action_repeat >= 1):
            raise ValueError(f"action repeat must be an integer >= 1, got {action_repeat!r}")
        if episode_lengths not in ("decisions", "env_steps"):
            raise ValueError(
                f"episode_lengths must be 'decisions' or 'env_steps', got {episode_lengths!r}"
            )
        self._count_env_steps = episode_lengths == "env_steps"
        kwargs = dict(env_kwargs)
        if max_episode_steps is not None:
            kwargs["max_episode_steps"] = max_episode_steps
        venv = gym.make_vec(
            env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **kwargs
        )
        if not isinstance(venv, OccGridVectorEnv):
            raise TypeError(f"{env_id} is not an occgrid env (its vector env is {type(venv)})")
        self.venv = venv
        self.num_envs = n_envs
        single = venv.single_observation_space
        assert isinstance(single, spaces.Dict)
        try:
            check_observation_keys(env_id, single, observation_keys)
        except ConfigError:
            venv.close()
            raise
        self.keys = tuple(observation_keys)
        self.observation_space = spaces.Dict({k: single.spaces[k] for k in self.keys})
        self.table: np.ndarray | None = None
        self.action_space: spaces.Space[Any] = venv.single_action_space
        if wheel_actions is not None:
            self.table = np.array([tuple(pair) for pair in wheel_actions], dtype=np.float64)
            self.action_space = spaces.Discrete(len(self.table))
        self.action_repeat = action_repeat
        self._returns = np.zeros(n_envs)
        self._lengths = np.zeros(n_envs, dtype=np.int64)
        self._start = time.time()

    def reset(
        self, seeds: Sequence[int | None], options: Mapping[str, Any] | None = None
    ) -> dict[str, np.ndarray]:
        """Reset every robot, robot ``k`` with ``seeds[k]``; the kept observation keys."""
        obs, _ = self.venv.reset(
            seed=list(seeds) if any(s is not None for s in seeds) else None,
            options=dict(options) if options else None,
        )
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self._start = time.time()
        return {k: obs[k] for k in self.keys}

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

    def step(
        self, actions: np.ndarray
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Hold each robot's action for ``action_repeat`` env steps; SB3's step return."""
        n = self.num_envs
        wheels = self._wheels(actions)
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
        self._lengths += env_steps if self._count_env_steps else 1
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

    def render(self) -> list[np.ndarray | None]:
        """One RGB frame per robot (with ``render_mode="rgb_array"`` in the env kwargs)."""
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    def close(self) -> None:
        """Close the vector env."""
        self.venv.close()


def _row(info: Mapping[str, Any], k: int) -> dict[str, Any]:
    """Sub-env ``k``'s entries of a vector info, as the single env's info dict."""
    row: dict[str, Any] = {key: info[key][k].item() for key in _INFO_KEYS}
    row["true_pose"] = info["true_pose"][k].copy()
    row["estimated_pose"] = info["estimated_pose"][k].copy()
    row["rewards"] = {key: float(v[k]) for key, v in info["rewards"].items() if key[0] != "_"}
    return row
