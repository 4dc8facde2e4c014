"""Loop closure for the own map: a pose graph over the scan-matched trajectory.

:class:`~agents.scan_matching.CorrelativeMapper` corrects each scan against the map drawn so
far, so an error made where no wall was in reach is drawn into the map and later scans are
matched to it: it tracks, but it never undoes. This module adds the back end of graph SLAM
(Lu and Milios 1997; in the form Cartographer uses, Hess et al., ICRA 2016):

* the trajectory is cut into *nodes* (one every ``node_interval`` steps) and the nodes into
  *submaps* (``submap_nodes`` consecutive nodes with the echoes their steps saw, drawn in the
  frame of the submap's first node);
* consecutive nodes are joined by the front end's relative motion, which is locally good;
* when the robot comes back to a place an older submap covers, the echoes of its last few
  steps are matched against that submap by an exhaustive correlative search over a wide
  window with no prior (:func:`~agents.scan_matching.correlative_search`): an accepted
  match is a *loop-closure* constraint between the node and the submap;
* :class:`PoseGraph` then moves all nodes to agree with all constraints at once
  (Gauss-Newton on the sparse normal equations), and the map and the matching field are
  redrawn from every stored scan at the corrected poses, so walls drawn while the pose was
  off move to where they belong.

Everything here uses only what a robot has: the ranges, the odometry and its own map.

**Experimental: it does not help yet.** Measured on two procedural 1.5 m layouts
(value iteration, 300 simulated s, default odometry), the own map's occupied F1 was 0.36 and
0.52 with it against 0.61 and 0.58 with the front end alone. The loop closures are not
accurate enough: against the true relative poses their errors had a median of 13-20 mm
and 1-2 degrees (90th percentile 28-32 mm, 2.4-5.6 degrees), because a submap drawn at
the front end's poses is itself bent by the heading errors the front end makes between
walls. A closure that is off by 2 cm cannot bring a map within 2 cm. What would: submaps
whose poses come from a smoother over odometry and matches rather than from the filter
alone, point-to-line residuals that do not pull along a wall, and closures checked against
each other before they enter the graph. :class:`PoseGraph` itself is exact (tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.linalg import spsolve

from agents.scan_matching import (
    CorrelativeConfig,
    CorrelativeMapper,
    LikelihoodField,
    compose,
    correlative_search,
    cost_terms,
    relative,
)
from occgrid_env.mapping import OccupancyGrid
from occgrid_env.robot import wrap_angle

__all__ = ["LoopClosingConfig", "LoopClosingMapper", "PoseGraph"]


# -------------------------------------------------------------------------- graph


class PoseGraph:
    """A 2-D pose graph: nodes ``(x, y, theta)`` and relative-pose constraints between them.

    A constraint ``(i, j, z, information)`` says that node ``j`` seen from node ``i`` is at
    ``z`` (:func:`~agents.scan_matching.relative`), with a 3 x 3 information matrix (inverse
    covariance; it may be singular, e.g. a corridor fixes nothing along it). Node 0 is held
    fixed: the start pose is known.
    """

    def __init__(self) -> None:
        self.poses = np.zeros((0, 3))
        self._i: list[int] = []
        self._j: list[int] = []
        self._z: list[np.ndarray] = []
        self._info: list[np.ndarray] = []

    @property
    def n_nodes(self) -> int:
        """How many nodes the graph holds."""
        return int(self.poses.shape[0])

    @property
    def n_edges(self) -> int:
        """How many constraints the graph holds."""
        return len(self._i)

    def add_node(self, pose: np.ndarray) -> int:
        """Append a node at ``pose``; returns its index."""
        self.poses = np.vstack([self.poses, np.asarray(pose, dtype=np.float64)[None, :3]])
        return self.n_nodes - 1

    def add_edge(self, i: int, j: int, z: np.ndarray, information: np.ndarray) -> None:
        """Constrain node ``j`` to lie at ``z`` in the frame of node ``i``."""
        if not (0 <= i < self.n_nodes and 0 <= j < self.n_nodes and i != j):
            raise ValueError(f"edge ({i}, {j}) must join two distinct nodes of {self.n_nodes}")
        info = np.asarray(information, dtype=np.float64)
        if info.shape != (3, 3) or not np.all(np.isfinite(info)):
            raise ValueError(f"information must be a finite 3 x 3 matrix, got {info!r}")
        self._i.append(int(i))
        self._j.append(int(j))
        self._z.append(np.asarray(z, dtype=np.float64)[:3].copy())
        self._info.append(0.5 * (info + info.T))

    def residuals(self, poses: np.ndarray | None = None) -> np.ndarray:
        """Each constraint's error ``relative(x_i, x_j) - z`` (angle wrapped), ``(m, 3)``."""
        x = self.poses if poses is None else poses
        i, j = np.asarray(self._i), np.asarray(self._j)
        z = np.asarray(self._z)
        c, s = np.cos(x[i, 2]), np.sin(x[i, 2])
        dx, dy = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1]
        e = np.stack([c * dx + s * dy - z[:, 0], -s * dx + c * dy - z[:, 1], x[j, 2] - x[i, 2]])
        e[2] = wrap_angle(e[2] - z[:, 2])
        return e.T

    def cost(self, poses: np.ndarray | None = None) -> float:
        """Half the summed squared Mahalanobis errors."""
        if not self._i:
            return 0.0
        e = self.residuals(poses)
        return float(0.5 * np.einsum("ma,mab,mb->", e, np.asarray(self._info), e))

    def optimize(self, iterations: int = 10, tolerance: float = 1e-6) -> float:
        """Gauss-Newton on all constraints, node 0 fixed; returns the largest node shift (m).

        Stops early once no node moves more than ``tolerance`` (m, or rad) in an iteration.
        """
        n = self.n_nodes
        if n < 2 or not self._i:
            return 0.0
        i, j = np.asarray(self._i), np.asarray(self._j)
        info = np.asarray(self._info)
        start = self.poses.copy()
        x = start.copy()
        m = i.size
        for _ in range(iterations):
            e = self.residuals(x)
            c, s = np.cos(x[i, 2]), np.sin(x[i, 2])
            dx, dy = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1]
            a = np.zeros((m, 3, 3))  # d e / d x_i
            b = np.zeros((m, 3, 3))  # d e / d x_j
            a[:, 0, 0], a[:, 0, 1], a[:, 0, 2] = -c, -s, -s * dx + c * dy
            a[:, 1, 0], a[:, 1, 1], a[:, 1, 2] = s, -c, -c * dx - s * dy
            a[:, 2, 2] = -1.0
            b[:, 0, 0], b[:, 0, 1] = c, s
            b[:, 1, 0], b[:, 1, 1] = -s, c
            b[:, 2, 2] = 1.0
            blocks = {
                "ii": np.einsum("mka,mkl,mlb->mab", a, info, a),
                "ij": np.einsum("mka,mkl,mlb->mab", a, info, b),
                "jj": np.einsum("mka,mkl,mlb->mab", b, info, b),
            }
            grad_i = np.einsum("mka,mkl,ml->ma", a, info, e)
            grad_j = np.einsum("mka,mkl,ml->ma", b, info, e)
            rows, cols, vals = [], [], []
            for key, (r_node, c_node) in {"ii": (i, i), "ij": (i, j), "jj": (j, j)}.items():
                block = blocks[key]
                rr = 3 * r_node[:, None, None] + np.arange(3)[None, :, None]
                cc = 3 * c_node[:, None, None] + np.arange(3)[None, None, :]
                rr, cc = np.broadcast_arrays(rr, cc)
                rows += [rr.ravel(), (cc.ravel() if key == "ij" else np.zeros(0, int))]
                cols += [cc.ravel(), (rr.ravel() if key == "ij" else np.zeros(0, int))]
                vals += [block.ravel(), (block.ravel() if key == "ij" else np.zeros(0))]
            # Node 0 is fixed: a stiff prior on it keeps the system well posed.
            rows.append(np.arange(3))
            cols.append(np.arange(3))
            vals.append(np.full(3, 1e12))
            h = coo_matrix(
                (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                shape=(3 * n, 3 * n),
            ).tocsc()
            # A node no constraint fixes in some direction (a corridor) stays put there.
            h = (
                h
                + coo_matrix(
                    (np.full(3 * n, 1e-6), (np.arange(3 * n), np.arange(3 * n))), shape=h.shape
                ).tocsc()
            )
            g = np.zeros(3 * n)
            np.add.at(g, (3 * i[:, None] + np.arange(3)).ravel(), grad_i.ravel())
            np.add.at(g, (3 * j[:, None] + np.arange(3)).ravel(), grad_j.ravel())
            step = -spsolve(h, g).reshape(n, 3)
            step[0] = 0.0
            x = x + step
            x[:, 2] = wrap_angle(x[:, 2])
            if float(np.abs(step).max()) < tolerance:
                break
        self.poses = x
        shift = np.hypot(x[:, 0] - start[:, 0], x[:, 1] - start[:, 1])
        return float(shift.max())


# ------------------------------------------------------------------------- mapper


@dataclass(frozen=True)
class LoopClosingConfig:
    """Settings of :class:`LoopClosingMapper`'s back end.

    Attributes:
        front: The front end's (:class:`~agents.scan_matching.CorrelativeMapper`) settings.
        node_interval: Steps per node.
        submap_nodes: Nodes per submap.
        history_steps: Steps whose echoes, placed by the front end's relative poses, form
            a node's query scan for loop closure (24 short beams see little at once).
        min_query_points: Fewer query points: no loop-closure search.
        closure_gap: Submaps younger than this many submaps before the node's own are not
            searched (they are the front end's own recent map).
        search_radius: A submap is searched when the node lies within this of its echoes'
            bounding box (m), by the current estimates.
        window_xy: Half width of the loop-closure search in position (m).
        window_theta: Half width in heading (rad).
        inlier_distance: A query point within this of a submap wall counts as fitting (m).
        min_inliers: Least number of fitting points for a match.
        min_inlier_fraction: Least fraction of fitting points among those that lie inside
            the submap's drawn area.
        closure_sigma: Standard deviation of a fitting point's distance, as the
            constraint's information weighs it (m); larger than the sonar's noise since the
            points of a query share their errors.
        sequential_sigma: Standard deviations (position m, heading rad) of the front end's
            relative motion between consecutive nodes, plus ``sequential_per_metre`` times
            the distance moved.
        sequential_per_metre: Growth of those deviations per metre moved (fraction).
        min_shift: Redraw the map only when optimisation moved a node by more than this (m).
        closure_interval: Nodes between two loop-closure searches.
    """

    front: CorrelativeConfig = CorrelativeConfig()
    node_interval: int = 5
    submap_nodes: int = 10
    history_steps: int = 30
    min_query_points: int = 30
    closure_gap: int = 2
    search_radius: float = 0.05
    window_xy: float = 0.08
    window_theta: float = math.radians(8.0)
    inlier_distance: float = 0.01
    min_inliers: int = 30
    min_inlier_fraction: float = 0.8
    closure_sigma: float = 0.02
    sequential_sigma: tuple[float, float] = (0.001, 0.01)
    sequential_per_metre: float = 0.05
    min_shift: float = 0.003
    closure_interval: int = 4

    def __post_init__(self) -> None:
        for name in ("node_interval", "submap_nodes", "history_steps", "closure_interval"):
            if not int(getattr(self, name)) >= 1:
                raise ValueError(f"{name} must be an integer >= 1, got {getattr(self, name)}")
        for name in ("search_radius", "window_xy", "window_theta", "inlier_distance"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0 < self.min_inlier_fraction <= 1:
            raise ValueError(
                f"min_inlier_fraction must be in (0, 1], got {self.min_inlier_fraction}"
            )
        if self.closure_gap < 1:
            raise ValueError(f"closure_gap must be >= 1, got {self.closure_gap}")


@dataclass
class _Submap:
    """A finished submap: its first node, its echoes' field (in that node's frame)."""

    anchor: int
    nodes: range
    field: LikelihoodField
    box: tuple[float, float, float, float]  # echoes' bounding box, anchor frame (m)


class LoopClosingMapper(CorrelativeMapper):
    """:class:`~agents.scan_matching.CorrelativeMapper` with loop closure on a pose graph.

    The same interface as the explorers' other own mappers (``update``, ``grid``, ``pose``,
    ``near_echoes``, ``reset``). See the module docstring for the method.

    Args:
        like: A grid whose lattice and settings the map copies (the env's belief grid).
        beam_angles: Sonar directions relative to the heading (rad).
        body_radius: Radius at which the sonars sit (m).
        max_range: Sonar range; a reading of it is no echo (m).
        config: Front- and back-end settings.

    Attributes:
        graph: The pose graph of the nodes.
        closures: Accepted loop closures, as ``(node, submap anchor node)`` pairs.
        redraws: How many times the map was redrawn after the graph moved.
    """

    def __init__(
        self,
        like: OccupancyGrid,
        beam_angles: np.ndarray,
        body_radius: float,
        max_range: float,
        config: LoopClosingConfig | None = None,
    ) -> None:
        self.back = config or LoopClosingConfig()
        super().__init__(like, beam_angles, body_radius, max_range, self.back.front)
        self._clear_graph()

    def _clear_graph(self) -> None:
        self.graph = PoseGraph()
        self.closures: list[tuple[int, int]] = []
        self.redraws = 0
        # Per step: its ranges, its node, and its pose in that node's frame (front end).
        self._ranges: list[np.ndarray] = []
        self._step_node: list[int] = []
        self._step_offset: list[np.ndarray] = []
        # The front end's pose of the newest node, in the front end's current frame.
        self._node_front: np.ndarray | None = None
        self._submaps: list[_Submap] = []
        self._last_search = -1

    def reset(self) -> None:
        """Forget the map, the pose and the graph."""
        super().reset()
        self._clear_graph()

    # ----------------------------------------------------------------- step

    def update(self, odometry_pose: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        """Front end, then the graph: a node, a loop-closure search, a redraw if it moved."""
        pose = super().update(odometry_pose, ranges)
        back = self.back
        step = len(self._ranges)
        if step % back.node_interval == 0:
            node = self.graph.add_node(pose)
            if node > 0:
                assert self._node_front is not None
                z = relative(self._node_front, pose)
                self.graph.add_edge(node - 1, node, z, self._sequential_information(z))
            self._node_front = pose.copy()
            if node > 0 and node % back.submap_nodes == 0:
                self._finish_submap(node - back.submap_nodes, node)
            if node - self._last_search >= back.closure_interval:
                self._last_search = node
                if self._close_loops(node):
                    self._optimize()
        assert self._node_front is not None
        self._ranges.append(np.asarray(ranges, dtype=np.float64).copy())
        self._step_node.append(self.graph.n_nodes - 1)
        assert self.pose is not None
        self._step_offset.append(relative(self._node_front, self.pose))
        return self.pose.copy()

    def _sequential_information(self, z: np.ndarray) -> np.ndarray:
        sigma_xy, sigma_t = self.back.sequential_sigma
        moved = math.hypot(z[0], z[1]) + 0.03 * abs(z[2])
        k = self.back.sequential_per_metre * moved
        return np.diag(
            [1.0 / (sigma_xy + k) ** 2, 1.0 / (sigma_xy + k) ** 2, 1.0 / (sigma_t + k) ** 2]
        )

    # ------------------------------------------------------------- geometry

    def _step_pose(self, step: int, poses: np.ndarray | None = None) -> np.ndarray:
        nodes = self.graph.poses if poses is None else poses
        return compose(nodes[self._step_node[step]], self._step_offset[step])

    def _points_in_frame(self, steps: range, frame: np.ndarray) -> np.ndarray:
        """Echo points of ``steps`` (at their current poses) in the frame of ``frame``."""
        out = []
        for step in steps:
            points = self._echo_points(self._ranges[step])
            if not points.size:
                continue
            local = relative(frame, self._step_pose(step))
            c, s = math.cos(local[2]), math.sin(local[2])
            out.append(
                np.stack(
                    [
                        local[0] + c * points[:, 0] - s * points[:, 1],
                        local[1] + s * points[:, 0] + c * points[:, 1],
                    ],
                    axis=1,
                )
            )
        return np.concatenate(out) if out else np.zeros((0, 2))

    def _steps_of_nodes(self, nodes: range) -> range:
        first = nodes.start * self.back.node_interval
        last = min(len(self._ranges), nodes.stop * self.back.node_interval)
        return range(first, last)

    def _finish_submap(self, first: int, stop: int) -> None:
        anchor = self.graph.poses[first]
        points = self._points_in_frame(self._steps_of_nodes(range(first, stop)), anchor)
        if points.shape[0] < self.back.min_query_points:
            return
        cfg = self.config
        margin = cfg.reach + self.back.window_xy
        lo = points.min(axis=0) - margin
        hi = points.max(axis=0) + margin
        res = self.field.resolution
        shape = (int(math.ceil((hi[1] - lo[1]) / res)), int(math.ceil((hi[0] - lo[0]) / res)))
        field = LikelihoodField(shape, res, (float(lo[0]), float(lo[1])), cfg.reach, cfg.reach)
        field.insert(points[:, 0], points[:, 1])
        field.refresh((slice(None), slice(None)))
        box = (
            float(points[:, 0].min()),
            float(points[:, 1].min()),
            float(points[:, 0].max()),
            float(points[:, 1].max()),
        )
        self._submaps.append(_Submap(first, range(first, stop), field, box))

    # --------------------------------------------------------- loop closure

    def _close_loops(self, node: int) -> bool:
        """Search the older submaps near ``node``; True if a constraint was added."""
        back = self.back
        own_submap = node // back.submap_nodes
        candidates = [
            sub
            for sub in self._submaps
            if sub.anchor // back.submap_nodes < own_submap - back.closure_gap
        ]
        if not candidates:
            return False
        steps = range(max(0, len(self._ranges) - back.history_steps), len(self._ranges))
        here = self.graph.poses[node]
        # The query: echoes of the last steps, in this node's frame (the newest step's pose
        # is the front end's; the node was made from it).
        query = self._points_in_frame(steps, here)
        if query.shape[0] < back.min_query_points:
            return False
        added = False
        for sub in candidates:
            guess = relative(self.graph.poses[sub.anchor], here)
            xmin, ymin, xmax, ymax = sub.box
            r = back.search_radius
            if not (xmin - r <= guess[0] <= xmax + r and ymin - r <= guess[1] <= ymax + r):
                continue
            found = self._match_submap(sub, query, guess)
            if found is None:
                continue
            z, info = found
            self.graph.add_edge(sub.anchor, node, z, info)
            self.closures.append((node, sub.anchor))
            added = True
        return added

    def _match_submap(
        self, sub: _Submap, query: np.ndarray, guess: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray] | None:
        back, cfg = self.back, self.config
        best, _ = correlative_search(
            sub.field,
            query,
            guess,
            np.zeros((3, 3)),
            (back.window_xy, back.window_theta),
            (cfg.step_xy, cfg.step_theta),
            1.0,
            levels=4,
        )
        offset = best - guess
        if (
            max(abs(offset[0]), abs(offset[1])) >= back.window_xy - cfg.step_xy
            or abs(wrap_angle(float(offset[2]))) >= back.window_theta - cfg.step_theta
        ):
            return None  # on the window's edge: the true pose may lie outside it
        c, s = math.cos(best[2]), math.sin(best[2])
        px = best[0] + c * query[:, 0] - s * query[:, 1]
        py = best[1] + s * query[:, 0] + c * query[:, 1]
        xmin, ymin, xmax, ymax = sub.box
        inside = (px >= xmin) & (px <= xmax) & (py >= ymin) & (py <= ymax)
        f = sub.field
        col = np.clip(((px - f.origin[0]) / f.resolution).astype(int), 0, f.shape[1] - 1)
        row = np.clip(((py - f.origin[1]) / f.resolution).astype(int), 0, f.shape[0] - 1)
        fits = f.hits[row, col] <= back.inlier_distance**2
        n_fit = int(fits.sum())
        n_inside = int(inside.sum())
        if n_fit < back.min_inliers or n_fit < back.min_inlier_fraction * max(n_inside, 1):
            return None
        weight = 0.5 / back.closure_sigma**2
        hess, _, _ = cost_terms(sub.field, query, best, (cfg.step_xy, cfg.step_theta))
        return best, weight * hess + np.diag([1e-6, 1e-6, 1e-6])

    # ------------------------------------------------------------- optimise

    def _optimize(self) -> None:
        """Optimise the graph; move the front end and redraw the map if nodes moved."""
        newest = self.graph.n_nodes - 1
        before = self.graph.poses[newest].copy()
        shift = self.graph.optimize()
        if shift <= self.back.min_shift:
            return
        after = self.graph.poses[newest]
        # The front end continues from the corrected newest node: move its state by the
        # rigid motion that took the node from where it was to where it is now.
        assert self.filter is not None and self._node_front is not None
        delta = wrap_angle(float(after[2] - before[2]))
        moved = compose(after, relative(before, self.filter.pose))
        self.filter.state[:3] = moved
        c, s = math.cos(delta), math.sin(delta)
        rot = np.eye(6)
        rot[:2, :2] = [[c, -s], [s, c]]
        self.filter.cov = rot @ self.filter.cov @ rot.T
        self.pose = self.filter.pose
        self._node_front = after.copy()
        self._redraw()

    def _redraw(self) -> None:
        """Draw the map, the echo counts and the matching field again from every scan."""
        self.redraws += 1
        self.grid.reset()
        self.hits.fill(0.0)
        self.field.reset()
        xs, ys, pairs = [], [], []
        base = 0
        for step, ranges in enumerate(self._ranges):
            pose = self._step_pose(step)
            self.beams.update(self.grid, pose, ranges)
            points = self._echo_points(ranges)
            if not points.size:
                continue
            c, s = math.cos(pose[2]), math.sin(pose[2])
            xs.append(pose[0] + c * points[:, 0] - s * points[:, 1])
            ys.append(pose[1] + s * points[:, 0] + c * points[:, 1])
            pairs.append(self._segments(ranges, points) + base)
            base += points.shape[0]
        if xs:
            x, y = np.concatenate(xs), np.concatenate(ys)
            flat, inside = self.grid.flat_cells(x, y)
            np.add.at(self.hits.reshape(-1), flat[inside], 1.0)
            self.field.insert(x, y, np.concatenate(pairs))
        reach = self._NEAR_REACH
        self._near[:] = ndimage.maximum_filter(self.hits, size=2 * reach + 1) > 0
        free = self._known_free((slice(None), slice(None)))
        rows, cols = np.indices(free.shape).reshape(2, -1)
        self.field.set_known_free_blocks(rows, cols, free.ravel(), self._sub)
        self._free_seen[:] = free
