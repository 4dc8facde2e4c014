"""The Pymunk world: static walls, the robot's dynamic disc, stepping and ray casts.

Two traps are avoided here: the robot's commanded velocity comes into being inside
``space.step``, after positions are integrated and before contacts are solved, so the solver
still sees the wall in the same step (setting ``body.velocity`` before ``space.step`` lets a
dynamic disc pass through a wall even at 20 cm/s, measured with pymunk 7.4; a ray cast from
the robot's centre without a filter hits the robot itself at alpha 0), and every ray is
filtered to the wall category, which is exactly what the robot's own shape collides with, so
rays never hit the robot and never miss a wall it would bump into. The rays are cast by the
compiled kernel of :mod:`occgrid_env.raycast` on a copy of exactly those shapes (equal to
pymunk's own ray query, without a Python call per ray).

Moving obstacles (:mod:`occgrid_env.movers`) are axis-aligned boxes on kinematic bodies in
the wall category: the robot collides with them and the rays see them, exactly as walls.
Their current geometry is :attr:`PhysicsWorld.kinematic_boxes`, one ``(xmin, ymin, xmax,
ymax)`` row per box, beside the static :attr:`PhysicsWorld.static_rectangles`; together
they are everything a ray can hit.

The velocity is set the way a ``velocity_func`` callback would set it, without the Python
callback: with the space's damping at 0, Chipmunk's own velocity update is
``v = force / mass * dt``, so a force of ``mass * v / dt`` applied before the substep makes
the velocity ``v`` at exactly that point of the step.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
import pymunk

from occgrid_env.raycast import GeometryPack, RayGeometry
from occgrid_env.raycast import cast_ring as _cast_ring
from occgrid_env.robot import wrap_angle

try:  # pymunk's cffi layer: cpSpaceStep without the public step's per-call bookkeeping
    from pymunk._chipmunk import ffi as _ffi
    from pymunk._chipmunk import lib as _lib
except ImportError:  # pragma: no cover - a pymunk without the private layer
    _ffi = _lib = None

__all__ = ["PhysicsWorld"]

ROBOT_CATEGORY = 0b01
WALL_CATEGORY = 0b10
_ROBOT_TYPE = 1
_WALL_TYPE = 2
_MOVER_TYPE = 3


def _corners(rect: Iterable[float]) -> list[tuple[float, float]]:
    xmin, ymin, xmax, ymax = rect
    return [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]


class PhysicsWorld:
    """A 2-D world of axis-aligned static boxes and one disc-shaped robot.

    Args:
        rectangles: Obstacles as ``(xmin, ymin, xmax, ymax)`` in metres.
        robot_radius: Radius of the robot's disc (m).
        robot_mass: Mass of the robot (kg).
        pose: Initial ``(x, y, theta)`` of the robot.
        contact_skin: Extra radius of the collision disc (m). Pymunk detects a contact only
            once shapes overlap, up to one substep's travel; a skin at least that thick keeps
            the true disc from ever overlapping a wall.
    """

    def __init__(
        self,
        rectangles: Iterable[tuple[float, float, float, float]],
        robot_radius: float,
        robot_mass: float,
        pose: tuple[float, float, float],
        contact_skin: float = 0.0,
    ) -> None:
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.damping = 0.0  # the velocity update is then v = force / mass * dt (see above)
        space.iterations = 10
        space.collision_slop = 1e-4  # the default 0.1 is meant for pixel units
        space.solver_mode = (
            pymunk.SolverMode.BASELINE
        )  # explicit so a future default cannot change rollouts
        wall_filter = pymunk.ShapeFilter(categories=WALL_CATEGORY)
        static = space.static_body
        self.static_rectangles = np.array(list(rectangles), dtype=np.float64).reshape(-1, 4)
        self.static_rectangles.flags.writeable = False
        for rect in self.static_rectangles.tolist():
            box = pymunk.Poly(static, _corners(rect))
            box.filter = wall_filter
            box.collision_type = _WALL_TYPE
            box.friction = 0.3
            space.add(box)

        # Infinite moment: the heading follows the wheels only, contacts cannot spin the robot.
        body = pymunk.Body(robot_mass, math.inf)
        body.position = (pose[0], pose[1])
        body.angle = pose[2]
        shape = pymunk.Circle(body, robot_radius + contact_skin)
        shape.filter = pymunk.ShapeFilter(categories=ROBOT_CATEGORY, mask=WALL_CATEGORY)
        shape.collision_type = _ROBOT_TYPE
        shape.friction = 0.3
        space.add(body, shape)

        space.on_collision(
            _ROBOT_TYPE, _WALL_TYPE, begin=self._on_contact_begin, separate=self._on_separate
        )
        space.on_collision(
            _ROBOT_TYPE, _MOVER_TYPE, begin=self._on_mover_begin, separate=self._on_separate
        )
        self._wall_filter = wall_filter
        self._mover_shapes: list[pymunk.Poly] = []
        self._kinematic_boxes = np.zeros((0, 4), dtype=np.float64)
        self.mover_contact_begins = 0

        self.space = space
        self.body = body
        self.robot_shape = shape
        self.ray_filter = pymunk.ShapeFilter(mask=WALL_CATEGORY)
        self._cp_body: Any = None
        self._make_cffi_handles()
        self.ray_geometry: RayGeometry
        self.ray_pack: GeometryPack
        self.rebuild_ray_geometry()
        self.contact_begins = 0
        self._touching = 0
        self._mass = float(robot_mass)
        # Angular velocity of the substep under way: the command's from the second substep
        # of a step on (see step()).
        self._turn_rate = 0.0
        self._pose: tuple[float, float, float] | None = None
        self._stepped = False

    def _make_cffi_handles(self) -> None:
        """The C-level handles of the fast paths (none without pymunk's private layer)."""
        if _ffi is None:
            return
        self._cp_body = self.body._body

    def __getstate__(self) -> dict[str, Any]:
        """Picklable state: everything but the cffi handles, which are rebuilt on load.

        The Pymunk space pickles itself, bodies, shapes, the collision handlers (bound
        methods of this object) and its cached arbiters, so a contact under way (and its
        accumulated impulses) is carried over.
        """
        cdata = () if _ffi is None else (_ffi.CData,)
        return {k: (None if isinstance(v, cdata) else v) for k, v in self.__dict__.items()}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._make_cffi_handles()
        # The new space's first step goes through the public step, which checks the bodies.
        self._stepped = False

    def _on_contact_begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self.contact_begins += 1
        self._touching += 1

    def _on_mover_begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self.mover_contact_begins += 1
        self._on_contact_begin(arbiter, space, data)

    def _on_separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self._touching -= 1

    @property
    def kinematic_boxes(self) -> np.ndarray:
        """The moving boxes now, ``(n, 4)`` rows of ``(xmin, ymin, xmax, ymax)`` (read-only)."""
        view = self._kinematic_boxes.view()
        view.flags.writeable = False
        return view

    def add_kinematic_boxes(self, boxes: np.ndarray) -> None:
        """Add axis-aligned boxes that can move (see :meth:`set_kinematic_boxes`).

        Each is a kinematic body's shape in the wall category: the robot collides with it and
        the rays see it (contacts with them also count in ``mover_contact_begins``). Call
        before the first :meth:`step` (the fast step path assumes a fixed set of bodies).

        Args:
            boxes: ``(n, 4)`` rows of ``(xmin, ymin, xmax, ymax)`` (m), each of positive area.
        """
        if self._stepped:
            raise RuntimeError("add_kinematic_boxes must come before the first step")
        boxes = self._checked_boxes(boxes)
        for rect in boxes.tolist():
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            shape = pymunk.Poly(body, _corners(rect))
            shape.filter = self._wall_filter
            shape.collision_type = _MOVER_TYPE
            shape.friction = 0.3
            self.space.add(body, shape)
            self._mover_shapes.append(shape)
        self._kinematic_boxes = np.concatenate([self._kinematic_boxes, boxes])
        self.rebuild_ray_geometry()  # the compiled rays must see the new shapes too

    def set_kinematic_boxes(self, boxes: np.ndarray) -> None:
        """Move the kinematic boxes to new rectangles, all at once, between steps.

        A box jumps to its new place (its body has no velocity). Whoever moves them must keep
        them clear of the robot: :mod:`occgrid_env.movers` moves a box only while its
        old and new rectangles stay farther from the robot than it can travel in a step plus
        the contact skin, so no contact is ever made by a box that moved.

        Args:
            boxes: ``(n, 4)`` rows of ``(xmin, ymin, xmax, ymax)``, one per added box.
        """
        boxes = self._checked_boxes(boxes)
        if boxes.shape != self._kinematic_boxes.shape:
            raise ValueError(
                f"set_kinematic_boxes needs {len(self._mover_shapes)} boxes, got {len(boxes)}"
            )
        changed = np.flatnonzero(np.any(boxes != self._kinematic_boxes, axis=1))
        for i in changed.tolist():
            shape = self._mover_shapes[i]
            shape.unsafe_set_vertices(_corners(boxes[i].tolist()))
            self.space.reindex_shapes_for_body(shape.body)  # rays query the spatial index
        self._kinematic_boxes = boxes
        if changed.size:
            self.refresh_ray_geometry()  # and the compiled rays their copy of the shapes

    @staticmethod
    def _checked_boxes(boxes: np.ndarray) -> np.ndarray:
        array = np.array(boxes, dtype=np.float64).reshape(-1, 4)
        if not (
            np.isfinite(array).all()
            and (array[:, 2] > array[:, 0]).all()
            and (array[:, 3] > array[:, 1]).all()
        ):
            raise ValueError(
                "kinematic boxes must be finite (xmin, ymin, xmax, ymax) rows with "
                f"xmax > xmin and ymax > ymin, got {array.tolist()}"
            )
        return array

    @property
    def pose(self) -> tuple[float, float, float]:
        """The true ``(x, y, theta)`` of the robot, theta wrapped to [-pi, pi)."""
        if self._pose is None:
            x, y = self.body.position
            theta = wrap_angle(float(self.body.angle))
            self._pose = (float(x), float(y), theta)
        return self._pose

    def in_contact(self) -> bool:
        """Whether the robot touches a wall now."""
        return self._touching > 0

    def step(self, forward_speed: float, turn_rate: float, duration: float, substeps: int) -> None:
        """Drive the body at a forward speed (m/s) and turn rate (rad/s) for ``duration`` s.

        Each substep first integrates positions with the velocities the last one left (so a
        new command acts from the second substep on), then sets the velocity to move along
        the chord of this substep's arc (free of contacts, the position after each substep is
        on the closed-form arc, not an Euler step), then solves contacts.
        """
        dt = duration / substeps
        half_turn = 0.5 * turn_rate * dt
        chord_speed = forward_speed * (
            math.sin(half_turn) / half_turn if abs(half_turn) > 1e-9 else 1.0
        )
        push = self._mass * chord_speed / dt  # force that makes the velocity chord_speed
        self._pose = None
        body = self.body
        cp_body = self._cp_body
        cp_space = self.space._space
        for _ in range(substeps):
            spin = self._turn_rate  # integrates this substep's heading
            if _lib is None:
                heading = body.angle + spin * dt + half_turn
                body.force = (push * math.cos(heading), push * math.sin(heading))
                body.angular_velocity = spin
                self.space.step(dt)
            else:
                heading = _lib.cpBodyGetAngle(cp_body) + spin * dt + half_turn
                _lib.cpBodySetForce(cp_body, (push * math.cos(heading), push * math.sin(heading)))
                _lib.cpBodySetAngularVelocity(cp_body, spin)
                if self._stepped:
                    _lib.cpSpaceStep(cp_space, dt)
                else:
                    # The public step validates bodies on first use; later substeps skip
                    # its bookkeeping (nothing is added or removed while stepping here).
                    self.space.step(dt)
                    self._stepped = True
            self._turn_rate = turn_rate
        self.refresh_ray_geometry()

    def cast(self, start: tuple[float, float], end: tuple[float, float]) -> float | None:
        """Fraction of the segment start -> end at which it first hits a wall, or None."""
        hit = self.space.segment_query_first(start, end, 0.0, self.ray_filter)
        return None if hit is None else hit.alpha

    def rebuild_ray_geometry(self) -> None:
        """Copy the shapes the robot collides with for the compiled ray casts.

        Called at construction; call it again after adding or removing shapes. Shapes on
        moving bodies are re-read after every :meth:`step` (see :mod:`occgrid_env.raycast`).
        """
        self.ray_geometry = RayGeometry.from_space(self.space, self.robot_shape.filter)
        self.ray_pack = GeometryPack([self.ray_geometry])
        self._moving_shapes = self.ray_geometry.n_shapes > self.ray_geometry.n_static

    def refresh_ray_geometry(self) -> None:
        """Re-read the shapes on moving bodies into the ray geometry (after the space moved)."""
        if self._moving_shapes:
            self.ray_pack.refresh()

    def pose_array(self) -> np.ndarray:
        """:attr:`pose` as a float64 array ``(x, y, theta)``."""
        return np.array(self.pose, dtype=np.float64)

    def cast_fractions(self, directions: np.ndarray, inner: float, outer: float) -> np.ndarray:
        """``cast`` for rays from the robot, ``inner`` to ``outer`` m from its centre.

        One compiled call for all rays (:func:`occgrid_env.raycast.cast_ring`), against the
        shapes the robot collides with; the fractions equal pymunk's ``segment_query_first``.

        Args:
            directions: ``(D, 2)`` float64: ``(cos, sin)`` of each ray relative to the heading.

        Returns:
            ``(D,)`` float64: per ray, the fraction of its length at which it first hits a
            wall; 1.0 if none.
        """
        return _cast_ring(self.ray_pack, self.pose_array()[None, :], directions, inner, outer)[0]

    def cast_ring(
        self, directions: Iterable[tuple[float, float]], inner: float, outer: float
    ) -> list[float]:
        """:meth:`cast_fractions` for any sequence of ``(cos, sin)``, as a list of floats."""
        array = np.ascontiguousarray(np.asarray(list(directions), dtype=np.float64).reshape(-1, 2))
        return self.cast_fractions(array, inner, outer).tolist()  # type: ignore[no-any-return]
