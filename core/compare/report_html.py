"""The comparison's HTML report: one self-contained file (figures as embedded PNG, matplotlib).

Sections: the verdict, the two surveys, the alignment and its uncertainty,
the thresholds, the before / after elevations (both clouds as grey density,
the members coloured by change, the appliances' changes marked), one close
view per change (each survey's points about the member or appliance; for a
bent or displaced member the points' offset across it along its length, with
both centrelines), the table of changes, the member table and the appliance
table.
"""

from __future__ import annotations

import html

import numpy as np

from ..survey.report_html import _cell, _write, image, page

CHANGE_COLOURS = {"missing": "#d62728", "added": "#2ca02c", "displaced": "#9467bd", "bent": "#ff7f0e",
                  "": "#7f7f7f", "not measured": "#c7c7c7", "moved": "#9467bd", "re-aimed": "#e377c2",
                  "re-tilted": "#17becf", "removed": "#d62728", "replaced": "#bcbd22"}
#: at most this many points of a cloud are drawn as its density
DENSITY_POINTS = 300_000
#: close views of at most this many changes
MAX_CLOSE_VIEWS = 12


def _e(v) -> str:
    return html.escape(str(v))


def _fmt(v, unit: str = "m") -> str:
    if v is None:
        return ""
    return f"{100 * v:.1f} cm" if unit == "m" else f"{v:.2f}°"


def change_text(c: dict) -> str:
    """A change's measure under its close view: ``31.1 cm ± 0.4 cm (threshold 1.4 cm)`` and its note; a change
    without a value (missing, added: the note says why) has no ``±`` (it read '± its points back 7 % ...')."""
    parts = [f"{_fmt(c['value'], c['unit'])} ± {_fmt(c['sigma'], c['unit'])}"] if c.get("value") is not None else []
    if c.get("threshold"):
        parts.append(f"(threshold {_fmt(c['threshold'], c['unit'])})")
    if c.get("note"):
        parts.append(c["note"])
    return " ".join(parts)


def _density(ax, xyz, i, lo, hi, cmap="Greys"):
    p = xyz[:: max(1, len(xyz) // DENSITY_POINTS)]
    bins = (max(int((hi[0] - lo[0]) / 0.06), 10), max(int((hi[1] - lo[1]) / 0.06), 10))
    H, xe, ye = np.histogram2d(p[:, i], p[:, 2], bins=bins, range=[[lo[0], hi[0]], [lo[1], hi[1]]])
    ax.imshow(np.log1p(H.T), origin="lower", extent=(xe[0], xe[-1], ye[0], ye[-1]), cmap=cmap, aspect="equal",
              interpolation="nearest", alpha=0.5)


def elevations(cmp, xa, xb) -> bytes:
    """Earlier and later, looking north and looking west: density of each cloud, members coloured by change."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D
    from matplotlib.ticker import MaxNLocator

    from ..plots.views import axis_label, frame
    from ..survey.plots import _figure, _png

    fig = _figure(12.0, 8.5)
    rows = [r for r in cmp.members.rows if r["state"] != "merged"]
    ends = np.array([[r["from"], r["to"]] for r in rows]) - cmp.offset if rows else np.zeros((0, 2, 3))
    ch = [r["change"] or ("not measured" if r["state"] == "not measured" else "") for r in rows]
    pts = ends.reshape(-1, 3) if len(ends) else np.zeros((1, 3))
    # drawn in the local frame, labelled in real-world coordinates less a round origin (the run's preview's
    # rule): the ticks are local + offset - origin, heights as they are
    off = np.asarray(cmp.offset, dtype=np.float64)
    origin = frame(pts.min(axis=0) + off, pts.max(axis=0) + off)[0]
    origin[2] = 0.0
    shift = off - origin

    def ticks(set_ticks, lo_, hi_, axis: int):
        """Round real-world ticks (less the origin) at their places in the local frame."""
        d = float(shift[axis])
        vals = MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]).tick_values(lo_ + d, hi_ + d)
        vals = vals[(vals >= lo_ + d - 1e-9) & (vals <= hi_ + d + 1e-9)]
        set_ticks(vals - d, labels=[f"{v:g}" for v in vals])
    square = Line2D([], [], marker="s", mfc="none", mec="k", ms=7, mew=1.5, ls="none",
                    label="appliance changed (its change's colour)")
    for col, (name, xyz) in enumerate((("earlier", xa), ("later", xb))):
        for v, (i, label) in enumerate(((0, "x (m)"), (1, "y (m)"))):
            ax = fig.add_subplot(1, 4, 2 * col + v + 1)
            lo = np.r_[pts[:, i].min(), pts[:, 2].min()] - 1.0
            hi = np.r_[pts[:, i].max(), pts[:, 2].max()] + 1.0
            _density(ax, xyz, i, lo, hi)
            for kind in ("", "not measured", "displaced", "bent", "added", "missing"):
                sel = [k for k, c in enumerate(ch) if c == kind]
                if not sel:
                    continue
                segs = ends[sel][:, :, [i, 2]]
                # a member not there (yet, or any more) is drawn dashed where it is (or was)
                gone = (name == "earlier" and kind == "added") or (name == "later" and kind == "missing")
                ax.add_collection(LineCollection(segs, colors=CHANGE_COLOURS[kind], linewidths=0.6 if not kind else 2.2,
                                                 linestyles="dashed" if gone else "solid",
                                                 label=(kind or "unchanged") + (" (not there)" if gone else "")))
            for r in cmp.appliances.get("rows", []):
                kinds = r["change"].split(", ") if r["change"] else []
                c = r.get(f"{name}_centre")
                if not kinds or c is None:
                    continue
                c = np.asarray(c) - cmp.offset
                ax.plot(c[i], c[2], "s", mfc="none", mec=CHANGE_COLOURS.get(kinds[0], "k"), ms=9, mew=1.8)
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal")
            ticks(ax.set_xticks, lo[0], hi[0], i)
            ticks(ax.set_yticks, lo[1], hi[1], 2)
            ax.set_xlabel(axis_label(origin, i), fontsize=8)
            if v == 0 and col == 0:
                ax.set_ylabel(axis_label(origin, 2), fontsize=8)
            ax.set_title(f"{name}: {view_name(cmp.report, i)}", fontsize=9)
            ax.tick_params(labelsize=7)
            if v == 1:
                handles, _ = ax.get_legend_handles_labels()
                marked = any(r["change"] and r.get(f"{name}_centre") is not None
                             for r in cmp.appliances.get("rows", []))
                ax.legend(handles=handles + ([square] if marked else []), loc="upper right", fontsize=7,
                          framealpha=0.85)
    return _png(fig)


def _crs(rep: dict) -> str | None:
    """The CRS the comparison's frame is in: the earlier survey's (B is put in A's frame), else the later's."""
    return rep.get("earlier", {}).get("crs") or rep.get("later", {}).get("crs")


def view_name(rep: dict, i: int) -> str:
    """An elevation's title: along the frame's +y (drawing x) or -x (drawing y), named north / west only when
    a CRS says +y is grid north (a PLY's +y is any direction the modeller chose: 'looking north' was a guess)."""
    if _crs(rep):
        return "looking grid north (+y)" if i == 0 else "looking grid west (-x)"
    return "looking +y" if i == 0 else "looking -x"  # the words of the inspection report's views


def elevations_caption(rep: dict) -> str:
    """What the elevations show, in words: the points, the lines, the axes and which way is north."""
    crs = _crs(rep)
    north = (f"+y is grid north of {crs}; true north differs from it by the meridian convergence at the tower"
             if crs else "the clouds' files name no CRS, so +y is the clouds' own axis, not known to be north")
    return ("Grey: each survey's points, darker where denser (the later survey's put in the earlier's frame); "
            "lines: the members of the model (the earlier lattice's and the later one's new ones), coloured by "
            "their change, dashed where a survey does not have them; squares: appliances that changed. Heights z "
            "in metres; along the ground the real-world x or y in metres less the round origin under each axis; "
            f"{north}.")


#: under a bent or displaced member's close view: what its two plots show
MEMBER_CLOSE_CAPTION = ("Each survey's points within the measuring radius of the member: their offset across it "
                        "(cm, in the direction of the change) against the distance along it (m); the line joins "
                        "the median of each slice.")


def _member_close(cmp, row):
    """Each survey's points within the radius of the member, across it (along the change) against the position
    along it; for a missing / added member the points about it."""
    from ..survey.plots import _figure, _png

    a = np.asarray(row["from"]) - cmp.offset
    b = np.asarray(row["to"]) - cmp.offset
    u = b - a
    L = float(np.linalg.norm(u))
    u /= max(L, 1e-12)
    vec = row.get("bow_change_vector") if row["change"] == "bent" else row.get("displacement_vector")
    d = np.asarray(vec, dtype=float) if vec is not None else np.cross(u, [0.0, 0.0, 1.0])
    if np.linalg.norm(d - (d @ u) * u) < 1e-9:
        d = np.cross(u, [1.0, 0.0, 0.0])
    d = d - (d @ u) * u
    d /= np.linalg.norm(d)
    w = np.cross(u, d)
    reach = 2.5 * cmp.radius if row["change"] in ("missing", "added") else cmp.radius
    fig = _figure(8.0, 2.8)
    for col, name in enumerate(("earlier", "later")):
        ax = fig.add_subplot(1, 2, col + 1)
        pts = cmp.points_near(name, np.minimum(a, b) - reach, np.maximum(a, b) + reach)
        rel = pts - a
        t = rel @ u
        q1, q2 = rel @ d, rel @ w
        near = (t >= 0) & (t <= L) & (q1 * q1 + q2 * q2 <= reach * reach)
        t, q1 = t[near], q1[near]
        if len(t) > 20000:
            k = np.random.default_rng(0).choice(len(t), 20000, replace=False)
            t, q1 = t[k], q1[k]
        ax.plot(t, 100 * q1, ",", color="0.45")
        if len(t) and row["change"] in ("bent", "displaced"):
            edges = np.linspace(0, L, 21)
            idx = np.digitize(t, edges) - 1
            med = [np.median(q1[idx == j]) if np.any(idx == j) else np.nan for j in range(20)]
            ax.plot(0.5 * (edges[1:] + edges[:-1]), 100 * np.array(med), "o-", color=CHANGE_COLOURS[row["change"]],
                    ms=3, lw=1, label="median per slice")
            ax.legend(fontsize=7, loc="upper right")
        ax.axhline(0, color="k", lw=0.6, ls=":")
        ax.set_xlim(0, L)
        ax.set_ylim(-100 * reach, 100 * reach)
        ax.set_xlabel("along the member (m)", fontsize=8)
        ax.set_ylabel("across (cm)", fontsize=8)
        ax.set_title(f"{name}: {len(t):,} points", fontsize=9)
        ax.tick_params(labelsize=7)
    return _png(fig)


def _appliance_close(cmp, row):
    """Each survey's points about the appliance, in plan and side view."""
    from ..survey.plots import _figure, _png

    cs = [np.asarray(row[k]) - cmp.offset for k in ("earlier_centre", "later_centre") if row.get(k) is not None]
    c = np.mean(cs, axis=0)
    size = max(max(row.get("earlier_size_m") or [0]), max(row.get("later_size_m") or [0]), 0.3)
    reach = 0.5 * size + 0.4
    fig = _figure(8.0, 3.2)
    for col, name in enumerate(("earlier", "later")):
        p = cmp.points_near(name, c - reach, c + reach) - c
        if len(p) > 30000:
            p = p[np.random.default_rng(0).choice(len(p), 30000, replace=False)]
        for v, (i, j, lab) in enumerate(((0, 1, "plan"), (0, 2, "side"))):
            ax = fig.add_subplot(1, 4, 2 * col + v + 1)
            ax.plot(p[:, i], p[:, j], ",", color="0.35")
            k = row.get(f"{name}_centre")
            if k is not None:
                q = np.asarray(k) - cmp.offset - c
                ax.plot(q[i], q[j], "+", color=CHANGE_COLOURS.get(row["change"].split(", ")[0], "k"), ms=10, mew=2)
            ax.set_xlim(-reach, reach)
            ax.set_ylim(-reach, reach)
            ax.set_aspect("equal")
            ax.set_title(f"{name} ({lab})", fontsize=8)
            ax.set_xlabel("x from its centre (m)", fontsize=7)
            ax.set_ylabel(("y" if j == 1 else "z") + " from its centre (m)", fontsize=7)
            ax.tick_params(labelsize=6)
    return _png(fig)


def _summary(rep: dict) -> str:
    s = rep["summary"]
    cls = "ok" if not s["changes"] else "warn"
    al = rep["alignment"]
    lines = [f"<b>{_e(s['verdict'])}</b>",
             f"{s['members']} members compared ({', '.join(f'{v} {k}' for k, v in s['member_states'].items())}); "
             f"{s['appliances']} appliances.",
             f"Alignment on {al['joint_pairs']} joint pairs: residual RMS {100 * al['residual_rms_m']:.2f} ± "
             f"{100 * al['residual_rms_sigma_m']:.2f} cm; the georeferences differed by "
             f"{100 * al['georeference_difference_m']:.1f} cm."]
    lines += [_e(n) for n in rep.get("notes", [])]
    return f"<h2>Summary</h2><div class='{cls}'>" + "<br>".join(lines) + "</div>"


def table(rows: list[dict], columns, digits: int = 4) -> str:
    """``rows`` as an HTML table of ``columns`` (key, heading)."""
    head = "".join(f"<th>{_e(h)}</th>" for _, h in columns)
    body = "".join("<tr>" + "".join(_cell(r.get(k), digits) for k, _ in columns) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _kv(title: str, rows) -> str:
    body = "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in rows)
    return f"<h2>{_e(title)}</h2><table>{body}</table>"


def elevations_of(cmp) -> bytes:
    """The before / after elevations (:func:`elevations`) of the comparison's two clouds, an even sample of each."""
    xa = cmp.earlier.cloud.xyz_at(cmp.offset)
    xa = xa[:: max(1, len(xa) // DENSITY_POINTS)]
    xb = cmp.later.cloud.xyz_at(cmp.offset)
    xb = cmp.alignment.apply(xb[:: max(1, len(xb) // DENSITY_POINTS)])
    return elevations(cmp, xa, xb)


def write_compare_html(cmp, path, figures: bool = True, elevation_png=None):
    """The HTML report at ``path``; ``elevation_png``: the elevations being drawn beside
    (:class:`.forked.Beside` of :func:`elevations_of`), else they are drawn here."""
    rep = cmp.report
    parts = [_summary(rep)]
    s_rows = []
    for tag in ("earlier", "later"):
        d = rep[tag]
        s_rows.append((tag, f"{d['source']} — cloud {d['cloud'] or '(given)'}, {d['points']:,} points; lattice "
                            f"{d['lattice']['members']} members; resolution {d['resolution_m']} m"
                            + ("; member ids from an earlier comparison" if d["ids_from_earlier_comparison"] else "")))
    parts.append(_kv("Surveys", s_rows))
    al = rep["alignment"]
    parts.append(_kv("Alignment (later onto earlier)", [
        ("method", f"georeference, then a {al['fit']} fit of {al['joint_pairs']} joint pairs "
                   f"(of {al['joints_earlier']} / {al['joints_later']} joints)"),
        ("residual", f"RMS {100 * al['residual_rms_m']:.2f} ± {100 * al['residual_rms_sigma_m']:.2f} cm, "
                     f"{100 * al['residual_sigma_per_axis_m']:.2f} cm per axis (robust)"),
        ("translation", ", ".join(f"{100 * v:+.2f}" for v in al["translation_m"]) + " cm (± "
         + ", ".join(f"{100 * v:.2f}" for v in al["translation_sigma_m"]) + ")"),
        ("rotation", f"{al['rotation_deg']:.4f}° (± " + ", ".join(f"{v:.4f}" for v in al["rotation_sigma_deg"])
         + "° about x, y, z)"),
        ("scale", f"{al['scale']:.6f}")]))
    t = rep["thresholds"]
    parts.append(_kv("Thresholds (from the measurements' errors)", [
        ("detection level", f"{t['detection_sigmas']:.2f} standard errors (a false change in the whole comparison "
                            f"with probability {t['alpha']:g}); errors scaled by {t['calibration']['bow']:.2f} (bow) "
                            f"and {t['calibration']['displacement']:.2f} (displacement) to the unchanged members' "
                            "scatter"),
        ("bow floor", f"length / {t['min_bow_ratio']:g}" if t["min_bow_ratio"] else "none"),
        ("present / absent", f"points along ≥ {100 * t['present_share']:.0f} % / < {100 * t['absent_share']:.0f} % "
                             "of a member's middle"),
        ("measuring radius", f"{100 * t['radius_m']:.1f} cm about each member"),
        ("appliances", f"{t['appliance_detection_sigmas']:.2f} standard errors"
         if t.get("appliance_detection_sigmas") is not None else "not compared")]))
    if figures:
        from ..survey.plots import require_matplotlib

        require_matplotlib()
        png = elevation_png.result() if elevation_png is not None else elevations_of(cmp)
        parts.append("<h2>Before / after</h2>" + image(png, "elevations of both surveys")
                     + f"<p>{_e(elevations_caption(rep))}</p>")
        close = []
        rows = {r["id"]: r for r in cmp.members.rows if r["state"] != "merged"}
        for c in rep["changes"][:MAX_CLOSE_VIEWS]:
            if c["what"] == "member":
                png = _member_close(cmp, rows[c["id"]])
            else:
                arow = next(r for r in cmp.appliances["rows"] if r["id"] == c["id"])
                png = _appliance_close(cmp, arow)
            caption = f"<p>{_e(MEMBER_CLOSE_CAPTION)}</p>" if c["kind"] in ("bent", "displaced") else ""
            close.append(f"<h3>{_e(c['kind'])}: {_e(c['what'])} {_e(c['id'])} ({_e(c['class'])})</h3>"
                         f"<p>{_e(change_text(c))}</p>" + image(png, f"{c['kind']} {c['id']}") + caption)
        if close:
            parts.append("<h2>The changes, close</h2>" + "".join(close))
    if rep["changes"]:
        cols = [("kind", "kind"), ("what", "what"), ("id", "id"), ("class", "class / type"), ("value", "value"),
                ("unit", "unit"), ("sigma", "sigma"), ("threshold", "threshold"), ("note", "note")]
        parts.append("<h2>Changes</h2>" + table(rep["changes"], cols, digits=4))
    mcols = [("id", "id"), ("class", "class"), ("length_m", "length m"), ("state", "state"), ("change", "change"),
             ("coverage_earlier", "cover. earlier"), ("coverage_later", "cover. later"),
             ("bow_change_m", "bow change m"), ("bow_threshold_m", "bow thr. m"),
             ("displacement_m", "displ. m"), ("displacement_threshold_m", "displ. thr. m"), ("note", "note")]
    parts.append("<h2>Members</h2>" + table(rep["members"], mcols, digits=4))
    arows = rep["appliances"].get("rows", [])
    if arows:
        acols = [("id", "id"), ("type", "type"), ("state", "state"), ("change", "change"), ("move_m", "move m"),
                 ("move_sigma_m", "sigma m"), ("azimuth_change_deg", "Δ azimuth °"), ("azimuth_sigma_deg", "sigma °"),
                 ("tilt_change_deg", "Δ tilt °"), ("tilt_sigma_deg", "sigma °"), ("note", "note")]
        method = rep["appliances"].get("method") or ""
        north = method[method.find("(azimuths from ") + 1:-1] if "(azimuths from " in method else ""
        parts.append("<h2>Appliances</h2>" + (f"<p>{_e(north[0].upper() + north[1:])}: Δ azimuth is the "
                                              "turn about the vertical, clockwise seen from above.</p>"
                                              if north else "") + table(arows, acols, digits=4))
    elif rep["appliances"].get("reason"):
        parts.append(f"<h2>Appliances</h2><p>{_e(rep['appliances']['reason'])}</p>")
    title = f"Changes between two surveys: {cmp.earlier.name} → {cmp.later.name}"
    _write(path, page(title, parts))
    return path
