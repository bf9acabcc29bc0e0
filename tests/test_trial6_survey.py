"""The sixth user trial's survey files: a point file in millimetres or with x and y the other way round, a
header of latitudes and longitudes, and strips that are no pair (another CRS, another place, another unit)
are each said in one line for what they are (they read 'are they in the cloud's frame?', 'no column for x,
y', or gave an RMS of 513 m in silence)."""

from __future__ import annotations

import numpy as np
import pytest

from towerskel.core.cloud import PointCloud
from towerskel.core.errors import InputFileError


def _points(tmp_path, rows, name, header="id,x,y,z"):
    path = tmp_path / name
    path.write_text(header + "\n" + "".join(f"P{i},{x:.4f},{y:.4f},{z:.4f}\n" for i, (x, y, z) in enumerate(rows)))
    return path


@pytest.fixture
def survey(tmp_path):
    rng = np.random.default_rng(5)
    t = np.c_[155000 + rng.uniform(-20, 20, 22), 463000 + rng.uniform(-20, 20, 22), rng.uniform(2, 37, 22)]
    return t, t + rng.normal(0, 0.005, t.shape), _points(tmp_path, t, "survey.csv")


@pytest.mark.parametrize("how, said", [("mm", "in millimetres, not metres"), ("ft", "in international feet"),
                                       ("yx", "with x and y swapped")])
def test_accuracy_names_the_unit_or_the_swapped_columns(tmp_path, capsys, survey, how, said):
    from towerskel.core.cli import main

    t, p, spath = survey
    p = {"mm": p * 1000, "ft": p / 0.3048, "yx": p[:, [1, 0, 2]]}[how]
    mpath = _points(tmp_path, p, "measured.csv", header="#")  # no header: the columns in their order
    assert main(["accuracy", str(spath), str(mpath)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "measured.csv:" in err and said in err and "\n" not in err, err
    assert "cloud's frame" not in err, err


def test_accuracy_says_latitude_and_longitude_are_degrees(tmp_path, capsys, survey):
    from towerskel.core.cli import main

    t, p, spath = survey
    mpath = _points(tmp_path, p, "measured.csv", header="id,lon,lat,h")
    assert main(["accuracy", str(spath), str(mpath)]) == 2
    err = capsys.readouterr().err.strip()
    assert "no column for x, y" in err and "latitude and longitude are degrees" in err, err


def test_c2c_names_strips_that_are_no_pair(tmp_path):
    from towerskel.core.survey.c2c import pair_problems

    rng = np.random.default_rng(2)
    a = PointCloud(rng.uniform(0, 10, (500, 3)), offset=np.array([155000.0, 463000.0, 0.0]))
    b = PointCloud(a.xyz + 0.01, offset=a.offset.copy())
    assert pair_problems(a, b, "a.ply", "b.ply") == []
    mm = PointCloud(a.global_xyz() * 1000)
    words = " ".join(pair_problems(a, mm, "a.ply", "mm.xyz"))
    assert "mm.xyz is 1,000.0 x the size of a.ply" in words and "millimetres" in words, words
    far = PointCloud(a.xyz.copy(), offset=a.offset + [300_000.0, 0, 0])
    assert "boxes lie 299,99" in " ".join(pair_problems(a, far, "a.ply", "far.ply"))
    a.crs, b.crs = "EPSG:28992", "EPSG:32631"
    assert "a.ply is in EPSG:28992, b.ply in EPSG:32631" in pair_problems(a, b, "a.ply", "b.ply")[0]


def test_c2c_refuses_strips_in_different_crss(tmp_path, capsys):
    import laspy  # a dependency of the project (requirements.txt): never skipped
    import pyproj

    from towerskel.core.cli import main

    paths = []
    for crs in ("EPSG:32632", "EPSG:32633"):
        h = laspy.LasHeader(point_format=6, version="1.4")
        h.offsets, h.scales = [500000, 5800000, 0], [0.001] * 3
        h.add_crs(pyproj.CRS(crs))
        las = laspy.LasData(h)
        g = np.random.default_rng(0).random((500, 3)) * 10 + [500000, 5800000, 0]
        las.x, las.y, las.z = g.T
        paths.append(tmp_path / f"{crs[5:]}.las")
        las.write(paths[-1])
    assert main(["c2c", *map(str, paths)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "different CRSs" in err and "EPSG:32633" in err and "\n" not in err, err
