"""``towerskel sweep``: the method's two tables over resolutions x thresholds."""

from __future__ import annotations

from pathlib import Path

from . import common

NAME = "sweep"
HELP = "try several resolutions x thresholds; print and write (CSV) the method's two tables"
ORDER = 20
DESCRIPTION = f"""\
Run the pipeline for every resolution R and every threshold T and print the
method's two tables:
  per resolution:              grid dimensions, active voxels, mean and max
                               points per active voxel;
  per (resolution, threshold): accepted points, rejected points, nodes, beams.
The cloud is voxelized once per resolution and reused across thresholds.
Both tables are written as CSV: <name>_sweep_voxels.csv, <name>_sweep_counts.csv
(in DIR, default ./<cloud name>_towerskel/).  No lattice files are written:
pick the parameters here, then `towerskel run` with them.

examples:
  towerskel sweep tower.ply -r 0.05 0.1 -t 1 5 10
  towerskel sweep pylon.laz --classes 15 -r 0.2 0.3 0.5 -t 1 2 3 -o sweep_out

{common.UNITS_NOTE}
"""


def add_arguments(parser) -> None:
    common.add_cloud_argument(parser)
    parser.add_argument("-r", "--resolution", metavar="R", type=common.number, nargs="+", required=True,
                        help="voxel sides in metres, e.g. -r 0.05 0.1")
    parser.add_argument("-t", "--threshold", metavar="T", type=common.number, nargs="+", required=True,
                        help="thresholds in points per voxel, e.g. -t 1 5 10")
    parser.add_argument("--min-branch", metavar="N", type=common.number, default=0,
                        help="prune end branches of at most N voxels (default 0: keep all)")
    common.add_output_arguments(parser, "./<cloud name>_towerskel")
    common.add_quiet_argument(parser)


def _rows(result):
    """(voxel rows, count rows) from run_sweep's result (iterable as the two lists)."""
    stats, counts = result
    vox = [common.voxel_row(r) for r in stats]
    cnt = []
    for r in counts:
        row = common.count_row(r)
        row["kept_voxels"] = int(r.get("kept_voxels", 0))
        row["warning"] = r.get("warning", "")
        cnt.append(row)
    return vox, cnt


def run(args) -> int:
    from ..export.outputs import OutputSet
    from ..sweep import run_sweep

    resolutions = common.check_resolutions(args.resolution)
    thresholds = common.check_thresholds(args.threshold)
    min_branch = common.check_min_branch(args.min_branch)
    common.check_cloud_path(args.cloud)
    outdir = Path(args.outdir) if args.outdir else common.default_outdir(args.cloud)
    stem = common.cloud_stem(args.cloud)
    vox_csv, counts_csv = outdir / f"{stem}_sweep_voxels.csv", outdir / f"{stem}_sweep_counts.csv"
    outputs = OutputSet([vox_csv, counts_csv], force=args.force, protect=[args.cloud])
    outputs.check()

    with common.make_progress(args) as progress:
        cloud = common.read_input(args, progress)
        result = run_sweep(cloud, resolutions, thresholds, min_branch_length=min_branch, progress=progress)
    vox_rows, count_rows = _rows(result)

    outputs.prepare()
    common.write_csv(vox_csv, common.VOXEL_CSV, vox_rows)
    common.write_csv(counts_csv, [c for c, _ in common.COUNT_COLUMNS] + ["kept_voxels"], count_rows)
    outputs.record()

    common.out(common.describe_cloud(cloud))
    common.out()
    common.out(common.voxel_table(vox_rows))
    common.out()
    common.out(common.count_table(count_rows))
    for r in count_rows:
        if r["warning"]:
            common.warn(f"r = {r['resolution']:g} m, t = {r['threshold']}: {r['warning']}")
    common.out()
    common.out(f"wrote {vox_csv}")
    common.out(f"wrote {counts_csv}")
    return 0
