"""``towerskel demo``: generate the default tower and run the whole job on it."""

from __future__ import annotations

import time
from pathlib import Path

from . import arguments, summary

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

{arguments.UNITS_NOTE}
"""

DEFAULT_OUTDIR = "demo_output"


def add_arguments(parser) -> None:
    from ..synthetic import CASE_STUDY_POINTS

    parser.add_argument("--points", metavar="N", type=int, default=CASE_STUDY_POINTS,
                        help=f"points in the generated cloud (default {CASE_STUDY_POINTS:,}, the case study)")
    parser.add_argument("--seed", metavar="S", type=int, default=0, help="random seed of the cloud (default 0)")
    parser.add_argument("--preset", metavar="NAME", default="default",
                        help="tower preset of the generator (default: the case study; see `towerskel generate --help`)")
    arguments.add_pipeline_arguments(parser)
    parser.add_argument("--no-clean", dest="clean", action="store_false", help="skip the clean lattice")
    parser.add_argument("--tolerance", metavar="M", type=arguments.number, default=0.05,
                        help="scoring tolerance in metres (default 0.05)")
    arguments.add_output_arguments(parser, f"./{DEFAULT_OUTDIR}")
    arguments.add_quiet_argument(parser)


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
    from ..job import JobSpec, output_paths, run_job
    from ..synthetic import write_tower
    from .console import format_table

    t_start = time.perf_counter()
    if args.points < 1000:
        raise ParameterError(f"--points must be at least 1000, got {args.points}")
    if not 0 < args.tolerance <= 10.0:  # also NaN and inf
        raise ParameterError(f"--tolerance must be a length in metres above 0 and at most 10, got {args.tolerance:g}")
    params = arguments.pipeline_params(args)
    min_part = arguments.min_part(args)
    outdir = Path(args.outdir or DEFAULT_OUTDIR)
    stem = "tower"
    tower_files = [outdir / f"{stem}.ply", outdir / f"{stem}_truth.txt", outdir / f"{stem}_truth.dxf",
                   outdir / f"{stem}.json"]
    paths = output_paths(outdir, stem, arguments.FORMATS, clean=args.clean)
    OutputSet(list(paths.values()), force=args.force).check()  # the job's files, before generating anything
    tower_outputs = OutputSet(tower_files, force=args.force)
    tower_outputs.prepare()

    with arguments.make_progress(args) as progress:
        with progress.step("generate"):
            made = write_tower(outdir, spec=args.preset, n_points=args.points, seed=args.seed, name=stem)
        tower_outputs.record([made["cloud"], made["truth"], made.get("truth_dxf"), made.get("info")])
        truth = made["truth_lattice"]

        def score(job) -> dict:
            with progress.step("score"):
                scores = {"raw": _score(truth, job.raw, args.tolerance)}
                if job.clean is not None:
                    scores["clean"] = _score(truth, job.clean, args.tolerance)
            return {"score": scores}

        spec = JobSpec(cloud=made["cloud"], params=params, clean=args.clean, outputs=paths, force=args.force,
                       report_extra={"demo": {"preset": args.preset, "points": args.points, "seed": args.seed}},
                       before_report=score, min_part_extent=min_part)
        job = run_job(spec, progress)
    scores = job.report["score"]

    summary.out(f"generated {made['cloud']} ({made['n_points']:,} points) and its ground truth {made['truth']}")
    summary.print_parameters(job)
    summary.print_run_summary(job, t_start)
    summary.out()
    cols = list(scores)
    rows = [[label] + [_fmt(scores[c].get(key), unit) for c in cols] for key, label, unit in SCORE_ROWS]
    summary.out(f"score against the ground truth (tolerance {100 * args.tolerance:g} cm):")
    summary.out(format_table(["metric"] + [f"{c} ({scores[c].get('lattice_edges', '?')} beams)" for c in cols], rows,
                             align="l" + "r" * len(cols)))
    summary.out()
    summary.out(f"outputs are in {outdir.resolve()}")
    return 0
