#!/usr/bin/env python3
"""Time and peak memory of ``towerskel run --clean`` against the cloud's size and the resolution,
read in blocks (``--stream``) and whole (``--no-stream``).

    .venv/bin/python scripts/benchmark_scale.py                          # 0.5 M -> 62 M points at 5 cm
    .venv/bin/python scripts/benchmark_scale.py --points 5e5 2e6 --repeat 3
    .venv/bin/python scripts/benchmark_scale.py --points --resolutions 0.2 0.1 0.05 0.03 0.02 0.01
    .venv/bin/python scripts/benchmark_scale.py --code /tmp/checkout   # a folder holding towerskel/ (a clone)

The clouds are the default generated tower (6.2 M points; fewer for the smaller sizes), and above
6.2 M points that tower repeated with 3 mm of fresh jitter per copy (a denser survey of the same
tower), written as binary PLY under ``--cache`` in blocks (the script never holds the big cloud).
Every run is a fresh ``towerskel run CLOUD --clean --no-plots`` process (without ``--clean`` in the
resolution table: at 1-2 cm the raw graph is too crowded for the clean stage, which refuses it); its peak resident memory
comes from ``os.wait4``; the two modes run alternately so that the shared machine's drift hits both.
The table prints seconds, peak MB, seconds per million points (flat = time linear in the points)
and the ratio of the two modes; the outputs of the two modes are compared (lattice and clean text
files, header comments aside) and the column ``same`` says whether they are identical.  Then, for
each mode, the median seconds of every stage (from the run's JSON report) and the growth exponents
``b`` of time and peak memory against the points (least squares of ``log y = a + b log n``; 1 is
linear).  ``--modes stream`` times one mode only; ``--plain`` also times the plain method
(``scripts/benchmark_plain.py``: numpy histogram, scikit-image's Lee thinning of the dense box, skan,
ezdxf) at the resolution and threshold TowerSkel chose, where it fits in memory.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_POINTS = 6_200_000


CODE: str | None = None  # --code: a folder holding the towerskel source tree to time


def towerskel() -> list[str]:
    exe = Path(sys.executable).with_name("towerskel")
    return [str(exe)] if exe.exists() and CODE is None else [sys.executable, "-m", "towerskel"]


def child_env() -> dict:
    env = dict(os.environ)
    if CODE:
        env["PYTHONPATH"] = CODE + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def make_cloud(cache: Path, n: int) -> Path:
    """The default tower with ``n`` points (binary PLY, double x y z), made once, in a child process:
    a child's peak memory as ``os.wait4`` reports it is at least this process's peak when it was
    started (Linux carries the high-water mark over fork), so this process stays small."""
    path = cache / f"scale-tower-{n}.ply"
    if not path.exists():
        subprocess.run([sys.executable, __file__, "--make-cloud", str(cache), str(n)], check=True)
    return path


def _make_cloud(cache: Path, n: int) -> Path:
    path = cache / f"scale-tower-{n}.ply"
    sys.path.insert(0, str(ROOT.parent))
    from towerskel.core.synthetic.files import default_tower

    cloud, _ = default_tower(n_points=min(n, DEFAULT_POINTS), seed=0)
    base = cloud.global_xyz()
    rng = np.random.default_rng(1)
    tmp = path.with_suffix(".part")
    with open(tmp, "wb") as f:
        f.write((f"ply\nformat binary_{sys.byteorder}_endian 1.0\nelement vertex {n}\n"
                 "property double x\nproperty double y\nproperty double z\nend_header\n").encode())
        left, copy = n, 0
        while left:
            k = min(left, len(base))
            block = base[:k] if copy == 0 else base[:k] + rng.normal(0.0, 0.003, (k, 3))
            np.ascontiguousarray(block, dtype=np.float64).tofile(f)
            left -= k
            copy += 1
    os.replace(tmp, path)
    return path


def run(cloud: Path, out: Path, mode: str, resolution: str, clean: bool) -> tuple[float, float]:
    """(wall seconds, peak MB) of one ``towerskel run`` in a fresh process."""
    cmd = towerskel() + ["run", str(cloud), f"--{mode}", "-r", resolution, "-o", str(out),
                         "--no-plots", "-q", "--force"] + (["--clean"] if clean else [])
    return _timed(cmd)


def _timed(cmd: list[str]) -> tuple[float, float]:
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=child_env())
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"failed: {' '.join(cmd)}\n{err[-2000:]}")
    return wall, usage.ru_maxrss / 1024.0


def same_outputs(a: Path, b: Path) -> bool:
    files = sorted(p.name for p in a.glob("*.txt"))
    if not files:
        return False
    for name in files:
        body = [[ln for ln in (d / name).read_text().splitlines() if not ln.startswith("#")] for d in (a, b)]
        if body[0] != body[1]:
            return False
    return True


def _report(out: Path) -> dict:
    import json

    (path,) = out.glob("*_report.json")
    return json.loads(path.read_text())


def plain(cloud: Path, resolution: float, threshold: int, out: Path) -> tuple[float, float] | None:
    """(wall seconds, peak MB) of the plain method in a fresh process, None when it failed (memory)."""
    cmd = [sys.executable, str(ROOT / "scripts" / "benchmark_plain.py"), "--plain-child", str(cloud),
           f"{resolution:g}", str(threshold), str(out / "plain.dxf")]
    try:
        return _timed(cmd)
    except SystemExit:
        return None


def growth(ns, ys) -> float:
    """The exponent b of ``y = a n^b`` by least squares on the logarithms (nan below two sizes)."""
    if len(ns) < 2:
        return float("nan")
    return float(np.polyfit(np.log(np.asarray(ns, float)), np.log(np.asarray(ys, float)), 1)[0])


def table(cases, repeat: int, label: str, clean: bool, modes=("stream", "no-stream"), with_plain=False) -> None:
    print(f"\n{label:>12}  {'points':>6}  " + "  ".join(f"{m + ' s':>12}  {m + ' MB':>12}" for m in modes)
          + f"  {'s / M pts':>9}  {'same':>4}" + ("  plain s  plain MB  plain/first" if with_plain else ""))
    rows = []
    for key, cloud, n, resolution in cases:
        times = {m: [] for m in modes}
        peaks = {m: [] for m in modes}
        stages = {m: [] for m in modes}
        with tempfile.TemporaryDirectory(prefix="ts-scale-") as tmp:
            outs = {m: Path(tmp) / m for m in times}
            pl = None
            for _ in range(repeat):
                for mode in times:
                    wall, peak = run(cloud, outs[mode], mode, resolution, clean)
                    times[mode].append(wall)
                    peaks[mode].append(peak)
                    stages[mode].append(_report(outs[mode])["timings"])
                if with_plain:
                    rep = _report(outs[modes[0]])
                    got = plain(cloud, rep["params"]["resolution"], rep["params"]["threshold"], Path(tmp))
                    if got is not None:
                        pl = got if pl is None or got[0] < pl[0] else pl
            same = same_outputs(outs[modes[0]], outs[modes[-1]]) if len(modes) > 1 else True
        med = {m: statistics.median(times[m]) for m in modes}
        first = modes[0]
        line = (f"{key:>12}  {n / 1e6:>5.1f}M  " + "  ".join(f"{med[m]:>12.2f}  {max(peaks[m]):>12.0f}" for m in modes)
                + f"  {med[first] / (n / 1e6):>9.3f}  {'yes' if same else 'NO':>4}")
        if with_plain:
            line += (f"  {pl[0]:>7.2f}  {pl[1]:>8.0f}  {pl[0] / med[first]:>10.2f}x" if pl else "  (plain method failed)")
        print(line, flush=True)
        rows.append((key, n, med, {m: max(peaks[m]) for m in modes},
                     {m: {k: statistics.median(t.get(k, 0.0) for t in stages[m]) for k in stages[m][0]} for m in modes}))
    for m in modes:
        names = list(dict.fromkeys(k for r in rows for k in r[4][m]))
        print(f"\n  {m}: median seconds per stage")
        print(f"  {'':>12}  {'points':>6}  " + "  ".join(f"{k[:11]:>11}" for k in names))
        for key, n, _, _, st in rows:
            print(f"  {key:>12}  {n / 1e6:>5.1f}M  " + "  ".join(f"{st[m].get(k, 0.0):>11.3f}" for k in names))
        if len({r[1] for r in rows}) > 1:
            ns = [r[1] for r in rows]
            per = "  ".join(f"{k} {growth(ns, [max(r[4][m].get(k, 0.0), 1e-3) for r in rows]):.2f}" for k in names)
            print(f"  growth exponent against the points: time {growth(ns, [r[2][m] for r in rows]):.2f}, "
                  f"peak memory {growth(ns, [r[3][m] for r in rows]):.2f}; per stage: {per}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=float, nargs="*", default=[5e5, 2e6, 6.2e6, 2e7, 6.2e7])
    ap.add_argument("--resolutions", type=float, nargs="*", default=[],
                    help="also time these resolutions on the 6.2 M-point tower (e.g. 0.2 0.1 0.05 0.03 0.02 0.01)")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--cache", default=os.path.join(tempfile.gettempdir(), "towerskel-bench"))
    ap.add_argument("--code", help="time the towerskel source tree in this folder (one holding towerskel/)")
    ap.add_argument("--modes", nargs="+", choices=["stream", "no-stream"], default=["stream", "no-stream"],
                    help="read in blocks, whole, or both (default)")
    ap.add_argument("--plain", action="store_true", help="also time the plain method (benchmark_plain.py)")
    ap.add_argument("--make-cloud", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.make_cloud:
        _make_cloud(Path(args.make_cloud[0]), int(args.make_cloud[1]))
        return 0
    global CODE
    CODE = os.path.abspath(args.code) if args.code else None
    cache = Path(args.cache)
    cache.mkdir(parents=True, exist_ok=True)
    if args.points:
        cases = []
        for n in sorted(int(p) for p in args.points):
            cases.append(("auto r", make_cloud(cache, n), n, "auto"))
        table(cases, args.repeat, "resolution", clean=True, modes=args.modes, with_plain=args.plain)
    if args.resolutions:
        cloud = make_cloud(cache, DEFAULT_POINTS)
        print("\nthe raw lattice only (no --clean: at 1-2 cm the clean stage refuses the crowded raw graph)")
        table([(f"r {r:g} m", cloud, DEFAULT_POINTS, f"{r:g}") for r in args.resolutions], args.repeat, "resolution",
              clean=False, modes=args.modes, with_plain=args.plain)
    if CODE:
        print(f"code from {CODE}")
    print(f"\nload average at the end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
