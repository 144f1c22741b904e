#!/usr/bin/env python3
"""Ray's throughput against the native sweep on this machine (issue 15's target: within 10 %).

    pip install ./python ray
    python3 python/bench/bench_ray.py [--seeds 500] [--shards 8] [--quadnav target/release/quadnav]

Times `quadnav sweep scenarios/corridor.toml --seeds N --threads 2` and `quadnav.ray.sweep` of
the same definition on a local Ray instance with 2 CPUs (`shards` tasks of one thread each,
Ray's start-up excluded, the merge included), and checks that both give the same summary.
"""
import argparse
import json
import subprocess
import tempfile
import time
from pathlib import Path

import ray

import quadnav.ray

ROOT = Path(__file__).resolve().parents[2]


def strip(summary):
    out = {k: v for k, v in summary.items() if k not in ("wall_time_s", "scenario", "out")}
    out["combinations"] = [{k: v for k, v in c.items() if k not in ("solve_median_ms", "solve_p99_max_ms")}
                           for c in summary["combinations"]]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=500)
    ap.add_argument("--shards", type=int, default=8)
    ap.add_argument("--quadnav", default=str(ROOT / "target" / "release" / "quadnav"))
    args = ap.parse_args()
    scenario = ROOT / "scenarios" / "corridor.toml"
    tmp = Path(tempfile.mkdtemp(prefix="quadnav-ray-"))
    t0 = time.perf_counter()
    subprocess.run([args.quadnav, "sweep", str(scenario), "--seeds", str(args.seeds), "--threads", "2", "--quiet",
                    "--out", str(tmp / "native")], check=True, capture_output=True)
    native = time.perf_counter() - t0
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    t0 = time.perf_counter()
    res = quadnav.ray.sweep(str(scenario), seeds=args.seeds, shards=args.shards, out=tmp / "ray")
    on_ray = time.perf_counter() - t0
    ray.shutdown()
    same = strip(res) == strip(json.loads((tmp / "native" / "summary.json").read_text()))
    print(f"{args.seeds} corridor episodes: native --threads 2 {native:.1f} s ({args.seeds / native:.2f} ep/s), "
          f"Ray 2 CPUs, {args.shards} shards {on_ray:.1f} s ({args.seeds / on_ray:.2f} ep/s): "
          f"Ray at {100 * native / on_ray:.0f} % of native; summaries equal: {same}")


if __name__ == "__main__":
    main()
