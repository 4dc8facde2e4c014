"""Shrink a building's ROS map to the Khepera's scale: crop it to its mapped part, new resolution.

A ``map_server`` map of a real building (tens of metres at 0.05 m per pixel) is far too large
for a robot of 5.5 cm with 15 cm sonars. This writes the same pixels, cropped to the part
that is mapped (known free or occupied, plus ``--margin`` pixels), at a resolution that makes
its longer side ``--size`` metres (or at ``--resolution``). The classes of the pixels are
kept (occupied, free, unknown); the origin is set to (0, 0). The maps of
``assets/rosmaps/`` were made so. Pick the size so that the doors and corridors stay about
15 cm wide or more, as the built-in maze's corridors (the robot's collision disc is 6 cm
across): a door narrower than the robot closes the room behind it, which nothing here
reports; judge that on the written image.

Usage:
    python scripts/shrink_ros_map.py building.yaml small/building.yaml --size 2.5
    python scripts/shrink_ros_map.py building.yaml small/building.yaml --resolution 0.006

An existing output map is not overwritten unless ``--force`` is given.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import numpy.typing as npt

from occgrid_env.worlds.ros import read_ros_map, save_ros_map


def crop_to_known(classes: npt.NDArray[np.int8], margin: int) -> npt.NDArray[np.int8]:
    """The smallest window holding every known cell (free 0 or occupied 100), ``margin``
    cells wider on each side where the image has them.

    Raises:
        ValueError: If no cell is known, or ``margin`` is negative.
    """
    if margin < 0:
        raise ValueError(f"margin must be >= 0 pixels, got {margin}")
    known = np.argwhere(classes >= 0)
    if known.size == 0:
        raise ValueError("the map has no known cell (every pixel is unknown): nothing to crop to")
    (r0, c0), (r1, c1) = known.min(axis=0), known.max(axis=0)
    rows, cols = classes.shape
    return classes[
        max(r0 - margin, 0) : min(r1 + margin + 1, rows),
        max(c0 - margin, 0) : min(c1 + margin + 1, cols),
    ]


def shrink_ros_map(
    source: str | Path,
    target: str | Path,
    size: float | None = None,
    resolution: float | None = None,
    margin: int = 3,
    force: bool = False,
) -> tuple[tuple[int, int], float]:
    """Write ``source`` cropped to its mapped part at a new resolution as ``target``.

    Args:
        source: The map's YAML.
        target: The new map's YAML (its image goes beside it, as a PGM of the same stem).
        size: The cropped map's longer side (m); or give ``resolution``.
        resolution: The new cell size (m).
        margin: Unknown pixels kept around the mapped part.
        force: Overwrite an existing ``target``.

    Returns:
        The cropped shape (rows, cols) and the resolution written.

    Raises:
        ValueError: Naming the bad argument: neither or both of size and resolution, a size
            or resolution that is not a finite number > 0, an existing target without
            ``force``, a map with nothing known.
    """
    if (size is None) == (resolution is None):
        raise ValueError("give exactly one of size (m, the longer side) and resolution (m/cell)")
    for name, value in (("size", size), ("resolution", resolution)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite number > 0 (m), got {value}")
    target = Path(target)
    for path in (target, target.with_suffix(".pgm")):  # the map and its image
        if path.exists() and not force:
            raise ValueError(f"{path} exists: pass force=True (--force) to overwrite it")
    classes, _, _ = read_ros_map(source)
    cropped = crop_to_known(classes, margin)
    res = resolution if resolution is not None else float(size or 0.0) / max(cropped.shape)
    occupancy = np.where(cropped == 100, 1.0, np.where(cropped == 0, 0.0, np.nan))
    save_ros_map(target, occupancy, res, (0.0, 0.0))
    return (int(cropped.shape[0]), int(cropped.shape[1])), float(res)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", help="the building's map YAML")
    parser.add_argument("target", help="the new map's YAML (its PGM is written beside it)")
    scale = parser.add_mutually_exclusive_group(required=True)
    scale.add_argument("--size", type=float, help="the cropped map's longer side (m)")
    scale.add_argument("--resolution", type=float, help="the new cell size (m)")
    parser.add_argument("--margin", type=int, default=3, help="unknown pixels kept around")
    parser.add_argument("--force", action="store_true", help="overwrite an existing target")
    args = parser.parse_args()
    try:
        (rows, cols), res = shrink_ros_map(
            args.source, args.target, args.size, args.resolution, args.margin, args.force
        )
    except (ValueError, FileNotFoundError) as exc:
        raise SystemExit(f"shrink_ros_map: {exc}") from exc
    width, height = cols * res, rows * res
    print(f"{args.target}: {cols} x {rows} px at {res:g} m = {width:.2f} m x {height:.2f} m")


if __name__ == "__main__":
    main()
