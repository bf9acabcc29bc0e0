"""The UAV-LiDAR pylon scanner (towerskel.core.synthetic.uav): spacing, sides, occlusion, truth, files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

from towerskel.core.cli import main
from towerskel.core.errors import ParameterError
from towerskel.core.io import read_cloud
from towerskel.core.lattice import Lattice
from towerskel.core.sparse.support import sample_segments
from towerskel.core.synthetic.pylon_families import FAMILIES
from towerskel.core.synthetic.pylons import CLASS_GROUND, CLASS_PYLON, CLASS_WIRE, build_pylon
from towerskel.core.synthetic.uav import UavScan, sample_uav_pylon, scan_uav, uav_pylon_spec


def _member_points(cloud, truth, labels):
    """Points on truth members (labels >= 0) in the truth's local frame, and their member."""
    keep = labels >= 0
    return cloud.xyz[keep] + cloud.offset - truth.offset, labels[keep]


def _distance_to_own_member(p, member, truth):
    a, b = truth.nodes[truth.edges[member, 0]], truth.nodes[truth.edges[member, 1]]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(axis=1) / (ab * ab).sum(axis=1), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


@pytest.mark.parametrize("kind", FAMILIES)
def test_default_scan_spacing_classes_and_points_on_members(kind):
    scan = UavScan()
    cloud, truth, wires, labels = sample_uav_pylon(uav_pylon_spec(kind), 0, with_labels=True)
    p, member = _member_points(cloud, truth, labels)
    assert 1500 < len(p) < 30000
    d, _ = cKDTree(p).query(p, k=2)
    assert 0.1 <= np.median(d[:, 1]) <= 0.3  # spacing along members, as real UAV pylon scans
    # every point on a member lies within the noise, its half-width and a margin of that member's axis
    half = 0.5 * np.asarray(truth.meta["member_width"])[member]
    assert np.all(_distance_to_own_member(p, member, truth) <= half + 4 * scan.noise + 0.03)
    codes = set(np.unique(cloud.classification).tolist())
    assert {CLASS_GROUND, CLASS_WIRE, CLASS_PYLON} <= codes and codes <= {2, 3, 5, 14, 15}
    assert (cloud.classification[labels >= 0] == CLASS_PYLON).all()
    # legs, diagonals, horizontals and arms are all seen
    cls = np.asarray(truth.edge_class)[member]
    for c in ("leg", "diagonal", "horizontal", "arm"):
        assert (cls == c).sum() > 30, c
    # conductors, earth wires and insulator strings at the arms
    assert {-1, -2, -3} <= set(np.unique(labels).tolist())


def test_the_truth_says_what_the_scan_shows_of_each_member():
    cloud, truth, _, labels = sample_uav_pylon(uav_pylon_spec("cathead"), 0, with_labels=True)
    counts = np.asarray(truth.meta["member_points"])
    seen = np.asarray(truth.meta["member_seen"])
    assert len(counts) == len(seen) == truth.n_edges
    assert counts.sum() == (labels >= 0).sum()
    assert np.all(seen[counts == 0] == 0) and 0.8 < truth.meta["pylon"]["seen_length_share"] <= 1.0
    # a member hidden from every pass is not seen: fly one pass far to one side, low; its far legs' faces
    # lose points to the near ones
    one = uav_pylon_spec("cathead", passes=((30.0, 3.0),))
    _, t1, _ = sample_uav_pylon(one, 0)
    assert t1.meta["pylon"]["seen_length_share"] < truth.meta["pylon"]["seen_length_share"]


def test_scan_is_deterministic_per_seed():
    spec = uav_pylon_spec("single", 3)
    a, _, _, la = sample_uav_pylon(spec, 5, with_labels=True)
    b, _, _, lb = sample_uav_pylon(uav_pylon_spec("single", 3), 5, with_labels=True)
    assert np.array_equal(a.xyz, b.xyz) and np.array_equal(a.classification, b.classification)
    assert np.array_equal(la, lb)
    c, _, _ = sample_uav_pylon(spec, 6)
    assert len(c) != len(a) or not np.array_equal(c.xyz, a.xyz)
    # the seeded spec draws the flight as well as the pylon
    assert uav_pylon_spec("single", 3).scan != uav_pylon_spec("single", 4).scan
    assert uav_pylon_spec("single", 3).pylon.height != uav_pylon_spec("single").pylon.height


def test_an_off_centre_flight_line_sees_both_sides_at_different_density():
    spec = uav_pylon_spec("donau", passes=((25.0, 15.0),), vegetation=0)
    cloud, truth, _, labels = sample_uav_pylon(spec, 0, with_labels=True)
    p, member = _member_points(cloud, truth, labels)
    face = np.asarray(truth.meta["member_face"])
    length = truth.edge_lengths()
    per_m = {}
    for f in (0, 2):  # the face towards the flight line (+x) and the one away from it (-x)
        sel = face == f
        per_m[f] = np.isin(member, np.flatnonzero(sel)).sum() / length[sel].sum()
    assert per_m[2] > 0.5  # the far side is seen, through the near one
    assert per_m[0] > 1.4 * per_m[2]  # ... at a lower density (range, occlusion)
    # one flight line either side: the two near faces alike within a factor 3, both well seen
    spec2 = uav_pylon_spec("donau", passes=((25.0, 15.0), (-25.0, 15.0)), vegetation=0)
    cloud, truth, _, labels = sample_uav_pylon(spec2, 0, with_labels=True)
    _, member = _member_points(cloud, truth, labels)
    n = [np.isin(member, np.flatnonzero(face == f)).sum() / length[face == f].sum() for f in (0, 2)]
    assert min(n) > per_m[2] and max(n) / min(n) < 3


def _posts(front: bool):
    """A 10 m post at x = -1 and, with ``front``, a wide one at x = +1 in front of it (seen from +x)."""
    nodes = [(-1.0, 0.0, 0.0), (-1.0, 0.0, 10.0)]
    edges, width = [(0, 1)], [0.1]
    if front:
        nodes += [(1.0, 0.0, 0.0), (1.0, 0.0, 10.0)]
        edges.append((2, 3))
        width.append(0.6)
    meta = {"member_width": width, "pylon": {"arm_direction": [1.0, 0.0, 0.0], "line_direction": [0.0, 1.0, 0.0]}}
    return Lattice(np.array(nodes), np.array(edges), edge_class=["leg"] * len(edges), meta=meta)


def test_a_member_behind_another_gets_fewer_points():
    scan = UavScan(passes=((30.0, 2.0),), vegetation=0, bushes=0, dropout=0.0, relief=0.0)
    behind = {}
    for front in (False, True):
        counts = []
        for seed in range(4):
            _, labels = scan_uav(_posts(front), [], scan, seed)
            counts.append(int((labels == 0).sum()))
        behind[front] = sum(counts)
    assert behind[False] > 100
    assert behind[True] < 0.5 * behind[False]  # hidden where the front post covers it


def test_first_return_only_and_no_ground():
    spec = uav_pylon_spec("barrel", max_returns=1, ground=False, vegetation=0, bushes=0)
    cloud, truth, _, labels = sample_uav_pylon(spec, 0, with_labels=True)
    assert not (labels == -4).any() and not (labels <= -5).any()
    many, _, _, lm = sample_uav_pylon(uav_pylon_spec("barrel", ground=False, vegetation=0, bushes=0), 0,
                                      with_labels=True)
    assert (lm >= 0).sum() > (labels >= 0).sum()  # later returns reach members behind the first ones


def test_mislabelled_wire_points_are_class_15_only_near_the_pylon():
    spec = uav_pylon_spec("donau", mislabel=1.0, mislabel_reach=2.0)
    cloud, truth, _, labels = sample_uav_pylon(spec, 0, with_labels=True)
    wire = np.isin(labels, (-1, -2, -3))
    uy = np.asarray(truth.meta["pylon"]["line_direction"])
    along = np.abs((cloud.xyz + cloud.offset - truth.offset) @ uy)
    assert (cloud.classification[wire & (along > 6.0) & (labels != -1)] == CLASS_WIRE).all()
    assert (cloud.classification[labels == -1] == CLASS_PYLON).all()  # insulator strings: all of them


def test_bad_knobs_are_refused_in_one_line():
    for bad in ({"passes": ()}, {"passes": ((10.0, 0.5),)}, {"speed": 0.0}, {"noise": -1.0}, {"max_returns": 0},
                {"dropout": 1.5}):
        with pytest.raises(ParameterError):
            uav_pylon_spec("single", **bad)
    with pytest.raises(ParameterError):
        sample_uav_pylon(uav_pylon_spec("single"), -1)


def test_generate_uav_command_writes_the_files(tmp_path, capsys):
    out = tmp_path / "u"
    assert main(["generate", "--pylon", "single", "--scan", "uav", "--passes", "1", "--offsets", "20",
                 "--heights", "12", "--seed", "2", "-o", str(out), "-q"]) == 0
    cloud = read_cloud(out / "pylon.laz")
    info = json.loads((out / "pylon.json").read_text())
    assert info["scan"]["kind"] == "uav" and info["scan"]["passes"] == [[20.0, 12.0]]
    assert info["points"] == len(cloud) and info["points_by_class"]["15"] > 500
    assert (out / "pylon_truth.txt").exists() and (out / "pylon_truth.dxf").exists()
    truth, _ = build_pylon("single")
    assert info["members"] == truth.n_edges
    assert len(info["member_bracing"]) == truth.n_edges  # the pattern of each member, in the truth file's order
    # UAV options need --scan uav; the airborne density is not a UAV knob; files are not overwritten blindly
    assert main(["generate", "--pylon", "single", "--passes", "2", "-o", str(tmp_path / "a")]) == 2
    assert main(["generate", "--pylon", "single", "--scan", "uav", "--density", "5", "-o", str(tmp_path / "b")]) == 2
    assert main(["generate", "--scan", "uav", "-o", str(tmp_path / "c")]) == 2
    assert "error:" in capsys.readouterr().err


def test_lines_scanned_in_chunks_give_the_same_kind_of_scan(monkeypatch):
    import towerskel.core.synthetic.uav as uav

    spec = uav_pylon_spec("single", vegetation=0)
    whole, truth, _, lw = sample_uav_pylon(spec, 0, with_labels=True)
    monkeypatch.setattr(uav, "MAX_GROUND_PULSES", 5000)  # many chunks a pass
    parts, _, _, lp = sample_uav_pylon(spec, 0, with_labels=True)
    assert abs((lp >= 0).sum() - (lw >= 0).sum()) < 0.05 * (lw >= 0).sum()
    assert abs((lp == -4).sum() - (lw == -4).sum()) < 0.02 * (lw == -4).sum()  # the ground: every pulse once
    hit_w, hit_p = set(lw[lw >= 0].tolist()), set(lp[lp >= 0].tolist())
    assert len(hit_w ^ hit_p) < 0.05 * truth.n_edges
