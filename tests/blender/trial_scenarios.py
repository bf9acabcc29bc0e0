"""Blender scenarios of defects found by trying the add-on as a user (tests/blender/test_blender_trial.py).

    TOWERSKEL_SCENARIO_RESULT=out.json python tests/blender/trial_scenarios.py NAME WORKDIR [CLOUD]
"""

from __future__ import annotations

from pathlib import Path

from blender_helpers import run_scenario_main
from scenarios import fresh_scene, register


def scenario_choose_then_run_is_the_command_lines_run(workdir: Path):
    """Choose Parameters then Run on a sparse airborne pylon gives the command line's default lattice (the
    sparse path: the members traced and framed); a resolution typed by hand gives the method's skeleton."""
    import sys

    import bpy

    from towerskel.core.job import JobSpec, run_job

    cloud = sys.argv[3]
    from towerskel.core.pipeline import PipelineParams

    fresh_scene()
    register()
    s = bpy.context.scene.towerskel
    assert bpy.ops.towerskel.import_cloud(filepath=cloud) == {"FINISHED"}
    cloud_obj = bpy.context.active_object
    assert bpy.ops.towerskel.auto_params() == {"FINISHED"} and s.params_chosen
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    lat = bpy.context.active_object
    chosen = len(lat.data.edges)
    core = run_job(JobSpec(cloud=cloud, params=PipelineParams(resolution=None, threshold=None), clean=True)).clean
    assert chosen == core.n_edges, (chosen, core.n_edges)
    s.resolution = float(s.resolution)  # typed by hand (the same value): the parameters are the user's now
    assert not s.params_chosen
    bpy.context.view_layer.objects.active = cloud_obj
    cloud_obj.select_set(True)
    s.replace = False
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    typed = len(bpy.context.active_object.data.edges)
    return {"chosen": chosen, "core": core.n_edges, "typed": typed}


def scenario_inferred_members_shown_and_counted_as_in_every_output(workdir: Path):
    """The AHN pylon run in Blender: the inferred members are drawn in the inferred orange with the class
    colours (they were drawn in their class's colour, a template leg red like a measured one), the Statistics
    panel's clean line counts them, and the DXF exported from Blender puts as many on its _INFERRED layers."""
    import sys

    import bpy
    import ezdxf
    import numpy as np

    from towerskel.towerskel_addon import display
    from towerskel.towerskel_addon.panel import clean_line

    cloud = sys.argv[3]
    fresh_scene()
    register()
    s = bpy.context.scene.towerskel
    assert bpy.ops.towerskel.import_cloud(filepath=cloud) == {"FINISHED"}
    assert bpy.ops.towerskel.auto_params() == {"FINISHED"}
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    lat = bpy.context.active_object
    from towerskel.towerskel_addon.panel import shown_report

    _, rep = shown_report(bpy.context)
    me = lat.data
    flags = np.zeros(len(me.edges), dtype=bool)
    me.attributes["inferred"].data.foreach_get("value", flags)
    beam = np.zeros(len(me.edges), dtype=np.int32)
    me.attributes["beam_id"].data.foreach_get("value", beam)
    n_inferred = len(set(beam[flags].tolist()))
    ev = lat.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    used = {ev.materials[p.material_index].name for p in ev.polygons}
    assert display.INFERRED_CLASS_MATERIAL in used and "TowerSkel leg" in used, used
    s.color_by_class = False  # every beam the unclassified charcoal: no class, no inferred colour either
    ev = lat.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    plain = {ev.materials[p.material_index].name for p in ev.polygons}
    assert display.INFERRED_CLASS_MATERIAL not in plain, plain
    s.color_by_class = True
    dxf_path = Path(workdir) / "pylon_from_blender.dxf"
    assert bpy.ops.towerskel.export_dxf(filepath=str(dxf_path), also_text=False) == {"FINISHED"}
    doc = ezdxf.readfile(dxf_path)
    on_inferred = sum(1 for e in doc.modelspace().query("LINE") if e.dxf.layer.endswith("_INFERRED"))
    # the FE export's line: no member of this sparse scan holds enough points to be sized (it said 'members
    # sized in the cloud', where 'towerskel run' says all were sized by class defaults)
    from towerskel.core.export.bim import BimOptions
    from towerskel.towerskel_addon.ops_bim import export_bim

    _, written, note = export_bim(bpy.context, lat, {"std": str(Path(workdir) / "pylon.std")}, BimOptions())
    std = Path(written[0]).read_text()
    return {"inferred_edges": n_inferred, "dxf_inferred": on_inferred,
            "panel": clean_line(rep) if rep else "", "has_report": rep is not None, "fe_note": note,
            "std_inferred_comment": "* inferred, the points do not back them" in std}


def scenario_appliance_summary_adds_up(workdir: Path):
    """The Appliances panel's lines: the kinds' words as the command line and the inspection write them, and the
    items declared by no operator listed, so the per-operator lines add up to the findings counted (it said
    'Contract: 24 finding(s)' above lines summing to 23, and '12 panel, 7 dish')."""
    from towerskel.towerskel_addon.appliances import _summary_lines

    register()
    ops = {"OP-A": {"declared": 11, "conforming": 2, "out_of_band": 0, "out_of_sector": 0, "over_size": 0,
                    "not_found": 9, "undeclared": 4}}
    section = {"measured": True, "counts": {"panel": 12, "rru": 1, "dish": 7}, "north": "the cloud's +y axis",
               "contract": {"issues": 14, "summary": ops, "operators": {"OP-A": {}},
                            "undeclared": [{"id": "D03"}]}}
    lines = _summary_lines(section)
    return {"lines": lines}


if __name__ == "__main__":
    run_scenario_main(globals())
