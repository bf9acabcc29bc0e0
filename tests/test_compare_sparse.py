"""``towerskel compare`` on a sparse UAV scan (a point every 0.1-0.3 m along the members): two scans of one generated
pylon, each with its own seed, the later one shifted 2 cm, report no change and measure members."""

from __future__ import annotations

import numpy as np
import pytest

from towerskel.core.cloud import PointCloud
from towerskel.core.compare import CompareParams, compare_surveys
from towerskel.core.export.text_format import write_lattice_text
from towerskel.core.lattice import Lattice
from towerskel.core.synthetic.uav import sample_uav_pylon, uav_pylon_spec

SHIFT = np.array([0.02, -0.01, 0.0])
#: the joints of a lattice drawn from a sparse scan are placed to a few cm
JOINT_SIGMA_M = 0.05


def _sparse_lattice(truth: Lattice, seed: int, shift, resolution: float) -> Lattice:
    """The truth as a sparse scan's lattice shows it: its joints a few cm off, the run's resolution in its meta."""
    rng = np.random.default_rng(seed)
    lat = Lattice(truth.nodes + rng.normal(0.0, JOINT_SIGMA_M, truth.nodes.shape) + shift, truth.edges.copy(),
                  edge_class=list(truth.edge_class), offset=truth.offset.copy())
    lat.meta["resolution"] = resolution
    return lat


@pytest.fixture(scope="module")
def sparse_pair(tmp_path_factory):
    spec = uav_pylon_spec("donau", seed=1)
    earlier, truth, _ = sample_uav_pylon(spec, seed=1)
    later, _, _ = sample_uav_pylon(spec, seed=2)
    later = PointCloud.from_global(later.global_xyz() + SHIFT, offset=later.offset, source="later")
    d = tmp_path_factory.mktemp("sparse")
    # the two runs' resolutions differ (as two runs on two sparse scans do): so do their voxel grids
    write_lattice_text(_sparse_lattice(truth, 101, 0.0, 0.24), d / "a.txt")
    write_lattice_text(_sparse_lattice(truth, 102, SHIFT, 0.275), d / "b.txt")
    return compare_surveys(d / "a.txt", d / "b.txt", CompareParams(appliances=False), cloud_a=earlier,
                           cloud_b=later)


def test_sparse_unchanged_pair_reports_no_change_and_measures_members(sparse_pair):
    rep = sparse_pair.report
    assert rep["summary"]["changes"] == 0, rep["changes"]
    # a sparse scan's 0.1 m slice holds a point or two of a member: slice by slice none looked backed; in the scan's
    # own spacing the members it shows are measured
    measured = rep["summary"]["member_states"].get("measured", 0)
    assert measured >= 0.1 * rep["summary"]["members"], rep["summary"]["member_states"]
