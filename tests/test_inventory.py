"""The appliance inventory: each type found and measured against the generator's truth, the contract check,
true north, the files (CSV, JSON, DXF, IFC) and the command line.

Fast: the towers' own truth lattices stand in for the clean lattice (the pipeline is tested elsewhere), clouds
of 1 M points or fewer.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from towerskel.core.errors import InputFileError
from towerskel.core.inventory import (ApplianceRecord, check_contract, read_contract, read_inventory,
                                      score_inventory, take_inventory, write_inventory_csv)
from towerskel.core.synthetic import build_tower, get_preset, sample_cloud
from towerskel.core.synthetic.appliances import add_appliance, appliance_records


def _boresight(az_deg: float, tilt_deg: float = 0.0):
    a, t = math.radians(az_deg), math.radians(tilt_deg)
    return (math.sin(a) * math.cos(t), math.cos(a) * math.cos(t), -math.sin(t))


def _up(az_deg: float, tilt_deg: float):
    a, t = math.radians(az_deg), math.radians(tilt_deg)
    return (math.sin(a) * math.sin(t), math.cos(a) * math.sin(t), math.cos(t))


def _one_of_each(origin=(0.0, 0.0, 0.0)):
    """The default tower without arms, and one appliance of each kind standing clear of it (truth records)."""
    truth = build_tower(get_preset("default", arms=0, origin=origin, gap_fraction=0.0))
    truth.meta["appliances"] = []
    o = np.asarray(origin, dtype=np.float64)
    items = [
        ApplianceRecord("panel", tuple(o + [0.0, 2.4, 30.0]), 1.4, 0.3, 0.12, up=_up(0, 4), boresight=_boresight(0, 4)),
        ApplianceRecord("rru", tuple(o + [2.6, 0.0, 28.0]), 0.5, 0.32, 0.16, boresight=_boresight(90)),
        ApplianceRecord("dish", tuple(o + [-2.6, 0.2, 24.0]), 0.9, 0.9, 0.3, boresight=_boresight(272, -1),
                        extra={"radome": True, "shroud_m": 0.16, "bowl_depth_m": 0.14}),
        ApplianceRecord("dish", tuple(o + [0.3, -2.9, 20.0]), 1.2, 1.2, 0.22, boresight=_boresight(178, 1),
                        extra={"radome": False, "focal_m": 0.42, "bowl_depth_m": 0.22}),
        ApplianceRecord("omni", tuple(o + [2.5, 2.5, 26.0]), 2.0, 0.12, 0.12),
    ]
    for r in items:
        add_appliance(truth, r)
    return truth


@pytest.fixture(scope="module")
def each_type():
    truth = _one_of_each()
    cloud = sample_cloud(truth, 900_000, seed=3)
    inv = take_inventory(truth, cloud.xyz_at(truth.offset))
    return truth, cloud, inv


def test_each_type_found_and_measured_against_its_truth(each_type):
    truth, cloud, inv = each_type
    want = appliance_records(truth)
    score = score_inventory(want, inv["records"])
    assert not score["_unmatched_truth"] and not score["_unmatched_found"], score
    for kind in ("panel", "rru", "dish", "omni"):
        s = score[kind]
        assert s["recall"] == 1.0 and s["precision"] == 1.0
        assert s["centre_m_max"] <= 0.05, (kind, s["centre_m_max"])  # the RAD centre within 5 cm
        assert s["size_rel_max"] <= 0.10, (kind, s["size_rel_max"])  # length / width / diameter within 10 %
        if kind != "omni":
            assert s["azimuth_deg_max"] <= 2.0 and s["tilt_deg_max"] <= 1.5, (kind, s)
    by_type = {r.type: r for r in inv["records"]}
    assert by_type["panel"].tilt_deg == pytest.approx(4.0, abs=1.0)  # the mechanical downtilt, positive down
    assert {r.extra.get("radome") for r in inv["records"] if r.type == "dish"} == {True, False}
    assert all(0 < r.confidence <= 1 and r.points > 100 for r in inv["records"])
    assert all(r.up[2] > 0 for r in inv["records"]), [(r.type, r.up) for r in inv["records"]]  # up is skywards
    assert [r.id for r in inv["records"]] == sorted({r.id for r in inv["records"]}, key=[r.id for r in
                                                                                           inv["records"]].index)
    assert inv["north"].startswith("the cloud's +y axis")


def _records():
    return [ApplianceRecord("panel", (0, 2, 30), 1.4, 0.3, 0.12, boresight=_boresight(10), rad_height_m=30.0, id="P01"),
            ApplianceRecord("panel", (2, 0, 30), 1.4, 0.3, 0.12, boresight=_boresight(100), rad_height_m=30.0,
                            id="P02"),
            ApplianceRecord("panel", (0, -2, 26), 2.6, 0.45, 0.18, boresight=_boresight(190), rad_height_m=26.0,
                            id="P03"),
            ApplianceRecord("rru", (2, 0, 29), 0.5, 0.3, 0.15, boresight=_boresight(100), rad_height_m=29.0, id="R01"),
            ApplianceRecord("dish", (-2, 0, 20), 0.6, 0.6, 0.2, boresight=_boresight(270), rad_height_m=20.0,
                            id="D01"),
            ApplianceRecord("omni", (2, 2, 24), 2.0, 0.1, 0.1, rad_height_m=24.0, id="O01")]


CONTRACT = """\
# leases of the test tower
operator,type,count,height_min_m,height_max_m,azimuth_from_deg,azimuth_to_deg,max_length_m,label
Alpha,panel,2,29,31,,,1.5,alpha panels
Alpha,rru,1,28,30,,,,alpha radio
Beta,panel,1,25,27,160,200,2.0,beta panel
Beta,dish,1,18,22,250,290,,beta link
Gamma,omni,1,30,34,,,,gamma omni
"""


def test_contract_check_lists_undeclared_missing_and_out_of_bounds(tmp_path):
    path = tmp_path / "leases.csv"
    path.write_text(CONTRACT)
    decs = read_contract(path)
    recs = _records()
    r = check_contract(recs, decs, source=str(path))
    ops = r["operators"]
    assert sorted(x["id"] for x in ops["Alpha"]["conforming"]) == ["P01", "P02", "R01"]
    assert [x["id"] for x in ops["Beta"]["over_size"]] == ["P03"]  # 2.6 m long, 2.0 allowed
    assert ops["Beta"]["over_size"][0]["violations"]["size"] == ["length 2.60 > 2.00 m"]
    assert [x["id"] for x in ops["Beta"]["conforming"]] == ["D01"]
    # the omni at 24 m is out of Gamma's 30-34 m band
    assert [x["id"] for x in ops["Gamma"]["out_of_band"]] == ["O01"]
    assert ops["Gamma"]["out_of_band"][0]["violations"]["band"] == pytest.approx(6.0)
    assert r["issues"] == 2 and not r["undeclared"]
    assert {x.id: x.operator for x in recs} == {"P01": "Alpha", "P02": "Alpha", "P03": "Beta", "R01": "Alpha",
                                                "D01": "Beta", "O01": "Gamma"}
    # one installed but not declared (a second dish), one declared but not found (the omni taken away)
    recs2 = _records()[:-1] + [ApplianceRecord("dish", (-2, 1, 12), 0.3, 0.3, 0.1, boresight=_boresight(200),
                                               rad_height_m=12.0, id="D02")]
    r2 = check_contract(recs2, decs)
    assert [x["id"] for x in r2["undeclared"]] == ["D02"]
    assert r2["operators"]["Gamma"]["not_found"] == [{"declaration": "gamma omni", "type": "omni",
                                                      "height_m": [30.0, 34.0], "sector_deg": None}]
    assert r2["summary"]["Gamma"] == {"conforming": 0, "out_of_band": 0, "out_of_sector": 0, "over_size": 0,
                                      "not_found": 1, "undeclared": 0, "declared": 1}
    assert next(x for x in recs2 if x.id == "D02").operator == ""
    # a third panel for Alpha in its band: its extra beyond the count
    recs3 = _records() + [ApplianceRecord("panel", (-2, 0, 30), 1.4, 0.3, 0.12, boresight=_boresight(280),
                                          rad_height_m=30.0, id="P04")]
    r3 = check_contract(recs3, decs)
    assert [x["id"] for x in r3["operators"]["Alpha"]["undeclared"]] == ["P04"]


@pytest.mark.parametrize("text, message", [
    ("operator,type\nA,panel\n", "the header lacks count"),
    ("operator,type,count,colour\nA,panel,1,red\n", "unknown column(s) 'colour'"),
    ("operator,type,count\nA,tv,1\n", "row 2: unknown appliance type 'tv'"),
    ("operator,type,count\nA,panel,1\nB,dish,two\n", "row 3: count must be a number, got 'two'"),
    ("operator,type,count\nA,panel,1.5\n", "row 2: count must be a whole number >= 0"),
    ("operator,type,count,height_min_m,height_max_m\nA,panel,1,30,20\n", "row 2: height_min_m 30 is above"),
    ("operator,type,count,azimuth_from_deg\nA,panel,1,10\n", "row 2: a sector needs both"),
    ("operator,type,count,azimuth_from_deg,azimuth_to_deg\nA,omni,1,0,90\n", "row 2: an omni antenna has no"),
    ("operator,type,count\n,panel,1\n", "row 2: the operator is empty"),
    ("# nothing\n", "the contract is empty"),
])
def test_bad_contract_refused_in_one_line_naming_file_and_row(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputFileError) as err:
        read_contract(path)
    assert message in str(err.value) and str(path) in str(err.value) and "\n" not in str(err.value)


def test_true_north_against_pyprojs_convergence():
    """A georeferenced cloud (UTM 31N, 1.5 degrees east of the central meridian): azimuths from true north, the
    grid's turned by PROJ's own meridian convergence there."""
    import pyproj  # pinned in requirements.txt
    from towerskel.core.inventory.north import north_of

    crs, x, y = "EPSG:32631", 603_000.0, 5_760_000.0
    lon, lat = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(x, y)
    conv = pyproj.Proj(crs).get_factors(lon, lat).meridian_convergence
    n = north_of(crs, x, y)
    assert n.name == "true north" and abs(conv) > 1.0  # east of the central meridian: about 1.2 degrees
    assert n.offset_deg == pytest.approx(-conv, abs=1e-3)
    # the inventory of a tower there: each azimuth = its grid azimuth + the convergence
    truth = _one_of_each(origin=(x, y, 80.0))
    cloud = sample_cloud(truth, 600_000, seed=5)
    grid = take_inventory(truth, cloud.xyz_at(truth.offset))
    true_ = take_inventory(truth, cloud.xyz_at(truth.offset), crs=crs)
    assert true_["north"] == "true north" and "meridian convergence" in true_["north_note"]
    for g, t in zip(grid["records"], true_["records"]):
        if g.azimuth_deg is not None:
            assert (t.azimuth_deg - g.azimuth_deg) % 360 == pytest.approx(conv % 360, abs=1e-3)
            assert t.boresight == g.boresight  # the vectors stay in the cloud's axes
    assert north_of(None).offset_deg == 0 and "not georeferenced" in north_of(None).name


def test_inventory_files_round_trip(tmp_path, each_type):
    truth, cloud, inv = each_type
    from towerskel.core.export.dxf_appliances import read_appliances_dxf, write_appliances_dxf
    from towerskel.core.inventory.report import appliance_section, write_inventory_json

    recs = inv["records"]
    csv_path = write_inventory_csv(recs, tmp_path / "a.csv")
    back = read_inventory(csv_path)
    assert [r.id for r in back] == [r.id for r in recs]
    for a, b in zip(recs, back):
        assert np.allclose(a.centre, b.centre, atol=1e-3) and np.allclose(a.size, b.size, atol=1e-3)
        assert (a.azimuth_deg is None) == (b.azimuth_deg is None)
    section = appliance_section(truth, cloud.xyz_at(truth.offset))
    write_inventory_json(section, tmp_path / "a.json")
    assert [r.id for r in read_inventory(tmp_path / "a.json")] == [r["id"] for r in section["items"]]
    dxf = write_appliances_dxf(recs, tmp_path / "a.dxf")
    got = read_appliances_dxf(dxf)
    assert [r.id for r in got] == [r.id for r in recs]
    assert max(np.abs(np.subtract(a.centre, b.centre)).max() for a, b in zip(recs, got)) < 1e-6
    import ezdxf

    layers = {e.dxf.layer for e in ezdxf.readfile(str(dxf)).modelspace()}
    assert layers == {"APPLIANCE_PANEL", "APPLIANCE_RRU", "APPLIANCE_DISH", "APPLIANCE_OMNI"}


def test_ifc_appliances_placed_and_sized(tmp_path):
    import ifcopenshell  # noqa: F401 - pinned in requirements.txt
    from towerskel.core.export.ifc import validate_ifc, write_ifc
    from towerskel.core.export.ifc_appliances import read_ifc_appliances

    truth = build_tower(get_preset("georef"))
    recs = [r.with_(centre=tuple(np.add(r.centre, [500000.0, 5400000.0, 100.0]))) for r in _records()]
    path = write_ifc(truth, tmp_path / "t.ifc", crs="EPSG:32631", appliances=recs)
    assert validate_ifc(path) == []
    got = {r.id: r for r in read_ifc_appliances(path)}
    assert set(got) == {r.id for r in recs}
    for r in recs:
        g = got[r.id]
        assert np.abs(np.subtract(g.centre, r.centre)).max() < 1e-6 and np.allclose(g.size, r.size)
        assert g.type == r.type and (g.azimuth_deg is None) == (r.azimuth_deg is None)
        if r.azimuth_deg is not None:
            assert (g.azimuth_deg - r.azimuth_deg + 180) % 360 - 180 == pytest.approx(0.0, abs=1e-6)
    text = path.read_text()
    assert text.count("IFCCOMMUNICATIONSAPPLIANCE(") == len(recs) and "'microwave dish'" in text


def test_inspect_command_writes_the_inventory_and_checks_the_contract(tmp_path, each_type):
    truth, cloud, inv = each_type
    from towerskel.core.export.text_format import write_lattice_text
    from towerskel.core.io import write_ply
    from towerskel.core.synthetic import truth_for_file

    lat = tmp_path / "tower_clean.txt"
    write_lattice_text(truth_for_file(truth), lat)
    ply = tmp_path / "tower.ply"
    write_ply(ply, cloud)
    contract = tmp_path / "leases.csv"
    contract.write_text("operator,type,count,height_min_m,height_max_m\nA,panel,1,29,31\nA,rru,2,,\n"
                        "B,dish,1,19,21\n")
    cmd = [sys.executable, "-m", "towerskel", "inspect", str(lat), "--cloud", str(ply), "--contract", str(contract),
           "-o", str(tmp_path / "out"), "-q"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    out = tmp_path / "out"
    data = json.loads((out / "tower_clean_appliances.json").read_text())
    c = data["contract"]
    assert c["summary"]["A"]["not_found"] == 1  # two radio units declared, one found
    # B's one dish is the one at 20 m; the dish at 24 m (B's count used) and the omni fit no declaration
    assert sorted(x["type"] for x in c["undeclared"]) == ["dish", "omni"]
    assert c["summary"]["B"]["conforming"] == 1 and c["summary"]["A"]["conforming"] == 2
    html = (out / "tower_clean_inspection.html").read_text()
    assert "Appliance inventory" in html and "Contract check" in html and "installed, declared by no operator" in html
    assert (out / "tower_clean_appliances.csv").read_text().startswith("id,type,operator,")
    # a bad contract: one line, exit 2, nothing written
    bad = tmp_path / "bad.csv"
    bad.write_text("operator,type,count\nA,panel,many\n")
    res = subprocess.run(cmd[:-5] + ["--contract", str(bad), "-o", str(tmp_path / "out2"), "-q"], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 2 and res.stderr.strip().count("\n") == 0 and "row 2" in res.stderr
    assert not (tmp_path / "out2").exists()


def test_front_and_back_face_of_a_panel_with_its_pipe_behind():
    from towerskel.core.inventory.measure import front_and_back
    from towerskel.core.inventory.shapes import two_faces

    rng = np.random.default_rng(0)
    # depth projections of the points turned along the boresight: the panel's front (+5 cm) and back (-5 cm),
    # the pipe's back 15 cm behind the panel's and a few bracket points between
    v = np.r_[rng.normal(0.05, 0.015, 400), rng.normal(-0.05, 0.015, 400), rng.normal(-0.20, 0.015, 150),
              rng.uniform(-0.15, -0.07, 20)]
    back, front = front_and_back(v, 0.015)
    assert front == pytest.approx(0.05, abs=0.01) and back == pytest.approx(-0.05, abs=0.01)
    lo, _ = two_faces(v, 0.015)  # the extremes reach the pipe
    assert lo < -0.08
    assert front_and_back(rng.normal(0.0, 0.015, 300), 0.015) is None  # one face only


def test_mounted_panels_and_radio_units_on_t_arms():
    """The light layout (three panels on T-arms, a radio unit below each on the same pipe, a dish on a leg's
    pipe, an omni on a side arm) at 700 k points: each panel found whole (not cut into radio-unit-sized pieces at
    its brackets) and measured without the pipe behind it."""
    truth = build_tower(get_preset("default", appliances="light", appliance_seed=2))
    cloud = sample_cloud(truth, 700_000, seed=5)
    inv = take_inventory(truth, cloud.xyz_at(truth.offset))
    want = appliance_records(truth)
    score = score_inventory(want, inv["records"])
    matched = sum(score[t]["matched"] for t in ("panel", "rru", "dish", "omni") if t in score)
    assert matched >= len(want) - 2, score
    assert score["panel"]["matched"] >= 2 and score["panel"]["found"] <= 3, score["panel"]
    assert score["panel"]["depth_rel_max"] <= 0.3, score["panel"]  # 10 cm deep, not the 25 cm with the pipe
    assert score["rru"]["found"] <= 4, score["rru"]  # no panel pieces typed radio units
