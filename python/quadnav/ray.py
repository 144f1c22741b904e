"""Sharded sweeps on Ray: each shard is a Ray task calling the Rust sweep in-process; the driver
gathers the shards' files and merges them exactly (``quadnav sweep-merge``'s checks and outputs).

    import ray, quadnav.ray
    ray.init()                      # a laptop; ray.init(address="auto") on a cluster
    res = quadnav.ray.sweep("scenarios/corridor.toml", seeds=10000, shards=8, out="runs/big")
    res["combinations"]             # summary.json's summaries, equal to a single machine's

The scenario file (and the URDF/vehicle files it names) must be readable at the same path on
every worker (a shared file system or the same clone everywhere); the shards' rows travel back to
the driver as task results, so workers need no shared output folder. Every worker must run the
same build of the package: the merge refuses shards whose manifests name different binaries.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Sequence, Union

from . import _quadnav, _vary_items, scenario_path
from ._quadnav import QuadnavError

__all__ = ["sweep"]


def sweep(
    scenario: Union[str, "os.PathLike[str]"],
    seeds: int,
    vary: Union[None, Mapping[str, Sequence[Any]], Sequence[str]] = None,
    shards: Optional[int] = None,
    controller: str = "mpc",
    out: Union[str, "os.PathLike[str]", None] = None,
    threads_per_shard: int = 1,
    force: bool = False,
    address: Optional[str] = None,
) -> Dict[str, Any]:
    """Runs the sweep (``quadnav sweep SCENARIO --seeds SEEDS --vary …``) as ``shards`` Ray tasks
    of ``threads_per_shard`` CPUs each (default: one shard per CPU of the cluster), writes the
    shard folders under ``OUT/shards/`` and their merge into ``OUT/merged/`` (default ``OUT``:
    ``runs/<scenario>-ray``), and returns ``summary.json``'s content plus ``out`` (the merged
    folder). Calls ``ray.init(address=address)`` if Ray is not initialised yet."""
    import ray

    if not ray.is_initialized():
        ray.init(address=address)
    path = str(scenario_path(scenario).resolve())
    items = _vary_items(vary)
    if shards is None:
        shards = max(1, int(ray.cluster_resources().get("CPU", 1)) // max(1, threads_per_shard))
    if shards < 1:
        raise QuadnavError(f"shards must be at least 1, got {shards}")
    out_dir = Path(out) if out is not None else Path("runs") / f"{Path(path).stem}-ray"
    shard_root = out_dir / "shards"
    merged = out_dir / "merged"
    for d in (shard_root, merged):
        if d.exists() and any(d.iterdir()) and not force:
            raise QuadnavError(f"{d} exists and is not empty; pass force=True to overwrite it")

    @ray.remote(num_cpus=threads_per_shard)
    def run_shard(index: int):
        from quadnav import _quadnav as q

        return q.sweep_shard(path, seeds, index, shards, items, controller, threads_per_shard)

    pending = {run_shard.remote(i): i for i in range(shards)}
    dirs = []
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        for ref in done:
            i = pending.pop(ref)
            manifest, rows, episodes = ray.get(ref)
            d = shard_root / f"shard-{i:05d}"
            d.mkdir(parents=True, exist_ok=True)
            (d / "rows.csv").write_text(rows)
            (d / "episodes.csv").write_text(episodes)
            (d / "manifest.json").write_text(manifest)  # last, as the CLI does
            dirs.append(str(d))
            print(f"quadnav.ray: shard {i}/{shards} done ({shards - len(pending)}/{shards})", flush=True)
    summary = json.loads(_quadnav.sweep_merge(sorted(dirs), str(merged), True))
    summary["out"] = str(merged)
    return summary
