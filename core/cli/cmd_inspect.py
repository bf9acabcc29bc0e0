"""``towerskel inspect``: plumb, twist, leg straightness, members and antennas, as an HTML report and JSON."""

from __future__ import annotations

import time
from pathlib import Path

from . import arguments, summary

NAME = "inspect"
HELP = "inspection report (HTML + JSON): plumb and twist per level, leg bow, member table, antennas"
ORDER = 17
DESCRIPTION = """\
Inspect a tower: from a CLOUD (the pipeline and the clean lattice run first,
parameters automatic unless -r/-t are given; the clean lattice is written
too) or from a classified LATTICE (the text format or DXF a clean run wrote)
with --cloud CLOUD for what needs the points (leg bow, member widths and
support, antennas; without it plumb and twist come from the lattice's nodes).

Writes <name>_inspection.html (one self-contained file: summary, elevation
views of the lattice over the cloud, plumb plot with the H/400 envelope,
twist plot, bow per leg panel, member table, antenna table) and
<name>_inspection.json with the same numbers.

Plumb: each level's centre (the mean of its legs) against the base centre's
vertical (the cloud's z axis), limit height/400 (TIA-222); twist of each
level's faces from the base's, limit 0.5 degree per 10 ft and 5 degrees
overall.  Azimuths are clockwise from +y: grid north of the cloud's CRS
when it has one, else the cloud's own +y axis.

examples:
  towerskel inspect tower.ply                           cloud: pipeline, clean lattice, report
  towerskel inspect out/tower_clean.txt --cloud tower.ply -o report
  towerskel inspect tower.ply --plumb-ratio 250         an older H/250 tolerance
"""


def add_arguments(parser) -> None:
    parser.add_argument("input", metavar="CLOUD|LATTICE", help="a point cloud, or a clean lattice (.txt or .dxf)")
    parser.add_argument("--cloud", dest="fit_cloud", metavar="CLOUD",
                        help="with a LATTICE: its cloud (leg bow, member widths and support, antennas)")
    parser.add_argument("--classes", metavar="CODE", type=int, nargs="+", help="keep only these LAS classification codes")
    arguments.add_units_argument(parser)
    arguments.add_pipeline_arguments(parser)
    g = parser.add_argument_group("tolerances (default TIA-222)")
    g.add_argument("--plumb-ratio", metavar="N", type=arguments.number, default=400.0,
                   help="plumb limit height/N (default 400)")
    g.add_argument("--twist-per-10ft", metavar="DEG", type=arguments.number, default=0.5,
                   help="twist limit per 10 ft (3.048 m) between two levels (default 0.5)")
    g.add_argument("--twist-total", metavar="DEG", type=arguments.number, default=5.0,
                   help="twist limit over the height (default 5)")
    parser.add_argument("--name", metavar="STEM", help="file name stem of the outputs (default: the input's)")
    arguments.add_output_arguments(parser, "<name>_towerskel")
    arguments.add_quiet_argument(parser)


def is_lattice_file(path) -> bool:
    """A .dxf, or a text file that starts with the lattice text format's signature."""
    from ..export.text_format import SIGNATURE

    p = Path(path)
    if p.suffix.lower() == ".dxf":
        return True
    if p.suffix.lower() != ".txt" or not p.is_file():
        return False
    with open(p, "r", encoding="utf-8", errors="replace") as fh:
        return fh.readline().startswith(SIGNATURE)


def run(args) -> int:
    from ..errors import ParameterError
    from ..export.outputs import OutputSet
    from ..inspection import Limits, inspect_tower
    from ..inspection.report_html import write_inspection_html
    from ..job import JobSpec, run_job
    from ..report import write_json_report
    from ..survey.plots import require_matplotlib

    require_matplotlib()
    limits = Limits(args.plumb_ratio, args.twist_per_10ft, args.twist_total)
    arguments.check_cloud_path(args.input)
    lattice_in = is_lattice_file(args.input)
    if args.fit_cloud and not lattice_in:
        raise ParameterError("--cloud goes with a LATTICE input; the CLOUD given is inspected with its own points")
    outdir = Path(args.outdir) if args.outdir else arguments.default_outdir(args.input)
    stem = args.name or arguments.cloud_stem(args.input)
    html_path, json_path = outdir / f"{stem}_inspection.html", outdir / f"{stem}_inspection.json"
    protect = tuple(p for p in (args.input, args.fit_cloud) if p)
    mine = OutputSet([html_path, json_path], force=args.force, protect=protect)
    mine.check()  # before any work
    t_start = time.perf_counter()
    with arguments.make_progress(args) as progress:
        if lattice_in:
            from ..job import _load_cloud, _load_raw
            from ..lattice import check_coordinates

            progress("read", 0.0)
            lattice = check_coordinates(_load_raw(args.input), args.input)
            cloud = _load_cloud(args.fit_cloud, args.classes, args.units) if args.fit_cloud else None
            progress("read", 1.0)
            written = []
        else:
            spec = JobSpec(cloud=args.input, classes=args.classes, params=arguments.pipeline_params(args), clean=True,
                           outputs={"clean_txt": outdir / f"{stem}_clean.txt"}, force=args.force,
                           min_part_extent=arguments.min_part(args), protect=protect,
                           stream=args.stream, units=args.units)
            job = run_job(spec, progress)
            lattice, cloud = job.clean, job.cloud
            written = list(job.written.values())
            summary.warn_cloud(cloud)
            summary.print_parameters(job)
            summary.print_clean_summary(job.clean)
        t0 = time.perf_counter()
        progress("inspect", 0.0)
        result = inspect_tower(lattice, cloud, limits)
        progress("inspect", 0.6)
        mine.prepare()
        try:
            xyz = cloud.xyz_at(lattice.offset) if cloud is not None else None
            write_inspection_html(result, lattice, html_path, cloud_xyz=xyz, title=f"Tower inspection: {stem}")
            result["seconds"]["report"] = round(time.perf_counter() - t0 - sum(result["seconds"].values()), 3)
            result["source"] = {"input": str(args.input), "cloud": str(args.fit_cloud or ("" if lattice_in else args.input))}
            write_json_report(result, json_path)
        finally:
            mine.record([p for p in (html_path, json_path) if p.exists()])
        progress("inspect", 1.0)
    _print(result)
    for p in written + [html_path, json_path]:
        summary.out(f"wrote {p}")
    summary.out(f"inspection {time.perf_counter() - t0:.1f} s, done in {time.perf_counter() - t_start:.1f} s")
    return 0


def _print(r: dict) -> None:
    p = r["plumb"]
    if p.get("measured"):
        t = p["top"]
        summary.out(f"top level {t['height_m']:.2f} m: plumb offset {100 * t['offset_m']:.1f} ± "
                    f"{100 * t['offset_sigma_m']:.1f} cm towards {t['offset_azimuth_deg'] or 0:.0f}° (limit "
                    f"{100 * t['plumb_limit_m']:.1f} cm, {t['plumb_status']}); twist {t['twist_deg']:+.2f} ± "
                    f"{t['twist_sigma_deg']:.2f}° ({t['twist_status']}); base at {r['frame']['base_z_m']:.2f} m")
        bad = [x["level"] for x in p["levels"] if x["status"] == "outside"]
        summary.out(f"levels measured: {len(p['levels'])}" + (f" (not measured: {len(p['not_measured'])})"
                                                             if p.get("not_measured") else "")
                    + f", outside the tolerance: {', '.join(map(str, bad)) or 'none'}")
    else:
        summary.out(p["reason"])
    for w in p.get("warnings") or ():
        summary.warn(f"plumb: {w}")
    s = r["straightness"]
    if s.get("measured"):
        summary.out("largest bow per leg: " + ", ".join(
            f"leg {x['leg']} {100 * x['max_bow_m']:.1f} ± {100 * (x.get('max_bow_sigma_m') or 0):.1f} cm"
            for x in s["legs"] if x.get("max_bow_m") is not None)
            + (f" ({s['not_measured']} panel(s) without points along them)" if s.get("not_measured") else ""))
    else:
        summary.out(s.get("reason", ""))
    a = r["antennas"]
    if a.get("measured"):
        summary.out(f"antennas: {len(a['items'])} (azimuths from {a['azimuth_from']})")
        for it in a["items"]:
            extra = (f", azimuth {it['azimuth_deg']:.1f}°" if it.get("azimuth_deg") is not None else "") + \
                    (f", downtilt {it['downtilt_deg']:.1f}°" if it.get("downtilt_deg") is not None else "")
            summary.out(f"  {it['kind']} at {it['mount_height_m']:.2f} m{extra}, {it['length_m']:.2f} x "
                        f"{it['width_m']:.2f} x {it['depth_m']:.2f} m")
    else:
        summary.out(a.get("reason", ""))
