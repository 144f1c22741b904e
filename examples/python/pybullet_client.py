#!/usr/bin/env python3
"""Fly quadnav's planner and controller inside PyBullet, through `quadnav serve`.

A standalone PyBullet script (pip install pybullet numpy): it builds the scenario's world from
`quadnav world --json`, makes a Crazyflie body with the SPEC §3 constants, applies the four rotor
forces and the yaw torque at 240 Hz, and asks `quadnav serve` for the rotor speeds every step over
JSON Lines. It prints the same metrics as `quadnav run` (SPEC §7), plus the protocol round trip.

    cargo build --release
    python3 examples/python/pybullet_client.py scenarios/figure8.toml
    python3 examples/python/pybullet_client.py scenarios/corridor.toml --controller mpc

PyBullet keeps its default damping on (as gym-pybullet-drones does); compare with
`quadnav run` on a scenario with `sim.pybullet_damping = true` for like-for-like numbers.
"""
import argparse
import json
import math
import subprocess
import sys
import time

import pybullet as p

DT = 1.0 / 240.0
CTRL_EVERY = 5  # metrics at 48 Hz, as quadnav run records them


def motion_position(m, t):
    """Centre of a moving obstacle at time t, by the motion laws of `quadnav world --json`."""
    if m["type"] == "fixed":
        return m["position"]
    if m["type"] == "ping_pong":
        a, b = m["from"], m["to"]
        length = math.dist(a, b)
        if length == 0.0:
            return a
        u = (m["s0"] + m["speed"] * t) % (2.0 * length)
        f = u / length if u <= length else 2.0 - u / length
        return [a[i] + (b[i] - a[i]) * f for i in range(3)]
    pts = m["points"]  # loop
    segs = [(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
    s = (m["s0"] + m["speed"] * t) % sum(math.dist(a, b) for a, b in segs)
    for a, b in segs:
        length = math.dist(a, b)
        if s <= length and length > 0.0:
            return [a[i] + (b[i] - a[i]) * s / length for i in range(3)]
        s -= length
    return pts[0]


def build_world(world):
    bodies = {}
    if world["ground"]:
        bodies["ground"] = p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE))
    for o in world["obstacles"]:
        shape = o["shape"]
        if shape["type"] == "box":
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[s / 2 for s in shape["size"]])
        elif shape["type"] == "cylinder":
            col = p.createCollisionShape(p.GEOM_CYLINDER, radius=shape["radius"], height=shape["height"])
        else:
            col = p.createCollisionShape(p.GEOM_SPHERE, radius=shape["radius"])
        orn = p.getQuaternionFromEuler(o["rpy"])
        bodies[o["name"]] = p.createMultiBody(0, col, basePosition=motion_position(o["motion"], 0.0), baseOrientation=orn)
    return bodies


def build_drone(v, start):
    col = p.createCollisionShape(p.GEOM_CYLINDER, radius=v["collision_radius"], height=v["collision_height"])
    drone = p.createMultiBody(v["mass"], col, basePosition=start)
    p.changeDynamics(drone, -1, localInertiaDiagonal=v["inertia"])
    return drone


def fly(world, ask, how):
    """Flies the drone of `world` (`quadnav world --json`) in PyBullet for its mission, asking
    `ask(request) -> reply` (serve's JSON objects as dicts) for the rotor speeds every 240 Hz step;
    prints quadnav run's metrics and returns them."""
    v, mission, ref = world["vehicle"], world["mission"], world["reference"]
    figure8 = ref["type"] == "figure8"
    start = [ref["center"][0], ref["center"][1], ref["height"]] if figure8 else mission["start"]
    window = (ref["hover_time"], ref["hover_time"] + ref["flight_time"]) if figure8 else (0.0, math.inf)
    t_end = min(mission["time_limit"], window[1]) if figure8 else mission["time_limit"]

    p.connect(p.DIRECT)
    p.setGravity(0, 0, -world["gravity"])
    p.setTimeStep(DT)
    bodies = build_world(world)
    moving = [o for o in world["obstacles"] if o["moving"]]
    drone = build_drone(v, start)
    rotors = [(sx * v["rotor_xy"], sy * v["rotor_xy"]) for sx, sy in [(1, -1), (-1, -1), (-1, 1), (1, 1)]]
    yaw_sign = [-1, 1, -1, 1]  # SPEC §3: tau_z = km (-rpm0^2 + rpm1^2 - rpm2^2 + rpm3^2)

    err2, effort, smooth, prev_cmd, n_ctrl, e_max = 0.0, 0.0, 0.0, None, 0, 0.0
    solves, rtts, collisions, min_clear, outcome = [], [], [], math.inf, "time limit"
    step, t = 0, 0.0
    while t <= t_end + 1e-9:
        pos, orn = p.getBasePositionAndOrientation(drone)
        vel, ang = p.getBaseVelocity(drone)
        req = {"t": t, "pos": pos, "quat": orn, "vel": vel, "ang_vel": ang}
        t0 = time.perf_counter()
        reply = ask(req)
        rtts.append(time.perf_counter() - t0)
        if "error" in reply:
            sys.exit(f"quadnav: {reply['error']}")
        if reply["status"] != "attitude":
            solves.append(reply["solve_us"])
        rtts[-1] -= reply["solve_us"] * 1e-6  # overhead only
        if step % CTRL_EVERY == 0 and window[0] - 1e-9 <= t <= window[1] + 1e-9:
            e = math.dist(reply["ref_pos"], pos)
            err2, e_max, n_ctrl = err2 + e * e, max(e_max, e), n_ctrl + 1
            effort += sum(r * r for r in reply["rpm"])
            cmd = (reply["cmd"]["roll"], reply["cmd"]["pitch"])
            if prev_cmd is not None:
                smooth += abs(cmd[0] - prev_cmd[0]) + abs(cmd[1] - prev_cmd[1])
            prev_cmd = cmd
            for name, body in bodies.items():
                for c in p.getClosestPoints(drone, body, 1.0):
                    min_clear = min(min_clear, c[8])
        if not figure8 and math.dist(pos, mission["goal"]) < mission["goal_tolerance"] \
                and math.hypot(*vel) < mission["goal_speed"]:
            outcome = f"reached goal at t = {t:.2f} s"
            break
        # Rotor forces along body z at the rotor positions, yaw reaction torque: all in the world frame.
        rot = p.getMatrixFromQuaternion(orn)
        zb = (rot[2], rot[5], rot[8])
        for i, (rx, ry) in enumerate(rotors):
            f = v["kf"] * reply["rpm"][i] ** 2
            at = [pos[k] + rot[3 * k] * rx + rot[3 * k + 1] * ry for k in range(3)]
            p.applyExternalForce(drone, -1, [f * zb[0], f * zb[1], f * zb[2]], at, p.WORLD_FRAME)
        tz = v["km"] * sum(s * r * r for s, r in zip(yaw_sign, reply["rpm"]))
        p.applyExternalTorque(drone, -1, [tz * zb[0], tz * zb[1], tz * zb[2]], p.WORLD_FRAME)
        for o in moving:
            p.resetBasePositionAndOrientation(bodies[o["name"]], motion_position(o["motion"], t + DT),
                                              p.getQuaternionFromEuler(o["rpy"]))
        p.stepSimulation()
        step, t = step + 1, (step + 1) * DT
        hit = [n for n, b in bodies.items() if p.getContactPoints(drone, b)]
        near_pad = any(math.dist(pos[:2], q[:2]) < mission["takeoff_zone_radius"] for q in (mission["start"], mission["goal"]))
        hit = [n for n in hit if not (n == "ground" and near_pad)]
        if hit:
            collisions.append((t, hit[0]))
            outcome = f"collision with `{hit[0]}` at t = {t:.2f} s"
            break
    p.disconnect()
    if figure8 and not collisions:
        outcome = f"completed at t = {min(t, t_end):.2f} s"
    solves.sort()
    rtts.sort()
    mse = err2 / max(n_ctrl, 1)
    rmse = math.sqrt(mse)
    print(f"scenario   {world['scenario']} in PyBullet {p.getAPIVersion()} via {how}")
    print(f"outcome    {outcome}")
    print(f"tracking RMSE          {rmse:12.4f} m   (MSE {mse:.3g} m², max {e_max:.3f} m)")
    print(f"control effort         {effort:12.3e} RPM²")
    print(f"smoothness roll/pitch  {smooth / (2 * max(n_ctrl - 1, 1)):12.5f} rad")
    if solves:
        print(f"solve time [ms]        mean {sum(solves) / len(solves) / 1e3:.3f}  median {solves[len(solves) // 2] / 1e3:.3f}  "
              f"p99 {solves[int(0.99 * (len(solves) - 1))] / 1e3:.3f}  max {solves[-1] / 1e3:.3f}  ({len(solves)} calls)")
    print(f"collisions             {len(collisions):12d}")
    print(f"min clearance          {min_clear:12.3f} m")
    print(f"call overhead          median {rtts[len(rtts) // 2] * 1e6:.1f} µs, p99 {rtts[int(0.99 * (len(rtts) - 1))] * 1e6:.1f} µs per request "
          f"(solve time excluded; {len(rtts)} requests)")
    return {"outcome": outcome, "rmse_m": rmse, "collisions": len(collisions), "min_clearance_m": min_clear,
            "overhead_median_us": rtts[len(rtts) // 2] * 1e6}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--controller", default="mpc")
    ap.add_argument("--quadnav", default="target/release/quadnav", help="path of the quadnav binary")
    args = ap.parse_args()

    world = json.loads(subprocess.run([args.quadnav, "world", args.scenario, "--json"], check=True,
                                      capture_output=True, text=True).stdout)
    server = subprocess.Popen([args.quadnav, "serve", args.scenario, "--controller", args.controller],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)

    def ask(req):
        server.stdin.write(json.dumps(req) + "\n")
        return json.loads(server.stdout.readline())

    fly(world, ask, f"quadnav serve --controller {args.controller} (JSON Lines over pipes)")
    server.stdin.close()
    server.wait()


if __name__ == "__main__":
    main()
