#!/usr/bin/env python3
"""Throughput of the Python package (issue 13's targets), in one run on this machine.

    pip install ./python pybullet
    python3 python/bench/bench_env.py [--seconds 3] [--json FILE]

Measures, each as the median of `--repeats` timed runs of `--seconds`:

- `NavEnv.step` on quadnav/Corridor-v0, action "rpm" (hover), from Python: env-steps/s (one
  env-step = one 48 Hz control period = five 240 Hz plant steps with the collision checks and the
  observation of the 4 nearest obstacles);
- `VecNavEnv` with 64 envs (same settings): env-steps/s over all envs;
- `Controller.step` on the figure-8 (MPC): call wall time minus the controller's own solve time
  (`solve_us`), µs, median over calls;
- a bare PyBullet loop doing what gym-pybullet-drones' CtrlAviary does at least per env-step
  (five times: four rotor forces, a yaw torque, `stepSimulation`; then the base state): an upper
  bound on CtrlAviary's env-steps/s (skipped without pybullet).
"""
import argparse
import json
import statistics
import time

import numpy as np

import quadnav
from quadnav.gym import NavEnv, VecNavEnv


def timed(fn, seconds, repeats):
    rates = []
    for _ in range(repeats):
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            n += fn()
        rates.append(n / (time.perf_counter() - t0))
    return statistics.median(rates), rates


def single_env(seconds, repeats):
    env = NavEnv("corridor", action="rpm")
    env.reset(seed=0)
    a = np.zeros(4, dtype=np.float32)

    def run():
        for _ in range(1000):
            _, _, te, tr, _ = env.step(a)
            if te or tr:
                env.reset()
        return 1000

    return timed(run, seconds, repeats)


def vec_env(seconds, repeats, n=64):
    env = VecNavEnv("corridor", num_envs=n, action="rpm", copy=False)
    env.reset(seed=0)
    a = np.zeros((n, 4), dtype=np.float32)

    def run():
        for _ in range(20):
            env.step(a)
        return 20 * n

    return timed(run, seconds, repeats)


def controller_overhead(calls=20000):
    scn = quadnav.load("figure8")
    ctrl = quadnav.Controller(scn, "mpc")
    pos, q, z = tuple(scn.start), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
    over = []
    for k in range(calls):
        t0 = time.perf_counter()
        ctrl.step(k / 240.0, pos, q, z, z)
        over.append(time.perf_counter() - t0 - ctrl.solve_us * 1e-6)
    over.sort()
    return over[len(over) // 2] * 1e6, over[int(0.99 * (len(over) - 1))] * 1e6


def bare_pybullet(seconds, repeats):
    try:
        import pybullet as p
    except ImportError:
        return None, []
    p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.8)
    p.setTimeStep(1 / 240)
    p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE))
    col = p.createCollisionShape(p.GEOM_CYLINDER, radius=0.06, height=0.025)
    drone = p.createMultiBody(0.027, col, basePosition=[0, 0, 1])
    f = 0.027 * 9.8 / 4

    def run():
        for _ in range(200):
            for _ in range(5):
                for k in range(4):
                    p.applyExternalForce(drone, -1, [0, 0, f], [0, 0, 0], p.LINK_FRAME)
                p.applyExternalTorque(drone, -1, [0, 0, 0], p.LINK_FRAME)
                p.stepSimulation()
            p.getBasePositionAndOrientation(drone)
            p.getBaseVelocity(drone)
            p.resetBasePositionAndOrientation(drone, [0, 0, 1], [0, 0, 0, 1])
        return 200

    out = timed(run, seconds, repeats)
    p.disconnect()
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json")
    args = ap.parse_args()
    single, single_runs = single_env(args.seconds, args.repeats)
    vec, vec_runs = vec_env(args.seconds, args.repeats)
    over_med, over_p99 = controller_overhead()
    bullet, bullet_runs = bare_pybullet(args.seconds, args.repeats)
    res = {
        "navenv_steps_per_s": single,
        "navenv_runs": single_runs,
        "vecnavenv64_env_steps_per_s": vec,
        "vecnavenv64_runs": vec_runs,
        "controller_overhead_median_us": over_med,
        "controller_overhead_p99_us": over_p99,
        "bare_pybullet_env_steps_per_s": bullet,
        "bare_pybullet_runs": bullet_runs,
    }
    print(f"NavEnv.step (corridor, rpm)      {single:12,.0f} env-steps/s   (target >= 50,000)")
    print(f"VecNavEnv 64 envs                {vec:12,.0f} env-steps/s   (target >= 500,000)")
    print(f"Controller.step overhead         median {over_med:.2f} us, p99 {over_p99:.2f} us   (target <= 5 us)")
    if bullet is not None:
        print(f"bare PyBullet (CtrlAviary bound) {bullet:12,.0f} env-steps/s   (NavEnv.step is {single / bullet:.1f}x faster)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(res, f, indent=2)


if __name__ == "__main__":
    main()
