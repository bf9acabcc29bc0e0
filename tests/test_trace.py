"""Members traced in the points (towerskel.core.clean.trace) and the sparse path's choice between lattices."""

from __future__ import annotations

import numpy as np
import pytest

from towerskel.core.clean.trace import TraceParams, trace_members, traced_lattice
from towerskel.core.cloud import PointCloud
from towerskel.core.evidence import evidence_tolerance, member_evidence
from towerskel.core.sparse.support import sample_segments


def _panel():
    """A 4 m wide, 6 m tall face: two legs, an X, a horizontal at the top and one at the bottom (m)."""
    legs = [((0, 0, 0), (0.3, 0, 6)), ((4, 0, 0), (3.7, 0, 6))]
    braces = [((0, 0, 0), (3.7, 0, 6)), ((4, 0, 0), (0.3, 0, 6)), ((0.3, 0, 6), (3.7, 0, 6)), ((0, 0, 0), (4, 0, 0))]
    return np.array(legs + braces, dtype=np.float64)


def _points(segs, spacing=0.15, noise=0.02, seed=0, skip=()):
    rng = np.random.default_rng(seed)
    out = []
    for k, (a, b) in enumerate(segs):
        if k in skip:
            continue
        L = np.linalg.norm(b - a)
        t = np.sort(rng.uniform(0, 1, int(L / spacing)))
        out.append(a + np.outer(t, b - a) + rng.normal(scale=noise, size=(len(t), 3)))
    return np.vstack(out)


def _near(lat, a, b, tol):
    """Share of the segment a-b within ``tol`` of the lattice."""
    from scipy.spatial import cKDTree

    la, lb = lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]]
    lp, _ = sample_segments(la, lb, 0.02)
    sp, _ = sample_segments(a[None], b[None], 0.05)
    d, _ = cKDTree(lp).query(sp)
    return float((d < tol).mean())


def test_each_member_of_a_panel_is_traced_and_none_is_made_up():
    segs = _panel()
    xyz = _points(segs, skip=(3,))  # the second diagonal has no points
    lat = traced_lattice(xyz, np.zeros(3), 0.15)
    for k, (a, b) in enumerate(segs):
        share = _near(lat, a, b, 0.1)
        if k == 3:
            assert share < 0.5, "a member without points was drawn"
        else:
            assert share > 0.9, (k, share)
    ev = member_evidence(lat, xyz, evidence_tolerance(0.15, 0.02))
    assert ev.support.min() > 0.7  # every traced member lies on its points
    assert lat.meta["stage"] == "traced" and lat.meta["trace"]["members_traced"] >= 5
    assert set(lat.edge_attrs["origin"].tolist()) == {"measured"}
    assert 0.04 <= lat.meta["trace"]["tolerance_m"] <= 0.12  # from the scatter (2 cm noise)


def test_the_tolerance_follows_the_scatter():
    segs = _panel()
    t_small = trace_members(_points(segs, noise=0.01), 0.15).tol
    t_large = trace_members(_points(segs, noise=0.04), 0.15).tol
    assert t_large > 1.5 * t_small


def test_a_sparsely_sampled_brace_is_found_by_the_far_pass():
    segs = _panel()
    a, b = segs[3]
    t = np.arange(0.05, 1.0, 0.55 / np.linalg.norm(b - a))  # a point every 0.55 m: too few within 0.6 m to seed
    brace = a + np.outer(t, b - a) + np.random.default_rng(3).normal(scale=0.02, size=(len(t), 3))
    xyz = np.vstack([_points(segs[[0, 1, 2, 4, 5]], spacing=0.12), brace])
    near = TraceParams(far_radius=0.01, far_gap=0.01)  # no second pass
    assert _near(traced_lattice(xyz, np.zeros(3), 0.12, params=near), segs[3, 0], segs[3, 1], 0.1) < 0.5
    assert _near(traced_lattice(xyz, np.zeros(3), 0.12), segs[3, 0], segs[3, 1], 0.1) > 0.7


def test_no_points_no_members():
    tr = trace_members(np.random.default_rng(1).uniform(0, 10, size=(300, 3)), 0.5)
    assert len(tr.members) <= 3  # scattered points make no lattice


def test_the_default_path_on_a_uav_scan_picks_the_best_backed_lattice():
    from towerskel.core.job import JobSpec, run_job
    from towerskel.core.score import score_lattice
    from towerskel.core.synthetic.uav import sample_uav_pylon, uav_pylon_spec

    cloud, truth, _ = sample_uav_pylon(uav_pylon_spec("single", 1), 1)
    keep = cloud.classification == 15
    pylon = PointCloud(cloud.xyz[keep], offset=cloud.offset, classification=cloud.classification[keep])
    job = run_job(JobSpec(cloud=pylon, clean=True))
    ch = job.clean.meta["lattice_choice"]
    scores = {k: v["score"] for k, v in ch["candidates"].items()}
    assert ch["chosen"] == max(scores, key=scores.get) or scores[ch["chosen"]] >= max(scores.values()) - 0.005
    assert {"traced", "structure"} <= set(scores)
    assert ch["candidates"][ch["chosen"]]["support"] >= ch["candidates"]["structure"]["support"]
    sc = score_lattice(truth, job.clean, tolerance=0.2)
    assert sc["precision"] >= 0.9 and sc["recall"] >= 0.65, sc  # the old default (the fit): about 0.6 / 0.55
    assert job.quality["verdict"] == "sparse" and "the points back it best" in job.quality["verdict_text"]


def test_wires_drawn_as_members_are_left_out():
    from towerskel.core.lattice import Lattice
    from towerskel.core.sparse.wire_members import wire_mask

    # a 10 m body (legs at +-1 m), an arm along x at 8 m to x = 5, an insulator hanging from its tip,
    # a conductor along y from the insulator's foot
    nodes = np.array([[-1, -1, 0], [-1, -1, 10], [1, -1, 0], [1, -1, 10], [1, 1, 0], [1, 1, 10], [-1, 1, 0],
                      [-1, 1, 10], [1, 0, 8], [5, 0, 8], [5, 0, 5], [5, 6, 4.8], [1, -1, 5], [1, 1, 5]], float)
    edges = np.array([[0, 1], [2, 3], [4, 5], [6, 7], [8, 9], [9, 10], [10, 11], [12, 13]])
    lat = Lattice(nodes, edges, edge_class=["leg"] * 4 + ["other", "other", "other", "horizontal"])
    assert wire_mask(lat, 0.0).tolist() == [False] * 4 + [False, True, True, False]
    assert not wire_mask(lat, np.pi / 2)[6]  # turned: the "conductor" runs along the arms


def test_points_apart_from_the_tower_are_left_out():
    from towerskel.core.sparse.fit import fitted_mask

    rng = np.random.default_rng(5)
    segs = _panel()
    ties = np.array([((0, 0, 6), (0, 4, 6)), ((4, 0, 6), (4, 4, 6)), ((0, 0, 0), (0, 4, 0)), ((4, 0, 0), (4, 4, 0))],
                    dtype=np.float64)
    tower = np.vstack([_points(segs, seed=1), _points(segs + [0, 4.0, 0], seed=2), _points(ties, seed=3)])
    # a crown 8 m from the face, holding more points than the tower but lower
    tree = rng.normal(size=(800, 3)) * [1.5, 1.5, 1.0] + [12.0, 2.0, 3.0]
    cloud = PointCloud(np.vstack([tower, tree]))
    mask, which = fitted_mask(cloud)
    assert mask[: len(tower)].all() and not mask[len(tower):].any()
    assert "800 points apart from the tower left out" in which


def test_an_unclassified_scans_evidence_is_measured_on_the_points_its_lattice_was_chosen_on():
    from towerskel.core.job import JobSpec, run_job
    from towerskel.core.synthetic.uav import sample_uav_pylon, uav_pylon_spec

    cloud, _, _ = sample_uav_pylon(uav_pylon_spec("single", 2), 2)
    job = run_job(JobSpec(cloud=PointCloud(cloud.xyz, offset=cloud.offset), clean=True))  # ground, trees, wires
    ch, ev = job.clean.meta["lattice_choice"], job.clean.meta["evidence"]
    chosen = ch["candidates"][ch["chosen"]]
    # the same points (the fit's wires and the trees a conductor joined to the tower left out) give the same
    # figures: the report's body coverage is the one the lattice was chosen by, not that of every point
    # (the ties made after the choice, meta["tied"], may explain a few points more: 0.9403 -> 0.9413 here)
    assert ev["points"] == ch["points_measured"] < len(cloud) // 4
    assert 0 <= ev["body_coverage"] - chosen["body_coverage"] <= 3e-3
    assert 0 <= ev["coverage"] - chosen["coverage"] <= 3e-3
    assert ev["body_coverage"] >= 0.8
