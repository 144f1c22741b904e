"""The library from Python gives what the CLI gives: scenarios, plans, episodes, sweeps, errors."""
import csv
import json
import math

import numpy as np
import pytest

import quadnav
from conftest import run_cli


def test_a_scenario_loads_by_name_path_text_and_dict(root):
    by_name = quadnav.load("corridor")
    by_path = quadnav.Scenario.load(root / "scenarios" / "corridor.toml")
    assert by_name.name == by_path.name == "corridor"
    assert by_name.start == [0.5, 0.0, 0.5]
    text = (root / "scenarios" / "figure8.toml").read_text()
    from_text = quadnav.Scenario.from_toml(text, str(root / "scenarios" / "figure8.toml"))
    as_dict = from_text.to_dict()
    assert as_dict["name"] == "figure8"
    again = quadnav.Scenario.from_dict(as_dict)
    assert again.to_dict() == as_dict
    changed = quadnav.load("corridor", set={"planner.rrt.step": 0.5, "seed": 3})
    assert changed.seed == 3 and changed.to_dict()["planner"]["rrt"]["step"] == 0.5


def test_plan_returns_paths_as_arrays_from_start_to_goal():
    scn = quadnav.load("corridor")
    for planner in ["rrt", "rrt_connect", "astar"]:
        p = quadnav.plan(scn, planner=planner, seed=1)
        assert p["algorithm"] == planner
        for key in ["raw", "shortcut", "smoothed"]:
            a = p[key]
            assert isinstance(a, np.ndarray) and a.ndim == 2 and a.shape[1] == 3
            assert np.allclose(a[0], scn.start) and np.allclose(a[-1], scn.goal)
        assert p["length_m"] >= math.dist(scn.start, scn.goal) - 1e-9
        assert p["min_clearance_m"] > 0.0
    # Same seed, same plan.
    a, b = quadnav.plan(scn, seed=7), quadnav.plan(scn, seed=7)
    assert np.array_equal(a["smoothed"], b["smoothed"])


def test_run_episode_equals_quadnav_run(cli, tmp_path):
    ep = quadnav.run_episode("corridor")
    assert ep["outcome"]["kind"] == "reached_goal"
    traj = ep["trajectory"]
    n = len(traj["t"])
    assert traj["pos"].shape == (n, 3) and traj["rpm"].shape == (n, 4)
    # Handed over, not copied: NumPy does not own the memory, Rust's buffer (the base) does.
    for key in ["t", "pos"]:
        base = traj[key].base if key == "t" else traj[key].base.base
        assert not traj[key].flags["OWNDATA"] and not isinstance(base, np.ndarray), key
    run_cli(cli, "run", "scenarios/corridor.toml", "--out", str(tmp_path / "run"), "--force")
    cli_metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert ep["metrics"]["metrics"]["rmse_m"] == cli_metrics["metrics"]["rmse_m"]
    assert ep["metrics"]["outcome"] == cli_metrics["outcome"]
    with open(tmp_path / "run" / "trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == n
    last = rows[-1]
    assert abs(float(last["x"]) - traj["pos"][-1, 0]) < 1e-5


def test_sweep_equals_quadnav_sweep(cli, tmp_path):
    res = quadnav.sweep("corridor", seeds=3, threads=2)
    assert len(res["rows"]) == 3 and len(res["combinations"]) == 1
    run_cli(cli, "sweep", "scenarios/corridor.toml", "--seeds", "3", "--out", str(tmp_path / "sw"), "--force", "--quiet")
    with open(tmp_path / "sw" / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    for mine, theirs in zip(res["rows"], rows):
        assert mine["seed"] == int(theirs["seed"])
        assert mine["outcome"] == theirs["outcome"]
        assert f"{mine['rmse_m']:.5f}" == theirs["rmse_m"]
    summary = json.loads((tmp_path / "sw" / "summary.json").read_text())
    assert res["combinations"][0]["successes"] == summary["combinations"][0]["successes"]
    varied = quadnav.sweep("corridor", seeds=2, vary={"planner.algorithm": ["rrt", "rrt_connect"]})
    assert [c["params"] for c in varied["combinations"]] == [
        'planner.algorithm="rrt"',
        'planner.algorithm="rrt_connect"',
    ]


def test_bad_input_raises_the_clis_message(cli, root, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text((root / "scenarios" / "corridor.toml").read_text().replace("seed = 42", "seed = -1"))
    with pytest.raises(quadnav.QuadnavError) as e:
        quadnav.Scenario.load(bad)
    out = run_cli(cli, "check", str(bad), check=False)
    assert out.returncode == 2
    assert str(e.value) in out.stderr, (str(e.value), out.stderr)
    assert "bad.toml" in str(e.value) and "seed" in str(e.value)
    assert isinstance(e.value, ValueError)
    with pytest.raises(quadnav.QuadnavError, match="no shipped scenario"):
        quadnav.load("no_such_world")
    with pytest.raises(quadnav.QuadnavError, match="unknown planner"):
        quadnav.plan("corridor", planner="dijkstra")
    with pytest.raises(quadnav.QuadnavError, match="unknown controller"):
        quadnav.run_episode("corridor", controller="lqr")
    with pytest.raises(quadnav.QuadnavError, match="seeds"):
        quadnav.sweep("corridor", seeds=0)
    with pytest.raises(quadnav.QuadnavError):
        quadnav.Scenario.from_dict({"name": "x"})
