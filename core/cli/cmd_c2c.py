"""``towerskel c2c``: cloud-to-cloud distances between adjacent strips."""

from __future__ import annotations

import sys
import time
from pathlib import Path

NAME = "c2c"
HELP = "cloud-to-cloud distances (mean, RMS, ...) between adjacent strips"
ORDER = 62
DESCRIPTION = """\
For each adjacent pair of clouds (1-2, 2-3, ..., and last-first with
--closed): for every point of the first cloud of the pair, the distance to
the nearest point of the second (CloudCompare's C2C), over the overlap:
points inside the second cloud's bounding box (grown by --max-dist), and
within --max-dist of it when given.  Reports count, mean, RMS, median, std,
95th percentile and max in cm.  Clouds with different offsets are compared
in one frame.  --both also compares each pair the other way round.
--signed gives each distance the sign of the reference surface's side
(normal from the reference's nearest points, up or outward); --clamp keeps
points farther than --max-dist at that distance (CloudCompare's behaviour)
instead of leaving them out.  --html writes the table with a histogram per
pair (needs matplotlib).

examples:
  towerskel c2c strip1.laz strip2.laz strip3.laz strip4.laz --closed --max-dist 0.2
  towerskel c2c a.ply b.ply --csv c2c.csv --json c2c.json
  towerskel c2c a.ply b.ply --max-dist 0.1 --clamp --signed --html c2c.html
"""


def add_arguments(p):
    p.add_argument("clouds", nargs="+", help="two or more clouds, in flight order")
    p.add_argument("--closed", action="store_true", help="also compare the last strip with the first")
    p.add_argument("--max-dist", type=float, metavar="M", help="overlap = nearest neighbour within M metres")
    p.add_argument("--both", action="store_true", help="compare each pair in both directions")
    p.add_argument("--classes", type=int, nargs="+", metavar="C", help="LAS classes to keep when reading")
    p.add_argument("--signed", action="store_true", help="signed distances (side of the reference's surface)")
    p.add_argument("--clamp", action="store_true", help="clamp distances beyond --max-dist to it instead of "
                                                         "leaving those points out of the overlap")
    p.add_argument("--html", metavar="C2C.html", help="write the table and a histogram per pair (needs matplotlib)")
    p.add_argument("--json", metavar="C2C.json", help="write the table as JSON")
    p.add_argument("--csv", metavar="C2C.csv", help="write the table as CSV")
    p.add_argument("--force", action="store_true", help="overwrite output files even if edited by hand")


def run(args) -> int:
    from ..errors import InputFileError, ParameterError
    from ..export.outputs import OutputSet
    from ..io import read_cloud
    from ..report import write_json_report
    from ..survey import C2C_COLUMNS, compare_strips, format_table
    from ..survey.accuracy import write_rows_csv

    from .arguments import check_finite

    check_finite(args.max_dist, "--max-dist", 1e-6, 1e6, "a distance in metres")
    if len(args.clouds) < 2:
        raise ParameterError("c2c needs at least two clouds")
    if args.closed and len(args.clouds) < 3:
        raise ParameterError("--closed needs at least three clouds (with two, last-first is the same pair)")
    if args.clamp and not args.max_dist:
        raise ParameterError("--clamp needs --max-dist M (the distance points farther away are clamped to)")
    if args.html:
        from ..survey.plots import require_matplotlib
        require_matplotlib()
    outputs = OutputSet([f for f in (args.csv, args.json, args.html) if f], force=args.force, protect=args.clouds)
    outputs.prepare()  # before any work: never over an input or a hand-edited file
    t0 = time.perf_counter()
    clouds = [read_cloud(c, classes=args.classes) for c in args.clouds]
    t_read = time.perf_counter() - t0
    for c in clouds:
        for w in c.warnings:
            print(f"warning: {c.source}: {w}", file=sys.stderr)
    names = [Path(c).name for c in args.clouds]
    if len(set(names)) < len(names):
        names = list(args.clouds)
    print(f"read {len(clouds)} clouds ({sum(len(c) for c in clouds):,} points) in {t_read:.1f} s")
    from ..survey.c2c import pair_problems, strip_pairs

    told = set()  # pairs a warning already explains
    for i, j in strip_pairs(len(clouds), args.closed):
        a, b = clouds[i], clouds[j]
        problems = pair_problems(a, b, names[i], names[j])
        if problems:
            told.add(f"{i + 1}-{j + 1}")
        if a.crs and b.crs and a.crs != b.crs:  # one place's distances in two grids measure nothing
            raise InputFileError(f"the strips are in different CRSs: {problems[0]}", args.clouds[j])
        for w in problems:
            print(f"warning: pair {i + 1}-{j + 1}: {w}", file=sys.stderr)
    kept: list = [] if args.html else None
    rows = compare_strips(clouds, names=names, closed=args.closed, max_dist=args.max_dist, both=args.both,
                          signed=args.signed, clamp=args.clamp, keep=kept)
    print(format_table(rows, C2C_COLUMNS))
    if args.signed:
        print("signed: + above / outside the reference surface, - below / inside (mean and median keep the sign; "
              "p95 and max are of |d|)")
    if args.clamp:
        print(f"clamped: points farther than {args.max_dist} m count at {args.max_dist} m (column 'clamped')")
    elif args.max_dist:
        print(f"overlap: points within {args.max_dist} m of the reference (and inside its box grown by that)")
    else:
        print("overlap: points inside the reference cloud's bounding box (--max-dist M grows it by M and drops "
              "points farther than M)")
    for r in rows:
        if r["overlap"] == 0:
            hint = ("" if args.max_dist or r["pair"] in told else
                    "; strips that are flat or thin along an axis need --max-dist M")
            print(f"warning: pair {r['pair']}: no point of {r['compared']} is in the overlap with {r['reference']}"
                  f" (statistics are empty){hint}", file=sys.stderr)
    if args.csv:
        write_rows_csv(args.csv, rows, C2C_COLUMNS)
        print(f"wrote {args.csv}")
    if args.json:
        write_json_report({"max_dist_m": args.max_dist, "closed": args.closed, "signed": args.signed,
                           "clamp": args.clamp, "pairs": rows}, args.json)
        print(f"wrote {args.json}")
    if args.html:
        from ..survey.report_html import write_c2c_html

        write_c2c_html(args.html, rows, kept, C2C_COLUMNS, args.signed, args.max_dist if args.clamp else None,
                       args.max_dist)
        print(f"wrote {args.html}")
    outputs.record()
    return 0
