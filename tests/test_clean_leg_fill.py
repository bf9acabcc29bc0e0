"""Legs filled in from the cloud where the skeleton lost them (core.clean.legfill).

Random tower 5 (39 m, square, X bracing, box-section legs 16-11 cm wide) is
one the cleaning lost whole panels of legs on: a hollow box of voxels thins
to a net of short pieces around the leg's surface, dropped as fragments.  At
1 M points (measured on 2026-12-15): leg recovery 0.38 without the filling,
0.81 with it; recall 0.84 -> 0.92.  The default tower, whose legs come out
whole, is cleaned exactly as without it.
"""

import numpy as np
import pytest

from towerskel.core.clean import CleanParams, clean_lattice
from towerskel.core.clean.legfill import _covered, splice
from towerskel.core.errors import ParameterError
from towerskel.core.pipeline import PipelineParams, run_pipeline
from towerskel.core.score import score_lattice
from towerskel.core.synthetic import default_tower, random_spec


def _leg_recovery(truth, lattice):
    s = score_lattice(truth, lattice)
    leg_length = truth.edge_lengths()[np.array(truth.edge_class) == "leg"].sum()
    return s, s["class_confusion"]["leg"].get("leg", 0.0) / leg_length


def test_box_legs_filled_in():
    spec = random_spec(5)
    assert spec.profile == "box" and spec.n_legs == 4
    cloud, truth = default_tower(n_points=1_000_000, seed=5, spec=spec)
    res = run_pipeline(cloud, PipelineParams(resolution=None, threshold=None, clean=True))
    on = res.clean_lattice
    off = clean_lattice(res.lattice, cloud, CleanParams(fill_legs=False))
    assert on.meta["clean_stats"]["leg_members_filled"] >= 10
    assert "leg_members_filled" not in off.meta["clean_stats"]
    s_on, rec_on = _leg_recovery(truth, on)
    s_off, rec_off = _leg_recovery(truth, off)
    assert rec_off < 0.55  # the cause: whole panels of the box legs missing (0.51 with fits on 1 M points)
    assert rec_on >= 0.72 and rec_on >= rec_off + 0.3
    assert s_on["recall"] >= s_off["recall"] + 0.05 and s_on["recall"] >= 0.89
    assert s_on["precision"] >= s_off["precision"] - 0.01
    assert s_on["joints_found"] >= s_off["joints_found"]
    assert s_on["class_accuracy"] >= 0.97
    assert on.meta["classification"]["legs"] == 4


def test_whole_legs_untouched():
    cloud, _ = default_tower(n_points=400_000, seed=3)
    res = run_pipeline(cloud, PipelineParams(resolution=None, threshold=None, clean=True))
    on = res.clean_lattice
    off = clean_lattice(res.lattice, cloud, CleanParams(fill_legs=False))
    assert "leg_members_filled" not in on.meta["clean_stats"]
    assert np.array_equal(on.nodes, off.nodes) and np.array_equal(on.edges, off.edges)
    assert list(on.edge_class) == list(off.edge_class)


def test_covered_and_splice():
    assert _covered([[3, 4], [0, 1], [1, 2], [3.5, 5]]) == [[0, 2], [3, 5]]  # edges meeting at a node: one run
    p = CleanParams().resolved(0.05)
    pos = np.array([[0.0, 0.0, 1.0]])
    sets = [{0, 1}]
    # member 5 (new) continues member 0 at a point of its joint: it joins that joint
    pos2, sets2 = splice(pos, sets, [(5, np.array([0.0, 0.02, 1.0]), 0)], p)
    assert len(pos2) == 1 and sets2[0] == {0, 1, 5}
    # far from any joint of either: a joint of its own at the point
    pos3, sets3 = splice(pos, sets, [(6, np.array([0.0, 0.0, 3.0]), 2)], p)
    assert len(pos3) == 2 and sets3[1] == {2, 6} and np.allclose(pos3[1], [0, 0, 3])


def test_fill_params_checked():
    with pytest.raises(ParameterError):
        CleanParams(leg_fill_coverage=1.5).resolved(0.05)
    with pytest.raises(ParameterError):
        CleanParams(leg_fill_step=0.0).resolved(0.05)
    assert CleanParams().resolved(0.05).leg_fill_step == pytest.approx(0.25)
