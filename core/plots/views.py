"""Three views of a tower -- front (x-z), side (y-z) and plan (x-y) -- side by side, equal scale.

Coordinates are real-world metres less a round origin (the tick labels stay
short; the axis labels say the origin).  The front and side panels get the
widths of the tower's x and y extents, the plan what is left.
"""

from __future__ import annotations

import numpy as np

from .canvas import CLOUD_COLOUR

#: (title, horizontal axis, vertical axis) of each view
VIEWS = (("front (looking +y)", 0, 2), ("side (looking -x)", 1, 2), ("plan (from above)", 0, 1))
AXIS_NAMES = "xyz"
#: at most this many cloud points are drawn in each view
CLOUD_POINTS = 60_000
#: the panels' place on a figure without a layout engine (figure fractions; ``wspace``: the gaps
#: between panels, as a fraction of a panel's width)
FIXED_MARGINS = {"left": 0.045, "right": 0.99, "bottom": 0.12, "top": 0.9, "wspace": 0.16}


def frame(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """(origin, lower and upper limits less the origin, the three panels' width ratios) of the views of
    the box ``lo``..``hi``: real-world coordinates (georeferenced: 10^5..10^6 m) less a round origin, local
    ones as they are; a margin around the box; the front and side panels as wide as the tower's x and y
    extents against its height, the plan what is left."""
    big = np.isfinite(lo) & (np.abs(lo) >= 1000.0)
    origin = np.where(big, np.floor(np.where(big, lo, 0.0) / 100.0) * 100.0, 0.0)
    span = np.maximum(hi - lo, 1.0)
    pad = np.r_[[0.08 * span[:2].max()] * 2, 0.03 * span[2]]
    w = np.maximum([span[0] / span[2], span[1] / span[2]], 0.22)  # elevations: width / height
    return origin, lo - origin - pad, hi - origin + pad, [w[0], w[1], max(1.6, w.sum())]


def cells(width: float, height: float, ratios, margins=FIXED_MARGINS) -> list[tuple[float, float, float, float]]:
    """The (left, top, right, bottom) pixels of one row of panels of these width ratios on a picture of
    ``width`` x ``height`` pixels, at ``margins`` (as matplotlib's GridSpec places them)."""
    n = len(ratios)
    total = (margins["right"] - margins["left"]) * width
    cell = total / (n + margins["wspace"] * (n - 1))
    sep = margins["wspace"] * cell
    widths = [r * cell * n / sum(ratios) for r in ratios]
    top, bottom = (1 - margins["top"]) * height, (1 - margins["bottom"]) * height
    out, x = [], margins["left"] * width
    for w in widths:
        out.append((x, top, x + w, bottom))
        x += w + sep
    return out


def axis_label(origin: np.ndarray, axis: int) -> str:
    o = origin[axis]
    return f"{AXIS_NAMES[axis]} (m)" + (f" \u2212 {o:,.0f}" if o else "")


class Views:
    """The three axes of a figure and the origin subtracted from every coordinate."""

    def __init__(self, fig, lo: np.ndarray, hi: np.ndarray, top: float = 0.0):
        self.origin, self.lo, self.hi, ratios = frame(lo, hi)
        if fig.get_layout_engine() is None:  # placed here: room for the titles above, the legend below
            grid = fig.add_gridspec(1, 3, width_ratios=ratios, **FIXED_MARGINS)
        else:
            grid = fig.add_gridspec(1, 3, width_ratios=ratios)
        self.axes = []
        for k, (title, h, v) in enumerate(VIEWS):
            ax = fig.add_subplot(grid[0, k])
            ax.set_title(title, fontsize=10)
            ax.set_xlim(self.lo[h], self.hi[h])
            ax.set_ylim(self.lo[v], self.hi[v])
            ax.set_aspect("equal", adjustable="box")
            ax.set_xlabel(self._label(h), fontsize=9)
            ax.set_ylabel(self._label(v), fontsize=9)
            ax.tick_params(labelsize=8)
            ax.grid(True, color="#e6e6e6", linewidth=0.5, zorder=0)
            self.axes.append(ax)

    def _label(self, axis: int) -> str:
        return axis_label(self.origin, axis)

    def cloud(self, xyz_global: np.ndarray | None) -> int:
        """Every k-th point of the cloud as light grey dots under the rest. Returns k (0: no cloud)."""
        if xyz_global is None or not len(xyz_global):
            return 0
        step = max(1, int(np.ceil(len(xyz_global) / CLOUD_POINTS)))
        p = xyz_global[::step] - self.origin
        for ax, (_, h, v) in zip(self.axes, VIEWS):
            ax.scatter(p[:, h], p[:, v], s=0.4, c=CLOUD_COLOUR, marker=".", linewidths=0, rasterized=True,
                       zorder=1)
        return step

    def segments(self, seg: np.ndarray, colour, width: float, zorder: int = 3, alpha: float = 1.0,
                 linestyle="solid") -> None:
        """Draw (n, 2, 3) global segments in every view (``linestyle``: matplotlib's, e.g. ``(0, (4, 2))``)."""
        if not len(seg):
            return
        from matplotlib.collections import LineCollection

        s = seg - self.origin
        for ax, (_, h, v) in zip(self.axes, VIEWS):
            ax.add_collection(LineCollection(s[:, :, [h, v]], colors=colour, linewidths=width, zorder=zorder,
                                             alpha=alpha, capstyle="round", linestyles=linestyle))

    def points(self, xyz_global: np.ndarray, colour, size: float, zorder: int = 4) -> None:
        if not len(xyz_global):
            return
        p = xyz_global - self.origin
        for ax, (_, h, v) in zip(self.axes, VIEWS):
            ax.scatter(p[:, h], p[:, v], s=size, c=colour, linewidths=0, zorder=zorder)


def beam_segments(lattice, paths: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(segments (n, 2, 3) in global coordinates, beam of each): along the followed paths, or node to node."""
    off = np.asarray(lattice.offset, dtype=np.float64)
    if not lattice.n_edges:
        return np.zeros((0, 2, 3)), np.zeros(0, dtype=np.int64)
    if not paths:
        ends = lattice.nodes[lattice.edges] + off
        return ends, np.arange(lattice.n_edges)
    lens = np.array([len(p) for p in lattice.edge_paths])
    pts = np.concatenate(lattice.edge_paths, axis=0) + off
    keep = np.ones(len(pts), dtype=bool)
    keep[np.cumsum(lens) - 1] = False  # a segment starts at every point but a path's last
    start = np.flatnonzero(keep)
    return np.stack([pts[start], pts[start + 1]], axis=1), np.repeat(np.arange(lattice.n_edges), lens - 1)


def extent(*arrays) -> tuple[np.ndarray, np.ndarray]:
    """Min and max corner of some (n, 3) global coordinate arrays (the empty ones left out)."""
    full = [a.reshape(-1, 3) for a in arrays if a is not None and a.size]
    if not full:
        return np.zeros(3), np.ones(3)
    lo = np.min([a.min(axis=0) for a in full], axis=0)
    hi = np.max([a.max(axis=0) for a in full], axis=0)
    return lo, hi
