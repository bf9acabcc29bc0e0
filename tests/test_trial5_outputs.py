"""Defects found by the fifth user trial (a tower owner's job end to end): the comparison report's words for
which way its views look and its azimuths' north, the contract CSV as spreadsheets save it, a fleet folder of
site folders."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from towerskel.core.compare.report_html import elevations_caption, view_name, write_compare_html
from towerskel.core.errors import InputFileError, ParameterError
from towerskel.core.fleet import expand_inputs
from towerskel.core.inventory.contract import read_contract


def _report(crs):
    survey = {"source": "runs/2025", "cloud": "tower.ply", "points": 1000, "lattice": {"members": 2},
              "resolution_m": 0.05, "ids_from_earlier_comparison": False, "crs": crs}
    return {"summary": {"verdict": "no change", "changes": 0, "members": 2, "member_states": {"measured": 2},
                        "appliances": 1},
            "alignment": {"joint_pairs": 8, "residual_rms_m": 0.003, "residual_rms_sigma_m": 0.0001,
                          "georeference_difference_m": 0.001, "fit": "rigid", "joints_earlier": 8,
                          "joints_later": 8, "residual_sigma_per_axis_m": 0.001, "translation_m": [0, 0, 0],
                          "translation_sigma_m": [0, 0, 0], "rotation_deg": 0.0, "rotation_sigma_deg": [0, 0, 0],
                          "scale": 1.0},
            "earlier": survey, "later": dict(survey, source="runs/2026"),
            "thresholds": {"detection_sigmas": 4.5, "alpha": 0.01, "calibration": {"bow": 1.0, "displacement": 1.0},
                           "min_bow_ratio": 1000, "present_share": 0.7, "absent_share": 0.25, "radius_m": 0.15,
                           "appliance_detection_sigmas": 4.0},
            "changes": [], "members": [],
            "appliances": {"rows": [{"id": "P01", "type": "panel", "state": "measured", "change": ""}],
                           "method": "towerskel.core.inventory (azimuths from the cloud's +y axis (its file names "
                                     "no CRS: give it, for true north))"}}


def test_the_comparison_s_views_say_north_only_when_a_crs_makes_y_grid_north(tmp_path):
    """compare.html titled its elevations 'looking north' / 'looking west' for a PLY that names no CRS (its +y
    any direction) and said nowhere what north its appliances' azimuths are from."""
    plain, utm = _report(None), _report("EPSG:32632")
    assert view_name(plain, 0) == "looking +y" and view_name(plain, 1) == "looking -x"
    assert view_name(utm, 0) == "looking grid north (+y)" and view_name(utm, 1) == "looking grid west (-x)"
    assert "not known to be north" in elevations_caption(plain)
    assert "grid north of EPSG:32632" in elevations_caption(utm) and "convergence" in elevations_caption(utm)
    cmp = SimpleNamespace(report=plain, earlier=SimpleNamespace(name="run2025"), later=SimpleNamespace(name="run2026"))
    html = write_compare_html(cmp, tmp_path / "compare.html", figures=False).read_text(encoding="utf-8")
    assert "<h2>Appliances</h2><p>Azimuths from the cloud&#x27;s +y axis" in html, html[-1500:]
    assert "clockwise seen from above" in html


def _contract(tmp_path, text: str, name="lease.csv", encoding="utf-8"):
    p = tmp_path / name
    p.write_bytes(text.encode(encoding))
    return p


def test_a_contract_saved_with_a_trailing_separator_or_decimal_commas_reads(tmp_path):
    """A spreadsheet's CSV: 'operator,type,count,' (a trailing separator on every line) was refused as the
    'unknown column(s) ''', and a semicolon file with decimal commas ('32,5') as not a number."""
    d = read_contract(_contract(tmp_path, "operator,type,count,height_min_m,\nOP-A,panel,3,32,\n"))
    assert [(x.operator, x.type, x.count, x.height[0]) for x in d] == [("OP-A", "panel", 3, 32.0)]
    d = read_contract(_contract(tmp_path, "operator,type,count\nOP-A,panel,3,,\n"))  # on the rows only
    assert [(x.operator, x.count) for x in d] == [("OP-A", 3)]
    d = read_contract(_contract(tmp_path, "\ufeffoperator;type;count;height_min_m;height_max_m\r\n"
                                          "OP-A;panel;3;32,5;35\r\n"))
    assert d[0].height == (32.5, 35.0)
    d = read_contract(_contract(tmp_path, "operator\ttype\tcount\theight_min_m\nOP-A\trru\t2\t30,25\n"))
    assert d[0].height[0] == 30.25
    # a comma-separated file keeps ',' as the separator: '32,5' there is two cells, refused as before
    with pytest.raises(InputFileError, match="row 2: 6 cells for 5 columns"):
        read_contract(_contract(tmp_path, "operator,type,count,height_min_m,height_max_m\nOP-A,panel,3,32,5,35\n"))
    # a column with no name holding values is named by its place
    with pytest.raises(InputFileError, match=r"row 1: column 4 has no name but row 2 has '35' in it"):
        read_contract(_contract(tmp_path, "operator,type,count,\nOP-A,panel,3,35\n"))
    # Excel's 'Unicode text' (UTF-16 with its byte order mark, tabs) reads too
    d = read_contract(_contract(tmp_path, "\ufeffoperator\ttype\tcount\nOP-B\tdish\t1\n", "u16.csv", "utf-16-le"))
    assert [(x.operator, x.type, x.count) for x in d] == [("OP-B", "dish", 1)]


def test_a_fleet_folder_of_site_folders_says_how_to_name_their_clouds(tmp_path):
    """'batch fleet/' of fleet/siteA/tower.ply and fleet/siteB/tower.ply said only 'the folder holds no point
    cloud file'."""
    for site in ("siteA", "site B"):
        (tmp_path / "fleet" / site).mkdir(parents=True)
        (tmp_path / "fleet" / site / "tower.ply").write_bytes(b"ply\n")
    with pytest.raises(ParameterError) as err:
        expand_inputs([str(tmp_path / "fleet")])
    msg = str(err.value)
    assert "2 clouds in its subfolders" in msg and "'" + str(tmp_path / "fleet") + "/**/*.ply'" in msg, msg
    (tmp_path / "empty").mkdir()
    with pytest.raises(ParameterError, match="the folder holds no point cloud file$"):
        expand_inputs([str(tmp_path / "empty")])


def _las(path, crs):
    import laspy
    import numpy as np
    import pyproj

    h = laspy.LasHeader(point_format=6, version="1.4")
    h.offsets, h.scales = [500000.0, 5400000.0, 100.0], [0.001] * 3
    h.add_crs(pyproj.CRS(crs))
    las = laspy.LasData(h)
    g = np.random.default_rng(0).uniform(0, 10, (200, 3)) + [500000.0, 5400000.0, 100.0]
    las.x, las.y, las.z = g[:, 0], g[:, 1], g[:, 2]
    las.write(path)
    return path


def test_compare_refuses_two_clouds_in_different_crss_before_any_work(tmp_path, capsys):
    """Two surveys of the same numbers in EPSG:32632 and EPSG:32633 (500 km apart) were compared as one place
    with no word of the CRSs."""
    from towerskel.core.cli import main

    a, b = _las(tmp_path / "y2025.laz", "EPSG:32632"), _las(tmp_path / "y2026.laz", "EPSG:32633")
    rc = main(["compare", str(a), str(b), "-o", str(tmp_path / "out"), "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and "different CRSs" in err and "EPSG:32632" in err and "EPSG:32633" in err, err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "out").exists(), err


def test_generate_counts_the_appliances_in_the_words_of_run_and_inspect(tmp_path, capsys):
    """generate printed 'appliances 'light' (seed 1): 3 panel, 3 rru, 1 dish, 1 omni of 1 operators' where run
    --appliances on its cloud says '3 panels, 2 radio units, ...'."""
    from towerskel.core.cli import main

    assert main(["generate", "--appliances", "light", "--seed", "1", "--points", "20000", "--no-dxf", "-q",
                 "-o", str(tmp_path / "g")]) == 0
    out = capsys.readouterr().out
    assert "appliances 'light' (seed 1): 3 panels, 3 radio units, 1 dish, 1 omni antenna of 1 operator\n" in out, out
