"""True north from a CRS that does not fit the cloud (a wrong CRS in a LAS header, or given by hand)."""

from __future__ import annotations

import pytest

from towerskel.core.inventory.north import north_of


def test_a_crs_that_does_not_fit_the_coordinates_gives_grid_north_and_says_so():
    """UTM-sized coordinates labelled RD New (EPSG:28992) put the tower at lon 154, lat 85 in that CRS: its
    'true north' turned every azimuth by 148 degrees."""
    n = north_of("EPSG:28992", 500000.0, 5400000.0)
    assert n.name.startswith("grid north of EPSG:28992") and n.offset_deg == 0.0
    assert "area of use" in n.note and "does not fit" in n.note


@pytest.mark.parametrize("crs, x, y, want", [("EPSG:28992", 155000.0, 463000.0, 0.0),  # Amersfoort
                                             ("EPSG:32631", 980000.0, 5800000.0, -5.55),  # 4 deg east of zone 31
                                             ("EPSG:32601", 500000.0, 5400000.0, 0.0)])  # next to the antimeridian
def test_towers_in_or_near_the_area_of_use_keep_true_north(crs, x, y, want):
    n = north_of(crs, x, y)
    assert n.name == "true north" and n.offset_deg == pytest.approx(want, abs=0.01), n


def test_map_coordinates_without_a_crs_are_not_called_not_georeferenced():
    """A PLY at UTM coordinates (500000, 5400000) got "the cloud's +y axis (the cloud is not georeferenced)"."""
    n = north_of(None, 500000.0, 5400000.0)
    assert n.name.startswith("the cloud's +y axis") and "names no CRS" in n.name and "--crs" in n.name
    assert north_of(None, 1.0, 2.0).name == "the cloud's +y axis (the cloud is not georeferenced)"
