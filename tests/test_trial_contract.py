"""The contract CSV as a user writes it (docs/inspection.md, "The contract CSV")."""

from __future__ import annotations

import math

import pytest

from towerskel.core.inventory import ApplianceRecord, check_contract, read_contract


def _panel(az_deg: float, i: int) -> ApplianceRecord:
    a = math.radians(az_deg)
    return ApplianceRecord("panel", (2 * math.sin(a), 2 * math.cos(a), 30.0), 1.4, 0.3, 0.12,
                           boresight=(math.sin(a), math.cos(a), 0.0), rad_height_m=30.0, id=f"P{i:02d}")


@pytest.mark.parametrize("sector", ["0,360", "-180,180", "90,450"])
def test_a_sector_of_a_full_turn_holds_every_azimuth(tmp_path, sector):
    """'azimuth_from_deg,azimuth_to_deg' of '0,360' was taken modulo 360 as 0 to 0: every panel not pointing
    due north came out 'out of sector'."""
    path = tmp_path / "leases.csv"
    path.write_text(f"operator,type,count,azimuth_from_deg,azimuth_to_deg\nOP-A,panel,4,{sector}\n")
    recs = [_panel(az, i) for i, az in enumerate((10.0, 100.0, 200.0, 300.0), start=1)]
    r = check_contract(recs, read_contract(path), source=str(path))
    assert r["summary"]["OP-A"]["conforming"] == 4 and r["summary"]["OP-A"]["out_of_sector"] == 0, r["summary"]


def test_a_sector_through_north_still_wraps(tmp_path):
    path = tmp_path / "leases.csv"
    path.write_text("operator,type,count,azimuth_from_deg,azimuth_to_deg\nOP-A,panel,4,300,60\n")
    recs = [_panel(az, i) for i, az in enumerate((10.0, 100.0, 200.0, 330.0), start=1)]
    r = check_contract(recs, read_contract(path))
    assert r["summary"]["OP-A"]["conforming"] == 2 and r["summary"]["OP-A"]["out_of_sector"] == 2


def test_findings_count_the_operators_extras_and_each_item_once(tmp_path):
    """'inspect --contract' printed 'contract leases.csv: 4 finding(s)' above per-operator lines listing 3 + 3
    items installed beyond the count, one out of sector and over size at once, one out of band and one
    declared by nobody: the extras were left out of the count and an item breaking two limits counted twice."""
    path = tmp_path / "leases.csv"
    path.write_text("operator,type,count,azimuth_from_deg,azimuth_to_deg,max_length_m\n"
                    "OP-A,panel,2,0,180,\nOP-B,panel,1,180,270,1.0\n")
    recs = [_panel(300.0, 5)]  # OP-B's, 1.4 m long: out of its sector and over its size
    recs += [_panel(az, i) for i, az in enumerate((10.0, 20.0, 30.0, 100.0), start=1)]  # OP-A's 2 and 2 extras
    r = check_contract(recs, read_contract(path))
    a, b = r["summary"]["OP-A"], r["summary"]["OP-B"]
    assert (a["conforming"], a["undeclared"]) == (2, 2)
    assert (b["out_of_sector"], b["over_size"]) == (1, 1)
    assert r["issues"] == 3  # two extras of OP-A, one item of OP-B


def test_inspection_html_lists_an_item_breaking_two_limits_once_in_words(tmp_path):
    """The inspection HTML listed a dish out of its sector and over its size twice, each time with the raw
    "({'sector': 57.6, 'size': ['length 1.78 > 1.20 m']})"."""
    from towerskel.core.inspection.report_html import _appliances

    path = tmp_path / "leases.csv"
    path.write_text("operator,type,count,azimuth_from_deg,azimuth_to_deg,max_length_m\nOP-B,panel,1,180,270,1.0\n")
    recs = [_panel(300.0, 1)]
    c = check_contract(recs, read_contract(path), source=str(path))
    html = _appliances({"appliances": {"measured": True, "items": [], "contract": c, "north": "x"}}, {})
    assert html.count("P01 panel") == 1, html
    assert "out of its sector, over its maximum size" in html
    assert "30.0° outside its sector; length 1.40 &gt; 1.00 m" in html and "{" not in html.split("<h3>")[1]
