"""ROS ``map_server`` maps (a YAML file plus a PGM/PNG image): :func:`read_ros_map` and
:func:`load_ros_map` read them, :func:`save_ros_map` writes them."""

from __future__ import annotations

import math
import os
import tempfile
import warnings
from pathlib import Path
from typing import IO, Any

import numpy as np
import numpy.typing as npt
import yaml

from occgrid_env.worlds.world import (
    _CAP_HINT,
    MAX_WORLD_CELLS,
    World,
    _finite_float,
    _is_real,
)
from occgrid_env.yaml_text import parse_yaml

_ROS_MODES = ("trinary", "scale", "raw")
_PIXEL_OCCUPIED = 0
_PIXEL_FREE = 254
_PIXEL_UNKNOWN = 205

# --------------------------------------------------------------------------------------------
# ROS map_server files
# --------------------------------------------------------------------------------------------


def _check_image_size(name: str, width: int, height: int) -> None:
    """Refuses an image over :data:`MAX_WORLD_CELLS` from its header, before decoding it."""
    if width * height > MAX_WORLD_CELLS:
        raise ValueError(
            f"map image {name}: {width} x {height} pixels; at most {MAX_WORLD_CELLS:,} "
            f"(2048 x 2048) are supported: {_CAP_HINT}"
        )


#: Pillow modes of 16-bit or 32-bit grey images, whose values span 0..65535 (Pillow scales
#: a PGM of any maxval above 255 to that range).
_WIDE_GREY_MODES = ("I", "I;16", "I;16B", "I;16L", "I;16N")


def _read_image(path: Path) -> npt.NDArray[np.uint8]:
    """Reads a map image with Pillow as 8-bit grey levels (row 0 = top).

    Any format Pillow reads: PGM (binary or ASCII, any maxval, rescaled to 0..255), PNG,
    colour images (converted to luma) and 16-bit grey ones (scaled to 0..255, where
    Pillow's own conversion to 8 bits would clip them).

    Raises:
        ValueError: Naming the image, for an unreadable, truncated or oversized image.
    """
    from PIL import Image, UnidentifiedImageError

    name = path.name
    try:
        with warnings.catch_warnings():
            # Pillow's own bomb limit is far above ours; ours answers first, by name.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            img = Image.open(path)  # reads the header only; pixels decode below
        with img:
            width, height = img.size
            _check_image_size(name, width, height)
            # Pillow reports a short raw raster only vaguely; say what the header promised.
            tile = img.tile[0] if len(img.tile) == 1 else None
            if tile is not None and tile[0] == "raw" and img.format in ("PPM", "PGM"):
                bits = {"1": 1, "L": 8, "I": 16, "RGB": 24}.get(img.mode, 8)
                need = height * ((width * bits + 7) // 8)
                have = path.stat().st_size - tile[2]
                if have < need:
                    raise ValueError(
                        f"map image {name}: truncated: {width} x {height} pixels need "
                        f"{need} bytes after the header, the file has {have}"
                    )
            if img.mode in _WIDE_GREY_MODES:
                wide = np.asarray(img, dtype=np.float64)
                return np.rint(np.clip(wide, 0, 65535) * (255.0 / 65535.0)).astype(np.uint8)
            return np.array(img.convert("L"), dtype=np.uint8)
    except Image.DecompressionBombError as exc:  # over twice Pillow's limit: no size given
        raise ValueError(
            f"map image {name}: {exc}; at most {MAX_WORLD_CELLS:,} pixels (2048 x 2048) "
            f"are supported: {_CAP_HINT}"
        ) from exc
    except (UnidentifiedImageError, OSError, SyntaxError, EOFError) as exc:
        raise ValueError(f"map image {name}: cannot read image ({exc})") from exc
    except ValueError as exc:
        if str(exc).startswith(f"map image {name}:"):
            raise
        raise ValueError(f"map image {name}: cannot read image ({exc})") from exc


def _yaml_number(meta: dict[str, Any], key: str, default: float | None, where: str) -> float:
    if key not in meta:
        if default is None:
            raise ValueError(f"{where}: missing required key {key!r}")
        return default
    value = meta[key]
    if not _is_real(value) or not math.isfinite(float(value)):
        raise ValueError(f"{where}: key {key!r} must be a finite number, got {value!r}")
    return float(value)


def read_ros_map(
    yaml_path: str | os.PathLike[str],
) -> tuple[npt.NDArray[np.int8], float, tuple[float, float]]:
    """Reads a ROS ``map_server`` map into nav_msgs/OccupancyGrid classes.

    Args:
        yaml_path: Path to the map's YAML file.

    Returns:
        (classes, resolution, origin): classes is int8 (rows, cols) with -1 unknown, 0 free and
        100 occupied, row 0 at the bottom; resolution in m/cell; origin (x, y) of the lower-left
        corner in metres.

    Raises:
        FileNotFoundError: If the YAML or the image file does not exist.
        ValueError: For malformed YAML, keys or image (the message starts with the YAML path).
    """
    path = Path(yaml_path)
    where = str(path)
    if not path.is_file():
        raise FileNotFoundError(f"map file {where!r} not found")
    try:
        meta = parse_yaml(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        raise ValueError(f"{where}: invalid YAML: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise ValueError(f"{where}: not a text YAML file ({exc})") from exc
    if not isinstance(meta, dict):
        raise ValueError(
            f"{where}: expected a mapping with keys image, resolution, origin, ...; got "
            f"{type(meta).__name__}"
        )
    image = meta.get("image")
    if "image" not in meta:
        raise ValueError(f"{where}: missing required key 'image'")
    if not isinstance(image, str) or not image.strip():
        raise ValueError(f"{where}: key 'image' must be a non-empty file name, got {image!r}")
    resolution = _yaml_number(meta, "resolution", None, where)
    if resolution <= 0.0:
        raise ValueError(f"{where}: key 'resolution' must be > 0 (m/pixel), got {resolution!r}")
    if "origin" not in meta:
        raise ValueError(f"{where}: missing required key 'origin'")
    origin = meta["origin"]
    if (
        not isinstance(origin, (list, tuple))
        or len(origin) not in (2, 3)
        or not all(_is_real(v) and math.isfinite(float(v)) for v in origin)
    ):
        raise ValueError(
            f"{where}: key 'origin' must be a list [x, y, yaw] of finite numbers, got {origin!r}"
        )
    if len(origin) == 3 and float(origin[2]) != 0.0:
        raise ValueError(
            f"{where}: rotated maps not supported (origin yaw={float(origin[2])!r}); yaw must be 0"
        )
    negate = meta.get("negate", 0)
    if negate not in (0, 1) or not isinstance(negate, (int, bool)):
        raise ValueError(f"{where}: key 'negate' must be 0 or 1, got {negate!r}")
    occ_th = _yaml_number(meta, "occupied_thresh", 0.65, where)
    free_th = _yaml_number(meta, "free_thresh", 0.196, where)
    if not 0.0 <= free_th <= occ_th <= 1.0:
        raise ValueError(
            f"{where}: keys 'free_thresh' ({free_th!r}) and 'occupied_thresh' ({occ_th!r}) must "
            f"satisfy 0 <= free_thresh <= occupied_thresh <= 1"
        )
    mode = meta.get("mode", "trinary")
    if not isinstance(mode, str) or mode.lower() not in _ROS_MODES:
        raise ValueError(
            f"{where}: key 'mode' must be one of {', '.join(_ROS_MODES)}, got {mode!r}"
        )
    mode = mode.lower()

    image_path = Path(image)
    if not image_path.is_absolute():
        image_path = path.parent / image_path
    if not image_path.is_file():
        raise FileNotFoundError(f"{where}: map image {str(image_path)!r} not found")
    try:
        pixels = _read_image(image_path).astype(np.float64)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from exc

    if negate:
        pixels = 255.0 - pixels
    classes = np.full(pixels.shape, -1, dtype=np.int8)
    if mode == "raw":
        occupancy = pixels / 100.0
        valid = pixels <= 100.0
    else:
        occupancy = (255.0 - pixels) / 255.0
        valid = np.ones(pixels.shape, dtype=bool)
    classes[valid & (occupancy > occ_th)] = 100
    classes[valid & (occupancy < free_th)] = 0
    return classes[::-1].copy(), resolution, (float(origin[0]), float(origin[1]))


def load_ros_map(yaml_path: str | os.PathLike[str]) -> World:
    """Loads a ROS ``map_server`` map as a world (unknown cells count as occupied).

    Args:
        yaml_path: Path to the map's YAML file.

    Returns:
        A world named after the YAML file's stem, without a fixed start pose.

    Raises:
        FileNotFoundError: If the YAML or the image does not exist.
        ValueError: For a malformed map.
    """
    classes, resolution, origin = read_ros_map(yaml_path)
    if min(classes.shape) < 3:
        raise ValueError(
            f"{yaml_path}: map image must be at least 3 x 3 pixels, got {classes.shape}"
        )
    return World(Path(yaml_path).stem, classes != 0, resolution, origin)


def _write_pgm(fh: IO[bytes], pixels: npt.NDArray[np.uint8]) -> None:
    """Writes an 8-bit binary PGM (P5)."""
    height, width = pixels.shape
    fh.write(f"P5\n# occgrid_env map\n{width} {height}\n255\n".encode("ascii"))
    fh.write(np.ascontiguousarray(pixels, dtype=np.uint8).tobytes())


def _write_png(fh: IO[bytes], pixels: npt.NDArray[np.uint8]) -> None:
    """Writes an 8-bit grey PNG."""
    from PIL import Image

    Image.fromarray(np.ascontiguousarray(pixels, dtype=np.uint8)).save(fh, format="PNG")


def save_ros_map(
    yaml_path: str | os.PathLike[str],
    occupancy: npt.ArrayLike,
    resolution: float,
    origin: tuple[float, float],
    *,
    free_thresh: float = 0.25,
    occupied_thresh: float = 0.65,
    image_format: str = "pgm",
) -> None:
    """Writes a trinary ROS ``map_server`` map (YAML plus image) atomically.

    Occupancy probabilities p are classified with the given thresholds: p >= occupied_thresh is
    occupied (pixel 0), p <= free_thresh is free (254), anything else or NaN is unknown (205).
    The image goes next to the YAML with the same stem; row 0 of ``occupancy`` (the bottom) is the
    last image row. Both files are written to temporary files in the same folder and then renamed,
    so a failure never destroys an existing map.

    The YAML records thresholds that decode the written pixels back to the same classes: the
    given ones when they do, otherwise 0.196 / 0.65 (for example nav2's ``free_thresh`` of 0.25
    would read the unknown grey 205, occupancy 0.196, back as free).

    Args:
        yaml_path: Output YAML path (``.yaml`` or ``.yml``).
        occupancy: Float array (rows, cols) of probabilities in [0, 1] or NaN for unknown, or a
            bool array (True = occupied); row 0 is the bottom.
        resolution: Cell size in metres (> 0).
        origin: World (x, y) of the lower-left corner in metres.
        free_thresh: Probabilities at or below this are free.
        occupied_thresh: Probabilities at or above this are occupied.
        image_format: ``"pgm"`` (binary P5) or ``"png"``.

    Raises:
        ValueError: For invalid arguments.
        FileNotFoundError: If the target folder does not exist.
    """
    path = Path(yaml_path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise ValueError(f"yaml_path must end in .yaml or .yml, got {str(path)!r}")
    writers = {"pgm": _write_pgm, "png": _write_png}
    if image_format not in writers:
        raise ValueError(f"image_format must be 'pgm' or 'png', got {image_format!r}")
    res = _finite_float(resolution, "resolution")
    if res <= 0.0:
        raise ValueError(f"resolution must be > 0 (m/cell), got {resolution!r}")
    if len(origin) != 2:
        raise ValueError(f"origin must be (x, y), got {origin!r}")
    ox, oy = _finite_float(origin[0], "origin x"), _finite_float(origin[1], "origin y")
    free_t = _finite_float(free_thresh, "free_thresh")
    occ_t = _finite_float(occupied_thresh, "occupied_thresh")
    if not 0.0 <= free_t < occ_t <= 1.0:
        raise ValueError(
            f"thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1, got "
            f"free_thresh={free_t!r}, occupied_thresh={occ_t!r}"
        )
    grid = np.asarray(occupancy)
    if grid.ndim != 2 or min(grid.shape) < 1:
        raise ValueError(f"occupancy must be a non-empty 2-D array, got shape {grid.shape}")
    if grid.dtype == np.bool_:
        pixels = np.where(grid, _PIXEL_OCCUPIED, _PIXEL_FREE).astype(np.uint8)
    elif np.issubdtype(grid.dtype, np.number):
        prob = grid.astype(np.float64)
        known = ~np.isnan(prob)
        if known.any() and not (
            np.isfinite(prob[known]).all() and prob[known].min() >= 0 and prob[known].max() <= 1
        ):
            raise ValueError(
                "occupancy values must be probabilities in [0, 1] or NaN (unknown); got range "
                f"[{np.nanmin(prob)!r}, {np.nanmax(prob)!r}] (for a nav_msgs-style int8 grid "
                "pass grid / 100 with -1 replaced by NaN)"
            )
        pixels = np.full(prob.shape, _PIXEL_UNKNOWN, dtype=np.uint8)
        with np.errstate(invalid="ignore"):
            pixels[prob >= occ_t] = _PIXEL_OCCUPIED
            pixels[prob <= free_t] = _PIXEL_FREE
    else:
        raise ValueError(f"occupancy must be a float or bool array, got dtype {grid.dtype}")
    pixels = np.ascontiguousarray(pixels[::-1])

    unknown_occ = (255 - _PIXEL_UNKNOWN) / 255.0
    free_occ = (255 - _PIXEL_FREE) / 255.0
    yaml_free = free_t if free_occ < free_t <= unknown_occ else 0.196
    yaml_occ = occ_t if unknown_occ <= occ_t < 1.0 else 0.65
    image_path = path.with_name(f"{path.stem}.{image_format}")
    meta = {
        "image": image_path.name,
        "mode": "trinary",
        "resolution": res,
        "origin": [ox, oy, 0.0],
        "negate": 0,
        "occupied_thresh": yaml_occ,
        "free_thresh": yaml_free,
    }
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"folder {str(folder)!r} for map {str(path)!r} does not exist")

    temps: list[str] = []
    try:
        fd, tmp_image = tempfile.mkstemp(dir=folder, prefix=f".{image_path.name}.", suffix=".tmp")
        temps.append(tmp_image)
        with os.fdopen(fd, "wb") as fh:
            writers[image_format](fh, pixels)
        fd, tmp_yaml = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
        temps.append(tmp_yaml)
        with os.fdopen(fd, "w", encoding="utf-8") as fh_text:
            yaml.safe_dump(meta, fh_text, sort_keys=False, default_flow_style=None)
        for tmp in temps:
            os.chmod(tmp, 0o644)
        os.replace(tmp_image, image_path)
        temps.remove(tmp_image)
        os.replace(tmp_yaml, path)
        temps.remove(tmp_yaml)
    finally:
        for tmp in temps:
            try:
                os.unlink(tmp)
            except OSError:
                pass
