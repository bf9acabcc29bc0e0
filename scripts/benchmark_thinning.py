#!/usr/bin/env python3
"""The Lee thinning over the occupied voxels (core/lee_sparse.py, numba) against scikit-image's kernel.

    .venv/bin/python scripts/benchmark_thinning.py                         # default tower, 2 / 3 / 5 cm
    .venv/bin/python scripts/benchmark_thinning.py --cloud tower.ply --resolutions 0.02 0.01

For each resolution the cloud's voxels holding at least the automatic threshold's count (or
``--threshold``) are put in their bordered box and thinned once by each kernel (scikit-image's
``_compute_thin_image`` on the dense box, ``lee_sparse.thin_keys`` on the voxel list), then the
skeleton stage (``skeletonize_voxels``: both thinnings, the repair) runs with each
(``TOWERSKEL_SPARSE_LEE=0`` / ``=1``).  The table: box and kept voxels, seconds of each, and whether the
skeletons are identical (they must be).  In one process, kernels alternating; numba's import and its
kernel's compilation or cache load are done first and not counted (the command line pays them once
per process when a box of at least ``lee_sparse.MIN_BOX_VOXELS`` is thinned).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cloud", help="cloud file (default: the 6.2 M-point default tower, cached under --workdir)")
    ap.add_argument("--resolutions", type=float, nargs="+", default=[0.02, 0.03, 0.05])
    ap.add_argument("--threshold", type=int, help="points per kept voxel (default: the automatic choice)")
    ap.add_argument("--workdir", default=tempfile.gettempdir())
    args = ap.parse_args(argv)

    from towerskel.core import lee_sparse
    from towerskel.core.autoparams import MIN_PART_EXTENT, choose_threshold
    from towerskel.core.io import read_cloud
    from towerskel.core.skeleton import _thin_padded, skeletonize_voxels
    from towerskel.core.voxels import voxelize

    if args.cloud:
        path = Path(args.cloud)
    else:
        import benchmark_pipeline as bp

        path = bp.make_cloud(Path(args.workdir), 6_200_000, 0)
    cloud = read_cloud(str(path))
    t0 = time.perf_counter()
    if lee_sparse._load() is None:
        raise SystemExit("the sparse kernel needs numba (pip install numba)")
    print(f"numba import and kernel load (not counted below): {time.perf_counter() - t0:.2f} s")
    print(f"\ncloud {path} ({len(cloud):,} points); load average {os.getloadavg()[0]:.2f}\n")
    print(f"{'r m':>6} {'t':>4} {'box voxels':>12} {'kept':>9} {'skimage s':>10} {'sparse s':>9} "
          f"{'stage skimage s':>16} {'stage sparse s':>15} {'same':>5}")
    for r in args.resolutions:
        grid = voxelize(cloud.xyz, r)
        t = args.threshold if args.threshold is not None else choose_threshold(grid, MIN_PART_EXTENT)[0]
        kept = grid.filter(t)
        ijk = kept.ijk()
        lo = ijk.min(axis=0)
        box = np.zeros(tuple(int(v) for v in ijk.max(axis=0) - lo + 3), dtype=bool)
        box[tuple((ijk - lo + 1).T)] = True
        t1 = time.perf_counter()
        a = np.flatnonzero(_thin_padded(box.copy()))
        t2 = time.perf_counter()
        dense = box.copy()
        b = lee_sparse.thin_keys(dense, np.flatnonzero(dense))
        t3 = time.perf_counter()
        stage = {}
        for flag in ("0", "1"):
            os.environ["TOWERSKEL_SPARSE_LEE"] = flag
            s0 = time.perf_counter()
            stage[flag] = (skeletonize_voxels(kept), time.perf_counter() - s0)
        os.environ.pop("TOWERSKEL_SPARSE_LEE")
        same = np.array_equal(a, b) and np.array_equal(stage["0"][0].ijk, stage["1"][0].ijk)
        print(f"{r:>6g} {t:>4} {box.size:>12,} {kept.n_kept:>9,} {t2 - t1:>10.3f} {t3 - t2:>9.3f} "
              f"{stage['0'][1]:>16.3f} {stage['1'][1]:>15.3f} {'yes' if same else 'NO':>5}", flush=True)
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}; command: {Path(sys.executable).name} "
          f"{' '.join([Path(__file__).name] + (argv if argv is not None else sys.argv[1:]))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
