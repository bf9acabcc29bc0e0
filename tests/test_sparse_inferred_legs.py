"""Unbacked members left out on a UAV scan (core/sparse/inferred.py) must not cut a pylon's legs: a leg the
scan loses for a stretch of the body is kept continuous there (inferred), joint by joint and through a bend,
while a leg carried on past the points' last show of it and a brace through a shadow are still left out."""

import numpy as np

from towerskel.core.lattice import Lattice
from towerskel.core.sparse import STRAY_SHARE
from towerskel.core.sparse.inferred import needed_inferred
from towerskel.core.sparse.targets import leg_walks

SPACING = 0.08
TOL = 0.2


def _line(a, b, rng, noise=0.01):
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(2, int(np.linalg.norm(b - a) / SPACING))
    t = np.linspace(0, 1, n)[:, None]
    return a + t * (b - a) + rng.normal(0, noise, (n, 3))


def _leg_nodes(x):
    """A leg's joints at x: vertical from the foot to 8 m, then bending inwards (12 deg) up to 12 m."""
    low = [[x, 0.0, float(z)] for z in range(9)]
    lean = 0.85 * (1 if x < 2 else -1)
    return low + [[x + lean * (z - 8) / 4, 0.0, float(z)] for z in (9, 10, 11, 12)]


def _points(rng, shadow=(3.2, 6.8), right_top=12.0):
    """Points along the two legs (the left one seen up to 12 m, the right one up to ``right_top``), a horizontal
    between their feet and a brace between them, none seen within the ``shadow``'s heights."""
    parts = []
    for x, top in ((0.0, 12.0), (4.0, right_top)):
        nodes = np.array(_leg_nodes(x))
        for a, b in zip(nodes[:-1], nodes[1:]):
            if b[2] <= top + 1e-9:
                parts.append(_line(a, b, rng))
    pts = np.vstack(parts + [_line([0, 0, 1], [4, 0, 1], rng), _line([0, 0, 4], [4, 0, 8], rng)])
    in_shadow = (pts[:, 0] < 2.1) & (pts[:, 2] > shadow[0]) & (pts[:, 2] < shadow[1])  # the left leg's and the brace's
    return pts[~in_shadow]


def _lattice():
    """The two legs (class leg, a member between each two joints 1 m apart), a horizontal between them at 1 m
    and a brace (class diagonal) from the left leg at 4 m to the right one at 8 m, split at its middle."""
    left, right = _leg_nodes(0.0), _leg_nodes(4.0)
    nodes = left + right + [[2.0, 0.0, 6.0]]
    n = len(left)
    edges = [[i, i + 1] for i in range(n - 1)] + [[n + i, n + i + 1] for i in range(n - 1)]
    cls = ["leg"] * len(edges)
    edges += [[1, n + 1], [4, 2 * n], [2 * n, n + 8]]
    cls += ["horizontal", "diagonal", "diagonal"]
    return Lattice(nodes=np.array(nodes), edges=np.array(edges), edge_class=cls)


def _split_in_shadow(lat, z0, z1):
    """``lat`` with the left leg's members cut where the shadow (z0, z1) starts and ends (as
    :func:`towerskel.core.sparse.unbacked.split_unbacked` cuts a member where the points stop)."""
    nodes, edges, cls = lat.nodes.tolist(), [], []
    for (a, b), c in zip(lat.edges.tolist(), lat.edge_class):
        za, zb = lat.nodes[a, 2], lat.nodes[b, 2]
        cuts = [z for z in (z0, z1) if c == "leg" and lat.nodes[a, 0] < 2 and za < z < zb]
        chain = [a]
        for z in cuts:
            nodes.append([lat.nodes[a, 0], 0.0, z])
            chain.append(len(nodes) - 1)
        chain.append(b)
        for p, q in zip(chain[:-1], chain[1:]):
            edges.append([p, q])
            cls.append(c)
    return Lattice(nodes=np.array(nodes), edges=np.array(edges), edge_class=cls)


def _walks(lat):
    return sorted(leg_walks(lat), reverse=True)


def test_a_leg_unseen_over_several_joints_stays_continuous_through_the_shadow():
    rng = np.random.default_rng(11)
    pts = _points(rng)
    lat = _split_in_shadow(_lattice(), 3.2, 6.8)
    out, report = needed_inferred(lat, pts, TOL, STRAY_SHARE)
    # the left leg unseen for 3.6 m over four members, joint to joint: no member of it has members the points
    # back at both ends, as the line-gap rule asks -- the leg's walk does
    assert report["kept_leg_gaps"] == 4
    assert np.allclose(_walks(out), [12.0, 12.0])
    # the brace through the same shadow is no leg: its unseen half is left out
    assert not any(np.allclose(sorted(out.nodes[e, 2]), [4.0, 6.0]) for e in out.edges)
    assert report["left_out"] == 1


def test_a_leg_carried_on_past_the_points_last_show_of_it_is_left_out():
    rng = np.random.default_rng(12)
    pts = _points(rng, right_top=8.0)  # the right leg seen up to its bend only (the left one to 12 m)
    lat = _split_in_shadow(_lattice(), 3.2, 6.8)
    out, report = needed_inferred(lat, pts, TOL, STRAY_SHARE)
    walks = _walks(out)
    assert np.isclose(walks[0], 12.0) and np.isclose(walks[1], 8.0)  # nothing shown above: no gap to carry on
    assert report["kept_leg_gaps"] == 4 and report["left_out"] == 5  # the right leg's four top members, the brace


def test_a_leg_seen_along_its_length_is_unchanged():
    rng = np.random.default_rng(13)
    pts = _points(rng, shadow=(0.0, 0.0))
    lat = _lattice()
    out, report = needed_inferred(lat, pts, TOL, STRAY_SHARE)
    assert report["unbacked"] == 0 and report["kept_leg_gaps"] == 0 and out.n_edges == lat.n_edges


def test_a_template_leg_with_no_joint_for_longer_than_any_shown_member_is_left_out():
    """A leg member spanning an unseen stretch with no joint on it, longer than every member of its walk the
    points show, is a template leg across open space (a cat-head's window), not a leg in a shadow."""
    rng = np.random.default_rng(14)
    pts = _points(rng)
    left, right = _leg_nodes(0.0), _leg_nodes(4.0)
    keep = [i for i in range(len(left)) if i not in (4, 5, 6)]  # no joint from 3 m to 7 m on the left leg
    nodes = [left[i] for i in keep] + right
    n, m = len(keep), len(right)
    edges = [[i, i + 1] for i in range(n - 1)] + [[n + i, n + i + 1] for i in range(m - 1)]
    edges += [[1, n + 1], [n - 1, n + m - 1]]  # horizontals at the feet and the tops: no link needs the leg
    cls = ["leg"] * (n - 1 + m - 1) + ["horizontal"] * 2
    pts = np.vstack([pts, _line(left[-1], right[-1], rng)])
    lat = _split_in_shadow(Lattice(nodes=np.array(nodes), edges=np.array(edges), edge_class=cls), 3.2, 6.8)
    out, report = needed_inferred(lat, pts, TOL, STRAY_SHARE)
    assert report["kept_leg_gaps"] == 0
    assert not any(np.allclose(sorted(out.nodes[e, 2]), [3.2, 6.8]) for e in out.edges)
