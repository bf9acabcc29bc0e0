"""A sparse pylon's clean lattice tied into one structure: what stands, not a mechanism.

The members traced in a sparse scan's points and the fitted pylon's legs put
beside them (:mod:`.framed`) often stop short of each other: a brace ends
0.2-0.45 m before the template leg it reaches, two template legs run 5 cm
apart without a joint, a cross-arm hangs on one node of the body, a leg's top
is free.  Each is a mechanism for the finite-element model
(:mod:`towerskel.core.structural.mechanisms`).  :func:`tie_structure` makes
only the joints the points allow, all within the run's tolerance ``tol`` (the
evidence tolerance: a member's points lie that close to its line):

1. **free ends joined**: a member end that meets nothing (not a foot) and
   lies within ``tol`` of another member is tied to it by a member of its
   own (origin ``bridge``, at most ``tol`` long) -- to that member's joint
   when it is near one (:data:`AT_JOINT`), else to a new joint splitting
   that member there; the member itself stays where its points put it;
2. **pieces held at a second node**: a piece the rest holds at one node alone
   (:func:`towerskel.core.structural.pieces.hanging_pieces`, a cross-arm, a
   leg's top chain) whose node lies within ``tol`` of a member of the rest
   is tied there the same way;
3. **free leg tops tied**: a leg's free top (a template leg's chain ending in
   the air) near the legs' top is joined by one member of origin ``bridge``
   (inferred: the evidence keeps it inferred unless points back it) to the
   nearest node of another leg within :data:`TOP_BAND_SHARE` of the body's
   height of it -- the body's top frame, or the peak.

No member or joint moves; the ties are the only members added, each
inferred (``bridge``) until the evidence finds points along it.
``meta["tied"]`` says what was joined.
"""

from __future__ import annotations

import numpy as np

from ..lattice import Lattice
from .backed import rebuild, split_edge

#: a member end this close (m) to another member's end along it joins that joint, not a new one
AT_JOINT = 0.1
#: the legs' feet: leg nodes within this (m) of the lowest leg node (never joined: the supports)
FOOT_BAND = 0.5
#: a free leg top is tied to another leg's node within this share of the legs' height of it
TOP_BAND_SHARE = 0.1
#: a piece still hanging on one node is tied by a member at most this long (m) ...
TIE_REACH = 3.0
#: ... along this share of whose length points lie within the tolerance
TIE_BACKED = 0.7
#: node pairs tried per piece, nearest first
TIE_TRIED = 50
#: rounds of joining (a join can leave another free end within reach)
ROUNDS = 3


class _Work:
    """The lattice being tied: node positions, edges (None when gone) and each edge's member in ``lat``."""

    def __init__(self, lat: Lattice):
        self.nodes = [p.copy() for p in np.asarray(lat.nodes, dtype=np.float64)]
        self.edges = [tuple(e) for e in lat.edges.tolist()]
        self.parent = list(range(len(self.edges)))

    def live(self) -> list[int]:
        return [k for k, e in enumerate(self.edges) if e is not None]

    def degree(self) -> np.ndarray:
        E = np.array([self.edges[k] for k in self.live()], dtype=np.int64).reshape(-1, 2)
        return np.bincount(E.ravel(), minlength=len(self.nodes))

    def nearest(self, i: int, exclude: set[int], edges: list[int]):
        """(distance, edge, fraction along it) of the member of ``edges`` nearest node ``i`` whose ends are not in
        ``exclude``; None when there is none."""
        cand = [k for k in edges if self.edges[k] is not None and not (set(self.edges[k]) & exclude)]
        if not cand:
            return None
        N = np.array(self.nodes)
        E = np.array([self.edges[k] for k in cand], dtype=np.int64)
        a, b = N[E[:, 0]], N[E[:, 1]]
        d = b - a
        t = np.clip(((N[i] - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-300), 0.0, 1.0)
        dist = np.linalg.norm(a + t[:, None] * d - N[i], axis=1)
        j = int(np.argmin(dist))
        return float(dist[j]), cand[j], float(t[j])

    def join(self, i: int, edge: int, t: float) -> int:
        """Node ``i`` joined to ``edge`` at fraction ``t`` by a tie (:meth:`link`): to its end joint when within
        :data:`AT_JOINT`, else to a new joint splitting it; the joint's index."""
        a, b = self.edges[edge]
        length = float(np.linalg.norm(self.nodes[b] - self.nodes[a]))
        if t * length <= AT_JOINT:
            target = a
        elif (1 - t) * length <= AT_JOINT:
            target = b
        else:
            target = split_edge(self.nodes, self.edges, self.parent, edge, t)
        self.link(i, target)
        return target

    def link(self, i: int, j: int) -> None:
        """A member of its own from node ``i`` to node ``j`` (a tie: origin ``bridge``)."""
        if i != j:
            self.edges.append((i, j))
            self.parent.append(-1)


def _feet(lat: Lattice) -> tuple[np.ndarray, float, float]:
    """(is a foot per node, the legs' lowest and highest node heights)."""
    z = lat.nodes[:, 2]
    legs = np.array([c == "leg" for c in lat.edge_class], dtype=bool)
    cand = np.unique(lat.edges[legs].ravel()) if legs.any() else np.unique(lat.edges.ravel())
    lo, hi = float(z[cand].min()), float(z[cand].max())
    foot = np.zeros(lat.n_nodes, dtype=bool)
    foot[cand[z[cand] <= lo + FOOT_BAND]] = True
    return foot, lo, hi


def _join_free_ends(w: _Work, foot: list[bool], tol: float) -> int:
    joined = 0
    for _ in range(ROUNDS):
        deg = w.degree()
        live = w.live()
        done = 0
        for i in np.flatnonzero(deg == 1).tolist():
            if i < len(foot) and foot[i]:
                continue
            own = [k for k in w.live() if i in w.edges[k]]
            if len(own) != 1:
                continue
            other = [v for v in w.edges[own[0]] if v != i][0]
            best = w.nearest(i, {i, other}, live)
            if best is None or best[0] > tol:
                continue
            w.join(i, best[1], best[2])
            live = w.live()
            done += 1
        joined += done
        if not done:
            break
    return joined


def _hold_pieces(w: _Work, feet: np.ndarray, tol: float) -> int:
    """Pieces the rest holds at one node alone, joined at a second node within ``tol`` (module doc)."""
    from ..structural.pieces import hanging_pieces

    held = 0
    for _ in range(ROUNDS):
        live = w.live()
        E = np.array([w.edges[k] for k in live], dtype=np.int64).reshape(-1, 2)
        pieces = hanging_pieces(len(w.nodes), E, feet, min_members=2)
        done = 0
        for hinge, piece, members in pieces:
            inside = set(int(k) for k in np.asarray(live)[members])
            rest = [k for k in live if k not in inside]
            best = None
            for i in piece.tolist():
                if i == hinge:
                    continue
                near = w.nearest(i, {hinge}, rest)
                if near is not None and near[0] <= tol and (best is None or near[0] < best[1][0]):
                    best = (i, near)
            if best is None:
                continue
            i, (_, edge, t) = best
            w.join(i, edge, t)
            done += 1
            break  # the pieces change with each join: search them again
        held += done
        if not done:
            break
    return held


def _backed(x0: np.ndarray, x1: np.ndarray, tree, tol: float) -> float:
    """The share of the segment x0-x1 with a point within ``tol`` (samples every half ``tol``)."""
    n = max(2, int(np.ceil(np.linalg.norm(x1 - x0) / (0.5 * tol))) + 1)
    s = x0 + np.linspace(0.0, 1.0, n)[:, None] * (x1 - x0)
    d, _ = tree.query(s, k=1, distance_upper_bound=tol)
    return float(np.isfinite(d).mean())


def _tie_pieces(w: _Work, feet: np.ndarray, tree, tol: float) -> list[tuple[int, int]]:
    """Pieces the rest still holds at one node alone, tied at a second node by a member the points back
    (:data:`TIE_BACKED` of its length, at most :data:`TIE_REACH` long): from the piece's node to the rest's node
    nearest it, the pair of nodes nearest each other of those the points back."""
    from ..structural.pieces import hanging_pieces

    ties = []
    for _ in range(ROUNDS * 4):
        live = w.live()
        E = np.array([w.edges[k] for k in live], dtype=np.int64).reshape(-1, 2)
        N = np.array(w.nodes)
        done = False
        for hinge, piece, members in hanging_pieces(len(w.nodes), E, feet, min_members=2):
            inside = np.zeros(len(N), dtype=bool)
            inside[piece] = True
            rest = np.unique(E[~inside[E].any(axis=1)].ravel())
            rest = rest[(rest != hinge) & ~inside[rest]]
            own = piece[piece != hinge]
            if not len(rest) or not len(own):
                continue
            d = np.linalg.norm(N[own][:, None, :] - N[rest][None, :, :], axis=2)
            for flat in np.argsort(d, axis=None)[:TIE_TRIED].tolist():
                a, b = divmod(flat, len(rest))
                if d[a, b] > TIE_REACH:
                    break
                i, j = int(own[a]), int(rest[b])
                if _backed(N[i], N[j], tree, tol) >= TIE_BACKED:
                    w.link(i, j)
                    ties.append((i, j))
                    done = True
                    break
            if done:
                break  # the pieces change with each tie: search them again
        if not done:
            break
    return ties


def _leg_chain(w: _Work, leg_nodes: dict, i: int) -> set[int]:
    """The nodes of the leg chain from free end ``i`` down to the first joint where other leg members meet it
    (that joint included): the leg's own loose top, which a tie back to it would not hold."""
    chain, v, came = {i}, i, None
    while True:
        nxt = [k for k in leg_nodes.get(v, ()) if k != came and w.edges[k] is not None]
        if len(nxt) != 1:
            return chain
        u = [x for x in w.edges[nxt[0]] if x != v][0]
        if u in chain:
            return chain
        chain.add(u)
        came, v = nxt[0], u
        if len(leg_nodes.get(v, ())) != 2:
            return chain


def _tie_leg_tops(w: _Work, leg_edge: list[bool], lo: float, hi: float) -> list[tuple[int, int]]:
    """Free leg tops near the legs' top tied to another leg's nearest node (module doc): the new edges."""
    deg = w.degree()
    band = TOP_BAND_SHARE * (hi - lo)
    leg_nodes: dict[int, set[int]] = {}
    for k in w.live():
        if leg_edge[w.parent[k]]:
            for v in w.edges[k]:
                leg_nodes.setdefault(v, set()).add(k)
    N = np.array(w.nodes)
    ties = []
    for i in np.flatnonzero(deg == 1).tolist():
        if i not in leg_nodes or N[i, 2] < hi - band:
            continue
        chain = _leg_chain(w, leg_nodes, i)
        cand = np.array([v for v in leg_nodes if v not in chain and abs(N[v, 2] - N[i, 2]) <= band], dtype=np.int64)
        if not len(cand):
            continue
        d = np.linalg.norm(N[cand] - N[i], axis=1)
        j = int(cand[np.argmin(d)])
        w.link(i, j)
        ties.append((i, j))
    return ties


def tie_structure(lat: Lattice, tol: float, pts: np.ndarray | None = None) -> tuple[Lattice, dict]:
    """``lat`` tied into one structure within ``tol`` (module doc) and what was done; ``pts``: the points
    (local to ``lat``) that back a tie of a piece still hanging on one node (none tied without them)."""
    report = {"free_ends_joined": 0, "pieces_held": 0, "pieces_tied": 0, "leg_tops_tied": 0,
              "tolerance_m": round(float(tol), 4)}
    if lat is None or lat.n_edges == 0 or not tol > 0:
        return lat, report
    foot, lo, hi = _feet(lat)
    w = _Work(lat)
    report["free_ends_joined"] = _join_free_ends(w, foot.tolist(), tol)
    report["pieces_held"] = _hold_pieces(w, np.flatnonzero(foot), tol)
    leg_edge = [c == "leg" for c in lat.edge_class]
    report["leg_tops_tied"] = len(_tie_leg_tops(w, leg_edge, lo, hi))
    if pts is not None and len(pts):
        from scipy.spatial import cKDTree

        report["pieces_tied"] = len(_tie_pieces(w, np.flatnonzero(foot), cKDTree(np.asarray(pts)), tol))
    if not any(report[k] for k in ("free_ends_joined", "pieces_held", "pieces_tied", "leg_tops_tied")):
        lat.meta["tied"] = report
        return lat, report
    keep = w.live()
    parent = np.array([w.parent[k] for k in keep], dtype=np.int64)
    out = rebuild(lat, np.array(w.nodes), np.array([w.edges[k] for k in keep], dtype=np.int64), parent)
    new = parent < 0
    if new.any():  # the leg-top ties: members no point placed, inferred until the evidence finds points on them
        origin = (np.asarray(out.edge_attrs["origin"], dtype=object).copy() if "origin" in out.edge_attrs
                  else np.full(out.n_edges, "measured", dtype=object))
        origin[new] = "bridge"  # rebuild keeps the edges' order (select_edges drops unused nodes only)
        out.edge_attrs["origin"] = origin
    out.meta["tied"] = report
    return out, report
