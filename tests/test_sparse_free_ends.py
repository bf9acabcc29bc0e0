"""Braces the points show plainly that reach the lattice at one end only (a cross-arm's web diagonal whose chord
the fitted frame draws off its points, a K-brace meeting a brace the lattice does not hold): traced with one
free end; and the framed lattice of a UAV scan gets the braces traced in its free points as the traced one
does.

Small hand-built faces scanned as a UAV scan samples members: a point every 8 cm along each member, 1.5 cm
noise (real UAV scans of lattice towers: 7-9 cm)."""

from __future__ import annotations

import numpy as np
from scanned_members import covered, scan_members

from towerskel.core.lattice import Lattice
from towerskel.core.sparse.backed import find_braces
from towerskel.core.sparse.framed import braces_shown
from towerskel.core.sparse.free_lines import trace_free_braces

TOL = 0.12  # the trace's tolerance on such a scan
SPACING = 0.08

FRAME = [((-1, 0, 0), (-1, 0, 4)), ((1, 0, 0), (1, 0, 4)), ((-1, 0, 0), (1, 0, 0)), ((-1, 0, 4), (1, 0, 4))]


def _points(segments, rng, step=SPACING):
    return scan_members(segments, step, rng, noise=0.015)


def _legs_only():
    """A face in the plane y = 0: two legs traced whole from z = 0 to 4 (no joint between), horizontals at both
    ends."""
    nodes = [(-1, 0, 0), (1, 0, 0), (-1, 0, 4), (1, 0, 4)]
    return Lattice(nodes=np.array(nodes, float), edges=np.array([(0, 2), (1, 3), (0, 1), (2, 3)]),
                   edge_class=["leg", "leg", "horizontal", "horizontal"],
                   edge_attrs={"origin": np.array(["measured"] * 4, dtype=object)})


def test_a_brace_seen_plainly_that_meets_nothing_the_lattice_holds_at_its_upper_end_is_traced_with_a_free_end():
    rng = np.random.default_rng(41)
    lat = _legs_only()
    # a 1.7 m diagonal from the left leg up into the face, where it meets a brace the scan does not show (its
    # line runs on 1.1 m to the right leg: beyond the trace's gap)
    brace = ((-1, 0, 1), (0.2, 0, 2.2))
    pts = np.r_[_points(FRAME, rng), _points([brace], rng)]  # the brace in 21 points
    out, report = trace_free_braces(lat, pts, TOL, SPACING)
    assert report["members_found"] == 1
    assert covered(out, (-1, 0, 1), (0.1, 0, 2.1)) > 0.95
    deg = np.bincount(out.edges.ravel(), minlength=out.n_nodes)
    foot = int(np.argmin(np.linalg.norm(out.nodes - [-1, 0, 1], axis=1)))
    assert np.linalg.norm(out.nodes[foot] - [-1, 0, 1]) < 0.1 and deg[foot] == 3  # a new joint on the leg
    top = int(np.argmin(np.linalg.norm(out.nodes - [0.2, 0, 2.2], axis=1)))
    assert np.linalg.norm(out.nodes[top] - [0.2, 0, 2.2]) < 0.15 and deg[top] == 1  # its free end: the last point
    assert abs(out.edge_lengths().sum() - lat.edge_lengths().sum() - np.hypot(1.2, 1.2)) < 0.15  # legs whole


def test_a_line_meeting_the_lattice_at_neither_end_or_short_with_one_free_end_is_not_traced():
    rng = np.random.default_rng(43)
    lat = _legs_only()
    floating = ((-0.5, 0, 1.2), (0.5, 0, 2.8))  # 1.9 m, plainly seen, reaching neither leg nor horizontal
    out, report = trace_free_braces(lat, np.r_[_points(FRAME, rng), _points([floating], rng)], TOL, SPACING)
    assert report["members_found"] == 0 and out.n_edges == lat.n_edges
    short = ((-1, 0, 1), (-0.45, 0, 1.55))  # 0.78 m from the leg into the air: under twice the shortest member
    pts = np.r_[_points(FRAME, rng), _points([short], rng)]  # in 10 points
    out, report = trace_free_braces(lat, pts, TOL, SPACING)
    assert report["members_found"] == 0 and out.n_edges == lat.n_edges


def test_the_framed_lattice_of_a_uav_scan_gets_a_brace_meeting_its_legs_between_their_joints():
    rng = np.random.default_rng(45)
    lat = _legs_only()  # the fitted frame's legs: no joint where the brace meets them
    brace = ((-1, 0, 0.8), (1, 0, 2.9))
    pts = np.r_[_points(FRAME, rng), _points([brace], rng, step=0.3)]  # the brace in 10 points
    same, found = find_braces(lat, pts, TOL, SPACING)
    assert found["members_found"] == 0  # no pair of its joints holds it
    out = braces_shown(lat, pts, TOL, SPACING, sampled_along=True)
    assert out.meta["braces_shown"]["free_braces"]["members_found"] == 1
    assert covered(out, *brace) > 0.95
    assert np.abs(out.nodes[:4] - lat.nodes).max() < TOL  # the frame's joints stay on their members' points
    # a scan that does not sample its members along their length (airborne): the joints and the search as before
    out = braces_shown(lat, pts, TOL, SPACING)
    assert "free_braces" not in out.meta["braces_shown"] and np.allclose(out.nodes[:4], lat.nodes)
    assert out.n_edges == lat.n_edges
