#!/usr/bin/env python3
"""quadnav's planners against OMPL's C++ library on the same worlds, in one run.

For each scenario: exports the world with `quadnav world`, writes the static obstacles' boxes
inflated by the drone radius + planner.margin (what quadnav's planners check against), plans it
N times with OMPL's RRT, RRTConnect, PRM and RRTstar through the C++ driver (driver.cpp: exact
segment-vs-box motion checks, like quadnav's), then N times with `quadnav plan`, and prints one
Markdown table: success, median time to solution, median validity checks per solution, median
simplified/smoothed path length (up to the goal itself on both sides: OMPL's RRT and RRT* stop
within the goal threshold, and the driver adds the straight rest), and the time ratio OMPL / quadnav.

Noise: this machine is shared and its speed drifts over minutes, for both sides alike. With
`--repeat R` (default 3) every measurement (each side, planner and setting) is taken R times,
alternating the two sides, and the table shows the median over the R of each side's median time
(success: the least of the R; checks and length: the median). For the "best" rows each repeat
visits every candidate step in turn, so a slow stretch cannot take all R of one step.

Settings: "matched" gives both sides the scenario's own step, goal bias and goal tolerance (and
RRT* the scenario's iteration budget on both sides: it refines until then);
"best" gives each side the fastest of a few extension steps (the scenario's, 1 m, and OMPL's
default range, 20 % of the bounds' largest extent).

Needs OMPL's C++ library (Debian: apt-get install -y libompl-dev), g++, and a release build of
quadnav (cargo build --release). Run from the repository root:
    python3 bench/ompl/run.py [--runs 50] [--repeat 3] [--planners rrt,rrt_connect] [SCENARIO ...]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DRIVER_SRC = os.path.join(ROOT, "bench", "ompl", "driver.cpp")
DRIVER = os.path.join(ROOT, "target", "ompl-driver")
DEFAULT_SCENARIOS = ["corridor", "partition_narrow", "cluttered", "forest", "warehouse"]
PLANNERS = ["rrt", "rrt_connect", "prm", "rrt_star"]


def build_driver():
    if os.path.exists(DRIVER) and os.path.getmtime(DRIVER) >= os.path.getmtime(DRIVER_SRC):
        return
    os.makedirs(os.path.dirname(DRIVER), exist_ok=True)
    cmd = ["g++", "-O2", "-std=c++17", "-I/usr/include/ompl-1.5", "-I/usr/include/eigen3",
           DRIVER_SRC, "-lompl", "-o", DRIVER]
    subprocess.run(cmd, check=True)


def planner_settings(scn):
    p = scn.get("planner", {})
    get = lambda table, key, default: p.get(table, {}).get(key, default)
    return {
        "margin": p.get("margin", 0.1),
        "rrt": (get("rrt", "step", 0.3), get("rrt", "goal_bias", 0.1), get("rrt", "goal_tolerance", 0.3)),
        "rrt_connect": (get("rrt_connect", "step", 0.3), 0.0, 1e-6),
        "rrt_star": (get("rrt_star", "step", 0.5), get("rrt_star", "goal_bias", 0.05),
                     get("rrt_star", "goal_tolerance", 0.3)),
        "prm": (0.0, 0.0, 1e-6),
        "rrt_star_iterations": get("rrt_star", "iterations", 3000),
    }


def export_world(quadnav, path, tmp):
    world = json.loads(subprocess.run([quadnav, "world", path], check=True, capture_output=True,
                                      text=True).stdout)
    with open(path, "rb") as f:
        scn = tomllib.load(f)
    s = planner_settings(scn)
    inflate = world["vehicle"]["collision_radius"] + s["margin"]
    boxes = [o["aabb_t0"] for o in world["obstacles"] if not o["moving"]]
    pb = world["planning_bounds"]
    out = os.path.join(tmp, os.path.basename(path) + ".world")
    with open(out, "w") as f:
        f.write("bounds %s %s\n" % (" ".join(map(str, pb["min"])), " ".join(map(str, pb["max"]))))
        f.write("start %s\n" % " ".join(map(str, world["start"])))
        f.write("goal %s\n" % " ".join(map(str, world["goal"])))
        f.write("boxes %d\n" % len(boxes))
        for b in boxes:
            lo = [v - inflate for v in b["min"]]
            hi = [v + inflate for v in b["max"]]
            f.write("%s %s\n" % (" ".join(map(repr, lo)), " ".join(map(repr, hi))))
    extent = max(pb["max"][k] - pb["min"][k] for k in range(3))
    return out, s, len(boxes), extent


def ompl(world, planner, runs, step, bias, tol, iterations=0, seed=1):
    lines = subprocess.run([DRIVER, world, planner, str(runs), str(seed), str(step), str(bias),
                            str(tol), "10", str(iterations)], check=True, capture_output=True,
                           text=True).stdout
    rows = [list(map(float, l.split())) for l in lines.strip().splitlines()]
    ok = [r for r in rows if r[0] == 1]
    med = lambda i: statistics.median(r[i] for r in ok) if ok else float("nan")
    return {
        "success": len(ok), "runs": len(rows), "time_ms": med(1),
        "checks": statistics.median(r[2] + r[3] for r in ok) if ok else float("nan"),
        "length": med(5),
    }


def quadnav_plan(quadnav, path, planners, runs, tmp, sets=()):
    out = os.path.join(tmp, "plan-" + os.path.basename(path))
    cmd = [quadnav, "plan", path, "--planner", ",".join(planners), "--runs", str(runs), "--out",
           out, "--force"]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    with open(os.path.join(out, "planners.json")) as f:
        rows = json.load(f)
    return {r["planner"]: {"success": r["successes"], "runs": r["runs"],
                           "time_ms": r["time_median_ms"], "checks": r["validity_checks_median"],
                           "length": r["smoothed_length_m"]} for r in rows}


def combine(results):
    """One row from repeated measurements of the same thing (see the module's "Noise")."""
    out = dict(results[0])
    out["success"] = min(r["success"] for r in results)
    for key in ("time_ms", "checks", "length"):
        out[key] = statistics.median(r[key] for r in results)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", default=DEFAULT_SCENARIOS)
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--repeat", type=int, default=3, help="measurements per row (median taken)")
    ap.add_argument("--quadnav", default=os.path.join(ROOT, "target", "release", "quadnav"))
    ap.add_argument("--planners", default=",".join(PLANNERS),
                    help="comma separated, of " + ", ".join(PLANNERS))
    args = ap.parse_args()
    planners = list(dict.fromkeys(p.strip() for p in args.planners.split(",") if p.strip()))
    unknown = [p for p in planners if p not in PLANNERS]
    if unknown:
        ap.error(f"--planners: unknown {', '.join(unknown)}; choose from {', '.join(PLANNERS)}")
    if not planners:
        ap.error(f"--planners: none given; choose from {', '.join(PLANNERS)}")
    build_driver()
    print("| scenario | boxes | planner | setting | side | success | time median [ms] | checks / solution | length [m] | OMPL ÷ quadnav time |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.scenarios:
            path = name if name.endswith(".toml") else os.path.join(ROOT, "scenarios", name + ".toml")
            world, s, nboxes, extent = export_world(args.quadnav, path, tmp)
            rep = max(1, args.repeat)
            # quadnav plans all the planners in one process; OMPL one planner per process.
            qs = []
            os_ = {planner: [] for planner in planners}
            for _ in range(rep):
                qs.append(quadnav_plan(args.quadnav, path, planners, args.runs, tmp))
                for planner in planners:
                    step, bias, tol = s[planner]
                    iters = s["rrt_star_iterations"] if planner == "rrt_star" else 0
                    os_[planner].append(ompl(world, planner, args.runs, step, bias, tol, iters))
            for planner in planners:
                step, bias, tol = s[planner]
                o = combine(os_[planner])
                q = combine([qq[planner] for qq in qs])
                rows = [("own settings" if planner == "prm" else "matched", o, q)]
                if planner in ("rrt", "rrt_connect"):
                    steps = sorted({step, 1.0, round(0.2 * extent, 3)})
                    # Each repeat visits every step in turn, so a slow stretch of the host lands
                    # on all steps alike instead of on all repeats of one (which once made a
                    # slower step look fastest).
                    o_r = {st: [] for st in steps}
                    q_r = {st: [] for st in steps}
                    for _ in range(rep):
                        for st in steps:
                            o_r[st].append(ompl(world, planner, args.runs, st, bias, tol))
                            q_r[st].append(quadnav_plan(args.quadnav, path, [planner], args.runs, tmp,
                                                        [f"planner.{planner}.step={st}"])[planner])
                    ompl_at = {st: combine(o_r[st]) | {"step": st} for st in steps}
                    quad_at = {st: combine(q_r[st]) | {"step": st} for st in steps}
                    pick = lambda r: (-r["success"], r["time_ms"])
                    rows.append(("best", min(ompl_at.values(), key=pick), min(quad_at.values(), key=pick)))
                for setting, orow, qrow in rows:
                    ratio = orow["time_ms"] / qrow["time_ms"] if qrow["time_ms"] > 0 else float("nan")
                    for side, r in (("OMPL", orow), ("quadnav", qrow)):
                        label = setting + (f" (step {r['step']} m)" if "step" in r else "")
                        print(f"| {name} | {nboxes} | {planner} | {label} | {side} | {r['success']}/{r['runs']} "
                              f"| {r['time_ms']:.4g} | {r['checks']:.0f} | {r['length']:.2f} | "
                              f"{f'{ratio:.1f}×' if side == 'quadnav' else ''} |")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
