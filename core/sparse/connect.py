"""Cleaning never breaks what was connected: bridges along the raw graph between the clean lattice's parts.

A sparse cloud that is no pylon (a crane's boom) keeps the voxel clean
lattice, whose cleaning may drop the members that joined its parts.  While
the clean lattice's largest part holds a smaller share of its length than
the raw graph's does, the part nearest the main one (along the raw graph,
from the raw nodes within ``tol`` of each) is joined to it by the raw
graph's shortest path between them: one member per raw beam on that path,
through the raw nodes, class ``other``.  Parts the raw graph never joined
stay apart.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..components import component_labels
from ..lattice import NODE_JOINT, Lattice
from .targets import largest_part


def _parts(lat: Lattice) -> tuple[np.ndarray, np.ndarray]:
    """Component label of each node, and each component's length."""
    lab = component_labels(lat.n_nodes, lat.edges)
    length = np.bincount(lab[lat.edges[:, 0]], weights=lat.edge_lengths(), minlength=lab.max() + 1)
    return lab, length


def keep_connected(clean: Lattice, raw: Lattice, tol: float, max_bridges: int = 50) -> tuple[Lattice, int]:
    """``clean`` with bridges (see the module doc) until its largest part's share of the length is at least
    the raw graph's; returns the lattice and the number of bridges added."""
    import networkx as nx

    if clean is None or raw is None or clean.n_edges == 0 or raw.n_edges == 0:
        return clean, 0
    target = largest_part(raw)
    if largest_part(clean) >= target - 1e-9:
        return clean, 0
    rn = raw.nodes + (raw.offset - clean.offset)
    g = nx.Graph()
    g.add_nodes_from(range(raw.n_nodes))
    for (a, b), length in zip(raw.edges, raw.path_lengths()):
        if not g.has_edge(int(a), int(b)) or g[int(a)][int(b)]["w"] > length:
            g.add_edge(int(a), int(b), w=float(length))
    tree = cKDTree(rn)
    near = tree.query_ball_point(clean.nodes, tol)  # raw nodes near each clean node
    nodes, edges, classes = [clean.nodes], [clean.edges], list(clean.edge_class)
    origin = list(clean.edge_attrs.get("origin", ["measured"] * clean.n_edges))  # towerskel.core.evidence
    kind = [clean.node_kind]
    added, n_nodes = 0, clean.n_nodes
    lat = clean
    # a raw node a bridge went through is one joint for every later bridge through it, and a member between
    # two joints is drawn once: two bridges along one raw path drew two joints at one point, and the member
    # twice (the AHN pylon's framed lattice: 194 joints where its DXF read back 193)
    made: dict[int, int] = {}
    drawn = {(int(min(a, b)), int(max(a, b))) for a, b in clean.edges}
    while added < max_bridges and largest_part(lat) < target - 1e-9:
        lab, length = _parts(lat)
        main = int(np.argmax(length))
        sources = {r for i in np.flatnonzero(lab[:clean.n_nodes] == main) for r in near[i]}
        if not sources:
            break
        dist, paths = nx.multi_source_dijkstra(g, sources, weight="w")
        best = None
        for i in np.flatnonzero(lab[:clean.n_nodes] != main):
            for r in near[i]:
                if r in dist and (best is None or dist[r] < best[0]):
                    best = (dist[r], int(i), r)
        if best is None:
            break
        _, i, r = best
        path = paths[r][::-1]  # from the part's raw node to the main part's
        end = int(next(j for j in np.flatnonzero(lab[:clean.n_nodes] == main) if path[-1] in near[j]))
        # the chain: the part's clean node, the raw path's nodes (none where one coincides with its
        # neighbour in the chain), the main part's clean node
        chain, pos = [i], [lat.nodes[i]]
        new = []
        for r_node in path:
            p = rn[r_node]
            if np.linalg.norm(p - pos[-1]) > 1e-6 and np.linalg.norm(p - lat.nodes[end]) > 1e-6:
                if int(r_node) not in made:
                    made[int(r_node)] = n_nodes + len(new)
                    new.append(p)
                if made[int(r_node)] != chain[-1]:
                    chain.append(made[int(r_node)])
                    pos.append(p)
        if end != chain[-1]:
            chain.append(end)
        if new:
            nodes.append(np.array(new))
            kind.append(np.full(len(new), NODE_JOINT, dtype=np.int8))
            n_nodes += len(new)
        pairs = []
        for a, b in zip(chain[:-1], chain[1:]):
            key = (min(a, b), max(a, b))
            if key not in drawn:
                drawn.add(key)
                pairs.append((a, b))
        added += 1
        if not pairs:  # the part was already joined through this path's members: nothing drawn, nothing new
            continue
        edges.append(np.array(pairs, dtype=np.int64))
        classes += ["other"] * len(pairs)
        origin += ["bridge"] * len(pairs)
        lat = Lattice(np.vstack(nodes), np.vstack(edges), offset=clean.offset, node_kind=np.concatenate(kind),
                      edge_class=classes, meta=clean.meta, edge_attrs={"origin": origin})
    return lat, added
