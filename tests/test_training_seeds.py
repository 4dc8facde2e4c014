"""Training seeds side by side (agents.training.seeds) and their report."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from agents.training.seeds import curves, train_seeds
from agents.training.train import main

TINY = Path(__file__).resolve().parent.parent / "configs" / "ppo_tiny.yaml"


def _coverages(folder: Path) -> list[float]:
    with open(folder / "episodes.csv", newline="", encoding="utf-8") as fh:
        return [float(row["coverage"]) for row in csv.DictReader(fh)]


def test_two_seeds_train_side_by_side_into_their_folders(tmp_path: Path) -> None:
    out = tmp_path / "set"
    finished = train_seeds(TINY, [3, 4], out, {"total_timesteps": 512})
    assert [r["seed"] for r in finished] == [3, 4]
    assert all(r["timesteps"] >= 512 for r in finished)
    for seed in (3, 4):
        assert (out / f"seed_{seed}" / "final_model.zip").exists()
    # The seeds are different runs: their episodes differ.
    assert _coverages(out / "seed_3") != _coverages(out / "seed_4")
    table = (out / "seeds.md").read_text()
    assert "| 3 |" in table and "| 4 |" in table and "Across 2 seeds" in table
    assert (out / "learning_curves.png").stat().st_size > 0
    steps, per_seed = curves([out / "seed_3", out / "seed_4"])
    assert per_seed.shape == (2, steps.size) and np.all((per_seed >= 0) & (per_seed <= 1))


def test_bad_seed_sets_are_refused_before_anything_runs(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="distinct"):
        train_seeds(TINY, [1, 1], tmp_path / "a")
    with pytest.raises(ValueError, match="--jobs"):
        train_seeds(TINY, [1], tmp_path / "b", jobs=0)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    assert main([str(TINY), "--seeds", "0", "1", "--seed", "2"]) == 2
    assert main([str(TINY), "--seeds", "5", "5", "--out", str(tmp_path / "c")]) == 2
