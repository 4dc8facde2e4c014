"""A learned choice of where to go: a PPO policy picks the frontier, a planner drives there.

The split of Active Neural SLAM (Chaplot et al., ICLR 2020) and of learned frontier selection
(Niroui et al., 2019): a learned *global* policy chooses a long-term goal on the robot's own
map and a classical planner reaches it. Here the planner is the frontier explorer's
(:class:`agents.frontier.FrontierExplorer`: Dijkstra over the own correlative map, the sonar
steering, the blacklist and the looking-again when no frontier is in reach); what is learned
is the choice among the frontier groups that the frontier explorer would score with
explore_lite's rule. At every replan (each ``replan_interval`` control steps, 1 s by default,
and whenever the goal is reached) the policy sees the :data:`CANDIDATES` cheapest groups by
that rule, each as :data:`FEATURES` numbers (:func:`candidate_features`; with
``features="gain"`` two more that the rule does not weigh, :data:`FEATURE_SETS`), and picks
one.
Choosing the first every time is the frontier explorer itself, so the policy learns when to
depart from the hand-made rule; it never sees the true map or pose.

- :class:`GoalPolicyExplorer` (``ppo_goal``) acts with a trained policy, deterministically.
- :class:`FrontierChoiceEnv` (gym id ``agents.goal_policy:FrontierChoice-v0``) is the env it
  is trained in: one step is one choice, run until the next choice is due, its reward the
  inner env's reward summed over the control steps in between (the explore term sums to the
  coverage). ``occgrid-train configs/ppo_goal.yaml`` trains it like any other config.
- ``keep_goals`` says when a chosen group is let go (:data:`KEEP_MODES`). A deterministic
  choice made afresh every second can alternate between two groups for good; with
  ``"until_reached"`` (or True) a choice is due only when the goal is reached or its group
  gone (:class:`CommittedFrontierExplorer`, ``frontier_committed`` with explore_lite's
  choice); with ``"unless_cheaper"`` a choice is made at every replan but replaces the kept
  group only by one that explore_lite's rule scores no dearer (so choosing the cheapest is
  still the frontier explorer, and a switch back to a group left for a cheaper one needs that
  group to have become the cheaper of the two again). docs/ppo.md has what each does.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from agents.frontier import FrontierExplorer, FrontierGroups, frontier_config

__all__ = [
    "CANDIDATES",
    "CommittedFrontierExplorer",
    "FEATURES",
    "FEATURE_SETS",
    "FrontierChoiceEnv",
    "GoalPolicyExplorer",
    "PendingChoice",
    "candidate_features",
    "observation_size",
    "unsensed_fraction",
]

#: The frontier groups a choice is among (the cheapest by explore_lite's rule).
CANDIDATES = 4
#: Numbers per candidate: valid, path length (m), size (m), straight distance (m), cos and
#: sin of its bearing from the heading, its cost above the cheapest's, and how far its goal
#: cell is from the goal being driven to (m, at most 1; 1 without one).
FEATURES = 8
#: Numbers about the whole map: the number of candidate groups / 10, the explored area (m^2).
GLOBAL_FEATURES = 2
#: What a candidate is described by: ``"rule"``, the :data:`FEATURES` numbers above (what
#: explore_lite's rule is made of); ``"gain"``, those and two more that the rule does not
#: weigh: the unsensed fraction of the disc of :data:`GAIN_RADIUS` around its goal cell (what
#: going there may still show, a next-best-view planner's information gain) and how far its
#: goal cell is from the nearest other group's (m, at most 1: a lone group left now is a trip
#: back later).
FEATURE_SETS = {"rule": FEATURES, "gain": FEATURES + 2}
#: The disc of the ``"gain"`` features' unsensed fraction (m).
GAIN_RADIUS = 0.10


def observation_size(features: str) -> int:
    """The length of a choice's observation with the feature set ``features``."""
    if features not in FEATURE_SETS:
        raise ValueError(
            f"features must be one of {', '.join(map(repr, FEATURE_SETS))}; got {features!r}"
        )
    return CANDIDATES * FEATURE_SETS[features] + GLOBAL_FEATURES


#: The length of a choice's observation with the ``"rule"`` features.
OBSERVATION_SIZE = observation_size("rule")

#: A chosen group is kept while it has a cell this close to the goal cell (m).
KEEP_RADIUS = 0.05
#: The observation key of the choice's features.
KEY = "candidates"
#: When a chosen group is let go: ``"never"`` kept (a choice at every replan, False),
#: ``"until_reached"`` (True: a choice only when the goal is reached or its group gone),
#: ``"unless_cheaper"`` (a choice at every replan, which may replace the kept group only by
#: one no dearer by explore_lite's rule).
KEEP_MODES = ("never", "until_reached", "unless_cheaper")


def keep_mode(value: bool | str) -> str:
    """``keep_goals`` as one of :data:`KEEP_MODES` (False and True are its first two)."""
    if isinstance(value, bool):
        return KEEP_MODES[1] if value else KEEP_MODES[0]
    if value not in KEEP_MODES:
        raise ValueError(
            f"keep_goals must be one of {', '.join(map(repr, KEEP_MODES))}, true or false; "
            f"got {value!r}"
        )
    return str(value)


def candidate_features(
    explorer: FrontierExplorer,
    groups: FrontierGroups,
    pose: np.ndarray,
    previous_goal: tuple[int, int] | None,
    features: str = "rule",
) -> tuple[np.ndarray, np.ndarray]:
    """The policy's observation of a replan and the group label each action stands for.

    Args:
        explorer: The explorer whose own map ``groups`` were found on.
        groups: The replan's frontier groups (:meth:`FrontierExplorer.frontier_groups`).
        pose: The robot's estimated pose (x, y, theta).
        previous_goal: The goal cell being driven to before this replan, or None.
        features: The feature set, one of :data:`FEATURE_SETS`.

    Returns:
        ``(features, labels)``: a float32 vector of :func:`observation_size` numbers and, for
        each of the :data:`CANDIDATES` actions, the label of its group (an action beyond the
        groups there are stands for the cheapest one).
    """
    grid = explorer.belief
    res = grid.resolution
    per = FEATURE_SETS[features]
    ranked = groups.candidates[:CANDIDATES]
    labels = np.full(CANDIDATES, ranked[0], dtype=np.int64)
    labels[: len(ranked)] = ranked
    out = np.zeros(observation_size(features), dtype=np.float32)
    r0, c0 = groups.origin
    cheapest = float(groups.cost[ranked[0]])
    theta = float(pose[2])
    if per > FEATURES:
        # Every candidate group's goal cell (grid row, col), for the distance to the nearest.
        flat = groups.cell[groups.candidates].astype(np.int64)
        others = np.stack([flat // groups.width + r0, flat % groups.width + c0], axis=1)
    for i, label in enumerate(ranked):
        row, col = divmod(int(groups.cell[label]), groups.width)
        row, col = row + r0, col + c0
        gx, gy = grid.cell_to_world(row, col)
        dx, dy = gx - float(pose[0]), gy - float(pose[1])
        bearing = math.atan2(dy, dx) - theta
        if previous_goal is None:
            moved = 1.0
        else:
            moved = min(1.0, math.hypot(row - previous_goal[0], col - previous_goal[1]) * res)
        out[i * per : i * per + FEATURES] = (
            1.0,
            groups.distance[label],
            groups.size[label],
            math.hypot(dx, dy),
            math.cos(bearing),
            math.sin(bearing),
            groups.cost[label] - cheapest,
            moved,
        )
        if per > FEATURES:
            gaps = np.hypot(others[:, 0] - row, others[:, 1] - col) * res
            gaps = gaps[groups.candidates != label]
            out[i * per + FEATURES] = unsensed_fraction(grid.explored, row, col, GAIN_RADIUS / res)
            out[i * per + FEATURES + 1] = min(1.0, float(gaps.min())) if gaps.size else 1.0
    g = CANDIDATES * per
    out[g] = len(groups.candidates) / 10.0
    out[g + 1] = float(np.count_nonzero(grid.explored)) * res * res
    return out, labels


def unsensed_fraction(explored: np.ndarray, row: int, col: int, radius: float) -> float:
    """The fraction of the disc of ``radius`` cells around (row, col) not yet sensed (the
    grid's outside counts as unsensed)."""
    dr, dc = _disc_offsets(radius)
    rr, cc = dr + row, dc + col
    inside = (rr >= 0) & (rr < explored.shape[0]) & (cc >= 0) & (cc < explored.shape[1])
    sensed = np.count_nonzero(explored[rr[inside], cc[inside]])
    return 1.0 - sensed / rr.size


@functools.lru_cache(maxsize=8)
def _disc_offsets(radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Row and column offsets of the cells within ``radius`` cells of a centre (read-only)."""
    reach = int(math.ceil(radius))
    dr, dc = np.mgrid[-reach : reach + 1, -reach : reach + 1]
    disc = dr * dr + dc * dc <= radius * radius
    rows, cols = dr[disc], dc[disc]
    rows.flags.writeable = cols.flags.writeable = False
    return rows, cols


@dataclass(frozen=True)
class PendingChoice:
    """A replan's choice to make: the groups, the policy's features, each action's label,
    and the kept group a choice may replace only by one no dearer (None: any choice goes)."""

    groups: FrontierGroups
    features: np.ndarray
    labels: np.ndarray
    kept: int | None = None


class CommittedFrontierExplorer(FrontierExplorer):
    """The frontier explorer that keeps to a chosen group until it is reached or gone.

    The frontier explorer chooses afresh at every replan; a choice made by a policy is made
    only when there is none to keep: at the first replan, when the goal is reached (within
    ``goal_tolerance``), and when no kept frontier group has a cell within
    :data:`KEEP_RADIUS` of the goal (it was explored, blacklisted, or out of reach). Between
    those, each replan heads again for the kept group's nearest reachable cell along a fresh
    path. A deterministic choice made again every second from what the robot sees can
    alternate between two groups for good; one kept until it is reached cannot.

    :meth:`decide` picks among the :data:`CANDIDATES` cheapest groups; here it picks the
    cheapest, which makes this explore_lite's rule applied only when a goal is done with.

    Args:
        env: The env to act in.
        keep_goals: Keep a chosen group as above (True or ``"until_reached"``, the default);
            False or ``"never"``: choose at every replan, as the frontier explorer does (then,
            choosing the cheapest, it is the frontier explorer); ``"unless_cheaper"``: choose
            at every replan, but keep the kept group unless the choice is no dearer by
            explore_lite's rule (choosing the cheapest, this too is the frontier explorer).
        features: What :meth:`decide` is shown of each candidate, one of
            :data:`FEATURE_SETS` (``"rule"``, the default).
        **overrides: Fields of :class:`agents.frontier.FrontierConfig`.

    Attributes:
        decisions: Choices made this episode.
    """

    name = "frontier_committed"

    def __init__(
        self,
        env: gym.Env[Any, Any],
        keep_goals: bool | str = True,
        features: str = "rule",
        **overrides: Any,
    ) -> None:
        self.keep_goals = keep_mode(keep_goals)
        observation_size(features)  # a bad name fails here
        self.features = features
        super().__init__(env, **overrides)
        self.decisions = 0

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (see :meth:`FrontierExplorer.reset`)."""
        super().reset(seed)
        self.decisions = 0

    def plan(self, pose: np.ndarray) -> tuple[int, int] | None:
        """Keep to the chosen group, or choose one; returns the goal cell."""
        choice = self.choice_due(pose)
        if choice is not None:
            self.make_choice(choice, self.decide(choice.features))
        return self.goal

    def choice_due(self, pose: np.ndarray) -> PendingChoice | None:
        """Replan from ``pose``: head again for the kept group, or return the choice to make.

        None: no choice is due (the kept group, a viewpoint or no goal is set).
        """
        previous = self.goal
        groups = self.frontier_groups(pose)
        if groups is None:
            return None
        label = self.kept_group(groups, pose, previous)
        if label is not None and self.keep_goals == "until_reached":
            self.head_for(groups, label)
            return None
        features, labels = candidate_features(self, groups, pose, previous, self.features)
        return PendingChoice(groups, features, labels, kept=label)

    def make_choice(self, choice: PendingChoice, action: int) -> None:
        """Head for the group ``action`` stands for in ``choice`` (or for the kept group,
        where the choice may not replace it: dearer by explore_lite's rule)."""
        self.decisions += 1
        label = int(choice.labels[action])
        kept = choice.kept
        if kept is not None and choice.groups.cost[label] > choice.groups.cost[kept]:
            label = kept
        self.head_for(choice.groups, label)

    def kept_group(
        self, groups: FrontierGroups, pose: np.ndarray, previous: tuple[int, int] | None
    ) -> int | None:
        """The kept group with a cell nearest the previous goal, within KEEP_RADIUS, unless
        that goal is reached; None: a choice is due."""
        if self.keep_goals == "never" or previous is None or self.frontiers is None:
            return None
        grid = self.belief
        gx, gy = grid.cell_to_world(*previous)
        if math.hypot(gx - float(pose[0]), gy - float(pose[1])) < self.config.goal_tolerance:
            return None
        reach = int(math.ceil(KEEP_RADIUS / grid.resolution))
        r, c = previous
        r0, c0 = max(0, r - reach), max(0, c - reach)
        window = self.frontiers[r0 : r + reach + 1, c0 : c + reach + 1]
        rr, cc = np.nonzero(window)
        if rr.size == 0:
            return None
        squared = (rr + r0 - r) ** 2 + (cc + c0 - c) ** 2
        k = int(np.argmin(squared))
        if squared[k] > reach * reach:
            return None
        label = int(window[rr[k], cc[k]])
        return label if np.isfinite(groups.cost[label]) else None

    def decide(self, features: np.ndarray) -> int:
        """The action for one choice's features: 0, the cheapest group."""
        return 0


class GoalPolicyExplorer(CommittedFrontierExplorer):
    """The frontier explorer with a trained policy choosing the frontier (``ppo_goal``).

    Args:
        env: The env to act in.
        path: The policy's ``.zip`` (trained on :class:`FrontierChoiceEnv`); None: the shipped
            ``agents/policies/ppo_goal.zip``.
        vecnormalize_path: Its VecNormalize statistics; None looks beside the model; False:
            trained without.
        deterministic: Choose the most likely action (the default) or sample one.
        device: Torch device for inference.
        keep_goals: When a chosen group is let go, one of :data:`KEEP_MODES` (see
            :class:`CommittedFrontierExplorer`; False is ``"never"``): as the policy was
            trained (``"unless_cheaper"``, the default, for the shipped one; ``"never"`` for
            ``configs/ppo_goal.yaml``'s models).
        **overrides: Fields of :class:`agents.frontier.FrontierConfig`; they must be those
            the policy was trained with to act as trained (the defaults, for the shipped one).

    The feature set (:data:`FEATURE_SETS`) is the model's: the one its observation's length
    says.

    Attributes:
        model_path: The policy's ``.zip``.
        choices: How often each action was taken this episode (action 0 is the frontier
            explorer's own choice).

    Raises:
        FileNotFoundError: if the model or its statistics are missing.
        ValueError: if the model was not trained on this explorer's observation and actions.
    """

    name = "ppo_goal"

    def __init__(
        self,
        env: gym.Env[Any, Any],
        path: str | os.PathLike[str] | None = None,
        vecnormalize_path: str | os.PathLike[str] | bool | None = None,
        deterministic: bool = True,
        device: str = "cpu",
        keep_goals: bool | str = "unless_cheaper",
        **overrides: Any,
    ) -> None:
        # Settings first, so that a bad one fails before the policy is loaded.
        keep_mode(keep_goals)
        frontier_config(**overrides)
        # torch comes in with the policy, not with this module (the bench lists explorers).
        from agents.ppo import load_policy, model_statistics

        self.model_path = Path(path) if path is not None else DEFAULT_GOAL_POLICY
        self.model = load_policy(self.model_path, device=device)
        space = self.model.observation_space
        sizes = {observation_size(name): name for name in FEATURE_SETS}
        inner = space.spaces.get(KEY) if isinstance(space, spaces.Dict) else None
        shape = inner.shape if inner is not None else None
        if not (
            isinstance(space, spaces.Dict)
            and tuple(space.spaces) == (KEY,)
            and shape is not None
            and len(shape) == 1
            and shape[0] in sizes
            and isinstance(self.model.action_space, spaces.Discrete)
            and int(self.model.action_space.n) == CANDIDATES
        ):
            raise ValueError(
                f"PPO model {str(self.model_path)!r} was not trained on FrontierChoice-v0 (it "
                f"needs a Dict observation {{{KEY!r}: (N,)}} with N one of "
                f"{', '.join(f'{n} ({name!r} features)' for n, name in sizes.items())} and "
                f"{CANDIDATES} discrete actions; it has {space} and {self.model.action_space})"
            )
        # The feature set is the one the model was trained on (its observation's length).
        super().__init__(env, keep_goals=keep_goals, features=sizes[shape[0]], **overrides)
        self.vecnormalize = model_statistics(self.model_path, vecnormalize_path)
        self.deterministic = bool(deterministic)
        self.choices = np.zeros(CANDIDATES, dtype=np.int64)

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode (see :meth:`FrontierExplorer.reset`)."""
        super().reset(seed)
        self.choices[:] = 0

    def decide(self, features: np.ndarray) -> int:
        """The policy's action for one replan's features."""
        obs: dict[str, np.ndarray] = {KEY: features}
        if self.vecnormalize is not None:
            obs = self.vecnormalize.normalize_obs(obs)
        action, _ = self.model.predict({KEY: obs[KEY][None]}, deterministic=self.deterministic)
        choice = int(np.asarray(action).reshape(-1)[0])
        self.choices[choice] += 1
        return choice


class FrontierChoiceEnv(gym.Env[dict[str, np.ndarray], np.int64]):
    """The env a frontier-choosing policy is trained in: one step, one choice of frontier.

    Wraps an occgrid env and a :class:`agents.frontier.FrontierExplorer` that plans on its
    own map; between two replans the explorer drives, exactly as :class:`GoalPolicyExplorer`
    does when it acts (the same calls in the same order, so the policy sees in training what
    it sees in use).

    Args:
        env_id: The occgrid env (default ``OccGrid-Random-v0``).
        episode_steps: Its episode length in control steps (None: the registered one).
        explorer: Fields of :class:`agents.frontier.FrontierConfig` for the planner.
        keep_goals: When a chosen group is let go, one of :data:`KEEP_MODES` (see
            :class:`CommittedFrontierExplorer`; False is ``"never"``, the default).
        features: What the policy sees of each candidate, one of :data:`FEATURE_SETS`
            (``"rule"``, the default).
        **env_kwargs: The occgrid env's keyword arguments (``world``, ``reward``, ...).

    Observation: ``{"candidates": float32 (observation_size(features),)}``
    (:func:`candidate_features`).
    Action: which of the :data:`CANDIDATES` cheapest groups to head for. Reward: the inner
    env's rewards summed over the control steps the choice was driven. ``info``: the inner
    env's last info, with ``env_steps`` (control steps this choice took).

    Episodes end when the inner one does. At a reset, the explorer drives (with no choice to
    make) until it first finds a frontier group; that happens at the first step unless the
    robot starts with nothing in reach.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        env_id: str = "OccGrid-Random-v0",
        episode_steps: int | None = None,
        explorer: dict[str, Any] | None = None,
        keep_goals: bool | str = False,
        features: str = "rule",
        **env_kwargs: Any,
    ) -> None:
        import occgrid_env  # noqa: F401  (registers the env ids)

        if episode_steps is not None:
            env_kwargs["max_episode_steps"] = episode_steps
        self.env = gym.make(env_id, **env_kwargs)
        self.explorer = CommittedFrontierExplorer(
            self.env, keep_goals=keep_goals, features=features, **(explorer or {})
        )
        self.observation_space = spaces.Dict(  # type: ignore[assignment]
            {KEY: spaces.Box(-np.inf, np.inf, (observation_size(features),), dtype=np.float32)}
        )
        self.action_space = spaces.Discrete(CANDIDATES)
        self._obs: dict[str, np.ndarray] = {}
        self._pose = np.zeros(3)
        self._pending: PendingChoice | None = None
        self._previous: tuple[int, int] | None = None  # the goal before the pending choice

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        self._obs, info = self.env.reset(seed=seed, options=options)
        if seed is not None:
            self.env.action_space.seed(seed)
        # The explorer's own randomness (its wandering) from this env's: seeded once, the
        # episodes after the first differ and replay.
        self.explorer.reset(seed=int(self.np_random.integers(2**31)))
        self._pending = None
        features = self._to_next_choice()
        while features is None and not self._done:
            # Nothing to choose yet: drive until there is (or the episode ends).
            features = self._drive_on()
        info = dict(self._info) if self._info else dict(info)
        return {KEY: self._final_features() if features is None else features}, info

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self._pending is None:
            raise RuntimeError("step() before reset(), or after the episode ended")
        a = int(np.asarray(action).reshape(-1)[0])
        if not 0 <= a < CANDIDATES:
            raise ValueError(f"action must be in 0..{CANDIDATES - 1}, got {action!r}")
        choice, self._pending = self._pending, None
        self.explorer.make_choice(choice, a)
        self.explorer._note_new_goal(self._previous)
        self._reward, self._steps = 0.0, 0
        features = self._drive_on()
        while features is None and not self._done:
            features = self._drive_on()
        info = dict(self._info)
        info["env_steps"] = self._steps
        obs = {KEY: self._final_features() if features is None else features}
        return obs, self._reward, self._terminated, self._truncated, info

    @property
    def _done(self) -> bool:
        return self._terminated or self._truncated

    def _to_next_choice(self) -> np.ndarray | None:
        """Sense the current observation; the features if a choice is due now, else None."""
        self._terminated = self._truncated = False
        self._reward, self._steps = 0.0, 0
        self._info: dict[str, Any] = {}
        return self._sense_and_plan()

    def _sense_and_plan(self) -> np.ndarray | None:
        ex = self.explorer
        pose, reached = ex._sense(self._obs)
        self._pose = pose
        if not ex._plan_due(reached):
            return None
        self._previous = ex.goal
        self._pending = ex.choice_due(pose)
        if self._pending is None:
            ex._note_new_goal(self._previous)
            return None
        return self._pending.features

    def _drive_on(self) -> np.ndarray | None:
        """One control step: drive, step the env, sense; the features if a choice is due."""
        wheels = self.explorer._drive(self._obs, self._pose)
        self._obs, reward, terminated, truncated, self._info = self.env.step(wheels)
        self._reward += float(reward)
        self._steps += 1
        self._terminated, self._truncated = bool(terminated), bool(truncated)
        if self._done:
            return None
        return self._sense_and_plan()

    def _final_features(self) -> np.ndarray:
        """The features at an episode's end (what a truncated episode's value is bootstrapped
        from): the groups as they are now, or zeros where none is in reach."""
        ex = self.explorer
        pose, _ = ex._sense(self._obs)
        previous = ex.goal
        groups = ex.frontier_groups(pose)
        if groups is None:
            return np.zeros(observation_size(ex.features), dtype=np.float32)
        return candidate_features(ex, groups, pose, previous, ex.features)[0]

    def close(self) -> None:
        self.env.close()


#: The shipped frontier-choosing policy.
DEFAULT_GOAL_POLICY = Path(__file__).resolve().parent / "policies" / "ppo_goal.zip"

gym.register("FrontierChoice-v0", entry_point=FrontierChoiceEnv, disable_env_checker=True)
