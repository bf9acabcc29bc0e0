"""Evidence per member (towerskel.core.evidence) and the lattice's per-edge attributes."""

import numpy as np
import pytest

from towerskel.core.cloud import PointCloud
from towerskel.core.errors import ParameterError
from towerskel.core.evidence import (EVIDENCE_KEYS, MEASURED, attach_evidence, cloud_coverage, evidence_subset_size,
                                     evidence_tolerance, inferred_mask, measured_only, member_evidence,
                                     tolerance_from_measurements)
from towerskel.core.lattice import Lattice

NOISE = 0.01


def _points_along(a, b, n, rng, noise=NOISE, skip=None):
    """``n`` points along a-b with Gaussian noise; ``skip`` (t0, t1): no points there."""
    t = rng.random(n)
    if skip is not None:
        t = t[(t < skip[0]) | (t > skip[1])]
    a, b = np.asarray(a, float), np.asarray(b, float)
    return a + t[:, None] * (b - a) + rng.normal(0, noise, (len(t), 3))


def _frame():
    """A 2 m x 4 m panel: two legs split at mid-height, horizontals at the bottom, the middle and the top
    (edge 5, which gets no points), one diagonal in the lower half."""
    nodes = np.array([[0, 0, 0], [2, 0, 0], [0, 0, 2], [2, 0, 2], [0, 0, 4], [2, 0, 4]], float)
    edges = [(0, 2), (2, 4), (1, 3), (3, 5), (0, 1), (4, 5), (2, 3), (0, 3)]
    cls = ["leg", "leg", "leg", "leg", "horizontal", "horizontal", "horizontal", "diagonal"]
    return Lattice(nodes, edges, edge_class=cls)


def _cloud(lat, rng, without=(5,), per_metre=200):
    pts = []
    for k, (a, b) in enumerate(lat.edges):
        if k in without:
            continue
        L = np.linalg.norm(lat.nodes[b] - lat.nodes[a])
        pts.append(_points_along(lat.nodes[a], lat.nodes[b], int(per_metre * L), rng))
    return np.vstack(pts)


def test_known_missing_member():
    """Points along every member but one: that one has support 0 and is unsupported, the rest ~1.0."""
    rng = np.random.default_rng(0)
    lat = _frame()
    pts = _cloud(lat, rng)
    tol = evidence_tolerance(0.01, NOISE, 0.05)
    attach_evidence(lat, pts, tol)
    a = lat.edge_attrs
    assert set(EVIDENCE_KEYS) <= set(a)
    assert a["support"][5] == 0.0
    assert a["support_points"][5] == 0
    assert np.isnan(a["residual"][5])
    assert a["origin"][5] == "unsupported"
    # the whole tested stretch (2 m less the trims at both ends) is one gap
    assert a["longest_gap"][5] == pytest.approx(2.0 - 2 * tol, abs=1e-6)
    others = np.delete(np.arange(lat.n_edges), 5)
    assert np.all(a["support"][others] >= 0.97)
    assert list(a["origin"][others]) == [MEASURED] * len(others)
    assert np.all(a["support_points"][others] > 100)
    # 1 cm noise per axis: about sqrt(2) cm from the axis, RMS
    assert np.all(a["residual"][others] == pytest.approx(np.sqrt(2) * NOISE, rel=0.2))
    assert a["support"].dtype == np.float64 and a["support_points"].dtype == np.int64
    s = lat.meta["evidence"]
    assert s["inferred"]["count"] == 1 and s["inferred"]["by_class"] == {"horizontal": {"count": 1, "length_m": 2.0}}
    assert s["measured"]["count"] == 7
    assert s["origins"] == {"measured": 7, "unsupported": 1}
    assert s["median_support"] == 1.0
    assert s["coverage"] == 1.0 and s["unexplained_points"] == 0
    assert s["tolerance_m"] == pytest.approx(tol)


def test_each_point_counts_for_its_nearest_member_only():
    """A member drawn 12 cm beside another's points is within tol of them (supported by the yardstick) but
    explains none of them: they are nearer the member they lie on."""
    rng = np.random.default_rng(1)
    lat = Lattice(np.array([[0, 0, 0], [0, 0, 4], [0.12, 0, 0], [0.12, 0, 4]], float), [(0, 1), (2, 3)],
                  edge_class=["leg", "leg"])
    pts = _points_along([0, 0, 0], [0, 0, 4], 800, rng)
    ev = member_evidence(lat, pts, 0.2)
    assert ev.support[0] == 1.0 and ev.support[1] == 1.0
    assert ev.support_points[0] == len(pts) and ev.support_points[1] == 0


def test_longest_gap_and_support_share():
    rng = np.random.default_rng(2)
    lat = Lattice(np.array([[0, 0, 0], [0, 0, 10]], float), [(0, 1)], edge_class=["leg"])
    pts = _points_along([0, 0, 0], [0, 0, 10], 4000, rng, skip=(0.3, 0.6))  # no points over 3 m
    tol = 0.1
    ev = member_evidence(lat, pts, tol)
    # within tol of the hole's edges the points still back the axis: the gap is 3 m less 2 tol
    assert ev.longest_gap[0] == pytest.approx(3.0 - 2 * tol, abs=ev.step + 1e-9)
    assert ev.support[0] == pytest.approx(1 - (3.0 - 2 * tol) / 10, abs=0.02)
    attach_evidence(lat, pts, tol)
    assert lat.edge_attrs["origin"][0] == MEASURED  # 0.72 >= 0.7
    attach_evidence(lat, pts, tol, measured_share=0.8)
    assert lat.edge_attrs["origin"][0] == "unsupported"


def test_followed_path_is_sampled():
    """A bent path: points along the path back it, points along the chord would not."""
    rng = np.random.default_rng(3)
    path = np.array([[0, 0, 0], [1, 0, 1], [0, 0, 2]], float)
    lat = Lattice(np.array([[0, 0, 0], [0, 0, 2]], float), [(0, 1)], edge_paths=[path])
    pts = np.vstack([_points_along(path[0], path[1], 300, rng), _points_along(path[1], path[2], 300, rng)])
    ev = member_evidence(lat, pts, 0.08)
    assert ev.support[0] > 0.97 and ev.support_points[0] == len(pts)
    assert ev.length[0] == pytest.approx(2 * np.sqrt(2))
    chord = Lattice(lat.nodes, lat.edges)
    assert member_evidence(chord, pts, 0.08).support[0] < 0.2


def test_origins_decided_from_the_builders_reasons_and_the_support():
    rng = np.random.default_rng(4)
    lat = _frame()
    origin = np.array([MEASURED] * lat.n_edges, dtype=object)
    origin[5] = "bridge"  # no points: stays inferred, for the builder's reason
    origin[1] = "symmetry"  # placed by symmetry, but the points back it: measured
    origin[2] = "unsupported"  # a previous run's verdict: decided again from the support
    origin[3] = "hand"  # the modeller's word stands
    lat.edge_attrs["origin"] = origin
    pts = _cloud(lat, rng, without=(0, 5))
    attach_evidence(lat, pts, 0.08)
    o = lat.edge_attrs["origin"]
    assert list(o) == ["unsupported", MEASURED, MEASURED, "hand", MEASURED, "bridge", MEASURED, MEASURED]
    assert list(inferred_mask(lat)) == [True, False, False, True, False, True, False, False]
    assert lat.meta["evidence"]["origins"] == {"unsupported": 1, "measured": 5, "hand": 1, "bridge": 1}
    assert lat.meta["evidence"]["inferred"]["by_class"]["leg"] == {"count": 2, "length_m": 4.0}
    m = measured_only(lat)
    assert m.n_edges == 5 and set(m.edge_attrs["origin"]) == {MEASURED}
    assert m.meta["measured_only"]["inferred_members_left_out"] == 3
    assert m.meta["measured_only"]["inferred_length_left_out_m"] == pytest.approx(6.0)
    assert measured_only(m).n_edges == 5


def test_coverage_and_body_coverage():
    rng = np.random.default_rng(5)
    lat = _frame()
    pts = _cloud(lat, rng, without=())
    clutter = np.column_stack([rng.uniform(5, 6, 300), rng.uniform(5, 6, 300), rng.uniform(0.2, 1.8, 300)])
    allp = np.vstack([pts, clutter])
    cov = cloud_coverage(lat, allp, 0.08, z_range=(0.0, 4.0))
    assert cov["unexplained_points"] == 300
    assert cov["coverage"] == pytest.approx(len(pts) / len(allp), abs=1e-4)
    body = (allp[:, 2] >= 0.0) & (allp[:, 2] <= 2.0)
    assert cov["body_points"] == int(body.sum())
    assert cov["body_coverage"] == pytest.approx(1 - 300 / body.sum(), abs=1e-4)


def test_tolerance_rule_figures():
    # UAV-LiDAR pylons: 0.3-0.4 m
    for s, n in ((0.13, 0.02), (0.17, 0.025), (0.21, 0.03)):
        assert 0.28 <= evidence_tolerance(s, n) <= 0.41
    # sparse airborne pylons: 0.4-0.5 m, noise measured or not
    assert 0.4 <= evidence_tolerance(0.24, 0.04) <= 0.5
    assert 0.4 <= evidence_tolerance(0.24, None) <= 0.5
    # dense drone clouds: 0.08-0.12 m (to 0.13 m for 15 cm members)
    for w in (0.05, 0.1, 0.15):
        assert 0.075 <= evidence_tolerance(0.01, 0.015, w) <= 0.13
    with pytest.raises(ParameterError):
        evidence_tolerance(float("nan"), 0.01)
    # the measured width counts on a dense cloud only
    dense = {"spacing": 0.003, "noise": 0.018, "thickness": 0.09, "regime": "dense"}
    sparse = dict(dense, regime="sparse", spacing=0.15)
    assert tolerance_from_measurements(dense)[0] == pytest.approx(0.003 + 0.054 + 0.045)
    tol, how = tolerance_from_measurements(sparse)
    assert tol == pytest.approx(0.15 + 0.054 + 0.1) and "sparse cloud" in how


def test_large_cloud_measured_on_an_even_subset():
    rng = np.random.default_rng(6)
    lat = _frame()
    pts = _cloud(lat, rng, per_metre=40_000)  # 0.6 M points, 5 mm apart along the members
    assert len(pts) > 500_000
    n = evidence_subset_size(len(pts), 0.002, 0.08)
    assert n == 100_000  # the minimum: far more than the tolerance needs
    assert evidence_subset_size(10_000, 0.2, 0.4) == 10_000
    assert evidence_subset_size(50_000_000, 0.01, 0.08) == 1_000_000
    cloud = PointCloud(xyz=pts, offset=np.array([100.0, 200.0, 0.0]))
    lat.offset = np.array([100.0, 200.0, 0.0])
    attach_evidence(lat, cloud, 0.08, spacing=0.002)
    s = lat.meta["evidence"]
    assert s["points"] <= 100_000 and s["points_total"] == len(pts) and s["points_step"] >= 6
    # (so many points that the noise's tails of the legs' points reach the first test positions)
    assert lat.edge_attrs["support"][5] < 0.1 and s["inferred"]["count"] == 1
    # a cloud at another offset is moved to the lattice's
    shifted = PointCloud(xyz=pts - [1.0, 0.0, 0.0], offset=np.array([101.0, 200.0, 0.0]))
    ev = member_evidence(lat, shifted, 0.08, spacing=0.002)
    assert np.array_equal(ev.support, lat.edge_attrs["support"])


def test_empty_inputs():
    lat = _frame()
    ev = member_evidence(lat, np.zeros((0, 3)), 0.1)
    assert np.all(ev.support == 0) and np.all(ev.support_points == 0)
    empty = Lattice.empty()
    attach_evidence(empty, np.zeros((10, 3)), 0.1)
    assert empty.meta["evidence"]["members"] == 0 and empty.meta["evidence"]["unexplained_points"] == 10


# ---------------------------------------------------------------------------------- edge_attrs
def test_edge_attrs_validated_selected_and_through_networkx():
    lat = _frame()
    with pytest.raises(ValueError, match="edge attribute 'support' has 2 entries, expected 8"):
        Lattice(lat.nodes, lat.edges, edge_attrs={"support": [0.5, 1.0]})
    origin = ["measured"] * 8
    origin[3] = "extrapolated"
    lat = Lattice(lat.nodes, lat.edges, edge_class=lat.edge_class,
                  edge_attrs={"support": np.linspace(0, 1, 8), "support_points": np.arange(8), "origin": origin})
    assert lat.edge_attrs["origin"].dtype == object
    lat.edge_attrs["origin"][0] = "unsupported"  # an object column never cuts a longer string short
    assert lat.edge_attrs["origin"][0] == "unsupported"
    sub = lat.select_edges(np.array([3, 5]))
    assert sub.n_edges == 2 and sub.n_nodes == 3
    assert list(sub.edge_attrs["origin"]) == ["extrapolated", "measured"]
    assert sub.edge_attrs["support"].tolist() == pytest.approx([3 / 7, 5 / 7])
    assert np.allclose(sub.nodes[sub.edges], lat.nodes[lat.edges[[3, 5]]])
    back = Lattice.from_networkx(lat.to_networkx())
    for name, col in lat.edge_attrs.items():
        assert back.edge_attrs[name].dtype == col.dtype
        assert back.edge_attrs[name].tolist() == col.tolist()
    # a graph edge added without the attributes gets the empty values
    g = lat.to_networkx()
    g.add_edge(0, 3, id=99)
    added = Lattice.from_networkx(g)
    assert added.edge_attrs["origin"][-1] == "" and np.isnan(added.edge_attrs["support"][-1])
    assert added.edge_attrs["support_points"][-1] == 0
    lat.validate()
    lat.edge_attrs["support"] = lat.edge_attrs["support"][:3]
    with pytest.raises(ValueError, match="edge attribute 'support'"):
        lat.validate()


def _assign_reference(lattice, pts, tol):
    """The nearest member of each point as the evidence measured it first: a query per point in the
    points' own order against the samples' tree, the distances by numpy's row sums."""
    from scipy.spatial import cKDTree

    from towerskel.core.evidence import _segments

    a, b, edge, arc0, seg_len, total = _segments(lattice)
    fine = tol / 4.0
    per = np.maximum(1, np.ceil(seg_len / fine)).astype(np.int64) + 1
    sid = np.repeat(np.arange(len(a)), per)
    j = np.arange(len(sid)) - np.repeat(np.cumsum(per) - per, per)
    samples = a[sid] + (b[sid] - a[sid]) * (j / np.repeat(per - 1, per))[:, None]
    d, i = cKDTree(samples).query(pts, k=1, distance_upper_bound=tol + fine)
    hit = np.isfinite(d)
    s, p = sid[i[hit]], pts[hit]
    ab = b[s] - a[s]
    t = np.clip(((p - a[s]) * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-300), 0.0, 1.0)
    dist = np.linalg.norm(p - (a[s] + ab * t[:, None]), axis=1)
    near = dist <= tol
    out = np.full(len(pts), -1), np.full(len(pts), np.inf), np.zeros(len(pts))
    idx = np.flatnonzero(hit)[near]
    out[0][idx], out[1][idx], out[2][idx] = edge[s[near]], dist[near], arc0[s[near]] + t[near] * seg_len[s[near]]
    return out


def test_nearest_members_the_same_bits_as_a_query_per_point_in_order():
    """The points' nearest members are found with the queries in spatial order and the distances column by
    column: the same edges, distances and arc lengths to the last bit as one query per point in the
    points' order with numpy's row sums (points shuffled, lattice with paths and a shared joint)."""
    from towerskel.core.evidence import _assign

    rng = np.random.default_rng(7)
    lat = _frame()
    pts = _cloud(lat, rng, without=())
    pts = np.vstack([pts, rng.uniform(-0.5, 2.5, (3000, 3))])[rng.permutation(len(pts) + 3000)]
    for tol in (0.02, 0.05, 0.3):
        asg = _assign(lat, pts, tol)
        edge, dist, arc = _assign_reference(lat, pts, tol)
        assert np.array_equal(asg.edge, edge) and np.array_equal(asg.dist, dist) and np.array_equal(asg.arc, arc)
        assert (edge >= 0).sum() > 0.3 * len(pts)  # most of the points along the members
