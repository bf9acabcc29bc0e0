"""Members drawn twice from one joint (a brace traced in the free points along a template arm chord from its
joint): the longer cut where the shorter ends, nothing merged, no joint moved, legs left whole."""

from __future__ import annotations

import numpy as np

from towerskel.core.lattice import Lattice
from towerskel.core.sparse.overlaps import cut_overlaps

TOL = 0.12


def _lattice(nodes, edges, cls=None):
    return Lattice(nodes=np.array(nodes, float), edges=np.array(edges), edge_class=cls or ["other"] * len(edges),
                   edge_attrs={"origin": np.array(["measured"] * len(edges), dtype=object)})


def test_a_longer_member_along_a_shorter_one_from_the_same_joint_starts_where_the_shorter_ends():
    # an arm chord 0 -> 1 (4 m), a member 0 -> 2 along it (1.5 m, 4 cm off its axis), a brace 0 -> 3 across
    lat = _lattice([(0, 0, 0), (4, 0, 0), (1.5, 0, 0.04), (1, 0, 1)], [(0, 1), (0, 2), (0, 3)],
                   ["other", "diagonal", "diagonal"])
    out, cut = cut_overlaps(lat, TOL)
    assert cut == 1
    ends = {tuple(sorted(e)) for e in out.edges.tolist()}
    assert ends == {(1, 2), (0, 2), (0, 3)}  # the chord runs on from the shorter's end; the brace untouched
    assert np.allclose(out.nodes, lat.nodes)  # no joint moved
    assert abs(out.edge_lengths().sum() - (4.0 - 1.5 + 1.5 + np.sqrt(2))) < 0.01  # the steel drawn once
    # along a leg nothing is cut: the leg's walk from foot to top stays whole
    lat = _lattice([(0, 0, 0), (0, 0, 4), (0.04, 0, 1.5)], [(0, 1), (0, 2)], ["leg", "diagonal"])
    out, cut = cut_overlaps(lat, TOL)
    assert cut == 0 and out is lat


def test_members_apart_or_between_the_same_joints_are_left():
    # 0 -> 2 is 0.3 m off the leg's axis (another member), 0 -> 1 twice between the same joints: not cut
    lat = _lattice([(0, 0, 0), (0, 0, 4), (0.3, 0, 1.5)], [(0, 1), (0, 2)])
    out, cut = cut_overlaps(lat, TOL)
    assert cut == 0 and out is lat
    lat = _lattice([(0, 0, 0), (0, 0, 4), (0.05, 0, 3.95)], [(0, 1), (0, 2)])
    out, cut = cut_overlaps(lat, TOL)
    assert cut == 0
