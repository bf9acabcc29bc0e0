"""``towerskel clean``: straight, classified members between joints."""

from __future__ import annotations

import time
from pathlib import Path

from . import common

NAME = "clean"
HELP = "clean lattice: straight members between joints, classified (from a cloud, or a raw lattice + its cloud)"
ORDER = 15
DESCRIPTION = """\
Turn the raw skeleton graph into straight members meeting at joints:
fit each chain with a robust line on its cloud points, split where it bends,
merge collinear pieces (also through junction clusters), place joints at the
least-squares intersection of the members that meet, remove spurs and noise,
bridge gaps, and classify members (leg, diagonal, horizontal, plan, other).

Either give a CLOUD (the pipeline runs first, resolution and threshold
automatic unless -r/-t are given) or --raw LATTICE (a raw lattice in the
text format or DXF) with --cloud CLOUD for the line fits (without a cloud
lines are fitted on the raw paths).  Writes <name>_clean.txt and
<name>_clean.dxf (one layer per class).

Every step can be switched off (--no-fit, --no-split, --no-merge,
--no-joints, --no-spurs, --no-gaps, --no-classify) and every length is in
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
             ("--no-classify", "classify"), ("--keep-ground", "drop_ground")]


def add_arguments(parser) -> None:
    parser.add_argument("cloud", metavar="CLOUD", nargs="?", help="point cloud (runs the pipeline first)")
    parser.add_argument("--raw", metavar="LATTICE", help="raw lattice (.txt or .dxf) instead of running the pipeline")
    parser.add_argument("--cloud", dest="fit_cloud", metavar="CLOUD", help="with --raw: the cloud for the line fits")
    parser.add_argument("--classes", metavar="CODE", type=int, nargs="+", help="keep only these LAS classification codes")
    parser.add_argument("-r", "--resolution", default="auto", help="voxel side in metres, or auto (default)")
    parser.add_argument("-t", "--threshold", default="auto", help="min points per voxel, or auto (default)")
    parser.add_argument("--axis", metavar="V", type=common.number, nargs=3, help="tower axis direction x y z (default: estimated)")
    g = parser.add_argument_group("cleaning parameters (metres and degrees)")
    for flag, dest, text in _FLOATS:
        g.add_argument(flag, dest=dest, metavar="X", type=common.number, help=text)
    s = parser.add_argument_group("switch steps off")
    for flag, dest in _SWITCHES:
        s.add_argument(flag, dest=dest, action="store_false", default=True, help=f"turn off: {dest.replace('_', ' ')}")
    parser.add_argument("--formats", nargs="+", choices=("txt", "dxf"), default=["txt", "dxf"], help="outputs (default both)")
    common.add_output_arguments(parser, "<name>_towerskel")
    common.add_quiet_argument(parser)


def clean_params_from_args(args):
    from ..clean import CleanParams

    kw = {dest: getattr(args, dest) for _, dest, _ in _FLOATS if getattr(args, dest) is not None}
    kw.update({dest: getattr(args, dest) for _, dest in _SWITCHES})
    if args.axis:
        kw["axis"] = tuple(args.axis)
    p = CleanParams(**kw)
    p.check()
    return p


def run(args) -> int:
    from ..clean import clean_lattice
    from ..errors import ParameterError
    from ..export.dxf import read_dxf, write_dxf
    from ..export.outputs import OutputSet
    from ..export.text_format import read_lattice_text, write_lattice_text
    from ..io import read_cloud
    from ..pipeline import PipelineParams, run_pipeline
    from ..voxels import check_resolution, check_threshold

    if not args.cloud and not args.raw:
        raise ParameterError("give a CLOUD, or --raw LATTICE (with --cloud CLOUD for the line fits)")
    if args.cloud and args.raw:
        raise ParameterError("give either a CLOUD or --raw LATTICE, not both (use --cloud for the raw lattice's cloud)")
    cp = clean_params_from_args(args)
    src = args.raw or args.cloud
    outdir = Path(args.outdir) if args.outdir else common.default_outdir(src)
    stem = common.cloud_stem(src)
    paths = {f: outdir / f"{stem}_clean.{f}" for f in args.formats}
    protect = [p for p in (args.cloud, args.raw, args.fit_cloud) if p]
    outputs = OutputSet(paths.values(), force=args.force, protect=protect)
    outputs.check()
    t_start = time.perf_counter()
    info = {}
    with common.make_progress(args) as progress:
        if args.raw:
            with progress.step("read"):
                raw = read_dxf(args.raw) if str(args.raw).lower().endswith(".dxf") else read_lattice_text(args.raw)
                cloud = read_cloud(args.fit_cloud, classes=args.classes) if args.fit_cloud else None
            for w in cloud.warnings if cloud is not None else []:
                common.warn(f"{cloud.source}: {w}")
            if args.resolution != "auto":
                cp.resolution = check_resolution(args.resolution)
            lat = clean_lattice(raw, cloud, cp, progress=progress)
        else:
            with progress.step("read"):
                cloud = read_cloud(args.cloud, classes=args.classes)
            for w in cloud.warnings:
                common.warn(f"{cloud.source}: {w}")
            r = None if args.resolution == "auto" else check_resolution(args.resolution)
            t = None if args.threshold == "auto" else check_threshold(args.threshold)
            res = run_pipeline(cloud, PipelineParams(resolution=r, threshold=t, clean=True, clean_params=cp),
                               progress=progress)
            lat = res.clean_lattice
            info = {"auto": res.auto, "timings": res.timings}
        outputs.prepare()
        header = {"stage": "clean lattice", "source": str(src)}
        written = []
        if "txt" in paths:
            written.append(write_lattice_text(lat, paths["txt"], header=header))
        if "dxf" in paths:
            written.append(write_dxf(lat, paths["dxf"]))
        outputs.record(written)
    if info.get("auto"):
        common.out(f"parameters: r = {info['auto']['resolution']:g} m, t = {info['auto']['threshold']} ({info['auto']['reason']})")
    counts = {}
    for c in lat.edge_class:
        counts[c or "unclassified"] = counts.get(c or "unclassified", 0) + 1
    common.out(f"clean lattice: {lat.n_nodes} nodes, {lat.n_edges} members ("
               + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + ")")
    if info.get("timings"):
        common.out("seconds: " + ", ".join(f"{k} {v:.2f}" for k, v in info["timings"].items()))
    for p in paths.values():
        common.out(f"wrote {p}")
    common.out(f"done in {time.perf_counter() - t_start:.1f} s")
    return 0
