"""Blender scenarios of defects found by the fourth user trial, with real scans (tests/blender/test_blender_trial4.py).

    TOWERSKEL_SCENARIO_RESULT=out.json python tests/blender/trial4_scenarios.py NAME WORKDIR
"""

from __future__ import annotations

import json
from pathlib import Path

from blender_helpers import run_scenario_main
from scenarios import register, small_cloud


def scenario_a_run_tells_its_quality(workdir: Path):
    """Run TowerSkel with the clean lattice: the command line prints the run's quality sentence (on a sparse
    scan which lattice was chosen, why, and how many members the points do not back); Blender said only the
    counts, and neither the run's messages nor the Statistics panel held the sentence."""
    import bpy

    from towerskel.towerskel_addon import panel

    register()
    bpy.ops.towerskel.import_cloud(filepath=str(small_cloud(workdir)))
    s = bpy.context.scene.towerskel
    s.resolution, s.threshold, s.output_clean = 0.08, 1, True
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    rep = json.loads(s.last_report)
    return {"verdict": rep["quality"]["verdict"], "verdict_text": rep["quality"]["verdict_text"],
            "panel_lines": panel.quality_lines(rep), "unassessed": panel.quality_lines({"quality": {
                "verdict": "not assessed", "verdict_text": "no clean lattice was asked for"}})}


if __name__ == "__main__":
    run_scenario_main(globals())
