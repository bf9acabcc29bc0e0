#!/usr/bin/env python3
"""Benchmark cloud-to-cloud distances (towerskel.core.survey.c2c) on two synthetic strips.

    .venv/bin/python scripts/benchmark_c2c.py            # 0.5 M, 1 M, 2 M points per strip
    .venv/bin/python scripts/benchmark_c2c.py -n 2000000

Each strip samples the same set of tower-like surfaces (open cylinders and
plates, ~35 m tall, at national-grid coordinates, different offsets), the
second shifted by 1 cm.  Prints, per size: seconds for C2C without and with
--max-dist, the baseline of building one cKDTree of the same size and one
plain query (the ratio says how much overhead the overlap / chunking adds),
peak traced memory (MB) and the mean distance found.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np
from scipy.spatial import cKDTree

from towerskel.core.cloud import PointCloud
from towerskel.core.survey import c2c


def strip(n: int, rng, shift: float, offset) -> PointCloud:
    k = n // 4
    out = []
    for cx, cy in ((0, 0), (6, 0), (6, 6), (0, 6)):  # four legs: cylinders r = 0.1 m, 35 m
        a = rng.uniform(0, 2 * np.pi, k)
        z = rng.uniform(0, 35, k)
        r = 0.1 + shift
        out.append(np.c_[cx + r * np.cos(a), cy + r * np.sin(a), z])
    g = np.vstack(out) + np.array([229_100.0, 579_200.0, 5.0])
    return PointCloud(g - offset, offset=np.asarray(offset, float))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, nargs="+", default=[500_000, 1_000_000, 2_000_000])
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print(f"{'points':>10} {'c2c_s':>7} {'c2c_maxd_s':>10} {'kdtree+query_s':>14} {'ratio':>6} {'peak_MB':>8} {'mean_cm':>8}")
    for n in args.n:
        a = strip(n, rng, 0.0, (229_000.0, 579_000.0, 0.0))
        b = strip(n, rng, 0.01, (229_100.0, 579_200.0, 0.0))
        t0 = time.perf_counter()
        tree = cKDTree(b.xyz + (b.offset - a.offset), leafsize=32, balanced_tree=False, compact_nodes=False)
        tree.query(a.xyz, k=1, workers=-1)
        base = time.perf_counter() - t0
        del tree
        tracemalloc.start()
        r1 = c2c(a, b)
        peak = tracemalloc.get_traced_memory()[1] / 1e6
        tracemalloc.stop()
        r2 = c2c(a, b, max_dist=0.05)
        print(f"{n:>10,} {r1['seconds']:>7.2f} {r2['seconds']:>10.2f} {base:>14.2f} {r1['seconds'] / base:>6.2f} "
              f"{peak:>8.0f} {r2['mean_cm']:>8.3f}")


if __name__ == "__main__":
    main()
