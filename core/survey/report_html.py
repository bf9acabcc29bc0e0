"""The surveyor's report: one self-contained HTML file (tables, and plots as embedded base64 PNG).

``write_georef_html`` (from a :class:`.georef.Georeference` and its JSON
dict), ``write_accuracy_html`` and ``write_c2c_html`` hold the same
figures as the JSON and CSV beside them, laid out for reading and signing:
the survey frame (CRS, vertical datum), the transform with the rotation
convention and its angles in arc-seconds, the error budget and the
parameter table with standard errors, warnings, the per-point table with
residuals and standardized residuals, the RMSE table, the level of detail
with the statistic it was judged at, and the plots of :mod:`.plots`.
Nothing is loaded from elsewhere when the file is opened.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import math

import numpy as np

from . import plots
from .accuracy import RMSE_COLUMNS

CSS = """
body{font-family:DejaVu Sans,Arial,sans-serif;margin:24px;color:rgb(34,34,34);max-width:1100px}
h1{font-size:22px;margin-bottom:4px} h2{font-size:17px;margin-top:26px;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:12px;margin:6px 0} td,th{border:1px solid #ccc;padding:3px 7px}
th{background:#eef2f7;text-align:left} td.n{text-align:right;font-family:DejaVu Sans Mono,monospace}
.warn{background:#fff4e0;border-left:4px solid #e69500;padding:6px 10px;margin:6px 0}
.ok{background:#eaf6ee;border-left:4px solid #2e8b57;padding:6px 10px;margin:6px 0}
.small{color:dimgray;font-size:11px} img{max-width:100%;border:1px solid #ddd;margin:6px 0}
tr.excluded td{background:#fdecea} tr.flag td{background:#fff4e0}
"""


def _e(v) -> str:
    return html.escape(str(v))


def _cell(v, digits: int = 3) -> str:
    if v is None:
        return "<td></td>"
    if isinstance(v, bool):
        return f"<td>{'yes' if v else 'no'}</td>"
    if isinstance(v, (int, np.integer)):
        return f"<td class='n'>{int(v)}</td>"
    if isinstance(v, (float, np.floating)):
        return "<td class='n'>nan</td>" if not math.isfinite(v) else f"<td class='n'>{v:.{digits}f}</td>"
    return f"<td>{_e(v)}</td>"


def table(rows: list[dict], columns, digits: int = 3, row_class=None) -> str:
    head = "".join(f"<th>{_e(c)}</th>" for c in columns)
    body = []
    for r in rows:
        cls = row_class(r) if row_class else ""
        body.append(f"<tr class='{cls}'>" + "".join(_cell(r.get(c), digits) for c in columns) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def image(png: bytes, alt: str) -> str:
    return f"<img alt='{_e(alt)}' src='data:image/png;base64,{base64.b64encode(png).decode('ascii')}'>"


def page(title: str, parts: list[str]) -> str:
    from .. import __version__

    stamp = _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'>"
            f"<title>{_e(title)}</title><style>{CSS}</style></head><body>"
            f"<h1>{_e(title)}</h1><p class='small'>TowerSkel {_e(__version__)}, {stamp}</p>"
            + "\n".join(parts) + "</body></html>\n")


def _write(path, text: str) -> None:
    from ..export.outputs import atomic_output

    with atomic_output(path, "w", encoding="utf-8") as fh:
        fh.write(text)


def _warnings(ws) -> str:
    return "".join(f"<div class='warn'>{_e(w)}</div>" for w in ws)


def transform_section(t: dict) -> str:
    rows = [("scale", f"{t['scale']:.10f}  ({t['scale_ppm']:+.4f} ppm)"),
            ("rotation", f"{t['rotation_deg']:.6f}° about ({', '.join(f'{v:.4f}' for v in t['rotation_axis'])})"),
            ("rX, rY, rZ (position vector)", ", ".join(f"{v:.4f}\"" for v in t["rotation_position_vector_arcsec"])),
            ("rX, rY, rZ (coordinate frame)", ", ".join(f"{v:.4f}\"" for v in t["rotation_coordinate_frame_arcsec"])),
            ("omega, phi, kappa", ", ".join(f"{v:.8f}°" for v in t["omega_phi_kappa_deg"])),
            ("translation (4x4)", ", ".join(f"{v:.4f}" for v in t["translation"]) + " m"),
            ("definition", t.get("definition", "")),
            ("rotation convention", t.get("rotation_convention", ""))]
    body = "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in rows)
    m = "".join("<tr>" + "".join(f"<td class='n'>{v:.9f}</td>" for v in row) + "</tr>" for row in t["matrix"])
    return f"<h2>Transform</h2><table>{body}</table><p class='small'>4x4 matrix [sR | t]:</p><table>{m}</table>"


def level_section(lod: dict, basis: str) -> str:
    if not lod:
        return ""
    cls = "ok" if lod.get("level") else "warn"
    extra = ""
    if lod.get("lenient"):
        iv = lod.get("interval_mm") or [float("nan")] * 2
        axes = ", ".join(f"{v:.2f}" for v in lod.get("axes_mm") or [])
        extra = (f"<p class='small'>95 % value {lod.get('value_mm') or 0:.2f} mm ({_e(lod.get('statistic'))}); "
                 f"RMSE {lod.get('rmse_mm') or 0:.2f} mm; error ellipsoid axes {axes} mm, its 95 % radius "
                 f"{lod.get('radius_95_mm') or 0:.2f} mm (90 % interval {iv[0]:.2f}-{iv[1]:.2f} mm; the equal-axes "
                 f"factor 1.6140 x RMSE would say {lod.get('rmse_x_factor_mm') or 0:.2f} mm)"
                 + (f"; empirical 95th percentile {lod['p95_mm']:.2f} mm" if lod.get("p95_mm") is not None else "")
                 + f". The lenient reading: {_e(lod['lenient'].get('text', ''))}.</p>")
    return (f"<h2>Level of detail (GSA BIM Guide for 3D Imaging)</h2><p class='small'>judged on: {_e(basis)}</p>"
            f"<div class='{cls}'>{_e(lod.get('text', ''))}</div>{extra}")


def _residual_rows(report: dict) -> tuple[list[dict], tuple]:
    rows = report["residuals"]
    cols = ("id", "role", "strip", "status", "dx_cm", "dy_cm", "dz_cm", "dxy_cm", "d_cm")
    if rows and "w_x" in rows[0]:
        cols += ("w_x", "w_y", "w_z", "test_p")
    return rows, cols


def residual_plots(ids, xy, res_cm, status, tolerance_cm=None) -> str:
    plan = plots.residual_plan(xy, res_cm[:, :2], ids, status)
    height = plots.residual_height(ids, res_cm[:, 2], status, tolerance_cm)
    return ("<h2>Residual plots</h2>" + image(plan, "residual vectors in plan")
            + image(height, "height residuals"))


def write_georef_html(path, g, report: dict) -> None:
    """The report of one ``georef`` run (``g`` is None for a calibrated bar: transform only)."""
    plots.require_matplotlib()
    parts = []
    crs = report.get("crs") or ""
    vd = report.get("vertical_datum") or ""
    parts.append(f"<h2>Survey frame</h2><table><tr><th>CRS</th><td>{_e(crs or 'not given (use --crs)')}</td></tr>"
                 f"<tr><th>vertical datum</th><td>{_e(vd or 'not given (use --vertical-datum)')}</td></tr></table>")
    if g is None:
        parts.append(transform_section(report["transform"]))
        _write(path, page("TowerSkel scale from a calibrated bar", parts))
        return
    ff = report["fitted_from"]
    parts.append(f"<p class='small'>surveyed: {_e(ff['surveyed_file'])}; measured: {_e(ff['measured_file'])}; "
                 f"{len(ff['gcp_used'])} GCPs used, {len(ff['gcp_excluded'])} excluded, "
                 f"{len(ff['check_points'])} check points</p>")
    parts.append(_warnings(report.get("warnings", [])))
    parts.append(transform_section(report["transform"]))
    b = report["error_budget"]
    bt = report["blunder_test"]
    gt = b.get("global_test")
    rows = [("sigma0 (one coordinate)", f"{b['sigma0_m'] * 100:.3f} cm"),
            ("degrees of freedom", f"{b['dof']} ({b['n']} GCPs x 3 - {6 if b['scale_fixed'] else 7})"),
            ("a-priori sigma", f"{b['sigma_prior_m'] * 100:.3f} cm" if b.get("sigma_prior_m") else "not given"),
            ("global test", "" if not gt else f"sigma0/sigma {gt['ratio']:.2f}, p = {gt['p_value']:.3g}"),
            ("geometry condition", f"{b['geometry_condition']:.3g} (warning above 10)"),
            ("rotation about the weakest axis", f"±{b['rotation_std_weak_axis_arcsec']:.2f}\" = "
                                                f"±{b['rotation_std_weak_axis_at_extent_m'] * 100:.2f} cm at "
                                                f"{b['gcp_extent_m']:.1f} m"),
            ("blunder test", f"{bt.get('test')} test, alpha {bt['alpha_family']} family-wise "
                             f"({bt['alpha_point']:.3g} per GCP), minimum blunder {report['outlier_threshold_m']} m, "
                             f"cap {bt['cap']} GCP(s); {bt.get('candidates', 1)} candidate sets; "
                             + ("consistent" if bt.get("consistent", True) else "CAP REACHED"))]
    parts.append("<h2>Error budget</h2><table>" + "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>"
                                                        for k, v in rows) + "</table>")
    parts.append("<h3>Parameters with standard errors (1 sigma)</h3>"
                 + table(b["parameter_table"], ("name", "value", "std", "unit"), digits=5))
    if report["excluded"]:
        parts.append("<h2>Excluded GCPs</h2>" + table(report["excluded"], ("id", "row", "loo_residual_m", "statistic",
                                                                           "p_value", "test"), digits=4))
    rows, cols = _residual_rows(report)
    ap = bt["alpha_point"]

    def cls(r):
        if r.get("status") == "excluded":
            return "excluded"
        return "flag" if r.get("test_p") is not None and r["test_p"] < ap else ""
    parts.append("<h2>Residuals per point (cm; w = standardized residual; test_p = p-value of the point's outlier "
                 "test)</h2>" + table(rows, cols, digits=3, row_class=cls))
    parts.append("<h2>RMSE (cm)</h2>" + table(report["rmse"], RMSE_COLUMNS, digits=3))
    parts.append(level_section(report["level_of_detail"], report["level_of_detail_basis"]))
    notes = [n for n in report.get("notes", []) if n not in report.get("warnings", [])]
    parts.append(_warnings(notes))
    res_cm = np.array([[r["dx_cm"], r["dy_cm"], r["dz_cm"]] for r in report["residuals"]]).reshape(-1, 3)
    tol = report["level_of_detail"].get("tolerance_mm")
    parts.append(residual_plots([r["id"] for r in report["residuals"]], g.pairs.surveyed[:, :2], res_cm,
                                [r["status"] for r in report["residuals"]], tol / 10.0 if tol else None))
    _write(path, page("TowerSkel georeference report", parts))


def write_accuracy_html(path, pairs, rep, transform: dict | None = None) -> None:
    """The report of one ``accuracy`` run."""
    plots.require_matplotlib()
    parts = [f"<p class='small'>surveyed: {_e(pairs.surveyed_path)}; measured: {_e(pairs.measured_path)}</p>"]
    if transform:
        parts.append(transform_section(transform))
    d = rep.to_dict()
    rows, cols = _residual_rows(d)
    parts.append("<h2>Residuals per point (cm)</h2>" + table(rows, cols))
    parts.append("<h2>RMSE (cm)</h2>" + table(d["rmse"], RMSE_COLUMNS))
    parts.append(level_section(d["level_of_detail"], d["level_of_detail_basis"]))
    parts.append(_warnings(d.get("notes", [])))
    res_cm = np.array([[r["dx_cm"], r["dy_cm"], r["dz_cm"]] for r in rows]).reshape(-1, 3)
    tol = d["level_of_detail"].get("tolerance_mm")
    parts.append(residual_plots([r["id"] for r in rows], pairs.surveyed[:, :2], res_cm, [r["status"] for r in rows],
                                tol / 10.0 if tol else None))
    _write(path, page("TowerSkel accuracy report", parts))


def c2c_scope(max_dist: float | None, clamp) -> str:
    """What the overlap of a ``c2c`` report is: it read 'max distance none m; ... points beyond the max distance
    left out' when no --max-dist was given."""
    if not max_dist:
        return "no max distance: the overlap is the points inside the reference cloud's bounding box"
    return (f"max distance {max_dist:g} m: the points inside the reference's bounding box grown by it, "
            + ("those farther clamped at it" if clamp else "those farther left out"))


def write_c2c_html(path, rows: list[dict], distances: list, columns, signed: bool, clamp: float | None,
                   max_dist: float | None) -> None:
    """The report of one ``c2c`` run: the table and one histogram per pair (``distances`` in metres)."""
    plots.require_matplotlib()
    parts = [f"<p class='small'>{c2c_scope(max_dist, clamp)}; "
             f"{'signed (reference normal)' if signed else 'unsigned'} distances</p>",
             "<h2>Distances (cm)</h2>" + table(rows, columns, digits=3)]
    for r, d in zip(rows, distances):
        title = f"{r['compared']} -> {r['reference']}"
        png = plots.c2c_histogram(np.asarray(d) * 100.0, title, signed=signed,
                                  clamp_cm=None if not clamp else clamp * 100.0)
        parts.append(f"<h2>{_e(title)}</h2>" + image(png, title))
    _write(path, page("TowerSkel cloud-to-cloud report", parts))
