"""Unbacked members left out on a UAV scan (core/sparse/inferred.py): a stretch no point shows that runs beside a
member the points back -- the same steel drawn a second time a few decimetres off its points -- is left out, even
where its line carries on backed members at both ends (a line gap), unless the parts it joins would fall apart;
the same stretch with nothing beside it is a line gap and stays."""

import numpy as np

from towerskel.core.components import component_labels
from towerskel.core.lattice import Lattice
from towerskel.core.sparse import STRAY_SHARE
from towerskel.core.sparse.inferred import needed_inferred

SPACING = 0.08
TOL = 0.2
OFF = 0.35  # the drawn-twice chain's distance from the backed brace: beyond the tolerance, within two


def _line(a, b, rng, noise=0.01):
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(2, int(np.linalg.norm(b - a) / SPACING))
    t = np.linspace(0, 1, n)[:, None]
    return a + t * (b - a) + rng.normal(0, noise, (n, 3))


def _case(brace: bool, top_link: bool = True):
    """A chain C-D-E-F (0, 1, 2, 3 m up at x = OFF; its points along C-D and E-F, none along D-E), joined at the
    foot to a post at x = -1 (points along it) and, with ``top_link``, at the top too; with ``brace`` a
    backed member A-B beside it (x = 0, points all along): the points the chain's middle lacks are the brace's.
    Returns (lattice, points, the index of D-E)."""
    rng = np.random.default_rng(5)
    nodes = [[OFF, 0, 0], [OFF, 0, 1], [OFF, 0, 2], [OFF, 0, 3],  # C D E F: 0-3
             [-1, 0, 0], [-1, 0, 3]]  # the post's foot and top: 4, 5
    edges = [[0, 1], [1, 2], [2, 3], [4, 5], [4, 0]]
    cls = ["diagonal", "diagonal", "diagonal", "other", "horizontal"]
    parts = [_line(nodes[0], nodes[1], rng), _line(nodes[2], nodes[3], rng), _line(nodes[4], nodes[5], rng),
             _line(nodes[4], nodes[0], rng)]
    if top_link:
        edges.append([5, 3])
        cls.append("horizontal")
        parts.append(_line(nodes[5], nodes[3], rng))
    else:  # the chain's top part hangs on D-E alone: E-F and a member on from F
        nodes.append([OFF + 1.0, 0, 3.0])
        edges.append([3, 6])
        cls.append("horizontal")
        parts.append(_line(nodes[3], nodes[6], rng))
    if brace:
        nodes += [[0, 0.0, 0.0], [0, 0.0, 3.0]]
        a = len(nodes) - 2
        edges += [[a, a + 1], [4, a]]
        cls += ["diagonal", "horizontal"]
        parts.append(_line(nodes[a], nodes[a + 1], rng))
    lat = Lattice(nodes=np.array(nodes, float), edges=np.array(edges), edge_class=cls)
    return lat, np.vstack(parts), 1


def _has(lat, a, b):
    """Whether ``lat`` has a member between the points a and b."""
    return any(np.allclose(lat.nodes[e], [a, b]) or np.allclose(lat.nodes[e], [b, a]) for e in lat.edges)


def _pieces(lat):
    lab = component_labels(lat.n_nodes, lat.edges)
    return len(np.unique(lab[np.unique(lat.edges)]))


def test_a_line_gap_beside_a_backed_member_is_left_out():
    lat, pts, de = _case(brace=True)
    out, report = needed_inferred(lat, pts, TOL, STRAY_SHARE)
    d, e = lat.nodes[lat.edges[de]]
    assert not _has(out, d, e)
    assert report["beside_left_out"] == 1
    assert _pieces(out) == _pieces(lat)
    assert out.n_edges == lat.n_edges - 1  # the backed brace and the chain's backed ends stay


def test_the_same_line_gap_with_nothing_beside_it_stays():
    lat, pts, de = _case(brace=False)
    out, report = needed_inferred(lat, pts, TOL, STRAY_SHARE)
    d, e = lat.nodes[lat.edges[de]]
    assert _has(out, d, e)
    assert report["beside_left_out"] == 0 and report["kept_line_gaps"] >= 1


def test_a_member_beside_a_backed_one_stays_where_the_parts_it_joins_would_fall_apart():
    lat, pts, de = _case(brace=True, top_link=False)
    out, report = needed_inferred(lat, pts, TOL, STRAY_SHARE)
    d, e = lat.nodes[lat.edges[de]]
    assert _has(out, d, e)
    assert _pieces(out) == _pieces(lat) == 1
    assert report["beside_left_out"] == 0


def test_the_verdict_says_how_many_of_those_left_out_ran_beside_a_backed_member():
    from towerskel.core.sparse import structure_quality

    lat, pts, _ = _case(brace=True)
    out, report = needed_inferred(lat, pts, TOL, STRAY_SHARE)
    out.meta["lattice_choice"] = {"chosen": "traced", "spacing_m": SPACING, "tolerance_m": TOL,
                                  "candidates": {"traced": {"score": 0.9, "support": 0.9, "coverage": 0.9}}}
    text = structure_quality({"verdict": "ok"}, out)["verdict_text"]
    assert "1 member the points do not back left out" in text
    assert "1 of them drawn beside a member the points back" in text
    out.meta["inferred_needed"] = dict(report, beside_left_out=0)
    assert "drawn beside" not in structure_quality({"verdict": "ok"}, out)["verdict_text"]
