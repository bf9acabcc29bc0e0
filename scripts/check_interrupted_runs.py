"""Kill ``towerskel run`` part-way, again and again, and count the output folders left with a mixed set.

A first run writes a complete set into one folder.  Then N runs into the same
folder (each at its own resolution, so every file of a set it completes
differs from the set before) are killed, alternately by SIGTERM and SIGKILL,
at a random moment 0.8-3.5 s after they start (``--in-write``: 0-1 s after
they start writing their outputs, the moment a set can be left mixed).  After each kill the folder
is compared with its state before: the old set whole, the new set whole, or
a *mixed* set (some files new, some old); and after each SIGTERM, whether a
``.part`` file was left.  Prints one table row per run and the totals.

    .venv/bin/python scripts/check_interrupted_runs.py 16            # 16 kills, default tower at 150 k points
    .venv/bin/python scripts/check_interrupted_runs.py 16 --in-write   # killed while writing
    .venv/bin/python scripts/check_interrupted_runs.py 8 --points 300000 --seed 3
"""

from __future__ import annotations

import argparse
import hashlib
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _snapshot(out: Path) -> dict:
    snap = {}
    for p in list(out.rglob("*")):
        try:
            if p.is_file() and p.name != ".towerskel-lock":
                snap[p] = p.stat().st_mtime_ns
        except OSError:
            pass
    return snap


def _writing(out: Path, before: dict) -> bool:
    """Whether the run has begun writing into ``out``: a file (a .part, a staged or an output) that is new or
    changed since the ``before`` snapshot."""
    now = _snapshot(out)
    return any(before.get(p) != t for p, t in now.items())


def _digests(out: Path, names: list[str]) -> dict:
    return {n: hashlib.sha256((out / n).read_bytes()).hexdigest() for n in names if (out / n).exists()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kills", type=int, nargs="?", default=16)
    ap.add_argument("--points", type=int, default=150_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--in-write", action="store_true",
                    help="kill each run 0-1 s after it starts writing its outputs (the moment a set can be "
                         "left mixed), instead of at a random moment 0.8-3.5 s in")
    args = ap.parse_args(argv)
    from towerskel.core.io import write_ply
    from towerskel.core.synthetic import default_tower

    work = Path(tempfile.mkdtemp(prefix="towerskel-kills-"))
    try:
        cloud = work / "t.ply"
        write_ply(cloud, default_tower(args.points, seed=args.seed)[0])
        out = work / "out"
        base = [sys.executable, "-m", "towerskel", "run", str(cloud), "--clean", "-t", "2", "-o", str(out), "-q"]
        subprocess.run(base + ["-r", "0.08"], check=True, capture_output=True)
        names = sorted(p.name for p in out.iterdir() if p.name.startswith("t_"))
        old = _digests(out, names)
        rng = random.Random(args.seed)
        totals = {"old set": 0, "new set": 0, "mixed": 0, ".part": 0}
        print(f"{len(names)} files per set: {', '.join(names)}")
        print("run  signal   after s  folder holds   .part left")
        for i in range(args.kills):
            sig = signal.SIGTERM if i % 2 == 0 else signal.SIGKILL
            err = open(work / f"err{i}.txt", "w+")
            before = _snapshot(out)
            proc = subprocess.Popen(base + ["-r", f"{0.06 + 0.002 * i:.3f}"], stdout=subprocess.DEVNULL, stderr=err,
                                    env=dict(os.environ, PYTHONFAULTHANDLER="1"))
            t0 = time.time()
            if args.in_write:  # wait until the run writes its first output, then strike within a second
                while proc.poll() is None and not _writing(out, before):
                    time.sleep(0.002)
                time.sleep(rng.uniform(0.0, 1.0))
            else:
                time.sleep(rng.uniform(0.8, 3.5))
            delay = time.time() - t0
            proc.send_signal(sig)
            try:
                proc.wait(timeout=120)
            except subprocess.TimeoutExpired:  # a hang: its threads' stacks (faulthandler) and stop
                proc.send_signal(signal.SIGABRT)
                proc.wait(timeout=60)
                err.seek(0)
                print(f"{i:3d}  {sig.name:<7}  {delay:7.2f}  HUNG after the signal:\n{err.read()[-6000:]}")
                return 1
            now = _digests(out, names)
            changed = {n for n in names if now.get(n) != old.get(n)}
            state = "old set" if not changed else "new set" if changed == set(names) else "mixed"
            part = bool(list(out.glob("*.part")))
            totals[state] += 1
            totals[".part"] += int(part and sig == signal.SIGTERM)
            print(f"{i:3d}  {sig.name:<7}  {delay:7.2f}  {state:<13}  {'yes' if part else 'no'}")
            old = now
        print(f"\n{args.kills} runs killed: {totals['mixed']} left a mixed set, {totals['new set']} the new set whole, "
              f"{totals['old set']} the old set whole; {totals['.part']} left a .part after SIGTERM")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
