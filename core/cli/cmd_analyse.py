"""``towerskel analyse``: the self-weight and lateral checks of a clean lattice in OpenSees, and its mechanisms."""

from __future__ import annotations

from pathlib import Path

from . import arguments, summary

NAME = "analyse"
HELP = "check a clean lattice in OpenSees (self weight, a lateral load) and list its mechanisms"
ORDER = 45
#: from the command line the process ends without the interpreter's teardown (cli.main): OpenSees's own
#: "Process 0 Terminating" at exit would follow every printout, an error's one line too
FAST_EXIT = True
DESCRIPTION = """\
Build the frame model of a lattice (.txt, .dxf or .ifc): nodes at the
joints, one 3-D frame element per member (--bracing truss: diagonals,
horizontals and plan braces as truss elements), the estimated sections
(--cloud: measured in the point cloud; an .ifc input: its profiles; else
class defaults), steel S355, pinned or fixed supports at the leg feet.  List
its mechanisms (parts no support holds, members with a free end, pieces
that hang on one node, joints with no stiffness across their truss members,
nodes that nearly coincide),
then solve two linear static load cases in OpenSees (openseespy) on the
part that supports hold:
  1. self weight: the reactions must add up to the model's weight;
  2. lateral: --lateral kN at the top of the legs: reactions, top
     displacement, lateral stiffness.

Writes on request the JSON report (--json), the OpenSees script (--opensees)
and the STAAD.Pro input (--std) of the same model.  Exit status 0 when both
cases converge and there is no mechanism, 1 otherwise.

examples:
  towerskel analyse tower_towerskel/tower_clean.txt --cloud tower.ply
  towerskel analyse tower_clean.ifc --supports fixed --lateral 25 --azimuth 45 --json check.json
  towerskel analyse edited.dxf --bracing truss --opensees edited_opensees.py

units: kN, mm in the printout; N, m in the files.
"""


def add_arguments(parser) -> None:
    parser.add_argument("lattice", metavar="LATTICE", help="lattice file: .txt, .dxf or .ifc (the clean lattice)")
    parser.add_argument("--cloud", metavar="CLOUD", help="measure the member sizes in this point cloud")
    parser.add_argument("--classes", metavar="CODE", type=int, nargs="+", help="with --cloud: keep only these LAS classes")
    arguments.add_bim_arguments(parser, ifc=False)
    parser.add_argument("--json", metavar="FILE", help="write the analysis report (JSON) to FILE")
    parser.add_argument("--opensees", metavar="FILE", help="also write the model as a runnable OpenSees script (.py)")
    parser.add_argument("--std", metavar="FILE", help="also write the model as STAAD.Pro input (.std)")
    parser.add_argument("--leave-out-hanging", action="store_true",
                        help="analyse without the pieces that hang on one node and the members with a free end "
                             "(they are listed as mechanisms either way; the written files hold them)")
    parser.add_argument("--force", action="store_true", help="overwrite the files even if edited by hand")


def run(args) -> int:
    from ..export.bim import frame_model, member_measures, write_bim_outputs
    from ..export.outputs import OutputSet
    from ..report import write_json_report
    from ..structural.analysis import analyse, summary_lines
    from ..structural.opensees import import_opensees
    from .cmd_convert import read_lattice

    arguments.check_cloud_path(args.lattice)
    if args.cloud is not None:
        arguments.check_cloud_path(args.cloud)
    options = arguments.bim_options(args)
    import_opensees()  # before any work: a missing openseespy costs nothing
    files = {k: getattr(args, k) for k in ("opensees", "std") if getattr(args, k)}
    outputs = OutputSet(list(files.values()) + ([args.json] if args.json else []), force=args.force,
                        protect=[p for p in (args.lattice, args.cloud) if p])
    outputs.check()
    lat = read_lattice(args.lattice)
    cloud = None
    if args.cloud is not None:
        from ..io import read_cloud

        cloud = read_cloud(args.cloud, classes=args.classes)
        summary.warn_cloud(cloud)
        arguments.check_cloud_near_lattice(lat, cloud, args.cloud, args.lattice)
    crs = lat.meta.get("crs") or (cloud.crs if cloud is not None else None)
    title = Path(args.lattice).name
    measures = member_measures(lat, cloud)
    model = frame_model(lat, measures, options, crs=crs, title=title)
    result = analyse(model, options.lateral_kn * 1e3, options.azimuth_deg, leave_out_hanging=args.leave_out_hanging)
    result["members"] = measures.summary(lat.edge_class)
    for line in summary_lines(result, title):
        summary.out(line)
    if files or args.json:
        outputs.prepare()
    if files:
        written, _ = write_bim_outputs(lat, files, crs=crs, options=options, title=title, measures=measures)
        for p in written.values():
            summary.out(f"wrote {p}")
    if args.json:
        write_json_report(result, args.json)
        summary.out(f"wrote {args.json}")
    if files or args.json:
        outputs.record()
    ok = result["self_weight"]["converged"] and result["lateral"]["converged"] and not result["mechanisms"]
    return 0 if ok else 1
