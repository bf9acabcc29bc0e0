"""Wires drawn as members (towerskel.core.sparse.wire_members) on a lattice that is no pylon: a crane's jib is
no conductor, and without a conductor nothing is a wire."""

from __future__ import annotations

import numpy as np

from towerskel.core.lattice import Lattice
from towerskel.core.sparse.wire_members import wire_mask


def _crane(extra_nodes=(), extra_edges=(), extra_classes=()):
    """A 20 m mast (legs at +-1 m) with a jib truss along y at 16-18 m out to y = 12 (top and bottom chords,
    verticals and diagonals every 2 m), a hook cable hanging free from the jib's tip, a stub ending in the air."""
    nodes = [[-1, -1, 0], [-1, -1, 20], [1, -1, 0], [1, -1, 20], [1, 1, 0], [1, 1, 20], [-1, 1, 0], [-1, 1, 20]]
    edges, cls = [[0, 1], [2, 3], [4, 5], [6, 7]], ["leg"] * 4
    ys = np.arange(1.0, 12.1, 2.0)
    top = [len(nodes) + i for i in range(len(ys))]
    nodes += [[0, y, 18] for y in ys]
    bot = [len(nodes) + i for i in range(len(ys))]
    nodes += [[0, y, 16] for y in ys]
    for i in range(len(ys) - 1):
        edges += [[top[i], top[i + 1]], [bot[i], bot[i + 1]], [bot[i], top[i + 1]]]
        cls += ["horizontal", "horizontal", "diagonal"]
    for i in range(len(ys)):
        edges.append([bot[i], top[i]])
        cls.append("other")
    hook = len(nodes)
    nodes += [[0, 12, 10], [0, 12.2, 19.5]]  # the hook cable down from the tip, a stub up from it
    edges += [[top[-1], hook], [top[-1], hook + 1]]
    cls += ["other", "other"]
    base = len(nodes)
    nodes += [list(p) for p in extra_nodes]
    edges += [[a + base, b + base] for a, b in extra_edges]  # extra_edges: indices into extra_nodes
    cls += list(extra_classes)
    return Lattice(np.array(nodes, float), np.array(edges), edge_class=cls)


def test_a_cranes_jib_and_its_free_ends_are_no_wires():
    lat = _crane()
    assert not wire_mask(lat, 0.0).any()  # the jib's chords run along y beyond the mast, level: no conductor


def test_a_conductor_leaving_the_structure_makes_wires():
    # a conductor from the mast along y, out of the scan: 5 m, falling, its far end free
    lat = _crane(extra_nodes=[[0, -1, 15], [0, -1 - 5, 14.6]], extra_edges=[[0, 1]],
                 extra_classes=["other"])
    mask = wire_mask(lat, 0.0)
    assert mask[-1] and mask.sum() == 1
    rising = _crane(extra_nodes=[[0, -1, 15], [0, -1 - 5, 16.5]], extra_edges=[[0, 1]],
                    extra_classes=["other"])
    assert not wire_mask(rising, 0.0).any()  # rises away from the structure: no sagging wire

