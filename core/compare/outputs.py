"""What a comparison writes: the report (JSON), the changes (CSV), the change lattice (text and DXF), each
survey's lattice with its member ids, the appliances with their ids, and the HTML report.

Files in the output folder (``NAME`` = ``compare`` unless given):

* ``NAME.json`` -- every number: both surveys, the alignment and its
  uncertainty, the thresholds, each member and appliance with its
  measurements, the changes, the seconds;
* ``NAME_changes.csv`` -- one row per change: kind, id, class or type,
  where (x y z of its middle), the measured value, its standard error, the
  threshold it passed, a note;
* ``NAME_changes.txt`` / ``NAME_changes.dxf`` -- the model's members as a
  lattice (the earlier position; an added member the later one): per beam
  ``member_id``, ``change`` (``-`` for none), ``value_m``, ``sigma_m``
  (text attributes); in the DXF one layer per change kind
  (:data:`CHANGE_LAYERS`, members) and per appliance change
  (:data:`APPLIANCE_LAYERS`, the bodies' boxes);
* ``<survey>_members.txt`` -- each survey's clean lattice with the stable ids
  (``edge_attrs["member_id"]``); the later one is what a third survey is
  compared with (give this file, or the folder);
* ``<survey>_appliances.json`` -- each survey's appliances with their stable ids;
* ``NAME.html`` -- the report with before / after views (:mod:`.report_html`).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..report import json_safe

FORMAT = "towerskel.compare"
VERSION = 1

#: DXF layer and colour (AutoCAD index) of each member state; the hues of the HTML report's and Blender's (re-aimed
#: pink 231, re-tilted cyan 4, replaced olive 52, as compare.html and the Blender collection draw them)
CHANGE_LAYERS = {"missing": ("CHANGE_MISSING", 1), "added": ("CHANGE_ADDED", 3), "displaced": ("CHANGE_DISPLACED", 6),
                 "bent": ("CHANGE_BENT", 30), "": ("CHANGE_NONE", 8), "not measured": ("NOT_MEASURED", 9)}
APPLIANCE_LAYERS = {"added": ("APPLIANCE_ADDED", 3), "removed": ("APPLIANCE_REMOVED", 1),
                    "moved": ("APPLIANCE_MOVED", 6), "re-aimed": ("APPLIANCE_REAIMED", 231),
                    "re-tilted": ("APPLIANCE_RETILTED", 4), "replaced": ("APPLIANCE_REPLACED", 52),
                    "": ("APPLIANCE_NONE", 8)}
CSV_COLUMNS = ["kind", "what", "id", "class", "x", "y", "z", "value", "unit", "sigma", "threshold", "note"]


def _mid(row: dict) -> list:
    if "from" in row:
        return (0.5 * (np.asarray(row["from"]) + np.asarray(row["to"]))).tolist()
    c = row.get("earlier_centre") or row.get("later_centre")
    return list(c) if c is not None else [None, None, None]


def change_rows(cmp) -> list[dict]:
    """One row per change (members, then appliances), the CSV's columns plus the detail."""
    out = []
    for r in cmp.members.rows:
        if not r["change"]:
            continue
        out.append({"kind": r["change"], "what": "member", "id": r["id"], "class": r["class"],
                    "x": _mid(r)[0], "y": _mid(r)[1], "z": _mid(r)[2],
                    "value": r.get("value_m"), "unit": "m" if r.get("value_m") is not None else "",
                    "sigma": r.get("sigma_m"), "threshold": r.get("threshold_m"), "note": r.get("note", "")})
    for r in cmp.appliances.get("rows", []):
        if not r["change"]:
            continue
        for kind in r["change"].split(", "):
            value, unit, sigma, thr = None, "", None, None
            k = cmp.appliances.get("k")
            if kind == "moved":
                value, unit, sigma = r["move_m"], "m", r["move_sigma_m"]
            elif kind == "re-aimed":
                value, unit, sigma = r["azimuth_change_deg"], "deg", r["azimuth_sigma_deg"]
            elif kind == "re-tilted":
                value, unit, sigma = r["tilt_change_deg"], "deg", r["tilt_sigma_deg"]
            if sigma is not None and k is not None:
                thr = k * sigma
            m = _mid(r) if kind != "added" else list(r["later_centre"])
            out.append({"kind": kind, "what": "appliance", "id": r["id"], "class": r["type"], "x": m[0], "y": m[1],
                        "z": m[2], "value": value, "unit": unit, "sigma": sigma, "threshold": thr,
                        "note": r.get("note", "")})
    return out


def verdict_text(n_changes: int, by_kind: dict, states: dict, n_members: int) -> str:
    """The comparison's one-line verdict; the members not measured are said (on a sparse scan none is, and
    'no change found' alone read as a finding)."""
    verdict = "no change found" if not n_changes else \
        f"{n_changes} change{'s' if n_changes != 1 else ''}: " + ", ".join(f"{n} {k}" for k, n in by_kind.items())
    unmeasured = states.get("not measured", 0)
    if unmeasured:
        verdict += (f"; none of the {n_members} members could be measured" if unmeasured == n_members else
                    f"; {unmeasured} of the {n_members} members not measured") + \
            " (their points do not show them clearly in both surveys)"
    return verdict


def build_report(cmp) -> dict:
    mc = cmp.members
    members = [r for r in mc.rows if r["state"] != "merged"]
    changes = change_rows(cmp)
    by_kind: dict = {}
    for c in changes:
        by_kind[c["kind"]] = by_kind.get(c["kind"], 0) + 1
    states: dict = {}
    for r in members:
        states[r["state"]] = states.get(r["state"], 0) + 1
    a, b = cmp.earlier, cmp.later
    verdict = verdict_text(len(changes), by_kind, states, len(members))
    rep = {
        "format": FORMAT, "version": VERSION,
        "earlier": a.describe(), "later": b.describe(),
        "alignment": cmp.alignment.summary(),
        "thresholds": {"detection_sigmas": mc.k, "alpha": cmp.params.alpha, "calibration": mc.calibration,
                       "present_share": mc.present_share, "absent_share": mc.absent_share,
                       "min_bow_ratio": cmp.params.min_bow_ratio, "min_displacement_m": cmp.params.min_displacement,
                       "radius_m": cmp.radius, "georef_accuracy_m": cmp.params.georef_accuracy,
                       "appliance_detection_sigmas": cmp.appliances.get("k")},
        "summary": {"verdict": verdict, "changes": len(changes), "by_kind": by_kind, "members": len(members),
                    "member_states": states, "appliances": len(cmp.appliances.get("rows", []))},
        "changes": changes,
        "members": members,
        "appliances": cmp.appliances,
        "notes": list(cmp.notes),
        "seconds": dict(cmp.seconds),
    }
    return json_safe(rep)


# ------------------------------------------------------------------ the lattices
def later_ids(cmp) -> list[str]:
    """Per edge of the later lattice: its member id ("" for a member of class other)."""
    ids = cmp.model.ids
    return [ids[j] if j >= 0 else "" for j in cmp.later_edge_model]


def earlier_ids(cmp) -> list[str]:
    out = [""] * cmp.earlier.lattice.n_edges
    for j, edges in enumerate(cmp.model.a_edges):
        for e in edges:
            out[e] = cmp.model.ids[j]
    return out


def lattice_with_ids(survey, ids: list[str]):
    from ..lattice import Lattice
    from .survey import ID_ATTR

    lat = survey.lattice
    attrs = dict(lat.edge_attrs or {})
    attrs[ID_ATTR] = np.array(ids, dtype=object)
    return Lattice(lat.nodes, lat.edges, lat.offset, lat.node_points, lat.node_kind, lat.edge_paths, lat.edge_voxels,
                   lat.edge_class, dict(lat.meta), edge_attrs=attrs)


def change_lattice(cmp):
    """The model's members as one lattice with their ids and changes (see the module doc)."""
    from ..lattice import Lattice

    rows = [r for r in cmp.members.rows if r["state"] != "merged"]
    if not rows:
        return Lattice.empty(offset=cmp.offset)
    ends = np.array([[r["from"], r["to"]] for r in rows], dtype=np.float64) - cmp.offset
    pts = ends.reshape(-1, 3)
    key = np.round(pts / 1e-3).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    nodes = pts[first]
    edges = inv.reshape(-1, 2)
    keep = edges[:, 0] != edges[:, 1]
    rows = [r for r, k in zip(rows, keep) if k]
    edges = edges[keep]
    attrs = {"member_id": np.array([r["id"] for r in rows], dtype=object),
             "change": np.array([r["change"] or "" for r in rows], dtype=object),
             "state": np.array([r["state"].replace(" ", "_") for r in rows], dtype=object),
             "value_m": np.array([np.nan if r.get("value_m") is None else r["value_m"] for r in rows], dtype=float),
             "sigma_m": np.array([np.nan if r.get("sigma_m") is None else r["sigma_m"] for r in rows], dtype=float)}
    return Lattice(nodes, edges, offset=cmp.offset, edge_class=[r["class"] for r in rows],
                   meta={"stage": "changes between two surveys", "earlier": cmp.earlier.source,
                         "later": cmp.later.source}, edge_attrs=attrs)


def write_change_dxf(cmp, path) -> Path:
    """The change lattice with a layer per change kind, and the appliances' boxes per change (global)."""
    from ..atomic_write import atomic_output
    from ..export.dxf import APPID, new_document

    path = Path(path)
    layers = list(CHANGE_LAYERS.values()) + list(APPLIANCE_LAYERS.values())
    doc = new_document(layers, offset=cmp.offset, source=f"{cmp.earlier.source} -> {cmp.later.source}")
    msp = doc.modelspace()
    for r in cmp.members.rows:
        if r["state"] == "merged":
            continue
        layer = CHANGE_LAYERS[r["change"] if r["change"] else ("not measured" if r["state"] == "not measured" else "")][0]
        line = msp.add_line(tuple(r["from"]), tuple(r["to"]), dxfattribs={"layer": layer})
        line.set_xdata(APPID, [(1000, "member_id"), (1000, r["id"]), (1000, "class"), (1000, r["class"]),
                               (1000, "change"), (1000, r["change"] or "-")])
    for r in cmp.appliances.get("rows", []):
        kinds = r["change"].split(", ") if r["change"] else [""]
        rec = _record(cmp, r, "later" if kinds[0] == "added" else "earlier")
        if rec is None:
            continue
        layer = APPLIANCE_LAYERS[kinds[0]][0]
        for p, q in _box_edges(rec):
            e = msp.add_line(tuple(p), tuple(q), dxfattribs={"layer": layer})
            e.set_xdata(APPID, [(1000, "appliance_id"), (1000, r["id"]), (1000, "change"), (1000, r["change"] or "-")])
        if kinds[0] in ("moved", "replaced"):  # the later position (the other item) too
            later = _record(cmp, r, "later")
            if later is not None:
                for p, q in _box_edges(later):
                    msp.add_line(tuple(p), tuple(q), dxfattribs={"layer": layer})
    with atomic_output(path, "w", encoding="utf-8", newline="\n") as fh:
        doc.write(fh)
    return path


def _record(cmp, row: dict, which: str):
    recs = cmp.appliance_records.get(which, [])
    ident = row["earlier_id"] if which == "earlier" else row["id"]
    for r in recs:
        if r.id == ident:
            if which == "later":  # in the earlier frame
                from .appliances import to_earlier_frame

                return to_earlier_frame([r], cmp.alignment, cmp.offset)[0]
            return r
    return None


def _box_edges(rec) -> list:
    ax = rec.axes()
    h = 0.5 * np.array(rec.size)
    c = np.asarray(rec.centre)
    corners = {}
    for i in (-1, 1):
        for j in (-1, 1):
            for k in (-1, 1):
                corners[(i, j, k)] = c + i * h[0] * ax[0] + j * h[1] * ax[1] + k * h[2] * ax[2]
    out = []
    for key, p in corners.items():
        for axis in range(3):
            if key[axis] < 0:
                other = list(key)
                other[axis] = 1
                out.append((p, corners[tuple(other)]))
    return out


def output_paths(outdir, name: str, earlier: str, later: str, html: bool = True) -> dict:
    outdir = Path(outdir)
    paths = {"json": outdir / f"{name}.json", "csv": outdir / f"{name}_changes.csv",
             "changes_txt": outdir / f"{name}_changes.txt", "changes_dxf": outdir / f"{name}_changes.dxf",
             "earlier_members": outdir / f"{earlier}_members.txt", "later_members": outdir / f"{later}_members.txt",
             "earlier_appliances": outdir / f"{earlier}_appliances.json",
             "later_appliances": outdir / f"{later}_appliances.json"}
    if html:
        paths["html"] = outdir / f"{name}.html"
    return paths


def write_outputs(cmp, paths: dict, figures: bool = True) -> dict:
    """Write every output of ``paths`` (see :func:`output_paths`); returns kind -> path written.  With
    ``cmp.params.workers`` 2 the HTML's elevations are drawn in a forked process (:class:`.forked.Beside`) while
    the other files are written here (the same figure)."""
    for folder in {Path(p).parent for p in paths.values()}:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            from ..errors import TowerSkelError

            raise TowerSkelError(f"cannot create the output folder: {exc.strerror or exc}", folder) from None
    from .compare import collector_paused

    with collector_paused():
        return _write_outputs(cmp, paths, figures)


def _write_outputs(cmp, paths: dict, figures: bool) -> dict:
    import time

    t0 = time.perf_counter()
    elevation_png = None
    if "html" in paths and figures and getattr(cmp.params, "workers", 1) >= 2:
        from .forked import Beside
        from .report_html import elevations_of

        # the elevations (the HTML's largest figure) drawn in a forked process while the files are written here
        elevation_png = Beside(lambda: elevations_of(cmp))
    try:
        return _write_all(cmp, paths, figures, elevation_png, t0)
    finally:
        if elevation_png is not None:
            elevation_png.close()  # taken already unless writing failed before the HTML


def _write_all(cmp, paths: dict, figures: bool, elevation_png, t0: float) -> dict:
    import time

    from ..export.tables import write_csv
    from ..export.text_format import write_lattice_text
    from ..report import write_json_report

    written = {}
    for tag, survey, ids in (("earlier", cmp.earlier, earlier_ids(cmp)), ("later", cmp.later, later_ids(cmp))):
        key = f"{tag}_members"
        if key in paths:
            header = {"stage": "clean lattice with member ids", "source": _abs(survey.cloud_source),
                      "compared_in": os.fspath(paths.get("json", ""))}
            if survey.resolution is not None:
                header["resolution"] = survey.resolution
            written[key] = write_lattice_text(lattice_with_ids(survey, ids), paths[key], header=header)
        key = f"{tag}_appliances"
        if key in paths and cmp.appliances.get("compared"):
            recs = cmp.appliance_records.get(tag, [])
            written[key] = write_json_report({"format": "towerskel.appliances", "survey": survey.source,
                                              "appliances": [r.to_dict() for r in recs]}, paths[key])
    if "changes_txt" in paths:
        written["changes_txt"] = write_lattice_text(change_lattice(cmp), paths["changes_txt"])
    if "changes_dxf" in paths:
        written["changes_dxf"] = write_change_dxf(cmp, paths["changes_dxf"])
    if "csv" in paths:
        written["csv"] = write_csv(paths["csv"], CSV_COLUMNS, [_csv_row(r) for r in cmp.report["changes"]])
    seconds = cmp.report.setdefault("seconds", {})
    seconds["write_files"] = round(time.perf_counter() - t0, 3)
    if "html" in paths:
        from .report_html import write_compare_html

        t0 = time.perf_counter()
        written["html"] = write_compare_html(cmp, paths["html"], figures=figures, elevation_png=elevation_png)
        seconds["write_html"] = round(time.perf_counter() - t0, 3)
    cmp.report["outputs"] = {k: os.fspath(p) for k, p in paths.items()}
    if "json" in paths:
        written["json"] = write_json_report(cmp.report, paths["json"])
    return written


def _abs(p: str) -> str:
    if not p:
        return ""
    try:
        return os.fspath(Path(p).resolve()) if Path(p).exists() else p
    except OSError:
        return p


def _csv_row(r: dict) -> dict:
    out = dict(r)
    for k in ("x", "y", "z", "value", "sigma", "threshold"):
        v = out.get(k)
        if isinstance(v, float):
            out[k] = round(v, 6 if k in ("value", "sigma", "threshold") else 4)
    return out
