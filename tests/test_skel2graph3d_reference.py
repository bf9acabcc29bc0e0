"""Our skeleton -> graph step against Kollmannsberger's Skel2Graph3D.

The fixtures in tests/data/skel2graph3d/ are skeletons (synthetic bars,
crosses, braced panels, rings, loops, spurs, random line networks, random
blobs thinned by scikit-image and skeletons of a noisy synthetic tower
section) with the reference tool's output for several THR values, produced
under GNU Octave (see the README there).  We compare node and link counts,
each node's centre of mass in voxel coordinates, its end-point flag and
degree, and every link as (node, node, length in voxels, checksum of its
chain voxels).
"""

from __future__ import annotations

import gzip
import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from towerskel.core.graph import skeleton_graph

DATA = Path(__file__).resolve().parent / "data" / "skel2graph3d"
COUNTS = json.loads((DATA / "reference_counts.json").read_text())["counts"]
DETAILS = json.load(gzip.open(DATA / "reference_details.json.gz", "rt"))["results"]
CASES = [(name, int(thr)) for name in sorted(COUNTS) for thr in COUNTS[name]]


def _load(name):
    z = np.load(DATA / f"{name}.npz")
    return tuple(int(v) for v in z["shape"]), z["ijk"].astype(np.int64)


def test_fixture_set_is_complete():
    assert len(COUNTS) >= 15
    assert {"bar", "plus", "xpanel", "ring_bar_isolated", "loop_theta", "spurs"} <= set(COUNTS)
    assert any(n.startswith("thinned_blobs") for n in COUNTS) and any(n.startswith("tower_section") for n in COUNTS)
    for name in COUNTS:
        assert set(COUNTS[name]) == {"0", "1", "2", "3", "4", "6", "10"}
        assert set(DETAILS[name]) == set(COUNTS[name])


@pytest.mark.parametrize("name,thr", CASES)
def test_counts_equal_reference(name, thr):
    _, ijk = _load(name)
    g = skeleton_graph(ijk, thr)
    ref = COUNTS[name][str(thr)]
    assert (g.n_nodes, g.n_links) == (ref["nodes"], ref["links"])


@pytest.mark.parametrize("name,thr", CASES)
def test_nodes_and_links_equal_reference(name, thr):
    shape, ijk = _load(name)
    g = skeleton_graph(ijk, thr)
    ref = DETAILS[name][str(thr)]
    where = {v: i for i, v in enumerate(map(tuple, g.ijk.tolist()))}
    ours_of = [int(g.node_of_voxel[where[tuple(n["voxel"])]]) for n in ref["node_list"]]
    assert sorted(ours_of) == list(range(g.n_nodes))  # a one-to-one match of nodes

    com, is_end, deg = g.node_voxel_mean(), g.node_is_end(), g.node_degree()
    nvox = np.diff(g.node_ptr)
    for n, i in zip(ref["node_list"], ours_of):
        np.testing.assert_allclose(com[i], n["com"], atol=1e-9)
        assert bool(is_end[i]) == bool(n["ep"])
        assert deg[i] == n["links"] and nvox[i] == n["voxels"]

    lengths = g.reference_lengths()
    ours = Counter()
    for k, (a, b) in enumerate(g.links):
        chain = g.ijk[g.link_voxels(k)]
        checksum = int((np.ravel_multi_index(tuple(chain.T), shape, order="F") + 1).sum()) if len(chain) else 0
        ours[(min(a, b), max(a, b), int(lengths[k]), checksum)] += 1
    theirs = Counter()
    for a, b, length, checksum in ref["link_list"]:
        a, b = ours_of[a], ours_of[b]
        theirs[(min(a, b), max(a, b), length, checksum)] += 1
    assert ours == theirs


def test_bool_volume_and_index_inputs_agree():
    shape, ijk = _load("thinned_blobs_0")
    vol = np.zeros(shape, bool)
    vol[tuple(ijk.T)] = True
    shuffled = ijk[np.random.default_rng(0).permutation(len(ijk))]
    a, b = skeleton_graph(vol, 3), skeleton_graph(shuffled, 3)
    assert np.array_equal(a.links, b.links) and np.array_equal(a.link_vox, b.link_vox)
    assert np.array_equal(a.node_vox, b.node_vox)
