"""``towerskel run``: the whole job on one cloud -> DXF, lattice text file, JSON report."""

from __future__ import annotations

import time
from pathlib import Path

from . import common

NAME = "run"
HELP = "cloud -> voxels -> filter -> skeleton -> graph -> DXF, text lattice and JSON report"
ORDER = 10
DESCRIPTION = f"""\
Run the whole method on one point cloud:
  1. voxelize (voxel side R, grid origin at the cloud's minimum corner),
  2. drop voxels holding fewer than T points,
  3. thin the kept voxels to a 1-voxel skeleton (Lee 1994, 3-D),
  4. turn the skeleton into a graph: end/junction voxels -> nodes (at the
     centre of mass of their points), voxel chains -> beams,
  5. write the outputs and print the voxel statistics and the counts.

Outputs (in DIR, default ./<cloud name>_towerskel/):
  <name>_lattice.dxf    layers NODES (points), BEAMS (lines), PATHS (3-D polylines)
  <name>_lattice.txt    the TowerSkel lattice text format (nodes, beams, paths)
  <name>_report.json    every statistic and the seconds per stage
  with --clean also <name>_clean.dxf / _clean.txt: straight members between
  joints, one DXF layer per member class (BEAMS_LEG, BEAMS_DIAGONAL, ...).
Existing files are only replaced when towerskel wrote them and nobody changed
them since; anything else (a lattice edited by hand) needs --force.

examples:
  towerskel run tower.ply                      parameters measured from the cloud
  towerskel run tower.ply -r 0.05 -t 5 -o out  voxel side 5 cm, keep voxels with >= 5 points
  towerskel run tower.ply --clean              also the clean lattice of classified members
  towerskel run pylon.laz --classes 15 -r 0.25 -t 1 --min-branch 2

{common.UNITS_NOTE}
"""


def add_arguments(parser) -> None:
    common.add_cloud_argument(parser)
    common.add_pipeline_arguments(parser)
    parser.add_argument("--clean", action="store_true",
                        help="also build the clean lattice (straight, classified members between joints)")
    common.add_format_arguments(parser)
    common.add_output_arguments(parser, "./<cloud name>_towerskel")
    common.add_quiet_argument(parser)


def run(args) -> int:
    from ..export.outputs import OutputSet
    from ..voxels import check_resolution, check_threshold

    t_start = time.perf_counter()
    resolution = common.parse_auto(args.resolution, check_resolution, "resolution")
    threshold = common.parse_auto(args.threshold, check_threshold, "threshold")
    min_branch = common.check_min_branch(args.min_branch)
    common.check_cloud_path(args.cloud)
    outdir = Path(args.outdir) if args.outdir else common.default_outdir(args.cloud)
    paths = common.output_paths(outdir, common.cloud_stem(args.cloud), args.formats, args.clean)
    outputs = OutputSet(paths.values(), force=args.force, protect=[args.cloud])
    outputs.check()  # before any work: a refused run costs nothing

    with common.make_progress(args) as progress:
        t0 = time.perf_counter()
        cloud = common.read_input(args, progress)
        pre = {"read": time.perf_counter() - t0}
        resolution, threshold, reason, measured = common.resolve_parameters(cloud, resolution, threshold,
                                                                            progress, timings=pre)
        extra = {"parameters_reason": reason, "auto_measurements": measured} if reason else {}
        result, cleaned, report = common.run_job(cloud, resolution, threshold, min_branch, paths, outputs, progress,
                                                 clean=args.clean, extra_report=extra, pre_timings=pre)
    if reason:
        common.out(f"parameters: r = {resolution:g} m, t = {threshold} ({reason})")
    common.print_run_summary(cloud, result, cleaned, report, paths, t_start)
    return 0
