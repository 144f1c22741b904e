"""The in-process controller is `quadnav serve` without the pipe: same replies, same errors."""
import json
import math
import subprocess
import sys

import pytest

import quadnav
from conftest import ROOT


def requests(n=60):
    """A drone hovering at the corridor's start while the clock runs, then drifting."""
    out = []
    for k in range(n):
        t = k / 240.0
        out.append({"t": t, "pos": [0.5 + 0.001 * k, 0.0, 0.5], "quat": [0.0, 0.0, 0.0, 1.0],
                    "vel": [0.24, 0.0, 0.0], "ang_vel": [0.0, 0.0, 0.01]})
    return out


def test_the_in_process_controller_replies_as_serve_does(cli):
    reqs = requests()
    server = subprocess.run([cli, "serve", "scenarios/corridor.toml"], input="".join(json.dumps(r) + "\n" for r in reqs),
                            capture_output=True, text=True, check=True, cwd=ROOT)
    replies = [json.loads(line) for line in server.stdout.splitlines()]
    ctrl = quadnav.Controller(quadnav.load("corridor"), "mpc")
    assert ctrl.last_reply is None
    for req, theirs in zip(reqs, replies):
        rpm = ctrl.step(req["t"], req["pos"], req["quat"], req["vel"], req["ang_vel"])
        mine = ctrl.last_reply
        assert list(rpm) == theirs["rpm"] == mine["rpm"]
        for key in ["cmd", "status", "ref_pos", "ref_vel", "reference", "obstacles"]:
            assert mine.get(key) == theirs.get(key), key
    assert "planned with" in ctrl.log


def test_targets_and_observations_switch_the_session_with_a_warning():
    ctrl = quadnav.Controller(quadnav.load("corridor"))
    ctrl.step(0.0, [0.5, 0, 0.5], [0, 0, 0, 1], [0, 0, 0], [0, 0, 0])
    assert {o["name"] for o in ctrl.last_reply["obstacles"]} == {"student_1", "student_2"}
    with pytest.warns(UserWarning, match="client's target"):
        ctrl.step(1 / 240, [0.5, 0, 0.5], [0, 0, 0, 1], [0, 0, 0], [0, 0, 0], target_pos=[1.0, 0.0, 0.5])
    assert ctrl.last_reply["reference"] == "client"
    assert ctrl.last_reply["ref_pos"] == [1.0, 0.0, 0.5]
    with pytest.warns(UserWarning, match="client's observations"):
        ctrl.step(2 / 240, [0.5, 0, 0.5], [0, 0, 0, 1], [0, 0, 0], [0, 0, 0],
                  obstacles=[{"name": "student_1", "pos": [3.5, 0.0, 0.9]}])
    assert "obstacles" not in ctrl.last_reply


def test_bad_requests_raise_serves_messages_and_change_nothing():
    ctrl = quadnav.Controller(quadnav.load("figure8"), "pid")
    good = ctrl.step(0.0, [0, 0, 1], [0, 0, 0, 1], [0, 0, 0], [0, 0, 0])
    assert all(math.isfinite(r) and r > 0 for r in good)
    with pytest.raises(quadnav.QuadnavError, match="`quat` has zero norm"):
        ctrl.step(1 / 240, [0, 0, 1], [0, 0, 0, 0], [0, 0, 0], [0, 0, 0])
    with pytest.raises(quadnav.QuadnavError, match="`pos` must be finite"):
        ctrl.step(1 / 240, [0, float("nan"), 1], [0, 0, 0, 1], [0, 0, 0], [0, 0, 0])
    with pytest.raises(quadnav.QuadnavError, match="not a moving"):
        ctrl.step(1 / 240, [0, 0, 1], [0, 0, 0, 1], [0, 0, 0], [0, 0, 0], obstacles=[{"name": "nobody", "pos": [0, 0, 0]}])
    with pytest.raises((TypeError, ValueError)):
        ctrl.step(1 / 240, [0, 0], [0, 0, 0, 1], [0, 0, 0], [0, 0, 0])
    assert ctrl.last_reply["status"] != "error"
    with pytest.raises(quadnav.QuadnavError, match="attitude-substeps"):
        quadnav.Controller(quadnav.load("figure8"), "mpc", attitude_substeps=0)
    with pytest.raises(quadnav.QuadnavError, match="unknown controller"):
        quadnav.Controller(quadnav.load("figure8"), "lqr")


def test_pybullet_flies_the_corridor_in_process_like_quadnav_run(tmp_path):
    pytest.importorskip("pybullet")
    out = tmp_path / "m.json"
    subprocess.run([sys.executable, str(ROOT / "examples" / "python" / "pybullet_inprocess.py"), "scenarios/corridor.toml",
                    "--json", str(out)], check=True, cwd=ROOT, capture_output=True, text=True)
    m = json.loads(out.read_text())
    run = quadnav.run_episode("corridor")
    assert m["outcome"].startswith("reached goal")
    assert m["collisions"] == 0
    # PyBullet's own integrator and damping: within a few millimetres of quadnav run's RMSE.
    assert abs(m["rmse_m"] - run["metrics"]["metrics"]["rmse_m"]) < 0.003, (m, run["metrics"]["metrics"]["rmse_m"])


def test_every_entry_point_takes_what_load_takes(tmp_path):
    # A path, a shipped name and a dict give the controller of the loaded scenario.
    path = str(ROOT / "scenarios" / "figure8.toml")
    state = dict(t=0.0, pos=[0.0, 0.0, 1.0], quat_xyzw=[0.0, 0.0, 0.0, 1.0], vel=[0.0, 0.0, 0.0],
                 ang_vel=[0.0, 0.0, 0.0])
    loaded = quadnav.Controller(quadnav.load("figure8"), "mpc").step(**state)
    for given in (path, "figure8", quadnav.load("figure8").to_dict()):
        assert quadnav.Controller(given, "mpc").step(**state) == loaded
    with pytest.raises(quadnav.QuadnavError, match="no such scenario"):
        quadnav.Controller(str(tmp_path / "missing.toml"))


def test_the_submodules_are_reachable_after_a_plain_import():
    code = "import quadnav; print(quadnav.gym.NavEnv.__name__, quadnav.ray.sweep.__name__)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["NavEnv", "sweep"]
    with pytest.raises(AttributeError):
        quadnav.not_a_submodule
