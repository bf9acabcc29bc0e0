"""``towerskel georef``: fit the cloud-to-survey similarity from control points or a calibrated bar."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputFileError, ParameterError

NAME = "georef"
HELP = "scale / georeference a cloud from surveyed control points or a calibrated bar"
ORDER = 60
DESCRIPTION = """\
Fit the 7-parameter similarity (scale, rotation, translation) that takes the
cloud's frame to the survey frame, from ground control points (GCPs) surveyed
in SURVEYED and picked in the cloud in MEASURED (CSV: id, x, y, z [, role]
[, strip]; role GCP or CP; no role = GCP).  Before anything is rejected a
mirror image is looked for (refused, naming the cloud axis to flip).  Blunders
are then found by consensus (every triple of GCPs proposes the points that
agree with it) and a statistical test of each GCP against the scatter of the
others (family-wise significance --alpha; sigma0 from the data, or --sigma);
a GCP is excluded only when the test rejects it and it misses the others' fit
by more than --min-blunder metres, and at most --max-reject of them.  Prints
the transform with its error budget (sigma0, degrees of freedom, standard
errors, geometry condition), the residuals with standardized residuals, the
RMSE table and the GSA level judged at 95 % confidence; --html writes a
surveyor's report with plots.

With --bar (and no SURVEYED/MEASURED) only the scale is fixed, from a
calibrated bar: its two ends in the cloud and its known length.

examples:
  towerskel georef survey.csv picked.csv --save-transform T.json
  towerskel georef survey.csv picked.csv --outlier 0.05 --apply tower.ply -o tower_geo.ply
  towerskel georef --bar 0.1 0.2 0.0 1.3 0.2 0.1 1.000 --apply cloud.ply -o scaled.ply
  towerskel georef --bar-ids B1 B2 1.000 picked.csv --save-transform bar.json
"""


def add_arguments(p):
    p.add_argument("surveyed", nargs="?", help="CSV of surveyed points (survey frame)")
    p.add_argument("measured", nargs="?", help="CSV of the same ids measured in the cloud's frame")
    p.add_argument("--min-blunder", "--outlier", dest="outlier", type=float, default=0.05, metavar="M",
                   help="never exclude a GCP that misses the fit of the others by M metres or less, whatever the "
                        "test says (default 0.05; --outlier is the old name)")
    p.add_argument("--alpha", type=float, default=0.1, metavar="A",
                   help="family-wise significance of the blunder test: the chance that a set of good GCPs loses "
                        "one (default 0.1; each GCP is tested at A / n)")
    p.add_argument("--max-reject", type=float, default=0.25, metavar="SHARE",
                   help="cap on the share of GCPs excluded (default 0.25; at least one from 4 GCPs); a warning "
                        "says when it is reached")
    p.add_argument("--sigma", type=float, metavar="S",
                   help="a-priori standard deviation of one coordinate (m): chi-square tests with it and a "
                        "global test of sigma0 against it (default: sigma0 of the data, F tests)")
    p.add_argument("--rigid", action="store_true", help="fix the scale at 1 (6-parameter rigid fit)")
    p.add_argument("--no-outlier", action="store_true", help="use every GCP, reject nothing")
    p.add_argument("--crs", default="", metavar="NAME",
                   help="the survey frame's coordinate reference system, e.g. EPSG:28992 (recorded in the "
                        "transform, the outputs and the report)")
    p.add_argument("--vertical-datum", default="", metavar="NAME", help="its vertical datum, e.g. NAP")
    p.add_argument("--html", metavar="REPORT.html",
                   help="write the surveyor's report (tables and plots, one self-contained file; needs matplotlib)")
    p.add_argument("--bar", type=float, nargs=7, metavar=("X1", "Y1", "Z1", "X2", "Y2", "Z2", "LENGTH"),
                   help="calibrated bar: its ends in the cloud frame and its length (m); fixes scale only")
    p.add_argument("--bar-ids", nargs=3, metavar=("ID1", "ID2", "LENGTH"),
                   help="calibrated bar whose ends are points ID1 and ID2 of the one CSV given")
    p.add_argument("--bar-centre", type=float, nargs=3, metavar=("X", "Y", "Z"),
                   help="scale about this point (default: the bar's midpoint)")
    p.add_argument("--apply", metavar="CLOUD_OR_LATTICE",
                   help="transform this cloud (any readable format) or lattice (.dxf / lattice .txt)")
    p.add_argument("-o", "--output", metavar="OUT", help="where --apply writes (cloud: .ply; lattice: .dxf or .txt)")
    p.add_argument("--save-transform", "-t", metavar="T.json",
                   help="write the transform (JSON with centred parameters and 4x4 matrix; .txt = matrix only)")
    p.add_argument("--matrix", metavar="M.txt", help="also write the 4x4 matrix as plain text (CloudCompare style)")
    p.add_argument("--json", metavar="REPORT.json", help="write transform, residuals, RMSE table and level as JSON")
    p.add_argument("--csv", metavar="RMSE.csv", help="write the RMSE table; residuals go to <name>_residuals.csv")
    p.add_argument("--force", action="store_true", help="overwrite output files even if edited by hand")


#: measured GCPs farther than this from the --apply cloud's or lattice's box (and than its size) were picked
#: in another frame (m)
FAR_FROM_TARGET_M = 100.0


def check_options(args) -> None:
    """The options' values, each refused in one line naming the option (before any file is read)."""
    import math

    from ..crs import check_crs

    def finite(v):
        return v is not None and math.isfinite(v)

    if not (finite(args.outlier) and args.outlier >= 0):
        raise ParameterError(f"--min-blunder must be a length in metres >= 0 (--no-outlier rejects nothing), got "
                             f"{args.outlier:g}")
    if not (finite(args.alpha) and 0 < args.alpha < 1):
        raise ParameterError(f"--alpha must be a significance between 0 and 1 (e.g. 0.1), got {args.alpha:g}")
    if not (finite(args.max_reject) and 0 <= args.max_reject < 1):
        raise ParameterError(f"--max-reject must be a share in [0, 1), got {args.max_reject:g}")
    if args.sigma is not None and not (finite(args.sigma) and args.sigma > 0):
        raise ParameterError(f"--sigma must be a standard deviation in metres > 0 and finite, got {args.sigma:g}")
    if args.bar and not all(finite(v) for v in args.bar):
        raise ParameterError("--bar takes seven finite numbers: the two ends' x y z and the length")
    if args.bar_centre and not all(finite(v) for v in args.bar_centre):
        raise ParameterError("--bar-centre takes three finite numbers")
    args.crs = check_crs(args.crs, "--crs") or ""


def check_near_target(measured, used_ids, target, path) -> None:
    """Refuse when the GCPs measured in the cloud's frame lie far from the cloud or lattice ``target`` that
    --apply transforms: they were picked in another frame, and the transform would throw it far away."""
    import numpy as np

    from ..lattice import Lattice

    idx = measured.index()
    pts = np.array([measured.xyz[idx[i]] for i in used_ids if i in idx]).reshape(-1, 3)
    if not len(pts) or (target.n_nodes == 0 if isinstance(target, Lattice) else len(target) == 0):
        return
    g = target.global_nodes() if isinstance(target, Lattice) else target.xyz_at(np.zeros(3))
    lo, hi = g.min(axis=0), g.max(axis=0)
    gap = float(np.max(np.linalg.norm(np.maximum(lo - pts, 0) + np.maximum(pts - hi, 0), axis=1)))
    size = float(np.linalg.norm(hi - lo))
    if gap > max(FAR_FROM_TARGET_M, size):
        raise InputFileError(f"the measured GCPs lie up to {gap:.4g} m from {Path(path).name} (it spans {size:.1f} m): "
                             "they were not picked in its frame; pick them in the file --apply transforms",
                             measured.path or None)


def _bar(args):
    from ..survey import bar_scale, read_points

    centre = args.bar_centre
    if args.bar:
        v = args.bar
        return bar_scale(v[0:3], v[3:6], v[6], centre=centre)
    id1, id2, length = args.bar_ids
    src = args.surveyed or args.measured
    if not src:
        raise ParameterError("--bar-ids needs the CSV holding the bar's end points")
    pts = read_points(src)
    idx = pts.index()
    for pid in (id1, id2):
        if pid not in idx:
            raise InputFileError(f"bar end {pid!r} is not in the file", src)
    try:
        length_m = float(length)
    except ValueError:
        raise ParameterError(f"--bar-ids length {length!r} is not a number") from None
    return bar_scale(pts.xyz[idx[id1]], pts.xyz[idx[id2]], length_m, centre=centre, path=src)


def _print_transform(t):
    s = t.summary()
    ppm = f"  ({s['scale_ppm']:+.3f} ppm)" if abs(t.scale - 1.0) < 0.01 else ""
    print(f"scale          {t.scale:.10f}{ppm}")
    ax = ", ".join(f"{v:.4f}" for v in s["rotation_axis"])
    print(f"rotation       {s['rotation_deg']:.6f} deg about ({ax})")
    print("omega/phi/kappa " + " ".join(f"{v:.6f}" for v in s["omega_phi_kappa_deg"]) + " deg  (R = Rz(k) Ry(p) Rx(o))")
    print("  rX rY rZ     " + " ".join(f"{v:.4f}" for v in s["rotation_position_vector_arcsec"])
          + " arcsec, position vector (coordinate frame: signs reversed)")
    print("translation    " + " ".join(f"{v:.4f}" for v in s["translation"]))


def print_budget(g):
    """sigma0, dof, geometry and the parameter table with standard errors."""
    from ..survey import format_table

    b = g.fit.budget
    prior = f", a-priori sigma {b.sigma_prior * 100:.2f} cm" if b.sigma_prior else ""
    print(f"sigma0         {b.sigma0 * 100:.3f} cm per coordinate, {b.dof} degrees of freedom ({b.n} GCPs){prior}")
    if b.global_test:
        gt = b.global_test
        print(f"global test    sigma0 / sigma = {gt['ratio']:.2f}, chi2 = {gt['statistic']:.1f} on {gt['dof']} dof, "
              f"p = {gt['p_value']:.3g} ({'passed' if gt['passed'] else 'FAILED'})")
    print(f"geometry       condition {b.condition:.3g} (warning above 10); rotation about the weakest axis "
          f"±{b.sigma_weak_rad / 4.84813681109536e-06:.2f}\" = ±{b.sigma_weak_rad * b.extent * 100:.2f} cm at "
          f"{b.extent:.1f} m")
    if g.crs or g.vertical_datum:
        print(f"survey frame   {g.crs or '(CRS not given)'}; vertical datum {g.vertical_datum or '(not given)'}")
    print()
    print(format_table(b.parameter_table(g.transform), ("name", "value", "std", "unit"), digits=5))


def run(args) -> int:
    from ..survey import (RMSE_COLUMNS, format_table, georeference, read_points, save_transform,
                          transform_cloud, transform_lattice)
    from ..export.outputs import OutputSet
    from ..lattice import Lattice
    from ..report import write_json_report
    from ..survey.accuracy import residuals_path, write_rows_csv
    from ..survey.similarity import write_matrix
    from ..survey.files import read_cloud_or_lattice, write_cloud_or_lattice

    check_options(args)
    if args.apply and not args.output:
        raise ParameterError("--apply needs -o OUT (the transformed file is never written over the input)")
    if args.output and not args.apply:
        raise ParameterError("-o is the output of --apply; give --apply CLOUD_OR_LATTICE")
    if args.output and Path(args.output).suffix.lower() not in (".ply", ".dxf", ".txt"):
        raise ParameterError(f"-o {args.output}: give a .ply name for a cloud, .dxf or .txt for a lattice")
    if args.apply and args.output and Path(args.apply).resolve() == Path(args.output).resolve():
        raise ParameterError("-o must differ from the --apply input (it is never overwritten)")
    targets = [args.save_transform, args.matrix, args.output, args.json, args.html]
    targets += [args.csv, residuals_path(args.csv)] if args.csv else []
    outputs = OutputSet([f for f in targets if f], force=args.force, protect=[args.surveyed, args.measured, args.apply])
    if args.html:
        from ..survey.plots import require_matplotlib
        require_matplotlib()
    outputs.prepare()  # before any work: never over an input or a hand-edited file
    report: dict = {}
    target = None
    bar = args.bar or args.bar_ids
    if bar and args.surveyed and args.measured:
        raise ParameterError("give either SURVEYED MEASURED (control points) or a bar, not both")
    if bar:
        t = _bar(args)
        b = t.meta["bar"]
        print(f"bar: measured {b['measured_length']:.6f} m in the cloud, calibrated {b['length_m']:.6f} m")
        _print_transform(t)
        report = {"transform": t.to_dict()}
    else:
        if not (args.surveyed and args.measured):
            raise ParameterError("give SURVEYED and MEASURED point files (or --bar / --bar-ids)")
        threshold = None if args.no_outlier else args.outlier
        measured = read_points(args.measured)
        target = read_cloud_or_lattice(args.apply) if args.apply else None
        g = georeference(read_points(args.surveyed), measured, threshold=threshold,
                         alpha=args.alpha, max_reject=args.max_reject, sigma=args.sigma, crs=args.crs,
                         vertical_datum=args.vertical_datum, fix_scale=1.0 if args.rigid else None)
        t = g.transform
        if target is not None:
            check_near_target(measured, [u["id"] for u in g.fitted_from()["gcp_used"]], target, args.apply)
        n_used = int(g.fit.used.sum())
        test = "chi-square, a-priori sigma" if args.sigma else "F, sigma0 of the others"
        print(f"{n_used} GCP(s) used, {len(g.fit.excluded)} excluded"
              + (f" (consensus + {test} test at alpha {args.alpha} family-wise, minimum blunder {threshold} m, "
                 f"cap {g.fit.cap})" if threshold is not None else " (no outlier test)"))
        for e in g.fit.excluded:
            p = f", p = {e['p_value']:.2g}" if e.get("p_value") is not None else ""
            print(f"  excluded {e['id']} (row {e['row']}): the other GCPs put it {e['loo_residual_m']:.3f} m away{p}")
        for w in g.fit.warnings:
            print(f"  warning: {w}")
        if g.pairs.unmatched_surveyed:
            print(f"  surveyed but not measured (ignored): {', '.join(g.pairs.unmatched_surveyed)}")
        _print_transform(t)
        print_budget(g)
        print()
        print(format_table(g.report.residuals, g.report.columns))
        print()
        print(format_table(g.report.rows, RMSE_COLUMNS))
        print()
        print(f"level of detail ({g.report.lod_basis}): {g.report.lod['text']}")
        for w in g.report.notes:
            if w not in g.fit.warnings:
                print(f"note: {w}")
        report = g.to_dict()
        if args.csv:
            base = Path(args.csv)
            write_rows_csv(base, g.report.rows, RMSE_COLUMNS)
            res = residuals_path(base)
            write_rows_csv(res, g.report.residuals, g.report.columns)
            print(f"wrote {base} and {res}")
    if args.save_transform:
        save_transform(args.save_transform, t)
        print(f"wrote {args.save_transform}")
    if args.matrix:
        write_matrix(args.matrix, t)
        print(f"wrote {args.matrix} (4x4 matrix; the GCPs used and excluded follow as # lines)")
    if args.apply:
        obj = target if not bar and target is not None else read_cloud_or_lattice(args.apply)
        if isinstance(obj, Lattice):
            out = transform_lattice(obj, t)
            what = f"lattice of {out.n_nodes} nodes, {out.n_edges} beams"
        else:
            out = transform_cloud(obj, t)
            what = f"cloud of {len(out)} points"
        write_cloud_or_lattice(args.output, out)
        print(f"wrote {args.output}: {what}, offset {' '.join(f'{v:.0f}' for v in out.offset)}")
    if args.json:
        write_json_report(report, args.json)
        print(f"wrote {args.json}")
    if args.html:
        from ..survey.report_html import write_georef_html

        write_georef_html(args.html, g if not bar else None, report)
        print(f"wrote {args.html}")
    outputs.record()
    if not (args.save_transform or args.json or args.apply or args.matrix or args.csv or args.html):
        print("(nothing written: add --save-transform T.json, --json, --csv, --html or --apply)")
    return 0
