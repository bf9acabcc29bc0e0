"""``towerskel run``: the whole job on one cloud -> DXF, lattice text file, JSON report."""

from __future__ import annotations

import time
from pathlib import Path

from . import arguments, summary

NAME = "run"
HELP = "cloud -> voxels -> filter -> skeleton -> graph -> DXF, text lattice and JSON report"
ORDER = 10
FAST_EXIT = True  # from the command line the process ends without the interpreter's teardown (cli.main)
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
  <name>_preview.png    front, side and plan view of the lattice over the
                        thinned cloud, clean members coloured by class
                        (--no-plots: none)
  with --clean also <name>_clean.dxf / _clean.txt: straight members between
  joints, one DXF layer per member class (BEAMS_LEG, BEAMS_DIAGONAL, ...),
  and on request (--formats ... ifc opensees std) <name>_clean.ifc (IFC4X3:
  members with profiles sized in the cloud, joints, georeference),
  <name>_clean_opensees.py (a runnable OpenSees model) and <name>_clean.std
  (STAAD.Pro input).
Existing files are only replaced when towerskel wrote them and nobody changed
them since; anything else (a lattice edited by hand) needs --force.

examples:
  towerskel run tower.ply                      parameters measured from the cloud
  towerskel run tower.ply -r 0.05 -t 5 -o out  voxel side 5 cm, keep voxels with >= 5 points
  towerskel run tower.ply --clean              also the clean lattice of classified members
  towerskel run tower.laz --clean --formats dxf txt json ifc opensees std
                                               ... and its IFC, OpenSees and STAAD models
  towerskel run pylon.laz --classes 15 --clean
                                               an airborne scan: automatic parameters
                                               (sparse), the pylon's structure fitted to
                                               the points (docs/sparse-pylons.md)

{arguments.UNITS_NOTE}
"""


def add_arguments(parser) -> None:
    arguments.add_cloud_argument(parser)
    arguments.add_pipeline_arguments(parser)
    parser.add_argument("--clean", action="store_true",
                        help="also build the clean lattice (straight, classified members between joints)")
    arguments.add_format_arguments(parser)
    arguments.add_measured_only_argument(parser)
    arguments.add_appliance_arguments(parser)
    arguments.add_bim_arguments(parser)
    arguments.add_output_arguments(parser, "./<cloud name>_towerskel")
    arguments.add_plots_argument(parser, "the preview image <name>_preview.png", needs="")
    arguments.add_quiet_argument(parser)


def run(args) -> int:
    from ..errors import ParameterError
    from ..job import JobSpec, output_paths, run_job

    t_start = time.perf_counter()
    bim = [f for f in args.formats if f in arguments.CLEAN_FORMATS]
    if bim and not args.clean:
        raise ParameterError(f"--formats {' '.join(bim)} write models of the clean lattice: add --clean")
    bim_options = arguments.bim_options(args) if bim else None
    if args.measured_only and not args.clean:
        raise ParameterError("--measured-only chooses the clean lattice's members: add --clean")
    from ..crs import check_crs

    crs = check_crs(args.crs, "--crs")
    if crs and "ifc" not in bim and not (args.appliances or args.contract):
        raise ParameterError("--crs is the IFC's georeference and the appliances' true north: add ifc to --formats "
                             "or --appliances (with --clean)")
    params = arguments.pipeline_params(args)
    min_part = arguments.min_part(args)
    arguments.check_cloud_path(args.cloud)
    outdir = Path(args.outdir) if args.outdir else arguments.default_outdir(args.cloud)
    formats = list(args.formats) + (["png"] if arguments.plots_wanted(args, matplotlib=False) else [])
    appliances = arguments.appliance_option(args)
    if appliances is not None and not args.clean:
        raise ParameterError("--appliances and --contract are taken on the clean lattice: add --clean")
    paths = output_paths(outdir, arguments.cloud_stem(args.cloud), formats, clean=args.clean,
                         appliances=appliances is not None)
    spec = JobSpec(cloud=args.cloud, classes=args.classes, params=params, clean=args.clean, outputs=paths,
                   force=args.force, protect=(args.cloud,), min_part_extent=min_part, bim=bim_options,
                   stream=args.stream, units=args.units, crs=crs, measured_only=args.measured_only,
                   appliances=appliances)
    with arguments.make_progress(args) as progress:
        job = run_job(spec, progress)
    summary.warn_cloud(job.cloud)
    summary.print_parameters(job)
    summary.print_run_summary(job, t_start)
    if job.bim is not None:
        summary.print_bim_summary(job.bim)
    return 0
