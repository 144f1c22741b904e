#!/usr/bin/env python3
"""Merge of 10⁶ synthetic episode rows (issue 15's target: ≤ 10 s, ≤ 200 MB).

    python3 bench/sweep_merge/synthetic.py [--rows 1000000] [--shards 8] [--quadnav target/release/quadnav]

Runs one real one-episode shard to get a manifest of this binary, writes `--shards` shard folders
whose rows.csv hold `--rows` synthetic episodes in total (one combination; outcomes, RMSEs and
clearances drawn from a fixed-seed generator), then times `quadnav sweep-merge` under
`/usr/bin/time -v` and prints its wall time and peak memory.
"""
import argparse
import json
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--shards", type=int, default=8)
    ap.add_argument("--quadnav", default=str(ROOT / "target" / "release" / "quadnav"))
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="quadnav-merge-"))
    scenario = ROOT / "scenarios" / "figure8.toml"
    subprocess.run([args.quadnav, "sweep", str(scenario), "--seeds", "1", "--quiet", "--out", str(tmp / "template")],
                   check=True, capture_output=True)
    template = json.loads((tmp / "template" / "manifest.json").read_text())
    columns = (tmp / "template" / "rows.csv").read_text().splitlines()[0]
    n, k = args.rows, args.shards
    rng = random.Random(7)
    t0 = time.perf_counter()
    for i in range(k):
        start, end = i * n // k, (i + 1) * n // k
        d = tmp / f"shard-{i}"
        d.mkdir()
        with open(d / "rows.csv", "w") as f:
            f.write(columns + "\n")
            for e in range(start, end):
                ok = rng.random() < 0.97
                outcome = "completed" if ok else "collision"
                rmse = rng.lognormvariate(-4.0, 0.3)
                clear = rng.uniform(0.02, 0.5)
                f.write(f'0,"",{e},{rng.getrandbits(63)},{outcome},"",{rmse},{0 if ok else 1},{clear},NaN,'
                        f'{rng.uniform(0.05, 0.2)},{rng.uniform(0.2, 2.0)},{rng.uniform(1, 5)},0,0,8,12,NaN,'
                        f'{rng.uniform(0.5, 3)},{"" if ok else "student_1"},{"" if ok else "drone"},NaN,0,0,0,NaN,NaN\n')
        m = dict(template, seeds=n, combinations=[["", None]], shard={"index": i, "count": k},
                 episodes=[start, end], total_episodes=n, wall_time_s=0.0)
        (d / "manifest.json").write_text(json.dumps(m, indent=2) + "\n")
    print(f"wrote {n} rows in {k} shards in {time.perf_counter() - t0:.1f} s ({tmp})")
    cmd = ["/usr/bin/time", "-v", args.quadnav, "sweep-merge", *[str(tmp / f"shard-{i}") for i in range(k)],
           "--out", str(tmp / "merged")]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        sys.exit(res.stderr)
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", res.stderr).group(1))
    merged_rows = sum(1 for _ in open(tmp / "merged" / "episodes.csv")) - 1
    print(f"sweep-merge of {merged_rows} rows: {wall:.2f} s wall, peak memory {rss / 1024:.0f} MB "
          f"(targets: <= 10 s, <= 200 MB)")
    if not args.keep:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
