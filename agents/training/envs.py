"""The training envs: one env per robot (:class:`EnvFactory`), their vector env, VecNormalize.

:func:`make_vec_env` builds ``n_envs`` copies of the env, each filtered to the observation
keys and wrapped in a Monitor, in one :class:`~agents.training.vector.OccGridVecEnv`, in
worker processes (:class:`~agents.training.vector.SubprocOccGridVecEnv`), a SubprocVecEnv or
a DummyVecEnv; :func:`normalize_vec_env` puts VecNormalize over the vector
keys only (the map images go raw to the CNN); :func:`validate` builds one env per curriculum
stage so bad env kwargs fail before training starts.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import torch as th
from gymnasium import spaces
from gymnasium.wrappers import FilterObservation
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecNormalize

import occgrid_env  # noqa: F401  (registers the env ids)
from agents.ppo import ActionRepeat, DiscreteWheels, OwnMapObservation
from agents.training.config import TrainConfig
from agents.training.vector import OccGridVecEnv, SubprocOccGridVecEnv, check_observation_keys
from occgrid_env import OccGridEnv
from occgrid_env.config import ConfigError

__all__ = [
    "EnvFactory",
    "image_keys",
    "make_vec_env",
    "normalize_vec_env",
    "usable_cores",
    "validate",
    "vec_env_plan",
]


@dataclass(frozen=True)
class EnvFactory:
    """A picklable factory of one training env (what SubprocVecEnv children call).

    Attributes:
        env_id: Registered env id.
        env_kwargs: Keyword arguments of ``gymnasium.make``.
        observation_keys: Keys kept by FilterObservation.
        max_episode_steps: Episode length, or None for the registered one.
        action_repeat: Env steps per action.
        wheel_actions: Discrete wheel commands (wrap in DiscreteWheels), or None.
        own_map: Draw the map images and pose from the robot's own map of this kind
            (:class:`agents.ppo.OwnMapObservation`, right on the env), or None.
        one_torch_thread: Set torch to one thread first: for a worker process of its own (a
            SubprocVecEnv's), where parallel torch threads would fight the training process
            over the cores. False for envs built in the training process, whose thread count
            is the config's ``torch_threads``.
    """

    env_id: str
    env_kwargs: Mapping[str, Any]
    observation_keys: tuple[str, ...]
    max_episode_steps: int | None = None
    action_repeat: int = 1
    wheel_actions: tuple[tuple[float, float], ...] | None = None
    one_torch_thread: bool = False
    own_map: str | None = None

    def __call__(self) -> gym.Env[Any, Any]:
        """Build the env: make, keep the keys, reward source, action repeat, Monitor."""
        if self.one_torch_thread:
            th.set_num_threads(1)
        kwargs = dict(self.env_kwargs)
        if self.max_episode_steps is not None:
            kwargs["max_episode_steps"] = self.max_episode_steps
        env: gym.Env[Any, Any] = gym.make(self.env_id, **kwargs)
        space = env.observation_space
        assert isinstance(space, spaces.Dict)
        try:
            check_observation_keys(self.env_id, space, self.observation_keys)
        except ConfigError:
            env.close()
            raise
        if self.own_map is not None:
            env = OwnMapObservation(env, self.own_map)
        env = FilterObservation(env, filter_keys=list(self.observation_keys))
        if self.wheel_actions is not None:
            env = DiscreteWheels(env, self.wheel_actions)
        if self.action_repeat > 1:
            env = ActionRepeat(env, self.action_repeat)
        return Monitor(env)


def image_keys(space: spaces.Dict) -> list[str]:
    """The keys SB3's CombinedExtractor sends to a CNN (3-D uint8 0..255 images)."""
    return [k for k, s in space.spaces.items() if is_image_space(s)]


def usable_cores() -> int:
    """The CPU cores this process may run on (its affinity mask where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def vec_env_plan(
    vec_env: str,
    n_envs: int,
    vec_workers: int | None = None,
    cores: int | None = None,
    single_envs: bool = False,
) -> tuple[str, int]:
    """The vec env kind ``"auto"`` stands for, and the worker count of ``"subproc_vector"``.

    ``"auto"`` is ``"vector"`` (one process) where at most 2 cores are usable or there is one
    env: the policy's process and the workers would take turns on the same cores, and the
    in-process vector env has no messages to pass. Otherwise it is ``"subproc_vector"`` with
    ``vec_workers`` workers, or one per usable core, at most ``n_envs``. With
    ``single_envs`` (each env wrapped on its own, as ``own_map_observations`` needs) it is
    the single envs' counterpart: ``"dummy"`` (in process) on at most 2 cores or for one
    env, otherwise ``"subproc"`` (SB3's SubprocVecEnv, a process per env).

    Args:
        vec_env: ``TrainConfig.vec_env``.
        n_envs: Number of envs.
        vec_workers: ``TrainConfig.vec_workers`` (None: one per core).
        cores: Usable cores (None: :func:`usable_cores`).
        single_envs: Whether the envs must be single envs (``"dummy"`` or ``"subproc"``).

    Returns:
        ``(kind, workers)``: kind is never ``"auto"``; workers is 1 unless kind is
        ``"subproc_vector"``.
    """
    cores = usable_cores() if cores is None else cores
    if vec_env == "auto":
        parallel = cores > 2 and n_envs > 1
        if single_envs:
            vec_env = "subproc" if parallel else "dummy"
        else:
            vec_env = "subproc_vector" if parallel else "vector"
    if vec_env != "subproc_vector":
        return vec_env, 1
    return vec_env, min(vec_workers or cores, n_envs)


def make_vec_env(
    config: TrainConfig,
    env_kwargs: Mapping[str, Any],
    n_envs: int | None = None,
    vec_env: str | None = None,
) -> VecEnv:
    """``n_envs`` envs as :func:`vec_env_plan` says (no VecNormalize).

    One vector env, vector envs in worker processes, a SubprocVecEnv or a DummyVecEnv.
    """
    n = config.n_envs if n_envs is None else n_envs
    kind, workers = vec_env_plan(
        config.vec_env if vec_env is None else vec_env,
        n,
        config.vec_workers,
        single_envs=config.own_map_observations is not None,
    )
    wrappers = (
        config.observation_keys,
        config.max_episode_steps,
        config.action_repeat,
        config.wheel_actions,
    )
    if kind == "vector":
        return OccGridVecEnv(config.env_id, n, env_kwargs, *wrappers)
    if kind == "subproc_vector":
        return SubprocOccGridVecEnv(config.env_id, n, env_kwargs, *wrappers, n_workers=workers)
    factory = EnvFactory(
        config.env_id,
        env_kwargs,
        *wrappers,
        one_torch_thread=kind == "subproc",
        own_map=config.own_map_observations,
    )
    fns: list[Callable[[], gym.Env[Any, Any]]] = [factory] * n
    return SubprocVecEnv(fns) if kind == "subproc" else DummyVecEnv(fns)


def normalize_vec_env(venv: VecEnv, config: TrainConfig, training: bool = True) -> VecNormalize:
    """VecNormalize over ``venv`` on its vector keys only; the map images stay raw uint8.

    Args:
        venv: The vec env.
        config: The run (normalisation options and gamma).
        training: Update the statistics and scale rewards (False for evaluation envs).
    """
    space = venv.observation_space
    assert isinstance(space, spaces.Dict)
    images = set(image_keys(space))
    n = config.normalize
    return VecNormalize(
        venv,
        training=training,
        norm_obs=n.norm_obs,
        norm_reward=n.norm_reward and training,
        clip_obs=n.clip_obs,
        clip_reward=n.clip_reward,
        gamma=config.ppo.gamma,
        norm_obs_keys=[k for k in space.spaces if k not in images],
    )


def validate(config: TrainConfig) -> spaces.Dict:
    """Build one env per curriculum stage: bad env kwargs or keys fail here, before training.

    Returns:
        The first stage's observation space, filtered to ``observation_keys``.

    Raises:
        ConfigError: for an unknown env id, bad env kwargs or observation keys, or no map key.
    """
    module, _, name = config.env_id.rpartition(":")
    if module:
        # "module:EnvId", as gymnasium.make takes it: the module registers the id.
        try:
            importlib.import_module(module)
        except ImportError as exc:
            raise ConfigError(f"env_id={config.env_id!r}: cannot import {module} ({exc})") from exc
    if name not in gym.registry:
        raise ConfigError(f"env_id={config.env_id!r} is not a registered env id")
    stages = [config.stage_env_kwargs(0)[1]] + [
        config.stage_env_kwargs(s.until_timesteps)[1] for s in config.curriculum
    ]
    first: spaces.Dict | None = None
    for kwargs in stages:
        try:
            env = EnvFactory(config.env_id, kwargs, config.observation_keys, None)()
        except ConfigError:
            raise
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"env_kwargs {kwargs!r} rejected by {config.env_id}: {exc}") from exc
        space = env.observation_space
        # An occgrid env's policy needs a map image; an env of other decisions (e.g.
        # agents.goal_policy's choice of frontier) may have none.
        occgrid = isinstance(env.unwrapped, OccGridEnv)
        env.close()
        assert isinstance(space, spaces.Dict)
        if occgrid and not image_keys(space):
            raise ConfigError(
                f"observation_keys {list(config.observation_keys)} hold no map image for the "
                "CNN: add 'local_map' (env_kwargs observe_local_map: true), 'ego_map' or 'map'"
            )
        first = space if first is None else first
    assert first is not None
    return first
