"""The built-in worlds, modelled on the paper's test environments.

:data:`BUILTIN_WORLDS` are ``open`` (1 m x 1 m open area), ``maze`` and ``office``
(1.5 m x 1.5 m each) and ``tiny`` (0.5 m, for fast tests).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence

import numpy as np

from occgrid_env.worlds.world import BoolArray, World

BUILTIN_WORLDS: tuple[str, ...] = ("open", "maze", "office", "tiny")
"""Names accepted by :func:`builtin_world` and :func:`~occgrid_env.worlds.load_world`."""

# --------------------------------------------------------------------------------------------
# Built-in worlds
# --------------------------------------------------------------------------------------------

_RES = 0.01
_WALL = 2  # cells (2 cm)

# Maze: 8 x 8 lattice, drawn top row first. Odd rows/columns are corridors, even ones walls.
_MAZE_ASCII = (
    "#################",
    "# #     #       #",
    "# ### # # ##### #",
    "# #   # # #   # #",
    "# # ### # # # # #",
    "#   # # #   #   #",
    "##### # ### ### #",
    "#     #     #   #",
    "##### ####### ###",
    "#           #   #",
    "# ### ##### ### #",
    "# #   #     #   #",
    "# # # ####### ###",
    "#   # #     # # #",
    "# ### # ### # # #",
    "#   #     #     #",
    "#################",
)
# Corridor widths (cells), left to right and bottom to top: 8 corridors + 9 walls of 2 = 150.
_MAZE_CORRIDORS = (17, 16, 17, 16, 17, 16, 17, 16)


def _box_world(n: int) -> BoolArray:
    occ = np.zeros((n, n), dtype=bool)
    occ[:_WALL, :] = occ[-_WALL:, :] = True
    occ[:, :_WALL] = occ[:, -_WALL:] = True
    return occ


def _fill(occ: BoolArray, boxes: Sequence[tuple[int, int, int, int]]) -> None:
    """Marks boxes given as (x0, y0, x1, y1) in cells (half-open)."""
    for x0, y0, x1, y1 in boxes:
        occ[y0:y1, x0:x1] = True


def _ascii_grid(lines: Sequence[str], corridors: Sequence[int]) -> BoolArray:
    """Rasterises a '#'/' ' lattice drawing (top line first) with 2-cell walls."""
    spans = []
    for k in range(len(lines)):
        spans.append(_WALL if k % 2 == 0 else corridors[k // 2])
    edges = np.concatenate(([0], np.cumsum(spans)))
    n = int(edges[-1])
    occ = np.zeros((n, n), dtype=bool)
    for k, line in enumerate(reversed(lines)):  # reversed: row 0 is the bottom
        for j, ch in enumerate(line):
            if ch == "#":
                occ[edges[k] : edges[k + 1], edges[j] : edges[j + 1]] = True
    return occ


def _builtin_open() -> World:
    occ = _box_world(100)
    _fill(
        occ,
        [
            (20, 22, 32, 30),  # box 12 x 8 cm
            (62, 18, 70, 26),  # pillar 8 x 8 cm
            (40, 48, 55, 58),  # box 15 x 10 cm
            (20, 70, 27, 77),  # pillar 7 x 7 cm
            (70, 66, 80, 80),  # box 10 x 14 cm
        ],
    )
    return World("open", occ, _RES, (0.0, 0.0), (0.15, 0.50, 0.0))


def _builtin_maze() -> World:
    occ = _ascii_grid(_MAZE_ASCII, _MAZE_CORRIDORS)
    # Start in the centre of the bottom-left corridor cell (2..19 cm), heading up (+y).
    return World("maze", occ, _RES, (0.0, 0.0), (0.105, 0.105, math.pi / 2))


def _builtin_office() -> World:
    occ = _box_world(150)
    # Corridor y 64..86 cm across the whole width; two rooms below, three above.
    walls = [
        (2, 62, 148, 64),  # lower corridor wall
        (2, 86, 148, 88),  # upper corridor wall
        (74, 2, 76, 62),  # between lower rooms
        (50, 88, 52, 148),  # between upper rooms 1 and 2
        (98, 88, 100, 148),  # between upper rooms 2 and 3
    ]
    _fill(occ, walls)
    doors = [
        (30, 62, 44, 64),  # lower-left room, 14 cm
        (100, 62, 114, 64),  # lower-right room, 14 cm
        (18, 86, 32, 88),  # upper-left room, 14 cm
        (68, 86, 82, 88),  # upper-middle room, 14 cm
        (120, 86, 134, 88),  # upper-right room, 14 cm
        (98, 120, 100, 133),  # upper-middle <-> upper-right, 13 cm (a loop)
    ]
    for x0, y0, x1, y1 in doors:
        occ[y0:y1, x0:x1] = False
    furniture = [
        # lower-left room (x 2..74, y 2..62)
        (10, 2, 30, 12),  # desk against the bottom wall
        (2, 35, 10, 50),  # cabinet against the left wall
        (45, 25, 51, 31),  # chair
        (59, 20, 74, 28),  # desk against the right wall
        # lower-right room (x 76..148, y 2..62)
        (100, 24, 118, 36),  # table
        (134, 2, 148, 10),  # cabinet in the corner
        (76, 30, 81, 48),  # bookshelf against the left wall
        # upper-left room (x 2..50, y 88..148)
        (10, 140, 30, 148),  # desk against the top wall
        (2, 100, 8, 112),  # cabinet against the left wall
        (30, 110, 38, 118),  # box
        # upper-middle room (x 52..98, y 88..148)
        (60, 138, 76, 148),  # desk against the top wall
        (70, 108, 80, 118),  # table
        # upper-right room (x 100..148, y 88..148)
        (142, 100, 148, 120),  # cabinet against the right wall
        (112, 140, 130, 148),  # desk against the top wall
        (112, 110, 118, 116),  # chair
        # corridor end
        (142, 78, 148, 86),  # plant in the corner
    ]
    _fill(occ, furniture)
    return World("office", occ, _RES, (0.0, 0.0), (0.10, 0.75, 0.0))


def _builtin_tiny() -> World:
    occ = _box_world(50)
    _fill(occ, [(14, 26, 22, 34), (32, 12, 38, 18)])
    return World("tiny", occ, _RES, (0.0, 0.0), (0.12, 0.12, 0.0))


_BUILDERS: dict[str, Callable[[], World]] = {
    "open": _builtin_open,
    "maze": _builtin_maze,
    "office": _builtin_office,
    "tiny": _builtin_tiny,
}


@functools.lru_cache(maxsize=8)
def builtin_world(name: str) -> World:
    """Returns a built-in world (cached; the grid is read-only).

    Args:
        name: One of :data:`BUILTIN_WORLDS`.

    Raises:
        ValueError: For an unknown name (the message lists the valid ones).
    """
    if name not in _BUILDERS:
        raise ValueError(
            f"unknown built-in world {name!r}; valid names: {', '.join(BUILTIN_WORLDS)}"
        )
    return _BUILDERS[name]()
