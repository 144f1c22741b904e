#!/usr/bin/env python3
"""Fly quadnav's planner and controller inside PyBullet, in-process (the `quadnav` Python package).

The same PyBullet world, Crazyflie body and metrics as `pybullet_client.py`, but the rotor speeds
come from a function call, `quadnav.Controller.step(...)`, instead of `quadnav serve` over a pipe:

    pip install ./python pybullet
    python3 examples/python/pybullet_inprocess.py scenarios/corridor.toml
    python3 examples/python/pybullet_inprocess.py scenarios/figure8.toml --controller pid

It prints the metrics of `quadnav run` (SPEC §7) and the call overhead (the call's wall time minus
the controller's own solve time), and with `--json FILE` writes them to FILE.
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import quadnav  # noqa: E402
from pybullet_client import fly  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--controller", default="mpc")
    ap.add_argument("--json", help="write the metrics to this file")
    args = ap.parse_args()

    scenario = quadnav.load(args.scenario)
    world = json.loads(scenario.world_json())
    ctrl = quadnav.Controller(scenario, args.controller)

    def ask(req):
        ctrl.step(req["t"], req["pos"], req["quat"], req["vel"], req["ang_vel"])
        return ctrl.last_reply

    metrics = fly(world, ask, f"quadnav.Controller({args.controller!r}) in-process")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(metrics, f)


if __name__ == "__main__":
    main()
