#!/usr/bin/env python3
"""Benchmark the pipeline from reading the cloud file to the DXF written.

    .venv/bin/python scripts/benchmark_pipeline.py --repeat 5       # 6.2 M-point default tower, r = 5 and 10 cm
    .venv/bin/python scripts/benchmark_pipeline.py --points 2e6 --repeat 3 --resolutions 0.05
    .venv/bin/python scripts/benchmark_pipeline.py --cloud my_tower.laz --threshold 3
    .venv/bin/python scripts/benchmark_pipeline.py --code /tmp/old_checkout   # time another source tree

The default tower is generated once (``towerskel.core.synthetic``) and cached
as a binary PLY under ``--workdir`` (default: the system temp folder).

Every measurement runs in a fresh process, and the kinds of process are
interleaved repeat by repeat, so that all of them see the same machine load:

* a *stage run* imports what ``towerskel run`` imports (its own row), then
  times read, voxelize, filter, skeletonize, graph and DXF export, and
  reports its peak resident memory;
* the *end-to-end run* is the command a user types,
  ``python -m towerskel run CLOUD -r R -t T`` (DXF, text and JSON written),
  timed from process start to exit by this script (``os.wait4`` gives its
  own peak memory);
* two *baselines*: ``python -c "import numpy"`` (interpreter and numpy
  start-up), and a numpy work unit on the same file: ``np.fromfile`` of its
  vertex block plus one ``np.bincount`` over a per-point index (for a file
  that is not binary PLY: its bytes, read and counted the same way).

The table shows the minimum and median seconds over ``--repeat`` runs and,
per row, the ratio of its median to the median of a baseline (imports and
the end-to-end run to the numpy start-up, the stages to the work unit).  On
a shared, noisy machine the ratios move much less than the seconds: quote
both, with the command and the load average printed at the end.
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
    from towerskel.core.budget import own_peak_mb

    return own_peak_mb()


def child(cloud_path: str, resolution: float, threshold: str, min_branch: int, out_dir: str) -> dict:
    """One timed stage run (in its own process)."""
    t_import = time.perf_counter()
    from towerskel.core.export.dxf import write_dxf
    from towerskel.core.export.text_format import write_lattice_text  # noqa: F401  (towerskel run imports it)
    from towerskel.core.io import read_cloud
    from towerskel.core.pipeline import graph_from_skeleton
    from towerskel.core.skeleton import skeletonize_voxels
    from towerskel.core.voxels import voxelize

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
    stage("export", write_dxf, lat, Path(out_dir) / f"bench_{resolution:g}.dxf")
    return {"seconds": sec, "peak_mb": mem, "imports": imports, "points": len(cloud), "threshold": t,
            "dims": grid.stats()["dims_text"], "active": grid.n_active, "kept": filtered.n_kept,
            "skeleton_voxels": skel.n_voxels, "nodes": lat.n_nodes, "beams": lat.n_edges,
            "restored": skel.restored_pieces, "grafted": skel.grafted_branches}


def baseline_child(cloud_path: str, resolution: float) -> dict:
    """The numpy work unit: read the vertex block with np.fromfile, one bincount over the points."""
    import numpy as np

    with open(cloud_path, "rb") as fh:
        head = fh.read(1 << 16)
    at = head.find(b"end_header")
    t0 = time.perf_counter()
    if head.startswith(b"ply") and at >= 0 and b"binary_little_endian" in head[:at]:
        start = head.index(b"\n", at) + 1
        data = np.fromfile(cloud_path, dtype=np.uint8, offset=start)
        xyz = data[: len(data) // 24 * 24].view(np.float64).reshape(-1, 3)  # as if double x y z only
    else:  # another format: the file's bytes as the work (same size, same read)
        xyz = np.fromfile(cloud_path, dtype=np.uint8).astype(np.float64).reshape(-1, 1)
    t1 = time.perf_counter()
    z = xyz[:, -1]
    z = np.nan_to_num(z, nan=0.0, posinf=0.0, neginf=0.0)
    idx = (np.clip((z - z.min()) / resolution, 0, 4095)).astype(np.int32) * 4096 \
        + (np.arange(len(z), dtype=np.int32) & 4095)
    t2 = time.perf_counter()
    counts = np.bincount(idx)
    t3 = time.perf_counter()
    return {"fromfile": t1 - t0, "bincount": t3 - t2, "unit": (t1 - t0) + (t3 - t2), "bins": len(counts)}


def make_cloud(workdir: Path, n_points: int, seed: int) -> Path:
    path = workdir / f"towerskel_bench_tower_{n_points}_s{seed}.ply"
    if path.exists():
        return path
    workdir.mkdir(parents=True, exist_ok=True)
    print(f"generating the default tower ({n_points:,} points, seed {seed}) -> {path}", flush=True)
    from towerskel.core.io import write_ply
    from towerskel.core.synthetic import default_tower

    cloud, _ = default_tower(n_points=n_points, seed=seed)
    tmp = path.with_suffix(".part.ply")
    write_ply(tmp, cloud)
    os.replace(tmp, path)
    return path


def _env(code: str | None) -> dict:
    env = dict(os.environ)
    if code:
        env["PYTHONPATH"] = code + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _timed(cmd: list[str], env: dict, cwd: str | None = None) -> tuple[float, float, str]:
    """(wall seconds, peak RSS MB, stdout) of one child process, timed from spawn to exit.

    ``os.wait4`` reaps the child and gives its own peak memory.
    """
    with tempfile.TemporaryFile() as fout, tempfile.TemporaryFile() as ferr:
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=fout, stderr=ferr, env=env, cwd=cwd)
        _, status, usage = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        fout.seek(0)
        ferr.seek(0)
        out, err = fout.read().decode(errors="replace"), ferr.read().decode(errors="replace")
    if p.returncode:
        sys.stderr.write(err)
        raise SystemExit(f"benchmark child failed: {' '.join(cmd)}")
    return wall, usage.ru_maxrss / 1024.0, out


def _run_e2e(cloud: Path, r: float, t: int, out: str, env: dict, cwd: str) -> tuple[float, float]:
    """Wall seconds and peak MB of ``python -m towerskel run`` in a fresh process."""
    cmd = [sys.executable, "-m", "towerskel", "run", str(cloud), "-r", f"{r:g}", "-t", str(t),
           "-o", out, "--force", "-q"]
    wall, peak, _ = _timed(cmd, env, cwd)
    return wall, peak


def _fmt(vals: list[float]) -> str:
    return f"{min(vals):7.3f} {statistics.median(vals):8.3f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cloud", help="cloud file to use instead of the default tower")
    ap.add_argument("--points", type=float, default=6.2e6, help="points of the default tower (default 6.2e6)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resolutions", type=float, nargs="+", default=[0.05, 0.10])
    ap.add_argument("--threshold", default="auto", help="points per voxel, or 'auto' (a tenth of the mean)")
    ap.add_argument("--min-branch", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--workdir", "--cache", dest="workdir", default=tempfile.gettempdir(),
                    help="folder for the generated tower (kept between runs)")
    ap.add_argument("--code", help="time the towerskel source tree in this folder instead (a folder holding "
                                   "a 'towerskel' package), e.g. an older checkout, for before/after tables")
    ap.add_argument("--no-e2e", action="store_true", help="skip the end-to-end 'towerskel run' rows")
    ap.add_argument("--json", help="also write the raw results here")
    ap.add_argument("--child", nargs=5, help=argparse.SUPPRESS)
    ap.add_argument("--baseline-child", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.child:
        path, r, t, mb, out = args.child
        print(json.dumps(child(path, float(r), t, int(mb), out)))
        return 0
    if args.baseline_child:
        print(json.dumps(baseline_child(args.baseline_child[0], float(args.baseline_child[1]))))
        return 0

    cloud = Path(args.cloud) if args.cloud else make_cloud(Path(args.workdir), int(args.points), args.seed)
    cloud = cloud.resolve()
    env = _env(args.code)
    load0 = os.getloadavg()
    results: dict = {}
    with tempfile.TemporaryDirectory() as out:
        for r in args.resolutions:
            runs, e2e, numpy_start, units = [], [], [], []
            for i in range(args.repeat):
                wall, _, _ = _timed([sys.executable, "-c", "import numpy"], env, cwd=out)
                numpy_start.append(wall)
                _, _, text = _timed([sys.executable, __file__, "--baseline-child", str(cloud), str(r)], env, cwd=out)
                units.append(json.loads(text.strip().splitlines()[-1]))
                wall, peak, text = _timed([sys.executable, __file__, "--child", str(cloud), str(r),
                                           str(args.threshold), str(args.min_branch), out], env, cwd=out)
                run = json.loads(text.strip().splitlines()[-1])
                run["process_wall"], run["process_peak_mb"] = wall, peak
                runs.append(run)
                if not args.no_e2e:
                    e2e.append(_run_e2e(cloud, r, run["threshold"], os.path.join(out, "e2e"), env, out))
            results[r] = {"runs": runs, "e2e": e2e, "numpy_start": numpy_start, "units": units}
    load1 = os.getloadavg()

    print(f"\ncloud: {cloud}  ({runs[0]['points']:,} points); {args.repeat} runs per resolution, "
          f"each in a fresh process{'; code from ' + args.code if args.code else ''}")
    for r, res in results.items():
        runs, e2e = res["runs"], res["e2e"]
        start_med = statistics.median(res["numpy_start"])
        unit_med = statistics.median(u["unit"] for u in res["units"])
        info = runs[0]
        print(f"\nr = {r:g} m, threshold {info['threshold']}: grid {info['dims']}, {info['active']:,} active voxels, "
              f"{info['kept']:,} kept, {info['skeleton_voxels']:,} skeleton voxels, {info['nodes']:,} nodes, "
              f"{info['beams']:,} beams (pieces restored {info['restored']}, branches grafted {info['grafted']})")
        print(f"  {'':<34} {'min s':>7} {'median s':>8} {'ratio':>7} {'peak MB':>8}")
        numpy_vals = res["numpy_start"]
        unit_vals = [u["unit"] for u in res["units"]]
        print(f"  {'baseline A: python -c import numpy':<34} {_fmt(numpy_vals)} {1.0:7.2f} {'':>8}")
        print(f"  {'baseline B: np.fromfile + bincount':<34} {_fmt(unit_vals)} {1.0:7.2f} {'':>8}")
        imports = [run["imports"] for run in runs]
        print(f"  {'imports (towerskel run modules)':<34} {_fmt(imports)} {statistics.median(imports) / start_med:7.2f}A")
        totals = []
        for st in STAGES:
            vals = [run["seconds"][st] for run in runs]
            peak = max(run["peak_mb"][st] for run in runs)
            print(f"  {st:<34} {_fmt(vals)} {statistics.median(vals) / unit_med:7.2f}B {peak:8.0f}")
        totals = [sum(run["seconds"].values()) for run in runs]
        peak = max(max(run["peak_mb"].values()) for run in runs)
        print(f"  {'total: read -> DXF written':<34} {_fmt(totals)} {statistics.median(totals) / unit_med:7.2f}B "
              f"{peak:8.0f}")
        with_imports = [s + run["imports"] for s, run in zip(totals, runs)]
        print(f"  {'total + imports':<34} {_fmt(with_imports)} {'':>8} {'':>8}")
        walls = [run["process_wall"] for run in runs]
        print(f"  {'stage-run process, start to exit':<34} {_fmt(walls)} {statistics.median(walls) / start_med:7.2f}A "
              f"{max(run['process_peak_mb'] for run in runs):8.0f}")
        if e2e:
            vals = [w for w, _ in e2e]
            print(f"  {'towerskel run (DXF+txt+JSON), wall':<34} {_fmt(vals)} "
                  f"{statistics.median(vals) / start_med:7.2f}A {max(p for _, p in e2e):8.0f}")
        print("  ratio: median / median of baseline A (start-up rows) or B (work rows)")
    print(f"\nload average {load0[0]:.2f} before, {load1[0]:.2f} after; command: "
          f"{Path(sys.executable).name} {' '.join([Path(__file__).name] + (argv if argv is not None else sys.argv[1:]))}")
    if args.json:
        Path(args.json).write_text(json.dumps({str(k): v for k, v in results.items()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
