"""The evidence's two lists (towerskel.core.evidence_review): the missed candidates (straight runs of points no
member explains) and the unbacked members (points along under half their length), on generated clouds."""

import numpy as np
import pytest

from towerskel.core.evidence import attach_evidence, evidence_tolerance
from towerskel.core.evidence_review import MAX_LISTED, MIN_LENGTH, review_table, review_text
from towerskel.core.lattice import Lattice

NOISE = 0.01
TOL = evidence_tolerance(0.01, NOISE, 0.05)  # 0.085 m
OFFSET = np.array([512_000.0, 5_800_000.0, 40.0])


def _tower():
    """A 3 x 3 x 9 m square tower of three levels: legs, horizontals at every level, one diagonal per face
    and level (36 members, all 3 m or longer)."""
    nodes = [[x, y, z] for z in (0.0, 3.0, 6.0, 9.0) for x, y in ((0, 0), (3, 0), (3, 3), (0, 3))]
    edges, cls = [], []
    for lev in range(3):
        for c in range(4):
            edges.append((4 * lev + c, 4 * (lev + 1) + c)); cls.append("leg")
            edges.append((4 * lev + c, 4 * (lev + 1) + (c + 1) % 4)); cls.append("diagonal")
    for lev in range(4):
        for c in range(4):
            edges.append((4 * lev + c, 4 * lev + (c + 1) % 4)); cls.append("horizontal")
    return Lattice(np.array(nodes, float), edges, offset=OFFSET, edge_class=cls)


def _points(nodes, edges, rng, per_metre=150):
    pts = []
    for a, b in edges:
        A, B = nodes[a], nodes[b]
        n = int(per_metre * np.linalg.norm(B - A))
        pts.append(A + rng.random(n)[:, None] * (B - A) + rng.normal(0, NOISE, (n, 3)))
    return np.vstack(pts)


def _without(lat, k):
    return lat.select_edges(np.arange(lat.n_edges) != k)


@pytest.mark.parametrize("seed,k", [(0, 1), (1, 13), (2, 30)])
def test_a_removed_member_is_the_one_missed_candidate(seed, k):
    """Points along every member of the tower, the lattice without member k: one candidate, along member k,
    its ends at k's joints (its nearest nodes), its direction k's; nothing unbacked."""
    rng = np.random.default_rng(seed)
    full = _tower()
    pts = _points(full.nodes, full.edges, rng)
    lat = _without(full, k)
    attach_evidence(lat, pts, TOL)
    ev = lat.meta["evidence"]
    m = ev["missed"]
    assert m["count"] == 1 and len(m["candidates"]) == 1, m
    c = m["candidates"][0]
    a, b = full.nodes[full.edges[k]] + OFFSET
    ends = np.array([c["a"], c["b"]])
    if np.linalg.norm(ends[0] - a) > np.linalg.norm(ends[0] - b):
        ends = ends[::-1]
    # the unexplained stretch stops about a tolerance short of each joint (the joint's points are the others')
    assert np.linalg.norm(ends[0] - a) < 3 * TOL and np.linalg.norm(ends[1] - b) < 3 * TOL, (ends, a, b)
    assert c["length_m"] > np.linalg.norm(b - a) - 4 * TOL
    assert c["straightness"] > 0.95 and c["rms_offset_m"] < 2 * NOISE
    want = {"leg": "vertical", "horizontal": "horizontal", "diagonal": "diagonal"}[full.edge_class[k]]
    assert c["direction"] == want
    # the nearest nodes are member k's joints, in the lattice's numbering (select_edges keeps every node here)
    assert sorted(c["nearest_nodes"]) == sorted(full.edges[k].tolist())
    assert ev["unbacked"]["count"] == 0 and ev["unbacked"]["members"] == []


def test_a_fake_member_is_flagged_unbacked():
    """A member drawn where no point lies (a diagonal across a face that has none): it alone is unbacked,
    with its id, class, origin, length and ends; nothing is missed."""
    rng = np.random.default_rng(3)
    lat = _tower()
    pts = _points(lat.nodes, lat.edges, rng)
    fake = Lattice(lat.nodes, np.vstack([lat.edges, [[1, 4]]]), offset=OFFSET, edge_class=lat.edge_class + ["diagonal"])
    attach_evidence(fake, pts, TOL)
    u = fake.meta["evidence"]["unbacked"]
    assert u["count"] == 1 and [r["id"] for r in u["members"]] == [lat.n_edges]
    r = u["members"][0]
    assert r["class"] == "diagonal" and r["origin"] == "unsupported" and r["support"] < 0.5
    assert r["length_m"] == pytest.approx(np.linalg.norm(lat.nodes[4] - lat.nodes[1]), abs=1e-3)
    assert np.allclose(sorted([r["a"], r["b"]]), sorted([(lat.nodes[1] + OFFSET).tolist(),
                                                        (lat.nodes[4] + OFFSET).tolist()]), atol=1e-3)
    assert u["by_class"] == {"diagonal": 1} and u["by_origin"] == {"unsupported": 1}
    assert fake.meta["evidence"]["missed"]["count"] == 0


def test_half_backed_member_is_not_unbacked_a_third_backed_is():
    """The line is drawn at half the support: a member with points along 70 % of it is not listed, one with
    points along 30 % is."""
    rng = np.random.default_rng(4)
    lat = _tower()
    keep = [e for k, e in enumerate(lat.edges.tolist()) if k not in (0, 2)]
    pts = [_points(lat.nodes, keep, rng)]
    for k, share in ((0, 0.7), (2, 0.3)):
        A, B = lat.nodes[lat.edges[k]]
        t = rng.random(600) * share
        pts.append(A + t[:, None] * (B - A) + rng.normal(0, NOISE, (600, 3)))
    attach_evidence(lat, np.vstack(pts), TOL)
    assert [r["id"] for r in lat.meta["evidence"]["unbacked"]["members"]] == [2]


def test_no_candidate_from_a_plate_a_blob_scattered_noise_or_a_short_run():
    """Unexplained points that are no member: a 1 x 1 m plate, a 0.5 m blob, noise scattered through the
    tower's volume and a straight run shorter than MIN_LENGTH give no candidate; a 1.5 m run beside them
    does."""
    rng = np.random.default_rng(5)
    lat = _tower()
    pts = [_points(lat.nodes, lat.edges, rng)]
    plate = np.column_stack([1.0 + rng.random(3000), 1.0 + rng.random(3000), 4.5 + rng.normal(0, NOISE, 3000)])
    blob = np.array([1.5, 1.5, 7.5]) + rng.normal(0, 0.15, (2000, 3))
    scatter = rng.random((3000, 3)) * [3, 3, 9]
    short = np.array([0.8, 1.5, 1.5]) + (rng.random(300) * 0.8 * MIN_LENGTH)[:, None] * [1, 0, 0]
    run = np.array([0.7, 2.2, 2.0]) + (rng.random(400) * 1.5)[:, None] * [1, 0, 0]
    pts += [plate, blob, scatter, short, run + rng.normal(0, NOISE, run.shape)]
    attach_evidence(lat, np.vstack(pts), TOL)
    m = lat.meta["evidence"]["missed"]
    assert m["count"] == 1, [(c["length_m"], c["straightness"], c["a"], c["b"]) for c in m["candidates"]]
    c = m["candidates"][0]
    assert c["direction"] == "horizontal" and 1.2 < c["length_m"] < 1.6


def test_the_lists_are_bounded_and_sorted_largest_first():
    """Many missed runs: at most MAX_LISTED listed, the longest first, the summary counting all."""
    rng = np.random.default_rng(6)
    lat = _tower()
    pts = [_points(lat.nodes, lat.edges, rng, per_metre=60)]
    n_runs = MAX_LISTED + 20
    starts = np.column_stack([np.arange(n_runs) * 0.4 % 20 + 10, np.arange(n_runs) // 50 * 0.5 + 10,
                              np.zeros(n_runs)])
    lengths = 1.2 + rng.random(n_runs)
    for s, L in zip(starts, lengths):
        pts.append(s + np.linspace(0, L, 150)[:, None] * [0, 0, 1])
    attach_evidence(lat, np.vstack(pts), TOL)
    m = lat.meta["evidence"]["missed"]
    assert m["count"] == n_runs and m["listed"] == MAX_LISTED == len(m["candidates"])
    got = [c["length_m"] for c in m["candidates"]]
    assert got == sorted(got, reverse=True)
    assert m["length_m"] == pytest.approx(float(np.sum(lengths)), rel=0.05)


def test_sentence_table_header_and_preview_say_both_lists(tmp_path):
    """The quality sentence counts both lists, the text table lists them, the lattice text file's header keeps
    them (read back equal) and the preview's legend names them."""
    from towerskel.core.export.text_format import read_lattice_text, write_lattice_text
    from towerskel.core.plots.preview import legend_entries
    from towerskel.core.quality import with_evidence

    rng = np.random.default_rng(7)
    full = _tower()
    pts = _points(full.nodes, full.edges, rng)
    lat = _without(full, 5)
    lat = Lattice(lat.nodes, np.vstack([lat.edges, [[1, 4]]]), offset=OFFSET, edge_class=lat.edge_class + ["diagonal"])
    attach_evidence(lat, pts, TOL)
    ev = lat.meta["evidence"]
    text = review_text(ev)
    assert "1 straight run of" in text and "1 of the inferred members, " in text and " has points" in text and "unbacked" in text
    q = with_evidence({"verdict": "ok", "verdict_text": "ok"}, lat)
    assert q["missed_candidates"] == 1 and q["unbacked_members"] == 1 and text in q["verdict_text"]
    missed_table, unbacked_table = review_table(ev)
    assert "missed" in missed_table.splitlines()[0] and "unbacked id" in unbacked_table.splitlines()[0]
    assert f" {lat.n_edges - 1} " in f" {unbacked_table.splitlines()[2]} "
    back = read_lattice_text(write_lattice_text(lat, tmp_path / "t.txt"))
    assert back.meta["evidence"]["missed"] == ev["missed"] and back.meta["evidence"]["unbacked"] == ev["unbacked"]
    labels = [e[2] for e in legend_entries(lat)]
    assert any(s.startswith("missed candidates") and "(1)" in s for s in labels), labels
    assert any(s.startswith("unbacked") and "(1)" in s for s in labels), labels


def test_a_run_along_an_appliance_the_inventory_found_is_no_missed_member():
    """Two straight runs no member explains: the one inside a panel antenna's box (the inventory's item) is
    left out of the candidates and counted apart, the sentence and counts of the quality say the other."""
    from towerskel.core.inventory.record import ApplianceRecord
    from towerskel.core.quality import with_evidence, without_appliance_candidates

    rng = np.random.default_rng(8)
    lat = _tower()
    panel = np.array([4.0, 1.5, 7.0])  # a 1.6 m panel antenna beside the top level, facing +x
    runs = [panel + np.linspace(-0.7, 0.7, 300)[:, None] * [0, 0, 1],
            np.array([0.7, 2.2, 2.0]) + np.linspace(0, 1.5, 300)[:, None] * [1, 0, 0]]
    pts = np.vstack([_points(lat.nodes, lat.edges, rng)] + [r + rng.normal(0, NOISE, r.shape) for r in runs])
    attach_evidence(lat, pts, TOL)
    q = with_evidence({"verdict": "ok", "verdict_text": "ok"}, lat)
    assert lat.meta["evidence"]["missed"]["count"] == 2 and "2 straight runs" in q["verdict_text"]
    item = ApplianceRecord("panel", tuple(panel + OFFSET), 1.6, 0.3, 0.12, up=(0, 0, 1), boresight=(1, 0, 0))
    q2 = without_appliance_candidates(q, lat, {"items": [item.to_dict()]})
    m = lat.meta["evidence"]["missed"]
    assert m["count"] == 1 and m["appliances"] == 1 and m["candidates"][0]["direction"] == "horizontal"
    assert q2["missed_candidates"] == 1 and "1 straight run of" in q2["verdict_text"]
    assert "2 straight runs" not in q2["verdict_text"] and "2 straight runs" not in q2["evidence_text"]
