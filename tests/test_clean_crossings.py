"""Where the diagonals of an X panel cross: the joint at the true crossing.

The thinned skeleton of two members crossing at a small angle is not one junction at
the crossing: it is two junctions joined by a bridge along the bisector, or one
junction off the crossing, with every half of a diagonal ending in a bent stub.  The
clean lattice must still make each diagonal one straight member through the crossing
and put the joint where the members' lines meet, weighing each line by how well it is
known there.
"""

import numpy as np

from towerskel.core.clean import CleanParams, clean_lattice
from towerskel.core.clean.geometry import intersect_lines
from towerskel.core.clean.joints import joint_point
from towerskel.core.clean.members import Members
from towerskel.core.cloud import PointCloud
from towerskel.core.lattice import NODE_JOINT, Lattice
from towerskel.core.pipeline import PipelineParams, run_pipeline
from towerskel.core.synthetic import sample_cloud

R = 0.05  # voxel side of the raw graphs


def tapered_x_panel():
    """One face of a square tower tapering from 1.4 m to 1.1 m over 4 m: legs leaning in x
    and y (the face plane inclined by 2 degrees), X diagonals crossing at 40 degrees, and
    horizontals.  Returns the truth lattice (the generator's angle sections by class) and the
    crossing point."""
    BL, BR = np.array([-0.7, -0.7, 0.0]), np.array([0.7, -0.7, 0.0])
    TL, TR = np.array([-0.55, -0.55, 4.0]), np.array([0.55, -0.55, 4.0])
    d1, d2 = TR - BL, TL - BR
    t = np.linalg.lstsq(np.stack([d1, -d2], axis=1), BR - BL, rcond=None)[0]
    X = BL + t[0] * d1
    nodes = np.array([BL, BR, TL, TR, X])
    edges = np.array([(0, 2), (1, 3), (0, 4), (4, 3), (1, 4), (4, 2), (0, 1), (2, 3)])
    classes = ["leg", "leg", "diagonal", "diagonal", "diagonal", "diagonal", "horizontal", "horizontal"]
    return Lattice(nodes, edges, edge_class=classes), X


def _nearest_joint(truth, X, points: int, seed: int, r: float):
    """The panel sampled (the generator's sampling: angle sections, 1.5 cm jitter, 3 % blobs, 0.5 %
    outliers, uneven density), its pipeline at ``r`` and its cleaning: (distance of the clean node nearest
    the crossing ``X``, its degree, its kind)."""
    cloud = sample_cloud(truth, points, seed=seed, gap_fraction=0.0)
    res = run_pipeline(cloud, PipelineParams(resolution=r, threshold=3))
    lat = clean_lattice(res.lattice, cloud, CleanParams(classify=False))
    d = np.linalg.norm(lat.nodes + lat.offset - X, axis=1)
    i = int(d.argmin())
    return float(d[i]), int(lat.degree()[i]), lat.node_kind[i]


def test_tapered_x_panel_crossing_joint_lands_within_1_cm():
    truth, X = tapered_x_panel()
    for seed in range(5):
        d, degree, kind = _nearest_joint(truth, X, 40_000, seed, R)
        assert d < 0.01, f"seed {seed}: crossing joint {d:.3f} m from the truth"
        # both diagonals pass through it: a joint of four edges
        assert degree == 4 and kind == NODE_JOINT


def back_to_back_x_panel(width, packing):
    """The tapered face of :func:`tapered_x_panel` with its diagonals angles of ``width`` bolted back to
    back (the generator's rule, :mod:`towerskel.core.synthetic.crossings`): one on the outer side of the
    face, one on the inner side, their axes ``width / 2 + packing`` apart at the crossing, which the
    truth puts at the midpoint.  Returns the truth and the crossing."""
    from towerskel.core.synthetic.crossings import back_to_back, flange_hint, outward_normal

    truth, X = tapered_x_panel()
    BL, BR, TL, TR = truth.nodes[:4]
    normal = outward_normal(BL, BR, TL, TR)
    shifts = back_to_back(normal, width, width, packing)
    k = truth.n_edges
    widths, hints, offsets = [0.1, 0.1] + [width] * 4 + [0.07, 0.07], np.zeros((k, 3)), np.zeros((k, 2, 3))
    for e, (a, b) in enumerate(truth.edges):
        if truth.edge_class[e] != "diagonal":
            continue
        diag = 0 if {a, b} & {0, 3} else 1  # BL-TR on the outer side, BR-TL on the inner side
        hints[e] = flange_hint(normal if diag == 0 else -normal, truth.nodes[b] - truth.nodes[a])
        offsets[e] = shifts[diag]
    truth.meta.update(member_width=widths, member_depth=widths, member_profile=["angle"] * k,
                      member_uhint=hints.tolist(), member_end_offset=offsets.tolist())
    return truth, X


def test_back_to_back_crossing_farther_apart_than_the_line_tolerance_gets_its_joint():
    # 15 cm angles bolted back to back with a 3 cm packing: axes 10.5 cm apart, beyond the line tolerance
    # at 5 cm voxels (10 cm), within their sections' reach; the joint is at the midpoint and splits both
    # diagonals (before: no joint there, or one on a single diagonal 7 cm or more off)
    truth, X = back_to_back_x_panel(0.15, 0.03)
    for seed in range(3):
        d, degree, kind = _nearest_joint(truth, X, 60_000, seed, 0.05)
        assert d < 0.02, f"seed {seed}: crossing joint {d:.3f} m from the truth"
        assert degree == 4 and kind == NODE_JOINT


def _path(a, b, step=R):
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(int(np.ceil(np.linalg.norm(b - a) / step)), 1)
    return a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a)


def _raw(nodes, chains):
    """A raw skeleton graph: ``chains`` = [(node, node, via points)], each a voxel-step path."""
    nodes = np.asarray(nodes, float)
    paths = []
    for a, b, via in chains:
        pts = [nodes[a], *map(np.asarray, via), nodes[b]]
        paths.append(np.vstack([_path(p, q)[: -1] for p, q in zip(pts[:-1], pts[1:])] + [pts[-1][None]]))
    return Lattice(nodes, np.array([(a, b) for a, b, _ in chains]), edge_paths=paths, meta={"resolution": R})


def _tubes(segments, n_per_m=3000, radius=0.03, noise=0.004, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for a, b in segments:
        a, b = np.asarray(a, float), np.asarray(b, float)
        L = np.linalg.norm(b - a)
        d = (b - a) / L
        u = np.cross(d, [0.3, 0.5, 0.8]); u /= np.linalg.norm(u); v = np.cross(d, u)
        t, ang = rng.random(int(n_per_m * L)), rng.random(int(n_per_m * L)) * 2 * np.pi
        p = a + t[:, None] * (b - a) + radius * (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v)
        out.append(p + rng.normal(0, noise, p.shape))
    return PointCloud(np.vstack(out))


def test_the_halves_of_a_diagonal_through_two_junctions_are_one_member():
    # X at 33 degrees; the skeleton meets in two junctions 15 cm below and above the crossing,
    # joined by a vertical bridge: each diagonal's lower half ends at one, its upper half at the other
    A = ((-0.6, 0, 0), (0.6, 0, 4))
    B = ((0.6, 0, 0), (-0.6, 0, 4))
    nodes = [A[0], B[0], A[1], B[1], (0, 0, 1.85), (0, 0, 2.15)]
    raw = _raw(nodes, [(0, 4, []), (1, 4, []), (4, 5, []), (5, 2, []), (5, 3, [])])
    lat = clean_lattice(raw, _tubes([A, B]), CleanParams(classify=False))
    assert lat.meta["clean_stats"]["members_kept"] == 2  # not four halves
    d = np.linalg.norm(lat.nodes - (0, 0, 2), axis=1)
    assert d.min() < 0.01 and lat.degree()[d.argmin()] == 4
    assert lat.n_edges == 4 and lat.n_nodes == 5


def test_a_leg_bent_at_a_joint_spread_over_its_height_stays_two_members():
    # a leg bent by 2.5 degrees at z = 3 (a taper break), the joint's skeleton strung along the leg
    # (junctions at 2.85 and 3.15 joined by a piece of leg) where horizontals arrive: one member
    # crossing nothing, so the leg is not merged through it (a straight line would miss the bend)
    bend, top = np.array([0, 0, 3.0]), np.array([0.13, 0, 6.0])
    segments = [((0, 0, 0), bend), (bend, top), (bend, (-1.5, 0, 3)), (bend, (0, 1.5, 3))]
    nodes = [(0, 0, 0), top, (-1.5, 0, 3), (0, 1.5, 3), (0, 0, 2.85), (0.0065, 0, 3.15)]
    raw = _raw(nodes, [(0, 4, []), (4, 5, [bend]), (5, 1, []), (4, 2, []), (5, 3, [])])
    lat = clean_lattice(raw, _tubes(segments), CleanParams(classify=False))
    assert lat.meta["clean_stats"]["members_kept"] == 4
    d = np.linalg.norm(lat.nodes - bend, axis=1)
    assert d.min() < 0.01 and lat.degree()[d.argmin()] == 4


def test_a_poorly_known_line_does_not_pull_the_joint():
    # two long members well fitted through the origin, and a short one (few points, 0.6 m away,
    # 2 degrees off) whose line passes 6 cm from it: the equal-weight intersection is pulled
    # centimetres off, the weighted one is not
    centre = np.array([[0.0, 0.0, -1.0], [-0.8, 0.0, 0.0], [0.0, 0.6, 0.06]])
    dirs = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, np.cos(0.035), np.sin(0.035)]])
    n = np.array([300.0, 250.0, 15.0])
    length = np.array([2.5, 2.0, 0.3])
    m = Members(piece_member=np.arange(3), centre=centre, dir=dirs, tmin=-length / 2, tmax=length / 2, support=n,
                along_var=length ** 2 / 12, across_var=np.full(3, 0.02 ** 2))
    plain = intersect_lines(centre, dirs)
    weighted = joint_point(m, [0, 1, 2], plain, floor=0.005)
    assert np.linalg.norm(plain) > 0.015
    assert np.linalg.norm(weighted) < 0.005
    # a line is known worst far beyond its points
    var = m.line_variance([2, 2], np.array([[0, 0.6, 0.06], [0, -0.6, 0.0]]))
    assert var[1] > 10 * var[0]


def _members(lines, rms):
    """Members from ``lines`` = [(centre, direction, tmin, tmax, points)], ``rms`` the spread of each's points."""
    c = np.array([ln[0] for ln in lines], float)
    d = np.array([ln[1] for ln in lines], float)
    d /= np.linalg.norm(d, axis=1)[:, None]
    lo, hi = np.array([ln[2] for ln in lines], float), np.array([ln[3] for ln in lines], float)
    return Members(piece_member=np.arange(len(lines)), centre=c, dir=d, tmin=lo, tmax=hi,
                   support=np.array([ln[4] for ln in lines], float),
                   along_var=(hi - lo) ** 2 / 12 + (0.5 * (hi + lo)) ** 2, across_var=np.asarray(rms, float) ** 2)


def test_crossing_members_meet_within_their_widths():
    from towerskel.core.clean.joints import pair_candidates

    p = CleanParams().resolved(0.04)  # line tolerance 8 cm
    a = np.radians(20)
    up_a, up_b = (np.sin(a), 0, np.cos(a)), (-np.sin(a), 0, np.cos(a))
    # two diagonals crossing at 40 degrees, their lines 9 cm apart
    A, B = ((0, 0.045, 0), up_a, -1.5, 1.5, 3000), ((0, -0.045, 0), up_b, -1.5, 1.5, 3000)
    keep = np.ones(2, bool)
    i, j, x = pair_candidates(_members([A, B], [0.065, 0.065]), keep, p)  # 15 cm angles: they touch
    assert list(zip(i, j)) == [(0, 1)] and np.allclose(x, 0, atol=1e-9)  # the midpoint
    assert len(pair_candidates(_members([A, B], [0.02, 0.02]), keep, p)[0]) == 0  # 5 cm ones do not
    # nor does a member with a wide spread (a blob's) with a narrow one: the narrower width counts
    assert len(pair_candidates(_members([A, B], [0.12, 0.02]), keep, p)[0]) == 0
    # one ending 0.3 m short of the crossing still reaches it; 1.5 m short is too far (beyond max_gap)
    for tmin, found in ((0.3, 1), (1.5, 0)):
        B2 = ((0, -0.045, 0), up_b, tmin, 2.5, 3000)
        assert len(pair_candidates(_members([A, B2], [0.065, 0.065]), keep, p)[0]) == found
    # nearly parallel members (8 degrees) are no crossing
    C = ((0, -0.045, 0), (np.sin(np.radians(28)), 0, np.cos(np.radians(28))), -1.5, 1.5, 3000)
    assert len(pair_candidates(_members([A, C], [0.065, 0.065]), keep, p)[0]) == 0


def test_a_crossing_joint_is_the_midpoint_of_the_lines_even_with_a_diagonal_cut_at_it():
    from towerskel.core.clean.joints import crossing_lines

    p = CleanParams().resolved(0.05)
    a = np.radians(20)
    ua, ub = np.array([np.sin(a), 0, np.cos(a)]), np.array([-np.sin(a), 0, np.cos(a)])
    off = np.array([0, 0.05, 0])  # the axes pass 10 cm apart; the crossing is at the origin
    # diagonal A runs through (many points); diagonal B is two halves ending 0.2 m short of the crossing,
    # the upper one fitted 5 degrees off its axis (a bent end), its centroid on it
    bent = ub * np.cos(np.radians(5)) + np.cross(ub, [0, 1, 0]) * np.sin(np.radians(5))
    lines = [(off, ua, -1.5, 1.5, 6000), (-off - 0.9 * ub, ub, -0.7, 0.7, 1500), (-off + 0.9 * ub, bent, -0.7, 0.7, 800)]
    m = _members(lines, [0.06, 0.06, 0.06])
    ms = [0, 1, 2]
    groups, _, _, _ = crossing_lines(m, ms, np.zeros(3), p)
    assert sorted(groups) == [(0,), (1, 2)]  # the halves are one line
    x = joint_point(m, ms, np.zeros(3), 0.005, p)
    assert np.linalg.norm(x) < 0.005
    plain = joint_point(m, ms, np.zeros(3), 0.005)  # each half on its own, the better-known line wins
    assert np.linalg.norm(plain) > 0.02
