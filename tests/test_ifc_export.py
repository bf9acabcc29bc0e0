"""IFC export: a hand-made lattice and the default tower -> IFC -> reopened with IfcOpenShell and validated.

The round trip compares what a BIM tool would read: one IfcMember per beam,
its end points in real-world coordinates (placements composed, the map
conversion applied) within 1e-6 m, its class and its profile; the files pass
``ifcopenshell.validate`` with the schema's WHERE rules.  The default tower
(a small generated cloud, georeferenced) also goes through the whole job and
OpenSees: its self weight converges and the reactions add up to the weight.
"""

import json
import subprocess
import sys

import ifcopenshell
import numpy as np
import pytest

from towerskel.core.cli import main
from towerskel.core.export.bim import BimOptions, write_bim_outputs
from towerskel.core.export.ifc import PREDEFINED_TYPE, read_ifc, read_ifc_members, validate_ifc, write_ifc
from towerskel.core.export.text_format import read_lattice_text
from towerskel.core.lattice import Lattice
from towerskel.core.structural import MemberMeasures, build_frame_model
from towerskel.core.structural.analysis import analyse

RD = np.array([155_000.0, 463_000.0, 2.5])  # a Dutch RD New (EPSG:28992) offset


def _hand_lattice():
    """A braced cube with a plan brace, a pole on top and an arm: every class, angles and tubes."""
    nodes = [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0), (0.1, 0.1, 3), (1.9, 0.1, 3), (1.9, 1.9, 3),
             (0.1, 1.9, 3), (1, 1, 3), (1, 1, 5.5), (1.8, 1, 5.2)]
    edges = [(0, 4), (1, 5), (2, 6), (3, 7), (4, 5), (5, 6), (6, 7), (7, 4), (0, 5), (1, 4), (1, 6), (2, 5),
             (4, 8), (8, 6), (8, 9), (9, 10), (3, 6)]
    cls = ["leg"] * 4 + ["horizontal"] * 4 + ["diagonal"] * 4 + ["plan"] * 2 + ["other", "other", ""]
    nodes = np.array(nodes, dtype=float) + [0.123456789, 0.987654321, 0.0]  # digits that must survive
    return Lattice(nodes=nodes, edges=edges, offset=RD, edge_class=cls, meta={"crs": "EPSG:28992"})


def _measures(lat):
    m = MemberMeasures.defaults(lat.edge_class)
    m.width[14], m.kind[14] = 0.1143, "tube"  # the pole: a measured tube
    m.measured[14], m.width_sigma[14], m.points[14], m.residual[14] = True, 0.0012, 4321, 0.004
    return m


@pytest.fixture(scope="module")
def hand_ifc(tmp_path_factory):
    lat = _hand_lattice()
    path = write_ifc(lat, tmp_path_factory.mktemp("ifc") / "hand.ifc", _measures(lat))
    return lat, path


def test_hand_lattice_round_trip_and_valid(hand_ifc):
    lat, path = hand_ifc
    im = read_ifc_members(path)
    assert len(im) == lat.n_edges and im.crs == "EPSG:28992" and im.schema == "IFC4X3"
    g = lat.global_nodes()
    assert np.abs(im.start - g[lat.edges[:, 0]]).max() < 1e-6
    assert np.abs(im.end - g[lat.edges[:, 1]]).max() < 1e-6
    assert np.array_equal(im.offset, RD)
    assert im.classes == lat.edge_class
    sections, of = _measures(lat).sections()
    assert im.profile_kind == [sections[i].kind for i in of]
    assert np.allclose(im.profile_width, [sections[i].width for i in of], rtol=0, atol=1e-12)
    assert np.allclose(im.profile_thickness, [sections[i].thickness for i in of], rtol=0, atol=1e-12)
    assert im.profile_name[14] == "CHS114x6" and im.profile_name[0] == "L100x100x10"
    assert im.psets[14]["Measured"] is True and im.psets[14]["SupportingPoints"] == 4321
    assert im.psets[14]["WidthUncertainty"] == pytest.approx(0.0012) and "WidthUncertainty" not in im.psets[0]
    assert im.psets[0]["SizeSource"] == "class default" and im.psets[3]["Length"] == pytest.approx(
        float(lat.edge_lengths()[3]))
    back = read_ifc(path)  # the lattice again: same nodes, same beams
    assert back.n_nodes == lat.n_nodes and back.n_edges == lat.n_edges
    assert np.array_equal(back.offset, RD)
    assert np.abs(back.global_nodes()[back.edges] - g[lat.edges]).max() < 1e-6
    assert validate_ifc(path, express_rules=True) == []


def test_hand_lattice_entities(hand_ifc):
    lat, path = hand_ifc
    f = ifcopenshell.open(str(path))
    members = f.by_type("IfcMember")
    assert {m.PredefinedType for m in members} == {PREDEFINED_TYPE[c] for c in lat.edge_class}
    assert len(f.by_type("IfcFacility")) == 1 and f.by_type("IfcSite") and f.by_type("IfcProject")
    mc = f.by_type("IfcMapConversion")[0]
    assert (mc.Eastings, mc.Northings, mc.OrthogonalHeight, mc.Scale) == (*RD, 1.0)
    assert mc.TargetCRS.Name == "EPSG:28992"
    joints = f.by_type("IfcRelConnectsElements")
    deg = lat.degree()
    assert len(joints) == int((deg[deg >= 2] - 1).sum())
    assert {j.Name for j in joints} == {f"joint {i}" for i in np.flatnonzero(deg >= 2)}
    curves = f.by_type("IfcStructuralCurveMember")
    assert len(curves) == lat.n_edges
    supports = [c for c in f.by_type("IfcStructuralPointConnection") if c.AppliedCondition]
    assert sorted(int(c.Name.split()[1]) for c in supports) == [0, 1, 2, 3]  # the leg feet
    assert len(f.by_type("IfcStructuralAnalysisModel")) == 1
    layers = {la.Name for la in f.by_type("IfcPresentationLayerAssignment")}
    assert layers == {"BEAMS_LEG", "BEAMS_HORIZONTAL", "BEAMS_DIAGONAL", "BEAMS_PLAN", "BEAMS_OTHER",
                      "BEAMS_UNCLASSIFIED"}


def test_global_ids_are_stable_and_follow_the_members(tmp_path):
    lat = _hand_lattice()
    a = read_ifc_members(write_ifc(lat, tmp_path / "a.ifc"))
    b = read_ifc_members(write_ifc(lat, tmp_path / "b.ifc"))
    assert a.guids == b.guids and len(set(a.guids)) == lat.n_edges
    moved = Lattice(lat.nodes.copy(), lat.edges, lat.offset, edge_class=lat.edge_class, meta=lat.meta)
    moved.nodes[10] += [0.0, 0.05, 0.0]  # the arm's tip: only the arm changes
    c = read_ifc_members(write_ifc(moved, tmp_path / "c.ifc"))
    assert [k for k in range(lat.n_edges) if a.guids[k] != c.guids[k]] == [15]


def test_ifc4_and_no_crs(tmp_path):
    lat = _hand_lattice()
    lat.meta.pop("crs")
    path = write_ifc(lat, tmp_path / "plain.ifc", schema="IFC4", structural=False)
    f = ifcopenshell.open(str(path))
    assert f.schema == "IFC4" and len(f.by_type("IfcBuilding")) == 1
    assert not f.by_type("IfcMapConversion") and not f.by_type("IfcStructuralAnalysisModel")
    im = read_ifc_members(path)  # the site's placement carries the offset: still real-world
    g = lat.global_nodes()
    assert np.abs(im.start - g[lat.edges[:, 0]]).max() < 1e-6 and im.crs is None
    assert validate_ifc(path) == []


def test_default_tower_job_ifc_valid_and_opensees_converges(tmp_path):
    """The default tower (300 k points, georeferenced at RD coordinates): the job writes IFC, OpenSees
    and STAAD; the IFC holds one valid element per clean member with exact real-world end points."""
    from towerskel.core.job import JobSpec, output_paths, run_job
    from towerskel.core.synthetic import TowerSpec, default_tower

    cloud, _ = default_tower(300_000, seed=1, spec=TowerSpec(origin=tuple(RD)))
    cloud.crs = "EPSG:28992"
    outs = output_paths(tmp_path, "tower", ("txt", "ifc", "opensees", "std", "json"), raw=False, clean=True)
    job = run_job(JobSpec(cloud=cloud, clean=True, outputs=outs))
    clean = job.clean
    assert set(job.written) == {"clean_txt", "clean_ifc", "clean_opensees", "clean_std", "json"}
    im = read_ifc_members(outs["clean_ifc"])
    assert len(im) == clean.n_edges > 150
    g = clean.global_nodes()
    assert np.abs(im.start - g[clean.edges[:, 0]]).max() < 1e-6
    assert np.abs(im.end - g[clean.edges[:, 1]]).max() < 1e-6
    assert im.classes == clean.edge_class and im.crs == "EPSG:28992"
    assert validate_ifc(outs["clean_ifc"], express_rules=True) == []
    report = json.loads(outs["json"].read_text())
    assert report["bim"]["members"]["measured"] > 0.9 * clean.n_edges
    # the same lattice through OpenSees: the self weight converges and the reactions add up to the weight
    res = analyse(build_frame_model(read_lattice_text(outs["clean_txt"]), job_measures(job)))
    sw = res["self_weight"]
    assert sw["converged"] and res["lateral"]["converged"]
    assert abs(sw["reaction_kN"][2] - sw["weight_kN"]) <= 1e-3 * sw["weight_kN"]
    assert res["lateral"]["top_displacement_mm"] > 0
    out = subprocess.run([sys.executable, str(outs["clean_opensees"])], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and "self weight: reactions" in out.stdout, out.stderr


def job_measures(job):
    from towerskel.core.export.bim import member_measures

    return member_measures(job.clean, job.cloud)


def test_cli_run_convert_analyse(tmp_path, capsys):
    lat = _hand_lattice()
    from towerskel.core.export.text_format import write_lattice_text

    txt = write_lattice_text(lat, tmp_path / "hand.txt")
    assert main(["convert", str(txt), str(tmp_path / "hand.ifc"), "--ifc-schema", "IFC4"]) == 0
    assert main(["convert", str(tmp_path / "hand.ifc"), str(tmp_path / "back.txt")]) == 0
    back = read_lattice_text(tmp_path / "back.txt")
    assert back.n_edges == lat.n_edges and back.edge_class == lat.edge_class and "member_profiles" not in back.meta
    assert np.abs(back.global_nodes()[back.edges] - lat.global_nodes()[lat.edges]).max() < 1e-6
    assert main(["convert", str(tmp_path / "hand.ifc"), str(tmp_path / "hand.std"), "--supports", "fixed"]) == 0
    assert "FIXED" in (tmp_path / "hand.std").read_text()
    capsys.readouterr()
    code = main(["analyse", str(txt), "--json", str(tmp_path / "a.json"), "--opensees", str(tmp_path / "a.py")])
    out = capsys.readouterr().out
    assert code == 1  # the arm's tip is a free end: listed, and the status says so
    # the pole and arm hang on the plan braces' centre alone: solved, but said to be no tower's figures
    assert "self weight: solved but suspect" in out and "free end: other 15" in out
    assert "hangs on one node: 2 members hang on node 8" in out
    rep = json.loads((tmp_path / "a.json").read_text())
    assert rep["mechanisms"][0]["kind"] == "free end" and (tmp_path / "a.py").is_file()
    # formats of the clean lattice without --clean: one line, before any work
    code = main(["run", str(txt), "--formats", "ifc"])
    err = capsys.readouterr().err
    assert code == 2 and "add --clean" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("module, command, says", [
    ("ifcopenshell", ["convert", "{txt}", "{out}.ifc"], "pip install ifcopenshell==0.9.0.post1"),
    ("openseespy", ["analyse", "{txt}"], "pip install openseespy==3.7.1.2"),
])
def test_a_missing_library_is_one_line(tmp_path, module, command, says):
    from towerskel.core.export.text_format import write_lattice_text

    txt = write_lattice_text(_hand_lattice(), tmp_path / "hand.txt")
    argv = [a.format(txt=txt, out=tmp_path / "x") for a in command]
    code = (f"import sys; sys.modules[{module!r}] = None\n"  # the library is absent for this interpreter
            "from towerskel.core.cli import main\n"
            f"sys.exit(main({argv!r}))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and says in lines[0] and "Traceback" not in res.stderr
    assert not (tmp_path / "x.ifc").exists()


def test_bim_outputs_refuse_unknown_kinds_and_bad_options(tmp_path):
    from towerskel.core.cli import arguments
    from towerskel.core.errors import ParameterError
    from towerskel.core.job import BIM_FORMATS

    assert arguments.CLEAN_FORMATS == BIM_FORMATS  # the command line offers what the job writes

    with pytest.raises(ParameterError, match="unknown BIM output kind"):
        write_bim_outputs(_hand_lattice(), {"sap": tmp_path / "x.s2k"})
    with pytest.raises(ParameterError, match="--lateral must be"):
        BimOptions(lateral_kn=-1).validate()
