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


if __name__ == "__main__":
    run_scenario_main(globals())
