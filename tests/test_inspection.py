"""The inspection: exact answers on noise-free lattices, tolerances on generated clouds, the report."""

from __future__ import annotations

import math

import numpy as np
import pytest

from towerskel.core.errors import ParameterError
from towerskel.core.inspection import Limits, inspect_tower
from towerskel.core.lattice import Lattice


def _prism(levels=6, side=2.0, height=12.0, tilt_deg=0.0, tilt_towards_deg=0.0, twist_deg=0.0, bow=None):
    """A square prism of legs, horizontals and X diagonals (crossing joints), tilted about the base centre
    and twisted linearly with height; ``bow = (leg, panel, rise, segments)`` splits one leg panel into a
    parabola bowing outward."""
    zs = np.linspace(0.0, height, levels + 1)
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float) * side / 2
    nodes, edges, cls = [], [], []

    def node(p):
        nodes.append(np.asarray(p, float))
        return len(nodes) - 1

    ids = [[node([*c, z]) for c in corners] for z in zs]
    for j in range(levels):
        for i in range(4):
            a, b = ids[j][i], ids[j + 1][i]
            if bow and bow[0] == i and bow[1] == j:
                out = np.r_[corners[i] / np.linalg.norm(corners[i]), 0.0]
                prev = a
                for s in range(1, bow[3]):
                    t = s / bow[3]
                    p = nodes[a] + t * (nodes[b] - nodes[a]) + bow[2] * 4 * t * (1 - t) * out
                    k = node(p)
                    edges.append((prev, k)); cls.append("leg")
                    prev = k
                edges.append((prev, b)); cls.append("leg")
            else:
                edges.append((a, b)); cls.append("leg")
            f = (i + 1) % 4
            x = node(0.25 * (nodes[ids[j][i]] + nodes[ids[j][f]] + nodes[ids[j + 1][i]] + nodes[ids[j + 1][f]]))
            for e in (ids[j][i], ids[j][f], ids[j + 1][i], ids[j + 1][f]):
                edges.append((e, x)); cls.append("diagonal")
        for i in range(4):
            edges.append((ids[j + 1][i], ids[j + 1][(i + 1) % 4])); cls.append("horizontal")
    P = np.array(nodes)
    ang = np.radians(twist_deg) * P[:, 2] / height
    x, y = P[:, 0].copy(), P[:, 1].copy()
    P[:, 0], P[:, 1] = np.cos(ang) * x - np.sin(ang) * y, np.sin(ang) * x + np.cos(ang) * y
    if tilt_deg:
        th, ta = np.radians(tilt_deg), np.radians(tilt_towards_deg)
        k = np.array([-np.sin(ta), np.cos(ta), 0.0])
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        R = np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K
        P = P @ R.T
    return Lattice(P, np.array(edges), offset=np.array([1000.0, 2000.0, 50.0]), edge_class=cls)


def test_tilted_prism_plumb_is_exact():
    lat = _prism(tilt_deg=0.8, tilt_towards_deg=30.0)
    r = inspect_tower(lat)
    # no cloud: the lattice's own geometry, said to be the model's and not a measurement, without uncertainty
    assert r["plumb"]["measured"] is False and "not measured" in r["plumb"]["reason"]
    assert "figures of the model" in r["plumb"]["reason"] and "levels" not in r["plumb"]
    p = r["plumb"]["model"]
    assert len(p["levels"]) == 7
    top = p["levels"][-1]
    assert top["height_m"] == pytest.approx(12.0 * math.cos(math.radians(0.8)), abs=1e-9)
    assert top["offset_m"] == pytest.approx(12.0 * math.sin(math.radians(0.8)), abs=1e-9)
    assert top["offset_azimuth_deg"] == pytest.approx(60.0, abs=1e-6)  # 30 deg from +x is 60 deg from north
    assert top["plumb_limit_m"] == pytest.approx(top["height_m"] / 400)
    assert top["plumb_status"] == "outside"  # 16.8 cm over 12 m is beyond 3 cm
    assert max(abs(x["twist_deg"]) for x in p["levels"]) < 1e-6
    assert p["lean"]["tilt_deg"] == pytest.approx(0.8, abs=1e-9)
    assert top["offset_sigma_m"] is None  # the model's geometry has no uncertainty to give


def test_twisted_prism_twist_is_exact():
    p = inspect_tower(_prism(twist_deg=1.8))["plumb"]["model"]
    tw = [x["twist_deg"] for x in p["levels"]]
    assert tw == pytest.approx(list(np.linspace(0, 1.8, 7)), abs=1e-9)
    assert max(x["offset_m"] for x in p["levels"]) < 1e-9
    # 1.8 degrees over 12 m is within 0.5 degree per 10 ft (1.97 degrees), 0.3 over each 2 m panel too
    assert all(x["status"] == "within" for x in p["levels"][1:])
    p = inspect_tower(_prism(twist_deg=2.4))["plumb"]["model"]
    assert p["levels"][1]["twist_from_below_deg"] == pytest.approx(0.4, abs=1e-9)
    assert p["levels"][1]["twist_from_below_status"] == "outside"  # 0.61 degree per 10 ft
    assert p["levels"][-1]["twist_status"] == "outside"


def test_bowed_leg_is_exact_and_alone():
    lat = _prism(bow=(2, 3, 0.05, 10))
    s = inspect_tower(lat)["straightness"]
    assert not s["measured"] and s["from"] == "lattice" and "no cloud" in s["reason"]
    rows = {(r["leg"], r["panel"]): r for r in s["model"]["panels"]}
    # legs ordered by azimuth from -180: the corner (+1, +1) is the third
    bowed = rows[(2, 3)]
    assert bowed["bow_m"] == pytest.approx(0.05, abs=1e-9)
    assert bowed["bow_outward_m"] == pytest.approx(0.05, abs=1e-9)
    assert bowed["bow_azimuth_deg"] == pytest.approx(45.0, abs=1e-6)
    assert all(not r["measured"] for k, r in rows.items() if k != (2, 3))  # two points: nothing to measure


def test_lattice_without_legs_says_plumb_cannot_be_measured(tmp_path):
    from towerskel.core.inspection import write_inspection_html

    lat = _prism()
    lat.edge_class = ["other"] * lat.n_edges
    r = inspect_tower(lat)
    assert r["plumb"]["measured"] is False
    assert "cannot be measured" in r["plumb"]["reason"] and "no leg" in r["plumb"]["reason"]
    assert "levels" not in r["plumb"]
    write_inspection_html(r, lat, tmp_path / "r.html")
    text = (tmp_path / "r.html").read_text()
    assert "plumb and twist cannot be measured" in text
    assert "offset cm" not in text  # no table of numbers


def test_limits_are_checked_and_sourced():
    with pytest.raises(ParameterError, match="plumb_ratio"):
        Limits(plumb_ratio=0)
    d = Limits().as_dict()
    assert d["plumb_ratio"] == 400 and "TIA" in d["standard"] and "http" in d["plumb_source"]
    assert Limits().twist_limit(3.048) == pytest.approx(0.5) and Limits().twist_limit(100) == 5.0


def test_generator_truth_matches_the_inspection_of_the_truth():
    from towerskel.core.synthetic import build_tower, get_preset

    truth = build_tower(get_preset("inspection"))
    want = truth.meta["inspection_truth"]
    assert want["tilt_deg"] == 0.5 and want["tilt_towards_azimuth_deg"] == pytest.approx(60.0)
    assert want["twist_top_deg"] == pytest.approx(1.5, abs=1e-6)
    assert [a["downtilt_deg"] for a in want["antennas"]] == pytest.approx([2, 4, 6], abs=0.6)  # the tilt adds a little
    r = inspect_tower(truth)
    got = r["plumb"]["model"]["levels"]
    assert [x["offset_m"] for x in got] == pytest.approx([x["offset_m"] for x in want["levels"]], abs=1e-9)
    assert [x["twist_deg"] for x in got] == pytest.approx([x["twist_deg"] for x in want["levels"]], abs=1e-9)
    bows = [x for x in r["straightness"]["model"]["panels"] if x["measured"] and x["bow_m"] > 1e-3]
    assert len(bows) == 1 and bows[0]["bow_m"] == pytest.approx(0.03, abs=5e-4)  # the twist curves it a little


@pytest.fixture(scope="module")
def generated():
    """The inspection preset as a 400 k-point cloud (default noise), its clean lattice and its truth."""
    from towerskel.core.job import JobSpec, run_job
    from towerskel.core.synthetic import build_tower, get_preset, sample_cloud

    truth = build_tower(get_preset("inspection"))
    cloud = sample_cloud(truth, 400_000, seed=5)
    job = run_job(JobSpec(cloud=cloud, clean=True))
    return job.clean, cloud, truth.meta["inspection_truth"], inspect_tower(job.clean, cloud)


def test_generated_cloud_within_tolerance(generated):
    clean, cloud, want, r = generated
    top = r["plumb"]["levels"][-1]
    assert len(r["plumb"]["levels"]) >= 8  # a small cloud may lose a leg's top panel in the clean lattice
    wtop = min(want["levels"], key=lambda w: abs(w["height_m"] - top["height_m"]))
    assert top["height_m"] == pytest.approx(wtop["height_m"], abs=0.05)
    err = math.hypot(top["offset_x_m"] - wtop["offset_x_m"], top["offset_y_m"] - wtop["offset_y_m"])
    assert err <= 0.01 + 0.1 * wtop["offset_m"]
    assert abs(top["twist_deg"] - wtop["twist_deg"]) <= 0.3  # a small cloud: looser than on millions of points
    bowed = max(r["straightness"]["panels"], key=lambda x: x.get("bow_m") or 0)
    assert bowed["panel"] == 2 and bowed["bow_m"] == pytest.approx(0.03, abs=0.015)
    panels = [a for a in r["antennas"]["items"] if a["kind"] == "panel"]
    assert len(panels) == 3
    for w in want["antennas"]:
        got = min(panels, key=lambda a: math.hypot(a["x"] - w["x"], a["y"] - w["y"]))
        assert abs((got["azimuth_deg"] - w["azimuth_deg"] + 180) % 360 - 180) <= 3.0
        assert got["downtilt_deg"] == pytest.approx(w["downtilt_deg"], abs=1.5)
        assert 0.8 <= got["length_m"] <= 1.6  # 400 k points: a panel may show only part of its length


def test_member_table_totals_and_widths(generated):
    clean, cloud, want, r = generated
    m = r["members"]
    assert m["from_cloud"] and len(m["members"]) == clean.n_edges
    tot = {t["class"]: t for t in m["totals"]}
    assert tot["total"]["count"] == clean.n_edges
    assert tot["total"]["length_m"] == pytest.approx(sum(t["length_m"] for c, t in tot.items() if c != "total"))
    assert 0.06 <= tot["leg"]["median_width_m"] <= 0.16  # legs 12 to 8 cm wide, widened by the noise
    assert tot["diagonal"]["median_width_m"] < tot["leg"]["median_width_m"]
    conf = [x["confidence"] for x in m["members"]]
    assert all(0 <= c <= 1 for c in conf) and np.median(conf) > 0.5


def test_html_has_its_images_and_tables(generated, tmp_path):
    from towerskel.core.inspection import write_inspection_html

    clean, cloud, want, r = generated
    figs = write_inspection_html(r, clean, tmp_path / "r.html", cloud_xyz=cloud.xyz_at(clean.offset))
    text = (tmp_path / "r.html").read_text()
    assert set(figs) == {"elevations", "plumb", "twist", "bow", "appliances"}  # appliances: the inventory's overview
    assert text.count("src='data:image/png;base64,") == 5
    assert all(png[:8] == b"\x89PNG\r\n\x1a\n" for png in figs.values())
    assert text.count("<table") >= 6 and "H/400" in text and "downtilt" in text
    # nothing loaded from elsewhere (the pictures' base64 left out: 'http' can occur in it by chance)
    import re

    assert "http" not in re.sub(r"base64,[A-Za-z0-9+/=]+", "", text).replace("http://lists.contesting.com", "")


def test_cli_inspect_lattice_and_cloud(generated, tmp_path):
    import json

    from towerskel.core.cli import main
    from towerskel.core.export.text_format import write_lattice_text
    from towerskel.core.io import write_ply

    clean, cloud, want, r = generated
    write_lattice_text(clean, tmp_path / "t_clean.txt")
    write_ply(tmp_path / "t.ply", cloud)
    assert main(["inspect", str(tmp_path / "t_clean.txt"), "--cloud", str(tmp_path / "t.ply"), "-o",
                 str(tmp_path / "out"), "-q"]) == 0
    got = json.loads((tmp_path / "out" / "t_clean_inspection.json").read_text())
    assert got["plumb"]["levels"][-1]["offset_m"] == pytest.approx(r["plumb"]["levels"][-1]["offset_m"], abs=1e-6)
    assert (tmp_path / "out" / "t_clean_inspection.html").stat().st_size > 10_000
    assert main(["inspect", str(tmp_path / "t.ply"), "--cloud", str(tmp_path / "t.ply"), "-q"]) == 2


# ------------------------------------------------------------------ measured from the points, or said not to be
def _sample(lat, per_m=150, noise=0.01, seed=0, skip=()):
    """A cloud along the lattice's members (``per_m`` points per metre, ``noise`` m of jitter across them),
    none on the members in ``skip``."""
    from towerskel.core.cloud import PointCloud

    rng = np.random.default_rng(seed)
    out = []
    for k, (a, b) in enumerate(lat.edges):
        if k in skip:
            continue
        pa, pb = lat.nodes[a], lat.nodes[b]
        n = max(int(np.linalg.norm(pb - pa) * per_m), 2)
        t = rng.random(n)[:, None]
        out.append(pa + t * (pb - pa) + rng.normal(0, noise, (n, 3)))
    return PointCloud(np.vstack(out), offset=lat.offset.copy())


def _without(lat, drop):
    from towerskel.core.lattice import Lattice

    keep = [k for k in range(lat.n_edges) if k not in set(drop)]
    return Lattice(lat.nodes, lat.edges[keep], offset=lat.offset, edge_class=[lat.edge_class[k] for k in keep])


def test_inferred_legs_are_not_measured_from_the_lattice_alone():
    lat = _prism(tilt_deg=0.8)
    leg_edges = [k for k, c in enumerate(lat.edge_class) if c == "leg"]
    origin = np.array(["measured"] * lat.n_edges, dtype=object)
    corner = lat.nodes[lat.edges[leg_edges[0], 0], :2]
    mine = [k for k in leg_edges if np.allclose(lat.nodes[lat.edges[k, 0], :2], corner, atol=0.5)]
    origin[mine] = "symmetry"
    lat.edge_attrs = {"origin": origin}
    r = inspect_tower(lat)
    p = r["plumb"]
    assert p["measured"] is False and "model" not in p and "levels" not in p
    assert "cannot be measured" in p["reason"] and "symmetry" in p["reason"] and "no cloud" in p["reason"]
    assert r["straightness"]["measured"] is False


def test_a_leg_without_points_is_not_measured_and_says_where():
    from towerskel.core.inspection.legs import find_legs

    lat = _prism(tilt_deg=0.8, tilt_towards_deg=30.0)
    one_leg = list(find_legs(lat).leg_edges[0])
    lat.edge_attrs = {"origin": np.array(["symmetry" if k in one_leg else "measured" for k in range(lat.n_edges)],
                                         dtype=object)}
    # the cloud shows that leg below 6 m only: the levels above cannot be measured
    skip = [k for k in one_leg if lat.nodes[lat.edges[k], 2].min() >= 6.0 - 1e-9]
    r = inspect_tower(lat, _sample(lat, skip=skip))
    p = r["plumb"]
    assert p["measured"] and max(x["height_m"] for x in p["levels"]) < 6.5
    assert len(p["not_measured"]) == 3 and all(len(m["legs_without_points"]) == 1 for m in p["not_measured"])
    assert all(m["inferred_by_the_lattice"] == m["legs_without_points"] for m in p["not_measured"])
    assert any("top level measured" in w for w in p["warnings"])
    top = p["levels"][-1]
    assert top["offset_m"] == pytest.approx(top["height_m"] * math.tan(math.radians(0.8)), abs=0.01)
    assert top["offset_sigma_m"] > 0  # from the points' scatter, not 1e-10


def test_a_member_without_supporting_points_does_not_crash_the_inspection():
    from towerskel.core.inspection.support import measure_support

    from towerskel.core.lattice import Lattice

    base = _prism()
    cloud = _sample(base)
    # two members the cloud does not show: one 3 m off the tower, one whose points are missing
    nodes = np.vstack([base.nodes, [[4.0, 0.0, 5.0], [4.0, 0.0, 8.0]]])
    n = len(base.nodes)
    lat = Lattice(nodes, np.vstack([base.edges, [[n, n + 1]]]), offset=base.offset,
                  edge_class=list(base.edge_class) + ["other"])
    sup = measure_support(lat, cloud.xyz_at(lat.offset))
    lone = lat.n_edges - 1
    assert sup.support[lone] == 0 and np.isnan(sup.width[lone]) and np.isnan(sup.width_sigma[lone])
    assert np.isfinite(sup.width[:lone]).mean() > 0.9 and np.nanmax(sup.width_sigma) < 0.02
    r = inspect_tower(lat, cloud)
    row = r["members"]["members"][lone]
    assert row["width_m"] is None and row["width_sigma_m"] is None and row["support_points"] == 0
    assert "without a width" in r["members"]["note"]
    assert r["plumb"]["measured"]


def test_a_leg_broken_near_the_foot_keeps_the_base_at_the_ground():
    """A leg of the clean lattice broken at 1.6-1.8 m: the foot piece joins its leg (it used to be dropped as
    'not a leg', moving the base up the tower and shortening the plumb and twist)."""
    from towerskel.core.lattice import Lattice

    lat = _prism(levels=6, height=12.0, tilt_deg=0.6, tilt_towards_deg=80.0, twist_deg=1.0)
    cloud = _sample(lat)
    leg0 = [k for k, c in enumerate(lat.edge_class) if c == "leg" and lat.nodes[lat.edges[k], 2].min() < 1e-9][0]
    a, b = lat.edges[leg0]
    pa, pb = lat.nodes[a], lat.nodes[b]
    nodes = np.vstack([lat.nodes, pa + 0.8 * (pb - pa), pa + 0.9 * (pb - pa)])  # 1.6 and 1.8 m up
    i, j = len(lat.nodes), len(lat.nodes) + 1
    edges = [e for k, e in enumerate(lat.edges.tolist()) if k != leg0] + [[a, i], [j, b]]
    cls = [c for k, c in enumerate(lat.edge_class) if k != leg0] + ["leg", "leg"]
    broken = Lattice(nodes, np.array(edges), offset=lat.offset, edge_class=cls)
    r = inspect_tower(broken, cloud)
    whole = inspect_tower(lat, cloud)
    p = r["plumb"]
    assert p["measured"] and p["levels"][0]["z_m"] == pytest.approx(lat.offset[2], abs=0.02)
    assert len(p["levels"]) == len(whole["plumb"]["levels"]) == 7
    tilt = 12.0 * math.sin(math.radians(0.6))
    assert p["top"]["offset_m"] == pytest.approx(tilt, abs=0.01 + 0.1 * tilt)
    assert p["top"]["twist_deg"] == pytest.approx(1.0, abs=0.2)


def test_a_leg_the_lattice_lost_is_completed_for_the_points_to_measure():
    lat = _prism(tilt_deg=0.5, tilt_towards_deg=200.0)
    cloud = _sample(lat)
    corner = lat.nodes[0, :2]
    lost = [k for k, c in enumerate(lat.edge_class)
            if c == "leg" and np.linalg.norm(lat.nodes[lat.edges[k, 0], :2] - corner) < 0.5]
    three = _without(lat, lost)
    r = inspect_tower(three, cloud)
    assert r["frame"]["legs"] == 4
    p = r["plumb"]
    assert p["measured"] and len(p["levels"]) == 7
    assert p["top"]["offset_m"] == pytest.approx(12.0 * math.sin(math.radians(0.5)), abs=0.01)
    # without the cloud nothing shows the fourth leg: the model's plumb would be an inference
    q = inspect_tower(three)["plumb"]
    assert q["measured"] is False and "completed from the other three" in q["reason"]


def test_cli_inspect_sparse_pylon_says_what_it_cannot_measure(tmp_path, capsys):
    from towerskel.core.cli import main

    assert main(["generate", "--pylon", "single", "--seed", "2", "-o", str(tmp_path / "p"), "-q"]) == 0
    rc = main(["inspect", str(tmp_path / "p" / "pylon.laz"), "--classes", "15", "-o", str(tmp_path / "out"), "-q"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "plumb and twist cannot be measured" in out and "Traceback" not in out


def test_a_mount_pipe_classed_leg_beside_the_top_is_no_fifth_leg():
    """A 3.5 m pipe mount beside the top of a four-legged tower, its members classed leg by the clean lattice
    (a busy telecom tower's T-arm pipe): it used to found a fifth leg, and the levels, which need every leg
    but one, started at its foot -- the base measured at 28 m of a 38 m tower, the appliances' RAD heights
    from there (dishes at -12 m)."""
    lat = _prism(levels=6, height=12.0, tilt_deg=0.4, tilt_towards_deg=30.0)
    zs = np.linspace(7.5, 11.5, 5)
    pipe = np.column_stack([np.full(5, 1.15), np.full(5, -0.1), zs])  # 0.15 m outside face 1, by its middle
    nodes = np.vstack([lat.nodes, pipe])
    n0 = len(lat.nodes)
    edges = lat.edges.tolist() + [[n0 + i, n0 + i + 1] for i in range(4)]
    cls = list(lat.edge_class) + ["leg"] * 4
    withpipe = Lattice(nodes, np.array(edges), offset=lat.offset, edge_class=cls)
    r, whole = inspect_tower(withpipe, None, inventory=False), inspect_tower(lat, None, inventory=False)
    assert r["frame"]["legs"] == 4
    # unmeasured, the base is the legs' lowest point (the inventory's base): the tilted base's lowest corner
    foot = lat.offset[2] + lat.nodes[lat.edges[np.array(lat.edge_class) == "leg"].ravel(), 2].min()
    assert r["frame"]["base_z_m"] == pytest.approx(foot, abs=1e-6) and abs(foot - lat.offset[2]) < 0.02
    p, q = r["plumb"]["model"], whole["plumb"]["model"]
    assert len(p["levels"]) == len(q["levels"]) == 7
    assert p["levels"][-1]["offset_m"] == pytest.approx(q["levels"][-1]["offset_m"], abs=1e-9)


def test_plumb_azimuths_are_from_the_same_north_as_the_appliances():
    """With a CRS the appliances' azimuths are from true north, but the plumb offset's and the lean's stayed grid
    azimuths: one report, two norths (5.6 degrees apart 4 degrees east of UTM zone 31)."""
    lat = _prism(tilt_deg=0.8, tilt_towards_deg=30.0)  # towards 60 deg clockwise from grid north
    utm = Lattice(lat.nodes, lat.edges, offset=np.array([980000.0, 5800000.0, 50.0]), edge_class=list(lat.edge_class))
    grid = inspect_tower(utm, None, inventory=False)
    true = inspect_tower(utm, None, crs="EPSG:32631", inventory=False)
    assert grid["plumb"]["model"]["top"]["offset_azimuth_deg"] == pytest.approx(60.0, abs=1e-6)
    assert true["frame"]["north"] == "true north"
    conv = 5.5517  # true north's azimuth is -5.55 deg from grid north there
    assert true["plumb"]["model"]["top"]["offset_azimuth_deg"] == pytest.approx(60.0 + conv, abs=0.01)
    assert true["plumb"]["model"]["levels"][-1]["offset_azimuth_deg"] == pytest.approx(60.0 + conv, abs=0.01)
    assert true["plumb"]["model"]["lean"]["towards_azimuth_deg"] == pytest.approx(60.0 + conv, abs=0.01)


def test_a_lean_from_one_level_above_the_base_states_no_false_certainty():
    """With the base and one level measured (a busy tower whose leg finding went wrong) the report said
    'Best-fit lean 0.185 ± 0.000°': a line through two points has no residual, and zero is no error."""
    from towerskel.core.inspection.plumb import _lean

    centre = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 3.5]])
    ln = _lean(centre, np.array([0.002, 0.003]))
    assert ln["tilt_sigma_deg"] == pytest.approx(math.degrees(math.hypot(0.002, 0.003) / 3.5), rel=1e-9)
    assert _lean(centre, np.full(2, np.nan))["tilt_sigma_deg"] is None
    three = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 3.5], [0.018, 0.001, 7.0]])
    assert _lean(three, np.full(3, 0.002))["tilt_sigma_deg"] > 0  # residuals judge it from two levels up


def test_inspect_lists_the_items_run_appliances_lists():
    """``inspect`` passed its measured member widths to the inventory and ``run --appliances`` (and ``batch``,
    Blender) did not, so one cloud of a busy tower gave two inventories (here 19 panels against 20); the widths
    also did worse against the generator's truth (core/inspection/antennas.py)."""
    from towerskel.core.job import JobSpec, run_job
    from towerskel.core.synthetic import build_tower, get_preset, sample_cloud

    cloud = sample_cloud(build_tower(get_preset("default", appliances="busy", appliance_seed=14)), 600_000, seed=5)
    job = run_job(JobSpec(cloud=cloud, clean=True, appliances=True))
    insp = inspect_tower(job.clean, cloud)["appliances"]
    run = job.appliances
    assert insp["counts"] == run["counts"] and sum(run["counts"].values()) >= 30
    for a, b in zip(insp["items"], run["items"]):
        assert a["type"] == b["type"] and a["centre"] == pytest.approx(b["centre"], abs=1e-9)


def test_a_leg_inferred_in_part_says_how_many_of_its_members():
    from towerskel.core.inspection.legs import find_legs

    lat = _prism(tilt_deg=0.8)
    one_leg = list(find_legs(lat).leg_edges[0])
    origin = np.array(["measured"] * lat.n_edges, dtype=object)
    origin[one_leg[:1]] = "template"  # the points show that leg but one of its members
    lat.edge_attrs = {"origin": origin}
    reason = inspect_tower(lat)["plumb"]["reason"]
    assert f"leg 0: 1 of {len(one_leg)} members inferred: 1 template" in reason, reason
    origin[one_leg] = "template"
    reason = inspect_tower(lat)["plumb"]["reason"]
    assert f"leg 0: all {len(one_leg)} members inferred: {len(one_leg)} template" in reason, reason
