"""Chains of the raw skeleton graph and the junction clusters ("hubs") they join.

A chain is a maximal path through nodes of degree 2.  Raw nodes of any other
degree are the chains' ends; those closer than the joint radius to each other,
or joined by a chain shorter than it, form one hub (a junction cluster).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from ..spatial import cKDTree

from ..components import component_labels
from ..lattice import Lattice

components = component_labels  # joints.py and pieces.py import it under this name


class DisjointSet:
    def __init__(self, n: int):
        self.parent = np.arange(n)

    def find(self, i: int) -> int:
        p = self.parent
        root = i
        while p[root] != root:
            root = p[root]
        while p[i] != root:
            p[i], i = root, p[i]
        return int(root)

    def union(self, a: int, b: int) -> int:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[max(ra, rb)] = min(ra, rb)
        return min(ra, rb)

    def roots(self) -> np.ndarray:
        return np.array([self.find(i) for i in range(len(self.parent))], dtype=np.int64)

    def grow(self, n: int) -> None:
        old = len(self.parent)
        if n > old:
            self.parent = np.concatenate([self.parent, np.arange(old, n)])


def polyline_lengths(paths) -> np.ndarray:
    """Length of every polyline in ``paths`` (vectorized)."""
    if not len(paths):
        return np.zeros(0)
    n = np.array([len(p) for p in paths])
    P = np.vstack(paths)
    seg = np.sqrt((np.diff(P, axis=0) ** 2).sum(axis=1))
    owner = np.repeat(np.arange(len(paths)), n)
    same = owner[1:] == owner[:-1]
    return np.bincount(owner[1:][same], weights=seg[same], minlength=len(paths))


def polyline_length(p: np.ndarray) -> float:
    return float(np.sqrt((np.diff(p, axis=0) ** 2).sum(axis=1)).sum()) if len(p) > 1 else 0.0


@dataclass
class ChainGraph:
    hub_pos: np.ndarray  # (H, 3)
    hub_weight: np.ndarray  # (H,) points or 1, for averaging
    chains: list = field(default_factory=list)  # [(hub_a, hub_b, path)]

    def hub_degree(self) -> np.ndarray:
        deg = np.zeros(len(self.hub_pos), dtype=np.int64)
        for a, b, _ in self.chains:
            deg[a] += 1
            deg[b] += 1
        return deg


def _orient(path: np.ndarray, start: np.ndarray) -> np.ndarray:
    if len(path) >= 2 and np.linalg.norm(path[-1] - start) < np.linalg.norm(path[0] - start):
        return path[::-1]
    return path


def extract_chains(raw: Lattice) -> tuple[np.ndarray, list]:
    """Chains of ``raw``: returns (end_nodes, [(node_a, node_b, path)]).

    ``end_nodes`` are the raw nodes that are not of degree 2 (plus one node of
    every cycle made only of degree-2 nodes).
    """
    n = raw.n_nodes
    deg = raw.degree()
    inc = [[] for _ in range(n)]
    for k, (a, b) in enumerate(raw.edges):
        if a == b:
            continue
        inc[a].append(k)
        inc[b].append(k)
    is_end = deg != 2
    used = np.zeros(raw.n_edges, dtype=bool)
    chains = []

    def walk(start: int, k: int):
        parts = []
        cur = start
        while True:
            used[k] = True
            a, b = raw.edges[k]
            path = raw.edge_paths[k]
            if a == cur:
                nxt = int(b)
            else:
                nxt = int(a)
                path = path[::-1]
            parts.append(path if not parts else path[1:])
            cur = nxt
            if is_end[cur]:
                break
            nk = [e for e in inc[cur] if not used[e]]
            if not nk:
                break
            k = nk[0]
        return cur, np.vstack(parts)

    for s in np.flatnonzero(is_end):
        for k in inc[s]:
            if not used[k]:
                e, path = walk(int(s), k)
                chains.append((int(s), e, path))
    # cycles of degree-2 nodes only
    for k in range(raw.n_edges):
        if not used[k] and raw.edges[k, 0] != raw.edges[k, 1]:
            s = int(raw.edges[k, 0])
            is_end[s] = True
            e, path = walk(s, k)
            chains.append((s, e, path))
    return np.flatnonzero(is_end), chains


def build_chain_graph(raw: Lattice, joint_radius: float) -> ChainGraph:
    """Chains between hubs: raw end/junction nodes clustered within ``joint_radius``."""
    ends, chains = extract_chains(raw)
    index = {int(v): i for i, v in enumerate(ends)}
    m = len(ends)
    pos = raw.nodes[ends] if m else np.zeros((0, 3))
    deg = raw.degree()[ends] if m else np.zeros(0, dtype=np.int64)
    links = [np.zeros((0, 2), dtype=np.int64)]
    if m > 1:
        # cluster junction nodes (degree >= 3) that are close; end nodes stay apart
        junc = np.flatnonzero(deg >= 3)
        if len(junc) > 1:
            links.append(junc[cKDTree(pos[junc]).query_pairs(joint_radius, output_type="ndarray")])
    kept, short = [], []
    for a, b, path in chains:
        ia, ib = index[a], index[b]
        L = polyline_length(path)
        if L < joint_radius and deg[ia] >= 3 and deg[ib] >= 3:
            short.append((ia, ib))  # a short link inside a junction cluster
        else:
            kept.append((ia, ib, path))
    links.append(np.array(short, dtype=np.int64).reshape(-1, 2))
    hub_of = component_labels(m, np.concatenate(links))  # hubs numbered by their lowest end node
    w = np.maximum(raw.node_points[ends].astype(np.float64), 1.0) if m else np.zeros(0)
    H = int(hub_of.max()) + 1 if m else 0
    hw = np.bincount(hub_of, weights=w, minlength=H)
    hp = np.stack([np.bincount(hub_of, weights=w * pos[:, k], minlength=H) for k in range(3)], axis=1) / np.maximum(hw, 1e-12)[:, None] if H else np.zeros((0, 3))
    out = []
    for ia, ib, path in kept:
        ha, hb = int(hub_of[ia]), int(hub_of[ib])
        if ha == hb and polyline_length(path) < 2 * joint_radius:
            continue  # a small loop inside a cluster
        out.append((ha, hb, path))
    return ChainGraph(hub_pos=hp, hub_weight=hw, chains=out)


def remove_spurs(cg: ChainGraph, spur_length: float, min_component_length: float) -> dict:
    """Drop dangling chains shorter than ``spur_length`` (repeatedly) and
    connected parts shorter in total than ``min_component_length``."""
    removed = 0
    lengths = polyline_lengths([p for _, _, p in cg.chains]).tolist()
    alive = [True] * len(cg.chains)
    changed = True
    while changed:
        changed = False
        deg = np.zeros(len(cg.hub_pos), dtype=np.int64)
        for k, (a, b, _) in enumerate(cg.chains):
            if alive[k]:
                deg[a] += 1
                deg[b] += 1
        for k, (a, b, _) in enumerate(cg.chains):
            if not alive[k] or lengths[k] >= spur_length:
                continue
            if (deg[a] == 1 and deg[b] >= 3) or (deg[b] == 1 and deg[a] >= 3):
                alive[k] = False
                removed += 1
                deg[a] -= 1
                deg[b] -= 1
                changed = True
    # small isolated components
    H = len(cg.hub_pos)
    roots = component_labels(H, [(a, b) for k, (a, b, _) in enumerate(cg.chains) if alive[k]])
    comp_len = {}
    for k, (a, _, _) in enumerate(cg.chains):
        if alive[k]:
            comp_len[roots[a]] = comp_len.get(roots[a], 0.0) + lengths[k]
    small = 0
    for k, (a, _, _) in enumerate(cg.chains):
        if alive[k] and comp_len[roots[a]] < min_component_length:
            alive[k] = False
            small += 1
    cg.chains = [c for c, ok in zip(cg.chains, alive) if ok]
    return {"spurs_removed": removed, "noise_chains_removed": small}
