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


def test_variants_train_every_seed_side_by_side_and_are_compared(tmp_path: Path) -> None:
    out = tmp_path / "variants"
    argv = [str(TINY), "--seeds", "0", "1", "--jobs", "2", "--out", str(out)]
    argv += ["--set", "total_timesteps=256", "--set", "max_episode_steps=100"]
    argv += ["--set", "eval_freq=0", "--set", "checkpoint_freq=0"]
    argv += ["--variant", "base", "--variant", "wide ppo.net_arch=[48] ppo.ent_coef=0.05"]
    assert main(argv) == 0
    for name in ("base", "wide"):
        for seed in (0, 1):
            assert (out / name / f"seed_{seed}" / "final_model.zip").exists()
        assert "Across 2 seeds" in (out / name / "seeds.md").read_text()
        assert (out / name / "learning_curves.png").stat().st_size > 0
    # Each variant's runs got its overrides, on top of the shared --set ones.
    import yaml

    wide = yaml.safe_load((out / "wide" / "seed_1" / "config.yaml").read_text())
    base = yaml.safe_load((out / "base" / "seed_1" / "config.yaml").read_text())
    assert (wide["ppo"]["net_arch"], wide["ppo"]["ent_coef"], wide["seed"]) == ([48], 0.05, 1)
    assert base["ppo"]["net_arch"] == [32] and base["total_timesteps"] == wide["total_timesteps"]
    table = (out / "variants.md").read_text()
    assert "| base | (none) | 2 |" in table
    assert "| wide | `ppo.net_arch=[48]`, `ppo.ent_coef=0.05` | 2 |" in table


def test_bad_variants_are_refused_before_anything_runs(tmp_path: Path) -> None:
    out = tmp_path / "v"
    common = [str(TINY), "--seeds", "0", "--out", str(out)]
    assert main([*common, "--variant", "a ppo.n_step=3"]) == 2  # unknown key
    assert main([*common, "--variant", "a", "--variant", "a ppo.n_steps=64"]) == 2  # repeated
    assert main([*common, "--variant", "../up ppo.n_steps=64"]) == 2  # not a folder name
    assert main([str(TINY), "--variant", "a"]) == 2  # without --seeds
    assert main([*common, "--variant", ""]) == 2  # no name
    assert main([*common, "--variant", "ppo.n_steps=64"]) == 2  # no name
    assert not out.exists()
