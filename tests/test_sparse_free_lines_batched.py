"""The free braces' search with its seeds grown several at a time ahead of their turn finds what growing them
one at a time finds: the same lattice to the last bit, whatever the batch.

A hand-built face of a pylon (two legs traced whole, no joints between) scanned as a UAV scan samples members,
its braces in the points no member explains: an X between the legs, a K-brace's two halves meeting at its
apex, and a brace meeting another the search finds first (it lands on that one's
member, which only the lattice as rebuilt after the first find holds)."""

from __future__ import annotations

import numpy as np
from scanned_members import scan_members

from towerskel.core.clean import trace
from towerskel.core.lattice import Lattice
from towerskel.core.sparse import free_lines

TOL = 0.12
SPACING = 0.15


def _face(seed):
    rng = np.random.default_rng(seed)
    legs = [((-1, 0, 0), (-1, 0, 8)), ((1, 0, 0), (1, 0, 8)), ((-1, 0, 0), (1, 0, 0)), ((-1, 0, 8), (1, 0, 8))]
    lat = Lattice(nodes=np.array([(-1, 0, 0), (1, 0, 0), (-1, 0, 8), (1, 0, 8)], float),
                  edges=np.array([(0, 2), (1, 3), (0, 1), (2, 3)]), edge_class=["leg", "leg", "horizontal", "horizontal"],
                  edge_attrs={"origin": np.array(["measured"] * 4, dtype=object)})
    braces = [((-1, 0, 0.6), (1, 0, 2.6)), ((1, 0, 0.6), (-1, 0, 2.6)),  # an X
              ((-1, 0, 3.2), (0, 0, 5.0)), ((1, 0, 3.2), (0, 0, 5.0)),  # a K's two halves, meeting at its apex
              ((-1, 0, 5.6), (1, 0, 7.6)), ((0, 0, 6.6), (1, 0, 5.4))]  # a brace meeting the brace beside it
    pts = np.r_[scan_members(legs, SPACING, rng), scan_members(braces, 0.2, rng), rng.uniform([-1, -0.1, 0], [1, 0.1, 8], size=(12, 3))]
    return lat, pts


def _one_at_a_time(xyz, tree, C, D, tol, gap, iterations=3):
    return [trace.grow_line(xyz, tree, c.copy(), d, tol, gap, iterations=iterations) for c, d in zip(C, D)]


def _same(a, b):
    return (a.nodes.tobytes() == b.nodes.tobytes() and np.array_equal(a.edges, b.edges)
            and a.edge_class == b.edge_class and list(a.edge_attrs["origin"]) == list(b.edge_attrs["origin"]))


def test_free_braces_found_in_batches_are_those_found_one_seed_at_a_time(monkeypatch):
    for seed in (31, 32, 33):
        lat, pts = _face(seed)
        batched, report = free_lines.trace_free_braces(lat, pts, TOL, SPACING)
        with monkeypatch.context() as m:  # one seed at a time, each grown alone by grow_line at its turn
            m.setattr(trace, "FIRST_BATCH", 1)
            m.setattr(trace, "MAX_BATCH", 1)
            m.setattr(trace, "grow_lines", _one_at_a_time)
            alone, report_alone = free_lines.trace_free_braces(lat, pts, TOL, SPACING)
        assert _same(batched, alone) and report == report_alone
        for first, most in ((2, 5), (64, 64)):
            with monkeypatch.context() as m:
                m.setattr(trace, "FIRST_BATCH", first)
                m.setattr(trace, "MAX_BATCH", most)
                other, report_other = free_lines.trace_free_braces(lat, pts, TOL, SPACING)
            assert _same(batched, other) and report == report_other
        assert report["members_found"] >= 4  # braces were found, not nothing
        # the brace meeting the one beside it lands on it: a joint of three members there
        k = int(np.argmin(np.linalg.norm(batched.nodes - [0, 0, 6.6], axis=1)))
        assert np.linalg.norm(batched.nodes[k] - [0, 0, 6.6]) < 0.15 and np.bincount(batched.edges.ravel())[k] == 3
