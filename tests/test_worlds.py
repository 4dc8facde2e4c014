"""Tests for occgrid_env.worlds: built-in and generated worlds, geometry helpers, ROS map I/O."""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image
from scipy import ndimage

import occgrid_env
from occgrid_env.khepera import ROBOT_RADIUS
from occgrid_env.worlds import (
    BUILTIN_WORLDS,
    GENERATOR_MARGIN,
    START_CLEARANCE,
    World,
    builtin_world,
    generate_world,
    load_ros_map,
    load_world,
    read_ros_map,
    save_ros_map,
)
from occgrid_env.worlds import builtin as builtin_module
from occgrid_env.worlds import ros as ros_module

ROOT = Path(__file__).resolve().parents[1]
RADIUS = ROBOT_RADIUS + GENERATOR_MARGIN  # the disc of the generator's guarantees (28.5 mm)
EIGHT = np.ones((3, 3), dtype=bool)

EXPECTED_SHAPES = {"open": (100, 100), "maze": (150, 150), "office": (150, 150), "tiny": (50, 50)}


def rasterise(world: World) -> np.ndarray:
    """Paints world.rectangles() back onto a grid."""
    grid = np.zeros(world.shape, dtype=int)
    x0, y0 = world.origin
    for xmin, ymin, xmax, ymax in world.rectangles():
        c0, c1 = round((xmin - x0) / world.resolution), round((xmax - x0) / world.resolution)
        r0, r1 = round((ymin - y0) / world.resolution), round((ymax - y0) / world.resolution)
        assert r0 < r1 and c0 < c1
        grid[r0:r1, c0:c1] += 1
    return grid


def coverable(world: World, radius: float) -> np.ndarray:
    """Dilation of all configuration-free cells, as reachable_free does it, without the start."""
    cfree = world.configuration_free(radius)
    dist = ndimage.distance_transform_edt(~cfree) * world.resolution
    return (dist <= radius + world.resolution * (1 + 1e-9)) & ~world.occupied


def outer_wall_closed(world: World, thickness: int = 1) -> bool:
    occ = world.occupied
    t = thickness
    return bool(occ[:t].all() and occ[-t:].all() and occ[:, :t].all() and occ[:, -t:].all())


def check_world_guarantees(world: World) -> None:
    assert outer_wall_closed(world)
    assert world.start_pose is not None
    x, y, _ = world.start_pose
    world.validate_start(RADIUS + 0.005)
    assert world.is_pose_free(x, y, RADIUS + 0.005)
    reach = world.reachable_free((x, y), RADIUS)
    assert reach.sum() >= 0.9 * coverable(world, RADIUS).sum()
    rects = world.rectangles()
    assert np.array_equal(rasterise(world), world.occupied.astype(int))
    assert len(rects) < 0.05 * world.occupied.sum()


def box_world(n: int = 20, resolution: float = 0.01, name: str = "box") -> World:
    occ = np.zeros((n, n), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return World(name, occ, resolution, (0.0, 0.0))


# --------------------------------------------------------------------------------------------
# Built-in worlds
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", BUILTIN_WORLDS)
def test_builtin_shape_and_metadata(name: str) -> None:
    world = builtin_world(name)
    assert world.name == name
    assert world.shape == EXPECTED_SHAPES[name]
    assert world.resolution == 0.01
    assert world.origin == (0.0, 0.0)
    rows, cols = EXPECTED_SHAPES[name]
    assert world.width == pytest.approx(cols * 0.01)
    assert world.height == pytest.approx(rows * 0.01)
    assert world.bounds == pytest.approx((0.0, 0.0, cols * 0.01, rows * 0.01))
    assert world.occupied.dtype == np.bool_


@pytest.mark.parametrize("name", BUILTIN_WORLDS)
def test_builtin_start_wall_and_reachability(name: str) -> None:
    world = builtin_world(name)
    assert world.start_pose is not None
    world.validate_start(RADIUS)
    x, y, _ = world.start_pose
    assert world.is_pose_free(x, y, RADIUS)
    assert outer_wall_closed(world, thickness=2)
    assert not world.occupied[2:-2, 2:-2].all()
    reach = world.reachable_free((x, y), RADIUS)
    free = ~world.occupied
    assert not (reach & world.occupied).any()
    assert reach.sum() / free.sum() > 0.95
    # All free space is one connected region (no sealed pockets in the built-ins).
    _, count = ndimage.label(free, structure=EIGHT)
    assert count == 1


@pytest.mark.parametrize("name", BUILTIN_WORLDS)
def test_builtin_rectangles_merged_and_exact(name: str) -> None:
    world = builtin_world(name)
    rects = world.rectangles()
    assert len(rects) < 0.05 * world.occupied.sum()
    grid = rasterise(world)
    assert grid.max() == 1  # disjoint
    assert np.array_equal(grid > 0, world.occupied)
    assert world.rectangles() == rects  # cached, stable
    rects.clear()
    assert world.rectangles()  # a copy was returned


def test_straight_wall_is_one_rectangle() -> None:
    occ = np.zeros((150, 150), dtype=bool)
    occ[:, 10:12] = True
    world = World("wall", occ, 0.01, (1.0, 2.0))
    assert world.rectangles() == [pytest.approx((1.10, 2.0, 1.12, 3.5))]


def test_builtins_cached_and_read_only() -> None:
    world = builtin_world("maze")
    assert builtin_world("maze") is world
    assert not world.occupied.flags.writeable
    with pytest.raises(ValueError):
        world.occupied[5, 5] = True
    with pytest.raises(AttributeError):
        world.name = "other"  # type: ignore[misc]


def test_open_world_obstacles() -> None:
    world = builtin_world("open")
    inner = world.occupied.copy()
    inner[:2] = inner[-2:] = False
    inner[:, :2] = inner[:, -2:] = False
    labels, count = ndimage.label(inner)
    assert 4 <= count <= 6
    boxes = ndimage.find_objects(labels)
    for sl in boxes:
        h, w = sl[0].stop - sl[0].start, sl[1].stop - sl[1].start
        assert 6 <= h <= 15 and 6 <= w <= 15
    # Every obstacle keeps at least 15 cm from the walls and from every other obstacle.
    for k in range(1, count + 1):
        others = world.occupied & (labels != k)
        dist = ndimage.distance_transform_edt(~others)
        assert dist[labels == k].min() >= 15


def test_maze_has_dead_ends_and_loops() -> None:
    lines = builtin_module._MAZE_ASCII
    n = (len(lines) - 1) // 2
    dead_ends = 0
    for i in range(n):
        for j in range(n):
            r, c = 2 * i + 1, 2 * j + 1
            openings = sum(
                lines[r + a][c + b] == " " for a, b in ((1, 0), (-1, 0), (0, 1), (0, -1))
            )
            dead_ends += openings == 1
    assert dead_ends >= 3
    # A loop leaves a wall piece that is not attached to the outer wall.
    _, wall_parts = ndimage.label(builtin_world("maze").occupied)
    assert wall_parts >= 2
    # Corridors are 15-20 cm wide and there are no open halls (junction corners allow a bit more).
    assert all(15 <= w <= 20 for w in builtin_module._MAZE_CORRIDORS)
    clearance = builtin_world("maze").clearance_map()
    assert 0.075 <= clearance.max() <= 0.125


def test_office_passages() -> None:
    world = builtin_world("office")
    # Passages are at least 10 cm: a 9.8 cm disc reaches all rooms from the start.
    x, y, _ = world.start_pose or (0, 0, 0)
    _, count = ndimage.label(world.configuration_free(0.049), structure=EIGHT)
    assert count == 1
    assert world.is_pose_free(x, y, 0.049)
    # Rooms: the two corridor walls cut the free space into 5 rooms + corridor when doors close.
    closed = world.occupied.copy()
    closed[62:64, :] = True
    closed[86:88, :] = True
    closed[88:148, 98:100] = True
    _, parts = ndimage.label(~closed)
    assert parts == 6


# --------------------------------------------------------------------------------------------
# World validation and geometry
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"occupied": np.zeros((5, 5), dtype=int)}, "occupied must be a bool array"),
        ({"occupied": np.zeros(5, dtype=bool)}, "occupied must be 2-D"),
        ({"occupied": np.zeros((2, 5), dtype=bool)}, "both sides >= 3"),
        ({"resolution": 0.0}, "resolution must be a finite number > 0"),
        ({"resolution": float("nan")}, "resolution"),
        ({"origin": (0.0, float("inf"))}, "origin must be two finite numbers"),
        ({"origin": (0.0,)}, "origin"),
        ({"start_pose": (0.1, 0.1)}, "start_pose must be None or three finite numbers"),
    ],
)
def test_world_validation(kwargs: dict, match: str) -> None:
    args = {
        "name": "w",
        "occupied": np.zeros((5, 5), dtype=bool),
        "resolution": 0.01,
        "origin": (0.0, 0.0),
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        World(**args)


def test_world_copies_input_and_pickles() -> None:
    occ = np.zeros((10, 10), dtype=bool)
    world = World("w", occ, 0.01, (0.0, 0.0))
    occ[3, 3] = True
    assert not world.occupied[3, 3]
    clone = pickle.loads(pickle.dumps(world))
    assert clone == world and hash(clone) == hash(world)
    assert not clone.occupied.flags.writeable


def test_cell_conversions() -> None:
    world = World("w", np.zeros((10, 20), dtype=bool), 0.05, (-1.0, 2.0))
    assert world.world_to_cell(-1.0, 2.0) == (0, 0)
    assert world.world_to_cell(-0.96, 2.49) == (9, 0)
    assert world.world_to_cell(-1.01, 1.99) == (-1, -1)
    assert world.cell_to_world(0, 0) == pytest.approx((-0.975, 2.025))
    for row, col in [(0, 0), (3, 17), (9, 19)]:
        assert world.world_to_cell(*world.cell_to_world(row, col)) == (row, col)


def test_validate_start_rejects_overlap() -> None:
    occ = box_world(30).occupied
    with pytest.raises(ValueError, match=r"start pose \(0\.03, 0\.15, 0\).*'edge'.*radius 0\.0285"):
        World("edge", occ, 0.01, (0.0, 0.0), (0.03, 0.15, 0.0)).validate_start(RADIUS)
    World("ok", occ, 0.01, (0.0, 0.0), (0.15, 0.15, 0.0)).validate_start(RADIUS)
    World("none", occ, 0.01, (0.0, 0.0)).validate_start(RADIUS)


def test_clearance_is_exact() -> None:
    world = box_world(20)  # 1-cell walls: inner free span is x, y in [0.01, 0.19]
    clearance = world.clearance_map()
    assert clearance[10, 1] == pytest.approx(0.005)  # centre 5 mm from the wall face
    assert clearance[10, 5] == pytest.approx(0.045)
    assert clearance[0, 0] == 0.0
    # An isolated occupied cell: diagonal distance goes to its corner.
    occ = np.zeros((11, 11), dtype=bool)
    occ[5, 5] = True
    single = World("one", occ, 1.0, (0.0, 0.0))
    assert single.clearance_map()[7, 7] == pytest.approx(math.hypot(1.5, 1.5))
    assert single.clearance_map()[5, 8] == pytest.approx(2.5)


def test_configuration_free_agrees_with_is_pose_free() -> None:
    world = builtin_world("office")
    for radius in (0.0, RADIUS, 0.05):
        cfree = world.configuration_free(radius)
        rng = np.random.default_rng(0)
        for _ in range(300):
            row, col = (int(v) for v in rng.integers(0, 150, size=2))
            x, y = world.cell_to_world(row, col)
            assert cfree[row, col] == world.is_pose_free(x, y, radius)
    assert not world.is_pose_free(-0.5, 0.5, RADIUS)
    # With radius 0 a point is free exactly when its cell is: a table cell and a corridor cell.
    assert world.occupied[30, 110] and not world.is_pose_free(*world.cell_to_world(30, 110), 0.0)
    assert not world.occupied[75, 75] and world.is_pose_free(0.755, 0.755, 0.0)


def test_configuration_free_rules() -> None:
    world = box_world(20)
    cfree = world.configuration_free(0.03)
    # free iff the centre is > 3 cm from the wall faces at 0.01 and 0.19
    centres = (np.arange(20) + 0.5) * 0.01
    ok = (centres - 0.01 > 0.03) & (0.19 - centres > 0.03)
    assert np.array_equal(cfree, ok[:, None] & ok[None, :])
    with pytest.raises(ValueError, match="radius must be >= 0"):
        world.configuration_free(-1.0)
    cfree[:] = False  # a copy: the cache is untouched
    assert world.configuration_free(0.03).any()


def test_reachable_free_components_and_errors() -> None:
    occ = np.zeros((40, 80), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[:, 39:41] = True  # sealed wall between two halves
    world = World("halves", occ, 0.01, (0.0, 0.0))
    left = world.reachable_free((0.2, 0.2), RADIUS)
    right = world.reachable_free((0.6, 0.2), RADIUS)
    # The left component is all the body can cover on the left of the sealed wall: every
    # free cell there but the four corner cells, which the disc cannot reach into.
    halves = np.zeros(occ.shape, dtype=bool)
    halves[:, :39] = True
    assert np.array_equal(left, coverable(world, RADIUS) & halves)
    assert left[1:-1, 1:39].sum() == 38 * 38 - 4 and not left[1, 1] and not left[-2, 38]
    assert left[5:-5, 5:35].all() and not left[:, 40:].any()
    assert right[5:-5, 45:75].all() and not right[:, :40].any()
    # wall-adjacent cells are covered by the body
    assert left[20, 1] and left[1, 20]
    with pytest.raises(ValueError, match="not collision free for a robot of radius 0.0285"):
        world.reachable_free((0.395, 0.2), RADIUS)
    with pytest.raises(ValueError, match="not collision free"):
        world.reachable_free((5.0, 5.0), RADIUS)


def test_sample_free_pose_deterministic_and_free() -> None:
    world = builtin_world("office")
    a = [world.sample_free_pose(np.random.default_rng(3), RADIUS) for _ in range(2)]
    assert a[0] == a[1]
    rng = np.random.default_rng(5)
    poses = [world.sample_free_pose(rng, RADIUS, clearance=0.01) for _ in range(200)]
    for x, y, theta in poses:
        assert world.is_pose_free(x, y, RADIUS + 0.01)
        assert -math.pi <= theta < math.pi
    assert len({(round(x, 3), round(y, 3)) for x, y, _ in poses}) > 150


def test_sample_free_pose_does_not_fit() -> None:
    occ = np.ones((60, 60), dtype=bool)
    for k in range(1, 10):  # 4 cm corridors between 2 cm walls
        occ[2:-2, 6 * k - 4 : 6 * k] = False
    world = World("narrow", occ, 0.01, (0.0, 0.0))
    with pytest.raises(
        ValueError,
        match=r"robot of radius 0\.0275 m does not fit anywhere in world 'narrow' "
        r"\(largest free clearance 0\.015 m\)",
    ):
        world.sample_free_pose(np.random.default_rng(0), ROBOT_RADIUS)
    with pytest.raises(ValueError, match="clearance must be >= 0"):
        world.sample_free_pose(np.random.default_rng(0), 0.01, clearance=-0.1)


# --------------------------------------------------------------------------------------------
# load_world
# --------------------------------------------------------------------------------------------


def test_load_world_builtin_and_errors(tmp_path: Path) -> None:
    assert load_world("tiny") is builtin_world("tiny")
    with pytest.raises(ValueError, match="valid names: open, maze, office, tiny"):
        builtin_world("nope")
    with pytest.raises(ValueError, match=r"unknown world 'nope'.*open, maze, office, tiny"):
        load_world("nope")
    missing = tmp_path / "missing.yaml"
    with pytest.raises(FileNotFoundError, match=r"missing\.yaml.*open, maze, office, tiny"):
        load_world(missing)
    with pytest.raises(FileNotFoundError, match="maps/nothing"):
        load_world("maps/nothing")
    other = tmp_path / "x.txt"
    other.write_text("hi")
    with pytest.raises(ValueError, match="not a ROS map .yaml"):
        load_world(other)
    path = tmp_path / "m.yaml"
    save_ros_map(path, builtin_world("tiny").occupied, 0.01, (0.0, 0.0))
    loaded = load_world(str(path))
    assert loaded.name == "m"
    assert np.array_equal(loaded.occupied, builtin_world("tiny").occupied)


def test_shipped_example_map_loads() -> None:
    path = Path(occgrid_env.__file__).parent / "maps" / "example.yaml"
    world = load_world(path)
    assert world.shape[0] >= 3 and world.resolution > 0
    x, y, _ = world.sample_free_pose(np.random.default_rng(0), RADIUS)
    assert world.reachable_free((x, y), RADIUS).sum() > 0.5 * (~world.occupied).sum()


@pytest.mark.parametrize(
    ("name", "free_m2"),
    [
        ("turtlebot3_world", 1.79),
        ("small_house", 4.03),
        ("bookstore", 3.96),
        ("validation/small_warehouse", 3.35),
        ("validation/kitchen", 1.13),
    ],
)
def test_ros_maps_from_elsewhere_load_and_are_one_place(name: str, free_m2: float) -> None:
    """assets/rosmaps: SLAM maps made by others (a one-pixel wall, specks, unknown around)
    load at their README's size, and every start a seed draws reaches nearly all the space
    the robot fits in."""
    world = load_world(ROOT / "assets" / "rosmaps" / f"{name}.yaml")
    assert (~world.occupied).sum() * world.resolution**2 == pytest.approx(free_m2, abs=0.005)
    fits = world.configuration_free(RADIUS).sum()
    for seed in range(3):
        x, y, _ = world.sample_free_pose(np.random.default_rng(seed), RADIUS)
        assert world.reachable_free((x, y), RADIUS).sum() > 0.98 * fits


# --------------------------------------------------------------------------------------------
# Generator
# --------------------------------------------------------------------------------------------


def test_generator_deterministic_and_varied() -> None:
    for kind in ("maze", "rooms", "mixed"):
        a = generate_world(np.random.default_rng(42), kind=kind)
        b = generate_world(np.random.default_rng(42), kind=kind)
        c = generate_world(np.random.default_rng(43), kind=kind)
        assert np.array_equal(a.occupied, b.occupied) and a.start_pose == b.start_pose
        assert a.name == b.name
        assert not np.array_equal(a.occupied, c.occupied) or a.start_pose != c.start_pose


@pytest.mark.parametrize("kind", ["maze", "rooms", "mixed"])
def test_generator_guarantees(kind: str) -> None:
    names = set()
    for seed in range(10):
        world = generate_world(np.random.default_rng(seed), kind=kind, size=1.0, clutter=0.6)
        names.add(world.name)
        assert world.shape == (100, 100)
        check_world_guarantees(world)
    if kind == "mixed":
        assert names == {"maze-1.0m", "rooms-1.0m"}
    else:
        assert names == {f"{kind}-1.0m"}


@pytest.mark.parametrize("kind", ["maze", "rooms"])
def test_generator_other_parameters(kind: str) -> None:
    for seed, kwargs in enumerate(
        [
            {"size": 1.5, "corridor_width": 0.07, "clutter": 1.0},
            {"size": 0.6, "corridor_width": 0.2, "clutter": 0.0, "wall_thickness": 0.01},
            {"size": 1.0, "corridor_width": 0.08, "resolution": 0.02 / 3, "clutter": 0.5},
        ]
    ):
        world = generate_world(np.random.default_rng(seed), kind=kind, **kwargs)
        check_world_guarantees(world)


def test_generated_rooms_have_rooms_and_furniture() -> None:
    world = generate_world(np.random.default_rng(1), kind="rooms", size=1.5, clutter=1.0)
    labels, count = ndimage.label(world.occupied, structure=EIGHT)
    assert count >= 5  # outer walls + free-standing furniture blocks
    sizes = ndimage.sum_labels(world.occupied, labels, range(1, count + 1))
    assert sorted(sizes)[0] <= 64  # a 4-8 cm block
    # Passages stay >= corridor_width: a disc of (corridor_width - 1 cell) / 2 still reaches all.
    _, parts = ndimage.label(world.configuration_free(0.07), structure=EIGHT)
    assert parts == 1


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"size": 0.0}, "size must be > 0"),
        ({"size": -1.0}, "size"),
        ({"corridor_width": 0.05}, r"corridor_width must be in \[0\.07"),
        ({"corridor_width": 0.6}, "corridor_width"),
        ({"clutter": 1.5}, r"clutter must be in \[0, 1\]"),
        ({"clutter": -0.1}, "clutter"),
        ({"kind": "cave"}, "kind must be one of 'maze', 'rooms', 'mixed'"),
        ({"resolution": 0.0}, "resolution must be in"),
        ({"resolution": 0.05}, "resolution"),
        ({"wall_thickness": 0.5}, "wall_thickness must be in"),
        ({"size": float("nan")}, "size must be a finite number"),
    ],
)
def test_generator_rejects_impossible_parameters(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        generate_world(np.random.default_rng(0), **kwargs)


# --------------------------------------------------------------------------------------------
# ROS map files
# --------------------------------------------------------------------------------------------


def three_class_grid() -> np.ndarray:
    rng = np.random.default_rng(0)
    prob = rng.uniform(0.0, 1.0, size=(30, 40))
    prob[rng.uniform(size=prob.shape) < 0.2] = np.nan
    prob[0, 0] = 1.0
    prob[0, 1] = 0.0
    prob[0, 2] = np.nan
    prob[0, 3] = 0.65  # boundary: occupied
    prob[0, 4] = 0.25  # boundary: free
    return prob


def expected_classes(prob: np.ndarray, free: float = 0.25, occ: float = 0.65) -> np.ndarray:
    out = np.full(prob.shape, -1, dtype=np.int8)
    with np.errstate(invalid="ignore"):
        out[prob >= occ] = 100
        out[prob <= free] = 0
    return out


@pytest.mark.parametrize("image_format", ["pgm", "png"])
def test_round_trip_three_classes(tmp_path: Path, image_format: str) -> None:
    prob = three_class_grid()
    path = tmp_path / "map.yaml"
    save_ros_map(path, prob, 0.05, (-1.5, 2.25), image_format=image_format)
    assert (tmp_path / f"map.{image_format}").is_file()
    classes, resolution, origin = read_ros_map(path)
    assert classes.dtype == np.int8
    assert set(np.unique(classes)) == {-1, 0, 100}
    assert np.array_equal(classes, expected_classes(prob))
    assert resolution == 0.05 and origin == (-1.5, 2.25)
    world = load_ros_map(path)
    assert np.array_equal(world.occupied, classes != 0)  # unknown counts as occupied
    assert world.resolution == 0.05 and world.origin == (-1.5, 2.25) and world.name == "map"
    meta = yaml.safe_load(path.read_text())
    assert meta["image"] == f"map.{image_format}"
    assert meta["origin"] == [-1.5, 2.25, 0.0]
    assert meta["mode"] == "trinary" and meta["negate"] == 0
    assert not list(tmp_path.glob("*.tmp"))


def test_round_trip_bool_and_custom_thresholds(tmp_path: Path) -> None:
    occ = builtin_world("office").occupied
    path = tmp_path / "office.yaml"
    save_ros_map(path, occ, 0.01, (0.0, 0.0))
    world = load_ros_map(path)
    assert np.array_equal(world.occupied, occ)
    prob = three_class_grid()
    save_ros_map(path, prob, 0.01, (0.0, 0.0), free_thresh=0.1, occupied_thresh=0.9)
    assert np.array_equal(read_ros_map(path)[0], expected_classes(prob, 0.1, 0.9))


def test_image_rows_are_flipped(tmp_path: Path) -> None:
    occ = np.zeros((20, 30), dtype=bool)
    occ[1, 2] = True  # near the bottom-left corner in world coordinates
    path = tmp_path / "flip.yaml"
    save_ros_map(path, occ, 0.1, (0.0, 0.0))
    data = (tmp_path / "flip.pgm").read_bytes()
    assert data.startswith(b"P5")
    image = np.frombuffer(data[-600:], dtype=np.uint8).reshape(20, 30)
    assert image[18, 2] == 0  # second row from the bottom of the image
    assert (image == 0).sum() == 1
    assert set(np.unique(image)) == {0, 254}
    world = load_ros_map(path)
    assert world.occupied[1, 2] and world.occupied.sum() == 1
    assert world.world_to_cell(0.25, 0.15) == (1, 2)


def write_pgm_p2(path: Path, pixels: np.ndarray, maxval: int = 255) -> None:
    rows = "\n".join(" ".join(str(int(v)) for v in row) for row in pixels)
    h, w = pixels.shape
    path.write_text(f"P2\n# a comment\n{w} {h}\n# another\n{maxval}\n{rows}\n")


def write_yaml(path: Path, **meta: object) -> None:
    base = {"image": "img.pgm", "resolution": 0.05, "origin": [0.0, 0.0, 0.0]}
    base.update(meta)
    path.write_text(yaml.safe_dump({k: v for k, v in base.items() if v is not None}))


def test_negate_raw_scale_and_p2(tmp_path: Path) -> None:
    pixels = np.array([[0, 100, 205, 254, 255, 50]], dtype=np.uint8).repeat(3, axis=0)
    write_pgm_p2(tmp_path / "img.pgm", pixels)
    path = tmp_path / "m.yaml"
    write_yaml(path)
    classes = read_ros_map(path)[0]
    # occupancy (255 - p) / 255 = 1.0, 0.61, 0.196, 0.004, 0.0, 0.80 (free_thresh 0.196 default)
    assert classes[0].tolist() == [100, -1, -1, 0, 0, 100]
    write_yaml(path, negate=1)
    assert read_ros_map(path)[0][0].tolist() == [0, -1, 100, 100, 100, -1]
    write_yaml(path, mode="scale", free_thresh=0.25)
    assert read_ros_map(path)[0][0].tolist() == [100, -1, 0, 0, 0, 100]
    write_yaml(path, mode="raw")  # value is the occupancy in percent, > 100 is unknown
    assert read_ros_map(path)[0][0].tolist() == [0, 100, -1, -1, -1, -1]
    write_yaml(path, mode="raw", negate=1)  # 255 - p: 255, 155, 50, 1, 0, 205
    assert read_ros_map(path)[0][0].tolist() == [-1, -1, -1, 0, 0, -1]
    # maxval 15 is rescaled to 0..255
    write_pgm_p2(tmp_path / "img.pgm", np.array([[0, 15, 15], [15, 15, 15], [15, 15, 0]]), 15)
    write_yaml(path)
    classes = read_ros_map(path)[0]
    assert classes[0].tolist() == [0, 0, 100] and classes[2].tolist() == [100, 0, 0]


def test_png_rgb_and_absolute_image_path(tmp_path: Path) -> None:
    rgb = np.zeros((4, 5, 3), dtype=np.uint8)
    rgb[:] = 254
    rgb[0, 0] = (0, 0, 0)
    rgb[3, 4] = (205, 205, 205)
    image_path = tmp_path / "sub" / "colour.png"
    image_path.parent.mkdir()
    Image.fromarray(rgb).save(image_path)
    path = tmp_path / "m.yaml"
    write_yaml(path, image=str(image_path), origin=[1.0, 2.0, 0.0])
    classes, _, origin = read_ros_map(path)
    assert classes[3, 0] == 100 and classes[0, 4] == -1
    assert (classes == 0).sum() == 18
    assert origin == (1.0, 2.0)
    rgba = np.dstack([rgb, np.full((4, 5), 255, dtype=np.uint8)])
    Image.fromarray(rgba).save(image_path)
    assert np.array_equal(read_ros_map(path)[0], classes)


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("image: [unclosed", "invalid YAML"),
        ("- just\n- a list\n", "expected a mapping"),
        ("resolution: 0.05\norigin: [0, 0, 0]\n", "missing required key 'image'"),
        ("image: img.pgm\norigin: [0, 0, 0]\n", "missing required key 'resolution'"),
        ("image: img.pgm\nresolution: 0.05\n", "missing required key 'origin'"),
        ("image: img.pgm\nresolution: fine\norigin: [0, 0, 0]\n", "'resolution' must be a finite"),
        ("image: img.pgm\nresolution: -1\norigin: [0, 0, 0]\n", "'resolution' must be > 0"),
        ("image: img.pgm\nresolution: 0.05\norigin: 3\n", "'origin' must be a list"),
        ("image: img.pgm\nresolution: 0.05\norigin: [0, 0, 0.5]\n", r"rotated maps not supported"),
        ("image: img.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 2\n", "'negate' must be"),
        ("image: img.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nmode: fancy\n", "'mode' must be"),
        (
            "image: img.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.9\n",
            "free_thresh",
        ),
        ("image: 5\nresolution: 0.05\norigin: [0, 0, 0]\n", "'image' must be a non-empty"),
    ],
)
def test_malformed_yaml(tmp_path: Path, content: str, match: str) -> None:
    write_pgm_p2(tmp_path / "img.pgm", np.full((3, 3), 254))
    path = tmp_path / "bad.yaml"
    path.write_text(content)
    with pytest.raises(ValueError, match=match) as info:
        read_ros_map(path)
    assert str(info.value).startswith(str(path))


def test_extra_yaml_keys_are_ignored(tmp_path: Path) -> None:
    write_pgm_p2(tmp_path / "img.pgm", np.full((3, 3), 254))
    path = tmp_path / "m.yaml"
    write_yaml(path, elevation_image="x.pgm", comment="hello")
    assert (read_ros_map(path)[0] == 0).all()


def test_bad_and_missing_images(tmp_path: Path) -> None:
    path = tmp_path / "m.yaml"
    write_yaml(path)
    with pytest.raises(FileNotFoundError, match=r"map image .*img\.pgm.* not found"):
        read_ros_map(path)
    with pytest.raises(FileNotFoundError, match="nothing.yaml"):
        read_ros_map(tmp_path / "nothing.yaml")
    image = tmp_path / "img.pgm"
    image.write_bytes(b"P7\n3 3\n255\n" + bytes(27))
    with pytest.raises(ValueError, match=r"img\.pgm: cannot read image \(cannot identify"):
        read_ros_map(path)
    image.write_bytes(b"P5\n150 150\n255\n" + bytes(100))
    with pytest.raises(ValueError, match=r"img\.pgm: truncated: 150 x 150 pixels need 22500 "):
        read_ros_map(path)
    image.write_bytes(b"P5\n3 x\n255\n" + bytes(9))
    with pytest.raises(ValueError, match=r"img\.pgm: cannot read image \(.*b'x'"):
        read_ros_map(path)
    image.write_text("P2\n3 3\n255\n1 2 3 4\n")
    with pytest.raises(ValueError, match=r"img\.pgm: cannot read image \(not enough image data"):
        read_ros_map(path)
    image.write_text("P2\n3 1\n15\n0 16 3\n")
    with pytest.raises(ValueError, match=r"img\.pgm: cannot read image \(.*too large.*16"):
        read_ros_map(path)
    write_yaml(path, image="img.png")
    (tmp_path / "img.png").write_bytes(b"not a png at all")
    with pytest.raises(ValueError, match=r"img\.png: cannot read image"):
        read_ros_map(path)


def test_16_bit_and_colour_images_read_as_grey_levels(tmp_path: Path) -> None:
    import struct

    path = tmp_path / "m.yaml"
    write_yaml(path)
    image = tmp_path / "img.pgm"
    # occupancy (maxval - v) / maxval: 1.0 occupied, 0.5 unknown, 0.0 free
    for maxval in (65535, 1000):
        values = (0, maxval // 2, maxval)
        image.write_bytes(f"P5\n3 1\n{maxval}\n".encode() + struct.pack(">3H", *values))
        assert read_ros_map(path)[0].tolist() == [[100, -1, 0]], maxval
    write_yaml(path, image="img.png")
    Image.fromarray(np.array([[0, 30000, 65535]], dtype=np.uint16)).save(tmp_path / "img.png")
    assert read_ros_map(path)[0].tolist() == [[100, -1, 0]]
    # A colour PPM (P6) reads as grey, as a colour PNG does.
    write_yaml(path)
    rgb = bytes([0, 0, 0, 254, 254, 254, 205, 205, 205])
    image.write_bytes(b"P6\n3 1\n255\n" + rgb)
    assert read_ros_map(path)[0].tolist() == [[100, 0, -1]]


def test_p5_with_comments_and_small_maxval(tmp_path: Path) -> None:
    image = tmp_path / "img.pgm"
    image.write_bytes(b"P5 # magic\n# size next\n3 2\n# maxval\n1\n" + bytes([0, 1, 1, 1, 1, 0]))
    path = tmp_path / "m.yaml"
    write_yaml(path)
    classes = read_ros_map(path)[0]
    assert classes.tolist() == [[0, 0, 100], [100, 0, 0]]  # bottom row first


def test_failed_save_keeps_old_map(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "keep.yaml"
    old = builtin_world("tiny").occupied
    save_ros_map(path, old, 0.01, (0.0, 0.0))
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def broken(fh: object, pixels: np.ndarray) -> None:
        fh.write(b"P5\n1 1")  # type: ignore[attr-defined]
        raise OSError("disk full")

    monkeypatch.setattr(ros_module, "_write_pgm", broken)
    with pytest.raises(OSError, match="disk full"):
        save_ros_map(path, np.zeros((8, 8), dtype=bool), 0.05, (1.0, 1.0))
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert after == before
    assert np.array_equal(load_ros_map(path).occupied, old)

    def broken_yaml(*args: object, **kwargs: object) -> None:
        raise RuntimeError("yaml exploded")

    monkeypatch.undo()
    monkeypatch.setattr(ros_module.yaml, "safe_dump", broken_yaml)
    with pytest.raises(RuntimeError, match="yaml exploded"):
        save_ros_map(path, np.zeros((8, 8), dtype=bool), 0.05, (1.0, 1.0))
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"occupancy": np.full((4, 4), 2.0)}, r"probabilities in \[0, 1\] or NaN"),
        ({"occupancy": np.zeros(4)}, "2-D"),
        ({"occupancy": np.array([["a"]])}, "float or bool"),
        ({"resolution": 0.0}, "resolution must be > 0"),
        ({"free_thresh": 0.7}, "free_thresh < occupied_thresh"),
        ({"image_format": "jpg"}, "image_format must be 'pgm' or 'png'"),
        ({"yaml_path": "map.pgm"}, "must end in .yaml"),
    ],
)
def test_save_rejects_bad_arguments(tmp_path: Path, kwargs: dict, match: str) -> None:
    args: dict = {
        "yaml_path": tmp_path / "m.yaml",
        "occupancy": np.zeros((4, 4)),
        "resolution": 0.05,
        "origin": (0.0, 0.0),
    }
    args.update(kwargs)
    if isinstance(args["yaml_path"], str):
        args["yaml_path"] = tmp_path / args["yaml_path"]
    path = args.pop("yaml_path")
    with pytest.raises(ValueError, match=match):
        save_ros_map(path, **args)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        save_ros_map(tmp_path / "no" / "m.yaml", np.zeros((4, 4)), 0.05, (0.0, 0.0))


# --------------------------------------------------------------------------------------------
# Size caps
# --------------------------------------------------------------------------------------------


def png_header_only(path: Path, width: int, height: int) -> None:
    """A PNG whose header claims width x height grey pixels, with almost no pixel data."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    idat = zlib.compress(bytes(width + 1))  # one row: decoding would need all of them
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")
    )


def test_a_huge_map_image_fails_from_its_header_before_decoding(tmp_path: Path) -> None:
    png_header_only(tmp_path / "img.png", 12000, 12000)
    path = tmp_path / "huge.yaml"
    write_yaml(path, image="img.png")
    with pytest.raises(ValueError, match=r"img\.png.*12000 x 12000 pixels.*4,194,304") as info:
        load_ros_map(path)
    assert str(info.value).startswith(str(path))
    png_header_only(tmp_path / "img.png", 20000, 20000)  # over Pillow's own bomb limit too
    with pytest.raises(ValueError, match=r"img\.png.*2048 x 2048"):
        load_ros_map(path)
    (tmp_path / "img.pgm").write_bytes(b"P5\n12000 12000\n255\n")  # header, no raster
    write_yaml(path, image="img.pgm")
    with pytest.raises(ValueError, match=r"img\.pgm.*12000 x 12000 pixels.*2048 x 2048"):
        load_ros_map(path)


def test_a_map_at_the_cap_loads(tmp_path: Path) -> None:
    side = 2048  # the cap is 2048 x 2048 cells; 2049 rows are one row too many
    occupied = np.zeros((side, side), dtype=bool)
    occupied[0] = occupied[-1] = occupied[:, 0] = occupied[:, -1] = True
    assert World("cap", occupied, 0.05, (0.0, 0.0)).shape == (side, side)
    with pytest.raises(ValueError, match=r"World\.occupied has 2049 x 2048 = 4,196,352 cells"):
        World("over", np.zeros((side + 1, side), dtype=bool), 0.05, (0.0, 0.0))


def test_the_generator_refuses_worlds_over_the_cap_at_once() -> None:
    with pytest.raises(ValueError, match=r"size 1000.*100000 x 100000 cells.*20\.48 m"):
        generate_world(np.random.default_rng(1), kind="maze", size=1000.0)
    with pytest.raises(ValueError, match=r"size 21.*resolution 0\.01"):
        generate_world(np.random.default_rng(1), kind="rooms", size=21.0)
    # The same limit holds at a coarser resolution for a proportionally larger world.
    with pytest.raises(ValueError, match=r"size 50"):
        generate_world(
            np.random.default_rng(1), kind="maze", size=50.0, resolution=0.02, corridor_width=0.15
        )


def test_generator_guarantees_room_for_the_configured_robot_radius() -> None:
    """The generator checks for the env's robot.radius (plus its margin), not a fixed disc."""
    from occgrid_env import OccGridEnv

    big = 0.034
    for seed in range(4):
        world = generate_world(
            np.random.default_rng(seed), kind="maze", corridor_width=0.09, robot_radius=big
        )
        x, y, _ = world.start_pose  # type: ignore[misc]
        assert world.is_pose_free(x, y, big + GENERATOR_MARGIN + START_CLEARANCE)
        reach = world.reachable_free((x, y), big + GENERATOR_MARGIN)
        assert reach.sum() >= 0.9 * coverable(world, big + GENERATOR_MARGIN).sum()
    # The default is the body radius of the config: the same layouts as before, seed for seed.
    for seed in range(3):
        a = generate_world(np.random.default_rng(seed))
        b = generate_world(np.random.default_rng(seed), robot_radius=ROBOT_RADIUS)
        assert np.array_equal(a.occupied, b.occupied) and a.start_pose == b.start_pose
    # A robot too wide for the corridors is refused by name, by the env as by the generator.
    with pytest.raises(ValueError, match=r"robot_radius must be > 0 .*\(0, 0\.034\) m; got 0\.04"):
        generate_world(np.random.default_rng(0), corridor_width=0.07, robot_radius=0.04)
    env = OccGridEnv(default_world="random", robot={"radius": 0.04}, world={"corridor_width": 0.07})
    with pytest.raises(ValueError, match="robot_radius"):
        env.reset(seed=0)
    env.close()
