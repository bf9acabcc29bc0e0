"""A straight member drawn in one piece on a UAV scan: a short hole between points the member's line shows on
both sides stays in its member, the pieces of a member no third member meets any more are one member, and a
member drawn twice between one pair of joints (one of them made twice, a few centimetres apart) is one."""

from __future__ import annotations

import numpy as np

from towerskel.core.lattice import Lattice
from towerskel.core.sparse.overlaps import merge_twins
from towerskel.core.sparse.straight import join_straight
from towerskel.core.sparse.unbacked import split_unbacked

TOL = 0.2  # the evidence tolerance of a UAV scan
SPACING = 0.08


def _line(a, b, holes=(), rng=None):
    """Points every SPACING along a -> b (2 cm scatter) but in the stretches ``holes`` ((t0, t1), metres)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    L = float(np.linalg.norm(b - a))
    t = np.arange(0.0, L + 1e-9, SPACING)
    for t0, t1 in holes:
        t = t[(t < t0) | (t > t1)]
    rng = rng or np.random.default_rng(0)
    return a + np.outer(t / L, b - a) + rng.normal(0.0, 0.02, (len(t), 3))


def _lattice(nodes, edges, cls=None):
    return Lattice(nodes=np.array(nodes, float), edges=np.array(edges), edge_class=cls or ["diagonal"] * len(edges),
                   edge_attrs={"origin": np.array(["measured"] * len(edges), dtype=object)})


def test_a_short_hole_the_line_shows_on_both_sides_stays_in_its_member():
    # a 4 m brace whose points leave out 0.8 m about its middle (0.4 m with no point within the tolerance)
    pts = _line((0, 0, 0), (4, 0, 0), holes=[(1.6, 2.4)])
    lat = _lattice([(0, 0, 0), (4, 0, 0)], [(0, 1)])
    cut, rep = split_unbacked(lat, pts, TOL)  # as before: the hole is a member of its own
    assert cut.n_edges == 3 and rep["pieces_unbacked"] == 1
    whole, rep = split_unbacked(lat, pts, TOL, interior_gap=0.6)  # a hole the trace follows the line across
    assert whole.n_edges == 1 and rep["members_split"] == 0
    # a longer hole, and one at the member's end (no line beyond it), are still cut out
    longer = _line((0, 0, 0), (4, 0, 0), holes=[(1.2, 2.6)])
    assert split_unbacked(lat, longer, TOL, interior_gap=0.6)[0].n_edges == 3
    end = _line((0, 0, 0), (4, 0, 0), holes=[(3.2, 4.1)])
    out, rep = split_unbacked(lat, end, TOL, interior_gap=0.6)
    assert out.n_edges == 2 and rep["pieces_unbacked"] == 1


def test_the_pieces_of_a_straight_member_nothing_else_meets_are_one_member():
    # a 4 m chord split at 1 (where a brace landed, since left out), a brace 3 -> 4 meeting it at 2
    pts = np.vstack([_line((0, 0, 0), (6, 0, 0)), _line((4, 0, 0), (4, 0, 2))])
    lat = _lattice([(0, 0, 0), (2.5, 0, 0.01), (4, 0, 0), (6, 0, 0), (4, 0, 2)],
                   [(0, 1), (1, 2), (2, 3), (2, 4)], ["horizontal"] * 3 + ["diagonal"])
    out, joined = join_straight(lat, pts, TOL)
    assert joined == 1 and out.n_edges == 3
    ends = {tuple(sorted(map(tuple, np.round(out.nodes[e], 2)))) for e in out.edges}
    assert ((0.0, 0.0, 0.0), (4.0, 0.0, 0.0)) in ends  # joined through 1; the joint at 2 (three members) stays
    assert np.allclose(out.nodes[out.degree() >= 3], [(4, 0, 0)])
    # the points would split the joined member again (a hole of a metre): left in pieces
    holed = np.vstack([_line((0, 0, 0), (6, 0, 0), holes=[(1.6, 2.4), (2.6, 3.4)]), _line((4, 0, 0), (4, 0, 2))])
    lat2 = _lattice([(0, 0, 0), (2.5, 0, 0.01), (4, 0, 0), (6, 0, 0), (4, 0, 2)],
                    [(0, 1), (1, 2), (2, 3), (2, 4)], ["horizontal"] * 3 + ["diagonal"])
    assert join_straight(lat2, holed, TOL)[1] == 0
    # a bend (10 degrees) or another class at the joint: not one straight member
    bent = _lattice([(0, 0, 0), (2.5, 0, 0), (4, 0, 0.26)], [(0, 1), (1, 2)], ["horizontal"] * 2)
    assert join_straight(bent, pts, TOL)[1] == 0
    other = _lattice([(0, 0, 0), (2.5, 0, 0), (4, 0, 0)], [(0, 1), (1, 2)], ["horizontal", "leg"])
    assert join_straight(other, pts, TOL)[1] == 0


def test_a_member_drawn_twice_between_one_pair_of_joints_is_one():
    # a brace 0 -> 1 and again 0 -> 2, its far joint made twice 3 cm apart; a horizontal 2 -> 3 meets the twin
    lat = _lattice([(0, 0, 0), (2, 0, 2), (2.03, 0, 2.0), (4, 0, 2), (0.25, 0, 0), (2.25, 0, 2)],
                   [(0, 1), (0, 2), (2, 3), (4, 5)], ["diagonal", "diagonal", "horizontal", "diagonal"])
    lat.edge_class[0] = "diagonal"
    out, gone = merge_twins(lat, 0.15)
    assert gone == 1 and out.n_edges == 3
    # the twin joint with more members stays where it was; the horizontal still meets the brace
    assert out.n_nodes == 5 and np.allclose(out.nodes, lat.nodes[[0, 2, 3, 4, 5]])
    deg = out.degree()
    assert deg[1] == 2  # (2.03, 0, 2): the brace and the horizontal
    # the brace 4 -> 5 a quarter of a metre beside it is another member: untouched
    assert any(np.allclose(out.nodes[list(e)], [(0.25, 0, 0), (2.25, 0, 2)]) for e in out.edges)
    # two members between the very same joints: one
    dup = _lattice([(0, 0, 0), (2, 0, 2)], [(0, 1), (1, 0)])
    out, gone = merge_twins(dup, 0.15)
    assert gone == 1 and out.n_edges == 1
