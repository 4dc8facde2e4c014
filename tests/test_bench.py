"""The benchmark: outputs, reproducibility, resuming, input checks and the Ray backend."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from agents import bench
from agents.base import Explorer
from agents.bench.runs import (
    RECORD_KEYS,
    WALL_CLOCK_KEYS,
    BenchSpecError,
    RunSpec,
    _make_env,
    check_env_overrides,
    parse_explorer,
    parse_world,
    run_one,
)
from occgrid_env.worlds import builtin_world, save_ros_map

ROOT = Path(__file__).resolve().parents[1]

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
        assert record["own_pose_error_m"] is None and record["own_position_error_max_m"] is None
        assert record["own_heading_error_deg"] is None
        assert record["own_heading_error_max_deg"] is None
        assert record["map_wall_p95_m"] >= 0.0
        assert record["decision_ms_mean"] > 0
        curve = record["coverage_curve"]["coverage"]
        every = round(record["coverage_curve"]["dt_s"] / 0.1)  # samples of the 0.1 s steps
        assert len(curve) == record["steps"] // every + 1
        # Coverage never falls; the first sample is the scan at reset, the last at most the end.
        assert curve == sorted(curve)
        assert 0.0 < curve[0] < record["coverage_final"]
        assert curve[-1] <= record["coverage_final"] + 1e-5
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4 and list(rows[0]) == list(RECORD_KEYS)
    summary = (out / "summary.md").read_text()
    assert "## tiny (2 seeds, 20 s)" in summary and "`wall_follower`" in summary
    assert "| largest unsensed (cm^2) |" in summary
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == [
        "coverage.png",
        "coverage_tiny.png",
        "maps_tiny.png",
        "time_to_coverage.png",
        "trajectories_tiny.png",
    ]
    for name in pngs:
        with Image.open(out / name) as image:
            image.verify()
    assert len(list((out / "runs").glob("*.json"))) == 4
    assert len(list((out / "runs").glob("*.npz"))) == 4
    # The largest patch never sensed is part of what coverage says is left.
    for run in sorted((out / "runs").glob("*.json")):
        record = json.loads(run.read_text())
        arrays = np.load(run.with_suffix(".npz"))
        area = arrays["true_reachable"].sum() * float(arrays["grid_resolution"]) ** 2
        left = (1.0 - record["coverage_final"]) * area
        assert 0.0 < record["unsensed_patch_max_m2"] <= left + 1e-6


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
    # The own map's pose, scan by scan against the true pose of that scan, and at the end.
    assert 0.0 <= record["own_pose_error_m"] <= record["own_position_error_max_m"] < 0.05
    assert 0.0 <= record["own_heading_error_deg"] <= record["own_heading_error_max_deg"] < 10.0


def test_same_command_same_json(sweep: bench.SweepResult, tmp_path: Path) -> None:
    again = _sweep(tmp_path, jobs=2)  # other process layout, same numbers
    first = json.loads((sweep.out / "results.json").read_text())
    second = json.loads((again.out / "results.json").read_text())
    assert _deterministic(first) == _deterministic(second)
    # With workers the figures are drawn there, side by side: the same pictures.
    assert [p.name for p in again.files] == [p.name for p in sweep.files]
    for name in ("coverage.png", "maps_tiny.png", "trajectories_tiny.png"):
        assert (tmp_path / name).read_bytes() == (sweep.out / name).read_bytes(), name


def test_workers_keep_the_order_and_raise_the_first_failure() -> None:
    with bench.sweep.Workers("local", 2) as workers:
        assert workers.run_all(int, [str(k) for k in range(12)]) == list(range(12))
        with pytest.raises(ValueError, match="'x'"):
            workers.run_all(int, ["1", "x", "3", "y"])
        assert workers.run_all(abs, [-2, 3]) == [2, 3]  # the same workers serve on
    with pytest.raises(ValueError, match="'x'"):
        bench.sweep.Workers().run_all(int, ["1", "x", "y"])  # in this process


def test_the_sweep_driver_leaves_torch_to_its_workers(tmp_path: Path) -> None:
    # Importing torch costs the driver seconds before the first run; with workers the PPO
    # explorer is checked and run there (the check still comes before any run).
    pytest.importorskip("stable_baselines3")
    code = (
        "import sys; from agents.bench.sweep import run_sweep; "
        "r = run_sweep(explorers=['random', 'ppo'], worlds=['tiny'], seeds=1, "
        "max_sim_time_s=2.0, out=sys.argv[1], jobs=2, progress=False, plots=False); "
        "print(len(r.ran), 'torch' in sys.modules)"
    )
    shown = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "out")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert shown.returncode == 0, shown.stderr
    assert shown.stdout.split() == ["2", "False"]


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


@pytest.mark.parametrize("jobs", [1, 2])
def test_malformed_ppo_file_fails_before_any_run(tmp_path: Path, jobs: int) -> None:
    pytest.importorskip("stable_baselines3")
    bad = tmp_path / "broken.zip"
    bad.write_bytes(b"this is not a zip file")
    out = tmp_path / "out"
    with pytest.raises(BenchSpecError, match="broken.zip"):  # checked on the workers
        _sweep(out, explorers=["random", f"ppo:{bad}"], jobs=jobs)
    with pytest.raises(BenchSpecError, match="does not exist"):
        _sweep(out, explorers=[f"ppo:{tmp_path / 'absent.zip'}"], jobs=jobs)
    assert not out.exists()


def test_cli_reports_errors_and_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli"
    assert bench.main(["--explorers", "random,bogus", "--out", str(out), "--quiet"]) == 2
    assert "unknown explorer 'bogus'" in capsys.readouterr().err and not out.exists()
    argv = ["--explorers", "random", "--worlds", "tiny", "--seeds", "1", "--max-sim-time", "5"]
    assert bench.main([*argv, "--out", str(out), "--no-plots"]) == 0
    assert "## tiny (1 seeds, 5 s)" in capsys.readouterr().out
    assert len(json.loads((out / "results.json").read_text())) == 1


def test_env_overrides_reach_every_run_and_bad_keys_fail_by_name(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "env"
    argv = ["run", "--explorers", "wall_follower", "--worlds", "tiny", "--seeds", "1"]
    argv += ["--max-sim-time", "20", "--out", str(out), "--quiet", "--no-plots"]
    # An unknown key, a bool for an integer, a key the sweep owns: exit 2, nothing written.
    for bad, message in [
        ("sonar.nosie_std=0", "unknown config key sonar.nosie_std; valid keys in sonar: "),
        ("robot.physics_substeps=yes", "robot.physics_substeps=True is invalid"),
        ("world.name=maze", "--env world.name: set by the sweep itself"),
        ("sonar", "--env 'sonar' must look like KEY=VALUE"),
    ]:
        assert bench.main([*argv, "--env", bad]) == 2
        assert message in capsys.readouterr().err
    assert not out.exists()
    assert bench.main(argv) == 0
    noisy = json.loads((out / "results.json").read_text())[0]
    # Ideal odometry through --env: the run is not the stored one, and its dead reckoning
    # follows the true pose far better than the default odometry's.
    ideal = ["encoder_resolution=0", "wheel_scale=1", "wheel_diameter_ratio=1"]
    ideal += ["wheelbase_ratio=1", "slip_std=0", "travel_noise_std=0"]
    overrides = [arg for item in ideal for arg in ("--env", f"odometry.{item}")]
    assert bench.main([*argv, *overrides]) == 0
    exact = json.loads((out / "results.json").read_text())[0]
    assert "env" not in noisy and exact["env"]["odometry"]["wheel_scale"] == 1
    assert exact["pose_error_m"] < 0.1 * noisy["pose_error_m"]
    sweep = json.loads((out / "sweep.json").read_text())
    assert sweep["env"] == exact["env"] and "--env odometry.slip_std=0" in " ".join(
        sweep["provenance"]["command"].split()
    )
    # The same overrides again, from Python: the stored run counts.
    odometry = {key: yaml_number for key, _, yaml_number in (i.partition("=") for i in ideal)}
    env = {"odometry": {key: int(value) for key, value in odometry.items()}}
    result = bench.run_sweep(["wall_follower"], ["tiny"], 1, 20.0, out, progress=False, env=env)
    assert result.skipped == ["wall_follower__tiny__0"] and not result.ran


def test_movers_through_env_overrides_join_every_world(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    movers = {"world": {"movers": {"boxes": 2, "doors": 1}}}
    # The env a run gets holds them, on a built-in and on a generated world alike, and the
    # world is still the spec's.
    for text in ("office", "gen:rooms:1"):
        spec = parse_world(text)
        env = _make_env(spec, 0, 0.99, 10, check_env_overrides(movers))
        env.reset(seed=0)
        inner: Any = env.unwrapped
        assert inner.movers is not None and sorted(inner.movers.kinds) == ["box", "box", "door"]
        assert inner.world.name == (text if spec.kind == "builtin" else inner.world.name)
        env.close()
    # End to end: the runs record the movers, the summary's command names them.
    out = tmp_path / "movers"
    argv = ["run", "--explorers", "value_iteration", "--worlds", "office", "--seeds", "1"]
    argv += ["--max-sim-time", "5", "--out", str(out), "--quiet", "--no-plots"]
    argv += ["--env", "world.movers.boxes=2", "--env", "world.movers.doors=1"]
    assert bench.main(argv) == 0
    record = json.loads((out / "results.json").read_text())[0]
    assert record["env"] == movers and record["world"] == "office"
    assert "--env world.movers.doors=1" in (out / "summary.md").read_text()
    # Other world keys stay the sweep's; a world with no room for the movers fails by name.
    assert bench.main([*argv, "--env", "world.size=2"]) == 2
    assert "--env world.size: set by the sweep itself" in capsys.readouterr().err
    crowded = [a if a != "world.movers.doors=1" else "world.movers.doors=40" for a in argv]
    assert bench.main([*crowded, "--out", str(tmp_path / "crowded")]) == 2
    assert "world 'office'" in capsys.readouterr().err


def test_an_explorer_that_cannot_act_in_the_overridden_env_fails_before_any_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The shipped policy reads 24 sonars: with --env sonar.n_beams=12 the sweep's explorer
    check (on an env with the same overrides) refuses it, and no run is started."""
    out = tmp_path / "beams"
    argv = ["run", "--explorers", "ppo", "--worlds", "tiny", "--seeds", "1"]
    argv += ["--max-sim-time", "5", "--out", str(out), "--quiet", "--no-plots"]
    assert bench.main([*argv, "--env", "sonar.n_beams=12"]) == 2
    err = capsys.readouterr().err
    assert "explorer 'ppo'" in err and "shape (24,), the env gives (12,)" in err
    assert not (out / "runs").exists()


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
    # The env gets generated layouts as World objects: no map files are written for them.
    assert not (tmp_path / "out" / "worlds").exists()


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
    a, b = run_one(spec), run_one(spec)
    assert _deterministic([a.record]) == _deterministic([b.record])
    assert np.array_equal(a.arrays["belief"], b.arrays["belief"])
    assert a.arrays["true_trajectory"].shape == (a.record["steps"] + 1, 3)


def test_paper_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["paper", "--explorers", "random", "--worlds", "tiny,open", "--seeds", "1"]
    argv += ["--max-sim-time", "5", "--out", str(tmp_path), "--quiet"]
    assert bench.main(argv) == 0
    table = (tmp_path / "paper_table.md").read_text()
    assert table in capsys.readouterr().out
    assert "| open | 8 |" in table and "| tiny | — |" in table
    assert "| largest heading error (deg) | reaches 3 |" in table
    assert "| final position error (% of route) | approaches 10 |" in table
    assert "`random` (a different method): 95 % | 99 %" in table and "section 7" in table


# ----------------------------------------------------------------- the command line


def test_paper_forwards_every_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--paper`` (and ``paper``) take the sweep options instead of dropping them."""
    argv = ["--explorers", "random", "--worlds", "tiny", "--seeds", "2", "--seed-start", "3"]
    argv += ["--max-sim-time", "3", "--out", str(tmp_path), "--quiet", "--no-plots"]
    assert bench.main(["--paper", *argv]) == 0
    records = json.loads((tmp_path / "results.json").read_text())
    assert [(r["explorer"], r["world"], r["seed"]) for r in records] == [
        ("random", "tiny", 3),
        ("random", "tiny", 4),
    ]
    assert "| tiny | — |" in (tmp_path / "paper_table.md").read_text()
    stamp = (tmp_path / "runs" / "random__tiny__3.json").stat().st_mtime_ns
    assert bench.main(["paper", *argv]) == 0  # resumed: nothing ran again
    assert (tmp_path / "runs" / "random__tiny__3.json").stat().st_mtime_ns == stamp
    assert bench.main(["paper", *argv, "--rerun"]) == 0
    assert (tmp_path / "runs" / "random__tiny__3.json").stat().st_mtime_ns != stamp
    capsys.readouterr()


def test_split_specs_keeps_list_valued_options() -> None:
    assert bench.sweep.split_specs(
        ["ppo:m.zip@wheel_actions=[[1, 1],[0.5,-0.5]],random", "frontier@x={a: 1, b: 2}"]
    ) == ["ppo:m.zip@wheel_actions=[[1, 1],[0.5,-0.5]]", "random", "frontier@x={a: 1, b: 2}"]
    spec = parse_explorer("ppo:m.zip@wheel_actions=[[1, 1],[0.5,-0.5]]")
    assert spec.kwargs == {"wheel_actions": [[1, 1], [0.5, -0.5]]} and spec.path == "m.zip"
    with pytest.raises(BenchSpecError, match="unbalanced"):
        bench.sweep.split_specs("ppo@wheel_actions=[[1,1],random")


class ListOptionExplorer(Explorer):
    """A test explorer that takes a list-valued option: drives with its first pair."""

    def __init__(self, env: Any, wheel_actions: Any = None) -> None:
        super().__init__(env)
        if not (isinstance(wheel_actions, list) and all(len(a) == 2 for a in wheel_actions)):
            raise ValueError(f"wheel_actions must be a list of pairs, got {wheel_actions!r}")
        self.wheel_actions = np.asarray(wheel_actions, dtype=np.float64)

    def act(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return self.wheel_actions[0]


class PricedExplorer(ListOptionExplorer):
    """ListOptionExplorer with a relative cost given as an option (the attribute's check)."""

    def __init__(self, env: Any, relative_cost: Any = 1.0) -> None:
        super().__init__(env, [[0.5, 0.5]])
        self.relative_cost = relative_cost


def test_sweep_starts_its_costliest_runs_first_and_reports_in_plan_order(tmp_path: Path) -> None:
    # Longest-processing-time first: the runs whose explorer costs most per step (times the
    # time limit) go to the workers first, so no worker waits on the other's long last run.
    priced = f"{__name__}:PricedExplorer"
    explorers = ["random", f"{priced}@relative_cost=3.0", "wall_follower", "value_iteration"]
    specs = bench.sweep.plan_sweep(explorers, ["tiny"], 1, 3.0)
    assert [s.relative_cost for s in specs] == [0.25, 3.0, 0.25, 1.0]
    started: list[str] = []
    result = bench.run_sweep(
        explorers,
        ["tiny"],
        1,
        3.0,
        tmp_path,
        jobs=1,
        plots=False,
        progress=False,
        on_result=lambda spec, _: started.append(spec.explorer.name),
    )
    assert started == [priced, "value_iteration", "random", "wall_follower"]
    assert [r["explorer"] for r in result.records] == [  # the report keeps the plan's order
        "random",
        f"{priced}@relative_cost=3.0",
        "wall_follower",
        "value_iteration",
    ]
    for bad in (".nan", "cheap", "true", "-1"):  # named, whatever float() would say
        with pytest.raises(BenchSpecError, match="relative_cost must be a finite number > 0"):
            bench.sweep.plan_sweep([f"{priced}@relative_cost={bad}"], ["tiny"], 1, 3.0)


def test_module_class_explorer_with_list_option_from_cli_and_spec_file(tmp_path: Path) -> None:
    target = f"{__name__}:ListOptionExplorer"
    argv = ["--explorers", f"{target}@wheel_actions=[[0.5,0.5],[1,-1]],random"]
    argv += ["--worlds", "tiny", "--seeds", "1", "--max-sim-time", "3", "--jobs", "1"]
    out = tmp_path / "cli"
    assert bench.main([*argv, "--out", str(out), "--quiet", "--no-plots"]) == 0
    records = json.loads((out / "results.json").read_text())
    assert [r["explorer"] for r in records] == [
        f"{target}@wheel_actions=[[0.5,0.5],[1,-1]]",
        "random",
    ]
    spec = tmp_path / "bench.yaml"
    spec.write_text(
        "explorers:\n"
        f"  - name: {target}\n"
        "    label: straight\n"
        "    options: {wheel_actions: [[0.5, 0.5], [1, -1]]}\n"
        "  - random\n"
        "worlds: [tiny, open]\n"
        "world_times: {open: 2}\n"
        "seeds: 1\n"
        "max_sim_time_s: 3\n"
    )
    out = tmp_path / "spec"
    argv = ["run", "--spec", str(spec), "--jobs", "1", "--out", str(out), "--quiet", "--no-plots"]
    assert bench.main(argv) == 0
    records = json.loads((out / "results.json").read_text())
    assert [(r["explorer"], r["world"], r["max_sim_time_s"]) for r in records] == [
        ("straight", "tiny", 3.0),
        ("straight", "open", 2.0),
        ("random", "tiny", 3.0),
        ("random", "open", 2.0),
    ]
    sweep = json.loads((out / "sweep.json").read_text())
    assert sweep["max_sim_time_s_per_world"] == {"tiny": 3.0, "open": 2.0}
    spec.write_text("explorers: [random]\nworld: [tiny]\n")
    assert bench.main(argv) == 2  # the typo 'world' is named, nothing runs


def test_bad_spec_file_and_world_time(tmp_path: Path) -> None:
    from agents.bench.cli import load_spec_file

    spec = tmp_path / "bench.yaml"
    spec.write_text("explorers:\n  - name: random\n    opts: {}\n")
    with pytest.raises(BenchSpecError, match="unknown key 'opts'"):
        load_spec_file(spec)
    with pytest.raises(BenchSpecError, match="'maze' is none of the sweep's worlds"):
        _sweep(tmp_path / "out", world_times={"maze": 10.0})
    with pytest.raises(BenchSpecError, match="--world-time tiny="):
        _sweep(tmp_path / "out", world_times={"tiny": -1.0})


def test_groups_pool_explorers_in_the_summary_and_bad_groups_fail_before_any_run(
    tmp_path: Path,
) -> None:
    argv = ["--explorers", "random,wall_follower", "--worlds", "tiny", "--seeds", "2"]
    argv += ["--max-sim-time", "2", "--jobs", "1", "--quiet", "--no-plots"]
    out = tmp_path / "grouped"
    group = ["--group", "reactive=random, wall_follower"]
    assert bench.main([*argv, *group, "--out", str(out)]) == 0
    summary = (out / "summary.md").read_text()
    assert "| group `reactive` (`random`, `wall_follower`) | 4 (1) |" in summary
    assert json.loads((out / "sweep.json").read_text())["groups"] == {
        "reactive": ["random", "wall_follower"]
    }
    for bad in (
        ["--group", "reactive=random,ppo"],  # not in the sweep
        ["--group", "random=random,wall_follower"],  # an explorer's label
        ["--group", "reactive"],  # no labels
        ["--group", "r=random,random"],  # twice
        ["--group", "r=random", "--group", "r=wall_follower"],
    ):
        fresh = tmp_path / "bad"
        assert bench.main([*argv, *bad, "--out", str(fresh)]) == 2, bad
        assert not (fresh / "runs").exists() or not any((fresh / "runs").iterdir())
    with pytest.raises(BenchSpecError, match="'ppo' is none of the sweep's explorers"):
        bench.sweep.check_groups({"g": ["ppo"]}, ["random", "wall_follower"])
    spec = tmp_path / "bench.yaml"
    spec.write_text("explorers: [random]\ngroups: {g: random}\n")
    from agents.bench.cli import load_spec_file

    with pytest.raises(BenchSpecError, match="'groups' must map group names to lists"):
        load_spec_file(spec)


def test_unreadable_run_file_is_rerun_with_a_warning(tmp_path: Path) -> None:
    first = _sweep(tmp_path, explorers=["random"], seeds=2, plots=False)
    npz = tmp_path / "runs" / "random__tiny__1.npz"
    data = npz.read_bytes()
    npz.write_bytes(data[: len(data) // 2])  # cut short, as by a kill or a full disk
    with pytest.warns(RuntimeWarning, match="random__tiny__1.npz cannot be read"):
        second = _sweep(tmp_path, explorers=["random"], seeds=2, plots=False)
    assert second.ran == ["random__tiny__1"] and second.skipped == ["random__tiny__0"]
    assert _deterministic(first.records) == _deterministic(second.records)
    assert len(np.load(npz)["belief"]) > 0


def _children(pid: int) -> set[int]:
    """Processes whose parent is ``pid`` (Linux /proc)."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.add(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_killed_bench_takes_its_workers_along(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    argv = [sys.executable, "-m", "agents.bench", "run", "--explorers", "random", "--worlds"]
    argv += ["tiny", "--seeds", "4", "--max-sim-time", "3000", "--coverage-target", "1.0"]
    argv += ["--jobs", "2", "--out", str(tmp_path), "--quiet", "--no-plots"]
    driver = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        workers: set[int] = set()
        # The pool's workers are the driver's children that run Python (not the resource
        # tracker, which exits on its own); wait until both are busy with runs.
        while time.monotonic() < deadline and len(workers) < 2:
            time.sleep(0.5)
            workers = {
                pid
                for pid in _children(driver.pid)
                if "spawn_main" in Path(f"/proc/{pid}/cmdline").read_text(errors="replace")
            }
            assert driver.poll() is None, "the sweep ended before it could be killed"
        assert len(workers) == 2
        driver.send_signal(signal.SIGKILL)
        driver.wait()
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
            time.sleep(0.2)
        assert not any(_alive(pid) for pid in workers)
    finally:
        if driver.poll() is None:
            driver.kill()


# ----------------------------------------------------------------- outputs to cite


def test_provenance_in_sweep_json_and_summary(sweep: bench.SweepResult) -> None:
    origin = json.loads((sweep.out / "sweep.json").read_text())["provenance"]
    assert set(origin) == {
        "git_commit",
        "git_dirty",
        "packages",
        "python",
        "platform",
        "date_utc",
        "command",
    }
    assert origin["command"].startswith("occgrid-bench run --explorers random,wall_follower")
    assert {"numpy", "gymnasium", "pymunk"} <= set(origin["packages"])
    summary = (sweep.out / "summary.md").read_text()
    assert origin["command"] in summary and f"numpy {origin['packages']['numpy']}" in summary
    if origin["git_commit"] is not None:
        assert len(origin["git_commit"]) == 40 and origin["git_commit"] in summary
    # Two tables per world: coverage and time apart from map and pose.
    assert "### tiny: coverage and time" in summary and "### tiny: map and pose" in summary
    coverage_table = summary.split("### tiny: coverage and time")[1].split("###")[0]
    assert "t95 (min)" in coverage_table and "IoU occ" not in coverage_table


def test_palette_is_colour_blind_safe_and_stable() -> None:
    from agents.bench.report import PALETTE, explorer_styles

    records = [{"explorer": e} for e in ("a", "b", "a", "c")]
    styles = explorer_styles(records)
    assert [styles[e]["color"] for e in "abc"] == list(PALETTE[:3])
    assert PALETTE[:3] == ("#0072B2", "#E69F00", "#009E73")  # Okabe-Ito


def test_compare_exits_non_zero_on_a_regression(
    sweep: bench.SweepResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    records = json.loads((sweep.out / "results.json").read_text())
    same = tmp_path / "same.json"
    same.write_text(json.dumps(records))
    better = [dict(r) for r in records]
    for r in better:
        if r["explorer"] == "random":
            r["coverage_final"] += 0.05  # random covers about 0.94 here
    better_path = tmp_path / "better.json"
    better_path.write_text(json.dumps(better))
    argv = ["run", "--explorers", ",".join(EXPLORERS), "--worlds", "tiny", "--seeds", "2"]
    argv += ["--max-sim-time", str(SIM_TIME), "--out", str(sweep.out), "--no-plots", "--quiet"]
    assert bench.main([*argv, "--compare", str(same)]) == 0
    assert "no regression" in capsys.readouterr().out
    # The baseline covered 5 points more: beyond a 0.01 tolerance, within 0.1.
    assert bench.main([*argv, "--compare", str(better_path), "--tolerance", "0.01"]) == 1
    report = capsys.readouterr().out
    assert "1 regression(s)" in report and "| `random` | tiny | coverage_final |" in report
    assert bench.main([*argv, "--compare", str(better_path), "--tolerance", "0.1"]) == 0
    capsys.readouterr()
    assert bench.main([*argv, "--compare", str(tmp_path / "absent.json")]) == 2


SPECS = Path(__file__).resolve().parents[1] / "configs" / "bench"


@pytest.mark.parametrize("name", sorted(p.name for p in SPECS.glob("*.yaml")), ids=str)
def test_shipped_spec_files_parse(name: str) -> None:
    from agents.bench.cli import load_spec_file

    spec = load_spec_file(SPECS / name)
    if "explorers" not in spec:  # a checkpoint selection's validation layouts: any explorer
        assert name == "ppo_selection.yaml"
        spec["explorers"] = ["random"]
    runs = bench.sweep.plan_sweep(
        spec["explorers"],
        spec["worlds"],
        spec["seeds"],
        spec.get("max_sim_time_s", 600.0),
        world_times=spec.get("world_times"),
        seed_start=spec.get("seed_start", 0),
        validate=False,
    )
    assert len(runs) == len(spec["explorers"]) * len(spec["worlds"]) * spec["seeds"]
    labels = list(dict.fromkeys(run.explorer.label for run in runs))
    assert bench.sweep.check_groups(spec.get("groups", {}), labels) == spec.get("groups", {})
    for world, seconds in spec.get("world_times", {}).items():
        assert {r.max_sim_time_s for r in runs if r.world.label == world} == {float(seconds)}


def test_default_explorers_include_the_shipped_policy() -> None:
    # The README's default sweep compares the shipped PPO policy with the classic explorers;
    # the layout move once pointed the lookup at agents/bench/policies and dropped it silently.
    pytest.importorskip("stable_baselines3")
    from agents.bench.sweep import default_explorers
    from agents.ppo import DEFAULT_POLICY

    assert DEFAULT_POLICY.is_file()
    assert default_explorers()[-1] == "ppo"
