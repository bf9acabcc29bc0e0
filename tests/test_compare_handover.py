"""The later survey handed back by the comparison's second process through files (core/compare/handover.py), and a
run folder's voxel grid made beside the loading (Survey.start_grid): the same arrays, the same report, no file
left behind."""

from __future__ import annotations

import json
import os
import pickle
from types import SimpleNamespace

import numpy as np
import pytest
from compare_pairs import moved_panel_pair

from towerskel.core.cloud import PointCloud
from towerskel.core.compare import CompareParams, compare_surveys, handover
from towerskel.core.compare.survey import Survey
from towerskel.core.lattice import Lattice
from towerskel.core.voxels import voxelize


def _survey(n=400_000, job=True) -> Survey:
    rng = np.random.default_rng(3)
    xyz = rng.random((n, 3)) * [2.0, 2.0, 10.0]
    pc = PointCloud(xyz=xyz, offset=np.array([100.0, 200.0, 5.0]), source="c.ply",
                    colors=rng.integers(0, 255, (n, 3), dtype=np.uint8))
    lat = Lattice(nodes=np.array([[0.0, 0, 0], [0, 0, 9.0]]), edges=np.array([[0, 1]]), offset=pc.offset,
                  edge_class=["leg"])
    grid = voxelize(pc.xyz, 0.05)
    j = SimpleNamespace(pipeline=SimpleNamespace(grid=grid, params=None), params=None, timings={"read": 1.0},
                        report={"ok": True}) if job else None
    return Survey(name="s", source="c.ply", lattice=lat, cloud=pc, resolution=0.05, job=j)


def test_a_survey_handed_over_comes_back_whole_and_leaves_no_file():
    s = _survey()
    folder = handover.make_folder()
    try:
        blob = pickle.dumps(s.portable(folder))
        plain = pickle.dumps(s.portable())
        assert len(os.listdir(folder)) == 5  # points, colours, voxels, their counts, each point's voxel
        assert len(blob) < len(plain) // 20  # the arrays went as files, not in the pickle
        back = pickle.loads(blob)
        assert os.listdir(folder) == []  # each file's name removed once read back
    finally:
        handover.remove_folder(folder)
    assert not os.path.exists(folder)
    assert np.array_equal(back.cloud.xyz, s.cloud.xyz) and back.cloud.xyz.dtype == np.float64
    assert np.array_equal(back.cloud.colors, s.cloud.colors) and np.array_equal(back.cloud.offset, s.cloud.offset)
    g0, g1 = s.job.pipeline.grid, back.job.pipeline.grid
    assert np.array_equal(g1.point_voxel, g0.point_voxel) and np.array_equal(g1.linear, g0.linear)
    va, vb = s.voxels(s.cloud.offset), back.voxels(s.cloud.offset)
    assert np.array_equal(va[0], vb[0]) and np.array_equal(va[2], vb[2])
    back.cloud.xyz[0, 0] = -1.0  # writable, and its own: the original is untouched
    assert s.cloud.xyz[0, 0] >= 0.0
    assert s.cloud.xyz is not back.cloud.xyz and isinstance(s.cloud.xyz, np.ndarray)


def test_an_array_whose_file_cannot_be_written_stays_in_the_pickle(tmp_path):
    a = np.arange(1_000_000, dtype=np.float64)
    assert handover.hand_over(a, os.fspath(tmp_path / "not-there")) is a
    assert handover.hand_over(a[:10], os.fspath(tmp_path)) is not None and os.listdir(tmp_path) == []  # small: kept


def test_a_run_folders_grid_made_beside_the_loading_is_the_grid(monkeypatch):
    import towerskel.core.voxels as voxels

    monkeypatch.setattr(voxels, "second_core_free", lambda: True)
    s = _survey(job=False)
    s.start_grid()
    assert s._voxel_grid is not None  # started
    g, want = s._grid(), voxelize(s.cloud.xyz, 0.05)
    assert np.array_equal(g.point_voxel, want.point_voxel) and np.array_equal(g.linear, want.linear)
    assert np.array_equal(g.counts, want.counts) and np.array_equal(g.origin, want.origin)
    # handed over with its grid (what a second process made beside the first): the same voxels come back
    folder = handover.make_folder()
    try:
        back = pickle.loads(pickle.dumps(s.portable(folder)))
    finally:
        handover.remove_folder(folder)
    va, vb = s.voxels(s.cloud.offset), back.voxels(s.cloud.offset)
    assert np.array_equal(va[0], vb[0]) and np.array_equal(va[2], vb[2])
    # not started: the second process makes it before handing the survey over
    fresh = _survey(job=False)
    assert fresh._voxel_grid is None
    back = pickle.loads(pickle.dumps(fresh.portable()))
    assert np.array_equal(back._voxel_grid.point_voxel, want.point_voxel) and back._voxel_grid.xyz is None


@pytest.fixture(scope="module")
def pair():
    return moved_panel_pair(50_000, (21, 22))


def _plain(report: dict) -> str:
    return json.dumps({k: v for k, v in report.items() if k != "seconds"}, sort_keys=True, default=str)


def test_two_processes_hand_everything_over_and_give_the_same_report(pair, monkeypatch):
    a, b = pair
    made = []
    real = handover.make_folder

    def folder():
        made.append(real())
        return made[-1]

    monkeypatch.setattr(handover, "MIN_BYTES", 1)  # every array through a file (the child inherits it)
    monkeypatch.setattr(handover, "make_folder", folder)
    one = compare_surveys(a, b, CompareParams(workers=1, appliances=False))
    two = compare_surveys(a, b, CompareParams(workers=2, appliances=False))
    assert len(made) == 1 and not os.path.exists(made[0])  # the folder removed after the second process
    assert _plain(two.report) == _plain(one.report)
    assert np.array_equal(two.later.cloud.xyz, one.later.cloud.xyz)
