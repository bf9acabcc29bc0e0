#!/usr/bin/env python3
"""Joint positions of the clean lattice: X crossings and the other joints, per tower, noise and seed.

    .venv/bin/python scripts/benchmark_joints.py                       # the default grid at 2 M points
    .venv/bin/python scripts/benchmark_joints.py --cases default:0 xtower:3:drone random:5 --points 1e6
    .venv/bin/python scripts/benchmark_joints.py --code before=/tmp/before after=/tmp/after --save ab.json

A case is ``TOWER:SEED`` or ``TOWER:SEED:NOISE``.  TOWER is a preset, ``random`` (``--random-tower``),
``xtower`` (``--x-tower``: X bracing in tapered faces with the crossings of real towers) or
``blurred`` (the default tower under the ``blur`` noise, kept for older runs); NOISE is one of
``generator`` (the preset's own, the default), ``drone``, ``blur``, ``hostile`` (those of
``scripts/benchmark_auto.py``).  Any other case is a folder holding ``tower.ply``,
``tower_truth.txt`` and ``out/tower_lattice.txt`` (a raw graph made before).

A *crossing* is a truth node where the diagonals of an X panel cross: four or more diagonal
members (a redundant member through it is one more) and no leg; the *other* joints are the
remaining truth nodes where three or more structural members meet.  For each, the error is the
distance to the nearest node of the clean lattice ("X 5cm" and "oth 5cm" are the shares within
5 cm); recall, precision, joints found, joint RMSE, pieces per member and class accuracy are
``towerskel score`` at 5 cm; "clean s" is the cleaning's seconds, "peak MB" the peak of the
memory it allocates (tracemalloc, a second run of it; the JSON also holds the process's peak
RSS, the cloud read included).

Each case is generated once (``towerskel generate``) and its raw skeleton graph made once
(``towerskel run``, parameters chosen from the cloud) into ``--cache``; only the cleaning runs
each time.  With ``--code NAME=DIR ...`` every case is cleaned by each version of the code in
turn (``DIR`` holds a ``towerskel`` package, e.g. a copy made with ``git archive``; ``.`` is the
installed one), each in a fresh process, one case after the other: versions compared in the same
run, on the same raw graphs, under the same load.  ``--save`` writes the figures as JSON;
``--compare`` prints an earlier run's (``--save``) beside these.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

#: X-braced presets and random towers (seeds 5, 6, 8, 10, 13: square and triangular, angle and box members), a
#: K-braced one, the blurred default tower and towers with X bracing in tapered faces and real crossings
CASES = ["default:0", "default:1", "tall-slender:0", "tall-slender:1", "k-brace:0", "triangular:0", "case-study:0",
         "case-study:1", "random:4", "random:5", "random:6", "random:8", "random:10", "random:13", "blurred:0",
         "blurred:1", "bolted-x:0", "xtower:0", "xtower:1", "xtower:2", "xtower:3"]
#: the cloud options of each noise kind (those of scripts/benchmark_auto.py)
NOISE = {
    "generator": [],
    "drone": ["--noise", "0.012", "--blobs", "0.12", "--outliers", "0.02", "--gaps", "0.2"],
    "blur": ["--noise", "0.05", "--blobs", "0.03", "--outliers", "0.001"],
    "hostile": ["--noise", "0.02", "--blobs", "0.20", "--outliers", "0.05", "--gaps", "0.2"],
}
TOL = 0.05


def towerskel() -> list[str]:
    exe = Path(sys.executable).with_name("towerskel")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "towerskel"]


def prepare(case: str, points: int, cache: Path) -> Path:
    """The folder of one case: its cloud, truth and raw lattice (made once)."""
    if ":" not in case:  # a folder made before: tower.ply, tower_truth.txt, out/tower_lattice.txt
        return Path(case)
    parts = case.split(":")
    tower, seed = parts[0], parts[1]
    noise = parts[2] if len(parts) > 2 else "generator"
    if tower == "blurred":
        tower, noise = "default", "blur"
    if noise not in NOISE:
        raise SystemExit(f"case {case}: unknown noise {noise!r}; choose from {', '.join(NOISE)}")
    folder = cache / f"{parts[0]}-{seed}-{noise}-{points}"
    if parts[0] == "blurred":
        folder = cache / f"blurred-{seed}-{points}"
    if (folder / "out" / "tower_lattice.txt").exists():
        return folder
    args = ["generate", "-o", str(folder), "--points", str(points), "--seed", seed, "--no-dxf", "-q", "--force"]
    args += {"random": ["--random-tower"], "xtower": ["--x-tower"]}.get(tower, ["--preset", tower])
    args += NOISE[noise]
    subprocess.run(towerskel() + args, check=True, stdout=subprocess.DEVNULL)
    subprocess.run(towerskel() + ["run", str(folder / "tower.ply"), "-o", str(folder / "out"), "--formats", "txt",
                                  "-q", "--force"], check=True, stdout=subprocess.DEVNULL)
    return folder


def joint_kinds(truth):
    """(crossing node ids, other joint ids) of a truth lattice: a crossing has four or more diagonals
    and no leg (a horizontal or a redundant member may run through it)."""
    from towerskel.core.score import STRUCTURAL

    cls = np.asarray(truth.edge_class, dtype=object)
    count = lambda c: np.bincount(truth.edges[cls == c].ravel(), minlength=truth.n_nodes)  # noqa: E731
    struct = np.bincount(truth.edges[np.isin(cls, STRUCTURAL)].ravel(), minlength=truth.n_nodes)
    crossing = (count("diagonal") >= 4) & (count("leg") == 0)
    return np.flatnonzero(crossing), np.flatnonzero((struct >= 3) & ~crossing)


def errors(truth, lattice):
    """Distances from the truth's crossings and other joints to the nearest clean-lattice node (m)."""
    from scipy.spatial import cKDTree

    cross, other = joint_kinds(truth)
    tg = truth.nodes + truth.offset
    if lattice.n_nodes == 0:
        return np.full(len(cross), np.inf), np.full(len(other), np.inf)
    tree = cKDTree(lattice.nodes + lattice.offset)
    return tree.query(tg[cross])[0], tree.query(tg[other])[0]


def summary(d: np.ndarray) -> dict:
    if len(d) == 0:
        return {"n": 0, "found": None, "median": None, "p90": None, "max": None, "over_2cm": 0}
    return {"n": int(len(d)), "found": float((d <= TOL).mean()), "median": float(np.median(d)),
            "p90": float(np.percentile(d, 90)), "max": float(d.max()), "over_2cm": int((d > 0.02).sum())}


def one(case: str, points: int, cache: Path) -> dict:
    """Clean one case with the code on the path and score it."""
    import time
    import tracemalloc

    import towerskel
    try:
        from towerskel.core.budget import own_peak_mb
    except ImportError:  # code older than own_peak_mb: its ru_maxrss (this child's driver is small)
        import resource

        def own_peak_mb():
            return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    from towerskel.core import read_cloud, read_lattice_text
    from towerskel.core.clean import CleanParams, clean_lattice
    from towerskel.core.clean.clean import raw_resolution
    from towerskel.core.score import score_lattice

    folder = prepare(case, points, cache)
    truth = read_lattice_text(folder / "tower_truth.txt")
    raw = read_lattice_text(folder / "out" / "tower_lattice.txt")
    cloud = read_cloud(folder / "tower.ply")
    params = CleanParams(resolution=raw_resolution(raw))
    t0 = time.perf_counter()
    clean = clean_lattice(raw, cloud, params)
    seconds = time.perf_counter() - t0
    tracemalloc.start()
    clean_lattice(raw, cloud, params)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    dc, do = errors(truth, clean)
    s = score_lattice(truth, clean, tolerance=TOL)
    return {"case": case, "points": points, "r": raw.meta.get("resolution"), "t": raw.meta.get("threshold"),
            "code": str(Path(towerskel.__file__).parent), "crossing": summary(dc), "other": summary(do),
            "recall": s["recall"], "precision": s["precision"], "joints_found": s["joints_found"],
            "joint_rmse": s["joint_rmse"], "pieces": s["pieces_per_member"], "class_accuracy": s["class_accuracy"],
            "clean_s": round(seconds, 3), "peak_mb": round(peak / 1e6, 1),
            "rss_mb": round(own_peak_mb(), 1)}


def in_fresh_process(code: str, case: str, points: int, cache: Path) -> dict:
    """:func:`one` in a fresh process with ``code`` (a folder holding a ``towerskel`` package, or ``.``)
    first on the path."""
    env = dict(os.environ)
    if code != ".":
        env["PYTHONPATH"] = str(Path(code).resolve()) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH")
                                                         else "")
    out = subprocess.run([sys.executable, __file__, "--child", case, "--points", str(points), "--cache", str(cache)],
                         env=env, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def cm(v) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{100 * v:.1f}"


def pct(v) -> str:
    return "-" if v is None else f"{100 * v:.1f}"


HEAD = ["r/t", "X n", "X 5cm", "X med cm", "X max cm", "oth n", "oth 5cm", "oth max cm", "recall", "precision",
        "joints", "rmse cm", "pieces", "class", "clean s", "peak MB"]


def cells(r: dict) -> list[str]:
    c, o = r["crossing"], r["other"]
    return [f"{r.get('r') or '-'}/{r.get('t') or '-'}", str(c["n"]), pct(c.get("found")), cm(c["median"]),
            cm(c["max"]), str(o["n"]), pct(o.get("found")), cm(o["max"]), pct(r["recall"]), pct(r["precision"]),
            pct(r["joints_found"]), "-" if r["joint_rmse"] is None else f"{100 * r['joint_rmse']:.2f}",
            f"{r['pieces']:.2f}", pct(r.get("class_accuracy")), f"{r.get('clean_s', float('nan')):.2f}",
            f"{r.get('peak_mb', float('nan')):.0f}"]


def render(groups: list[tuple[str, list[tuple[str, dict]]]]) -> str:
    """A markdown table: per case, one row per version (or run)."""
    head = ["case", "code"] + HEAD
    lines = []
    for case, rows in groups:
        for k, (name, r) in enumerate(rows):
            lines.append([case if k == 0 else "", name] + cells(r))
    w = [max(len(h), *(len(x[i]) for x in lines)) for i, h in enumerate(head)]
    out = ["| " + " | ".join(h.ljust(w[i]) for i, h in enumerate(head)) + " |",
           "|" + "|".join("-" * (x + 2) for x in w) + "|"]
    out += ["| " + " | ".join(c.ljust(w[i]) if i < 2 else c.rjust(w[i]) for i, c in enumerate(x)) + " |"
            for x in lines]
    return "\n".join(out)


def _pair(a, b, fmt) -> str:
    fa, fb = fmt(a), fmt(b)
    return fa if fa == fb else f"{fa} → {fb}"


def compact(groups: list[tuple[str, list[tuple[str, dict]]]]) -> str:
    """One row per case, each figure "before → after" (the first two versions) where they differ."""
    head = ["case", "r/t", "crossings ≤ 5 cm", "joints %", "rmse cm", "recall %", "precision %", "pieces",
            "class %", "peak MB"]
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for case, rows in groups:
        if len(rows) < 2:
            continue
        (_, a), (_, b) = rows[0], rows[1]
        found = lambda r: "-" if not r["crossing"]["n"] else \
            f"{round(r['crossing']['found'] * r['crossing']['n'])}/{r['crossing']['n']}"  # noqa: E731
        rmse = lambda r: "-" if r["joint_rmse"] is None else f"{100 * r['joint_rmse']:.2f}"  # noqa: E731
        out.append("| " + " | ".join([
            case, f"{a.get('r')}/{a.get('t')}", _pair(a, b, found), _pair(a["joints_found"], b["joints_found"], pct),
            _pair(a, b, rmse), _pair(a["recall"], b["recall"], pct), _pair(a["precision"], b["precision"], pct),
            _pair(a["pieces"], b["pieces"], lambda v: f"{v:.2f}"),
            _pair(a.get("class_accuracy"), b.get("class_accuracy"), pct),
            _pair(a.get("peak_mb"), b.get("peak_mb"), lambda v: f"{v:.0f}")]) + " |")
    return "\n".join(out)


def totals(rows: list[dict]) -> str:
    nc = sum(r["crossing"]["n"] for r in rows)
    no = sum(r["other"]["n"] for r in rows)
    fc = sum(round((r["crossing"]["found"] or 0) * r["crossing"]["n"]) for r in rows)
    fo = sum(round((r["other"]["found"] or 0) * r["other"]["n"]) for r in rows)
    j = [r["joints_found"] for r in rows if r["joints_found"] is not None]
    return (f"crossings within 5 cm {fc} of {nc}, over 2 cm {sum(r['crossing']['over_2cm'] for r in rows)}; "
            f"other joints within 5 cm {fo} of {no}; joints found {100 * min(j):.1f}-{100 * max(j):.1f} % "
            f"(mean {100 * np.mean(j):.1f}); recall min {100 * min(r['recall'] for r in rows):.1f} %, precision "
            f"min {100 * min(r['precision'] for r in rows):.1f} %, pieces max {max(r['pieces'] for r in rows):.2f}, "
            f"clean {sum(r.get('clean_s', 0) for r in rows):.1f} s, peak max "
            f"{max(r.get('peak_mb', 0) for r in rows):.0f} MB (process peak RSS max "
            f"{max(r.get('rss_mb', 0) for r in rows):.0f} MB)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="+", default=CASES, metavar="TOWER:SEED[:NOISE]")
    ap.add_argument("--points", type=float, default=2e6)
    ap.add_argument("--cache", default="/tmp/towerskel-bench-joints")
    ap.add_argument("--code", nargs="+", metavar="NAME=DIR",
                    help="versions of the code to compare, each a folder holding a towerskel package ('.': this one)")
    ap.add_argument("--save", metavar="JSON", help="write the figures to this file")
    ap.add_argument("--compare", metavar="JSON", help="print an earlier run's figures (--save) beside these")
    ap.add_argument("--compact", action="store_true",
                    help="also print one row per case, each figure 'before -> after' (the first two versions)")
    ap.add_argument("--from-json", metavar="JSON", nargs="+",
                    help="print the tables of earlier runs (--save) instead of running anything")
    ap.add_argument("--child", metavar="CASE", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    points = int(args.points)
    if args.child:
        print(json.dumps(one(args.child, points, cache)))
        return 0
    if args.from_json:
        flat = [r for f in args.from_json for r in json.loads(Path(f).read_text())]
        order = list(dict.fromkeys(r["case"] for r in flat))
        groups = [(c, [(r.get("version", ""), r) for r in flat if r["case"] == c]) for c in order]
        print(render(groups))
        print(compact(groups))
        for name in dict.fromkeys(r.get("version", "") for r in flat):
            print(f"{name or 'all'}: {totals([r for r in flat if r.get('version', '') == name])}")
        return 0
    versions = [tuple(v.split("=", 1)) if "=" in v else (v, v) for v in (args.code or [])]
    before = {r["case"]: r for r in json.loads(Path(args.compare).read_text())} if args.compare else {}
    groups, flat = [], []
    for case in args.cases:
        prepare(case, points, cache)
        rows = []
        if case in before:
            rows.append(("earlier", before[case]))
        for name, code in versions or [("", None)]:
            r = one(case, points, cache) if code is None else in_fresh_process(code, case, points, cache)
            r["version"] = name
            rows.append((name, r))
            flat.append(r)
            print(f"# {case} {name}: {' '.join(cells(r))}", file=sys.stderr, flush=True)
        groups.append((case, rows))
    print(render(groups))
    if args.compact:
        print(compact(groups))
    names = sorted({name for _, rows in groups for name, _ in rows}, key=lambda n: [v[0] for v in versions].index(n)
                   if n in [v[0] for v in versions] else -1)
    for name in names:
        rs = [r for _, rows in groups for n, r in rows if n == name]
        print(f"{name or 'all'}: {totals(rs)}")
    if args.save:
        Path(args.save).write_text(json.dumps(flat, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
