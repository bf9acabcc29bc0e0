"""``towerskel run``'s preview: the lattice in three views over a thinned cloud, with a legend.

Drawn with Pillow (:mod:`.raster`), not matplotlib: the picture costs tens of milliseconds instead of
the 0.4-0.5 s of importing matplotlib and drawing with it, and needs nothing beyond what the core
already installs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..lattice import MEMBER_CLASSES
from ..palette import INFERRED
from .canvas import CLASS_COLOURS, CLOUD_COLOUR, DPI
from .raster import Panel, Raster, legend, px
from .views import CLOUD_POINTS, FIXED_MARGINS, VIEWS, axis_label, beam_segments, cells, extent, frame

#: the legend's type size (points) and its most columns
LEGEND_POINTS, LEGEND_COLUMNS = 10, 4

#: what drawing the preview imports, for a job to load beside its first stages (towerskel.core.preload)
MODULES = ("PIL.Image", "PIL.ImageDraw", "PIL.ImageFont", "PIL.PngImagePlugin")
#: The preview's size in inches (pixels: 100 x these).
SIZE = (14.0, 9.0)
NODE_COLOUR = "0.13"  # a dark grey
LONE_COLOUR = "#e08a8a"
#: members the points do not back (:mod:`towerskel.core.evidence`): dashed, in the palette's inferred orange,
#: whatever their class
INFERRED_COLOUR = INFERRED.srgb
INFERRED_DASHES = (3.0, 2.0)  # on, off: multiples of the line width
#: line widths (points) of the members: legs, the other classes, a raw graph's beams, inferred members
LEG_WIDTH, MEMBER_WIDTH, BEAM_WIDTH, INFERRED_WIDTH = 1.6, 1.1, 0.8, 1.4
#: a cloud point's and a node's diameter (pixels)
CLOUD_DOT, NODE_DOT = 0.5, 2.6
#: the two lists a modeller checks (:mod:`towerskel.core.evidence_review`): a missed candidate (a straight run
#: of points no member explains) as a thick chartreuse line along its fitted axis, an unbacked member (points
#: along under half its length) dashed in dark red over its own colour
MISSED_COLOUR, MISSED_WIDTH = "#9acd00", 2.6
UNBACKED_COLOUR, UNBACKED_WIDTH, UNBACKED_DASHES = "#7a0010", 1.2, (1.5, 1.5)


def _review(lattice) -> tuple[np.ndarray, np.ndarray, dict]:
    """(the missed candidates' segments (n, 2, 3), real-world; the unbacked members' mask; the evidence)."""
    ev = lattice.meta.get("evidence") or {}
    cands = (ev.get("missed") or {}).get("candidates") or []
    seg = np.array([[c["a"], c["b"]] for c in cands], dtype=np.float64).reshape(-1, 2, 3)
    bad = np.zeros(lattice.n_edges, dtype=bool)
    if ev.get("unbacked") is not None and "support" in lattice.edge_attrs:
        from ..evidence_review import UNBACKED_SHARE

        bad = np.asarray(lattice.edge_attrs["support"], dtype=np.float64) < UNBACKED_SHARE
    return seg, bad, ev


def _inferred(lattice) -> np.ndarray:
    """True for the inferred members (none without the evidence's ``origin``)."""
    if "origin" not in lattice.edge_attrs:
        return np.zeros(lattice.n_edges, dtype=bool)
    from ..evidence import inferred_mask

    return inferred_mask(lattice)


def _cloud_points(cloud):
    """(every k-th point of the cloud in real-world coordinates, k, the cloud's size): at most
    :data:`~.views.CLOUD_POINTS` drawn, only those moved to real-world coordinates."""
    n_cloud = len(cloud) if cloud is not None else 0
    if not n_cloud:
        return None, 0, 0
    step = max(1, -(-n_cloud // CLOUD_POINTS))
    return cloud.xyz[::step] + np.asarray(cloud.offset, dtype=np.float64), step, n_cloud


def _class_order(lattice) -> list[str]:
    return list(MEMBER_CLASSES) + sorted(set(lattice.edge_class) - set(MEMBER_CLASSES) - {""}) + [""]


def panel_margins(n_entries: int, height: float) -> dict:
    """The panels' margins above a legend of ``n_entries``: each legend row past two (the missed candidates and
    the unbacked members add one) takes one row's height more of the bottom margin, so no axis label lies under
    the legend."""
    rows = -(-n_entries // LEGEND_COLUMNS)
    extra = max(0, rows - 2) * 1.5 * px(LEGEND_POINTS) / height
    return dict(FIXED_MARGINS, bottom=FIXED_MARGINS["bottom"] + extra)


def legend_entries(lattice, cloud=None) -> list[tuple]:
    """The legend of :func:`write_preview`'s picture: (kind, colour, label, width or size, dashes) each."""
    classified = any(lattice.edge_class)
    inferred = _inferred(lattice)
    _, step, n_cloud = _cloud_points(cloud)
    out = []
    if classified:
        cls = np.array(lattice.edge_class, dtype=object)
        for c in _class_order(lattice):
            measured = int(((cls == c) & ~inferred).sum())
            guessed = int(((cls == c) & inferred).sum())
            if measured:
                # the run's summary counts a class's members with the inferred ones: say both, so the
                # picture's figure is the summary's, split
                count = f"{measured:,} measured + {guessed:,} inferred" if guessed else f"{measured:,}"
                out.append(("line", CLASS_COLOURS.get(c, CLASS_COLOURS["other"]),
                            f"{c or 'unclassified'} ({count})", 2.5, None))
    else:
        out.append(("line", CLASS_COLOURS[""], f"beams ({int((~inferred).sum()):,}, along their paths)", 2.5, None))
    if inferred.any():
        why: dict = {}
        for o in lattice.edge_attrs["origin"][inferred].tolist():
            why[o] = why.get(o, 0) + 1
        reasons = ", ".join(f"{n:,} {o}" for o, n in sorted(why.items(), key=lambda kv: -kv[1]))
        out.append(("line", INFERRED_COLOUR, f"inferred ({int(inferred.sum()):,}: {reasons})", 2.5, INFERRED_DASHES))
    seg, bad, ev = _review(lattice)
    if bad.any():
        out.append(("line", UNBACKED_COLOUR, f"unbacked, < 50 % ({int(bad.sum()):,})", 2.5, UNBACKED_DASHES))
    if ev.get("missed") is not None:
        m = ev["missed"]
        shown = f", {len(seg):,} drawn" if len(seg) < m["count"] else ""
        out.append(("line", MISSED_COLOUR, f"missed candidates ({m['count']:,}{shown})", 3.0, None))
    lone = lattice.degree() == 0 if not classified else np.zeros(lattice.n_nodes, dtype=bool)
    out.append(("dot", NODE_COLOUR, f"nodes ({lattice.n_nodes - lone.sum():,})", 4.0, None))
    if lone.any():
        out.append(("dot", LONE_COLOUR, f"isolated nodes ({lone.sum():,})", 4.0, None))
    if step:
        out.append(("dot", CLOUD_COLOUR, f"cloud (1 in {step:,} of {n_cloud:,} points)" if step > 1
                    else f"cloud ({n_cloud:,} points)", 4.0, None))
    return out


def write_preview(path, lattice, cloud=None, title: str = "") -> Path:
    """Draw ``lattice`` (clean members coloured by class; a raw graph's beams along their paths) over
    every k-th point of ``cloud`` in front, side and plan view, and write it as PNG to ``path``.  Inferred
    members (the evidence's ``origin`` not ``measured``) are drawn dashed in :data:`INFERRED_COLOUR` and
    counted apart in the legend, with their reasons; the unbacked members dashed in :data:`UNBACKED_COLOUR` over
    them and the missed candidates in :data:`MISSED_COLOUR` (the evidence's two lists, when it has them)."""
    W, H = int(SIZE[0] * DPI), int(SIZE[1] * DPI)
    pic = Raster(W, H)
    gnodes = lattice.nodes + np.asarray(lattice.offset, dtype=np.float64)
    xyz, step, n_cloud = _cloud_points(cloud)
    if lattice.n_nodes:
        lo, hi = extent(gnodes)
    else:  # nothing found: frame the cloud (its middle 98 %, past stray points)
        lo, hi = extent(np.percentile(xyz, [1, 99], axis=0)) if xyz is not None else extent()
    origin, lo, hi, ratios = frame(lo, hi)
    classified = any(lattice.edge_class)
    inferred = _inferred(lattice)
    lone = lattice.degree() == 0 if not classified else np.zeros(lattice.n_nodes, dtype=bool)
    big = lattice.n_nodes > 2000
    missed, bad, _ = _review(lattice)
    ub = beam_segments(lattice, paths=False)[0][bad] if bad.any() else None  # node to node, real-world
    if classified:
        seg, beam = beam_segments(lattice, paths=False)
        cls = np.array(lattice.edge_class, dtype=object)[beam]
        measured = ~inferred[beam]
        layers = [(seg[(cls == c) & measured], CLASS_COLOURS.get(c, CLASS_COLOURS["other"]),
                   LEG_WIDTH if c == "leg" else MEMBER_WIDTH) for c in _class_order(lattice) if c != "leg"]
        layers.append((seg[(cls == "leg") & measured], CLASS_COLOURS["leg"], LEG_WIDTH))  # legs over the rest
        lines = None
    else:  # a raw graph: each beam along its path
        keep = ~inferred
        lines = [(np.asarray(p) if len(p) >= 2 else lattice.nodes[[a, b]]) + lattice.offset
                 for p, (a, b), k in zip(lattice.edge_paths, lattice.edges, keep) if k]
        seg = beam_segments(lattice, paths=False)[0] if inferred.any() else None
        layers = []
    off = origin
    entries = legend_entries(lattice, cloud)
    margins = panel_margins(len(entries), H)
    for k, (name, h, v) in enumerate(VIEWS):
        panel = Panel(pic, cells(W, H, ratios, margins)[k], (lo[h], hi[h]), (lo[v], hi[v]))
        panel.grid()
        if xyz is not None:
            panel.points(xyz[:, h] - off[h], xyz[:, v] - off[v], CLOUD_COLOUR, CLOUD_DOT)
        if not classified and lone.any():
            panel.points(gnodes[lone, h] - off[h], gnodes[lone, v] - off[v], LONE_COLOUR, 0.6 if big else 1.4)
        for s, colour, width in layers:
            if len(s):
                panel.segments(s[:, :, [h, v]] - off[[h, v]], colour, width)
        if lines is not None:
            panel.polylines([p[:, [h, v]] - off[[h, v]] for p in lines], CLASS_COLOURS[""], BEAM_WIDTH)
        if inferred.any():
            sel = inferred[beam] if classified else inferred
            s = seg[sel] if classified else seg[inferred]
            panel.segments(s[:, :, [h, v]] - off[[h, v]], INFERRED_COLOUR, INFERRED_WIDTH, dashes=INFERRED_DASHES)
        if bad.any():
            panel.segments(ub[:, :, [h, v]] - off[[h, v]], UNBACKED_COLOUR, UNBACKED_WIDTH, dashes=UNBACKED_DASHES)
        if len(missed):
            panel.segments(missed[:, :, [h, v]] - off[[h, v]], MISSED_COLOUR, MISSED_WIDTH)
        on = ~lone
        panel.points(gnodes[on, h] - off[h], gnodes[on, v] - off[v], NODE_COLOUR,
                     NODE_DOT if classified else (0.9 if big else 1.7))
        panel.finish(name, axis_label(origin, h), axis_label(origin, v))
    legend(pic, entries, H - px(LEGEND_POINTS) * 0.9, points=LEGEND_POINTS, columns=LEGEND_COLUMNS)
    what = "clean lattice" if classified else "raw skeleton graph"
    pic.text((W / 2, 0.02 * H), f"{title + ': ' if title else ''}{what}, {lattice.n_nodes:,} nodes, "
             f"{lattice.n_edges:,} beams", 12, anchor="mt")
    return pic.save_png(path)
