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

__all__ = [
    "PAPER_FIGURES",
    "cost_matrix",
    "main",
    "paper_figures",
    "planning_grid",
    "plot_explorer",
]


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


#: The paper's cost-matrix figures: Fig. 12 (open area) and Fig. 13 (maze), each beside its
#: occupancy grid (Figs 10 and 11).
PAPER_FIGURES: dict[str, str] = {"open": "fig12_open", "maze": "fig13_maze"}


def paper_figures(
    out: str | os.PathLike[str],
    seed: int = 0,
    max_sim_time_s: float = 1800.0,
    coverage: float = 0.99,
) -> dict[str, dict[str, float]]:
    """Draw Figs 12-13 again: the paper preset's belief grid and cost matrix after exploring.

    Runs ``value_iteration@preset=paper`` on the open world and the maze with the paper's
    env config (its :meth:`~agents.value_iteration.ValueIterationExplorer.env_kwargs`) until
    ``coverage`` of the reachable free space is explored or ``max_sim_time_s`` passes, then
    draws the explorer's state (:func:`plot_explorer`) to ``OUT/fig12_open.png`` and
    ``OUT/fig13_maze.png``. The pictures show the last total update of V: with the world
    explored, what is left unexplored is the outside and the obstacle interiors.

    Returns:
        Per world: the simulated time (s) and coverage reached when drawn.
    """
    import gymnasium as gym

    import occgrid_env  # noqa: F401  (registers the env ids)
    from agents import make_explorer
    from agents.value_iteration import ValueIterationExplorer

    folder = os.fspath(out)
    os.makedirs(folder, exist_ok=True)
    reached: dict[str, dict[str, float]] = {}
    for world, name in PAPER_FIGURES.items():
        steps = int(round(max_sim_time_s / 0.1))
        env = gym.make(
            "OccGrid-v0",
            world=world,
            coverage_target=coverage,
            max_episode_steps=steps,
            **ValueIterationExplorer.env_kwargs("paper"),
        )
        explorer = make_explorer("value_iteration", env, preset="paper")
        obs, info = env.reset(seed=seed)
        explorer.reset(seed)
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(explorer.act(obs))
        explorer.update_values()  # type: ignore[attr-defined]
        minutes = info["sim_time"] / 60.0
        plot_explorer(
            explorer,
            os.path.join(folder, f"{name}.png"),
            pose=obs["odometry"][:3],
            title=(
                f"value_iteration@preset=paper, {world}, seed {seed}: "
                f"{100 * info['coverage']:.0f} % explored after {minutes:.1f} simulated min"
            ),
        )
        env.close()
        reached[world] = {"sim_time_s": float(info["sim_time"]), "coverage": info["coverage"]}
    return reached


def main(argv: list[str] | None = None) -> int:
    """``python -m agents.bench.pictures --out assets/paper``: draw Figs 12-13 again."""
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m agents.bench.pictures",
        description="Redraw the paper's cost-matrix figures (12: open, 13: maze).",
    )
    parser.add_argument("--out", default="out/paper")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-sim-time", type=float, default=1800.0, metavar="SECONDS")
    args = parser.parse_args(argv)
    for world, state in paper_figures(args.out, args.seed, args.max_sim_time).items():
        print(
            f"{world}: {100 * state['coverage']:.1f} % after {state['sim_time_s'] / 60:.1f} "
            f"simulated min -> {args.out}/{PAPER_FIGURES[world]}.png"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
