"""Braces the lattice holds no joints for: traced in the points no member explains and carried to the
lattice at both ends (a new joint on the leg where it meets it), and a member's free end carried on along its
line to the joint it heads for.

Small hand-built faces of a pylon, scanned as a UAV scan samples members: a point every 0.15-0.4 m along
each member, 2 cm noise."""

from __future__ import annotations

import numpy as np
from scanned_members import covered, scan_members

from towerskel.core.lattice import Lattice
from towerskel.core.sparse import member_true
from towerskel.core.sparse.backed import extend_ends, find_braces
from towerskel.core.sparse.free_lines import trace_free_braces

TOL = 0.12  # the trace's tolerance on such a scan (3 x the scatter)
SPACING = 0.15


def _points(segments, step, rng, noise=0.02):
    return scan_members(segments, step, rng, noise)


def _lattice(nodes, edges, cls):
    return Lattice(nodes=np.array(nodes, float), edges=np.array(edges), edge_class=list(cls),
                   edge_attrs={"origin": np.array(["measured"] * len(edges), dtype=object)})


def _legs_only():
    """A face in the plane y = 0: two legs traced whole from z = 0 to 4 (no joint between), horizontals at
    0 and 4."""
    nodes = [(-1, 0, 0), (1, 0, 0), (-1, 0, 4), (1, 0, 4)]
    edges = [(0, 2), (1, 3), (0, 1), (2, 3)]
    return _lattice(nodes, edges, ["leg", "leg", "horizontal", "horizontal"])


FRAME = [((-1, 0, 0), (-1, 0, 4)), ((1, 0, 0), (1, 0, 4)), ((-1, 0, 0), (1, 0, 0)), ((-1, 0, 4), (1, 0, 4))]


def test_a_brace_meeting_the_legs_between_their_joints_is_traced_with_joints_on_the_legs():
    rng = np.random.default_rng(21)
    lat = _legs_only()
    brace = ((-1, 0, 1), (1, 0, 3))  # a 2.8 m diagonal between the legs' joints the lattice lacks
    pts = np.r_[_points(FRAME, SPACING, rng), _points([brace], 0.35, rng)]  # the brace in 8 points
    same, found = find_braces(lat, pts, TOL, SPACING)
    assert found["members_found"] == 0  # no pair of joints holds it: the search between joints cannot
    out, report = trace_free_braces(lat, pts, TOL, SPACING)
    assert report["members_found"] == 1
    assert covered(out, *brace) > 0.95
    for end in brace:  # the legs split at a new joint where the brace meets them
        k = int(np.argmin(np.linalg.norm(out.nodes - np.asarray(end, float), axis=1)))
        assert np.linalg.norm(out.nodes[k] - end) < 0.1 and np.bincount(out.edges.ravel())[k] == 3
    assert list(out.edge_attrs["origin"]).count("measured") == out.n_edges
    assert abs(out.edge_lengths().sum() - lat.edge_lengths().sum() - 2 * np.sqrt(2)) < 0.1  # legs kept whole


def test_an_x_of_braces_between_the_legs_is_traced_with_its_crossing_joint():
    rng = np.random.default_rng(23)
    lat = _legs_only()
    x = [((-1, 0, 0.5), (1, 0, 3.5)), ((1, 0, 0.5), (-1, 0, 3.5))]
    pts = np.r_[_points(FRAME, SPACING, rng), _points(x, 0.35, rng)]
    out, report = trace_free_braces(lat, pts, TOL, SPACING)
    assert report["members_found"] == 2 and report["crossings"] == 1
    centre = int(np.argmin(np.linalg.norm(out.nodes - [0, 0, 2], axis=1)))
    assert np.linalg.norm(out.nodes[centre] - [0, 0, 2]) < 0.1 and np.bincount(out.edges.ravel())[centre] == 4
    assert all(covered(out, *b) > 0.95 for b in x)


def test_no_brace_is_traced_in_a_few_stray_points_or_a_line_that_meets_nothing():
    rng = np.random.default_rng(25)
    lat = _legs_only()
    stray = np.c_[rng.uniform(-0.9, 0.9, 15), rng.normal(0, 0.03, 15), rng.uniform(0.2, 3.8, 15)]  # no member's
    loose = _points([((-0.2, 0.0, 1.5), (0.4, 0.0, 2.5))], 0.15, rng)  # a line of points ending in the air
    out, report = trace_free_braces(lat, np.r_[_points(FRAME, SPACING, rng), stray, loose], TOL, SPACING)
    assert report["members_found"] == 0 and out.n_edges == lat.n_edges
    # a line of points stopping short of both legs by less than the trace's gap is a brace
    reaching = _points([((-0.7, 0.0, 0.8), (0.7, 0.0, 3.0))], 0.15, rng)
    out, report = trace_free_braces(lat, np.r_[_points(FRAME, SPACING, rng), reaching], TOL, SPACING)
    assert report["members_found"] == 1


def test_a_free_end_is_carried_on_to_the_joint_it_heads_for():
    # a diagonal traced from the crossing down to mid-brace (its lower points 1.2 m apart: not traced);
    # its own line runs on to the foot joint
    nodes = [(-1, 0, 0), (1, 0, 0), (-1, 0, 4), (1, 0, 4), (0, 0, 2), (-0.55, 0, 0.9)]
    lat = _lattice(nodes, [(0, 2), (1, 3), (0, 1), (2, 3), (4, 5), (4, 3)],
                   ["leg", "leg", "horizontal", "horizontal", "diagonal", "diagonal"])
    rng = np.random.default_rng(27)
    pts = _points(FRAME + [((0, 0, 2), (-0.55, 0, 0.9)), ((0, 0, 2), (1, 0, 4))], SPACING, rng)
    out, report = extend_ends(lat, pts, TOL, SPACING)
    assert report["ends_extended"] == 1
    assert covered(out, (-1, 0, 0), (0, 0, 2)) > 0.95  # the whole diagonal, foot to crossing
    assert np.bincount(out.edges.ravel()).min() >= 2  # no free end left
    assert out.n_nodes == lat.n_nodes - 1  # the mid-brace end is no joint any more


def test_a_free_end_heading_for_nothing_stays():
    # a short member from the face's middle pointing up and right into the open face: within its own length
    # along its line there is no joint and no member
    nodes = [(-1, 0, 0), (1, 0, 0), (-1, 0, 4), (1, 0, 4), (0, 0, 2), (0.2, 0, 2.3)]
    lat = _lattice(nodes, [(0, 2), (1, 3), (0, 1), (2, 3), (0, 4), (4, 5)],
                   ["leg", "leg", "horizontal", "horizontal", "diagonal", "other"])
    out, report = extend_ends(lat, np.zeros((0, 3)), TOL, SPACING)
    assert report["ends_extended"] == 0 and out.n_edges == lat.n_edges


def test_member_true_finds_the_brace_the_legs_hold_no_joints_for():
    rng = np.random.default_rng(29)
    lat = _legs_only()
    brace = ((-1, 0, 1), (1, 0, 3))
    pts = np.r_[_points(FRAME, SPACING, rng), _points([brace], 0.35, rng)]
    out = member_true(lat, pts, TOL, SPACING)
    assert covered(out, *brace) > 0.95
    assert out.meta["member_true"]["free_braces"]["members_found"] == 1
