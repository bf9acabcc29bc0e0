"""Defects a user with real scans met in the outputs' words (the fourth user trial): a CRS that does not fit
the lattice's coordinates, and an empty lattice said to be backed by its points."""

from __future__ import annotations

import numpy as np
from towerskel.core.export.bim import crs_misfit, write_bim_outputs
from towerskel.core.lattice import Lattice
from towerskel.core.quality import with_evidence

RD = np.array([228903.0, 578611.0, 6.0])  # the AHN pylon's Dutch national grid (EPSG:28992) position


def _pylon_stub():
    nodes = np.array([(0, 0, 0), (4, 0, 0), (2, 1, 30)], dtype=float)
    return Lattice(nodes=nodes, edges=np.array([(0, 2), (1, 2), (0, 1)]), offset=RD,
                   edge_class=["leg", "leg", "horizontal"])


def test_a_crs_whose_area_of_use_the_lattice_lies_outside_is_said_so():
    centre = RD + [2.0, 0.3, 10.0]
    assert crs_misfit("EPSG:28992", centre) == ""  # the Dutch grid: the pylon is in the Netherlands
    text = crs_misfit("EPSG:2154", centre)  # Lambert-93: these coordinates lie south of the equator in it
    assert "EPSG:2154 does not fit" in text and "(228905, 578611)" in text and "France" in text, text
    assert ".:" not in text  # PROJ's area name ends with a full stop: not before the colon
    text = crs_misfit("EPSG:4326", centre)  # a LAS header naming WGS 84 over metres: refused as --crs, not there
    assert "EPSG:4326 is geographic" in text and "(228905, 578611) are metres" in text, text


def test_the_ifc_export_warns_of_a_crs_that_does_not_fit(tmp_path):
    _, summary = write_bim_outputs(_pylon_stub(), {"ifc": tmp_path / "p.ifc"}, crs="EPSG:2154")
    assert any("does not fit the lattice's coordinates" in w for w in summary["warnings"]), summary["warnings"]
    _, summary = write_bim_outputs(_pylon_stub(), {"ifc": tmp_path / "q.ifc"}, crs="EPSG:28992")
    assert not any("does not fit" in w for w in summary["warnings"]), summary["warnings"]


def test_an_empty_lattice_is_not_said_to_be_backed_by_the_points():
    empty = Lattice(nodes=np.zeros((0, 3)), edges=np.zeros((0, 2), dtype=np.int64))
    empty.meta["evidence"] = {"tolerance_m": 0.31, "measured_share": 0.7, "members": 0, "origins": {},
                              "measured": {"count": 0, "length_m": 0.0}, "inferred": {"count": 0, "length_m": 0.0},
                              "body_coverage": 0.0}
    q = with_evidence({"verdict": "too sparse", "verdict_text": "too sparse for a lattice"}, empty)
    assert "every member is backed" not in q["verdict_text"], q["verdict_text"]
    assert "no members" in q["evidence_text"], q["evidence_text"]


def test_map_grid_coordinates_near_a_zero_easting_are_not_written_minus_zero(tmp_path):
    lat = _pylon_stub()
    lat.offset = np.array([-2.3, 1628361.0, 172.0])  # a UAV tower whose x runs about 0 (its centre -0.3)
    _, summary = write_bim_outputs(lat, {"ifc": tmp_path / "u.ifc"})
    text = next(w for w in summary["warnings"] if "map-grid coordinates" in w)
    assert "(0, 1628361)" in text and "(-0," not in text, text
