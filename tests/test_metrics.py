"""Map accuracy against the truth within a tolerance, on hand-made grids and in the env."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import occgrid_env  # noqa: F401  (registers the env ids)
from occgrid_env.config import GridConfig, OdometryConfig
from occgrid_env.khepera import ROBOT_RADIUS
from occgrid_env.mapping import OccupancyGrid
from occgrid_env.metrics import MAP_ACCURACY_KEYS, GroundTruth, map_accuracy, unsensed_patches
from occgrid_env.worlds import World

RES = 0.01
ROWS, COLS = 40, 62
WALL = 30  # the dividing wall: columns 30 and 31, a door in rows 15..24


def two_rooms() -> World:
    """Two rooms side by side, 1 cm cells, 2-cell outer walls, a 2-cell wall with a door."""
    occupied = np.zeros((ROWS, COLS), dtype=bool)
    occupied[:2, :] = occupied[-2:, :] = True
    occupied[:, :2] = occupied[:, -2:] = True
    occupied[:, WALL : WALL + 2] = True
    occupied[15:25, WALL : WALL + 2] = False
    return World("two rooms", occupied, RES, (0.0, 0.0), start_pose=(0.10, 0.20, 0.0))


def empty_grid() -> OccupancyGrid:
    return OccupancyGrid((ROWS, COLS), RES, (0.0, 0.0), GridConfig())


def paint(grid: OccupancyGrid, occupied: np.ndarray, free: np.ndarray) -> OccupancyGrid:
    """Belief: log-odds +3 on ``occupied``, -3 on ``free``, both explored."""
    grid.log_odds[free] = -3.0
    grid.log_odds[occupied] = 3.0
    grid.explored[occupied | free] = True
    return grid


@pytest.fixture
def truth() -> GroundTruth:
    world = two_rooms()
    return GroundTruth(world, empty_grid(), ROBOT_RADIUS, world.start_pose[:2])  # type: ignore[index]


def perfect(truth: GroundTruth) -> tuple[np.ndarray, np.ndarray]:
    """The belief a perfect sensor would draw: the true boundary occupied, the free space free."""
    return truth.visible_occupied.copy(), ~truth.occupied


def test_a_perfect_map_scores_one(truth: GroundTruth) -> None:
    occupied, free = perfect(truth)
    acc = map_accuracy(paint(empty_grid(), occupied, free), truth)
    assert acc.occ_precision == acc.occ_recall == acc.occ_f1 == acc.free_precision == 1.0
    assert acc.wall_p95_m == 0.0
    assert acc.n_occupied == acc.n_boundary == int(truth.visible_occupied.sum())


def test_a_wall_shifted_by_one_cell_is_within_the_tolerance(truth: GroundTruth) -> None:
    occupied, free = perfect(truth)
    # Move the dividing wall's left face one cell into the left room.
    face = occupied[:, WALL].copy()
    occupied[:, WALL] = False
    occupied[:, WALL - 1] = face
    free[:, WALL - 1] &= ~face
    grid = paint(empty_grid(), occupied, free)
    acc = map_accuracy(grid, truth)
    assert acc.occ_precision == 1.0 and acc.occ_recall == 1.0
    assert acc.wall_p95_m is not None and acc.wall_p95_m <= RES + 1e-12
    # The tolerance is what accepts it: at half a cell the shifted cells are wrong.
    strict = map_accuracy(grid, truth, tolerance=0.5 * RES)
    assert strict.occ_precision is not None and strict.occ_precision < 1.0
    shifted = int(face.sum())
    assert strict.occ_precision == pytest.approx(1.0 - shifted / acc.n_occupied)


def test_a_wall_in_the_wrong_room_is_not(truth: GroundTruth) -> None:
    occupied, free = perfect(truth)
    # The dividing wall drawn in the middle of the left room instead of where it is.
    true_wall = np.zeros_like(occupied)
    true_wall[:, WALL : WALL + 2] = occupied[:, WALL : WALL + 2]
    true_wall[:2, :] = true_wall[-2:, :] = False
    occupied &= ~true_wall
    wrong = np.roll(true_wall, -15, axis=1)
    wrong[:4, :] = wrong[-4:, :] = False  # away from the outer walls: 4 cm and more
    occupied |= wrong
    free &= ~wrong
    acc = map_accuracy(paint(empty_grid(), occupied, free), truth)
    n_wrong = int(wrong.sum())
    assert acc.occ_precision == pytest.approx(1.0 - n_wrong / acc.n_occupied)
    assert acc.occ_recall is not None and acc.occ_recall < 1.0
    # Missed: the true wall's cells but those in rows 2 and 37, which lie 1.4 cm from the
    # drawn face of the outer wall (row 1 / 38, column 29 / 32).
    missed = int((true_wall & truth.visible_occupied)[3:-3].sum())
    assert acc.occ_recall == pytest.approx(1.0 - missed / acc.n_boundary)
    assert acc.occ_f1 is not None and acc.occ_f1 < min(1.0, acc.occ_precision)
    # Those cells lie 13+ cm from any obstacle: the 95th percentile says so.
    assert n_wrong / acc.n_occupied > 0.05
    assert acc.wall_p95_m is not None and acc.wall_p95_m > 0.1


def test_free_precision_drops_with_free_cells_painted_inside_an_obstacle(
    truth: GroundTruth,
) -> None:
    occupied, free = perfect(truth)
    clean = map_accuracy(paint(empty_grid(), occupied, free), truth)
    inside = np.zeros_like(free)
    inside[:, -2:] = True  # the whole right outer wall, read as free
    occupied &= ~inside
    acc = map_accuracy(paint(empty_grid(), occupied, free | inside), truth)
    assert clean.free_precision == 1.0
    assert acc.free_precision == pytest.approx(1.0 - inside.sum() / acc.n_free)
    assert acc.free_precision < 1.0


def test_cells_outside_the_world_are_not_free(truth: GroundTruth) -> None:
    world = two_rooms()
    # A grid larger than the world (a margin, as the env's has): belief-free cells out there.
    grid = OccupancyGrid((ROWS + 10, COLS + 10), RES, (-0.05, -0.05), GridConfig())
    outside_truth = GroundTruth(world, grid, ROBOT_RADIUS, (0.10, 0.20))
    free = ~outside_truth.occupied
    free[0, :] = True  # beyond the world's lower edge
    acc = map_accuracy(paint(grid, np.zeros_like(free), free), outside_truth)
    assert acc.free_precision == pytest.approx(1.0 - (COLS + 10) / free.sum())


def test_sensed_mask_limits_the_recall_to_what_the_sonar_covered(truth: GroundTruth) -> None:
    occupied, free = perfect(truth)
    left = np.zeros_like(occupied)
    left[:, : WALL + 1] = True
    grid = paint(empty_grid(), occupied & left, free & left)  # only the left room mapped
    everything = map_accuracy(grid, truth)
    sensed = map_accuracy(grid, truth, sensed=left)
    assert everything.occ_recall is not None and everything.occ_recall < 0.8
    assert sensed.occ_recall == 1.0
    assert sensed.occ_precision == everything.occ_precision == 1.0


def test_a_world_scores_like_its_ground_truth(truth: GroundTruth) -> None:
    occupied, free = perfect(truth)
    occupied[10, 10:14] = True  # a phantom obstacle in the free space
    grid = paint(empty_grid(), occupied, free & ~occupied)
    from_truth = map_accuracy(grid, truth)
    from_world = map_accuracy(grid, two_rooms())
    assert from_truth.occ_precision is not None and from_truth.occ_precision < 1.0
    for key in ("occ_precision", "free_precision", "wall_p95_m", "n_occupied", "n_free"):
        assert getattr(from_world, key) == getattr(from_truth, key), key
    # A World's boundary is every obstacle cell beside a free one; the GroundTruth's only
    # those beside reachable space, which leaves out the 8 inner corner cells of the outer
    # walls (free only diagonally, in a corner the robot's disc cannot reach).
    assert from_world.n_boundary == from_truth.n_boundary + 8
    assert from_world.occ_recall is not None and from_truth.occ_recall == 1.0


def test_empty_map_and_bad_inputs(truth: GroundTruth) -> None:
    acc = map_accuracy(empty_grid(), truth)
    assert acc.occ_precision is None and acc.wall_p95_m is None and acc.free_precision is None
    assert acc.occ_recall == 0.0 and acc.occ_f1 is None
    assert acc.record("own_map_") == {
        f"own_map_{key}": getattr(acc, key) for key in MAP_ACCURACY_KEYS
    }
    with pytest.raises(ValueError, match="tolerance"):
        map_accuracy(empty_grid(), truth, tolerance=-0.01)
    with pytest.raises(ValueError, match="tolerance"):
        map_accuracy(empty_grid(), truth, tolerance=math.nan)
    other = OccupancyGrid((ROWS, COLS), RES, (0.01, 0.0), GridConfig())
    with pytest.raises(ValueError, match="lattice"):
        map_accuracy(other, truth)
    with pytest.raises(ValueError, match="sensed"):
        map_accuracy(empty_grid(), truth, sensed=np.ones((3, 3), dtype=bool))


def test_env_grid_with_ideal_odometry_is_accurate() -> None:
    """The env's own grid, drawn at an exact pose, puts its walls on the true ones."""
    from agents.base import make_explorer

    env = gym.make("OccGrid-Tiny-v0", odometry=OdometryConfig.ideal())
    explorer = make_explorer("frontier", env, localize=False)
    obs, _ = env.reset(seed=3)
    explorer.reset(seed=3)
    for _ in range(400):
        obs, _, terminated, truncated, _ = env.step(explorer.act(obs))
        if terminated or truncated:
            break
    acc = env.unwrapped.map_accuracy()  # type: ignore[attr-defined]
    env.close()
    assert acc.n_occupied > 100 and acc.n_boundary > 100
    assert acc.occ_precision is not None and acc.occ_precision >= 0.98
    assert acc.occ_recall is not None and acc.occ_recall >= 0.85
    assert acc.free_precision is not None and acc.free_precision >= 0.98
    assert acc.wall_p95_m is not None and acc.wall_p95_m <= 0.02


def test_echoes_of_a_mover_are_not_wrong_walls() -> None:
    # A box that slides back and forth in the left room sweeps rows 8..11, columns 8..19.
    world = two_rooms()
    swept = np.zeros(world.shape, dtype=bool)
    swept[8:12, 8:20] = True
    grid = empty_grid()
    static = GroundTruth(world, grid, ROBOT_RADIUS, world.start_pose[:2])  # type: ignore[index]
    moving = GroundTruth(world, grid, ROBOT_RADIUS, world.start_pose[:2], excluded=swept)  # type: ignore[index]
    occupied, free = perfect(static)
    # The map holds the box where it stood when seen, at one end of its path (one cell
    # off its true outline is within the tolerance too), and saw the rest of the path free.
    echo = np.zeros_like(occupied)
    echo[7:13, 15:21] = True
    painted = paint(empty_grid(), occupied | echo, free & ~echo)
    wrong_walls = map_accuracy(painted, static)
    right = map_accuracy(painted, moving)
    assert wrong_walls.occ_precision is not None and wrong_walls.occ_precision < 0.9
    assert right.occ_precision == 1.0
    assert right.wall_p95_m is not None and right.wall_p95_m <= 0.01 + 1e-9
    # The recall keeps to the static walls: the same with the movers known or not.
    assert right.occ_recall == wrong_walls.occ_recall == 1.0
    # A belief wall far from both the static walls and the swept area is still wrong.
    stray = np.zeros_like(occupied)
    stray[25:29, 40:44] = True
    far = map_accuracy(paint(empty_grid(), occupied | stray, free & ~stray), moving)
    assert far.occ_precision is not None and far.occ_precision < 1.0


def test_free_cells_on_a_movers_path_are_right() -> None:
    # A door panel spans the doorway (columns 30..31, rows 15..24) when shut.
    world = two_rooms()
    shut = world.occupied.copy()
    shut[15:25, WALL : WALL + 2] = True
    door_world = World("shut door", shut, RES, (0.0, 0.0), start_pose=(0.10, 0.20, 0.0))
    swept = np.zeros(world.shape, dtype=bool)
    swept[15:25, WALL : WALL + 2] = True
    grid = empty_grid()
    # Scored against the world with the door shut, the doorway read free is wrong; with the
    # door known as a mover it is right, and only a free cell inside a wall is wrong.
    args = (door_world, grid, ROBOT_RADIUS, (0.10, 0.20))
    static, moving = GroundTruth(*args), GroundTruth(*args, excluded=swept)
    free = ~world.occupied
    painted = paint(empty_grid(), np.zeros_like(free), free)
    door_shut = map_accuracy(painted, static).free_precision
    assert door_shut is not None and door_shut < 1.0
    assert map_accuracy(painted, moving).free_precision == 1.0
    free_in_wall = free.copy()
    free_in_wall[0, 10] = True  # the outer wall
    in_wall = map_accuracy(paint(empty_grid(), np.zeros_like(free), free_in_wall), moving)
    assert in_wall.free_precision is not None and in_wall.free_precision < 1.0


def test_excluded_must_be_on_the_worlds_lattice() -> None:
    world = two_rooms()
    with pytest.raises(ValueError, match="excluded must be a bool mask of the world's lattice"):
        GroundTruth(world, empty_grid(), ROBOT_RADIUS, (0.10, 0.20), excluded=np.zeros((3, 3)))


def test_unsensed_patches_tell_one_missed_strip_from_scattered_specks() -> None:
    reachable = np.ones((40, 40), dtype=bool)
    sensed = np.ones_like(reachable)
    assert unsensed_patches(reachable, sensed, 0.01).size == 0
    # 12 specks of one cell each, apart, and a 3 x 10 strip along an edge.
    for k in range(12):
        sensed[3 * k + 1, 30] = False
    sensed[0:10, 0:3] = False
    areas = unsensed_patches(reachable, sensed, 0.01)
    assert areas.size == 13
    np.testing.assert_allclose(areas[0], 30 * 0.01**2)
    np.testing.assert_allclose(areas[1:], 0.01**2)
    # Diagonal neighbours join (8-connected); cells that are not reachable are not missed.
    sensed[20, 10] = sensed[21, 11] = False
    reachable[0:10, 0:3] = False
    areas = unsensed_patches(reachable, sensed, 0.02)
    np.testing.assert_allclose(areas[0], 2 * 0.02**2)
    assert areas.size == 13
    with pytest.raises(ValueError, match="one shape"):
        unsensed_patches(reachable, sensed[:5], 0.01)
    with pytest.raises(ValueError, match="resolution"):
        unsensed_patches(reachable, sensed, 0.0)
