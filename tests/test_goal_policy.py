"""The learned choice of frontier: its training env, its explorer, its training config."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from agents.frontier import FrontierExplorer
from agents.goal_policy import (
    CANDIDATES,
    FEATURE_SETS,
    FEATURES,
    GLOBAL_FEATURES,
    KEY,
    OBSERVATION_SIZE,
    CommittedFrontierExplorer,
    FrontierChoiceEnv,
    GoalPolicyExplorer,
    PendingChoice,
    observation_size,
    unsensed_fraction,
)
from agents.training.config import load_train_config
from agents.training.envs import validate
from occgrid_env.config import ConfigError

ROOT = Path(__file__).resolve().parents[1]
WORLD = {"kind": "mixed", "size": 1.0, "corridor_width": 0.15, "clutter": 0.3}


def choice_env(**kwargs: Any) -> FrontierChoiceEnv:
    return FrontierChoiceEnv(world=WORLD, episode_steps=kwargs.pop("episode_steps", 600), **kwargs)


def explorer_seed(seed: int) -> int:
    """The seed FrontierChoiceEnv gives its explorer at the first reset with ``seed``."""
    rng, _ = gym.utils.seeding.np_random(seed)
    return int(rng.integers(2**31))


def frontier_run(seed: int, steps: int, keep_goals: str) -> tuple[list[np.ndarray], float]:
    """The frontier explorer (or, keeping its goals until reached, the committed one) on its
    own in the env FrontierChoiceEnv wraps: its true poses and final coverage."""
    env = gym.make("OccGrid-Random-v0", world=WORLD, max_episode_steps=steps)
    if keep_goals == "until_reached":
        explorer: FrontierExplorer = CommittedFrontierExplorer(env)
    else:
        explorer = FrontierExplorer(env)
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    explorer.reset(seed=explorer_seed(seed))
    poses = [np.asarray(info["true_pose"])]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(explorer.act(obs))
        poses.append(np.asarray(info["true_pose"]))
        done = terminated or truncated
    env.close()
    return poses, float(info["coverage"])


@pytest.mark.parametrize("keep_goals", ["never", "until_reached", "unless_cheaper"])
def test_always_choosing_the_cheapest_group_replays_the_frontier_explorer(
    keep_goals: str,
) -> None:
    """Action 0 at every replan is the frontier explorer (kept until reached, the committed
    explorer): the cheapest group may always replace a kept one."""
    expected, coverage = frontier_run(seed=5, steps=400, keep_goals=keep_goals)
    env = choice_env(episode_steps=400, keep_goals=keep_goals)
    obs, info = env.reset(seed=5)
    at = [0]  # control steps done before each choice
    poses = [np.asarray(info["true_pose"])]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(0)
        at.append(at[-1] + info["env_steps"])
        poses.append(np.asarray(info["true_pose"]))
        done = terminated or truncated
    env.close()
    assert at[-1] == len(expected) - 1
    # every replan is a choice, or fewer
    assert len(at) > (10 if keep_goals == "until_reached" else 40)
    # After every choice's control steps the robot stands where the explorer's does.
    for step, pose in zip(at, poses, strict=True):
        assert np.array_equal(pose, expected[step])
    assert info["coverage"] == coverage


def choice_episode(
    actions: np.ndarray, seed: int, **kwargs: Any
) -> tuple[list[np.ndarray], list[float], list[int]]:
    """A 300-step episode of the choice env (``kwargs`` for it) taking ``actions`` in turn:
    the observations, rewards and control steps of each choice."""
    env = choice_env(episode_steps=300, **kwargs)
    obs, _ = env.reset(seed=seed)
    seen, rewards, lengths = [obs[KEY]], [], []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(int(a))
        seen.append(obs[KEY])
        rewards.append(reward)
        lengths.append(info["env_steps"])
        if terminated or truncated:
            break
    env.close()
    return seen, rewards, lengths


def test_choices_reward_and_replay() -> None:
    actions = np.random.default_rng(0).integers(CANDIDATES, size=400)
    first = choice_episode(actions, seed=3, keep_goals=False)
    again = choice_episode(actions, seed=3, keep_goals=False)
    assert all(np.array_equal(a, b) for a, b in zip(first[0], again[0], strict=True))
    assert first[1] == again[1] and first[2] == again[2]
    features = first[0][0]
    assert features.shape == (OBSERVATION_SIZE,) and features.dtype == np.float32
    assert features[0] == 1.0  # the cheapest group is always there to choose
    # A choice is driven until the next replan, at most replan_interval control steps...
    assert sum(first[2]) == 300 and max(first[2]) <= 10 and min(first[2]) >= 1
    # ... or, kept, over several replans until it is reached or gone.
    kept = choice_episode(actions, seed=3, keep_goals=True)
    assert sum(kept[2]) == 300 and len(kept[2]) < 300 / 10
    # The reward is the env's summed over those steps: coverage gained, minus contacts.
    assert sum(first[1]) > 0.1


def test_a_kept_group_is_replaced_only_by_one_no_dearer() -> None:
    """``unless_cheaper``: every choice heads for a group no dearer than the kept one (or
    the kept one itself), and a dearer choice is refused; with ``never`` it is taken."""

    def headed(keep_goals: str) -> tuple[list[tuple[float, float | None, bool]], int]:
        env = choice_env(episode_steps=300, keep_goals=keep_goals)
        explorer = env.explorer
        seen: list[tuple[float, float | None, bool]] = []
        goals: list[tuple[int, int] | None] = []
        make_choice, head_for = explorer.make_choice, explorer.head_for
        went: list[int] = []

        def spy(choice: PendingChoice, action: int) -> None:
            make_choice(choice, action)
            goals.append(explorer.goal)
            cost = choice.groups.cost
            kept = None if choice.kept is None else float(cost[choice.kept])
            seen.append((float(cost[went[-1]]), kept, went[-1] == choice.labels[action]))

        def heading(groups: Any, label: int) -> None:
            went.append(label)
            head_for(groups, label)

        explorer.make_choice = spy  # type: ignore[method-assign]
        explorer.head_for = heading  # type: ignore[method-assign]
        env.reset(seed=3)
        done = False
        actions = iter(np.random.default_rng(1).integers(CANDIDATES, size=400))
        while not done:
            *_, terminated, truncated, _ = env.step(next(actions))
            done = terminated or truncated
        env.close()
        # Goals changed by more than the blacklist radius (new goals, not the kept one again).
        moved = [
            a is None or b is None or math.hypot(a[0] - b[0], a[1] - b[1]) > 4
            for a, b in zip(goals, goals[1:], strict=False)
        ]
        return seen, sum(moved)

    kept, kept_changes = headed("unless_cheaper")
    assert all(k is None or c <= k for c, k, _ in kept)
    assert sum(k is not None for _, k, _ in kept) > 10  # most choices had a group to keep
    assert not all(taken for *_, taken in kept)  # some were refused
    free, free_changes = headed("never")
    assert all(taken for *_, taken in free)
    assert kept_changes < free_changes


def test_an_unknown_keep_mode_is_refused() -> None:
    with pytest.raises(ValueError, match="keep_goals must be one of 'never'"):
        choice_env(keep_goals="sometimes")


@pytest.mark.parametrize(
    ("settings", "error", "match"),
    [
        ({"replan_periods": 3}, TypeError, "unknown setting.*replan_periods.*valid: "),
        ({"keep_goals": "sometimes"}, ValueError, "keep_goals must be one of"),
    ],
)
def test_a_bad_setting_of_the_goal_policy_fails_before_any_model_is_read(
    settings: dict[str, object], error: type[Exception], match: str, tmp_path: Path
) -> None:
    """The settings are checked first: with no model at the path the error is still
    the setting's, not a missing file's."""
    with pytest.raises(error, match=match):
        GoalPolicyExplorer(gym.make("OccGrid-Tiny-v0"), path=tmp_path / "none.zip", **settings)


def test_the_unsensed_fraction_of_a_disc() -> None:
    explored = np.zeros((40, 40), dtype=bool)
    assert unsensed_fraction(explored, 20, 20, 5.0) == 1.0
    explored[:, :21] = True  # the left half and the centre column
    half = unsensed_fraction(explored, 20, 20, 5.0)
    assert 0.4 < half < 0.5
    explored[:] = True
    assert unsensed_fraction(explored, 20, 20, 5.0) == 0.0
    # Beyond the grid is unsensed: a disc at the corner is mostly outside (3 quadrants).
    assert unsensed_fraction(explored, 0, 0, 5.0) > 0.6


def test_the_gain_features_add_to_the_rule_features_and_change_nothing_else() -> None:
    """With ``features="gain"`` each candidate has two numbers more; the rule's numbers, the
    choices and the drive are those of ``"rule"``."""
    actions = np.random.default_rng(2).integers(CANDIDATES, size=200)

    for features in FEATURE_SETS:
        env = choice_env(features=features)
        assert env.observation_space[KEY].shape == (observation_size(features),)
        env.close()
    rule = choice_episode(actions, seed=4, features="rule")
    gain = choice_episode(actions, seed=4, features="gain")
    assert rule[1] == gain[1] and rule[2] == gain[2]
    per = FEATURE_SETS["gain"]
    extra = []
    for a, b in zip(rule[0], gain[0], strict=True):
        assert b.shape == (observation_size("gain"),)
        for i in range(CANDIDATES):
            assert np.array_equal(
                a[i * FEATURES : (i + 1) * FEATURES], b[i * per : i * per + FEATURES]
            )
            extra.append(b[i * per + FEATURES : (i + 1) * per][None])
        assert np.array_equal(a[-GLOBAL_FEATURES:], b[-GLOBAL_FEATURES:])
    values = np.concatenate(extra)
    assert values.min() >= 0.0 and values.max() <= 1.0
    assert np.unique(values[:, 0]).size > 5 and np.unique(values[:, 1]).size > 5  # they vary
    with pytest.raises(ValueError, match="features must be one of 'rule', 'gain'"):
        choice_env(features="all")


def test_a_bad_action_or_a_step_before_reset_is_refused() -> None:
    env = choice_env()
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be in 0..3"):
        env.step(CANDIDATES)
    env.close()


@pytest.fixture(scope="module")
def untrained_policy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A PPO model of the right spaces (untrained), saved without VecNormalize."""
    from stable_baselines3 import PPO

    env = choice_env()
    model = PPO("MultiInputPolicy", env, n_steps=8, batch_size=8, seed=0, device="cpu")
    path = tmp_path_factory.mktemp("goal") / "policy.zip"
    model.save(path)
    env.close()
    return path


def test_the_explorer_acts_with_a_policy_and_refuses_a_wheel_policy(
    untrained_policy: Path,
) -> None:
    env = gym.make("OccGrid-Tiny-v0")
    explorer = GoalPolicyExplorer(env, path=untrained_policy, vecnormalize_path=False)
    obs, _ = env.reset(seed=1)
    explorer.reset(seed=1)
    for _ in range(60):
        obs, *_ = env.step(explorer.act(obs))
    # Every choice the policy made is counted, and made when a goal was done with.
    assert explorer.choices.sum() == explorer.decisions >= 1
    assert explorer.features == "rule"
    from stable_baselines3 import PPO  # a model of the "gain" features is read as one

    gain_env = choice_env(features="gain")
    gain_path = untrained_policy.with_name("gain.zip")
    PPO("MultiInputPolicy", gain_env, n_steps=8, batch_size=8, seed=0).save(gain_path)
    gain_env.close()
    gained = GoalPolicyExplorer(env, path=gain_path, vecnormalize_path=False)
    obs, _ = env.reset(seed=1)
    gained.reset(seed=1)
    for _ in range(60):
        obs, *_ = env.step(gained.act(obs))
    assert gained.features == "gain" and gained.decisions >= 1
    env.close()
    shipped_wheel_policy = ROOT / "agents" / "policies" / "ppo_random.zip"
    with pytest.raises(ValueError, match="not trained on FrontierChoice-v0"):
        GoalPolicyExplorer(gym.make("OccGrid-Tiny-v0"), path=shipped_wheel_policy)
    with pytest.raises(FileNotFoundError, match="VecNormalize"):
        GoalPolicyExplorer(gym.make("OccGrid-Tiny-v0"), path=untrained_policy)


def test_the_explorer_choosing_the_cheapest_group_is_the_committed_explorer(
    untrained_policy: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(GoalPolicyExplorer, "decide", lambda self, features: 0)
    runs = []
    for cls in (CommittedFrontierExplorer, GoalPolicyExplorer):  # both keeping their goals
        env = gym.make("OccGrid-Tiny-v0", max_episode_steps=300)
        kwargs = (
            {"path": untrained_policy, "vecnormalize_path": False, "keep_goals": True}
            if cls is GoalPolicyExplorer
            else {}
        )
        explorer = cls(env, **kwargs)
        obs, info = env.reset(seed=2)
        explorer.reset(seed=2)
        poses = []
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(explorer.act(obs))
            poses.append(info["true_pose"])
            done = terminated or truncated
        runs.append(np.array(poses))
        env.close()
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize(
    "name", ["ppo_goal.yaml", "ppo_goal_keep.yaml", "ppo_goal_cheaper.yaml", "ppo_goal_gain.yaml"]
)
def test_the_training_configs_validate(name: str) -> None:
    config = load_train_config(ROOT / "configs" / name, {})
    space = validate(config)
    assert tuple(space.spaces) == (KEY,)


def test_a_bad_module_fails() -> None:
    bad = load_train_config(
        ROOT / "configs" / "ppo_goal.yaml", {"env_id": "agents.no_such_module:FrontierChoice-v0"}
    )
    with pytest.raises(ConfigError, match="cannot import agents.no_such_module"):
        validate(bad)


def test_a_choice_is_kept_until_its_goal_is_reached_or_gone(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A chooser that alternates every time it is asked cannot make the robot alternate: it
    is asked only when the goal is reached or its group is gone, far fewer times than the
    frontier explorer replans."""
    asked: list[int] = []

    def alternate(self: CommittedFrontierExplorer, features: np.ndarray) -> int:
        asked.append(len(asked) % 2)
        return asked[-1]

    monkeypatch.setattr(CommittedFrontierExplorer, "decide", alternate)
    env = gym.make("OccGrid-Maze-v0", max_episode_steps=600)
    explorer = CommittedFrontierExplorer(env)
    obs, _ = env.reset(seed=0)
    explorer.reset(seed=0)
    goals = []
    for _ in range(600):
        obs, *_ = env.step(explorer.act(obs))
        goals.append(explorer.goal)
    env.close()
    replans = 600 // explorer.config.replan_interval
    assert explorer.decisions == len(asked) and 0 < explorer.decisions < replans / 2
    # The robot went somewhere: the goals it drove to lie well apart.
    cells = np.array([g for g in goals if g is not None])
    assert np.ptp(cells, axis=0).max() * explorer.belief.resolution > 0.3


def test_a_reached_goal_asks_for_a_new_choice() -> None:
    env = gym.make("OccGrid-Tiny-v0")
    explorer = CommittedFrontierExplorer(env)
    obs, _ = env.reset(seed=0)
    explorer.reset(seed=0)
    obs, *_ = env.step(explorer.act(obs))
    pose = explorer.pose
    goal = explorer.goal
    assert pose is not None and goal is not None
    groups = explorer.frontier_groups(pose)
    assert groups is not None
    assert explorer.kept_group(groups, pose, goal) is not None  # its group is still there
    here = explorer.belief.world_to_cell(float(pose[0]), float(pose[1]))
    assert explorer.kept_group(groups, pose, here) is None  # reached: choose again
    env.close()
