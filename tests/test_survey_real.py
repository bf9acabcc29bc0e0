"""Survey tools on the real AHN pylon (EPSG:28992, ~229 km / 579 km): georeference and C2C end to end."""

import numpy as np
import pytest

from towerskel.core.cloud import PointCloud
from towerskel.core.io import read_cloud
from towerskel.core.survey import (ControlPoints, Similarity, c2c, georeference, transform_cloud)


def test_real_pylon_from_an_arbitrary_frame_back_to_rd(shared_data):
    rd = read_cloud(shared_data / "ahn_transmission_corridor" / "pylon_07CZ2_14.laz")
    g = rd.global_xyz()
    # an "SfM" copy: arbitrary scale, rotation and origin (what a photogrammetry run would give)
    a = np.radians(-117.0)
    rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    tilt = np.radians(2.0)
    rot = rot @ np.array([[1, 0, 0], [0, np.cos(tilt), -np.sin(tilt)], [0, np.sin(tilt), np.cos(tilt)]])
    to_sfm = Similarity(0.37, rot, g.mean(axis=0), np.array([3.0, -1.0, 0.5]))
    sfm = PointCloud.from_global(to_sfm.apply(g), source="sfm")
    assert np.abs(sfm.offset).max() == 0.0  # a local frame
    # GCPs: the lowest and highest points and four extreme corners; one picked 1 m off (in the survey frame)
    picks = sorted({int(np.argmin(g[:, 2])), int(np.argmax(g[:, 2])), int(np.argmin(g[:, 0])),
                    int(np.argmax(g[:, 0])), int(np.argmin(g[:, 1])), int(np.argmax(g[:, 1])),
                    int(np.argmin(g[:, 0] + g[:, 1])), int(np.argmax(g[:, 0] - g[:, 1]))})
    ids = [f"G{k}" for k in range(len(picks))]
    measured = sfm.global_xyz()[picks].copy()
    measured[2] += to_sfm.scale * np.array([0.0, 1.0, 0.0]) @ to_sfm.rotation.T
    geo = georeference(ControlPoints.from_arrays(ids, g[picks], path="survey.csv"),
                       ControlPoints.from_arrays(ids, measured, path="picked.csv"), threshold=0.1)
    assert [e["id"] for e in geo.fit.excluded] == ["G2"]
    back = transform_cloud(sfm, geo.transform)
    assert np.array_equal(back.offset, np.floor(g.min(axis=0)))  # same whole-metre offset rule as the reader
    assert np.abs(back.global_xyz() - g).max() < 1e-6
    r = c2c(back, rd)
    assert r["overlap"] == len(rd) and r["max_cm"] < 1e-4
