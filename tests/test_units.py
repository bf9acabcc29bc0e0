"""Clouds in feet or millimetres: found in a LAS file's CRS or given, scaled to metres as read."""

from __future__ import annotations

import laspy
import numpy as np
import pytest
from laspy.vlrs.known import WktCoordinateSystemVlr

from towerskel.core.cli import main
from towerskel.core.errors import ParameterError
from towerskel.core.io import read_cloud
from towerskel.core.io.ply_write import write_ply
from towerskel.core.job import JobSpec, run_job
from towerskel.core.score import score_lattice
from towerskel.core.stream import StreamedCloud
from towerskel.core.synthetic.files import default_tower
from towerskel.core.units import UNITS, unit_from_geokeys, unit_from_wkt

US_FT = 1200.0 / 3937.0
WKT1_FTUS = ('PROJCS["NAD83 / New York Long Island (ftUS)",GEOGCS["NAD83",DATUM["North_American_Datum_1983",'
             'SPHEROID["GRS 1980",6378137,298.257222101]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433]],'
             'PROJECTION["Lambert_Conformal_Conic_2SP"],UNIT["US survey foot",0.304800609601219,'
             'AUTHORITY["EPSG","9003"]],AUTHORITY["EPSG","2263"]]')
WKT2_FT = ('PROJCRS["Some grid (ft)",BASEGEOGCRS["NAD83",DATUM["North American Datum 1983",ELLIPSOID["GRS 1980",'
           '6378137,298.257222101]],ANGLEUNIT["degree",0.0174532925199433]],CONVERSION["x",METHOD["TM"]],'
           'CS[Cartesian,2],AXIS["easting",east,LENGTHUNIT["foot",0.3048]],AXIS["northing",north,'
           'LENGTHUNIT["foot",0.3048]]]')
COMPOUND_M_FT = ('COMPD_CS["UTM 18N + NAVD88 height (ftUS)",PROJCS["WGS 84 / UTM zone 18N",GEOGCS["WGS 84",'
                 'UNIT["degree",0.0174532925199433]],UNIT["metre",1]],VERT_CS["NAVD88",UNIT["US survey foot",'
                 '0.304800609601219]]]')


def test_unit_of_the_projected_crs():
    assert unit_from_wkt(WKT1_FTUS) == "us-ft"
    assert unit_from_wkt(WKT2_FT) == "ft"
    assert unit_from_wkt(COMPOUND_M_FT) is None  # a metre grid with heights in feet: the grid's unit
    assert unit_from_wkt('GEOGCS["WGS 84",UNIT["degree",0.0174532925199433]]') is None
    assert unit_from_geokeys({3072: 2263, 3076: 9003}) == "us-ft"
    assert unit_from_geokeys({3072: 28992, 3076: 9001}) is None


@pytest.fixture(scope="module")
def towers(tmp_path_factory):
    d = tmp_path_factory.mktemp("units")
    cloud, truth = default_tower(n_points=300_000, seed=4)
    g = cloud.global_xyz() + np.array([300_000.0, 60_000.0, 3.0])
    write_ply(d / "metres.ply", g)
    write_ply(d / "feet.ply", g / 0.3048)
    las = laspy.LasData(laspy.LasHeader(point_format=6, version="1.4"))
    las.header.scales = np.full(3, 0.001)
    gf = g / US_FT
    las.header.offsets = np.floor(gf.min(axis=0))
    las.x, las.y, las.z = gf[:, 0], gf[:, 1], gf[:, 2]
    las.header.vlrs.append(WktCoordinateSystemVlr(WKT1_FTUS))
    las.write(str(d / "ftus.las"))
    truth.offset = truth.offset + np.array([300_000.0, 60_000.0, 3.0])
    return d, truth


def test_las_in_us_feet_is_read_in_metres(towers):
    d, _ = towers
    m = read_cloud(d / "metres.ply")
    f = read_cloud(d / "ftus.las")
    assert f.source_unit == "us-ft" and any("US survey feet (the file's CRS says so)" in w for w in f.warnings)
    assert np.abs(f.global_xyz() - m.global_xyz()).max() < 1e-3  # the file's millimetre quantum (of a foot)
    raw = read_cloud(d / "ftus.las", units="m")  # told otherwise: the numbers as stored
    assert raw.source_unit is None and raw.global_xyz()[:, 2].max() > 100  # a 35 m tower is 115 ft tall
    s = StreamedCloud.open(d / "ftus.las", chunk_points=40_000)
    assert s.warnings == f.warnings and np.array_equal(s.offset, f.offset)
    assert np.array_equal(s.voxelize(0.05).voxel_sums(), __import__("towerskel.core.voxels", fromlist=["x"]).voxelize(
        f.xyz, 0.05).voxel_sums())


def test_a_tower_in_feet_gives_the_metre_towers_lattice(towers):
    d, truth = towers
    a = run_job(JobSpec(cloud=d / "metres.ply", clean=True))
    b = run_job(JobSpec(cloud=d / "feet.ply", clean=True, units="ft"))
    assert (a.params.resolution, a.params.threshold) == (b.params.resolution, b.params.threshold)
    sa, sb = score_lattice(truth, a.clean), score_lattice(truth, b.clean)
    assert sb["recall"] >= sa["recall"] - 0.01 and sb["recall"] > 0.95
    assert b.report["cloud"]["source_unit"] == "ft" and a.report["cloud"]["source_unit"] == "m"
    c = run_job(JobSpec(cloud=d / "feet.ply"))  # not told: read as metres, a 115 m giant of thick members
    assert c.params.resolution > a.params.resolution


def test_bad_unit_is_one_line(towers, capsys):
    d, _ = towers
    with pytest.raises(ParameterError, match="unknown length unit 'furlong'"):
        run_job(JobSpec(cloud=d / "metres.ply", units="furlong"))
    with pytest.raises(ParameterError, match="unknown length unit"):
        read_cloud(d / "metres.ply", units="yd")
    assert set(UNITS) >= {"m", "mm", "ft", "us-ft"}
    with pytest.raises(SystemExit):
        main(["stats", str(d / "metres.ply"), "--units", "yd"])
    assert "invalid choice" in capsys.readouterr().err


def test_cli_units_mm(towers, tmp_path, capsys):
    d, _ = towers
    g = read_cloud(d / "metres.ply").global_xyz()
    write_ply(tmp_path / "mm.ply", g * 1000.0)
    assert main(["stats", str(tmp_path / "mm.ply"), "--units", "mm", "-r", "0.05"]) == 0
    mm = capsys.readouterr()
    assert main(["stats", str(d / "metres.ply"), "-r", "0.05"]) == 0
    metres = capsys.readouterr()
    row = [ln for ln in mm.out.splitlines() if ln.strip().startswith("0.05")]
    assert row and row == [ln for ln in metres.out.splitlines() if ln.strip().startswith("0.05")]
    assert "millimetres (as given)" in mm.err + mm.out
