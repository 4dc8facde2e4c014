"""Train a PPO explorer: ``occgrid-train CONFIG`` or ``python -m agents.training CONFIG``.

Read top to bottom, the script is:

1. :class:`TrainConfig`, the one documented set of options, loaded from a YAML in
   ``configs/`` (unknown keys are rejected by name before anything is built or written);
2. :func:`make_vec_env`: ``n_envs`` copies of the env, each filtered to the observation keys
   and wrapped in a Monitor, in a SubprocVecEnv (more than one core) or a DummyVecEnv, under
   VecNormalize on the vector keys only (the map images go raw to the CNN);
3. the callbacks: TensorBoard scalars read from the env's infos (coverage, new cells,
   collisions, episode length), checkpoints (model + VecNormalize) every
   ``checkpoint_freq`` steps, the best model by periodic evaluation;
4. :func:`train`: a fresh ``MultiInputPolicy`` PPO, or the last checkpoint in ``out_dir``
   (with ``--resume``, or automatically when checkpoints exist) continued with
   ``reset_num_timesteps=False`` so the step count and schedules carry on, then ``learn``.

Reward shaping and the world generator's parameters are env keyword arguments, so they live
in the YAML's ``env_kwargs`` (and, per curriculum stage, in ``curriculum``), never in code.

Example::

    occgrid-train configs/ppo_tiny.yaml --out runs/tiny
    occgrid-train configs/ppo_random.yaml --set total_timesteps=2000000   # resumes if run before
    tensorboard --logdir runs/ppo_random/tb
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import os
import re
import signal
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
import yaml
from gymnasium import spaces
from gymnasium.wrappers import FilterObservation
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecNormalize

import occgrid_env  # noqa: F401  (registers the env ids)
from agents.ppo import (
    STATS_SUFFIX,
    ActionRepeat,
    DiscreteWheels,
    NormalizeStats,
    check_wheel_actions,
    load_vecnormalize,
    save_vecnormalize,
)
from agents.training.vector import OccGridVecEnv
from occgrid_env.config import (
    ConfigError,
    build_dataclass,
    check_value,
    is_integer,
    is_real,
    load_yaml,
)
from occgrid_env.env import MAP_OBSERVATION_FLAGS

__all__ = [
    "CurriculumStage",
    "NormalizeConfig",
    "PPOConfig",
    "TrainConfig",
    "latest_checkpoint",
    "load_train_config",
    "main",
    "EnvFactory",
    "build_model",
    "make_vec_env",
    "normalize_vec_env",
    "parse_set",
    "plot_training_curve",
    "train",
]

# ----------------------------------------------------------------------------- options


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters (see stable_baselines3.PPO) and the policy network's size.

    Attributes:
        learning_rate: Adam step size.
        lr_schedule: ``"constant"`` or ``"linear"`` (decays to 0 at ``total_timesteps``).
        n_steps: Steps per env per rollout (the rollout has ``n_steps * n_envs`` steps).
        batch_size: Minibatch size; must divide ``n_steps * n_envs``.
        n_epochs: Passes over each rollout.
        gamma: Discount factor.
        gae_lambda: GAE lambda.
        clip_range: PPO clip range.
        ent_coef: Entropy bonus weight.
        vf_coef: Value loss weight.
        max_grad_norm: Gradient clipping norm.
        target_kl: Stop an update's epochs early above this KL, or None.
        log_std_init: Initial log standard deviation of the Gaussian wheel-speed policy.
        cnn_output_dim: Features from the NatureCNN on each map key.
        net_arch: Hidden layers of the policy and value heads (separate, same sizes).
    """

    learning_rate: float = 3e-4
    lr_schedule: str = "constant"
    n_steps: int = 512
    batch_size: int = 256
    n_epochs: int = 4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    target_kl: float | None = None
    log_std_init: float = 0.0
    cnn_output_dim: int = 128
    net_arch: tuple[int, ...] = (64, 64)


@dataclass(frozen=True)
class NormalizeConfig:
    """VecNormalize options; observations are normalised on the vector keys only.

    Attributes:
        norm_obs: Normalise the vector observation keys (sonar, odometry).
        norm_reward: Scale rewards by the running std of the discounted return.
        clip_obs: Clip normalised observations to +- this.
        clip_reward: Clip scaled rewards to +- this.
    """

    norm_obs: bool = True
    norm_reward: bool = True
    clip_obs: float = 10.0
    clip_reward: float = 10.0


@dataclass(frozen=True)
class CurriculumStage:
    """One curriculum stage: env keyword arguments used until a step count.

    Attributes:
        until_timesteps: The stage lasts while ``num_timesteps`` is below this.
        env_kwargs: Merged (nested) over the config's ``env_kwargs`` for this stage.
    """

    until_timesteps: int
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class TrainConfig:
    """Everything that defines a training run (the YAML's top-level keys).

    Attributes:
        env_id: A registered env id (``OccGrid-Random-v0``, ...).
        env_kwargs: Keyword arguments of ``gymnasium.make``: reward weights (``reward``), the
            world generator (``world``), sensors, ``observe_local_map``... (see OccGridEnv).
        max_episode_steps: Episode length in env steps, or None for the registered one.
        action_repeat: Env steps each action is held for (:class:`agents.ppo.ActionRepeat`);
            the step counts below (``n_steps``, ``total_timesteps``, ``eval_freq``,
            ``checkpoint_freq``) are then in decisions, each ``action_repeat`` env steps. Saved
            in the model, so :class:`~agents.ppo.PPOExplorer` repeats the same way.
        wheel_actions: ``[[left, right], ...]``: the policy chooses among these wheel
            commands (:class:`agents.ppo.DiscreteWheels`, saved in the model) instead of
            setting both wheel speeds; None (the default) for continuous wheel speeds.
        observation_keys: The observation keys the policy sees; at least one map key
            (``local_map`` or ``map``), which goes to the CNN.
        n_envs: Parallel envs.
        vec_env: ``"vector"`` (all envs in one :class:`occgrid_env.OccGridVectorEnv`, their
            rays cast by one kernel, through :class:`agents.training.vector.OccGridVecEnv`),
            ``"subproc"`` or ``"dummy"`` (one single env per robot in SB3's VecEnvs), or
            ``"auto"`` (``"vector"``).
        ppo: PPO hyperparameters.
        normalize: VecNormalize options.
        curriculum: Stages applied in order (the last stage lasts to the end); empty for none.
        total_timesteps: Env steps to train in all (counting steps before a resume).
        seed: Seed of the policy and the envs (env ``i`` gets ``seed + i``).
        eval_freq: Evaluate every this many env steps (0: never; no best model then).
        n_eval_episodes: Episodes per evaluation.
        checkpoint_freq: Save model + VecNormalize every this many env steps (0: only at the end).
        out_dir: Where checkpoints, best and final models, TensorBoard logs and the config go.
        progress_bar: Show a tqdm/rich progress bar during ``learn``.
        device: Torch device.
        torch_threads: Torch threads in each process (1 is fastest with several envs).
        verbose: stable-baselines3 verbosity (0, 1, 2).
    """

    env_id: str = "OccGrid-Random-v0"
    env_kwargs: Mapping[str, Any] = field(default_factory=lambda: {"observe_local_map": True})
    max_episode_steps: int | None = None
    action_repeat: int = 1
    wheel_actions: tuple[tuple[float, float], ...] | None = None
    observation_keys: tuple[str, ...] = ("sonar", "local_map")
    n_envs: int = 2
    vec_env: str = "auto"
    ppo: PPOConfig = field(default_factory=PPOConfig)
    normalize: NormalizeConfig = field(default_factory=NormalizeConfig)
    curriculum: tuple[CurriculumStage, ...] = ()
    total_timesteps: int = 1_000_000
    seed: int = 0
    eval_freq: int = 50_000
    n_eval_episodes: int = 5
    checkpoint_freq: int = 50_000
    out_dir: str = "runs/ppo"
    progress_bar: bool = True
    device: str = "cpu"
    torch_threads: int = 1
    verbose: int = 1

    def __post_init__(self) -> None:
        def positive_int(key: str, value: object) -> None:
            check_value(is_integer(value) and value > 0, key, value, "an integer > 0")  # type: ignore[operator]

        check_value(
            isinstance(self.env_id, str) and bool(self.env_id),
            "env_id",
            self.env_id,
            "a registered env id",
        )
        check_value(
            isinstance(self.env_kwargs, Mapping), "env_kwargs", self.env_kwargs, "a mapping"
        )
        if self.max_episode_steps is not None:
            positive_int("max_episode_steps", self.max_episode_steps)
        check_value(
            len(self.observation_keys) > 0
            and all(isinstance(k, str) for k in self.observation_keys),
            "observation_keys",
            self.observation_keys,
            "a non-empty list of observation keys",
        )
        positive_int("n_envs", self.n_envs)
        positive_int("action_repeat", self.action_repeat)
        if self.wheel_actions is not None:
            try:
                table = check_wheel_actions(self.wheel_actions)
            except ValueError as exc:
                raise ConfigError(f"wheel_actions: {exc}") from None
            object.__setattr__(self, "wheel_actions", table)
        check_value(
            self.vec_env in ("auto", "vector", "subproc", "dummy"),
            "vec_env",
            self.vec_env,
            "'auto', 'vector', 'subproc' or 'dummy'",
        )
        positive_int("total_timesteps", self.total_timesteps)
        check_value(is_integer(self.seed), "seed", self.seed, "an integer")
        for key in ("eval_freq", "checkpoint_freq"):
            value = getattr(self, key)
            check_value(is_integer(value) and value >= 0, key, value, "an integer >= 0")
        positive_int("n_eval_episodes", self.n_eval_episodes)
        positive_int("torch_threads", self.torch_threads)
        p = self.ppo
        for key in ("n_steps", "batch_size", "n_epochs", "cnn_output_dim"):
            positive_int(f"ppo.{key}", getattr(p, key))
        check_value(
            p.lr_schedule in ("constant", "linear"),
            "ppo.lr_schedule",
            p.lr_schedule,
            "'constant' or 'linear'",
        )
        for key in ("learning_rate", "clip_range", "max_grad_norm"):
            value = getattr(p, key)
            check_value(is_real(value) and value > 0, f"ppo.{key}", value, "a number > 0")
        for key in ("gamma", "gae_lambda"):
            value = getattr(p, key)
            check_value(is_real(value) and 0 < value <= 1, f"ppo.{key}", value, "in (0, 1]")
        rollout = p.n_steps * self.n_envs
        check_value(
            rollout % p.batch_size == 0 and rollout > 1,
            "ppo.batch_size",
            p.batch_size,
            f"a divisor of n_steps * n_envs = {rollout}",
        )
        check_value(
            all(is_integer(n) and n > 0 for n in p.net_arch),
            "ppo.net_arch",
            p.net_arch,
            "a list of layer sizes",
        )
        last = 0
        for i, stage in enumerate(self.curriculum):
            check_value(
                is_integer(stage.until_timesteps) and stage.until_timesteps > last,
                f"curriculum[{i}].until_timesteps",
                stage.until_timesteps,
                f"an integer > {last} (stages in order)",
            )
            last = stage.until_timesteps

    def to_dict(self) -> dict[str, Any]:
        """The options as plain YAML-ready data."""
        return _plain(dataclasses.asdict(self))

    def stage_env_kwargs(self, num_timesteps: int) -> tuple[int, dict[str, Any], int | None]:
        """(stage index, env kwargs, step at which the stage ends) at ``num_timesteps``."""
        for i, stage in enumerate(self.curriculum):
            if num_timesteps < stage.until_timesteps or i == len(self.curriculum) - 1:
                end = stage.until_timesteps if i < len(self.curriculum) - 1 else None
                return i, _merge(dict(self.env_kwargs), stage.env_kwargs), end
        return 0, _plain(dict(self.env_kwargs)), None


def _plain(value: Any) -> Any:
    """Tuples to lists and mappings to dicts, recursively (for YAML and comparisons)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _merge(base: dict[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    merged = _plain(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = _plain(value)
    return merged


def load_train_config(
    path: str | os.PathLike[str] | None = None, overrides: Mapping[str, Any] | None = None
) -> TrainConfig:
    """Read a training YAML, apply nested ``overrides``, and check every key and value.

    Raises:
        ConfigError: naming the first unknown key or impossible value.
    """
    values: dict[str, Any] = load_yaml(path) if path is not None else {}
    values = _merge(values, overrides or {})
    return build_dataclass(TrainConfig, values, label="training config")


def parse_set(items: Sequence[str]) -> dict[str, Any]:
    """``["ppo.n_steps=256", "seed=3"]`` -> nested overrides (values parsed as YAML)."""
    overrides: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--set {item!r} must look like KEY=VALUE (e.g. ppo.n_steps=256)")
        node = overrides
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = yaml.safe_load(raw)
    return overrides


# --------------------------------------------------------------------------------- envs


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
    """

    env_id: str
    env_kwargs: Mapping[str, Any]
    observation_keys: tuple[str, ...]
    max_episode_steps: int | None = None
    action_repeat: int = 1
    wheel_actions: tuple[tuple[float, float], ...] | None = None

    def __call__(self) -> gym.Env[Any, Any]:
        """Build the env: make, keep the keys, reward source, action repeat, Monitor."""
        th.set_num_threads(1)  # every process: parallel torch threads fight over the cores
        kwargs = dict(self.env_kwargs)
        if self.max_episode_steps is not None:
            kwargs["max_episode_steps"] = self.max_episode_steps
        env: gym.Env[Any, Any] = gym.make(self.env_id, **kwargs)
        space = env.observation_space
        assert isinstance(space, spaces.Dict)
        missing = [k for k in self.observation_keys if k not in space.spaces]
        if missing:
            how = "; ".join(
                f"set env_kwargs {MAP_OBSERVATION_FLAGS[k]}: true for {k}"
                for k in missing
                if k in MAP_OBSERVATION_FLAGS
            )
            raise ConfigError(
                f"observation_keys {list(missing)} are not in {self.env_id}'s observation "
                f"(keys: {', '.join(space.spaces)}){'; ' + how if how else ''}"
            )
        env = FilterObservation(env, filter_keys=list(self.observation_keys))
        if self.wheel_actions is not None:
            env = DiscreteWheels(env, self.wheel_actions)
        if self.action_repeat > 1:
            env = ActionRepeat(env, self.action_repeat)
        return Monitor(env)


def image_keys(space: spaces.Dict) -> list[str]:
    """The keys SB3's CombinedExtractor sends to a CNN (3-D uint8 0..255 images)."""
    return [k for k, s in space.spaces.items() if is_image_space(s)]


def make_vec_env(
    config: TrainConfig,
    env_kwargs: Mapping[str, Any],
    n_envs: int | None = None,
    vec_env: str | None = None,
) -> VecEnv:
    """``n_envs`` envs in one vector env, a SubprocVecEnv or a DummyVecEnv (no VecNormalize)."""
    n = config.n_envs if n_envs is None else n_envs
    kind = config.vec_env if vec_env is None else vec_env
    if kind == "auto":
        kind = "vector"
    if kind == "vector":
        return OccGridVecEnv(
            config.env_id,
            n,
            env_kwargs,
            config.observation_keys,
            config.max_episode_steps,
            config.action_repeat,
            config.wheel_actions,
        )
    factory = EnvFactory(
        config.env_id,
        env_kwargs,
        config.observation_keys,
        config.max_episode_steps,
        config.action_repeat,
        config.wheel_actions,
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


def validate(config: TrainConfig) -> None:
    """Build one env per curriculum stage: bad env kwargs or keys fail here, before training.

    Raises:
        ConfigError: for an unknown env id, bad env kwargs or observation keys, or no map key.
    """
    if config.env_id.split(":")[-1] not in gym.registry:
        raise ConfigError(f"env_id={config.env_id!r} is not a registered env id")
    stages = [config.stage_env_kwargs(0)[1]] + [
        config.stage_env_kwargs(s.until_timesteps)[1] for s in config.curriculum
    ]
    for kwargs in stages:
        try:
            env = EnvFactory(config.env_id, kwargs, config.observation_keys, None)()
        except ConfigError:
            raise
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"env_kwargs {kwargs!r} rejected by {config.env_id}: {exc}") from exc
        space = env.observation_space
        env.close()
        assert isinstance(space, spaces.Dict)
        if not image_keys(space):
            raise ConfigError(
                f"observation_keys {list(config.observation_keys)} hold no map image for the "
                "CNN: add 'local_map' (env_kwargs observe_local_map: true), 'ego_map' or 'map'"
            )


# ---------------------------------------------------------------------------- callbacks


class InfoLoggerCallback(BaseCallback):
    """Logs the env's own episode figures to TensorBoard and to ``episodes.csv``.

    At each episode end it records ``occgrid/coverage``, ``occgrid/new_cells`` (summed over
    the episode), ``occgrid/collisions`` and ``occgrid/episode_length`` (in env steps; means
    over the episodes finished since the last log dump), beside SB3's own
    ``rollout/ep_rew_mean`` and ``rollout/ep_len_mean`` (in decisions).

    Args:
        csv_path: The per-episode CSV (appended to, so a resumed run keeps its history).
    """

    FIELDS = (
        "timesteps",
        "env",
        "reward",
        "length",
        "env_steps",
        "coverage",
        "new_cells",
        "collisions",
    )

    def __init__(self, csv_path: Path, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.csv_path = csv_path
        self._new_cells: np.ndarray | None = None
        self._env_steps: np.ndarray | None = None
        self._rows: list[dict[str, Any]] = []

    def _on_training_start(self) -> None:
        self._new_cells = np.zeros(self.training_env.num_envs)
        self._env_steps = np.zeros(self.training_env.num_envs)

    def _on_step(self) -> bool:
        assert self._new_cells is not None and self._env_steps is not None
        infos: list[dict[str, Any]] = self.locals["infos"]
        dones = self.locals["dones"]
        for i, info in enumerate(infos):
            self._new_cells[i] += info.get("new_cells", 0)
            self._env_steps[i] += info.get("env_steps", 1)
            if not dones[i]:
                continue
            episode = info.get("episode", {})
            row = {
                "timesteps": self.num_timesteps,
                "env": i,
                "reward": float(episode.get("r", np.nan)),
                "length": int(episode.get("l", 0)),
                "env_steps": int(self._env_steps[i]),
                "coverage": float(info.get("coverage", np.nan)),
                "new_cells": int(self._new_cells[i]),
                "collisions": int(info.get("collisions", 0)),
            }
            self._new_cells[i] = 0
            self._env_steps[i] = 0
            self._rows.append(row)
            for key in ("coverage", "new_cells", "collisions"):
                self.logger.record_mean(f"occgrid/{key}", row[key])
            self.logger.record_mean("occgrid/episode_length", row["env_steps"])
        # Written as each episode ends (episodes are thousands of steps), so a run killed
        # with SIGKILL, which no handler sees, loses no finished episode.
        self.flush()
        return True

    def _on_rollout_end(self) -> None:
        self.flush()

    def flush(self) -> None:
        """Append the finished episodes to the CSV (at once: a killed run keeps them)."""
        if not self._rows:
            return
        # SIGTERM (which stops training with an exception) waits until the rows are written,
        # so it never leaves half a row or a file without its header.
        masked = hasattr(signal, "pthread_sigmask")
        if masked:
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})
        try:
            new = not self.csv_path.exists() or self.csv_path.stat().st_size == 0
            with open(self.csv_path, "a", newline="", encoding="utf-8") as fh:
                writer = csv.DictWriter(fh, fieldnames=self.FIELDS)
                if new:
                    writer.writeheader()
                writer.writerows(self._rows)
                fh.flush()
                os.fsync(fh.fileno())
            self._rows = []
        finally:
            if masked:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})


CHECKPOINT_RE = re.compile(r"^ppo_(\d+)_steps\.zip$")


def save_model(model: PPO, path: Path) -> None:
    """Save ``path`` (.zip) and ``<stem>_vecnormalize.npz`` atomically (stats first)."""
    vecnormalize = model.get_vec_normalize_env()
    path.parent.mkdir(parents=True, exist_ok=True)
    if vecnormalize is not None:
        save_vecnormalize(vecnormalize, path.with_name(f"{path.stem}{STATS_SUFFIX}"))
    tmp_zip = path.with_name(path.stem + ".tmp.zip")
    model.save(tmp_zip)
    os.replace(tmp_zip, path)


def checkpoints(out_dir: str | os.PathLike[str]) -> list[tuple[Path, int]]:
    """The checkpoints in ``out_dir/checkpoints`` with their step counts, newest first."""
    folder = Path(out_dir) / "checkpoints"
    if not folder.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in folder.iterdir() if (m := CHECKPOINT_RE.match(p.name))]
    return [(path, steps) for steps, path in sorted(found, reverse=True)]


def latest_checkpoint(out_dir: str | os.PathLike[str]) -> tuple[Path, int] | None:
    """The checkpoint with the most steps in ``out_dir/checkpoints`` (and its step count)."""
    found = checkpoints(out_dir)
    return found[0] if found else None


def _load_checkpoint(out_dir: Path, device: str) -> tuple[PPO, NormalizeStats | None, Path] | None:
    """The newest checkpoint that loads (model and statistics), or None if there are none.

    A checkpoint cut short (a kill or a full disk while saving) is skipped with a warning
    naming it, and the one before is tried, so a resume loses at most one interval.

    Raises:
        ConfigError: If there are checkpoints and none of them loads.
    """
    found = checkpoints(out_dir)
    failures: list[str] = []
    for path, _ in found:
        stats_path = path.with_name(f"{path.stem}{STATS_SUFFIX}")
        try:
            model = PPO.load(path, device=device)
            stats = load_vecnormalize(stats_path) if stats_path.exists() else None
        except Exception as exc:  # a damaged file: any of zipfile's, torch's, pickle's errors
            failures.append(f"{path.name}: {type(exc).__name__}: {exc}")
            warnings.warn(
                f"checkpoint {path} cannot be loaded ({type(exc).__name__}: {exc}); "
                "trying the one before",
                RuntimeWarning,
                stacklevel=2,
            )
            continue
        return model, stats, path
    if failures:
        raise ConfigError(
            f"no checkpoint in {out_dir / 'checkpoints'} can be loaded: {'; '.join(failures)}"
        )
    return None


def save_checkpoint(model: PPO, folder: Path) -> Path:
    """Save ``folder/ppo_<steps>_steps.zip`` and its VecNormalize statistics."""
    path = folder / f"ppo_{model.num_timesteps}_steps.zip"
    save_model(model, path)
    return path


class CheckpointCallback(BaseCallback):
    """Saves ``checkpoints/ppo_<steps>_steps.zip`` (+ VecNormalize) every ``save_freq`` steps.

    Unlike SB3's CheckpointCallback the schedule is in ``num_timesteps``, so it carries on
    across a resume.

    Args:
        save_freq: Env steps between checkpoints (0: never on schedule).
        folder: Where checkpoints go.
    """

    def __init__(self, save_freq: int, folder: Path, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.save_freq = save_freq
        self.folder = folder
        self._next = 0

    def _on_training_start(self) -> None:
        if self.save_freq:
            self._next = (self.num_timesteps // self.save_freq + 1) * self.save_freq

    def _on_step(self) -> bool:
        if self.save_freq and self.num_timesteps >= self._next:
            assert isinstance(self.model, PPO)
            path = save_checkpoint(self.model, self.folder)
            self._next = (self.num_timesteps // self.save_freq + 1) * self.save_freq
            if self.verbose:
                print(f"checkpoint {path}")
        return True


class FixedSeedEvalCallback(EvalCallback):
    """EvalCallback that reseeds the eval env before each evaluation: the same worlds each time.

    Args:
        eval_seed: Seed of the evaluation worlds.
        **kwargs: EvalCallback's arguments.
    """

    def __init__(self, *args: Any, eval_seed: int, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.eval_seed = eval_seed

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.eval_env.seed(self.eval_seed)
        return super()._on_step()


class SaveVecNormalizeCallback(BaseCallback):
    """Saves the training VecNormalize stats beside EvalCallback's ``best_model.zip``."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path

    def _on_step(self) -> bool:
        vecnormalize = self.model.get_vec_normalize_env()
        if vecnormalize is not None:
            save_vecnormalize(vecnormalize, self.path)
        return True


class StageEndCallback(BaseCallback):
    """Stops ``learn`` at the end of a curriculum stage (the next stage rebuilds the envs)."""

    def __init__(self, until: int | None) -> None:
        super().__init__()
        self.until = until

    def _on_step(self) -> bool:
        return self.until is None or self.num_timesteps < self.until


# -------------------------------------------------------------------------------- train


_RESUMABLE = {
    "total_timesteps",
    "eval_freq",
    "n_eval_episodes",
    "checkpoint_freq",
    "progress_bar",
    "verbose",
    "out_dir",
    "device",
    "torch_threads",
}


def _check_resume_config(config: TrainConfig, saved_path: Path) -> None:
    if not saved_path.exists():
        return
    saved = load_yaml(saved_path)
    current = config.to_dict()
    changed = sorted(k for k in current if k not in _RESUMABLE and saved.get(k) != current[k])
    if changed:
        raise ConfigError(
            f"cannot resume {saved_path.parent}: {', '.join(changed)} differ from the run's "
            f"{saved_path.name} (only {', '.join(sorted(_RESUMABLE))} may change on resume); "
            "use another out_dir for a new run"
        )


def build_model(config: TrainConfig, venv: VecEnv) -> PPO:
    """A fresh MultiInputPolicy PPO: NatureCNN (``cnn_output_dim``) on each map key."""
    p = config.ppo
    lr: float | Callable[[float], float] = p.learning_rate
    if p.lr_schedule == "linear":
        lr = _LinearSchedule(p.learning_rate)
    model = PPO(
        "MultiInputPolicy",
        venv,
        learning_rate=lr,
        n_steps=p.n_steps,
        batch_size=p.batch_size,
        n_epochs=p.n_epochs,
        gamma=p.gamma,
        gae_lambda=p.gae_lambda,
        clip_range=p.clip_range,
        ent_coef=p.ent_coef,
        vf_coef=p.vf_coef,
        max_grad_norm=p.max_grad_norm,
        target_kl=p.target_kl,
        policy_kwargs={
            "net_arch": list(p.net_arch),
            "log_std_init": p.log_std_init,
            "features_extractor_kwargs": {"cnn_output_dim": p.cnn_output_dim},
        },
        tensorboard_log=str(Path(config.out_dir) / "tb"),
        seed=config.seed,
        device=config.device,
        verbose=config.verbose,
    )
    model.action_repeat = config.action_repeat  # type: ignore[attr-defined]  # saved in the zip
    model.wheel_actions = config.wheel_actions  # type: ignore[attr-defined]  # likewise
    return model


@dataclass(frozen=True)
class _LinearSchedule:
    """Picklable linear decay from ``start`` to 0 over the run."""

    start: float

    def __call__(self, progress_remaining: float) -> float:
        return self.start * progress_remaining


def _load_evaluations(callback: EvalCallback, path: Path) -> None:
    """Carry an earlier run's evaluation history (and best reward) into a resumed run."""
    if not path.exists():
        return
    data = np.load(path)
    callback.evaluations_timesteps = [int(t) for t in data["timesteps"]]
    callback.evaluations_results = [list(r) for r in data["results"]]
    callback.evaluations_length = [list(n) for n in data["ep_lengths"]]
    if len(callback.evaluations_results):
        callback.best_mean_reward = float(max(np.mean(r) for r in callback.evaluations_results))


def _trim_csv(path: Path, max_steps: int) -> None:
    """Drop episodes logged after the checkpoint a run resumes from (they were not kept)."""
    if not path.exists():
        return
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    # A row cut short by a kill (or a file without its header yet) is dropped, not an error.
    kept = [
        r
        for r in rows
        if str(r.get("timesteps", "")).isdigit() and int(r["timesteps"]) <= max_steps
    ]
    if len(kept) != len(rows):
        with open(path, "w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=InfoLoggerCallback.FIELDS)
            writer.writeheader()
            writer.writerows(kept)


class _Terminated(Exception):
    pass


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise _Terminated(f"signal {signum}")


def train(config: TrainConfig, resume: bool | None = None) -> PPO:
    """Train (or resume) a PPO explorer as configured; returns the trained model.

    Args:
        config: The run.
        resume: True: continue from the last checkpoint in ``out_dir`` (an error if there
            is none); None: resume if there is one; False: an error if there is one (a
            fresh run never overwrites checkpoints).

    Raises:
        ConfigError: on a bad config or env kwargs (before anything is written), or a resume
            whose config changed anything but the schedule options.
    """
    validate(config)
    out = Path(config.out_dir)
    found = latest_checkpoint(out)
    if resume is True and found is None:
        raise ConfigError(f"--resume: no checkpoints in {out / 'checkpoints'}")
    if resume is False and found is not None:
        raise ConfigError(
            f"{out / 'checkpoints'} already holds checkpoints; resume it or choose another out_dir"
        )
    resuming = found is not None
    if resuming:
        _check_resume_config(config, out / "config.yaml")

    th.set_num_threads(config.torch_threads)
    out.mkdir(parents=True, exist_ok=True)
    (out / "eval").mkdir(exist_ok=True)
    with open(out / "config.yaml", "w", encoding="utf-8") as fh:
        yaml.safe_dump(config.to_dict(), fh, sort_keys=False)

    episodes_csv = out / "episodes.csv"
    model: PPO | None = None
    stats: NormalizeStats | None = None
    loaded = _load_checkpoint(out, config.device) if found is not None else None
    if loaded is not None:
        model, stats, path = loaded
        _trim_csv(episodes_csv, model.num_timesteps)
        print(f"resuming {out} from {path.name} at {model.num_timesteps} steps", flush=True)

    previous_handler = signal.signal(signal.SIGTERM, _raise_terminated)
    checkpoint = CheckpointCallback(config.checkpoint_freq, out / "checkpoints", config.verbose)
    try:
        while True:
            done = model.num_timesteps if model is not None else 0
            if done >= config.total_timesteps:
                break
            stage, env_kwargs, stage_end = config.stage_env_kwargs(done)
            if config.curriculum:
                print(f"curriculum stage {stage} from {done} steps: {env_kwargs}", flush=True)
            venv = normalize_vec_env(make_vec_env(config, env_kwargs), config)
            if stats is not None:  # carry the running statistics across resumes and stages
                stats.apply_to(venv)
            if model is None:
                model = build_model(config, venv)
            else:
                model.set_env(venv)
                model.set_random_seed(config.seed + done)  # fresh worlds, not a replay
            callbacks: list[BaseCallback] = [
                InfoLoggerCallback(episodes_csv),
                checkpoint,
                StageEndCallback(stage_end),
            ]
            eval_venv = None
            if config.eval_freq:
                eval_venv = normalize_vec_env(
                    make_vec_env(config, env_kwargs, 1, "dummy"), config, False
                )
                evaluation = FixedSeedEvalCallback(
                    eval_venv,
                    n_eval_episodes=config.n_eval_episodes,
                    eval_freq=max(config.eval_freq // config.n_envs, 1),
                    best_model_save_path=str(out),
                    log_path=str(out / "eval"),
                    deterministic=True,
                    callback_on_new_best=SaveVecNormalizeCallback(
                        out / f"best_model{STATS_SUFFIX}"
                    ),
                    verbose=config.verbose,
                    eval_seed=config.seed + 1_000_000,
                )
                if done:
                    _load_evaluations(evaluation, out / "eval" / "evaluations.npz")
                callbacks.append(evaluation)
            try:
                model.learn(
                    total_timesteps=config.total_timesteps - done,
                    callback=CallbackList(callbacks),
                    tb_log_name="PPO",
                    reset_num_timesteps=done == 0,
                    progress_bar=config.progress_bar,
                )
            finally:
                callbacks[0].flush()  # type: ignore[attr-defined]
                current = model.get_vec_normalize_env()
                stats = None if current is None else NormalizeStats.from_vecnormalize(current)
                venv.close()
                if eval_venv is not None:
                    eval_venv.close()
            if stage_end is None:
                break
    except (KeyboardInterrupt, _Terminated):
        if model is not None and model.num_timesteps > 0:
            path = save_checkpoint(model, out / "checkpoints")
            print(f"interrupted: saved {path}; run the same command again to resume", flush=True)
        raise
    finally:
        signal.signal(signal.SIGTERM, previous_handler)
    assert model is not None
    last = latest_checkpoint(out)
    if last is None or last[1] != model.num_timesteps:
        save_checkpoint(model, out / "checkpoints")
    save_model(model, out / "final_model.zip")
    if (out / "episodes.csv").exists():
        plot_training_curve(out, out / "training_curve.png")
    print(f"trained {model.num_timesteps} steps; final model {out / 'final_model.zip'}")
    return model


def plot_training_curve(out_dir: str | os.PathLike[str], path: str | os.PathLike[str]) -> Path:
    """Plot a run's ``episodes.csv`` and evaluations to a PNG: coverage and return vs steps.

    Args:
        out_dir: The run's folder.
        path: The PNG to write.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    with open(out / "episodes.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    config = yaml.safe_load((out / "config.yaml").read_text())
    repeat = int(config.get("action_repeat", 1))  # num_timesteps counts decisions
    steps = np.array([int(r["timesteps"]) for r in rows]) * repeat
    coverage = np.array([float(r["coverage"]) for r in rows])
    reward = np.array([float(r["reward"]) for r in rows])
    window = max(1, min(50, len(rows) // 10))
    kernel = np.ones(window) / window

    def smooth(values: np.ndarray) -> np.ndarray:
        return np.convolve(values, kernel, mode="valid") if len(values) >= window else values

    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.plot(steps, coverage, ".", color="tab:blue", alpha=0.15, markersize=3)
    ax.plot(steps[window - 1 :], smooth(coverage), color="tab:blue", label="coverage (train)")
    ax.plot(steps[window - 1 :], smooth(reward), color="tab:orange", label="return (train)")
    evaluations = out / "eval" / "evaluations.npz"
    if evaluations.exists():
        data = np.load(evaluations)
        ax.errorbar(
            data["timesteps"] * repeat,
            data["results"].mean(axis=1),
            yerr=data["results"].std(axis=1),
            fmt="o-",
            color="tab:green",
            markersize=3,
            label="return (eval, deterministic)",
        )
    lengths = {int(r.get("env_steps") or r["length"]) for r in rows}
    ax.set_xlabel("env steps")
    ax.set_ylabel(f"per episode ({'/'.join(str(n) for n in sorted(lengths)[-1:])} steps)")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title(f"PPO on {config['env_id']} (a decision every {repeat} env steps)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


# --------------------------------------------------------------------------------- main


def main(argv: Sequence[str] | None = None) -> int:
    """The ``occgrid-train`` command line."""
    parser = argparse.ArgumentParser(
        prog="occgrid-train",
        description="Train a PPO explorer (stable-baselines3) from a YAML config in configs/.",
    )
    parser.add_argument("config", help="training YAML, e.g. configs/ppo_random.yaml")
    parser.add_argument("--out", help="output folder (overrides out_dir)")
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue from the last checkpoint (required to "
        "exist; without the flag a run resumes automatically when checkpoints exist)",
    )
    parser.add_argument("--total-timesteps", type=int, help="overrides total_timesteps")
    parser.add_argument("--seed", type=int, help="overrides seed")
    parser.add_argument("--no-progress-bar", action="store_true", help="hide the progress bar")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any option, e.g. --set ppo.n_steps=256 --set env_kwargs.reward.time=-0.001",
    )
    args = parser.parse_args(argv)
    try:
        overrides = parse_set(args.set)
        if args.out:
            overrides["out_dir"] = args.out
        if args.total_timesteps is not None:
            overrides["total_timesteps"] = args.total_timesteps
        if args.seed is not None:
            overrides["seed"] = args.seed
        if args.no_progress_bar:
            overrides["progress_bar"] = False
        config = load_train_config(args.config, overrides)
        start = time.perf_counter()
        model = train(config, resume=True if args.resume else None)
    except ConfigError as exc:
        print(f"occgrid-train: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except _Terminated:
        return 143
    minutes = (time.perf_counter() - start) / 60
    print(f"done in {minutes:.1f} min ({model.num_timesteps} steps)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
