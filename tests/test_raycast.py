"""The compiled ray casts (occgrid_env.raycast) against pymunk's own segment_query_first."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pymunk
import pytest

from occgrid_env import raycast
from occgrid_env.env import OccGridEnv
from occgrid_env.khepera import ROBOT_RADIUS
from occgrid_env.physics import PhysicsWorld
from occgrid_env.worlds import builtin_world, generate_world, load_ros_map

MAPS = Path(__file__).resolve().parents[1] / "occgrid_env" / "maps"


def pymunk_alphas(
    space: pymunk.Space, starts: np.ndarray, ends: np.ndarray, shape_filter: pymunk.ShapeFilter
) -> np.ndarray:
    out = np.ones(len(starts))
    for i, (a, b) in enumerate(zip(starts, ends, strict=True)):
        hit = space.segment_query_first(tuple(a), tuple(b), 0.0, shape_filter)
        if hit is not None:
            out[i] = hit.alpha
    return out


def random_rays(
    rng: np.random.Generator, bounds: tuple[float, float, float, float], n: int, corners: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Random rays, plus rays ending exactly on, starting exactly at, and grazing corners."""
    xmin, ymin, xmax, ymax = bounds
    starts = rng.uniform((xmin - 0.1, ymin - 0.1), (xmax + 0.1, ymax + 0.1), (n, 2))
    angle = rng.uniform(0.0, 2.0 * math.pi, n)
    length = rng.uniform(0.005, 0.6, n)
    ends = starts + np.stack([np.cos(angle), np.sin(angle)], axis=1) * length[:, None]
    k = min(len(corners), n // 4)
    pick = corners[rng.choice(len(corners), size=k, replace=False)]
    ends[:k] = pick  # ending on a corner
    starts[:k] = pick + rng.uniform(-0.2, 0.2, (k, 2))
    starts[k : 2 * k] = pick  # starting on a corner
    # Along an edge through a corner: axis-aligned rays from an offset on the corner's line.
    starts[2 * k : 3 * k] = pick + np.array([-0.1, 0.0])
    ends[2 * k : 3 * k] = pick + np.array([0.1, 0.0])
    return starts, ends


def check_space(
    space: pymunk.Space,
    shape_filter: pymunk.ShapeFilter,
    bounds: tuple[float, float, float, float],
    rng: np.random.Generator,
    n: int = 3000,
) -> np.ndarray:
    geometry = raycast.RayGeometry.from_space(space, shape_filter)
    corners = geometry.verts
    starts, ends = random_rays(rng, bounds, n, corners)
    got = raycast.cast_segments(raycast.GeometryPack([geometry]), starts, ends)
    want = pymunk_alphas(space, starts, ends, shape_filter)
    length = np.linalg.norm(ends - starts, axis=1)
    np.testing.assert_allclose(got * length, want * length, rtol=0, atol=1e-9)
    return want


@pytest.mark.parametrize("name", ["maze", "office", "tiny"])
def test_builtin_worlds_match_pymunk(name: str) -> None:
    world = builtin_world(name)
    physics = PhysicsWorld(world.rectangles(), ROBOT_RADIUS, 0.08, (0.0, 0.0, 0.0))
    physics.body.position = (-10.0, -10.0)  # keep the robot's own disc out of the way
    want = check_space(
        physics.space, physics.robot_shape.filter, world.bounds, np.random.default_rng(0)
    )
    assert 0.2 < np.mean(want < 1.0) < 0.95  # many hits and many misses


def test_ros_map_world_matches_pymunk() -> None:
    world = load_ros_map(MAPS / "example.yaml")
    physics = PhysicsWorld(world.rectangles(), ROBOT_RADIUS, 0.08, (0.0, 0.0, 0.0))
    physics.body.position = (-100.0, -100.0)
    want = check_space(
        physics.space, physics.robot_shape.filter, world.bounds, np.random.default_rng(1)
    )
    assert np.mean(want < 1.0) > 0.2


def test_generated_worlds_match_pymunk() -> None:
    rng = np.random.default_rng(2)
    for _ in range(3):
        world = generate_world(rng, kind="mixed", size=1.5, corridor_width=0.15, clutter=0.3)
        physics = PhysicsWorld(world.rectangles(), ROBOT_RADIUS, 0.08, (0.0, 0.0, 0.0))
        physics.body.position = (-10.0, -10.0)
        check_space(physics.space, physics.robot_shape.filter, world.bounds, rng, n=1500)


def mixed_space(rng: np.random.Generator) -> pymunk.Space:
    """Rounded and sharp boxes, convex hulls, thick and thin segments, circles."""
    space = pymunk.Space()
    static = space.static_body
    for _ in range(25):
        x, y = rng.uniform(0.0, 2.5, 2)
        w, h = rng.uniform(0.05, 0.5, 2)
        radius = float(rng.choice([0.0, 0.0, 0.02]))
        box = [(x, y), (x + w, y), (x + w, y + h), (x, y + h)]
        space.add(pymunk.Poly(static, box, None, radius))
    for _ in range(6):
        points = [tuple(p) for p in rng.uniform(0.0, 3.0, (7, 2))]
        space.add(pymunk.Poly(static, points, None, float(rng.choice([0.0, 0.015]))))
    for _ in range(6):
        a, b = rng.uniform(0.0, 3.0, (2, 2))
        space.add(pymunk.Segment(static, tuple(a), tuple(b), float(rng.choice([0.0, 0.03]))))
    for _ in range(6):
        centre = tuple(rng.uniform(0.0, 3.0, 2))
        space.add(pymunk.Circle(static, float(rng.uniform(0.02, 0.2)), centre))
    return space


def test_rounded_polygons_segments_circles_match_pymunk() -> None:
    rng = np.random.default_rng(3)
    space = mixed_space(rng)
    want = check_space(space, pymunk.ShapeFilter(), (0.0, 0.0, 3.0, 3.0), rng, n=6000)
    assert np.mean(want == 0.0) > 0.01  # rays starting inside shapes are in the sample


def test_moving_shapes_follow_their_body_after_refresh() -> None:
    rng = np.random.default_rng(4)
    space = pymunk.Space()
    space.add(pymunk.Poly.create_box(space.static_body, (0.2, 0.2), radius=0.01))
    door = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    door.position = (1.5, 1.5)
    space.add(door, pymunk.Poly.create_box(door, (0.6, 0.05), radius=0.005))
    space.add(pymunk.Segment(door, (0.0, -0.3), (0.0, 0.3), 0.01))
    geometry = raycast.RayGeometry.from_space(space, pymunk.ShapeFilter())
    assert (geometry.n_static, geometry.n_shapes) == (1, 3)
    pack = raycast.GeometryPack([geometry])
    starts, ends = random_rays(rng, (0.8, 0.8, 2.2, 2.2), 2000, geometry.verts)
    before = raycast.cast_segments(pack, starts, ends)
    door.angular_velocity, door.velocity = 1.3, (0.2, -0.1)
    space.step(0.5)
    pack.refresh()
    got = raycast.cast_segments(pack, starts, ends)
    want = pymunk_alphas(space, starts, ends, pymunk.ShapeFilter())
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    assert not np.allclose(before, want)  # the door did move across some rays


def test_rays_see_exactly_what_the_filter_collides_with() -> None:
    space = pymunk.Space()

    def slab(x: float) -> pymunk.Poly:
        corners = [(x - 0.05, -0.5), (x + 0.05, -0.5), (x + 0.05, 0.5), (x - 0.05, 0.5)]
        return pymunk.Poly(space.static_body, corners)

    other, sensor, wall = slab(-0.5), slab(-0.25), slab(0.5)
    other.filter = pymunk.ShapeFilter(categories=0b100)  # outside the robot's mask
    sensor.sensor = True
    wall.filter = pymunk.ShapeFilter(categories=0b10)
    space.add(other, sensor, wall)
    robot_filter = pymunk.ShapeFilter(categories=0b01, mask=0b10)
    geometry = raycast.RayGeometry.from_space(space, robot_filter)
    assert geometry.n_shapes == 1
    alpha = raycast.cast_segments(
        raycast.GeometryPack([geometry]), np.array([[-1.0, 0.0]]), np.array([[1.0, 0.0]])
    )
    assert alpha[0] == pytest.approx(0.725)  # through the others, onto the wall at x = 0.45


def test_one_call_for_robots_in_different_worlds() -> None:
    """cast_ring over a pack of several spaces equals each robot's own pymunk casts."""
    rng = np.random.default_rng(5)
    worlds = [generate_world(rng, kind="mixed", size=1.5) for _ in range(3)] + [
        builtin_world("maze")
    ]
    physics = []
    poses = []
    for world in worlds:
        pose = world.sample_free_pose(rng, ROBOT_RADIUS)
        physics.append(PhysicsWorld(world.rectangles(), ROBOT_RADIUS, 0.08, pose))
        poses.append(pose)
    pack = raycast.GeometryPack([p.ray_geometry for p in physics] + [physics[0].ray_geometry])
    poses.append(poses[0])
    angles = np.arange(24) * (2 * math.pi / 24)
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    got = raycast.cast_ring(pack, np.array(poses), directions, ROBOT_RADIUS, ROBOT_RADIUS + 0.15)
    for n, pose in enumerate(poses):
        p = physics[n % len(physics)]
        x, y, theta = pose
        c = np.cos(theta + angles)
        s = np.sin(theta + angles)
        starts = np.stack([x + ROBOT_RADIUS * c, y + ROBOT_RADIUS * s], axis=1)
        ends = np.stack([x + (ROBOT_RADIUS + 0.15) * c, y + (ROBOT_RADIUS + 0.15) * s], axis=1)
        want = pymunk_alphas(p.space, starts, ends, p.ray_filter)
        np.testing.assert_allclose(got[n], want, rtol=0, atol=1e-9)


def test_env_sonar_equals_pymunk_ranges() -> None:
    env = OccGridEnv(default_world="maze", sonar={"noise_std": 0.0, "dropout_prob": 0.0})
    env.reset(seed=0)
    rng = np.random.default_rng(6)
    for _ in range(60):
        obs, *_ = env.step(rng.uniform(-1.0, 1.0, 2))
        x, y, theta = env.physics.pose
        r0, r1 = env.sonar.body_radius, env.sonar.body_radius + env.sonar.config.max_range
        want = []
        for a in env.sonar.angles:
            alpha = env.physics.cast(
                (x + r0 * math.cos(theta + a), y + r0 * math.sin(theta + a)),
                (x + r1 * math.cos(theta + a), y + r1 * math.sin(theta + a)),
            )
            want.append(1.0 if alpha is None else alpha)
        np.testing.assert_allclose(
            obs["sonar"], np.float32(np.array(want) * env.sonar.config.max_range), atol=1e-6
        )


def test_unsupported_shape_and_bad_bucket_raise() -> None:
    with pytest.raises(ValueError, match="bucket"):
        raycast.RayGeometry([], bucket=0.0)
    with pytest.raises(TypeError, match="Poly, Segment and Circle"):
        raycast.RayGeometry([object()])  # type: ignore[list-item]
