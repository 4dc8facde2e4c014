"""Looking again at what blocked the way: exploration when obstacles may have moved.

An explorer that maps a changing world (the paper's section 6: doors open and close, boxes
move) can find nothing reachable left unexplored while rooms are still unseen: their door
was shut each time the robot looked, so its map shows a wall there. The map is right about
what the robot sensed; it cannot say what the door does now. Wandering finds the door open
only by chance (on the dynamic office, seed 0, the value-iteration explorer wandered for
5.5 of its 10 simulated minutes in the explored part, the last room behind a door it had
seen shut).

:class:`Revisits` keeps, per cell of the explorer's map, when the robot last stood within
``view_distance`` of it (close enough for its sonars to re-sense whatever blocks it), and
when asked names *viewpoints*: reachable cells within ``view_distance`` of unexplored space
that lies right behind the reachable space (within ``view_distance`` less the robot's
diameter of it, so that every such cell has viewpoints a robot's radius deep, not a sliver
at the edge of the reachable space the robot cannot steer into) and is roomy enough to hold
the robot's body (a sliver inside a wall or a hole between beams is not a
room), not looked at since the current round began. Driving to the nearest viewpoint
re-senses the obstacle in front of that space: a door now open reads free at once (the
log-odds clamp bounds how long evidence holds) and the space behind it becomes an ordinary
goal; one still shut is looked at again in the next round. A round ends when no viewpoint is
left; the next starts ``interval`` seconds after the last one began, so every such place is
looked at once per round however far it is, rather than the nearest few over and over.

Nothing here reads the true world: only the explorer's own map and its pose estimate. The
robot cannot tell a door from a wall, so the outside of the outer wall, the inside of a
thick wall and a room behind a door all count; on a static world the rounds only begin
once nothing reachable is left unexplored, when the explorers used to wander.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError

from occgrid_env.mapping import OccupancyGrid

__all__ = ["Revisits", "check_revisit_settings", "convex_hull_mask", "note_view", "roomy"]


def _disc(radius_cells: float) -> np.ndarray:
    reach = int(math.floor(radius_cells + 1e-9))
    rr, cc = np.mgrid[-reach : reach + 1, -reach : reach + 1]
    return np.asarray(rr**2 + cc**2 <= radius_cells**2 + 1e-9)


def roomy(unknown: np.ndarray, radius_cells: float) -> np.ndarray:
    """The cells of ``unknown`` covered by a disc of ``radius_cells`` lying wholly in it.

    A morphological opening by the disc: what is left is space where a body of that radius
    could be, not the slivers and holes a sparse scan leaves.
    """
    unknown = np.asarray(unknown, dtype=bool)
    if radius_cells <= 0:
        return unknown.copy()
    disc = _disc(radius_cells)
    # Outside the array counts as unknown: the grid's edge is no wall the robot has seen.
    pad = disc.shape[0]
    padded = np.pad(unknown, pad, constant_values=True)
    opened = ndimage.binary_dilation(ndimage.binary_erosion(padded, disc), disc)
    return np.asarray(opened[pad:-pad, pad:-pad] & unknown)


def convex_hull_mask(mask: np.ndarray) -> np.ndarray:
    """The cells whose centres lie in the convex hull of the centres of ``mask``'s cells."""
    mask = np.asarray(mask, dtype=bool)
    out = np.zeros_like(mask)
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        return out
    if np.ptp(rows) == 0 or np.ptp(cols) == 0:
        out[rows.min() : rows.max() + 1, cols.min() : cols.max() + 1] = True
        return out
    # Each row's first and last cell are all the hull needs.
    r_all = np.unique(rows)
    first = np.full(mask.shape[0], mask.shape[1])
    last = np.full(mask.shape[0], -1)
    np.minimum.at(first, rows, cols)
    np.maximum.at(last, rows, cols)
    pts = np.concatenate(
        [np.stack([first[r_all], r_all], axis=1), np.stack([last[r_all], r_all], axis=1)]
    ).astype(np.float64)
    try:
        hull = ConvexHull(pts)
    except QhullError:  # all on one line
        out[rows.min() : rows.max() + 1, cols.min() : cols.max() + 1] = True
        return out
    # Facets a x + b y + c <= 0 (x the column, y the row); a convex region meets each row
    # in one interval of columns, bounded by the facets with a != 0.
    a, b, c = (hull.equations[:, k][None, :] for k in range(3))
    y = np.arange(mask.shape[0], dtype=np.float64)[:, None]
    bound = -(b * y + c)
    eps = 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        limit = bound / a
    lo = np.max(np.where(a < -eps, limit, -np.inf), axis=1)
    hi = np.min(np.where(a > eps, limit, np.inf), axis=1)
    flat_ok = np.all(np.where(np.abs(a) <= eps, bound >= -eps, True), axis=1)
    x = np.arange(mask.shape[1], dtype=np.float64)[None, :]
    out = (x >= lo[:, None] - eps) & (x <= hi[:, None] + eps) & flat_ok[:, None]
    return np.asarray(out)


class Revisits:
    """When the robot last looked at each cell, and where to look again.

    Args:
        shape: The explorer's map shape (rows, columns).
        resolution: Its cell side (m).
        view_distance: How close (robot centre to cell centre, m) the robot must come to a
            cell for its sonars to re-sense it.
        body_radius: The robot's radius (m): unexplored space must hold a disc this big to
            be worth a look.
        interval: Seconds from the start of one round to the start of the next.
        control_dt: Seconds per control step.

    Attributes:
        seen: Per cell, the control step when the robot last stood within ``view_distance``
            of it (-1: never).
        round_start: Per tier (0: inside the convex hull of the explored cells, 1: outside
            it), the step its current round began (-1: none yet).
        targets: The unexplored cells the last :meth:`viewpoints` call wanted looked at.
    """

    def __init__(
        self,
        shape: tuple[int, int],
        resolution: float,
        view_distance: float,
        body_radius: float,
        interval: float,
        control_dt: float,
    ) -> None:
        if not (math.isfinite(view_distance) and view_distance > 2 * body_radius + resolution):
            raise ValueError(
                f"view_distance must exceed the robot's diameter ({2 * body_radius} m) plus "
                f"a cell ({resolution} m), got {view_distance}"
            )
        if not (math.isfinite(interval) and interval >= 0):
            raise ValueError(f"revisit interval must be a finite time >= 0 (s), got {interval}")
        self.resolution = float(resolution)
        self.view_distance = float(view_distance)
        self.body_radius = float(body_radius)
        self.interval_steps = int(round(interval / control_dt))
        self.seen = np.full(shape, -1, dtype=np.int64)
        # Per tier (inside the explored space's hull, outside it), its round's first step.
        self.round_start = [-1, -1]
        self.targets = np.zeros(shape, dtype=bool)
        self._view = _disc(view_distance / resolution)

    def note(self, row: int, col: int, step: int) -> None:
        """The robot stands at cell ``(row, col)`` at control step ``step``."""
        half = self._view.shape[0] // 2
        rows, cols = self.seen.shape
        r0, r1 = max(0, row - half), min(rows, row + half + 1)
        c0, c1 = max(0, col - half), min(cols, col + half + 1)
        if r0 >= r1 or c0 >= c1:
            return
        disc = self._view[r0 - row + half : r1 - row + half, c0 - col + half : c1 - col + half]
        self.seen[r0:r1, c0:c1][disc] = step

    def viewpoints(
        self,
        explored: np.ndarray,
        reachable: np.ndarray,
        step: int,
        box: tuple[slice, slice] | None = None,
    ) -> np.ndarray | None:
        """Reachable cells from which to look again at unexplored space behind obstacles.

        Args:
            explored: The explorer's explored mask (the map's shape, or ``box``'s).
            reachable: The cells the robot can reach by its planner's rules (same shape).
            step: The control step now.
            box: The part of the map the two masks cover (all of it if None); the space
                outside it is taken as unexplored and out of reach.

        Returns:
            The viewpoint mask, or ``None`` when there is nothing to look at in this round
            and the next one is not due (or nothing at all is behind the reachable space).
        """
        if not np.any(reachable):
            return None
        res = self.resolution
        seen = self.seen if box is None else self.seen[box]
        # Unexplored space that could hold the robot, within sight of the reachable space.
        to_reachable = ndimage.distance_transform_edt(~reachable) * res
        near = to_reachable <= self.view_distance - 2.0 * self.body_radius
        behind = roomy(~explored, self.body_radius / res) & near
        if not np.any(behind):
            return None
        # Space enclosed by what the robot mapped (a room off a corridor) before the space
        # beyond the mapped outline (most often the world's outside), each in its own rounds.
        inside = convex_hull_mask(explored)
        for tier, cells in enumerate((behind & inside, behind & ~inside)):
            points = self._tier_points(tier, cells, reachable, seen, step)
            if points is not None:
                self.targets = np.zeros(self.seen.shape, dtype=bool)
                self.targets[(slice(None), slice(None)) if box is None else box] = points[1]
                return points[0]
        return None

    def _tier_points(
        self, tier: int, behind: np.ndarray, reachable: np.ndarray, seen: np.ndarray, step: int
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Viewpoints and wanted cells of one tier's round, starting a new round if due."""
        if not np.any(behind):
            return None
        res = self.resolution
        for new_round in (False, True):
            if new_round:
                start = self.round_start[tier]
                if start >= 0 and step - start < self.interval_steps:
                    return None
                self.round_start[tier] = step
            wanted = behind & (seen < self.round_start[tier])
            if not np.any(wanted):
                continue
            to_wanted = ndimage.distance_transform_edt(~wanted) * res
            # (What is left unseen but has no viewpoint, say behind a spot the planner
            # marked as blocked, ends the round as if it had been seen.)
            points = reachable & (to_wanted <= self.view_distance - res)
            if np.any(points):
                return points, wanted
        return None


def check_revisit_settings(revisit_interval: float | None, view_distance: float | None) -> None:
    """The explorers' configs' one check of their ``revisit_interval`` and ``view_distance``.

    Raises:
        ValueError: Naming the setting, unless the interval is None or a finite time >= 0
            (s) and the distance None or finite and > 0 (m).
    """
    if revisit_interval is not None and not (
        math.isfinite(revisit_interval) and revisit_interval >= 0
    ):
        raise ValueError(
            f"revisit_interval must be a time >= 0 (s) or None, got {revisit_interval}"
        )
    if view_distance is not None and not (math.isfinite(view_distance) and view_distance > 0):
        raise ValueError(f"view_distance must be > 0 (m) or None, got {view_distance}")


def note_view(
    revisits: Revisits | None,
    grid: OccupancyGrid,
    pose: np.ndarray,
    step: int,
    *,
    view_distance: float | None,
    body_radius: float,
    max_range: float,
    interval: float,
    control_dt: float,
) -> Revisits:
    """Note what the robot at ``pose`` stands close enough to to re-sense; returns the record.

    The explorers' one way to keep a :class:`Revisits`: ``revisits`` is made anew when there
    is none or the map changed shape. ``view_distance`` None: the robot's radius plus the
    sonar range.
    """
    if revisits is None or revisits.seen.shape != grid.shape:
        view = body_radius + max_range if view_distance is None else view_distance
        revisits = Revisits(grid.shape, grid.resolution, view, body_radius, interval, control_dt)
    row, col = grid.world_to_cell(float(pose[0]), float(pose[1]))
    revisits.note(row, col, step)
    return revisits
