"""Members the points show that were missed on real UAV towers: a lattice's lowest face taken for the ground
(and dropped with it).

Small hand-built lattices scanned as a UAV scan samples members: a point every 7-8 cm along each member, 1.5 cm
noise (real UAV scans of lattice towers: 7-9 cm)."""

from __future__ import annotations

import numpy as np
from scanned_members import scan_members

from towerskel.core.sparse.frame import covers_surface, find_ground

SPACING = 0.07


def _girder_under_a_column():
    """A 20 m x 4 m lattice girder's bottom face at z = 0 (two chords, X braces every 2 m) under a 4 x 4 m
    column 12 m tall (four legs, X braces): the cloud's lowest metre spreads over five times the column's plan."""
    segs = [((0, 0, 0), (0, 20, 0)), ((4, 0, 0), (4, 20, 0))]
    for y in range(0, 20, 2):
        segs += [((0, y, 0), (4, y + 2, 0)), ((4, y, 0), (0, y + 2, 0)), ((0, y, 0), (4, y, 0))]
    corners = [(0, 8), (4, 8), (4, 12), (0, 12)]
    for x, y in corners:
        segs.append(((x, y, 0.0), (x, y, 12.0)))
    for k in range(4):
        (x0, y0), (x1, y1) = corners[k], corners[(k + 1) % 4]
        for z in range(0, 12, 3):
            segs += [((x0, y0, z), (x1, y1, z + 3)), ((x1, y1, z), (x0, y0, z + 3))]
    return segs


def test_a_lattice_face_on_the_clouds_floor_is_steel_not_ground():
    rng = np.random.default_rng(3)
    pts = scan_members(_girder_under_a_column(), SPACING, rng, noise=0.015)
    coef, on = find_ground(pts, 0.3)
    assert coef is None and not on.any()  # the face's chords and braces fill lines of cells, no surface
    # the same structure standing on ground scanned as densely: the ground is found and only it is dropped
    ground = np.c_[rng.uniform(-10, 14, (60000, 2)), rng.normal(-0.5, 0.02, 60000)]
    both = np.r_[pts + [0, 0, 0.6], ground]
    coef, on = find_ground(both, 0.3)
    assert coef is not None and abs(coef[0] + 0.5) < 0.1
    assert on[len(pts):].mean() > 0.99 and on[:len(pts)].mean() < 0.01


def test_covers_surface_tells_a_sparse_ground_from_lines_at_any_spacing():
    rng = np.random.default_rng(5)
    for step in (0.07, 0.4):  # a UAV scan's and an airborne scan's spacing
        ground = rng.uniform(0, 30, (int(900 / step ** 2), 2))
        assert covers_surface(ground)
        lines = scan_members([((0, y, 0), (30, y + 5, 0)) for y in range(0, 30, 3)], step, rng, noise=0.01)[:, :2]
        assert not covers_surface(lines)
