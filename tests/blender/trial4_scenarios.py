"""Blender scenarios of defects found by the fourth user trial, with real scans (tests/blender/test_blender_trial4.py).

    TOWERSKEL_SCENARIO_RESULT=out.json python tests/blender/trial4_scenarios.py NAME WORKDIR
"""

from __future__ import annotations

import json
from pathlib import Path

from blender_helpers import run_scenario_main
from scenarios import register, small_cloud


class _Layout:
    """Stands in for a panel's layout: records the labels its draw() makes (a headless Blender draws none)."""

    def __init__(self, labels):
        self.labels = labels

    def label(self, text="", **_):
        self.labels.append(text)

    def __getattr__(self, name):  # box, column, row, grid_flow, prop, operator, ...: more of the same layout
        return lambda *a, **k: self


def _panel_labels(panel_class, context) -> list[str]:
    from types import SimpleNamespace

    labels: list[str] = []
    panel_class.draw(SimpleNamespace(layout=_Layout(labels)), context)
    return labels


def scenario_a_run_tells_its_quality(workdir: Path):
    """Run TowerSkel with the clean lattice: the command line prints the run's quality sentence (on a sparse
    scan which lattice was chosen, why, and how many members the points do not back); Blender said only the
    counts, and neither the run's messages nor the Statistics panel held the sentence."""
    import bpy

    from types import SimpleNamespace

    from towerskel.towerskel_addon import ops_run, panel

    register()
    bpy.ops.towerskel.import_cloud(filepath=str(small_cloud(workdir)))
    s = bpy.context.scene.towerskel
    s.resolution, s.threshold, s.output_clean = 0.08, 1, True
    assert bpy.ops.towerskel.run() == {"FINISHED"}
    rep = json.loads(s.last_report)
    labels = _panel_labels(panel.TOWERSKEL_PT_stats, bpy.context)
    return {"verdict": rep["quality"]["verdict"], "verdict_text": rep["quality"]["verdict_text"], "labels": labels,
            "inferred": rep["evidence"]["inferred"]["count"],
            "words_49": ops_run.clean_words(SimpleNamespace(n_nodes=246, n_edges=292),
                                            {"evidence": {"inferred": {"count": 49}}}),
            "panel_lines": panel.quality_lines(rep), "unassessed": panel.quality_lines({"quality": {
                "verdict": "not assessed", "verdict_text": "no clean lattice was asked for"}})}


def scenario_an_import_names_the_file_whose_nan_points_it_dropped(workdir: Path):
    """An XYZ file with a NaN row: the import warned '1 points with NaN/inf coordinates were dropped', naming
    no file (the command line says 'holed.xyz: ... (1 with NaN/inf coordinates dropped)')."""
    import bpy

    register()
    path = workdir / "holed.xyz"
    rows = [f"{0.1 * i:.3f} {0.05 * i:.3f} {0.2 * i:.3f}" for i in range(200)]
    rows.insert(100, "1.0 nan 3.0")
    path.write_text("\n".join(rows) + "\n")
    assert bpy.ops.towerskel.import_cloud(filepath=str(path)) == {"FINISHED"}
    return {"points": len(bpy.context.active_object.data.vertices)}


if __name__ == "__main__":
    run_scenario_main(globals())
