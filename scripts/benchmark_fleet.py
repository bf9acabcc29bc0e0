#!/usr/bin/env python3
"""Fleet throughput: towers per minute of ``towerskel batch`` with 1 and 2 local Dask workers.

    .venv/bin/python scripts/benchmark_fleet.py                  # 20 towers of 1 M points, 1 and 2 workers
    .venv/bin/python scripts/benchmark_fleet.py --towers 8 --points 5e5 --workers 1 2 --repeat 2
    .venv/bin/python scripts/benchmark_fleet.py --towers 20 --points 4e5 --threads-work --repeat 2

``--threads-work``: no Dask; the towers' jobs one after another in one process, on one thread
(``TOWERSKEL_THREADS=1``, what a worker of two on two cores gets) and on every core, in turns:
the CPU seconds of the same work on either (the second thread's share apart).

The towers (presets and seeds varied) are generated once into ``--cache``;
every batch is a fresh ``towerskel batch`` process, run alternately (1, 2, 1,
2, ...) so a drift of the shared machine's speed hits both alike.  Prints
wall seconds, towers per minute and the speed-up of each worker count over
one worker within the same round, and the CPU seconds of the batch and its
workers together (on a loaded machine a second worker finds no free core: the
wall-clock speed-up then says more about the other jobs than about the batch);
the load average before and after.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PRESETS = ["default", "triangular", "k-brace", "single-diagonal", "tall-slender", "short-wide", "tilted", "noisy"]


def towerskel() -> list[str]:
    exe = Path(sys.executable).with_name("towerskel")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "towerskel"]


def make_towers(cache: Path, n: int, points: int) -> Path:
    folder = cache / f"fleet-{n}-{points}"
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(n):
        name = f"tower{k:02d}"
        if (folder / f"{name}.ply").exists():
            continue
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run(towerskel() + ["generate", "-o", tmp, "--preset", PRESETS[k % len(PRESETS)], "--seed",
                                          str(k), "--points", str(points), "--name", name, "--no-dxf", "-q"],
                           check=True, stdout=subprocess.DEVNULL)
            shutil.move(str(Path(tmp) / f"{name}.ply"), folder / f"{name}.ply")
    return folder


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--towers", type=int, default=20)
    ap.add_argument("--points", type=float, default=1e6)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--cache", default="/tmp/towerskel-bench")
    ap.add_argument("--threads-work", action="store_true",
                    help="the towers' jobs in this process on one thread and on every core, in turns (no Dask)")
    args = ap.parse_args(argv)
    folder = make_towers(Path(args.cache), args.towers, int(args.points))
    print(f"{args.towers} towers of {args.points / 1e6:g} M points in {folder}")
    if args.threads_work:
        return threads_work(folder, args.repeat)
    load0 = os.getloadavg()
    print(f"{'round':>5}  {'workers':>7}  {'seconds':>8}  {'towers/min':>10}  {'speed-up':>8}  {'CPU s':>7}")
    for rnd in range(args.repeat):
        base = None
        for w in args.workers:
            with tempfile.TemporaryDirectory(prefix="ts-fleet-") as out:
                t0 = time.perf_counter()
                c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                p = subprocess.run(towerskel() + ["batch", str(folder), "-o", out, "--workers", str(w), "-q"],
                                   capture_output=True, text=True)
                wall = time.perf_counter() - t0
                c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)  # the batch and its workers
            if p.returncode != 0:
                print(p.stderr[-2000:], file=sys.stderr)
                return 1
            rate = 60.0 * args.towers / wall
            base = base or rate
            print(f"{rnd:>5}  {w:>7}  {wall:>8.1f}  {rate:>10.1f}  {rate / base:>8.2f}  {cpu:>7.1f}", flush=True)
    load1 = os.getloadavg()
    print(f"load average {load0[0]:.2f} before, {load1[0]:.2f} after")
    return 0


def threads_work(folder: Path, repeat: int) -> int:
    """Every tower of ``folder`` through ``run_job`` in this process, on one thread and on every core in
    turns (after one untimed pass that imports everything): wall, CPU, and the CPU of the other threads."""
    from towerskel.core.cpus import ENV
    from towerskel.core.job import JobSpec, output_paths, run_job

    clouds = sorted(folder.glob("*.ply"))

    def batch(out: str) -> tuple[float, float, float]:
        w0, c0, m0 = time.perf_counter(), time.process_time(), time.thread_time()
        for c in clouds:
            outs = output_paths(out, c.stem, ["dxf", "txt", "json"], raw=True, clean=True)
            run_job(JobSpec(cloud=str(c), clean=True, outputs=outs, force=True))
        return time.perf_counter() - w0, time.process_time() - c0, time.thread_time() - m0

    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="ts-threads-") as out:
        batch(out)
        print(f"{'round':>5}  {'threads':>7}  {'seconds':>8}  {'CPU s':>7}  {'other threads CPU s':>19}")
        for rnd in range(repeat):
            for n in ("1", ""):
                os.environ[ENV] = n
                wall, cpu, main_cpu = batch(out)
                print(f"{rnd:>5}  {n or 'all':>7}  {wall:>8.2f}  {cpu:>7.2f}  {cpu - main_cpu:>19.2f}", flush=True)
    os.environ.pop(ENV, None)
    load1 = os.getloadavg()
    print(f"load average {load0[0]:.2f} before, {load1[0]:.2f} after")
    return 0


if __name__ == "__main__":
    sys.exit(main())
