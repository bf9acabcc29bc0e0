"""Clean lattice on real sparse airborne laser data (AHN4 pylon and cranes), automatic parameters."""

import networkx as nx
import numpy as np
import pytest

from towerskel.core.clean import CleanParams
from towerskel.core.io import read_cloud
from towerskel.core.pipeline import PipelineParams, run_pipeline


def largest_component(lat):
    """(share of the lattice's length, height span) of its longest connected part."""
    L = lat.edge_lengths()
    best = (0.0, 0.0)
    for comp in nx.connected_components(lat.to_networkx()):
        nodes = np.fromiter(comp, dtype=np.int64)
        on = np.isin(lat.edges[:, 0], nodes)
        share = float(L[on].sum() / L.sum())
        if share > best[0]:
            best = (share, float(np.ptp(lat.nodes[nodes, 2])))
    return best


def run_auto(path, classes=None):
    cloud = read_cloud(path, classes=classes)
    res = run_pipeline(cloud, PipelineParams(resolution=None, threshold=None, clean=True))
    return cloud, res


def test_ahn_pylon_clean_lattice_is_one_frame_with_legs(shared_data):
    cloud, res = run_auto(shared_data / "ahn_transmission_corridor" / "07CZ2_14.laz", classes=[15])
    assert res.auto["measurements"]["regime"] == "sparse"
    lat = res.clean_lattice
    lat.validate()
    height = np.ptp(cloud.xyz[:, 2])
    assert 15 <= lat.n_edges <= 120  # a few dozen members, not the raw graph's chains
    share, span = largest_component(lat)
    assert share >= 0.8 and span >= 0.8 * height
    # at the resolution that connects the points along the legs (about 1 m apart) the body, 2.5 x 4 m,
    # is 3-5 voxels across: its skeleton runs up the body as leg tracks (below and above the lowest
    # cross-arm), not as four separate legs; the arms come out as "other"
    info = lat.meta["classification"]
    assert info["legs"] >= 2
    legs = np.array([c == "leg" for c in lat.edge_class])
    assert 0 < legs.sum() < 0.5 * lat.n_edges
    zl = np.sort(lat.nodes[lat.edges[legs]][:, :, 2], axis=1)  # each leg edge's height interval
    zl = zl[np.argsort(zl[:, 0])]
    covered, top = 0.0, -np.inf
    for lo, hi in zl:  # union of the intervals
        covered += max(0.0, hi - max(lo, top))
        top = max(top, hi)
    assert covered >= 0.6 * height  # leg tracks along most of the height
    assert "other" in lat.edge_class  # the cross-arms
    # every leg edge runs within leg_angle of the tower's axis (the classifier's rule), the axis near-vertical
    # (the shadowed side's few points tilt it by a few degrees), every member sits inside the cloud's box
    axis = np.asarray(info["axis"])
    assert abs(axis[2]) > np.cos(np.radians(10))
    d = lat.nodes[lat.edges[legs, 1]] - lat.nodes[lat.edges[legs, 0]]
    assert np.all(np.abs(d @ axis) / np.linalg.norm(d, axis=1) > np.cos(np.radians(CleanParams().leg_angle)))
    lo, hi = cloud.xyz.min(0) - 0.5, cloud.xyz.max(0) + 0.5
    assert np.all(lat.nodes >= lo) and np.all(lat.nodes <= hi)
    # the sparse lengths were used (the dense multiples would drop every member at this resolution)
    p = lat.meta["clean_params"]
    assert p["min_member_length"] == pytest.approx(2.0 * res.params.resolution)


def test_pylon_file_and_tile_give_the_same_choice(shared_data):
    d = shared_data / "ahn_transmission_corridor"
    a = run_pipeline(read_cloud(d / "pylon_07CZ2_14.laz"), PipelineParams(resolution=None, threshold=None))
    b = run_pipeline(read_cloud(d / "07CZ2_14.laz", classes=[15]), PipelineParams(resolution=None, threshold=None))
    assert a.params.resolution == b.params.resolution and a.lattice.n_edges == b.lattice.n_edges


@pytest.mark.parametrize("k", [1, 2, 3, 4, 5])
def test_cranes_give_a_connected_lattice(shared_data, k):
    cloud, res = run_auto(shared_data / "ahn_transmission_corridor" / f"crane-00{k}.las")
    assert res.auto["measurements"]["regime"] == "sparse" and res.params.threshold == 1
    raw_share, _ = largest_component(res.lattice)
    assert raw_share >= 0.9  # the automatic resolution keeps the booms in one piece
    lat = res.clean_lattice
    lat.validate()
    assert lat.n_edges >= 10
    share, _ = largest_component(lat)
    assert share >= 0.8


def test_dense_lengths_unchanged_below_the_sparse_scale():
    p = CleanParams().resolved(0.055)
    assert p.min_member_length == pytest.approx(0.44) and p.joint_radius == pytest.approx(0.165)
    assert p.max_gap == 1.0 and p.min_component_length == 1.0 and p.merge_offset == pytest.approx(0.11)
    s = CleanParams().resolved(0.8)
    assert s.min_member_length == pytest.approx(1.6) and s.max_gap == pytest.approx(3.2)
    assert CleanParams(max_gap=0.5).resolved(0.8).max_gap == 0.5  # given values win
