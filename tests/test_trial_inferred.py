"""Trial as a user (second round): the members the points do not back are marked as inferred in every
finite-element output a tower engineer takes further -- the OpenSees script, the STAAD file and the
``analyse`` printout and JSON -- and the counts agree with the lattice's own.

Before, ``analyse pylon_07CZ2_14_clean.txt`` (32 of 234 members inferred: 18 template, 13 unsupported,
1 bridge) said "194 nodes, 234 elements" and nothing else, and the OpenSees / STAAD models held no trace of
which elements were inferred: an inferred leg went on as if measured.
"""

import numpy as np

from towerskel.core.lattice import Lattice
from towerskel.core.structural import build_frame_model
from towerskel.core.structural.analysis import analyse, summary_lines
from towerskel.core.structural.opensees import write_opensees_script
from towerskel.core.structural.staad import read_staad, write_staad


def _tower():
    """A 2-storey square tower: 4 legs in two pieces, a ring at each level, and the points backing only
    some members (two legs' upper pieces from a template, one ring member unsupported)."""
    nodes = [(x, y, z) for z in (0.0, 3.0, 6.0) for x, y in ((0, 0), (2, 0), (2, 2), (0, 2))]
    edges, cls = [], []
    for k in range(4):
        edges += [(k, k + 4), (k + 4, k + 8)]
        cls += ["leg", "leg"]
    for lev in (4, 8):
        for k in range(4):
            edges.append((lev + k, lev + (k + 1) % 4))
            cls.append("horizontal")
    for k in range(4):
        edges.append((k, 4 + (k + 1) % 4))
        cls.append("diagonal")
    lat = Lattice(nodes=nodes, edges=edges, edge_class=cls)
    origin = np.array(["measured"] * lat.n_edges, dtype=object)
    origin[[1, 3]] = "template"
    origin[12] = "unsupported"
    lat.edge_attrs["origin"] = origin
    return lat


def test_the_fe_outputs_name_the_inferred_members_and_count_them_as_the_lattice_does(tmp_path):
    lat = _tower()
    model = build_frame_model(lat)
    assert model.inferred().sum() == 3 and model.inferred_origins() == {"template": 2, "unsupported": 1}
    names = model.names()
    assert names[1] == "leg 1 inferred (template)" and names[0] == "leg 0"

    res = analyse(model)
    assert res["model"]["inferred_elements"] == 3
    lines = summary_lines(res, "t.txt")
    assert lines[1].startswith("inferred: 3 of the 20 elements are members the points do not back "
                               "(2 template, 1 unsupported)")

    script = write_opensees_script(model, tmp_path / "t.py", 1e4).read_text()
    assert "Inferred: 3 element(s)" in script
    assert "INFERRED = [2, 4, 13]" in script  # element tags (lattice edge + 1 here: every member kept)

    std = write_staad(model, tmp_path / "t.std", 1e4).read_text()
    comments = " ".join(line[1:].strip() for line in std.splitlines() if line.startswith("*"))
    assert "inferred, the points do not back them (2 template, 1 unsupported): members 2 4 13 " in comments
    assert "* 2: leg 1 inferred (template)" in std
    assert len(read_staad(tmp_path / "t.std").members) == 20  # the comments do not change what STAAD reads


def test_a_lattice_without_evidence_says_nothing_inferred(tmp_path):
    lat = _tower()
    del lat.edge_attrs["origin"]
    model = build_frame_model(lat)
    assert not model.inferred().any()
    assert not any(line.startswith("inferred") for line in summary_lines(analyse(model)))
    assert "INFERRED = []" in write_opensees_script(model, tmp_path / "t.py", 1e4).read_text()
    assert "inferred" not in write_staad(model, tmp_path / "t.std", 1e4).read_text()


def test_the_inspection_report_counts_and_names_the_inferred_members(tmp_path):
    """``inspect`` on the AHN pylon listed its 234 members in the bill of materials with no word of the 32
    inferred ones: 27 of its 44 legs the points do not back read as legs like the measured ones."""
    import re

    from towerskel.core.inspection import inspect_tower, write_inspection_html
    from towerskel.core.inspection.plots import elevations

    lat = _tower()
    r = inspect_tower(lat)
    m = r["members"]
    assert [x["origin"] for x in m["members"]][:4] == ["measured", "template", "measured", "template"]
    tot = {x["class"]: x for x in m["totals"]}
    assert (tot["leg"]["count"], tot["leg"]["inferred"]) == (8, 2)
    assert (tot["horizontal"]["inferred"], tot["total"]["inferred"]) == (1, 3)
    assert "3 of the 20 members are inferred (2 template, 1 unsupported)" in m["note"]
    write_inspection_html(r, lat, tmp_path / "r.html")
    text = re.sub(r"\s+", " ", re.sub(r"<[^>]+>", " ", (tmp_path / "r.html").read_text()))
    assert "class count inferred length m" in text and " leg 8 2 " in text
    assert "origin" in text and " template " in text
    # the elevations draw them apart: the same picture without the evidence differs
    plain = _tower()
    del plain.edge_attrs["origin"]
    assert elevations(lat, None, {}) != elevations(plain, None, {})


def test_the_fleet_table_counts_the_inferred_members_as_the_report_does(shared_data, tmp_path):
    """``batch`` of a folder holding the AHN pylon: its row said 'clean_members 234' and nothing of the 32 the
    points do not back, which the tower's own report counts apart."""
    import json

    from towerskel.core.fleet import SUMMARY_COLUMNS, FleetOptions, process_tower

    src = shared_data / "ahn_transmission_corridor" / "pylon_07CZ2_14.laz"
    row = process_tower(str(src), str(tmp_path / "out"), FleetOptions())
    assert row["status"] == "ok", row["error"]
    report = json.loads(open(row["outputs"]["json"]).read())
    assert row["inferred_members"] == report["evidence"]["inferred"]["count"] > 0
    assert row["clean_members"] == report["evidence"]["members"]
    assert SUMMARY_COLUMNS.index("inferred_members") == SUMMARY_COLUMNS.index("clean_members") + 1


def test_the_run_printout_counts_the_inferred_members(capsys):
    """'run pylon_07CZ2_14.laz --clean' printed 'clean lattice: 194 joints, 234 members (... leg 44 ...)' with
    the 32 inferred members in those counts and no word of them on that line."""
    from towerskel.core.cli.summary import print_clean_summary

    print_clean_summary(_tower(), noun="joints")
    line = capsys.readouterr().out.strip()
    assert line.endswith("; 3 of them inferred (2 template, 1 unsupported): the points do not back them"), line
    plain = _tower()
    del plain.edge_attrs["origin"]
    print_clean_summary(plain, noun="joints")
    assert "inferred" not in capsys.readouterr().out


def test_inspect_measures_heights_from_the_same_base_as_the_run(shared_data):
    """'inspect pylon_07CZ2_14.laz' put the base at 23.10 m (its lowest level found, a cross-arm: the pylon's
    legs reach down to 6.07 m) where 'run --clean --appliances' of the same cloud put it at 6.07 m: every RAD
    height above the base would differ by 17 m between the two reports."""
    from towerskel.core.inspection import inspect_tower
    from towerskel.core.job import JobSpec, run_job

    src = shared_data / "ahn_transmission_corridor" / "pylon_07CZ2_14.laz"
    job = run_job(JobSpec(cloud=src, clean=True, appliances=True))
    r = inspect_tower(job.clean, job.cloud)
    assert not r["plumb"]["measured"]
    assert abs(r["frame"]["base_z_m"] - job.appliances["base_z_m"]) < 0.01, (r["frame"]["base_z_m"],
                                                                               job.appliances["base_z_m"])
    assert r["appliances"]["base_z_m"] == r["frame"]["base_z_m"]


def test_the_run_printout_says_measured_only_left_the_inferred_out(capsys):
    """'run ... --clean --measured-only' wrote 202 members but printed the 234 of the lattice with no word that
    the 32 inferred ones were not in the files."""
    from towerskel.core.cli.summary import print_clean_summary

    print_clean_summary(_tower(), noun="joints", left_out=True)
    assert capsys.readouterr().out.strip().endswith(
        "the points do not back them; left out of the clean outputs (--measured-only)")


def test_the_ifc_analysis_view_says_which_members_are_inferred(tmp_path):
    """The IFC's structural analysis model (IfcStructuralCurveMember, what an FE tool reads) held no mark of the
    inferred members: only their physical IfcMember's property set did."""
    import ifcopenshell

    from towerskel.core.export.ifc import write_ifc

    lat = _tower()
    path = write_ifc(lat, tmp_path / "t.ifc")
    curves = ifcopenshell.open(str(path)).by_type("IfcStructuralCurveMember")
    marked = sorted(c.Description for c in curves if c.Description)
    assert marked == ["inferred (template): the points do not back it"] * 2 + \
        ["inferred (unsupported): the points do not back it"]
