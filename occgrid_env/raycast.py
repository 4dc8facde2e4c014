"""Compiled ray casts against the shapes of pymunk spaces (numba), many robots in one call.

Pymunk's ``Space.segment_query_first`` costs a Python round trip per ray; a 24-sonar ring on 64
robots is 1,536 of them per step. Here the shapes a robot's rays can hit are copied out of its
pymunk space once (:class:`RayGeometry`), several spaces' copies are packed side by side
(:class:`GeometryPack`), and one compiled call casts every ray of every robot, each against its
own robot's geometry.

The per-shape tests are Chipmunk's own (``cpPolyShapeSegmentQuery``, ``cpSegmentShapeSegmentQuery``,
``CircleSegmentQuery`` and the point queries ``cpShapeSegmentQuery`` starts with), written out
operation by operation for a ray of radius 0, so a ray's first hit is the one pymunk reports:

* A ray whose start lies inside a shape (or on its surface) hits it at fraction 0.
* Polygons may have a radius (rounded corners: each vertex is tested as a circle).
* The result is the smallest hit fraction over all shapes, strictly below 1 (a hit exactly at
  the ray's end is no hit, as in ``cpSpaceSegmentQueryFirst``).

Which shapes are copied is decided by a :class:`pymunk.ShapeFilter`: exactly those it would
collide with (Chipmunk's ``cpShapeFilterReject``), sensors excluded, so rays see what the robot
bumps into. Shapes on static bodies are indexed once in a uniform grid of buckets; shapes on
other bodies (a moving box, a door) are kept apart and tested by every ray, and
:meth:`RayGeometry.refresh` / :meth:`GeometryPack.refresh` re-read their world coordinates after
the space moved them (the pack is a copy: refresh it, not only the geometries).

Ranges agree with pymunk's ``segment_query_first`` to about 1e-15 (the same float operations;
tests check 1e-9 on random rays, corners, rounded polygons, segments, circles, moving bodies and
ROS-map worlds).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import pymunk
from numba import njit

__all__ = [
    "GeometryPack",
    "RayGeometry",
    "cast_ring",
    "cast_segments",
    "collides",
]

POLY, SEGMENT, CIRCLE = 0, 1, 2
#: Chipmunk's cpvnormalize adds the smallest normal double to the length.
_DBL_MIN = 2.2250738585072014e-308
#: Default side of a bucket of the static-shape index (m).
DEFAULT_BUCKET = 0.25


def collides(a: pymunk.ShapeFilter, b: pymunk.ShapeFilter) -> bool:
    """Whether two shape filters let their shapes collide (Chipmunk's cpShapeFilterReject)."""
    if a.group != 0 and a.group == b.group:
        return False
    return (a.categories & b.mask) != 0 and (b.categories & a.mask) != 0


def _normalize(x: float, y: float) -> tuple[float, float]:
    inv = 1.0 / (math.sqrt(x * x + y * y) + _DBL_MIN)
    return x * inv, y * inv


class RayGeometry:
    """The shapes of one pymunk space a ray may hit, as flat arrays.

    Args:
        shapes: Pymunk ``Poly``, ``Segment`` and ``Circle`` shapes (any other kind raises
            ``TypeError``). Shapes on static bodies go into the bucket index; the others are
            re-read by :meth:`refresh`.
        bucket: Side of an index bucket (m), > 0.

    Attributes:
        kind: Per shape: 0 polygon, 1 segment, 2 circle.
        start: Shape ``i``'s vertices are ``verts[start[i] : start[i + 1]]``.
        verts: World vertices (polygon vertices in Chipmunk's order; segment ends; a circle's
            centre).
        normals: Per polygon vertex ``i``: the outward normal of the edge from vertex ``i - 1``
            to ``i`` (Chipmunk's splitting plane ``i``); a segment's normal at its first row.
        radius: Per shape (m).
        bbox: Per shape ``(xmin, ymin, xmax, ymax)`` including the radius.
        n_static: Shapes ``0 .. n_static - 1`` are static and indexed; the rest move.
    """

    def __init__(self, shapes: Iterable[pymunk.Shape], bucket: float = DEFAULT_BUCKET) -> None:
        if not (math.isfinite(bucket) and bucket > 0):
            raise ValueError(f"bucket must be a finite number > 0 m, got {bucket!r}")
        shapes = list(shapes)
        bodies = []
        for s in shapes:
            if not isinstance(s, (pymunk.Poly, pymunk.Segment, pymunk.Circle)):
                raise TypeError(
                    f"cannot cast rays against a {type(s).__name__}: only pymunk Poly, Segment "
                    "and Circle shapes are supported"
                )
            if s.body is None:
                raise ValueError(f"a {type(s).__name__} without a body has no world position")
            bodies.append(s.body)
        static = [
            s for s, b in zip(shapes, bodies, strict=True) if b.body_type == pymunk.Body.STATIC
        ]
        moving = [
            s for s, b in zip(shapes, bodies, strict=True) if b.body_type != pymunk.Body.STATIC
        ]
        ordered = static + moving
        kinds, counts = [], []
        for s in ordered:
            if isinstance(s, pymunk.Poly):
                kinds.append(POLY)
                counts.append(len(s.get_vertices()))
            elif isinstance(s, pymunk.Segment):
                kinds.append(SEGMENT)
                counts.append(2)
            else:
                kinds.append(CIRCLE)
                counts.append(1)
        n = len(ordered)
        self.kind = np.array(kinds, dtype=np.int8)
        self.start = np.zeros(n + 1, dtype=np.intp)
        np.cumsum(counts, out=self.start[1:])
        self.verts = np.zeros((int(self.start[-1]), 2))
        self.normals = np.zeros((int(self.start[-1]), 2))
        self.radius = np.zeros(n)
        self.bbox = np.zeros((n, 4))
        self.n_static = len(static)
        self._shapes = ordered
        for i in range(n):
            self._read(i)
        self.bucket = float(bucket)
        self._build_index()

    @classmethod
    def from_space(
        cls, space: pymunk.Space, shape_filter: pymunk.ShapeFilter, bucket: float = DEFAULT_BUCKET
    ) -> RayGeometry:
        """The shapes of ``space`` a shape with ``shape_filter`` collides with (no sensors).

        Args:
            space: The pymunk space.
            shape_filter: The filter of the shape whose collisions the rays should see (the
                robot's), so rays hit exactly what it bumps into.
            bucket: Side of an index bucket (m).
        """
        chosen = [s for s in space.shapes if not s.sensor and collides(s.filter, shape_filter)]
        return cls(chosen, bucket)

    @property
    def n_shapes(self) -> int:
        """How many shapes are copied."""
        return int(self.kind.size)

    def _read(self, i: int) -> None:
        """Copy shape ``i``'s world coordinates, normals and bounding box."""
        s, a = self._shapes[i], int(self.start[i])
        body = s.body
        assert body is not None  # checked in __init__
        if isinstance(s, pymunk.Poly):
            pts = [body.local_to_world(v) for v in s.get_vertices()]
            for j, p in enumerate(pts):
                q = pts[j - 1]
                # cpvnormalize(cpvrperp(b - a)): the outward normal of a counter-clockwise edge.
                self.normals[a + j] = _normalize(p.y - q.y, -(p.x - q.x))
        elif isinstance(s, pymunk.Segment):
            pts = [body.local_to_world(s.a), body.local_to_world(s.b)]
            dx, dy = _normalize(pts[1].x - pts[0].x, pts[1].y - pts[0].y)
            self.normals[a] = (-dy, dx)  # cpvperp
        else:
            pts = [body.local_to_world(s.offset)]
        for j, p in enumerate(pts):
            self.verts[a + j] = (p.x, p.y)
        r = float(s.radius)
        self.radius[i] = r
        v = self.verts[a : a + len(pts)]
        self.bbox[i] = (v[:, 0].min() - r, v[:, 1].min() - r, v[:, 0].max() + r, v[:, 1].max() + r)

    def refresh(self) -> None:
        """Re-read the shapes on non-static bodies (after the space moved them)."""
        for i in range(self.n_static, self.n_shapes):
            self._read(i)

    def _build_index(self) -> None:
        """Buckets over the static shapes' bounding boxes (every bucket a box overlaps)."""
        boxes = self.bbox[: self.n_static]
        if boxes.shape[0] == 0:
            self.grid_origin = (0.0, 0.0)
            self.grid_shape = (1, 1)
            self.bucket_start = np.zeros(2, dtype=np.intp)
            self.bucket_items = np.zeros(0, dtype=np.intp)
            return
        x0, y0 = float(boxes[:, 0].min()), float(boxes[:, 1].min())
        cols = max(1, math.ceil((float(boxes[:, 2].max()) - x0) / self.bucket))
        rows = max(1, math.ceil((float(boxes[:, 3].max()) - y0) / self.bucket))
        self.grid_origin = (x0, y0)
        self.grid_shape = (rows, cols)
        self.bucket_start, self.bucket_items = _bucket_index(
            boxes, x0, y0, 1.0 / self.bucket, rows, cols
        )


@njit(cache=True, nogil=True)
def _bucket_index(
    boxes: np.ndarray, x0: float, y0: float, inv: float, rows: int, cols: int
) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists of the boxes overlapping each bucket (row-major buckets)."""
    counts = np.zeros(rows * cols + 1, dtype=np.intp)
    for pass_ in range(2):
        if pass_ == 1:
            for k in range(rows * cols):
                counts[k + 1] += counts[k]
            items = np.empty(counts[rows * cols], dtype=np.intp)
            fill = counts[:-1].copy()
        for i in range(boxes.shape[0]):
            c0 = min(max(int(math.floor((boxes[i, 0] - x0) * inv)), 0), cols - 1)
            c1 = min(max(int(math.floor((boxes[i, 2] - x0) * inv)), 0), cols - 1)
            r0 = min(max(int(math.floor((boxes[i, 1] - y0) * inv)), 0), rows - 1)
            r1 = min(max(int(math.floor((boxes[i, 3] - y0) * inv)), 0), rows - 1)
            for r in range(r0, r1 + 1):
                for c in range(c0, c1 + 1):
                    k = r * cols + c
                    if pass_ == 0:
                        counts[k + 1] += 1
                    else:
                        items[fill[k]] = i
                        fill[k] += 1
    return counts, items


class GeometryPack:
    """Several :class:`RayGeometry` side by side: the arrays one kernel call reads.

    Geometry ``g`` of the pack is ``geometries[g]``; the same geometry object may appear more
    than once (robots in the same world), it is then stored once.

    Args:
        geometries: One per robot (or any sequence; rays name their geometry by index).
    """

    def __init__(self, geometries: Sequence[RayGeometry]) -> None:
        unique: list[RayGeometry] = []
        slot: dict[int, int] = {}
        ids = np.empty(len(geometries), dtype=np.intp)
        for k, g in enumerate(geometries):
            if id(g) not in slot:
                slot[id(g)] = len(unique)
                unique.append(g)
            ids[k] = slot[id(g)]
        self.geometries = list(geometries)
        self.ids = ids  #: per entry of ``geometries``: its slot in the packed arrays
        self._unique = unique
        shape_off = np.cumsum([0] + [g.n_shapes for g in unique])
        vert_off = np.cumsum([0] + [g.verts.shape[0] for g in unique])
        item_off = np.cumsum([0] + [g.bucket_items.size for g in unique])
        bucket_off = np.cumsum([0] + [g.bucket_start.size - 1 for g in unique])
        self._shape_off, self._vert_off = shape_off, vert_off
        cat = np.concatenate
        self.kind = cat([g.kind for g in unique] + [np.zeros(0, np.int8)])
        self.start = cat(
            [g.start[:-1] + vert_off[j] for j, g in enumerate(unique)] + [vert_off[-1:]]
        ).astype(np.intp)
        self.verts = cat([g.verts for g in unique] + [np.zeros((0, 2))])
        self.normals = cat([g.normals for g in unique] + [np.zeros((0, 2))])
        self.radius = cat([g.radius for g in unique] + [np.zeros(0)])
        self.bbox = cat([g.bbox for g in unique] + [np.zeros((0, 4))])
        self.bucket_start = cat(
            [g.bucket_start[:-1] + item_off[j] for j, g in enumerate(unique)] + [item_off[-1:]]
        ).astype(np.intp)
        self.bucket_items = cat(
            [g.bucket_items + shape_off[j] for j, g in enumerate(unique)] + [np.zeros(0, np.intp)]
        ).astype(np.intp)
        # Per slot: grid origin and inverse bucket side; rows, cols, first bucket, and the
        # range of moving shapes.
        self.grid_f = np.array(
            [(g.grid_origin[0], g.grid_origin[1], 1.0 / g.bucket) for g in unique], dtype=np.float64
        ).reshape(-1, 3)
        self.grid_i = np.array(
            [
                (
                    g.grid_shape[0],
                    g.grid_shape[1],
                    bucket_off[j],
                    shape_off[j] + g.n_static,
                    shape_off[j + 1],
                )
                for j, g in enumerate(unique)
            ],
            dtype=np.intp,
        ).reshape(-1, 5)
        self._moving = [j for j, g in enumerate(unique) if g.n_shapes > g.n_static]

    def refresh(self) -> None:
        """Re-read the moving shapes of every geometry and copy them into the pack."""
        for j in self._moving:
            g = self._unique[j]
            g.refresh()
            s0, s1 = self._shape_off[j] + g.n_static, self._shape_off[j + 1]
            v0 = self._vert_off[j] + g.start[g.n_static]
            v1 = self._vert_off[j + 1]
            self.verts[v0:v1] = g.verts[g.start[g.n_static] :]
            self.normals[v0:v1] = g.normals[g.start[g.n_static] :]
            self.radius[s0:s1] = g.radius[g.n_static :]
            self.bbox[s0:s1] = g.bbox[g.n_static :]

    def arrays(self) -> tuple[Any, ...]:
        """The packed arrays in the order the kernels take them."""
        return (
            self.kind,
            self.start,
            self.verts,
            self.normals,
            self.radius,
            self.bbox,
            self.bucket_start,
            self.bucket_items,
            self.grid_f,
            self.grid_i,
        )


# ----------------------------------------------------------------------------- kernels


@njit(cache=True, nogil=True, error_model="numpy")
def _circle_hit(
    cx: float, cy: float, r: float, ax: float, ay: float, bx: float, by: float
) -> float:
    """CircleSegmentQuery for a ray of radius 0: hit fraction, or 2.0 for none."""
    dax, day = ax - cx, ay - cy
    dbx, dby = bx - cx, by - cy
    aa = dax * dax + day * day
    ab = dax * dbx + day * dby
    bb = dbx * dbx + dby * dby
    qa = aa - 2.0 * ab + bb
    qb = ab - aa
    det = qb * qb - qa * (aa - r * r)
    if det >= 0.0:
        t = (-qb - math.sqrt(det)) / qa
        if 0.0 <= t and t <= 1.0:
            return t
    return 2.0


@njit(cache=True, nogil=True)
def _closest_distance(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Distance from p to segment a-b (cpClosetPointOnSegment with a, b as Chipmunk orders)."""
    dx, dy = ax - bx, ay - by
    lsq = dx * dx + dy * dy
    t = ((dx * (px - bx) + dy * (py - by)) / lsq) if lsq > 0.0 else 0.0
    t = min(max(t, 0.0), 1.0)
    qx, qy = bx + dx * t, by + dy * t
    return math.sqrt((px - qx) * (px - qx) + (py - qy) * (py - qy))


@njit(cache=True, nogil=True, error_model="numpy")
def _shape_hit(
    s: int,
    kind: np.ndarray,
    start: np.ndarray,
    verts: np.ndarray,
    normals: np.ndarray,
    radius: np.ndarray,
    ax: float,
    ay: float,
    bx: float,
    by: float,
) -> float:
    """cpShapeSegmentQuery for a ray of radius 0: hit fraction, or 2.0 for none."""
    a0 = start[s]
    count = start[s + 1] - a0
    r = radius[s]
    k = kind[s]
    if k == 2:  # circle
        cx, cy = verts[a0, 0], verts[a0, 1]
        if math.sqrt((ax - cx) * (ax - cx) + (ay - cy) * (ay - cy)) - r <= 0.0:
            return 0.0
        return _circle_hit(cx, cy, r, ax, ay, bx, by)
    if k == 1:  # segment
        tax, tay, tbx, tby = verts[a0, 0], verts[a0, 1], verts[a0 + 1, 0], verts[a0 + 1, 1]
        if _closest_distance(ax, ay, tax, tay, tbx, tby) - r <= 0.0:
            return 0.0
        nx, ny = normals[a0, 0], normals[a0, 1]
        d = (tax - ax) * nx + (tay - ay) * ny
        fx, fy = (-nx, -ny) if d > 0.0 else (nx, ny)
        ox, oy = fx * r - ax, fy * r - ay
        sax, say = tax + ox, tay + oy
        sbx, sby = tbx + ox, tby + oy
        dx, dy = bx - ax, by - ay
        if (dx * say - dy * sax) * (dx * sby - dy * sbx) <= 0.0:
            d_offset = d + (-r if d > 0.0 else r)
            ad = -d_offset
            bd = (dx * nx + dy * ny) - d_offset
            if ad * bd < 0.0:
                return ad / (ad - bd)
            return 2.0
        if r != 0.0:
            t1 = _circle_hit(tax, tay, r, ax, ay, bx, by)
            t2 = _circle_hit(tbx, tby, r, ax, ay, bx, by)
            t1 = 1.0 if t1 > 1.0 else t1
            t2 = 1.0 if t2 > 1.0 else t2
            return t1 if t1 < t2 else t2
        return 2.0
    # Polygon: the point query first (inside or within the radius: hit at 0).
    outside = False
    min_dist = math.inf
    px, py = verts[a0 + count - 1, 0], verts[a0 + count - 1, 1]
    for i in range(count):
        vx, vy = verts[a0 + i, 0], verts[a0 + i, 1]
        if normals[a0 + i, 0] * (ax - vx) + normals[a0 + i, 1] * (ay - vy) > 0.0:
            outside = True
        dist = _closest_distance(ax, ay, px, py, vx, vy)
        if dist < min_dist:
            min_dist = dist
        px, py = vx, vy
    if (min_dist if outside else -min_dist) - r <= 0.0:
        return 0.0
    hit = 2.0
    for i in range(count):
        nx, ny = normals[a0 + i, 0], normals[a0 + i, 1]
        vx, vy = verts[a0 + i, 0], verts[a0 + i, 1]
        an = ax * nx + ay * ny
        d = an - (vx * nx + vy * ny) - r
        if d < 0.0:
            continue
        bn = bx * nx + by * ny
        t = d / (an - bn)
        if t < 0.0 or 1.0 < t:
            continue
        qx, qy = ax * (1.0 - t) + bx * t, ay * (1.0 - t) + by * t
        dt = nx * qy - ny * qx
        j = a0 + (i - 1 + count) % count
        dt_min = nx * verts[j, 1] - ny * verts[j, 0]
        dt_max = nx * vy - ny * vx
        if dt_min <= dt and dt <= dt_max:
            hit = t  # the last face that passes, as Chipmunk keeps it
    if r > 0.0:
        best = 1.0 if hit > 1.0 else hit
        for i in range(count):
            t = _circle_hit(verts[a0 + i, 0], verts[a0 + i, 1], r, ax, ay, bx, by)
            if t < best:
                best = t
                hit = t
    return hit


@njit(cache=True, nogil=True)
def _first_hit(
    g: int,
    ax: float,
    ay: float,
    bx: float,
    by: float,
    kind: np.ndarray,
    start: np.ndarray,
    verts: np.ndarray,
    normals: np.ndarray,
    radius: np.ndarray,
    bbox: np.ndarray,
    bucket_start: np.ndarray,
    bucket_items: np.ndarray,
    grid_f: np.ndarray,
    grid_i: np.ndarray,
) -> float:
    """The smallest hit fraction of one ray in geometry slot ``g``; 1.0 if none below 1."""
    best = 1.0
    lox, hix = min(ax, bx), max(ax, bx)
    loy, hiy = min(ay, by), max(ay, by)
    rows, cols, b0 = grid_i[g, 0], grid_i[g, 1], grid_i[g, 2]
    x0, y0, inv = grid_f[g, 0], grid_f[g, 1], grid_f[g, 2]
    c0 = int(math.floor((lox - x0) * inv))
    c1 = int(math.floor((hix - x0) * inv))
    r0 = int(math.floor((loy - y0) * inv))
    r1 = int(math.floor((hiy - y0) * inv))
    # Rays outside the index's extent still reach the shapes of the border buckets.
    c0, c1 = min(max(c0, 0), cols - 1), min(max(c1, 0), cols - 1)
    r0, r1 = min(max(r0, 0), rows - 1), min(max(r1, 0), rows - 1)
    for row in range(r0, r1 + 1):
        for col in range(c0, c1 + 1):
            k = b0 + row * cols + col
            for m in range(bucket_start[k], bucket_start[k + 1]):
                s = bucket_items[m]
                if bbox[s, 0] > hix or bbox[s, 2] < lox or bbox[s, 1] > hiy or bbox[s, 3] < loy:
                    continue
                t = _shape_hit(s, kind, start, verts, normals, radius, ax, ay, bx, by)
                if t < best:
                    best = t
    for s in range(grid_i[g, 3], grid_i[g, 4]):
        if bbox[s, 0] > hix or bbox[s, 2] < lox or bbox[s, 1] > hiy or bbox[s, 3] < loy:
            continue
        t = _shape_hit(s, kind, start, verts, normals, radius, ax, ay, bx, by)
        if t < best:
            best = t
    return best


@njit(cache=True, nogil=True)
def _cast_segments(
    starts: np.ndarray,
    ends: np.ndarray,
    slots: np.ndarray,
    kind: np.ndarray,
    start: np.ndarray,
    verts: np.ndarray,
    normals: np.ndarray,
    radius: np.ndarray,
    bbox: np.ndarray,
    bucket_start: np.ndarray,
    bucket_items: np.ndarray,
    grid_f: np.ndarray,
    grid_i: np.ndarray,
    out: np.ndarray,
) -> None:
    for i in range(starts.shape[0]):
        out[i] = _first_hit(
            slots[i],
            starts[i, 0],
            starts[i, 1],
            ends[i, 0],
            ends[i, 1],
            kind,
            start,
            verts,
            normals,
            radius,
            bbox,
            bucket_start,
            bucket_items,
            grid_f,
            grid_i,
        )


@njit(cache=True, nogil=True)
def _cast_ring(
    poses: np.ndarray,
    slots: np.ndarray,
    directions: np.ndarray,
    inner: float,
    outer: float,
    kind: np.ndarray,
    start: np.ndarray,
    verts: np.ndarray,
    normals: np.ndarray,
    radius: np.ndarray,
    bbox: np.ndarray,
    bucket_start: np.ndarray,
    bucket_items: np.ndarray,
    grid_f: np.ndarray,
    grid_i: np.ndarray,
    out: np.ndarray,
) -> None:
    for n in range(poses.shape[0]):
        x, y, theta = poses[n, 0], poses[n, 1], poses[n, 2]
        ct, st = math.cos(theta), math.sin(theta)
        for j in range(directions.shape[0]):
            cb, sb = directions[j, 0], directions[j, 1]
            c, s = ct * cb - st * sb, st * cb + ct * sb  # the ray direction in the world
            out[n, j] = _first_hit(
                slots[n],
                x + inner * c,
                y + inner * s,
                x + outer * c,
                y + outer * s,
                kind,
                start,
                verts,
                normals,
                radius,
                bbox,
                bucket_start,
                bucket_items,
                grid_f,
                grid_i,
            )


def cast_segments(
    pack: GeometryPack,
    starts: np.ndarray,
    ends: np.ndarray,
    geometry: np.ndarray | int = 0,
) -> np.ndarray:
    """First-hit fractions of rays from ``starts`` to ``ends`` (pymunk's ``alpha``; 1.0: none).

    Args:
        pack: The geometries.
        starts: ``(R, 2)`` ray starts (m).
        ends: ``(R, 2)`` ray ends (m).
        geometry: Per ray (or one for all) the index into ``pack.geometries``.

    Returns:
        ``(R,)`` float64 fractions in [0, 1].
    """
    starts = np.ascontiguousarray(starts, dtype=np.float64).reshape(-1, 2)
    ends = np.ascontiguousarray(ends, dtype=np.float64).reshape(-1, 2)
    if starts.shape != ends.shape:
        raise ValueError(f"starts {starts.shape} and ends {ends.shape} must have the same shape")
    which = np.broadcast_to(np.asarray(geometry, dtype=np.intp), (starts.shape[0],))
    out = np.empty(starts.shape[0])
    slots = np.ascontiguousarray(pack.ids[which])
    _cast_segments(starts, ends, slots, *pack.arrays(), out)  # type: ignore[call-arg]
    return out


def cast_ring(
    pack: GeometryPack,
    poses: np.ndarray,
    directions: np.ndarray,
    inner: float,
    outer: float,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """First-hit fractions of a ring of rays around each robot, all robots in one call.

    Robot ``n`` (pose ``poses[n] = (x, y, theta)``) casts in ``pack.geometries[n]``, from
    ``inner`` to ``outer`` m from its centre, along each of ``directions`` (``(cos, sin)``
    relative to its heading). The ray ends are computed as ``PhysicsWorld.cast_ring`` did
    before rays were compiled, so the fractions are pymunk's.

    Args:
        pack: One geometry per robot.
        poses: ``(N, 3)`` float64.
        directions: ``(D, 2)`` float64.
        inner: Ray start distance from the robot centre (m).
        outer: Ray end distance (m).
        out: Optional ``(N, D)`` float64 output.

    Returns:
        ``(N, D)`` fractions in [0, 1] (1.0: nothing hit).
    """
    if poses.shape[0] != len(pack.ids):
        raise ValueError(
            f"{poses.shape[0]} poses for a pack of {len(pack.ids)} geometries: one per robot"
        )
    if out is None:
        out = np.empty((poses.shape[0], directions.shape[0]))
    # numba's stub sees one positional parameter, hence the ignore.
    _cast_ring(  # type: ignore[call-arg]
        poses, pack.ids, directions, float(inner), float(outer), *pack.arrays(), out
    )
    return out
