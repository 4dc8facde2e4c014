"""Compiled inner loops of the grid update (numba), one pass over the samples each.

The grid's per-scan work is a few thousand samples through a handful of elementwise steps;
as numpy calls it is dominated by per-call overhead (the floor of an update is one scatter
of the scan's precomputed cell offsets into the grid).
Each kernel here does one of those steps in a single loop. They work on flat arrays and
plain numbers, so they know nothing of the classes that call them. ``cache=True`` keeps the
compiled code beside this file (or in numba's user cache), so only the first import on a
machine pays for compiling.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

__all__ = [
    "block_keys",
    "block_keys_rows",
    "block_max",
    "block_max_update",
    "count_true",
    "egocentric_gather",
    "egocentric_gather_bytes",
    "finish_ranges",
    "frontier_distances",
    "fuse_scan",
    "integrate_scan",
    "integrate_scans",
    "mark_explored",
    "occupancy_bytes",
    "place_blocks",
    "track_cells",
]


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

    The arithmetic is float32 (the grid's type); float64 ``readings`` are first rounded to
    float32, as ``astype`` would. ``scan_max`` is scratch of the grid's size holding -inf
    everywhere, and is left so.
    """
    for i in range(cells.size):
        k = cells[i]
        reading = np.float32(readings[i])  # float64 readings are rounded as astype does
        if reading > scan_max[k]:
            scan_max[k] = reading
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


@njit(cache=True, nogil=True, inline="always")
def _pixel_cell(
    ax: float,
    ay: float,
    c: float,
    s: float,
    offset: float,
    origin_x: float,
    origin_y: float,
    inv_res: float,
) -> tuple[int, int]:
    """Grid (row, col) under the pixel ``offset`` columns left of the row point ``(ax, ay)``:
    the one sampling rule of :func:`egocentric_gather` and :func:`egocentric_gather_bytes`, so
    every channel of an egocentric image reads the same cells."""
    col = math.floor((ax - s * offset - origin_x) * inv_res)
    row = math.floor((ay + c * offset - origin_y) * inv_res)
    return row, col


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
            row, col = _pixel_cell(ax, ay, c, s, offsets[j], origin_x, origin_y, inv_res)
            if 0 <= col < cols and 0 <= row < rows:
                out_log_odds[i, j] = log_odds[row, col]
                out_explored[i, j] = 255 if explored[row, col] else 0
            else:
                out_log_odds[i, j] = 0.0
                out_explored[i, j] = 0


@njit(cache=True, nogil=True)
def egocentric_gather_bytes(
    values: np.ndarray,
    origin_x: float,
    origin_y: float,
    inv_res: float,
    x: float,
    y: float,
    c: float,
    s: float,
    offsets: np.ndarray,
    outside: int,
    out: np.ndarray,
) -> None:
    """:func:`egocentric_gather` of one uint8 image; pixels off the grid read ``outside``."""
    rows, cols = values.shape
    for i in range(offsets.size):
        ax, ay = x + c * offsets[i], y + s * offsets[i]
        for j in range(offsets.size):
            row, col = _pixel_cell(ax, ay, c, s, offsets[j], origin_x, origin_y, inv_res)
            if 0 <= col < cols and 0 <= row < rows:
                out[i, j] = values[row, col]
            else:
                out[i, j] = outside


@njit(cache=True, nogil=True)
def frontier_distances(log_odds: np.ndarray, explored: np.ndarray, out: np.ndarray) -> int:
    """Steps from every cell to the nearest frontier along explored free cells (BFS).

    A cell is free when explored with log-odds <= 0; a frontier is an unexplored cell with a
    free 4-neighbour (distance 0). Paths go between 4-neighbouring free cells. ``out``
    (int32, the grid's shape) gets each cell's number of steps, -1 where no frontier is
    reachable (occupied and unexplored non-frontier cells, and free cells walled off from
    every frontier). Returns the number of frontier cells.
    """
    rows, cols = log_odds.shape
    n = rows * cols
    queue = np.empty(n, dtype=np.int64)
    head = 0
    tail = 0
    for r in range(rows):
        for c in range(cols):
            out[r, c] = -1
            if explored[r, c]:
                continue
            for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                rr, cc = r + dr, c + dc
                if 0 <= rr < rows and 0 <= cc < cols:
                    if explored[rr, cc] and log_odds[rr, cc] <= 0.0:
                        out[r, c] = 0
                        queue[tail] = r * cols + c
                        tail += 1
                        break
    frontiers = tail
    while head < tail:
        i = queue[head]
        head += 1
        r, c = i // cols, i % cols
        d = out[r, c] + 1
        for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
            rr, cc = r + dr, c + dc
            if 0 <= rr < rows and 0 <= cc < cols and out[rr, cc] < 0:
                if explored[rr, cc] and log_odds[rr, cc] <= 0.0:
                    out[rr, cc] = d
                    queue[tail] = rr * cols + cc
                    tail += 1
    return frontiers


@njit(cache=True, nogil=True)
def count_true(mask: np.ndarray, cells: np.ndarray) -> int:
    """How many of the flat indices ``cells`` are True in the flat ``mask``."""
    n = 0
    for i in range(cells.size):
        if mask[cells[i]]:
            n += 1
    return n


@njit(cache=True, nogil=True)
def integrate_scan(
    xs: np.ndarray,
    ys: np.ndarray,
    values: np.ndarray,
    starts: np.ndarray,
    lengths: np.ndarray,
    c: float,
    s: float,
    col0: float,
    row0: float,
    log_odds: np.ndarray,
    scan_max: np.ndarray,
    explored: np.ndarray,
    reachable: np.ndarray,
    fuse: bool,
    prior: np.float32,
    clamp_min: np.float32,
    clamp_max: np.float32,
    out_cells: np.ndarray,
    out_values: np.ndarray,
) -> tuple[int, np.ndarray, int]:
    """One scan from one pose into one grid: place, fuse (optional), mark, count.

    :func:`place_blocks` into ``out_cells`` / ``out_values`` (scratch, at least as long as
    the blocks), then, if ``fuse``, :func:`fuse_scan` into the 2-D float32 ``log_odds``,
    then :func:`mark_explored` on the 2-D ``explored`` and :func:`count_true` of the newly
    explored cells in the 2-D ``reachable``. One call instead of a dozen numpy calls.

    Returns:
        The number of samples inside the grid (the front of ``out_cells``), the newly
        explored flat cells (distinct, a new array) and how many of them are reachable.
    """
    rows, cols = explored.shape
    n = place_blocks(
        xs, ys, values, starts, lengths, c, s, col0, row0, rows, cols, out_cells, out_values
    )
    cells = out_cells[:n]
    if fuse:
        fuse_scan(
            log_odds.reshape(-1), scan_max, cells, out_values[:n], prior, clamp_min, clamp_max
        )
    new_cells = np.empty(n, dtype=np.intp)
    n_new = mark_explored(explored.reshape(-1), cells, new_cells)
    new_cells = new_cells[:n_new]
    return n, new_cells, count_true(reachable.reshape(-1), new_cells)


@njit(cache=True, nogil=True)
def integrate_scans(
    xs: np.ndarray,
    ys: np.ndarray,
    values: np.ndarray,
    which: np.ndarray,
    starts: np.ndarray,
    lengths: np.ndarray,
    placements: np.ndarray,
    grids: Any,
    prior: np.float32,
    clamp_min: np.float32,
    clamp_max: np.float32,
    out_cells: np.ndarray,
    out_values: np.ndarray,
    placed: np.ndarray,
    new_belief: np.ndarray,
    new_truth: np.ndarray,
    counts: np.ndarray,
) -> None:
    """Several robots' scans, each into its belief grid (fused) and its true-pose mask.

    Row ``i`` is robot ``which[i]``: its blocks ``starts[i]``, ``lengths[i]`` and its
    placements ``placements[i]`` (``c, s, col0, row0`` of :func:`place_blocks` for the belief
    grid at the estimated pose, then the same for the mask at the true pose). For each,
    exactly :func:`integrate_scan` with ``fuse`` into the belief grid, then without it into
    the mask. ``grids`` is a typed list over all robots of ``(log_odds, scan_max, explored,
    mask_explored, reachable)``: the belief grid's 2-D float32 log-odds, its flat float32
    scan maximum scratch and 2-D explored flags, the mask's explored flags, and the 2-D
    reachable cells. The newly explored cells go one robot after the other
    into ``new_belief`` and ``new_truth``; ``counts[i]`` gets how many of each and how many
    of them ``reachable`` marks: (belief new, belief reachable, truth new, truth reachable),
    then how many samples fell inside the belief grid and inside the mask. Those samples'
    cells go to ``placed`` (2-D, a row of at least the longest scan per robot and grid: row
    ``2 i`` the belief grid's, ``2 i + 1`` the mask's), for change logs to read.
    ``out_cells`` / ``out_values`` are scratch as long as the longest scan.
    """
    at_belief = 0
    at_truth = 0
    for i in range(which.size):
        log_odds, scan_max, grid, truth, reachable = grids[which[i]]
        rows, cols = grid.shape
        p = placements[i]
        n = place_blocks(
            xs,
            ys,
            values,
            starts[i],
            lengths[i],
            p[0],
            p[1],
            p[2],
            p[3],
            rows,
            cols,
            out_cells,
            out_values,
        )
        cells = out_cells[:n]
        placed[2 * i, :n] = cells
        counts[i, 4] = n
        fuse_scan(
            log_odds.reshape(-1), scan_max, cells, out_values[:n], prior, clamp_min, clamp_max
        )
        fresh = new_belief[at_belief:]
        n_new = mark_explored(grid.reshape(-1), cells, fresh)
        mask = reachable.reshape(-1)
        counts[i, 0] = n_new
        counts[i, 1] = count_true(mask, fresh[:n_new])
        at_belief += n_new
        rows, cols = truth.shape
        n = place_blocks(
            xs,
            ys,
            values,
            starts[i],
            lengths[i],
            p[4],
            p[5],
            p[6],
            p[7],
            rows,
            cols,
            out_cells,
            out_values,
        )
        placed[2 * i + 1, :n] = out_cells[:n]
        counts[i, 5] = n
        fresh = new_truth[at_truth:]
        n_new = mark_explored(truth.reshape(-1), out_cells[:n], fresh)
        counts[i, 2] = n_new
        counts[i, 3] = count_true(mask, fresh[:n_new])
        at_truth += n_new


@njit(cache=True, nogil=True)
def block_keys_rows(
    ranges: np.ndarray,
    lut_scale: float,
    n_rows: int,
    max_range: float,
    block_start: np.ndarray,
    block_length: np.ndarray,
    out_keys: np.ndarray,
    out_starts: np.ndarray,
    out_lengths: np.ndarray,
) -> int:
    """:func:`block_keys` of each row of the 2-D ``ranges`` into the rows of the outputs."""
    missing = 0
    for i in range(ranges.shape[0]):
        missing += block_keys(
            ranges[i],
            lut_scale,
            n_rows,
            max_range,
            block_start,
            block_length,
            out_keys[i],
            out_starts[i],
            out_lengths[i],
        )
    return missing


@njit(cache=True, nogil=True)
def block_keys(
    ranges: np.ndarray,
    lut_scale: float,
    n_rows: int,
    max_range: float,
    block_start: np.ndarray,
    block_length: np.ndarray,
    out_keys: np.ndarray,
    out_starts: np.ndarray,
    out_lengths: np.ndarray,
) -> int:
    """Each beam's sample block for its range, looked up in a table of ``n_rows`` per beam.

    Ranges are quantised to ``round(range * lut_scale)`` (half to even, capped at row
    ``n_rows - 2``); a range of ``max_range`` or more (no echo) takes row ``n_rows - 1``.
    Writes the keys ``beam * n_rows + row`` and the blocks' pool offsets and lengths
    (offset -1: not built yet); returns how many beams have no block yet.
    """
    missing = 0
    for b in range(ranges.size):
        r = np.float64(ranges[b])
        if r < max_range:
            row = min(int(np.rint(r * lut_scale)), n_rows - 2)
        else:
            row = n_rows - 1
        key = b * n_rows + row
        out_keys[b] = key
        out_starts[b] = block_start[key]
        out_lengths[b] = block_length[key]
        if block_start[key] < 0:
            missing += 1
    return missing


@njit(cache=True, nogil=True)
def finish_ranges(
    alphas: np.ndarray,
    rays_per_beam: int,
    max_range: float,
    noise: np.ndarray,
    uniform: np.ndarray,
    dropout_prob: float,
    out: np.ndarray,
) -> None:
    """Ray hit fractions to sonar readings: nearest ray per beam, noise, dropout, clip.

    Per beam ``b`` the range is the least of ``alphas[b * rays_per_beam ...] * max_range``;
    an echo (range below ``max_range``) gets ``noise[b]`` added (``noise`` empty: none) and
    is dropped where ``uniform[b] < dropout_prob`` (``uniform`` empty: no dropouts); echoes
    are clipped to ``[0, max_range]``, the rest read ``max_range``. Written as float32.
    """
    for b in range(out.size):
        r = alphas[b * rays_per_beam] * max_range
        for j in range(1, rays_per_beam):
            r = min(r, alphas[b * rays_per_beam + j] * max_range)
        echo = r < max_range
        if noise.size > 0 and echo:
            r = r + noise[b]
        if uniform.size > 0 and not uniform[b] >= dropout_prob:
            echo = False
        out[b] = np.float32(min(max(r, 0.0), max_range) if echo else max_range)


@njit(cache=True, nogil=True)
def track_cells(
    touched: np.ndarray, listed: np.ndarray, count: np.ndarray, cells: np.ndarray
) -> None:
    """Remember which flat cells changed: each once in ``listed[: count[0]]``.

    ``touched`` is a flat bool mask of the grid's size (True: already listed).
    """
    n = count[0]
    for i in range(cells.size):
        k = cells[i]
        if not touched[k]:
            touched[k] = True
            listed[n] = k
            n += 1
    count[0] = n


@njit(cache=True, nogil=True)
def block_max_update(
    log_odds: np.ndarray,
    explored: np.ndarray,
    k: int,
    prior: np.float32,
    cells: np.ndarray,
    touched: np.ndarray,
    block_done: np.ndarray,
    out_log_odds: np.ndarray,
    out_explored: np.ndarray,
) -> int:
    """:func:`block_max` again for only the blocks that hold one of the flat ``cells``.

    Each such block is recomputed from the grid exactly as :func:`block_max` fills it
    (starting from ``prior`` / False). ``touched`` (flat, the grid's size) is cleared at
    ``cells``; ``block_done`` (flat, the output's size, all False) is scratch and left so.
    Returns the number of blocks recomputed.
    """
    rows, cols = log_odds.shape
    out_cols = out_log_odds.shape[1]
    n = 0
    for i in range(cells.size):
        cell = cells[i]
        touched[cell] = False
        pr, pc = (cell // cols) // k, (cell % cols) // k
        b = pr * out_cols + pc
        if block_done[b]:
            continue
        block_done[b] = True
        n += 1
        best = prior
        seen = False
        for r in range(pr * k, min(pr * k + k, rows)):
            for c in range(pc * k, min(pc * k + k, cols)):
                best = max(best, log_odds[r, c])
                seen |= explored[r, c]
        out_log_odds[pr, pc] = best
        out_explored[pr, pc] = seen
    for i in range(cells.size):
        cell = cells[i]
        block_done[((cell // cols) // k) * out_cols + (cell % cols) // k] = False
    return n


@njit(cache=True, nogil=True)
def occupancy_bytes(tanh_half_log_odds: np.ndarray, out: np.ndarray) -> None:
    """``uint8((0.5 + 0.5 * t) * 255)`` per element of a float32 image of ``tanh(L / 2)``.

    The same float32 operations (and truncating cast) as the numpy expression, in one pass.
    """
    half = np.float32(0.5)
    full = np.float32(255.0)
    flat_in = tanh_half_log_odds.reshape(-1)
    flat_out = out.reshape(-1)
    for i in range(flat_in.size):
        flat_out[i] = np.uint8((half + half * flat_in[i]) * full)
