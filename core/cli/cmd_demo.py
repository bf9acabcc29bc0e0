"""``towerskel demo``: generate the default tower and run the whole job on it."""

from __future__ import annotations

import time
from pathlib import Path

from . import common

NAME = "demo"
HELP = "generate the default 35 m tower (cloud + ground truth), run the whole job, score the result"
ORDER = 5
DESCRIPTION = f"""\
No input needed: generates the synthetic case-study tower (35 m, 4 x 3.57 m
base tapering to 1.80 m, X bracing, antenna pole, arms, ladder) as a noisy
SfM-like cloud with its ground truth, runs the pipeline on the cloud file as
`towerskel run` would, builds the clean lattice, writes every output and
scores the raw graph and the clean lattice against the truth.

Files in DIR (default ./demo_output):
  tower.ply, tower_truth.txt, tower_truth.dxf, tower.json   the generated tower
  tower_lattice.dxf / .txt                                  raw skeleton graph
  tower_clean.dxf / .txt                                    clean lattice (layers per member class)
  tower_report.json                                         statistics, timings, scores

examples:
  towerskel demo                                  the case study's 6.2 M points
  towerskel demo --points 500000 -o small_demo    a quick one
  towerskel demo --seed 3 -r 0.1 -t 2             another noise draw, 10 cm voxels

{common.UNITS_NOTE}
"""

DEFAULT_OUTDIR = "demo_output"


def add_arguments(parser) -> None:
    from ..synthetic import CASE_STUDY_POINTS

    parser.add_argument("--points", metavar="N", type=int, default=CASE_STUDY_POINTS,
                        help=f"points in the generated cloud (default {CASE_STUDY_POINTS:,}, the case study)")
    parser.add_argument("--seed", metavar="S", type=int, default=0, help="random seed of the cloud (default 0)")
    parser.add_argument("--preset", metavar="NAME", default="default",
                        help="tower preset of the generator (default: the case study; see `towerskel generate --help`)")
    common.add_pipeline_arguments(parser)
    parser.add_argument("--no-clean", dest="clean", action="store_false", help="skip the clean lattice")
    parser.add_argument("--tolerance", metavar="M", type=common.number, default=0.05,
                        help="scoring tolerance in metres (default 0.05)")
    common.add_output_arguments(parser, f"./{DEFAULT_OUTDIR}")
    common.add_quiet_argument(parser)


def _score(truth, lattice, tolerance):
    from ..score import score_lattice

    return score_lattice(truth, lattice, tolerance=tolerance)


SCORE_ROWS = (("recall", "recall", "%"), ("precision", "precision", "%"), ("members_covered", "members >= 80 % covered", "%"),
              ("joints_found", "true joints found", "%"), ("joint_rmse", "joint RMSE", "cm"),
              ("pieces_per_member", "pieces per member", "x"), ("class_accuracy", "class accuracy", "%"))


def _fmt(v, unit):
    if v is None:
        return "-"
    return {"%": f"{100 * v:.1f} %", "cm": f"{100 * v:.2f} cm"}.get(unit, f"{v:.2f}")


def run(args) -> int:
    from ..errors import ParameterError
    from ..export.outputs import OutputSet
    from ..io import read_cloud
    from ..report import write_json_report
    from ..synthetic import write_tower
    from ..voxels import check_resolution, check_threshold
    from .console import format_table

    t_start = time.perf_counter()
    if args.points < 1000:
        raise ParameterError(f"--points must be at least 1000, got {args.points}")
    if not args.tolerance > 0:
        raise ParameterError(f"--tolerance must be a positive number of metres, got {args.tolerance:g}")
    resolution = common.parse_auto(args.resolution, check_resolution, "resolution")
    threshold = common.parse_auto(args.threshold, check_threshold, "threshold")
    min_branch = common.check_min_branch(args.min_branch)
    outdir = Path(args.outdir or DEFAULT_OUTDIR)
    stem = "tower"
    tower_files = [outdir / f"{stem}.ply", outdir / f"{stem}_truth.txt", outdir / f"{stem}_truth.dxf",
                   outdir / f"{stem}.json"]
    paths = common.output_paths(outdir, stem, common.FORMATS, args.clean)
    outputs = OutputSet(tower_files + list(paths.values()), force=args.force)
    outputs.prepare()

    with common.make_progress(args) as progress:
        with progress.step("generate"):
            made = write_tower(outdir, spec=args.preset, n_points=args.points, seed=args.seed, name=stem)
        outputs.record([made["cloud"], made["truth"], made.get("truth_dxf"), made.get("info")])
        t0 = time.perf_counter()
        with progress.step("read"):
            cloud = read_cloud(made["cloud"])
        pre = {"read": time.perf_counter() - t0}
        resolution, threshold, reason, measured = common.resolve_parameters(cloud, resolution, threshold,
                                                                            progress, timings=pre)
        result, cleaned, report = common.run_job(
            cloud, resolution, threshold, min_branch, paths, outputs, progress, clean=args.clean,
            extra_report={"parameters_reason": reason, "auto_measurements": measured, "demo": {"preset": args.preset, "points": args.points,
                                                               "seed": args.seed}},
            pre_timings=pre)
        truth = made["truth_lattice"]
        with progress.step("score"):
            scores = {"raw": _score(truth, result.lattice, args.tolerance)}
            if cleaned is not None:
                scores["clean"] = _score(truth, cleaned, args.tolerance)
    report["score"] = scores
    write_json_report(report, paths["json"])
    outputs.record([paths["json"]])

    common.out(f"generated {made['cloud']} ({made['n_points']:,} points) and its ground truth {made['truth']}")
    if reason:
        common.out(f"parameters: r = {resolution:g} m, t = {threshold} ({reason})")
    common.print_run_summary(cloud, result, cleaned, report, paths, t_start)
    common.out()
    cols = list(scores)
    rows = [[label] + [_fmt(scores[c].get(key), unit) for c in cols] for key, label, unit in SCORE_ROWS]
    common.out(f"score against the ground truth (tolerance {100 * args.tolerance:g} cm):")
    common.out(format_table(["metric"] + [f"{c} ({scores[c].get('lattice_edges', '?')} beams)" for c in cols], rows,
                            align="l" + "r" * len(cols)))
    common.out()
    common.out(f"outputs are in {outdir.resolve()}")
    return 0
