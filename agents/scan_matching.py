"""Scan-to-map matching with online odometry calibration, for short, sparse range scans.

The pieces, usable on their own:

* :class:`LikelihoodField`: the map the scans are matched against, a lattice holding for each
  cell the best Gaussian score ``exp(-d^2 / 2 sigma^2)`` of its distance ``d`` to any echo
  point inserted so far (a max, not a sum: a wall sampled densely or sparsely scores the
  same), floored at ``unknown_score`` wherever the occupancy grid has not seen free space.
  That floor matters with 15 cm sonars: at every step the foremost echo on a side wall
  lies a few millimetres beyond the wall drawn so far; scored as a miss, it would pull each
  pose back along the track, towards the drawn part. A point in space never seen says
  nothing for or against a pose, so it scores like a point on a wall.
* :func:`correlative_search`: an exhaustive search over an ``(x, y, theta)`` window around a
  prediction (Olson, "Real-time correlative scan matching", ICRA 2009), coarse to fine:
  each level halves the steps around the best candidate of the level before, so a window
  of +-4 cm and +-6 deg costs a few thousand point look-ups instead of a million. The score
  of a candidate is the squared miss of its points plus the Mahalanobis distance to the
  prediction, so a corridor (where the scan fixes nothing along the track) leaves the pose
  where odometry put it.
* :func:`cost_terms`: the gradient and Hessian of the match cost at a pose, by central
  differences over a stencil of a few field cells, for a sub-cell refinement and for the
  information the scan carries in each direction.
* :class:`CalibratingFilter`: an extended Kalman filter over the pose *and* the odometry's
  systematic factors (distance scale, turn scale, and the turn per metre that unequal wheel
  diameters cause; Borenstein's E_d and E_b). Each step predicts with the corrected
  odometry increment; the scan match then enters as an information-form update with the
  matcher's Hessian, so a scan that only fixes the position across a corridor corrects only
  that, and a wall ahead (which fixes the distance travelled) also corrects the distance
  scale through the correlation the prediction built up. Calibrated, the odometry drifts
  little where no wall is in view.

Everything here uses only what a robot has: the ranges, the odometry and its own map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as dataclass_field

import numpy as np
from numba import njit
from scipy import ndimage

from agents.kernels import near_in_box, stamp_near_cell
from agents.wall_heading import WallHeading, WallHeadingConfig
from occgrid_env.mapping import BeamModel, OccupancyGrid
from occgrid_env.robot import wrap_angle

__all__ = [
    "CalibratingFilter",
    "CorrelativeConfig",
    "CorrelativeMapper",
    "FilterConfig",
    "LikelihoodField",
    "correlative_search",
    "cost_terms",
    "compose",
    "odometry_increment",
    "relative",
]


# ------------------------------------------------------------------------ kernels


@njit(cache=True, nogil=True)
def _stamp(
    field: np.ndarray,
    known_free: np.ndarray,
    values: np.ndarray,
    cap: float,
    unknown: float,
    ax: np.ndarray,
    ay: np.ndarray,
    bx: np.ndarray,
    by: np.ndarray,
    x0: float,
    y0: float,
    res: float,
    reach: int,
) -> None:
    """Lower each cell near a segment to its squared distance to that segment (m^2).

    The cell's cost in ``values`` follows: the new distance, at most the cell's ceiling
    (``cap`` where ``known_free``, else ``unknown``).
    """
    rows, cols = field.shape
    for k in range(ax.size):
        ex = bx[k] - ax[k]
        ey = by[k] - ay[k]
        length2 = ex * ex + ey * ey
        ua = (ax[k] - x0) / res - 0.5
        va = (ay[k] - y0) / res - 0.5
        ub = (bx[k] - x0) / res - 0.5
        vb = (by[k] - y0) / res - 0.5
        c_lo = max(0, int(math.floor(min(ua, ub))) - reach)
        c_hi = min(cols, int(math.floor(max(ua, ub))) + reach + 2)
        r_lo = max(0, int(math.floor(min(va, vb))) - reach)
        r_hi = min(rows, int(math.floor(max(va, vb))) + reach + 2)
        for r in range(r_lo, r_hi):
            py = y0 + (r + 0.5) * res
            for c in range(c_lo, c_hi):
                px = x0 + (c + 0.5) * res
                dx = px - ax[k]
                dy = py - ay[k]
                if length2 > 0.0:
                    t = (dx * ex + dy * ey) / length2
                    t = min(max(t, 0.0), 1.0)
                    dx -= t * ex
                    dy -= t * ey
                value = dx * dx + dy * dy
                if value < field[r, c]:
                    field[r, c] = value
                    ceiling = cap if known_free[r, c] else unknown
                    values[r, c] = value if value < ceiling else ceiling


@njit(cache=True, nogil=True)
def _set_blocks(
    rows: np.ndarray,
    cols: np.ndarray,
    flags: np.ndarray,
    k: int,
    known_free: np.ndarray,
    hits: np.ndarray,
    values: np.ndarray,
    cap: float,
    unknown: float,
) -> None:
    """Block ``(rows[i], cols[i])`` of ``k`` x ``k`` cells: flag ``flags[i]``, and its costs."""
    for i in range(rows.size):
        _set_block(rows[i], cols[i], flags[i], k, known_free, hits, values, cap, unknown)


@njit(cache=True, nogil=True)
def _set_block(
    row: int,
    col: int,
    seen: bool,
    k: int,
    known_free: np.ndarray,
    hits: np.ndarray,
    values: np.ndarray,
    cap: float,
    unknown: float,
) -> None:
    """Block ``(row, col)`` of ``k`` x ``k`` cells: flag ``seen``, and its costs."""
    ceiling = cap if seen else unknown
    for a in range(k):
        r = row * k + a
        for b in range(k):
            c = col * k + b
            known_free[r, c] = seen
            h = hits[r, c]
            values[r, c] = h if h < ceiling else ceiling


@njit(cache=True, nogil=True)
def _erode_square(free: np.ndarray, m: int) -> np.ndarray:
    """Cells whose ``(2 m + 1)``-square neighbourhood is all free (outside counts as not).

    ``scipy.ndimage.binary_erosion(free, ones((2 m + 1,) * 2), border_value=0)``, as two
    passes of a running count of free cells.
    """
    rows, cols = free.shape
    across = np.zeros((rows, cols), dtype=np.bool_)
    width = 2 * m + 1
    for r in range(rows):
        run = 0
        for c in range(cols):
            run = run + 1 if free[r, c] else 0
            if run >= width:
                across[r, c - m] = True
    out = np.zeros((rows, cols), dtype=np.bool_)
    for c in range(cols):
        run = 0
        for r in range(rows):
            run = run + 1 if across[r, c] else 0
            if run >= width:
                out[r - m, c] = True
    return out


@njit(cache=True, nogil=True)
def _seen_free(
    explored: np.ndarray,
    log_odds: np.ndarray,
    r0: int,
    r1: int,
    c0: int,
    c1: int,
    margin: int,
) -> np.ndarray:
    """Map cells of rows ``r0:r1``, columns ``c0:c1`` seen free, at least ``margin`` inside.

    Explored with negative log-odds and, with ``margin > 0``, the ``(2 margin + 1)``-square
    neighbourhood in the box too (:func:`_erode_square`).
    """
    free = np.empty((r1 - r0, c1 - c0), dtype=np.bool_)
    for r in range(r0, r1):
        for c in range(c0, c1):
            free[r - r0, c - c0] = explored[r, c] and log_odds[r, c] < 0
    return _erode_square(free, margin) if margin > 0 else free


@njit(cache=True, nogil=True)
def _refresh_known_free(
    explored: np.ndarray,
    log_odds: np.ndarray,
    free_seen: np.ndarray,
    r0: int,
    r1: int,
    c0: int,
    c1: int,
    margin: int,
    sub: int,
    known_free: np.ndarray,
    hits: np.ndarray,
    values: np.ndarray,
    cap: float,
    unknown: float,
) -> None:
    """The map's free cells of rows ``r0:r1``, columns ``c0:c1`` into the field's flags.

    Seen free as :func:`_seen_free` says; only cells whose flag changed (``free_seen``,
    updated here) set their ``sub`` x ``sub`` field block (:func:`_set_block`).
    """
    free = _seen_free(explored, log_odds, r0, r1, c0, c1, margin)
    for r in range(r0, r1):
        for c in range(c0, c1):
            seen = free[r - r0, c - c0]
            if seen == free_seen[r, c]:
                continue
            free_seen[r, c] = seen
            _set_block(r, c, seen, sub, known_free, hits, values, cap, unknown)


@njit(cache=True, nogil=True)
def _bilinear(field: np.ndarray, u: float, v: float, outside: float) -> tuple[float, float, float]:
    """Value and gradient (per cell) of the field at lattice coordinates."""
    rows, cols = field.shape
    c0 = int(math.floor(u))
    r0 = int(math.floor(v))
    if c0 < 0 or r0 < 0 or c0 + 1 >= cols or r0 + 1 >= rows:
        return outside, 0.0, 0.0
    fu = u - c0
    fv = v - r0
    a = field[r0, c0]
    b = field[r0, c0 + 1]
    c = field[r0 + 1, c0]
    d = field[r0 + 1, c0 + 1]
    value = (1 - fv) * ((1 - fu) * a + fu * b) + fv * ((1 - fu) * c + fu * d)
    du = (1 - fv) * (b - a) + fv * (d - c)
    dv = (1 - fu) * (c - a) + fu * (d - b)
    return value, du, dv


@njit(cache=True, nogil=True)
def _search_level(
    field: np.ndarray,
    x0: float,
    y0: float,
    res: float,
    outside: float,
    px: np.ndarray,
    py: np.ndarray,
    weight: float,
    cx: float,
    cy: float,
    ct: float,
    step_xy: float,
    step_t: float,
    n_xy: int,
    n_t: int,
    mx: float,
    my: float,
    mt: float,
    prior_info: np.ndarray,
) -> tuple[float, float, float, float]:
    """Best pose on a ``(2 n_xy + 1)^2 (2 n_t + 1)`` lattice of candidates around ``c``.

    Cost of a candidate: ``weight`` times the summed field (squared distances) at its
    points, plus half the quadratic form of ``prior_info`` in its offset from the
    prediction ``m``.
    """
    inv = 1.0 / res
    best = (cx, cy, ct, math.inf)
    n = px.size
    qx = np.empty(n)
    qy = np.empty(n)
    for it in range(-n_t, n_t + 1):
        t = ct + it * step_t
        cs = math.cos(t)
        sn = math.sin(t)
        for k in range(n):
            qx[k] = cs * px[k] - sn * py[k]
            qy[k] = sn * px[k] + cs * py[k]
        dt = t - mt
        for ix in range(-n_xy, n_xy + 1):
            x = cx + ix * step_xy
            dx = x - mx
            for iy in range(-n_xy, n_xy + 1):
                y = cy + iy * step_xy
                dy = y - my
                prior = 0.5 * (
                    prior_info[0, 0] * dx * dx
                    + prior_info[1, 1] * dy * dy
                    + prior_info[2, 2] * dt * dt
                    + 2.0 * prior_info[0, 1] * dx * dy
                    + 2.0 * prior_info[0, 2] * dx * dt
                    + 2.0 * prior_info[1, 2] * dy * dt
                )
                if prior >= best[3]:
                    continue
                total = 0.0
                for k in range(n):
                    value, _, _ = _bilinear(
                        field,
                        (x + qx[k] - x0) * inv - 0.5,
                        (y + qy[k] - y0) * inv - 0.5,
                        outside,
                    )
                    total += value
                cost = weight * total + prior
                if cost < best[3]:
                    best = (x, y, t, cost)
    return best


@njit(cache=True, nogil=True)
def _cost_stencil(
    field: np.ndarray,
    x0: float,
    y0: float,
    res: float,
    outside: float,
    px: np.ndarray,
    py: np.ndarray,
    x: float,
    y: float,
    t: float,
    hx: float,
    ht: float,
) -> np.ndarray:
    """Summed field at the points seen from the 3 x 3 x 3 poses around ``(x, y, t)``."""
    inv = 1.0 / res
    out = np.zeros((3, 3, 3))
    for it in range(3):
        tt = t + (it - 1) * ht
        cs = math.cos(tt)
        sn = math.sin(tt)
        for k in range(px.size):
            qx = cs * px[k] - sn * py[k]
            qy = sn * px[k] + cs * py[k]
            for ix in range(3):
                u = (x + (ix - 1) * hx + qx - x0) * inv - 0.5
                for iy in range(3):
                    v = (y + (iy - 1) * hx + qy - y0) * inv - 0.5
                    value, _, _ = _bilinear(field, u, v, outside)
                    out[ix, iy, it] += value
    return out


@njit(cache=True, nogil=True)
def _central_differences(f: np.ndarray, h: np.ndarray, grad: np.ndarray, hess: np.ndarray) -> None:
    """Gradient and Hessian at the centre of a 3 x 3 x 3 stencil of spacings ``h``."""
    center = f[1, 1, 1]
    for a in range(3):
        p = [1, 1, 1]
        m = [1, 1, 1]
        p[a] += 1
        m[a] -= 1
        fp = f[p[0], p[1], p[2]]
        fm = f[m[0], m[1], m[2]]
        grad[a] = (fp - fm) / (2.0 * h[a])
        hess[a, a] = (fp - 2.0 * center + fm) / h[a] ** 2
        for b in range(a + 1, 3):
            pp = [1, 1, 1]
            pm = [1, 1, 1]
            mp = [1, 1, 1]
            mm = [1, 1, 1]
            pp[a] += 1
            pp[b] += 1
            pm[a] += 1
            pm[b] -= 1
            mp[a] -= 1
            mp[b] += 1
            mm[a] -= 1
            mm[b] -= 1
            value = (
                f[pp[0], pp[1], pp[2]]
                - f[pm[0], pm[1], pm[2]]
                - f[mp[0], mp[1], mp[2]]
                + f[mm[0], mm[1], mm[2]]
            ) / (4.0 * h[a] * h[b])
            hess[a, b] = value
            hess[b, a] = value


@njit(cache=True, nogil=True)
def _neighbour_pairs(echo: np.ndarray, points: np.ndarray, n: int, max_gap: float) -> np.ndarray:
    """Index pairs ``(k, k + 1)`` (cyclic) of echoes of neighbouring beams within ``max_gap``.

    ``echo``: the beam of each point, ascending; ``n``: the number of beams.
    """
    m = echo.size
    out = np.empty((m if m >= 2 else 0, 2), dtype=np.intp)
    count = 0
    for k in range(out.shape[0]):
        j = (k + 1) % m
        if (echo[j] - echo[k]) % n == 1:
            gap = math.hypot(points[j, 0] - points[k, 0], points[j, 1] - points[k, 1])
            if gap <= max_gap:
                out[count, 0] = k
                out[count, 1] = j
                count += 1
    return out[:count]


@njit(cache=True, nogil=True)
def _insert_echoes(
    points: np.ndarray,
    echo: np.ndarray,
    n_beams: int,
    max_gap: float,
    x: float,
    y: float,
    c: float,
    s: float,
    hits: np.ndarray,
    near: np.ndarray,
    near_reach: int,
    map_x0: float,
    map_y0: float,
    map_inv: float,
    field_hits: np.ndarray,
    known_free: np.ndarray,
    values: np.ndarray,
    cap: float,
    unknown: float,
    field_x0: float,
    field_y0: float,
    field_res: float,
    reach: int,
    xs: np.ndarray,
    ys: np.ndarray,
) -> None:
    """One scan's echo points into the map's hit counts and the field, in one pass.

    ``points``: robot-frame echo points ``(n, 2)`` of the beams ``echo`` (ascending), seen
    from pose ``(x, y)`` with heading cosine ``c`` and sine ``s``; their world coordinates
    are written to ``xs``, ``ys``. The same as ``OccupancyGrid.flat_cells`` and
    ``np.add.at`` into ``hits`` (and ``agents.kernels.stamp_near_cell`` of each into
    ``near``, ``near_reach`` cells around), then :meth:`LikelihoodField.insert` of the
    points with the segments :func:`_neighbour_pairs` joins.
    """
    m = points.shape[0]
    rows, cols = hits.shape
    for k in range(m):
        xs[k] = x + c * points[k, 0] - s * points[k, 1]
        ys[k] = y + s * points[k, 0] + c * points[k, 1]
        col = int(math.floor((xs[k] - map_x0) * map_inv))
        row = int(math.floor((ys[k] - map_y0) * map_inv))
        if 0 <= col < cols and 0 <= row < rows:
            hits[row, col] += 1.0
            stamp_near_cell(near, row, col, near_reach)
    joined = _neighbour_pairs(echo, points, n_beams, max_gap)
    _stamp_points(
        xs,
        ys,
        joined,
        field_hits,
        known_free,
        values,
        cap,
        unknown,
        field_x0,
        field_y0,
        field_res,
        reach,
    )


@njit(cache=True, nogil=True)
def _stamp_points(
    xs: np.ndarray,
    ys: np.ndarray,
    joined: np.ndarray,
    field: np.ndarray,
    known_free: np.ndarray,
    values: np.ndarray,
    cap: float,
    unknown: float,
    x0: float,
    y0: float,
    res: float,
    reach: int,
) -> None:
    """Points ``(xs, ys)`` into the field: the index pairs ``joined`` as wall segments, the
    points in no pair alone (:func:`_stamp`; a segment is never farther than its ends)."""
    m = xs.size
    lone = np.ones(m, dtype=np.bool_)
    for k in range(joined.shape[0]):
        lone[joined[k, 0]] = False
        lone[joined[k, 1]] = False
    n_lone = 0
    for k in range(m):
        n_lone += lone[k]
    n_seg = n_lone + joined.shape[0]
    ax = np.empty(n_seg)
    ay = np.empty(n_seg)
    bx = np.empty(n_seg)
    by = np.empty(n_seg)
    i = 0
    for k in range(m):
        if lone[k]:
            ax[i] = bx[i] = xs[k]
            ay[i] = by[i] = ys[k]
            i += 1
    for k in range(joined.shape[0]):
        a, b = joined[k, 0], joined[k, 1]
        ax[i], ay[i], bx[i], by[i] = xs[a], ys[a], xs[b], ys[b]
        i += 1
    _stamp(field, known_free, values, cap, unknown, ax, ay, bx, by, x0, y0, res, reach)


# ------------------------------------------------------------------------ field


class LikelihoodField:
    """What scans are matched against: each cell's squared distance to the nearest echo.

    Args:
        shape: ``(rows, cols)`` of the lattice.
        resolution: Cell side (m).
        origin: World ``(x, y)`` of the lower-left corner of cell (0, 0).
        reach: Distances are exact up to this; beyond, a point costs ``reach^2`` (m): a
            point far from every wall costs no more than one just out of reach, so a few
            stray echoes cannot drag the match (the robust kernel of the match).
        unknown_distance: The distance a point counts as where the map has not seen free
            space (m).

    Attributes:
        hits: The squared distances to the echo points alone (m^2).
        known_free: Cells the map has seen as free (set by :meth:`set_known_free`).
        values: What a point costs: ``hits``, at most ``unknown_distance^2`` off the known
            free space.
        n_points: Echo points inserted so far.
    """

    def __init__(
        self,
        shape: tuple[int, int],
        resolution: float,
        origin: tuple[float, float],
        reach: float,
        unknown_distance: float,
    ) -> None:
        if not reach > 0:
            raise ValueError(f"reach must be > 0 m, got {reach}")
        if not 0 <= unknown_distance <= reach:
            raise ValueError(
                f"unknown_distance must be in [0, reach={reach}] m, got {unknown_distance}"
            )
        self.shape = (int(shape[0]), int(shape[1]))
        self.resolution = float(resolution)
        self.origin = (float(origin[0]), float(origin[1]))
        self.reach = float(reach)
        self.cap = self.reach**2
        self.unknown = float(unknown_distance) ** 2
        self._reach_cells = max(1, int(math.ceil(reach / resolution)))
        self.hits = np.full(self.shape, self.cap)
        self.known_free = np.zeros(self.shape, dtype=bool)
        self.values = np.full(self.shape, self.unknown)
        self.n_points = 0

    def reset(self) -> None:
        """Forget every point."""
        self.hits.fill(self.cap)
        self.known_free.fill(False)
        self.values.fill(self.unknown)
        self.n_points = 0

    def insert(self, xs: np.ndarray, ys: np.ndarray, segments: np.ndarray | None = None) -> None:
        """Add echo points and wall segments between them (world frame).

        Args:
            xs: Points' x (m).
            ys: Points' y (m).
            segments: Index pairs ``(k, 2)`` of points joined by a wall; distances are to
                the segment between them, not to its ends, so a wall stays flat between
                the samples of beams 15 degrees apart.

        The costs (:attr:`values`) follow at once, under the known-free mask as it is.
        """
        xs = np.ascontiguousarray(xs, dtype=np.float64)
        ys = np.ascontiguousarray(ys, dtype=np.float64)
        joined = np.zeros((0, 2), dtype=np.intp)
        if segments is not None and len(segments):
            joined = np.ascontiguousarray(segments, dtype=np.intp).reshape(-1, 2)
        _stamp_points(
            xs,
            ys,
            joined,
            self.hits,
            self.known_free,
            self.values,
            self.cap,
            self.unknown,
            *self.origin,
            self.resolution,
            self._reach_cells,
        )
        self.n_points += int(xs.size)

    def insert_segments(
        self, ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray
    ) -> None:
        """Add wall segments from ``(ax, ay)`` to ``(bx, by)`` (a point: both ends equal).

        Unlike :meth:`insert`, the segments' ends do not count as echo points.
        """
        _stamp(
            self.hits,
            self.known_free,
            self.values,
            self.cap,
            self.unknown,
            np.ascontiguousarray(ax, dtype=np.float64),
            np.ascontiguousarray(ay, dtype=np.float64),
            np.ascontiguousarray(bx, dtype=np.float64),
            np.ascontiguousarray(by, dtype=np.float64),
            *self.origin,
            self.resolution,
            self._reach_cells,
        )

    def set_known_free(self, free: np.ndarray, box: tuple[slice, slice]) -> None:
        """Replace the known-free mask inside ``box`` and refresh the costs there."""
        self.known_free[box] = free
        self.refresh(box)

    def set_known_free_blocks(
        self, rows: np.ndarray, cols: np.ndarray, flags: np.ndarray, block: int
    ) -> None:
        """Set the known-free flag of whole blocks of ``block`` x ``block`` cells.

        Args:
            rows: Block rows: block ``(i, j)`` holds field cells ``i * block`` to
                ``(i + 1) * block - 1`` (and the same in columns).
            cols: Block columns.
            flags: Each block's flag.
            block: Field cells per block along each side (a map cell over a field cell).
        """
        rows = np.ascontiguousarray(rows, dtype=np.intp)
        cols = np.ascontiguousarray(cols, dtype=np.intp)
        if rows.size and (
            min(rows.min(), cols.min()) < 0
            or (rows.max() + 1) * block > self.shape[0]
            or (cols.max() + 1) * block > self.shape[1]
        ):
            raise ValueError(f"blocks of {block} cells outside the {self.shape} field")
        _set_blocks(
            rows,
            cols,
            np.ascontiguousarray(flags, dtype=np.bool_),
            int(block),
            self.known_free,
            self.hits,
            self.values,
            self.cap,
            self.unknown,
        )

    def refresh(self, box: tuple[slice, slice]) -> None:
        """Recompute :attr:`values` inside ``box`` from the hits and the free mask."""
        ceiling = np.where(self.known_free[box], self.cap, self.unknown)
        np.minimum(self.hits[box], ceiling, out=self.values[box])


@njit(cache=True, nogil=True)
def _coarse_to_fine(
    field: np.ndarray,
    x0: float,
    y0: float,
    res: float,
    outside: float,
    px: np.ndarray,
    py: np.ndarray,
    weight: float,
    mx: float,
    my: float,
    mt: float,
    prior_info: np.ndarray,
    half_xy: float,
    half_t: float,
    step_xy: float,
    step_t: float,
    levels: int,
) -> tuple[float, float, float, float]:
    """:func:`correlative_search`'s levels: the best pose and its cost.

    The coarsest level's steps are ``2 ** (levels - 1)`` finest steps and cover the window
    ``half_xy``, ``half_t`` around the prediction ``m``; each later level halves the steps and
    searches +-2 of them around the best candidate of the level before.
    """
    coarse = 2 ** (levels - 1)
    level_xy, level_t = step_xy * coarse, step_t * coarse
    n_xy = max(1, int(math.ceil(half_xy / level_xy)))
    n_t = max(0, int(math.ceil(half_t / level_t)))
    cx, cy, ct, cost = mx, my, mt, math.inf
    for level in range(levels):
        cx, cy, ct, cost = _search_level(
            field,
            x0,
            y0,
            res,
            outside,
            px,
            py,
            weight,
            cx,
            cy,
            ct,
            level_xy,
            level_t,
            n_xy,
            n_t,
            mx,
            my,
            mt,
            prior_info,
        )
        if level < levels - 1:
            level_xy, level_t = 0.5 * level_xy, 0.5 * level_t
            n_xy, n_t = 2, (2 if n_t > 0 else 0)
    return cx, cy, ct, cost


def correlative_search(
    field: LikelihoodField,
    points: np.ndarray,
    predicted: np.ndarray,
    prior_info: np.ndarray,
    window: tuple[float, float],
    steps: tuple[float, float],
    weight: float,
    levels: int = 3,
) -> tuple[np.ndarray, float]:
    """The pose near ``predicted`` whose points fit the field best, with a Gaussian prior.

    Args:
        field: The map to match against.
        points: Robot-frame points ``(n, 2)``.
        predicted: The prior mean ``(x, y, theta)``.
        prior_info: The prior's 3 x 3 information (inverse covariance) matrix.
        window: Half widths of the search in position (m) and heading (rad).
        steps: The finest steps in position (m) and heading (rad).
        weight: Weight of the points' squared distances (1/m^2) against the prior.
        levels: Levels of the coarse-to-fine search; each halves the steps of the level
            before and searches +-2 of them around its best candidate.

    Returns:
        The best pose and its cost.
    """
    px = np.ascontiguousarray(points[:, 0], dtype=np.float64)
    py = np.ascontiguousarray(points[:, 1], dtype=np.float64)
    info = np.ascontiguousarray(prior_info, dtype=np.float64)
    mx, my, mt = (float(v) for v in predicted)
    cx, cy, ct, cost = _coarse_to_fine(
        field.values,
        *field.origin,
        field.resolution,
        field.cap,
        px,
        py,
        weight,
        mx,
        my,
        mt,
        info,
        float(window[0]),
        float(window[1]),
        float(steps[0]),
        float(steps[1]),
        int(levels),
    )
    return np.array([cx, cy, ct]), float(cost)


def cost_terms(
    field: LikelihoodField, points: np.ndarray, pose: np.ndarray, steps: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, float]:
    """Hessian, gradient and value of the points' summed squared distances at ``pose``.

    Central differences over a 3 x 3 x 3 stencil of ``steps`` (position, heading): the
    field is piecewise bilinear, so its exact second derivatives are those of the lattice,
    not of the walls; differences over a few cells see the walls. The Hessian is projected
    onto the positive semi-definite matrices (a flat direction gives zero, never a
    negative, information).

    Returns:
        ``(hessian 3 x 3, gradient 3, value)`` in m^2 per (m, m, rad).
    """
    hess = np.empty((3, 3))
    grad = np.empty(3)
    value = _cost_terms(
        field.values,
        *field.origin,
        field.resolution,
        field.cap,
        np.ascontiguousarray(points[:, 0], dtype=np.float64),
        np.ascontiguousarray(points[:, 1], dtype=np.float64),
        float(pose[0]),
        float(pose[1]),
        float(pose[2]),
        float(steps[0]),
        float(steps[1]),
        hess,
        grad,
    )
    return hess, grad, value


@njit(cache=True, nogil=True)
def _cost_terms(
    field: np.ndarray,
    x0: float,
    y0: float,
    res: float,
    outside: float,
    px: np.ndarray,
    py: np.ndarray,
    x: float,
    y: float,
    t: float,
    hx: float,
    ht: float,
    hess: np.ndarray,
    grad: np.ndarray,
) -> float:
    """:func:`cost_terms` into ``hess`` and ``grad``; returns the value."""
    f = _cost_stencil(field, x0, y0, res, outside, px, py, x, y, t, hx, ht)
    raw = np.empty((3, 3))
    _central_differences(f, np.array([hx, hx, ht]), grad, raw)
    values, vectors = np.linalg.eigh(raw)
    hess[:, :] = (vectors * np.maximum(values, 0.0)) @ vectors.T
    return f[1, 1, 1]


@njit(cache=True, nogil=True)
def _match_scan(
    field: np.ndarray,
    x0: float,
    y0: float,
    res: float,
    outside: float,
    px: np.ndarray,
    py: np.ndarray,
    state: np.ndarray,
    cov: np.ndarray,
    tiny_cov: np.ndarray,
    window_xy: tuple[float, float],
    window_theta: tuple[float, float],
    step_xy: float,
    step_t: float,
    weight: float,
    levels: int,
    iterations: int,
    low: float,
    high: float,
) -> None:
    """One scan's match into the filter, in place: :meth:`CorrelativeMapper._match`'s work.

    The search window from the predicted pose's covariance, :func:`correlative_search`
    around the prediction with the covariance's inverse as the prior, then ``iterations``
    Kalman updates, each relinearising :func:`cost_terms` at the pose the one before gave,
    each from the prediction. The same float operations as those functions called one by
    one (``np.linalg.solve(a, I)`` is ``np.linalg.inv(a)``'s own LAPACK call).
    """
    pose_cov = cov[:3, :3].copy()
    prior_info = np.linalg.solve(pose_cov + tiny_cov, np.eye(3))
    sd_xy = 3.0 * max(math.sqrt(pose_cov[0, 0]), math.sqrt(pose_cov[1, 1]))
    sd_theta = 3.0 * math.sqrt(pose_cov[2, 2])
    half_xy = min(max(sd_xy, window_xy[0]), window_xy[1])
    half_t = min(max(sd_theta, window_theta[0]), window_theta[1])
    cx, cy, ct, _ = _coarse_to_fine(
        field,
        x0,
        y0,
        res,
        outside,
        px,
        py,
        weight,
        state[0],
        state[1],
        state[2],
        prior_info,
        half_xy,
        half_t,
        step_xy,
        step_t,
        levels,
    )
    predicted_state, predicted_cov = state.copy(), cov.copy()
    at = np.array([cx, cy, ct])
    hess = np.empty((3, 3))
    grad = np.empty(3)
    for _ in range(iterations):
        state[:] = predicted_state
        cov[:, :] = predicted_cov
        _cost_terms(
            field, x0, y0, res, outside, px, py, at[0], at[1], at[2], step_xy, step_t, hess, grad
        )
        _filter_update(state, cov, at.copy(), weight * hess, weight * grad, low, high)
        at = state[:3].copy()


# ------------------------------------------------------------------------ filter


@njit(cache=True, nogil=True)
def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True, nogil=True)
def _filter_predict(
    state: np.ndarray,
    cov: np.ndarray,
    distance: float,
    turn: float,
    noise: np.ndarray,
) -> None:
    """:meth:`CalibratingFilter.predict` in place.

    ``noise``: distance, lateral, turn, drift noise, scale walk and curve walk (FilterConfig).
    """
    x, y, theta, kd, kt, curve = state[0], state[1], state[2], state[3], state[4], state[5]
    d = kd * distance
    dtheta = kt * turn + curve * distance
    mid = theta + 0.5 * dtheta
    c, s = math.cos(mid), math.sin(mid)
    state[0] = x + d * c
    state[1] = y + d * s
    state[2] = _wrap(theta + dtheta)
    f = np.eye(6)
    f[0, 2] = -d * s
    f[1, 2] = d * c
    f[0, 3] = distance * c
    f[1, 3] = distance * s
    f[0, 4] = -d * s * 0.5 * turn
    f[1, 4] = d * c * 0.5 * turn
    f[0, 5] = -d * s * 0.5 * distance
    f[1, 5] = d * c * 0.5 * distance
    f[2, 4] = turn
    f[2, 5] = distance
    dist, rot = abs(distance), abs(turn)
    # Non-systematic noise in the robot frame (along, across, heading), then rotated.
    along = noise[0] * dist
    across = noise[1] * dist
    fc = f @ cov
    new = fc @ f.T
    new[0, 0] += c * c * along + s * s * across
    new[0, 1] += c * s * (along - across)
    new[1, 0] += c * s * (along - across)
    new[1, 1] += s * s * along + c * c * across
    new[2, 2] += noise[2] * rot + noise[3] * dist
    new[3, 3] += noise[4] * (dist + rot * 0.03)
    new[4, 4] += noise[4] * (dist + rot * 0.03)
    new[5, 5] += noise[5] * dist
    cov[:, :] = new


@njit(cache=True, nogil=True)
def _filter_update(
    state: np.ndarray,
    cov: np.ndarray,
    linearised_at: np.ndarray,
    hessian: np.ndarray,
    gradient: np.ndarray,
    low: float,
    high: float,
) -> None:
    """:meth:`CalibratingFilter.update` in place."""
    offset = linearised_at - state[:3]
    offset[2] = _wrap(offset[2])
    p_ht = np.ascontiguousarray(cov[:, :3])
    s_mat = np.eye(3) + hessian @ np.ascontiguousarray(cov[:3, :3])
    v = hessian @ offset - gradient
    rhs = np.empty((3, 4))
    rhs[:, 0] = v
    rhs[:, 1:] = hessian
    solved = np.linalg.solve(s_mat, rhs)
    state += p_ht @ np.ascontiguousarray(solved[:, 0])
    state[2] = _wrap(state[2])
    gain = p_ht @ np.ascontiguousarray(solved[:, 1:])
    new = cov - gain @ np.ascontiguousarray(cov[:3, :])
    cov[:, :] = 0.5 * (new + new.T)
    state[3] = min(max(state[3], low), high)
    state[4] = min(max(state[4], low), high)


@dataclass(frozen=True)
class FilterConfig:
    """Noise and prior settings of :class:`CalibratingFilter`.

    Attributes:
        distance_noise: Variance of the travelled distance per metre travelled (m^2/m).
        turn_noise: Variance of the heading per radian turned (rad^2/rad).
        drift_noise: Variance of the heading per metre travelled (rad^2/m).
        lateral_noise: Variance across the heading per metre travelled (m^2/m).
        scale_sigma: Prior standard deviation of the distance and turn factors (1 = exact).
        curve_sigma: Prior standard deviation of the turn per metre (rad/m). Unequal
            wheel diameters turn the robot by ``(E_d - 1) / wheelbase`` per metre; the
            default, 0.02 rad/m, is E_d within about 1 +- 0.001 on a 52 mm wheelbase, what a
            calibrated robot keeps (UMBmark). A loose prior lets the small biases of the
            scan match pose as a curve: with exact odometry and a prior of 0.3 rad/m the
            learned turn per metre reached 0.03 rad/m and the heading drifted by 10 degrees
            in 150 s of exploring the maze.
        scale_walk: Variance growth of the distance and turn factors per metre travelled
            and per radian turned: lets them follow slowly changing errors. 0 by default:
            the systematic factors are constants of the robot (wheel diameters, wheelbase),
            and a walk lets correlated match errors drag them.
        curve_walk: Variance growth of the turn per metre per metre travelled (0, as
            ``scale_walk``).
        scale_bounds: The factors are kept inside this range.
        start_factors: The distance factor, turn factor and turn per metre (rad/m) the
            filter starts from, with ``scale_sigma`` and ``curve_sigma`` their prior standard
            deviations: ``(1, 1, 0)`` (the nominal wheels) by default, or a calibration's
            (Borenstein's UMBmark gives E_d and E_b, hence all three), measured once for the
            robot before it explores.
    """

    distance_noise: float = 2e-5
    turn_noise: float = 2e-4
    drift_noise: float = 1e-4
    lateral_noise: float = 5e-6
    scale_sigma: float = 0.15
    curve_sigma: float = 0.02
    scale_walk: float = 0.0
    curve_walk: float = 0.0
    scale_bounds: tuple[float, float] = (0.6, 1.4)
    start_factors: tuple[float, float, float] = (1.0, 1.0, 0.0)

    def __post_init__(self) -> None:
        for name in (
            "distance_noise",
            "turn_noise",
            "drift_noise",
            "lateral_noise",
            "scale_sigma",
            "curve_sigma",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.scale_walk < 0 or self.curve_walk < 0:
            raise ValueError("scale_walk and curve_walk must be >= 0")
        if len(self.scale_bounds) != 2:
            raise ValueError(
                f"scale_bounds must be two numbers (low, high) with 0 < low < 1 < high, "
                f"got {self.scale_bounds}"
            )
        low, high = self.scale_bounds
        if not 0 < low < 1 < high:
            raise ValueError(f"scale_bounds must satisfy 0 < low < 1 < high, got {low, high}")
        if len(self.start_factors) != 3 or not all(map(math.isfinite, self.start_factors)):
            raise ValueError(
                "start_factors must be three finite numbers (distance factor, turn factor, "
                f"turn per metre), got {self.start_factors}"
            )
        distance, turn, _ = self.start_factors
        if not (low <= distance <= high and low <= turn <= high):
            raise ValueError(
                f"start_factors' distance and turn factors must lie in scale_bounds {low, high}, "
                f"got {distance, turn}"
            )


class CalibratingFilter:
    """Extended Kalman filter over ``(x, y, theta, k_distance, k_turn, turn_per_metre)``.

    The odometry's own increment is corrected as ``distance * k_distance`` and
    ``turn * k_turn + distance * turn_per_metre``; a measurement of the pose (a scan match)
    corrects the factors through their correlation with the pose.

    Args:
        pose: The start pose (known exactly, as in the paper).
        config: Noise and prior settings.
    """

    def __init__(self, pose: np.ndarray, config: FilterConfig | None = None) -> None:
        self.config = config or FilterConfig()
        cfg = self.config
        distance, turn, curve = (float(v) for v in cfg.start_factors)
        self.state = np.array([pose[0], pose[1], wrap_angle(float(pose[2])), distance, turn, curve])
        self.cov = np.diag(
            [1e-10, 1e-10, 1e-10, cfg.scale_sigma**2, cfg.scale_sigma**2, cfg.curve_sigma**2]
        )
        self._noise = np.array(
            [
                cfg.distance_noise,
                cfg.lateral_noise,
                cfg.turn_noise,
                cfg.drift_noise,
                cfg.scale_walk,
                cfg.curve_walk,
            ]
        )

    @property
    def pose(self) -> np.ndarray:
        """The pose estimate ``(x, y, theta)``."""
        return self.state[:3].copy()

    @property
    def pose_cov(self) -> np.ndarray:
        """The pose's 3 x 3 covariance."""
        return self.cov[:3, :3].copy()

    def predict(self, distance: float, turn: float) -> None:
        """Move by an odometry increment: ``distance`` along the heading (m), ``turn`` (rad)."""
        _filter_predict(self.state, self.cov, float(distance), float(turn), self._noise)

    def update(self, linearised_at: np.ndarray, hessian: np.ndarray, gradient: np.ndarray) -> None:
        """Fuse a scan whose cost near ``linearised_at`` is quadratic in the pose.

        The cost is ``g^T d + d^T A d / 2`` in the offset ``d`` from ``linearised_at``
        (``A``: ``hessian``, ``g``: ``gradient``). This is the Kalman update with the
        measurement ``linearised_at - A^-1 g`` of information ``A``, written so that a
        singular ``A`` (a corridor fixes nothing along it) needs no inverse:
        ``K = P H^T (I + A P_xx)^-1 A`` and the correction ``P H^T (I + A P_xx)^-1 v`` with
        ``v = A (linearised_at - mean) - g``.
        """
        low, high = self.config.scale_bounds
        _filter_update(
            self.state,
            self.cov,
            np.asarray(linearised_at, dtype=np.float64)[:3].copy(),
            np.ascontiguousarray(hessian, dtype=np.float64),
            np.ascontiguousarray(gradient, dtype=np.float64),
            float(low),
            float(high),
        )


# ------------------------------------------------------------------------ mapper


def relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose ``b`` in the frame of pose ``a`` (both ``(x, y, theta)``)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap_angle(float(b[2] - a[2]))])


def odometry_increment(previous: np.ndarray, pose: np.ndarray) -> tuple[float, float]:
    """The odometry's step from ``previous`` to ``pose`` as the pose filter predicts with
    it: ``(distance, turn)``. Dead reckoning moves along the chord of the arc, so the
    distance is the chord's length, signed by the direction of travel."""
    raw = relative(previous, pose)
    return math.copysign(math.hypot(raw[0], raw[1]), raw[0]), float(raw[2])


def compose(a: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Pose ``a`` moved by ``delta`` given in its own frame."""
    c, s = math.cos(a[2]), math.sin(a[2])
    theta = wrap_angle(float(a[2] + delta[2]))
    return np.array([a[0] + c * delta[0] - s * delta[1], a[1] + s * delta[0] + c * delta[1], theta])


@dataclass(frozen=True)
class CorrelativeConfig:
    """Settings of the scan matcher.

    Attributes:
        point_sigma: Standard deviation of an echo point's distance to the wall it hit, as
            the match weighs it (m). Larger than the sonar's noise: neighbouring points of
            a scan share the errors of the map they are matched to.
        field_resolution: Cell side of the matching field (m); finer than the map, since
            a piecewise linear field puts its minimum on a lattice node.
        reach: Distances to the nearest echo are exact up to this (m); a point farther
            off costs as much as one at ``reach`` (the match's robust kernel).
        unknown_distance: What a point costs, as a distance, where the map has seen no
            free space (m): a new wall beyond the drawn end of one is neither for nor
            against a pose.
        free_margin: Free cells count as seen free (a point there costs its distance to
            the nearest echo) only this far from any cell not seen free (m).
        window_xy: Least and largest half width of the position search (m); within
            them, three standard deviations of the predicted position.
        window_theta: The same for the heading (rad).
        step_xy: Finest position step of the coarse-to-fine search (m).
        step_theta: Finest heading step (rad).
        levels: Levels of the coarse-to-fine search (each halves the steps).
        iterations: Gauss-Newton relinearisations after the search.
        max_gap: Echo points of neighbouring beams at most this far apart are joined by
            a wall segment in the field (m); farther apart, they may lie on two walls.
        track_segments: Also join each beam's echo to the same beam's echo of the scan
            before, when within ``max_gap`` (experimental). Along a wall beside the track
            those two lie one step apart on the wall; as lone points, the nearest older
            echo of a new one is the same beam's last, and matching to it pulls the pose
            back by the step. Joined, the field holds the wall between them.
        min_echoes: Scans with fewer echoes are not matched (the prediction is kept).
        min_support: Matching starts once the field holds this many echo points.
        filter: The odometry calibration filter's noise and priors.
        wall_heading: The heading measurement from walls that meet at right angles, where
            the scans show that they do (:mod:`agents.wall_heading`).
    """

    point_sigma: float = 0.01
    field_resolution: float = 0.0025
    reach: float = 0.03
    unknown_distance: float = 0.003
    free_margin: float = 0.02
    window_xy: tuple[float, float] = (0.01, 0.04)
    window_theta: tuple[float, float] = (math.radians(2.0), math.radians(8.0))
    step_xy: float = 0.0025
    step_theta: float = math.radians(0.5)
    levels: int = 3
    iterations: int = 2
    max_gap: float = 0.04
    track_segments: bool = False
    min_echoes: int = 3
    min_support: int = 10
    filter: FilterConfig = dataclass_field(default_factory=FilterConfig)
    wall_heading: WallHeadingConfig = dataclass_field(default_factory=WallHeadingConfig)

    def __post_init__(self) -> None:
        for name in ("point_sigma", "field_resolution", "reach", "step_xy", "step_theta"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("window_xy", "window_theta"):
            if len(getattr(self, name)) != 2:
                raise ValueError(f"{name} must be two numbers (least, largest)")
            low, high = getattr(self, name)
            if not 0 < low <= high:
                raise ValueError(f"{name} must be (least, largest) with 0 < least <= largest")
        if not 0 <= self.unknown_distance <= self.reach:
            raise ValueError(f"unknown_distance must be in [0, reach], got {self.unknown_distance}")
        if self.levels < 1 or self.iterations < 1:
            raise ValueError("levels and iterations must be >= 1")
        if self.min_echoes < 1 or self.min_support < 0:
            raise ValueError("min_echoes must be >= 1 and min_support >= 0")


class EchoMapper:
    """What both own-map mappers share: their echo points and the cells near them.

    A subclass sets ``hits`` (a per-cell count of echo points), ``_near`` (a bool mask of
    the cells within :attr:`_NEAR_REACH` cells of a cell with hits, kept up to date as echoes
    join: ``agents.kernels.stamp_near``), ``angles`` (the beam directions in the robot
    frame), ``body_radius`` and ``max_range``.
    """

    hits: np.ndarray
    _near: np.ndarray
    angles: np.ndarray
    body_radius: float
    max_range: float

    #: The reach of the near mask kept echo by echo (the explorers' ``near_echoes`` calls).
    _NEAR_REACH = 1

    def near_echoes(self, box: tuple[slice, slice] | None = None, reach: int = 1) -> np.ndarray:
        """Cells within ``reach`` cells of an echo point (in ``box`` if given).

        The sensor model broadens a hit sideways up to the robot's size (the paper's
        section 4.1), so a doorway seen from an angle is drawn narrower than it is, by up
        to that much on each side. Echo points lie on the beam's centre line only: an
        occupied cell far from every echo point is such a spill, not a wall.

        The mask is ``scipy.ndimage.maximum_filter(hits[box], size=2 * reach + 1) > 0``.
        For :attr:`_NEAR_REACH` it is read from the near mask each echo updates as it
        joins, instead of filtering the box on every call; only the box's border cells,
        where the filter of the box alone cannot see echoes just outside it, are redone.
        """
        if reach == self._NEAR_REACH:
            if box is None:
                return self._near.copy()
            rows, cols = self._near.shape
            r0, r1, r_step = box[0].indices(rows)
            c0, c1, c_step = box[1].indices(cols)
            if r_step == 1 and c_step == 1 and r0 < r1 and c0 < c1:
                out = self._near[r0:r1, c0:c1].copy()
                near_in_box(self.hits, out, r0, c0, reach)
                return out
        hits = self.hits if box is None else self.hits[box]
        return ndimage.maximum_filter(hits, size=2 * reach + 1) > 0

    def _echo_points(self, ranges: np.ndarray) -> np.ndarray:
        """Echo points in the robot frame, ``(n, 2)``."""
        trig = getattr(self, "_beam_trig", None)
        if trig is None or trig[0] is not self.angles:
            # The beams' directions are fixed: their cosines and sines once.
            trig = self._beam_trig = (self.angles, np.cos(self.angles), np.sin(self.angles))
        echo = ranges < self.max_range
        d = ranges[echo] + self.body_radius
        points = np.empty((d.size, 2))
        np.multiply(d, trig[1][echo], out=points[:, 0])
        np.multiply(d, trig[2][echo], out=points[:, 1])
        return points


#: Added to the predicted pose covariance before inverting it (a known start has none).
_TINY_COV = np.diag([1e-10, 1e-10, 1e-10])


class CorrelativeMapper(EchoMapper):
    """A belief grid drawn at poses corrected by scan-to-map matching (experimental).

    The same interface as :class:`agents.localization.ScanMatchingMapper` (``update``,
    ``grid``, ``pose``, ``near_echoes``, ``reset``), so it can stand in for it on an
    explorer (``explorer.mapper = CorrelativeMapper(...)`` after ``explorer.reset``).

    Each step: the odometry increment, corrected by the learned odometry factors, predicts
    the pose and its uncertainty (:class:`~agents.scan_matching.CalibratingFilter`); the
    scan's echo points are matched against the field of all earlier echo points by a
    coarse-to-fine correlative search over a window three standard deviations wide
    (:func:`~agents.scan_matching.correlative_search`) and refined by Gauss-Newton; the
    match corrects the pose and, through their correlation, the odometry factors. Where the
    walls meet at right angles (learnt from the first scans), the directions of the scan's
    pieces of wall then measure the heading (:class:`~agents.wall_heading.WallHeading`). The
    scan is then drawn with the paper's sensor model at the corrected pose into
    :attr:`grid` and its echoes join the field.

    Args:
        like: A grid whose lattice and settings the map copies (the env's belief grid).
        beam_angles: Sonar directions relative to the heading (rad).
        body_radius: Radius at which the sonars sit (m).
        max_range: Sonar range; a reading of it is no echo (m).
        config: Matcher settings.

    Attributes:
        grid: The map (an :class:`OccupancyGrid`).
        pose: The corrected pose, or ``None`` before the first scan.
        filter: The pose and odometry-factor filter, or ``None`` before the first scan.
        field: The field scans are matched against.
        hits: Echo points per map cell.
        correction: Corrected minus odometry pose of the last step (dx, dy, dtheta).
        matched: Whether the last scan was matched (else the prediction was kept).
        wall_heading: What the walls' directions taught (:class:`WallHeading`).
    """

    def __init__(
        self,
        like: OccupancyGrid,
        beam_angles: np.ndarray,
        body_radius: float,
        max_range: float,
        config: CorrelativeConfig | None = None,
    ) -> None:
        self.config = cfg = config or CorrelativeConfig()
        self.grid = OccupancyGrid(like.shape, like.resolution, like.origin, like.config)
        self.beams = BeamModel(beam_angles, body_radius, max_range, like.config)
        self.angles = np.asarray(beam_angles, dtype=np.float64)
        self.body_radius = float(body_radius)
        self.max_range = float(max_range)
        self.hits = np.zeros(like.shape, dtype=np.float32)
        self._near = np.zeros(like.shape, dtype=bool)
        # The field's lattice: ``sub`` field cells per map cell, over the same area.
        self._sub = max(1, int(round(like.resolution / cfg.field_resolution)))
        rows, cols = like.shape
        self.field = LikelihoodField(
            (rows * self._sub, cols * self._sub),
            like.resolution / self._sub,
            like.origin,
            cfg.reach,
            cfg.unknown_distance,
        )
        # Map cells a scan can touch around the robot: sensing range, the sensor model's
        # tail and broadening, and the field's reach.
        self._half = (
            int(
                math.ceil(
                    (
                        body_radius
                        + max_range
                        + like.config.tail_length
                        + like.config.beam_max_half_width
                        + cfg.reach
                    )
                    / like.resolution
                )
            )
            + 1
        )
        self._margin = int(math.ceil(cfg.free_margin / like.resolution))
        # The field's known-free flags, one per map cell (the field's are set in blocks).
        self._free_seen = np.zeros(like.shape, dtype=bool)
        self.filter: CalibratingFilter | None = None
        self.pose: np.ndarray | None = None
        self.correction = np.zeros(3)
        self.matched = False
        self._odometry: np.ndarray | None = None
        self._last_echo: np.ndarray | None = None
        self.wall_heading = WallHeading(cfg.wall_heading)

    def reset(self) -> None:
        """Forget the map and the pose."""
        self.grid.reset()
        self.hits.fill(0.0)
        self._near.fill(False)
        self.field.reset()
        self._free_seen.fill(False)
        self.filter = None
        self.pose = None
        self.correction = np.zeros(3)
        self.matched = False
        self._odometry = None
        self._last_echo = None
        self.wall_heading.reset()

    @property
    def scale(self) -> tuple[float, float, float]:
        """The learned odometry factors: distance, turn, and turn per metre (rad/m)."""
        if self.filter is None:
            return (1.0, 1.0, 0.0)
        return (
            float(self.filter.state[3]),
            float(self.filter.state[4]),
            float(self.filter.state[5]),
        )

    def update(self, odometry_pose: np.ndarray, ranges: np.ndarray) -> np.ndarray:
        """Move by the odometry increment, match the scan, draw it; returns the pose."""
        odometry_pose = np.asarray(odometry_pose, dtype=np.float64)[:3]
        ranges = np.asarray(ranges, dtype=np.float64)
        points = self._echo_points(ranges)
        self.matched = False
        if self.filter is None or self._odometry is None:
            self.filter = CalibratingFilter(odometry_pose, self.config.filter)  # a known start
        else:
            self.filter.predict(*odometry_increment(self._odometry, odometry_pose))
            self._match(points)
            self._measure_heading(ranges, points)
        self._odometry = odometry_pose
        pose = self.filter.pose
        self.pose = pose
        self.correction = pose - odometry_pose
        self.correction[2] = wrap_angle(float(self.correction[2]))
        self.beams.update(self.grid, pose, ranges)
        self._add_echoes(pose, ranges, points)
        return pose.copy()

    def _match(self, points: np.ndarray) -> None:
        """Correct the filter's pose with the scan's robot-frame echo points.

        A window three standard deviations of the predicted pose wide (within the
        configured bounds) is searched coarse to fine with the prediction as the prior
        (:func:`correlative_search`); then an iterated Kalman update relinearises the
        scan's cost (:func:`cost_terms`) at the updated pose, each time from the
        prediction. One compiled call (:func:`_match_scan`).
        """
        cfg = self.config
        filt = self.filter
        assert filt is not None
        if len(points) < cfg.min_echoes or self.field.n_points < cfg.min_support:
            return
        field = self.field
        low, high = filt.config.scale_bounds
        _match_scan(
            field.values,
            *field.origin,
            field.resolution,
            field.cap,
            np.ascontiguousarray(points[:, 0]),
            np.ascontiguousarray(points[:, 1]),
            filt.state,
            filt.cov,
            _TINY_COV,
            (float(cfg.window_xy[0]), float(cfg.window_xy[1])),
            (float(cfg.window_theta[0]), float(cfg.window_theta[1])),
            float(cfg.step_xy),
            float(cfg.step_theta),
            0.5 / cfg.point_sigma**2,
            int(cfg.levels),
            int(cfg.iterations),
            float(low),
            float(high),
        )
        self.matched = True

    def _measure_heading(self, ranges: np.ndarray, points: np.ndarray) -> None:
        """Fuse the heading the scan's pieces of wall give, if the walls are rectilinear."""
        filt = self.filter
        assert filt is not None
        if len(points) < 2 or not self.config.wall_heading.enabled:
            return
        pairs = self._segments(ranges, points)
        found = self.wall_heading.measure(
            float(filt.state[2]), float(filt.cov[2, 2]), points[pairs[:, 1]] - points[pairs[:, 0]]
        )
        if found is None:
            return
        error, variance = found
        # The cost (theta - (theta_now - error))^2 / (2 variance) as a quadratic in the pose.
        hessian = np.diag([0.0, 0.0, 1.0 / variance])
        gradient = np.array([0.0, 0.0, error / variance])
        filt.update(filt.state[:3].copy(), hessian, gradient)

    # ------------------------------------------------------------ matching

    def _segments(self, ranges: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Pairs of echo points of neighbouring beams close enough to lie on one wall."""
        echo = np.flatnonzero(ranges < self.max_range)
        return _neighbour_pairs(echo, points, self.angles.size, self.config.max_gap)

    def _insert_tracks(self, ranges: np.ndarray, x: np.ndarray, y: np.ndarray) -> None:
        """Join each beam's echo to the same beam's echo of the scan before (a wall's trace)."""
        n = self.angles.size
        if self._last_echo is None:
            self._last_echo = np.full((n, 2), np.nan)
        echo = np.flatnonzero(ranges < self.max_range)
        prev = self._last_echo[echo]
        gap = np.hypot(prev[:, 0] - x, prev[:, 1] - y)
        keep = np.isfinite(gap) & (gap <= self.config.max_gap) & (gap > 0)
        if keep.any():
            self.field.insert_segments(prev[keep, 0], prev[keep, 1], x[keep], y[keep])
        self._last_echo.fill(np.nan)
        self._last_echo[echo, 0] = x
        self._last_echo[echo, 1] = y

    def _known_free(self, box: tuple[slice, slice]) -> np.ndarray:
        """The map's free cells in ``box`` at least ``free_margin`` inside the box's free space.

        A wall's surface lies inside a cell the beams' cones may have marked free: only
        free space that far from anything else contradicts an echo.
        """
        rows, cols = self.grid.shape
        (r0, r1, _), (c0, c1, _) = box[0].indices(rows), box[1].indices(cols)
        return _seen_free(self.grid.explored, self.grid.log_odds, r0, r1, c0, c1, self._margin)

    def _add_echoes(self, pose: np.ndarray, ranges: np.ndarray, points: np.ndarray) -> None:
        """Echo points (robot frame) into the hit counts and the field; the seen free space too."""
        c, s = math.cos(pose[2]), math.sin(pose[2])
        if points.size:
            n = len(points)
            x, y = np.empty(n), np.empty(n)
            field, grid = self.field, self.grid
            _insert_echoes(
                np.ascontiguousarray(points, dtype=np.float64),
                np.flatnonzero(ranges < self.max_range),
                self.angles.size,
                self.config.max_gap,
                float(pose[0]),
                float(pose[1]),
                c,
                s,
                self.hits,
                self._near,
                self._NEAR_REACH,
                *grid.origin,
                1.0 / grid.resolution,
                field.hits,
                field.known_free,
                field.values,
                field.cap,
                field.unknown,
                *field.origin,
                field.resolution,
                field._reach_cells,
                x,
                y,
            )
            field.n_points += n
        if self.config.track_segments:
            empty = np.zeros(0)
            self._insert_tracks(ranges, x if points.size else empty, y if points.size else empty)
        row, col = self.grid.world_to_cell(float(pose[0]), float(pose[1]))
        rows, cols = self.grid.shape
        r0, r1 = max(0, row - self._half), min(rows, row + self._half + 1)
        c0, c1 = max(0, col - self._half), min(cols, col + self._half + 1)
        if r0 >= r1 or c0 >= c1:
            return
        # The field's flags change only where the grid changed: those blocks alone are set.
        field = self.field
        _refresh_known_free(
            self.grid.explored,
            self.grid.log_odds,
            self._free_seen,
            r0,
            r1,
            c0,
            c1,
            self._margin,
            self._sub,
            field.known_free,
            field.hits,
            field.values,
            field.cap,
            field.unknown,
        )
