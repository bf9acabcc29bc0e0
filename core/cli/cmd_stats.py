"""``towerskel stats``: the voxel statistics of a cloud, fast (no skeleton)."""

from __future__ import annotations

import argparse
from pathlib import Path

from . import arguments, summary

NAME = "stats"
HELP = "voxel statistics of a cloud per resolution (grid size, active voxels, points per voxel)"
ORDER = 30
DESCRIPTION = f"""\
Voxelize the cloud at one or more resolutions and print the method's
statistics row for each: grid dimensions X x Y x Z (voxels), active voxels
(holding at least one point), mean and max points per active voxel.
No skeleton is computed, so this is quick: use it to pick the resolution and
the threshold (a threshold near the mean points per voxel removes noise;
much higher opens gaps in thin members).

examples:
  towerskel stats tower.ply                      default resolution 0.05 m
  towerskel stats tower.laz -r 0.03 0.05 0.1     three resolutions
  towerskel stats pylon.laz --classes 15 -r 0.2 --csv stats.csv

{arguments.UNITS_NOTE}
"""


def add_arguments(parser) -> None:
    arguments.add_cloud_argument(parser)
    parser.add_argument("-r", "--resolution", metavar="R", type=arguments.number, nargs="+", default=[0.05],
                        help="voxel side(s) in metres (default 0.05)")
    parser.add_argument("--stream", action=argparse.BooleanOptionalAction, default=None,
                        help="read the cloud in blocks, once per resolution: memory grows with the occupied "
                             "voxels, not the points (default: for files of 20 M points or more)")
    parser.add_argument("--csv", metavar="FILE", help="also write the table as CSV to FILE")
    parser.add_argument("--force", action="store_true", help="overwrite FILE even if edited by hand")
    arguments.add_quiet_argument(parser)


def run(args) -> int:
    from ..export.outputs import OutputSet
    from ..export.tables import write_csv
    from ..errors import about
    from ..voxels import voxelize

    resolutions = arguments.check_resolutions(args.resolution)
    arguments.check_cloud_path(args.cloud)
    outputs = OutputSet([args.csv], force=args.force, protect=[args.cloud]) if args.csv else None
    if outputs:
        outputs.check()
    rows = []
    with arguments.make_progress(args) as progress:
        streamed = _open_streamed(args, progress)
        cloud = arguments.read_input(args, progress) if streamed is None else streamed.sample((1,))
        for r in resolutions:
            with progress.step(f"voxelize {r:g}"):
                with about(cloud.source):
                    grid = voxelize(cloud.xyz, r) if streamed is None else streamed.voxelize(r)
                    rows.append(summary.voxel_row(grid.stats()))
    summary.out(summary.describe_cloud(cloud))
    summary.out(summary.voxel_table(rows))
    if outputs:
        outputs.prepare()
        write_csv(Path(args.csv), summary.VOXEL_CSV, rows)
        outputs.record()
        summary.out(f"wrote {args.csv}")
    return 0


def _open_streamed(args, progress):
    """The cloud as a :class:`~towerskel.core.stream.StreamedCloud` when it is read in blocks, else None."""
    from .. import stream
    from ..io.chunks import declared_points
    from .summary import warn_cloud

    want = args.stream
    if want is None:
        n = declared_points(args.cloud)
        want = n is not None and n >= stream.STREAM_MIN_POINTS
    if not want:
        return None
    try:
        with progress.step("read"):
            sc = stream.StreamedCloud.open(args.cloud, args.classes, sample_sizes=(1,), units=args.units)
    except stream.NotStreamable:
        return None
    warn_cloud(sc.sample((1,)))
    return sc
