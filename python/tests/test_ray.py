"""quadnav.ray on a local Ray instance with 2 CPUs: the merged sweep equals the single-machine
`quadnav sweep` of the same definition (timing fields aside)."""
import csv
import json

import pytest

from conftest import run_cli

ray = pytest.importorskip("ray")

TIMING_COLUMNS = {"solve_median_ms", "solve_p99_ms", "solve_max_ms", "plan_ms"}


def episodes(folder):
    with open(folder / "episodes.csv") as f:
        return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in csv.DictReader(f)]


def summary(folder):
    d = json.loads((folder / "summary.json").read_text())
    d.pop("wall_time_s")
    d.pop("scenario")
    for c in d["combinations"]:
        c.pop("solve_median_ms")
        c.pop("solve_p99_max_ms")
    return d


def test_a_ray_sweep_merges_into_the_single_machine_sweep(cli, tmp_path):
    import quadnav.ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        res = quadnav.ray.sweep("corridor", seeds=3, vary={"planner.rrt.step": [0.3, 0.6]}, shards=3,
                                out=tmp_path / "ray")
    finally:
        ray.shutdown()
    run_cli(cli, "sweep", "scenarios/corridor.toml", "--seeds", "3", "--vary", "planner.rrt.step=0.3,0.6",
            "--out", str(tmp_path / "single"), "--quiet", "--force")
    merged = tmp_path / "ray" / "merged"
    assert res["out"] == str(merged)
    assert episodes(merged) == episodes(tmp_path / "single")
    assert summary(merged) == summary(tmp_path / "single")
    assert [c["episodes"] for c in res["combinations"]] == [3, 3]
    manifests = [json.loads(p.read_text()) for p in sorted((tmp_path / "ray" / "shards").glob("*/manifest.json"))]
    assert [m["shard"]["index"] for m in manifests] == [0, 1, 2]
    assert len({m["binary_blake3"] for m in manifests}) == 1
