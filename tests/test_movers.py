"""Moving boxes and doors (section 6): determinism, never through the robot, seen by the sonar."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import occgrid_env
from occgrid_env import ConfigError, OccGridEnv, World, builtin_world
from occgrid_env.movers import door_candidates
from occgrid_env.robot import wrap_angle

MAPS = Path(occgrid_env.__file__).parent / "maps"
MANY = {"movers": {"boxes": 6, "doors": 4}}


def unwrapped(env: gym.Env) -> OccGridEnv:
    inner = env.unwrapped
    assert isinstance(inner, OccGridEnv)
    return inner


def history(seed: int, steps: int = 300) -> list[np.ndarray]:
    env = gym.make("OccGrid-Dynamic-v0")
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    movers = unwrapped(env).movers
    assert movers is not None
    record = [movers.boxes.copy(), obs["sonar"].copy()]
    for _ in range(steps):
        obs, *_ = env.step(env.action_space.sample())
        record += [movers.boxes.copy(), obs["sonar"].copy()]
    return record


def test_the_dynamic_world_repeats_per_seed_and_differs_across_seeds() -> None:
    a, b, c = history(5), history(5), history(6)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])  # another layout
    # Something actually moves within 30 s.
    assert not np.array_equal(a[0], a[-2])


def test_movers_are_off_by_default_and_leave_static_worlds_unchanged() -> None:
    env = gym.make("OccGrid-Office-v0")
    env.reset(seed=0)
    assert unwrapped(env).movers is None
    dynamic = gym.make("OccGrid-Dynamic-v0", world={"movers": {"boxes": 0, "doors": 0}})
    dynamic.reset(seed=0)
    assert unwrapped(dynamic).movers is None


def mover_distances(env: OccGridEnv) -> np.ndarray:
    assert env.movers is not None
    return env.movers.distances(env.physics.pose[:2])


def drive_and_check(env: gym.Env, seed: int, steps: int) -> tuple[int, int]:
    """Random driving, biased towards the nearest mover; checks the invariants every step."""
    inner = unwrapped(env)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    radius, skin = inner.config.robot.radius, inner.config.robot.contact_skin
    movers = inner.movers
    assert movers is not None
    moves = 0
    action = np.zeros(2)
    for step in range(steps):
        before = inner.physics.pose
        if step % 20 == 0:
            # Head for the nearest mover half of the time: the cases that matter are near them.
            if rng.random() < 0.5:
                x, y, theta = before
                target = movers.boxes[int(np.argmin(mover_distances(inner)))]
                bearing = math.atan2(
                    0.5 * (target[1] + target[3]) - y, 0.5 * (target[0] + target[2]) - x
                )
                turn = wrap_angle(bearing - theta)
                action = np.clip([1.0 - turn, 1.0 + turn], -1.0, 1.0)
            else:
                action = rng.uniform(-1.0, 1.0, 2)
        env.step(action)
        after = inner.physics.pose
        # The true robot disc never overlaps a mover.
        assert mover_distances(inner).min() > radius, (seed, step)
        # A mover that moved this step stayed out of reach of the collision disc, at the
        # robot's pose before and after the step: it cannot have pushed the robot.
        for i in np.flatnonzero(movers.moved):
            for pose in (before, after):
                d = movers.distances(pose[:2])[i]
                assert d > radius + skin, (seed, step, i, d)
            moves += 1
    return moves, int(movers.waits.sum())


def test_movers_never_overlap_or_push_the_robot_over_many_seeds() -> None:
    env = gym.make("OccGrid-Dynamic-v0", world=MANY)
    moves = waits = contacts = 0
    for seed in range(6):
        m, w = drive_and_check(env, seed, 600)
        moves += m
        waits += w
        contacts += unwrapped(env).physics.mover_contact_begins
    assert moves > 1000  # the movers did move
    assert waits > 0  # and the robot came close enough, often enough, to make them wait
    assert contacts > 0  # the robot drove into (standing) movers too


def teleport(env: OccGridEnv, x: float, y: float) -> None:
    """Put the robot at (x, y) (a test's shortcut into a mover's way)."""
    env.physics.body.position = (x, y)
    env.physics._pose = None


@pytest.mark.parametrize("kind", ["box", "door"])
def test_a_mover_waits_for_a_robot_standing_in_its_way(kind: str) -> None:
    env = OccGridEnv(
        default_world="office", world={"movers": {"boxes": 3, "doors": 3, "door_period": 5.0}}
    )
    env.reset(seed=1)
    movers = env.movers
    assert movers is not None
    radius, margin = env.config.robot.radius, movers.margin
    index = movers.kinds.index(kind)
    for _ in range(600):  # a door in its way must first be open for the robot to stand there
        box = movers.boxes[index]
        if min(box[2] - box[0], box[3] - box[1]) < 0.01 and kind == "door":
            break
        env.step(np.zeros(2))
    # A point of this mover's swept area that the robot fits on, clear of the movers now.
    world = env.world
    rows, cols = np.nonzero(movers.swept_each[index])
    spot = None
    for r, c in zip(rows.tolist(), cols.tolist(), strict=True):
        x, y = world.cell_to_world(r, c)
        if (
            world.is_pose_free(x, y, radius + 0.002)
            and movers.distances((x, y)).min() > radius + margin + 0.005
        ):
            spot = (x, y)
            break
    assert spot is not None
    teleport(env, *spot)
    pose = env.physics.pose
    waits = movers.waits[index]
    for _ in range(600):
        env.step(np.zeros(2))
        assert env.physics.pose == pose  # never displaced, not even by a contact
        assert mover_distances(env).min() > radius
    assert movers.waits[index] > waits  # it came and waited


def ray_box(x: float, y: float, c: float, s: float, length: float, boxes: np.ndarray) -> float:
    """Fraction of the ray at which it first enters any of the boxes (slab method), else 1."""
    if len(boxes) == 0:
        return 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.stack([(boxes[:, 0] - x) / c, (boxes[:, 2] - x) / c]) if c else None
        ty = np.stack([(boxes[:, 1] - y) / s, (boxes[:, 3] - y) / s]) if s else None
    lo = np.zeros(len(boxes))
    hi = np.full(len(boxes), length)
    for t, origin, a, b in ((tx, x, boxes[:, 0], boxes[:, 2]), (ty, y, boxes[:, 1], boxes[:, 3])):
        if t is None:
            inside = (a <= origin) & (origin <= b)
            hi = np.where(inside, hi, -1.0)
        else:
            lo = np.maximum(lo, t.min(axis=0))
            hi = np.minimum(hi, t.max(axis=0))
    hit = lo <= hi
    return float(lo[hit].min() / length) if hit.any() else 1.0


def test_the_sonar_sees_the_movers_exactly() -> None:
    env = OccGridEnv(default_world="office", world=MANY, sonar={"noise_std": 0.0})
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    r0 = env.config.robot.radius
    length = env.config.sonar.max_range
    seen_movers = 0
    for step in range(800):
        env.step(rng.uniform(-1, 1, 2) if step % 10 else np.ones(2))
        x, y, theta = env.physics.pose
        ranges = env.sonar.true_ranges(env.physics)
        static = env.physics.static_rectangles
        moving = env.physics.kinematic_boxes
        assert env.movers is not None
        np.testing.assert_array_equal(moving, env.movers.boxes)
        for beam, angle in enumerate(env.sonar.angles):
            c, s = math.cos(theta + angle), math.sin(theta + angle)
            sx, sy = x + r0 * c, y + r0 * s
            expected = ray_box(sx, sy, c, s, length, np.concatenate([static, moving]))
            walls_only = ray_box(sx, sy, c, s, length, static)
            assert ranges[beam] == pytest.approx(expected * length, abs=1e-6)
            seen_movers += expected < walls_only - 1e-9
    assert seen_movers > 50  # the movers were in sight, and were seen


def test_coverage_leaves_out_every_swept_cell_and_only_those() -> None:
    env = gym.make("OccGrid-Dynamic-v0", world=MANY)
    env.reset(seed=2)
    inner = unwrapped(env)
    assert inner.movers is not None
    static = OccGridEnv(default_world="office")
    static.reset(seed=2, options={"start_pose": list(inner.physics.pose)})
    swept_on_grid = static.truth.reachable & ~inner.truth.reachable
    assert swept_on_grid.any()
    assert not (inner.truth.reachable & ~static.truth.reachable).any()
    # The dropped cells are exactly the swept ones on the grid's lattice.
    grid = inner.grid
    rows, cols = np.nonzero(swept_on_grid)
    for r, c in zip(rows[::7].tolist(), cols[::7].tolist(), strict=True):
        x = grid.origin[0] + (c + 0.5) * grid.resolution
        y = grid.origin[1] + (r + 0.5) * grid.resolution
        wr, wc = inner.world.world_to_cell(x, y)
        assert inner.movers.swept[wr, wc]


def test_doorways_of_the_office_are_found() -> None:
    world = builtin_world("office")
    sites = door_candidates(world.occupied, world.resolution, 0.07, 0.3, 2)
    doorways = {(s.rows, s.cols) for s in sites if s.doorway}
    # The office's six doors (cells): four in the corridor walls, two between rooms.
    assert ((62, 64), (30, 44)) in doorways
    assert ((86, 88), (120, 134)) in doorways
    assert ((120, 133), (98, 100)) in doorways
    assert ((62, 64), (100, 114)) in doorways and ((86, 88), (18, 32)) in doorways
    assert ((86, 88), (68, 82)) in doorways
    # And one more: the 22 cm gap between a cabinet and a box in the upper-left room (a grid
    # cannot tell furniture from walls). Corridor crossings are candidates, not doorways.
    assert doorways - {
        ((62, 64), (30, 44)),
        ((62, 64), (100, 114)),
        ((86, 88), (18, 32)),
        ((86, 88), (68, 82)),
        ((86, 88), (120, 134)),
        ((120, 133), (98, 100)),
    } == {((110, 112), (8, 30))}
    assert len(sites) > len(doorways)


@pytest.mark.parametrize(
    "world",
    [
        {"name": "random", "kind": "rooms", "size": 1.5, **MANY},
        {"name": str(MAPS / "example.yaml"), "movers": {"boxes": 2, "doors": 1}},
        {"name": "maze", **MANY},
    ],
    ids=["generated", "ros-map", "maze"],
)
def test_movers_join_any_world(world: dict) -> None:
    env = gym.make("OccGrid-Dynamic-v0", world=world)
    for seed in (0, 1):
        drive_and_check(env, seed, 150)
        movers = unwrapped(env).movers
        assert movers is not None and len(movers) == sum(world["movers"].values())


def test_too_many_movers_is_a_clear_error() -> None:
    env = gym.make("OccGrid-Dynamic-v0", world={"name": "tiny", "movers": {"doors": 40}})
    with pytest.raises(ValueError, match=r"world\.movers\.doors"):
        env.reset(seed=0)
    env = gym.make("OccGrid-Dynamic-v0", world={"name": "tiny", "movers": {"boxes": 60}})
    with pytest.raises(ValueError, match=r"world\.movers\.boxes"):
        env.reset(seed=0)


@pytest.mark.parametrize(
    ("movers", "key"),
    [({"boxs": 1}, "world.movers.boxs"), ({"box_speed": -1.0}, "world.movers.box_speed")],
)
def test_bad_mover_options_name_the_key(movers: dict, key: str) -> None:
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        gym.make("OccGrid-Dynamic-v0", world={"movers": movers})


def test_dynamic_id_keeps_its_movers_when_another_world_is_named() -> None:
    env = gym.make("OccGrid-Dynamic-v0", world="open")
    env.reset(seed=0)
    inner = unwrapped(env)
    assert inner.world.name == "open" and inner.movers is not None and len(inner.movers) > 0


def test_tiny_synthetic_world_with_one_door() -> None:
    occupied = np.zeros((60, 100), dtype=bool)
    occupied[:2, :] = occupied[-2:, :] = occupied[:, :2] = occupied[:, -2:] = True
    occupied[:, 49:51] = True
    occupied[20:35, 49:51] = False  # a 15 cm doorway in the wall at x = 0.5
    world = World("two-rooms", occupied, 0.01, (0.0, 0.0), start_pose=(0.2, 0.3, 0.0))
    env = OccGridEnv(world=world, defaults={"world": {"movers": {"doors": 1, "door_period": 2.0}}})
    env.reset(seed=0)
    assert env.movers is not None
    door = env.movers.boxes[0]
    assert door[0] == pytest.approx(0.49) and door[2] == pytest.approx(0.51)
    spans = set()
    for _ in range(300):
        env.step(np.zeros(2))
        box = env.movers.boxes[0]
        spans.add(round(float(box[3] - box[1]), 3))
    assert max(spans) == pytest.approx(0.15 + 0.005)  # shut: the whole gap (plus the sliver)
    assert min(spans) == pytest.approx(0.005)  # open: only the sliver inside the jamb


def test_the_decay_preset_keeps_the_dynamic_worlds_movers() -> None:
    config_file = Path(__file__).parents[1] / "configs" / "env" / "dynamic.yaml"
    config = unwrapped(gym.make("OccGrid-Dynamic-v0", config=str(config_file))).config
    assert config.grid.gamma == 0.999
    assert (config.world.name, config.world.movers.boxes, config.world.movers.doors) == (
        "office",
        3,
        3,
    )
