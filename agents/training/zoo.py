"""rl-zoo3 training on the occgrid vector env: ``python -m agents.training.zoo`` + rl-zoo3's args.

rl-zoo3 2.9 builds every env (training and evaluation) in
``ExperimentManager.create_envs`` with SB3's ``make_vec_env(make_env, n_envs, seed,
env_kwargs, monitor_dir, wrapper_class=<the conf file's env_wrapper>,
vec_env_cls=<DummyVecEnv or SubprocVecEnv>)``; its ``--vec-env`` offers ``dummy`` and
``subproc`` only. What it does offer for other VecEnvs is the class attribute
``ExperimentManager.default_vec_env_cls`` ("For special VecEnv like Brax, IsaacLab"): when
set, it is the ``vec_env_cls`` of every env. This entry point sets it to :class:`ZooVecEnv`
and runs ``rl_zoo3.train`` with the rest of the command line, unchanged::

    python -m agents.training.zoo --algo ppo --env OccGrid-Random-v0 --gym-packages occgrid_env \\
        --conf-file configs/rl_zoo3_ppo.yml [--vec-env vector|subproc_vector] [--vec-workers N]

``--vec-env vector`` (the default) steps all robots in one vector env in this process,
``subproc_vector`` in ``--vec-workers`` worker processes (default: one per usable core, at
most ``n_envs``); ``dummy`` and ``subproc`` are passed on to rl-zoo3 (its own VecEnvs of
single envs). Nothing else of rl-zoo3 is replaced: hyperparameters, VecNormalize,
VecTransposeImage, callbacks, evaluation and saving are its own.

:class:`ZooVecEnv` receives the ``env_fns`` make_vec_env made and builds the first once to
read its wrapper stack (innermost first: the env, gymnasium's ``PassiveEnvChecker``,
``OrderEnforcing`` and ``TimeLimit``, SB3's ``Monitor``, then the conf file's
``env_wrapper`` list), then steps a vector env that does the same:
:class:`~agents.training.rollouts.BatchedRollouts` with the env id and kwargs of that env,
the ``FilterObservation`` keys, the shortest ``TimeLimit``, the ``DiscreteWheels`` table and
the ``ActionRepeat`` count; episode lengths counted as the Monitor counted them, and the
Monitor's CSV files written as its Monitors would. A wrapper it does not know raises a
ConfigError naming it (train that stack with ``--vec-env dummy``), and so does a
``TimeLimit`` in ``env_wrapper``: it sits over the Monitor, which then never sees the
episodes it truncates (rl-zoo3 logs none of them); ``max_episode_steps`` in ``env_kwargs``
sets gymnasium's own TimeLimit, under the Monitor. With the same seed and actions its
rollouts equal the DummyVecEnv's of those ``env_fns`` (tests/test_training_vector.py).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import FilterObservation, OrderEnforcing, PassiveEnvChecker
from stable_baselines3.common.monitor import Monitor, ResultsWriter
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvObs,
    VecEnvStepReturn,
    VecEnvWrapper,
)

from agents.ppo import ActionRepeat, DiscreteWheels
from agents.training.envs import vec_env_plan
from agents.training.vector import OccGridVecEnv, SubprocOccGridVecEnv
from occgrid_env.config import ConfigError
from occgrid_env.env import OccGridEnv

__all__ = ["ZooStack", "ZooVecEnv", "conf_vec_env", "main", "read_stack"]


def _is_time_limit(wrapper: gym.Env[Any, Any]) -> bool:
    """A gymnasium TimeLimit, or rl-zoo3's PatchedTimeLimit (it replaces the class on import)."""
    return any(
        cls.__name__ == "TimeLimit" and cls.__module__.startswith("gymnasium")
        for cls in type(wrapper).__mro__
    )


class ZooStack:
    """What a single env's wrapper stack does, read from the env (see :func:`read_stack`).

    Attributes:
        env_id: The env's registered id.
        env_kwargs: Its keyword arguments (the registration's and the caller's, render mode).
        observation_keys: The keys the outermost ``FilterObservation`` keeps.
        max_episode_steps: The shortest ``TimeLimit`` (env steps).
        action_repeat: The ``ActionRepeat`` count (1 without one).
        wheel_actions: The ``DiscreteWheels`` table, or None.
        episode_lengths: What the Monitor's lengths count (``"env_steps"`` when it is under
            the ``ActionRepeat``, else ``"decisions"``).
        monitor: The Monitor's file (None: not written) and info keywords.
    """

    def __init__(self) -> None:
        self.env_id = ""
        self.env_kwargs: dict[str, Any] = {}
        self.observation_keys: tuple[str, ...] | None = None
        self.max_episode_steps: int | None = None
        self.action_repeat = 1
        self.wheel_actions: tuple[tuple[float, float], ...] | None = None
        self.episode_lengths = "decisions"
        self.monitor_file: str | None = None
        self.info_keywords: tuple[str, ...] = ()


def conf_vec_env(env_id: str, entry: Mapping[str, Any], n_envs: int = 1) -> DummyVecEnv:
    """The envs rl-zoo3 2.9's ``create_envs`` builds from a conf file entry with ``--vec-env
    dummy``: SB3's ``make_vec_env`` of the registered env with the entry's ``env_kwargs``
    (its Monitor innermost), the entry's ``env_wrapper`` list applied over it in order (each
    ``"module.Class"`` or ``{"module.Class": kwargs}``, as rl-zoo3's ``get_wrapper_class``
    reads them). Built without importing rl_zoo3, which patches gymnasium's TimeLimit on
    import; for tests and benchmarks of that stack.
    """
    import importlib

    from stable_baselines3.common.env_util import make_vec_env

    def wrap(env: gym.Env[Any, Any]) -> gym.Env[Any, Any]:
        for item in entry.get("env_wrapper") or ():
            name, kwargs = next(iter(item.items())) if isinstance(item, dict) else (item, {})
            module, cls = name.rsplit(".", 1)
            env = getattr(importlib.import_module(module), cls)(env, **kwargs)
        return env

    spec = gym.spec(env_id)
    venv = make_vec_env(
        lambda **kw: spec.make(**kw),
        n_envs=n_envs,
        env_kwargs=entry.get("env_kwargs") or {},
        wrapper_class=wrap,
    )
    assert isinstance(venv, DummyVecEnv)
    return venv


def read_stack(env: gym.Env[Any, Any]) -> ZooStack:
    """Read ``env``'s wrappers (outermost first) into a :class:`ZooStack`.

    Raises:
        ConfigError: for a wrapper the vector env does not do, a ``TimeLimit`` over the
            Monitor, a second ``ActionRepeat`` or ``DiscreteWheels``, no Monitor, or an env
            that is not an occgrid env.
    """
    stack = ZooStack()
    known = (
        "FilterObservation, TimeLimit, Monitor, agents.ppo.DiscreteWheels, agents.ppo.ActionRepeat"
    )
    repeat_seen = False
    monitor_seen = False
    layer: gym.Env[Any, Any] = env
    while isinstance(layer, gym.Wrapper):
        name = type(layer).__name__
        if isinstance(layer, ActionRepeat):
            if repeat_seen:
                raise ConfigError("the env has two ActionRepeat wrappers: use --vec-env dummy")
            repeat_seen = True
            stack.action_repeat = layer.repeat
        elif isinstance(layer, DiscreteWheels):
            if stack.wheel_actions is not None:
                raise ConfigError("the env has two DiscreteWheels wrappers: use --vec-env dummy")
            stack.wheel_actions = tuple(layer.actions)
        elif _is_time_limit(layer):
            if not monitor_seen:
                raise ConfigError(
                    "a TimeLimit in env_wrapper sits over SB3's Monitor, which then never sees "
                    "the episodes it ends (rl-zoo3 logs none of them) and, over an "
                    "ActionRepeat, counts decisions: set max_episode_steps in the conf file's "
                    "env_kwargs instead (or train with --vec-env dummy)"
                )
            limit = int(layer._max_episode_steps)  # type: ignore[attr-defined]
            stack.max_episode_steps = min(limit, stack.max_episode_steps or limit)
        elif type(layer) is FilterObservation:
            if stack.observation_keys is None:  # the outermost filter is what comes out
                stack.observation_keys = tuple(str(k) for k in layer.filter_keys)
        elif isinstance(layer, Monitor):
            monitor_seen = True
            stack.episode_lengths = "env_steps" if stack.action_repeat > 1 else "decisions"
            if layer.reset_keywords:
                raise ConfigError(
                    f"Monitor reset_keywords {layer.reset_keywords} are not supported by the "
                    "vector env: use --vec-env dummy"
                )
            stack.info_keywords = tuple(layer.info_keywords)
            if layer.results_writer is not None:
                stack.monitor_file = layer.results_writer.file_handler.name
        elif type(layer) not in (OrderEnforcing, PassiveEnvChecker):
            raise ConfigError(
                f"env wrapper {type(layer).__module__}.{name} is not one the vector env does "
                f"({known}): train with --vec-env dummy or subproc"
            )
        layer = layer.env
    if not isinstance(layer, OccGridEnv) or layer.spec is None:
        raise ConfigError(f"{type(layer).__name__} is not a registered occgrid env")
    if not monitor_seen:
        raise ConfigError("the env has no Monitor (SB3's make_vec_env adds one)")
    stack.env_id = layer.spec.id
    stack.env_kwargs = {**layer.spec.kwargs, "render_mode": layer.render_mode}
    if stack.observation_keys is None:
        stack.observation_keys = tuple(layer.observation_space.spaces)  # type: ignore[attr-defined]
    return stack


def _monitor_files(first: str, n: int) -> list[str]:
    """The Monitor file of each rank, from rank 0's (make_vec_env names them ``<rank>``)."""
    folder, name = os.path.split(first)
    suffix = "." + Monitor.EXT
    stem = name[: -len(suffix)] if name.endswith(suffix) else name
    if stem == "0":
        return [os.path.join(folder, f"{k}{suffix}") for k in range(n)]
    return [first] + [os.path.join(folder, f"{stem}_{k}{suffix}") for k in range(1, n)]


class ZooVecEnv(VecEnvWrapper):
    """The vector env in place of rl-zoo3's DummyVecEnv of ``env_fns`` (see the module doc).

    Args:
        env_fns: The env factories SB3's ``make_vec_env`` passes (one per sub-env); the
            first is built once to read its stack, then closed.

    Attributes:
        vec_env: ``"vector"`` (one vector env here) or ``"subproc_vector"`` (set on a
            subclass by :func:`main`).
        vec_workers: Workers of ``"subproc_vector"`` (None: one per usable core).
        verbose: Print one line saying what steps the robots.
        stack: What was read from the first env.
    """

    vec_env: ClassVar[str] = "vector"
    vec_workers: ClassVar[int | None] = None
    verbose: ClassVar[bool] = False

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env[Any, Any]]]) -> None:
        probe = env_fns[0]()
        try:
            self.stack = stack = read_stack(probe)
        finally:
            probe.close()
        n = len(env_fns)
        kind, workers = vec_env_plan(self.vec_env, n, self.vec_workers)
        args = (
            stack.env_id,
            n,
            stack.env_kwargs,
            stack.observation_keys or (),
            stack.max_episode_steps,
            stack.action_repeat,
            stack.wheel_actions,
        )
        inner: VecEnv
        if kind == "subproc_vector":
            inner = SubprocOccGridVecEnv(
                *args, n_workers=workers, episode_lengths=stack.episode_lengths
            )
        else:
            inner = OccGridVecEnv(*args, episode_lengths=stack.episode_lengths)
        super().__init__(inner)
        if self.verbose:
            workers_note = f" of {workers} workers" if kind == "subproc_vector" else ""
            print(
                f"agents.training.zoo: {n} {stack.env_id} robots in {type(inner).__name__}"
                f"{workers_note} (keys {list(stack.observation_keys or ())}, action repeat "
                f"{stack.action_repeat}, {stack.max_episode_steps} steps per episode)",
                flush=True,
            )
        self._writers: list[ResultsWriter] = []
        if stack.monitor_file is not None:
            header: dict[str, float | str] = {"t_start": time.time(), "env_id": stack.env_id}
            self._writers = [
                ResultsWriter(path, header=header, extra_keys=stack.info_keywords)
                for path in _monitor_files(stack.monitor_file, n)
            ]

    def reset(self) -> VecEnvObs:
        """Reset the vector env (seeds from :meth:`seed`, as SB3's VecEnvs use them)."""
        return self.venv.reset()

    def step_wait(self) -> VecEnvStepReturn:
        """The vector env's step; each finished episode written to its rank's Monitor file."""
        obs, rewards, dones, infos = self.venv.step_wait()
        if self._writers:
            for k in np.flatnonzero(dones).tolist():
                episode = infos[k].get("episode")
                if episode is not None:
                    row = {**episode, **{key: infos[k][key] for key in self.stack.info_keywords}}
                    self._writers[k].write_row(row)
        return obs, rewards, dones, infos

    def close(self) -> None:
        """Close the vector env and the Monitor files."""
        self.venv.close()
        for writer in self._writers:
            writer.close()
        self._writers = []


def main(argv: Sequence[str] | None = None) -> None:
    """Parse ``--vec-env``/``--vec-workers``, set rl-zoo3's VecEnv class, run its training."""
    parser = argparse.ArgumentParser(
        prog="python -m agents.training.zoo",
        description="rl_zoo3.train with the occgrid vector env; other arguments go to rl-zoo3",
        add_help=False,
    )
    parser.add_argument(
        "--vec-env", choices=("vector", "subproc_vector", "dummy", "subproc"), default="vector"
    )
    parser.add_argument("--vec-workers", type=int, default=None)
    args, rest = parser.parse_known_args(sys.argv[1:] if argv is None else list(argv))
    if args.vec_workers is not None and args.vec_env != "subproc_vector":
        parser.error(f"--vec-workers applies to --vec-env subproc_vector, not {args.vec_env}")
    if args.vec_workers is not None and args.vec_workers < 1:
        parser.error(f"--vec-workers must be an integer >= 1, got {args.vec_workers}")
    from rl_zoo3 import train as zoo_train
    from rl_zoo3.exp_manager import ExperimentManager

    if args.vec_env in ("dummy", "subproc"):
        rest = ["--vec-env", args.vec_env, *rest]
    else:
        attributes = {"vec_env": args.vec_env, "vec_workers": args.vec_workers, "verbose": True}
        ExperimentManager.default_vec_env_cls = type("ZooVecEnvOf", (ZooVecEnv,), attributes)
    sys.argv = [f"{sys.argv[0]}", *rest]
    zoo_train.train()


if __name__ == "__main__":
    main()
