#!/usr/bin/env python3
"""Reading point clouds: seconds of ``read_cloud`` per format, this source tree against another, in one run.

    .venv/bin/python scripts/benchmark_read.py --repeat 5                         # 1 M points, every format
    .venv/bin/python scripts/benchmark_read.py --compare /tmp/old --repeat 5      # ... and another tree beside it
    .venv/bin/python scripts/benchmark_read.py --points 2e5 --formats ply laz     # a quick look

One cloud (the default tower's points, ``--points``, in national-grid coordinates) is written once in
every format ``read_cloud`` reads -- binary and ascii PLY, LAS, LAZ, XYZ, CSV with a header, PTS with a
count line, NPY -- under ``--workdir``.  Each measurement is a fresh process that imports TowerSkel and
times ``read_cloud(path)`` alone (perf_counter around the call: no start-up, no imports), and, with
``--stream``, ``StreamedCloud.open(path)`` (the first pass of a cloud read in blocks); the readers'
modules are imported lazily inside the call, from bytecode cached by an untimed first round (under
``--workdir``, nothing is written into the source trees), as an installed program has it.  With
``--compare DIR`` (a folder holding a ``towerskel`` package, e.g. ``git archive`` of an older commit)
the two trees run in turn, format by format and repeat by repeat, so both see the same machine load;
the ratio is this tree's median over the other's.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, sys, time
from towerskel.core.io import read_cloud
from towerskel.core.stream import StreamedCloud
path, mode = sys.argv[1], sys.argv[2]
t = time.perf_counter()
n = len(read_cloud(path)) if mode == "whole" else StreamedCloud.open(path).n_points
print(json.dumps({"seconds": time.perf_counter() - t, "points": n}))
"""

FORMATS = ("ply", "ascii.ply", "las", "laz", "xyz", "csv", "pts", "npy")


def make_files(workdir: Path, n: int, formats) -> dict:
    """The default tower's points written once per format (cached under ``workdir``)."""
    import numpy as np

    from towerskel.core.cloud import PointCloud
    from towerskel.core.io import write_ply
    from towerskel.core.io.las_write import write_las
    from towerskel.core.synthetic.files import default_tower

    out = {f: workdir / f"read_{n}.{f}" for f in formats}
    if all(p.exists() for p in out.values()):
        return out
    cloud, _ = default_tower(n_points=n, seed=3)
    g = cloud.global_xyz() + np.array([155_000.0, 463_000.0, 2.0])
    gc = PointCloud.from_global(g)
    for f, p in out.items():
        if f == "ply":
            write_ply(p, gc)
        elif f == "ascii.ply":
            write_ply(p, gc, binary=False)
        elif f in ("las", "laz"):
            write_las(p, gc)
        elif f == "xyz":
            np.savetxt(p, g, fmt="%.4f")
        elif f == "csv":
            np.savetxt(p, g, fmt="%.4f", delimiter=",", header="x,y,z", comments="")
        elif f == "pts":
            np.savetxt(p, g, fmt="%.4f", header=str(len(g)), comments="")
        elif f == "npy":
            np.save(p, g)
    return out


def _child(path: Path, mode: str, code: str | None, cache: str) -> float:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = os.path.join(cache, "other" if code else "this")  # bytecode cached, as installed
    if code:
        env["PYTHONPATH"] = code + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    done = subprocess.run([sys.executable, "-c", CHILD, str(path), mode], capture_output=True, text=True, env=env,
                          cwd=tempfile.gettempdir())
    if done.returncode:
        sys.stderr.write(done.stderr)
        raise SystemExit(f"benchmark child failed on {path} ({mode})")
    return float(json.loads(done.stdout.strip().splitlines()[-1])["seconds"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=float, default=1e6)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--formats", nargs="+", default=list(FORMATS), choices=FORMATS)
    ap.add_argument("--stream", action="store_true", help="also time the first pass of a cloud read in blocks")
    ap.add_argument("--compare", metavar="DIR", help="also time the towerskel package in DIR, in turn with this tree")
    ap.add_argument("--workdir", default=tempfile.gettempdir(), help="where the clouds are written (cached)")
    args = ap.parse_args(argv)

    files = make_files(Path(args.workdir), int(args.points), args.formats)
    cache = os.path.join(args.workdir, "benchmark_read_pycache")
    modes = ["whole"] + (["stream"] if args.stream else [])
    trees = [("this", None)] + ([("other", args.compare)] if args.compare else [])
    rows = []
    for f in args.formats:
        for mode in modes:
            if mode == "stream" and f == "ascii.ply":
                continue  # read whole, not in blocks
            times = {name: [] for name, _ in trees}
            for name, code in trees:  # untimed: fills the bytecode cache (outside the source trees)
                _child(files[f], mode, code, cache)
            for _ in range(args.repeat):
                for name, code in trees:
                    times[name].append(_child(files[f], mode, code, cache))
            rows.append((f, mode, {k: statistics.median(v) for k, v in times.items()},
                         {k: min(v) for k, v in times.items()}))
    print(f"read_cloud, {int(args.points):,} points, median of {args.repeat} fresh processes"
          + (f"; other: {args.compare}" if args.compare else ""))
    head = f"{'format':<10} {'read':<6} {'this s':>8} {'(min)':>8}"
    if args.compare:
        head += f" {'other s':>8} {'(min)':>8} {'this/other':>10}"
    print(head)
    print("-" * len(head))
    for f, mode, med, low in rows:
        line = f"{f:<10} {mode:<6} {med['this']:>8.3f} {low['this']:>8.3f}"
        if args.compare:
            line += f" {med['other']:>8.3f} {low['other']:>8.3f} {med['this'] / med['other']:>10.2f}"
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
