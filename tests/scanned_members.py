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
