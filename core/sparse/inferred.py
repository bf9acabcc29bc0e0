"""Inferred members drawn only where the structure needs them, on a scan that samples members along their length.

After :func:`.unbacked.split_unbacked` every stretch of the chosen lattice that no point shows is a member
of its own.  Drawn as they come, they are what a user sees as invented on a UAV scan: a fitted pylon's
template horizontal across a face whose points show X bracing, a traced brace's zig-zag carried on past the
face, a template leg rising above the tower's top, a member across a cat-head's empty window.  Where the
scan samples every member it sees along its length -- its point spacing at most :data:`SAMPLED_ALONG` of
the evidence tolerance, two points or more within a tolerance along a member -- and its points show more
than the fitted pylon's template (it explains less than :data:`SHOWN_SHARE` of them, or no pylon was
fitted), a member the points show along less than :data:`SHOWN_SHARE` of its length (points within the
tolerance) is not backed, and is kept, inferred, only where the structure needs it:

* a *line gap* -- it carries on, within :data:`LINE_DEG`, a member the points back at each of its two
  ends, those two at least as long as it together (a leg or a chord through the shadow of the body: the
  points show the line on both sides, and at least half of it -- not two stubs at the joints of a
  template horizontal across a face); or
* a *leg gap* -- a ``leg`` member on a walk up a leg (:func:`.targets.leg_chains`: the leg as one line through
  its joints, bends and all; the walks that qualified the lattice as a pylon's, :mod:`.choice`) in a run of
  that walk's unbacked members with points showing the walk within the run's length beyond each of its two
  ends, whatever the run's length: a leg is a member the structure needs continuous, so a leg the scan loses
  for a stretch of the body is drawn through it, inferred, joint by joint (the line-gap rule above takes one
  member at a time, in line within its angle, and asks for backed members as long as it: on a UAV scan's
  legs, cut at every joint and a few decimetres off their points, it cut them); a leg carried on past the
  points' last show of it is not a gap, nor is a run with a member longer than every member of the walk
  the points show (no joint for a panel's length: a template leg across a head's open window); or
* an *end carried to a joint* -- it carries on a backed member at least as long as it at one end and
  meets a backed member at the other (a brace's end the points lose before the joint it heads for,
  :func:`.backed.extend_ends`); or
* a *link* -- without it, parts of the lattice that each hold :data:`~towerskel.core.sparse.STRAY_SHARE`
  of its length at least would fall apart (the shortest such members are kept, one per link).

A line gap or an end carried to a joint (no ``leg``) that runs *beside* a member the points back -- within
:data:`BESIDE_DEG` of it, :data:`BESIDE_SHARE` of its length within :data:`BESIDE_TOLS` tolerances of it, with
no node in common, or from a common joint running the same way -- is the steel that member draws on its points
drawn a second time a few decimetres off them: it is left out (``beside_left_out``) unless the parts it joins
would fall apart without it (any parts: the lattice's pieces stay as many).
No unbacked member with an end beyond the points' box (grown by the tolerance) is needed.  Everything
else unbacked is left out; a member the points show along half its length or more but less than
:data:`towerskel.core.evidence.MEASURED_SHARE` stays (inferred: it explains points of its own).  On an
airborne scan nothing is left out: its spacing is above that share, or its points are mostly the fitted
template's (members seen from above in a few points each, at 40 pulses per m2 the fit explains 70-80 % of
them; a UAV scan of a real lattice tower 10-35 %): there the structure's inferred members are mostly true
ones in the scan's shadow.
``meta["inferred_needed"]`` counts what was kept and left out, and why.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..components import find_root
from ..lattice import Lattice

#: a member the points show along less than this share of its length (within the tolerance) is not backed
SHOWN_SHARE = 0.5
#: the rule holds on scans whose point spacing is at most this share of the evidence tolerance
SAMPLED_ALONG = 0.5
#: an unbacked member carries on a backed one when their directions differ by at most this (degrees)
LINE_DEG = 10.0
#: an unbacked member runs beside a backed one when, within this angle (degrees) ...
BESIDE_DEG = 15.0
#: ... this many tolerances of the backed member hold this share of its length
BESIDE_TOLS, BESIDE_SHARE = 2.0, 0.7


def _beside(lat: Lattice, backed: np.ndarray, tol: float) -> np.ndarray:
    """Per member: whether it is unbacked and runs beside a backed member (``backed``: per member) -- within
    :data:`BESIDE_DEG` of it, :data:`BESIDE_SHARE` of its length within :data:`BESIDE_TOLS` tolerances of it,
    sharing no node with it, or one joint and running the same way from there: the steel the backed member
    draws on its points, drawn a second time a few decimetres off them."""
    from .support import sample_segments

    out = np.zeros(lat.n_edges, dtype=bool)
    bk, unb = np.flatnonzero(backed), np.flatnonzero(~backed)
    if not len(bk) or not len(unb):
        return out
    A, B = lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]]
    L = np.linalg.norm(B - A, axis=1)
    u = (B - A) / np.maximum(L, 1e-12)[:, None]
    reach = BESIDE_TOLS * tol
    s, own = sample_segments(A[bk], B[bk], tol / 2.0)
    tree = cKDTree(s)
    q, qown = sample_segments(A[unb], B[unb], tol / 2.0)
    near = tree.query_ball_point(q, reach)
    cos_b = np.cos(np.radians(BESIDE_DEG))
    starts = np.searchsorted(qown, np.arange(len(unb)))
    ends = np.searchsorted(qown, np.arange(len(unb)), side="right")
    for i, k in enumerate(unb.tolist()):
        hits = [j for row in near[starts[i]:ends[i]] for j in row]
        if not hits:
            continue
        for m in np.unique(bk[own[np.asarray(hits)]]).tolist():
            shared = set(lat.edges[m].tolist()) & set(lat.edges[k].tolist())
            if len(shared) == 1:  # from one joint: beside it only running the same way from there
                n = shared.pop()
                out_k = u[k] if lat.edges[k, 0] == n else -u[k]
                out_m = u[m] if lat.edges[m, 0] == n else -u[m]
                if out_k @ out_m < cos_b:
                    continue
            elif shared or abs(u[m] @ u[k]) < cos_b:
                continue
            r = q[starts[i]:ends[i]] - A[m]
            t = np.clip(r @ u[m], 0.0, L[m])
            d = np.linalg.norm(r - t[:, None] * u[m], axis=1)
            if (d <= reach).mean() >= BESIDE_SHARE:
                out[k] = True
                break
    return out


def backed_share(lat: Lattice, pts: np.ndarray, tol: float) -> np.ndarray:
    """The share of each member's length with a point of ``pts`` within ``tol`` (tested every tol / 2)."""
    from .support import support

    A, B = lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]]
    share, _ = support(cKDTree(np.asarray(pts, dtype=np.float64)), A, B, tol, tol / 2.0)
    return share


def _ends(lat: Lattice, backed: np.ndarray, cos_line: float) -> tuple[np.ndarray, np.ndarray]:
    """Per member and end (K, 2): the length of the longest backed member it carries on through that end
    (within the angle; 0: none), and whether a backed member meets it there at all."""
    A, B = lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]]
    L = np.linalg.norm(B - A, axis=1)
    u = (B - A) / np.maximum(L, 1e-12)[:, None]
    carried = np.zeros((lat.n_edges, 2))
    meets = np.zeros((lat.n_edges, 2), dtype=bool)
    bk = np.flatnonzero(backed)
    if not len(bk):
        return carried, meets
    for end in (0, 1):
        node = lat.edges[:, end]
        away = -u if end == 0 else u  # the direction out of this member through its end node
        for oend in (0, 1):  # backed members starting (oend 0) or ending (oend 1) at that node
            on = lat.edges[bk, oend]
            order = np.argsort(on, kind="stable")
            on_s, bk_s = on[order], bk[order]
            lo, hi = np.searchsorted(on_s, node, "left"), np.searchsorted(on_s, node, "right")
            for e in np.flatnonzero(hi > lo):
                f = bk_s[lo[e]:hi[e]]
                f = f[f != e]
                if not len(f):
                    continue
                meets[e, end] = True
                out = u[f] if oend == 0 else -u[f]  # the backed member's direction away from the node
                line = out @ away[e] >= cos_line
                if line.any():
                    carried[e, end] = max(carried[e, end], float(L[f[line]].max()))
    return carried, meets


def _leg_gaps(lat: Lattice, share: np.ndarray, backed: np.ndarray) -> np.ndarray:
    """Per member: whether it is in a leg gap (module doc) -- an unbacked ``leg`` member on a walk up a leg, in
    a run of the walk's unbacked members (``backed``: per member) with points showing the walk within the
    run's length beyond each of its ends (``share``: each member's share of its length with points within the
    tolerance, taken as spread evenly along it)."""
    from .targets import leg_chains

    out = np.zeros(lat.n_edges, dtype=bool)
    if not lat.n_edges:
        return out
    legs = np.flatnonzero(np.asarray(lat.edge_class, dtype=object) == "leg")
    ab = lat.edges[legs].astype(np.int64)
    key = ab.min(axis=1) * lat.n_nodes + ab.max(axis=1)
    order = legs[np.argsort(key, kind="stable")]
    key = np.sort(key, kind="stable")
    L = lat.edge_lengths()
    for chain in leg_chains(lat):
        c = np.asarray(chain, dtype=np.int64)
        if len(c) < 3:
            continue
        k = np.minimum(c[:-1], c[1:]) * lat.n_nodes + np.maximum(c[:-1], c[1:])
        e = order[np.searchsorted(key, k)]  # the walk's members, foot to top
        length, shown = L[e], share[e] * L[e]
        at = np.r_[0.0, np.cumsum(length)]  # the walk's length at each of its nodes
        cum = np.r_[0.0, np.cumsum(shown)]

        def shown_to(x):  # the length the points show along the walk from its foot to x (even within a member)
            x = np.clip(x, 0.0, at[-1])
            i = np.clip(np.searchsorted(at, x, "right") - 1, 0, len(e) - 1)
            return cum[i] + shown[i] * (x - at[i]) / np.maximum(length[i], 1e-12)

        unb = ~backed[e]
        if unb.all():
            continue
        longest = length[~unb].max()  # a member of the walk between joints the points show
        flips = np.flatnonzero(np.diff(np.r_[0, unb.astype(np.int8), 0]))
        for s0, s1 in zip(flips[::2], flips[1::2]):  # runs s0..s1-1 of the walk's unbacked members
            a, b = at[s0], at[s1]
            run = b - a
            if length[s0:s1].max() > longest:  # no joint for a panel's length: a template leg across open space
                continue
            if shown_to(a) - shown_to(a - run) > 0 and shown_to(b + run) - shown_to(b) > 0:
                out[e[s0:s1]] = True
    return out & ~backed


def _joining(lab: np.ndarray, edges: np.ndarray, order: np.ndarray) -> np.ndarray:
    """Of the members ``order`` (taken in turn), those joining two parts not joined yet (``lab``: each node's
    part without them)."""
    parent = np.arange(int(lab.max()) + 1 if len(lab) else 0)

    def root(i):
        return find_root(parent, i)

    out = []
    for e in order.tolist():
        ra, rb = root(lab[edges[e, 0]]), root(lab[edges[e, 1]])
        if ra != rb:
            parent[ra] = rb
            out.append(e)
    return np.asarray(out, dtype=np.int64)


def samples_along(spacing: float, tol: float, fitted_coverage: float | None = None) -> bool:
    """Whether a scan of point spacing ``spacing`` samples its members along their length and shows more than
    the fitted pylon (``fitted_coverage``: the share of its points the structure fit explains, None: no fit;
    module doc)."""
    shows_more = fitted_coverage is None or fitted_coverage < SHOWN_SHARE
    return spacing > 0 and tol > 0 and spacing <= SAMPLED_ALONG * tol and shows_more


def needed_inferred(lat: Lattice, pts: np.ndarray, tol: float, stray_share: float) -> tuple[Lattice, dict]:
    """``lat`` with its unbacked members kept only where the structure needs them (module doc: the caller
    asks :func:`samples_along` first), and the counts: ``unbacked``, ``kept_line_gaps`` (of them
    ``kept_leg_gaps``: along a walk up a leg), ``kept_links``,
    ``kept_to_joints``, ``left_out``, ``left_out_m`` and ``beside_left_out`` (of those left out, the ones a
    backed member beside them draws, :func:`_beside`)."""
    from ..components import component_labels

    report = {"unbacked": 0, "kept_line_gaps": 0, "kept_leg_gaps": 0, "kept_to_joints": 0, "kept_links": 0,
              "left_out": 0, "left_out_m": 0.0, "beside_left_out": 0}
    if lat is None or lat.n_edges == 0 or not len(pts) or not tol > 0:
        return lat, report
    pts = np.asarray(pts, dtype=np.float64)
    share = backed_share(lat, pts, tol)
    backed = share >= SHOWN_SHARE
    report["unbacked"] = int((~backed).sum())
    if backed.all():
        return lat, report
    L = lat.edge_lengths()
    lo, hi = pts.min(axis=0) - tol, pts.max(axis=0) + tol
    ends = lat.nodes[lat.edges]  # (K, 2, 3)
    inside = ((ends >= lo) & (ends <= hi)).all(axis=(1, 2))
    carried, meets = _ends(lat, backed, float(np.cos(np.radians(LINE_DEG))))
    unb = ~backed & inside
    shown = carried / (carried + L[:, None])  # the share of the line, this member and those it carries on, shown
    gap = unb & (carried > 0).all(axis=1) & (carried.sum(axis=1) / (carried.sum(axis=1) + L) >= SHOWN_SHARE)
    leg_gap = unb & ~gap & _leg_gaps(lat, share, backed)
    gap |= leg_gap
    carried_on = shown >= SHOWN_SHARE
    to_joint = unb & ~gap & ((carried_on[:, 0] & meets[:, 1]) | (carried_on[:, 1] & meets[:, 0]))
    keep = backed | gap | to_joint
    beside = keep & ~backed & (np.asarray(lat.edge_class, dtype=object) != "leg") & _beside(lat, backed, tol)
    keep &= ~beside  # the steel a backed member beside it draws: out, unless the parts it joins fall apart
    lab = component_labels(lat.n_nodes, lat.edges[keep]) if keep.any() else np.arange(lat.n_nodes)
    joins = _joining(lab, lat.edges, np.flatnonzero(beside)[np.argsort(L[beside], kind="stable")])
    keep[joins] = True
    gap &= keep
    leg_gap &= keep
    to_joint &= keep
    # links: unbacked members without which parts holding stray_share of the length each fall apart
    lab = component_labels(lat.n_nodes, lat.edges[keep]) if keep.any() else np.arange(lat.n_nodes)
    per = np.bincount(lab[lat.edges[keep, 0]], weights=L[keep], minlength=lat.n_nodes)
    big = per >= stray_share * L.sum()
    parent = np.arange(lat.n_nodes)

    def root(i):
        return find_root(parent, i)

    links = 0
    for e in np.flatnonzero(~keep & inside)[np.argsort(L[~keep & inside], kind="stable")]:
        a, b = lab[lat.edges[e, 0]], lab[lat.edges[e, 1]]
        if a == b or not (big[a] and big[b]):
            continue
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[ra] = rb
            keep[e] = True
            links += 1
    report.update(beside_left_out=int(beside.sum() - len(joins)), kept_line_gaps=int(gap.sum()),
                  kept_leg_gaps=int(leg_gap.sum()),
                  kept_to_joints=int(to_joint.sum()), kept_links=links,
                  left_out=int((~keep).sum()), left_out_m=round(float(L[~keep].sum()), 2))
    out = lat.select_edges(keep)
    out.meta["inferred_needed"] = report
    return out, report
