"""The pylon generator's options for what scanned 500 kV lattice towers show (leg extensions with chevron
bracing, Warren arm webs, K-frame plan diaphragms, the "<family>+real" variants and their dense flight), and
the benchmark's near-duplicate count."""

from __future__ import annotations

import importlib.util
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from towerskel.core.errors import ParameterError
from towerskel.core.synthetic.pylon_families import CHEVRON, FamilySpec, build_family, family_spec
from towerskel.core.synthetic.uav import dense_scan, sample_uav_pylon, uav_pylon_spec

ROOT = Path(__file__).resolve().parent.parent


def _members(lat, cls=None, part=None, role=None):
    keep = np.ones(lat.n_edges, dtype=bool)
    if cls is not None:
        keep &= np.asarray(lat.edge_class) == cls
    if part is not None:
        keep &= np.asarray(lat.meta["member_part"]) == part
    if role is not None:
        keep &= np.asarray(lat.meta["member_role"]) == role
    return lat.nodes[lat.edges[keep, 0]], lat.nodes[lat.edges[keep, 1]]


def test_the_options_at_their_defaults_leave_a_family_as_it_was():
    s = family_spec("wineglass", 2)
    assert "leg_extension" not in s.to_dict() and "arm_web" not in s.to_dict()
    a, _ = build_family(s)
    b, _ = build_family(replace(s, leg_extension=0.0, arm_web="pratt", plan_style="X"))
    assert np.array_equal(a.nodes, b.nodes) and np.array_equal(a.edges, b.edges)
    assert family_spec("wineglass+real", 2).to_dict()["arm_web"] == "warren"


def test_a_leg_extension_is_an_inverted_v_with_nothing_across_the_foot():
    s = replace(family_spec("donau"), leg_extension=6.0, horizontal_every=0)
    lat, _ = build_family(s)
    sec = lat.meta["pylon"]["bracing"][0]
    assert sec["pattern"] == CHEVRON and sec["from"] == 0.0 and abs(sec["to"] - 6.0) < 1e-9
    a, b = _members(lat, "horizontal")
    assert not (((a[:, 2] < 0.5) & (b[:, 2] < 0.5)).any())  # no member across the foot
    a, b = _members(lat, "diagonal", role="primary")
    lo, hi = np.where((a[:, 2] < b[:, 2])[:, None], a, b), np.where((a[:, 2] < b[:, 2])[:, None], b, a)
    chev = (lo[:, 2] < 6.0 + 1e-6) & (hi[:, 2] <= 6.0 + 1e-6)
    # the main diagonals run up from the feet to the middle of each face's top horizontal
    tops = hi[chev & (np.abs(hi[:, 2] - 6.0) < 1e-6)]
    hw = s.half_widths([6.0])[0]
    on_axis = np.minimum(np.abs(tops[:, 0]), np.abs(tops[:, 1]))
    assert len(tops) >= 8 and np.allclose(on_axis, 0.0, atol=1e-6)
    assert np.allclose(np.maximum(np.abs(tops[:, 0]) / hw[0], np.abs(tops[:, 1]) / hw[1]), 1.0, atol=1e-6)
    # the triangles between the legs and the diagonals are cut by redundant members
    ra, rb = _members(lat, role="redundant")
    assert ((ra[:, 2] < 6.0) & (rb[:, 2] < 6.0 + 1e-6)).sum() >= 16
    with pytest.raises(ParameterError):
        replace(family_spec("donau"), leg_extension=s.waist_height)


def test_a_warren_web_has_verticals_only_at_the_tips_and_zig_zags_top_and_bottom():
    s = family_spec("double")
    counts = {}
    for web in ("pratt", "warren"):
        lat, _ = build_family(replace(s, arm_web=web))
        a, b = _members(lat, "arm", part="arm")
        d = b - a
        vertical = np.abs(d[:, 0]) < 0.05 * np.abs(d[:, 2])  # upright in the arm's plane (the chords may converge in y)
        counts[web] = int(vertical.sum())
        if web == "warren":  # two verticals (front, back) at each arm's tip only
            tips = {round(float(abs(x)), 3) for x in a[vertical, 0]}
            assert counts[web] == 2 * 2 * len(s.arms)
            assert tips == {round(float(arm.side_span(1)), 3) for arm in s.arms} | \
                {round(float(arm.side_span(-1)), 3) for arm in s.arms}
            flat = (np.abs(d[:, 2]) < 1e-6) & (np.abs(d[:, 0]) > 0.1) & (np.abs(d[:, 1]) > 0.1)
            assert flat.sum() >= 2 * 2 * len(s.arms) * 2  # plan zig-zags in the top and bottom faces
    assert counts["pratt"] > 3 * counts["warren"]
    with pytest.raises(ParameterError):
        replace(s, arm_web="howe")


def test_k_frame_plan_bracing_joins_the_midpoints_of_the_levels_horizontals():
    s = family_spec("single")
    s = replace(s, plan_style="diamond", plan_at=(s.waist_height,), horizontal_every=0)
    lat, _ = build_family(s)
    a, b = _members(lat, "plan")
    z = s.waist_height
    assert len(a) == 4 and np.allclose(a[:, 2], z) and np.allclose(b[:, 2], z)
    hw = s.half_widths([z])[0]
    for p in np.r_[a, b]:  # each end on a face's middle: one coordinate 0, the other the half-width
        assert min(abs(p[0]), abs(p[1])) < 1e-6
        assert abs(max(abs(p[0]) / hw[0], abs(p[1]) / hw[1]) - 1.0) < 1e-6
    ha, hb = _members(lat, "horizontal")
    at = (np.abs(ha[:, 2] - z) < 1e-6) & (np.abs(hb[:, 2] - z) < 1e-6)
    assert at.sum() == 8  # the four horizontals there, each split at its middle
    with pytest.raises(ParameterError):
        replace(s, plan_style="ring")


def test_real_variants_and_their_dense_flight():
    s = family_spec("cathead+real", 1)
    assert isinstance(s, FamilySpec) and s.kind == "cathead" and s.leg_extension > 0 and s.horizontal_every == 0
    assert s.plan_style == "diamond" and s.arm_web == "warren" and 3.8 <= s.panel <= 5.0
    assert family_spec("cathead+real", 1) == s and family_spec("cathead+real", 2) != s
    with pytest.raises(ParameterError):
        family_spec("portal+real", 0)
    u = uav_pylon_spec("single+real", 4)
    assert u.scan == dense_scan(4) and u.pylon.leg_extension > 0
    assert uav_pylon_spec("single", 4).scan != u.scan
    cloud, truth, _, labels = sample_uav_pylon(uav_pylon_spec("single+real", 4), 4, with_labels=True)
    p = cloud.xyz[labels >= 0]
    d, _ = cKDTree(p).query(p, k=2)
    assert 0.03 < np.median(d[:, 1]) < 0.1  # as the scanned towers: 0.05-0.09 m
    assert truth.meta["pylon"]["bracing"][0]["pattern"] == CHEVRON


def test_the_benchmark_counts_near_duplicate_members():
    spec = importlib.util.spec_from_file_location("benchmark_pylons", ROOT / "scripts" / "benchmark_pylons.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    A = np.array([[0.0, 0, 0], [0.05, 0, 0.1], [0, 0, 0], [5.0, 0, 0]])
    B = np.array([[0.0, 0, 2], [0.05, 0, 2.1], [2.0, 0, 0], [5.0, 0, 2]])
    assert bench._near_duplicates(A, B) == 1  # the first two; not the crossing one, not the one 5 m off
    assert bench._near_duplicates(A[2:], B[2:]) == 0


def test_angle_sections_put_the_points_on_two_flanges_off_the_heel_line():
    s = replace(family_spec("single"), angle_sections=True)
    truth, _ = build_family(s)
    F = np.asarray(truth.meta["member_flanges"])
    a, b = truth.nodes[truth.edges[:, 0]], truth.nodes[truth.edges[:, 1]]
    d = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
    assert F.shape == (truth.n_edges, 2, 3) and np.allclose(np.linalg.norm(F, axis=2), 1.0, atol=1e-5)
    assert np.abs((F * d[:, None]).sum(axis=2)).max() < 1e-5  # across the member
    legs = np.asarray(truth.edge_class) == "leg"
    mid = 0.5 * (a + b)
    assert ((F[legs] * mid[legs, None, :]).sum(axis=2) < 0).all()  # a leg's flanges open towards the axis
    assert "member_flanges" not in build_family(family_spec("single"))[0].meta
    cloud, truth, _, labels = sample_uav_pylon(uav_pylon_spec("single", angle_sections=True), 0, with_labels=True)
    keep = labels >= 0
    p, m = cloud.xyz[keep] + cloud.offset - truth.offset, labels[keep]
    F = np.asarray(truth.meta["member_flanges"])[m]
    a, b = truth.nodes[truth.edges[m, 0]], truth.nodes[truth.edges[m, 1]]
    d = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
    v = p - a
    v -= (v * d).sum(axis=1, keepdims=True) * d
    c = (v[:, None, :] * F).sum(axis=2)  # along each flange from the heel
    w = np.asarray(truth.meta["member_width"])[m]
    slack = 0.05  # the rods' radius and the range noise
    # on the flanges' side of the heel (a round member seen from outside: 0.83 of its points, mean -0.23 w)
    assert (c > -slack).mean() > 0.95 and (c.max(axis=1) < w + slack).mean() > 0.99
    assert (c.sum(axis=1) / w).mean() > 0.2
    assert (np.abs(c).min(axis=1) < w / 3 + slack).mean() > 0.99  # on one flange or the other
    assert (c.max(axis=1) > 0.5 * w).mean() > 0.3  # not all on the heel: the flanges are seen


def test_generate_writes_a_real_like_variant_and_refuses_the_portals(tmp_path, capsys):
    import json

    from towerskel.core.cli import main

    out = tmp_path / "w"
    assert main(["generate", "--pylon", "wineglass+real", "-o", str(out), "-q"]) == 0
    info = json.loads((out / "pylon.json").read_text())
    assert info["spec"]["leg_extension"] > 0 and info["spec"]["arm_web"] == "warren"
    with pytest.raises(SystemExit) as exc:
        main(["generate", "--pylon", "portal+real", "-o", str(tmp_path / "p")])
    assert exc.value.code == 2 and "portal has no +real variant" in capsys.readouterr().err
    assert not (tmp_path / "p").exists()
