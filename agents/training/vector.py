"""SB3 ``VecEnv`` classes over the occgrid vector env: training rollouts, all robots per call.

SB3 collects rollouts from a ``VecEnv``; the usual one, a ``DummyVecEnv`` or ``SubprocVecEnv``
of single envs each wrapped in ``FilterObservation``, ``DiscreteWheels``,
``ActionRepeat`` and ``Monitor`` (:class:`agents.training.envs.EnvFactory`), steps the robots
one by one. The classes here step :class:`occgrid_env.OccGridVectorEnv` instances instead
(all robots of one per call, their rays in one kernel) through
:class:`agents.training.rollouts.BatchedRollouts`, which does what those wrappers do, on
arrays (observation keys, wheel table, action repeat, Monitor statistics,
``terminal_observation``, ``TimeLimit.truncated``):

* :class:`OccGridVecEnv` (``vec_env: vector``): one vector env of all ``n_envs`` robots in
  this process;
* :class:`SubprocOccGridVecEnv` (``vec_env: subproc_vector``): W worker processes
  (:mod:`agents.training.worker`, torch-free), each stepping a vector env of its share of the
  robots, presented as one VecEnv of ``n_envs`` sub-envs; worth it where there are cores to
  spare (the policy runs here while the workers wait, the workers step in parallel).

Sub-env ``k`` is seeded ``seed + k``, as ``DummyVecEnv`` seeds its envs, so with the same
seed and actions all three paths give the same rollouts (tested).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from agents.training.rollouts import BatchedRollouts, check_observation_keys, split_envs
from agents.training.worker import WorkerProcess

__all__ = ["OccGridVecEnv", "SubprocOccGridVecEnv", "check_observation_keys"]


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
        episode_lengths: What ``info["episode"]["l"]`` counts: ``"decisions"`` or
            ``"env_steps"`` (see :class:`~agents.training.rollouts.BatchedRollouts`).

    Attributes:
        rollouts: What steps the robots (its ``venv`` is the vector env).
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
        self.rollouts = BatchedRollouts(
            env_id,
            n_envs,
            env_kwargs,
            observation_keys,
            max_episode_steps,
            action_repeat,
            wheel_actions,
            episode_lengths,
        )
        super().__init__(n_envs, self.rollouts.observation_space, self.rollouts.action_space)
        self._actions: np.ndarray | None = None

    @property
    def venv(self) -> Any:
        """The :class:`occgrid_env.OccGridVectorEnv` of the robots."""
        return self.rollouts.venv

    def reset(self) -> VecEnvObs:
        """Reset every robot (seeds from :meth:`seed`, used once, as SB3's VecEnvs do)."""
        options = self._options[0] if self._options and self._options[0] else None
        obs = self.rollouts.reset(self._seeds, options)
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions for :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Hold each robot's action for ``action_repeat`` env steps; SB3's step return."""
        assert self._actions is not None, "step_async first"
        return self.rollouts.step(self._actions)  # type: ignore[return-value]

    def close(self) -> None:
        """Close the vector env."""
        self.rollouts.close()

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
        return self.rollouts.render()


class SubprocOccGridVecEnv(VecEnv):
    """``n_envs`` occgrid robots as one SB3 VecEnv, stepped by ``n_workers`` worker processes.

    Worker ``w`` holds robots ``split_envs(n_envs, n_workers)[w]`` (contiguous; ``n_envs``
    need not be a multiple of ``n_workers``: the first ``n_envs % n_workers`` workers hold one
    robot more) in its own :class:`~agents.training.rollouts.BatchedRollouts`. Robot ``k``
    of the whole is seeded ``seed + k`` whichever worker holds it, so the rollouts equal
    :class:`OccGridVecEnv`'s and a DummyVecEnv's under the same seed and actions. An
    exception in a worker is raised here, as the same exception with the worker's message
    (its traceback is the cause); a worker that dies raises
    :class:`~agents.training.worker.WorkerExited`. ``get_attr``, ``set_attr`` and
    ``env_method`` reach the sub-envs (:class:`occgrid_env.OccGridEnv`) in their workers
    (arguments and results are pickled).

    Args:
        env_id: Registered env id.
        n_envs: Number of robots.
        env_kwargs: Keyword arguments of the env (``gymnasium.make_vec`` passes them on).
        observation_keys: The observation keys the policy sees.
        max_episode_steps: Episode length in env steps, or None for the registered one.
        action_repeat: Env steps per action.
        wheel_actions: Discrete wheel commands, or None for continuous wheel speeds.
        n_workers: Worker processes, in ``[1, n_envs]``.
        episode_lengths: What ``info["episode"]["l"]`` counts: ``"decisions"`` or
            ``"env_steps"`` (see :class:`~agents.training.rollouts.BatchedRollouts`).

    Raises:
        ValueError: for ``n_workers`` out of range; whatever the env raises for bad
            arguments (a ConfigError for unknown keys), from the first worker that failed.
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
        n_workers: int = 2,
        episode_lengths: str = "decisions",
    ) -> None:
        self.groups = split_envs(n_envs, n_workers)
        table = None if wheel_actions is None else [tuple(pair) for pair in wheel_actions]
        self.workers: list[WorkerProcess] = []
        self.closed = False
        self.waiting = False
        try:
            for w, group in enumerate(self.groups):
                init = {
                    "env_id": env_id,
                    "n_envs": len(group),
                    "env_kwargs": dict(env_kwargs),
                    "observation_keys": tuple(observation_keys),
                    "max_episode_steps": max_episode_steps,
                    "action_repeat": action_repeat,
                    "wheel_actions": table,
                    "episode_lengths": episode_lengths,
                }
                name = f"worker {w} (sub-envs {group.start}..{group.stop - 1})"
                self.workers.append(WorkerProcess(name, init))
            # All workers build their envs at once; then every answer is read.
            spaces = self._gather()
        except BaseException:
            self._close_workers()
            raise
        observation_space, action_space = spaces[0]
        super().__init__(n_envs, observation_space, action_space)

    # -------------------------------------------------------------- messaging

    def _gather(self, workers: Sequence[WorkerProcess] | None = None) -> list[Any]:
        """Every worker's answer (all read, so none is left behind), then the first error."""
        answers: list[Any] = []
        error: BaseException | None = None
        for worker in self.workers if workers is None else workers:
            try:
                answers.append(worker.receive())
            except Exception as exc:  # noqa: BLE001  (raised below, after the others)
                error = error or exc
                answers.append(None)
        if error is not None:
            raise error
        return answers

    def _ask(self, command: str, data: tuple[Any, ...], indices: VecEnvIndices) -> list[Any]:
        """Send ``(*data, local indices)`` to each worker holding some of ``indices``.

        The answers (one item per index) come back in the order of ``indices``, as SB3's
        VecEnvs return them (any order, repeats and negative indices allowed).
        """
        wanted = []
        for i in self._get_indices(indices):
            if not -self.num_envs <= int(i) < self.num_envs:
                raise IndexError(f"sub-env index {i} out of range for {self.num_envs} sub-envs")
            wanted.append(int(i) % self.num_envs)
        owners = [next(w for w, g in enumerate(self.groups) if k in g) for k in wanted]
        asked = sorted(set(owners))
        for w in asked:
            local = [
                k - self.groups[w].start for k, o in zip(wanted, owners, strict=True) if o == w
            ]
            self.workers[w].send(command, (*data, local))
        answers = self._gather([self.workers[w] for w in asked])
        queues = {w: iter(answer) for w, answer in zip(asked, answers, strict=True)}
        return [next(queues[w]) for w in owners]

    # ------------------------------------------------------------ reset, step

    def reset(self) -> VecEnvObs:
        """Reset every robot (seeds from :meth:`seed`, used once, as SB3's VecEnvs do)."""
        for worker, group in zip(self.workers, self.groups, strict=True):
            options = self._options[group.start] or None
            worker.send("reset", ([self._seeds[k] for k in group], options))
        obs = self._gather()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return _concat(obs)

    def step_async(self, actions: np.ndarray) -> None:
        """Send each worker its robots' actions (they step in parallel)."""
        actions = np.asarray(actions)
        for worker, group in zip(self.workers, self.groups, strict=True):
            worker.send("step", actions[group.start : group.stop])
        self.waiting = True

    def step_wait(self) -> VecEnvStepReturn:
        """Every worker's step, in robot order; SB3's step return."""
        try:
            results = self._gather()
        finally:
            self.waiting = False
        obs = _concat([r[0] for r in results])
        rewards = np.concatenate([r[1] for r in results])
        dones = np.concatenate([r[2] for r in results])
        infos = [info for r in results for info in r[3]]
        return obs, rewards, dones, infos

    # --------------------------------------------------------------- plumbing

    def _close_workers(self) -> None:
        for worker in self.workers:
            worker.close()

    def close(self) -> None:
        """Close every worker's env and end the workers (idempotent)."""
        if self.closed:
            return
        self._close_workers()
        self.closed = True

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """An attribute of each sub-env (pickled over from its worker)."""
        return self._ask("get_attr", (attr_name,), indices)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of each sub-env (in its worker)."""
        self._ask("set_attr", (attr_name, value), indices)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a method of each sub-env in its worker; the results, pickled back."""
        return self._ask("env_method", (method_name, method_args, method_kwargs), indices)

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]], indices: VecEnvIndices = None
    ) -> list[bool]:
        """True for Monitor (its episode statistics are reported), False for other wrappers."""
        return [wrapper_class is Monitor] * len(list(self._get_indices(indices)))

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One RGB frame per sub-env (with ``render_mode="rgb_array"`` in the env kwargs)."""
        for worker in self.workers:
            worker.send("render")
        return [frame for frames in self._gather() for frame in frames]


def _concat(parts: Sequence[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The workers' observation dicts joined along the robot axis."""
    if len(parts) == 1:
        return dict(parts[0])
    return {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}
