#!/usr/bin/env python3
"""The automatic path over a grid of noise x point count x preset x seed, scored against the truth.

    .venv/bin/python scripts/benchmark_auto.py                      # the default grid (about 10 minutes)
    .venv/bin/python scripts/benchmark_auto.py --quick              # 2 M points, 3 noise kinds, 2 presets, 1 seed
    .venv/bin/python scripts/benchmark_auto.py --noise drone blur --presets default k-brace --points 2e6 --seeds 0 1

For every case the generated cloud is written once to a cache folder
(``--cache``, default ``/tmp/towerskel-bench``), then each run is a fresh
process (``towerskel run CLOUD --clean`` with no flags, and with the explicit
``--explicit`` parameters as the baseline) so its time and peak memory are
the operating system's figures for that process alone.  The table gives, for
the clean lattice at the scoring tolerance (5 cm): recall, precision, true
joints found, joint RMSE, pieces per member, the parameters chosen, the
verdict, the run's seconds and peak memory, and the ratio of its time to the
explicit run's.

Noise kinds (``--noise``): ``generator`` (the preset's own noise),
``drone`` (an SfM cloud against the sky: 1.2 cm jitter, 12 % blobs, 2 %
scattered points, occlusion holes), ``blur`` (a cloud like the method's
case study: 5 cm jitter, 3 % blobs, 0.1 % scattered points), ``hostile``
(20 % blobs, 5 % scattered points, 2 cm jitter).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NOISE = {
    "generator": {},
    "drone": {"noise": 0.012, "blobs": 0.12, "outliers": 0.02, "gaps": 0.2},
    "blur": {"noise": 0.05, "blobs": 0.03, "outliers": 0.001},
    "hostile": {"noise": 0.02, "blobs": 0.20, "outliers": 0.05, "gaps": 0.2},
}


def towerskel() -> list[str]:
    exe = Path(sys.executable).with_name("towerskel")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "towerskel"]


def make_cloud(cache: Path, preset: str, noise: str, points: int, seed: int) -> Path:
    folder = cache / f"{preset}-{noise}-{points}-{seed}"
    cloud = folder / "tower.ply"
    if cloud.exists() and (folder / "tower_truth.txt").exists():
        return folder
    cmd = towerskel() + ["generate", "-o", str(folder), "--points", str(points), "--seed", str(seed),
                         "--no-dxf", "--force", "-q"]
    cmd += ["--random-tower"] if preset == "random" else ["--preset", preset]  # random: a tower drawn by the seed
    for k, v in NOISE[noise].items():
        cmd += [f"--{k}", str(v)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return folder


def timed_run(args: list[str], timeout: float) -> tuple[int, float, float, str]:
    """``towerskel ARGS`` in a fresh process: (exit status, wall seconds, its peak RSS in MB, last stderr line)."""
    with tempfile.NamedTemporaryFile("r", suffix=".rss") as rss:
        cmd = [sys.executable, __file__, "--child", rss.name, "--", *args]
        t0 = time.perf_counter()
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
            rc, err = p.returncode, p.stderr
        except subprocess.TimeoutExpired:
            rc, err = -9, f"timed out after {timeout:g} s"
        wall = time.perf_counter() - t0
        text = Path(rss.name).read_text().strip()
    lines = err.strip().splitlines()
    return rc, wall, float(text) / 1024.0 if text else float("nan"), lines[-1] if lines else ""


def child(rss_file: str, args: list[str]) -> int:
    """Run the command line in this process and write its peak RSS (kB) to ``rss_file``."""
    from towerskel.core.cli import main as cli_main

    try:
        return cli_main(args)
    finally:
        from towerskel.core.budget import own_peak_mb

        Path(rss_file).write_text(str(round(own_peak_mb() * 1024)))


def score(folder: Path, out: Path) -> dict:
    from towerskel.core.export.text_format import read_lattice_text
    from towerskel.core.score import score_lattice

    truth = read_lattice_text(folder / "tower_truth.txt")
    clean = read_lattice_text(out / "tower_clean.txt")
    return score_lattice(truth, clean, tolerance=0.05)


def run_case(folder: Path, extra: list[str], timeout: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="ts-bench-") as tmp:
        out = Path(tmp) / "out"
        rc, wall, peak, err = timed_run(["run", str(folder / "tower.ply"), "--clean", "-o", str(out), "-q", *extra],
                                        timeout)
        row = {"rc": rc, "seconds": wall, "peak_mb": peak, "error": err if rc else ""}
        if rc == 0:
            rep = json.loads((out / "tower_report.json").read_text())
            row["r"] = rep["params"]["resolution"]
            row["t"] = rep["params"]["threshold"]
            row["verdict"] = (rep.get("quality") or {}).get("verdict", "")
            s = score(folder, out)
            row.update({k: s.get(k) for k in ("recall", "precision", "joints_found", "joint_rmse",
                                               "pieces_per_member", "class_accuracy")})
        return row


def fmt(v, kind="f2"):
    if v is None or (isinstance(v, float) and v != v):
        return "-"
    if kind == "pct":
        return f"{100 * v:.1f}"
    if kind == "cm":
        return f"{100 * v:.2f}"
    if kind == "int":
        return f"{v:.0f}"
    if kind == "f3":
        return f"{v:.3f}"
    return f"{v:.2f}" if isinstance(v, float) else str(v)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--child"]:
        return child(argv[1], argv[3:])
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--noise", nargs="+", default=["generator", "drone", "blur"], choices=sorted(NOISE))
    ap.add_argument("--presets", nargs="+", default=["default", "triangular", "k-brace", "tall-slender"],
                    help="generator presets, or 'random' (a random tower per seed)")
    ap.add_argument("--points", nargs="+", type=float, default=[2e6, 6.2e6])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    ap.add_argument("--explicit", default="-r 0.05 -t 5", help="baseline parameters (default: -r 0.05 -t 5)")
    ap.add_argument("--no-explicit", action="store_true", help="skip the baseline runs")
    ap.add_argument("--cache", default=os.environ.get("TOWERSKEL_BENCH_CACHE", "/tmp/towerskel-bench"))
    ap.add_argument("--timeout", type=float, default=600)
    ap.add_argument("--json", help="also write every row to this JSON file")
    ap.add_argument("--quick", action="store_true", help="2 M points, generator/drone/blur, default + k-brace, seed 0")
    args = ap.parse_args(argv)
    if args.quick:
        args.points, args.presets, args.seeds = [2e6], ["default", "k-brace"], [0]
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    head = ["preset", "noise", "points", "seed", "r", "t", "recall %", "prec %", "joints %", "rmse cm",
            "pcs/mbr", "class %", "s", "MB", "vs expl", "expl rec/prec", "verdict"]
    print("  ".join(head), flush=True)
    rows = []
    for points in args.points:
        for noise in args.noise:
            for preset in args.presets:
                for seed in args.seeds:
                    folder = make_cloud(cache, preset, noise, int(points), seed)
                    auto = run_case(folder, [], args.timeout)
                    expl = None if args.no_explicit else run_case(folder, args.explicit.split(), args.timeout)
                    ratio = auto["seconds"] / expl["seconds"] if expl and expl["rc"] == 0 else float("nan")
                    row = {"preset": preset, "noise": noise, "points": int(points), "seed": seed, "auto": auto,
                           "explicit": expl, "time_ratio": ratio}
                    rows.append(row)
                    cells = [preset, noise, f"{points / 1e6:g}M", str(seed), fmt(auto.get("r"), "f3"),
                             fmt(auto.get("t")), fmt(auto.get("recall"), "pct"), fmt(auto.get("precision"), "pct"),
                             fmt(auto.get("joints_found"), "pct"), fmt(auto.get("joint_rmse"), "cm"),
                             fmt(auto.get("pieces_per_member")), fmt(auto.get("class_accuracy"), "pct"),
                             f"{auto['seconds']:.1f}", fmt(auto["peak_mb"], "int"), fmt(ratio),
                             "-" if not expl or expl["rc"] else f"{100 * expl['recall']:.1f}/{100 * expl['precision']:.1f}",
                             auto.get("verdict") or auto.get("error", "")]
                    print("  ".join(cells), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
