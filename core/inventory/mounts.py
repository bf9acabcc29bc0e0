"""What each appliance is mounted on: the member behind it and the kind of mount.

For each record, the lattice's members are searched near the item's back
(its centre moved half its depth against the boresight) -- members that
pass through the item's own box are the item's (the clean lattice may run a
beam through a panel) and are left out.  ``mount_ref`` names the nearest one
(``beam 812 (other)``) and its distance; the *kind* follows from where the
item is:

* ``pole``: above the legs' top (on the antenna pole);
* ``side-arm``: an omni antenna (held at the end of an arm);
* ``leg``: a dish (on a pipe beside a leg);
* ``platform``: a panel or radio unit above a ring of horizontal members
  around the tower 0-3 m below it (a platform's frame and handrail);
* ``t-arm``: another panel or radio unit away from the tower's outline
  (held by a pipe on an arm);
* ``face``: one against the outline; ``unknown`` without members near.
"""

from __future__ import annotations

import numpy as np

#: the members looked at lie within this of the item's back (m)
SEARCH_M = 0.8


def _platform_heights(lattice, body) -> list[float]:
    """Heights (local) of rings of horizontal members around the outline: platforms."""
    nodes, edges = lattice.nodes, lattice.edges
    if not len(edges):
        return []
    a, b = nodes[edges[:, 0]], nodes[edges[:, 1]]
    d = b - a
    L = np.linalg.norm(d, axis=1)
    flat = (np.abs(d[:, 2]) < 0.1 * np.maximum(L, 1e-9)) & (L > 0.5)
    mid = 0.5 * (a + b)
    out = body.outside(mid)
    ring = flat & (out > 0.4) & (out < 2.0)
    if ring.sum() < 3:
        return []
    z = np.sort(mid[ring, 2])
    heights = []
    start = 0
    for i in range(1, len(z) + 1):
        if i == len(z) or z[i] - z[i - 1] > 0.3:
            if i - start >= 3:
                heights.append(float(np.median(z[start:i])))
            start = i
    return heights


def assign_mounts(records: list, lattice, body) -> None:
    """Set ``mount`` and ``mount_ref`` of every record (see the module doc); records in global coordinates."""
    off = lattice.offset
    nodes, edges = lattice.nodes, lattice.edges
    a, b = (nodes[edges[:, 0]], nodes[edges[:, 1]]) if len(edges) else (np.zeros((0, 3)), np.zeros((0, 3)))
    platforms = _platform_heights(lattice, body)
    top = body.top() if np.isfinite(body.top()) else (nodes[:, 2].max() if len(nodes) else 0.0)
    for r in records:
        c = np.asarray(r.centre) - off
        ax = r.axes()
        back = c - ax[2] * (0.5 * r.depth_m if r.type != "dish" else r.depth_m)
        ref = ""
        if len(edges):
            u = b - a
            L2 = np.maximum((u * u).sum(axis=1), 1e-12)
            t = np.clip(((back - a) * u).sum(axis=1) / L2, 0, 1)
            p = a + t[:, None] * u
            dist = np.linalg.norm(p - back, axis=1)
            # members through the item's own box are the item's
            q = np.abs((p - c) @ ax.T)
            own = np.all(q <= 0.5 * np.array(r.size) + 0.02, axis=1)
            dist = np.where(own, np.inf, dist)
            k = int(np.argmin(dist))
            if dist[k] <= SEARCH_M:
                cls = lattice.edge_class[k] or "unclassified"
                ref = f"beam {k} ({cls}), {dist[k]:.2f} m behind"
        out = float(body.outside(c[None])[0])
        if r.type == "omni":
            kind = "side-arm"
        elif c[2] > top + 0.2:
            kind = "pole"
        elif r.type == "dish":
            kind = "leg"
        elif any(0.0 <= c[2] - h <= 3.0 for h in platforms) and out > 0.3:
            kind = "platform"
        elif out > 0.5:
            kind = "t-arm"
        elif ref:
            kind = "face"
        else:
            kind = "unknown"
        r.mount = kind
        r.mount_ref = ref
