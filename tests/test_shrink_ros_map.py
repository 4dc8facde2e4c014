"""scripts/shrink_ros_map.py: a building's map cropped to its mapped part at a new scale."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from script_modules import load_script  # tests/ is on sys.path (pytest's prepend import mode)

from occgrid_env.worlds.ros import load_ros_map, read_ros_map, save_ros_map


@pytest.fixture(scope="module")
def script():
    return load_script("shrink_ros_map")


def _building(path: Path) -> np.ndarray:
    """A 50 x 80 map at 0.05 m: unknown around a walled room at rows 10-29, cols 20-59."""
    occupancy = np.full((50, 80), np.nan)
    occupancy[10:30, 20:60] = 1.0
    occupancy[11:29, 21:59] = 0.0
    save_ros_map(path, occupancy, 0.05, (-3.0, 4.0))
    classes, _, _ = read_ros_map(path)
    return classes


def test_crop_keeps_the_known_part_and_a_margin_clipped_at_the_edges(script) -> None:
    classes = np.full((6, 7), -1, dtype=np.int8)
    classes[1, 2] = 100
    classes[3, 5] = 0
    np.testing.assert_array_equal(script.crop_to_known(classes, 0), classes[1:4, 2:6])
    np.testing.assert_array_equal(script.crop_to_known(classes, 1), classes[0:5, 1:7])
    np.testing.assert_array_equal(script.crop_to_known(classes, 9), classes)
    with pytest.raises(ValueError, match="no known cell"):
        script.crop_to_known(np.full((3, 3), -1, dtype=np.int8), 0)
    with pytest.raises(ValueError, match="margin must be >= 0"):
        script.crop_to_known(classes, -1)


def test_shrunk_map_has_the_same_classes_at_the_size_asked_for(script, tmp_path: Path) -> None:
    classes = _building(tmp_path / "building.yaml")
    shape, resolution = script.shrink_ros_map(
        tmp_path / "building.yaml", tmp_path / "small.yaml", size=2.0, margin=2
    )
    assert shape == (24, 44)  # the room's 20 x 40 cells and two unknown ones around
    assert resolution == pytest.approx(2.0 / 44)
    small, res, origin = read_ros_map(tmp_path / "small.yaml")
    np.testing.assert_array_equal(small, classes[8:32, 18:62])
    assert res == pytest.approx(resolution) and origin == (0.0, 0.0)
    assert math.isclose(max(small.shape) * res, 2.0)
    assert load_ros_map(tmp_path / "small.yaml").occupied.shape == small.shape  # a world
    script.shrink_ros_map(tmp_path / "building.yaml", tmp_path / "fixed.yaml", resolution=0.01)
    assert read_ros_map(tmp_path / "fixed.yaml")[1] == pytest.approx(0.01)


def test_bad_arguments_name_the_fix_and_an_existing_map_is_kept(script, tmp_path: Path) -> None:
    _building(tmp_path / "building.yaml")
    source = tmp_path / "building.yaml"
    with pytest.raises(ValueError, match="exactly one of size"):
        script.shrink_ros_map(source, tmp_path / "a.yaml")
    with pytest.raises(ValueError, match="exactly one of size"):
        script.shrink_ros_map(source, tmp_path / "a.yaml", size=2.0, resolution=0.01)
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="size must be a finite number > 0"):
            script.shrink_ros_map(source, tmp_path / "a.yaml", size=bad)
    assert not (tmp_path / "a.yaml").exists()
    script.shrink_ros_map(source, tmp_path / "kept.yaml", size=1.0)
    before = (tmp_path / "kept.yaml").read_bytes(), (tmp_path / "kept.pgm").read_bytes()
    with pytest.raises(ValueError, match="exists: pass force=True"):
        script.shrink_ros_map(source, tmp_path / "kept.yaml", size=3.0)
    assert ((tmp_path / "kept.yaml").read_bytes(), (tmp_path / "kept.pgm").read_bytes()) == before
    (tmp_path / "kept.yaml").unlink()  # its image alone is kept too
    with pytest.raises(ValueError, match="kept.pgm exists"):
        script.shrink_ros_map(source, tmp_path / "kept.yaml", size=3.0)
    script.shrink_ros_map(source, tmp_path / "kept.yaml", size=3.0, force=True)
    assert read_ros_map(tmp_path / "kept.yaml")[1] == pytest.approx(3.0 / 46)
