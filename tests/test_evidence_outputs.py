"""The evidence per member and measured vs inferred through every output: text, DXF, IFC, JSON report."""

from __future__ import annotations

import numpy as np
import pytest

from towerskel.core.evidence import EVIDENCE_KEYS, attach_evidence, inferred_mask
from towerskel.core.export import dxf, dxf_fast
from towerskel.core.export.text_format import SIGNATURE, read_lattice_text, write_lattice_text
from towerskel.core.errors import InputFileError
from towerskel.core.lattice import Lattice
from scanned_members import box_tower_frame

OFFSET = np.array([155000.0, 463000.0, 2.0])


def _cloud_along(lat, skip=(), per_metre=150, seed=0):
    rng = np.random.default_rng(seed)
    pts = []
    for k, (a, b) in enumerate(lat.edges):
        if k in skip:
            continue
        p, q = lat.nodes[a], lat.nodes[b]
        t = rng.random(int(per_metre * np.linalg.norm(q - p)))[:, None]
        pts.append(p + t * (q - p) + rng.normal(0, 0.01, (len(t), 3)))
    return np.vstack(pts)


def evidence_lattice() -> Lattice:
    """A 2 x 2 x 6 m tower: four legs, horizontals at 0, 3 and 6 m, a diagonal per face in the lower panel;
    the points miss the top horizontal of face 0 (unsupported) and a leg placed by symmetry."""
    nodes, edges, cls = box_tower_frame()
    lat = Lattice(nodes, edges, offset=OFFSET, edge_class=cls)
    origin = ["measured"] * lat.n_edges
    origin[7] = "symmetry"  # leg 3's upper piece
    lat.edge_attrs["origin"] = origin
    top0 = 8 + 2 * 4  # the top horizontal of face 0
    attach_evidence(lat, _cloud_along(lat, skip=(7, top0)), 0.1)
    assert lat.edge_attrs["origin"][top0] == "unsupported" and lat.edge_attrs["origin"][7] == "symmetry"
    return lat


def _same_attrs(a: Lattice, b: Lattice):
    assert list(a.edge_attrs) == list(b.edge_attrs)
    for name, col in a.edge_attrs.items():
        got = b.edge_attrs[name]
        assert got.dtype == col.dtype, name
        if col.dtype == np.float64:
            assert np.array_equal(got, col, equal_nan=True), name
        else:
            assert got.tolist() == col.tolist(), name


# ------------------------------------------------------------------------------------- text format
def test_text_round_trip_exact(tmp_path):
    lat = evidence_lattice()
    assert np.isnan(lat.edge_attrs["residual"]).any()  # NaN for the members without points survives
    back = read_lattice_text(write_lattice_text(lat, tmp_path / "a.txt"))
    _same_attrs(lat, back)
    assert back.meta["evidence"]["inferred"]["count"] == 2
    assert inferred_mask(back).tolist() == inferred_mask(lat).tolist()
    text = (tmp_path / "a.txt").read_text()
    assert text.splitlines()[0] == SIGNATURE  # still version 1: the beam rows are unchanged
    assert '#: beam_attrs = {"support": "float", "support_points": "int", "residual": "float", ' \
           '"longest_gap": "float", "origin": "str"}' in text
    row = next(ln.split() for ln in text.splitlines() if ln.startswith("attr 16 "))
    assert row[3:5] == ["0", "nan"] and row[6] == "unsupported"


def test_text_old_files_and_scripts_still_work(tmp_path):
    import pandas as pd

    lat = evidence_lattice()
    f = write_lattice_text(lat, tmp_path / "a.txt")
    # the documented pandas recipe reads it, the beam rows as before; the attr rows have their own type
    t = pd.read_csv(f, sep=r"\s+", comment="#", header=None, names=range(8))
    beams = t[t[0] == "beam"]
    assert len(beams) == lat.n_edges and set(beams[6]) == {"leg", "horizontal", "diagonal"}
    attrs = t[t[0] == "attr"]
    assert attrs[6].tolist() == list(lat.edge_attrs["origin"])
    # a file without attributes (every file before) reads without any
    plain = Lattice(lat.nodes, lat.edges, offset=lat.offset, edge_class=lat.edge_class)
    assert read_lattice_text(write_lattice_text(plain, tmp_path / "b.txt")).edge_attrs == {}
    # a beam added by hand without an attr row gets empty values
    lines = f.read_text().splitlines()
    lines = [ln for ln in lines if not ln.startswith("#: beams =")]
    lines.insert(next(i for i, ln in enumerate(lines) if ln.startswith("# attr")) - 1, "beam 99 0 5")
    (tmp_path / "c.txt").write_text("\n".join(lines) + "\n")
    c = read_lattice_text(tmp_path / "c.txt")
    assert c.n_edges == lat.n_edges + 1
    assert c.edge_attrs["origin"][-1] == "" and np.isnan(c.edge_attrs["support"][-1])


@pytest.mark.parametrize("body,line,words", [
    ("node 0 0 0 0\nnode 1 1 0 0\nbeam 0 0 1\nattr 0 1.0\n", 5, "without a '#: beam_attrs"),
    ('#: beam_attrs = {"support": "float"}\nnode 0 0 0 0\nnode 1 1 0 0\nbeam 0 0 1\nattr 0 1.0 2\n', 6,
     "2 values, the header declares 1"),
    ('#: beam_attrs = {"support": "real"}\nnode 0 0 0 0\n', 2, "beam_attrs must map"),
    ('#: beam_attrs = {"n": "int"}\nnode 0 0 0 0\nnode 1 1 0 0\nbeam 0 0 1\nattr 0 x\n', 6, "'x' is not an integer"),
    ('#: beam_attrs = {"n": "int"}\nnode 0 0 0 0\nnode 1 1 0 0\nbeam 0 0 1\nattr 3 1\n', 6, "beam 3, which is not"),
])
def test_text_bad_attr_rows_give_one_line(tmp_path, body, line, words):
    f = tmp_path / "bad.txt"
    f.write_text(SIGNATURE + "\n" + body)
    with pytest.raises(InputFileError) as err:
        read_lattice_text(f)
    assert f"line {line}" in str(err.value) and words in str(err.value) and "bad.txt" in str(err.value)


# ------------------------------------------------------------------------------------------- DXF
def test_dxf_inferred_layers_xdata_and_round_trip(tmp_path):
    import ezdxf

    lat = evidence_lattice()
    f = dxf.write_dxf(lat, tmp_path / "a.dxf")
    doc = ezdxf.readfile(f)
    assert not doc.audit().errors
    colours = {la.dxf.name: la.dxf.color for la in doc.layers}
    assert colours["BEAMS_LEG_INFERRED"] == dxf.INFERRED_COLOUR == 30
    assert colours["BEAMS_HORIZONTAL_INFERRED"] == 30 and "BEAMS_DIAGONAL_INFERRED" not in colours
    lines = [e for e in doc.modelspace() if e.dxftype() == "LINE"]
    inf = inferred_mask(lat)
    for k, e in enumerate(lines):
        layer = dxf.class_layer(lat.edge_class[k]) + ("_INFERRED" if inf[k] else "")
        assert e.dxf.layer == layer
    xd = [(t.code, t.value) for t in lines[16].get_xdata(dxf.APPID)]
    assert xd[:3] == [(1000, "beam"), (1071, 16), (1071, 0)]
    assert dict(zip([v for _, v in xd[3::2]], xd[4::2])) == {
        "support": (1040, lat.edge_attrs["support"][16]), "support_points": (1071, 0),
        "longest_gap": (1040, lat.edge_attrs["longest_gap"][16]), "origin": (1000, "unsupported")}  # no NaN residual
    back = dxf.read_dxf(f)
    _same_attrs(lat, back)
    assert back.edge_class == lat.edge_class  # the class from an inferred layer too
    assert back.meta.get("warnings") is None


def test_dxf_fast_path_is_ezdxfs_own_and_both_readers_agree(tmp_path):
    import ezdxf
    from ezdxf import recover

    lat = evidence_lattice()
    fast = dxf.write_dxf(lat, tmp_path / "fast.dxf")
    plan = dxf._Layout(lat, True, True)
    doc = dxf.new_document(plan.layers, plan.offset, lat.meta.get("source", ""))
    dxf.add_lattice_entities(doc.modelspace(), lat)
    doc.saveas(tmp_path / "ezdxf.dxf")

    def entities(d):
        return [(e.dxftype(), e.dxf.layer, [(t.code, t.value) for t in e.get_xdata(dxf.APPID)])
                for e in d.modelspace()]

    assert entities(ezdxf.readfile(fast)) == entities(ezdxf.readfile(tmp_path / "ezdxf.dxf"))
    assert dxf_fast.read_fast(fast.read_bytes(), fast) is not None  # the fast reader reads it ...
    rdoc, _ = recover.readfile(fast)
    ents = dxf._from_document(rdoc)  # ... and ezdxf alone gives the same attributes
    slow = dxf._build_lattice(ents, fast, 1e-6)
    _same_attrs(dxf.read_dxf(fast), slow)
    # a binary DXF (read by ezdxf) too
    ezdxf.readfile(fast).saveas(tmp_path / "b.dxf", fmt="bin")
    _same_attrs(lat, dxf.read_dxf(tmp_path / "b.dxf"))


def test_dxf_line_drawn_in_cad_is_a_hand_member(tmp_path):
    import ezdxf

    lat = evidence_lattice()
    f = dxf.write_dxf(lat, tmp_path / "a.dxf")
    doc = ezdxf.readfile(f)
    doc.modelspace().add_line(tuple(lat.nodes[0] + OFFSET), tuple(lat.nodes[6] + OFFSET),
                              dxfattribs={"layer": "BEAMS_DIAGONAL"})
    doc.saveas(tmp_path / "edited.dxf")
    back = dxf.read_dxf(tmp_path / "edited.dxf")
    assert back.n_edges == lat.n_edges + 1
    assert back.edge_attrs["origin"][-1] == "hand" and np.isnan(back.edge_attrs["support"][-1])
    assert back.edge_attrs["origin"][:-1].tolist() == lat.edge_attrs["origin"].tolist()


def test_dxf_without_attributes_unchanged(tmp_path):
    lat = evidence_lattice()
    plain = Lattice(lat.nodes, lat.edges, offset=lat.offset, edge_class=lat.edge_class)
    back = dxf.read_dxf(dxf.write_dxf(plain, tmp_path / "a.dxf"))
    assert back.edge_attrs == {}
    assert not any(name.endswith("_INFERRED") for name, _ in dxf._Layout(plain, True, True).layers)


def test_evidence_keys_are_the_stored_columns():
    lat = evidence_lattice()
    assert list(lat.edge_attrs) == list(EVIDENCE_KEYS)


# ------------------------------------------------------------------------------------------- IFC
@pytest.mark.parametrize("schema", ["IFC4X3_ADD2", "IFC4"])
def test_ifc_evidence_property_set_read_back(tmp_path, schema):
    import ifcopenshell
    import ifcopenshell.util.element

    from towerskel.core.export.ifc import EVIDENCE_PSET, read_ifc, validate_ifc, write_ifc

    lat = evidence_lattice()
    lat.meta["crs"] = "EPSG:28992"
    path = write_ifc(lat, tmp_path / "a.ifc", schema=schema, structural=False)
    f = ifcopenshell.open(str(path))
    members = sorted(f.by_type("IfcMember"), key=lambda m: int(m.Tag))
    assert len(members) == lat.n_edges
    inf = inferred_mask(lat)
    for k, m in enumerate(members):
        ps = ifcopenshell.util.element.get_psets(m)[EVIDENCE_PSET]
        assert ps["Support"] == pytest.approx(lat.edge_attrs["support"][k])
        assert ps["SupportPoints"] == lat.edge_attrs["support_points"][k]
        assert ps["LongestGap"] == pytest.approx(lat.edge_attrs["longest_gap"][k])
        assert ps["Origin"] == lat.edge_attrs["origin"][k] and ps["Inferred"] == bool(inf[k])
        if np.isfinite(lat.edge_attrs["residual"][k]):
            assert ps["Residual"] == pytest.approx(lat.edge_attrs["residual"][k])
        else:
            assert "Residual" not in ps  # no points: no residual
    layers = {la.Name: len(la.AssignedItems) for la in f.by_type("IfcPresentationLayerAssignment")}
    assert layers["BEAMS_LEG_INFERRED"] == 1 and layers["BEAMS_HORIZONTAL_INFERRED"] == 1
    assert layers["BEAMS_LEG"] == 7 and layers["BEAMS_HORIZONTAL"] == 11
    assert "TowerSkel inferred" in {s.Name for s in f.by_type("IfcSurfaceStyle")}
    back = read_ifc(path)
    assert back.edge_attrs["origin"].tolist() == lat.edge_attrs["origin"].tolist()
    assert np.allclose(back.edge_attrs["support"], lat.edge_attrs["support"])
    assert np.array_equal(np.isnan(back.edge_attrs["residual"]), np.isnan(lat.edge_attrs["residual"]))
    assert back.edge_attrs["support_points"].tolist() == lat.edge_attrs["support_points"].tolist()
    assert validate_ifc(path) == []


# ------------------------------------------------------------------------------------ the job
def test_job_report_and_outputs_hold_the_evidence(tmp_path):
    """A small dense tower: every clean member's evidence computed in the job, in its report (summary), its
    quality (measured and inferred counted apart), its text and DXF outputs and its timings."""
    from towerskel.core.job import JobSpec, output_paths, run_job
    from towerskel.core.synthetic import default_tower

    cloud, _ = default_tower(n_points=150_000, seed=0)
    paths = output_paths(tmp_path, "t", ["txt", "dxf", "json"], clean=True)
    job = run_job(JobSpec(cloud=cloud, clean=True, outputs=paths))
    ev = job.report["evidence"]
    assert set(EVIDENCE_KEYS) <= set(job.clean.edge_attrs)
    assert ev["members"] == job.clean.n_edges and ev["measured_only_outputs"] is False
    assert 0.05 <= ev["tolerance_m"] <= 0.15 and "spacing" in ev["tolerance_how"]
    assert ev["median_support"] >= 0.95 and ev["body_coverage"] >= 0.8
    assert ev["measured"]["count"] + ev["inferred"]["count"] == job.clean.n_edges
    q = job.quality
    assert q["measured_members"] == ev["measured"]["count"] and q["inferred_members"] == ev["inferred"]["count"]
    assert "Evidence: " in q["verdict_text"] and q["median_support"] == ev["median_support"]
    assert "evidence" in job.timings
    import json

    on_disk = json.loads(paths["json"].read_text())
    assert on_disk["evidence"]["median_support"] == ev["median_support"]
    txt = read_lattice_text(paths["clean_txt"])
    _same_attrs(job.clean, txt)
    assert dxf.read_dxf(paths["clean_dxf"]).edge_attrs["origin"].tolist() == job.clean.edge_attrs["origin"].tolist()


def test_job_measured_only_outputs_and_the_report_counts_the_rest(tmp_path, capsys):
    """An airborne pylon (shadowed side, members the points do not back): --measured-only writes the measured
    members only; the report still counts the inferred ones; the default writes them on their own layers."""
    from towerskel.core.cli import main
    from towerskel.core.job import JobSpec, output_paths, run_job
    from towerskel.core.synthetic.pylons import CLASS_PYLON, sample_pylon

    cloud, _, _ = sample_pylon("donau", 0)
    keep = cloud.classification == CLASS_PYLON
    from towerskel.core.cloud import PointCloud

    pylon = PointCloud(cloud.xyz[keep], offset=cloud.offset, classification=cloud.classification[keep])
    runs = {}
    for mo in (False, True):
        paths = output_paths(tmp_path / str(mo), "p", ["txt", "dxf", "json"], clean=True)
        runs[mo] = (run_job(JobSpec(cloud=pylon, clean=True, outputs=paths, measured_only=mo)), paths)
    job, paths = runs[False]
    n_inf = job.report["evidence"]["inferred"]["count"]
    assert n_inf >= 1 and job.quality["inferred_members"] == n_inf
    assert sum(job.quality["inferred_by_origin"].values()) == n_inf
    full = read_lattice_text(paths["clean_txt"])
    assert full.n_edges == job.clean.n_edges and inferred_mask(full).sum() == n_inf
    layers = set(dxf.read_dxf(paths["clean_dxf"]).edge_class)
    assert layers  # classes read back from the inferred layers too
    job_m, paths_m = runs[True]
    only = read_lattice_text(paths_m["clean_txt"])
    assert only.n_edges == job_m.clean.n_edges - job_m.report["evidence"]["inferred"]["count"]
    assert set(only.edge_attrs["origin"]) == {"measured"}
    assert only.meta["measured_only"]["inferred_members_left_out"] == job_m.report["evidence"]["inferred"]["count"]
    assert job_m.report["evidence"]["measured_only_outputs"] is True
    back = dxf.read_dxf(paths_m["clean_dxf"])
    assert back.n_edges == only.n_edges and not inferred_mask(back).any()
    # the command line: --measured-only needs --clean
    assert main(["run", str(paths["clean_txt"]), "--measured-only", "-o", str(tmp_path / "x")]) == 2
    assert "--measured-only chooses the clean lattice's members: add --clean" in capsys.readouterr().err


# ------------------------------------------------------------------------------------ the preview
def test_preview_draws_inferred_members_apart(tmp_path):
    from PIL import Image

    from towerskel.core.cloud import PointCloud
    from towerskel.core.plots import preview

    lat = evidence_lattice()
    cloud = PointCloud(_cloud_along(lat, skip=(7, 16)), offset=OFFSET)
    amber = np.array([int(preview.INFERRED_COLOUR[i:i + 2], 16) for i in (1, 3, 5)])

    def amber_pixels(path):
        img = np.asarray(Image.open(path).convert("RGB")).astype(int)
        return int((np.abs(img - amber).max(axis=2) <= 30).sum())

    assert amber_pixels(preview.write_preview(tmp_path / "a.png", lat, cloud)) > 100
    labels = [e[2] for e in preview.legend_entries(lat, cloud)]  # the legend the picture draws
    assert "inferred (2: 1 symmetry, 1 unsupported)" in labels
    # each class's measured members, and its inferred ones, which the run's summary counts with them
    assert "leg (7 measured + 1 inferred)" in labels and "horizontal (11 measured + 1 inferred)" in labels
    assert "diagonal (4)" in labels
    plain = Lattice(lat.nodes, lat.edges, offset=lat.offset, edge_class=lat.edge_class)
    assert amber_pixels(preview.write_preview(tmp_path / "b.png", plain, cloud)) < 20
    assert not any(e[2].startswith("inferred") for e in preview.legend_entries(plain, cloud))
