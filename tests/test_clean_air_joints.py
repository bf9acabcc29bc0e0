"""Joints in the air (core.clean.joints.drop_joints_in_air): lines extended across open space do not meet.

The default tower's three antenna arms hang off three faces of its top at 33 m; their lines, each
extended up to ``max_gap`` beyond its end, met in the middle of the tower, where nothing is, and the
clean lattice drew each arm on through the tower to that joint: three members the points do not back
(found on the default tower with light appliances, seed 1, 1 M points).  Such a joint, where every
member reaches from beyond its end and the cloud is empty, is dropped; the arms end at their points.
"""

import numpy as np

from towerskel.core.clean import CleanParams, clean_lattice
from towerskel.core.clean.joints import drop_joints_in_air
from towerskel.core.clean.members import Members
from towerskel.core.evidence import attach_evidence, inferred_mask, measure_tolerance
from towerskel.core.pipeline import PipelineParams, run_pipeline
from towerskel.core.synthetic import default_tower, get_preset


def _members(lines):
    """Members from (start, end) pairs: each line from its start to its end."""
    a = np.array([s for s, _ in lines], dtype=float)
    b = np.array([e for _, e in lines], dtype=float)
    length = np.linalg.norm(b - a, axis=1)
    return Members(piece_member=np.arange(len(lines)), centre=a, dir=(b - a) / length[:, None],
                   tmin=np.zeros(len(lines)), tmax=length, support=np.full(len(lines), 100))


def _points_along(a, b, n=200):
    return np.linspace(a, b, n)


def test_joint_in_the_air_dropped_joint_with_points_kept():
    p = CleanParams().resolved(0.05)
    # two arms ending 0.9 m short of where their lines cross (0, 0, 0), each held at its outer end by a
    # mount (a member across it there)
    arms = [((-2.0, 0, 0), (-0.9, 0, 0)), ((0, -2.0, 0), (0, -0.9, 0))]
    mounts = [((-2.0, -1.0, 0), (-2.0, 1.0, 0)), ((-1.0, -2.0, 0), (1.0, -2.0, 0))]
    m = _members(arms + mounts)
    pos = np.array([[0.0, 0, 0], [-2.0, 0, 0], [0, -2.0, 0]])
    sets = [{0, 1}, {0, 2}, {1, 3}]
    xyz = np.vstack([_points_along(np.array(s), np.array(e)) for s, e in arms + mounts])
    out_pos, out_sets = drop_joints_in_air(m, pos, sets, xyz, p)
    assert len(out_pos) == 2 and out_sets == sets[1:] and np.array_equal(out_pos, pos[1:])
    # the same joint with the points of a corner there (the skeleton lost the members' ends): kept
    corner = np.vstack([xyz, _points_along(np.array([-0.9, 0, 0]), np.zeros(3)),
                        _points_along(np.array([0, -0.9, 0]), np.zeros(3))])
    assert len(drop_joints_in_air(m, pos, sets, corner, p)[0]) == 3
    # a member running through the joint (a T across a gap): kept, though the spot is empty
    m5 = _members(arms + mounts + [((-1.0, -1.0, 0), (1.0, 1.0, 0))])
    assert len(drop_joints_in_air(m5, pos, [{0, 1, 4}, {0, 2}, {1, 3}], xyz, p)[0]) == 3
    # a short arm with no other joint (no mount): kept, else it would be pruned as a small part; a long one
    # stands on its own
    short = _members([((-1.6, 0, 0), (-0.9, 0, 0))] + arms[1:] + mounts)
    assert len(drop_joints_in_air(short, pos[[0, 2]], [sets[0], sets[2]], xyz, p)[0]) == 2
    assert len(drop_joints_in_air(m, pos[[0, 2]], [sets[0], sets[2]], xyz, p)[0]) == 1
    # no fit points (lines fitted on the graph's own paths): nothing dropped
    assert len(drop_joints_in_air(m, pos, sets, np.zeros((0, 3)), p)[0]) == 3


def _near_centre(lat, z, radius=0.3):
    """Edges of ``lat`` passing within ``radius`` of the tower axis at height ``z`` (the default tower's axis
    is x = y = 0)."""
    n = lat.nodes + lat.offset
    a, b = n[lat.edges[:, 0]], n[lat.edges[:, 1]]
    c = np.array([0.0, 0.0, z])
    d = b - a
    t = np.clip(((c - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-12), 0, 1)
    return np.linalg.norm(a + t[:, None] * d - c, axis=1) < radius


def test_arms_not_drawn_through_the_tower_top():
    cloud, truth = default_tower(n_points=1_000_000, seed=1, spec=get_preset("default", appliances="light"))
    top = cloud.subset(cloud.xyz[:, 2] + cloud.offset[2] > 29.0)  # the top of the tower, its arms and pole
    res = run_pipeline(top, PipelineParams(resolution=0.05, threshold=5, clean=True))
    on = res.clean_lattice
    off = clean_lattice(res.lattice, top, CleanParams(drop_air_joints=False))
    arm_z = 33.0
    assert _near_centre(off, arm_z).sum() >= 2  # the defect: arms drawn on to the middle of the tower
    assert on.meta["clean_stats"]["joints_in_air_dropped"] >= 1
    assert not _near_centre(on, arm_z).any()
    tol = measure_tolerance(top)[0]
    for lat in (on, off):
        attach_evidence(lat, top, tol)
    inf_on, inf_off = inferred_mask(on), inferred_mask(off)
    assert (inf_off & _near_centre(off, arm_z)).any()  # the points do not back them
    assert inf_on.sum() <= inf_off.sum() - 1
    # the arms are still there, from their antenna mounts to the tower's faces (x or y of 0.9 to 2 m)
    n = on.nodes + on.offset
    a, b = n[on.edges[:, 0]], n[on.edges[:, 1]]
    at_arm = (np.abs(a[:, 2] - arm_z) < 0.2) & (np.abs(b[:, 2] - arm_z) < 0.2)
    reach = np.maximum(np.abs(a[:, :2]).max(axis=1), np.abs(b[:, :2]).max(axis=1))
    inner = np.minimum(np.abs(a[:, :2]).max(axis=1), np.abs(b[:, :2]).max(axis=1))
    arms = at_arm & (reach > 1.8) & (inner < 1.3)
    assert arms.sum() >= 3
    assert on.n_edges >= off.n_edges - 3  # nothing else lost


def test_points_near_counted_from_the_slabs_as_from_every_point():
    """The counts about the joints and their members' ends are taken from one pass over the points (their
    queries' slabs, sorted by height): each the count over every point, also for queries a radius above or
    below a point (the slab's face) and a ground's worth of points at one height."""
    from towerskel.core.clean.joints import _PointsNear, _points_near

    rng = np.random.default_rng(3)
    for trial in range(60):
        n = int(rng.integers(1, 4000))
        xyz = rng.normal(size=(n, 3)) * rng.uniform(0.1, 20.0)
        if trial % 3 == 0:
            xyz[: n // 2, 2] = rng.choice([0.0, 1.5])  # flat ground
        q = xyz[rng.integers(0, n, int(rng.integers(1, 25)))] + rng.normal(size=3) * rng.choice([0.0, 0.05, 1.0])
        radius = float(rng.uniform(0.01, 2.0))
        face = rng.random(len(q)) < 0.4
        q[face, 2] = xyz[rng.integers(0, n, int(face.sum())), 2] + radius * rng.choice([-1.0, 1.0], int(face.sum()))
        near = _PointsNear(xyz, q[:, 2], radius)
        assert [near.count(x) for x in q] == [_points_near(xyz, x, radius) for x in q]
