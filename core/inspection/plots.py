"""The inspection report's figures as PNG bytes (matplotlib with the Agg canvas, no pyplot).

* :func:`elevations` -- two elevation views (looking north and looking west) of the lattice's
  members, coloured by class (the inferred ones orange, dashed), over the cloud's point density, with
  the level centres;
* :func:`plumb_plot` -- each level's offset from the base's vertical against its height, with
  the H/400 envelope and one-sigma bars, and the offsets in plan;
* :func:`twist_plot` -- each level's twist against its height with the standard's envelope;
* :func:`bow_plot` -- the bow of every leg panel against its height.
"""

from __future__ import annotations

import numpy as np

from ..evidence import inferred_mask
from ..plots.preview import INFERRED_COLOUR, INFERRED_DASHES  # how the preview draws the inferred members
from ..plots.views import extent, frame  # the preview's round origin of georeferenced coordinates
from ..plots.canvas import CLASS_COLOURS  # the palette's (core/palette.py): the preview, DXF, IFC and Blender's
from ..survey.plots import _figure, _png

#: at most this many points are drawn as the cloud's density
DENSITY_POINTS = 400_000


def elevations(lattice, cloud_xyz, plumb: dict, north: str = "", inferred=None) -> bytes:
    """Looking north (x across, z up) and looking west (y across), the cloud as grey density under the lattice;
    ``north``: the report's north (its frame's), named in the axes only when it is true or grid north;
    ``inferred``: the members drawn inferred (the member table's, default the lattice's evidence)."""
    named = str(north).startswith(("true north", "grid north"))
    axes = (((0, "x (east, m)"), (1, "y (north, m)")) if named else ((0, "x (m)"), (1, "y (the cloud's +y, m)")))
    from matplotlib.collections import LineCollection

    fig = _figure(9.0, 8.0)
    off = lattice.offset
    g = lattice.nodes + off
    # georeferenced coordinates less a round origin, named in the axis labels as the run's preview does
    # ("x (m) − 228,900"), not matplotlib's "+2.289e5" offset
    origin = frame(*extent(g))[0] if len(g) else np.zeros(3)
    origin[2] = 0.0  # heights stay as they are (z is labelled as such)
    g = g - origin
    inferred = (inferred_mask(lattice) if inferred is None else np.asarray(inferred, dtype=bool)).tolist()
    zlo, zhi = (g[:, 2].min(), g[:, 2].max()) if len(g) else (0.0, 1.0)
    for k, (ax_i, name) in enumerate(axes):
        ax = fig.add_subplot(1, 2, k + 1)
        if cloud_xyz is not None and len(cloud_xyz):
            p = cloud_xyz[:: max(1, len(cloud_xyz) // DENSITY_POINTS)] + (off - origin)
            lo = np.r_[g[:, ax_i].min(), zlo] - 1.0 if len(g) else p[:, [ax_i, 2]].min(axis=0)
            hi = np.r_[g[:, ax_i].max(), zhi] + 1.0 if len(g) else p[:, [ax_i, 2]].max(axis=0)
            bins = (max(int((hi[0] - lo[0]) / 0.05), 10), max(int((hi[1] - lo[1]) / 0.05), 10))
            H, xe, ye = np.histogram2d(p[:, ax_i], p[:, 2], bins=bins, range=[[lo[0], hi[0]], [lo[1], hi[1]]])
            ax.imshow(np.log1p(H.T), origin="lower", extent=(xe[0], xe[-1], ye[0], ye[-1]), cmap="Greys",
                      aspect="equal", interpolation="nearest", alpha=0.55)
        for cls, col in CLASS_COLOURS.items():
            sel = [i for i, c in enumerate(lattice.edge_class)  # a class outside the palette drawn as other
                   if ((c or "") if (c or "") in CLASS_COLOURS else "other") == cls and not inferred[i]]
            if not sel:
                continue
            segs = g[lattice.edges[sel]][:, :, [ax_i, 2]]
            ax.add_collection(LineCollection(segs, colors=col, linewidths=1.2 if cls == "leg" else 0.8,
                                             label=cls or "unclassified"))
        sel = [i for i, inf in enumerate(inferred) if inf]
        if sel:  # the members the points do not back: the preview's and the DXF's inferred orange, dashed
            ax.add_collection(LineCollection(g[lattice.edges[sel]][:, :, [ax_i, 2]], colors=INFERRED_COLOUR,
                                             linewidths=1.0, linestyles=(0, INFERRED_DASHES),
                                             label=f"inferred ({len(sel)})"))
        if plumb.get("measured"):
            lv = plumb["levels"]
            c = np.array([[r["centre_x"], r["centre_y"], r["z_m"]] for r in lv]) - origin
            ax.plot(c[:, ax_i], c[:, 2], "k+", ms=7, mew=1.5, label="level centre")
            ax.plot([c[0, ax_i]] * 2, [c[0, 2], c[-1, 2]], "k:", lw=0.8, label="base vertical")
        ax.autoscale_view()
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(name + (f" \u2212 {origin[ax_i]:,.0f}" if origin[ax_i] else ""))
        ax.ticklabel_format(useOffset=False, style="plain")
        ax.set_ylabel("z (m)")
        ax.set_title(("looking north" if ax_i == 0 else "looking west") if named
                     else ("looking +y" if ax_i == 0 else "looking -x"))
        ax.grid(True, alpha=0.2)
        if k == 1:
            ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    fig.suptitle("Elevations: members by class over the cloud's density")
    return _png(fig)


def plumb_plot(plumb: dict, limits: dict) -> bytes:
    fig = _figure(9.0, 4.6)
    lv = plumb["levels"]
    h = np.array([r["height_m"] for r in lv])
    off = np.array([r["offset_m"] for r in lv]) * 100
    sig = np.array([r["offset_sigma_m"] for r in lv]) * 100
    lim = np.array([r["plumb_limit_m"] for r in lv]) * 100
    bad = np.array([r["plumb_status"] in ("outside",) for r in lv])
    ax = fig.add_subplot(1, 2, 1)
    hh = np.linspace(0, max(h.max(), 1e-3), 50)
    ax.fill_betweenx(hh, 0, hh / limits["plumb_ratio"] * 100, color="#2e8b57", alpha=0.15,
                     label=f"within H/{limits['plumb_ratio']:g}")
    ax.plot(hh / limits["plumb_ratio"] * 100, hh, color="#2e8b57", lw=1.2)
    ax.errorbar(off, h, xerr=sig, fmt="o-", color="#1f5fa8", ms=4, capsize=2, label="measured (±1σ)")
    if bad.any():
        ax.plot(off[bad], h[bad], "o", color="#c0392b", ms=7, mfc="none", mew=1.5, label="outside")
    ax.set_xlabel("offset from the base's vertical (cm)")
    ax.set_ylabel("height above the base (m)")
    ax.set_xlim(0, max(off.max() + sig.max(), lim.max()) * 1.1 + 0.1)
    ax.set_title("Plumb per level")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax2 = fig.add_subplot(1, 2, 2)
    dx = np.array([r["offset_x_m"] for r in lv]) * 100
    dy = np.array([r["offset_y_m"] for r in lv]) * 100
    sc = ax2.scatter(dx, dy, c=h, cmap="viridis", s=25, zorder=3)
    ax2.plot(dx, dy, "-", color="grey", lw=0.8)
    ang = np.linspace(0, 2 * np.pi, 200)
    ax2.plot(lim[-1] * np.cos(ang), lim[-1] * np.sin(ang), "--", color="#2e8b57", lw=1,
             label=f"top's H/{limits['plumb_ratio']:g} ({lim[-1]:.1f} cm)")
    ax2.axhline(0, color="black", lw=0.5)
    ax2.axvline(0, color="black", lw=0.5)
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.set_xlabel("east offset (cm)")
    ax2.set_ylabel("north offset (cm)")
    ax2.set_title("Level centres in plan")
    ax2.legend(fontsize=8, loc="best")
    fig.colorbar(sc, ax=ax2, label="height (m)", shrink=0.8)
    ax2.grid(True, alpha=0.3)
    return _png(fig)


def twist_plot(plumb: dict, limits: dict) -> bytes:
    fig = _figure(6.0, 4.6)
    ax = fig.add_subplot(1, 1, 1)
    lv = plumb["levels"]
    h = np.array([r["height_m"] for r in lv])
    tw = np.array([r["twist_deg"] for r in lv])
    sig = np.array([r["twist_sigma_deg"] for r in lv])
    hh = np.linspace(0, max(h.max(), 1e-3), 100)
    env = np.minimum(limits["twist_deg_per_10ft"] * hh / 3.048, limits["twist_total_deg"])
    ax.fill_betweenx(hh, -env, env, color="#2e8b57", alpha=0.15, label="within the standard")
    ax.plot(env, hh, color="#2e8b57", lw=1.0)
    ax.plot(-env, hh, color="#2e8b57", lw=1.0)
    ax.errorbar(tw, h, xerr=sig, fmt="o-", color="#8e44ad", ms=4, capsize=2, label="measured (±1σ)")
    bad = np.array([r["twist_status"] == "outside" or r.get("twist_from_below_status") == "outside" for r in lv])
    if bad.any():
        ax.plot(tw[bad], h[bad], "o", color="#c0392b", ms=7, mfc="none", mew=1.5, label="outside")
    span = max(np.abs(tw).max() + sig.max(), 0.5) * 1.4
    ax.set_xlim(-span, span)
    ax.axvline(0, color="black", lw=0.5)
    ax.set_xlabel("twist from the base (degrees, counter-clockwise seen from above)")
    ax.set_ylabel("height above the base (m)")
    ax.set_title("Twist per level")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return _png(fig)


def bow_plot(straight: dict) -> bytes:
    fig = _figure(6.0, 4.6)
    ax = fig.add_subplot(1, 1, 1)
    rows = [r for r in straight["panels"] if r["measured"]]
    legs = sorted({r["leg"] for r in rows})
    for i in legs:
        mine = [r for r in rows if r["leg"] == i]
        z = np.array([0.5 * (r["z_from_m"] + r["z_to_m"]) for r in mine])
        b = np.array([r["bow_m"] for r in mine]) * 100
        s = np.array([r["bow_sigma_m"] or 0.0 for r in mine]) * 100
        ax.errorbar(b, z, xerr=s, fmt="o-", ms=4, capsize=2, label=f"leg {i}")
    ax.set_xlabel("bow at mid-panel (cm)")
    ax.set_ylabel("z of the panel's middle (m)")
    ax.set_xlim(left=0)
    ax.set_title("Leg straightness per panel")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _png(fig)
