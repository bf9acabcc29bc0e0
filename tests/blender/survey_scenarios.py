"""Survey scenarios for tests/blender/test_survey_blender.py, each run in its own process.

    TOWERSKEL_SCENARIO_RESULT=out.json python tests/blender/survey_scenarios.py NAME WORKDIR

Same pattern as scenarios.py: a fresh interpreter with the real ``bpy``
module (no mocks), the checkout's package ``towerskel`` registered with
``scripts/find_addon.py``, driven through its operators as a user's clicks
would; a failed assert exits non-zero with the traceback, a pass writes the
scenario's JSON result (``blender_helpers.run_scenario_main``).
"""

import json
from pathlib import Path

import numpy as np
import pytest  # only for pytest.raises / pytest.approx

import bpy

from blender_helpers import find_towerskel, run_scenario_main
from towerskel.core.cloud import PointCloud
from towerskel.core.io import write_ply
from towerskel.core.lattice import Lattice


S = 0.8
A = np.radians(25.0)
R = np.array([[np.cos(A), -np.sin(A), 0], [np.sin(A), np.cos(A), 0], [0, 0, 1]])
T = np.array([229_100.25, 579_200.5, 12.0])
CLOUD_OFFSET = np.array([1000.0, 2000.0, 0.0])  # the SfM cloud sits in some arbitrary frame of its own


def survey(g):
    """Cloud frame (global) -> survey frame: the truth the solver must find."""
    return S * (np.asarray(g, float) - CLOUD_OFFSET) @ R.T + T


def register():
    pkg, _ = find_towerskel("package")
    assert "survey_ops" in pkg.towerskel_addon.SUBMODULES


def scenario_registered(workdir: Path):
    assert bpy.types.TOWERSKEL_PT_survey.bl_parent_id == "TOWERSKEL_PT_main"
    assert bpy.types.TOWERSKEL_PT_survey_bar.bl_parent_id == "TOWERSKEL_PT_survey"
    assert hasattr(bpy.types.Scene, "towerskel_survey")
    # the residual table shows every column surveyors report, xy included, from the core's rows
    from towerskel.core.survey.accuracy import RMSE_COLUMNS
    from towerskel.towerskel_addon.survey_panel import RMSE_HEADER, RMSE_KEYS
    assert RMSE_KEYS == tuple(c for c in RMSE_COLUMNS if c.startswith("rmse_")) and "xy cm" in RMSE_HEADER
    assert len(RMSE_HEADER) == 2 + len(RMSE_KEYS)
    for op in ("survey_load", "survey_place", "survey_import_measured", "survey_export_measured",
               "survey_solve", "survey_report", "survey_bar", "survey_apply"):
        assert hasattr(bpy.ops.towerskel, op)


def make_scene(tmp_path: Path) -> dict:
    bpy.ops.wm.read_homefile(use_empty=True)
    rng = np.random.default_rng(0)
    local = rng.uniform([-5, -5, 0], [5, 5, 30], (3000, 3))
    write_ply(tmp_path / "sfm.ply", PointCloud(local, offset=CLOUD_OFFSET))
    bpy.ops.towerskel.import_cloud(filepath=str(tmp_path / "sfm.ply"))
    cloud = bpy.context.active_object
    assert cloud.get("towerskel_kind") == "cloud"
    targets = {f"P{i}": CLOUD_OFFSET + local[i * 250] for i in range(12)}  # cloud points the survey measured
    roles = {pid: ("GCP" if i < 8 else "CP") for i, pid in enumerate(targets)}
    with open(tmp_path / "survey.csv", "w") as fh:
        fh.write("id,x,y,z,role\n")
        for pid, g in targets.items():
            x, y, z = survey(g[None])[0]
            fh.write(f"{pid},{x:.6f},{y:.6f},{z:.6f},{roles[pid]}\n")
    s = bpy.context.scene.towerskel_survey
    s.cloud = cloud
    s.surveyed_path = str(tmp_path / "survey.csv")
    return dict(cloud=cloud, targets=targets, local=local, tmp=tmp_path, s=s)


def _offset(obj):
    return np.array([float(v) for v in obj["towerskel_offset"]])


def _place(pid, cloud_frame_xyz):
    """What the user does: snap the 3-D cursor onto the cloud point, then Place at Cursor.

    The cursor is in the scene (world) frame: global = world + the cloud object's offset.
    """
    off = _offset(bpy.context.scene.towerskel_survey.cloud)
    bpy.context.scene.cursor.location = [float(v) for v in np.asarray(cloud_frame_xyz) - off]
    assert bpy.ops.towerskel.survey_place(point_id=pid) == {"FINISHED"}


def _lattice(cloud, name, context=None):
    from towerskel.towerskel_addon import lattice_object as lo

    nodes = np.array([[0, 0, 0], [0, 0, 10.0], [4, 0, 10.0]])
    paths = [nodes[[0, 1]], np.array([[0, 0, 10.0], [2, 0.3, 10.0], [4, 0, 10.0]])]
    lat = Lattice(nodes, [[0, 1], [1, 2]], offset=_offset(cloud), edge_paths=paths, edge_class=["leg", "horizontal"])
    return lat, lo.create_lattice_object(context or bpy.context, lat, name, include_paths=True, cloud_obj=cloud)


def scenario_solve_apply(tmp_path: Path):
    scene = make_scene(tmp_path)
    from towerskel.towerskel_addon import cloud_object as co
    from towerskel.towerskel_addon import lattice_object as lo

    s = scene["s"]
    assert bpy.ops.towerskel.survey_load() == {"FINISHED"}
    assert [p.name for p in s.points] == [f"P{i}" for i in range(12)]
    assert [p.role for p in s.points].count("CP") == 4
    for pid, g in scene["targets"].items():
        shift = np.array([1.2, 0.0, 0.0]) if pid == "P2" else 0.0  # a mis-identified GCP: ~1 m in the survey frame
        _place(pid, g + shift)
    assert all(p.placed for p in s.points)
    assert bpy.data.objects["P3"].get("towerskel_point_id") == "P3"
    lat, lat_obj = _lattice(scene["cloud"], "tower lattice")
    _, edited_obj = _lattice(scene["cloud"], "edited lattice")
    edited_obj.data.vertices[1].co.x += 0.5  # a hand edit
    edited_obj.data.update()
    assert lo.is_edited(edited_obj) and not lo.is_edited(lat_obj)

    assert bpy.ops.towerskel.survey_solve() == {"FINISHED"}
    res = json.loads(s.result)
    assert [e["id"] for e in res["excluded"]] == ["P2"]
    assert res["transform"]["scale"] == pytest.approx(S, rel=1e-5)
    cp = [r for r in res["rmse"] if r["set"] == "CP"][0]
    assert cp["count"] == 4 and cp["rmse_cm"] < 0.05  # float32 empties at a local origin: sub-mm
    lod = res["level_of_detail"]  # 4 check points: the figure of Level 4, no level claimed (20 are needed)
    assert lod["level"] is None and lod["would_be_level"] == 4 and lod["confidence"] == 0.95
    budget = res["error_budget"]
    assert budget["dof"] == 3 * 7 - 7 and budget["geometry_condition"] < 10
    assert res["excluded"][0]["p_value"] < 1e-6 and "sigma0" in s.status
    s.report_path = str(tmp_path / "report.html")
    assert bpy.ops.towerskel.survey_report() == {"FINISHED"}
    report = (tmp_path / "report.html").read_text()
    assert report.count("data:image/png;base64,") == 2 and "Parameters with standard errors" in report
    items = {p.name: p for p in s.points}
    assert items["P2"].status == "excluded" and items["P2"].residual_cm == pytest.approx(96, abs=5)
    assert items["P9"].status == "check"

    assert bpy.ops.towerskel.survey_apply() == {"FINISHED"}
    cloud = scene["cloud"]
    off = co.get_offset(cloud)
    assert np.all(off == np.floor(off)) and np.abs(off - T).max() < 100
    # the mesh (float32 at the new local origin) and the full-precision copy, both in the survey frame
    me = cloud.data
    pos = np.empty(len(me.vertices) * 3, np.float32)
    me.attributes["position"].data.foreach_get("vector", pos)
    truth = survey(scene["local"] + CLOUD_OFFSET)
    assert np.abs(pos.reshape(-1, 3) + off - truth).max() < 1e-3
    assert np.abs(pos).max() < 100  # small numbers for Blender
    copy = cloud["towerskel_source"]
    assert copy.endswith("sfm_georef.ply")
    full = co.cloud_from_object(cloud, "FILE")
    assert np.abs(full.global_xyz() - truth).max() < 1e-3  # within the fit's error
    # lattices moved with it, into the same local frame; the edited one still counts as edited
    back = lo.lattice_from_object(lat_obj)
    assert np.array_equal(back.offset, off)
    assert np.abs(back.global_nodes() - survey(lat.global_nodes())).max() < 1e-3
    assert np.allclose(back.path_lengths(), S * lat.path_lengths(), rtol=1e-5)
    bl = np.empty(len(lat_obj.data.edges), np.float32)
    lat_obj.data.attributes["beam_length"].data.foreach_get("value", bl)
    assert bl.max() == pytest.approx(S * lat.path_lengths().max(), rel=1e-5)
    assert not lo.is_edited(lat_obj) and lo.is_edited(edited_obj)
    # the empties sit on their targets again: solving now gives the identity
    with pytest.raises(RuntimeError, match="already applied"):
        bpy.ops.towerskel.survey_apply()
    assert bpy.ops.towerskel.survey_solve() == {"FINISHED"}
    again = json.loads(s.result)
    assert again["transform"]["scale"] == pytest.approx(1.0, abs=1e-6)
    assert [e["id"] for e in again["excluded"]] == ["P2"]
    # a second Apply writes a second copy; a chosen name that exists is refused unless asked
    s.georef_cloud_path = str(tmp_path / "sfm_georef.ply")  # the cloud's source now
    with pytest.raises(RuntimeError, match="would overwrite the source cloud"):
        bpy.ops.towerskel.survey_apply()
    (tmp_path / "taken.ply").write_text("someone's file")
    s.georef_cloud_path = str(tmp_path / "taken.ply")
    with pytest.raises(RuntimeError, match="Overwrite copy"):
        bpy.ops.towerskel.survey_apply()
    assert (tmp_path / "taken.ply").read_text() == "someone's file"
    s.georef_cloud_path = ""
    assert bpy.ops.towerskel.survey_apply() == {"FINISHED"}
    assert cloud["towerskel_source"].endswith("sfm_georef2.ply")
    assert np.abs(co.cloud_from_object(cloud, "FILE").global_xyz() - truth).max() < 1e-3
    # export of the empties in the (new) cloud frame: what the command line reads
    s.measured_path = str(tmp_path / "picked.csv")
    assert bpy.ops.towerskel.survey_export_measured() == {"FINISHED"}
    from towerskel.core.survey import read_points
    picked = read_points(tmp_path / "picked.csv")
    p9 = picked.xyz[picked.ids.index("P9")]
    assert np.abs(p9 - survey(scene["targets"]["P9"][None])[0]).max() < 1e-3
    return {"excluded": [e["id"] for e in res["excluded"]], "scale": res["transform"]["scale"],
            "cp_rmse_cm": cp["rmse_cm"], "exported": len(picked), "dof": budget["dof"],
            "report_images": report.count("data:image/png;base64,")}


def scenario_import_and_errors(tmp_path: Path):
    scene = make_scene(tmp_path)
    s = scene["s"]
    with pytest.raises(RuntimeError, match="choose the surveyed CSV|no empty is named"):
        bpy.ops.towerskel.survey_solve()
    bpy.ops.towerskel.survey_load()
    with open(tmp_path / "m.csv", "w") as fh:
        for pid, g in list(scene["targets"].items())[:2]:
            fh.write(f"{pid} {g[0]:.5f} {g[1]:.5f} {g[2]:.5f}\n")
    s.measured_path = str(tmp_path / "m.csv")
    assert bpy.ops.towerskel.survey_import_measured() == {"FINISHED"}
    p0 = bpy.data.objects["P0"].location
    assert np.allclose(np.array(p0[:]) + _offset(scene["cloud"]), scene["targets"]["P0"], atol=1e-3)
    with pytest.raises(RuntimeError, match="2 GCP"):  # only two placed: a clear error, nothing changes
        bpy.ops.towerskel.survey_solve()
    bpy.context.scene.cursor.location = (1.0, 2.0, 3.0)
    assert bpy.ops.towerskel.survey_place(all_missing=True) == {"FINISHED"}
    assert all(p.placed for p in s.points) and len([o for o in bpy.data.objects if o.type == "EMPTY"]) == 12
    (tmp_path / "bad.csv").write_text("id,x,y,z\nP0,1,2\n")
    s.surveyed_path = str(tmp_path / "bad.csv")
    with pytest.raises(RuntimeError, match="bad.csv: row 2"):
        bpy.ops.towerskel.survey_load()


def scenario_bar(tmp_path: Path):
    scene = make_scene(tmp_path)
    s = scene["s"]
    bpy.context.scene.cursor.location = (0.0, 0.0, 0.0)
    bpy.ops.towerskel.survey_place(point_id="BAR_A")
    bpy.context.scene.cursor.location = (0.0, 2.0, 0.0)
    bpy.ops.towerskel.survey_place(point_id="BAR_B")
    # the plain Place button (no id given) places the active list item, not the last bar end
    bpy.ops.towerskel.survey_load()
    s.active_index = 3
    assert bpy.ops.towerskel.survey_place() == {"FINISHED"}
    assert "P3" in bpy.data.objects and bpy.data.objects["BAR_B"].location[1] == pytest.approx(2.0)
    bpy.data.objects.remove(bpy.data.objects["P3"])
    s.bar_length = 1.0
    assert bpy.ops.towerskel.survey_bar() == {"FINISHED"}
    res = json.loads(s.result)
    assert res["kind"] == "bar" and res["transform"]["scale"] == pytest.approx(0.5, rel=1e-6)
    assert bpy.ops.towerskel.survey_apply(write_copy=False) == {"FINISHED"}
    a, b = (np.array(bpy.data.objects[n].location[:]) for n in ("BAR_A", "BAR_B"))
    assert np.linalg.norm(b - a) == pytest.approx(1.0, rel=1e-6)
    assert scene["cloud"]["towerskel_source"] == ""  # the file is in the old scale: the mesh is used now
    return {"scale": res["transform"]["scale"], "bar_after_apply": float(np.linalg.norm(b - a))}


if __name__ == "__main__":
    register()
    run_scenario_main(globals())
