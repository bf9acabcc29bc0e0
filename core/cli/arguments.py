"""Command-line arguments shared by the sub-commands, and their checks.

Every check turns a bad value into a one-line :class:`ParameterError`
(the command prints ``error: ...`` and exits with status 2).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ..errors import ParameterError
from .console import ConsoleProgress

UNITS_NOTE = """\
units: lengths in metres (real-world coordinates of the input); the threshold
is in points per voxel; the minimum branch length is in skeleton voxels."""

#: The outputs of ``run`` (and ``demo``): DXF, lattice text file, JSON report.
FORMATS = ("dxf", "txt", "json")
#: Outputs of the clean lattice only, on request: IFC, the OpenSees script, the STAAD file (job.BIM_FORMATS)
CLEAN_FORMATS = ("ifc", "opensees", "std")


def number(text: str) -> float:
    """argparse type: any number (range checks happen in the command, as one-line errors)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


#: the largest voxel side (m), threshold (points per voxel) and branch length (voxels) taken: beyond, no cloud
#: of a tower gives a lattice, and the number is a typo
MAX_RESOLUTION_M = 100.0
MAX_THRESHOLD = 10 ** 9
MAX_MIN_BRANCH = 10 ** 6


def check_resolution(value) -> float:
    """``-r``: :func:`towerskel.core.voxels.check_resolution`, and at most :data:`MAX_RESOLUTION_M`."""
    from ..voxels import check_resolution as check

    r = check(value)
    if r > MAX_RESOLUTION_M:
        raise ParameterError(f"resolution must be a voxel side in metres up to {MAX_RESOLUTION_M:g}, got {value!r}")
    return r


def check_threshold(value) -> int:
    """``-t``: :func:`towerskel.core.voxels.check_threshold`, and at most :data:`MAX_THRESHOLD`."""
    from ..voxels import check_threshold as check

    t = check(value)
    if t > MAX_THRESHOLD:
        raise ParameterError(f"threshold must be a whole number of points up to {MAX_THRESHOLD:,}, got {value!r}")
    return t


def check_resolutions(values) -> list[float]:
    return [check_resolution(v) for v in values]


def check_thresholds(values) -> list[int]:
    return [check_threshold(v) for v in values]


def check_finite(value, option: str, lo: float = float("-inf"), hi: float = float("inf"), what: str = "a number"):
    """``value`` (None passes) when a finite number within [lo, hi], else a one-line :class:`ParameterError`
    naming ``option``."""
    import math

    if value is None:
        return None
    if not (math.isfinite(value) and lo <= value <= hi):
        rng = (f" from {lo:g} to {hi:g}" if math.isfinite(lo) and math.isfinite(hi) else
               f" >= {lo:g}" if math.isfinite(lo) else f" up to {hi:g}" if math.isfinite(hi) else "")
        raise ParameterError(f"{option} must be {what}{rng}, got {value:g}")
    return value


def check_min_branch(value) -> int:
    if value is None:
        return 0
    if not (0 <= value <= MAX_MIN_BRANCH) or value != int(value):  # also NaN and inf
        raise ParameterError(f"--min-branch must be a whole number of voxels >= 0 (up to {MAX_MIN_BRANCH:,}), got "
                             f"{value:g}")
    return int(value)


def parse_auto(value, check, name: str):
    """``value`` checked by ``check``, or the string "auto"."""
    if isinstance(value, str) and value.strip().lower() == "auto":
        return "auto"
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number or 'auto', got {value!r}") from None
    return check(v)


def add_cloud_argument(parser) -> None:
    parser.add_argument("cloud", metavar="CLOUD",
                        help="point cloud: .ply .las .laz .xyz .txt .csv .pts .npy, or a COLMAP model/workspace folder")
    parser.add_argument("--classes", metavar="CODE", type=int, nargs="+",
                        help="keep only points of these classification codes (LAS/LAZ), e.g. --classes 15 for pylons")
    add_units_argument(parser)


def add_units_argument(parser) -> None:
    from ..units import UNITS

    parser.add_argument("--units", metavar="U", choices=list(UNITS),
                        help=f"the cloud's length unit ({', '.join(UNITS)}), scaled to metres as it is read (every "
                             "output is then in metres); default: what a LAS/LAZ file's CRS says (a US State Plane "
                             "CRS in feet is scaled), else metres")


def add_output_arguments(parser, default_hint: str) -> None:
    parser.add_argument("-o", "--outdir", metavar="DIR", help=f"output folder (default: {default_hint})")
    parser.add_argument("--force", action="store_true",
                        help="overwrite existing output files even if edited by hand or not written by towerskel")


def add_quiet_argument(parser) -> None:
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress display on stderr")


def add_plots_argument(parser, what: str, needs: str = "matplotlib") -> None:
    parser.add_argument("--no-plots", dest="plots", action="store_false",
                        help=f"do not draw {what} (PNG" + (f", needs {needs})" if needs else ")"))


def plots_wanted(args, matplotlib: bool = True) -> bool:
    """``--no-plots`` not given; for a picture drawn with ``matplotlib`` (not run's preview, drawn with
    Pillow) missing, a warning saying what to install and False."""
    if not getattr(args, "plots", False):
        return False
    if not matplotlib:
        return True
    from ..plots import MISSING, have_matplotlib

    if have_matplotlib():
        return True
    from .summary import warn

    warn(f"no picture: {MISSING}")
    return False


def add_pipeline_arguments(parser, resolution_default="auto", threshold_default="auto") -> None:
    from ..stream import STREAM_MIN_POINTS

    g = parser.add_argument_group("pipeline parameters")
    g.add_argument("-r", "--resolution", metavar="R", default=resolution_default,
                   help=f"voxel side in metres, or 'auto' (default {resolution_default}): about half the member "
                        "width and at least 3 point spacings, measured from the cloud; for a sparse (airborne) "
                        "cloud leave it and -t auto: with --clean the pylon's structure is fitted to the points")
    g.add_argument("-t", "--threshold", metavar="T", default=threshold_default,
                   help=f"keep voxels with at least T points, or 'auto' (default {threshold_default}: above what "
                        "isolated noise voxels hold, up to the split between few-point and member voxels, as far "
                        "as the structure stays whole); 0 or 1 keeps every occupied voxel, too high opens gaps")
    g.add_argument("--min-part", metavar="M", default="auto",
                   help="noise removal before thinning: drop parts of the kept voxels shorter than M metres "
                        "(0: off, the method as published; default auto: 1 m when the parameters are chosen "
                        "for a dense cloud, else off)")
    g.add_argument("--stream", action=argparse.BooleanOptionalAction, default=None,
                   help="read the cloud file in blocks and voxelize it as it is read: memory grows with the "
                        "occupied voxels, not the points (LAS/LAZ, binary PLY, .npy, text; the same lattice). "
                        f"Default: for files of {STREAM_MIN_POINTS // 1_000_000} M points or more")
    g.add_argument("--min-branch", metavar="N", type=number, default=0,
                   help="prune branches ending in an end node that are at most N voxels long (default 0: keep all)")


def add_appliance_arguments(parser) -> None:
    g = parser.add_argument_group("appliance inventory (with --clean; see docs/inspection.md)")
    g.add_argument("--appliances", action="store_true",
                   help="also find the panels, radio units, dishes and omni antennas: <name>_appliances.csv and "
                        ".json, a layer per type in the clean DXF, IfcCommunicationsAppliance in the IFC")
    g.add_argument("--contract", metavar="CSV",
                   help="check the appliances against what each operator may have (implies --appliances)")


def appliance_option(args):
    """The job's ``appliances`` setting from --appliances / --contract (None: not asked for)."""
    if getattr(args, "contract", None):
        return args.contract
    return True if getattr(args, "appliances", False) else None


def add_measured_only_argument(parser) -> None:
    parser.add_argument("--measured-only", action="store_true",
                        help="write only the measured members to the clean outputs (DXF, text, IFC, FE models, "
                             "preview): leave out those the points do not back (placed by symmetry, a template or "
                             "a bridge, or unsupported); the report still counts them")


def add_format_arguments(parser) -> None:
    parser.add_argument("--formats", metavar="FMT", nargs="+", choices=FORMATS + CLEAN_FORMATS, default=list(FORMATS),
                        help="outputs to write: dxf (CAD, metres, real-world coordinates), txt (TowerSkel lattice "
                             "text format), json (report) (default: all three); with --clean also ifc (IFC4X3 "
                             "members, profiles, georeference), opensees (a runnable openseespy script), std "
                             "(STAAD.Pro input)")


def add_bim_arguments(parser, lateral: bool = True, ifc: bool = True) -> None:
    """The frame model's options: supports, bracing, the lateral check, the IFC schema."""
    g = parser.add_argument_group("IFC and finite-element model")
    g.add_argument("--supports", choices=("pinned", "fixed"), default="pinned",
                   help="supports at the leg feet: pinned (translations held) or fixed (default pinned)")
    g.add_argument("--bracing", choices=("frame", "truss"), default="frame",
                   help="frame: every member a 3-D frame element (rigid joints, default); truss: diagonals, "
                        "horizontals and plan braces pin-ended truss elements")
    if lateral:
        g.add_argument("--lateral", metavar="KN", type=number, default=10.0,
                       help="the lateral load case: kN horizontal at the top of the legs, shared by its nodes "
                            "(default 10)")
        g.add_argument("--azimuth", metavar="DEG", type=number, default=0.0,
                       help="direction of the lateral load, degrees from +x towards +y (default 0)")
    if ifc:
        g.add_argument("--crs", metavar="CRS",
                       help="the coordinate reference system of the cloud's coordinates for the IFC's georeference "
                            "(IfcMapConversion) and, on run --appliances, the azimuths' true north, e.g. EPSG:32631 "
                            "(default: what the cloud's or the lattice's file says; a PLY, XYZ or NPY file says none)")
        g.add_argument("--ifc-schema", choices=("IFC4X3_ADD2", "IFC4"), default="IFC4X3_ADD2",
                       help="IFC schema: IFC4X3_ADD2 (default: IfcFacility, ISO 16739-1:2024) or IFC4 (IfcBuilding, "
                            "for tools without IFC4.3)")


def bim_options(args):
    """The ``--supports``/``--bracing``/``--lateral``/``--azimuth``/``--ifc-schema`` values, checked."""
    from ..export.bim import BimOptions

    return BimOptions(support=args.supports, bracing=args.bracing, lateral_kn=getattr(args, "lateral", 10.0),
                      azimuth_deg=getattr(args, "azimuth", 0.0),
                      schema=getattr(args, "ifc_schema", "IFC4X3_ADD2")).validate()


#: Output names are ``<stem><suffix>``: a stem of at most so many bytes leaves room for the longest suffix
#: (``_clean_opensees.py.part``) within the 255 bytes file systems allow a name.
MAX_STEM_BYTES = 200


def cloud_stem(path) -> str:
    """The outputs' name stem: the cloud's name without its extension, cut (with a hash) when so long that
    the output names would pass the file system's limit."""
    from ..atomic_write import fit_name

    p = Path(os.fspath(path))
    try:
        stem = p.name if p.is_dir() else p.stem
    except OSError:  # a name the file system refuses: the reader says so
        stem = p.stem
    return fit_name(stem or "cloud", MAX_STEM_BYTES)


def default_outdir(cloud_path) -> Path:
    return Path(f"{cloud_stem(cloud_path)}_towerskel")


def check_cloud_path(path) -> None:
    """Fail fast (before any work) on a missing, special or looping input path."""
    from ..io.common import check_file

    check_file(path)


def make_progress(args) -> ConsoleProgress:
    return ConsoleProgress(quiet=getattr(args, "quiet", False))


def pipeline_params(args):
    """``-r``, ``-t`` and ``--min-branch`` as :class:`PipelineParams` (None where 'auto': chosen by the job)."""
    from ..pipeline import PipelineParams

    r = parse_auto(args.resolution, check_resolution, "resolution")
    t = parse_auto(args.threshold, check_threshold, "threshold")
    return PipelineParams(resolution=None if r == "auto" else r, threshold=None if t == "auto" else t,
                          min_branch_length=check_min_branch(getattr(args, "min_branch", 0)))


def min_part(args) -> float | None:
    """``--min-part``: metres, or None for 'auto' (the job decides)."""
    value = getattr(args, "min_part", "auto")
    v = parse_auto(value, _check_min_part, "--min-part")
    return None if v == "auto" else v


def _check_min_part(v: float) -> float:
    if not (0 <= v <= MAX_RESOLUTION_M * 10):  # also NaN and inf
        raise ParameterError(f"--min-part must be a length in metres from 0 to {MAX_RESOLUTION_M * 10:g}, got {v:g}")
    return float(v)


def check_cloud_near_lattice(lattice, cloud, cloud_path, lattice_path) -> None:
    """Refuse a ``--cloud`` that does not overlap the lattice it is to measure (another tower's cloud, or one
    in another coordinate system): every member would be sized by class defaults, or measured as missing."""
    import numpy as np

    from ..errors import InputFileError
    from ..voxels import min_max

    if cloud is None or len(cloud) == 0 or lattice.n_nodes == 0:
        return
    g = lattice.global_nodes()
    llo, lhi = g.min(axis=0), g.max(axis=0)
    clo, chi = min_max(cloud.xyz)
    clo, chi = clo + cloud.offset, chi + cloud.offset
    gap = float(np.linalg.norm(np.maximum(0.0, np.maximum(llo - chi, clo - lhi))))
    if gap > max(1.0, 0.05 * float(np.max(lhi - llo))):
        raise InputFileError(f"the cloud lies {gap:,.1f} m away from the lattice {Path(lattice_path).name}: it is not "
                             "that lattice's cloud (or one of them is in another coordinate system)", cloud_path)


def read_input(args, progress):
    """The CLOUD argument read (with ``--classes``) as the ``read`` stage; the reader's warnings printed."""
    from ..io import read_cloud
    from .summary import warn_cloud

    with progress.step("read"):
        cloud = read_cloud(args.cloud, classes=args.classes, units=getattr(args, "units", None))
    warn_cloud(cloud)
    return cloud
