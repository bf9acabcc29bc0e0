"""End to end on small synthetic towers: automatic parameters, raw pipeline, cleaning, scored
against the generator's truth.  The issue's targets (recall/precision 0.98, 95 % joints,
RMSE 2 cm, 1.1 pieces per member, 95 % class) hold on the full 6.2 M point clouds
(scripts/benchmark_clean.py); these 300 k point clouds are 20 x sparser, so the bounds
here are a little looser."""

import pytest

from towerskel.core.clean import CleanParams
from towerskel.core.pipeline import PipelineParams, run_pipeline
from towerskel.core.score import score_lattice
from towerskel.core.synthetic import default_tower


@pytest.mark.parametrize("preset", ["default", "k-brace", "triangular"])
def test_small_tower_meets_loose_targets(preset):
    cloud, truth = default_tower(n_points=300_000, seed=3, spec=preset)
    res = run_pipeline(cloud, PipelineParams(resolution=None, threshold=None, clean=True))
    assert res.auto and res.auto["reason"]
    clean = res.clean_lattice
    clean.validate()
    assert "clean" in res.timings
    raw_s = score_lattice(truth, res.lattice)
    s = score_lattice(truth, clean)
    assert s["recall"] >= 0.96
    assert s["precision"] >= 0.96
    assert s["joints_found"] >= 0.9
    assert s["joint_rmse"] <= 0.025
    assert s["pieces_per_member"] <= 1.2
    assert s["class_accuracy"] >= 0.9
    # the clean lattice is far better than the raw graph where the raw graph is weak
    assert s["joints_found"] > raw_s["joints_found"] + 0.2
    assert s["pieces_per_member"] < raw_s["pieces_per_member"]
    assert set(clean.edge_class) <= {"leg", "diagonal", "horizontal", "plan", "other", "arm"}  # arm: the antennas' arms
    assert clean.meta["classification"]["legs"] == (3 if preset == "triangular" else 4)


def test_tilted_axis_is_found():
    cloud, truth = default_tower(n_points=250_000, seed=1, spec="tilted")
    res = run_pipeline(cloud, PipelineParams(resolution=None, threshold=None, clean=True))
    import numpy as np

    axis = np.array(res.clean_lattice.meta["classification"]["axis"])
    true_axis = np.array(truth.meta["axis"])
    assert np.degrees(np.arccos(min(1.0, abs(axis @ true_axis)))) < 1.0
    s = score_lattice(truth, res.clean_lattice)
    assert s["class_accuracy"] >= 0.9


def test_steps_can_be_switched_off():
    cloud, truth = default_tower(n_points=200_000, seed=2)
    res = run_pipeline(cloud, PipelineParams(resolution=None, threshold=None, clean=True,
                                             clean_params=CleanParams(classify=False, merge_collinear=False)))
    lat = res.clean_lattice
    assert set(lat.edge_class) == {""}
    assert lat.meta["clean_params"]["merge_collinear"] is False
    assert lat.meta["clean_stats"]["merges"] == 0


def test_ground_around_the_base_is_dropped():
    # threshold 1 keeps the ground's voxels (the automatic threshold already drops most of them)
    cloud, truth = default_tower(n_points=300_000, seed=0, spec="site")
    res = run_pipeline(cloud, PipelineParams(resolution=0.05, threshold=1))
    from towerskel.core.clean import clean_lattice

    cp = CleanParams(resolution=res.params.resolution)
    lat = clean_lattice(res.lattice, cloud, cp)
    kept = clean_lattice(res.lattice, cloud, CleanParams(resolution=res.params.resolution, drop_ground=False))
    assert lat.meta["clean_stats"]["ground_edges_dropped"] > 0
    s, s_kept = score_lattice(truth, lat), score_lattice(truth, kept)
    assert s["precision"] >= 0.95 and s["precision"] > s_kept["precision"] + 0.02
    assert s["recall"] >= s_kept["recall"] - 0.005  # the legs' feet and base members stay


def test_clean_lattice_does_not_depend_on_where_the_tower_stands():
    # the same tower at georeferenced coordinates: the cloud's local xyz differ only by float64 rounding
    # (about 1e-9 m), so every node must come out in the same place; exact ties in the cleaning's
    # decisions (a sample exactly at the hub exclusion distance, coincident samples of pieces meeting at a
    # hub) used to be broken by that rounding and moved joints by centimetres
    import numpy as np

    from towerskel.core.cloud import PointCloud

    cloud, _ = default_tower(n_points=100_000, seed=0)
    shift = np.array([500_000.0, 5_400_000.0, 100.0])
    far = PointCloud.from_global(cloud.xyz + cloud.offset + shift)
    params = PipelineParams(resolution=0.06, threshold=1, clean=True)
    a = run_pipeline(cloud, params)
    b = run_pipeline(far, params)
    ga = a.lattice.nodes + a.lattice.offset
    gb = b.lattice.nodes + b.lattice.offset - shift
    assert ga.shape == gb.shape and np.abs(ga - gb).max() < 1e-6  # the raw graph is already exact
    ca = a.clean_lattice.nodes + a.clean_lattice.offset
    cb = b.clean_lattice.nodes + b.clean_lattice.offset - shift
    assert ca.shape == cb.shape and np.array_equal(a.clean_lattice.edges, b.clean_lattice.edges)
    assert np.abs(ca - cb).max() < 1e-6
