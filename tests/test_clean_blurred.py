"""Blurred clouds of narrow towers: the line fits get enough points, and a member's skeleton split
around a small hole (a bubble) stays one member.

On a cloud blurred like the method's case study (5 cm jitter) the cleaning lost members of the
narrow upper section of a tall tower: its line fits used an even subset of 100 k points of the
2 M-point cloud, which left the short pieces of a crowded panel 3-35 points each; their
directions came out off by more than the merge angle, the pieces of one member did not merge
and, each shorter than the minimum member length, were dropped.
"""

import numpy as np

from towerskel.core.clean import CleanParams, clean_lattice
from towerskel.core.clean import members as members_mod
from towerskel.core.cloud import PointCloud
from towerskel.core.lattice import Lattice
from towerskel.core.pipeline import PipelineParams, run_pipeline
from towerskel.core.score import score_lattice
from towerskel.core.synthetic import sample_cloud


def narrow_section(panels=3, half=0.6, height=3.75):
    """The upper section of the tall-slender preset: 1.2 m square, X-braced faces, horizontals and
    plan braces from the corners to the centre at every level."""
    nodes, edges, cls = [], [], []

    def node(p):
        nodes.append(np.asarray(p, float))
        return len(nodes) - 1

    corners = [(-half, -half), (half, -half), (half, half), (-half, half)]
    level = [[node((x, y, k * height)) for x, y in corners] for k in range(panels + 1)]
    centre = [node((0.0, 0.0, k * height)) for k in range(panels + 1)]
    for k in range(panels):
        for f in range(4):
            a, b = level[k][f], level[k][(f + 1) % 4]
            c, d = level[k + 1][f], level[k + 1][(f + 1) % 4]
            x = node((nodes[a] + nodes[b] + nodes[c] + nodes[d]) / 4)
            edges += [(a, x), (x, d), (b, x), (x, c)]
            cls += ["diagonal"] * 4
            edges.append((level[k][f], level[k + 1][f]))
            cls.append("leg")
    for k in range(panels + 1):
        for f in range(4):
            edges += [(level[k][f], level[k][(f + 1) % 4]), (level[k][f], centre[k])]
            cls += ["horizontal", "plan"]
    return Lattice(np.array(nodes), np.array(edges), edge_class=cls)


def test_blurred_narrow_section_of_a_large_cloud_keeps_its_members():
    truth = narrow_section()
    cloud = sample_cloud(truth, 120_000, seed=0, noise=0.05, blob_fraction=0.03, outlier_fraction=0.001,
                         ground_fraction=0.0, gap_fraction=0.0)
    raw = run_pipeline(cloud, PipelineParams(resolution=0.07, threshold=6)).lattice
    # the rest of a tall tower: 19 more sections far away share the fitting subset, as in a 2 M-point cloud
    xyz = cloud.xyz + cloud.offset
    whole = PointCloud(np.vstack([xyz] + [xyz + (40.0 * (k + 1), 0.0, 0.0) for k in range(19)]))
    got = score_lattice(truth, clean_lattice(raw, whole, CleanParams(classify=False)), tolerance=0.05)
    # the former subset of 100 k points: 6 k for this section, a handful per piece
    starved = score_lattice(truth, clean_lattice(raw, whole, CleanParams(classify=False, max_fit_points=100_000)),
                            tolerance=0.05)
    assert got["recall"] >= 0.75 and got["recall"] >= starved["recall"] + 0.08, (got["recall"], starved["recall"])
    assert got["precision"] >= 0.97 and got["joints_found"] >= starved["joints_found"] + 0.1


R = 0.05


def _path(pts, step=R):
    out = []
    for a, b in zip(pts[:-1], pts[1:]):
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = max(int(np.ceil(np.linalg.norm(b - a) / step)), 1)
        out.append(a + np.linspace(0.0, 1.0, n + 1)[:-1, None] * (b - a))
    return np.vstack(out + [np.asarray(pts[-1], float)[None]])


def _bubble_raw():
    """A 2.2 m bar whose skeleton splits around a hole 1.0-1.2 m up: two 0.2 m pieces between the
    same two junctions, their chord 11 degrees off the bar (the junctions 4 cm apart across it)."""
    A, lo, hi, B = (0, 0, 0.0), (0, 0, 1.0), (0.04, 0, 1.2), (0.04, 0, 2.2)
    nodes = np.array([A, lo, hi, B], float)
    chains = [(0, 1, [A, lo]), (1, 2, [lo, (-0.01, 0, 1.1), hi]), (1, 2, [lo, (0.07, 0, 1.1), hi]), (2, 3, [hi, B])]
    return Lattice(nodes, np.array([(a, b) for a, b, _ in chains]), edge_paths=[_path(p) for _, _, p in chains],
                   meta={"resolution": R})


def test_member_split_around_a_hole_is_one_member(monkeypatch):
    params = CleanParams(fit_lines=False, classify=False)
    lat = clean_lattice(_bubble_raw(), None, params)
    assert lat.n_edges == 1
    a, b = lat.nodes[lat.edges[0]]
    assert abs(a[2] - b[2]) > 2.1
    # without pairing the ends across the bubble the bar falls apart in two
    monkeypatch.setattr(members_mod, "_bubble_pairs", lambda *a, **k: [])
    assert clean_lattice(_bubble_raw(), None, params).n_edges == 2


def test_leg_stretch_across_a_bend_is_filled_in_two_halves():
    from types import SimpleNamespace

    from towerskel.core.clean.legfill import _fit_gap, _fit_stretch

    p = CleanParams().resolved(R)
    rng = np.random.default_rng(0)
    # a leg bending at 5 m: straight up, then leaning 13 degrees (the chord passes 0.6 m off the bend)
    bend, top = np.array([0.0, 0.0, 5.0]), np.array([1.2, 0.0, 10.0])
    t = rng.random(4000)[:, None]
    xyz = np.vstack([t * bend, bend + t * (top - bend)]) + rng.normal(0.0, 0.02, (8000, 3))
    x0, x1 = np.zeros(3), top
    assert _fit_gap(xyz, None, x0, x1, p) is None  # no one line spans the bend
    frame = SimpleNamespace(a=np.array([0.0, 0.0, 1.0]))
    legs = SimpleNamespace(at=lambda i, hh: np.zeros((len(hh), 2)))  # the leg's plan position at 5 m
    got = _fit_stretch(xyz, frame, legs, 0, x0, x1, p)
    assert len(got) == 2 and got[0][1] is x0 and got[1][2] is x1
    assert np.allclose(got[0][2], bend) and got[1][1] is got[0][2]
    for (c, d, t0, t1, _), a, b in got:
        assert np.degrees(np.arccos(abs(d @ (b - a)) / np.linalg.norm(b - a))) < 1.0
