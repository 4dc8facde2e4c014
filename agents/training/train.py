"""Train a PPO explorer: ``occgrid-train CONFIG`` or ``python -m agents.training CONFIG``.

This module is the command line and :func:`train`; the pieces it puts together live beside
it, one concern each:

1. :mod:`agents.training.config`: :class:`TrainConfig`, the one documented set of options,
   loaded from a YAML in ``configs/`` (unknown keys are rejected by name before anything is
   built or written);
2. :mod:`agents.training.envs`: :func:`make_vec_env`, ``n_envs`` copies of the env, each
   filtered to the observation keys and wrapped in a Monitor, in one vector env, a
   SubprocVecEnv or a DummyVecEnv, under VecNormalize on the vector keys only (the map images
   go raw to the CNN);
3. :mod:`agents.training.callbacks`: TensorBoard scalars and ``episodes.csv`` read from the
   env's infos (coverage, new cells, collisions, episode length), evaluation on fixed worlds
   for the best model, curriculum stage ends;
4. :mod:`agents.training.checkpoints`: model + VecNormalize statistics (plain arrays) every
   ``checkpoint_freq`` steps, and the resume from the newest one that loads;
5. :func:`train` (here): a fresh ``MultiInputPolicy`` PPO (:func:`build_model`; with
   ``init_from`` it starts from another run's policy weights and statistics), or the last
   checkpoint in ``out_dir`` (with ``--resume``, or automatically when checkpoints exist)
   continued with ``reset_num_timesteps=False`` so the step count and schedules carry on, then
   ``learn``; :mod:`agents.training.plots` draws the training curve at the end.

The names of all of them are importable from here too, as before the split.

Reward shaping and the world generator's parameters are env keyword arguments, so they live
in the YAML's ``env_kwargs`` (and, per curriculum stage, in ``curriculum``), never in code.

Example::

    occgrid-train configs/ppo_tiny.yaml --out runs/tiny
    occgrid-train configs/ppo_random.yaml --set total_timesteps=2000000   # resumes if run before
    tensorboard --logdir runs/ppo_random/tb
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import torch as th
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from agents.ppo import STATS_SUFFIX, NormalizeStats, to_memory_format
from agents.training.callbacks import (
    EntropyScheduleCallback,
    FixedSeedEvalCallback,
    InfoLoggerCallback,
    StageEndCallback,
    load_evaluations,
    trim_episode_log,
)
from agents.training.checkpoints import (
    CheckpointCallback,
    SaveVecNormalizeCallback,
    check_resume_config,
    latest_checkpoint,
    load_checkpoint,
    load_initial_model,
    save_checkpoint,
    save_model,
    start_from,
)
from agents.training.config import (
    CurriculumStage,
    NormalizeConfig,
    PPOConfig,
    TrainConfig,
    load_train_config,
    parse_set,
)
from agents.training.envs import EnvFactory, make_vec_env, normalize_vec_env, validate
from agents.training.plots import plot_training_curve
from occgrid_env.config import ConfigError

# The names other code imports from here (the README, tests, scripts/bench_training.py,
# the occgrid-train entry point), whichever module now defines them.
__all__ = [
    "CurriculumStage",
    "EnvFactory",
    "InfoLoggerCallback",
    "NormalizeConfig",
    "PPOConfig",
    "TrainConfig",
    "build_model",
    "latest_checkpoint",
    "load_train_config",
    "main",
    "make_vec_env",
    "normalize_vec_env",
    "parse_set",
    "plot_training_curve",
    "set_memory_format",
    "train",
    "validate",
]


def tensorboard_folder(out_dir: str | Path) -> Path:
    """Where a run's TensorBoard events go: ``OUT/tb``."""
    return Path(out_dir) / "tb"


def set_memory_format(model: OnPolicyAlgorithm, config: TrainConfig) -> None:
    """Put the policy's convolution weights in the memory order ``config`` asks for.

    Channels-last (``config.channels_last``, :func:`agents.ppo.to_memory_format`) is the
    order oneDNN's CPU convolutions run fastest in: with ``configs/ppo_random.yaml`` (two
    64 x 64 map images, minibatches of 256) PPO's gradient phase took 0.67x the time and
    ``learn`` 0.77x with the weights alone in that order (``scripts/bench_training.py``;
    README, Performance). A model saved from it loads anywhere, and
    :func:`agents.ppo.load_policy` acts in the order it was trained in.
    """
    to_memory_format(model.policy, config.channels_last)
    # Saved in the zip, so that agents.ppo.load_policy acts in the same order.
    model.channels_last = config.channels_last  # type: ignore[attr-defined]


def build_model(config: TrainConfig, venv: VecEnv) -> OnPolicyAlgorithm:
    """A fresh policy: NatureCNN (``cnn_output_dim``) on each map key, MLP heads.

    ``algo: ppo`` is stable-baselines3's PPO with a ``MultiInputPolicy``; ``recurrent_ppo``
    is sb3-contrib's RecurrentPPO with a ``MultiInputLstmPolicy`` (an LSTM of
    ``ppo.lstm_hidden_size`` between the features and the heads).
    """
    p = config.ppo
    lr: float | Callable[[float], float] = p.learning_rate
    if p.lr_schedule == "linear":
        lr = _LinearSchedule(p.learning_rate)
    policy_kwargs: dict[str, Any] = {
        "net_arch": list(p.net_arch),
        "log_std_init": p.log_std_init,
        "features_extractor_kwargs": {"cnn_output_dim": p.cnn_output_dim},
    }
    algorithm: Any = PPO
    policy = "MultiInputPolicy"
    if config.algo == "recurrent_ppo":
        from sb3_contrib import RecurrentPPO

        algorithm, policy = RecurrentPPO, "MultiInputLstmPolicy"
        policy_kwargs["lstm_hidden_size"] = p.lstm_hidden_size
    model: OnPolicyAlgorithm = algorithm(
        policy,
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
        policy_kwargs=policy_kwargs,
        tensorboard_log=str(tensorboard_folder(config.out_dir)),
        seed=config.seed,
        device=config.device,
        verbose=config.verbose,
    )
    model.action_repeat = config.action_repeat  # type: ignore[attr-defined]  # saved in the zip
    model.wheel_actions = config.wheel_actions  # type: ignore[attr-defined]  # likewise
    model.mapper_kind = (  # type: ignore[attr-defined]  # likewise
        config.explorer_mapper_kind or config.own_map_observations
    )
    set_memory_format(model, config)
    return model


@dataclass(frozen=True)
class _LinearSchedule:
    """Picklable linear decay from ``start`` to 0 over the run."""

    start: float

    def __call__(self, progress_remaining: float) -> float:
        return self.start * progress_remaining


class _Terminated(Exception):
    pass


def _interruption(signum: int) -> BaseException:
    return KeyboardInterrupt() if signum == signal.SIGINT else _Terminated(f"signal {signum}")


class _StopOnSignal(BaseCallback):
    """Stops training on SIGTERM or SIGINT so that the run can be checkpointed.

    A Python signal handler runs between bytecodes, and the env's numba kernels call back
    into Python (numba unpickles some constants lazily): an exception raised there comes
    out of the kernel as ``SystemError`` and the checkpoint would be lost. So while envs
    run (resets, rollouts, evaluations) a signal is only recorded, and training stops at
    the end of that env step (``_on_step`` returns False); in the gradient phase, which
    runs no env code, it raises at once. A second signal always raises at once.
    """

    def __init__(self) -> None:
        super().__init__()
        self.pending: int | None = None
        self.updating = False  # between a rollout's end and the next rollout's start

    def handle(self, signum: int, frame: FrameType | None) -> None:
        if self.updating or self.pending is not None:
            raise _interruption(signum)
        self.pending = signum

    def raise_pending(self) -> None:
        if self.pending is not None:
            raise _interruption(self.pending)

    def _on_rollout_start(self) -> None:
        self.updating = False

    def _on_rollout_end(self) -> None:
        self.updating = True

    def _on_step(self) -> bool:
        return self.pending is None


def train(config: TrainConfig, resume: bool | None = None) -> OnPolicyAlgorithm:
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
    space = validate(config)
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
        check_resume_config(config, out / "config.yaml")
    initial: OnPolicyAlgorithm | None = None
    stats: NormalizeStats | None = None
    if not resuming and config.init_from is not None:  # checked before anything is written
        initial, stats = load_initial_model(config, space)

    th.set_num_threads(config.torch_threads)
    out.mkdir(parents=True, exist_ok=True)
    (out / "eval").mkdir(exist_ok=True)
    with open(out / "config.yaml", "w", encoding="utf-8") as fh:
        yaml.safe_dump(config.to_dict(), fh, sort_keys=False)

    episodes_csv = out / "episodes.csv"
    model: OnPolicyAlgorithm | None = None
    loaded = load_checkpoint(out, config.device) if found is not None else None
    if loaded is not None:
        model, stats, path = loaded
        set_memory_format(model, config)
        # A saved model remembers the TensorBoard folder it was trained with; a run moved or
        # copied elsewhere logs into its own folder, not back into the old one.
        model.tensorboard_log = str(tensorboard_folder(out))
        trim_episode_log(episodes_csv, model.num_timesteps)
        print(f"resuming {out} from {path.name} at {model.num_timesteps} steps", flush=True)

    stop = _StopOnSignal()
    previous_handlers = {
        signum: signal.signal(signum, stop.handle) for signum in (signal.SIGTERM, signal.SIGINT)
    }
    checkpoint = CheckpointCallback(config.checkpoint_freq, out / "checkpoints", config.verbose)
    try:
        while True:
            stop.raise_pending()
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
                if initial is not None:
                    start_from(model, initial, str(config.init_from), config.init_new_channels)
                    print(f"starting from the policy of {config.init_from}", flush=True)
                    initial = None
            else:
                model.set_env(venv)
                model.set_random_seed(config.seed + done)  # fresh worlds, not a replay
            callbacks: list[BaseCallback] = [
                InfoLoggerCallback(episodes_csv),
                checkpoint,
                StageEndCallback(stage_end),
                stop,
            ]
            if config.ppo.ent_schedule == "linear":
                callbacks.append(EntropyScheduleCallback(config.ppo.ent_coef))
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
                    load_evaluations(evaluation, out / "eval" / "evaluations.npz")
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
                stop.updating = False  # closing and building envs runs env code again
                callbacks[0].flush()  # type: ignore[attr-defined]
                current = model.get_vec_normalize_env()
                stats = None if current is None else NormalizeStats.from_vecnormalize(current)
                venv.close()
                if eval_venv is not None:
                    eval_venv.close()
            stop.raise_pending()
            if stage_end is None:
                break
    except (KeyboardInterrupt, _Terminated):
        if model is not None and model.num_timesteps > 0:
            path = save_checkpoint(model, out / "checkpoints")
            print(f"interrupted: saved {path}; run the same command again to resume", flush=True)
        raise
    finally:
        for signum, handler in previous_handlers.items():
            signal.signal(signum, handler)
    assert model is not None
    last = latest_checkpoint(out)
    if last is None or last[1] != model.num_timesteps:
        save_checkpoint(model, out / "checkpoints")
    save_model(model, out / "final_model.zip")
    if (out / "episodes.csv").exists():
        plot_training_curve(out, out / "training_curve.png")
    print(f"trained {model.num_timesteps} steps; final model {out / 'final_model.zip'}")
    return model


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
    parser.add_argument(
        "--seeds",
        type=int,
        nargs="+",
        metavar="SEED",
        help="train one run per seed into OUT/seed_<k> side by side, then write "
        "OUT/seeds.md and OUT/learning_curves.png (agents.training.seeds)",
    )
    parser.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="'NAME KEY=VALUE ...'",
        help="with --seeds: a hyperparameter variant, trained on every seed into OUT/NAME/ "
        "(repeatable); OUT/variants.md compares them, e.g. --variant 'ent0 ppo.ent_coef=0'",
    )
    parser.add_argument("--jobs", type=int, default=1, help="with --seeds: runs trained at once")
    parser.add_argument(
        "--backend", choices=("local", "ray"), default="local", help="with --seeds: where they run"
    )
    parser.add_argument("--ray-address", help="with --seeds --backend ray: a running cluster")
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
        start = time.perf_counter()
        if args.variant and not args.seeds:
            raise ConfigError("--variant needs --seeds (each variant trains every seed)")
        if args.seeds:
            if args.seed is not None or args.resume:
                raise ConfigError("--seeds cannot be combined with --seed or --resume")
            from agents.training.seeds import parse_variant, train_seeds

            variants = dict(parse_variant(text) for text in args.variant) or None
            if variants is not None and len(variants) != len(args.variant):
                raise ConfigError(f"--variant names must be distinct, got {args.variant}")
            out = overrides.pop("out_dir", None) or load_train_config(args.config).out_dir
            try:
                finished = train_seeds(
                    args.config,
                    args.seeds,
                    out,
                    overrides,
                    args.backend,
                    args.jobs,
                    args.ray_address,
                    variants,
                )
            except RuntimeError as exc:  # a seed failed; the others' report is written
                print(f"occgrid-train: error: {exc}", file=sys.stderr)
                return 1
            except ValueError as exc:  # bad seeds, jobs or backend
                raise ConfigError(str(exc)) from exc
            minutes = (time.perf_counter() - start) / 60
            report = "variants.md" if variants else "seeds.md"
            print(f"done in {minutes:.1f} min: {len(finished)} runs; report {out}/{report}")
            return 0
        config = load_train_config(args.config, overrides)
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
