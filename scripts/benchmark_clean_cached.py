#!/usr/bin/env python3
"""The clean stage alone on the cached clouds of ``benchmark_auto.py``, scored against the truth.

    .venv/bin/python scripts/benchmark_clean_cached.py tall-slender:blur:1 random:generator:5 --out after.json
    PYTHONPATH=/tmp/before .venv/bin/python scripts/benchmark_clean_cached.py ... --out before.json   # other code

Each case is ``preset:noise:seed`` (the cloud of ``benchmark_auto.py``'s cache, generated there when
missing; ``random`` is a random tower per seed).  The raw graph of the automatic path (resolution and
threshold chosen by the pipeline) is made once and kept in ``--raw`` (a pickle per case), so two
versions of the cleaning are compared on the same raw graphs; the clean lattice is written to the
text format and read back, and scored at 5 cm as ``towerskel score`` does.  ``--kw`` passes
CleanParams fields as JSON; given more than once, each set is run on the same raw graph, one row each
(e.g. ``--kw '{"fit_cell": 0}' --kw '{}'``: the fits point by point beside the default cells), and a
summary per variant follows (mean and worst of each score, total clean seconds).
"""
import argparse, json, os, pickle, subprocess, sys, tempfile, time
from dataclasses import replace
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchmark_auto as ba
import towerskel
from towerskel.core.io import read_cloud
from towerskel.core.pipeline import PipelineParams, run_pipeline
from towerskel.core.clean import CleanParams, clean_lattice
from towerskel.core.export.text_format import read_lattice_text, write_lattice_text
from towerskel.core.score import score_lattice

ap = argparse.ArgumentParser()
ap.add_argument("cases", nargs="+")  # preset:noise:seed
ap.add_argument("--out")
ap.add_argument("--raw", default="/tmp/towerskel-bench/raw-graphs")
ap.add_argument("--points", type=int, default=2000000)
ap.add_argument("--kw", action="append", help="CleanParams fields as JSON (repeatable)")
a = ap.parse_args()
print("code", towerskel.__file__, file=sys.stderr)
os.makedirs(a.raw, exist_ok=True)
rows = []
SCORES = ("recall", "precision", "joints_found", "joint_rmse", "pieces_per_member", "class_accuracy")
for case in a.cases:
    preset, noise, seed = case.split(":")
    folder = ba.make_cloud(Path("/tmp/towerskel-bench"), preset, noise, a.points, int(seed))
    cloud = read_cloud(str(folder / "tower.ply"))
    rp = Path(a.raw) / f"{preset}-{noise}-{a.points}-{seed}.pkl"
    if rp.exists():
        raw, r, t = pickle.loads(rp.read_bytes())
    else:
        res = run_pipeline(cloud, PipelineParams(resolution=None, threshold=None, clean=False))
        raw, r, t = res.lattice, res.params.resolution, res.params.threshold
        rp.write_bytes(pickle.dumps((raw, r, t)))
    truth = read_lattice_text(folder / "tower_truth.txt")
    for kw in (a.kw or ["{}"]):
        t0 = time.perf_counter()
        lat = clean_lattice(raw, cloud, CleanParams(resolution=r, **json.loads(kw)))
        dt = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as tmp:
            write_lattice_text(lat, Path(tmp) / "c.txt")
            lat2 = read_lattice_text(Path(tmp) / "c.txt")
        s = score_lattice(truth, lat2, tolerance=0.05)
        row = {"case": case, "kw": kw, "r": r, "t": t, "clean_s": round(dt, 3), "stats": lat.meta.get("clean_stats")}
        row.update({k: s.get(k) for k in SCORES})
        rows.append(row)
        print(f"{case:28s} {kw:22s} r {r:.3f} t {t}  rec {100*row['recall']:.1f} prec {100*row['precision']:.1f} "
              f"joints {100*row['joints_found']:.1f} rmse {100*row['joint_rmse']:.2f} pcs {row['pieces_per_member']:.2f} "
              f"class {100*row['class_accuracy']:.1f}  ({dt:.2f}s)", flush=True)
if len(a.kw or []) > 1:
    print("\nper variant over the cases: mean (worst) of each score, total clean seconds")
    for kw in a.kw:
        rs = [x for x in rows if x["kw"] == kw]
        cells = []
        for k in SCORES:
            v = [x[k] for x in rs if x[k] is not None]
            worst = max(v) if k in ("joint_rmse", "pieces_per_member") else min(v)
            f = 100 if k not in ("pieces_per_member",) else 1
            cells.append(f"{k} {f * sum(v) / len(v):.2f} ({f * worst:.2f})")
        print(f"  {kw:22s} " + ", ".join(cells) + f"; clean {sum(x['clean_s'] for x in rs):.2f} s")
if a.out:
    Path(a.out).write_text(json.dumps(rows, indent=1))
