"""The SB3 adapter of the vector env replays the wrapped single envs SB3 would otherwise step."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.monitor import Monitor  # noqa: E402

from agents.training.train import load_train_config, make_vec_env  # noqa: E402
from agents.training.vector import OccGridVecEnv  # noqa: E402


def both(overrides: dict[str, Any]) -> tuple[Any, Any]:
    config = load_train_config("configs/ppo_random.yaml", {"out_dir": "unused", **overrides})
    _, kwargs, _ = config.stage_env_kwargs(0)
    return make_vec_env(config, kwargs, vec_env="vector"), make_vec_env(
        config, kwargs, vec_env="dummy"
    )


@pytest.mark.parametrize(
    "overrides",
    [
        # The shipped config (action repeat 4, discrete wheels, map images),
        # with episodes short enough to end inside a repeat.
        {"n_envs": 3, "max_episode_steps": 62},
        # Continuous wheels, no repeat, vector observations only.
        {
            "n_envs": 2,
            "max_episode_steps": 25,
            "action_repeat": 1,
            "wheel_actions": None,
            "observation_keys": ["sonar", "odometry"],
        },
    ],
)
def test_vector_adapter_replays_dummy_vec_env(overrides: dict[str, Any]) -> None:
    vector, dummy = both(overrides)
    assert isinstance(vector, OccGridVecEnv)
    assert vector.observation_space == dummy.observation_space
    assert vector.action_space == dummy.action_space
    assert vector.env_is_wrapped(Monitor) == [True] * vector.num_envs
    vector.seed(5)
    dummy.seed(5)
    obs_v, obs_d = vector.reset(), dummy.reset()
    for key in obs_d:
        np.testing.assert_array_equal(obs_v[key], obs_d[key])
    vector.action_space.seed(0)
    episodes = 0
    for _ in range(40):
        actions = np.array([vector.action_space.sample() for _ in range(vector.num_envs)])
        obs_v, rew_v, done_v, info_v = vector.step(actions)
        obs_d, rew_d, done_d, info_d = dummy.step(actions)
        for key in obs_d:
            np.testing.assert_array_equal(obs_v[key], obs_d[key])
        np.testing.assert_array_equal(rew_v, rew_d)
        np.testing.assert_array_equal(done_v, done_d)
        for iv, id_ in zip(info_v, info_d, strict=True):
            for key in ("new_cells", "env_steps", "coverage", "collisions"):
                assert iv.get(key, 1) == id_.get(key, 1), key
            if "episode" in id_:
                episodes += 1
                assert (iv["episode"]["r"], iv["episode"]["l"]) == (
                    id_["episode"]["r"],
                    id_["episode"]["l"],
                )
                assert iv["TimeLimit.truncated"] == id_["TimeLimit.truncated"]
                for key in obs_d:
                    np.testing.assert_array_equal(
                        iv["terminal_observation"][key], id_["terminal_observation"][key]
                    )
    assert episodes >= vector.num_envs  # every robot's episode ended at least once
    vector.close()
    dummy.close()


def test_vector_adapter_rejects_bad_input() -> None:
    with pytest.raises(Exception, match="local_map"):
        OccGridVecEnv("OccGrid-Tiny-v0", 2, {}, ["sonar", "local_map"])
    venv = OccGridVecEnv("OccGrid-Tiny-v0", 2, {}, ["sonar"], wheel_actions=[(1, 1), (0, 1)])
    venv.reset()
    with pytest.raises(ValueError, match=r"discrete action must be in \[0, 2\)"):
        venv.step(np.array([0, 2]))
    with pytest.raises(ValueError, match="action repeat"):
        OccGridVecEnv("OccGrid-Tiny-v0", 2, {}, ["sonar"], action_repeat=0)


def test_train_runs_on_the_vector_env(tmp_path: Path) -> None:
    from agents.training.train import train

    overrides = {
        "out_dir": str(tmp_path),
        "total_timesteps": 256,
        "eval_freq": 0,
        "checkpoint_freq": 0,
        "vec_env": "vector",
        "progress_bar": False,
        "verbose": 0,
        "ppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 1},
    }
    config = load_train_config("configs/ppo_tiny.yaml", overrides)
    model = train(config)
    assert model.num_timesteps >= 256
    venv = model.get_env()
    assert venv is not None and isinstance(venv.unwrapped, OccGridVecEnv)
