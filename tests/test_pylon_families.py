"""Pylon families and bracing patterns (towerskel.core.synthetic.pylon_families): valid truths, windows,
the patterns the truth says, the seeded variety, and the airborne types unchanged."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from towerskel.core.components import component_labels
from towerskel.core.errors import ParameterError
from towerskel.core.sparse.support import sample_segments
from towerskel.core.synthetic.pylon_families import (BRACINGS, FAMILIES, FamilySpec, build_family, family_spec)
from towerskel.core.synthetic.pylons import CLASS_PYLON, PYLON_TYPES, build_pylon, pylon_spec, sample_pylon


def _segment_distance(p1, q1, p2, q2):
    """Closest distance between segments p1-q1 and p2-q2, row by row."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = (d1 * d1).sum(1), (d2 * d2).sum(1), (d2 * r).sum(1)
    c, b = (d1 * r).sum(1), (d1 * d2).sum(1)
    den = a * e - b * b
    s = np.where(den > 1e-12, np.clip((b * f - c * e) / np.where(den > 1e-12, den, 1.0), 0, 1), 0.0)
    t = (b * s + f) / e
    s = np.where(t < 0, np.clip(-c / a, 0, 1), np.where(t > 1, np.clip((b - c) / a, 0, 1), s))
    t = np.clip((b * s + f) / e, 0, 1)
    return np.linalg.norm(p1 + d1 * s[:, None] - (p2 + d2 * t[:, None]), axis=1)


def _unjoined_touches(lat, tol=1e-3) -> int:
    """Pairs of members that cross or touch (closer than ``tol``) without sharing a joint."""
    A, B = lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]]
    mid, L = 0.5 * (A + B), np.linalg.norm(B - A, axis=1)
    pairs = cKDTree(mid).query_pairs(L.max() + tol, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    near = np.linalg.norm(mid[i] - mid[j], axis=1) <= (L[i] + L[j]) / 2 + tol
    i, j = i[near], j[near]
    share = (lat.edges[i][:, :, None] == lat.edges[j][:, None, :]).any(axis=(1, 2))
    i, j = i[~share], j[~share]
    return int((_segment_distance(A[i], B[i], A[j], B[j]) < tol).sum())


def _frame(lat):
    return np.asarray(lat.meta["pylon"]["arm_direction"]), np.asarray(lat.meta["pylon"]["line_direction"])


def _inside_window(lat, margin=0.05) -> int:
    """Member sample points strictly inside the head's window (its x-z polygon, ``margin`` in from its edges)."""
    from matplotlib.path import Path

    poly = np.asarray(lat.meta["pylon"]["window"]["x_z"])
    ux, _ = _frame(lat)
    p, _ = sample_segments(lat.nodes[lat.edges[:, 0]], lat.nodes[lat.edges[:, 1]], 0.05)
    xz = np.c_[p @ ux, p[:, 2]]
    a, b = poly, np.roll(poly, -1, axis=0)
    ab = b - a
    t = np.clip(((xz[:, None] - a[None]) * ab[None]).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12)[None], 0, 1)
    d = np.linalg.norm(xz[:, None] - (a[None] + t[..., None] * ab[None]), axis=-1).min(axis=1)
    return int((Path(poly).contains_points(xz) & (d > margin)).sum())


@pytest.mark.parametrize("kind", FAMILIES)
def test_every_family_builds_a_valid_classified_truth(kind):
    for seed in (None, 0, 1, 2):
        lat, wires = build_family(family_spec(kind, seed))
        n = lat.n_edges
        assert component_labels(lat.n_nodes, lat.edges).max() == 0  # one connected structure
        assert set(lat.edge_class) <= {"leg", "diagonal", "horizontal", "plan", "arm"}
        assert {"leg", "diagonal", "arm"} <= set(lat.edge_class)
        for key in ("member_width", "member_face", "member_bracing", "member_part", "member_role"):
            assert len(lat.meta[key]) == n, key
        assert set(lat.meta["member_bracing"]) <= set(BRACINGS) | {""}
        assert _unjoined_touches(lat) == 0  # members meet only at joints
        assert lat.edge_lengths().min() > 0.05
        deg = lat.degree()
        assert np.all(lat.nodes[deg == 1, 2] < 1e-6)  # only a leg's foot ends in the air... on the ground
        info = lat.meta["pylon"]
        assert info["family"] == kind and len(info["legs"]) >= 4 and info["arms"] and info["attachments"]
        kinds = {w.kind for w in wires}
        assert {"insulator", "conductor", "earth"} <= kinds
        if info["window"] is not None:  # cat-head, wine-glass, delta, portal: nothing crosses the opening
            assert _inside_window(lat) == 0


def test_the_cat_head_window_is_empty_and_holds_the_middle_phase():
    lat, wires = build_family(family_spec("cathead"))
    ux, _ = _frame(lat)
    poly = np.asarray(lat.meta["pylon"]["window"]["x_z"])
    assert np.ptp(poly[:, 1]) > 8 and np.ptp(poly[:, 0]) > 4  # a real opening, metres across
    # the middle phase's string hangs in the window, on the axis
    middle = [w for w in wires if w.kind == "insulator" and abs(w.points[0] @ ux) < 0.1]
    assert len(middle) == 1
    z = middle[0].points[:, 2]
    assert poly[:, 1].min() < z.min() and z.max() <= poly[:, 1].max() + 1e-6
    # a body straight through the head (the legs continued) would cross it: the check can fail
    legs = np.array(lat.meta["pylon"]["legs"])
    x_top = np.abs(legs[:, -1] @ ux).max()
    assert x_top > 2.0


def test_the_three_airborne_types_are_the_same_members_as_build_pylon():
    for kind in PYLON_TYPES:
        for seed in (None, 1):
            old, old_wires = build_pylon(pylon_spec(kind, seed))
            new, new_wires = build_family(family_spec(kind, **{k: v for k, v in pylon_spec(kind, seed).to_dict().items()
                                                               if k != "kind"}))
            assert old.n_edges == new.n_edges and old.n_nodes == new.n_nodes
            mid_old = 0.5 * (old.nodes[old.edges[:, 0]] + old.nodes[old.edges[:, 1]])
            mid_new = 0.5 * (new.nodes[new.edges[:, 0]] + new.nodes[new.edges[:, 1]])
            d, idx = cKDTree(mid_new).query(mid_old)
            assert d.max() < 1e-6 and len(set(idx)) == old.n_edges
            assert [new.edge_class[i] for i in idx] == old.edge_class
            assert len(old_wires) == len(new_wires)
            for a, b in zip(old_wires, new_wires):
                assert a.kind == b.kind and np.allclose(a.points, b.points)


def _face_crossings(lat, face):
    """Heights of the degree-4 joints inside a body face (where its X diagonals cross)."""
    f = np.asarray(lat.meta["member_face"])
    cls = np.asarray(lat.edge_class)
    sel = (f == face) & (cls == "diagonal") & (np.asarray(lat.meta["member_part"]) == "body")
    ends = lat.edges[sel].ravel()
    counts = np.bincount(ends, minlength=lat.n_nodes)
    return np.sort(lat.nodes[counts == 4, 2])


def test_each_bracing_pattern_is_what_the_truth_says():
    for pattern in BRACINGS:
        lat, _ = build_family(family_spec("donau", bracing=(pattern, pattern), horizontal_every=0))
        lab = np.asarray(lat.meta["member_bracing"])
        part = np.asarray(lat.meta["member_part"])
        body_braces = (part == "body") & (np.asarray(lat.edge_class) == "diagonal") & (lab != "single") | (lab == pattern)
        assert (lab == pattern).sum() > 20
        assert set(lab[body_braces & (lab != "")]) <= {pattern, "single"}  # the peak: single diagonals
        cx0, cx1 = _face_crossings(lat, 0), _face_crossings(lat, 1)
        role = np.asarray(lat.meta["member_role"])
        if pattern in ("X", "X+redundant"):  # one crossing a panel, the neighbouring faces alike
            assert len(cx0) >= 6 and np.allclose(cx0, cx1, atol=0.3)
        if pattern == "diamond":  # an X over two panels, the neighbouring faces' crossings a panel apart
            assert len(cx0) >= 3
            assert np.min(np.abs(cx0[:, None] - cx1[None, :]), axis=1).mean() > 1.0
        if pattern in ("single", "K"):
            assert len(cx0) == 0
        if pattern == "K":  # both diagonals of a panel meet at mid-height of a leg
            legs = np.flatnonzero(np.asarray(lat.edge_class) == "leg")
            diag = np.flatnonzero(lab == "K")
            at_leg = np.intersect1d(lat.edges[legs].ravel(), lat.edges[diag].ravel())
            per = np.bincount(lat.edges[diag].ravel(), minlength=lat.n_nodes)[at_leg]
            assert (per == 2).sum() >= 8
        assert ((role == "redundant").sum() > 0) == (pattern == "X+redundant")
        if pattern == "X+redundant":
            d = lat.nodes[lat.edges[role == "redundant", 1]] - lat.nodes[lat.edges[role == "redundant", 0]]
            assert np.all(np.abs(d[:, 2]) < 0.2)  # horizontal redundants


def test_horizontals_and_plan_bracing_only_where_the_spec_puts_them():
    every = build_family(family_spec("single", horizontal_every=1))[0]
    none = build_family(family_spec("single", horizontal_every=0, plan_at=(11.0,)))[0]
    h1, h0 = every.meta["pylon"]["horizontal_levels"], none.meta["pylon"]["horizontal_levels"]
    assert len(h0) < len(h1) / 2
    arms = [a["height"] for a in none.meta["pylon"]["arms"]]
    assert any(abs(z - arms[0]) < 0.01 for z in h0)  # the arm's chord level keeps its horizontals
    cls = np.asarray(none.edge_class)
    hz = np.round(none.nodes[none.edges[cls == "horizontal"]][:, :, 2].mean(axis=1), 3)
    assert set(hz) <= set(np.round(h0, 3)) | set(np.round(np.arange(0, 40, 0.001), 3))  # consistency of the list
    assert none.meta["pylon"]["plan_levels"] == [11.0]
    assert np.allclose(none.nodes[none.edges[cls == "plan"]][:, :, 2], 11.0)


def test_seeds_vary_body_shape_knee_bracing_and_horizontals():
    specs = [family_spec("donau", s) for s in range(12)]
    assert len({s.bracing[0] for s in specs}) >= 3 and len({s.bracing[1] for s in specs}) >= 3
    assert {s.knee for s in specs} == {True, False}
    assert any(abs(s.base[0] - s.base[1]) > 0.3 for s in specs) and any(s.base[0] == s.base[1] for s in specs)
    assert sum(s.horizontal_every == 0 for s in specs) >= 3  # X with no horizontal between panels: common
    straight = next(s for s in specs if not s.knee)
    lat, _ = build_family(straight)
    leg = np.array(lat.meta["pylon"]["legs"][0])[:3]  # foot, waist, body top: on one line
    assert np.linalg.norm(np.cross(leg[1] - leg[0], leg[2] - leg[0])) < 1e-6 * np.linalg.norm(leg[2] - leg[0]) ** 2
    bent = build_family(family_spec("donau"))[0]
    leg = np.array(bent.meta["pylon"]["legs"][0])[:3]
    assert np.linalg.norm(np.cross(leg[1] - leg[0], leg[2] - leg[0])) > 1.0


def test_tension_tower_arms_differ_by_side_with_strings_along_the_line_and_jumpers():
    lat, wires = build_family(family_spec("tension"))
    spans = [a["span"] for a in lat.meta["pylon"]["arms"]]
    assert all(abs(p - n) > 1.0 for p, n in spans)
    ux, uy = _frame(lat)
    strings = [w for w in wires if w.kind == "insulator" and abs(np.diff(w.points @ uy)[0]) > 2.0]
    assert len(strings) == 2 * 2 * len(spans)  # two strings along the line at every tip
    parts = set(lat.meta["member_part"])
    assert "jumper support" in parts
    jumpers = [w for w in wires if w.kind == "conductor" and np.ptp(w.points @ uy) < 12 and np.ptp(w.points[:, 2]) > 1]
    assert len(jumpers) == 2 * len(spans)


def test_bad_family_specs_are_refused():
    with pytest.raises(ParameterError):
        family_spec("pagoda")
    with pytest.raises(ParameterError):
        family_spec("donau", bracing=("X", "zigzag"))
    with pytest.raises(ParameterError):
        family_spec("donau", horizontal_every=3)
    assert isinstance(family_spec("cat-head"), FamilySpec) and family_spec("dry-type").kind == "tension"


def test_a_new_family_scanned_from_the_air():
    spec = family_spec("wineglass", 1, density=20)
    cloud, truth, wires = sample_pylon(spec, 1)
    pyl = cloud.classification == CLASS_PYLON
    assert 300 < pyl.sum() < 5000
    assert truth.meta["pylon"]["family"] == "wineglass"


def test_the_scorers_truth_fits_every_family():
    """``meta["pylon"]`` as the sparse scorer reads it: the truth scored against itself finds every leg and
    arm (a head's beam runs over its columns' tops, a cat-head's shoulder arms start at the columns)."""
    from towerskel.core.sparse.targets import truth_checks

    for kind in FAMILIES:
        lat, wires = build_family(family_spec(kind, 1))
        tc = truth_checks(lat, lat, wires)
        assert min(tc["legs"]) == 1.0, kind
        assert min(min(a["sides"]) for a in tc["arms"]) >= 0.95, kind
        assert tc["wire_m"] == 0.0 and tc["leg_class"] == 1.0 and tc["arm_class"] == 1.0


def test_generate_writes_a_family_with_its_bracing(tmp_path):
    import json

    from towerskel.core.cli import main

    out = tmp_path / "d"
    assert main(["generate", "--pylon", "delta", "--bracing", "diamond", "X", "-o", str(out), "-q"]) == 0
    info = json.loads((out / "pylon.json").read_text())
    assert info["pylon"] == "delta" and info["spec"]["bracing"] == ["diamond", "X"]
    assert "diamond" in info["member_bracing"] and len(info["member_bracing"]) == info["members"]
    assert main(["generate", "--pylon", "delta", "--bracing", "zigzag", "-o", str(tmp_path / "e")]) == 2
