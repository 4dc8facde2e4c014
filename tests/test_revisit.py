"""Looking again at what blocks unexplored space (agents.revisit), on hand-made masks."""

from __future__ import annotations

import numpy as np
import pytest

from agents.revisit import Revisits, convex_hull_mask, roomy

RES = 0.01
RADIUS = 0.0275
VIEW = 0.1775  # the robot's radius plus the sonar range


def corridor_and_room() -> tuple[np.ndarray, np.ndarray]:
    """Explored and reachable masks: a mapped corridor (rows 10..29) on a 60 x 80 grid.

    A wall (rows 30..33) closes it to the south; below lies an unmapped room (rows 34..59).
    North of the corridor an unmapped strip (rows 2..4) is too thin for the robot.
    """
    explored = np.zeros((60, 80), dtype=bool)
    explored[:34, :] = True
    explored[2:5, 5:75] = False
    reachable = np.zeros_like(explored)
    reachable[10:27, 3:77] = True  # the corridor less the inflation along its walls
    return explored, reachable


def test_roomy_keeps_space_the_robot_fits_in_and_drops_slivers() -> None:
    unknown = np.zeros((40, 40), dtype=bool)
    unknown[5:25, 5:25] = True  # a room
    unknown[30:32, :] = True  # a 2-cell sliver
    unknown[5:8, 30:33] = True  # a 3 x 3 hole
    kept = roomy(unknown, RADIUS / RES)
    # All of the room but the very corners, which no disc inside it reaches.
    assert kept[7:23, 5:25].all() and kept[5:25, 7:23].all()
    assert not kept[30:32].any() and not kept[5:8, 30:33].any()


def test_convex_hull_mask() -> None:
    mask = np.zeros((7, 9), dtype=bool)
    mask[1, 1] = mask[1, 7] = mask[5, 4] = True
    hull = convex_hull_mask(mask)
    assert hull[1, 1:8].all() and hull[3, 3:6].all() and hull[5, 4]
    assert not hull[3, 1] and not hull[5, 3] and not hull[0].any() and not hull[6].any()
    line = np.zeros((4, 4), dtype=bool)
    line[1, 1:3] = True
    assert np.array_equal(convex_hull_mask(line), line)
    assert not convex_hull_mask(np.zeros((3, 3), dtype=bool)).any()


def test_viewpoints_face_the_room_behind_the_wall_once_per_round() -> None:
    explored, reachable = corridor_and_room()
    looks = Revisits(explored.shape, RES, VIEW, RADIUS, interval=30.0, control_dt=0.1)
    points = looks.viewpoints(explored, reachable, step=0)
    assert points is not None and not (points & ~reachable).any()
    # The viewpoints lie along the corridor's south side, within sight of the room; the
    # room is what is wanted, not the thin strip to the north.
    rows = np.nonzero(points)[0]
    assert rows.min() >= 34 - int(VIEW / RES) and rows.max() == 26
    assert looks.targets[34:45].any() and not looks.targets[:34].any()
    # Standing at viewpoints all along the corridor looks at the whole room's edge: the
    # round is over, and the next one is not due before 30 s (300 steps).
    for col in range(0, 80, 5):
        looks.note(25, col, step=10)
    assert looks.viewpoints(explored, reachable, step=20) is None
    assert looks.viewpoints(explored, reachable, step=299) is None
    again = looks.viewpoints(explored, reachable, step=300)
    assert again is not None and np.array_equal(again, points)


def test_what_was_looked_at_leaves_the_round_and_the_rest_stays() -> None:
    explored, reachable = corridor_and_room()
    looks = Revisits(explored.shape, RES, VIEW, RADIUS, interval=30.0, control_dt=0.1)
    first = looks.viewpoints(explored, reachable, step=0)
    assert first is not None
    looks.note(25, 5, step=1)  # the west end looked at
    rest = looks.viewpoints(explored, reachable, step=2)
    assert rest is not None and rest[:, 60:].any() and not rest[:, :3].any()
    assert looks.round_start == [-1, 0]  # still the first round (beyond the mapped hull)


def test_nothing_behind_a_closed_room_and_bad_settings() -> None:
    explored = np.ones((30, 30), dtype=bool)
    reachable = np.zeros_like(explored)
    reachable[5:25, 5:25] = True
    looks = Revisits(explored.shape, RES, VIEW, RADIUS, interval=30.0, control_dt=0.1)
    assert looks.viewpoints(explored, reachable, step=0) is None
    assert looks.viewpoints(explored, np.zeros_like(explored), step=0) is None
    with pytest.raises(ValueError, match="view_distance must exceed the robot's diameter"):
        Revisits((5, 5), RES, 0.05, RADIUS, interval=30.0, control_dt=0.1)
    with pytest.raises(ValueError, match="revisit interval"):
        Revisits((5, 5), RES, VIEW, RADIUS, interval=float("nan"), control_dt=0.1)
