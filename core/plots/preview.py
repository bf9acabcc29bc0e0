"""``towerskel run``'s preview: the lattice in three views over a thinned cloud, with a legend."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..lattice import MEMBER_CLASSES
from .canvas import CLASS_COLOURS, CLOUD_COLOUR, figure, save_png
from .views import CLOUD_POINTS, Views, beam_segments, extent

#: The preview's size in inches (pixels: 100 x these).
SIZE = (14.0, 9.0)
NODE_COLOUR = "0.13"  # a dark grey
LONE_COLOUR = "#e08a8a"
#: members the points do not back (:mod:`towerskel.core.evidence`): dashed, in amber, whatever their class
INFERRED_COLOUR = "#ff9f1c"
INFERRED_DASHES = (0, (3.0, 2.0))


def _legend_line(colour, label, width=2.5, linestyle="solid"):
    from matplotlib.lines import Line2D

    return Line2D([], [], color=colour, linewidth=width, label=label, linestyle=linestyle)


def _inferred(lattice) -> np.ndarray:
    """True for the inferred members (none without the evidence's ``origin``)."""
    if "origin" not in lattice.edge_attrs:
        return np.zeros(lattice.n_edges, dtype=bool)
    from ..evidence import inferred_mask

    return inferred_mask(lattice)


def write_preview(path, lattice, cloud=None, title: str = "") -> Path:
    """Draw ``lattice`` (clean members coloured by class; a raw graph's beams along their paths) over
    every k-th point of ``cloud`` in front, side and plan view, and write it as PNG to ``path``.  Inferred
    members (the evidence's ``origin`` not ``measured``) are drawn dashed in :data:`INFERRED_COLOUR` and
    counted apart in the legend, with their reasons."""
    fig = figure(*SIZE, layout=None)  # the views place themselves (views.FIXED_MARGINS): no layout engine
    gnodes = lattice.nodes + np.asarray(lattice.offset, dtype=np.float64)
    n_cloud = len(cloud) if cloud is not None else 0
    # only the points drawn (views.cloud's every k-th point) are moved to real-world coordinates
    thin = max(1, -(-n_cloud // CLOUD_POINTS))
    xyz = cloud.xyz[::thin] + np.asarray(cloud.offset, dtype=np.float64) if n_cloud else None
    if lattice.n_nodes:
        lo, hi = extent(gnodes)
    else:  # nothing found: frame the cloud (its middle 98 %, past stray points)
        lo, hi = extent(np.percentile(xyz, [1, 99], axis=0)) if xyz is not None else extent()
    views = Views(fig, lo, hi)
    step = views.cloud(xyz) * thin
    classified = any(lattice.edge_class)
    seg, beam = beam_segments(lattice, paths=not classified)
    handles = []
    inferred = _inferred(lattice)
    if classified:
        cls = np.array(lattice.edge_class, dtype=object)
        measured = ~inferred[beam]
        counts = lattice.select_edges(~inferred).class_counts() if inferred.any() else lattice.class_counts()
        for c in list(MEMBER_CLASSES) + sorted(set(lattice.edge_class) - set(MEMBER_CLASSES) - {""}) + [""]:
            sel = (cls[beam] == c) & measured
            if not sel.any():
                continue
            colour = CLASS_COLOURS.get(c, CLASS_COLOURS["other"])
            views.segments(seg[sel], colour, 1.6 if c == "leg" else 1.1, zorder=3 if c != "leg" else 4)
            handles.append(_legend_line(colour, f"{c or 'unclassified'} ({counts[c or 'unclassified']:,})"))
        views.points(gnodes, NODE_COLOUR, 3.0, zorder=5)
    else:
        views.segments(seg[~inferred[beam]], CLASS_COLOURS[""], 0.8)
        handles.append(_legend_line(CLASS_COLOURS[""], f"beams ({int((~inferred).sum()):,}, along their paths)"))
    if inferred.any():
        views.segments(seg[inferred[beam]], INFERRED_COLOUR, 1.4, zorder=4, linestyle=INFERRED_DASHES)
        why: dict = {}
        for o in lattice.edge_attrs["origin"][inferred].tolist():
            why[o] = why.get(o, 0) + 1
        reasons = ", ".join(f"{n:,} {o}" for o, n in sorted(why.items(), key=lambda kv: -kv[1]))
        handles.append(_legend_line(INFERRED_COLOUR, f"inferred ({int(inferred.sum()):,}: {reasons})",
                                    linestyle=INFERRED_DASHES))
    from matplotlib.lines import Line2D

    lone = lattice.degree() == 0 if not classified else np.zeros(lattice.n_nodes, dtype=bool)
    if not classified:  # a raw graph: the nodes on beams, and the isolated ones (noise) fainter
        big = lattice.n_nodes > 2000
        views.points(gnodes[~lone], NODE_COLOUR, 0.6 if big else 1.5, zorder=5)
        views.points(gnodes[lone], LONE_COLOUR, 0.4 if big else 1.0, zorder=2)
    handles.append(Line2D([], [], marker="o", linestyle="", color=NODE_COLOUR, markersize=4,
                          label=f"nodes ({lattice.n_nodes - lone.sum():,})"))
    if lone.any():
        handles.append(Line2D([], [], marker="o", linestyle="", color=LONE_COLOUR, markersize=4,
                              label=f"isolated nodes ({lone.sum():,})"))
    if step:
        handles.append(Line2D([], [], marker="o", linestyle="", color=CLOUD_COLOUR, markersize=4,
                              label=f"cloud (1 in {step:,} of {n_cloud:,} points)" if step > 1
                              else f"cloud ({n_cloud:,} points)"))
    fig.legend(handles=handles, loc="lower center", ncols=min(len(handles), 4), fontsize=10,
               frameon=False)
    what = "clean lattice" if classified else "raw skeleton graph"
    fig.suptitle(f"{title + ': ' if title else ''}{what}, {lattice.n_nodes:,} nodes, {lattice.n_edges:,} beams",
                 fontsize=12)
    return save_png(fig, path)
