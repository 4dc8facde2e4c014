"""The SB3 adapter of the vector env replays the wrapped single envs SB3 would otherwise step."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

from agents.training.envs import vec_env_plan  # noqa: E402
from agents.training.rollouts import split_envs  # noqa: E402
from agents.training.train import load_train_config, make_vec_env  # noqa: E402
from agents.training.vector import OccGridVecEnv, SubprocOccGridVecEnv  # noqa: E402
from agents.training.worker import WorkerExited  # noqa: E402
from occgrid_env import ConfigError  # noqa: E402


def build(overrides: dict[str, Any], kinds: tuple[str, ...]) -> list[Any]:
    config = load_train_config("configs/ppo_random.yaml", {"out_dir": "unused", **overrides})
    _, kwargs, _ = config.stage_env_kwargs(0)
    return [make_vec_env(config, kwargs, vec_env=kind) for kind in kinds]


@pytest.mark.parametrize(
    "overrides",
    [
        # The shipped config (action repeat 4, discrete wheels, map images),
        # with episodes short enough to end inside a repeat; 3 robots in 2 workers (2 + 1).
        {"n_envs": 3, "max_episode_steps": 62, "vec_env": "subproc_vector", "vec_workers": 2},
        # Continuous wheels, no repeat, vector observations only; one robot per worker.
        {
            "n_envs": 2,
            "max_episode_steps": 25,
            "action_repeat": 1,
            "wheel_actions": None,
            "observation_keys": ["sonar", "odometry"],
            "vec_env": "subproc_vector",
            "vec_workers": 2,
        },
    ],
)
def test_vector_adapters_replay_dummy_vec_env(overrides: dict[str, Any]) -> None:
    """In-process and worker-process vector envs give the DummyVecEnv's rollouts exactly."""
    dummy, *venvs = build(overrides, ("dummy", "vector", "subproc_vector"))
    assert isinstance(venvs[0], OccGridVecEnv)
    assert isinstance(venvs[1], SubprocOccGridVecEnv) and len(venvs[1].workers) == 2
    for venv in venvs:
        assert venv.observation_space == dummy.observation_space
        assert venv.action_space == dummy.action_space
        assert venv.env_is_wrapped(Monitor) == [True] * venv.num_envs
        venv.seed(5)
    dummy.seed(5)
    obs_d = dummy.reset()
    for venv in venvs:
        obs_v = venv.reset()
        for key in obs_d:
            np.testing.assert_array_equal(obs_v[key], obs_d[key])
    dummy.action_space.seed(0)
    episodes = 0
    for _ in range(40):
        actions = np.array([dummy.action_space.sample() for _ in range(dummy.num_envs)])
        obs_d, rew_d, done_d, info_d = dummy.step(actions)
        for venv in venvs:
            obs_v, rew_v, done_v, info_v = venv.step(actions)
            for key in obs_d:
                np.testing.assert_array_equal(obs_v[key], obs_d[key])
            np.testing.assert_array_equal(rew_v, rew_d)
            assert rew_v.dtype == rew_d.dtype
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
    assert episodes >= 2 * dummy.num_envs  # every robot's episode ended, in both adapters
    for venv in [dummy, *venvs]:
        venv.close()


def test_vector_adapter_rejects_bad_input() -> None:
    with pytest.raises(Exception, match="local_map"):
        OccGridVecEnv("OccGrid-Tiny-v0", 2, {}, ["sonar", "local_map"])
    venv = OccGridVecEnv("OccGrid-Tiny-v0", 2, {}, ["sonar"], wheel_actions=[(1, 1), (0, 1)])
    venv.reset()
    with pytest.raises(ValueError, match=r"discrete action must be in \[0, 2\)"):
        venv.step(np.array([0, 2]))
    with pytest.raises(ValueError, match="action repeat"):
        OccGridVecEnv("OccGrid-Tiny-v0", 2, {}, ["sonar"], action_repeat=0)


@pytest.mark.parametrize(
    ("vec_env", "cls"), [("vector", OccGridVecEnv), ("subproc_vector", SubprocOccGridVecEnv)]
)
def test_train_runs_on_the_vector_env(tmp_path: Path, vec_env: str, cls: type) -> None:
    from agents.training.train import train

    overrides = {
        "out_dir": str(tmp_path),
        "total_timesteps": 256,
        "eval_freq": 0,
        "checkpoint_freq": 0,
        "vec_env": vec_env,
        "progress_bar": False,
        "verbose": 0,
        "ppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 1},
    }
    config = load_train_config("configs/ppo_tiny.yaml", overrides)
    model = train(config)
    assert model.num_timesteps >= 256
    venv = model.get_env()
    assert venv is not None and isinstance(venv.unwrapped, cls)


def test_train_keeps_the_configs_torch_threads(tmp_path: Path) -> None:
    """Envs built in the training process (DummyVecEnv, the evaluation env) leave torch's
    thread count at the config's ``torch_threads``; only SubprocVecEnv children go to one."""
    import torch as th

    from agents.training.train import train

    overrides = {
        "out_dir": str(tmp_path),
        "total_timesteps": 128,
        "eval_freq": 64,
        "n_eval_episodes": 1,
        "checkpoint_freq": 0,
        "vec_env": "dummy",
        "torch_threads": 2,
        "progress_bar": False,
        "verbose": 0,
        "ppo": {"n_steps": 64, "batch_size": 64, "n_epochs": 1},
    }
    before = th.get_num_threads()
    try:
        train(load_train_config("configs/ppo_tiny.yaml", overrides))
        assert th.get_num_threads() == 2
        config = load_train_config("configs/ppo_tiny.yaml", {**overrides, "vec_env": "subproc"})
        _, kwargs, _ = config.stage_env_kwargs(0)
        th.set_num_threads(2)
        make_vec_env(config, kwargs, n_envs=1, vec_env="dummy").close()
        assert th.get_num_threads() == 2
    finally:
        th.set_num_threads(before)


# ------------------------------------------------------------------ worker processes


def test_split_envs_and_the_auto_plan() -> None:
    assert split_envs(5, 2) == [range(0, 3), range(3, 5)]
    assert split_envs(4, 4) == [range(k, k + 1) for k in range(4)]
    with pytest.raises(ValueError, match=r"n_workers must be an integer in \[1, n_envs=2\]"):
        split_envs(2, 3)
    assert vec_env_plan("auto", 8, cores=2) == ("vector", 1)
    assert vec_env_plan("auto", 1, cores=16) == ("vector", 1)
    assert vec_env_plan("auto", 8, cores=4) == ("subproc_vector", 4)
    assert vec_env_plan("auto", 2, cores=16) == ("subproc_vector", 2)
    assert vec_env_plan("auto", 8, vec_workers=3, cores=16) == ("subproc_vector", 3)
    assert vec_env_plan("subproc_vector", 8, cores=1) == ("subproc_vector", 1)
    assert vec_env_plan("dummy", 8, cores=16) == ("dummy", 1)
    # Envs that must stay single (own_map_observations): "auto" is the in-process DummyVecEnv
    # on 2 cores or for one env, SB3's SubprocVecEnv where more cores can step them apart.
    assert vec_env_plan("auto", 8, cores=2, single_envs=True) == ("dummy", 1)
    assert vec_env_plan("auto", 1, cores=16, single_envs=True) == ("dummy", 1)
    assert vec_env_plan("auto", 8, cores=16, single_envs=True) == ("subproc", 1)
    assert vec_env_plan("subproc", 8, cores=16, single_envs=True) == ("subproc", 1)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"vec_env": "subproc_vec"}, r"vec_env='subproc_vec' is invalid: must be 'auto', "),
        ({"vec_env": "subproc_vector", "vec_workers": 3}, r"an integer in \[1, n_envs=2\]"),
        ({"vec_env": "subproc_vector", "vec_workers": 0}, r"vec_workers=0 is invalid"),
        ({"vec_env": "vector", "vec_workers": 2}, r"null with vec_env='vector'"),
    ],
)
def test_vec_env_config_errors_name_the_valid_values(
    overrides: dict[str, Any], message: str
) -> None:
    with pytest.raises(ConfigError, match=message):
        load_train_config("configs/ppo_tiny.yaml", overrides)


def test_workers_raise_their_errors_here_and_reach_their_sub_envs() -> None:
    with pytest.raises(ConfigError, match="local_map"):  # raised in a worker, at construction
        SubprocOccGridVecEnv("OccGrid-Tiny-v0", 2, {}, ["sonar", "local_map"], n_workers=2)
    venv = SubprocOccGridVecEnv(
        "OccGrid-Tiny-v0", 3, {}, ["sonar"], wheel_actions=[(1, 1), (0, 1)], n_workers=2
    )
    venv.seed(7)
    venv.reset()
    # Robot k seeded 7 + k whichever worker holds it; answers in the order asked.
    assert venv.get_attr("np_random_seed", [2, 0, -1]) == [9, 7, 9]
    assert venv.env_method("get_wrapper_attr", "np_random_seed", indices=[1]) == [8]
    venv.set_attr("label", "x", indices=[1, 2])
    assert venv.has_attr("grid") and not venv.has_attr("label")
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        venv.get_attr("nope")
    with pytest.raises(ValueError, match=r"discrete action must be in \[0, 2\)") as error:
        venv.step(np.array([0, 0, 2]))
    assert "worker 1 (sub-envs 2..2)" in str(error.value.__cause__)
    _, rewards, _, _ = venv.step(np.array([0, 1, 0]))  # still in step after the error
    assert rewards.shape == (3,)
    venv.workers[0].process.kill()
    venv.workers[0].process.wait()
    with pytest.raises(WorkerExited, match=r"worker 0 \(sub-envs 0..1\).*exited"):
        venv.step(np.array([0, 1, 0]))
    venv.close()
    venv.close()  # idempotent
    assert all(worker.process.poll() is not None for worker in venv.workers)


def test_workers_import_no_torch() -> None:
    code = (
        "import sys, agents.training.worker, agents.training.rollouts; "
        "assert not {'torch', 'stable_baselines3'} & set(sys.modules)"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# --------------------------------------------------------------------------- rl-zoo3


def zoo_vec_env(
    cls: Any, n_envs: int, wrappers: list[Any], monitor_dir: Path | None, steps: int = 1500
) -> Any:
    """The envs as rl-zoo3 2.9's ``create_envs`` builds them (without importing rl-zoo3,
    which patches gymnasium's TimeLimit on import): SB3's ``make_vec_env`` of ``spec.make``
    with the conf file's ``env_wrapper`` list applied in order over the Monitor."""
    import gymnasium as gym
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env

    spec = gym.spec("OccGrid-Tiny-v0")

    def make_env(**kwargs: Any) -> Any:
        return spec.make(**kwargs)

    def wrap(env: Any) -> Any:
        for wrapper, kwargs in wrappers:
            env = wrapper(env, **kwargs)
        return env

    return sb3_make_vec_env(
        make_env,
        n_envs=n_envs,
        seed=3,
        env_kwargs={"observe_local_map": True, "max_episode_steps": steps},
        monitor_dir=None if monitor_dir is None else str(monitor_dir),
        wrapper_class=wrap,
        vec_env_cls=cls,
    )


def test_zoo_vec_env_replays_rl_zoo3s_dummy_vec_env(tmp_path: Path) -> None:
    """rl-zoo3's stack (Monitor innermost, the conf file's wrappers over it) on the vector env
    gives the DummyVecEnv's rollouts, episode lengths in env steps and Monitor files alike."""
    import csv

    from gymnasium.wrappers import FilterObservation

    from agents.ppo import ActionRepeat, DiscreteWheels
    from agents.training.zoo import ZooVecEnv

    wrappers = [
        (FilterObservation, {"filter_keys": ["sonar", "local_map"]}),
        (DiscreteWheels, {"actions": [[1.0, 1.0], [0.5, -0.5], [-0.5, 0.5]]}),
        (ActionRepeat, {"repeat": 4}),
    ]
    workers = type("ZooWorkers", (ZooVecEnv,), {"vec_env": "subproc_vector", "vec_workers": 2})
    dummy = zoo_vec_env(DummyVecEnv, 2, wrappers, tmp_path / "dummy", steps=30)
    zoo = zoo_vec_env(ZooVecEnv, 2, wrappers, tmp_path / "zoo", steps=30)
    zoo_workers = zoo_vec_env(workers, 2, wrappers, tmp_path / "workers", steps=30)
    assert isinstance(zoo.venv, OccGridVecEnv)
    assert isinstance(zoo_workers.venv, SubprocOccGridVecEnv)
    assert zoo.stack.max_episode_steps == 30 and zoo.stack.episode_lengths == "env_steps"
    venvs = [zoo, zoo_workers]
    obs_d = dummy.reset()
    for venv in venvs:
        assert venv.observation_space == dummy.observation_space
        assert venv.action_space == dummy.action_space
        assert venv.get_attr("render_mode") == dummy.get_attr("render_mode")
        obs_z = venv.reset()
        for key in obs_d:
            np.testing.assert_array_equal(obs_z[key], obs_d[key])
    rng = np.random.default_rng(0)
    lengths = []
    for _ in range(20):
        actions = rng.integers(0, 3, size=2)
        obs_d, rew_d, done_d, info_d = dummy.step(actions)
        for venv in venvs:
            obs_z, rew_z, done_z, info_z = venv.step(actions)
            for key in obs_d:
                np.testing.assert_array_equal(obs_z[key], obs_d[key])
            np.testing.assert_array_equal(rew_z, rew_d)
            np.testing.assert_array_equal(done_z, done_d)
            for iz, id_ in zip(info_z, info_d, strict=True):
                assert iz["env_steps"] == id_["env_steps"]
                if "episode" in id_:
                    # The Monitor sums env steps' rewards, the vector env decisions' sums:
                    # the same terms added in another order.
                    assert (iz["episode"]["r"], iz["episode"]["l"]) == (
                        pytest.approx(id_["episode"]["r"], abs=1e-6),
                        id_["episode"]["l"],
                    )
                    lengths.append(iz["episode"]["l"])
                    assert iz["TimeLimit.truncated"] == id_["TimeLimit.truncated"]
    assert lengths == [30] * 8  # env steps, as the Monitor under the repeat counts them
    for venv in [dummy, *venvs]:
        venv.close()

    def rows(folder: Path, rank: int) -> list[tuple[str, str]]:
        with open(folder / f"{rank}.monitor.csv") as f:
            next(f)  # the JSON header (its start time differs)
            return [(row["r"], row["l"]) for row in csv.DictReader(f)]

    for rank in (0, 1):
        assert len(rows(tmp_path / "dummy", rank)) == 2
        for folder in ("zoo", "workers"):
            assert rows(tmp_path / folder, rank) == rows(tmp_path / "dummy", rank)


def test_zoo_vec_env_rejects_stacks_it_does_not_do() -> None:
    from gymnasium.wrappers import ClipReward, TimeLimit

    from agents.ppo import ActionRepeat
    from agents.training.zoo import ZooVecEnv

    with pytest.raises(ConfigError, match=r"ClipReward is not one the vector env does"):
        zoo_vec_env(ZooVecEnv, 1, [(ClipReward, {"min_reward": 0.0})], None)
    over = [(ActionRepeat, {"repeat": 2}), (TimeLimit, {"max_episode_steps": 10})]
    with pytest.raises(ConfigError, match="set max_episode_steps in the conf file's env_kwargs"):
        zoo_vec_env(ZooVecEnv, 1, over, None)
