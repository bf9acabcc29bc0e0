"""``towerskel score``: compare a lattice with a ground truth."""

from __future__ import annotations

import json
import os
from pathlib import Path

from . import arguments, summary

NAME = "score"
HELP = "score a lattice (text format or DXF) against a ground truth: recall, precision, joints, pieces, classes"
ORDER = 55
DESCRIPTION = """\
Compare a lattice with a ground truth (e.g. the *_truth.txt a `towerskel
generate` run writes) in real-world coordinates, and print:

  recall              share of true member length within the tolerance of the lattice
  precision           share of lattice length within the tolerance of a true member
                      or an ancillary item (pole, arms, antennas, ladder: class other)
  members >= 80 %     share of true members at least 80 % covered
  joints found        share of true joints (3 or more members meet) with a lattice
                      node within the tolerance; RMSE and max of their distances
  pieces per member   lattice edges per true member (an edge belongs to the member
                      holding most of its length), over members with at least one
  class accuracy      share of covered true length whose matching lattice edge has
                      the member's class (when the lattice is classified)

Recall and the per-member figures count the structural members (leg,
diagonal, horizontal, plan); the truth's class-"other" items only excuse
lattice length near them.  Lattice beams are measured along their followed
paths (use --straight for node-to-node lines).

With --plot FILE, also a picture (PNG, needs matplotlib) of both in front,
side and plan view: truth members found in grey and missed (under 80 %
covered) in red, lattice beams on the truth in blue and extra ones (under
half their length near the truth) in violet; the lattice's inferred
members (the points do not back them) dashed.

examples:
  towerskel score towers/default/tower_truth.txt out/tower_clean.txt
  towerskel score truth.txt lattice.txt --plot score.png
  towerskel score truth.txt lattice.dxf --tolerance 0.03 --sweep 0.02 0.05 0.1 --json score.json
"""


def add_arguments(parser) -> None:
    parser.add_argument("truth", metavar="TRUTH", help="ground-truth lattice: .txt (TowerSkel text format) or .dxf")
    parser.add_argument("lattice", metavar="LATTICE", help="lattice to score: .txt or .dxf")
    parser.add_argument("--tolerance", metavar="M", type=arguments.number, default=0.05,
                        help="distance within which a member counts as found, metres (default 0.05, GSA level 1)")
    parser.add_argument("--sweep", metavar="M", type=arguments.number, nargs="+",
                        help="also score at these tolerances (one column each)")
    parser.add_argument("--step", metavar="M", type=arguments.number, default=0.01,
                        help="sampling step along members, metres (default 0.01)")
    parser.add_argument("--straight", action="store_true", help="measure lattice beams as straight node-to-node lines")
    parser.add_argument("--json", metavar="FILE", help="also write the figures as JSON to FILE")
    parser.add_argument("--plot", metavar="FILE", help="also draw the truth and the lattice with the missed members "
                        "and extra beams marked, as PNG to FILE (needs matplotlib)")
    parser.add_argument("--force", action="store_true", help="overwrite FILE even if edited by hand")


def load_lattice(path):
    """A lattice from a .txt (TowerSkel text format) or .dxf file; clear errors otherwise."""
    from ..errors import InputFileError

    p = Path(os.fspath(path))
    if not p.exists():
        raise InputFileError("file not found", p)
    ext = p.suffix.lower()
    if ext == ".txt":
        from ..export.text_format import read_lattice_text

        return read_lattice_text(p)
    if ext == ".dxf":
        from ..export.dxf import read_dxf

        return read_dxf(p)
    raise InputFileError(f"unknown lattice file type {ext or '(none)'!r}: expected .txt (TowerSkel text format) or .dxf", p)


#: the sampling step along the members: finer costs memory for nothing, coarser than a metre misses whole members
MIN_STEP_M, MAX_STEP_M = 1e-4, 1.0
#: a tolerance beyond this (m) finds every member of a tower near every other: no score
MAX_TOLERANCE_M = 10.0


def run(args) -> int:
    from ..atomic_write import atomic_output
    from ..errors import ParameterError
    from ..export.outputs import OutputSet
    from ..score import format_score, score_lattice

    tols = [args.tolerance] + list(args.sweep or [])
    if any(not 0 < t <= MAX_TOLERANCE_M for t in tols):  # also NaN and inf
        raise ParameterError(f"tolerances must be lengths in metres above 0 and at most {MAX_TOLERANCE_M:g}, got "
                             f"{', '.join(f'{t:g}' for t in tols)}")
    if not MIN_STEP_M <= args.step <= MAX_STEP_M:  # also NaN and inf
        raise ParameterError(f"--step must be a length from {MIN_STEP_M:g} to {MAX_STEP_M:g} m (the sampling along the "
                             f"members), got {args.step:g}")
    files = [f for f in (args.json, args.plot) if f]
    outputs = OutputSet(files, force=args.force, protect=[args.truth, args.lattice]) if files else None
    if outputs:
        outputs.check()
    if args.plot:
        from ..plots import require_matplotlib

        require_matplotlib()
    truth = load_lattice(args.truth)
    lattice = load_lattice(args.lattice)
    if (lattice.meta or {}).get("generator") and not (truth.meta or {}).get("generator"):
        # the two swapped: recall and precision would come out swapped too, silently
        raise ParameterError(f"{args.lattice} is a generator's ground truth and {args.truth} is not: give the truth "
                             f"first (towerskel score TRUTH LATTICE)")
    if "origin" in truth.edge_attrs and "origin" not in lattice.edge_attrs and not (truth.meta or {}).get("generator"):
        # a truth without the generator's mark (a DXF written before it had one): the run's evidence says which
        # of the two came out of a run
        summary.warn(f"{args.truth} carries a run's evidence (each member's origin) and {args.lattice} does not: "
                     "if they are swapped, give the truth first (towerskel score TRUTH LATTICE)")
    try:
        result = score_lattice(truth, lattice, tolerance=args.tolerance,
                               tolerances=sorted(set(tols)) if args.sweep else None,
                               step=args.step, use_paths=not args.straight)
    except ParameterError as exc:
        raise ParameterError(exc.problem, args.truth) from None
    result["truth_file"] = os.fspath(args.truth)
    result["lattice_file"] = os.fspath(args.lattice)
    summary.out(f"truth {args.truth} vs lattice {args.lattice}")
    summary.out(format_score(result))
    if outputs:
        outputs.prepare()
    if args.json:
        p = Path(args.json)
        text = json.dumps(result, indent=2) + "\n"
        with atomic_output(p, "w", encoding="utf-8") as fh:
            fh.write(text)
        summary.out(f"wrote {p}")
    if args.plot:
        from ..plots import write_score_plot

        write_score_plot(args.plot, truth, lattice, args.tolerance, step=args.step, use_paths=not args.straight,
                         title=Path(args.lattice).name)
        summary.out(f"wrote {args.plot}")
    if outputs:
        outputs.record()
    return 0
