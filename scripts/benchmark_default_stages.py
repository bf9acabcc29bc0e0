#!/usr/bin/env python3
"""The default run's own parts -- the automatic parameters, the evidence, the preview -- two source trees
side by side: CPU seconds of each and whether their results are the same.

    .venv/bin/python scripts/benchmark_default_stages.py --code AFTER --compare BEFORE --repeat 3
    .venv/bin/python scripts/benchmark_default_stages.py --cloud tower.ply --repeat 5     # this tree only

Each repeat is one fresh process per tree (the trees alternate), on the 6.2 M-point default tower (the PLY
``benchmark_pipeline.py`` caches) or ``--cloud``.  A process reads the cloud, imports scipy's KD-tree and
graph modules (every run needs them), then measures, in this order:

* ``auto``: :func:`choose_parameters` on the whole cloud, its trial grid given (``grid_at``), i.e. the
  measurements and the threshold's evidence beyond the voxelization the pipeline needs anyway (best of 3);
* ``auto+grid``: the same with the trial voxelization (best of 3);
* ``evidence``: :func:`attach_evidence` of the job's clean lattice (made once in the process, untimed) on
  the cloud, at the tolerance the job uses (best of 3);
* ``preview``: the first :func:`write_preview` of the process, the imports it needs included (what a
  ``towerskel run`` pays for its picture).

CPU seconds are the process's (every thread) from ``time.process_time``: on a loaded machine the
wall-clock seconds grow with the other jobs, the CPU seconds much less.  The table gives the median over
the repeats per tree, the ratio, and whether the two trees' results agree: the automatic choice's
measurements, resolution, threshold and reason; the evidence's summary figures and per-member attributes.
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchmark_pipeline as bp  # noqa: E402  (make_cloud, _env)


def child(cloud_path: str) -> dict:
    import copy

    import numpy as np
    import scipy.sparse.csgraph  # noqa: F401  - every run imports them: not this benchmark's subject
    import scipy.spatial  # noqa: F401

    from towerskel.core.autoparams import choose_parameters
    from towerskel.core.evidence import EVIDENCE_KEYS, attach_evidence, tolerance_from_measurements
    from towerskel.core.io import read_cloud
    from towerskel.core.job import JobSpec, run_job
    from towerskel.core.voxels import voxelize

    cloud = read_cloud(cloud_path)
    out = {"cpu": {}}

    def best(fn, n=3):
        times = []
        for _ in range(n):
            t = time.process_time()
            value = fn()
            times.append(time.process_time() - t)
        return min(times), value

    first = choose_parameters(cloud)
    grid = voxelize(cloud.xyz, first.resolution)
    out["cpu"]["auto"], auto = best(lambda: choose_parameters(cloud, grid_at=lambda r: grid))
    out["cpu"]["auto+grid"], _ = best(lambda: choose_parameters(cloud))
    out["auto"] = {"resolution": auto.resolution, "threshold": auto.threshold, "reason": auto.reason,
                   "regime": auto.regime, "measurements": auto.measurements}
    job = run_job(JobSpec(cloud=cloud, clean=True))
    meas = job.auto.measurements
    tol, how = tolerance_from_measurements(meas)
    lattice = job.clean

    def evidence():
        lat = copy.deepcopy(lattice)
        attach_evidence(lat, cloud, tol, spacing=meas.get("spacing"), how=how)
        return lat

    out["cpu"]["evidence"], lat = best(evidence)
    summary = dict(lat.meta["evidence"])
    summary.pop("seconds", None)
    out["evidence"] = {"summary": summary,
                       "attrs": {k: [None if isinstance(v, float) and v != v else v
                                     for v in np.asarray(lat.edge_attrs[k]).tolist()] for k in EVIDENCE_KEYS}}
    with tempfile.TemporaryDirectory() as tmp:
        t = time.process_time()
        from towerskel.core.plots import write_preview

        write_preview(Path(tmp) / "p.png", lat, cloud, title=os.path.basename(cloud_path))
        out["cpu"]["preview"] = time.process_time() - t
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cloud", help="binary PLY to use instead of the default tower")
    ap.add_argument("--points", type=float, default=6.2e6, help="points of the default tower (default 6.2e6)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--workdir", "--cache", dest="workdir", default=tempfile.gettempdir(),
                    help="where the default tower's PLY is cached (default: the temp folder)")
    ap.add_argument("--code", help="run TowerSkel from this source tree (a folder holding a 'towerskel' package)")
    ap.add_argument("--compare", metavar="DIR", help="also from this source tree, side by side")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child), default=float))
        return 0
    workdir = Path(args.workdir)
    cloud = Path(args.cloud) if args.cloud else bp.make_cloud(workdir, int(args.points), args.seed)
    trees = {"this": args.code} | ({"other": args.compare} if args.compare else {})
    envs = {}
    for name, code in trees.items():
        env = bp._env(code)
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(workdir / "towerskel_bench_pycache")
        envs[name] = env
    runs = {name: [] for name in trees}
    load0 = os.getloadavg()
    for _ in range(args.repeat):
        for name in trees:
            p = subprocess.run([sys.executable, __file__, "--child", str(cloud.resolve())], env=envs[name],
                               capture_output=True, text=True)
            if p.returncode:
                sys.stderr.write(p.stderr)
                return 1
            runs[name].append(json.loads(p.stdout.strip().splitlines()[-1]))
    load1 = os.getloadavg()
    label = {"this": args.code or "this tree", "other": args.compare}
    print(f"\ncloud: {cloud}; {args.repeat} fresh processes per tree, alternating; CPU seconds (every thread)")
    head = f"  {'part':<12}" + "".join(f" {label[n][-28:]:>28}" for n in trees)
    print(head + (f" {'this / other':>13} {'same result':>12}" if args.compare else ""))
    for part in ("auto", "auto+grid", "evidence", "preview"):
        med = {n: statistics.median(r["cpu"][part] for r in runs[n]) for n in trees}
        row = f"  {part:<12}" + "".join(f" {med[n]:28.3f}" for n in trees)
        if args.compare:
            key = "auto" if part.startswith("auto") else "evidence" if part == "evidence" else None
            same = "" if key is None else ("yes" if runs["this"][0][key] == runs["other"][0][key] else "NO")
            row += f" {med['this'] / med['other']:13.2f} {same:>12}"
        print(row)
    print(f"\nload average {load0[0]:.2f} before, {load1[0]:.2f} after; command: "
          f"{Path(sys.executable).name} {' '.join([Path(__file__).name] + (argv if argv is not None else sys.argv[1:]))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
