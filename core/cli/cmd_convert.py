"""``towerskel convert``: a lattice between the text format, DXF and IFC; to the OpenSees and STAAD models."""

from __future__ import annotations

from pathlib import Path

from . import arguments, summary

NAME = "convert"
HELP = "convert a lattice between the text format (.txt), DXF and IFC; write its OpenSees or STAAD model"
ORDER = 40
DESCRIPTION = """\
Read a lattice (.txt in the TowerSkel lattice text format; .dxf: LINEs
become beams, endpoints within 1e-6 m one node, the class from BEAMS_<CLASS>
layers; .ifc: IfcMembers with an axis, endpoints within 1e-6 m one node)
and write it in the format of OUTPUT's extension:
  .txt .dxf   the lattice
  .ifc        IFC (IFC4X3 by default): one IfcMember per beam with its
              profile, joints, the georeference (--crs, else the lattice's)
  .std        STAAD.Pro input of its frame model
  .py         a runnable OpenSees (openseespy) script of its frame model
Member sizes for .ifc/.std/.py come from --cloud (measured in the points),
else from an IFC input's profiles, else from class defaults.

examples:
  towerskel convert tower_clean.txt tower_clean.dxf
  towerskel convert edited_in_cad.dxf edited.txt
  towerskel convert tower_lattice.txt straight.dxf --no-paths --no-classes
  towerskel convert tower_clean.txt tower.ifc --cloud tower.laz
  towerskel convert tower.ifc tower.std --supports fixed

units: metres, real-world coordinates (the offset is kept).
"""

FORMATS = {".txt": "text", ".dxf": "dxf", ".ifc": "ifc", ".std": "std", ".py": "opensees"}
#: formats a lattice can be read from
INPUTS = ("text", "dxf", "ifc")


def add_arguments(parser) -> None:
    parser.add_argument("input", metavar="INPUT", help="lattice file: .txt (TowerSkel text format), .dxf or .ifc")
    parser.add_argument("output", metavar="OUTPUT", help="file to write: .txt, .dxf, .ifc, .std or .py (OpenSees)")
    parser.add_argument("--no-paths", dest="paths", action="store_false",
                        help="leave out the beams' followed paths (straight node-to-node beams only)")
    parser.add_argument("--no-classes", dest="by_class", action="store_false",
                        help="DXF: all beams on the one layer BEAMS instead of one layer per member class")
    parser.add_argument("--force", action="store_true", help="overwrite OUTPUT even if edited by hand")
    parser.add_argument("--cloud", metavar="CLOUD", help=".ifc/.std/.py: measure the member sizes in this point cloud "
                        "(the one the lattice came from)")
    parser.add_argument("--classes", metavar="CODE", type=int, nargs="+", help="with --cloud: keep only these LAS classes")
    arguments.add_bim_arguments(parser)


def _kind(path: str, role: str) -> str:
    from ..errors import InputFileError

    ext = Path(path).suffix.lower()
    kinds = [e for e, k in FORMATS.items() if role == "OUTPUT" or k in INPUTS]
    if ext not in kinds:
        raise InputFileError(f"unknown lattice file type '{ext or '(none)'}' for {role}: use {', '.join(kinds)}", path)
    return FORMATS[ext]


def read_lattice(path, kind: str | None = None):
    """The lattice in ``path`` (.txt, .dxf or .ifc)."""
    kind = kind or _kind(path, "INPUT")
    if kind == "text":
        from ..export.text_format import read_lattice_text

        return read_lattice_text(path)
    if kind == "dxf":
        from ..export.dxf import read_dxf

        return read_dxf(path)
    from ..export.ifc import read_ifc

    return read_ifc(path)


def run(args) -> int:
    from ..errors import ParameterError
    from ..export.dxf import write_dxf
    from ..export.outputs import OutputSet
    from ..export.text_format import write_lattice_text

    from ..crs import check_crs

    kin, kout = _kind(args.input, "INPUT"), _kind(args.output, "OUTPUT")
    crs_given = check_crs(args.crs, "--crs")
    if crs_given and kout not in ("ifc", "std", "opensees"):
        raise ParameterError(f"--crs is for the .ifc, .std and .py models (their georeference); a "
                             f"{Path(args.output).suffix} lattice does not carry it")
    arguments.check_cloud_path(args.input)
    if args.cloud is not None:
        arguments.check_cloud_path(args.cloud)
    options = arguments.bim_options(args) if kout in ("ifc", "std", "opensees") else None
    if kout == "ifc":
        from ..export.ifc import import_ifcopenshell

        import_ifcopenshell()  # before any work
    outputs = OutputSet([args.output], force=args.force, protect=[p for p in (args.input, args.cloud) if p])
    outputs.check()
    lat = read_lattice(args.input, kin)
    outputs.prepare()
    if kout == "text":
        lat.meta.pop("member_profiles", None)  # the profiles live in the IFC; a text file's rows may be edited
        write_lattice_text(lat, args.output, include_paths=args.paths)
    elif kout == "dxf":
        write_dxf(lat, args.output, include_paths=args.paths, by_class=args.by_class)
    else:
        from ..export.bim import write_bim_outputs

        cloud = None
        if args.cloud is not None:
            from ..io import read_cloud

            cloud = read_cloud(args.cloud, classes=args.classes)
            summary.warn_cloud(cloud)
            arguments.check_cloud_near_lattice(lat, cloud, args.cloud, args.input)
        if crs_given:
            crs, source = crs_given, "given by the user (--crs)"
        elif lat.meta.get("crs"):
            crs, source = lat.meta["crs"], "from the lattice file's header"
        else:
            crs, source = (cloud.crs if cloud is not None else None), "from the point cloud's file"
        _, bim = write_bim_outputs(lat, {kout: args.output}, cloud=cloud, crs=crs, options=options,
                                   title=Path(args.input).name, crs_source=source)
    outputs.record()
    classes = sorted({c for c in lat.edge_class if c})
    inferred = summary.inferred_text(lat)  # the members the points do not back, as run and every output count them
    summary.out(f"{args.input}: {lat.n_nodes} nodes, {lat.n_edges} beams"
               + (f" (classes: {', '.join(classes)})" if classes else "") + (f"; {inferred}" if inferred else ""))
    if kout in ("ifc", "std", "opensees"):
        summary.print_bim_summary(bim)
    summary.out(f"wrote {args.output}")
    return 0
