"""The benchmark: outputs, reproducibility, resuming, input checks and the Ray backend."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from agents import bench
from agents.bench.runs import (
    RECORD_KEYS,
    WALL_CLOCK_KEYS,
    BenchSpecError,
    RunSpec,
    parse_explorer,
    parse_world,
    run_one,
)
from occgrid_env.worlds import builtin_world, save_ros_map

EXPLORERS = ["random", "wall_follower"]
ISSUE_KEYS = {
    "explorer",
    "world",
    "seed",
    "coverage_final",
    "t50_s",
    "t90_s",
    "t95_s",
    "t99_s",
    "sim_time_s",
    "path_length_m",
    "collisions",
    "map_iou",
    "pose_error_m",
    "decision_ms_mean",
}
SIM_TIME = 20.0


def _sweep(out: Path, **kwargs: Any) -> bench.SweepResult:
    options: dict[str, Any] = {
        "explorers": EXPLORERS,
        "worlds": ["tiny"],
        "seeds": 2,
        "max_sim_time_s": SIM_TIME,
        "out": out,
        "progress": False,
    }
    options.update(kwargs)
    return bench.run_sweep(**options)


def _deterministic(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k not in WALL_CLOCK_KEYS} for r in records]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory: pytest.TempPathFactory) -> bench.SweepResult:
    return _sweep(tmp_path_factory.mktemp("bench"))


def test_sweep_writes_every_output(sweep: bench.SweepResult) -> None:
    out = sweep.out
    assert (
        sorted(sweep.ran) == sorted(f"{e}__tiny__{s}" for e in EXPLORERS for s in range(2))
        and not sweep.failed
    )
    records = json.loads((out / "results.json").read_text())
    assert len(records) == 4
    for record in records:
        assert ISSUE_KEYS <= set(record) and set(RECORD_KEYS) <= set(record)
        assert 0.0 <= record["coverage_final"] <= 1.0 and 0.0 <= record["auc"] <= 1.0
        assert record["sim_time_s"] <= SIM_TIME + 1e-9
        times = [record[f"t{level}_s"] for level in (50, 90, 95, 99)]
        reached = [t for t in times if t is not None]
        assert reached == sorted(reached) and times[: len(reached)] == reached
        assert all(t <= record["sim_time_s"] + 1e-9 for t in reached)
        assert record["path_length_m"] > 0 and record["rotations"] >= 0
        assert 0.0 <= record["map_iou"] <= 1.0 and record["pose_error_m"] >= 0
        for key in ("occ_precision", "occ_recall", "occ_f1", "free_precision"):
            assert 0.0 <= record[f"map_{key}"] <= 1.0
            assert record[f"own_map_{key}"] is None  # these explorers keep no map of their own
        assert record["map_wall_p95_m"] >= 0.0
        assert record["decision_ms_mean"] > 0
        curve = record["coverage_curve"]["coverage"]
        assert curve == sorted(curve) and math.isclose(curve[0], curve[0])
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4 and list(rows[0]) == list(RECORD_KEYS)
    summary = (out / "summary.md").read_text()
    assert "## tiny (2 seeds)" in summary and "`wall_follower`" in summary
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == ["coverage.png", "coverage_tiny.png", "maps_tiny.png", "trajectories_tiny.png"]
    for name in pngs:
        with Image.open(out / name) as image:
            image.verify()
    assert len(list((out / "runs").glob("*.json"))) == 4
    assert len(list((out / "runs").glob("*.npz"))) == 4


def test_the_explorers_own_map_is_scored_beside_the_env_grid() -> None:
    spec = RunSpec(parse_explorer("frontier@localize=true"), parse_world("tiny"), 0, 15.0, 0.99)
    record = run_one(spec).record
    for prefix in ("map_", "own_map_"):
        assert 0.0 < record[f"{prefix}occ_precision"] <= 1.0
        assert 0.0 < record[f"{prefix}occ_recall"] <= 1.0
        assert 0.0 <= record[f"{prefix}wall_p95_m"] < 0.5
    # Two different maps: the env's at the raw odometry pose, the explorer's at its own.
    own = [record[f"own_map_{k}"] for k in ("occ_precision", "occ_recall", "free_precision")]
    env = [record[f"map_{k}"] for k in ("occ_precision", "occ_recall", "free_precision")]
    assert own != env


def test_same_command_same_json(sweep: bench.SweepResult, tmp_path: Path) -> None:
    again = _sweep(tmp_path, jobs=2)  # other process layout, same numbers
    first = json.loads((sweep.out / "results.json").read_text())
    second = json.loads((again.out / "results.json").read_text())
    assert _deterministic(first) == _deterministic(second)


def test_rerun_skips_finished_runs(tmp_path: Path) -> None:
    first = _sweep(tmp_path, worlds=["tiny"], seeds=2)
    runs = tmp_path / "runs"
    stamps = {p.name: p.stat().st_mtime_ns for p in runs.glob("*.json")}
    (runs / "random__tiny__1.json").unlink()
    second = _sweep(tmp_path, worlds=["tiny"], seeds=2)
    assert second.ran == ["random__tiny__1"]
    assert sorted(second.skipped) == sorted(set(first.ran) - {"random__tiny__1"})
    for name, stamp in stamps.items():
        if name != "random__tiny__1.json":
            assert (runs / name).stat().st_mtime_ns == stamp
    assert _deterministic(first.records) == _deterministic(second.records)
    # A different time limit is a different run: nothing is reused.
    third = _sweep(tmp_path, worlds=["tiny"], seeds=2, max_sim_time_s=10.0, plots=False)
    assert len(third.ran) == 4 and not third.skipped


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"explorers": ["random", "nope"]}, "unknown explorer 'nope'"),
        ({"worlds": ["tiny", "missing/map.yaml"]}, "missing/map.yaml"),
        ({"worlds": ["gen:castle"]}, "gen:castle"),
        ({"worlds": ["gen:maze:1:size=x"]}, "size='x'"),
        ({"explorers": ["random@speed"]}, "random@speed"),
        ({"explorers": ["wall_follower@no_such_option=1"]}, "wall_follower@no_such_option=1"),
        ({"seeds": 0}, "--seeds"),
        ({"max_sim_time_s": -1.0}, "--max-sim-time"),
        ({"jobs": 0}, "--jobs"),
        ({"backend": "slurm"}, "--backend"),
    ],
)
def test_bad_inputs_fail_before_any_run(
    tmp_path: Path, kwargs: dict[str, Any], message: str
) -> None:
    out = tmp_path / "out"
    with pytest.raises(BenchSpecError, match=message.replace("[", r"\[")):
        _sweep(out, **kwargs)
    assert not out.exists()


def test_malformed_ppo_file_fails_before_any_run(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    bad = tmp_path / "broken.zip"
    bad.write_bytes(b"this is not a zip file")
    out = tmp_path / "out"
    with pytest.raises(BenchSpecError, match="broken.zip"):
        _sweep(out, explorers=["random", f"ppo:{bad}"])
    with pytest.raises(BenchSpecError, match="does not exist"):
        _sweep(out, explorers=[f"ppo:{tmp_path / 'absent.zip'}"])
    assert not out.exists()


def test_cli_reports_errors_and_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli"
    assert bench.main(["--explorers", "random,bogus", "--out", str(out), "--quiet"]) == 2
    assert "unknown explorer 'bogus'" in capsys.readouterr().err and not out.exists()
    argv = ["--explorers", "random", "--worlds", "tiny", "--seeds", "1", "--max-sim-time", "5"]
    assert bench.main([*argv, "--out", str(out), "--no-plots"]) == 0
    assert "## tiny (1 seeds)" in capsys.readouterr().out
    assert len(json.loads((out / "results.json").read_text())) == 1


def test_world_specs() -> None:
    assert parse_world("random:3").label == "gen:mixed:3"
    assert parse_world("gen:maze:seed=2:size=1.2").label == "gen:maze:2:size=1.2"
    assert parse_world("gen:rooms").layout_seed is None
    fixed = parse_world("gen:maze:4")
    assert np.array_equal(fixed.resolve(0).occupied, fixed.resolve(1).occupied)  # type: ignore[union-attr]
    per_seed = parse_world("gen:maze")
    assert not np.array_equal(per_seed.resolve(0).occupied, per_seed.resolve(1).occupied)  # type: ignore[union-attr]
    spec = parse_explorer("value_iteration@preset=paper@update_interval=5")
    assert spec.name == "value_iteration"
    assert spec.kwargs == {"preset": "paper", "update_interval": 5}
    assert parse_explorer("ppo:some/model.zip").path == "some/model.zip"


def test_ros_map_and_generated_worlds(tmp_path: Path) -> None:
    world = builtin_world("tiny")
    yaml_path = tmp_path / "lab.yaml"
    save_ros_map(yaml_path, world.occupied, world.resolution, world.origin)
    result = _sweep(
        tmp_path / "out",
        explorers=["random"],
        worlds=[str(yaml_path), "gen:rooms:1:size=0.6"],
        seeds=1,
        max_sim_time_s=5.0,
        plots=False,
    )
    assert [r["world"] for r in result.records] == [str(yaml_path), "gen:rooms:1:size=0.6"]
    assert all(r["coverage_final"] > 0 for r in result.records)
    assert len(list((tmp_path / "out" / "worlds").glob("*.yaml"))) == 1


def test_ray_backend_matches_local(tmp_path: Path) -> None:
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        remote = _sweep(tmp_path / "ray", seeds=1, backend="ray", plots=False)
    finally:
        ray.shutdown()
    local = _sweep(tmp_path / "local", seeds=1, plots=False)
    assert len(remote.ran) == 2 and not remote.failed
    assert _deterministic(remote.records) == _deterministic(local.records)


def test_run_one_is_a_pure_function_of_its_spec(tmp_path: Path) -> None:
    spec = RunSpec(parse_explorer("random"), parse_world("tiny"), 3, 5.0, 0.99)
    a, b = run_one(spec, tmp_path), run_one(spec, tmp_path)
    assert _deterministic([a.record]) == _deterministic([b.record])
    assert np.array_equal(a.arrays["belief"], b.arrays["belief"])
    assert a.arrays["true_trajectory"].shape == (a.record["steps"] + 1, 3)


def test_paper_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from agents.bench import paper

    argv = ["--explorers", "random", "--worlds", "tiny,open", "--seeds", "1"]
    argv += ["--max-sim-time", "5", "--out", str(tmp_path), "--quiet"]
    assert paper.main(argv) == 0
    table = (tmp_path / "paper_table.md").read_text()
    assert table in capsys.readouterr().out
    assert "| open | 8 |" in table and "| tiny | — |" in table
    assert "| largest heading error (deg) | about 3 |" in table
    assert "| final position error (% of route) | about 10 |" in table
