"""The sparse mode: a pylon's structure fitted to an airborne scan (generated pylons with their truth,
wires labelled as pylon, the shared AHN pylon), routed by the job, and the airborne pylon generator."""

from __future__ import annotations

import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.cloud import PointCloud
from towerskel.core.io import read_cloud
from towerskel.core.job import JobSpec, run_job
from towerskel.core.pipeline import PipelineParams
from towerskel.core.sparse import NotAPylon, fit_structure
from towerskel.core.sparse.targets import cloud_checks, largest_part, meets_targets, truth_checks
from towerskel.core.synthetic.pylons import CLASS_PYLON, CLASS_WIRE, pylon_spec, sample_pylon

AHN = "ahn_transmission_corridor"


def pylon_points(kind: str, seed: int, **changes):
    """A generated pylon's class-15 points (as a delivered airborne scan's pylon class), truth, wires."""
    cloud, truth, wires = sample_pylon(pylon_spec(kind, seed or None, **changes), seed)
    keep = cloud.classification == CLASS_PYLON
    return PointCloud(cloud.xyz[keep], offset=cloud.offset, classification=cloud.classification[keep]), truth, wires


# ------------------------------------------------------------------------------- generated pylons
@pytest.mark.parametrize("kind,seed,density", [("donau", 0, 20), ("single", 2, 20), ("barrel", 1, 40),
                                               ("donau", 3, 10)])
def test_generated_pylon_legs_arms_classes_and_one_piece(kind, seed, density):
    cloud, truth, wires = pylon_points(kind, seed, density=density)
    fit = fit_structure(cloud)
    lat = fit.lattice
    lat.validate()
    tc = truth_checks(lat, truth, wires)
    assert min(tc["legs"]) >= 0.8, tc["legs"]  # every leg one continuous member over the body
    assert len(tc["arms"]) == len(truth.meta["pylon"]["arms"])
    assert all(min(a["sides"]) >= 0.7 for a in tc["arms"]), tc["arms"]
    assert len(fit.report["arm_levels"]) == len(truth.meta["pylon"]["arms"])  # no arm made of insulators
    assert tc["wire_m"] <= 0.5
    assert tc["leg_class"] >= 0.9 and tc["arm_class"] >= 0.9
    assert largest_part(lat) >= 0.95
    assert set(lat.edge_class) <= {"leg", "horizontal", "diagonal", "plan", "arm"}  # no zigzag of "other"
    # members where the points are: no more of the lattice far (0.75 m) from the points than of the truth
    # itself (the legs of a sparse scan are seen in stretches: the true legs are as far between them)
    far = cloud_checks(lat, cloud.xyz)["far_share"]
    truth_far = cloud_checks(truth, cloud.xyz + cloud.offset - truth.offset)["far_share"]
    assert far <= truth_far + 0.01, (far, truth_far)


def test_unresolved_panels_are_listed_not_made_up():
    cloud, truth, _ = pylon_points("barrel", 0, density=10)
    r = fit_structure(cloud).report
    kinds = {p["bracing"] for p in r["panels"]}
    assert "unresolved" in kinds and r["panel_bracing"]["unresolved"] > 0
    n_diag = sum(c == "diagonal" for c in fit_structure(cloud).lattice.edge_class)
    resolved = r["panel_bracing"].get("X", 0) * 4 + r["panel_bracing"].get("single", 0)
    assert n_diag == resolved  # a diagonal only in a resolved panel


def test_wires_labelled_as_pylon_make_no_member_and_give_attachment_points():
    # every wire point within the scan labelled as pylon: conductors run 25 m along the line each way
    cloud, truth, wires = pylon_points("donau", 0, mislabel=1.0, mislabel_reach=30.0)
    assert (cloud.classification == CLASS_PYLON).sum() > 1500
    fit = fit_structure(cloud)
    lat = fit.lattice
    tc = truth_checks(lat, truth, wires)
    assert tc["wire_m"] == 0.0
    cc = cloud_checks(lat, cloud.xyz, line_direction=truth.meta["pylon"]["line_direction"])
    assert cc["along_line_m"] == 0.0  # nothing beyond the body's depth along the line
    assert fit.report["wire_points"] > 400
    # each conductor attachment of the truth has a reported attachment point within 1.5 m along the arm
    found = np.array([a["position"] for a in fit.report["attachments"]])
    ux = np.asarray(truth.meta["pylon"]["arm_direction"])
    for a in truth.meta["pylon"]["attachments"]:
        if a["kind"] != "insulator":
            continue
        p = np.asarray(a["position"]) + truth.offset
        d = np.abs((found - p) @ ux) + np.abs(found[:, 2] - (p[2] + 0.0)) * 0.0
        near = (np.abs((found - p)[:, 2]) < 5.0) & (d < 1.5)
        assert near.any(), a


def test_classified_full_scan_fits_the_pylon_class_and_drops_ground():
    cloud, truth, wires = sample_pylon("single", 0)
    assert {2, CLASS_WIRE, CLASS_PYLON} <= set(np.unique(cloud.classification).tolist())
    fit = fit_structure(cloud)
    assert "class 15" in fit.report["points_used"]
    assert min(truth_checks(fit.lattice, truth, wires)["legs"]) >= 0.8
    unclassified = PointCloud(cloud.xyz, offset=cloud.offset)  # no classes: the ground plane is found
    fit2 = fit_structure(unclassified)
    assert fit2.report["ground"] and fit2.report["ground_points"] > 0.5 * len(cloud)
    assert min(truth_checks(fit2.lattice, truth, wires)["legs"]) >= 0.8


# -------------------------------------------------------------------------------- the real pylon
def test_real_pylon_legs_and_arm_levels(shared_data):
    cloud = read_cloud(shared_data / AHN / "pylon_07CZ2_14.laz")
    fit = fit_structure(cloud)
    lat, r = fit.lattice, fit.report
    a = np.radians(r["frame"]["arms_azimuth_deg"])
    cc = cloud_checks(lat, cloud.xyz, line_direction=(-np.sin(a), np.cos(a), 0.0))
    assert len(cc["legs"]) == 4 and min(cc["legs"]) >= 0.8, cc["legs"]  # four continuous legs
    assert cc["along_line_m"] == 0.0  # no member along the line direction beyond the body
    assert cc["largest_part"] == 1.0
    heights = [a["height_m"] for a in r["arm_levels"]]
    assert np.allclose(heights, [17.0, 23.5, 30.0, 35.5], atol=0.5), heights  # the arm levels, from the points
    spans = [[s["span_from_axis_m"] for s in a["sides"]] for a in r["arm_levels"]]
    for got, about in zip(spans, (7.9, 7.1, 6.3, 3.0)):  # the extent of each arm band's points
        assert len(got) == 2 and min(got) >= 0.7 * about, spans
    assert r["body"]["section_at_foot_m"][0] == pytest.approx(4.5, abs=0.5)
    # the insulator strings (in the pylon class) are wires, not members
    assert r["wire_points"] > 150 and len(r["attachments"]) >= 6
    arms = np.array([c == "arm" for c in lat.edge_class])
    assert arms.any() and np.allclose(lat.nodes[lat.edges[arms], 2].std(axis=1), 0.0, atol=1e-6)  # horizontal


def test_real_pylon_through_the_job_connected_as_the_raw_graph(shared_data):
    job = run_job(JobSpec(cloud=shared_data / AHN / "pylon_07CZ2_14.laz",
                          params=PipelineParams(resolution=None, threshold=None), clean=True))
    assert job.auto.regime == "sparse"
    ch = job.clean.meta["lattice_choice"]
    assert set(ch["candidates"]) == {"framed", "traced", "structure", "voxel"}  # the structure fit holds: a pylon
    assert ch["chosen"] == "framed"  # the traced members with the fit's legs where the points leave them out
    four = {k: f for k, f in ch["candidates"].items() if f["four_legs"]}
    assert not ch["candidates"]["traced"]["four_legs"]  # the traced members alone: no legs (a few points each)
    assert ch["candidates"]["framed"]["score"] >= max(f["score"] for f in four.values()) - 0.005
    assert ch["candidates"]["framed"]["coverage"] > ch["candidates"]["structure"]["coverage"]
    assert largest_part(job.clean) >= largest_part(job.raw)  # cleaning keeps what was connected
    assert job.quality["verdict"] == "sparse" and "the points back it best" in job.quality["verdict_text"]
    assert "fitted pylon's legs" in job.quality["verdict_text"]


def test_a_crane_keeps_the_voxel_lattice(shared_data):
    cloud = read_cloud(shared_data / AHN / "crane-001.las")
    with pytest.raises(NotAPylon):
        fit_structure(cloud)
    job = run_job(JobSpec(cloud=cloud, params=PipelineParams(resolution=None, threshold=None), clean=True))
    assert job.auto.regime == "sparse" and job.clean.meta.get("stage") != "structure fit"
    assert job.clean.meta["structure_fit"].startswith("not used")
    assert largest_part(job.clean) >= largest_part(job.raw)  # bridged where the cleaning split it


def test_bridges_join_the_parts_the_raw_graph_joined():
    from towerskel.core.lattice import Lattice
    from towerskel.core.sparse.connect import keep_connected

    z = np.arange(11.0)
    raw = Lattice(np.c_[np.zeros(11), np.zeros(11), z], np.c_[np.arange(10), np.arange(1, 11)])
    raw_apart = Lattice(np.r_[raw.nodes, [[5.0, 0, 0], [5.0, 0, 3]]], np.r_[raw.edges, [[11, 12]]])
    clean = Lattice(np.array([[0, 0, 0], [0, 0, 4.0], [0, 0, 6.0], [0, 0, 10.0], [5.0, 0, 0], [5.0, 0, 3]]),
                    np.array([[0, 1], [2, 3], [4, 5]]), edge_class=["leg", "leg", "other"])
    out, n = keep_connected(clean, raw_apart, tol=0.3)
    assert n == 1 and largest_part(out) >= largest_part(raw_apart)
    assert out.class_counts()["other"] == 1 + 2  # the post apart stays apart; the gap 4-6 m: two raw beams
    joined, _ = keep_connected(clean, raw, tol=0.3)
    assert largest_part(joined) < 1.0  # the raw graph never held the post: nothing to bridge it by


def test_two_bridges_through_one_raw_node_share_its_joint():
    """The AHN pylon's framed lattice had two joints 0.00 mm apart and one member drawn twice (194 joints in its
    text file, 193 read back from its DXF): two bridges along the raw graph went through the same raw node."""
    from scipy.spatial import cKDTree

    from towerskel.core.lattice import Lattice
    from towerskel.core.sparse.connect import keep_connected

    # the raw graph: a post (0..10 m) and, from its foot, a beam out to a hub at x = 5 that forks to two ends
    post = np.c_[np.zeros(11), np.zeros(11), np.arange(11.0)]
    raw = Lattice(np.r_[post, [[5.0, 0, 0], [10.0, 0, 0], [5.0, 5, 0]]],
                  np.r_[np.c_[np.arange(10), np.arange(1, 11)], [[0, 11], [11, 12], [11, 13]]])
    # the clean lattice: the post, and two short members at the two ends, apart from it and from each other
    clean = Lattice(np.array([[0, 0, 0], [0, 0, 10.0], [10.0, 0, 0], [10.0, 0, 1], [5.0, 5, 0], [5.0, 5, 1]]),
                    np.array([[0, 1], [2, 3], [4, 5]]), edge_class=["leg", "other", "other"])
    out, n = keep_connected(clean, raw, tol=0.3)
    assert n == 2 and largest_part(out) >= largest_part(raw) - 1e-9
    assert not len(cKDTree(out.nodes).query_pairs(1e-3))  # the hub is one joint
    key = np.sort(out.edges, axis=1)
    assert len(np.unique(key, axis=0)) == out.n_edges  # no member twice
    assert out.n_nodes == clean.n_nodes + 1 and out.n_edges == clean.n_edges + 3  # foot-hub, hub-end, hub-end


def test_generated_pylon_through_the_job_never_loses_connectivity():
    cloud, truth, _ = sample_pylon("barrel", 0)
    job = run_job(JobSpec(cloud=cloud, params=PipelineParams(resolution=None, threshold=None), clean=True))
    assert job.clean.meta["stage"] in ("framed", "traced", "structure fit")
    assert largest_part(job.clean) >= largest_part(job.raw)
    assert meets_targets(cloud_checks(job.clean, cloud.xyz[cloud.classification == CLASS_PYLON]))["legs"]


# ------------------------------------------------------------------------------------ the generator
def test_airborne_scan_is_deterministic_and_thins_vertical_faces():
    a, truth, _, la = sample_pylon("donau", 4, with_labels=True)
    b, _, _, _ = sample_pylon("donau", 4, with_labels=True)
    assert np.array_equal(a.xyz, b.xyz) and np.array_equal(a.classification, b.classification)
    dense, _, _ = sample_pylon(pylon_spec("donau", density=40), 4)
    assert (dense.classification == CLASS_PYLON).sum() > 1.6 * (a.classification == CLASS_PYLON).sum()
    # points per metre of member: horizontal members (seen from above) get several times a leg's
    cls = np.asarray(truth.edge_class)
    length = truth.edge_lengths()
    hits = np.bincount(la[la >= 0], minlength=truth.n_edges)
    per_m = {c: hits[cls == c].sum() / length[cls == c].sum() for c in ("leg", "horizontal")}
    assert per_m["horizontal"] > 1.5 * per_m["leg"]  # though a leg is twice as wide
    # a share of the wire points near the pylon are labelled as pylon; the rest as wires
    wire = la < 0
    wire &= la >= -3
    assert (a.classification[wire] == CLASS_PYLON).any() and (a.classification[wire] == CLASS_WIRE).any()


def test_generate_pylon_command_writes_a_classified_laz_and_its_truth(tmp_path, capsys):
    out = tmp_path / "p"
    assert main(["generate", "--pylon", "single", "--density", "15", "--seed", "2", "-o", str(out), "-q"]) == 0
    cloud = read_cloud(out / "pylon.laz", classes=[CLASS_PYLON])
    assert 400 < len(cloud) < 5000
    import json

    info = json.loads((out / "pylon.json").read_text())
    assert info["truth"]["type"] == "single" and len(info["truth"]["arms"]) == 1
    assert (out / "pylon_truth.txt").exists() and (out / "pylon_truth.dxf").exists()
    assert main(["generate", "--pylon", "donau", "--points", "1000", "-o", str(tmp_path / "q")]) == 2
    err = capsys.readouterr().err
    assert "--points" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("shape", ["plane", "line", "box"])
def test_degenerate_sparse_clouds_are_no_pylon(shape):
    rng = np.random.default_rng(1)
    xyz = {"plane": np.c_[rng.uniform(0, 30, (600, 2)), np.zeros(600)],
           "line": np.c_[np.zeros(600), np.zeros(600), np.linspace(0, 30, 600)],
           "box": rng.uniform(0, 10, (600, 3))}[shape]
    with pytest.raises(NotAPylon):
        fit_structure(PointCloud(xyz))


def test_a_dense_pylon_is_fitted_on_a_bounded_subset():
    """Fifteen jittered copies of an airborne pylon (a dense scan of it): the faces are searched on at
    most MAX_FIT_POINTS body points, so the fit stays as quick as on the sparse scan, and as right."""
    import time

    from towerskel.core.sparse import fit as fit_module

    cloud, truth, wires = pylon_points("donau", 0)
    rng = np.random.default_rng(3)
    dense = np.concatenate([cloud.xyz + rng.normal(0, 0.03, cloud.xyz.shape) for _ in range(15)])
    assert len(dense) > fit_module.MAX_FIT_POINTS
    fit = fit_structure(PointCloud(dense, offset=cloud.offset))
    assert fit.report["face_search_points"] <= fit_module.MAX_FIT_POINTS  # unbounded: minutes on such clouds
    assert min(truth_checks(fit.lattice, truth, wires)["legs"]) >= 0.8
