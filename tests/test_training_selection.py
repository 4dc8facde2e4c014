"""Choosing a training run's checkpoint on validation layouts (agents.training.selection)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from agents.bench.runs import BenchSpecError  # noqa: E402
from agents.training.config import load_train_config  # noqa: E402
from agents.training.selection import (  # noqa: E402
    Choice,
    _best,
    candidates,
    main,
    select_checkpoints,
)
from agents.training.train import train  # noqa: E402

TINY = Path(__file__).resolve().parent.parent / "configs" / "ppo_tiny.yaml"


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sel") / "seed_0"
    overrides = {"out_dir": str(out), "total_timesteps": 512, "checkpoint_freq": 256}
    train(load_train_config(TINY, {**overrides, "eval_freq": 0}))
    return out


def _spec(folder: Path, text: str) -> Path:
    path = folder / "spec.yaml"
    path.write_text(text)
    return path


def test_candidates_are_the_checkpoints_asked_for_and_the_final_model(run: Path) -> None:
    assert [c.steps for c in candidates(run)] == [256, 512]  # final = the 512 checkpoint
    assert [c.path.name for c in candidates(run)] == ["ppo_256_steps.zip", "ppo_512_steps.zip"]
    assert [c.steps for c in candidates(run, start=300)] == [512]
    assert [c.label for c in candidates(run, every=512)] == ["seed_0@512"]
    with pytest.raises(BenchSpecError, match="--every >= 1"):
        candidates(run, every=0)
    # The final model is listed even below --from (it is the run's result).
    assert [c.path.name for c in candidates(run, start=10_000)] == ["final_model.zip"]


def test_the_lowest_mean_time_to_95_wins_and_coverage_breaks_ties() -> None:
    def choice(label: str, coverage: float, t95: float) -> Choice:
        return Choice(label, label, 0, coverage, 0, 5, t95)

    fast, slow = choice("fast", 0.95, 200.0), choice("slow", 0.99, 300.0)
    assert _best([slow, fast]).label == "fast"
    wider = choice("wider", 0.99, 200.02)  # the same time to the tenth of a second
    assert _best([fast, wider]).label == "wider"


def test_selection_runs_every_candidate_and_keeps_the_chosen_one(run: Path, tmp_path: Path) -> None:
    spec = _spec(tmp_path, "worlds: [tiny]\nseeds: 2\nseed_start: 50\nmax_sim_time_s: 10\n")
    out = tmp_path / "validation"
    chosen = select_checkpoints([run], out, spec, jobs=1, progress=False)[run]
    assert chosen.runs == 2 and chosen.label in {"seed_0@256", "seed_0@512"}
    assert (run / "selected_model.zip").read_bytes() == Path(chosen.path).read_bytes()
    stats = Path(chosen.path).with_name(Path(chosen.path).stem + "_vecnormalize.npz")
    assert (run / "selected_model_vecnormalize.npz").read_bytes() == stats.read_bytes()
    assert json.loads((run / "selected_model.json").read_text())["label"] == chosen.label
    table = (out / "selection.md").read_text()
    assert "| 256 |" in table.replace("**", "") and "| 512 |" in table.replace("**", "")
    bold = [line for line in table.splitlines() if line.startswith("| **")]
    assert len(bold) == 1 and bold[0].startswith(f"| **seed_0** | **{chosen.steps}** |")
    records = json.loads((out / "results.json").read_text())
    assert {r["explorer"] for r in records} == {"seed_0@256", "seed_0@512"}
    # Rerun: the finished validation runs are read back, the same choice is made.
    again = select_checkpoints([run], out, spec, progress=False, copy=False)[run]
    assert again == chosen


def test_bad_selection_input_is_refused_before_anything_runs(run: Path, tmp_path: Path) -> None:
    spec = _spec(tmp_path, "explorers: [random]\nworlds: [tiny]\n")
    with pytest.raises(BenchSpecError, match="names no explorers"):
        select_checkpoints([run], tmp_path / "a", spec)
    no_worlds = tmp_path / "w.yaml"
    no_worlds.write_text("seeds: 1\n")
    with pytest.raises(BenchSpecError, match="must list the validation 'worlds'"):
        select_checkpoints([run], tmp_path / "b", no_worlds)
    empty = tmp_path / "empty_run"
    empty.mkdir()
    with pytest.raises(BenchSpecError, match="no final_model.zip and no checkpoint"):
        candidates(empty)
    assert main([str(tmp_path / "missing"), "--out", str(tmp_path / "c")]) == 2
    assert not (tmp_path / "a").exists() and not (tmp_path / "c").exists()
