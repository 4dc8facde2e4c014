"""The PPO explorer: a stable-baselines3 policy behind the explorer interface.

A model trained by ``occgrid-train`` (or rl-zoo3) is a ``.zip`` plus the VecNormalize
statistics it was trained with. :class:`PPOExplorer` loads both, keeps only the observation
keys the policy was trained on, normalises them exactly as VecNormalize did during training
and acts deterministically by default::

    explorer = agents.make_explorer("ppo", env)                      # the shipped policy
    explorer = agents.make_explorer("ppo", env, path="runs/x/best_model.zip")

The statistics are stored as plain arrays (``<stem>_vecnormalize.npz``, read with
``allow_pickle=False``), so loading them runs no code. A stable-baselines3 model ``.zip``
itself holds pickled objects (its schedules): load only models from sources you trust.
rl-zoo3 writes its statistics as a pickle (``vecnormalize.pkl``); convert one you trust once
with ``python -m agents.ppo convert PATH/vecnormalize.pkl`` (:func:`convert_vecnormalize`).

This module is the only place in ``agents`` (with ``agents.training``) that imports torch
and stable-baselines3; ``import agents`` and ``import occgrid_env`` stay torch-free.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import pickle
import sys
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from gymnasium.wrappers import FilterObservation, OrderEnforcing, PassiveEnvChecker, TimeLimit
from stable_baselines3 import PPO
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.save_util import json_to_data
from stable_baselines3.common.vec_env import VecNormalize

from agents.base import Explorer
from agents.calibration import check_calibration
from agents.localization import OwnMapper, build_own_mapper, check_mapper_kind
from agents.scan_matching import CorrelativeConfig
from occgrid_env.env import MAP_OBSERVATION_FLAGS
from occgrid_env.observations import map_observers

__all__ = [
    "DEFAULT_POLICY",
    "MODEL_MAPPER",
    "ActionRepeat",
    "DiscreteWheels",
    "NormalizeStats",
    "OwnMapObservation",
    "PPOExplorer",
    "algorithm_of",
    "convert_vecnormalize",
    "load_policy",
    "load_vecnormalize",
    "model_statistics",
    "own_map_observation",
    "policy_observation_space",
    "save_vecnormalize",
    "saved_mapper_kind",
    "to_memory_format",
    "vecnormalize_path_for",
]

POLICY_DIR = Path(__file__).resolve().parent / "policies"
DEFAULT_POLICY = POLICY_DIR / "ppo_random.zip"
"""The shipped policy, trained on procedural ``OccGrid-Random-v0`` layouts."""

#: PPOExplorer's stall recovery: stalled when the estimated position stayed within this
#: distance (m) for this long (simulated s); then sample actions for RECOVERY_TIME_S.
STALL_DISTANCE_M = 0.02
STALL_TIME_S = 10.0
RECOVERY_TIME_S = 5.0


def own_map_observation(
    observation: dict[str, np.ndarray], mapper: OwnMapper, views: dict[str, Any]
) -> dict[str, np.ndarray]:
    """``observation`` with the map images and the pose of ``mapper``'s own map.

    ``views`` (``occgrid_env.observations.map_observers``, the keys to replace) draw the
    images of ``mapper.grid`` around its corrected pose; the odometry's pose becomes that pose
    (its last increment stays the wheels').
    """
    assert mapper.pose is not None
    pose = mapper.pose
    obs = dict(observation)
    odometry = np.asarray(observation["odometry"], dtype=np.float32).copy()
    odometry[:3] = pose
    obs["odometry"] = odometry
    for key, view in views.items():
        obs[key] = view.observe(mapper.grid, pose)
    return obs


class OwnMapObservation(gym.Wrapper[Any, Any, Any, Any]):
    """The env's map images and pose replaced by those of the robot's own map.

    On every step (and at reset) an own mapper of ``mapper_kind`` (as
    ``PPOExplorer(mapper_kind=...)`` keeps one, :func:`agents.localization.build_own_mapper`)
    takes the sonar scan and the odometry, and the observation's ``local_map`` / ``ego_map``
    / ``map`` and odometry pose become that map's, drawn exactly as the explorer shows them to
    its policy: a policy trained through this wrapper is trained on what it acts on. The env
    is asked not to draw its own images (``skip_next_observation``). It reads only what the
    robot senses; the reward and the info are the env's.

    Like the env, it can be told not to draw the next step's images (:meth:`skip_next_observation`,
    which :class:`ActionRepeat` calls for the held steps): the mapper still takes that step's
    scan, and :meth:`observe` draws them afterwards if that step turns out to be the last.

    Args:
        env: An OccGrid env (or a wrapper of one that passes its observations through).
        mapper_kind: ``"correlative"`` (the default), ``"scan_matching"`` or ``"graph"``.
    """

    def __init__(self, env: gym.Env[Any, Any], mapper_kind: str = "correlative") -> None:
        super().__init__(env)
        check_mapper_kind(mapper_kind)
        self.mapper_kind = mapper_kind
        space = env.observation_space
        if not isinstance(space, spaces.Dict) or not {"sonar", "odometry"} <= set(space.spaces):
            raise ValueError(
                "OwnMapObservation needs the env's 'sonar' and 'odometry' observation keys"
            )
        observers = map_observers(env.unwrapped.config)  # type: ignore[attr-defined]
        self._views = {k: v for k, v in observers.items() if k in space.spaces}
        self._robot = Explorer(env)  # the robot's geometry, for the mapper
        self.mapper: OwnMapper | None = None
        self._skip_next = False
        self._last: dict[str, np.ndarray] | None = None  # the env's, its images not drawn

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self._skip_next = False
        self._skip_images()
        obs, info = self.env.reset(**kwargs)
        self.mapper = build_own_mapper(self.mapper_kind, self._robot)
        return self._own(obs), info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        skip, self._skip_next = self._skip_next, False
        self._skip_images()
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._own(obs, draw=not skip), reward, terminated, truncated, info

    def skip_next_observation(self, keys: Any = None) -> None:
        """Let the next :meth:`step` update the own map but not draw its images.

        That step returns the env's observation with zeros for the images (its odometry the
        wheels' pose); :meth:`observe` gives the own map's observation of the state after it.
        ``keys`` is accepted for the env's signature; the images are skipped either way.
        """
        del keys
        self._skip_next = True

    def observe(self) -> dict[str, np.ndarray]:
        """The observation of the current state, as the last step would have returned it."""
        if self._last is None or self.mapper is None:
            raise RuntimeError("OwnMapObservation.observe needs a reset first")
        return own_map_observation(self._last, self.mapper, self._views)

    def _skip_images(self) -> None:
        if self._views:
            self.env.unwrapped.skip_next_observation(tuple(self._views))  # type: ignore[attr-defined]

    def _own(self, obs: dict[str, np.ndarray], draw: bool = True) -> dict[str, np.ndarray]:
        assert self.mapper is not None
        self.mapper.update(np.asarray(obs["odometry"][:3], dtype=np.float64), obs["sonar"])
        self._last = obs
        return own_map_observation(obs, self.mapper, self._views) if draw else obs


class ActionRepeat(gym.Wrapper[Any, Any, Any, Any]):
    """Hold each action for ``repeat`` env steps (the policy decides every ``repeat * dt``).

    At 0.1 s per step the robot moves at most 8 mm between decisions, so a discount of 0.99
    looks only 0.8 m ahead; holding each action 4 steps makes the same discount look 3.2 m
    ahead and makes each decision 4 times cheaper per simulated second. Rewards are summed;
    ``info["new_cells"]`` is the sum over the held steps and ``info["env_steps"]`` their count.

    The observations of the held steps but the last are thrown away, so the occgrid env is
    told not to compute them (``skip_next_observation``) when every wrapper between this one
    and the env is known to leave observations alone or to filter them statelessly
    (``TimeLimit``, ``OrderEnforcing``, ``PassiveEnvChecker``, SB3's ``Monitor``,
    ``FilterObservation``, :class:`DiscreteWheels`); if such a step ends the episode, its
    observation is computed then from the unchanged state. An :class:`OwnMapObservation` on
    the way is told instead (its mapper takes every scan, its images are drawn for the kept
    steps only). The observations returned are the same as without skipping.

    Args:
        env: The env.
        repeat: Env steps per action (1: no repeat).
    """

    def __init__(self, env: gym.Env[Any, Any], repeat: int = 4) -> None:
        if not (isinstance(repeat, int) and repeat >= 1):
            raise ValueError(f"action repeat must be an integer >= 1, got {repeat!r}")
        super().__init__(env)
        self.repeat = repeat
        found = _observation_filters(env)
        # The layer told to skip (the env, or an own map's wrapper) and the filters above it;
        # None: every observation is computed.
        self._skipper: Any = None if found is None else found[0]
        self._filters: list[FilterObservation] | None = None if found is None else found[1]

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step the env ``repeat`` times (fewer if the episode ends) with ``action``."""
        total = 0.0
        new_cells = 0
        steps = 0
        while True:
            skipped = self._filters is not None and steps < self.repeat - 1
            if skipped:
                self._skipper.skip_next_observation()
            obs, reward, terminated, truncated, info = self.env.step(action)
            steps += 1
            total += float(reward)
            new_cells += int(info.get("new_cells", 0))
            if terminated or truncated or steps == self.repeat:
                if skipped:
                    obs = self._observe()
                break
        info = dict(info, new_cells=new_cells, env_steps=steps)
        return obs, total, bool(terminated), bool(truncated), info

    def _observe(self) -> Any:
        """The env's current observation through the filters in between (innermost first)."""
        obs = self._skipper.observe()
        for wrapper in self._filters or ():
            obs = wrapper.observation(obs)
        return obs


def _switch_training_mode_only_on_change(policy: Any) -> None:
    """Make ``policy.set_training_mode(mode)`` walk the modules only when the mode changes.

    SB3's ``predict`` calls ``set_training_mode(False)`` on every call, which visits every
    module of the policy: a third of a decision of the shipped policy (cProfile, 200
    decisions: 0.24 s in ``Module.train`` of about 1.3 s). The mode set is the same either
    way (``policy.training`` follows every call that changes it), so are the actions.
    """
    switch = policy.set_training_mode

    def set_training_mode(mode: bool) -> None:
        if policy.training != mode:
            switch(mode)

    policy.set_training_mode = set_training_mode


def _predict_without_sb3s_checks(policy: Any) -> bool:
    """Give ``policy.predict`` a shorter path from a Dict of Box observations to the action.

    SB3's ``predict`` spends more than a quarter of a decision of the shipped policy around
    its networks (4.8 -> 3.4 ms per decision, 200 decisions of a maze drive, the same
    actions): ``obs_to_tensor`` deep-copies the observation and asks ``is_image_space`` of
    every key, and ``extract_features`` asks it again in ``preprocess_obs``. Here both are
    worked out once, from the policy's observation space, and set on the policy instance:

    * ``obs_to_tensor``: each key's array as a tensor shaped ``(-1, *space.shape)``, and
      whether it was vectorised; an array of another shape goes to SB3's own (which
      transposes channel-last images or raises);
    * ``_predict``: ``get_distribution``'s steps (the same modules, in the same order, on
      the same preprocessing: images ``/ 255`` where ``normalize_images``, else ``float``),
      then the distribution's ``get_actions``, so sampled actions draw the same numbers too;
      a deterministic action of a Categorical (discrete wheels) is the argmax of its
      probabilities computed as ``torch.distributions.Categorical`` computes them, without
      building the distribution (its argument checks cost a tenth of a decision).

    Only for an ``ActorCriticPolicy`` whose ``_predict``, ``get_distribution`` and
    ``obs_to_tensor`` are SB3's and whose observation space is a Dict of Box spaces (what
    ``occgrid-train`` builds); any other policy keeps SB3's path.

    Returns:
        Whether the shorter path was set.
    """
    from stable_baselines3.common.distributions import CategoricalDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
    from stable_baselines3.common.preprocessing import is_image_space

    space = policy.observation_space
    if not (
        isinstance(policy, ActorCriticPolicy)
        and type(policy)._predict is ActorCriticPolicy._predict
        and type(policy).get_distribution is ActorCriticPolicy.get_distribution
        and type(policy).obs_to_tensor is BasePolicy.obs_to_tensor
        and isinstance(space, spaces.Dict)
        and all(isinstance(sub, spaces.Box) for sub in space.spaces.values())
    ):
        return False
    shapes = {key: tuple(sub.shape or ()) for key, sub in space.spaces.items()}
    scaled = {
        key: bool(policy.normalize_images and is_image_space(sub))
        for key, sub in space.spaces.items()
    }
    sb3_obs_to_tensor = policy.obs_to_tensor
    extractor, mlp = policy.pi_features_extractor, policy.mlp_extractor
    # ``policy.device`` walks every module to find a parameter; ``Module.to`` keeps the
    # parameter objects (it moves their data), so one parameter says where they all are.
    parameter = next(policy.parameters())
    categorical = (
        type(policy.action_dist) is CategoricalDistribution
        and type(policy)._get_action_dist_from_latent
        is ActorCriticPolicy._get_action_dist_from_latent
    )

    def obs_to_tensor(observation: Any) -> tuple[Any, bool]:
        if not isinstance(observation, dict) or observation.keys() != shapes.keys():
            return sb3_obs_to_tensor(observation)
        tensors, vectorized = {}, False
        for key, shape in shapes.items():
            array = np.asarray(observation[key])
            if array.shape != shape:
                if array.shape[1:] != shape:
                    return sb3_obs_to_tensor(observation)
                vectorized = True
            if not array.flags.writeable:
                array = array.copy()
            tensors[key] = th.as_tensor(array.reshape((-1, *shape)), device=parameter.device)
        return tensors, vectorized

    def _predict(observation: dict[str, th.Tensor], deterministic: bool = False) -> th.Tensor:
        preprocessed = {
            key: tensor.float() / 255.0 if scaled[key] else tensor.float()
            for key, tensor in observation.items()
        }
        latent = mlp.forward_actor(extractor(preprocessed))
        if deterministic and categorical:
            # CategoricalDistribution.mode() without building the distribution: the argmax
            # of Categorical(logits=action_net(latent)).probs, the same operations in order.
            logits = policy.action_net(latent)
            logits = logits - logits.logsumexp(dim=-1, keepdim=True)
            return th.argmax(th.softmax(logits, dim=-1), dim=1)
        distribution = policy._get_action_dist_from_latent(latent)
        return distribution.get_actions(deterministic=deterministic)  # type: ignore[no-any-return]

    target: Any = policy  # instance attributes over the class's methods
    target.obs_to_tensor = obs_to_tensor
    target._predict = _predict
    return True


#: Wrappers whose ``step`` returns the wrapped env's observation as it is.
#: Wrappers that hand observations on untouched (SB3's Monitor reads only rewards, ends and
#: infos: rl-zoo3 and make_vec_env put it right over the env, under the ``env_wrapper`` list).
_PASS_THROUGH: tuple[type, ...] = (TimeLimit, OrderEnforcing, PassiveEnvChecker, Monitor)


def _observation_filters(env: gym.Env[Any, Any]) -> tuple[Any, list[FilterObservation]] | None:
    """The layer that can skip observations and the FilterObservation wrappers above it.

    The layer is the first :class:`OwnMapObservation` on the way down, else the env. None
    when a wrapper in between may do anything else with observations (then every step's
    observation is computed) or the env cannot skip them.
    """
    filters: list[FilterObservation] = []
    while isinstance(env, gym.Wrapper):
        if type(env) is OwnMapObservation:
            return env, filters[::-1]
        if type(env) is FilterObservation:
            filters.append(env)
        elif type(env) not in _PASS_THROUGH + (DiscreteWheels,):
            return None
        env = env.env
    if not callable(getattr(env, "skip_next_observation", None)):
        return None
    return env, filters[::-1]


def check_wheel_actions(actions: Any) -> tuple[tuple[float, float], ...]:
    """``actions`` as a tuple of (left, right) wheel speeds in [-1, 1], or ValueError."""
    try:
        table = tuple((float(left), float(right)) for left, right in actions)
    except (TypeError, ValueError):
        table = ()
    if len(table) < 2 or not all(
        math.isfinite(v) and -1.0 <= v <= 1.0 for pair in table for v in pair
    ):
        raise ValueError(
            f"wheel actions must be a list of at least 2 [left, right] pairs of wheel speeds in "
            f"[-1, 1], got {actions!r}"
        )
    return table


class DiscreteWheels(gym.ActionWrapper[Any, int, np.ndarray]):
    """Choose among a few wheel commands instead of two continuous wheel speeds.

    A Gaussian policy over wheel speeds that is unsure whether to turn left or right around an
    obstacle averages the two: its mean action, which deterministic evaluation takes, is to
    stand still, and with the same observation next time it stands still for good. A choice
    among discrete commands (argmax when deterministic) commits to one.

    Args:
        env: The env (its action: left and right wheel speeds in [-1, 1]).
        actions: ``[left, right]`` per discrete action.
    """

    def __init__(self, env: gym.Env[Any, Any], actions: Any) -> None:
        super().__init__(env)
        self.actions = check_wheel_actions(actions)
        self._table = np.array(self.actions, dtype=np.float32)
        self.action_space = spaces.Discrete(len(self.actions))  # type: ignore[assignment]

    def action(self, action: int) -> np.ndarray:
        """The wheel speeds of discrete action ``action``."""
        index = int(action)
        if not 0 <= index < len(self.actions):
            raise ValueError(f"discrete action must be in [0, {len(self.actions)}), got {action!r}")
        return self._table[index].copy()


STATS_SUFFIX = "_vecnormalize.npz"
_STATS_VERSION = 1


def vecnormalize_path_for(model_path: str | os.PathLike[str]) -> Path | None:
    """The VecNormalize statistics saved beside a model, or None if there are none.

    Looks for ``<stem>_vecnormalize.npz`` (what ``occgrid-train`` writes), then
    ``vecnormalize.npz`` in the same folder or one level down in ``<stem>/`` (where rl-zoo3
    keeps its ``vecnormalize.pkl``, once converted by :func:`convert_vecnormalize`).

    Raises:
        ValueError: If only a pickled ``.pkl`` is there (it is not loaded: a pickle can run
            code), saying how to convert it.
    """
    path = Path(model_path)
    folders = [path.parent, path.with_suffix("")]
    for candidate in [path.with_name(f"{path.stem}{STATS_SUFFIX}")] + [
        f / "vecnormalize.npz" for f in folders
    ]:
        if candidate.is_file():
            return candidate
    for pickled in [path.with_name(f"{path.stem}_vecnormalize.pkl")] + [
        f / "vecnormalize.pkl" for f in folders
    ]:
        if pickled.is_file():
            raise ValueError(
                f"PPO model {str(path)!r} has its VecNormalize statistics only as a pickle "
                f"({pickled}), which is not loaded (unpickling runs code). If you trust it, "
                f"convert it once: python -m agents.ppo convert {pickled}"
            )
    return None


@dataclass(frozen=True)
class NormalizeStats:
    """VecNormalize's observation statistics as plain arrays, and its normalisation.

    Attributes:
        keys: The normalised observation keys (the others pass unchanged).
        mean: Running mean per key.
        var: Running variance per key.
        count: Samples behind each key's statistics.
        clip_obs: Normalised values are clipped to [-clip_obs, clip_obs].
        epsilon: Added to the variance before the square root.
        ret_mean: Running mean of the discounted return (training resumes with it).
        ret_var: Its variance.
        ret_count: Its sample count.
    """

    keys: tuple[str, ...]
    mean: dict[str, np.ndarray]
    var: dict[str, np.ndarray]
    count: dict[str, float]
    clip_obs: float
    epsilon: float
    ret_mean: np.ndarray
    ret_var: np.ndarray
    ret_count: float

    @classmethod
    def from_vecnormalize(cls, venv: VecNormalize) -> NormalizeStats:
        """The statistics of a VecNormalize (Dict observations)."""
        keys = tuple(venv.norm_obs_keys or []) if venv.norm_obs else ()
        rms: Any = venv.obs_rms
        return cls(
            keys=keys,
            mean={k: np.array(rms[k].mean, dtype=np.float64) for k in keys},
            var={k: np.array(rms[k].var, dtype=np.float64) for k in keys},
            count={k: float(rms[k].count) for k in keys},
            clip_obs=float(venv.clip_obs),
            epsilon=float(venv.epsilon),
            ret_mean=np.array(venv.ret_rms.mean, dtype=np.float64),
            ret_var=np.array(venv.ret_rms.var, dtype=np.float64),
            ret_count=float(venv.ret_rms.count),
        )

    def apply_to(self, venv: VecNormalize) -> None:
        """Give a VecNormalize these statistics (to resume training with them).

        Raises:
            ValueError: If its normalised keys or their shapes differ.
        """
        keys = tuple(venv.norm_obs_keys or []) if venv.norm_obs else ()
        if keys != self.keys:
            raise ValueError(f"statistics normalise keys {self.keys}, the env {keys}")
        rms: Any = venv.obs_rms
        for k in keys:
            if rms[k].mean.shape != self.mean[k].shape:
                raise ValueError(
                    f"statistics of {k!r} have shape {self.mean[k].shape}, the env's "
                    f"{rms[k].mean.shape}"
                )
            rms[k].mean, rms[k].var, rms[k].count = (
                self.mean[k].copy(),
                self.var[k].copy(),
                self.count[k],
            )
        venv.ret_rms.mean, venv.ret_rms.var = self.ret_mean.copy(), self.ret_var.copy()
        venv.ret_rms.count = self.ret_count

    def normalize_obs(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Normalise an observation as VecNormalize does: clip((x - mean) / sqrt(var + eps))."""
        out = dict(obs)
        for k in self.keys:
            scaled = (np.asarray(obs[k], dtype=np.float64) - self.mean[k]) / np.sqrt(
                self.var[k] + self.epsilon
            )
            out[k] = np.clip(scaled, -self.clip_obs, self.clip_obs).astype(np.float32)
        return out


def save_vecnormalize(stats: NormalizeStats | VecNormalize, path: str | os.PathLike[str]) -> Path:
    """Write statistics to ``path`` (``.npz`` of plain arrays), atomically."""
    if isinstance(stats, VecNormalize):
        stats = NormalizeStats.from_vecnormalize(stats)
    path = Path(path)
    arrays: dict[str, np.ndarray] = {
        "version": np.array(_STATS_VERSION),
        "keys": np.array(stats.keys, dtype=np.str_),
        "clip_obs": np.array(stats.clip_obs),
        "epsilon": np.array(stats.epsilon),
        "ret_mean": stats.ret_mean,
        "ret_var": stats.ret_var,
        "ret_count": np.array(stats.ret_count),
    }
    for i, k in enumerate(stats.keys):
        arrays[f"mean_{i}"] = stats.mean[k]
        arrays[f"var_{i}"] = stats.var[k]
        arrays[f"count_{i}"] = np.array(stats.count[k])
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez(tmp, **arrays)  # type: ignore[arg-type]
    os.replace(tmp, path)
    return path


def load_vecnormalize(path: str | os.PathLike[str]) -> NormalizeStats:
    """Load statistics written by :func:`save_vecnormalize` (no pickle is read).

    Raises:
        FileNotFoundError: if ``path`` does not exist.
        ValueError: if ``path`` is not such a file (a ``.pkl`` is refused, see
            :func:`convert_vecnormalize`).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"VecNormalize statistics file {str(path)!r} does not exist")
    if path.suffix == ".pkl":
        raise ValueError(
            f"VecNormalize statistics file {str(path)!r} is a pickle, which is not loaded "
            f"(unpickling runs code); if you trust it: python -m agents.ppo convert {path}"
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            keys = tuple(str(k) for k in data["keys"])
            return NormalizeStats(
                keys=keys,
                mean={k: np.array(data[f"mean_{i}"]) for i, k in enumerate(keys)},
                var={k: np.array(data[f"var_{i}"]) for i, k in enumerate(keys)},
                count={k: float(data[f"count_{i}"]) for i, k in enumerate(keys)},
                clip_obs=float(data["clip_obs"]),
                epsilon=float(data["epsilon"]),
                ret_mean=np.array(data["ret_mean"]),
                ret_var=np.array(data["ret_var"]),
                ret_count=float(data["ret_count"]),
            )
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(
            f"VecNormalize statistics file {str(path)!r} is not a statistics .npz: {exc}"
        ) from exc


def convert_vecnormalize(
    pickled: str | os.PathLike[str], out: str | os.PathLike[str] | None = None
) -> Path:
    """Convert a pickled VecNormalize (rl-zoo3's ``vecnormalize.pkl``) to a statistics ``.npz``.

    This unpickles ``pickled``, which can run any code: use it only on files you trust.

    Args:
        pickled: The ``.pkl``.
        out: The ``.npz`` to write (default: beside it, ``.npz`` for ``.pkl``).

    Raises:
        ValueError: If the file does not hold a VecNormalize.
    """
    pickled = Path(pickled)
    try:
        with open(pickled, "rb") as fh:
            venv = pickle.load(fh)  # noqa: S301 - the caller vouches for the file
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError) as exc:
        raise ValueError(f"{str(pickled)!r} is not a pickled VecNormalize: {exc}") from exc
    if not isinstance(venv, VecNormalize):
        raise ValueError(f"{str(pickled)!r} holds a {type(venv).__name__}, not a VecNormalize")
    target = Path(out) if out is not None else pickled.with_suffix(".npz")
    return save_vecnormalize(venv, target)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m agents.ppo convert PKL [NPZ]``: convert trusted pickled statistics."""
    parser = argparse.ArgumentParser(prog="python -m agents.ppo")
    commands = parser.add_subparsers(dest="command", required=True)
    convert = commands.add_parser(
        "convert",
        help="convert a pickled VecNormalize you trust (unpickling runs code) to .npz",
    )
    convert.add_argument("pkl")
    convert.add_argument("npz", nargs="?")
    args = parser.parse_args(argv)
    try:
        written = convert_vecnormalize(args.pkl, args.npz)
    except (OSError, ValueError) as exc:
        print(f"agents.ppo: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {written}")
    return 0


def _zero(_: float) -> float:
    return 0.0


def algorithm_of(path: str | os.PathLike[str]) -> type[OnPolicyAlgorithm]:
    """The class that saved a model ``.zip``: PPO, or sb3-contrib's RecurrentPPO (LSTM policy).

    Read from the policy class's module named in the zip's ``data`` (JSON; nothing is
    unpickled). A file that is not such a zip is left to the loader to refuse.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
        module = str(data.get("policy_class", {}).get("__module__", ""))
    except (OSError, KeyError, ValueError, AttributeError, zipfile.BadZipFile):
        return PPO
    if module.startswith("sb3_contrib.common.recurrent"):
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO  # type: ignore[no-any-return]
    return PPO


class _NoOptimizer:
    """Stands in for the policy's optimizer in a model loaded for inference.

    Building any ``torch.optim.Optimizer`` imports ``torch._dynamo`` (3-4 s on first use, in
    every process), and acting never steps one. The saved optimizer state is not loaded.
    """

    def __init__(self, params: Any, **_: Any) -> None:
        pass

    def load_state_dict(self, state: Any, strict: bool = True) -> None:
        pass

    def state_dict(self) -> dict[str, Any]:
        raise RuntimeError(
            "this model was loaded for inference only (agents.ppo.load_policy) and has no "
            "optimizer state to save; load it with PPO.load (or RecurrentPPO.load) to train it"
        )


def _inference_only() -> dict[str, Any]:
    # The schedules are pickled functions (rl-zoo3's live in rl_zoo3.utils); acting needs none.
    return {"learning_rate": 0.0, "lr_schedule": _zero, "clip_range": _zero}


def _saved_data(path: Path) -> dict[str, Any]:
    """The attributes saved in a model ``.zip`` (its ``data``), schedules left out."""
    with zipfile.ZipFile(path) as archive:
        return json_to_data(archive.read("data").decode(), custom_objects=_inference_only())


def policy_observation_space(path: str | os.PathLike[str]) -> spaces.Space[Any]:
    """The observation space a model ``.zip`` was trained on, read without its weights.

    Raises:
        FileNotFoundError, ValueError: as :func:`load_policy`.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"PPO model file {str(path)!r} does not exist")
    try:
        space = _saved_data(path)["observation_space"]
    except (zipfile.BadZipFile, KeyError, EOFError, pickle.UnpicklingError, ValueError) as exc:
        raise ValueError(
            f"PPO model file {str(path)!r} is not a stable-baselines3 PPO .zip: {exc}"
        ) from exc
    if not isinstance(space, spaces.Space):
        raise ValueError(f"PPO model file {str(path)!r} holds no observation space")
    return space


def load_policy(path: str | os.PathLike[str], device: str = "cpu") -> OnPolicyAlgorithm:
    """Load a PPO (or RecurrentPPO) model for inference (no env, schedules or optimizer).

    The model acts and its weights can be copied, but it cannot be trained or saved (its
    optimizer is :class:`_NoOptimizer`); load it with ``PPO.load`` for that.

    Raises:
        FileNotFoundError: if ``path`` does not exist.
        ValueError: if ``path`` is not a stable-baselines3 model file.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"PPO model file {str(path)!r} does not exist")
    try:
        saved = _saved_data(path).get("policy_kwargs") or {}
        policy_kwargs = dict(saved, optimizer_class=_NoOptimizer)
        model = algorithm_of(path).load(
            path,
            device=device,
            custom_objects={**_inference_only(), "policy_kwargs": policy_kwargs},
        )
    except (
        zipfile.BadZipFile,
        KeyError,
        EOFError,
        pickle.UnpicklingError,
        RuntimeError,
        ValueError,
    ) as exc:
        raise ValueError(
            f"PPO model file {str(path)!r} is not a stable-baselines3 PPO .zip: {exc}"
        ) from exc
    # Act in the memory order it was trained in (agents.training.train.set_memory_format),
    # so that a loaded model gives the trained one's actions to the last bit.
    if getattr(model, "channels_last", False):
        to_memory_format(model.policy, channels_last=True)
    return model


def to_memory_format(module: th.nn.Module, channels_last: bool) -> None:
    """Run ``module``'s convolutions channels-last, or in PyTorch's default order.

    Channels-last stores the 4-D weights so and gives each ``Conv2d`` its input so (a
    forward pre-hook; a no-op on an input already in that order, as every convolution's
    after the first is). The parameters stay the same objects, only their storage order
    changes; the arithmetic is the same up to float rounding.
    """
    memory_format = th.channels_last if channels_last else th.contiguous_format
    module.to(memory_format=memory_format)  # type: ignore[call-overload]  # not in the stubs
    for layer in module.modules():
        if not isinstance(layer, th.nn.Conv2d):
            continue
        handle = layer.__dict__.pop("_channels_last_hook", None)
        if handle is not None:
            handle.remove()
        if channels_last:
            layer.__dict__["_channels_last_hook"] = layer.register_forward_pre_hook(
                _channels_last_input
            )


def _channels_last_input(layer: th.nn.Module, args: tuple[Any, ...]) -> tuple[Any, ...]:
    return (args[0].contiguous(memory_format=th.channels_last), *args[1:])


def model_statistics(
    model_path: Path, vecnormalize_path: str | os.PathLike[str] | bool | None
) -> NormalizeStats | None:
    """A model's VecNormalize statistics, as the explorers take ``vecnormalize_path``.

    None or True: those beside the model (:func:`vecnormalize_path_for`); False: none (a
    model trained without VecNormalize); a path: that file.

    Raises:
        FileNotFoundError: if none lie beside the model, saying where it looked.
    """
    if vecnormalize_path is None or vecnormalize_path is True:
        found = vecnormalize_path_for(model_path)
        if found is None:
            raise FileNotFoundError(
                f"no VecNormalize statistics beside PPO model {str(model_path)!r} (looked for "
                f"{model_path.stem}{STATS_SUFFIX} and vecnormalize.npz); pass "
                "vecnormalize_path=PATH, or vecnormalize_path=False for a model trained "
                "without VecNormalize"
            )
        return load_vecnormalize(found)
    if vecnormalize_path is False:
        return None
    return load_vecnormalize(vecnormalize_path)


#: ``PPOExplorer(mapper_kind=MODEL_MAPPER)``: the own map the model says it acts on.
MODEL_MAPPER = "model"


def saved_mapper_kind(model: Any, path: str | os.PathLike[str] = "model") -> str | None:
    """The own mapper ``model`` was trained to act on (``occgrid-train``'s
    ``explorer_mapper_kind``, saved as ``model.mapper_kind``); None if it names none."""
    kind = getattr(model, "mapper_kind", None)
    if kind is not None:
        try:
            check_mapper_kind(kind)
        except ValueError as exc:
            raise ValueError(f"PPO model {str(path)!r} saves {exc}") from None
    return kind


class PPOExplorer(Explorer):
    """An explorer driven by a trained stable-baselines3 PPO policy.

    Args:
        env: The env the explorer acts in; it must expose every observation key the policy
            was trained on (e.g. build it with ``observe_local_map=True``).
        path: The model ``.zip``; None loads the shipped policy
            (``agents/policies/ppo_random.zip``). A RecurrentPPO model (sb3-contrib,
            ``algo: recurrent_ppo``) works too: its LSTM state is carried from one decision
            to the next and starts afresh at :meth:`reset`.
        vecnormalize_path: The VecNormalize statistics; None looks beside the model (see
            :func:`vecnormalize_path_for`); False means the model was trained without
            VecNormalize.
        deterministic: Act with the most likely action (True, the default) or sample from the
            policy.
        stall_recovery: A deterministic memoryless policy can fall into a cycle that goes
            nowhere (turn left, turn right, ...) and repeat it for good. With this on (the
            default), when the estimated position has stayed within ``STALL_DISTANCE_M`` for
            ``STALL_TIME_S`` simulated seconds, the explorer samples the policy's actions for
            ``RECOVERY_TIME_S`` seconds, then goes back to deterministic actions (a recovery
            behaviour, as navigation stacks have; sampling is seeded by :meth:`reset`).
        action_repeat: Env steps each decision is held for; None takes the value the model was
            trained with (``occgrid-train`` saves it in the model; 1 if absent, e.g. rl-zoo3).
        wheel_actions: For a policy with discrete actions (:class:`DiscreteWheels`), the
            ``[left, right]`` wheel speeds of each; None takes those saved in the model
            (``occgrid-train`` saves them; pass them for an rl-zoo3 model).
        device: Torch device for inference.
        mapper_kind: ``"model"`` (the default): the one the model was trained to act on,
            saved in it by ``occgrid-train`` from the config's ``explorer_mapper_kind``
            (None for a model that does not say, e.g. rl-zoo3's). None: the policy sees the
            env's observations: map images of the env's grid, which is drawn at the
            dead-reckoned pose, and that pose. ``"correlative"``, ``"scan_matching"`` or
            ``"graph"``: the explorer keeps its own map from the sonar and the odometry, as
            the planning explorers do (:func:`agents.localization.build_own_mapper`), and
            the policy sees the same images of that map around the corrected pose, and that
            pose in its ``odometry`` key (the last odometry increment stays the wheels').
            The map is updated on every env step, the held ones included.
        odometry_calibration: With the correlative own map, ``"none"`` (the default: the
            online calibration the own-map recipes trained with) or ``"bench"``: its filter
            starts from the robot's bench calibration, as the planning explorers' does
            (:mod:`agents.calibration`).

    Attributes:
        matcher_settings: Settings of the correlative matcher (the ``"graph"`` mapper's
            front end) that :meth:`reset` builds the own map with, under the calibration of
            ``odometry_calibration``, as the planning explorers' attribute of that name;
            None (the default): the defaults. Set it before ``reset``.

    Raises:
        FileNotFoundError: if the model or its statistics are missing, naming the path.
        ValueError: if a file is malformed, the env lacks an observation key the policy
            needs, or ``mapper_kind`` is unknown.
    """

    name = "ppo"
    relative_cost = 2.0
    matcher_settings: CorrelativeConfig | None = None

    def __init__(
        self,
        env: gym.Env[Any, Any],
        path: str | os.PathLike[str] | None = None,
        vecnormalize_path: str | os.PathLike[str] | bool | None = None,
        deterministic: bool = True,
        action_repeat: int | None = None,
        wheel_actions: Any = None,
        stall_recovery: bool = True,
        device: str = "cpu",
        mapper_kind: str | None = MODEL_MAPPER,
        odometry_calibration: str = "none",
    ) -> None:
        super().__init__(env)
        if mapper_kind is not None and mapper_kind != MODEL_MAPPER:
            check_mapper_kind(mapper_kind)
        check_calibration(odometry_calibration)
        self.mapper: OwnMapper | None = None
        self.path = Path(path) if path is not None else DEFAULT_POLICY
        self.model = load_policy(self.path, device=device)
        if mapper_kind == MODEL_MAPPER:
            mapper_kind = saved_mapper_kind(self.model, self.path)
        self.mapper_kind: str | None = mapper_kind
        self.odometry_calibration = odometry_calibration
        self.deterministic = deterministic
        repeat = getattr(self.model, "action_repeat", 1) if action_repeat is None else action_repeat
        if not (isinstance(repeat, int) and repeat >= 1):
            raise ValueError(f"action_repeat must be an integer >= 1, got {repeat!r}")
        self.action_repeat = repeat
        self.wheel_actions: np.ndarray | None = None
        if isinstance(self.model.action_space, spaces.Discrete):
            table = (
                wheel_actions
                if wheel_actions is not None
                else getattr(self.model, "wheel_actions", None)
            )
            if table is None:
                raise ValueError(
                    f"PPO model {str(self.path)!r} chooses among {self.model.action_space.n} "
                    "discrete actions but does not say which wheel speeds they are; pass "
                    "wheel_actions=[[left, right], ...] as in its training's DiscreteWheels"
                )
            self.wheel_actions = np.array(check_wheel_actions(table), dtype=np.float32)
            if len(self.wheel_actions) != self.model.action_space.n:
                raise ValueError(
                    f"PPO model {str(self.path)!r} has {self.model.action_space.n} discrete "
                    f"actions, wheel_actions lists {len(self.wheel_actions)}"
                )
        self._held: np.ndarray | None = None
        self._held_for = 0
        # A recurrent policy's (LSTM) state, carried from one decision to the next.
        self.recurrent = not isinstance(self.model, PPO)
        _switch_training_mode_only_on_change(self.model.policy)
        _predict_without_sb3s_checks(self.model.policy)
        self._state: Any = None
        self._episode_start = True
        self.stall_recovery = bool(stall_recovery)
        decision_s = self.action_repeat * float(env.unwrapped.config.robot.control_dt)  # type: ignore[attr-defined]
        self._stall_decisions = max(2, math.ceil(STALL_TIME_S / decision_s))
        self._recovery_decisions = max(1, math.ceil(RECOVERY_TIME_S / decision_s))
        self._recent: collections.deque[tuple[float, float]] = collections.deque(
            maxlen=self._stall_decisions
        )
        self._recovering = 0
        self.recoveries = 0  # recoveries this episode

        self.vecnormalize = model_statistics(self.path, vecnormalize_path)

        policy_space = self.model.observation_space
        if not isinstance(policy_space, spaces.Dict):
            raise ValueError(
                f"PPO model {str(self.path)!r} was trained on a {type(policy_space).__name__} "
                "observation; the PPO explorer needs a Dict policy (MultiInputPolicy)"
            )
        self.observation_keys: tuple[str, ...] = tuple(policy_space.spaces)
        env_space = env.observation_space
        assert isinstance(env_space, spaces.Dict)
        for key, space in policy_space.spaces.items():
            if key not in env_space.spaces:
                flag = MAP_OBSERVATION_FLAGS.get(key)
                how = f" (build the env with {flag}=True)" if flag else ""
                raise ValueError(
                    f"PPO model {str(self.path)!r} needs observation key {key!r}, which the env "
                    f"does not provide{how}; env keys: {', '.join(env_space.spaces)}"
                )
            if env_space.spaces[key].shape != space.shape:
                hint = ""
                if key == "ego_map" and space.shape is not None:
                    hint = f" (build the env with ego_map_frontier={space.shape[0] == 3})"
                raise ValueError(
                    f"PPO model {str(self.path)!r} needs observation {key!r} of shape "
                    f"{space.shape}, the env gives {env_space.spaces[key].shape}{hint}"
                )
        observers = map_observers(env.unwrapped.config)  # type: ignore[attr-defined]
        self._own_views = {k: v for k, v in observers.items() if k in self.observation_keys}
        self._image_keys = tuple(key for key in env_space.spaces if key in observers)

    def own_observation(self, observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``observation`` with the map images and pose of the own map (``mapper_kind``)."""
        assert self.mapper is not None
        return own_map_observation(observation, self.mapper, self._own_views)

    @staticmethod
    def env_kwargs(path: str | os.PathLike[str] | None = None, **_: Any) -> dict[str, Any]:
        """The env options the policy needs (``observe_local_map``, ``observe_ego_map``...).

        Args:
            path: The model, as for the constructor (None: the shipped policy).
            **_: The constructor's other arguments, which need nothing from the env.
        """
        space = policy_observation_space(path if path is not None else DEFAULT_POLICY)
        keys = set(space.spaces) if isinstance(space, spaces.Dict) else set()
        needs: dict[str, Any] = {flag: key in keys for key, flag in MAP_OBSERVATION_FLAGS.items()}
        if "ego_map" in keys:
            assert isinstance(space, spaces.Dict)
            ego = space.spaces["ego_map"].shape
            needs["ego_map_frontier"] = ego is not None and ego[0] == 3
        return needs

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode; seeds torch's sampling (stochastic actions, recoveries)."""
        super().reset(seed)
        self._held = None
        self._held_for = 0
        self._state = None
        self._episode_start = True
        self._recent.clear()
        self._recovering = 0
        self.recoveries = 0
        self.mapper = (
            None
            if self.mapper_kind is None
            else build_own_mapper(
                self.mapper_kind,
                self,
                self.matcher_settings,
                calibration=self.odometry_calibration,
            )
        )
        if seed is not None and (self.stall_recovery or not self.deterministic):
            th.manual_seed(seed)

    def _stalled(self, observation: dict[str, np.ndarray]) -> bool:
        """Whether this decision is part of a recovery (see ``stall_recovery``)."""
        if not self.stall_recovery:
            return False
        if self._recovering > 0:
            self._recovering -= 1
            return True
        x, y = (float(v) for v in np.asarray(observation["odometry"])[:2])
        recent = self._recent
        recent.append((x, y))
        if len(recent) == recent.maxlen and all(
            math.hypot(x - px, y - py) < STALL_DISTANCE_M for px, py in recent
        ):
            recent.clear()
            self._recovering = self._recovery_decisions - 1
            self.recoveries += 1
            return True
        return False

    def policy_observation(self, observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The observation as the policy saw it in training: its keys only, normalised."""
        obs = {key: np.asarray(observation[key]) for key in self.observation_keys}
        if self.vecnormalize is not None:
            obs = self.vecnormalize.normalize_obs(obs)
        return obs

    def unused_observation_keys(self) -> tuple[str, ...]:
        """The env's map images when the next :meth:`act` will not read them.

        That is when it holds its action (``action_repeat``), and always with
        ``mapper_kind``: the policy then sees the images of its own map.
        """
        holding = self._held is not None and self._held_for < self.action_repeat
        return self._image_keys if holding or self.mapper is not None else ()

    def act(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """The policy's wheel speeds (left, right) in [-1, 1] for this observation.

        With ``action_repeat`` k the policy decides on every k-th call and the calls between
        return the held action, as in training.
        """
        if self.mapper is not None:
            self.mapper.update(
                np.asarray(observation["odometry"][:3], dtype=np.float64), observation["sonar"]
            )
        elif self.mapper_kind is not None:
            raise RuntimeError("call reset(seed) after env.reset() before act()")
        if self._held is not None and self._held_for < self.action_repeat:
            self._held_for += 1
            return self._held.copy()
        if self.mapper is not None:
            observation = self.own_observation(observation)
        memory: dict[str, Any] = {}
        if self.recurrent:
            memory = {"state": self._state, "episode_start": np.array([self._episode_start])}
        action, state = self.model.predict(
            self.policy_observation(observation),  # type: ignore[arg-type]
            deterministic=self.deterministic and not self._stalled(observation),
            **memory,
        )
        if self.recurrent:
            self._state, self._episode_start = state, False
        if self.wheel_actions is not None:
            self._held = self.wheel_actions[int(np.asarray(action).reshape(()))].copy()
        else:
            self._held = np.clip(np.asarray(action, dtype=np.float32).reshape(2), -1.0, 1.0)
        self._held_for = 1
        return self._held.copy()


if __name__ == "__main__":
    sys.exit(main())
