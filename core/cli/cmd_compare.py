"""``towerskel compare``: what changed on a tower between two surveys (members and appliances)."""

from __future__ import annotations

import os
import time
from pathlib import Path

from . import arguments, summary

NAME = "compare"
HELP = "change between two surveys: members missing, added, displaced or bent; appliances added, removed, moved, " \
       "re-aimed or re-tilted"
ORDER = 18
DESCRIPTION = """\
Compare two surveys of one tower, the earlier SURVEY_A and the later SURVEY_B.
Each is a point cloud (the job runs on it: the clean lattice, parameters
automatic unless -r/-t are given), a clean lattice (.txt / .dxf) with its cloud
(--cloud-a / --cloud-b, else the cloud its header names), or a folder: a run's
output folder, or an earlier comparison's (its later survey, with the member
ids that comparison gave: a third survey matches the same ids).

The later survey is aligned on the earlier one by their georeference, then by a
rigid fit of the two lattices' joints (robust to what changed; the residual and
the transform's uncertainty are reported).  Members are matched by geometry
and keep stable ids; both clouds are measured against every member (coverage,
centreline, bow, each with its standard error).  Reported: members missing,
added, displaced or bent beyond their level of detection (k standard errors, k
from the number of members so that a whole comparison of an unchanged tower
reports a false change with probability --alpha; a bow also at least
length/--min-bow-ratio), and appliances added, removed, moved, re-aimed or
re-tilted likewise.

Writes into DIR (default ./<A>_vs_<B>/): NAME.json (everything), NAME_changes.csv
(one row per change), NAME_changes.txt and .dxf (the members as a lattice with
their ids and changes; DXF layers CHANGE_MISSING, CHANGE_ADDED,
CHANGE_DISPLACED, CHANGE_BENT, CHANGE_NONE, NOT_MEASURED and APPLIANCE_*),
<survey>_members.txt (each survey's lattice with the member ids),
<survey>_appliances.json and NAME.html (the report with before/after views).
Exit status 0 when nothing changed, 1 when changes were found, 2 on bad input.

With --pairs FILE (CSV: earlier,later[,name]) many pairs run at once on Dask,
one task each (as towerskel batch runs towers), each into DIR/<name>/, with a
summary table DIR/compare_summary.csv / .json.

examples:
  towerskel compare survey2024.laz survey2026.laz -o tower12_changes
  towerskel compare run2024/ survey2026.laz                   an earlier run's output folder
  towerskel compare tower12_changes/ survey2028.laz           the third survey, the same member ids
  towerskel compare a_clean.txt b.ply --cloud-a a.ply --georef-accuracy 0.05
  towerskel compare --pairs fleet_pairs.csv --workers 4 -o changes_2026
"""


def add_arguments(parser) -> None:
    parser.add_argument("earlier", metavar="SURVEY_A", nargs="?",
                        help="the earlier survey: a cloud, a clean lattice or a folder")
    parser.add_argument("later", metavar="SURVEY_B", nargs="?",
                        help="the later survey: a cloud, a clean lattice or a folder")
    parser.add_argument("--cloud-a", metavar="CLOUD", help="the cloud of SURVEY_A when it is a lattice")
    parser.add_argument("--cloud-b", metavar="CLOUD", help="the cloud of SURVEY_B when it is a lattice")
    g = parser.add_argument_group("comparison")
    g.add_argument("--georef-accuracy", metavar="M", type=arguments.number, default=0.1,
                   help="the surveys' stated georeference accuracy, metres (default 0.1): the joints are first "
                        "paired within 3x it")
    g.add_argument("--fit", choices=("rigid", "similarity"), default="rigid",
                   help="the structural alignment: rigid (default) or similarity (also a scale, for photogrammetry "
                        "without ground control)")
    g.add_argument("--alpha", metavar="P", type=arguments.number, default=0.01,
                   help="probability of a false change in a whole comparison of an unchanged tower (default 0.01): "
                        "sets the detection level")
    g.add_argument("--min-bow-ratio", metavar="N", type=arguments.number, default=1000.0,
                   help="a bow change under length/N is never reported (default 1000: the straightness tolerance "
                        "of steel members; 0: any significant one)")
    g.add_argument("--min-displacement", metavar="M", type=arguments.number, default=0.0,
                   help="a displacement under M metres is never reported (default 0: any significant one)")
    g.add_argument("--radius", metavar="M", type=arguments.number,
                   help="measuring radius about each member, metres (default 3 voxels of the run's resolution)")
    g.add_argument("--no-appliances", dest="appliances", action="store_false",
                   help="compare the members only")
    g.add_argument("--no-html", dest="html", action="store_false", help="no HTML report (it needs matplotlib)")
    parser.add_argument("--classes", metavar="CODE", type=int, nargs="+", help="keep only these LAS classification codes")
    arguments.add_units_argument(parser)
    arguments.add_pipeline_arguments(parser)
    b = parser.add_argument_group("many pairs on Dask (instead of SURVEY_A SURVEY_B)")
    b.add_argument("--pairs", metavar="FILE",
                   help="CSV of pairs, one per line: earlier,later[,name] (paths relative to the file); each pair's "
                        "outputs go to DIR/<name>/, a summary to DIR/compare_summary.csv and .json")
    b.add_argument("--workers", metavar="N", type=int,
                   help="local worker processes (default 2); for one pair: 1 runs both surveys one after the other, "
                        "2 the later survey's job and inventory in a second process (default: 2 when two cores are "
                        "free, by the load average)")
    b.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler instead of a local cluster")
    b.add_argument("--memory-limit", metavar="SIZE", default="4GB", help="memory per local worker (default 4GB)")
    parser.add_argument("--name", metavar="NAME", default="compare", help="file name stem of the outputs (default compare)")
    arguments.add_output_arguments(parser, "./<A>_vs_<B>")
    arguments.add_quiet_argument(parser)


def run(args) -> int:
    from ..compare import CompareParams, SurveyOptions, compare_surveys, output_paths, write_outputs
    from ..compare.survey import survey_name
    from ..errors import ParameterError, TowerSkelError
    from ..export.outputs import OutputSet

    params = arguments.pipeline_params(args)
    cp = CompareParams(georef_accuracy=args.georef_accuracy, fit=args.fit, alpha=args.alpha,
                       min_bow_ratio=args.min_bow_ratio, min_displacement=args.min_displacement, radius=args.radius,
                       appliances=args.appliances, workers=_pair_workers(args),
                       survey=SurveyOptions(resolution=params.resolution, threshold=params.threshold,
                                            min_branch_length=params.min_branch_length,
                                            min_part_extent=arguments.min_part(args), classes=args.classes,
                                            units=args.units, stream=args.stream)).validate()
    if args.pairs:
        if args.earlier or args.later or args.cloud_a or args.cloud_b:
            raise ParameterError("--pairs FILE replaces SURVEY_A SURVEY_B (and --cloud-a / --cloud-b)")
        return _run_pairs(args, cp)
    if not (args.earlier and args.later):
        raise ParameterError("compare needs SURVEY_A and SURVEY_B (or --pairs FILE)")
    for p in (args.earlier, args.later, args.cloud_a, args.cloud_b):
        if p:
            arguments.check_cloud_path(p)
    _not_itself(args.earlier, args.later)
    _not_its_own_run(args.earlier, args.later, args.cloud_a, args.cloud_b)
    _one_crs(args.earlier, args.later, args.cloud_a, args.cloud_b)
    if args.html:
        from ..plots.canvas import have_matplotlib
        from ..survey.plots import MISSING

        if not have_matplotlib():  # refused before any work
            raise TowerSkelError(MISSING)
    na, nb = survey_name(args.earlier), survey_name(args.later)
    if na == nb:
        na, nb = f"{na}_earlier", f"{nb}_later"
    outdir = Path(args.outdir) if args.outdir else Path(f"{na}_vs_{nb}")
    protect = tuple(p for p in (args.earlier, args.later, args.cloud_a, args.cloud_b) if p)
    paths = output_paths(outdir, args.name, na, nb, html=args.html)
    outputs = OutputSet(paths.values(), force=args.force, protect=protect)
    outputs.check()  # before any work
    from ..plots.canvas import MODULES

    t0 = time.perf_counter()
    with arguments.make_progress(args) as progress:
        # what the writing imports (matplotlib's figure and PNG canvas, ezdxf: about 1 s) beside the surveys' jobs
        cmp = compare_surveys(args.earlier, args.later, cp, cloud_a=args.cloud_a, cloud_b=args.cloud_b,
                              progress=progress, imports=(*(MODULES if args.html else ()), "ezdxf"))
        outputs.prepare()
        try:
            progress("write", 0.0)
            t1 = time.perf_counter()
            written = write_outputs(cmp, paths, figures=args.html)
            cmp.seconds["write"] = round(time.perf_counter() - t1, 3)
            progress("write", 1.0)
        finally:
            outputs.record([p for p in paths.values() if Path(p).exists()])
    _print(cmp)
    for p in written.values():
        summary.out(f"wrote {p}")
    summary.out(f"done in {time.perf_counter() - t0:.1f} s")
    return 1 if cmp.changes else 0


def _not_itself(a, b, what: str = "SURVEY_A and SURVEY_B are this one file") -> None:
    """Refuse a survey compared with itself (the same file twice; a run folder and the cloud it ran on:
    :func:`_not_its_own_run`): it reports no change
    whatever happened to the tower."""
    from ..errors import InputFileError

    try:
        same = bool(a) and bool(b) and os.path.isfile(a) and os.path.samefile(a, b)
    except OSError:
        same = False
    if same:
        raise InputFileError(f"{what}: a survey compared with itself shows no change whatever "
                             "happened to the tower; give the later survey's cloud or run folder", a)


def _survey_cloud(source, cloud=None) -> str | None:
    """The cloud file a survey stands for, read from names and headers only: a cloud itself; a run folder's or
    a lattice file's ``cloud`` (``--cloud-a`` / ``--cloud-b``) or the cloud its header names; None when that
    cannot be told without the survey's job (its own errors then say why)."""
    from ..compare.survey import _cloud_of, _folder_lattice, _is_lattice, _looks_like_colmap
    from ..errors import TowerSkelError
    from ..export.text_format import read_lattice_text

    path = Path(source)
    try:
        if path.is_dir():
            if _looks_like_colmap(path):
                return None
            path = _folder_lattice(path)
        elif not _is_lattice(path):
            return os.fspath(path) if path.is_file() else None
        if cloud:
            return os.fspath(cloud)
        if path.suffix.lower() != ".txt":
            return None
        return _cloud_of(read_lattice_text(path), path)
    except (TowerSkelError, OSError, ValueError):
        return None


def _not_its_own_run(a, b, cloud_a=None, cloud_b=None) -> None:
    """Refuse before any work a run folder (or its lattice) compared with the cloud it ran on, or two runs of one
    cloud: :func:`..compare.compare.compare_surveys` refuses it too, but only once both surveys are loaded --
    after the cloud's whole job (two and a half minutes on a real UAV tower)."""
    from ..errors import InputFileError

    ca, cb = _survey_cloud(a, cloud_a), _survey_cloud(b, cloud_b)
    try:
        same = bool(ca) and bool(cb) and os.path.samefile(ca, cb)
    except OSError:
        same = False
    if same:
        raise InputFileError("both surveys are of this one cloud: a survey compared with itself shows no change "
                             "whatever happened to the tower; give the later survey's cloud or run folder", cb)


def _file_crs(path) -> str | None:
    """The CRS a LAS/LAZ file's header names ("EPSG:N"), else None (other formats name none); header only."""
    if not path or Path(path).suffix.lower() not in (".las", ".laz") or not Path(path).is_file():
        return None
    from ..errors import TowerSkelError
    from ..io.las import _crs, open_header

    try:
        return _crs(open_header(os.fspath(path))[0])
    except TowerSkelError:
        return None  # a bad header: the survey's own reading says why


def survey_crs(source, cloud=None) -> tuple[str | None, str | None]:
    """(the cloud file a survey stands for, the CRS its LAS/LAZ header names), from names and headers only."""
    path = _survey_cloud(source, cloud)
    return path, _file_crs(path)


def _one_crs(a, b, cloud_a=None, cloud_b=None) -> None:
    from ..compare.survey import refuse_other_crs

    refuse_other_crs(*survey_crs(a, cloud_a), *survey_crs(b, cloud_b))


def _pair_workers(args) -> int:
    """The processes one pair is compared in: ``--workers`` (1 or 2), else 2 when two cores are free."""
    from ..compare.compare import default_workers
    from ..errors import ParameterError

    if args.pairs:
        return 1  # each pair one Dask task (--workers: the local workers)
    if args.workers is None:
        return default_workers()
    if args.workers not in (1, 2):
        raise ParameterError(f"--workers for one pair must be 1 or 2 (the two surveys' processes), got {args.workers}")
    return args.workers


def _run_pairs(args, cp) -> int:
    """``--pairs``: every pair one Dask task; exit 0 when all ran and none changed, 1 when any changed or
    failed."""
    from ..compare.batch import PairOptions, read_pairs, run_pairs, write_pairs_summary
    from ..export.outputs import OutputSet

    pairs = read_pairs(args.pairs)
    outdir = Path(args.outdir or "towerskel_compare")
    csv_path, json_path = outdir / "compare_summary.csv", outdir / "compare_summary.json"
    mine = OutputSet([csv_path, json_path], force=args.force, protect=(args.pairs,))
    mine.check()

    def on_result(row, done, total):
        summary.out(f"[{done}/{total}] {row['pair']}: " + (row["verdict"] if row["status"] == "ok"
                                                           else f"FAILED {row['error']}"))

    res = run_pairs(pairs, outdir, PairOptions(params=cp, force=args.force, html=args.html),
                    workers=2 if args.workers is None else args.workers,
                    scheduler=args.scheduler, memory_limit=args.memory_limit, on_result=on_result)
    mine.prepare()
    try:
        write_pairs_summary(res, csv_path, json_path)
    finally:
        mine.record()
    failed = [r for r in res.rows if r["status"] != "ok"]
    changed = [r for r in res.rows if r["status"] == "ok" and r["changes"]]
    summary.out(f"{len(res.rows)} pairs in {res.seconds:.1f} s: {len(changed)} with changes, {len(failed)} failed")
    summary.out(f"wrote {csv_path}")
    summary.out(f"wrote {json_path}")
    return 1 if failed or changed else 0


def change_line(c: dict) -> str:
    """A change of the report as the command prints it: ``  bent: member D0012 (diagonal) 2.1 ± 0.3 cm``; a
    value without a stated error is printed without one (it ended in a TypeError), no value (missing, added) none."""
    val = ""
    if c.get("value") is not None:
        cm = c.get("unit") == "m"
        val = f" {100 * c['value']:.1f}" if cm else f" {c['value']:+.2f}"
        if c.get("sigma") is not None:
            val += f" ± {100 * c['sigma']:.1f}" if cm else f" ± {c['sigma']:.2f}"
        val += " cm" if cm else "°"
    return f"  {c['kind']}: {c['what']} {c['id']} ({c['class']}){val}"


def _print(cmp) -> None:
    rep = cmp.report
    al = rep["alignment"]
    for tag in ("earlier", "later"):
        s = getattr(cmp, tag)
        if s.job is not None:
            summary.warn_cloud(s.cloud)
        summary.out(f"{tag}: {s.source} ({s.cloud.n_total:,} points, {s.lattice.n_edges} members)")
    summary.out(f"aligned on {al['joint_pairs']} joint pairs: residual RMS {100 * al['residual_rms_m']:.2f} ± "
                f"{100 * al['residual_rms_sigma_m']:.2f} cm; georeferences differed by "
                f"{100 * al['georeference_difference_m']:.1f} cm, rotation {al['rotation_deg']:.3f}°")
    for n in rep.get("notes", []):
        summary.warn(n)
    t = rep["thresholds"]
    summary.out(f"detection level {t['detection_sigmas']:.2f} standard errors (false-change probability "
                f"{t['alpha']:g} for the whole comparison)")
    for c in rep["changes"]:
        summary.out(change_line(c))
    summary.out(rep["summary"]["verdict"])
