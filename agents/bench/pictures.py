"""Pictures of an explorer's state: the belief grid beside its cost matrix (the paper's
Fig. 10-13).

matplotlib is imported inside the functions (with the Agg backend unless one is already
chosen), so importing :mod:`agents` never needs it.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from agents.base import Explorer

__all__ = ["cost_matrix", "planning_grid", "plot_explorer"]


def cost_matrix(explorer: Explorer) -> np.ndarray | None:
    """The explorer's cost matrix over the belief grid, if it keeps one.

    The value-iteration explorer's V; for the frontier explorer, its last distance map
    from the robot. ``None`` for explorers without one (the reactive ones).
    """
    for name in ("values", "distances"):
        values = getattr(explorer, name, None)
        if isinstance(values, np.ndarray) and values.shape == explorer.grid.shape:
            return values
    return None


def planning_grid(explorer: Explorer) -> Any:
    """The grid the explorer plans on: its own ``belief`` map if it keeps one, else the env's."""
    return getattr(explorer, "belief", explorer.grid)


def plot_explorer(
    explorer: Explorer,
    path: str | os.PathLike[str] | None = None,
    pose: np.ndarray | None = None,
    true_pose: np.ndarray | None = None,
    title: str | None = None,
) -> Any:
    """Draw the belief grid (left) and the cost matrix as a heat map (right).

    Args:
        explorer: Any explorer; its grid and, if it keeps one, its cost matrix are drawn,
            with its planned path or target when it has them.
        path: Save the figure here (PNG by extension) and close it; ``None`` returns it.
        pose: The estimated pose to mark (x, y, theta), e.g. ``obs["odometry"][:3]``.
        true_pose: The true pose to mark too, for diagnosis only (``info["true_pose"]``).
        title: Figure title.

    Returns:
        The matplotlib figure when ``path`` is ``None``, else ``None``.
    """
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    grid = planning_grid(explorer)
    x0, y0, x1, y1 = grid.bounds
    extent = (x0, x1, y0, y1)
    belief = np.where(grid.explored, grid.probabilities, np.nan)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), constrained_layout=True)
    grey = plt.get_cmap("gray_r").with_extremes(bad="#c8d7e6")  # unexplored: pale blue
    axes[0].imshow(belief, origin="lower", extent=extent, cmap=grey, vmin=0.0, vmax=1.0)
    axes[0].set_title("belief grid p(occ) (blue: unexplored)")

    values = cost_matrix(explorer)
    if values is not None:
        shown = np.where(np.isfinite(values), values, np.nan)
        heat = plt.get_cmap("viridis").with_extremes(bad="white")  # inf: walls, unreachable
        image = axes[1].imshow(shown, origin="lower", extent=extent, cmap=heat)
        fig.colorbar(image, ax=axes[1], shrink=0.8, label="cost V (white: infinite)")
        axes[1].set_title("cost matrix")
    else:
        axes[1].set_title("no cost matrix")
        axes[1].set_facecolor("#eeeeee")

    planned = getattr(explorer, "path", None)
    target = getattr(explorer, "target", None)
    for ax in axes:
        if planned:
            xy = np.asarray(planned)
            ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:orange", lw=1.5)
        if target is not None:
            ax.plot(target[0], target[1], "x", color="tab:red", ms=8)
        for marked, color in ((pose, "tab:red"), (true_pose, "tab:green")):
            if marked is not None:
                px, py, pt = (float(v) for v in marked[:3])
                ax.plot(px, py, "o", color=color, ms=5)
                ax.arrow(px, py, 0.04 * np.cos(pt), 0.04 * np.sin(pt), color=color, width=0.003)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    if title:
        fig.suptitle(title)
    if path is None:
        return fig
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return None
