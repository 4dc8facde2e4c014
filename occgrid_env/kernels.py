"""Compiled inner loops of the grid update (numba), one pass over the samples each.

The grid's per-scan work is a few thousand samples through a handful of elementwise steps;
as numpy calls it is dominated by per-call overhead (REFERENCE.md's floor is one scatter).
Each kernel here does one of those steps in a single loop. They work on flat arrays and
plain numbers, so they know nothing of the classes that call them. ``cache=True`` keeps the
compiled code beside this file (or in numba's user cache), so only the first import on a
machine pays for compiling.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["block_max", "egocentric_gather", "fuse_scan", "mark_explored", "place_blocks"]


@njit(cache=True, nogil=True)
def place_blocks(
    xs: np.ndarray,
    ys: np.ndarray,
    values: np.ndarray,
    starts: np.ndarray,
    lengths: np.ndarray,
    c: float,
    s: float,
    col0: float,
    row0: float,
    rows: int,
    cols: int,
    out_cells: np.ndarray,
    out_values: np.ndarray,
) -> int:
    """Rotate and shift robot-frame samples into grid cells; keep those inside the grid.

    The samples are the blocks ``xs[a : a + n]`` (likewise ``ys``, ``values``) for each
    ``a, n`` in ``starts, lengths``. ``c, s`` are the heading's cosine and sine divided by the
    resolution, ``col0, row0`` the robot's position in cell units. Writes flat indices and
    values of the inside samples to the front of ``out_cells`` / ``out_values``; returns
    how many.
    """
    n = 0
    for b in range(starts.size):
        for i in range(starts[b], starts[b] + lengths[b]):
            x, y = xs[i], ys[i]
            col = math.floor(c * x - s * y + col0)
            row = math.floor(s * x + c * y + row0)
            if 0 <= col < cols and 0 <= row < rows:
                out_cells[n] = row * cols + col
                out_values[n] = values[i]
                n += 1
    return n


@njit(cache=True, nogil=True)
def fuse_scan(
    log_odds: np.ndarray,
    scan_max: np.ndarray,
    cells: np.ndarray,
    readings: np.ndarray,
    prior: np.float32,
    clamp_min: np.float32,
    clamp_max: np.float32,
) -> None:
    """Eq. (1) for one scan: each listed cell once, with its highest reading.

    ``scan_max`` is scratch of the grid's size holding -inf everywhere, and is left so.
    """
    for i in range(cells.size):
        k = cells[i]
        if readings[i] > scan_max[k]:
            scan_max[k] = readings[i]
    for i in range(cells.size):
        k = cells[i]
        best = scan_max[k]
        if best == -np.inf:  # a repeat of a cell already updated
            continue
        value = log_odds[k] + (best - prior)
        log_odds[k] = min(max(value, clamp_min), clamp_max)
        scan_max[k] = -np.inf


@njit(cache=True, nogil=True)
def mark_explored(explored: np.ndarray, cells: np.ndarray, new_cells: np.ndarray) -> int:
    """Set ``explored`` at ``cells``; the newly set ones (distinct) go to ``new_cells``."""
    n = 0
    for i in range(cells.size):
        k = cells[i]
        if not explored[k]:
            explored[k] = True
            new_cells[n] = k
            n += 1
    return n


@njit(cache=True, nogil=True)
def block_max(
    log_odds: np.ndarray,
    explored: np.ndarray,
    k: int,
    out_log_odds: np.ndarray,
    out_explored: np.ndarray,
) -> None:
    """Max-pool 2-D grids in ``k`` x ``k`` blocks into pre-filled outputs (prior / False)."""
    rows, cols = log_odds.shape
    for r in range(rows):
        pr = r // k
        for pc in range(out_log_odds.shape[1]):
            best = out_log_odds[pr, pc]
            seen = out_explored[pr, pc]
            for c in range(pc * k, min(pc * k + k, cols)):
                best = max(best, log_odds[r, c])
                seen |= explored[r, c]
            out_log_odds[pr, pc] = best
            out_explored[pr, pc] = seen


@njit(cache=True, nogil=True)
def egocentric_gather(
    log_odds: np.ndarray,
    explored: np.ndarray,
    origin_x: float,
    origin_y: float,
    inv_res: float,
    x: float,
    y: float,
    c: float,
    s: float,
    offsets: np.ndarray,
    out_log_odds: np.ndarray,
    out_explored: np.ndarray,
) -> None:
    """Log-odds (0 outside the grid) and explored (0 / 255) of the cells under each pixel.

    Pixel ``(i, j)`` samples the world point
    ``(x, y) + offsets[i] * (c, s) + offsets[j] * (-s, c)`` (``c, s``: the heading's cosine
    and sine times the pixel side): row 0 ahead, column 0 on the left.
    """
    rows, cols = log_odds.shape
    for i in range(offsets.size):
        ax, ay = x + c * offsets[i], y + s * offsets[i]
        for j in range(offsets.size):
            col = math.floor((ax - s * offsets[j] - origin_x) * inv_res)
            row = math.floor((ay + c * offsets[j] - origin_y) * inv_res)
            if 0 <= col < cols and 0 <= row < rows:
                out_log_odds[i, j] = log_odds[row, col]
                out_explored[i, j] = 255 if explored[row, col] else 0
            else:
                out_log_odds[i, j] = 0.0
                out_explored[i, j] = 0
