"""One straight member through a joint where nothing else meets it.

The chosen lattice's members are split at many joints: where a brace was traced, found or landed, where a
stretch no point shows was cut out (:func:`.unbacked.split_unbacked`).  When the members meeting there are
left out later (:func:`.inferred.needed_inferred`: a brace the points do not back), the joint holds just the
two pieces of one straight member -- drawn, counted and exported for analysis as two members.  Here every
joint of exactly two members of one class and origin, in line within :data:`LINE_DEG` and the joint within
:data:`OFF_TOLS` tolerances of the line between their far ends, is dissolved and the two are one member --
when the points would not split that member again (:func:`.unbacked.member_pieces`: its stretches the points
do not show are still members of their own).  No joint where a third member meets moves or goes.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..lattice import NODE_END, NODE_JOINT, Lattice

#: the two members of a joint are one straight member when their directions differ by at most this (degrees) ...
LINE_DEG = 3.0
#: ... and the joint lies within this many tolerances of the line between their far ends
OFF_TOLS = 0.25


def join_straight(lat: Lattice, pts: np.ndarray, tol: float, interior_gap: float = 0.0) -> tuple[Lattice, int]:
    """``lat`` with its members joined through the joints where nothing else meets them (module doc; ``pts``
    the points, local; ``tol`` the evidence tolerance; ``interior_gap`` as :func:`.unbacked.split_unbacked`
    was given it), and how many joints were dissolved."""
    from .unbacked import member_pieces

    if lat is None or lat.n_edges < 2 or not len(pts) or not tol > 0:
        return lat, 0
    edges = lat.edges.copy()
    deg = np.bincount(edges.ravel(), minlength=lat.n_nodes)
    cand = np.flatnonzero(deg == 2)
    if not len(cand):
        return lat, 0
    cls = list(lat.edge_class)
    attrs = {n: v for n, v in lat.edge_attrs.items()}
    tree = cKDTree(np.asarray(pts, dtype=np.float64))
    cos_line = float(np.cos(np.radians(LINE_DEG)))
    alive = np.ones(lat.n_edges, dtype=bool)
    inc = {int(n): [] for n in cand}
    for e, (a, b) in enumerate(edges.tolist()):
        for n in (a, b):
            if n in inc:
                inc[n].append(e)
    pairs = {(min(a, b), max(a, b)) for a, b in edges.tolist()}
    joined = 0
    for n in cand.tolist():
        i, j = inc[n]
        if i == j or not (alive[i] and alive[j]) or cls[i] != cls[j] or any(v[i] != v[j] for v in attrs.values()):
            continue
        far_i = int(edges[i, 1] if edges[i, 0] == n else edges[i, 0])
        far_j = int(edges[j, 1] if edges[j, 0] == n else edges[j, 0])
        if far_i == far_j or (min(far_i, far_j), max(far_i, far_j)) in pairs:
            continue  # a member joins their far ends already: the two are no straight member's pieces
        p, a, b = lat.nodes[n], lat.nodes[far_i], lat.nodes[far_j]
        ui, uj = a - p, b - p
        li, lj = float(np.linalg.norm(ui)), float(np.linalg.norm(uj))
        if li <= 0 or lj <= 0 or float(ui @ uj) / (li * lj) > -cos_line:
            continue
        w = b - a
        off = float(np.linalg.norm(np.cross(p - a, w))) / max(float(np.linalg.norm(w)), 1e-12)
        if off > OFF_TOLS * tol:
            continue
        if len(member_pieces(tree, a[None], b[None], tol, interior_gap)[0]) != 1:
            continue  # the points would split it again where they stop showing it
        edges[i] = (far_i, far_j)  # i is the whole member now; j goes
        pairs.add((min(far_i, far_j), max(far_i, far_j)))
        alive[j] = False
        if far_j in inc:  # the far joint of j now ends i
            inc[far_j] = [i if e == j else e for e in inc[far_j]]
        joined += 1
    if not joined:
        return lat, 0
    keep = np.flatnonzero(alive)
    paths = list(lat.edge_paths)
    for e in keep.tolist():
        if not np.array_equal(edges[e], lat.edges[e]):
            paths[e] = lat.nodes[list(edges[e])]
    out = Lattice(nodes=lat.nodes, edges=edges, offset=lat.offset, node_points=lat.node_points,
                  node_kind=lat.node_kind, edge_paths=paths, edge_voxels=lat.edge_voxels, edge_class=cls,
                  meta=dict(lat.meta), edge_attrs=attrs).select_edges(keep)
    out.node_kind = np.where(out.degree() >= 2, NODE_JOINT, NODE_END).astype(np.int8)
    return out, joined
