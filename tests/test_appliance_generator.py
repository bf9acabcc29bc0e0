"""The generator's appliances: layouts, their truth, the sampled bodies, changes between surveys."""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest

from towerskel.core.errors import ParameterError
from towerskel.core.inventory import ApplianceRecord
from towerskel.core.synthetic import build_tower, get_preset, sample_cloud
from towerskel.core.synthetic.appliances import (add_appliance, appliance_records, move_appliance,
                                                 read_appliance_truth, remove_appliance, turn_appliance)
from towerskel.core.synthetic.sampling import LABEL_APPLIANCE


def _counts(truth) -> Counter:
    return Counter(r.type for r in appliance_records(truth))


def test_busy_layout_has_the_issue_counts_and_four_operators():
    truth = build_tower(get_preset("busy-telecom", appliance_seed=1))
    recs = appliance_records(truth)
    assert _counts(truth) == {"panel": 27, "rru": 13, "dish": 8, "omni": 5}
    assert len({r.operator for r in recs}) == 4
    assert len({r.id for r in recs}) == len(recs)
    mounts = Counter(r.mount for r in recs)
    assert {"platform", "t-arm", "leg", "side-arm"} <= set(mounts)
    # panels of one sector: adjacent ones 0.36-0.75 m apart centre to centre (width + a 0.1-0.3 m gap)
    panels = [r for r in recs if r.type == "panel"]
    near = [min(np.linalg.norm(np.subtract(p.centre, q.centre)) for q in panels if q is not p) for p in panels]
    assert min(near) > 0.35 and max(near) < 0.8
    # dishes 0.3-1.8 m, with and without radome; omni antennas vertical with no boresight
    dishes = [r for r in recs if r.type == "dish"]
    assert {r.length_m for r in dishes} <= {0.3, 0.6, 0.9, 1.2, 1.8}
    assert all(r.boresight is None and r.up[2] > 0.99 for r in recs if r.type == "omni")
    # mounts are members of the truth (class other)
    items = Counter(truth.meta["member_item"])
    assert items["pipe"] > 20 and items["t_arm"] > 0 and items["handrail"] > 0 and items["cable_tray_rail"] == 2


def test_layouts_are_seeded():
    a = appliance_records(build_tower(get_preset("telecom", appliance_seed=3)))
    b = appliance_records(build_tower(get_preset("telecom", appliance_seed=3)))
    c = appliance_records(build_tower(get_preset("telecom", appliance_seed=4)))
    assert [r.to_dict() for r in a] == [r.to_dict() for r in b]
    assert [r.to_dict() for r in a] != [r.to_dict() for r in c]


def test_default_tower_lists_its_arm_panels_and_keeps_its_truth():
    truth = build_tower(get_preset("default"))
    assert "appliances" not in truth.meta  # the default tower's truth is as before
    recs = appliance_records(truth)
    assert [r.type for r in recs] == ["panel"] * 3
    want = truth.meta["inspection_truth"]["antennas"]
    assert sorted(round(r.azimuth_deg, 6) for r in recs) == sorted(round(a["azimuth_deg"], 6) for a in want)


def test_unknown_layout_is_refused():
    with pytest.raises(ParameterError, match="unknown appliance layout"):
        get_preset("default", appliances="crowded")


def test_bodies_are_sampled_on_their_records():
    truth = build_tower(get_preset("busy-telecom", appliance_seed=0, gap_fraction=0.0, noise=0.005))
    cloud, lab = sample_cloud(truth, 400_000, seed=2, with_labels=True)
    pts = cloud.xyz[lab == LABEL_APPLIANCE] + cloud.offset
    assert 0.1 < len(pts) / len(lab) < 0.4
    recs = appliance_records(truth)
    # every body point lies inside (or within the noise of) one record's outer box (dish: behind its face)
    inside = np.zeros(len(pts), dtype=bool)
    hit = Counter()
    for r in recs:
        ax = r.axes()
        c = np.asarray(r.centre)
        half = 0.5 * np.array(r.size)
        if r.type == "dish":
            c = c - ax[2] * half[2]
            half = half + [0.0, 0.0, 0.5 * r.length_m]  # the open dish's feed stands in front of its face
        q = np.abs((pts - c) @ ax.T)
        ok = np.all(q <= half + 0.03, axis=1)
        inside |= ok
        hit[r.id] = int(ok.sum())
    assert inside.mean() > 0.999
    assert min(hit.values()) > 100  # every item got points


def test_truth_file_and_changes_between_surveys(tmp_path):
    from towerskel.core.synthetic import write_tower

    res = write_tower(tmp_path, get_preset("busy-telecom", appliance_seed=5), n_points=50_000, seed=1, dxf=False)
    path = res["appliances"]
    assert path.name == "tower_appliances.json"
    data = json.loads(path.read_text())
    assert data["counts"] == {"panel": 27, "rru": 13, "dish": 8, "omni": 5}
    recs = read_appliance_truth(path)
    assert [r.to_dict() for r in recs] == [r.to_dict() for r in appliance_records(res["truth_lattice"])]
    assert "appliances" not in res["truth"].read_text().splitlines()[1]  # not in the truth text's header

    truth = res["truth_lattice"]
    p = next(r for r in appliance_records(truth) if r.type == "panel")
    move_appliance(truth, p.id, (0.0, 0.0, 0.3))
    turn_appliance(truth, p.id, azimuth_deg=5.0)
    moved = next(r for r in appliance_records(truth) if r.id == p.id)
    assert moved.centre[2] == pytest.approx(p.centre[2] + 0.3)
    assert (moved.azimuth_deg - p.azimuth_deg) % 360 == pytest.approx(5.0)
    new = add_appliance(truth, ApplianceRecord("dish", (p.centre[0], p.centre[1], 20.0), 0.6, 0.6, 0.2,
                                               boresight=(1, 0, 0), extra={"radome": True, "shroud_m": 0.12,
                                                                           "bowl_depth_m": 0.08}))
    assert new.startswith("D") and _counts(truth)["dish"] == 9
    remove_appliance(truth, new)
    assert _counts(truth)["dish"] == 8
    with pytest.raises(ParameterError, match="no appliance"):
        move_appliance(truth, "Z99", (0, 0, 1))


def test_tilted_twisted_georeferenced_tower_carries_its_appliances():
    spec = get_preset("busy-telecom", appliance_seed=2, tilt_deg=2.0, tilt_azimuth_deg=30.0, twist_deg=2.0,
                      origin=(500000.0, 5400000.0, 100.0))
    truth = build_tower(spec)
    recs = appliance_records(truth)
    pipes = [k for k, it in enumerate(truth.meta["member_item"]) if it == "pipe"]
    a = truth.nodes[truth.edges[pipes, 0]] + truth.offset
    b = truth.nodes[truth.edges[pipes, 1]] + truth.offset
    for r in recs:
        if r.type != "panel":
            continue
        c = np.asarray(r.centre)
        t = np.clip(np.einsum("ij,ij->i", c - a, b - a) / np.einsum("ij,ij->i", b - a, b - a), 0, 1)
        d = np.linalg.norm(a + t[:, None] * (b - a) - c, axis=1).min()
        assert d < 0.05 + r.depth_m / 2 + 0.15  # on the front of its pipe, wherever the tower leans
