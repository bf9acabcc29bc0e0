"""--crs as a user types it: a code PROJ does not know, or a CRS in degrees, is refused before any work."""

from __future__ import annotations

import pytest

from towerskel.core.cli import main
from towerskel.core.crs import check_crs
from towerskel.core.errors import ParameterError


@pytest.mark.parametrize("bad, needle", [("EPSG:99999", "holds no such CRS"), ("EPSG:4326", "geographic"),
                                         ("urn:ogc:def:crs:EPSG::4326", "geographic"),
                                         ("EPSG:4326+5773", "geographic"), ("EPSG:4978", "geocentric")])
def test_crs_not_a_map_grid_is_refused(bad, needle):
    """'convert lattice.txt x.ifc --crs EPSG:99999' (or EPSG:4326) wrote an IFC whose IfcMapConversion named
    it: a CRS that does not exist, or latitude and longitude in degrees for coordinates in metres."""
    with pytest.raises(ParameterError, match=needle) as exc:
        check_crs(bad, "--crs")
    assert str(exc.value).startswith("--crs ") and "\n" not in str(exc.value)


@pytest.mark.parametrize("good", ["EPSG:28992", "EPSG:32631", "EPSG:28992+5709", "ESRI:102100", "IGNF:LAMB93"])
def test_map_grids_are_taken(good):
    assert check_crs(good) == good


def test_convert_refuses_an_unknown_epsg_code_before_writing(tmp_path, capsys):
    from towerskel.core.lattice import Lattice
    from towerskel.core import write_lattice_text
    import numpy as np

    lat = Lattice(np.array([[0.0, 0, 0], [0, 0, 3.0]]), np.array([[0, 1]]), offset=np.array([5e5, 5.4e6, 0.0]),
                  edge_class=["leg"])
    src = tmp_path / "l.txt"
    write_lattice_text(lat, src)
    out = tmp_path / "x.ifc"
    assert main(["convert", str(src), str(out), "--crs", "EPSG:99999", "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --crs 'EPSG:99999'") and not out.exists()


def test_run_appliances_take_true_north_from_the_crs_given(tmp_path, capsys):
    """'run tower.ply --clean --appliances --formats ... ifc --crs EPSG:32631' georeferenced the IFC in EPSG:32631
    but its appliances' azimuths said "the cloud's +y axis (the cloud is not georeferenced)"; without ifc, --crs
    was refused, so a PLY in UTM could never get true north."""
    import json

    import numpy as np

    rng = np.random.default_rng(0)
    z = rng.random(3000) * 12.0
    xyz = np.c_[rng.normal(0, 0.01, 3000) + 980000.0, rng.normal(0, 0.01, 3000) + 5800000.0, z]  # 4 deg E of zone
    np.save(tmp_path / "pole.npy", xyz)
    out = tmp_path / "o"
    assert main(["run", str(tmp_path / "pole.npy"), "--clean", "--appliances", "--crs", "EPSG:32631", "-q",
                 "--no-plots", "-o", str(out)]) == 0, capsys.readouterr().err
    section = json.loads((out / "pole_report.json").read_text())["appliances"]
    assert section["north"] == "true north" and section["north_offset_deg"] == pytest.approx(-5.55, abs=0.01)


def test_inspect_takes_the_crs_for_true_north(tmp_path, capsys):
    """'inspect tower.ply' of a PLY in UTM had no way to name its CRS: every azimuth came from the cloud's +y
    axis, up to 3 degrees off true north at a zone's edge."""
    import json

    import numpy as np

    rng = np.random.default_rng(0)
    z = rng.random(3000) * 12.0
    xyz = np.c_[rng.normal(0, 0.01, 3000) + 980000.0, rng.normal(0, 0.01, 3000) + 5800000.0, z]
    np.save(tmp_path / "pole.npy", xyz)
    assert main(["inspect", str(tmp_path / "pole.npy"), "--crs", "EPSG:32631", "-q", "-o", str(tmp_path / "o")]) \
        == 0, capsys.readouterr().err
    a = json.loads((tmp_path / "o" / "pole_inspection.json").read_text())["appliances"]
    assert a["north"] == "true north" and a["north_offset_deg"] == pytest.approx(-5.55, abs=0.01)
    assert main(["inspect", str(tmp_path / "pole.npy"), "--crs", "EPSG:4326", "-q", "-o", str(tmp_path / "p")]) == 2
