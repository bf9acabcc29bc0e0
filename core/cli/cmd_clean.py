"""``towerskel clean``: straight, classified members between joints."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from . import arguments, summary

NAME = "clean"
HELP = "clean lattice: straight members between joints, classified (from a cloud, or a raw lattice + its cloud)"
ORDER = 15
DESCRIPTION = """\
Turn the raw skeleton graph into straight members meeting at joints:
fit each chain with a robust line on its cloud points, split where it bends,
merge collinear pieces (also through junction clusters), place joints at the
least-squares intersection of the members that meet, remove spurs and noise,
bridge gaps, and classify members (leg, diagonal, horizontal, plan, arm, other).

Either give a CLOUD (the pipeline runs first, resolution and threshold
automatic unless -r/-t are given) or --raw LATTICE (a raw lattice in the
text format or DXF) with --cloud CLOUD for the line fits (without a cloud
lines are fitted on the raw paths).  Writes <name>_clean.txt and
<name>_clean.dxf (one layer per class).

Every step can be switched off (--no-fit, --no-split, --no-merge,
--no-joints, --no-spurs, --no-gaps, --no-classify, --no-leg-fill) and every length is in
metres, every angle in degrees (all listed below).

"sparse r": a resolution above 0.15 m (sparse airborne laser clouds, where a voxel stands
for the point spacing, not the member width) scales the lengths by smaller multiples.

examples:
  towerskel clean tower.ply                       automatic parameters, clean lattice
  towerskel clean tower.ply -r 0.05 -t 4 --max-gap 0.5
  towerskel clean --raw out/tower_lattice.txt --cloud tower.ply -o cleaned
"""

_FLOATS = [
    ("--point-radius", "point_radius", "cloud points within this distance of a chain support its line (m; default 2.5 x r, sparse r: 1 x r)"),
    ("--split-deviation", "split_deviation", "split a chain deviating more than this from its chord (m; default 2 x r, sparse r: 1 x r)"),
    ("--split-angle", "split_angle", "keep a split only where the chain turns by more than this (deg; default 8)"),
    ("--merge-angle", "merge_angle", "max angle between pieces of one member (deg; default 6)"),
    ("--merge-offset", "merge_offset", "max lateral offset between pieces of one member (m; default 2 x r)"),
    ("--joint-radius", "joint_radius", "junction nodes / joints closer than this are one joint (m; default max(3 r, 0.1), sparse r: 2 r)"),
    ("--min-member", "min_member_length", "members shorter than this are junction fragments (m; default max(8 r, 0.4), sparse r: 2 r)"),
    ("--spur-length", "spur_length", "dangling pieces shorter than this are spurs (m; default max(6 r, 0.25), sparse r: 1.5 r)"),
    ("--min-component", "min_component_length", "parts with less total length are noise (m; default 1, sparse r: 4 r)"),
    ("--max-gap", "max_gap", "longest gap bridged along a member (m; default 1, sparse r: 4 r)"),
    ("--gap-angle", "gap_angle", "max angle between a gap and its members (deg; default 10)"),
    ("--leg-angle", "leg_angle", "legs are within this angle of the tower axis (deg; default 15)"),
    ("--horizontal-angle", "horizontal_angle", "horizontal / plan members within this angle of the plane across the axis (deg; default 10)"),
    ("--face-tolerance", "face_tolerance", "max distance of a member's ends from a face plane (m; default max(4 r, 0.15), sparse r: 1.5 r)"),
    ("--ground-band", "ground_band", "'other'/'plan' members this close above the legs' foot or below are ground (m; default 0.3)"),
]
_SWITCHES = [("--no-fit", "fit_lines"), ("--no-split", "split_bends"), ("--no-merge", "merge_collinear"),
             ("--no-joints", "place_joints"), ("--no-spurs", "remove_spurs"), ("--no-gaps", "bridge_gaps"),
             ("--no-classify", "classify"), ("--keep-ground", "drop_ground"), ("--no-leg-fill", "fill_legs")]


def add_arguments(parser) -> None:
    parser.add_argument("cloud", metavar="CLOUD", nargs="?", help="point cloud (runs the pipeline first)")
    parser.add_argument("--raw", metavar="LATTICE", help="raw lattice (.txt or .dxf) instead of running the pipeline")
    parser.add_argument("--cloud", dest="fit_cloud", metavar="CLOUD", help="with --raw: the cloud for the line fits")
    parser.add_argument("--classes", metavar="CODE", type=int, nargs="+", help="keep only these LAS classification codes")
    arguments.add_units_argument(parser)
    parser.add_argument("-r", "--resolution", default="auto", help="voxel side in metres, or auto (default)")
    parser.add_argument("-t", "--threshold", default="auto", help="min points per voxel, or auto (default)")
    parser.add_argument("--stream", action=argparse.BooleanOptionalAction, default=None,
                        help="read the cloud in blocks (memory grows with the occupied voxels, not the points; "
                             "the same lattice); default: for very large files")
    parser.add_argument("--min-part", metavar="M", default="auto",
                        help="drop parts of the kept voxels shorter than M metres before thinning (0: off; "
                             "default auto: 1 m when the parameters are chosen for a dense cloud)")
    parser.add_argument("--axis", metavar="V", type=arguments.number, nargs=3, help="tower axis direction x y z (default: estimated)")
    g = parser.add_argument_group("cleaning parameters (metres and degrees)")
    for flag, dest, text in _FLOATS:
        g.add_argument(flag, dest=dest, metavar="X", type=arguments.number, help=text)
    s = parser.add_argument_group("switch steps off")
    for flag, dest in _SWITCHES:
        s.add_argument(flag, dest=dest, action="store_false", default=True, help=f"turn off: {dest.replace('_', ' ')}")
    parser.add_argument("--formats", nargs="+", choices=("txt", "dxf"), default=["txt", "dxf"], help="outputs (default both)")
    arguments.add_measured_only_argument(parser)
    arguments.add_output_arguments(parser, "<name>_towerskel")
    arguments.add_quiet_argument(parser)


#: the longest length a clean option takes (m): no tower member, gap or part is longer
MAX_LENGTH_M = 1000.0


def clean_params_from_args(args):
    from ..clean import CleanParams

    for flag, dest, text in _FLOATS:  # a finite length (at most a kilometre) or angle (CleanParams checks the rest)
        if "(deg" in text:
            arguments.check_finite(getattr(args, dest), flag, 0.0, 90.0, "an angle in degrees")
        else:
            arguments.check_finite(getattr(args, dest), flag, 0.0, MAX_LENGTH_M, "a length in metres")
    if args.axis:
        for v in args.axis:
            arguments.check_finite(v, "--axis", what="a finite direction component")
    kw = {dest: getattr(args, dest) for _, dest, _ in _FLOATS if getattr(args, dest) is not None}
    kw.update({dest: getattr(args, dest) for _, dest in _SWITCHES})
    if args.axis:
        kw["axis"] = tuple(args.axis)
    p = CleanParams(**kw)
    p.check()
    return p


def run(args) -> int:
    from ..errors import ParameterError
    from ..job import JobSpec, run_job
    from ..pipeline import PipelineParams

    if not args.cloud and not args.raw:
        raise ParameterError("give a CLOUD, or --raw LATTICE (with --cloud CLOUD for the line fits)")
    if args.cloud and args.raw:
        raise ParameterError("give either a CLOUD or --raw LATTICE, not both (use --cloud for the raw lattice's cloud)")
    cp = clean_params_from_args(args)
    if args.raw:  # no pipeline: the resolution is the raw lattice's unless given
        r = arguments.parse_auto(args.resolution, arguments.check_resolution, "resolution")
        params = PipelineParams(resolution=None, threshold=None)
        if r != "auto":
            cp.resolution = r
    else:
        params = arguments.pipeline_params(args)
    src = args.raw or args.cloud
    outdir = Path(args.outdir) if args.outdir else arguments.default_outdir(src)
    stem = arguments.cloud_stem(src)
    paths = {f"clean_{f}": outdir / f"{stem}_clean.{f}" for f in args.formats}
    spec = JobSpec(cloud=args.fit_cloud if args.raw else args.cloud, raw=args.raw, classes=args.classes,
                   params=params, clean=True, clean_params=cp, outputs=paths, force=args.force,
                   min_part_extent=None if args.raw else arguments.min_part(args),
                   protect=tuple(p for p in (args.cloud, args.raw, args.fit_cloud) if p), stream=args.stream,
                   units=args.units, measured_only=args.measured_only)
    t_start = time.perf_counter()
    with arguments.make_progress(args) as progress:
        job = run_job(spec, progress)
    summary.warn_cloud(job.cloud)
    summary.print_parameters(job)
    summary.print_clean_summary(job.clean)
    if args.raw:
        _warn_sparse_raw(job, args.raw)
    summary.print_quality(job)
    if job.pipeline is not None:
        summary.out("seconds: " + ", ".join(f"{k} {v:.2f}" for k, v in job.timings.items()))
    for p in job.written.values():
        summary.out(f"wrote {p}")
    summary.print_earlier_files(job.written.values())
    summary.out(f"done in {time.perf_counter() - t_start:.1f} s")
    return 0


def _warn_sparse_raw(job, raw: str) -> None:
    """A raw lattice of a sparse scan cleaned alone: say that the cloud's own run does more.  ``clean --raw``
    cleans the voxel skeleton it is given; from the cloud, ``run --clean`` (and ``clean CLOUD``) also traces the
    members in the points and fits the pylon, and keeps the lattice the points back best (the AHN pylon: 44
    members, 27 inferred, against 285 from the cloud)."""
    from ..clean.params import SPARSE_RESOLUTION

    lat = job.clean
    r = (lat.meta or {}).get("resolution") if lat is not None else None
    if r is None or not float(r) > SPARSE_RESOLUTION:
        return
    summary.warn(f"{raw}: the raw lattice of a sparse scan (r = {float(r):.2f} m): 'clean --raw' cleans its voxel "
                 "skeleton alone; 'towerskel run CLOUD --clean' also traces the members in the points and fits the "
                 "pylon, and keeps the lattice the points back best")

