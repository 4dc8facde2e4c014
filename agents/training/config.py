"""The training options: :class:`TrainConfig` and its sections, read from a YAML in ``configs/``.

:func:`load_train_config` reads the file through the env config's strict loader
(:func:`occgrid_env.config.build_dataclass`), so an unknown key, a value of the wrong type or
an impossible value is named, in the env's words, before anything is built or written.
:func:`parse_set` turns ``--set KEY=VALUE`` arguments into nested overrides.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from agents.localization import MAPPER_KINDS
from agents.ppo import check_wheel_actions
from occgrid_env.config import (
    ConfigError,
    build_dataclass,
    check_value,
    is_integer,
    is_real,
    load_yaml,
    merge_mappings,
    parse_assignments,
)

__all__ = [
    "CurriculumStage",
    "NormalizeConfig",
    "PPOConfig",
    "TrainConfig",
    "ALGOS",
    "VEC_ENVS",
    "load_train_config",
    "parse_set",
]


#: The values of ``TrainConfig.vec_env``.
VEC_ENVS = ("auto", "vector", "subproc_vector", "subproc", "dummy")

#: The values of ``PPOConfig.lr_schedule`` and ``PPOConfig.ent_schedule``.
SCHEDULES = ("constant", "linear")

#: The values of ``TrainConfig.algo``.
ALGOS = ("ppo", "recurrent_ppo")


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
        ent_coef: Entropy bonus weight (at the start, with ``ent_schedule: linear``).
        ent_schedule: ``"constant"`` or ``"linear"``: the bonus decays to 0 at
            ``total_timesteps`` (set before each update, at the same progress as the
            learning rate's schedule), so that the policy trained last is nearly the one
            judged by its argmax.
        vf_coef: Value loss weight.
        max_grad_norm: Gradient clipping norm.
        target_kl: Stop an update's epochs early above this KL, or None.
        log_std_init: Initial log standard deviation of the Gaussian wheel-speed policy.
        cnn_output_dim: Features from the NatureCNN on each map key.
        net_arch: Hidden layers of the policy and value heads (separate, same sizes).
        lstm_hidden_size: With ``algo: recurrent_ppo``, the LSTM's hidden units (one layer
            for the actor and one for the critic, after the features).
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
    ent_schedule: str = "constant"
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    target_kl: float | None = None
    log_std_init: float = 0.0
    cnn_output_dim: int = 128
    net_arch: tuple[int, ...] = (64, 64)
    lstm_hidden_size: int = 64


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
        explorer_mapper_kind: The own map the policy is meant to act on, saved in the
            model: :class:`~agents.ppo.PPOExplorer` keeps that mapper by default
            (``"correlative"``, ``"scan_matching"`` or ``"graph"``, see
            :data:`agents.localization.MAPPER_KINDS`) and shows the policy its images
            instead of the env's grid. None (the default): the env's grid, or the
            ``own_map_observations`` the policy was trained on. It changes nothing in
            training.
        own_map_observations: ``"correlative"`` (or another of
            :data:`agents.localization.MAPPER_KINDS`): the training envs' map images and
            odometry pose come from the robot's own map of that kind
            (:class:`agents.ppo.OwnMapObservation`), as the PPO explorer shows them to its
            policy with that ``mapper_kind``: the policy is trained on what it acts on. It
            is then also the model's ``explorer_mapper_kind``. Needs ``vec_env`` ``"dummy"``,
            ``"subproc"`` or ``"auto"`` (which then picks ``"dummy"`` on at most 2 cores or
            for one env, else ``"subproc"``). None (the default): the env's own grid.
        observation_keys: The observation keys the policy sees; at least one map key
            (``local_map`` or ``map``), which goes to the CNN.
        n_envs: Parallel envs.
        vec_env: ``"vector"`` (all envs in one :class:`occgrid_env.OccGridVectorEnv`, their
            rays cast by one kernel, through :class:`agents.training.vector.OccGridVecEnv`),
            ``"subproc_vector"`` (``vec_workers`` worker processes, each stepping one vector
            env of its share of the robots: :class:`agents.training.vector.SubprocOccGridVecEnv`),
            ``"subproc"`` or ``"dummy"`` (one single env per robot in SB3's VecEnvs), or
            ``"auto"``: ``"vector"`` where this process may use at most 2 cores or
            ``n_envs`` is 1 (the workers would share the cores with the policy's process),
            else ``"subproc_vector"`` (see :func:`agents.training.envs.vec_env_plan`).
        vec_workers: Worker processes of ``"subproc_vector"`` (and of ``"auto"`` when it
            picks that), in ``[1, n_envs]``; null (the default): one per usable core, at most
            ``n_envs``. Worker ``w`` holds a contiguous share of the robots, the first
            ``n_envs % vec_workers`` workers one robot more.
        algo: ``"ppo"`` (stable-baselines3's PPO, a memoryless ``MultiInputPolicy``) or
            ``"recurrent_ppo"`` (sb3-contrib's RecurrentPPO, ``MultiInputLstmPolicy``: the
            same features and heads with an LSTM between them, so the policy has a memory;
            ``ppo.lstm_hidden_size`` sets it). Both take the ``ppo`` hyperparameters.
        ppo: PPO hyperparameters.
        normalize: VecNormalize options.
        curriculum: Stages applied in order (the last stage lasts to the end); empty for none.
        init_from: A model ``.zip`` saved by a run (``final_model.zip``, a checkpoint, the
            shipped ``agents/policies/ppo_random.zip``) whose policy weights and VecNormalize
            statistics (``<stem>_vecnormalize.npz`` beside it) a fresh run starts from:
            fine-tuning. The hyperparameters, schedules and step count are this config's; the
            model's observation and action spaces, ``action_repeat`` and ``wheel_actions``
            must equal this config's. A resume continues from its own checkpoints and does
            not read it. ``{seed}`` in the path becomes the run's ``seed``, so that ``--seeds
            0 1 2`` fine-tunes each seed of an earlier ``--seeds`` run from its own model
            (``runs/x/seed_{seed}/final_model.zip``). None (the default): a fresh policy.
        init_new_channels: With ``init_from``, let this config's images have more channels
            than the model's (appended after the model's, e.g. ``ego_map_frontier``'s third
            channel of ``ego_map``): the first convolution of each such image gets zero
            weights for the new channels, so the run starts acting exactly as the model did
            and learns what the new channels are worth. False (the default): the spaces
            must be equal.
        total_timesteps: Env steps to train in all (counting steps before a resume).
        seed: Seed of the policy and the envs (env ``i`` gets ``seed + i``).
        eval_freq: Evaluate every this many env steps (0: never; no best model then).
        n_eval_episodes: Episodes per evaluation.
        checkpoint_freq: Save model + VecNormalize every this many env steps (0: only at the end).
        out_dir: Where checkpoints, best and final models, TensorBoard logs and the config go.
        progress_bar: Show a tqdm/rich progress bar during ``learn``.
        device: Torch device.
        torch_threads: Torch threads of the training process (worker processes of envs run
            one each). 1 suits runs side by side (``--seeds --jobs``); a run alone on 2 cores
            with its envs in this process (``dummy``, ``vector``) learned about 1.25x
            faster by the wall clock with 2 (README, Performance).
        channels_last: Run the policy's convolutions in channels-last memory order
            (``torch.channels_last``, weights and inputs), in which oneDNN's CPU
            convolutions run faster; the same arithmetic up to float rounding (README,
            Performance). False: PyTorch's default order.
        verbose: stable-baselines3 verbosity (0, 1, 2).
    """

    env_id: str = "OccGrid-Random-v0"
    env_kwargs: Mapping[str, Any] = field(default_factory=lambda: {"observe_local_map": True})
    max_episode_steps: int | None = None
    action_repeat: int = 1
    wheel_actions: tuple[tuple[float, float], ...] | None = None
    explorer_mapper_kind: str | None = None
    own_map_observations: str | None = None
    observation_keys: tuple[str, ...] = ("sonar", "local_map")
    n_envs: int = 2
    vec_env: str = "auto"
    vec_workers: int | None = None
    algo: str = "ppo"
    ppo: PPOConfig = field(default_factory=PPOConfig)
    normalize: NormalizeConfig = field(default_factory=NormalizeConfig)
    curriculum: tuple[CurriculumStage, ...] = ()
    init_from: str | None = None
    init_new_channels: bool = False
    total_timesteps: int = 1_000_000
    seed: int = 0
    eval_freq: int = 50_000
    n_eval_episodes: int = 5
    checkpoint_freq: int = 50_000
    out_dir: str = "runs/ppo"
    progress_bar: bool = True
    device: str = "cpu"
    torch_threads: int = 1
    channels_last: bool = True
    verbose: int = 1

    def __post_init__(self) -> None:
        def positive_int(key: str, value: object) -> None:
            check_value(is_integer(value) and value > 0, key, value, "an integer > 0")  # type: ignore[operator]

        if isinstance(self.out_dir, os.PathLike):  # a Path from Python: kept as its string
            object.__setattr__(self, "out_dir", os.fspath(self.out_dir))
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
        for key in ("explorer_mapper_kind", "own_map_observations"):
            kind = getattr(self, key)
            check_value(
                kind is None or kind in MAPPER_KINDS,
                key,
                kind,
                "null (the env's grid) or one of " + ", ".join(f"'{k}'" for k in MAPPER_KINDS),
            )
        if self.own_map_observations is not None:
            check_value(
                self.vec_env in ("dummy", "subproc", "auto"),
                "vec_env",
                self.vec_env,
                "'dummy', 'subproc' or 'auto' with own_map_observations (the vector env "
                "draws the env's own images)",
            )
            check_value(
                self.explorer_mapper_kind in (None, self.own_map_observations),
                "explorer_mapper_kind",
                self.explorer_mapper_kind,
                f"null or {self.own_map_observations!r}, the own_map_observations it was "
                "trained on",
            )
        check_value(
            self.vec_env in VEC_ENVS,
            "vec_env",
            self.vec_env,
            ", ".join(f"'{kind}'" for kind in VEC_ENVS[:-1]) + f" or '{VEC_ENVS[-1]}'",
        )
        if self.vec_workers is not None:
            check_value(
                self.vec_env in ("auto", "subproc_vector"),
                "vec_workers",
                self.vec_workers,
                f"null with vec_env={self.vec_env!r} (workers are for 'subproc_vector' or 'auto')",
            )
            check_value(
                is_integer(self.vec_workers) and 1 <= self.vec_workers <= self.n_envs,  # type: ignore[operator]
                "vec_workers",
                self.vec_workers,
                f"an integer in [1, n_envs={self.n_envs}] or null (one per core)",
            )
        if isinstance(self.init_from, os.PathLike):
            object.__setattr__(self, "init_from", os.fspath(self.init_from))
        if self.init_from is not None:
            check_value(
                isinstance(self.init_from, str) and self.init_from.endswith(".zip"),
                "init_from",
                self.init_from,
                "the path of a model .zip saved by a training run, or null",
            )
        for key in ("init_new_channels", "channels_last"):
            value = getattr(self, key)
            check_value(isinstance(value, bool), key, value, "true or false")
        check_value(self.algo in ALGOS, "algo", self.algo, " or ".join(f"'{a}'" for a in ALGOS))
        positive_int("total_timesteps", self.total_timesteps)
        check_value(is_integer(self.seed), "seed", self.seed, "an integer")
        if self.init_from is not None and "{seed}" in self.init_from:
            object.__setattr__(self, "init_from", self.init_from.replace("{seed}", str(self.seed)))
        for key in ("eval_freq", "checkpoint_freq"):
            value = getattr(self, key)
            check_value(is_integer(value) and value >= 0, key, value, "an integer >= 0")
        positive_int("n_eval_episodes", self.n_eval_episodes)
        positive_int("torch_threads", self.torch_threads)
        p = self.ppo
        for key in ("n_steps", "batch_size", "n_epochs", "cnn_output_dim", "lstm_hidden_size"):
            positive_int(f"ppo.{key}", getattr(p, key))
        for key in ("lr_schedule", "ent_schedule"):
            value = getattr(p, key)
            check_value(value in SCHEDULES, f"ppo.{key}", value, "'constant' or 'linear'")
        check_value(
            is_real(p.ent_coef) and p.ent_coef >= 0, "ppo.ent_coef", p.ent_coef, "a number >= 0"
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


def _merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    merged: dict[str, Any] = _plain(merge_mappings(base, override))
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
    return parse_assignments(items, "--set", "ppo.n_steps=256")
