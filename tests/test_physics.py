"""Physics and wheels against closed-form motion, and walls that cannot be passed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from occgrid_env.config import OdometryConfig, RobotConfig
from occgrid_env.odometry import DeadReckoning
from occgrid_env.physics import PhysicsWorld
from occgrid_env.robot import DifferentialDrive

ROBOT = RobotConfig()


def drive(
    action: tuple[float, float], steps: int, rectangles=(), pose=(0.0, 0.0, 0.0)
) -> tuple[PhysicsWorld, DeadReckoning, list[tuple[float, float, float]]]:
    physics = PhysicsWorld(
        list(rectangles), ROBOT.radius, ROBOT.mass, pose, contact_skin=ROBOT.contact_skin
    )
    wheels = DifferentialDrive(ROBOT, OdometryConfig.ideal())
    odometry = DeadReckoning(ROBOT.wheel_radius, ROBOT.axle_length)
    odometry.reset(pose)
    rng = np.random.default_rng(0)
    poses = []
    for _ in range(steps):
        forward, turn, ticks = wheels.command(np.array(action), rng)
        physics.step(forward, turn, ROBOT.control_dt, ROBOT.physics_substeps)
        odometry.update(ticks)
        poses.append(physics.pose)
    return physics, odometry, poses


LATENCY = ROBOT.control_dt / ROBOT.physics_substeps  # a command acts from the 2nd substep


def test_straight_drive_distance() -> None:
    physics, odometry, _ = drive((1.0, 1.0), 50)
    distance = ROBOT.max_speed * (ROBOT.control_dt * 50 - LATENCY)
    x, y, theta = physics.pose
    assert x == pytest.approx(distance, rel=1e-6)
    assert y == pytest.approx(0.0, abs=1e-9) and theta == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(odometry.pose, physics.pose, atol=1e-9)


def test_ideal_odometry_tracks_changing_commands_exactly() -> None:
    physics = PhysicsWorld([], ROBOT.radius, ROBOT.mass, (0.0, 0.0, 0.0))
    wheels = DifferentialDrive(ROBOT, OdometryConfig.ideal())
    odometry = DeadReckoning(ROBOT.wheel_radius, ROBOT.axle_length)
    odometry.reset((0.0, 0.0, 0.0))
    rng = np.random.default_rng(3)
    for _ in range(200):
        forward, turn, ticks = wheels.command(rng.uniform(-1, 1, 2), rng)
        physics.step(forward, turn, ROBOT.control_dt, ROBOT.physics_substeps)
        odometry.update(ticks)
    # Dead reckoning integrates each control step as one arc; physics does it per substep.
    np.testing.assert_allclose(odometry.pose[:2], physics.pose[:2], atol=2e-3)
    assert abs(odometry.pose[2] - physics.pose[2]) < 1e-6


def test_spin_in_place() -> None:
    physics, odometry, _ = drive((-0.5, 0.5), 10)
    rate = 2 * 0.5 * ROBOT.max_speed / ROBOT.axle_length
    x, y, theta = physics.pose
    expected = (rate * (10 * ROBOT.control_dt - LATENCY) + math.pi) % (2 * math.pi) - math.pi
    assert theta == pytest.approx(expected, abs=1e-9)
    assert math.hypot(x, y) < 1e-9


def test_arc_follows_the_circle() -> None:
    left, right = 0.5, 1.0
    physics, odometry, _ = drive((left, right), 30)
    v = 0.5 * (left + right) * ROBOT.max_speed
    w = (right - left) * ROBOT.max_speed / ROBOT.axle_length
    t = 30 * ROBOT.control_dt - LATENCY
    radius = v / w
    x, y, theta = physics.pose
    assert x == pytest.approx(radius * math.sin(w * t), abs=1e-6)
    assert y == pytest.approx(radius * (1 - math.cos(w * t)), abs=1e-6)
    # The first step mixes standstill and arc, which dead reckoning takes as one arc.
    np.testing.assert_allclose(odometry.pose, physics.pose, atol=1e-4)


def distance_to_box(x: float, y: float, box: tuple[float, float, float, float]) -> float:
    dx = max(box[0] - x, 0.0, x - box[2])
    dy = max(box[1] - y, 0.0, y - box[3])
    return math.hypot(dx, dy)


@pytest.mark.parametrize("max_speed", [0.08, 0.5, 1.0])
def test_full_speed_into_a_wall_never_overlaps_it(max_speed: float) -> None:
    global ROBOT
    saved = ROBOT
    ROBOT = RobotConfig(max_speed=max_speed, physics_substeps=max(4, int(max_speed * 50)))
    try:
        wall = (0.2, -50.0, 0.22, 50.0)  # 2 cm thick, too long to drive round
        for heading in (0.0, 0.4, -0.7):
            physics, _, poses = drive((1.0, 1.0), 300, [wall], (0.0, 0.0, heading))
            assert physics.contact_begins >= 1
            for x, y, _ in poses:
                assert distance_to_box(x, y, wall) >= ROBOT.radius
                assert x < wall[0]  # never through
    finally:
        ROBOT = saved


def test_systematic_errors_make_the_estimate_drift() -> None:
    errors = OdometryConfig(
        encoder_resolution=0.0,
        wheel_scale=0.9,
        wheel_diameter_ratio=1.0,
        wheelbase_ratio=1.0,
        slip_std=0.0,
        travel_noise_std=0.0,
    )
    physics = PhysicsWorld([], ROBOT.radius, ROBOT.mass, (0.0, 0.0, 0.0))
    wheels = DifferentialDrive(ROBOT, errors)
    odometry = DeadReckoning(ROBOT.wheel_radius, ROBOT.axle_length)
    odometry.reset((0.0, 0.0, 0.0))
    for _ in range(100):
        forward, turn, ticks = wheels.command(np.array([1.0, 1.0]), np.random.default_rng(0))
        physics.step(forward, turn, ROBOT.control_dt, ROBOT.physics_substeps)
        odometry.update(ticks)
    # Wheels 10 % smaller than nominal: the estimate overshoots by 1/0.9.
    assert odometry.pose[0] == pytest.approx(physics.pose[0] / 0.9, rel=1e-6)


def test_encoder_quantisation_loses_less_than_one_tick() -> None:
    errors = OdometryConfig(
        encoder_resolution=0.0314,
        wheel_scale=1.0,
        wheel_diameter_ratio=1.0,
        wheelbase_ratio=1.0,
        slip_std=0.0,
        travel_noise_std=0.0,
    )
    wheels = DifferentialDrive(ROBOT, errors)
    total = np.zeros(2)
    for _ in range(37):
        _, _, ticks = wheels.command(np.array([0.33, 0.71]), np.random.default_rng(0))
        total += ticks
    np.testing.assert_array_less(np.abs(total - wheels.motor_angle), 0.0314 + 1e-12)
    assert np.all(np.abs(np.round(total / 0.0314) - total / 0.0314) < 1e-6)


def test_the_public_pymunk_path_gives_the_same_motion_and_rays(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Without pymunk's private cffi layer the public API runs instead, with the same results."""
    import copy

    from occgrid_env import physics as physics_module

    walls = [(0.10, -0.2, 0.12, 0.2), (-0.2, 0.08, 0.2, 0.10)]  # a corner ahead and left
    directions = [(math.cos(a), math.sin(a)) for a in np.linspace(-math.pi, math.pi, 24, False)]

    def run() -> list:
        world = PhysicsWorld(walls, ROBOT.radius, ROBOT.mass, (0.0, 0.0, 0.3), ROBOT.contact_skin)
        record: list = []
        for step in range(120):  # into the corner, pressed there, then away
            forward, turn = (0.08, 0.4) if step < 90 else (-0.08, -1.0)
            world.step(forward, turn, ROBOT.control_dt, ROBOT.physics_substeps)
            record += [world.pose, world.cast_ring(directions, ROBOT.radius, 0.2)]
            record.append((world.contact_begins, world.in_contact()))
            if step == 60:  # and a copy taken mid-contact runs on the same path
                world = copy.deepcopy(world)
        return record

    private = run()
    monkeypatch.setattr(physics_module, "_lib", None)
    monkeypatch.setattr(physics_module, "_ffi", None)
    public = run()
    assert public == private
    assert private[-1][0] >= 1 and any(c[1] for c in private[2::3])  # it did hit the walls


def _travel(errors: OdometryConfig, seed: int, steps: int, action: tuple[float, float]) -> tuple:
    """Ground travel (distance, turn) of the actual wheels over ``steps`` commands."""
    wheels = DifferentialDrive(ROBOT, errors)
    rng = np.random.default_rng(seed)
    distance = turn = 0.0
    for _ in range(steps):
        forward, rate, _ = wheels.command(np.array(action), rng)
        distance += forward * ROBOT.control_dt
        turn += rate * ROBOT.control_dt
    return distance, turn


def test_non_systematic_errors_differ_by_seed_around_the_same_mean() -> None:
    """Per-wheel travel noise with variance k |ds|: seeds differ, the mean stays systematic."""
    errors = OdometryConfig(
        encoder_resolution=0.0,
        wheel_scale=0.95,
        wheel_diameter_ratio=1.0,
        wheelbase_ratio=1.0,
        slip_std=0.0,
        travel_noise_std=0.002,
    )
    steps = 125  # 1 m at full speed, nominal
    nominal = steps * ROBOT.control_dt * ROBOT.max_speed
    runs = np.array([_travel(errors, seed, steps, (1.0, 1.0)) for seed in range(300)])
    distance, turn = runs[:, 0], runs[:, 1]
    # The same seed drives the same; different seeds drive differently.
    assert _travel(errors, 7, steps, (1.0, 1.0)) == tuple(runs[7])
    assert len(np.unique(np.round(distance, 9))) == len(distance)
    # Unbiased around the systematic travel (0.95 m), within 4 standard errors.
    expected_std = 0.002 * math.sqrt(0.95 * nominal / 2.0)  # mean of two wheels' errors
    assert abs(distance.mean() - 0.95 * nominal) < 4 * expected_std / math.sqrt(len(distance))
    # The spread grows with the square root of the distance each wheel rolled.
    assert distance.std(ddof=1) == pytest.approx(expected_std, rel=0.15)
    turn_std = 0.002 * math.sqrt(2.0 * 0.95 * nominal) / ROBOT.axle_length
    assert abs(turn.mean()) < 4 * turn_std / math.sqrt(len(turn))
    assert turn.std(ddof=1) == pytest.approx(turn_std, rel=0.15)
    # Standing still rolls nothing and errs by nothing.
    assert _travel(errors, 0, 50, (0.0, 0.0)) == (0.0, 0.0)
