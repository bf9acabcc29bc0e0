"""Benchmark the synthetic tower generator and the scorer.

For each point count: build the truth, sample the cloud (in memory), write it
as PLY with its truth (write_tower), and score the truth against itself and
against a 3 cm-jittered copy.  Prints one table; the peak resident memory of
the process is printed at the end.

    .venv/bin/python scripts/benchmark_synthetic.py                    # 6.2 M points, default tower
    .venv/bin/python scripts/benchmark_synthetic.py --points 1e6 6.2e6 --preset noisy

The machine is shared and noisy: "cpu s" (process time) is steadier than "wall s".
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

from towerskel.core.budget import own_peak_mb
from towerskel.core.lattice import Lattice
from towerskel.core.score import score_lattice
from towerskel.core.synthetic import build_tower, get_preset, sample_cloud, write_tower


def timed(fn, *a, **k):
    w, c = time.perf_counter(), time.process_time()
    out = fn(*a, **k)
    return out, time.perf_counter() - w, time.process_time() - c


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=float, nargs="+", default=[6.2e6])
    ap.add_argument("--preset", default="default")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    spec = get_preset(args.preset)
    rows = []
    truth, wb, cb = timed(build_tower, spec)
    rows.append(("build truth", "-", wb, cb))
    for n in (int(p) for p in args.points):
        _, w, c = timed(sample_cloud, truth, n, seed=args.seed)
        rows.append(("sample cloud", f"{n:,}", w, c))
        with tempfile.TemporaryDirectory() as tmp:
            res, w, c = timed(write_tower, tmp, spec, n_points=n, seed=args.seed)
            rows.append(("write_tower (sample + PLY + truth)", f"{n:,}", w, c))
    _, w, c = timed(score_lattice, truth, truth)
    rows.append(("score truth vs itself", f"{truth.n_edges} edges", w, c))
    rng = np.random.default_rng(0)
    jit = Lattice(truth.nodes + rng.normal(0, 0.03, truth.nodes.shape), truth.edges, truth.offset,
                  edge_class=truth.edge_class)
    _, w, c = timed(score_lattice, truth, jit, tolerances=[0.02, 0.05, 0.1])
    rows.append(("score jittered copy, 3 tolerances", f"{truth.n_edges} edges", w, c))
    print(f"preset {args.preset}, seed {args.seed}")
    print(f"{'stage':38s} {'size':>14s} {'wall s':>8s} {'cpu s':>8s}")
    print("-" * 71)
    for name, size, w, c in rows:
        print(f"{name:38s} {size:>14s} {w:8.2f} {c:8.2f}")
    print(f"peak resident memory: {own_peak_mb():.0f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
