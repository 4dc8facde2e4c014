"""The physical robot the defaults model, a Khepera: the one source of its body radius.

A module of constants with no imports, so that the config (:mod:`occgrid_env.config`) and the
world generator (:mod:`occgrid_env.worlds.generator`), which the config itself imports, read
the same number. Every other radius in the package is derived from it with a named margin:

* the collision disc of the physics is ``radius + RobotConfig.contact_skin`` (the largest
  travel in one physics substep plus 0.1 mm: 29.6 mm at the defaults), because pymunk sees a
  contact only once the shapes overlap;
* the generator's guarantees are checked for ``radius + GENERATOR_MARGIN`` (28.5 mm at the
  default radius), see :data:`occgrid_env.worlds.generator.GENERATOR_MARGIN`.
"""

from __future__ import annotations

__all__ = ["ROBOT_RADIUS"]

#: Body radius of the robot (m): a Khepera is a 55 mm disc. The default of
#: :attr:`occgrid_env.config.RobotConfig.radius`.
ROBOT_RADIUS = 0.0275
