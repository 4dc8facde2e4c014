"""The vector env: Gymnasium semantics and exact replay of single envs."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import occgrid_env
from occgrid_env import OccGridVectorEnv

IDS = list(occgrid_env.ENV_IDS)


def make_vec(env_id: str, n: int, **kwargs: Any) -> OccGridVectorEnv:
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    assert isinstance(venv, OccGridVectorEnv)
    return venv


def assert_info_equal(vector: dict[str, Any], k: int, single: dict[str, Any]) -> None:
    """Sub-env k's entries of a vector info equal a single env's info (bit for bit)."""
    for key, value in single.items():
        assert vector[f"_{key}"][k], key
        if isinstance(value, dict):
            assert_info_equal(vector[key], k, value)
        else:
            np.testing.assert_array_equal(vector[key][k], value, err_msg=key)


def replay(env_id: str, n: int, steps: int, seed: int, **kwargs: Any) -> int:
    """Step a vector env and n single envs side by side; returns the episodes that ended."""
    venv = make_vec(env_id, n, **kwargs)
    singles = [gym.make(env_id, **kwargs) for _ in range(n)]
    obs, info = venv.reset(seed=seed)
    for k, env in enumerate(singles):
        o, i = env.reset(seed=seed + k)
        for key in o:
            np.testing.assert_array_equal(obs[key][k], o[key])
        assert_info_equal(info, k, i)
    rng = np.random.default_rng(seed)
    ended = 0
    for _ in range(steps):
        actions = rng.uniform(-1.0, 1.0, (n, 2)).astype(np.float32)
        obs, rewards, terminated, truncated, info = venv.step(actions)
        for k, env in enumerate(singles):
            o, r, te, tr, i = env.step(actions[k])
            assert (r, te, tr) == (rewards[k], terminated[k], truncated[k])
            if te or tr:
                ended += 1
                assert info["_final_obs"][k] and info["_final_info"][k]
                for key in o:
                    np.testing.assert_array_equal(info["final_obs"][k][key], o[key])
                assert_info_equal(info["final_info"], k, i)
                o, i = env.reset()
            elif "_final_obs" in info:
                assert not info["_final_obs"][k]
            for key in o:
                np.testing.assert_array_equal(obs[key][k], o[key], err_msg=key)
            assert_info_equal(info, k, i)
            assert_grids_equal(venv.envs[k], env.unwrapped)
    return ended


def assert_grids_equal(sub_env: Any, single: Any) -> None:
    """A sub-env's belief grid and true-pose mask equal a single env's, bit for bit."""
    for name in ("grid", "true_pose_explored"):
        a, b = getattr(sub_env, name), getattr(single, name)
        np.testing.assert_array_equal(a.log_odds, b.log_odds, err_msg=name)
        np.testing.assert_array_equal(a.explored, b.explored, err_msg=name)
        np.testing.assert_array_equal(a.last_new_cells, b.last_new_cells, err_msg=name)
        assert a.n_explored == b.n_explored, name


def test_random_subenvs_replay_single_envs_across_resets() -> None:
    ended = replay("OccGrid-Random-v0", 3, 120, seed=7, max_episode_steps=50)
    assert ended == 6  # every sub-env truncated twice, and replayed after its resets


@pytest.mark.parametrize("n", [2, 3])  # grids updated one by one, and in one pass
def test_replay_with_map_observations_and_noise(n: int) -> None:
    replay(
        "OccGrid-Maze-v0",
        n,
        60,
        seed=3,
        observe_local_map=True,
        observe_ego_map=True,
        observe_map=True,
        sonar={"noise_std": 0.01, "dropout_prob": 0.05},
    )


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_copy_of_a_stepped_vector_env_steps_on_alike(how: str) -> None:
    import copy
    import pickle

    venv = make_vec("OccGrid-Maze-v0", 3)
    venv.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(3):
        venv.step(rng.uniform(-1.0, 1.0, (3, 2)).astype(np.float32))
    clone = pickle.loads(pickle.dumps(venv)) if how == "pickle" else copy.deepcopy(venv)
    for _ in range(5):
        actions = rng.uniform(-1.0, 1.0, (3, 2)).astype(np.float32)
        obs, rewards, *_ = venv.step(actions)
        clone_obs, clone_rewards, *_ = clone.step(actions)
        np.testing.assert_array_equal(rewards, clone_rewards)
        for key in obs:
            np.testing.assert_array_equal(obs[key], clone_obs[key])
    for k in range(3):  # each copy updated its own grids
        assert_grids_equal(clone.envs[k], venv.envs[k])
        assert clone.envs[k].grid is not venv.envs[k].grid


def test_termination_resets_in_the_same_step() -> None:
    ended = replay("OccGrid-Tiny-v0", 3, 80, seed=0, coverage_target=0.05)
    assert ended >= 3


@pytest.mark.parametrize("env_id", IDS)
def test_every_id_has_a_vector_env(env_id: str) -> None:
    venv = make_vec(env_id, 2)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert venv.spec is not None and venv.spec.max_episode_steps == venv.max_episode_steps
    obs, _ = venv.reset(seed=0)
    assert venv.observation_space.contains(obs)
    obs, rewards, terminated, truncated, info = venv.step(venv.action_space.sample())
    assert venv.observation_space.contains(obs)
    assert rewards.shape == terminated.shape == truncated.shape == (2,)
    assert info["coverage"].shape == (2,) and info["_coverage"].all()
    assert info["rewards"]["explore"].shape == (2,)


def test_random_subenvs_get_their_own_layouts() -> None:
    venv = make_vec("OccGrid-Random-v0", 4)
    venv.reset(seed=0)
    layouts = {env.world.occupied.tobytes() for env in venv.envs}
    assert len(layouts) == 4


def test_step_some_leaves_inactive_subenvs_alone() -> None:
    venv = make_vec("OccGrid-Tiny-v0", 3)
    obs0, _ = venv.reset(seed=1)
    active = np.array([True, False, True])
    obs, rewards, _, _, info = venv.step_some(np.full((3, 2), 0.8), active)
    assert venv.envs[1].steps == 0 and venv.envs[0].steps == 1
    assert rewards[1] == 0.0 and not info["_coverage"][1]
    np.testing.assert_array_equal(obs["odometry"][1], obs0["odometry"][1])


def test_reset_mask_and_seed_list() -> None:
    venv = make_vec("OccGrid-Random-v0", 2)
    venv.reset(seed=[5, 9])
    single = gym.make("OccGrid-Random-v0")
    single.reset(seed=9)
    assert venv.envs[1].world.occupied.tobytes() == single.unwrapped.world.occupied.tobytes()
    venv.step(np.zeros((2, 2)))
    _, info = venv.reset(options={"reset_mask": np.array([False, True])})
    assert venv.envs[0].steps == 1 and venv.envs[1].steps == 0
    assert info["_coverage"].tolist() == [False, True]


def _merged_as_gymnasium(infos: list[dict[str, Any]], index: list[int], n: int) -> dict:
    merged: dict[str, Any] = {}
    venv = make_vec("OccGrid-Tiny-v0", n)
    for k, info in zip(index, infos, strict=True):
        merged = gym.vector.VectorEnv._add_info(venv, merged, info, k)
    return merged


def _assert_same_tree(ours: dict[str, Any], theirs: dict[str, Any]) -> None:
    assert list(ours) == list(theirs)
    for key, value in theirs.items():
        if isinstance(value, dict):
            _assert_same_tree(ours[key], value)
        else:
            assert ours[key].dtype == value.dtype and ours[key].shape == value.shape, key
            np.testing.assert_array_equal(ours[key], value, err_msg=key)


@pytest.mark.parametrize(("n", "index"), [(1, [0]), (4, [0, 1, 2, 3]), (4, [1, 3])])
def test_batched_infos_are_gymnasiums_merge(n: int, index: list[int]) -> None:
    # The batched infos (every sub-env at once, or some) are what VectorEnv._add_info
    # builds one sub-env at a time: same keys, masks, dtypes and values.
    from occgrid_env.vector import _batch_infos

    rng = np.random.default_rng(0)
    infos = [
        {
            "pose": rng.normal(size=3),
            "cells": int(rng.integers(100)),
            "coverage": float(rng.random()),
            "hit": bool(rng.random() < 0.5),
            "count": np.int32(rng.integers(9)),
            "rewards": {"explore": float(rng.random()), "time": -0.01},
        }
        for _ in index
    ]
    ours = _batch_infos(infos, np.array(index), n)
    _assert_same_tree(ours, _merged_as_gymnasium(infos, index, n))


def test_bad_actions_and_arguments_raise() -> None:
    venv = make_vec("OccGrid-Tiny-v0", 2)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 2)))
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 2\)"):
        venv.step(np.zeros(2))
    with pytest.raises(ValueError, match=r"actions\[1\] must be 2 finite"):
        venv.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    with pytest.raises(ValueError, match="num_envs"):
        OccGridVectorEnv(0)
    with pytest.raises(ValueError, match="max_episode_steps"):
        OccGridVectorEnv(2, max_episode_steps=0)
    with pytest.raises(occgrid_env.ConfigError):
        make_vec("OccGrid-Tiny-v0", 2, no_such_option=1)


def test_moving_shapes_reach_the_vector_env_rays() -> None:
    """A kinematic box added after reset: the batched sonar sees it as pymunk does."""
    import math

    import pymunk

    venv = make_vec("OccGrid-Open-v0", 2, sonar={"noise_std": 0.0, "dropout_prob": 0.0})
    venv.reset(seed=0)
    env = venv.envs[1]
    x, y, theta = env.physics.pose
    body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    body.position = (x + 0.1 * math.cos(theta), y + 0.1 * math.sin(theta))
    body.angle = theta
    box = pymunk.Poly.create_box(body, (0.02, 0.3))
    box.filter = pymunk.ShapeFilter(categories=0b10)
    env.physics.space.add(body, box)
    env.physics.rebuild_ray_geometry()
    body.angular_velocity = 2.0  # it turns while the robot stands
    for _ in range(3):
        obs, *_ = venv.step(np.zeros((2, 2)))
        x, y, theta = env.physics.pose
        r0, r1 = env.sonar.body_radius, env.sonar.body_radius + env.sonar.config.max_range
        want = []
        for a in env.sonar.angles:
            c, s = math.cos(theta + a), math.sin(theta + a)
            alpha = env.physics.cast((x + r0 * c, y + r0 * s), (x + r1 * c, y + r1 * s))
            want.append(1.0 if alpha is None else alpha)
        want_m = np.float32(np.array(want) * env.sonar.config.max_range)
        np.testing.assert_allclose(obs["sonar"][1], want_m, atol=1e-6)
        assert obs["sonar"][1].min() < env.sonar.config.max_range
