"""Members the points show that were missed on real UAV towers: a lattice's lowest face taken for the ground
(and dropped with it), braces whose last points stop short of, or a little aside of, the chord or leg they meet,
and braces of an upper leg outside the lower body's width taken for insulator strings.

Small hand-built lattices scanned as a UAV scan samples members: a point every 7-8 cm along each member, 1.5 cm
noise (real UAV scans of lattice towers: 7-9 cm)."""

from __future__ import annotations

import numpy as np
from scanned_members import covered, scan_members

from towerskel.core.lattice import Lattice
from towerskel.core.sparse.frame import covers_surface, find_ground
from towerskel.core.sparse.free_lines import trace_free_braces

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


def test_a_brace_stopping_aside_of_the_chord_it_meets_lands_on_it():
    rng = np.random.default_rng(7)
    tol = 0.15
    # a face's two chords along x, drawn where their points are (the points themselves explained by them)
    chords = [((-3, 0, 0), (9, 0, 0)), ((-3, 0, 3), (9, 0, 3))]
    lat = Lattice(nodes=np.array([c for s in chords for c in s], float), edges=np.array([(0, 1), (2, 3)]),
                  edge_class=["horizontal", "horizontal"],
                  edge_attrs={"origin": np.array(["measured"] * 2, dtype=object)})
    # a 25-degree web diagonal from the upper chord down; its points stop 0.28 m above the lower chord (the
    # ray along it meets the chord 0.66 m on, beyond the trace's gap of 0.6 m: the scan lost its last metre)
    a = np.radians(25.0)
    d = np.array([np.cos(a), 0, -np.sin(a)])
    top = np.array([0.0, 0, 3.0])
    last = top + d * (3.0 - 0.28) / np.sin(a)
    pts = np.r_[scan_members(chords, SPACING, rng, noise=0.015), scan_members([(top, last)], SPACING, rng, 0.015)]
    out, report = trace_free_braces(lat, pts, tol, SPACING)
    assert report["members_found"] == 1
    deg = np.bincount(out.edges.ravel(), minlength=out.n_nodes)
    low = int(np.argmin(np.linalg.norm(out.nodes - (top + d * 3.0 / np.sin(a)), axis=1)))
    assert abs(out.nodes[low, 2]) < 0.02 and deg[low] == 3  # a new joint on the lower chord, not a free end
    assert np.linalg.norm(out.nodes[low] - (top + d * 3.0 / np.sin(a))) < tol  # where the brace's line meets it
    assert covered(out, top, last) > 0.95
    # a line running along a chord, 0.25 m beside it, is not met so (no duplicate of the chord)
    along = scan_members([((-1, 0, 0.25), (2, 0, 0.25))], SPACING, rng, noise=0.01)
    out, report = trace_free_braces(lat, np.r_[scan_members(chords, SPACING, rng, 0.015), along], tol, SPACING)
    assert report["members_found"] == 0 and out.n_edges == lat.n_edges


def test_a_string_hangs_free_at_its_lower_end_a_brace_lost_upwards_is_steel():
    from towerskel.core.sparse.wire_members import wire_mask

    legs = [[-1, -1], [1, -1], [1, 1], [-1, 1]]
    nodes = [[x, y, 0.0] for x, y in legs] + [[x, y, 20.0] for x, y in legs]
    edges, cls = [[k, k + 4] for k in range(4)], ["leg"] * 4
    # an arm along u at the top out to u = 8; a member of an upper leg spreading out beyond the body's width
    nodes += [[1, 0, 20], [5, 0, 20], [7, 0, 20], [8, 0, 20], [1, 0, 10], [3, 0, 15]]
    arm, up = [8, 9, 10, 11], [12, 13, 9]
    edges += [[5, 8]] + [[arm[i], arm[i + 1]] for i in range(3)] + [[up[0], up[1]], [up[1], up[2]]]
    cls += ["horizontal"] * 4 + ["other"] * 2
    nodes += [[7, 0, 16], [3.5, 0, 18]]
    edges += [[10, 14], [13, 15]]  # an insulator string hanging from the arm; a brace from the leg, lost upwards
    cls += ["other", "other"]
    lat = Lattice(np.array(nodes, float), np.array(edges), edge_class=cls)
    mask = wire_mask(lat, 0.0, lat)
    assert mask[-2] and not mask[-1] and mask.sum() == 1

    # the same string with its top lost, hanging apart from the body with a second one (a V): wires, both
    nodes2 = nodes + [[6.5, 0, 19.5], [7.5, 0, 19.5]]
    lat2 = Lattice(np.array(nodes2, float), np.array(edges + [[14, 16], [14, 17]]), edge_class=cls + ["other"] * 2)
    lat2 = lat2.select_edges(np.array([k != len(edges) - 2 for k in range(len(edges) + 2)]))  # no string to the arm
    mask = wire_mask(lat2, 0.0, lat2)
    assert mask[-2:].all() and not mask[-3]


def test_a_v_strings_two_legs_meeting_at_a_conductor_stub_are_wires():
    from towerskel.core.sparse.wire_members import wire_mask

    legs = [[-1, -1], [1, -1], [1, 1], [-1, 1]]
    nodes = [[x, y, 0.0] for x, y in legs] + [[x, y, 20.0] for x, y in legs]
    nodes += [[1, 0, 20], [5, 0, 20], [7, 0, 20], [6, 0, 16.5], [6, 1.2, 16.5]]
    edges = [[k, k + 4] for k in range(4)] + [[5, 8], [8, 9], [9, 10], [9, 11], [10, 11], [11, 12]]
    cls = ["leg"] * 4 + ["horizontal"] * 3 + ["other"] * 3  # an arm; a V string hanging from it, a stub at its foot
    lat = Lattice(np.array(nodes, float), np.array(edges), edge_class=cls)
    assert wire_mask(lat, 0.0, lat).tolist() == [False] * 7 + [True] * 3
