"""Compare Surveys scenarios for tests/blender/test_compare_blender.py, each run in its own process.

    TOWERSKEL_SCENARIO_RESULT=out.json python tests/blender/compare_scenarios.py NAME WORKDIR

Same pattern as scenarios.py: a fresh interpreter with the real ``bpy`` module (no mocks), the checkout's
package registered with ``scripts/find_addon.py``, driven through its operators as a user's clicks would.
"""

import json
from pathlib import Path

import numpy as np

import bpy

from blender_helpers import find_towerskel, run_scenario_main

N = 300_000
SHIFT = np.array([0.03, -0.02, 0.02])


def register():
    pkg, _ = find_towerskel("package")
    assert "compare_ops" in pkg.towerskel_addon.SUBMODULES


def make_surveys(workdir: Path) -> dict:
    """An earlier cloud of the default tower and a later one of the tower with an 8 cm bow on a 3 m diagonal
    and another diagonal gone, its georeference 4 cm off."""
    from towerskel.core.cloud import PointCloud
    from towerskel.core.io import write_ply
    from towerskel.core.synthetic import build_tower, get_preset, sample_cloud
    from towerskel.core.synthetic.deform import find_member, plant_changes

    truth = build_tower(get_preset("default"))
    bow, gone = find_member(truth, "diagonal", 3.0), find_member(truth, "diagonal", 2.2, 20.0)
    later = plant_changes(truth, [{"kind": "bow", "member": bow, "rise_m": 0.08}, {"kind": "missing", "member": gone}])
    write_ply(workdir / "earlier.ply", sample_cloud(truth, N, seed=21))
    c = sample_cloud(later, N, seed=22, noise=0.02)
    write_ply(workdir / "later.ply", PointCloud.from_global(c.global_xyz() + SHIFT))
    rec = {r["kind"]: r for r in later.meta["planted_changes"]}
    return {"gone_mid": (0.5 * (np.array(rec["missing"]["from"]) + rec["missing"]["to"])).tolist(),
            "bow_mid": (0.5 * (np.array(rec["bow"]["from"]) + rec["bow"]["to"])).tolist()}


def scenario_registered(workdir: Path):
    register()
    assert bpy.types.TOWERSKEL_PT_compare.bl_parent_id == "TOWERSKEL_PT_main"
    assert hasattr(bpy.types.Scene, "towerskel_compare")
    assert hasattr(bpy.ops.towerskel, "compare") and hasattr(bpy.ops.towerskel, "compare_report")


def _spline_mids(obj) -> np.ndarray:
    mids = []
    for sp in obj.data.splines:
        co = np.array([p.co[:3] for p in sp.points])
        mids.append(co.mean(axis=0))
    return np.array(mids)


def scenario_compare_and_report(workdir: Path):
    register()
    bpy.ops.wm.read_homefile(use_empty=True)
    truth = make_surveys(workdir)
    s = bpy.context.scene.towerskel
    s.output_raw, s.output_clean = False, True
    bpy.ops.towerskel.import_cloud(filepath=str(workdir / "later.ply"))
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    lattice = bpy.context.active_object
    assert lattice.get("towerskel_kind") == "lattice"
    off = np.array([float(v) for v in lattice["towerskel_offset"]])
    c = bpy.context.scene.towerskel_compare
    # errors first, each one line: no earlier survey named; an earlier survey that is not there
    msgs = []
    for path in ("", str(workdir / "nope.ply")):
        c.earlier_path = path
        try:
            bpy.ops.towerskel.compare()
        except RuntimeError as ex:
            msgs.append(str(ex).strip())
        else:
            raise AssertionError("no error")
    assert "name the earlier survey" in msgs[0] and "nope.ply" in msgs[1], msgs
    assert all("\n" not in m and "Traceback" not in m for m in msgs), msgs
    c.earlier_path = str(workdir / "earlier.ply")
    c.appliances = False  # the members here (the appliances' comparison has its own tests)
    assert bpy.ops.towerskel.compare() == {"FINISHED"}
    # the verdict, then (3332f7b) how many members could not be measured, as the command line says it
    first = c.summary.splitlines()[0]
    assert first.split(";")[0] == "2 changes: 1 bent, 1 missing", c.summary
    assert first == "2 changes: 1 bent, 1 missing" or "members not measured" in first, c.summary
    coll = bpy.data.collections["TowerSkel changes"]
    names = sorted(o.name for o in coll.objects)
    assert {"Changes: missing", "Changes: bent", "Changes: unchanged"} <= set(names), names
    missing, bent = bpy.data.objects["Changes: missing"], bpy.data.objects["Changes: bent"]
    assert len(missing.data.splines) == 1 and len(bent.data.splines) == 1
    # drawn over the later survey: its scene frame is global - the lattice's offset, the later cloud 4 cm off
    m = _spline_mids(missing)[0] + off - SHIFT
    b = _spline_mids(bent)[0] + off - SHIFT
    assert np.linalg.norm(m - truth["gone_mid"]) < 0.05 and np.linalg.norm(b - truth["bow_mid"]) < 0.05
    cols = {tuple(round(v, 3) for v in o.data.materials[0].diffuse_color) for o in (missing, bent)}
    assert len(cols) == 2  # one colour per change kind
    assert missing.data.bevel_depth > bpy.data.objects["Changes: unchanged"].data.bevel_depth
    c.report_dir = str(workdir / "report")
    assert bpy.ops.towerskel.compare_report() == {"FINISHED"}
    rep = json.loads((workdir / "report" / "compare.json").read_text())
    assert rep["summary"]["changes"] == 2
    assert (workdir / "report" / "compare.html").stat().st_size > 10_000
    # again: the change objects are replaced, not doubled
    assert bpy.ops.towerskel.compare() == {"FINISHED"}
    assert sorted(o.name for o in bpy.data.collections["TowerSkel changes"].objects) == names
    return {"changes": rep["summary"]["changes"], "objects": names}


if __name__ == "__main__":
    run_scenario_main(globals())
