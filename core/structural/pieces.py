"""The pieces of a lattice that the rest holds at one node alone (a dangling chain, a cross-arm or a top joined by
one joint): the graph search that :mod:`.mechanisms` names them by and :mod:`.model` holds their hinges with."""

from __future__ import annotations

import numpy as np


def hanging_pieces(n: int, elements: np.ndarray, supports,
                   min_members: int = 2) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(hinge node, piece's nodes, piece's elements) of every piece a supported part holds at one node alone: the
    nodes that removing the hinge cuts off from every support (a depth-first search for cut nodes from a support),
    the largest such pieces only (a piece inside another hanging piece is part of it), pieces of fewer than
    ``min_members`` elements left out (by default those of one: a free end, said as one).  Parts no support
    holds are not searched (they are ``unconnected``)."""
    el = np.asarray(elements, dtype=np.int64).reshape(-1, 2)
    if n == 0 or not len(el):
        return []
    order = np.argsort(np.concatenate([el[:, 0], el[:, 1]]), kind="stable")
    nbr = np.concatenate([el[:, 1], el[:, 0]])[order]
    start = np.searchsorted(np.concatenate([el[:, 0], el[:, 1]])[order], np.arange(n + 1))
    is_support = np.zeros(n, dtype=bool)
    is_support[np.asarray(supports, dtype=np.int64)] = True
    disc = -np.ones(n, dtype=np.int64)
    low = np.zeros(n, dtype=np.int64)
    size = np.ones(n, dtype=np.int64)  # nodes in the search subtree
    feet = is_support.astype(np.int64)  # supports in the search subtree
    by_disc = []
    cuts = []  # (hinge, first node of the cut-off subtree)
    for root in np.flatnonzero(is_support):
        if disc[root] >= 0:
            continue
        disc[root] = low[root] = len(by_disc)
        by_disc.append(root)
        stack = [(int(root), -1, int(start[root]))]
        while stack:
            v, parent, j = stack[-1]
            if j < start[v + 1]:
                stack[-1] = (v, parent, j + 1)
                u = int(nbr[j])
                if disc[u] < 0:
                    disc[u] = low[u] = len(by_disc)
                    by_disc.append(u)
                    stack.append((u, v, int(start[u])))
                elif u != parent:
                    low[v] = min(low[v], disc[u])
                continue
            stack.pop()
            if parent >= 0:
                low[parent] = min(low[parent], low[v])
                size[parent] += size[v]
                feet[parent] += feet[v]
                if low[v] >= disc[parent] and feet[v] == 0:
                    cuts.append((parent, v))
    by_disc = np.array(by_disc, dtype=np.int64)
    cuts.sort(key=lambda c: (disc[c[1]], -size[c[1]]))
    out, reach = [], -1
    for hinge, first in cuts:  # in search order: a subtree inside the last one kept is part of it
        lo = int(disc[first])
        if lo < reach:
            continue
        reach = lo + int(size[first])
        piece = by_disc[lo:reach]
        inside = np.zeros(n, dtype=bool)
        inside[piece] = True
        members = np.flatnonzero(inside[el].any(axis=1))
        if len(members) >= min_members:
            out.append((int(hinge), np.sort(piece), members))
    return out
