"""Checkpoints: save, find and resume from ``OUT/checkpoints/ppo_<steps>_steps.zip``.

Each model ``.zip`` is saved with its VecNormalize statistics beside it as plain arrays
(``*_vecnormalize.npz``, :func:`agents.ppo.save_vecnormalize`, never a pickle), atomically.
:func:`load_checkpoint` takes the newest checkpoint that loads, skipping (with a warning) one
cut short by a kill; :func:`check_resume_config` refuses a resume whose options changed
anything but the schedule. :func:`load_initial_model` and :func:`start_from` begin a fresh
run from another run's model (``init_from``: fine-tuning).
"""

from __future__ import annotations

import os
import re
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

from agents.ppo import (
    STATS_SUFFIX,
    NormalizeStats,
    algorithm_of,
    load_policy,
    load_vecnormalize,
    save_vecnormalize,
)
from agents.training.config import TrainConfig
from occgrid_env.config import ConfigError, load_yaml

__all__ = [
    "CHECKPOINT_RE",
    "CheckpointCallback",
    "SaveVecNormalizeCallback",
    "added_image_channels",
    "check_resume_config",
    "checkpoints",
    "latest_checkpoint",
    "load_checkpoint",
    "load_initial_model",
    "save_checkpoint",
    "save_model",
    "start_from",
]


CHECKPOINT_RE = re.compile(r"^ppo_(\d+)_steps\.zip$")


def save_model(model: OnPolicyAlgorithm, path: Path) -> None:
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


def load_checkpoint(
    out_dir: Path, device: str
) -> tuple[OnPolicyAlgorithm, NormalizeStats | None, Path] | None:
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
            model = algorithm_of(path).load(path, device=device)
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


def load_initial_model(
    config: TrainConfig, observation_space: gym.spaces.Space[Any]
) -> tuple[OnPolicyAlgorithm, NormalizeStats | None]:
    """The model of ``config.init_from`` (and its statistics), checked against the run.

    Args:
        config: The run; ``config.init_from`` is the model to start from.
        observation_space: The observation space of the run's envs (filtered to its keys).

    Raises:
        ConfigError: naming ``init_from`` if the file is missing or does not load, or naming
            what differs if its observation space, ``action_repeat`` or ``wheel_actions``
            are not the run's.
    """
    assert config.init_from is not None
    path = Path(config.init_from)
    if not path.is_file():
        raise ConfigError(f"init_from={config.init_from!r}: no such model file")
    try:  # only the weights, spaces and saved attributes are used: no schedules unpickled
        model = load_policy(path, device=config.device)
    except Exception as exc:  # zipfile's, torch's or pickle's errors for a damaged file
        raise ConfigError(
            f"init_from={config.init_from!r} cannot be loaded as a PPO model "
            f"({type(exc).__name__}: {exc})"
        ) from exc
    repeat = int(getattr(model, "action_repeat", 1))
    wheels = getattr(model, "wheel_actions", None)
    wheels = None if wheels is None else tuple(tuple(float(v) for v in row) for row in wheels)
    for key, theirs, ours in (
        ("action_repeat", repeat, config.action_repeat),
        ("wheel_actions", wheels, config.wheel_actions),
    ):
        if theirs != ours:
            raise ConfigError(
                f"init_from={config.init_from!r} was trained with {key}={theirs!r}; "
                f"this config has {key}={ours!r} (set it to the model's)"
            )
    if model.observation_space != observation_space:
        added = added_image_channels(model.observation_space, observation_space)
        if not (added and config.init_new_channels):
            hint = (
                f"; its images {sorted(added)} only lack channels this config appends: set "
                "init_new_channels: true to start them at zero weights"
                if added
                else ""
            )
            raise ConfigError(
                f"init_from={config.init_from!r} observes {model.observation_space}; this "
                f"config's envs give {observation_space} (observation_keys and env_kwargs "
                f"observe_* must be the model's{hint})"
            )
    stats_path = path.with_name(f"{path.stem}{STATS_SUFFIX}")
    try:
        stats = load_vecnormalize(stats_path) if stats_path.exists() else None
    except ValueError as exc:
        raise ConfigError(f"init_from={config.init_from!r}: {exc}") from exc
    if stats is None and config.normalize.norm_obs:
        warnings.warn(
            f"init_from={config.init_from!r} has no {stats_path.name} beside it: the "
            "normalisation statistics start afresh",
            RuntimeWarning,
            stacklevel=2,
        )
    return model, stats


def added_image_channels(
    old: gym.spaces.Space[Any], new: gym.spaces.Space[Any]
) -> dict[str, tuple[int, int]] | None:
    """The image keys of ``new`` that are ``old``'s with channels appended, or None.

    Returns ``{key: (old channels, new channels)}`` when the two ``Dict`` spaces have the same
    keys and differ only there: uint8 ``(C, H, W)`` boxes of the same height and width whose
    first ``C_old`` channels have ``old``'s bounds. None when they differ in any other way
    (or not at all).
    """
    if not (isinstance(old, gym.spaces.Dict) and isinstance(new, gym.spaces.Dict)):
        return None
    if set(old.spaces) != set(new.spaces):
        return None
    added: dict[str, tuple[int, int]] = {}
    for key, theirs in old.spaces.items():
        ours = new.spaces[key]
        if theirs == ours:
            continue
        if not (
            isinstance(theirs, gym.spaces.Box)
            and isinstance(ours, gym.spaces.Box)
            and theirs.dtype == ours.dtype == np.uint8
            and len(theirs.shape) == len(ours.shape) == 3
            and theirs.shape[1:] == ours.shape[1:]
            and ours.shape[0] > theirs.shape[0]
            and np.array_equal(ours.low[: theirs.shape[0]], theirs.low)
            and np.array_equal(ours.high[: theirs.shape[0]], theirs.high)
        ):
            return None
        added[key] = (theirs.shape[0], ours.shape[0])
    return added or None


def start_from(
    model: OnPolicyAlgorithm,
    initial: OnPolicyAlgorithm,
    init_from: str,
    new_channels: bool = False,
) -> None:
    """Copy ``initial``'s policy (and value) weights into the fresh ``model``.

    With ``new_channels`` a convolution weight of ``model`` that takes more input channels
    than ``initial``'s (an image with channels appended, :func:`added_image_channels`) gets
    ``initial``'s weights for the first channels and zeros for the rest, so ``model`` acts
    exactly as ``initial`` whatever the new channels hold.

    Raises:
        ConfigError: if the networks differ (``algo``, ``ppo.net_arch``, ``cnn_output_dim``,
            ``lstm_hidden_size``).
    """
    weights = dict(initial.policy.state_dict())
    if new_channels:
        for name, ours in model.policy.state_dict().items():
            theirs = weights.get(name)
            if (
                theirs is not None
                and theirs.ndim == ours.ndim == 4
                and theirs.shape[0] == ours.shape[0]
                and theirs.shape[2:] == ours.shape[2:]
                and ours.shape[1] > theirs.shape[1]
            ):
                widened = th.zeros_like(ours)
                widened[:, : theirs.shape[1]] = theirs
                weights[name] = widened
    try:
        model.policy.load_state_dict(weights)
    except RuntimeError as exc:
        raise ConfigError(
            f"init_from={init_from!r}: its network does not match this config's "
            "(algo, ppo.net_arch, ppo.cnn_output_dim and ppo.lstm_hidden_size must be the "
            f"model's): {exc}"
        ) from exc


def save_checkpoint(model: OnPolicyAlgorithm, folder: Path) -> Path:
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
            assert isinstance(self.model, OnPolicyAlgorithm)
            path = save_checkpoint(self.model, self.folder)
            self._next = (self.num_timesteps // self.save_freq + 1) * self.save_freq
            if self.verbose:
                print(f"checkpoint {path}")
        return True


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
    "channels_last",
}


def check_resume_config(config: TrainConfig, saved_path: Path) -> None:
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
