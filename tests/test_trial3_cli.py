"""Trial as a user, third round: defects of the command line and the exports found by trying them (each test
fails without its fix)."""

import numpy as np

from towerskel.core.cli import main


def _truth_and_found():
    from towerskel.core.lattice import Lattice

    nodes = [(0, 0, 0), (0, 0, 3), (2, 0, 0), (2, 0, 3)]
    truth = Lattice(nodes=nodes, edges=[(0, 1), (2, 3), (1, 3)], edge_class=["leg", "leg", "horizontal"])
    truth.meta["generator"] = "towerskel.synthetic"
    found = Lattice(nodes=nodes, edges=[(0, 1), (2, 3)], edge_class=["leg", "leg"])
    found.meta["stage"] = "clean lattice"
    return truth, found


def test_score_refuses_a_dxf_truth_given_as_the_lattice(tmp_path, capsys):
    """'score run/tower_clean.txt tower/tower_truth.dxf' (the generator's DXF truth second) printed recall
    100.0 %, precision 92.3 % (99.6 % the right way round) with no word that the two were swapped: the truth's
    DXF did not say it was a generator's truth, as its text file's header does."""
    from towerskel.core.export.dxf import read_dxf, write_dxf
    from towerskel.core.export.text_format import write_lattice_text

    truth, found = _truth_and_found()
    write_dxf(truth, tmp_path / "t_truth.dxf")
    write_dxf(found, tmp_path / "t_clean.dxf")
    write_lattice_text(found, tmp_path / "t_clean.txt")
    back = read_dxf(tmp_path / "t_truth.dxf")
    assert back.meta.get("generator") == "towerskel.synthetic" and back.n_edges == 3
    assert "generator" not in read_dxf(tmp_path / "t_clean.dxf").meta
    for lattice in ("t_clean.txt", "t_clean.dxf"):
        assert main(["score", str(tmp_path / lattice), str(tmp_path / "t_truth.dxf"), "-q"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "t_truth.dxf is a generator's ground truth" in err[0], err
    assert main(["score", str(tmp_path / "t_truth.dxf"), str(tmp_path / "t_clean.dxf"), "-q"]) == 0
    # the DXF with the generator property, written by ezdxf, is read by ezdxf itself (a valid document)
    import ezdxf

    doc = ezdxf.readfile(tmp_path / "t_truth.dxf")
    assert doc.header.custom_vars.get("TOWERSKEL_GENERATOR") == "towerskel.synthetic"
    assert len(doc.modelspace().query("LINE")) == 3
    assert np.allclose(back.nodes + back.offset, truth.nodes + truth.offset)


def test_inspect_names_the_appliance_counts_as_run_does(capsys):
    """'inspect tower.ply' printed 'appliances: 1 panel, 3 rru' where 'run --appliances', batch and Blender print
    '1 panel, 3 radio units' (the words of inventory.report.counts_text), and 'none' for 'none found'."""
    from towerskel.core.cli import cmd_inspect, summary

    section = {"measured": True, "counts": {"panel": 1, "rru": 3}, "north": "the cloud's +y axis", "items": []}
    result = {"plumb": {"measured": False, "reason": "plumb not measured"},
              "straightness": {"measured": False, "reason": "bow not measured"}, "appliances": section}
    cmd_inspect._print(result)
    inspect_line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("appliances:"))
    summary.print_appliance_summary(section)
    run_line = capsys.readouterr().out.strip()
    assert inspect_line == run_line == "appliances: 1 panel, 3 radio units (azimuths from the cloud's +y axis)"
    cmd_inspect._print({**result, "appliances": {**section, "counts": {}}})
    assert "appliances: none found (" in capsys.readouterr().out


def test_convert_counts_the_inferred_members_as_run_does(tmp_path, capsys):
    """'convert pylon_07CZ2_14_clean.txt a.dxf' printed '193 nodes, 233 beams (classes: ...)' with no word of the
    32 members the points do not back, which run's line, the DXF's _INFERRED layers and the IFC count apart."""
    from towerskel.core.export.text_format import write_lattice_text

    _, found = _truth_and_found()
    found.edge_attrs["origin"] = np.array(["measured", "template"], dtype=object)
    found.edge_attrs["support"] = np.array([1.0, 0.1])
    write_lattice_text(found, tmp_path / "f_clean.txt")
    assert main(["convert", str(tmp_path / "f_clean.txt"), str(tmp_path / "f.dxf"), "-q"]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert line.endswith("2 beams (classes: leg); 1 of them inferred (1 template): the points do not back them"), line


def _cross(path, n=4_000):
    from towerskel.core.io import write_ply

    rng = np.random.default_rng(0)
    t = rng.uniform(-1, 1, n)
    e = lambda: rng.normal(0, 0.01, n)  # noqa: E731
    write_ply(path, np.vstack([np.c_[t, e(), e() + 1], np.c_[e(), t, e() + 1], np.c_[e(), e(), t + 1]]))
    return path


def test_run_names_the_files_an_earlier_run_left_in_its_folder(tmp_path, capsys):
    """'run tower.ply --clean --formats dxf txt json ifc -o out' then 'run tower.ply --clean -o out': the folder
    held the first run's tower_clean.ifc beside the second run's lattice, and the second run said nothing of it
    (only the hidden manifest's older_files did)."""
    cloud = _cross(tmp_path / "c.ply")
    out = tmp_path / "out"
    common = ["run", str(cloud), "-r", "0.05", "-t", "2", "-q", "--no-plots", "-o", str(out)]
    assert main(common + ["--formats", "dxf", "txt", "json"]) == 0
    assert "earlier run" not in capsys.readouterr().err
    assert main(common + ["--formats", "txt", "json"]) == 0
    cap = capsys.readouterr()
    err = [x for x in cap.err.splitlines() if "earlier run" in x]
    assert len(err) == 1 and err[0].startswith("warning: ") and err[0].count(".dxf") == 1, err
    assert "c_lattice.dxf" in err[0] and "c_lattice.txt" not in err[0], err
    (out / "c_lattice.dxf").unlink()  # gone: nothing to name
    assert main(common + ["--formats", "txt", "json"]) == 0
    assert "earlier run" not in capsys.readouterr().err
    # towerskel clean too: its dxf beside a later clean's txt
    base = ["clean", str(cloud), "-r", "0.05", "-t", "2", "-q", "-o", str(tmp_path / "cl")]
    assert main(base + ["--formats", "txt", "dxf"]) == 0 and main(base + ["--formats", "txt"]) == 0
    err = [x for x in capsys.readouterr().err.splitlines() if "earlier run" in x]
    assert len(err) == 1 and "c_clean.dxf" in err[0], err


def test_two_output_sets_of_one_process_within_a_second_are_two_runs(tmp_path):
    """The run id was the second and the process id alone: two runs into one folder within a second (in one
    process: Blender, a batch worker, a script) had one id, and the manifest counted the first run's files that
    the second did not write as the second's own (older_files empty)."""
    from towerskel.core.export.outputs import OutputSet, earlier_files

    a, b = OutputSet([tmp_path / "x.txt", tmp_path / "y.txt"]), OutputSet([tmp_path / "x.txt"])
    assert a.run_id != b.run_id
    for s, names in ((a, ("x.txt", "y.txt")), (b, ("x.txt",))):
        s.check()
        s.prepare()
        for n in names:
            (tmp_path / n).write_text(n)
        s.record()
    assert earlier_files(tmp_path) == ["y.txt"]


def test_the_score_picture_marks_inferred_beams_and_keeps_orange_for_them(tmp_path):
    """score --plot drew extra lattice beams in #ff8c00, the inferred orange within 5 degrees of hue, and drew
    the lattice's inferred members as if measured: a user read extra beams as inferred ones and could not see
    which beams the points do not back."""
    import colorsys

    from PIL import Image

    from towerskel.core.lattice import Lattice
    from towerskel.core.palette import INFERRED
    from towerskel.core.plots import score_plot, write_score_plot

    def hue(c):
        return colorsys.rgb_to_hsv(*[int(c[i:i + 2], 16) / 255 for i in (1, 3, 5)])[0] * 360

    apart = abs((hue(score_plot.EXTRA) - hue(INFERRED.srgb) + 180) % 360 - 180)
    assert apart >= 30, (score_plot.EXTRA, apart)
    nodes = [(x, y, z) for z in (0.0, 3.0, 6.0) for x, y in ((0, 0), (2, 0), (2, 2), (0, 2))]
    edges = [(i, i + 4) for i in range(8)] + [(i, (i + 1) % 4 + 4 * (i // 4)) for i in range(12)]
    truth = Lattice(nodes=nodes, edges=edges, edge_class=["leg"] * 8 + ["horizontal"] * 12)
    blue = np.array([int(score_plot.MATCHED[i:i + 2], 16) for i in (1, 3, 5)])
    counts = {}
    for origin in ("measured", "template"):
        lat = Lattice(nodes=nodes, edges=edges, edge_class=list(truth.edge_class))
        lat.edge_attrs["origin"] = np.array([origin] * len(edges), dtype=object)
        img = np.asarray(Image.open(write_score_plot(tmp_path / f"{origin}.png", truth, lat, 0.05)).convert("RGB"))
        counts[origin] = int((np.abs(img.astype(int) - blue).max(axis=2) <= 30).sum())
    # the same beams on the truth, drawn dashed when inferred: fewer blue pixels, but still there
    assert 0.2 * counts["measured"] < counts["template"] < 0.85 * counts["measured"], counts


def test_the_fe_outputs_say_how_many_members_they_leave_out(tmp_path, capsys):
    """'run tower.ply --clean --formats ... opensees std' wrote a STAAD file of 243 members for a lattice of 279
    (the 36 no support holds -- the ladder's rungs and the pole's pieces -- left out, as analyse says) and said
    only 'the frame model has mechanisms (17 unconnected, 4 free end)': nothing told the engineer that the
    models lack 36 members."""
    from towerskel.core.export.text_format import write_lattice_text
    from towerskel.core.lattice import Lattice

    nodes = [(x, y, z) for z in (0.0, 3.0) for x, y in ((0, 0), (2, 0), (2, 2), (0, 2))] + [(1, 1, 5), (1, 1, 6)]
    edges = [(i, i + 4) for i in range(4)] + [(4 + i, 4 + (i + 1) % 4) for i in range(4)] + [(4, 6), (8, 9)]
    lat = Lattice(nodes=nodes, edges=edges, edge_class=["leg"] * 4 + ["horizontal"] * 4 + ["plan", "other"])
    write_lattice_text(lat, tmp_path / "t_clean.txt")
    assert main(["convert", str(tmp_path / "t_clean.txt"), str(tmp_path / "t.std"), "-q"]) == 0
    err = capsys.readouterr().err
    assert "1 of its 10 members no support holds are left out of the STAAD file: towerskel analyse" in err, err
    lines = (tmp_path / "t.std").read_text().splitlines()
    start = lines.index("MEMBER INCIDENCES") + 1
    rows = [x for x in lines[start:start + 20] if x[:1].isdigit()]
    assert len(rows) == 9, rows  # the 10 members less the one the warning counts


def test_score_warns_when_the_truth_carries_a_runs_evidence_and_the_lattice_none(tmp_path, capsys):
    """A truth DXF without the generator's mark (written before it had one) given second, a run's clean lattice
    first: scored silently the wrong way round; the run's evidence (each member's origin) tells them apart."""
    from towerskel.core.export.dxf import write_dxf
    from towerskel.core.export.text_format import write_lattice_text

    truth, found = _truth_and_found()
    truth.meta.pop("generator")
    found.edge_attrs["origin"] = np.array(["measured", "measured"], dtype=object)
    write_dxf(truth, tmp_path / "old_truth.dxf")
    write_lattice_text(found, tmp_path / "f_clean.txt")
    assert main(["score", str(tmp_path / "f_clean.txt"), str(tmp_path / "old_truth.dxf"), "-q"]) == 0
    err = capsys.readouterr().err
    assert "f_clean.txt carries a run's evidence" in err and "give the truth first" in err, err
    assert main(["score", str(tmp_path / "old_truth.dxf"), str(tmp_path / "f_clean.txt"), "-q"]) == 0
    assert "carries a run's evidence" not in capsys.readouterr().err


def test_the_report_records_the_las_classes_the_run_kept(tmp_path):
    """'run 07CZ2_14.laz --classes 15 --clean' (the AHN tile's pylon class: 1,229 of its 774,412 points): the
    report held no word of the class filter, so its 'points' read as the tile's and a later 'compare' of the
    run folder read the whole tile (774,412 points, ground and trees) as the survey."""
    import json

    import laspy

    rng = np.random.default_rng(1)
    t = rng.uniform(0, 10, 3000)
    xyz = np.c_[rng.normal(0, 0.02, 3000), rng.normal(0, 0.02, 3000), t]
    ground = np.c_[rng.uniform(-5, 5, 2000), rng.uniform(-5, 5, 2000), rng.normal(0, 0.02, 2000)]
    las = laspy.LasData(laspy.LasHeader(point_format=3, version="1.2"))
    las.header.scales = [0.001] * 3
    pts = np.vstack([xyz, ground])
    las.x, las.y, las.z = pts[:, 0], pts[:, 1], pts[:, 2]
    las.classification = np.r_[np.full(3000, 15), np.full(2000, 2)].astype(np.uint8)
    las.write(tmp_path / "tile.las")
    out = tmp_path / "r"
    assert main(["run", str(tmp_path / "tile.las"), "--classes", "15", "-r", "0.1", "-t", "1", "-q", "--no-plots",
                 "-o", str(out)]) == 0
    cloud = json.loads((out / "tile_report.json").read_text())["cloud"]
    assert cloud["classes"] == [15] and cloud["points"] == 3000, cloud
    assert main(["run", str(tmp_path / "tile.las"), "-r", "0.1", "-t", "1", "-q", "--no-plots", "-o", str(out),
                 "--formats", "json"]) == 0
    cloud = json.loads((out / "tile_report.json").read_text())["cloud"]
    assert cloud["classes"] is None and cloud["points"] == 5000, cloud
