"""Points along hand-built members as a laser scan samples them (the sparse-pylon tests share it): one point
every ``step`` metres along each member, with Gaussian noise of ``noise`` metres."""

from __future__ import annotations

import numpy as np

from towerskel.core.sparse.support import sample_segments


def scan_members(segments, step, rng, noise=0.02) -> np.ndarray:
    """Points along ``segments`` (pairs of end points) every ``step`` m, scattered by ``noise`` m."""
    A = np.array([s[0] for s in segments], dtype=float)
    B = np.array([s[1] for s in segments], dtype=float)
    p, _ = sample_segments(A, B, step)
    return p + rng.normal(0.0, noise, p.shape)


def covered(lat, a, b, tol=0.1) -> float:
    """The share of the segment a -> b within ``tol`` of the lattice ``lat``'s members."""
    s, _ = sample_segments(np.array([a], float), np.array([b], float), 0.02)
    m, _ = sample_segments(lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]], 0.01)
    d = np.min(np.linalg.norm(s[:, None, :] - m[None, :, :], axis=2), axis=1)
    return float((d <= tol).mean())


def box_tower_frame(diagonals: bool = True) -> tuple[np.ndarray, list, list]:
    """A 2 x 2 x 6 m tower's members (the evidence tests share it): nodes at the corners of levels 0, 3 and
    6 m (node ``4 * level + corner``), four legs of two members each (edges 0-7), the four horizontals of each
    level (edges 8-19) and, with ``diagonals``, one diagonal per face in the lower panel (edges 20-23):
    (nodes (12, 3), edges, classes)."""
    nodes, edges, cls = [], [], []
    for z in (0.0, 3.0, 6.0):
        for x, y in ((0, 0), (2, 0), (2, 2), (0, 2)):
            nodes.append([x, y, z])
    for leg in range(4):
        for lev in range(2):
            edges.append((lev * 4 + leg, (lev + 1) * 4 + leg)); cls.append("leg")
    for lev in range(3):
        for f in range(4):
            edges.append((lev * 4 + f, lev * 4 + (f + 1) % 4)); cls.append("horizontal")
    if diagonals:
        for f in range(4):
            edges.append((f, 4 + (f + 1) % 4)); cls.append("diagonal")
    return np.array(nodes, float), edges, cls
