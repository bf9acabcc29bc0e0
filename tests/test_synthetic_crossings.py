"""The generator's crossings of X bracing: diagonals bolted back to back, one cut at the crossing, a
horizontal or a redundant member through it, and the family of X-braced tapered towers."""

import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.errors import ParameterError
from towerskel.core.export.text_format import read_lattice_text
from towerskel.core.synthetic import PRESETS, TowerSpec, build_tower, get_preset, sample_cloud
from towerskel.core.synthetic.family import random_spec, x_tower_spec
from towerskel.core.synthetic.members import member_geometry


def _crossings(t):
    """Truth nodes where the diagonals of an X cross: four or more diagonals, no leg."""
    cls = np.asarray(t.edge_class, dtype=object)
    count = lambda c: np.bincount(t.edges[cls == c].ravel(), minlength=t.n_nodes)  # noqa: E731
    return np.flatnonzero((count("diagonal") >= 4) & (count("leg") == 0))


def _axes_at(t, node):
    """The physical axes (point, unit direction) of the diagonal halves (item 'diagonal') meeting at ``node``,
    grouped in the two diagonals: ([(a, u), (a, u)], [(a, u), (a, u)])."""
    g = member_geometry(t)
    item = np.asarray(t.meta["member_item"])
    es = np.flatnonzero((t.edges == node).any(axis=1) & (item == "diagonal"))
    assert len(es) == 4
    u = g.d[es] / g.length[es, None]
    first = [k for k in range(4) if abs(abs(u[k] @ u[0]) - 1) < 1e-9]
    other = [k for k in range(4) if k not in first]
    return [(g.a[es[k]], u[k], es[k]) for k in first], [(g.a[es[k]], u[k], es[k]) for k in other]


def _closest(p, u, q, v):
    w = p - q
    b, d, e = u @ v, u @ w, v @ w
    den = 1 - b * b
    s, t = (b * e - d) / den, (e - b * d) / den
    return p + s * u, q + t * v


def test_back_to_back_diagonals_pass_each_other_out_of_the_face_plane():
    spec = TowerSpec(diagonal_width=0.15, diagonal_width_top=0.06, crossing_back_to_back=1.0, ladder=False,
                     pole=False)
    t = build_tower(spec)
    cross = _crossings(t)
    assert len(cross) == 9 * 4
    lo, hi = spec.crossing_packing
    seps = []
    for x in cross:
        (a1, a2), (b1, b2) = _axes_at(t, x)
        # each diagonal is one straight line through both its halves (shifted parallel to the face)
        for (p, u, _), (q, v, _) in ((a1, a2), (b1, b2)):
            assert abs(abs(u @ v) - 1) < 1e-9
            r = q - p
            assert np.linalg.norm(r - (r @ u) * u) < 1e-9
        qa, qb = _closest(a1[0], a1[1], b1[0], b1[1])
        sep = np.linalg.norm(qa - qb)
        w = t.meta["member_width"][a1[2]]
        assert 0.5 * w + lo - 1e-9 <= sep <= 0.5 * w + hi + 1e-9  # (w + w) / 4 + packing
        # the truth crossing is the midpoint of the axes' closest approach
        assert np.linalg.norm(0.5 * (qa + qb) - t.nodes[x]) < 1e-9
        seps.append(sep)
    assert min(seps) < 0.06 and max(seps) > 0.09  # 6 cm angles at the top, 15 cm at the base
    # the outer diagonal's outstanding flange points out, the inner one's in: on the sampled cloud the
    # two diagonals' points lie on their own sides of the face plane near the crossing
    cloud, lab = sample_cloud(t, 300_000, seed=1, with_labels=True, noise=0.002, blob_fraction=0.0,
                              outlier_fraction=0.0, gap_fraction=0.0)
    xyz = cloud.xyz + cloud.offset - t.offset
    x = cross[0]
    (a1, _), (b1, _) = _axes_at(t, x)
    n = np.cross(a1[1], b1[1])
    n /= np.linalg.norm(n)
    for (p, u, e), sign in ((a1, 1), (b1, -1)):
        pts = xyz[lab == e]
        side = (pts - t.nodes[x]) @ n
        off = (p - t.nodes[x]) @ n
        assert np.sign(np.median(side)) == np.sign(off)  # the axis's side is where its points are
    assert np.sign((a1[0] - t.nodes[x]) @ n) != np.sign((b1[0] - t.nodes[x]) @ n)


def test_a_split_diagonal_stops_at_the_continuous_ones_edge():
    spec = TowerSpec(crossing_split=1.0, ladder=False, pole=False)
    t = build_tower(spec)
    cross = _crossings(t)
    cloud, lab = sample_cloud(t, 400_000, seed=2, with_labels=True, noise=0.0, blob_fraction=0.0,
                              outlier_fraction=0.0, gap_fraction=0.0)
    xyz = cloud.xyz + cloud.offset - t.offset
    g = member_geometry(t)
    w = spec.diagonal_width
    for x in cross[:8]:
        halves = _axes_at(t, x)
        is_cut = [np.linalg.norm(np.asarray(t.meta["member_end_offset"])[h[0][2]][1]) > 0 for h in halves]
        cut = [h for h, c in zip(halves, is_cut) if c]
        whole = [h for h, c in zip(halves, is_cut) if not c]
        assert len(cut) == 1 and len(whole) == 1
        (p, u, _), (q, v, _) = whole[0][0], cut[0][0]
        assert np.linalg.norm(np.subtract(*_closest(p, u, q, v))) < 1e-9  # coplanar
        for _, _, e in cut[0]:
            # the cut half's axis ends short of the crossing, at the continuous one's edge
            end = g.a[e] + g.d[e]
            gap = np.linalg.norm(end - t.nodes[x])
            s = np.sqrt(1 - (u @ v) ** 2)
            assert gap == pytest.approx(0.5 * w / s + 0.01)
            pts = xyz[lab == e]
            assert np.linalg.norm(pts - t.nodes[x], axis=1).min() > gap - 0.75 * w  # its section's reach
        for _, _, e in whole[0]:
            assert np.linalg.norm(xyz[lab == e] - t.nodes[x], axis=1).min() < 0.05


def test_horizontal_and_redundant_members_through_the_crossing():
    t = build_tower(TowerSpec(crossing_horizontal=0.5, crossing_redundant=0.5, ladder=False, pole=False))
    cls = np.asarray(t.edge_class, dtype=object)
    item = np.asarray(t.meta["member_item"])
    cross = _crossings(t)
    assert len(cross) == 9 * 4
    n_h = n_r = 0
    for x in cross:
        inc = np.flatnonzero((t.edges == x).any(axis=1))
        kinds = sorted(item[inc])
        if "horizontal" in kinds:
            n_h += 1
            assert kinds == ["diagonal"] * 4 + ["horizontal"] * 2
            ends = [b if a == x else a for a, b in t.edges[inc[item[inc] == "horizontal"]]]
            # level with the crossing, on the legs (a joint of each leg there), through the crossing
            assert all(abs(t.nodes[e, 2] - t.nodes[x, 2]) < 1e-9 for e in ends)
            for e in ends:
                legs = np.flatnonzero((t.edges == e).any(axis=1) & (cls == "leg"))
                assert len(legs) == 2
            u, v = t.nodes[ends[0]] - t.nodes[x], t.nodes[ends[1]] - t.nodes[x]
            assert np.linalg.norm(np.cross(u, v)) < 1e-9 and u @ v < 0
        elif kinds == ["diagonal"] * 4:  # a redundant member needs a horizontal below: none at the ground
            assert t.nodes[x, 2] < t.meta["levels_z"][1]
        else:
            n_r += 1
            assert kinds == ["diagonal"] * 4 + ["redundant"] * 2
            ends = [b if a == x else a for a, b in t.edges[inc[item[inc] == "redundant"]]]
            for e in ends:  # in the middle of a horizontal: a T-joint of two horizontal halves
                h = np.flatnonzero((t.edges == e).any(axis=1) & (cls == "horizontal"))
                assert len(h) == 2
    assert n_h > 5 and n_r > 5
    assert cls[item == "redundant"].tolist() == ["diagonal"] * int((item == "redundant").sum())


def test_no_variety_leaves_the_truth_and_the_cloud_as_they_were():
    for name, spec in PRESETS.items():
        if name == "bolted-x":
            continue
        t = build_tower(spec)
        assert not np.any(np.asarray(t.meta["member_end_offset"]))
    # the variety is drawn from its own seed: the same panels, whatever the cloud's seed
    a, b = build_tower(get_preset("bolted-x")), build_tower(get_preset("bolted-x"))
    assert np.array_equal(a.nodes, b.nodes) and np.array_equal(a.meta["member_end_offset"], b.meta["member_end_offset"])
    c = build_tower(get_preset("bolted-x", crossing_seed=1))
    assert not np.array_equal(a.meta["member_end_offset"], c.meta["member_end_offset"])


def test_x_tower_family():
    seps, ratios = [], []
    for seed in range(8):
        s = x_tower_spec(seed)
        assert s == x_tower_spec(seed)
        assert set(s.bracing) == {"X"} and s.profile == "angle"
        assert min(s.top) <= 0.6 * min(s.base) + 0.005  # tapered faces (sizes rounded to 1 cm)
        assert 0.05 <= s.diagonal_width_top <= s.diagonal_width <= 0.15
        ratios.append(s.base[0] / s.top[0])
        t = build_tower(s)
        cross = _crossings(t)
        assert len(cross) >= 5 * (3 if s.section == "triangular" else 4)
        for x in cross:
            (a1, _), (b1, _) = _axes_at(t, x)
            qa, qb = _closest(a1[0], a1[1], b1[0], b1[1])
            seps.append(np.linalg.norm(qa - qb))
    seps = np.array(seps)
    back = seps[seps > 1e-6]
    assert 0.2 < len(back) / len(seps) < 0.95
    assert back.min() >= 0.03 and back.max() <= 0.10 and np.ptp(back) > 0.03  # 3-10 cm apart
    assert max(ratios) / min(ratios) > 1.5
    # the random family keeps its towers; with a preset's crossings it draws them by the seed
    assert random_spec(3).crossing_back_to_back == 0
    r = random_spec(3, base=get_preset("bolted-x"))
    assert r.crossing_back_to_back == 0.7 and r.crossing_seed == 3


def test_bad_crossing_options_are_refused_in_one_line():
    for kw in ({"crossing_split": 1.5}, {"crossing_back_to_back": 0.7, "crossing_split": 0.5},
               {"crossing_horizontal": -0.1}, {"crossing_packing": (0.02, 0.01)}, {"crossing_seed": -1},
               {"diagonal_width_top": 0.0}):
        with pytest.raises(ParameterError) as e:
            TowerSpec(**kw)
        assert "\n" not in str(e.value) and next(iter(kw)) in str(e.value)


def test_generate_x_tower(tmp_path):
    out = tmp_path / "x"
    assert main(["generate", "--x-tower", "--seed", "4", "--points", "20000", "-o", str(out), "-q", "--no-dxf"]) == 0
    truth = read_lattice_text(out / "tower_truth.txt")
    assert truth.meta["spec"]["crossing_seed"] == 4 and truth.meta["spec"]["crossing_back_to_back"] > 0
    assert "member_end_offset" not in truth.meta  # the per-member lists stay out of the file
    assert len(_crossings(truth)) > 0
    assert main(["generate", "--x-tower", "--random-tower", "-o", str(tmp_path / "y"), "-q"]) == 2
    assert main(["generate", "--x-tower", "--pylon", "donau", "-o", str(tmp_path / "z"), "-q"]) == 2
