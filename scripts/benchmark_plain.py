#!/usr/bin/env python3
"""TowerSkel against the plain method, read -> DXF, side by side in one run.

    .venv/bin/python scripts/benchmark_plain.py --repeat 5            # 6.2 M-point default tower, 5 cm, t = 5
    .venv/bin/python scripts/benchmark_plain.py --points 2e5 --repeat 1   # a quick check on a small tower
    .venv/bin/python scripts/benchmark_plain.py --code /tmp/old_checkout  # TowerSkel from another source tree
    .venv/bin/python scripts/benchmark_plain.py --compare /tmp/old_checkout  # ... and this tree, side by side

The *plain method* is the pipeline done the straightforward way, with the
libraries a researcher would reach for:

1. read the binary PLY's vertex block with one structured ``np.fromfile``;
2. count the points per voxel with ``np.histogramdd`` over the dense grid
   (origin at the cloud's minimum corner, ``floor((max - min) / r) + 1``
   voxels per axis, the grid TowerSkel uses);
3. threshold: ``counts >= t``;
4. ``skimage.morphology.skeletonize`` (Lee's 3-D thinning) on the whole
   dense box;
5. ``skan.Skeleton`` + ``skan.summarize`` for the graph (branches between
   junction and end points);
6. one DXF ``LINE`` per branch, from its first to its last voxel centre in
   the cloud's coordinates, written with ezdxf.

It is compared with ``towerskel run CLOUD -r R -t T --no-plots`` (the raw
skeleton graph: DXF with nodes, beams and paths, the lattice text file and
the JSON report) and the same with ``--clean`` (also the clean lattice's DXF
and text file, and its quality check).  ``--no-plots``: the preview PNG is not
drawn.  The row *default* is what a new user types, ``towerskel run CLOUD --clean``:
automatic resolution and threshold, the clean lattice and the preview picture.  Both baselines of ``scripts/benchmark_pipeline.py`` are printed too:
**A** ``python -c "import numpy"`` and **B** ``np.fromfile`` + one
``np.bincount`` over the points (reading the file and one binning pass).

Every measurement is a fresh process timed from spawn to exit (``os.wait4``
gives its peak memory), and the kinds of process alternate repeat by repeat,
so that all of them see the same machine load.  One untimed round runs first:
it fills the bytecode cache (under ``--workdir``, so nothing is written into
the source tree) and numba's cache of skan's compiled functions, as an
installed program would have them; skan's functions that numba cannot cache
are compiled in every process, which is part of the plain method's cost.

The table gives min and median seconds, peak memory, and the ratio of the
plain method's median to each row's median; then each process's median CPU
seconds (user + system, all its threads) and the plain method's median CPU
seconds over it (on a loaded machine the wall-clock seconds grow with the
other jobs' share of the cores, the CPU seconds much less).  The default tower is generated
once and cached as a PLY under ``--workdir`` (the file
``scripts/benchmark_pipeline.py`` uses).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchmark_pipeline as bp  # noqa: E402  (make_cloud, _timed, _env, baseline_child)


def _timed(cmd: list[str], env: dict, cwd: str | None = None) -> tuple[float, float, str, float]:
    """(wall seconds, peak RSS MB, stdout, CPU seconds) of one child process, timed from spawn to exit:
    ``benchmark_pipeline._timed`` and the child's user + system seconds (``os.wait4``).  On a loaded machine
    the wall-clock seconds grow with the other jobs; the CPU seconds much less."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall, peak, out = bp._timed(cmd, env, cwd=cwd)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, peak, out, cpu


def plain_child(cloud_path: str, resolution: float, threshold: int, out_path: str) -> dict:
    """The plain method, in its own process; seconds per step and the sizes it saw."""
    t_start = time.perf_counter()
    import numpy as np
    import ezdxf
    import skan
    from skimage.morphology import skeletonize

    sec = {"imports": time.perf_counter() - t_start}

    t0 = time.perf_counter()
    types = {"double": "<f8", "float": "<f4", "uchar": "u1", "char": "i1", "ushort": "<u2", "short": "<i2",
             "uint": "<u4", "int": "<i4", "float32": "<f4", "float64": "<f8", "uint8": "u1", "int32": "<i4"}
    with open(cloud_path, "rb") as fh:
        if fh.readline().strip() != b"ply":
            raise SystemExit("the plain method reads binary little-endian PLY only")
        n, fields, in_vertex = 0, [], False
        while True:
            words = fh.readline().decode("ascii").split()
            if not words:
                continue
            if words[0] == "format" and words[1] != "binary_little_endian":
                raise SystemExit("the plain method reads binary little-endian PLY only")
            if words[0] == "element":
                in_vertex = words[1] == "vertex"
                if in_vertex:
                    n = int(words[2])
            elif words[0] == "property" and in_vertex:
                fields.append((words[2], types[words[1]]))
            elif words[0] == "end_header":
                break
        vertex = np.fromfile(fh, dtype=np.dtype(fields), count=n)
    xyz = np.column_stack([vertex["x"], vertex["y"], vertex["z"]]).astype(np.float64)
    sec["read"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    lo = xyz.min(axis=0)
    dims = np.floor((xyz.max(axis=0) - lo) / resolution).astype(np.int64) + 1
    counts, _ = np.histogramdd(xyz, bins=tuple(int(d) for d in dims),
                               range=[(lo[i], lo[i] + dims[i] * resolution) for i in range(3)])
    sec["count"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    kept = counts >= threshold
    sec["threshold"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    skel = skeletonize(kept)  # 3-D: Lee's thinning
    sec["skeletonize"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    graph = skan.Skeleton(skel, spacing=resolution)
    branches = skan.summarize(graph, separator="_")
    sec["graph"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    doc = ezdxf.new("R2010")
    msp = doc.modelspace()
    centre = lo + resolution / 2.0
    src = branches[[f"coord_src_{i}" for i in range(3)]].to_numpy() + centre
    dst = branches[[f"coord_dst_{i}" for i in range(3)]].to_numpy() + centre
    for a, b in zip(src.tolist(), dst.tolist()):
        msp.add_line(a, b, dxfattribs={"layer": "BEAMS"})
    doc.saveas(out_path)
    sec["dxf"] = time.perf_counter() - t0

    nodes = np.unique(np.r_[branches["node_id_src"].to_numpy(), branches["node_id_dst"].to_numpy()])
    return {"seconds": sec, "dims": "×".join(str(int(d)) for d in dims), "kept": int(kept.sum()),
            "skeleton_voxels": int(skel.sum()), "branches": int(len(branches)), "branch_nodes": int(len(nodes))}


def _towerskel_cmd(cloud: Path, r: float, t: int, out: str, clean: bool, default: bool = False) -> list[str]:
    if default:  # what a new user types: automatic parameters, the clean lattice, the preview picture
        return [sys.executable, "-m", "towerskel", "run", str(cloud), "--clean", "-o", out, "--force", "-q"]
    return [sys.executable, "-m", "towerskel", "run", str(cloud), "-r", f"{r:g}", "-t", str(t),
            "--no-plots", "-o", out, "--force", "-q"] + (["--clean"] if clean else [])


def _report(out: str) -> dict:
    (path,) = Path(out).glob("*_report.json")
    return json.loads(path.read_text())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cloud", help="binary PLY to use instead of the default tower")
    ap.add_argument("--points", type=float, default=6.2e6, help="points of the default tower (default 6.2e6)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-r", "--resolution", type=float, default=0.05)
    ap.add_argument("-t", "--threshold", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--workdir", "--cache", dest="workdir", default=tempfile.gettempdir(),
                    help="folder for the generated tower and the bytecode cache (kept between runs)")
    ap.add_argument("--code", help="run TowerSkel from the source tree in this folder (a folder holding a "
                                   "'towerskel' package), e.g. an older checkout")
    ap.add_argument("--compare", metavar="DIR", help="also time TowerSkel from this source tree (rows marked "
                                                    "'other'), e.g. a checkout from before a change")
    ap.add_argument("--no-warmup", action="store_true", help="skip the untimed first round")
    ap.add_argument("--json", help="also write the raw results here")
    ap.add_argument("--plain-child", nargs=4, help=argparse.SUPPRESS)
    ap.add_argument("--baseline-child", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.plain_child:
        path, r, t, out = args.plain_child
        print(json.dumps(plain_child(path, float(r), int(t), out)))
        return 0
    if args.baseline_child:
        print(json.dumps(bp.baseline_child(args.baseline_child[0], float(args.baseline_child[1]))))
        return 0

    workdir = Path(args.workdir)
    cloud = Path(args.cloud) if args.cloud else bp.make_cloud(workdir, int(args.points), args.seed)
    cloud = cloud.resolve()
    envs = {}
    for which, code in (("", args.code), ("other ", args.compare)):
        env = bp._env(code)
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(workdir / "towerskel_bench_pycache")
        envs[which] = env
    env = envs[""]
    r, t = args.resolution, args.threshold
    kinds = ("numpy", "unit", "plain", "raw", "clean", "default") + (("other raw", "other clean", "other default")
                                                                       if args.compare else ())
    walls = {k: [] for k in kinds}
    peaks = {k: [] for k in kinds}
    cpus = {k: [] for k in kinds}
    plain_runs, ts_runs, unit_runs = [], {k: [] for k in kinds if k.endswith(("raw", "clean", "default"))}, []
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as out:
        def one(kind: str) -> tuple[float, float, object, float]:
            if kind == "numpy":
                wall, peak, _, cpu = _timed([sys.executable, "-c", "import numpy"], env, cwd=out)
                return wall, peak, None, cpu
            if kind == "unit":
                wall, peak, text, cpu = _timed([sys.executable, __file__, "--baseline-child", str(cloud), str(r)],
                                               env, cwd=out)
                return wall, peak, json.loads(text.strip().splitlines()[-1]), cpu
            if kind == "plain":
                wall, peak, text, cpu = _timed([sys.executable, __file__, "--plain-child", str(cloud), str(r), str(t),
                                                os.path.join(out, "plain.dxf")], env, cwd=out)
                return wall, peak, json.loads(text.strip().splitlines()[-1]), cpu
            dest = os.path.join(out, kind.replace(" ", "_"))
            wall, peak, _, cpu = _timed(_towerskel_cmd(cloud, r, t, dest, kind.endswith("clean"),
                                                       kind.endswith("default")),
                                        envs["other " if kind.startswith("other") else ""], cwd=out)
            return wall, peak, _report(dest), cpu

        if not args.no_warmup:
            for kind in kinds:
                one(kind)
        for _ in range(args.repeat):
            for kind in kinds:
                wall, peak, info, cpu = one(kind)
                walls[kind].append(wall)
                peaks[kind].append(peak)
                cpus[kind].append(cpu)
                if kind == "plain":
                    plain_runs.append(info)
                elif kind == "unit":
                    unit_runs.append(info)
                elif kind in ts_runs:
                    ts_runs[kind].append(info)
    load1 = os.getloadavg()

    p0, c0 = plain_runs[0], ts_runs["clean"][0]
    print(f"\ncloud: {cloud} ({c0['points']:,} points), r = {r:g} m, t = {t}; {args.repeat} runs of each, every "
          f"one a fresh process timed from start to exit{'; TowerSkel from ' + args.code if args.code else ''}"
          f"{'; other: TowerSkel from ' + args.compare if args.compare else ''}")
    print(f"plain: grid {p0['dims']}, {p0['kept']:,} kept voxels, {p0['skeleton_voxels']:,} skeleton voxels, "
          f"{p0['branches']:,} branches between {p0['branch_nodes']:,} branch points")
    print(f"towerskel: grid {c0['voxels']['dims_text']}, {c0['filter']['kept_voxels']:,} kept voxels, "
          f"{c0['skeleton']['skeleton_voxels']:,} skeleton voxels, {c0['graph']['nodes']:,} nodes, "
          f"{c0['graph']['beams']:,} beams; clean lattice {c0['clean']['nodes']:,} joints, "
          f"{c0['clean']['beams']:,} members\n")
    plain_med = statistics.median(walls["plain"])
    rows = [("baseline A: python -c 'import numpy'", "numpy"),
            ("baseline B: np.fromfile + np.bincount", "unit"),
            ("plain method (numpy, skimage, skan, ezdxf)", "plain"),
            ("towerskel run --no-plots (raw graph)", "raw"),
            ("towerskel run --no-plots --clean", "clean"),
            ("towerskel run --clean (default: auto, preview)", "default")]
    if args.compare:
        rows += [("other: towerskel run --no-plots (raw graph)", "other raw"),
                 ("other: towerskel run --no-plots --clean", "other clean"),
                 ("other: towerskel run --clean (default)", "other default")]
    plain_cpu = statistics.median(cpus["plain"])
    print(f"  {'whole process, start to exit':<44} {'min s':>7} {'median s':>8} {'peak MB':>8} {'plain / row':>11}"
          f" {'CPU s':>7} {'plain CPU / row':>15}")
    for label, kind in rows:
        ratio = plain_med / statistics.median(walls[kind])
        cpu = statistics.median(cpus[kind])
        print(f"  {label:<44} {bp._fmt(walls[kind])} {max(peaks[kind]):8.0f} {ratio:10.2f}x {cpu:7.3f}"
              f" {plain_cpu / cpu:14.2f}x")
    print(f"\n  baseline B inside its process: np.fromfile {statistics.median(u['fromfile'] for u in unit_runs):.3f} s, "
          f"np.bincount {statistics.median(u['bincount'] for u in unit_runs):.3f} s (medians)")
    print("  plain method, median seconds per step: " + ", ".join(
        f"{k} {statistics.median(run['seconds'][k] for run in plain_runs):.3f}" for k in plain_runs[0]["seconds"]))
    for kind in ts_runs:
        timings = ts_runs[kind][0]["timings"]
        print(f"  towerskel {kind}, median seconds per stage: " + ", ".join(
            f"{k} {statistics.median(run['timings'][k] for run in ts_runs[kind]):.3f}" for k in timings))
    print(f"\nload average {load0[0]:.2f} before, {load1[0]:.2f} after; command: "
          f"{Path(sys.executable).name} {' '.join([Path(__file__).name] + (argv if argv is not None else sys.argv[1:]))}")
    if args.json:
        Path(args.json).write_text(json.dumps({"walls": walls, "peaks": peaks, "cpus": cpus, "plain": plain_runs,
                                               "towerskel": ts_runs}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
