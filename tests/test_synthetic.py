"""The synthetic tower generator: geometry of the truth, the sampled cloud, files and the command."""

import math

import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.errors import ParameterError
from towerskel.core.export.text_format import read_lattice_text
from towerskel.core.io import read_cloud
from towerskel.core.lattice import MEMBER_CLASSES
from towerskel.core.score import _SegmentIndex
from towerskel.core.synthetic import (LABEL_BLOB, LABEL_GROUND, LABEL_OUTLIER, PRESETS, TowerSpec, build_tower, default_tower,
                                      get_preset, sample_cloud, truth_joints, write_tower)


def _by_class(lat, cls):
    return np.array([c == cls for c in lat.edge_class])


def _lengths(lat):
    return lat.edge_lengths()


# ------------------------------------------------------------------ the truth
def test_default_tower_matches_the_case_study():
    t = build_tower(get_preset("default"))
    spec = get_preset("default")
    z = np.array(t.meta["levels_z"])
    assert len(z) == 10 and z[0] == 0 and z[-1] == pytest.approx(35.0)  # 9 levels
    assert set(t.edge_class) == set(MEMBER_CLASSES) - {"arm"}  # a pylon's cross-arms: no telecom tower's
    legs = _by_class(t, "leg")
    assert legs.sum() == 4 * 9  # 4 legs split at each of the 9 level joints
    # ground section 4 x 3.57 m, top section 1.80 m, constant over the four upper levels
    ground = t.nodes[(np.abs(t.nodes[:, 2]) < 1e-9) & (t.node_kind == 3)]
    assert np.ptp(ground[:, 0]) == pytest.approx(4.0) and np.ptp(ground[:, 1]) == pytest.approx(3.57)
    leg_ends = t.nodes[t.edges[legs].ravel()]
    for zz in z[5:]:
        ring = np.unique(leg_ends[np.abs(leg_ends[:, 2] - zz) < 1e-9], axis=0)
        assert len(ring) == 4
        assert np.ptp(ring[:, 0]) == pytest.approx(1.80) and np.ptp(ring[:, 1]) == pytest.approx(1.80)
    ring4 = np.unique(leg_ends[np.abs(leg_ends[:, 2] - z[3]) < 1e-9], axis=0)
    assert 1.80 < np.ptp(ring4[:, 0]) < 4.0  # still tapering below the fifth level
    # antenna pole ends 3 m above the top, three arms, a ladder
    assert t.nodes[:, 2].max() == pytest.approx(spec.height + 3.0)
    items = t.meta["member_item"]
    assert items.count("arm") == 3 and items.count("antenna") == 6
    assert items.count("ladder_rail") > 100 and items.count("ladder_rung") > 100
    # true joints: structural degree >= 3; X crossings are degree-4 joints in the middle of two diagonals
    deg = t.degree()
    joints = truth_joints(t)
    assert len(joints) < 100 and np.all(deg[joints] >= 3)
    diag = t.edges[_by_class(t, "diagonal")]
    dcount = np.bincount(diag.ravel(), minlength=t.n_nodes)
    crossings = np.flatnonzero((dcount == 4) & (deg == 4))
    assert len(crossings) == 9 * 4  # one per panel and face
    # a crossing splits both diagonals into collinear halves
    c = crossings[0]
    nb = [b if a == c else a for a, b in diag if c in (a, b)]
    dirs = t.nodes[nb] - t.nodes[c]
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    assert sorted(np.round(dirs @ dirs.T, 9).ravel())[:4] == pytest.approx([-1, -1, -1, -1])
    t.validate()


def test_triangular_has_three_legs_and_y_plan_bracing():
    t = build_tower(get_preset("triangular"))
    legs = _by_class(t, "leg")
    assert legs.sum() == 3 * 9
    ground = t.nodes[np.abs(t.nodes[:, 2]) < 1e-9]
    ground_legs = np.unique(t.nodes[t.edges[legs].ravel()][np.abs(t.nodes[t.edges[legs].ravel()][:, 2]) < 1e-9], axis=0)
    assert len(ground_legs) == 3
    sides = np.linalg.norm(ground_legs - np.roll(ground_legs, 1, axis=0), axis=1)
    assert sides == pytest.approx([4.0, 4.0, 4.0])
    assert len(ground) >= 3
    plan = t.edges[_by_class(t, "plan")]
    centre_deg = np.bincount(plan.ravel(), minlength=t.n_nodes)
    assert np.all(centre_deg[centre_deg > 1] == 3)  # Y: three plan members meet on the axis


def test_k_and_single_diagonal_bracing():
    k = build_tower(get_preset("k-brace"))
    assert _by_class(k, "diagonal").sum() == 9 * 4 * 2
    assert _by_class(k, "leg").sum() == 4 * 9 * 2  # each leg split at its K joints (one per level)
    legs = k.edges[_by_class(k, "leg")]
    diag = k.edges[_by_class(k, "diagonal")]
    mid = np.flatnonzero(np.bincount(diag.ravel(), minlength=k.n_nodes) == 2)
    mid = [m for m in mid if np.bincount(legs.ravel(), minlength=k.n_nodes)[m] == 2 and k.degree()[m] == 4]
    assert len(mid) == 9 * 4  # mid-height leg joints with two diagonals: the K
    s = build_tower(get_preset("single-diagonal"))
    d = s.edges[_by_class(s, "diagonal")]
    assert len(d) == 9 * 4
    # alternating: on the front face (y < 0) the diagonals lean left and right by turns, level by level
    lo_hi = [(a, b) if s.nodes[a, 2] < s.nodes[b, 2] else (b, a) for a, b in d]
    front = sorted((s.nodes[a, 2], np.sign(s.nodes[b, 0] - s.nodes[a, 0])) for a, b in lo_hi
                   if s.nodes[a, 1] < 0 and s.nodes[b, 1] < 0)
    assert len(front) == 9
    signs = [sg for _, sg in front]
    assert all(signs[i] == -signs[i + 1] for i in range(8))


def test_mixed_bracing_per_face_and_heights():
    t = build_tower(TowerSpec(bracing=("X", "K", "single", "X"), height=20.0, taper_levels=3, straight_levels=2))
    assert len(t.meta["levels_z"]) == 6 and t.meta["levels_z"][-1] == pytest.approx(20.0)
    tall = build_tower(get_preset("tall-slender"))
    assert tall.nodes[:, 2].max() == pytest.approx(53.0)
    assert _by_class(tall, "leg").sum() == 4 * 12


def test_tilt_moves_the_axis():
    spec = TowerSpec(tilt_deg=3.0, tilt_azimuth_deg=90.0, ladder=False)
    t = build_tower(spec)
    axis = np.array(t.meta["axis"])
    assert math.degrees(math.acos(axis[2])) == pytest.approx(3.0)
    top = t.nodes[np.argmax(t.nodes[:, 2])]
    assert top[1] == pytest.approx(38.0 * math.sin(math.radians(3.0)))  # leans towards +y
    assert abs(top[0]) < 1e-9
    assert build_tower(TowerSpec()).meta["axis"] == [0.0, 0.0, 1.0]


def test_bad_specs_are_refused():
    with pytest.raises(ParameterError):
        TowerSpec(section="hexagonal")
    with pytest.raises(ParameterError):
        TowerSpec(bracing="W")
    with pytest.raises(ParameterError):
        TowerSpec(bracing=("X", "K"))
    with pytest.raises(ParameterError):
        TowerSpec(noise=-1)
    with pytest.raises(ParameterError):
        get_preset("eiffel")
    with pytest.raises(ParameterError):
        build_tower(TowerSpec(plan_levels=(12,)))
    assert set(PRESETS) >= {"default", "triangular", "k-brace", "single-diagonal", "tall-slender", "short-wide",
                            "noisy", "clean"}
    for name in PRESETS:
        build_tower(get_preset(name)).validate()


# ------------------------------------------------------------------ the cloud
SMALL = TowerSpec(height=12.0, taper_levels=2, straight_levels=1, base=(3.0, 2.8), top=(1.6, 1.6),
                  plan_levels=(2, 3), rung_spacing=0.6)


def test_cloud_is_deterministic_and_exact_in_size():
    t = build_tower(SMALL)
    a = sample_cloud(t, 30_000, seed=5)
    b = sample_cloud(t, 30_000, seed=5)
    c = sample_cloud(t, 30_000, seed=6)
    assert np.array_equal(a.xyz, b.xyz)
    assert not np.array_equal(a.xyz, c.xyz)
    for n in (1, 999, 12_345):
        assert len(sample_cloud(t, n, seed=1)) == n
    with pytest.raises(ParameterError):
        sample_cloud(t, 0)
    coloured, labels = sample_cloud(t, 30_000, seed=5, colors=True, with_labels=True)
    assert np.array_equal(coloured.xyz, a.xyz) and a.colors is None  # colours do not change the points
    assert coloured.colors.shape == (30_000, 3) and coloured.colors.dtype == np.uint8
    blue = coloured.colors[labels == LABEL_BLOB].astype(int)
    steel = coloured.colors[labels >= 0].astype(int)
    assert (blue[:, 2] - blue[:, 0]).mean() > 30 > (steel[:, 2] - steel[:, 0]).mean()


def test_points_lie_on_members_with_the_requested_noise():
    t = build_tower(SMALL)
    cloud, labels = sample_cloud(t, 40_000, seed=2, noise=0.0, blob_fraction=0.0, outlier_fraction=0.0,
                                 with_labels=True)
    assert np.all(labels >= 0)
    width = np.array(t.meta["member_width"])
    depth = np.array(t.meta["member_depth"])
    a, b = t.nodes[t.edges[labels, 0]], t.nodes[t.edges[labels, 1]]
    ab = b - a
    s = np.clip(((cloud.xyz - a) * ab).sum(1) / (ab * ab).sum(1), 0, 1)
    dist = np.linalg.norm(cloud.xyz - (a + s[:, None] * ab), axis=1)
    half_diag = np.hypot(width[labels], depth[labels]) * 0.75  # angle sections sit off-centre
    assert np.all(dist <= half_diag + 1e-9)
    assert np.median(dist / width[labels]) > 0.2  # on the surface, not on the axis
    # jitter: with 2 cm noise the spread grows by about that much
    noisy = sample_cloud(t, 40_000, seed=2, noise=0.02, blob_fraction=0.0, outlier_fraction=0.0)
    idx = _SegmentIndex(t.nodes[t.edges[:, 0]], t.nodes[t.edges[:, 1]], 0.01)
    d0, _ = idx.query(cloud.xyz, 1.0)
    d1, _ = idx.query(noisy.xyz, 1.0)
    # two of the three jitter components are across the member: mean squared distance grows by 2 sigma^2
    assert np.mean(d1 ** 2) - np.mean(d0 ** 2) == pytest.approx(2 * 0.02 ** 2, rel=0.3)


def test_blobs_outliers_density_and_gaps():
    t = build_tower(SMALL)
    n = 60_000
    cloud, labels = sample_cloud(t, n, seed=3, blob_fraction=0.05, outlier_fraction=0.01, with_labels=True)
    assert (labels == LABEL_BLOB).sum() == round(0.05 * n)
    assert (labels == LABEL_OUTLIER).sum() == round(0.01 * n)
    # mixed: the first fifth of the cloud is a fair sample of it
    head = labels[: n // 5]
    assert (head == LABEL_BLOB).mean() == pytest.approx(0.05, rel=0.25)
    assert (head == LABEL_OUTLIER).mean() == pytest.approx(0.01, rel=0.4)
    assert len(np.unique(head[head >= 0])) > 0.9 * t.n_edges
    lo, hi = t.nodes.min(0) - 1.0, t.nodes.max(0) + 1.0
    out = cloud.xyz[labels == LABEL_OUTLIER]
    assert np.all((out >= lo) & (out <= hi))
    idx = _SegmentIndex(t.nodes[t.edges[:, 0]], t.nodes[t.edges[:, 1]], 0.01)
    d_blob, _ = idx.query(cloud.xyz[labels == LABEL_BLOB], 2.0)
    assert np.median(d_blob) < 0.15  # blobs hug the members
    # density falls with height: the legs' points per square metre of surface, bottom level vs top level
    legs = np.flatnonzero(_by_class(t, "leg"))
    z = np.array(t.meta["levels_z"])
    width = np.array(t.meta["member_width"])
    level_legs = [[e for e in legs if abs(t.nodes[t.edges[e], 2].min() - z[lev]) < 1e-9] for lev in (0, 2)]

    def per_area(lab):
        return [np.isin(lab, ids).sum() / (_lengths(t)[ids] * width[ids]).sum() for ids in level_legs]

    falling = per_area(labels)
    assert falling[1] < 0.85 * falling[0]
    flat, flat_labels = sample_cloud(t, n, seed=3, density_falloff=0.0, density_variation=0.0, gap_fraction=0.0,
                                     blob_fraction=0.0, outlier_fraction=0.0, with_labels=True)
    even = per_area(flat_labels)
    assert even[1] / even[0] == pytest.approx(1.0, rel=0.1)

    # occlusion gaps: with every member gapped, long members show a stretch without points
    def longest_gap(cl, lab, e):
        a, b = t.nodes[t.edges[e]]
        s = np.sort((cl.xyz[lab == e] - a) @ (b - a) / np.dot(b - a, b - a)) * np.linalg.norm(b - a)
        return np.diff(s).max()

    long = [e for e in legs][:4]
    gapped, gl = sample_cloud(t, n, seed=4, gap_fraction=1.0, gap_length=(0.3, 0.3), blob_fraction=0.0,
                              outlier_fraction=0.0, noise=0.0, with_labels=True)
    assert all(longest_gap(gapped, gl, e) > 0.25 for e in long)
    assert all(longest_gap(flat, flat_labels, e) < 0.1 for e in long)


def test_georeferenced_tower_keeps_local_coordinates_small():
    spec = get_preset("georef").with_(ladder=False)
    cloud, truth = default_tower(20_000, seed=1, spec=spec)
    assert np.allclose(truth.offset, [500000.0, 5400000.0, 100.0])
    assert np.all(np.abs(cloud.offset) > 95) and np.abs(cloud.xyz).max() < 100
    g = cloud.global_xyz()
    assert g[:, 0].min() > 499_990 and g[:, 1].max() < 5_400_010 and g[:, 2].min() > 98


def test_write_tower_round_trip(tmp_path):
    res = write_tower(tmp_path, SMALL, n_points=5_000, seed=7)
    cloud = read_cloud(res["cloud"])
    truth = read_lattice_text(res["truth"])
    mem_cloud, mem_truth = default_tower(5_000, seed=7, spec=SMALL)
    assert len(cloud) == 5_000
    assert np.allclose(cloud.global_xyz(), mem_cloud.global_xyz(), atol=1e-9)
    assert truth.edge_class == mem_truth.edge_class
    assert np.allclose(truth.global_nodes(), mem_truth.global_nodes(), atol=1e-9)
    assert "member_width" not in truth.meta and truth.meta["spec"]["height"] == 12.0
    assert res["truth_dxf"] is not None and res["truth_dxf"].exists() and res["info"].exists()
    # a truth read back from the file still drives the sampler (spec in the header)
    assert len(sample_cloud(truth, 1000, seed=1)) == 1000


def test_generate_command(tmp_path, capsys):
    out = tmp_path / "k"
    assert main(["generate", "--preset", "k-brace", "--points", "2e4", "--seed", "3", "-o", str(out), "-q"]) == 0
    text = capsys.readouterr().out
    assert "true joints" in text and (out / "tower.ply").exists() and (out / "tower_truth.txt").exists()
    first = (out / "tower.ply").read_bytes()
    assert main(["generate", "--preset", "k-brace", "--points", "2e4", "--seed", "3", "-o", str(out), "-q"]) == 0
    assert (out / "tower.ply").read_bytes() == first  # same seed, same cloud; own outputs are replaced
    (out / "tower_truth.txt").write_text("edited by hand\n")
    assert main(["generate", "--points", "1000", "-o", str(out), "-q"]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err
    assert (out / "tower_truth.txt").read_text() == "edited by hand\n"
    assert main(["generate", "--preset", "nope", "-o", str(tmp_path / "x")]) == 2
    assert "unknown tower preset" in capsys.readouterr().err
    assert main(["generate", "--points", "0", "-o", str(tmp_path / "x")]) == 2
    assert main(["generate", "--section", "triangular", "--tilt", "2", "--noise", "0.03", "--points", "3000", "--colors",
                 "--georef", "500000", "5400000", "100", "--no-dxf", "-o", str(tmp_path / "t"), "-q"]) == 0
    t = read_lattice_text(tmp_path / "t" / "tower_truth.txt")
    assert sum(c == "leg" for c in t.edge_class) == 27 and t.meta["spec"]["tilt_deg"] == 2.0
    assert not (tmp_path / "t" / "tower_truth.dxf").exists()
    assert read_cloud(tmp_path / "t" / "tower.ply").colors is not None


def test_every_member_gets_points_in_proportion_to_its_surface():
    from towerskel.core.synthetic.members import member_geometry, perimeter

    t = build_tower(SMALL)
    n = 80_000
    _, labels = sample_cloud(t, n, seed=9, blob_fraction=0.0, outlier_fraction=0.0, gap_fraction=0.0,
                             density_falloff=0.0, density_variation=0.0, with_labels=True)
    _, _, length, width, depth, prof, _, _ = member_geometry(t)
    area = length * perimeter(prof, width, depth)
    expected = n * area / area.sum()
    got = np.bincount(labels, minlength=t.n_edges)
    big = expected >= 100
    assert big.sum() > 0.5 * t.n_edges
    assert np.all(np.abs(got[big] - expected[big]) < 5 * np.sqrt(expected[big]))  # multinomial spread
    assert np.all(got[expected >= 20] > 0)


def test_ground_around_the_base():
    t = build_tower(SMALL)
    cloud, labels = sample_cloud(t, 20_000, seed=1, ground_fraction=0.2, with_labels=True)
    g = cloud.xyz[labels == LABEL_GROUND]
    assert len(g) == 4000
    assert np.abs(g[:, 2]).max() < 0.2  # rough, but on the base plane
    assert np.ptp(g[:, 0]) > 3.0 + 2 * 2.9 and np.ptp(g[:, 1]) > 2.8 + 2 * 2.9  # 3 m beyond the base
    assert not (sample_cloud(t, 20_000, seed=1, with_labels=True)[1] == LABEL_GROUND).any()  # none by default
    with pytest.raises(ParameterError):
        sample_cloud(t, 100, ground_fraction=0.9, blob_fraction=0.2)
    assert get_preset("site").ground_fraction > 0


@pytest.mark.parametrize("field", ["height", "noise", "tilt_deg", "origin", "base", "blob_fraction", "gap_length"])
def test_non_finite_spec_values_are_refused(field):
    # NaN compares false with every bound: each number of the spec must be checked as finite
    value = {"origin": (math.nan, 0.0, 0.0), "base": (4.0, math.inf), "gap_length": (0.1, math.nan)}.get(field, math.nan)
    with pytest.raises(ParameterError, match=field):
        TowerSpec(**{field: value})


def test_generate_command_refuses_non_finite_numbers(tmp_path, capsys):
    for args in (["--points", "nan"], ["--tilt", "nan"], ["--noise", "nan"], ["--georef", "nan", "0", "0"]):
        assert main(["generate", *args, "--points" if args[0] != "--points" else "--seed", "1000", "-q",
                     "-o", str(tmp_path / "g")]) == 2, args
        err = capsys.readouterr().err
        assert err.startswith("error: ") and "Traceback" not in err, (args, err)
    assert not (tmp_path / "g").exists()


def test_sample_cloud_refuses_nan_noise():
    truth = build_tower(TowerSpec())
    for kw in ({"noise": math.nan}, {"noise": math.inf}, {"blob_fraction": math.nan}):
        with pytest.raises(ParameterError):
            sample_cloud(truth, 1000, seed=0, **kw)


def test_negative_seed_is_a_one_line_error(tmp_path, capsys):
    with pytest.raises(ParameterError, match="seed"):
        sample_cloud(build_tower(TowerSpec()), 1000, seed=-1)
    for cmd in ("generate", "demo"):
        assert main([cmd, "--points", "1000", "--seed", "-1", "-q", "-o", str(tmp_path / cmd)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: seed must be a whole number >= 0") and "Traceback" not in err
        assert not any((tmp_path / cmd).glob("*.ply"))


def test_absurd_sizes_and_point_counts_are_refused_up_front(tmp_path, capsys):
    for h in (1e-300, 0.5, 1e300):
        with pytest.raises(ParameterError, match="height"):
            TowerSpec(height=h)
    with pytest.raises(ParameterError, match="points would need"):
        sample_cloud(build_tower(TowerSpec()), 10**15, seed=0)
    for args in (["--points", "1e300"], ["--points", "1000", "--height", "1e300"], ["--points", "1000", "--height", "1e-300"]):
        assert main(["generate", *args, "-q", "-o", str(tmp_path / "g")]) == 2, args
        err = capsys.readouterr().err
        assert err.startswith("error: ") and "Traceback" not in err, (args, err)


# ------------------------------------------------------------------ calibration options (case-study preset)
def _members_distance(t, xyz):
    idx = _SegmentIndex(t.nodes[t.edges[:, 0]], t.nodes[t.edges[:, 1]], 0.01)
    return idx.query(xyz, 5.0)[0]


def test_spacing_keeps_at_most_one_tower_point_per_cube():
    from towerskel.core.voxels import voxelize

    t = build_tower(SMALL)
    n, s = 60_000, 0.04
    a, la = sample_cloud(t, n, seed=3, spacing=s, outlier_fraction=0.0, with_labels=True)
    b, _ = sample_cloud(t, n, seed=3, spacing=s, outlier_fraction=0.0, with_labels=True)
    assert len(a) == n and np.array_equal(a.xyz, b.xyz)
    assert (la == LABEL_BLOB).sum() == round(0.03 * n)  # the shares stay exact
    # one point per cube of the generator's grid: any cube of that side, however placed, meets at most 8 of them
    for shift in (0.0, 0.011, 0.027):
        counts = voxelize(a.xyz + shift, s).counts
        assert counts.max() <= 8
    plain = sample_cloud(t, n, seed=3, outlier_fraction=0.0)
    assert voxelize(plain.xyz, s).counts.max() > 20
    with pytest.raises(ParameterError, match="spacing"):
        sample_cloud(t, 100_000, seed=0, spacing=0.3, noise=0.0, blob_fraction=0.0, outlier_fraction=0.0)
    with pytest.raises(ParameterError, match="spacing"):
        TowerSpec(spacing=-0.01)


def test_merge_overlaps_thins_the_joints_only():
    t = build_tower(SMALL)
    kw = dict(noise=0.0, blob_fraction=0.0, outlier_fraction=0.0, gap_fraction=0.0, density_falloff=0.0,
              density_variation=0.0)
    plain = sample_cloud(t, 80_000, seed=1, **kw)
    merged = sample_cloud(t, 80_000, seed=1, merge_overlaps=True, **kw)
    joints = t.nodes[truth_joints(t)]

    def near_joints(c):
        from scipy.spatial import cKDTree

        return (cKDTree(joints).query(c.xyz, distance_upper_bound=0.06)[0] < 0.06).mean()

    assert near_joints(merged) < 0.75 * near_joints(plain)
    legs = _by_class(t, "leg")
    mid = t.nodes[t.edges[legs]].mean(axis=1)  # leg mid-points: no other member there

    def near_mid(c):
        from scipy.spatial import cKDTree

        return (cKDTree(mid).query(c.xyz, distance_upper_bound=0.2)[0] < 0.2).mean()

    assert near_mid(merged) == pytest.approx(near_mid(plain), rel=0.15)


def test_fuzz_moves_the_asked_share_of_member_points():
    t = build_tower(SMALL.with_(pole=False))  # no panel antennas: every surface lies within 0.1 m of its axis
    kw = dict(noise=0.0, blob_fraction=0.0, outlier_fraction=0.0)
    c0 = sample_cloud(t, 40_000, seed=2, **kw)
    c1, lab = sample_cloud(t, 40_000, seed=2, fuzz_fraction=0.1, fuzz_sigma=0.2, with_labels=True, **kw)
    assert np.all(lab >= 0)  # stray matches stay the member's points
    far0 = (_members_distance(t, c0.xyz) > 0.12).mean()
    far1 = (_members_distance(t, c1.xyz) > 0.12).mean()
    assert far0 == 0.0
    # a 3-D gaussian of 0.2 m moves a point more than about 0.15 m in ~80 % of cases: most of the 10 % end up far
    assert 0.05 < far1 < 0.1


def test_blob_and_outlier_placement_options():
    t = build_tower(SMALL)
    kw = dict(outlier_fraction=0.01, blob_fraction=0.1)
    near, ln = sample_cloud(t, 40_000, seed=4, with_labels=True, **kw)
    off, lo_ = sample_cloud(t, 40_000, seed=4, with_labels=True, blob_offset=(0.3, 0.4), blob_sigma=(0.01, 0.01),
                            blob_spacing=0.5, **kw)
    d_near = _members_distance(t, near.xyz[ln == LABEL_BLOB])
    d_off = _members_distance(t, off.xyz[lo_ == LABEL_BLOB])
    assert np.median(d_near) < 0.08 and 0.15 < np.median(d_off) < 0.45  # 40 % of the blobs sit at joints
    from towerskel.core.synthetic.clutter import Blobs
    from towerskel.core.synthetic.members import member_geometry

    structural = _by_class(t, "leg") | _by_class(t, "diagonal") | _by_class(t, "horizontal") | _by_class(t, "plan")
    metres = _lengths(t)[structural].sum()
    for spacing in (2.5, 0.5):  # one blob per that many metres of structure (when the points allow it)
        blobs = Blobs(np.random.default_rng(0), t, member_geometry(t), 0.0, 15.0, (0.01, 0.02), spacing, (0.0, 0.1),
                      100_000)
        assert len(blobs.centres) == round(metres / spacing)
    inside, li = sample_cloud(t, 40_000, seed=4, with_labels=True, outlier_margin=0.0, **kw)
    out = inside.xyz[li == LABEL_OUTLIER]
    assert np.all(out >= t.nodes.min(axis=0)) and np.all(out <= t.nodes.max(axis=0))
    with pytest.raises(ParameterError, match="blob_sigma"):
        TowerSpec(blob_sigma=(0.05, 0.01))
    with pytest.raises(ParameterError, match="unknown cloud option"):
        sample_cloud(t, 100, blob_size=3)


def test_case_study_preset_fits_the_published_box():
    spec = get_preset("case-study")
    t = build_tower(spec)
    ext = np.ptp(t.nodes, axis=0)
    assert ext[2] == pytest.approx(37.6) and ext[0] < 6.5 and ext[1] < 8.2
    cloud = sample_cloud(t, 200_000, seed=0)
    box = np.ptp(cloud.xyz, axis=0)
    assert np.all(box < [6.5, 8.2, 38.0]) and np.all(box > [6.0, 7.6, 37.6])


# ------------------------------------------------------------------ hard cases
def test_heavy_clutter_shares_are_exact():
    t = build_tower(SMALL)
    n = 50_000
    for seed in (0, 1):
        cloud, lab = sample_cloud(t, n, seed=seed, blob_fraction=0.2, outlier_fraction=0.05, with_labels=True)
        assert (lab == LABEL_BLOB).sum() == 10_000 and (lab == LABEL_OUTLIER).sum() == 2_500
        assert np.array_equal(cloud.xyz, sample_cloud(t, n, seed=seed, blob_fraction=0.2, outlier_fraction=0.05).xyz)
    # the outliers fill the box evenly: each half of the box along z holds about half of them
    out = cloud.xyz[lab == LABEL_OUTLIER]
    lo, hi = t.nodes.min(0) - 1.0, t.nodes.max(0) + 1.0
    assert (out[:, 2] < 0.5 * (lo[2] + hi[2])).mean() == pytest.approx(0.5, abs=0.05)
    p = get_preset("cluttered")
    assert p.blob_fraction == 0.2 and p.outlier_fraction == 0.05


def test_quantized_coordinates_are_multiples_of_the_quantum():
    for spec, q in ((SMALL, 0.001), (SMALL.with_(origin=(500000.0, 5400000.0, 100.0)), 0.001), (SMALL, 0.004)):
        t = build_tower(spec)
        a = sample_cloud(t, 20_000, seed=2, quantize=q)
        g = a.global_xyz() / q
        assert np.abs(g - np.round(g)).max() < 1e-4  # integers of the quantum, as LAS stores them
        raw = sample_cloud(t, 20_000, seed=2)
        assert np.abs(a.global_xyz() - raw.global_xyz()).max() <= q / 2 + 1e-6  # rounding, nothing else
        assert np.array_equal(a.xyz, sample_cloud(t, 20_000, seed=2, quantize=q).xyz)
    las = sample_cloud(build_tower(get_preset("las-mm").with_(ladder=False)), 5_000, seed=0)
    g = las.global_xyz() * 1000
    assert np.abs(g - np.round(g)).max() < 1e-3 and g[:, 0].min() > 499_990_000
    with pytest.raises(ParameterError, match="quantize"):
        TowerSpec(quantize=-0.001)


def test_density_falls_with_height_as_asked():
    t = build_tower(TowerSpec(pole=False, ladder=False))  # nine levels, nodes from 0 to 35 m
    legs = np.flatnonzero(_by_class(t, "leg"))
    z = np.array(t.meta["levels_z"]) / 35.0
    width = np.array(t.meta["member_width"])
    low = [e for e in legs if abs(t.nodes[t.edges[e], 2].min()) < 1e-9]
    high = [e for e in legs if abs(t.nodes[t.edges[e], 2].max() - 35.0) < 1e-9]
    for falloff in (0.0, 0.5, 0.8):
        _, lab = sample_cloud(t, 200_000, seed=1, density_falloff=falloff, density_variation=0.0, gap_fraction=0.0,
                              blob_fraction=0.0, outlier_fraction=0.0, with_labels=True)
        per_area = [np.isin(lab, ids).sum() / (_lengths(t)[ids] * width[ids]).sum() for ids in (low, high)]
        # the field 1 - falloff * z / H, averaged over the bottom and top levels' legs ...
        mean = [1 - falloff * (z[0] + z[1]) / 2, 1 - falloff * (z[-2] + z[-1]) / 2]
        nominal = mean[1] / mean[0]
        # ... and each member thinned against its own peak: a member's count goes with mean**2 / peak
        peak = [1.0, 1 - falloff * z[-2]]
        model = nominal * (mean[1] / peak[1]) / (mean[0] / peak[0])
        assert per_area[1] / per_area[0] == pytest.approx(model, rel=0.05)
        assert per_area[1] / per_area[0] == pytest.approx(nominal, rel=0.12)


def test_vegetation_clumps_around_the_feet_and_not_in_the_truth():
    from towerskel.core.synthetic import LABEL_VEGETATION

    spec = SMALL.with_(vegetation_fraction=0.1, ground_fraction=0.1)
    t = build_tower(spec)
    assert t.n_edges == build_tower(SMALL).n_edges  # bushes are not members
    cloud, lab = sample_cloud(t, 40_000, seed=3, with_labels=True, colors=True)
    assert np.array_equal(cloud.xyz, sample_cloud(t, 40_000, seed=3).xyz)
    veg = cloud.xyz[lab == LABEL_VEGETATION]
    assert len(veg) == 4_000 and (lab == LABEL_GROUND).sum() == 4_000
    assert veg[:, 2].min() >= -1e-9 and veg[:, 2].max() <= 2.0 + 1e-9
    feet = t.nodes[np.unique(t.edges[_by_class(t, "leg")])]
    feet = feet[feet[:, 2] < 0.1]
    d = np.min(np.linalg.norm(veg[:, None, :2] - feet[None, :, :2], axis=2), axis=1)
    assert d.max() < 1.5 + 0.8 + 1e-9 and np.median(d) < 1.2
    green = cloud.colors[lab == LABEL_VEGETATION].astype(int)
    assert (green[:, 1] - green[:, 0]).mean() > 30
    with pytest.raises(ParameterError, match="vegetation_fraction"):
        TowerSpec(vegetation_fraction=0.5, ground_fraction=0.5)


def test_top_missing_above_the_cut():
    cut = 7.0
    t = build_tower(SMALL.with_(cut_height=cut))
    full = build_tower(SMALL)
    assert t.nodes[:, 2].max() == pytest.approx(cut) and t.n_edges < full.n_edges
    assert t.meta["partial"]["members_left_out"] > 0
    legs = t.edges[_by_class(t, "leg")]
    tops = t.nodes[legs].reshape(-1, 3)
    assert np.sum(np.abs(tops[:, 2] - cut) < 1e-9) >= 4  # every leg ends at the cut
    cloud, lab = sample_cloud(t, 30_000, seed=1, outlier_fraction=0.0, noise=0.01, with_labels=True)
    member = cloud.xyz[lab >= 0]
    assert member[:, 2].max() < cut + 0.1  # no points above the cut (jitter and section aside)
    t.validate()
    with pytest.raises(ParameterError, match="cut_height"):
        TowerSpec(cut_height=0.0)


def test_missing_face_has_no_points_and_no_truth():
    from scipy.spatial import cKDTree

    full = build_tower(SMALL)
    t = build_tower(SMALL.with_(missing_face=1))
    # face 1 joins legs 1 and 2 (+x side): its bracing mid-points, away from the legs
    cls = np.array(full.edge_class)
    mids = full.nodes[full.edges].mean(axis=1)
    xface = (cls != "leg") & (cls != "plan") & (cls != "other") & (mids[:, 0] > 0.5 * 1.6 - 0.05) \
        & (np.abs(mids[:, 1]) < 0.3)
    assert xface.sum() > 0
    tree = cKDTree(t.nodes[t.edges].mean(axis=1))
    assert np.all(tree.query(mids[xface])[0] > 0.05)  # those members are not in the truth
    assert _by_class(t, "leg").sum() == _by_class(full, "leg").sum()  # the legs stay
    cloud = sample_cloud(t, 40_000, seed=2, outlier_fraction=0.0, blob_fraction=0.0)
    assert np.array_equal(cloud.xyz, sample_cloud(t, 40_000, seed=2, outlier_fraction=0.0, blob_fraction=0.0).xyz)
    assert np.all(cKDTree(cloud.xyz).query(mids[xface])[0] > 0.1)  # no points there
    kept = sample_cloud(full, 40_000, seed=2, outlier_fraction=0.0, blob_fraction=0.0)
    assert np.all(cKDTree(kept.xyz).query(mids[xface])[0] < 0.05)
    with pytest.raises(ParameterError, match="missing_face"):
        TowerSpec(missing_face=4)
    with pytest.raises(ParameterError, match="missing_face"):
        TowerSpec(section="triangular", base=(4.0, 4.0), missing_face=3)


def test_random_towers_cover_the_real_world_family():
    from towerskel.core.synthetic.family import random_spec

    specs = [random_spec(s) for s in range(40)]
    assert random_spec(7) == random_spec(7) and random_spec(7) != random_spec(8)
    assert all(20 <= s.height <= 60 for s in specs)
    assert {s.section for s in specs} == {"square", "rectangular", "triangular"}
    patterns = {b for s in specs for b in s.bracing}
    assert patterns == {"X", "K", "single"}
    assert any(len(set(s.bracing)) > 1 for s in specs)  # mixed per face
    assert len({s.n_levels for s in specs}) > 8 and {s.profile for s in specs} == {"angle", "round", "box"}
    widths = [s.base[0] for s in specs]
    assert min(widths) < 4 < 7 < max(widths)
    for s in specs[:10]:
        build_tower(s).validate()
    # the preset gives the cloud's look, the seed the shape
    cs = random_spec(3, base=get_preset("case-study"))
    assert cs.spacing == 0.012 and cs.noise == 0.03 and cs.height == random_spec(3).height
    with pytest.raises(ParameterError, match="seed"):
        random_spec(-1)


def test_generate_command_hard_case_options(tmp_path, capsys):
    out = tmp_path / "r"
    args = ["generate", "--random-tower", "--seed", "4", "--points", "3e4", "--quantize", "0.001", "--vegetation",
            "0.05", "--blobs", "0.2", "--outliers", "0.05", "--cut-height", "12", "--missing-face", "0", "--no-dxf",
            "-o", str(out), "-q"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "random 4" in text and "nothing above 12 m" in text and "face 0 missing" in text
    truth = read_lattice_text(out / "tower_truth.txt")
    spec = truth.meta["spec"]
    assert spec["cut_height"] == 12.0 and spec["missing_face"] == 0 and spec["quantize"] == 0.001
    assert truth.global_nodes()[:, 2].max() < 12.1  # the cut is along the axis (this tower leans a little)
    g = read_cloud(out / "tower.ply").global_xyz() * 1000
    assert np.abs(g - np.round(g)).max() < 1e-3
    first = (out / "tower.ply").read_bytes()
    assert main(args) == 0 and (out / "tower.ply").read_bytes() == first
    assert main(["generate", "--points", "1000", "--missing-face", "7", "-o", str(tmp_path / "x"), "-q"]) == 2
    assert "missing_face" in capsys.readouterr().err


def test_memory_plan_for_large_clouds(monkeypatch):
    from towerskel.core.synthetic.sampling import sampling_bytes

    spec = get_preset("default")
    # 60 M points (measured: 1.6 GB to sample, 3.2 GB with colours) are planned within 6 GB ...
    assert sampling_bytes(60_000_000, spec) <= 3e9 and sampling_bytes(60_000_000, spec, colors=True) <= 6e9
    assert sampling_bytes(500_000, spec) < sampling_bytes(60_000_000, spec)
    # ... a minimum spacing needs its candidate rounds, and a machine too small says so in one line
    assert sampling_bytes(60_000_000, get_preset("case-study")) > 6e9
    monkeypatch.setenv("TOWERSKEL_MEMORY_LIMIT_GB", "6")
    with pytest.raises(ParameterError, match="points would need about"):
        sample_cloud(build_tower(get_preset("case-study")), 60_000_000, seed=0)
    assert len(sample_cloud(build_tower(SMALL), 500_000, seed=0)) == 500_000
