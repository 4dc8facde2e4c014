"""A Gymnasium vector env: N robots stepped in one call, their sonar rays cast by one kernel.

``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` for every
registered id returns an :class:`OccGridVectorEnv`. Sub-env ``k`` is an :class:`OccGridEnv`
with its own world, pymunk space, RNG and grids; the vector env runs the single env's step in
its parts (``_move``, ``_sense``, ``_score``, ``_observation``), so there is one step pipeline,
and does two parts for all robots in one compiled call each: the 24 ray casts
(:func:`occgrid_env.raycast.cast_ring` over a pack of every sub-env's shapes) and the
updates of every belief grid and true-pose mask (:meth:`BeamModel.scan_into_batch`; each
sub-env still draws its own sonar noise, in the single env's order).

Semantics (Gymnasium 1.x):

* ``metadata["autoreset_mode"]`` is ``AutoresetMode.SAME_STEP``: a sub-env whose episode ends is
  reset inside the same ``step``; the returned observation is the new episode's first one,
  the last one is in ``info["final_obs"]`` (object array) and the last info in
  ``info["final_info"]``, each with its ``_key`` mask (what SB3's ``terminal_observation``
  needs, so it maps onto SB3 directly).
* ``info`` is a dict of arrays with a boolean ``_key`` mask per key, nested dicts likewise
  (``info["rewards"]["explore"]``), as ``SyncVectorEnv`` builds it.
* ``reset(seed=s)`` seeds sub-env ``k`` with ``s + k`` (a list seeds each); sub-env ``k`` then
  replays the single env made by ``gymnasium.make(id)`` and reset with seed ``s + k``
  exactly, under the same actions, including the time limit and later resets.
* Random-v0: every sub-env draws its own layouts from its own RNG.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from occgrid_env.config import EnvConfig
from occgrid_env.env import OccGridEnv
from occgrid_env.mapping import ScanBatch
from occgrid_env.raycast import GeometryPack, cast_ring

__all__ = ["OccGridVectorEnv"]

#: Fewer sub-envs stepping than this update their grids one by one (the single env's
#: path): below 3 the batched pass gains nothing measurable, its fixed cost (two compiled
#: calls' dispatch, its scratch) against what it saves per robot. Measured per robot step
#: with scripts/bench_vec_scans.py (both paths in turn in one process, which sets this to
#: choose the path): 0.92-1.08x at N = 1, 0.93-1.07x at 2, 1.06x at 3, 1.05-1.15x at 4,
#: 1.09-1.11x at 8, 1.15-1.19x at 64.
_LEAST_BATCHED_SCANS = 3


class OccGridVectorEnv(VectorEnv[dict[str, np.ndarray], np.ndarray, np.ndarray]):
    """``num_envs`` occgrid robots stepped together.

    Args:
        num_envs: Number of sub-envs (>= 1).
        config: As for :class:`OccGridEnv` (shared by all sub-envs).
        render_mode: ``"rgb_array"`` (``render()`` returns one frame per sub-env) or None.
        default_world: As for :class:`OccGridEnv` (set by each registered id).
        max_episode_steps: Steps after which a sub-env's episode is truncated (the
            registration's, passed by ``gymnasium.make_vec``); None: never.
        **overrides: Config overrides, as for :class:`OccGridEnv`.

    Attributes:
        envs: The sub-envs (read their grids, worlds and trajectories; step only through the
            vector env).
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "autoreset_mode": AutoresetMode.SAME_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        config: EnvConfig | Mapping[str, Any] | str | os.PathLike[str] | None = None,
        render_mode: str | None = None,
        default_world: str | None = None,
        max_episode_steps: int | None = None,
        **overrides: Any,
    ) -> None:
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode={render_mode!r} is invalid for the vector env: must be one of "
                f"{self.metadata['render_modes']} or None"
            )
        if max_episode_steps is not None and not (
            isinstance(max_episode_steps, (int, np.integer)) and max_episode_steps >= 1
        ):
            raise ValueError(
                f"max_episode_steps must be an integer >= 1 or None, got {max_episode_steps!r}"
            )
        first = OccGridEnv(config, render_mode, default_world, **overrides)
        # The other sub-envs share the parsed (frozen) config.
        self.envs = [first] + [
            OccGridEnv(first.config, render_mode) for _ in range(int(num_envs) - 1)
        ]
        for env in self.envs[1:]:
            # The inverse sensor model is a cache of sample blocks per quantised range,
            # identical for one config: one cache fills num_envs times faster.
            env.beam_model = first.beam_model
        self.num_envs = int(num_envs)
        self.config = first.config
        self.render_mode = render_mode
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._obs = {
            key: np.zeros((self.num_envs, *space.shape), dtype=space.dtype)  # type: ignore[misc]
            for key, space in self.single_observation_space.spaces.items()  # type: ignore[attr-defined]
        }
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._pack: GeometryPack | None = None
        self._pack_key: tuple[int, ...] = ()
        self._moving = False
        sonar = first.sonar
        self._directions = np.ascontiguousarray(sonar.ray_directions)
        self._inner = sonar.body_radius
        self._outer = sonar.body_radius + sonar.config.max_range
        self._poses = np.zeros((self.num_envs, 3))
        self._fractions = np.zeros((self.num_envs, self._directions.shape[0]))
        self._needs_reset = True
        self._scans = ScanBatch(self.num_envs)

    # ------------------------------------------------------------------ reset

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset the sub-envs (all, or those in ``options["reset_mask"]``).

        Args:
            seed: An int seeds sub-env ``k`` with ``seed + k``; a sequence gives each its own.
            options: Passed to every sub-env's reset; ``"reset_mask"`` (bool per sub-env)
                resets only those.
        """
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + k for k in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"reset got {len(seeds)} seeds for {n} sub-envs")
        options = dict(options or {})
        mask = np.ones(n, dtype=bool)
        if "reset_mask" in options:
            mask = np.asarray(options.pop("reset_mask"), dtype=bool)
            if mask.shape != (n,):
                raise ValueError(f"options['reset_mask'] must be {n} booleans, got {mask!r}")
        infos: dict[str, Any] = {}
        for k in np.flatnonzero(mask).tolist():
            obs, info = self.envs[k].reset(seed=seeds[k], options=options or None)
            self._elapsed[k] = 0
            self._write_obs(k, obs)
            infos = self._add_info(infos, info, k)
        self._needs_reset = False
        return self._copy_obs(), infos

    # ------------------------------------------------------------------- step

    def step(
        self, actions: np.ndarray
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every sub-env with its row of ``actions`` (``(num_envs, 2)`` wheel speeds)."""
        return self.step_some(actions, None, observe=True)

    def step_some(
        self,
        actions: np.ndarray,
        active: np.ndarray | None,
        observe: bool = True,
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step the ``active`` sub-envs only (all if None); the others keep their state.

        What an action repeat needs: sub-envs whose episode ended inside the repeat sit out
        its remaining steps. Inactive sub-envs report reward 0, not done, and no info.

        Args:
            actions: ``(num_envs, 2)`` wheel speeds (rows of inactive sub-envs are ignored).
            active: Bool per sub-env, or None for all.
            observe: Build the observations of sub-envs that go on (False when the caller
                discards them, e.g. inside an action repeat); a sub-env that is reset always
                gets its new episode's first observation.
        """
        if self._needs_reset:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (n, 2):
            raise ValueError(
                f"actions must have shape ({n}, 2): a (left, right) wheel speed pair in [-1, 1] "
                f"per sub-env, got shape {a.shape}"
            )
        which = np.arange(n) if active is None else np.flatnonzero(active)
        finite = np.isfinite(a[which]).all(axis=1)
        if not finite.all():
            k = int(which[np.argmin(finite)])
            raise ValueError(
                f"actions[{k}] must be 2 finite wheel speeds (left, right; clipped to [-1, 1]), "
                f"got {a[k]!r}"
            )
        envs = self.envs
        index = which.tolist()
        contacts = {}
        rows = a.tolist()
        for k in index:
            contacts[k] = envs[k]._move(rows[k][0], rows[k][1])
        fractions = self._cast(index)

        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        infos: dict[str, Any] = {}
        step_infos: list[dict[str, Any]] = []
        limit = self.max_episode_steps
        scanned = self._sense(index, fractions)
        for k, new_cells in zip(index, scanned, strict=True):
            env = envs[k]
            reward, term, info = env._score(contacts[k], new_cells)
            self._elapsed[k] += 1
            trunc = limit is not None and self._elapsed[k] >= limit
            rewards[k], terminated[k], truncated[k] = reward, term, trunc
            if term or trunc:
                final = {key: value.copy() for key, value in env._observation().items()}
                infos = self._add_info(infos, {"final_obs": final, "final_info": info}, k)
                obs, info = env.reset()
                self._elapsed[k] = 0
                self._write_obs(k, obs)
            elif observe:
                self._write_obs(k, env._observation())
            step_infos.append(info)
        infos.update(_batch_infos(step_infos, which, n))
        return self._copy_obs(), rewards, terminated, truncated, infos

    def _sense(self, index: list[int], fractions: np.ndarray) -> list[int]:
        """``OccGridEnv._sense`` of the sub-envs ``index``, their grid updates in one pass.

        Each sub-env reads its scan (its own noise draws, in order) and decays its grid as
        alone; then :meth:`BeamModel.scan_into_batch` updates every belief grid and true-pose
        mask at once. Fewer than ``_LEAST_BATCHED_SCANS`` sub-envs take the single env's
        path.
        """
        envs = self.envs
        model = envs[0].beam_model  # every sub-env's (shared since __init__)
        ranges = np.empty((len(index), model.n_beams), dtype=np.float32)
        for i, k in enumerate(index):
            ranges[i] = envs[k]._read_scan(fractions[k])
        if len(index) < _LEAST_BATCHED_SCANS:
            return [envs[k]._integrate_scan(ranges[i]) for i, k in enumerate(index)]
        # Bound on the first batched pass only: numba compiles the typed list's methods in
        # each process on first use (about 0.5 s each), which fewer robots never need.
        batch = self._scans
        if len(batch.grids) < self.num_envs:  # every sub-env, in order
            for k, env in enumerate(envs):
                batch.set(k, env.grid, env.true_pose_explored, env.truth.reachable)
        for k in index:  # a sub-env reset since it was bound has new grids
            env = envs[k]
            grid, mask, reachable = env.grid, env.true_pose_explored, env.truth.reachable
            if not batch.holds(k, grid, mask, reachable):
                batch.set(k, grid, mask, reachable)
        poses = [tuple(envs[k].odometry.pose.tolist()) for k in index]
        true_poses = [envs[k].physics.pose for k in index]
        counts = model.scan_into_batch(batch, index, poses, true_poses, ranges)
        return [envs[k]._count_scan(*row) for k, row in zip(index, counts, strict=True)]

    def _cast(self, index: list[int]) -> np.ndarray:
        """Every robot's sonar ray fractions, in one kernel call over all sub-envs' shapes."""
        envs = self.envs
        key = tuple(id(env.physics.ray_geometry) for env in envs)
        if self._pack is None or key != self._pack_key:  # a sub-env was reset: new shapes
            self._pack = GeometryPack([env.physics.ray_geometry for env in envs])
            self._pack_key = key
            self._moving = any(g.n_shapes > g.n_static for g in self._pack.geometries)
        elif self._moving:
            self._pack.refresh()
        poses = self._poses
        for k in index:
            poses[k] = envs[k].physics.pose
        return cast_ring(
            self._pack, poses, self._directions, self._inner, self._outer, self._fractions
        )

    # ------------------------------------------------------------ observations

    def _write_obs(self, k: int, obs: Mapping[str, np.ndarray]) -> None:
        for key, buffer in self._obs.items():
            buffer[k] = obs[key]

    def _copy_obs(self) -> dict[str, np.ndarray]:
        return {key: buffer.copy() for key, buffer in self._obs.items()}

    # ----------------------------------------------------------------- render

    def render(self) -> tuple[np.ndarray, ...] | None:  # type: ignore[override]
        """One RGB frame per sub-env (``render_mode="rgb_array"``), else None."""
        if self.render_mode is None:
            return None
        frames = [env.render() for env in self.envs]
        return tuple(f for f in frames if f is not None)

    def close_extras(self, **kwargs: Any) -> None:
        """Close every sub-env."""
        for env in self.envs:
            env.close()


def _batched(
    values: list[Any], index: np.ndarray, n: int, dtype: Any, shape: tuple[int, ...]
) -> np.ndarray:
    """Sub-envs ``index``'s values in an array of all ``n`` (zeros elsewhere)."""
    if len(values) == n:  # every sub-env, in order: the array is the values as they are
        return np.array(values, dtype=dtype)
    array = np.zeros((n, *shape), dtype=dtype)
    array[index] = values
    return array


def _batch_infos(infos: list[dict[str, Any]], index: np.ndarray, n: int) -> dict[str, Any]:
    """The infos of sub-envs ``index`` as ``VectorEnv._add_info`` would merge them, at once.

    Every info must have the same keys and value types (the sub-envs are one env class):
    numbers and bools become arrays of their type, arrays are stacked, dicts recurse; each
    key gets its ``_key`` mask.
    """
    out: dict[str, Any] = {}
    if not infos:
        return out
    mask = np.zeros(n, dtype=bool)
    mask[index] = True
    for key, first in infos[0].items():
        values = [info[key] for info in infos]
        if isinstance(first, dict):
            out[key] = _batch_infos(values, index, n)
        elif isinstance(first, np.ndarray):
            out[key] = _batched(values, index, n, first.dtype, first.shape)
        elif type(first) in (int, float, bool) or isinstance(first, np.number):
            out[key] = _batched(values, index, n, type(first), ())
        else:
            array = np.full(n, None, dtype=object)
            for k, value in zip(index.tolist(), values, strict=True):
                array[k] = value
            out[key] = array
        out[f"_{key}"] = mask.copy()
    return out
