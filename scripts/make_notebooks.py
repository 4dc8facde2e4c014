"""Write the notebooks in ``notebooks/`` (without outputs) from the cells below.

The notebooks only call the packages; edit them here and rerun::

    python scripts/make_notebooks.py

``tests/test_notebooks.py`` executes every notebook, with small budgets, so they never rot.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

NOTEBOOKS: dict[str, list[tuple[str, str]]] = {}

NOTEBOOKS["01_quickstart.ipynb"] = [
    (
        "md",
        """# Quick start: the robot, its sonar and the grid it builds

`occgrid_env` simulates a 55 mm Khepera-like robot with 24 sonars (15 cm range) and noisy wheel
odometry. Every step it integrates one sonar scan into an occupancy grid at the pose it
*believes* it is at. Here we make the env, drive it with a simple explorer, and look at what it
sees and what it has mapped.""",
    ),
    (
        "code",
        """import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

import occgrid_env
from agents.base import make_explorer

env = gym.make("OccGrid-Office-v0", render_mode="rgb_array")
obs, info = env.reset(seed=0)
print(env.observation_space)
print(env.action_space, "(left and right wheel speeds)")
print({key: info[key] for key in ("coverage", "sim_time", "true_pose")})""",
    ),
    (
        "md",
        """## Drive it

Any explorer from `agents` acts on the observation (and the robot's own belief grid); here the
wall follower, for 60 simulated seconds (600 steps of 0.1 s).""",
    ),
    (
        "code",
        """explorer = make_explorer("wall_follower", env)
explorer.reset(seed=0)
for _ in range(600):
    obs, reward, terminated, truncated, info = env.step(explorer.act(obs))
    if terminated or truncated:
        break
print(f"after {info['sim_time']:.0f} s: coverage {100 * info['coverage']:.1f} %, "
      f"{info['collisions']} collisions")
print("true pose     ", np.round(info["true_pose"], 3))
print("estimated pose", np.round(info["estimated_pose"], 3), "(dead reckoning drifts)")""",
    ),
    (
        "md",
        """## The grid and the world

The belief grid (`env.unwrapped.grid`) holds log-odds per 1 cm cell; its `probabilities` are
p(occupied). Cells no beam has touched yet stay at the prior 0.5. Beside it the env's own
rendering with the true map.""",
    ),
    (
        "code",
        """grid = env.unwrapped.grid
x0, y0, x1, y1 = grid.bounds
belief = np.where(grid.explored, grid.probabilities, np.nan)
fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
axes[0].imshow(belief, origin="lower", extent=(x0, x1, y0, y1), cmap="gray_r", vmin=0, vmax=1)
axes[0].set_title("belief grid p(occ); blank: unexplored")
axes[1].imshow(env.render())
axes[1].set_title("env.render()")
axes[1].axis("off")
plt.show()""",
    ),
    (
        "md",
        """## The sonar ring

`obs["sonar"]` holds one range per beam, measured from the body surface; `max_range` means
no echo.""",
    ),
    (
        "code",
        """sonar = env.unwrapped.sonar
angles = sonar.angles
ranges = obs["sonar"]
max_range = env.unwrapped.config.sonar.max_range
ax = plt.subplot(projection="polar")
ax.bar(angles, ranges, width=2 * np.pi / len(angles) * 0.8, bottom=0.0,
       color=np.where(ranges < max_range, "tab:red", "tab:gray"))
ax.set_title("sonar ranges (m) around the heading; grey: no echo")
ax.set_rlim(0, max_range)
plt.show()""",
    ),
]

NOTEBOOKS["02_paper_method.ipynb"] = [
    (
        "md",
        """# The paper's method, step by step

1. the inverse sensor model of one sonar beam,
2. Bayes' rule, eq. (1), fusing readings into a cell (in log-odds), with clamping and the
   decay factor gamma of section 6,
3. the cost matrix of section 4.5 that steers the value-iteration explorer to unexplored cells.

Everything is imported from `occgrid_env.mapping` and the explorer's modules.""",
    ),
    (
        "code",
        """import math

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

import occgrid_env
from agents.base import make_explorer
from agents.bench.pictures import plot_explorer
from agents.cost_map import solve, sweep_values
from agents.value_iteration import ValueIterationExplorer
from occgrid_env.config import GridConfig
from occgrid_env.khepera import ROBOT_RADIUS
from occgrid_env.mapping import BeamModel, OccupancyGrid""",
    ),
    (
        "md",
        """## 1. The inverse sensor model

Along the beam before the echo p = eps, at the echo 1 - eps, behind it p falls linearly back
to 0.5 over `tail_length`; a beam without echo only clears free space.""",
    ),
    (
        "code",
        """config = GridConfig()
model = BeamModel(np.array([0.0]), sensor_radius=ROBOT_RADIUS, max_range=0.15, config=config)
fig, axes = plt.subplots(1, 3, figsize=(11, 3.4), sharey=True, layout="constrained")
for ax, echo in zip(axes, (0.05, 0.10, 0.15)):
    log_odds = model.exact_profile(np.array([echo]))[0]
    ax.plot(100 * model.along, 1.0 / (1.0 + np.exp(-log_odds)), ".-", label="along the beam")
    if echo < model.max_range:
        ax.plot(100 * echo, 1.0 / (1.0 + math.exp(-model.l_hit)), "rs", label="the echo")
    ax.axhline(0.5, color="k", lw=0.5)
    ax.set_title("no echo" if echo >= model.max_range else f"echo at {100 * echo:.0f} cm")
    ax.set_xlabel("distance from the sensor (cm)")
axes[0].set_ylabel("p(occ | reading)")
axes[0].legend(fontsize=8)
fig.suptitle(f"inverse sensor model, eps = {config.eps}, tail {100 * config.tail_length:g} cm")
plt.show()""",
    ),
    (
        "md",
        """One whole scan of the robot's 24 sonars at its start pose, integrated into an empty
grid: every beam is broadened sideways (at most by the robot's size).""",
    ),
    (
        "code",
        """env = gym.make("OccGrid-Office-v0")
obs, info = env.reset(seed=0)
scan_grid = OccupancyGrid.covering(env.unwrapped.world.bounds, env.unwrapped.config.grid)
env.unwrapped.beam_model.update(scan_grid, info["true_pose"], obs["sonar"])
x0, y0, x1, y1 = scan_grid.bounds
x, y = info["true_pose"][:2]
shown = np.where(scan_grid.explored, scan_grid.probabilities, np.nan)
plt.imshow(shown, origin="lower", extent=(x0, x1, y0, y1), cmap="gray_r", vmin=0, vmax=1)
plt.xlim(x - 0.25, x + 0.25)
plt.ylim(y - 0.25, y + 0.25)
plt.plot(x, y, "ro")
plt.title("one scan: p(occ) light = free, dark = occupied, blank = unknown")
plt.show()""",
    ),
    (
        "md",
        """## 2. Eq. (1): fusing readings

In log-odds, eq. (1) adds `logit(p) - logit(prior)` per reading. With clamping a cell that
has been free for a long time flips after a few hits; with gamma < 1 old evidence fades every
step. Ten "free" readings then ten "occupied" ones, into one cell:""",
    ),
    (
        "code",
        """readings = [model.l_free] * 10 + [model.l_hit] * 10  # logit(eps), logit(1 - eps)
fig, ax = plt.subplots(figsize=(7, 3.5))
for label, cfg in (
    ("no clamp", GridConfig(clamp_min=None, clamp_max=None)),
    ("clamp +-4 (default)", GridConfig()),
    ("gamma 0.8", GridConfig(clamp_min=None, clamp_max=None, gamma=0.8)),
):
    grid = OccupancyGrid((1, 1), cfg.resolution, (0.0, 0.0), cfg)
    history = []
    for value in readings:
        grid.decay()
        grid.integrate(np.array([0]), np.array([value]))
        history.append(float(grid.probabilities[0, 0]))
    ax.plot(range(1, 21), history, "o-", label=label)
ax.set_xlabel("reading")
ax.set_ylabel("p(occ) of the cell")
ax.legend()
plt.show()""",
    ),
    (
        "md",
        """## 3. The cost matrix

Run the paper's explorer (`preset="paper"`) in the maze for 40 simulated seconds, on the
paper's unclamped grid (what `ValueIterationExplorer.env_kwargs("paper")` asks for), then look
at its belief grid and its cost matrix V: 0 on unexplored cells, 1 on and beside occupied
cells (the rule's obstacle test reaches over the neighbourhood, here the robot's radius), and
in between growing with the path cost to the nearest unexplored cell.""",
    ),
    (
        "code",
        """env = gym.make("OccGrid-Maze-v0", **ValueIterationExplorer.env_kwargs("paper"))
obs, info = env.reset(seed=0)
explorer = make_explorer("value_iteration", env, preset="paper")
explorer.reset(seed=0)
for _ in range(400):
    obs, reward, terminated, truncated, info = env.step(explorer.act(obs))
print(f"coverage {100 * info['coverage']:.1f} % after {info['sim_time']:.0f} s")
fig = plot_explorer(explorer, pose=obs["odometry"][:3], title="value iteration, paper preset")
plt.show()""",
    ),
    (
        "md",
        """The paper iterates the update rule until nothing changes; the converged V is a
shortest-path cost, so a Dijkstra solve gives the same matrix far faster:""",
    ),
    (
        "code",
        """grid = env.unwrapped.grid
rule = explorer.config.rule(grid.resolution, explorer.robot_radius)
swept, sweeps = sweep_values(grid.probabilities, grid.explored, rule)
exact = solve(grid.probabilities, grid.explored, rule, solver="dijkstra")
print(f"value iteration converged after {sweeps} sweeps; "
      f"same as Dijkstra: {np.allclose(swept, exact)}")""",
    ),
]

NOTEBOOKS["03_compare_explorers.ipynb"] = [
    (
        "md",
        """# Explorers compared

A small benchmark through the same functions as `occgrid-bench`: every available explorer in
the paper's open world and a generated maze, 2 seeds, 2 simulated minutes each, run by 2
worker processes side by side (`jobs`, as `occgrid-bench --jobs`). The full benchmark is
`occgrid-bench --seeds 5 ...` (see the README).""",
    ),
    (
        "code",
        """import tempfile
from pathlib import Path

from IPython.display import Image, Markdown, display

from agents.bench import default_explorers, run_sweep

out = Path(tempfile.mkdtemp(prefix="occgrid-nb-"))
explorers = default_explorers()
result = run_sweep(explorers, ["open", "gen:maze:1"], seeds=2, max_sim_time_s=120,
                   out=out, jobs=2, progress=False)  # 2 worker processes
print(f"{len(result.ran)} runs in {result.wall_s:.0f} s (wall clock), outputs in {out}")""",
    ),
    ("code", """display(Markdown((out / "summary.md").read_text()))"""),
    (
        "md",
        """Coverage of the reachable free space over simulated time (line: mean over seeds, band:
min to max):""",
    ),
    ("code", """display(Image(filename=str(out / "coverage.png")))"""),
    (
        "md",
        "The final belief grid of each explorer beside the true map, and true against "
        "estimated trajectory:",
    ),
    (
        "code",
        """display(Image(filename=str(out / "maps_open.png")))
display(Image(filename=str(out / "trajectories_open.png")))""",
    ),
    ("md", "Every run's record is in `results.json` (and `results.csv`):"),
    (
        "code",
        """for record in result.records:
    print(f"{record['explorer']:>16} {record['world']:>11} seed {record['seed']}: "
          f"coverage {100 * record['coverage_final']:5.1f} %  t50 {record['t50_s']}  "
          f"path {record['path_length_m']:.1f} m  "
          f"pose error {100 * record['pose_error_m']:.1f} cm")""",
    ),
]


def build(name: str) -> nbformat.NotebookNode:
    """The notebook ``name`` from its cells."""
    cells = [
        new_markdown_cell(text) if kind == "md" else new_code_cell(text)
        for kind, text in NOTEBOOKS[name]
    ]
    notebook = new_notebook(cells=cells)
    notebook.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3",
        "language": "python",
    }
    notebook.metadata["language_info"] = {"name": "python"}
    return notebook


def main() -> None:
    """Write every notebook into ``--out`` (default: the repository's ``notebooks/``)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "notebooks"))
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in NOTEBOOKS:
        notebook = build(name)
        # Stable cell ids, so regenerating an unchanged notebook changes no byte.
        for index, cell in enumerate(notebook.cells):
            cell["id"] = f"cell-{index:02d}"
        nbformat.validate(notebook)
        nbformat.write(notebook, out / name)
        print(out / name)


if __name__ == "__main__":
    main()
