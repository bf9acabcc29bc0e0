"""Blender scenarios of defects found by the sixth user trial (tests/blender/test_blender_trial6.py).

    TOWERSKEL_SCENARIO_RESULT=out.json python tests/blender/trial6_scenarios.py NAME WORKDIR
"""

from __future__ import annotations

from pathlib import Path

from blender_helpers import run_scenario_main
from scenarios import fresh_scene, register, small_cloud


def scenario_run_on_the_panels_defaults_is_the_command_lines_run(workdir: Path):
    """A new scene's Run, nothing clicked, gives 'towerskel run --clean''s lattice (it ran the fields' 5 cm and
    threshold 1 unless Choose Parameters was pressed) and shows the values the job chose; a typed value is run
    as typed."""
    import bpy

    from towerskel.core.job import JobSpec, run_job
    from towerskel.core.pipeline import PipelineParams

    path = small_cloud(workdir)
    fresh_scene()
    register()
    s = bpy.context.scene.towerskel
    defaults = {"chosen": bool(s.params_chosen), "resolution": round(float(s.resolution), 6),
                "threshold": int(s.threshold)}
    assert bpy.ops.towerskel.import_cloud(filepath=str(path)) == {"FINISHED"}
    cloud_obj = bpy.context.active_object
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    clean_obj = bpy.context.active_object
    job = run_job(JobSpec(cloud=str(path), params=PipelineParams(resolution=None, threshold=None), clean=True))
    shown = {"chosen": bool(s.params_chosen), "resolution": round(float(s.resolution), 6),
             "threshold": int(s.threshold), "min_part": round(float(s.min_part), 6)}
    as_job = {"resolution": round(job.pipeline.params.resolution, 6), "threshold": int(job.pipeline.params.threshold),
              "min_part": round(float(job.pipeline.params.min_part_extent), 6)}
    s.resolution, s.threshold, s.min_part = 0.05, 1, 0.0  # typed by hand: run as typed
    assert not s.params_chosen
    bpy.context.view_layer.objects.active = cloud_obj
    cloud_obj.select_set(True)
    s.replace = False
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    return {"defaults": defaults, "shown": shown, "as_job": as_job, "panel_edges": len(clean_obj.data.edges),
            "cli_edges": job.clean.n_edges,
            "typed_edges": len(bpy.context.active_object.data.edges)}


if __name__ == "__main__":
    run_scenario_main(globals())
