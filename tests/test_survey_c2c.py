"""Cloud-to-cloud distances between strips."""

import numpy as np
import pytest

from towerskel.core.cloud import PointCloud
from towerskel.core.errors import ParameterError
from towerskel.core.survey import c2c, c2c_distances, compare_strips, strip_pairs


def _plane(n, rng, normal_shift=0.0, offset=(0.0, 0.0, 0.0), side=1.0):
    """n random samples of a tilted square plane of ``side`` metres, moved along its normal."""
    normal = np.array([0.3, -0.2, 1.0])
    normal /= np.linalg.norm(normal)
    u = np.cross(normal, [1.0, 0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    ab = rng.uniform(-side / 2, side / 2, (n, 2))
    g = ab[:, :1] * u + ab[:, 1:] * v + normal_shift * normal + np.array([229_100.0, 579_200.0, 12.0])
    return PointCloud(g - np.asarray(offset), offset=offset)


def test_plane_shifted_one_cm_along_its_normal_gives_one_cm():
    # 200 000 points per m^2: the in-plane gap to the nearest neighbour adds E[r^2]/2h ~ 0.1 mm
    rng = np.random.default_rng(0)
    a = _plane(200_000, rng, 0.0, offset=(229_000.0, 579_000.0, 0.0))
    b = _plane(200_000, rng, 0.01, offset=(229_090.0, 579_190.0, 10.0))  # another offset: compared in one frame
    r = c2c(a, b, max_dist=0.1)
    assert r["mean_cm"] == pytest.approx(1.0, rel=0.05)
    assert r["rms_cm"] >= r["mean_cm"] and r["median_cm"] == pytest.approx(1.0, rel=0.05)
    assert 0.8 * len(a) < r["overlap"] <= len(a)  # the plane's rim falls outside b's tilted box partly


def test_cloud_against_itself_is_zero():
    rng = np.random.default_rng(1)
    a = _plane(50_000, rng)
    r = c2c(a, a)
    assert r["overlap"] == len(a) and r["mean_cm"] == 0.0 and r["max_cm"] == 0.0


def test_overlap_is_bounding_box_and_max_distance():
    a = PointCloud(np.array([[0, 0, 0], [1, 0, 0], [5, 0, 0], [0.5, 0.0, 0.3]], float))
    b = PointCloud(np.array([[0, 0, 0.1], [1, 0, 0.1], [0.5, 0, 0.1]], float))
    d, ok = c2c_distances(a, b)  # b's box: x 0..1, y 0, z 0.1: none of a's points is inside
    assert not ok.any() and np.isinf(d).all()
    d, ok = c2c_distances(a, b, max_dist=0.15)  # box grown by 0.15 m: points 0 and 1 inside and near
    assert ok.tolist() == [True, True, False, False]  # 5 m away: outside; (0.5, 0, 0.3): 0.2 m > 0.15
    assert d[ok] == pytest.approx([0.1, 0.1])
    d, ok = c2c_distances(a, b, max_dist=0.25)
    assert ok.tolist() == [True, True, False, True] and d[3] == pytest.approx(0.2)
    r = c2c(a, b, max_dist=0.25)
    assert r["points"] == 4 and r["overlap"] == 3
    assert r["rms_cm"] == pytest.approx(np.sqrt((0.01 + 0.01 + 0.04) / 3) * 100)


def test_strip_pairs_and_closing_pair():
    assert strip_pairs(4) == [(0, 1), (1, 2), (2, 3)]
    assert strip_pairs(4, closed=True)[-1] == (3, 0)
    assert strip_pairs(2, closed=True) == [(0, 1)]
    rng = np.random.default_rng(2)
    strips = [_plane(20_000, rng, 0.01 * k, side=0.5) for k in range(4)]
    rows = compare_strips(strips, names=list("ABCD"), closed=True, max_dist=0.05)
    assert [(r["compared"], r["reference"]) for r in rows] == [("A", "B"), ("B", "C"), ("C", "D"), ("D", "A")]
    assert [r["mean_cm"] for r in rows] == pytest.approx([1, 1, 1, 3], rel=0.1)  # D-A are 3 cm apart
    both = compare_strips(strips[:2], both=True)
    assert len(both) == 2 and both[1]["compared"] == both[0]["reference"]
    with pytest.raises(ParameterError):
        compare_strips(strips[:1])
    with pytest.raises(ParameterError):
        c2c(strips[0], strips[1], max_dist=0)


def test_chunked_query_gives_the_same_distances(monkeypatch):
    import sys

    mod = sys.modules["towerskel.core.survey.c2c"]  # the package exports a function of the same name

    rng = np.random.default_rng(3)
    a, b = _plane(30_000, rng, 0.0, side=0.5), _plane(30_000, rng, 0.004, side=0.5)
    whole, ok = c2c_distances(a, b, max_dist=0.02)
    monkeypatch.setattr(mod, "CHUNK", 997)
    parts, ok2 = c2c_distances(a, b, max_dist=0.02)
    assert np.array_equal(ok, ok2) and np.array_equal(whole, parts)
    from scipy.spatial import distance
    sample = rng.choice(np.flatnonzero(ok), 200, replace=False)
    brute = distance.cdist(a.xyz[sample], b.xyz + (b.offset - a.offset)).min(axis=1)
    assert np.allclose(whole[sample], brute)
