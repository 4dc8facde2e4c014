"""Tests for agents.training.train and agents.ppo: tiny PPO runs on OccGrid-Tiny-v0, CPU."""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium.wrappers import FilterObservation

pytest.importorskip("stable_baselines3")
import torch as th  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402

import agents  # noqa: E402
from agents import ppo as ppo_module  # noqa: E402
from agents.training.train import (  # noqa: E402
    PPOConfig,
    _Terminated,
    latest_checkpoint,
    load_train_config,
    main,
    set_memory_format,
    train,
)
from occgrid_env.config import ConfigError  # noqa: E402
from occgrid_env.env import MAP_OBSERVATION_FLAGS, OccGridEnv  # noqa: E402

th.set_num_threads(1)

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "configs" / "ppo_tiny.yaml"


def tiny_config(out: Path, **overrides: Any) -> Any:
    return load_train_config(TINY, {"out_dir": str(out), **overrides})


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any]:
    """One tiny run shared by the tests that only read its outputs."""
    out = tmp_path_factory.mktemp("tiny")
    model = train(tiny_config(out))
    return out, model


def tiny_env(**kwargs: Any) -> gym.Env[Any, Any]:
    return gym.make("OccGrid-Tiny-v0", observe_local_map=True, **kwargs)


def digest(folder: Path) -> dict[str, str]:
    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.iterdir())
        if p.is_file()
    }


# ------------------------------------------------------------------------------ train


def test_tiny_run_writes_loadable_model_checkpoints_and_logs(trained: tuple[Path, Any]) -> None:
    out, model = trained
    assert model.num_timesteps == 2048
    for name in (
        "final_model.zip",
        "final_model_vecnormalize.npz",
        "config.yaml",
        "training_curve.png",
    ):
        assert (out / name).is_file(), name
    assert (out / "best_model.zip").is_file() and (out / "best_model_vecnormalize.npz").is_file()
    assert latest_checkpoint(out) == (out / "checkpoints" / "ppo_2048_steps.zip", 2048)
    assert (out / "checkpoints" / "ppo_1024_steps_vecnormalize.npz").is_file()
    assert not list(out.rglob("*.pkl"))  # statistics are plain arrays, never a pickle
    loaded = ppo_module.load_policy(out / "final_model.zip")
    assert loaded.num_timesteps == 2048
    # The VecNormalize statistics cover the vector keys only; the map goes raw to the CNN.
    stats = ppo_module.load_vecnormalize(out / "final_model_vecnormalize.npz")
    assert sorted(stats.keys) == ["odometry", "sonar"]
    assert type(model.policy.features_extractor).__name__ == "CombinedExtractor"
    assert type(model.policy.features_extractor.extractors["local_map"]).__name__ == "NatureCNN"
    # The env's own figures are logged per episode (and to TensorBoard).
    lines = (out / "episodes.csv").read_text().splitlines()
    assert lines[0] == "timesteps,env,reward,length,env_steps,coverage,new_cells,collisions"
    assert len(lines) > 1
    assert list((out / "tb").rglob("events.out.tfevents.*"))


def test_tensorboard_has_occgrid_scalars(trained: tuple[Path, Any]) -> None:
    tb = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")
    out, _ = trained
    (run,) = sorted((out / "tb").iterdir())
    acc = tb.EventAccumulator(str(run))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    for tag in (
        "occgrid/coverage",
        "occgrid/new_cells",
        "occgrid/collisions",
        "occgrid/episode_length",
        "rollout/ep_rew_mean",
        "eval/mean_reward",
    ):
        assert tag in tags, tag


def test_save_then_load_gives_identical_deterministic_actions(trained: tuple[Path, Any]) -> None:
    out, model = trained
    stats = model.get_vec_normalize_env()
    env = tiny_env()
    explorer = agents.make_explorer("ppo", env, path=str(out / "final_model.zip"))
    obs, _ = env.reset(seed=3)
    for _ in range(20):
        policy_obs = stats.normalize_obs({k: obs[k] for k in ("sonar", "odometry", "local_map")})
        expected, _ = model.predict(policy_obs, deterministic=True)
        action = explorer.act(obs)
        np.testing.assert_array_equal(action, np.clip(expected, -1, 1))
        obs, *_ = env.step(action)


def _conv_weights(policy: Any) -> list[Any]:
    return [p for p in policy.parameters() if p.dim() == 4]


def test_the_policy_trains_and_acts_with_its_convolutions_channels_last(
    trained: tuple[Path, Any], tmp_path: Path
) -> None:
    """``channels_last`` (the default) keeps the CNN weights channels-last while training
    and in the saved model as loaded for acting; false keeps PyTorch's default order."""
    out, model = trained
    assert model.channels_last is True
    convs = _conv_weights(model.policy)
    assert convs and all(p.is_contiguous(memory_format=th.channels_last) for p in convs)
    assert not all(p.is_contiguous() for p in convs)
    loaded = agents.ppo.load_policy(out / "final_model.zip").policy
    assert all(p.is_contiguous(memory_format=th.channels_last) for p in _conv_weights(loaded))
    try:  # the same model in PyTorch's default order, saved and loaded so
        set_memory_format(model, tiny_config(tmp_path, channels_last=False))
        assert model.channels_last is False
        assert all(p.is_contiguous() for p in _conv_weights(model.policy))
        model.save(tmp_path / "plain.zip")
        reloaded = agents.ppo.load_policy(tmp_path / "plain.zip").policy
        assert all(p.is_contiguous() for p in _conv_weights(reloaded))
    finally:  # the module's other tests share the model
        set_memory_format(model, tiny_config(out))


def test_the_explorers_sampled_actions_are_sb3_predicts(trained: tuple[Path, Any]) -> None:
    """The explorer predicts without SB3's per-call eval switch: the same samples, too."""
    import torch as th

    out, model = trained
    stats = model.get_vec_normalize_env()
    env = tiny_env()
    explorer = agents.make_explorer(
        "ppo", env, path=str(out / "final_model.zip"), deterministic=False, stall_recovery=False
    )
    obs, _ = env.reset(seed=3)
    explorer.reset(seed=7)  # seeds torch's sampling
    seen, actions = [], []
    for _ in range(20):
        seen.append(stats.normalize_obs({k: obs[k] for k in ("sonar", "odometry", "local_map")}))
        actions.append(explorer.act(obs))
        obs, *_ = env.step(actions[-1])
    th.manual_seed(7)
    for policy_obs, action in zip(seen, actions, strict=True):
        expected, _ = model.predict(policy_obs, deterministic=False)
        np.testing.assert_array_equal(action, np.clip(expected, -1, 1))
    assert len({a.tobytes() for a in actions}) > 1  # sampled, not one action throughout
    policy = explorer.model.policy
    policy.set_training_mode(True)  # a change of mode still reaches every module
    assert all(module.training for module in policy.modules())
    policy.set_training_mode(False)
    assert not any(module.training for module in policy.modules())


def test_resume_continues_the_step_count(tmp_path: Path) -> None:
    out = tmp_path / "run"
    first = train(tiny_config(out, total_timesteps=1024, checkpoint_freq=512, eval_freq=0))
    assert first.num_timesteps == 1024
    before = digest(out / "checkpoints")
    resumed = train(tiny_config(out, total_timesteps=2048, checkpoint_freq=512, eval_freq=0))
    assert resumed.num_timesteps == 2048
    # Earlier checkpoints are kept unchanged; new ones carry the continued count.
    after = digest(out / "checkpoints")
    assert all(after[name] == sha for name, sha in before.items())
    assert {"ppo_1536_steps.zip", "ppo_2048_steps.zip"} <= set(after)
    assert ppo_module.load_policy(out / "checkpoints" / "ppo_2048_steps.zip").num_timesteps == 2048
    # TensorBoard continues the same run instead of starting PPO_2.
    assert [p.name for p in (out / "tb").iterdir()] == ["PPO_1"]
    # Nothing left to do: a third call trains no more steps.
    assert train(tiny_config(out, total_timesteps=2048, eval_freq=0)).num_timesteps == 2048


def test_a_moved_run_resumes_logging_into_its_own_folder(tmp_path: Path) -> None:
    first = tmp_path / "first"
    train(tiny_config(first, total_timesteps=512, checkpoint_freq=512, eval_freq=0))
    moved = tmp_path / "moved"
    shutil.move(first, moved)
    resumed = train(tiny_config(moved, total_timesteps=1024, checkpoint_freq=512, eval_freq=0))
    assert resumed.num_timesteps == 1024
    assert not first.exists()  # the saved model's TensorBoard folder is not recreated
    assert [p.name for p in (moved / "tb").iterdir()] == ["PPO_1"]
    assert len(list((moved / "tb" / "PPO_1").iterdir())) == 2  # the first run's events, then these


def test_resume_refuses_a_changed_run_and_resume_flag_needs_checkpoints(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no checkpoints"):
        train(tiny_config(tmp_path / "empty"), resume=True)
    out = tmp_path / "run"
    train(tiny_config(out, total_timesteps=512, checkpoint_freq=0, eval_freq=0))
    before = digest(out / "checkpoints")
    with pytest.raises(ConfigError, match="ppo"):
        train(tiny_config(out, total_timesteps=1024, eval_freq=0, ppo={"learning_rate": 1e-3}))
    with pytest.raises(ConfigError, match="already holds checkpoints"):
        train(tiny_config(out, total_timesteps=1024, eval_freq=0), resume=False)
    assert digest(out / "checkpoints") == before


def test_linear_entropy_schedule_decays_the_bonus_to_zero_and_carries_across_a_resume(
    tmp_path: Path,
) -> None:
    # Rollouts of 256 steps (2 envs x 128); a checkpoint is saved on a rollout's last step,
    # before its update, so the one at 256 k holds the bonus set after rollout k - 1.
    start, total = 0.02, 1024
    ppo = {"ent_coef": start, "ent_schedule": "linear"}
    out = tmp_path / "run"
    model = train(
        tiny_config(out, total_timesteps=total, checkpoint_freq=256, eval_freq=0, ppo=ppo)
    )

    def bonus(folder: Path, steps: int) -> float:
        return float(ppo_module.load_policy(folder / f"ppo_{steps}_steps.zip").ent_coef)

    expected = {256: start, 512: start * 0.75, 768: start * 0.5, 1024: start * 0.25}
    for steps, value in expected.items():
        assert bonus(out / "checkpoints", steps) == pytest.approx(value), steps
    assert model.ent_coef == 0.0  # the last update's, at the run's end
    # Stopped at 512 steps and resumed: the bonus follows the same schedule from there.
    cut = tmp_path / "cut"
    train(tiny_config(cut, total_timesteps=512, checkpoint_freq=256, eval_freq=0, ppo=ppo))
    train(tiny_config(cut, total_timesteps=total, checkpoint_freq=256, eval_freq=0, ppo=ppo))
    assert bonus(cut / "checkpoints", 1024) == pytest.approx(expected[1024])
    # A constant bonus stays put.
    flat = train(
        tiny_config(tmp_path / "flat", total_timesteps=512, eval_freq=0, ppo={"ent_coef": start})
    )
    assert flat.ent_coef == start
    with pytest.raises(ConfigError, match="ppo.ent_schedule"):
        tiny_config(tmp_path / "bad", ppo={"ent_schedule": "cosine"})
    with pytest.raises(ConfigError, match="ppo.ent_coef"):
        tiny_config(tmp_path / "bad", ppo={"ent_coef": -0.1})


def test_recurrent_ppo_trains_resumes_and_drives_with_its_memory(tmp_path: Path) -> None:
    pytest.importorskip("sb3_contrib")
    from sb3_contrib import RecurrentPPO

    out = tmp_path / "lstm"
    run: dict[str, Any] = {
        "eval_freq": 0,
        "checkpoint_freq": 256,
        "algo": "recurrent_ppo",
        "ppo": {"lstm_hidden_size": 16},
    }
    first = train(tiny_config(out, total_timesteps=256, **run))
    assert isinstance(first, RecurrentPPO)
    assert first.policy.lstm_actor.hidden_size == 16  # type: ignore[union-attr]
    resumed = train(tiny_config(out, total_timesteps=512, **run))
    assert isinstance(resumed, RecurrentPPO) and resumed.num_timesteps == 512
    model = out / "final_model.zip"
    assert ppo_module.algorithm_of(model) is RecurrentPPO
    assert ppo_module.algorithm_of(ppo_module.DEFAULT_POLICY) is PPO

    def drive(seed: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
        env = tiny_env(max_episode_steps=30)
        explorer = agents.make_explorer("ppo", env, path=model, stall_recovery=False)
        assert isinstance(explorer, ppo_module.PPOExplorer) and explorer.recurrent
        obs, _ = env.reset(seed=seed)
        explorer.reset(seed=seed)
        actions, states = [], []
        for _ in range(20):
            actions.append(explorer.act(obs))
            states.append(np.array(explorer._state[0]))
            obs, *_ = env.step(actions[-1])
        return actions, states

    actions, states = drive(5)
    again, _ = drive(5)
    np.testing.assert_array_equal(np.array(actions), np.array(again))  # same seed, same run
    # The memory moves from one decision to the next (it is carried, not reset each step).
    assert not np.allclose(states[0], states[-1])
    with pytest.raises(ConfigError, match="'ppo' or 'recurrent_ppo'"):
        tiny_config(out, algo="lstm")


def test_load_policy_acts_as_ppo_load_without_building_an_optimizer(
    tmp_path: Path, trained: tuple[Path, Any]
) -> None:
    path = trained[0] / "final_model.zip"
    loaded = ppo_module.load_policy(path)
    full = PPO.load(path, device="cpu")
    for name, value in full.policy.state_dict().items():
        assert th.equal(loaded.policy.state_dict()[name], value), name
    assert ppo_module.policy_observation_space(path) == full.observation_space
    obs = {key: space.sample() for key, space in full.observation_space.spaces.items()}
    # PPO.load keeps PyTorch's default order; load_policy acts in the order the model was
    # trained in. The two orders sum in different orders on some CPUs (oneDNN picks other
    # kernels), so they agree to float precision, and exactly once PPO.load's is converted.
    assert loaded.channels_last is True
    plain = full.predict(obs, deterministic=True)[0]
    np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], plain, atol=1e-5)
    ppo_module.to_memory_format(full.policy, channels_last=True)
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], full.predict(obs, deterministic=True)[0]
    )
    with pytest.raises(RuntimeError, match="inference only"):
        loaded.save(tmp_path / "again.zip")
    # Any torch optimizer imports torch._dynamo (seconds in every process); acting needs none.
    code = (
        "import sys, agents.ppo as p; p.load_policy(sys.argv[1]); "
        "print('torch._dynamo' in sys.modules)"
    )
    shown = subprocess.run(
        [sys.executable, "-c", code, str(path)], cwd=ROOT, capture_output=True, text=True
    )
    assert shown.returncode == 0, shown.stderr
    assert shown.stdout.strip() == "False"
    bad = tmp_path / "broken.zip"
    bad.write_bytes(b"not a zip")
    for read in (ppo_module.load_policy, ppo_module.policy_observation_space):
        with pytest.raises(ValueError, match="broken.zip"):
            read(bad)


def test_init_from_starts_a_fresh_run_from_a_models_weights_and_statistics(
    tmp_path: Path, trained: tuple[Path, Any]
) -> None:
    source, _ = trained
    init = source / "final_model.zip"
    initial = ppo_module.load_policy(init)
    init_stats = ppo_module.load_vecnormalize(source / f"final_model{ppo_module.STATS_SUFFIX}")
    # A learning rate of 1e-12 leaves the weights where the run started them.
    run: dict[str, Any] = {"total_timesteps": 256, "eval_freq": 0, "checkpoint_freq": 0}
    tuned = train(
        tiny_config(tmp_path / "tuned", init_from=str(init), ppo={"learning_rate": 1e-12}, **run)
    )
    fresh = train(tiny_config(tmp_path / "fresh", ppo={"learning_rate": 1e-12}, **run))
    assert tuned.num_timesteps == 256  # the step count and schedules are the new run's
    start = initial.policy.state_dict()
    for name, value in tuned.policy.state_dict().items():
        np.testing.assert_allclose(value.numpy(), start[name].numpy(), atol=1e-6, err_msg=name)
    assert not all(
        np.allclose(v.numpy(), start[k].numpy()) for k, v in fresh.policy.state_dict().items()
    )
    # The statistics carry on from the model's: 256 steps (both envs) and 2 reset observations.
    stats_path = tmp_path / "tuned" / f"final_model{ppo_module.STATS_SUFFIX}"
    stats = ppo_module.load_vecnormalize(stats_path)
    for key in init_stats.keys:
        assert stats.count[key] == pytest.approx(init_stats.count[key] + 258)


def test_init_from_refuses_a_model_that_does_not_fit_before_writing_anything(
    tmp_path: Path, trained: tuple[Path, Any]
) -> None:
    init = str(trained[0] / "final_model.zip")
    out = tmp_path / "run"
    cases: list[tuple[dict[str, Any], str]] = [
        ({"init_from": str(tmp_path / "missing.zip")}, "no such model file"),
        ({"init_from": init, "action_repeat": 2}, "trained with action_repeat=1"),
        ({"init_from": init, "observation_keys": ["sonar", "local_map"]}, "observation_keys"),
    ]
    for overrides, message in cases:
        with pytest.raises(ConfigError, match=message):
            train(tiny_config(out, **overrides))
        assert not out.exists()
    with pytest.raises(ConfigError, match="init_from"):
        tiny_config(out, init_from=str(tmp_path / "model.pkl"))
    # {seed} names each seed's own model: --seeds fine-tunes the seeds of an earlier run.
    per_seed = tiny_config(out, init_from="runs/x/seed_{seed}/final_model.zip", seed=7)
    assert per_seed.init_from == "runs/x/seed_7/final_model.zip"
    with pytest.raises(ConfigError, match="net_arch"):
        train(tiny_config(out, init_from=init, ppo={"net_arch": [16]}, eval_freq=0))
    assert not (out / "checkpoints").exists()


def test_init_new_channels_starts_appended_image_channels_at_zero_weights(
    tmp_path: Path,
) -> None:
    """A model of two-channel ``ego_map`` images fine-tunes on three (``ego_map_frontier``):
    refused unless asked, then the first convolution is widened with zeros for the third
    channel and the run starts acting exactly as the model, whatever the new channel holds."""
    reward = {"explore": 1.0, "collision": -0.01, "time": 0.0}
    ego = {"observe_ego_map": True, "ego_map_size": 36, "reward": reward}
    run: dict[str, Any] = {
        "observation_keys": ["sonar", "odometry", "ego_map"],
        "total_timesteps": 256,
        "eval_freq": 0,
        "checkpoint_freq": 0,
    }
    base = train(tiny_config(tmp_path / "base", env_kwargs=ego, **run))
    init = str(tmp_path / "base" / "final_model.zip")
    wider = {**ego, "ego_map_frontier": True}
    refused = tmp_path / "refused"
    with pytest.raises(ConfigError, match="init_new_channels: true"):
        train(tiny_config(refused, env_kwargs=wider, init_from=init, **run))
    assert not refused.exists()
    # Images of another size are not channels appended: refused even when asked.
    with pytest.raises(ConfigError, match="must be the model's\\)"):
        train(
            tiny_config(
                refused,
                env_kwargs={**wider, "ego_map_size": 40},
                init_from=init,
                init_new_channels=True,
                **run,
            )
        )
    assert not refused.exists()
    tuned = train(
        tiny_config(
            tmp_path / "tuned",
            env_kwargs=wider,
            init_from=init,
            init_new_channels=True,
            ppo={"learning_rate": 1e-12},
            **run,
        )
    )
    assert tuned.observation_space["ego_map"].shape == (3, 36, 36)
    name = "features_extractor.extractors.ego_map.cnn.0.weight"
    before, after = base.policy.state_dict()[name], tuned.policy.state_dict()[name]
    assert before.shape[1] == 2 and after.shape[1] == 3
    np.testing.assert_allclose(after[:, :2].numpy(), before.numpy(), atol=1e-6)
    np.testing.assert_allclose(after[:, 2].numpy(), 0.0, atol=1e-6)
    rng = np.random.default_rng(0)
    for _ in range(5):
        obs = {k: s.sample() for k, s in tuned.observation_space.spaces.items()}
        obs["ego_map"][2] = rng.integers(0, 256, obs["ego_map"][2].shape, dtype=np.uint8)
        theirs = {**obs, "ego_map": obs["ego_map"][:2]}
        np.testing.assert_allclose(
            tuned.predict(obs, deterministic=True)[0],
            base.predict(theirs, deterministic=True)[0],
            atol=1e-4,
        )
    with pytest.raises(ConfigError, match="init_new_channels"):
        tiny_config(tmp_path / "x", init_new_channels="yes")


def test_sigterm_saves_a_checkpoint_and_the_run_resumes(tmp_path: Path) -> None:
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "agents.training",
        str(TINY),
        "--out",
        str(out),
        "--total-timesteps",
        "1000000",
        "--set",
        "eval_freq=0",
        "--set",
        "checkpoint_freq=0",
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
    # Wait for training to be under way: the first finished episode is logged as it ends.
    # (A hang guard only: starting torch takes long on a loaded machine.)
    deadline = 600.0
    start = time.monotonic()
    while not (out / "episodes.csv").exists() and time.monotonic() - start < deadline:
        assert proc.poll() is None, "training ended before it could be stopped"
        time.sleep(0.1)
    proc.terminate()
    assert proc.wait(timeout=600) == 143  # a hang guard: saving is slow on a loaded machine
    found = latest_checkpoint(out)
    assert found is not None and found[1] > 0
    steps = found[1]
    resumed = train(tiny_config(out, total_timesteps=steps + 256, eval_freq=0, checkpoint_freq=0))
    assert resumed.num_timesteps >= steps + 256


def test_sigterm_inside_an_env_step_lets_the_step_finish_then_saves(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Raising from the handler inside env code can surface from a numba kernel as
    # SystemError (and lose the checkpoint): the signal must wait for the step's end.
    real_step = OccGridEnv.step
    calls = {"started": 0, "finished": 0}

    def step(self: OccGridEnv, action: Any) -> Any:
        calls["started"] += 1
        if calls["started"] == 301:  # env 0 of the 151st vector step (two envs), 2nd rollout
            os.kill(os.getpid(), signal.SIGTERM)
        result = real_step(self, action)
        calls["finished"] += 1
        return result

    monkeypatch.setattr(OccGridEnv, "step", step)
    handler = signal.getsignal(signal.SIGTERM)
    out = tmp_path / "run"
    with pytest.raises(_Terminated):
        train(tiny_config(out, total_timesteps=100_000, eval_freq=0, checkpoint_freq=0))
    assert calls == {"started": 302, "finished": 302}  # both envs stepped, then it stopped
    found = latest_checkpoint(out)
    assert found is not None and found[1] == 302
    assert signal.getsignal(signal.SIGTERM) is handler


def test_sigterm_in_the_gradient_phase_stops_at_once_and_saves(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real_train = PPO.train
    reached = []

    def train_once(self: PPO) -> None:
        os.kill(os.getpid(), signal.SIGTERM)
        reached.append(True)  # not reached: the handler raises before the next line
        real_train(self)

    monkeypatch.setattr(PPO, "train", train_once)
    out = tmp_path / "run"
    with pytest.raises(_Terminated):
        train(tiny_config(out, total_timesteps=100_000, eval_freq=0, checkpoint_freq=0))
    assert reached == []
    found = latest_checkpoint(out)
    assert found is not None and found[1] == 256  # one rollout of 128 steps in two envs


# ----------------------------------------------------------------------------- config


def write_yaml(path: Path, text: str) -> Path:
    path.write_text(TINY.read_text() + text)
    return path


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ("learning_rat: 0.1\n", "learning_rat"),
        ("normalize: {norm_obs: true, norm_obs_keys: [sonar]}\n", "normalize.norm_obs_keys"),
        ("curriculum: [{until_timesteps: 10, env_kwarg: {}}]\n", "curriculum[0].env_kwarg"),
    ],
)
def test_unknown_key_fails_naming_it(tmp_path: Path, extra: str, key: str) -> None:
    path = write_yaml(tmp_path / "bad.yaml", extra)
    pattern = rf"unknown training config key {key};".replace("[", r"\[")
    with pytest.raises(ConfigError, match=pattern):
        load_train_config(path)


def test_training_config_errors_come_from_the_env_config_loader() -> None:
    """Unknown keys, wrong types and bools taken for numbers read as the env's errors do."""
    from occgrid_env.config import make_config

    with pytest.raises(ConfigError) as env_error:
        make_config(sonar={"nosie_std": 0.1})
    assert str(env_error.value).startswith(
        "unknown config key sonar.nosie_std; valid keys in sonar: cone_angle, dropout_prob,"
    )
    with pytest.raises(ConfigError) as train_error:
        load_train_config(overrides={"ppo": {"n_step": 64}})
    assert str(train_error.value).startswith(
        "unknown training config key ppo.n_step; valid keys in ppo: batch_size, clip_range,"
    )
    # The same sentence for a bool where a number belongs, in both configs.
    with pytest.raises(ConfigError) as env_error:
        make_config(reward={"time": True})
    assert str(env_error.value) == "reward.time=True is invalid: must be a finite number (got bool)"
    for overrides, message in [
        ({"ppo": {"learning_rate": True}}, "ppo.learning_rate=True is invalid: must be a number"),
        ({"seed": True}, "seed=True is invalid: must be an integer"),
        ({"progress_bar": 1}, "progress_bar=1 is invalid: must be true or false"),
        # Fields the training config checks nothing of: typed by their annotation.
        ({"ppo": {"ent_coef": "x"}}, "ppo.ent_coef='x' is invalid: must be a number (got str)"),
        ({"ppo": {"target_kl": "x"}}, "ppo.target_kl='x' is invalid: must be a number or null"),
        ({"curriculum": [{"env_kwargs": {}}]}, "curriculum[0]: missing key until_timesteps"),
        ({"curriculum": 3}, "curriculum=3 is invalid: must be a list of CurriculumStage"),
    ]:
        with pytest.raises(ConfigError) as train_error:
            load_train_config(overrides=overrides)
        assert str(train_error.value).startswith(message), (overrides, str(train_error.value))
    # A Path is kept as its string, as the env config's world.name is.
    assert load_train_config(overrides={"out_dir": Path("runs/x")}).out_dir == "runs/x"
    # Ints are floats where the field is a float, as in the env config.
    config = load_train_config(overrides={"ppo": {"learning_rate": 1, "target_kl": 1}})
    assert type(config.ppo.learning_rate) is float and type(config.ppo.target_kl) is float


def test_unknown_ppo_key_fails_before_training_and_keeps_checkpoints(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    train(tiny_config(out, total_timesteps=256, checkpoint_freq=0, eval_freq=0))
    before = digest(out / "checkpoints")
    config_before = (out / "config.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(TINY.read_text().replace("n_epochs: 2", "n_epochs: 2\n  n_step: 64"))
    assert main([str(bad), "--out", str(out)]) == 2
    assert "ppo.n_step" in capsys.readouterr().err
    assert digest(out / "checkpoints") == before
    assert (out / "config.yaml").read_text() == config_before


def test_bad_env_kwargs_and_observation_keys_fail_before_anything_is_written(
    tmp_path: Path,
) -> None:
    out = tmp_path / "never"
    with pytest.raises(ConfigError, match="reward.colision"):
        train(tiny_config(out, env_kwargs={"reward": {"colision": -1.0}}))
    with pytest.raises(ConfigError, match="observe_local_map"):
        train(tiny_config(out, env_kwargs={"observe_local_map": False}))
    with pytest.raises(ConfigError, match="no map image"):
        train(tiny_config(out, observation_keys=["sonar"]))
    with pytest.raises(ConfigError, match="batch_size"):
        tiny_config(out, ppo={"batch_size": 100})
    assert not out.exists()


def test_reward_and_world_parameters_come_from_the_yaml(tmp_path: Path) -> None:
    config = tiny_config(
        tmp_path,
        env_id="OccGrid-Random-v0",
        env_kwargs={
            "observe_local_map": True,
            "reward": {"collision": -0.5},
            "world": {"size": 0.75, "kind": "rooms"},
        },
        curriculum=[
            {"until_timesteps": 100, "env_kwargs": {"world": {"size": 0.6}}},
            {"until_timesteps": 200, "env_kwargs": {}},
        ],
    )
    from agents.training.train import make_vec_env

    for steps, size in ((0, 0.6), (150, 0.75)):
        _, kwargs, _ = config.stage_env_kwargs(steps)
        venv = make_vec_env(config, kwargs, n_envs=1, vec_env="dummy")
        cfg = venv.envs[0].unwrapped.config  # type: ignore[attr-defined]
        assert (cfg.world.size, cfg.world.kind, cfg.reward.collision) == (size, "rooms", -0.5)
        venv.close()


@pytest.mark.parametrize(
    "name", sorted(p.name for p in (ROOT / "configs").glob("ppo_*.yaml")), ids=str
)
def test_shipped_configs_load(name: str) -> None:
    from agents.training.train import validate

    validate(load_train_config(ROOT / "configs" / name))


# ---------------------------------------------------------------------------- explorer


def test_ppo_explorer_errors_name_the_path(tmp_path: Path, trained: tuple[Path, Any]) -> None:
    env = tiny_env()
    missing = tmp_path / "nope.zip"
    with pytest.raises(FileNotFoundError, match="nope.zip"):
        agents.make_explorer("ppo", env, path=missing)
    broken = tmp_path / "broken.zip"
    broken.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="broken.zip"):
        agents.make_explorer("ppo", env, path=broken)
    out, _ = trained
    lonely = tmp_path / "lonely.zip"
    lonely.write_bytes((out / "final_model.zip").read_bytes())
    with pytest.raises(FileNotFoundError, match="vecnormalize"):
        agents.make_explorer("ppo", env, path=lonely)
    with pytest.raises(ValueError, match="observe_local_map=True"):
        agents.make_explorer("ppo", gym.make("OccGrid-Tiny-v0"), path=out / "final_model.zip")
    needs = ppo_module.PPOExplorer.env_kwargs(path=out / "final_model.zip")
    assert needs == {"observe_local_map": True, "observe_map": False, "observe_ego_map": False}


def test_ppo_explorer_runs_an_episode_through_make_explorer(trained: tuple[Path, Any]) -> None:
    out, _ = trained
    env = tiny_env(max_episode_steps=50)
    explorer = agents.make_explorer(f"ppo:{out / 'best_model.zip'}", env)
    assert isinstance(explorer, ppo_module.PPOExplorer)
    assert set(explorer.observation_keys) == {"sonar", "odometry", "local_map"}
    explorer.reset(seed=0)
    obs, _ = env.reset(seed=0)
    done = False
    while not done:
        action = explorer.act(obs)
        assert action.shape == (2,) and action.dtype == np.float32
        assert np.all(np.abs(action) <= 1.0)
        obs, _, terminated, truncated, _ = env.step(action)
        done = terminated or truncated


@pytest.mark.skipif(not ppo_module.DEFAULT_POLICY.exists(), reason="no shipped policy yet")
def test_ppo_explorer_with_its_own_mapper_shows_the_policy_that_map_and_pose(
    trained: tuple[Path, Any],
) -> None:
    from occgrid_env.observations import map_observers

    model = trained[0] / "final_model.zip"
    env = tiny_env(max_episode_steps=60)
    with pytest.raises(ValueError, match="valid: scan_matching, correlative"):
        agents.make_explorer("ppo", env, path=model, mapper_kind="slam")
    explorer = agents.make_explorer("ppo", env, path=model, mapper_kind="correlative")
    assert isinstance(explorer, ppo_module.PPOExplorer)
    plain = agents.make_explorer("ppo", env, path=model)
    assert plain.own_map is None
    with pytest.raises(RuntimeError, match="reset"):
        explorer.act(env.reset(seed=3)[0])
    obs, _ = env.reset(seed=3)
    explorer.reset(seed=3)
    seen: list[dict[str, np.ndarray]] = []
    original = explorer.policy_observation

    def recording(observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        seen.append(observation)
        return original(observation)

    explorer.policy_observation = recording  # type: ignore[method-assign]
    for _ in range(40):
        given = obs
        obs, *_ = env.step(explorer.act(given))
    mapper = explorer.mapper
    assert mapper is not None and mapper.pose is not None and explorer.own_map is mapper.grid
    assert mapper.grid is not env.unwrapped.grid  # type: ignore[attr-defined]
    assert np.abs(mapper.grid.log_odds).sum() > 0  # it mapped what the sonar saw
    # The last decision saw the own map's crop around the corrected pose, and that pose.
    last = seen[-1]
    np.testing.assert_allclose(last["odometry"][:3], mapper.pose, atol=1e-6)
    np.testing.assert_array_equal(last["odometry"][3:], given["odometry"][3:])
    view = map_observers(env.unwrapped.config)["local_map"]  # type: ignore[attr-defined]
    np.testing.assert_array_equal(last["local_map"], view.observe(mapper.grid, mapper.pose))
    assert not np.array_equal(last["local_map"], given["local_map"])  # not the env's own
    assert len(seen) == 40  # tiny model: a decision per step, the map updated at each


def test_a_model_trained_to_act_on_its_own_map_keeps_one_by_default(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="explorer_mapper_kind='slam' is invalid.*'correlative'"):
        tiny_config(tmp_path / "bad", explorer_mapper_kind="slam")
    config = tiny_config(tmp_path / "own", explorer_mapper_kind="correlative", total_timesteps=256)
    train(config)
    model = tmp_path / "own" / "final_model.zip"
    env = tiny_env(max_episode_steps=60)
    explorer = agents.make_explorer("ppo", env, path=model)
    assert explorer.mapper_kind == "correlative"
    obs, _ = env.reset(seed=1)
    explorer.reset(seed=1)
    explorer.act(obs)
    assert explorer.own_map is not None and explorer.own_map is not env.unwrapped.grid  # type: ignore[attr-defined]
    # Asked for, the env's grid or another mapper still.
    assert agents.make_explorer("ppo", env, path=model, mapper_kind=None).mapper_kind is None
    graph = agents.make_explorer("ppo", env, path=model, mapper_kind="graph")
    assert graph.mapper_kind == "graph"
    # A model that names none (the tiny run of the fixture, an rl-zoo3 model): the env's grid.
    assert ppo_module.saved_mapper_kind(object()) is None


def test_own_map_observation_shows_what_the_explorer_shows_its_policy(
    trained: tuple[Path, Any],
) -> None:
    model = trained[0] / "final_model.zip"
    env = tiny_env(max_episode_steps=80)
    wrapped = ppo_module.OwnMapObservation(tiny_env(max_episode_steps=80))
    explorer = agents.make_explorer(
        "ppo", env, path=model, stall_recovery=False, mapper_kind="correlative"
    )
    seen: list[dict[str, np.ndarray]] = []
    original = explorer.policy_observation
    explorer.policy_observation = lambda o: (seen.append(o), original(o))[1]  # type: ignore[method-assign]
    obs, _ = env.reset(seed=5)
    explorer.reset(seed=5)
    mine, _ = wrapped.reset(seed=5)
    for _ in range(60):
        action = explorer.act(obs)
        for key in ("local_map", "odometry", "sonar"):
            np.testing.assert_array_equal(seen[-1][key], mine[key])
        obs, *_ = env.step(action)
        mine, *_ = wrapped.step(action)
    assert not np.array_equal(mine["local_map"], obs["local_map"])  # not the env's own crop
    with pytest.raises(ValueError, match="valid: scan_matching"):
        ppo_module.OwnMapObservation(tiny_env(), "slam")


def test_training_on_own_map_images_saves_the_mapper_the_policy_acts_on(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="vec_env='vector' is invalid.*own_map_observations"):
        tiny_config(tmp_path / "a", own_map_observations="correlative", vec_env="vector")
    with pytest.raises(ConfigError, match="explorer_mapper_kind='graph' is invalid"):
        tiny_config(
            tmp_path / "b", own_map_observations="correlative", explorer_mapper_kind="graph"
        )
    config = tiny_config(
        tmp_path / "own", own_map_observations="correlative", vec_env="auto", total_timesteps=256
    )
    model = train(config)
    assert model.mapper_kind == "correlative"  # type: ignore[attr-defined]
    venv = model.get_env()
    assert venv is not None
    from stable_baselines3.common.vec_env import DummyVecEnv

    assert isinstance(venv.unwrapped, DummyVecEnv)  # "auto" picks the single envs' path
    inner = venv.unwrapped.envs[0]
    while not isinstance(inner, ppo_module.OwnMapObservation):
        inner = inner.env  # type: ignore[attr-defined]
    assert inner.mapper is not None and inner.mapper.grid is not inner.unwrapped.grid  # type: ignore[attr-defined]
    explorer = agents.make_explorer("ppo", tiny_env(), path=tmp_path / "own" / "final_model.zip")
    assert explorer.mapper_kind == "correlative"


@pytest.mark.parametrize("mapper_kind", [None, "correlative"])
def test_skipping_the_images_a_policy_will_not_read_changes_no_action(
    mapper_kind: str | None,
) -> None:
    """The benchmark skips ``unused_observation_keys``: the held steps' images (all of them
    with an own map), and the shipped policy acts the same as with every image computed."""
    needs = ppo_module.PPOExplorer.env_kwargs()
    envs = [gym.make("OccGrid-Maze-v0", **needs) for _ in range(2)]
    explorers = [
        agents.make_explorer("ppo", env, stall_recovery=False, mapper_kind=mapper_kind)
        for env in envs
    ]
    observations = []
    for env, explorer in zip(envs, explorers, strict=True):
        observations.append(env.reset(seed=4)[0])
        explorer.reset(seed=4)
    skipped_steps = 0
    for _ in range(40):
        actions = [explorer.act(obs) for explorer, obs in zip(explorers, observations, strict=True)]
        np.testing.assert_array_equal(actions[0], actions[1])
        unused = explorers[0].unused_observation_keys()
        if unused:
            assert set(unused) == {"local_map", "ego_map"}
            envs[0].unwrapped.skip_next_observation(unused)  # type: ignore[attr-defined]
            skipped_steps += 1
        observations = [env.step(a)[0] for env, a in zip(envs, actions, strict=True)]
    # Three steps in four hold the action (action_repeat 4); with an own map, every step.
    assert skipped_steps == (40 if mapper_kind else 30)


def test_make_explorer_without_path_loads_the_shipped_policy() -> None:
    needs = ppo_module.PPOExplorer.env_kwargs()
    assert needs["observe_local_map"]
    env = gym.make("OccGrid-Random-v0", **needs)
    explorer = agents.make_explorer("ppo", env)
    assert isinstance(explorer, ppo_module.PPOExplorer)
    assert explorer.path == ppo_module.DEFAULT_POLICY
    obs, _ = env.reset(seed=0)
    first = explorer.act(obs)
    assert np.array_equal(first, explorer.act(obs))  # deterministic by default
    size = ppo_module.DEFAULT_POLICY.stat().st_size
    assert size < 5_000_000


@pytest.mark.parametrize("deterministic", [True, False])
def test_the_shorter_predict_path_gives_sb3s_actions(deterministic: bool) -> None:
    """The explorer's policy skips SB3's per-call checks; SB3's own predict agrees with it."""
    import torch as th

    env = gym.make("OccGrid-Maze-v0", **ppo_module.PPOExplorer.env_kwargs())
    explorer = agents.make_explorer("ppo", env, deterministic=deterministic, stall_recovery=False)
    assert isinstance(explorer, ppo_module.PPOExplorer)
    assert "_predict" in vars(explorer.model.policy)  # the shorter path is the one in use
    sb3 = ppo_module.load_policy(ppo_module.DEFAULT_POLICY)
    assert "_predict" not in vars(sb3.policy)
    obs, _ = env.reset(seed=1)
    seen, chosen = [], []
    for _ in range(40):
        seen.append(explorer.policy_observation(obs))
        th.manual_seed(len(seen))
        action, _ = explorer.model.predict(seen[-1], deterministic=deterministic)
        chosen.append(int(action))
        obs, *_ = env.step(explorer.wheel_actions[int(action)])  # type: ignore[index]
    for k, (policy_obs, action) in enumerate(zip(seen, chosen, strict=True)):
        th.manual_seed(k + 1)
        expected, _ = sb3.predict(policy_obs, deterministic=deterministic)
        assert int(expected) == action
    assert len(set(chosen)) > 1
    batch = {key: np.stack([o[key] for o in seen[:5]]) for key in seen[0]}
    np.testing.assert_array_equal(  # a batch of observations, as SB3 takes it
        explorer.model.predict(batch, deterministic=True)[0],
        sb3.predict(batch, deterministic=True)[0],
    )
    with pytest.raises(ValueError, match="shape"):  # a wrong shape still fails as in SB3
        explorer.model.predict({**seen[0], "sonar": np.zeros(5, np.float32)})


def test_env_and_agents_packages_stay_torch_free() -> None:
    code = "import sys, occgrid_env, agents, agents.base; assert 'torch' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


# ----------------------------------------------------------------------------- rl-zoo3


def _zoo_stack(env_id: str, zoo: dict[str, Any]) -> Any:
    """The wrapper stack rl-zoo3 2.9's create_envs builds from a conf entry, as read by
    agents.training.zoo."""
    from agents.training.zoo import conf_vec_env, read_stack

    venv = conf_vec_env(env_id, zoo)
    stack = read_stack(venv.envs[0])
    venv.close()
    return stack


def test_action_repeat_skips_observations_in_rl_zoo3s_own_stack() -> None:
    """rl-zoo3's dummy/subproc path: the env_wrapper list over SB3's Monitor over the env."""
    from agents.training.zoo import conf_vec_env

    zoo = yaml.safe_load((ROOT / "configs" / "rl_zoo3_ppo.yml").read_text())["OccGrid-Random-v0"]
    venv = conf_vec_env("OccGrid-Random-v0", zoo)
    env: Any = venv.envs[0]
    while not isinstance(env, ppo_module.ActionRepeat):
        env = env.env
    assert env.repeat > 1 and env._filters is not None  # the skipping path
    computed = []
    observe = env.unwrapped._observation

    def counting(*args: Any) -> dict:
        computed.append(1)
        return observe(*args)

    env.unwrapped._observation = counting
    venv.reset()
    for _ in range(5):
        venv.step(np.array([0]))
    assert len(computed) == 1 + 5  # the reset's, then one per decision
    venv.close()


@pytest.mark.parametrize(
    ("env_id", "name"),
    [("OccGrid-Random-v0", "ppo_random.yaml"), ("OccGrid-Tiny-v0", "ppo_tiny.yaml")],
)
def test_rl_zoo3_file_matches_the_train_configs(env_id: str, name: str) -> None:
    zoo = yaml.safe_load((ROOT / "configs" / "rl_zoo3_ppo.yml").read_text())[env_id]
    config = load_train_config(ROOT / "configs" / name)
    p = config.ppo
    assert zoo["policy"] == "MultiInputPolicy" and zoo["n_envs"] == config.n_envs
    assert zoo["n_timesteps"] == config.total_timesteps
    # What rl-zoo3 builds from the entry, read as the vector env reads it (the effective
    # episode length is the shortest TimeLimit in the stack, not the one named in the file).
    stack = _zoo_stack(env_id, zoo)
    assert stack.max_episode_steps == config.max_episode_steps
    assert stack.observation_keys == config.observation_keys
    assert stack.action_repeat == config.action_repeat
    assert stack.wheel_actions == config.wheel_actions
    kwargs = {
        k: v for k, v in stack.env_kwargs.items() if k not in ("default_world", "render_mode")
    }
    assert kwargs == dict(config.env_kwargs)
    wrappers = {
        k: v for w in zoo["env_wrapper"] for k, v in (w if isinstance(w, dict) else {w: {}}).items()
    }
    assert "agents.ppo.CoverageReward" not in wrappers  # the env's reward is that already
    assert tuple(wrappers["gymnasium.wrappers.FilterObservation"]["filter_keys"]) == (
        config.observation_keys
    )
    assert "gymnasium.wrappers.TimeLimit" not in wrappers  # over the Monitor: see the file
    repeat = wrappers.get("agents.ppo.ActionRepeat", {"repeat": 1})["repeat"]
    assert repeat == config.action_repeat
    wheels = wrappers.get("agents.ppo.DiscreteWheels", {"actions": None})["actions"]
    assert (wheels and tuple(tuple(pair) for pair in wheels)) == config.wheel_actions
    names = [next(iter(w)) if isinstance(w, dict) else w for w in zoo["env_wrapper"]]
    if wheels and repeat > 1:  # the repeat holds the chosen wheel speeds, as in EnvFactory
        assert names.index("agents.ppo.DiscreteWheels") < names.index("agents.ppo.ActionRepeat")
    lr = zoo["learning_rate"]
    if p.lr_schedule == "linear":
        assert lr.startswith("lin_") and float(lr[4:]) == p.learning_rate
    else:
        assert lr == p.learning_rate
    for key in ("n_steps", "batch_size", "n_epochs", "gamma"):
        assert zoo[key] == getattr(p, key), key
    for key in ("gae_lambda", "clip_range", "ent_coef", "vf_coef", "max_grad_norm"):
        assert zoo.get(key, getattr(PPOConfig(), key)) == getattr(p, key), key
    policy_kwargs = eval(zoo["policy_kwargs"], {"dict": dict})
    assert policy_kwargs["net_arch"] == list(p.net_arch)
    assert policy_kwargs.get("log_std_init", 0.0) == p.log_std_init
    assert policy_kwargs["features_extractor_kwargs"] == {"cnn_output_dim": p.cnn_output_dim}
    normalize = eval(zoo["normalize"], {"dict": dict})
    images = set(MAP_OBSERVATION_FLAGS)
    assert normalize["norm_obs_keys"] == [k for k in config.observation_keys if k not in images]
    assert normalize["norm_reward"] == config.normalize.norm_reward


def _readme_commands(after: str) -> list[list[str]]:
    """The commands of the first ```bash block after ``after`` in the README, as argv lists."""
    import shlex

    text = (ROOT / "README.md").read_text()
    block = text[text.index(after) :].split("```bash\n", 1)[1].split("```", 1)[0]
    return [shlex.split(line) for line in block.replace("\\\n", " ").splitlines() if line]


@pytest.mark.skipif(importlib.util.find_spec("rl_zoo3") is None, reason="rl_zoo3 not installed")
def test_readme_rl_zoo3_command_trains_evaluates_and_benchmarks(tmp_path: Path) -> None:
    """The README's rl-zoo3 command as written (with its evaluation env), then its model in
    occgrid-bench as the README says; only the budget and the output folder are added."""
    (cmd,) = _readme_commands("With rl-zoo3")
    assert cmd[:3] == ["python", "-m", "agents.training.zoo"] and "--eval-freq" not in cmd
    cmd = [sys.executable, *cmd[1:]]
    cmd += ["-n", "256", "--log-folder", str(tmp_path / "logs"), "--seed", "0"]
    cmd += ["--eval-episodes", "1", "--save-freq", "-1", "-params", "n_envs:2", "n_steps:64"]
    cmd += ["batch_size:64"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    run = subprocess.run(
        cmd, check=True, cwd=ROOT, env=env, timeout=600, capture_output=True, text=True
    )
    # Its rollouts came from the vector env (the training env's 2 robots, the evaluation's 1).
    assert "2 OccGrid-Random-v0 robots in OccGridVecEnv" in run.stdout, run.stdout
    assert "1 OccGrid-Random-v0 robots in OccGridVecEnv" in run.stdout
    assert "6000 steps per episode" in run.stdout
    (model,) = (tmp_path / "logs").rglob("OccGrid-Random-v0.zip")
    assert len(list(model.parent.glob("*.monitor.csv"))) == 2  # one per robot, as rl-zoo3's
    pickled = model.parent / "OccGrid-Random-v0" / "vecnormalize.pkl"
    assert pickled.is_file()
    wheels = [[1.0, 1.0], [0.5, 1.0], [1.0, 0.5], [-0.5, 0.5], [0.5, -0.5]]
    with pytest.raises(ValueError, match="not loaded"):
        agents.make_explorer("ppo", tiny_env(), path=model, wheel_actions=wheels)
    convert, bench = _readme_commands("rl-zoo3 saves its statistics as a pickle")
    logs = "logs/ppo/OccGrid-Random-v0_1/"
    assert convert[:4] == ["python", "-m", "agents.ppo", "convert"] and logs in convert[4]
    assert ppo_module.main(["convert", str(pickled)]) == 0
    assert bench[:2] == ["occgrid-bench", "run"]
    (spec,) = [a for a in bench if a.startswith("ppo:")]
    spec = spec.replace(logs, str(model.parent) + "/")
    from agents.bench.cli import main as bench_main

    out = tmp_path / "bench"
    argv = ["run", "--explorers", spec, "--worlds", "tiny", "--seeds", "1", "--max-sim-time", "3"]
    assert bench_main([*argv, "--jobs", "1", "--out", str(out), "--quiet", "--no-plots"]) == 0
    (record,) = json.loads((out / "results.json").read_text())
    assert record["explorer"] == spec and record["steps"] == 30


# ---------------------------------------------------------------------------- action repeat


def test_action_repeat_sums_rewards_and_cells_and_stops_at_the_episode_end() -> None:
    plain = tiny_env(max_episode_steps=10)
    held = ppo_module.ActionRepeat(tiny_env(max_episode_steps=10), repeat=4)
    plain.reset(seed=5)
    held.reset(seed=5)
    action = np.array([0.6, 0.4], dtype=np.float32)
    rewards, cells = [], []
    for _ in range(4):
        _, reward, *_, info = plain.step(action)
        rewards.append(reward)
        cells.append(info["new_cells"])
    _, reward, terminated, truncated, info = held.step(action)
    assert reward == pytest.approx(sum(rewards))
    assert (info["new_cells"], info["env_steps"]) == (sum(cells), 4)
    held.step(action)
    *_, truncated, info = held.step(action)  # steps 9 and 10: the time limit cuts it short
    assert truncated and info["env_steps"] == 2
    with pytest.raises(ValueError, match="action repeat"):
        ppo_module.ActionRepeat(tiny_env(), repeat=0)


@pytest.mark.parametrize("end", ["truncated", "terminated"])
def test_action_repeat_skips_the_held_steps_observations_and_returns_the_same_ones(
    end: str,
) -> None:
    """The env computes no observation on the held steps; the kept ones are unchanged.

    Seven steps per episode (truncated) or a low coverage target (terminated) end episodes
    on a held step, where the observation must be computed from the final state.
    """
    kwargs: dict = dict(observe_local_map=True, observe_ego_map=True, grid={"gamma": 0.95})
    if end == "truncated":
        kwargs["max_episode_steps"] = 7
    else:
        kwargs["coverage_target"] = 0.3

    def make() -> gym.Env:
        env = gym.make("OccGrid-Tiny-v0", **kwargs)
        kept = FilterObservation(env, ["sonar", "ego_map", "local_map"])
        return ppo_module.DiscreteWheels(kept, table)

    table = [(1.0, 1.0), (0.2, 1.0), (1.0, 0.2), (-1.0, 1.0)]
    plain, held = make(), ppo_module.ActionRepeat(make(), repeat=3)
    assert held._filters is not None  # the skipping path, not the fallback
    computed = []
    observe = held.env.unwrapped._observation

    def counting() -> dict:
        computed.append(1)
        return observe()

    held.env.unwrapped._observation = counting  # type: ignore[method-assign]
    rng = np.random.default_rng(0)
    ended_on_a_held_step = calls = 0
    for seed in range(3, 9):
        obs_plain, _ = plain.reset(seed=seed)
        obs_held, _ = held.reset(seed=seed)
        calls += 1
        done = False
        while not done:
            action = int(rng.integers(len(table)))
            for _ in range(3):
                obs_plain, _, terminated, truncated, _ = plain.step(action)
                done = terminated or truncated
                if done:
                    break
            obs_held, _, held_terminated, held_truncated, info = held.step(action)
            calls += 1
            assert (held_terminated, held_truncated) == (terminated, truncated)
            assert obs_held.keys() == obs_plain.keys()
            for key in obs_plain:
                np.testing.assert_array_equal(obs_held[key], obs_plain[key])
        assert truncated if end == "truncated" else terminated
        ended_on_a_held_step += info["env_steps"] < 3
    assert ended_on_a_held_step > 0
    # One observation per reset and per decision, none for the held steps in between.
    assert len(computed) == calls


def test_action_repeat_draws_the_own_maps_images_for_the_kept_steps_only(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Behind an OwnMapObservation the held steps update its mapper but draw no images.

    The observations equal those of the same stack stepped without the repeat's skipping,
    also where an episode ends on a held step (7 steps per episode, 3 per decision).
    """

    def make() -> gym.Env:
        env = gym.make(
            "OccGrid-Tiny-v0", observe_local_map=True, observe_ego_map=True, max_episode_steps=7
        )
        own = ppo_module.OwnMapObservation(env)
        kept = FilterObservation(own, ["sonar", "odometry", "ego_map", "local_map"])
        return ppo_module.DiscreteWheels(kept, table)

    table = [(1.0, 1.0), (0.2, 1.0), (1.0, 0.2), (-1.0, 1.0)]
    held, unskipped = (ppo_module.ActionRepeat(make(), repeat=3) for _ in range(2))
    assert isinstance(held._skipper, ppo_module.OwnMapObservation)
    assert held._filters is not None and len(held._filters) == 1
    unskipped._filters = None  # the fallback: every step's images drawn
    drawn: list[int] = []
    draw = ppo_module.own_map_observation

    def counting(*args: Any) -> dict[str, np.ndarray]:
        drawn.append(1)
        return draw(*args)

    monkeypatch.setattr(ppo_module, "own_map_observation", counting)
    rng = np.random.default_rng(1)
    ended_on_a_held_step = 0
    for seed in range(3):
        for env in (held, unskipped):
            env.reset(seed=seed)
        for _ in range(9):
            action = int(rng.integers(len(table)))
            before = len(drawn)
            a, *_, done_a, info = held.step(action)
            assert len(drawn) - before == 1  # the kept step's images only
            b, *_, done_b, _ = unskipped.step(action)
            for key in a:
                np.testing.assert_array_equal(a[key], b[key])
            assert done_a == done_b
            if done_a:
                ended_on_a_held_step += info["env_steps"] < 3
                break
    assert ended_on_a_held_step > 0
    with pytest.raises(RuntimeError, match="reset first"):
        ppo_module.OwnMapObservation(tiny_env()).observe()


def test_action_repeat_computes_every_observation_behind_an_unknown_wrapper() -> None:
    class Shift(gym.ObservationWrapper):
        def observation(self, obs: dict) -> dict:
            return obs

    held = ppo_module.ActionRepeat(Shift(tiny_env()), repeat=4)
    assert held._filters is None


def test_env_reward_pays_the_true_coverage_gained_not_belief_cells() -> None:
    # What the removed CoverageReward wrapper paid: training uses the env's reward as it is.
    env = gym.make("OccGrid-Random-v0", world={"size": 1.5})
    _, info = env.reset(seed=100)
    start = info["coverage"]
    total = 0.0
    for _ in range(300):  # straight into a wall: the estimated pose slides on through it
        _, reward, _, _, info = env.step(np.array([1.0, 1.0]))
        total += reward
    collisions = info["collisions"] * env.unwrapped.config.reward.collision  # type: ignore[attr-defined]
    assert total == pytest.approx(info["coverage"] - start + collisions)


def test_action_repeat_is_saved_and_the_explorer_holds_its_actions(tmp_path: Path) -> None:
    out = tmp_path / "run"
    train(tiny_config(out, total_timesteps=256, eval_freq=0, checkpoint_freq=0, action_repeat=3))
    env = tiny_env()
    explorer = agents.make_explorer("ppo", env, path=out / "final_model.zip")
    assert isinstance(explorer, ppo_module.PPOExplorer) and explorer.action_repeat == 3
    obs, _ = env.reset(seed=0)
    explorer.reset(seed=0)
    calls: list[int] = []
    original = explorer.model.predict

    def counting_predict(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        return original(*args, **kwargs)

    explorer.model.predict = counting_predict  # type: ignore[method-assign]
    for _ in range(7):
        obs, *_ = env.step(explorer.act(obs))
    assert len(calls) == 3  # decisions at calls 1, 4 and 7


def test_discrete_wheels_maps_each_choice_to_its_wheel_speeds() -> None:
    table = [[1.0, 1.0], [-0.5, 0.5], [0.5, -0.5]]
    env = ppo_module.DiscreteWheels(tiny_env(), table)
    assert env.action_space == gym.spaces.Discrete(3)
    np.testing.assert_array_equal(env.action(1), np.array([-0.5, 0.5], np.float32))
    env.reset(seed=0)
    _, _, _, _, info = env.step(0)
    assert info["true_pose"][0] != pytest.approx(env.unwrapped.world.start_pose[0], abs=1e-4)
    with pytest.raises(ValueError, match=r"in \[0, 3\)"):
        env.action(3)
    for bad in ([[1.0, 1.0]], [[1.0, 2.0], [0.0, 0.0]], [[1.0], [0.0, 0.0]], "ab"):
        with pytest.raises(ValueError, match="wheel actions"):
            ppo_module.DiscreteWheels(tiny_env(), bad)


def test_discrete_policy_trains_saves_its_table_and_drives_through_the_explorer(
    tmp_path: Path,
) -> None:
    table = [[1.0, 1.0], [0.5, 1.0], [1.0, 0.5], [-0.5, 0.5], [0.5, -0.5]]
    out = tmp_path / "run"
    with pytest.raises(ConfigError, match="wheel_actions"):
        tiny_config(out, wheel_actions=[[1.0, 3.0], [0.0, 0.0]])
    model = train(
        tiny_config(out, total_timesteps=256, eval_freq=0, checkpoint_freq=0, wheel_actions=table)
    )
    assert model.action_space == gym.spaces.Discrete(5)
    env = tiny_env()
    explorer = agents.make_explorer("ppo", env, path=out / "final_model.zip")
    assert isinstance(explorer, ppo_module.PPOExplorer)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        action = explorer.act(obs)
        assert action.dtype == np.float32 and action.shape == (2,)
        assert any(np.array_equal(action, np.array(row, np.float32)) for row in table)
        obs, *_ = env.step(action)
    with pytest.raises(ValueError, match="wheel_actions lists 2"):
        agents.make_explorer(
            "ppo", env, path=out / "final_model.zip", wheel_actions=[[1, 1], [0, 0]]
        )


@pytest.mark.parametrize("recovery", [True, False])
def test_stall_recovery_samples_for_a_while_when_the_robot_stays_put(
    trained: tuple[Path, Any], recovery: bool
) -> None:
    out, _ = trained
    env = tiny_env()
    explorer = agents.make_explorer(
        "ppo", env, path=out / "final_model.zip", stall_recovery=recovery
    )
    assert isinstance(explorer, ppo_module.PPOExplorer)
    modes: list[bool] = []

    def stand_still_when_deterministic(obs: Any, deterministic: bool = False) -> Any:
        modes.append(deterministic)
        return np.zeros(2, np.float32) if deterministic else np.ones(2, np.float32), None

    explorer.model.predict = stand_still_when_deterministic  # type: ignore[method-assign]
    obs, _ = env.reset(seed=0)
    explorer.reset(seed=0)
    stall = round(ppo_module.STALL_TIME_S / 0.1)  # decisions (tiny config: no action repeat)
    recover = round(ppo_module.RECOVERY_TIME_S / 0.1)
    for _ in range(stall + recover + 5):
        obs, *_ = env.step(explorer.act(obs))
    if recovery:
        # Deterministic until the window of standing still is full, then sampled (driving
        # ahead here) for the recovery time, then deterministic again.
        assert modes[: stall - 1] == [True] * (stall - 1)
        assert modes[stall - 1 : stall - 1 + recover] == [False] * recover
        assert all(modes[stall - 1 + recover :]) and explorer.recoveries == 1
    else:
        assert all(modes) and explorer.recoveries == 0


# ------------------------------------------------------------------ faults a user hits


def test_killed_run_keeps_every_finished_episode_row(tmp_path: Path) -> None:
    """Each finished episode is on disk when the next step starts (SIGKILL runs no handler)."""
    from agents.training.train import InfoLoggerCallback

    csv_path = tmp_path / "episodes.csv"
    logger = InfoLoggerCallback(csv_path)
    logger._new_cells = np.zeros(2)
    logger._env_steps = np.zeros(2)

    class Sink:
        def record_mean(self, *args: Any) -> None:
            pass

    logger.model = SimpleNamespace(logger=Sink())  # type: ignore[assignment]
    logger.num_timesteps = 10
    info = {"episode": {"r": 1.0, "l": 5}, "coverage": 0.5, "new_cells": 3, "collisions": 0}
    logger.locals = {"infos": [info, {}], "dones": np.array([True, False])}
    logger._on_step()
    rows = csv_path.read_text().splitlines()
    assert rows[0].startswith("timesteps,") and rows[1].startswith("10,0,1.0,5,")


def test_resume_falls_back_past_a_truncated_checkpoint(tmp_path: Path) -> None:
    out = tmp_path / "run"
    config = tiny_config(out, total_timesteps=512, eval_freq=0, checkpoint_freq=256)
    train(config)
    checkpoints = out / "checkpoints"
    assert latest_checkpoint(out) == (checkpoints / "ppo_512_steps.zip", 512)
    latest = checkpoints / "ppo_512_steps.zip"
    latest.write_bytes(latest.read_bytes()[:200])  # cut short by a kill while saving
    more = tiny_config(out, total_timesteps=768, eval_freq=0, checkpoint_freq=256)
    with pytest.warns(RuntimeWarning, match="ppo_512_steps.zip cannot be loaded"):
        model = train(more)
    assert model.num_timesteps == 768
    rows = (out / "episodes.csv").read_text().splitlines()[1:]
    assert all(int(r.split(",")[0]) <= 768 for r in rows)


def test_a_pickled_statistics_file_is_never_unpickled(
    tmp_path: Path, trained: tuple[Path, Any]
) -> None:
    """A crafted ``*_vecnormalize.pkl`` beside a model runs no code: it is refused."""
    import pickle

    out, _ = trained
    marker = tmp_path / "pwned"

    class Exploit:
        def __reduce__(self) -> tuple[Any, ...]:
            return (Path.touch, (marker,))

    model = tmp_path / "model.zip"
    model.write_bytes((out / "final_model.zip").read_bytes())
    (tmp_path / "model_vecnormalize.pkl").write_bytes(pickle.dumps(Exploit()))
    with pytest.raises(ValueError, match="not loaded"):
        agents.make_explorer("ppo", tiny_env(), path=model)
    with pytest.raises(ValueError, match="pickle"):
        ppo_module.load_vecnormalize(tmp_path / "model_vecnormalize.pkl")
    assert not marker.exists()


def test_statistics_arrays_normalise_as_vecnormalize_did(trained: tuple[Path, Any]) -> None:
    _, model = trained
    venv = model.get_vec_normalize_env()
    stats = ppo_module.NormalizeStats.from_vecnormalize(venv)
    env = tiny_env()
    obs, _ = env.reset(seed=5)
    for _ in range(5):
        keys = ("sonar", "odometry", "local_map")
        expected = venv.normalize_obs({k: obs[k] for k in keys})
        got = stats.normalize_obs({k: obs[k] for k in keys})
        for k in keys:
            np.testing.assert_allclose(got[k], expected[k], rtol=1e-6, atol=1e-6)
        obs, *_ = env.step(env.action_space.sample())


def test_shipped_policy_loads_from_plain_arrays() -> None:
    policies = ROOT / "agents" / "policies"
    assert (policies / "ppo_random_vecnormalize.npz").is_file()
    assert not list(policies.glob("*.pkl"))
    env = gym.make(
        "OccGrid-Maze-v0", observe_local_map=True, observe_ego_map=True, disable_env_checker=True
    )
    explorer = agents.make_explorer("ppo", env)
    obs, _ = env.reset(seed=0)
    assert explorer.act(obs).shape == (2,)


def test_the_gamma995_policy_acts_deterministically_on_its_own_map_by_default() -> None:
    """``agents/policies/ppo_gamma995.zip`` (the longer-horizon fine-tune) saves its own-map
    training: the explorer keeps a correlative own map for it unless told otherwise."""
    from agents.scan_matching import CorrelativeMapper

    path = ROOT / "agents" / "policies" / "ppo_gamma995.zip"
    assert (path.parent / "ppo_gamma995_vecnormalize.npz").is_file()
    env = gym.make("OccGrid-Maze-v0", **ppo_module.PPOExplorer.env_kwargs(path=path))

    def drive() -> np.ndarray:
        explorer: Any = agents.make_explorer("ppo", env, path=path, stall_recovery=False)
        assert explorer.model.gamma == pytest.approx(0.995)
        obs, _ = env.reset(seed=0)
        explorer.reset(seed=0)
        actions = [explorer.act(obs)]
        assert isinstance(explorer.mapper, CorrelativeMapper)
        for _ in range(12):
            obs, *_ = env.step(actions[-1])
            actions.append(explorer.act(obs))
        return np.array(actions)

    np.testing.assert_array_equal(drive(), drive())
    assert load_train_config(path.with_suffix(".yaml")).own_map_observations == "correlative"


@pytest.mark.parametrize("channels", [2, 3])
def test_env_kwargs_ask_for_the_frontier_channel_a_policy_was_trained_with(
    monkeypatch: pytest.MonkeyPatch, channels: int
) -> None:
    space = gym.spaces.Dict(
        {
            "sonar": gym.spaces.Box(0, 1, (24,), np.float32),
            "ego_map": gym.spaces.Box(0, 255, (channels, 64, 64), np.uint8),
        }
    )
    monkeypatch.setattr(ppo_module, "policy_observation_space", lambda path: space)
    needs = ppo_module.PPOExplorer.env_kwargs(path="any.zip")
    assert needs == {
        "observe_map": False,
        "observe_local_map": False,
        "observe_ego_map": True,
        "ego_map_frontier": channels == 3,
    }
    env = gym.make("OccGrid-Maze-v0", **needs)
    assert env.observation_space["ego_map"].shape == (channels, 64, 64)
