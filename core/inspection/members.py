"""The member table and its totals: the bill of materials.

One row per beam: its class, end nodes, length (node to node), estimated
section width with its standard error (none from fewer than 20 points: a
member the points do not show has no width) and the cloud points that
support it (:mod:`.support`), and a
confidence in 0..1: the share of its length covered by points times its
point density relative to the median of its class (capped at 1).  Without
the cloud the width, support and confidence are left empty.  Totals per
class: count, total length, median width.  Each row also carries the
member's ``origin`` (``measured``, or why it is inferred: template, bridge,
unsupported, ...; :mod:`towerskel.core.evidence`) and each total the
inferred members among its count, so a member the points do not back is
never listed as if measured.  When the lattice carries the run's evidence
(``edge_attrs`` ``support_points`` and ``support``) the points and the share
of the length behind the confidence are the evidence's (its tolerance, each
point counted for its nearest member), and a member the lattice calls
measured with no point of its own is listed ``unsupported``.
"""

from __future__ import annotations

import numpy as np

from ..lattice import MEMBER_CLASSES
from .support import Support


def _carried_evidence(lattice):
    """The lattice's own evidence per member (``support_points``, ``support``: the share of its length with a
    point within the run's tolerance; :mod:`towerskel.core.evidence`), or None when it carries none."""
    attrs = lattice.edge_attrs
    if "support_points" not in attrs or "support" not in attrs:
        return None
    step = ((lattice.meta or {}).get("evidence") or {}).get("points_step") or 1  # counted on every step-th point
    pts = np.asarray(attrs["support_points"], dtype=np.float64) * float(step)
    share = np.asarray(attrs["support"], dtype=np.float64)
    if len(pts) != lattice.n_edges or len(share) != lattice.n_edges:
        return None
    return pts, np.clip(share, 0.0, 1.0)  # NaN where a member has none (one drawn by hand after the run)


def member_table(lattice, support: Support | None) -> dict:
    from ..evidence import inferred_mask, origins

    K = lattice.n_edges
    origin = [str(v) for v in origins(lattice).tolist()]
    inferred = inferred_mask(lattice)
    length = lattice.edge_lengths()
    cls = [c or "unclassified" for c in lattice.edge_class]
    g = lattice.global_nodes()
    width = support.width if support is not None else np.full(K, np.nan)
    wsig = support.width_sigma if support is not None and support.width_sigma is not None else np.full(K, np.nan)
    pts = support.support if support is not None else None
    share = support.coverage if support is not None else None
    carried = _carried_evidence(lattice)
    if support is not None and carried is not None:
        # the run's own yardstick (core/evidence: its tolerance from the cloud's spacing and noise, each point
        # counted for its nearest member): the inspection's 0.25 m tube found no point on members of a sparse
        # cloud the evidence measured with theirs (the AHN pylon's leg members 3 and 5 read 0 points, 0.000)
        ev_pts, ev_share = carried
        has = np.isfinite(ev_pts) & np.isfinite(ev_share)  # the inspection's own measure where it has none
        pts, share = np.where(has, ev_pts, pts), np.where(has, ev_share, share)
    no_points = np.zeros(K, dtype=bool) if pts is None else np.asarray(pts) <= 0
    # measured with no point of its own: the points along it are all nearer another member (beside a leg on a
    # sparse scan).  The origin stays the evidence's (one yardstick for run, preview, exports and this table;
    # on generated UAV and airborne pylons 75-87 % of such members are true ones); its confidence, from its own
    # points, is 0 and the note counts them
    shared = no_points & ~inferred
    conf = np.full(K, np.nan)
    if support is not None:
        dens = np.asarray(pts, dtype=np.float64) / np.maximum(length, 1e-9)
        rel = np.ones(K)
        for c in set(cls):
            sel = np.array([x == c for x in cls])
            med = np.median(dens[sel]) if sel.any() else 0.0
            rel[sel] = np.minimum(1.0, dens[sel] / med) if med > 0 else 0.0
        conf = share * rel
    rows = []
    for k in range(K):
        a, b = lattice.edges[k]
        rows.append({"id": k, "class": cls[k], "from_node": int(a), "to_node": int(b), "length_m": float(length[k]),
                     "width_m": float(width[k]) if np.isfinite(width[k]) else None,
                     "width_sigma_m": float(wsig[k]) if np.isfinite(wsig[k]) else None,
                     "support_points": int(round(pts[k])) if pts is not None else None,
                     "confidence": float(conf[k]) if np.isfinite(conf[k]) else None,
                     "origin": origin[k], "z_from_m": float(g[a, 2]), "z_to_m": float(g[b, 2])})
    order = [c for c in MEMBER_CLASSES if c in cls] + sorted(set(cls) - set(MEMBER_CLASSES))
    totals = []
    for c in order:
        sel = np.array([x == c for x in cls])
        w = width[sel]
        w = w[np.isfinite(w)]
        totals.append({"class": c, "count": int(sel.sum()), "inferred": int((sel & inferred).sum()),
                       "length_m": float(length[sel].sum()), "median_width_m": float(np.median(w)) if len(w) else None})
    totals.append({"class": "total", "count": K, "inferred": int(inferred.sum()), "length_m": float(length.sum()),
                   "median_width_m": None})
    no_width = int(np.sum(~np.isfinite(width))) if support is not None else K
    note = ("width, support and confidence need the cloud (--cloud)" if support is None else
            f"{no_width} member(s) without a width: fewer than 20 points support them" if no_width else "")
    if inferred.any():
        why: dict = {}
        for o in np.asarray(origin, dtype=object)[inferred].tolist():
            why[o] = why.get(o, 0) + 1
        words = ", ".join(f"{n} {o}" for o, n in sorted(why.items(), key=lambda kv: (-kv[1], kv[0])))
        note = (note + "; " if note else "") + (f"{int(inferred.sum())} of the {K} members are inferred ({words}): "
                                               "the points do not back them (column origin)")
    if shared.any():
        note = (note + "; " if note else "") + (f"{int(shared.sum())} measured member(s) with no point of their own "
                                               "(the points along them all lie nearer another member; confidence 0)")
    return {"members": rows, "totals": totals, "from_cloud": support is not None, "without_width": no_width,
            "note": note}
