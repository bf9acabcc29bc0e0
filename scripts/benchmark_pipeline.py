#!/usr/bin/env python3
"""Benchmark the pipeline from reading the cloud file to the DXF written.

    .venv/bin/python scripts/benchmark_pipeline.py                 # 6.2 M-point default tower, r = 5 and 10 cm
    .venv/bin/python scripts/benchmark_pipeline.py --points 2e6 --repeat 5 --resolutions 0.05
    .venv/bin/python scripts/benchmark_pipeline.py --cloud my_tower.laz --threshold 3

The default tower is generated once (``towerskel.core.synthetic``) and cached
as a binary PLY under ``--cache`` (default: the system temp folder).  Every
run happens in a fresh child process so that its peak memory (``ru_maxrss``)
is its own; each resolution runs ``--repeat`` times and the table shows, per
stage, the fastest and the median seconds and the peak resident memory
reached by the end of that stage.  The threshold defaults to the automatic
rule (a tenth of the mean points per occupied voxel, at least 1).

The machine is shared and noisy: compare runs made together, quote the
command and the figures, and prefer the minimum over repeats.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STAGES = ("read", "voxelize", "filter", "skeletonize", "graph", "export")


def _peak_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux


def child(cloud_path: str, resolution: float, threshold: str, min_branch: int, out_dir: str) -> dict:
    """One timed run (in its own process)."""
    t_import = time.perf_counter()
    from towerskel.core.io import read_cloud
    from towerskel.core.pipeline import graph_from_skeleton
    from towerskel.core.skeleton import skeletonize_voxels
    from towerskel.core.voxels import voxelize

    try:
        from towerskel.core.export.dxf import write_dxf
    except ImportError:  # the exporter is not there yet
        write_dxf = None
    import skimage.morphology  # noqa: F401  (import cost reported separately)

    imports = time.perf_counter() - t_import
    sec, mem = {}, {}

    def stage(name, fn, *a):
        t0 = time.perf_counter()
        out = fn(*a)
        sec[name] = time.perf_counter() - t0
        mem[name] = _peak_mb()
        return out

    cloud = stage("read", read_cloud, cloud_path)
    grid = stage("voxelize", voxelize, cloud.xyz, resolution)
    mean = grid.n_points / max(grid.n_active, 1)
    t = max(1, round(mean / 10.0)) if threshold == "auto" else int(threshold)
    filtered = stage("filter", grid.filter, t)
    skel = stage("skeletonize", skeletonize_voxels, filtered)
    meta = {"resolution": resolution, "threshold": t, "min_branch_length": min_branch}
    _, lat = stage("graph", graph_from_skeleton, grid, skel, min_branch, cloud.offset, meta)
    if write_dxf is not None:
        stage("export", write_dxf, lat, Path(out_dir) / f"bench_{resolution:g}.dxf")
    return {"seconds": sec, "peak_mb": mem, "imports": imports, "points": len(cloud), "threshold": t,
            "dims": grid.stats()["dims_text"], "active": grid.n_active, "kept": filtered.n_kept,
            "skeleton_voxels": skel.n_voxels, "nodes": lat.n_nodes, "beams": lat.n_edges,
            "restored": skel.restored_pieces, "grafted": skel.grafted_branches}


def make_cloud(cache: Path, n_points: int, seed: int) -> Path:
    path = cache / f"towerskel_bench_tower_{n_points}_s{seed}.ply"
    if path.exists():
        return path
    cache.mkdir(parents=True, exist_ok=True)
    print(f"generating the default tower ({n_points:,} points, seed {seed}) -> {path}", flush=True)
    from towerskel.core.io import write_ply
    from towerskel.core.synthetic import default_tower

    cloud, _ = default_tower(n_points=n_points, seed=seed)
    tmp = path.with_suffix(".part.ply")
    write_ply(tmp, cloud)
    os.replace(tmp, path)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cloud", help="cloud file to use instead of the default tower")
    ap.add_argument("--points", type=float, default=6.2e6, help="points of the default tower (default 6.2e6)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resolutions", type=float, nargs="+", default=[0.05, 0.10])
    ap.add_argument("--threshold", default="auto", help="points per voxel, or 'auto' (a tenth of the mean)")
    ap.add_argument("--min-branch", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cache", default=tempfile.gettempdir())
    ap.add_argument("--json", help="also write the raw results here")
    ap.add_argument("--child", nargs=5, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.child:
        path, r, t, mb, out = args.child
        print(json.dumps(child(path, float(r), t, int(mb), out)))
        return 0

    cloud = Path(args.cloud) if args.cloud else make_cloud(Path(args.cache), int(args.points), args.seed)
    results = {}
    with tempfile.TemporaryDirectory() as out:
        for r in args.resolutions:
            runs = []
            for _ in range(args.repeat):
                cmd = [sys.executable, __file__, "--child", str(cloud), str(r), str(args.threshold),
                       str(args.min_branch), out]
                p = subprocess.run(cmd, capture_output=True, text=True)
                if p.returncode:
                    sys.stderr.write(p.stderr)
                    return 1
                runs.append(json.loads(p.stdout.strip().splitlines()[-1]))
            results[r] = runs
    print(f"\ncloud: {cloud}  ({runs[0]['points']:,} points); {args.repeat} runs per resolution, "
          f"each in a fresh process; load average {os.getloadavg()[0]:.2f}")
    for r, runs in results.items():
        info = runs[0]
        print(f"\nr = {r:g} m, threshold {info['threshold']}: grid {info['dims']}, {info['active']:,} active voxels, "
              f"{info['kept']:,} kept, {info['skeleton_voxels']:,} skeleton voxels, {info['nodes']:,} nodes, "
              f"{info['beams']:,} beams (pieces restored {info['restored']}, branches grafted {info['grafted']})")
        print(f"  {'stage':<12} {'min s':>7} {'median s':>9} {'peak RSS MB':>12}")
        totals = []
        for st in STAGES:
            vals = [run["seconds"][st] for run in runs if st in run["seconds"]]
            if not vals:
                print(f"  {st:<12} {'(no DXF writer yet)':>30}")
                continue
            peak = max(run["peak_mb"][st] for run in runs)
            print(f"  {st:<12} {min(vals):7.3f} {statistics.median(vals):9.3f} {peak:12.0f}")
        totals = [sum(run["seconds"].values()) for run in runs]
        print(f"  {'total':<12} {min(totals):7.3f} {statistics.median(totals):9.3f} "
              f"{max(max(run['peak_mb'].values()) for run in runs):12.0f}")
        print(f"  (imports, not in the total: {min(run['imports'] for run in runs):.3f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps({str(k): v for k, v in results.items()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
