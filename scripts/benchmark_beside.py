#!/usr/bin/env python3
"""The default run with and without the work it starts beside its main line once the skeleton is made: the
clean stage's fit cells (``clean.clean.FitCells.beside``) and the evidence's points and KD-tree
(``evidence.EvidencePoints.beside``), each on or off, in one process, the modes taking turns.

    .venv/bin/python scripts/benchmark_beside.py --repeat 8                 # the 6.2 M-point default tower
    .venv/bin/python scripts/benchmark_beside.py --cloud tower.ply --repeat 8 --modes both none

Every mode runs ``run_job`` of ``towerskel run CLOUD --clean`` (the automatic parameters, the clean lattice,
the evidence, the preview, all files written) with :func:`towerskel.core.voxels.second_core_free` reading a
zero load average,
so that the load the benchmark itself makes does not switch the threads off in some turns (at a 1-minute
load of 1.5 and above a real run does not start them).  A mode's thread is left out by making its ``beside``
return None (the stage then makes the same points itself).  The table gives per mode the median over the
repeats of the job's wall seconds and of its graph, clean and evidence stages, the load average around the
turns, and whether every mode's clean lattice and evidence are the first mode's.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchmark_pipeline as bp  # noqa: E402  (make_cloud)

class _IdleOs:
    """``os`` as :mod:`towerskel.core.voxels` sees it, its load average zero."""

    def __getattr__(self, name):
        return getattr(os, name)

    @staticmethod
    def getloadavg():
        return (0.0, 0.0, 0.0)


MODES = {"both": (True, True), "fit": (True, False), "evidence": (False, True), "none": (False, False)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cloud", help="a cloud file (default: the cached default tower)")
    ap.add_argument("--points", type=float, default=6.2e6, help="points of the default tower (default 6.2e6)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=8)
    ap.add_argument("--modes", nargs="+", default=list(MODES), choices=list(MODES))
    ap.add_argument("--workdir", "--cache", dest="workdir", default=tempfile.gettempdir(),
                    help="where the default tower's PLY is cached (default: the temp folder)")
    args = ap.parse_args(argv)
    cloud = Path(args.cloud) if args.cloud else bp.make_cloud(Path(args.workdir), int(args.points), args.seed)

    import numpy as np

    from towerskel.core import evidence, voxels
    from towerskel.core.clean import clean
    from towerskel.core.job import JobSpec, output_paths, run_job

    fit_beside, ev_beside = clean.FitCells.beside, evidence.EvidencePoints.beside
    off = staticmethod(lambda *a, **k: None)
    voxels.os = _IdleOs()  # second_core_free reads no load (the threads' own rule, on_one_core, still holds)
    rows = {m: [] for m in args.modes}
    loads, first, same = [], None, {m: True for m in args.modes}
    with tempfile.TemporaryDirectory(prefix="towerskel-bench-beside-") as d:
        for _ in range(args.repeat):
            for m in args.modes:
                fit, ev = MODES[m]
                clean.FitCells.beside = staticmethod(fit_beside) if fit else off
                evidence.EvidencePoints.beside = staticmethod(ev_beside) if ev else off
                outs = output_paths(str(Path(d) / m), "tower", ["dxf", "txt", "json", "png"], raw=True, clean=True)
                loads.append(os.getloadavg()[0])
                t0 = time.perf_counter()
                r = run_job(JobSpec(cloud=str(cloud), clean=True, outputs=outs, force=True))
                wall = time.perf_counter() - t0
                t = r.timings
                rows[m].append((wall, t.get("graph", 0.0), t.get("clean", 0.0), t.get("evidence", 0.0)))
                lat = r.clean
                key = (lat.nodes.tobytes(), lat.edges.tobytes(),
                       {k: np.asarray(v).tobytes() for k, v in lat.edge_attrs.items()},
                       {k: v for k, v in lat.meta.get("evidence", {}).items() if k != "seconds"})
                first = key if first is None else first
                same[m] &= key == first
    print(f"cloud {cloud}; {args.repeat} turns; load {min(loads):.2f}-{max(loads):.2f}")
    print("| mode | wall s | graph s | clean s | evidence s | same lattice |")
    print("|---|---:|---:|---:|---:|---|")
    for m in args.modes:
        med = [statistics.median(c) for c in zip(*rows[m])]
        print(f"| {m} | {med[0]:.3f} | {med[1]:.3f} | {med[2]:.3f} | {med[3]:.3f} | {'yes' if same[m] else 'NO'} |")
    return 0 if all(same.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
